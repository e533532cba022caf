/*
 * arm.h - the Minnesota direct-drive arm, joints 1 and 3 (joint 2 locked),
 * moving in the horizontal plane (Kazerooni, Waibel & Kim 1990, sections 5-7).
 *
 * Model: planar serial two-link arm. theta[0] = theta1, the absolute angle of
 * link 1 from the world x axis; theta[1] = theta3, the angle of link 2 relative
 * to link 1 (rad). End point p = (l1 c1 + l2 c13, l1 s1 + l2 s13) in metres.
 * The arm is statically balanced and moves in a horizontal plane: no gravity term.
 *
 * Numbers (defaults, documented with rationale in docs/arm.md) live in
 * arm_params_default(); the simulator uses the same physical values.
 * All quantities q16_t (Q15.16) unless stated.
 */
#ifndef HC_ARM_H
#define HC_ARM_H

#include "fixed/fixed.h"

#define ARM_DOF 2

typedef struct {
    q16_t l1, l2;        /* m: link lengths (joint 1 -> joint 3, joint 3 -> end point) */
    q16_t m1, m2;        /* kg: link masses (m2 includes sensor + wrist) */
    q16_t lc1, lc2;      /* m: centre-of-mass distance from the proximal joint */
    q16_t i1, i2;        /* kg*m^2: link inertia about its COM, vertical axis (rotor inertias included, see docs/arm.md) */
} arm_params_t;

typedef struct {
    q16_t kp[ARM_DOF];      /* N*m/rad: position gains, diagonal Kp of eq. (29) */
    q16_t kv[ARM_DOF];      /* N*m*s/rad: velocity gains, diagonal Kv */
    q16_t tau_max[ARM_DOF]; /* N*m: torque limit, |tau| <= tau_max always */
} arm_gains_t;

void arm_params_default(arm_params_t *p);
void arm_gains_default(arm_gains_t *g);

/* Forward kinematics: end point (m). */
void arm_fk(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t xy[2], fix_sat_t *sat);
/* Jacobian dp/dtheta, row-major 2x2 (m/rad). */
void arm_jacobian(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t jac[4], fix_sat_t *sat);
/* The same Jacobian, and the sines and cosines it was built from (dimensionless, q16):
 * sc = { sin theta1, cos theta1, sin(theta1 + theta3), cos(theta1 + theta3) }, for callers
 * that need them too (one q16_sincos each instead of two). */
void arm_jacobian_sc(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t jac[4], q16_t sc[4],
                     fix_sat_t *sat);
/* det J (m^2/rad^2) = l1 l2 sin(theta3). */
q16_t arm_jacobian_det(const arm_params_t *p, const q16_t theta[ARM_DOF], fix_sat_t *sat);
/* Inverse kinematics: elbow_sign selects the sign of theta3 (+1: theta3 in
 * [0, pi], -1: theta3 in [-pi, 0]). theta1 in (-pi, pi]. FIX_EDOMAIN if xy is out
 * of reach (|p| > l1 + l2 or |p| < |l1 - l2|, tested exactly on the q16 values),
 * if elbow_sign is not +-1, or if the links are not 0 < l1, l2 with
 * l1 + l2 <= ARM_IK_MAX_REACH; theta unaltered then. On the reach boundary
 * theta3 = 0 (or pi). */
#define ARM_IK_MAX_REACH Q16_INT(8)   /* m */
fix_err_t arm_ik(const arm_params_t *p, const q16_t xy[2], int elbow_sign, q16_t theta[ARM_DOF], fix_sat_t *sat);

/* Model inertia matrix M(theta), row-major 2x2, kg*m^2. */
void arm_inertia(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t m[4], fix_sat_t *sat);
/* Coriolis/centrifugal vector C(theta, theta_dot), N*m. */
void arm_coriolis(const arm_params_t *p, const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                  q16_t c[ARM_DOF], fix_sat_t *sat);
/* The configuration-only terms of M and C, computed once (arm_model_init) instead of in
 * every tick: products of the parameters, q16 kg m^2. sat_count: how many of the
 * saturating operations that form them clip (0 for any physical arm); arm_inertia_coriolis
 * adds it to the caller's count on every call, so the counts equal those of the per-call
 * computation it replaces. */
