/*
 * wrist.c - accommodation synthesis for the hydraulic Stewart wrist
 * (Goswami & Peshkin, IJRR 1999). Rules, in the paper's numbering:
 * 1. Synthesizable = dominant (sec. 2.1, Definition 2): symmetric, and every
 *    diagonal entry >= the sum of the absolute values of the rest of its row.
 *    Tested exactly in integers; a failing request names its worst row and
 *    deficit, and produces no damper values.
 * 2. Dampers, eqs. (2)-(3): a_i = A_ii - sum_{m != i} |A_im|,
 *    a_ik1 = |A_ik| - A_ik (parallel arms), a_ik2 = |A_ik| + A_ik (cross arms).
 * 3. Basis, eqs. (4), (11)-(13): alpha = the n margins, then per pair
 *    ((|A_ik| + A_ik)/2, (|A_ik| - A_ik)/2); A = sum alpha_i A_i exactly.
 * 4. Transforms: inverse (16)-(17) A_j = J A_t J^T, J = J_leg J_off; forward
 *    (15) A_t = J^-1 A_j J^-T. Both through one congruence kernel with
 *    checked int64 accumulation, symmetric by construction.
 * 5. Kinematics: J_leg rows [l_i, r_i x l_i] (sec. 4.3), J_off of eq. (18).
 * Everything q16 (Q15.16) at the interfaces; int64 inside.
 */
#include "wrist/wrist.h"

#include <stddef.h>

static int dim_ok(int n)
{
    return n >= 1 && n <= WRIST_N_MAX;
}

static int64_t abs64(int64_t x)
{
    return x < 0 ? -x : x;
}

static void why_set(wrist_refusal_t *why, wrist_reason_t r, int row, int col, int failing, q16_t deficit)
{
    if (why != NULL) {
        why->reason = r;
        why->row = row;
        why->col = col;
        why->rows_failing = failing;
        why->deficit = deficit;
    }
}

static void count(fix_sat_t *sat)
{
    if (sat != NULL) {
        sat->count++;
    }
}

/* ---- dominance, dampers, basis ---------------------------------------- */

int wrist_dominant(const q16_t *a, int n, q16_t *margins, wrist_refusal_t *why, fix_sat_t *sat)
{
    if (a == NULL || !dim_ok(n)) {
        why_set(why, WRIST_BAD_DIM, -1, -1, 0, 0);
        return 0;
    }
    for (int i = 0; i < n; i++) {
        for (int k = i + 1; k < n; k++) {
            if (a[i * n + k] != a[k * n + i]) {
                why_set(why, WRIST_ASYMMETRIC, i, k, 0, 0);
                return 0;
            }
        }
    }
    int worst = -1, failing = 0;
    int64_t worst_m = 0;
    for (int i = 0; i < n; i++) {
        int64_t m = a[i * n + i];
        for (int k = 0; k < n; k++) {
            if (k != i) {
                m -= abs64(a[i * n + k]);
            }
        }
        if (margins != NULL) {
            margins[i] = q16_sat_from_q32_16(m, sat);
        }
        if (m < 0) {
            failing++;
            if (m < worst_m) {
                worst_m = m;
                worst = i;
            }
        }
    }
    if (failing > 0) {
        why_set(why, WRIST_NOT_DOMINANT, worst, -1, failing, q16_sat_from_q32_16(-worst_m, sat));
        return 0;
    }
    why_set(why, WRIST_OK, -1, -1, 0, 0);
    return 1;
}

