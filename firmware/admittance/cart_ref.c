/*
 * cart_ref.c - Cartesian reference -> joint reference (IK, J^-1, Jdot).
 * Contract: cart_ref.h.
 */
#include "admittance/cart_ref.h"

fix_err_t cart_ref_to_joint(const arm_params_t *p, int elbow_sign, const q16_t x[2],
                            const q16_t x_dot[2], const q16_t x_ddot[2], arm_ref_t *ref,
                            fix_sat_t *sat)
{
    q16_t th[ARM_DOF];
    if (arm_ik(p, x, elbow_sign, th, sat) != FIX_OK) {
        return FIX_EDOMAIN;
    }
    const q16_t det = arm_jacobian_det(p, th, sat);
    if (det < CART_REF_DET_MIN && det > -CART_REF_DET_MIN) {
        return FIX_ESINGULAR;
    }
    q16_t jac[4], thd[ARM_DOF], thdd[ARM_DOF];
    arm_jacobian(p, th, jac, sat);
    fix_err_t e1 = q16_mat_solve(jac, x_dot, thd, 2, 1, sat);
    if (e1 == FIX_ESINGULAR) {
        return FIX_ESINGULAR;
    }
    /* Jdot theta_dot */
    q16_t s1, c1, s13, c13;
    q16_sincos(th[0], &s1, &c1);
    q16_sincos(q16_sadd(th[0], th[1], sat), &s13, &c13);
    const q16_t w1 = thd[0], w13 = q16_sadd(thd[0], thd[1], sat);
    const q16_t a1 = q16_smul(p->l1, q16_smul(w1, w1, sat), sat);     /* l1 w1^2, m/s^2 */
    const q16_t a2 = q16_smul(p->l2, q16_smul(w13, w13, sat), sat);   /* l2 w13^2 */
    const q16_t jdx = q16_sneg(q16_smac2(a1, c1, a2, c13, sat), sat);
    const q16_t jdy = q16_sneg(q16_smac2(a1, s1, a2, s13, sat), sat);
    const q16_t rhs[2] = { q16_ssub(x_ddot[0], jdx, sat), q16_ssub(x_ddot[1], jdy, sat) };
    fix_err_t e2 = q16_mat_solve(jac, rhs, thdd, 2, 1, sat);
    if (e2 == FIX_ESINGULAR) {
        return FIX_ESINGULAR;
    }
    for (int i = 0; i < ARM_DOF; i++) {
        ref->theta[i] = th[i];
        ref->theta_dot[i] = thd[i];
        ref->theta_ddot[i] = thdd[i];
    }
    return (e1 == FIX_ESAT || e2 == FIX_ESAT) ? FIX_ESAT : FIX_OK;
}
