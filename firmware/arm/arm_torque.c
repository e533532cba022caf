/*
 * arm_torque.c - the feedforward torque law of eq. (29) (Kazerooni, Waibel &
 * Kim 1990, section 5). The stability bound of eq. (39) (declared in arm.h:
 * arm_eq39_sigma_min_um_per_n, arm_sigma_min_jkj) lives in arm_bound.c, next
 * to sigma_max and the bound along a path (arm_bound.h).
 *
 * Scaling and overflow.
 * eq. (29): per joint one q16_sdot of length 5 (int64 accumulation of the Q32
 *   products Kp e, Kv e_dot, M_i0 a0, M_i1 a1, C_i * 1; one rounding; the sum
 *   saturates to the q16 range and is counted in *sat), then the clamp to
 *   +-tau_max (counted in *clamps). Error vs exact arithmetic on the same q16
 *   inputs: <= 0.5 LSB + the M and C errors weighted by theta_ddot_d.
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
    arm_model_t mdl;
    arm_model_init(p, &mdl);
    arm_torque_eq29_m(&mdl, g, ref, theta, theta_dot, tau, clamps, sat);
}

void arm_torque_eq29_m(const arm_model_t *mdl, const arm_gains_t *g, const arm_ref_t *ref,
                       const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                       q16_t tau[ARM_DOF], uint32_t *clamps, fix_sat_t *sat)
{
    q16_t m[4], c[ARM_DOF];
    int i;
    arm_inertia_coriolis(mdl, ref->theta, ref->theta_dot, m, c, sat);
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