wrist_reason_t wrist_dampers(const q16_t *a, int n, wrist_dampers_t *d, wrist_refusal_t *why, fix_sat_t *sat)
{
    q16_t m[WRIST_N_MAX];
    wrist_refusal_t w;
    if (d == NULL) {
        why_set(why, WRIST_BAD_DIM, -1, -1, 0, 0);
        return WRIST_BAD_DIM;
    }
    if (!wrist_dominant(a, n, m, &w, sat)) {
        if (why != NULL) {
            *why = w;
        }
        return w.reason;
    }
    wrist_dampers_t out;
    for (int i = 0; i < WRIST_N_MAX; i++) {
        out.own[i] = i < n ? m[i] : 0;
        for (int k = 0; k < WRIST_N_MAX; k++) {
            out.parallel[i][k] = 0;
            out.cross[i][k] = 0;
        }
    }
    out.n = n;
    const uint32_t before = sat != NULL ? sat->count : 0;
    fix_sat_t local = { 0 };
    for (int i = 0; i < n; i++) {
        for (int k = i + 1; k < n; k++) {
            const int64_t v = a[i * n + k];
            out.parallel[i][k] = q16_sat_from_q32_16(abs64(v) - v, &local);
            out.cross[i][k] = q16_sat_from_q32_16(abs64(v) + v, &local);
        }
    }
    *d = out;
    if (sat != NULL) {
        sat->count = before + local.count;
    }
    if (local.count > 0) {
        why_set(why, WRIST_RANGE, -1, -1, 0, 0);
        return WRIST_RANGE;
    }
    why_set(why, WRIST_OK, -1, -1, 0, 0);
    return WRIST_OK;
}

static q16_t half_round(int64_t x, fix_sat_t *sat)
{
    /* x / 2 rounded to nearest, ties away from zero */
    const int64_t h = x >= 0 ? (x + 1) / 2 : -((-x + 1) / 2);
    return q16_sat_from_q32_16(h, sat);
}

void wrist_dampers_to_matrix(const wrist_dampers_t *d, q16_t *a, fix_sat_t *sat)
{
    if (d == NULL || a == NULL || !dim_ok(d->n)) {
        return;
    }
    const int n = d->n;
    for (int i = 0; i < n; i++) {
        /* diagonal: a_i + sum over pairs of (a1 + a2) / 2, formed as (2 a_i + sum) / 2 */
        int64_t s2 = 2 * (int64_t)d->own[i];
        for (int k = 0; k < n; k++) {
            if (k == i) {
                continue;
            }
            const int lo = i < k ? i : k, hi = i < k ? k : i;
            s2 += (int64_t)d->parallel[lo][hi] + d->cross[lo][hi];
        }
        a[i * n + i] = half_round(s2, sat);
        for (int k = i + 1; k < n; k++) {
            const q16_t v = half_round((int64_t)d->cross[i][k] - d->parallel[i][k], sat);
            a[i * n + k] = v;
            a[k * n + i] = v;
        }
    }
}

wrist_reason_t wrist_basis_coeffs(const q16_t *a, int n, q16_t *alpha, wrist_refusal_t *why, fix_sat_t *sat)
{
    q16_t m[WRIST_N_MAX];
    wrist_refusal_t w;
    if (alpha == NULL) {
        why_set(why, WRIST_BAD_DIM, -1, -1, 0, 0);
        return WRIST_BAD_DIM;
    }
    if (!wrist_dominant(a, n, m, &w, sat)) {
        if (why != NULL) {
            *why = w;
        }
        return w.reason;
    }
    int j = 0;
    for (int i = 0; i < n; i++) {
        alpha[j++] = m[i];
    }
    for (int i = 0; i < n; i++) {
        for (int k = i + 1; k < n; k++) {
            const q16_t v = a[i * n + k];
            alpha[j++] = v > 0 ? v : 0;
            /* -v of Q16_MIN cannot occur: dominance bounds |v| by a diagonal <= Q16_MAX */
            alpha[j++] = v < 0 ? (q16_t)(-(int64_t)v) : 0;
        }
    }
    why_set(why, WRIST_OK, -1, -1, 0, 0);
    return WRIST_OK;
}

int wrist_basis_matrix(int n, int idx, q16_t *out)
{
    if (out == NULL || !dim_ok(n) || idx < 0 || idx >= n * n) {
        return -1;
    }
    for (int i = 0; i < n * n; i++) {
        out[i] = 0;
    }
    if (idx < n) {
        out[idx * n + idx] = Q16_ONE;
        return 0;
    }
    int j = n;
    for (int i = 0; i < n; i++) {
        for (int k = i + 1; k < n; k++, j += 2) {
            if (idx == j || idx == j + 1) {
                const q16_t s = idx == j ? Q16_ONE : -Q16_ONE;
                out[i * n + i] = Q16_ONE;
                out[k * n + k] = Q16_ONE;
                out[i * n + k] = s;
                out[k * n + i] = s;
                return 0;
            }
        }
    }
    return -1;
}

