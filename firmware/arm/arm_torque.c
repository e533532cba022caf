/*
 * arm_torque.c - the feedforward torque law of eq. (29) and the stability
 * bound of eq. (39) (Kazerooni, Waibel & Kim 1990, sections 5-6).
 *
 * Scaling and overflow.
 * eq. (29): per joint one q16_sdot of length 5 (int64 accumulation of the Q32
 *   products Kp e, Kv e_dot, M_i0 a0, M_i1 a1, C_i * 1; one rounding; the sum
 *   saturates to the q16 range and is counted in *sat), then the clamp to
 *   +-tau_max (counted in *clamps). Error vs exact arithmetic on the same q16
 *   inputs: <= 0.5 LSB + the M and C errors weighted by theta_ddot_d.
 * eq. (39): A = J Kp^-1 J^T in int64 Q30 m/N: A_ij = sum_k J_ik J_jk / Kp_k
 *   with J_ik J_jk exact in Q32, shifted to Q46 and divided (rounded) by the
 *   q16 Kp_k; |A_ij| < 2^30 (1 m/N) is required so that the eigenvalue
 *   arithmetic below stays inside int64 (squares < 2^62).
 *   lambda_max = (a + c + sqrt((a - c)^2 + 4 b^2)) / 2, lambda_min =
 *   det / lambda_max = 2 (a c - b^2) / (a + c + D), D the integer sqrt (Q30);
 *   det / lambda_max avoids the cancellation of (a + c - D) near singular J.
 */
#include "arm/arm.h"

static q16_t clamp_count(q16_t x, q16_t lim, uint32_t *clamps)
{
    q16_t hi = lim > 0 ? lim : 0;
    q16_t lo = -hi;   /* hi >= 0, so -hi cannot overflow */
    q16_t y = q16_clamp(x, lo, hi);
    if (y != x && clamps != NULL && *clamps != UINT32_MAX) {
        (*clamps)++;
    }
    return y;
}

void arm_torque_eq29(const arm_params_t *p, const arm_gains_t *g, const arm_ref_t *ref,
                     const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                     q16_t tau[ARM_DOF], uint32_t *clamps, fix_sat_t *sat)
{
    q16_t m[4], c[ARM_DOF];
    int i;
    arm_inertia(p, ref->theta, m, sat);
    arm_coriolis(p, ref->theta, ref->theta_dot, c, sat);
    for (i = 0; i < ARM_DOF; i++) {
        q16_t a[5], b[5];
        a[0] = g->kp[i];
        b[0] = q16_ssub(ref->theta[i], theta[i], sat);
        a[1] = g->kv[i];
        b[1] = q16_ssub(ref->theta_dot[i], theta_dot[i], sat);
        a[2] = m[2 * i];
        b[2] = ref->theta_ddot[0];
        a[3] = m[2 * i + 1];
        b[3] = ref->theta_ddot[1];
        a[4] = c[i];
        b[4] = Q16_ONE;
        tau[i] = clamp_count(q16_sdot(a, b, 5, sat), g->tau_max[i], clamps);
    }
}

static int64_t div_round_pos(int64_t n, int64_t d)   /* d > 0, rounded to nearest, ties away from zero */
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

/* lambda_min(J Kp^-1 J^T) in Q30 m/N. */
static fix_err_t eq39_q30(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                          int64_t *out, fix_sat_t *sat)
{
    q16_t j[4];
    int64_t a, b, c, det, sum, dif;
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
        *out = 0;
        return FIX_OK;
    }
    dif = a - c;
    disc = (uint64_t)(dif * dif) + 4u * (uint64_t)(b * b);
    det = a * c - b * b;                 /* Q60, >= 0 up to rounding of the entries */
    if (det <= 0) {
        *out = 0;
        return FIX_OK;
    }
    *out = div_round_pos(2 * det, sum + (int64_t)fix_isqrt_u64(disc));
    return FIX_OK;
}

fix_err_t arm_eq39_sigma_min_um_per_n(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                                      q16_t *out, fix_sat_t *sat)
{
    int64_t q30, um;
    fix_err_t e = eq39_q30(p, g, theta, &q30, sat);
    if (e != FIX_OK) {
        return e;
    }
    /* Q30 m/N -> Q16 um/N: x * 10^6 / 2^14 (q30 < 2^30: product < 2^50). */
    um = fix_rshift_round_s64(q30 * 1000000, 14);
    if (um > Q16_MAX) {
        *out = q16_sat_from_q32_16(um, sat);
        return FIX_ESAT;
    }
    *out = (q16_t)um;
    return FIX_OK;
}

q16_t arm_sigma_min_jkj(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF], fix_sat_t *sat)
{
    int64_t q30;
    if (eq39_q30(p, g, theta, &q30, sat) != FIX_OK) {
        return 0;
    }
    return (q16_t)fix_rshift_round_s64(q30, 14);   /* < 2^16: fits */
}