typedef struct {
    q16_t    h;          /* kg m^2: m2 l1 lc2, the coupling coefficient */
    q16_t    m22;        /* kg m^2: i2 + m2 lc2^2 */
    q16_t    m11c;       /* kg m^2: i1 + m22 + m1 lc1^2 + m2 l1^2 */
    uint32_t sat_count;  /* clips per call of the above (counted) */
} arm_model_t;
void arm_model_init(const arm_params_t *p, arm_model_t *mdl);
/* M and C (the same values and saturation counts as arm_inertia then arm_coriolis) from
 * the model and one q16_sincos of theta3. */
void arm_inertia_coriolis(const arm_model_t *mdl, const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                          q16_t m[4], q16_t c[ARM_DOF], fix_sat_t *sat);

/* Reference for one tick. */
typedef struct {
    q16_t theta[ARM_DOF];     /* rad */
    q16_t theta_dot[ARM_DOF]; /* rad/s */
    q16_t theta_ddot[ARM_DOF];/* rad/s^2 */
} arm_ref_t;

/* Feedforward torque controller, eq. (29):
 *   tau = Kp(theta_d - theta) + Kv(theta_dot_d - theta_dot) + M^(theta_d) theta_ddot_d + C^(theta_d, theta_dot_d)
 * clamped to +-tau_max (each clamp counted in *clamps if not NULL). */
void arm_torque_eq29(const arm_params_t *p, const arm_gains_t *g, const arm_ref_t *ref,
                     const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                     q16_t tau[ARM_DOF], uint32_t *clamps, fix_sat_t *sat);
/* The same with the model's configuration-only terms precomputed (arm_model_init of p). */
void arm_torque_eq29_m(const arm_model_t *mdl, const arm_gains_t *g, const arm_ref_t *ref,
                       const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                       q16_t tau[ARM_DOF], uint32_t *clamps, fix_sat_t *sat);

/* Stability bound of eq. (39) at one configuration: sigma_min(J Kp^-1 J^T), m/N.
 * (Implemented in arm_bound.c; sigma_max and the bound along a path: arm_bound.h.)
 * Coarse: the bound is ~1e-4..5e-4 m/N = 7..33 LSB, so this q16 value has up to
 * 0.5 LSB (~2..7 %) rounding error. Same computation as
 * arm_eq39_sigma_min_um_per_n(), rounded once to q16 m/N (cannot saturate: the
 * internal value is < 1 m/N); 0 on FIX_EDOMAIN. Prefer the micro-m/N variant. */
q16_t arm_sigma_min_jkj(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF], fix_sat_t *sat);

/* Eq. (39) bound at one configuration, sigma_min(J Kp^-1 J^T), in MICRO-metres
 * per newton as q16 (Q15.16 um/N: 4e-4 m/N = 400.0; range up to 0.0327 m/N).
 * J Kp^-1 J^T is formed in int64 Q30 m/N (resolution 9.3e-10 m/N) from the q16
 * Jacobian, its smallest eigenvalue (it is symmetric positive semi-definite, so
 * eigenvalue = singular value) as det / lambda_max with an integer sqrt. The
 * error comes from the q16 Jacobian (<= 1 LSB per entry) and grows near the
 * singularity: relative error <= 1e-3 for |sin theta3| >= 0.2 and <= 1e-2 for
 * |sin theta3| >= 0.05 with the default arm (tested; 3.3e-4 and 2.7e-3 seen).
 * FIX_EDOMAIN if a Kp entry is <= 0, a Jacobian entry is >= 256 m/rad or an
 * entry of J Kp^-1 J^T is >= 1 m/N (Kp far too small); FIX_ESAT (counted, out = Q16_MAX) if the bound exceeds
 * the range. *out unaltered on FIX_EDOMAIN. */
fix_err_t arm_eq39_sigma_min_um_per_n(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                                      q16_t *out, fix_sat_t *sat);

#endif
