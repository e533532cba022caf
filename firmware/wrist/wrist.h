/*
 * wrist.h - accommodation synthesis for the hydraulic Stewart-platform wrist
 * (Goswami & Peshkin, "Mechanically Implementable Accommodation Matrices for
 * Passive Force Control", IJRR 18(7), 1999, sec. 2-4, eqs. (2)-(4), (11)-(18)).
 *
 * The wrist: n hydraulic cylinders (legs) between a base and a platform, every
 * pair of cylinders joined by a fully connected lattice of adjustable dampers
 * (Fig. 3: one damper across each cylinder's own ports, two "parallel" and two
 * "cross" arms per pair: n(2n - 1) elements, 66 for n = 6). The network's port
 * matrix is the joint-space accommodation A_j (leg velocity = A_j leg force);
 * the wrist kinematics carry it to the task space (eq. 15). The firmware is
 * given a task-space A_t and a task-frame origin, computes A_j by eq. (17),
 * tests it for dominance (Definition 2) and, if dominant, the damper values
 * of eqs. (2)-(3); otherwise it refuses with the row that fails and by how much.
 *
 * Conventions (all matrices row-major, n x n, 1 <= n <= WRIST_N_MAX):
 *   J_leg (the paper's j_p J): leg rates = J_leg * platform twist, the twist
 *     taken at the platform origin {p} with axes parallel to the base frame;
 *     row i = [l_i^T, (r_i x l_i)^T], l_i the unit leg direction (base ->
 *     platform), r_i from the origin of {p} to leg i's platform attachment.
 *     Planar (n = 3): twist (vx, vy, wz), row i = [l_x, l_y, r_x l_y - r_y l_x].
 *   J_off (the paper's p_t J, eq. 18): platform twist = J_off * task twist,
 *     the task frame {t} at t = (tx, ty[, tz]) in {p}, same axes:
 *     v_p = v_t + t x w, so J_off = [[I, [t]x], [0, I]] (planar
 *     [[1, 0, ty], [0, 1, -tx], [0, 0, 1]]).
 *   J = J_leg * J_off maps task twist to leg rates. Then
 *     inverse transform (16)-(17): A_j = J A_t J^T,
 *     forward transform (15):      A_t = J^-1 A_j J^-T.
 *   The paper's t_j J of eq. (15) is J^-1 here; eq. (17) with the OCR's lost
 *   factors restored reads A_j = (j_p J)(p_t J) A_t (p_t J)^T (j_p J)^T.
 *
 * Units and formats: every value q16_t (Q15.16). Accommodations: leg space
 * m/(N s); task space m/(N s) (translation), rad/(N m s) (rotation) and the
 * mixed entries m/(N m s) = rad/(N s); J_leg translational columns
 * dimensionless (direction cosines), rotational columns metres; t in metres.
 * Resolution 2^-16 = 1.5e-5 in each of these units: an A_j entry of 0.01
 * m/(N s) carries 0.15 % quantisation; choose units of the scenario so the
 * matrices are not much smaller than 0.01.
 *
 * No floating point, no heap, no libc I/O; the caller owns every buffer.
 */
#ifndef HC_WRIST_H
#define HC_WRIST_H

#include <stdint.h>

#include "fixed/fixed.h"

#define WRIST_N_MAX 6
#define WRIST_N_PLANAR 3
#define WRIST_N_STEWART 6
#define WRIST_N_BASIS_MAX (WRIST_N_MAX * WRIST_N_MAX)   /* n^2 dominant basis matrices */
/* damper elements of the full lattice: n own + 4 per pair = n (2n - 1); 66 for n = 6 */
#define WRIST_N_ELEMENTS(n) ((n) * (2 * (n) - 1))

/* Why a request was refused (wrist_refusal_t.reason). */
typedef enum {
    WRIST_OK = 0,
    WRIST_NOT_DOMINANT,   /* A_j row `row` misses dominance by `deficit` */
    WRIST_ASYMMETRIC,     /* A[row][col] != A[col][row] */
    WRIST_BAD_DIM,        /* n outside 1..WRIST_N_MAX or a NULL argument */
    WRIST_SINGULAR,       /* the wrist Jacobian is singular (forward transform, leg of length 0) */
    WRIST_RANGE           /* an intermediate or result left the q16 range (saturated) */
} wrist_reason_t;

