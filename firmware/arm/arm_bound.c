/*
 * arm_bound.c - the stability bound of eq. (39) (Kazerooni, Waibel & Kim
 * 1990, section 6): sigma_min and sigma_max of J Kp^-1 J^T at one
 * configuration, and their infimum / supremum along a commanded Cartesian
 * path (Fig. 11 of the paper).
 *
 * Scaling and overflow (per function in arm.h / arm_bound.h; the shared core):
 *   A = J Kp^-1 J^T in int64 Q30 m/N: A_ij = sum_k J_ik J_jk / Kp_k with
 *   J_ik J_jk exact in Q32, shifted to Q46 and divided (rounded) by the q16
 *   Kp_k; |A_ij| < 2^30 (1 m/N) is required so that the eigenvalue arithmetic
 *   below stays inside int64 (squares < 2^62, det = a c - b^2 < 2^60).
 *   D = floor(sqrt((a - c)^2 + 4 b^2)), lambda_max = (a + c + D) / 2 and
 *   lambda_min = det / lambda_max = 2 (a c - b^2) / (a + c + D) (Q30);
 *   det / lambda_max avoids the cancellation of (a + c - D) near singular J.
 *   Q30 m/N -> Q16 um/N: x * 10^6 / 2^14, rounded (x < 2^31.1: < 2^51).
 * The sigma_min code was moved here unchanged from arm_torque.c (its results
 * are bit-identical to the earlier version).
 */
#include "arm/arm_bound.h"

#define US_PER_S 1000000

static int64_t div_round_pos(int64_t n, int64_t d)   /* d > 0, rounded to nearest, ties away from zero */
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

/* Eigenvalues of J Kp^-1 J^T in Q30 m/N: *lo = lambda_min, *hi = lambda_max. */
static fix_err_t eq39_q30(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                          int64_t *lo, int64_t *hi, fix_sat_t *sat)
{
    q16_t j[4];
    int64_t a, b, c, det, sum, dif, den;
    uint64_t disc;
    int k;
    const int64_t lim = (int64_t)1 << 30;
    if (g->kp[0] <= 0 || g->kp[1] <= 0) {
        return FIX_EDOMAIN;
    }
    arm_jacobian(p, theta, j, sat);
    a = b = c = 0;
    for (k = 0; k < ARM_DOF; k++) {
        int64_t j0 = j[k], j1 = j[2 + k], kp = g->kp[k];
        /* |J| < 256 m/rad keeps J_ik J_jk < 2^48 and the Q46 shift < 2^62. */
        if (j0 * j0 >= ((int64_t)1 << 48) || j1 * j1 >= ((int64_t)1 << 48)) {
            return FIX_EDOMAIN;
        }
        a += div_round_pos((j0 * j0) * ((int64_t)1 << 14), kp);
        b += div_round_pos((j0 * j1) * ((int64_t)1 << 14), kp);
        c += div_round_pos((j1 * j1) * ((int64_t)1 << 14), kp);
    }
    if (a >= lim || c >= lim || b >= lim || b <= -lim) {
        return FIX_EDOMAIN;
    }
    sum = a + c;
    if (sum <= 0) {
        *lo = 0;
        *hi = 0;
        return FIX_OK;
    }
    dif = a - c;
    disc = (uint64_t)(dif * dif) + 4u * (uint64_t)(b * b);
    den = sum + (int64_t)fix_isqrt_u64(disc);   /* 2 lambda_max, < 2^32.2 */
    *hi = div_round_pos(den, 2);
    det = a * c - b * b;                 /* Q60, >= 0 up to rounding of the entries */
    if (det <= 0) {
        *lo = 0;
        return FIX_OK;
    }
    *lo = div_round_pos(2 * det, den);
    return FIX_OK;
}

/* Q30 m/N (0 <= q30 < 2^32) -> Q16 um/N; FIX_ESAT (counted, Q16_MAX) above the range. */
static fix_err_t q30_to_um(int64_t q30, q16_t *out, fix_sat_t *sat)
{
    int64_t um = fix_rshift_round_s64(q30 * 1000000, 14);
    if (um > Q16_MAX) {
        *out = q16_sat_from_q32_16(um, sat);
        return FIX_ESAT;
    }
    *out = (q16_t)um;
    return FIX_OK;
}

