/*
 * arm_observer.h - the generalised-momentum observer of the external joint torques
 * (De Luca & Mattone, ICRA 2003 and 2005; Haddadin, De Luca & Albu-Schaeffer, IEEE T-RO 2017,
 * sec. IV): the firmware's own estimate of what the environment does to the arm, from the
 * joint angles, rates and motor torques a real arm measures, on the firmware's model M^, C^.
 *
 * With p = M(theta) theta_dot the generalised momentum, the arm's dynamics
 *     M theta_ddot + c(theta, theta_dot) = tau_m + tau_ext      (horizontal: no gravity)
 * give p_dot = tau_m + n(theta, theta_dot) + tau_ext with n = M_dot theta_dot - c. For this
 * planar 2R arm (arm.h: M11 = m11c + 2 h cos theta3, M12 = m22 + h cos theta3, M22 = m22,
 * h = m2 l1 lc2) n has a closed form:
 *     n = [0, -h sin(theta3) theta1_dot (theta1_dot + theta3_dot)]            (N m)
 * The observer (the residual r, N m):
 *     r(t) = K_O ( p(t) - p(0) - integral_0^t (tau_m + n + r) ds )
 * so that r_dot = K_O (tau_ext - r): r is tau_ext through a first-order lag of time constant
 * 1/K_O, per joint and decoupled, without the joint accelerations (no differentiation of the
 * rates) and without inverting M. Discretely (this file), per state with its time step dt:
 *     p^_k = p^_(k-1) + dt (tau_m,k + (n_k + n_(k-1)) / 2 + r_(k-1)),   r_k = K_O (p_k - p^_k)
 * (tau_m,k the torque held over the period that ends with state k, as the drives report it;
 * n by the trapezoid, its period mean to O(dt^2))
 * whose error obeys r_k = (1 - K_O dt) r_(k-1) + K_O dt tau_ext: exact first order for a
 * constant tau_ext, monotone for K_O dt <= 1 (required: a longer gap between two states
 * restarts the observer, counted in restarts).
 *
 * What r holds besides tau_ext: every difference between the plant and the model (inertia
 * errors times the accelerations, a tool the model lacks), friction (the model has none:
 * a bearing's Coulomb torque shows as -sign(theta_dot) times it), the current sensors' offset
 * and noise, the rates' sensing lag. loop_contact.c's threshold covers these (docs/contact_sensing.md).
 *
 * Fixed point: p and p^ in int64 Q32 N m s (the momentum from the Q1.30 cosine: arm_observer.c),
 * r q16 N m, saturating at the q16 range (counted).
 * Storage: caller-owned, no allocation.
 */
#ifndef HC_ARM_OBSERVER_H
#define HC_ARM_OBSERVER_H

#include <stdint.h>

#include "arm/arm.h"
#include "fixed/fixed.h"

#define ARM_OBSERVER_GAIN_MIN 1        /* 1/s */
#define ARM_OBSERVER_GAIN_MAX 100000   /* 1/s (with K_O period <= 1 also required) */

typedef struct {
    int32_t gain;                 /* 1/s: K_O */
    int     have;                 /* 0 before the first state (and after a restart) */
    int64_t p_hat[ARM_DOF];       /* Q32 N m s: p^ */
    q16_t   r[ARM_DOF];           /* N m: the residual, the estimate of tau_ext */
    q16_t   n1;                   /* N m: n[1] of the last state (n[0] = 0) */
    uint32_t restarts;            /* gaps with K_O dt > 1 (and dt <= 0) that restarted it */
    /* the drives' current loop (arm_observer_set_current_lag): the torque a current sensor
     * reports at a state is the loop's output at that instant, not its mean over the period */
    int64_t lag_e;                /* Q30: e^(-P / T_c), 0 = no lag model */
    int64_t lag_gamma;            /* Q30: (T_c / P)(1 - e^(-P / T_c)) */
    q16_t   tau_prev[ARM_DOF];    /* N m: the torque reported with the previous state */
} arm_observer_t;

/* K_O in [ARM_OBSERVER_GAIN_MIN, ARM_OBSERVER_GAIN_MAX] 1/s with K_O period_us <= 1e6 (else
 * FIX_EDOMAIN, o untouched). r = 0 until the first state. */
fix_err_t arm_observer_init(arm_observer_t *o, int32_t gain_per_s, int32_t period_us);
/* The drives' current loop as a first-order lag of T_c = lag_us (their specification; 0 = none)
 * with the command held over each period of period_us: the torque that moved the arm over the
 * period is the lag's mean, not the value y_k the sensor reports at its end. With y_(k-1) and
 * y_k the command u of the period follows, u = (y_k - e y_(k-1)) / (1 - e), and its mean is
 * u - gamma (u - y_(k-1)) (e = e^(-P/T_c), gamma = (T_c/P)(1 - e); sim_lag.h's exact mean).
 * Without this every change of the command by d between two periods leaves about 0.29 d of
 * momentum error at T_c = 0.3 ms and 1 kHz, which r reports as a contact torque.
 * FIX_EDOMAIN (o unchanged) if lag_us < 0 or P / T_c beyond fix_exp_neg_ratio_q30's domain. */
fix_err_t arm_observer_set_current_lag(arm_observer_t *o, int32_t lag_us, int32_t period_us);
/* Forget the history: the next state starts it again with r = 0. */
void arm_observer_restart(arm_observer_t *o);
/* One state: theta (rad), theta_dot (rad/s), the measured motor torques tau_m (N m) and the
 * time since the previous state dt_us (ignored on the first). Updates and returns o->r. */
const q16_t *arm_observer_step(arm_observer_t *o, const arm_model_t *mdl, const q16_t theta[ARM_DOF],
                               const q16_t theta_dot[ARM_DOF], const q16_t tau_m[ARM_DOF],
                               int64_t dt_us, fix_sat_t *sat);

#endif