typedef struct {
    wrist_reason_t reason;
    int row;              /* 0-based row that fails (worst margin for NOT_DOMINANT), -1 if none */
    int col;              /* 0-based column (ASYMMETRIC), -1 otherwise */
    int rows_failing;     /* NOT_DOMINANT: how many rows have a negative margin */
    q16_t deficit;        /* m/(N s): -(margin of `row`) > 0 for NOT_DOMINANT, else 0 */
} wrist_refusal_t;

/* Damper accommodations of the lattice, eqs. (2)-(3), m/(N s) (the paper's
 * "coefficients of accommodation": inverse damping coefficients). own[i] is
 * a_i across cylinder i's ports; parallel[i][k] = a_ik1 (each of the two arms
 * i+ - k+ and i- - k-), cross[i][k] = a_ik2 (each of i+ - k- and i- - k+),
 * for i < k; the diagonal and lower triangle are 0. Only the first n rows and
 * columns are meaningful. */
typedef struct {
    int n;
    q16_t own[WRIST_N_MAX];
    q16_t parallel[WRIST_N_MAX][WRIST_N_MAX];
    q16_t cross[WRIST_N_MAX][WRIST_N_MAX];
} wrist_dampers_t;

/* ---- dominance, dampers, basis (joint space, sec. 2) ------------------ */

/* Dominance test (Definition 2) of the symmetric n x n a: margins[i] =
 * a_ii - sum_{m != i} |a_im| (m/(N s); may be NULL). Returns 1 if a is
 * symmetric (exactly, entry for entry) and every margin >= 0, else 0 with
 * *why (may be NULL) naming the asymmetric pair (first in row-major order) or
 * the row of the most negative margin (the first such row on ties), its
 * deficit and how many rows fail.
 * Scaling and overflow: each margin is summed exactly in int64 (at most 6
 * terms of |x| <= 2^31: no overflow) and narrowed through
 * q16_sat_from_q32_16 into margins[] (a margin beyond the q16 range is
 * clipped and counted in *sat; the verdict uses the exact int64 value). A
 * bad n (outside 1..6) or NULL a returns 0 with WRIST_BAD_DIM. */
int wrist_dominant(const q16_t *a, int n, q16_t *margins, wrist_refusal_t *why, fix_sat_t *sat);

/* Damper values of eqs. (2)-(3) for a dominant a: a_i = margin i,
 * a_ik1 = |A_ik| - A_ik, a_ik2 = |A_ik| + A_ik (one of the two is 0).
 * Returns WRIST_OK and fills *d; otherwise (not dominant, asymmetric, bad n)
 * the reason, *why filled, *d unaltered: nothing to send to the plant.
 * Scaling and overflow: exact integer arithmetic; 2|A_ik| is formed in int64
 * and saturates (counted, WRIST_RANGE returned, *d still written) only if
 * |A_ik| > 16384 m/(N s). a_i fits because dominance bounds it by A_ii. */
wrist_reason_t wrist_dampers(const q16_t *a, int n, wrist_dampers_t *d, wrist_refusal_t *why, fix_sat_t *sat);

/* The port matrix that damper values d realise (the inverse of eqs. 2-3,
 * the network solved symbolically): A_ii = a_i + sum_k (a_ik1 + a_ik2) / 2,
 * A_ik = (a_ik2 - a_ik1) / 2 (symmetric). With d from wrist_dampers the
 * result equals the input exactly. Scaling and overflow: sums in int64, the
 * halving rounds to nearest (ties away from zero; exact for lattices from
 * wrist_dampers, whose a_ik1, a_ik2 are even multiples of an LSB), narrowed
 * through q16_sat_from_q32_16 (saturation counted). */
void wrist_dampers_to_matrix(const wrist_dampers_t *d, q16_t *a, fix_sat_t *sat);

/* Dominant basis decomposition, eqs. (4), (11)-(13): alpha (length n^2) in
 * the paper's order: alpha[0..n-1] the row margins (eq. 11), then for each
 * pair (i, k), i < k in row-major order ((0,1), (0,2), ..., (1,2), ...), two
 * coefficients (|A_ik| + A_ik)/2 and (|A_ik| - A_ik)/2 (eqs. 12-13), i.e.
 * max(A_ik, 0) and max(-A_ik, 0): exact. Same refusal rules as
 * wrist_dampers (alpha unaltered on refusal). */