fix_err_t arm_eq39_sigma_min_um_per_n(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                                      q16_t *out, fix_sat_t *sat)
{
    int64_t lo, hi;
    fix_err_t e = eq39_q30(p, g, theta, &lo, &hi, sat);
    if (e != FIX_OK) {
        return e;
    }
    return q30_to_um(lo, out, sat);
}

fix_err_t arm_eq39_sigma_max_um_per_n(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                                      q16_t *out, fix_sat_t *sat)
{
    int64_t lo, hi;
    fix_err_t e = eq39_q30(p, g, theta, &lo, &hi, sat);
    if (e != FIX_OK) {
        return e;
    }
    return q30_to_um(hi, out, sat);
}

q16_t arm_sigma_min_jkj(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF], fix_sat_t *sat)
{
    int64_t lo, hi;
    if (eq39_q30(p, g, theta, &lo, &hi, sat) != FIX_OK) {
        return 0;
    }
    return (q16_t)fix_rshift_round_s64(lo, 14);   /* < 2^16: fits */
}

/* ---- along a path -------------------------------------------------------- */

/* End of the last segment on traj's microsecond grid (traj.c end_us). */
static int64_t total_us(const traj_t *path)
{
    return fix_rshift_round_s64((int64_t)path->total * US_PER_S, Q16_FRAC_BITS);
}

int64_t arm_bound_sample_us(const traj_t *path, int n, int i)
{
    int64_t m, tt, qt, rt;
    if (path == NULL || path->total < 0 || n < 2 || i < 0 || i > n - 1) {
        return -1;
    }
    m = (int64_t)n - 1;
    tt = total_us(path);
    qt = tt / m;
    rt = tt % m;                          /* tt = qt m + rt, 0 <= rt < m < 2^31 */
    return qt * i + div_round_pos(rt * i, m);   /* rt i < 2^62 */
}

fix_err_t arm_bound_along_path(const arm_params_t *p, const arm_gains_t *g, const traj_t *path, int elbow_sign,
                               int n, arm_bound_sample_t *out, arm_bound_path_t *res, fix_sat_t *sat)
{
    arm_bound_path_t r;
    int i, clipped = 0;
    if (p == NULL || g == NULL || path == NULL || res == NULL || n < 2 || path->n < 1 ||
        path->n > TRAJ_MAX_WAYPOINTS || path->total < 0) {
        return FIX_EDOMAIN;
    }
    r.inf_sigma_min_um = Q16_MAX;
    r.sup_sigma_max_um = 0;
    r.t_inf = 0;
    r.n = 0;
    for (i = 0; i < n; i++) {
        arm_ref_t ref;
        q16_t xy[2], th[ARM_DOF], smin, smax, t;
        int64_t t_us = arm_bound_sample_us(path, n, i), lo, hi;
        fix_err_t e;
        (void)traj_eval(path, t_us, &ref, sat);
        xy[0] = ref.theta[0];
        xy[1] = ref.theta[1];
        if (arm_ik(p, xy, elbow_sign, th, sat) != FIX_OK) {
            return FIX_EDOMAIN;
        }
        if (eq39_q30(p, g, th, &lo, &hi, sat) != FIX_OK) {
            return FIX_EDOMAIN;
        }
        e = q30_to_um(lo, &smin, sat);
        if (q30_to_um(hi, &smax, sat) != FIX_OK || e != FIX_OK) {
            clipped = 1;
        }
        /* t_us <= 10^6 total / 2^16 < 2^35: the product < 2^51 */
        t = (q16_t)div_round_pos(t_us * ((int64_t)1 << Q16_FRAC_BITS), US_PER_S);
        if (i == 0 || smin < r.inf_sigma_min_um) {
            r.inf_sigma_min_um = smin;
            r.t_inf = t;
        }
        if (i == 0 || smax > r.sup_sigma_max_um) {
            r.sup_sigma_max_um = smax;
        }
        if (out != NULL) {
            out[i].t = t;
            out[i].xy[0] = xy[0];
            out[i].xy[1] = xy[1];
            out[i].theta[0] = th[0];
            out[i].theta[1] = th[1];
            out[i].sigma_min_um = smin;
            out[i].sigma_max_um = smax;
        }
    }
    r.n = n;
    *res = r;
    return clipped ? FIX_ESAT : FIX_OK;
}