/* ---- kinematics --------------------------------------------------------- */

#define WRIST_LEG_MIN (Q16_ONE >> 8)   /* m: shorter legs are refused */

/* Unit vector of v (dim 2 or 3) into u, <= 0.5 LSB + 2^-12 LSB per component.
 * Scaling and overflow: v is scaled by 2^k (exact, direction unchanged) so that
 * max |v_i| 2^k lies in [2^27, 2^28); the squares sum exactly in uint64
 * (< 3 2^56), the length is the rounded integer square root (relative error
 * < 2^-27), u_i = v_i 2^k 2^16 / len rounded (< 2^45 / 2^27). -1 (u
 * unaltered) for a vector shorter than WRIST_LEG_MIN. */
static int unit_q16(const q16_t *v, int dim, q16_t *u)
{
    int64_t x[3], mx = 0;
    uint64_t s = 0;
    for (int i = 0; i < dim; i++) {
        x[i] = v[i];
        mx = abs64(x[i]) > mx ? abs64(x[i]) : mx;
        s += (uint64_t)(x[i] * x[i]);
    }
    if (s < (uint64_t)WRIST_LEG_MIN * WRIST_LEG_MIN) {
        return -1;
    }
    int k = 0;
    while ((mx << 1) < ((int64_t)1 << 28)) {
        mx <<= 1;
        k++;
    }
    while (mx >= ((int64_t)1 << 28)) {   /* |v_i| up to 2^31: scale down by halving (rounded) */
        mx >>= 1;
        k--;
    }
    s = 0;
    for (int i = 0; i < dim; i++) {
        x[i] = k >= 0 ? x[i] * ((int64_t)1 << k) : fix_rshift_round_s64(x[i], (unsigned)-k);
        s += (uint64_t)(x[i] * x[i]);
    }
    uint64_t len = fix_isqrt_u64(s);
    if (len * len + len < s) {
        len++;
    }
    for (int i = 0; i < dim; i++) {
        const int64_t num = x[i] * 65536;
        const int64_t l = (int64_t)len;
        u[i] = (q16_t)(num >= 0 ? (num + l / 2) / l : -((-num + l / 2) / l));
    }
    return 0;
}

void wrist_planar_nominal(wrist_planar_geom_t *g)
{
    const q16_t h = 56756;   /* sqrt(3)/2 = 0.8660254 rounded (0.86602783, error 2.4e-6) */
    const q16_t b[3][2] = { { -Q16_ONE, -h }, { 0, -h }, { 0, -h } };
    const q16_t p[3][2] = { { -Q16_HALF, 0 }, { -Q16_HALF, 0 }, { Q16_HALF, 0 } };
    for (int i = 0; i < 3; i++) {
        for (int c = 0; c < 2; c++) {
            g->b[i][c] = b[i][c];
            g->p[i][c] = p[i][c];
        }
    }
}

