/*
 * accommodation.h - the joint-space force laws of harmonic control
 * (Connolly & Grupen 1992, sections 3.4 and 6):
 *
 *   accommodation law      V = V0 + A F                                 (section 3.4)
 *   equipotential velocity v_phi = c (f |v_psi|^2 - v_psi (v_psi . f))  (section 6, eq. 1)
 *
 * V0 is the nominal velocity (the streamline velocity -c grad phi, or v_phi on
 * contact), F the low-pass filtered external joint torques (whole-arm force
 * sensing: every contact on the links shows as joint torques), A a symmetric
 * positive semidefinite 2 x 2 accommodation matrix. All vectors are in the
 * joint space of the planar arm (theta1, theta3).
 *
 * Units and Q-formats (Q15.16 unless said):
 *   V, V0, v_psi, v_phi   rad/s
 *   F, f                  N m (the torque BY the environment ON the arm)
 *   A                     rad/(s N m), entries in [0, 100]
 *
 * Equation 1 in two dimensions. With u = v_psi/|v_psi|,
 *   f |v_psi|^2 - v_psi (v_psi . f) = |v_psi|^2 (f - u (u . f)),
 * the part of f orthogonal to the streamline, i.e. f projected onto the
 * equipotential (the line orthogonal to grad phi). The speed-limiting factor c
 * is chosen so that |v_phi| = the configured speed: v_phi = speed p / |p|,
 * p = f - u (u . f). v_phi . grad phi = 0 up to rounding (tested).
 * The singular case (section 8: "the type of singularity generated when the
 * sensed force is precisely aligned with the streamline tangent"): |p| <=
 * ACC_SINGULAR_SIN |f| (f within 3 degrees of the streamline) or f = 0. Rule
 * (documented in docs/harmonic_navigation.md §3): move along the equipotential on the side
 * chosen the last time the projection was regular (*side, +1 or -1; +1 =
 * v_psi turned by +90 degrees in the (theta1, theta3) plane before any), at
 * the full speed, and report it: never a stall.
 *
 * Scaling and overflow: dot products of Q16 values are formed in int64
 * (|a|, |b| < 2^31 gives |a b| < 2^62, sums of two < 2^63); |p| by the integer
 * square root of the Q32 sum of squares (p components are shifted down first
 * when the sum would pass 2^62). The low-pass filter keeps its state in int64
 * Q24 N m and uses fix_mul_q30_s64 (|x - g| <= 2^41 holds for |F| < 2^15).
 * No floating point, no heap.
 */
#ifndef HC_ACCOMMODATION_H
#define HC_ACCOMMODATION_H

#include "fixed/fixed.h"

#define ACC_A_MAX Q16_INT(100)          /* rad/(s N m): largest accommodation entry */
#define ACC_SINGULAR_SIN Q16_RATIO(5, 100) /* sin(2.9 deg): f this close to the streamline is singular */

/* A (rad/(s N m)): symmetric by construction, a[0] = A11, a[1] = A12 = A21, a[2] = A22. */
typedef struct {
    q16_t a[3];
} acc_matrix_t;

/* Why a matrix is refused (acc_check). */
typedef enum {
    ACC_OK = 0,
    ACC_NEGATIVE_DIAGONAL,   /* A11 < 0 or A22 < 0 */
    ACC_TOO_LARGE,           /* an entry beyond +-ACC_A_MAX */
    ACC_NOT_PSD              /* A11 A22 - A12^2 < 0 (an eigenvalue below 0) */
} acc_check_t;

/* Symmetric positive semidefinite test, exact (int64 products of Q16 entries). */
acc_check_t acc_check(const acc_matrix_t *a);
const char *acc_check_name(acc_check_t r);

/* The force a regulated following accommodates: e = F (1 - F_d / |F|), the sensed torque less
 * the target norm F_d (N m, >= 0) along its own direction, so that V = V0 + A e retreats from
 * the obstacle while |F| > F_d and presses toward it (along -F) while |F| < F_d: an integral
 * force loop through the reference velocity. F_d = 0 gives e = F (the accommodation law as it
 * is); F = 0 gives e = 0 (no direction: nothing to press along). Rounded toward zero. */
void acc_force_error(const q16_t f[2], q16_t f_d, q16_t e[2]);

/* Damping along the contact's normal: tau = -s (m_n / T) (n . theta_dot) n with n = F/|F| (the
 * contact torque's direction in joint space), m_n = n^T M n (kg m^2, the arm's inertia along n),
 * T = t_us and s = min(1, |F| / f_full): the arm's motion into and out of the face decays with
 * time constant T, the motion along it (n . theta_dot = 0) is not resisted. s fades it out with
 * the force: a small F's direction is the sensor's noise, and a damping switched off at once is
 * a torque step the momentum observer reads as a contact. m is M row-major (kg m^2), theta_dot
 * rad/s, f and f_full N m, tau N m. F = 0, f_full <= 0 or t_us <= 0 gives 0. Saturating
 * (counted in sat). */
void acc_normal_damping(const q16_t f[2], q16_t f_full, const q16_t m[4], const q16_t theta_dot[2],
                        int32_t t_us, q16_t tau[2], fix_sat_t *sat);

/* V = V0 + A F (saturating; Q16 products rounded). */
void acc_law(const acc_matrix_t *a, const q16_t v0[2], const q16_t f[2], q16_t v[2], fix_sat_t *sat);

/* Equation 1: v_phi for streamline velocity v_psi and contact torque f at
 * |v_phi| = speed (> 0). *side (in/out, +1 or -1) is the side of the last
 * regular projection. Returns 1 if the case was singular (the rule above was
 * applied), 0 if regular. v_psi = 0 (no streamline, e.g. inside a goal): no
 * equipotential is defined; v_phi = speed f/|f| (away from the contact),
 * returns 0; f = 0 as well: v_phi = 0, returns 1. */
int acc_equipotential(const q16_t v_psi[2], const q16_t f[2], q16_t speed, int *side, q16_t v_phi[2],
                      fix_sat_t *sat);
/* The same equipotential direction on a given side (+1/-1, as *side above), whatever f:
 * speed * side * u_perp. The caller's rule when the projection's own side makes no progress
 * (loop_field.c: blocked on one side -> the other). v_psi = 0 gives 0. */
void acc_equipotential_side(const q16_t v_psi[2], q16_t speed, int side, q16_t v_phi[2]);

/* First-order low-pass of the external joint torques, exact zero-order hold:
 * g[k+1] = a g[k] + (1 - a) F[k], a = exp(-P/T). */
typedef struct {
    int64_t one_minus_a;     /* Q30 */
    int64_t g[2];            /* N m, Q24 */
} acc_filter_t;

/* period_us > 0, t_us > 0, P/T <= 16; else FIX_EDOMAIN. State cleared. */
fix_err_t acc_filter_init(acc_filter_t *f, int32_t period_us, int32_t t_us);
/* One tick: advances with x (N m) and writes the filtered value after the update. */
void acc_filter_step(acc_filter_t *f, const q16_t x[2], q16_t out[2]);

/* |v| of a Q16 vector (Q16, rounded down), no overflow for any input. */
q16_t acc_norm2(const q16_t v[2]);

#endif
