/*
 * cart_ref.h - a Cartesian end-point reference mapped to the joint reference
 * that eq. (29) tracks (Kazerooni et al. 1990, Fig. 7 and Fig. 8: r(t) is
 * "transformed into joint space prior to execution"):
 *
 *     theta_d       = IK(x)                              (elbow branch fixed)
 *     theta_dot_d   = J(theta_d)^-1 x_dot
 *     theta_ddot_d  = J(theta_d)^-1 (x_ddot - Jdot(theta_d, theta_dot_d) theta_dot_d)
 *
 * with Jdot theta_dot = -(l1 c1 w1^2 + l2 c13 w13^2, l1 s1 w1^2 + l2 s13 w13^2),
 * w1 = theta_dot1, w13 = theta_dot1 + theta_dot3. The paper differentiates
 * numerically; the analytic rates avoid differencing a quantised angle
 * (1 LSB / 1 ms = 0.015 rad/s of noise per LSB).
 * All values Q15.16: x (m), x_dot (m/s), x_ddot (m/s^2). The 2x2 solves are closed
 * form, adj(J) r / det with the numerators and det J exact in int64 Q32 and one rounding
 * per component (<= 0.56 LSB given the q16 J): a tick pays ~0.1 us for them where the
 * general q16_mat_solve (pivoting, Q31.32, refinement) cost 1.4 us each on the host.
 */
#ifndef HC_CART_REF_H
#define HC_CART_REF_H

#include "arm/arm.h"

/* |det J| below this (m^2; det formed from the q16 Jacobian at IK(x)) is refused as too
 * close to the stretched or folded singularity (0.01 m^2: |sin theta3| < 0.044 with the
 * default links). */
#define CART_REF_DET_MIN Q16_RATIO(1, 100)

/* FIX_EDOMAIN if x is out of reach, FIX_ESINGULAR if |det J| < CART_REF_DET_MIN
 * (ref unaltered in both cases); FIX_ESAT if a rate left the q16 range
 * (clipped, counted, ref written). */
fix_err_t cart_ref_to_joint(const arm_params_t *p, int elbow_sign, const q16_t x[2],
                            const q16_t x_dot[2], const q16_t x_ddot[2], arm_ref_t *ref,
                            fix_sat_t *sat);

#endif