wrist_reason_t wrist_basis_coeffs(const q16_t *a, int n, q16_t *alpha, wrist_refusal_t *why, fix_sat_t *sat);

/* Basis matrix number idx (0-based, same order as the coefficients) into
 * out (n x n): idx < n: E_ii; then per pair (i, k): the matrix with 1 at
 * (i,i), (k,k) and +1 (first of the pair) or -1 (second) at (i,k), (k,i),
 * in q16 (Q16_ONE). Returns 0, or -1 (out unaltered) for a bad n or idx. */
int wrist_basis_matrix(int n, int idx, q16_t *out);

/* ---- kinematics (sec. 3, 4.3) ------------------------------------------ */

/* Planar 3-cylinder wrist: base attachments b[i] (base frame) and platform
 * attachments p[i] (platform frame, origin {p}), metres, leg i from b[i] to
 * the platform point; the platform at pose (x, y, theta) (m, m, rad) in the
 * base frame. */
typedef struct {
    q16_t b[WRIST_N_PLANAR][2];   /* m */
    q16_t p[WRIST_N_PLANAR][2];   /* m */
} wrist_planar_geom_t;

/* The paper's nominal planar wrist (sec. 4.2, Fig. 10): unit base and
 * platform plates, unit legs at 60 degrees to each other. {p} at the middle
 * of the platform plate: p = (-1/2, 0), (-1/2, 0), (1/2, 0); base
 * b = (-1, -h), (0, -h), (0, -h), h = sqrt(3)/2 (legs 1 and 3 parallel at 60
 * degrees, the middle leg 2 at 120 degrees). At pose 0 its Jacobian is eq. (18). */
void wrist_planar_nominal(wrist_planar_geom_t *g);

/* J_leg (3 x 3, row i = [l_x, l_y, r x l]) of the planar wrist at pose
 * (x, y, theta): r_i = R(theta) p[i], leg vector d_i = (x, y) + r_i - b[i],
 * l_i = d_i / |d_i|. Returns WRIST_OK, WRIST_SINGULAR (a leg shorter than
 * 2^-8 m; jac unaltered) or WRIST_RANGE (saturated, counted, jac written).
 * Scaling and overflow: |d_i|^2 in int64 Q32 (|d| < 2^15: fine), |d| by
 * integer sqrt to Q16 (<= 1 LSB), l = d / |d| by q16_div (<= 0.5 LSB),
 * r x l with one rounding: entries within ~2 LSB of the exact value for
 * the q16 inputs (sin/cos of theta within their documented error). */
wrist_reason_t wrist_jac_planar(const wrist_planar_geom_t *g, const q16_t pose[3], q16_t jac[9], fix_sat_t *sat);

/* Stewart platform at its nominal pose (platform frame = base frame shifted
 * so that {p} is the platform origin): base attachments b[i] and platform
 * attachments p[i], both relative to {p}, metres. */
typedef struct {
    q16_t b[WRIST_N_STEWART][3];   /* m */
    q16_t p[WRIST_N_STEWART][3];   /* m */
} wrist_stewart_geom_t;

/* The Stewart wrist of this project (docs/wrist.md): base radius 0.06 m,
 * platform radius 0.04 m, platform 0.05 m above the base ({p} at the
 * platform centre, z up); leg 2k + s' (k = 0, 1, 2; s' = 0, 1 for s = -1, +1)
 * from the base point at 120 k + 10 s degrees to the platform point at
 * 120 k + 50 s degrees, so each leg leans sideways (cond(J_leg) ~ 36). */
void wrist_stewart_nominal(wrist_stewart_geom_t *g);

/* J_leg (6 x 6) from unit leg directions l[i] and attachment vectors r[i]
 * (from {p} to the platform end of leg i): row i = [l_i^T, (r_i x l_i)^T].
 * Scaling and overflow: cross products with one rounding per component
 * (int64, <= 0.5 LSB); |r| |l| < 2^14 required (else saturated, counted). */
void wrist_jac_stewart(const q16_t l[WRIST_N_STEWART][3], const q16_t r[WRIST_N_STEWART][3],
                       q16_t jac[36], fix_sat_t *sat);