wrist_reason_t wrist_jac_planar(const wrist_planar_geom_t *g, const q16_t pose[3], q16_t jac[9], fix_sat_t *sat)
{
    q16_t s, c, out[9];
    fix_sat_t local = { 0 };
    q16_sincos(pose[2], &s, &c);
    for (int i = 0; i < 3; i++) {
        /* r = R(theta) p_i, one rounding per component */
        const q16_t r[2] = {
            q16_sat_from_q32_16(fix_rshift_round_s64((int64_t)c * g->p[i][0] - (int64_t)s * g->p[i][1], 16), &local),
            q16_sat_from_q32_16(fix_rshift_round_s64((int64_t)s * g->p[i][0] + (int64_t)c * g->p[i][1], 16), &local),
        };
        const q16_t dv[2] = {
            q16_sat_from_q32_16((int64_t)pose[0] + r[0] - g->b[i][0], &local),
            q16_sat_from_q32_16((int64_t)pose[1] + r[1] - g->b[i][1], &local),
        };
        q16_t l[2];
        if (unit_q16(dv, 2, l) != 0) {
            return WRIST_SINGULAR;
        }
        out[i * 3 + 0] = l[0];
        out[i * 3 + 1] = l[1];
        out[i * 3 + 2] = q16_sat_from_q32_16(
            fix_rshift_round_s64((int64_t)r[0] * l[1] - (int64_t)r[1] * l[0], 16), &local);
    }
    for (int i = 0; i < 9; i++) {
        jac[i] = out[i];
    }
    if (sat != NULL) {
        sat->count += local.count;
    }
    return local.count > 0 ? WRIST_RANGE : WRIST_OK;
}

void wrist_stewart_nominal(wrist_stewart_geom_t *g)
{
    const q16_t rb = Q16_RATIO(6, 100), rp = Q16_RATIO(4, 100), h = Q16_RATIO(5, 100);
    for (int k = 0; k < 3; k++) {
        for (int s = 0; s < 2; s++) {
            const int leg = 2 * k + s;
            const int sign = s == 0 ? -1 : 1;
            const int32_t deg_b = 120 * k + 10 * sign, deg_p = 120 * k + 50 * sign;
            q16_t sb, cb, sp, cp;
            q16_sincos((q16_t)((int64_t)deg_b * Q16_PI / 180), &sb, &cb);
            q16_sincos((q16_t)((int64_t)deg_p * Q16_PI / 180), &sp, &cp);
            g->b[leg][0] = (q16_t)fix_rshift_round_s64((int64_t)rb * cb, 16);
            g->b[leg][1] = (q16_t)fix_rshift_round_s64((int64_t)rb * sb, 16);
            g->b[leg][2] = -h;
            g->p[leg][0] = (q16_t)fix_rshift_round_s64((int64_t)rp * cp, 16);
            g->p[leg][1] = (q16_t)fix_rshift_round_s64((int64_t)rp * sp, 16);
            g->p[leg][2] = 0;
        }
    }
}

void wrist_jac_stewart(const q16_t l[WRIST_N_STEWART][3], const q16_t r[WRIST_N_STEWART][3],
                       q16_t jac[36], fix_sat_t *sat)
{
    for (int i = 0; i < 6; i++) {
        const q16_t *li = l[i], *ri = r[i];
        jac[i * 6 + 0] = li[0];
        jac[i * 6 + 1] = li[1];
        jac[i * 6 + 2] = li[2];
        jac[i * 6 + 3] = q16_smac2(ri[1], li[2], -ri[2], li[1], sat);
        jac[i * 6 + 4] = q16_smac2(ri[2], li[0], -ri[0], li[2], sat);
        jac[i * 6 + 5] = q16_smac2(ri[0], li[1], -ri[1], li[0], sat);
    }
}

wrist_reason_t wrist_jac_stewart_geom(const wrist_stewart_geom_t *g, q16_t jac[36], fix_sat_t *sat)
{
    q16_t l[6][3], r[6][3];
    for (int i = 0; i < 6; i++) {
        q16_t dv[3];
        for (int c = 0; c < 3; c++) {
            dv[c] = q16_ssub(g->p[i][c], g->b[i][c], sat);
            r[i][c] = g->p[i][c];
        }
        if (unit_q16(dv, 3, l[i]) != 0) {
            return WRIST_SINGULAR;
        }
    }
    wrist_jac_stewart(l, r, jac, sat);
    return WRIST_OK;
}

