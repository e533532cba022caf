/*
 * cart_ref.c - Cartesian reference -> joint reference (IK, J^-1, Jdot).
 * Contract: cart_ref.h.
 */
#include "admittance/cart_ref.h"

/* round(n * 2^16 / den) for den > 0, saturated to q16 (counted): the quotient and the
 * remainder are scaled separately so nothing overflows (|n| < 2^62, den < 2^62). */
static q16_t div_q32_to_q16(int64_t n, int64_t den, int *clipped, fix_sat_t *sat)
{
    const uint64_t m = n < 0 ? (uint64_t)0 - (uint64_t)n : (uint64_t)n;
    const uint64_t d = (uint64_t)den;
    const uint64_t q = m / d, r = m % d;              /* r < d < 2^62 */
    /* r * 2^16 may not fit: scale r and d down together until it does (d >= 2^20 here,
     * so the rounding this costs is below 2^-4 LSB) */
    uint64_t rs = r, ds = d;
    while (rs >= ((uint64_t)1 << 47)) {
        rs >>= 1;
        ds >>= 1;
    }
    const uint64_t frac = ((rs << 16) + ds / 2) / ds; /* <= 2^16 */
    if (q >= ((uint64_t)1 << 31)) {
        *clipped = 1;
        return q16_sat_from_q32_16(n < 0 ? INT64_MIN / 2 : INT64_MAX / 2, sat);
    }
    const int64_t v = (int64_t)((q << 16) + frac);
    const q16_t out = q16_sat_from_q32_16(n < 0 ? -v : v, sat);
    if (out == Q16_MAX || out == Q16_MIN) {
        *clipped = 1;
    }
    return out;
}

/* Solve [a b; c d] x = r in closed form: x = adj(J) r / det, numerators and det exact in
 * int64 Q32 (J entries < 2^19 for links <= 8 m, r < 2^31: products < 2^50), one rounding
 * per component (<= 0.5 LSB plus 2^-4 LSB). */
static void solve2(const q16_t j[4], int64_t det, const q16_t r[2], q16_t x[2], int *clipped,
                   fix_sat_t *sat)
{
    const int64_t n0 = (int64_t)j[3] * r[0] - (int64_t)j[1] * r[1];
    const int64_t n1 = (int64_t)j[0] * r[1] - (int64_t)j[2] * r[0];
    const int64_t s = det < 0 ? -1 : 1;
    x[0] = div_q32_to_q16(s * n0, s * det, clipped, sat);
    x[1] = div_q32_to_q16(s * n1, s * det, clipped, sat);
}

fix_err_t cart_ref_to_joint(const arm_params_t *p, int elbow_sign, const q16_t x[2],
                            const q16_t x_dot[2], const q16_t x_ddot[2], arm_ref_t *ref,
                            fix_sat_t *sat)
{
    q16_t th[ARM_DOF];
    if (arm_ik(p, x, elbow_sign, th, sat) != FIX_OK) {
        return FIX_EDOMAIN;
    }
    q16_t jac[4], sc[4], thd[ARM_DOF], thdd[ARM_DOF];
    arm_jacobian_sc(p, th, jac, sc, sat);
    const int64_t det = (int64_t)jac[0] * jac[3] - (int64_t)jac[1] * jac[2];   /* Q32 m^2 */
    const int64_t det_min = (int64_t)CART_REF_DET_MIN << Q16_FRAC_BITS;
    if (det < det_min && det > -det_min) {
        return FIX_ESINGULAR;
    }
    int clipped = 0;
    solve2(jac, det, x_dot, thd, &clipped, sat);
    /* Jdot theta_dot, from the Jacobian's sines and cosines (the q16_sadd of theta1 + theta3
     * there counts a saturation once; it was computed, and counted, twice before) */
    const q16_t s1 = sc[0], c1 = sc[1], s13 = sc[2], c13 = sc[3];
    (void)q16_sadd(th[0], th[1], sat);
    const q16_t w1 = thd[0], w13 = q16_sadd(thd[0], thd[1], sat);
    const q16_t a1 = q16_smul(p->l1, q16_smul(w1, w1, sat), sat);     /* l1 w1^2, m/s^2 */
    const q16_t a2 = q16_smul(p->l2, q16_smul(w13, w13, sat), sat);   /* l2 w13^2 */
    const q16_t jdx = q16_sneg(q16_smac2(a1, c1, a2, c13, sat), sat);
    const q16_t jdy = q16_sneg(q16_smac2(a1, s1, a2, s13, sat), sat);
    const q16_t rhs[2] = { q16_ssub(x_ddot[0], jdx, sat), q16_ssub(x_ddot[1], jdy, sat) };
    solve2(jac, det, rhs, thdd, &clipped, sat);
    for (int i = 0; i < ARM_DOF; i++) {
        ref->theta[i] = th[i];
        ref->theta_dot[i] = thd[i];
        ref->theta_ddot[i] = thdd[i];
    }
    return clipped ? FIX_ESAT : FIX_OK;
}