/* J_leg of a Stewart geometry at the nominal pose: l_i = (p_i - b_i)/|p_i - b_i|,
 * r_i = p_i, then wrist_jac_stewart. WRIST_SINGULAR (jac unaltered) for a leg
 * shorter than 2^-8 m; lengths as in wrist_jac_planar. */
wrist_reason_t wrist_jac_stewart_geom(const wrist_stewart_geom_t *g, q16_t jac[36], fix_sat_t *sat);

/* J_off of eq. (18): n = 3, t = (tx, ty) -> [[1,0,ty],[0,1,-tx],[0,0,1]];
 * n = 6, t = (tx, ty, tz) -> [[I, [t]x], [0, I]]. Exact (negation of
 * Q16_MIN saturates, counted). Returns 0, or -1 for another n (out unaltered). */
int wrist_jac_task_offset(int n, const q16_t *t, q16_t *out, fix_sat_t *sat);

/* ---- accommodation transforms (eqs. 15-17) ---------------------------- */

/* out = K A K^T, symmetric by construction (the upper triangle is computed,
 * the lower mirrored). Used for both directions: inverse (16)-(17) with
 * K = J, forward (15) with K = J^-1.
 * Scaling and overflow: M = K A is summed in int64 Q30 (each exact Q32
 * product, < 2^62, divided by 4: six of them cannot overflow) and rounded
 * once to Q24; out_ik = sum_b M_ib K_kb in int64 Q40, rounded once to Q16:
 * error <= 0.5 LSB + 2^-8 LSB * sum_b |K_kb|. Before each output element a
 * bound on sum_b |M_ib| |K_kb| (integer parts + 1) is formed; at 2^22 or more
 * (in value; the Q40 sum could overflow) the element is saturated to
 * Q16_MIN / Q16_MAX with the sign of a coarse sum and counted, as is a result
 * beyond the q16 range; then WRIST_RANGE is returned (out written).
 * WRIST_BAD_DIM for a bad n or NULL. */
wrist_reason_t wrist_congruence(const q16_t *k, const q16_t *a, int n, q16_t *out, fix_sat_t *sat);

/* Inverse transform, eqs. (16)-(17): A_j = J A_t J^T with J = J_leg J_off
 * (J_off may be NULL: task frame = {p}). J = J_leg J_off is rounded once per
 * entry (q16_mat_mul). Errors as wrist_congruence. */
wrist_reason_t wrist_task_to_joint(const q16_t *j_leg, const q16_t *j_off, const q16_t *at, int n,
                                   q16_t *aj, fix_sat_t *sat);

/* Forward transform, eq. (15): A_t = J^-1 A_j J^-T with J = J_leg J_off.
 * J^-1 by q16_mat_inv (partial pivoting, Q31.32 internally); WRIST_SINGULAR
 * if J is singular (at unaltered). Error: that of J^-1 (about
 * cond(J) LSB per entry) propagated through wrist_congruence. */
wrist_reason_t wrist_joint_to_task(const q16_t *j_leg, const q16_t *j_off, const q16_t *aj, int n,
                                   q16_t *at, fix_sat_t *sat);

/* ---- the whole synthesis ----------------------------------------------- */

typedef struct {
    int n;
    q16_t aj[WRIST_N_MAX * WRIST_N_MAX];       /* m/(N s): eq. (17) */
    q16_t margins[WRIST_N_MAX];                /* m/(N s): per row, diagonal - sum |off| */
    int dominant;                              /* 1: synthesizable */
    wrist_dampers_t dampers;                   /* valid iff dominant */
    q16_t alpha[WRIST_N_BASIS_MAX];            /* m/(N s): n^2 basis coefficients, valid iff dominant */
    wrist_refusal_t why;                       /* reason WRIST_OK iff dominant */
} wrist_design_t;

/* A_t (n x n, task frame) -> A_j, margins, and when dominant the dampers and
 * basis coefficients. A_t must be symmetric (else WRIST_ASYMMETRIC with the
 * pair, in why). Returns why.reason: WRIST_OK only if every step succeeded
 * and A_j is dominant; on any refusal out->dominant = 0 and out->dampers is
 * zero (nothing to send). out->aj and margins are written whenever the
 * transform itself succeeded, so a caller can report them. */
wrist_reason_t wrist_design(const q16_t *j_leg, const q16_t *j_off, const q16_t *at, int n,
                            wrist_design_t *out, fix_sat_t *sat);

#endif