int wrist_jac_task_offset(int n, const q16_t *t, q16_t *out, fix_sat_t *sat)
{
    if (t == NULL || out == NULL || (n != 3 && n != 6)) {
        return -1;
    }
    for (int i = 0; i < n * n; i++) {
        out[i] = 0;
    }
    for (int i = 0; i < n; i++) {
        out[i * n + i] = Q16_ONE;
    }
    if (n == 3) {
        out[0 * 3 + 2] = t[1];
        out[1 * 3 + 2] = q16_sneg(t[0], sat);
    } else {
        /* [t]x: rows (0, -tz, ty), (tz, 0, -tx), (-ty, tx, 0) in the upper right block */
        out[0 * 6 + 4] = q16_sneg(t[2], sat);
        out[0 * 6 + 5] = t[1];
        out[1 * 6 + 3] = t[2];
        out[1 * 6 + 5] = q16_sneg(t[0], sat);
        out[2 * 6 + 3] = q16_sneg(t[1], sat);
        out[2 * 6 + 4] = t[0];
    }
    return 0;
}

/* ---- transforms ------------------------------------------------------------ */

/* Upper bound (in value, integer) of sum_b |M_ib| |K_jb| from the integer
 * parts plus one: (|m| >> 24) + 1 <= 2^39 + 1, (|k| >> 16) + 1 <= 2^15 + 1,
 * products < 2^55, six of them < 2^58: cannot overflow. */
static uint64_t term_bound(const int64_t *m_row, const q16_t *k_row, int n)
{
    uint64_t s = 0;
    for (int b = 0; b < n; b++) {
        const uint64_t mm = ((uint64_t)abs64(m_row[b]) >> 24) + 1;
        const uint64_t kk = ((uint64_t)abs64(k_row[b]) >> 16) + 1;
        s += mm * kk;
    }
    return s;
}

#define WRIST_CONG_BOUND ((uint64_t)1 << 22)   /* value: Q40 sums stay below 2^62 */

wrist_reason_t wrist_congruence(const q16_t *k, const q16_t *a, int n, q16_t *out, fix_sat_t *sat)
{
    if (k == NULL || a == NULL || out == NULL || !dim_ok(n)) {
        return WRIST_BAD_DIM;
    }
    int64_t m[WRIST_N_MAX * WRIST_N_MAX];   /* M = K A in Q24 */
    for (int i = 0; i < n; i++) {
        for (int b = 0; b < n; b++) {
            int64_t acc = 0;   /* Q30: each exact Q32 product (< 2^62) / 4 truncated; six < 2^63 */
            for (int c = 0; c < n; c++) {
                acc += ((int64_t)k[i * n + c] * a[c * n + b]) / 4;
            }
            m[i * n + b] = fix_rshift_round_s64(acc, 6);
        }
    }
    int range = 0;
    q16_t res[WRIST_N_MAX * WRIST_N_MAX];
    for (int i = 0; i < n; i++) {
        for (int j = i; j < n; j++) {
            q16_t v;
            if (term_bound(&m[i * n], &k[j * n], n) >= WRIST_CONG_BOUND) {
                /* |terms| may reach 2^23 in value: beyond any q16 result unless they
                 * cancel; saturate with the sign of a coarse integer-part sum
                 * (each term < 2^55: no overflow) */
                int64_t coarse = 0;
                for (int b = 0; b < n; b++) {
                    coarse += (m[i * n + b] / 16777216) * (int64_t)(k[j * n + b] / 65536);
                }
                v = coarse < 0 ? Q16_MIN : Q16_MAX;
                count(sat);
                range = 1;
            } else {
                int64_t acc = 0;   /* Q40, |sum| < 2^22 * 2^40 */
                for (int b = 0; b < n; b++) {
                    acc += m[i * n + b] * (int64_t)k[j * n + b];
                }
                fix_sat_t local = { 0 };
                v = q16_sat_from_q32_16(fix_rshift_round_s64(acc, 24), &local);
                if (local.count > 0) {
                    count(sat);
                    range = 1;
                }
            }
            res[i * n + j] = v;
            res[j * n + i] = v;
        }
    }
    for (int i = 0; i < n * n; i++) {
        /* cppcheck-suppress uninitvar ; the j >= i loop above wrote res[i n + j] and res[j n + i] */
        /* NOLINTNEXTLINE(clang-analyzer-core.uninitialized.Assign): the same */
        out[i] = res[i];
    }
    return range ? WRIST_RANGE : WRIST_OK;
}

static wrist_reason_t full_jac(const q16_t *j_leg, const q16_t *j_off, int n, q16_t *jt, fix_sat_t *sat)
{
    if (j_leg == NULL || !dim_ok(n)) {
        return WRIST_BAD_DIM;
    }
    if (j_off == NULL) {
        for (int i = 0; i < n * n; i++) {
            jt[i] = j_leg[i];
        }
        return WRIST_OK;
    }
    fix_sat_t local = { 0 };
    q16_mat_mul(j_leg, j_off, jt, n, n, n, &local);
    if (sat != NULL) {
        sat->count += local.count;
    }
    return local.count > 0 ? WRIST_RANGE : WRIST_OK;
}

wrist_reason_t wrist_task_to_joint(const q16_t *j_leg, const q16_t *j_off, const q16_t *at, int n,
                                   q16_t *aj, fix_sat_t *sat)
{
    q16_t jt[WRIST_N_MAX * WRIST_N_MAX];
    const wrist_reason_t r = full_jac(j_leg, j_off, n, jt, sat);
    if (r != WRIST_OK) {
        return r;
    }
    return wrist_congruence(jt, at, n, aj, sat);
}

wrist_reason_t wrist_joint_to_task(const q16_t *j_leg, const q16_t *j_off, const q16_t *aj, int n,
                                   q16_t *at, fix_sat_t *sat)
{
    q16_t jt[WRIST_N_MAX * WRIST_N_MAX], jinv[WRIST_N_MAX * WRIST_N_MAX];
    const wrist_reason_t r = full_jac(j_leg, j_off, n, jt, sat);
    if (r != WRIST_OK) {
        return r;
    }
    const fix_err_t e = q16_mat_inv(jt, jinv, n, sat);
    if (e == FIX_ESINGULAR || e == FIX_EDOMAIN) {
        return WRIST_SINGULAR;
    }
    const wrist_reason_t r2 = wrist_congruence(jinv, aj, n, at, sat);
    return e == FIX_ESAT ? WRIST_RANGE : r2;
}

wrist_reason_t wrist_design(const q16_t *j_leg, const q16_t *j_off, const q16_t *at, int n,
                            wrist_design_t *out, fix_sat_t *sat)
{
    if (out == NULL) {
        return WRIST_BAD_DIM;
    }
    wrist_dampers_t zero;
    for (int i = 0; i < WRIST_N_MAX; i++) {
        zero.own[i] = 0;
        for (int k = 0; k < WRIST_N_MAX; k++) {
            zero.parallel[i][k] = 0;
            zero.cross[i][k] = 0;
        }
    }
    zero.n = n;
    out->n = n;
    out->dominant = 0;
    out->dampers = zero;
    for (int i = 0; i < WRIST_N_BASIS_MAX; i++) {
        out->alpha[i] = 0;
    }
    if (at == NULL || !dim_ok(n)) {
        why_set(&out->why, WRIST_BAD_DIM, -1, -1, 0, 0);
        return WRIST_BAD_DIM;
    }
    for (int i = 0; i < n; i++) {
        for (int k = i + 1; k < n; k++) {
            if (at[i * n + k] != at[k * n + i]) {
                why_set(&out->why, WRIST_ASYMMETRIC, i, k, 0, 0);
                return WRIST_ASYMMETRIC;
            }
        }
    }
    const wrist_reason_t r = wrist_task_to_joint(j_leg, j_off, at, n, out->aj, sat);
    if (r != WRIST_OK) {
        why_set(&out->why, r, -1, -1, 0, 0);
        return r;
    }
    if (!wrist_dominant(out->aj, n, out->margins, &out->why, sat)) {
        return out->why.reason;
    }
    wrist_dampers_t d;
    const wrist_reason_t rd = wrist_dampers(out->aj, n, &d, &out->why, sat);
    if (rd != WRIST_OK) {
        return rd;
    }
    (void)wrist_basis_coeffs(out->aj, n, out->alpha, NULL, sat);
    out->dampers = d;
    out->dominant = 1;
    return WRIST_OK;
}
