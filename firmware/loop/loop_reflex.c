/*
 * loop_reflex.c - the field mode's collision reflex (docs/contact_sensing.md): what the tick
 * does in the first milliseconds of a contact, before the equipotential following takes over.
 *
 * A link that runs into an obstacle at speed v with the effective mass m on a contact of
 * stiffness k peaks at about v sqrt(k m) when nothing reacts (~135 N for 0.35 m/s, 5e4 N/m,
 * 3 kg): the leash and Kp keep pushing the reference into it. Every period of delay counts:
 * the peak comes ~10 ms after the first touch. So, on the tick that first sees
 * |tau^| > contact_on (the unfiltered estimate, not the 20 ms low-pass F):
 *   1. the reference stops where the arm is: theta_d = theta, theta_dot_d = theta_ddot_d = 0,
 *      v_cmd = 0 (nothing more is fed into the obstacle: Kp's push is gone);
 *   2. the torque stops the whole arm: tau = M^(theta) theta_ddot_s + K_R tau^ with
 *      theta_ddot_s = -theta_dot / T_R (T_R = reflex_stop_us), every joint decelerated at the
 *      same rate, so the arm's motion, and the contact point's with it, shrinks along its own
 *      direction; if a joint's torque would pass tau_max the whole vector is scaled down (its
 *      direction kept, the largest joint at its limit): the quickest straight stop the motors
 *      give. It needs no estimate of the contact normal, which the first tick's tau^ (a few
 *      N m through the observer's lag) gives poorly. T_R >= 2 periods: with the one period of
 *      command delay the stop's discrete loop z^2 - z + P/T_R = 0 is damped for P/T_R < 1;
 *      K_R tau^ pushes along the force the obstacle exerts (a torque reflex in the sense of
 *      Haddadin, De Luca & Albu-Schaeffer 2017, sec. VI; 0 by default: it pushes the link off);
 *   3. it ends when the arm no longer moves into the obstacle (theta_dot . tau^ >= 0, after
 *      reflex_min_us at least) or after reflex_max_us; the reference restarts at the measured
 *      configuration and the following of loop_field.c resumes;
 *   4. at its end the mean of tau^ over the reflex, if its norm is at least contact_on, marks
 *      the cell on its -tau^ side as an obstacle (hnav_learn, as a dwell does in loop_field.c
 *      step 10): an impact is as certain a contact as a dwell, and a reflex backs the link off
 *      before it has stayed learn_us in one cell (docs/contact_sensing.md section 3).
 * The tick's mode is CONTACT throughout. Counted in reflexes.
 */
#include "loop/loop_modes.h"

void reflex_begin(loop_t *l)
{
    l->reflex = 1;
    l->reflex_us = 0;
    l->reflex_tau_sum[0] = l->reflex_tau_sum[1] = 0;
    l->reflexes = l->reflexes == UINT32_MAX ? UINT32_MAX : l->reflexes + 1;
}

int reflex_tick(loop_t *l, q16_t tau[ARM_DOF])
{
    const loop_config_t *c = &l->cfg;
    field_start(l);   /* theta_d = theta, at rest (step 1; loop_field.c) */
    /* the arm's motion along the sensed force: >= 0 means it moves away from the obstacle */
    const int64_t along = (int64_t)l->theta_dot[0] * l->tau_hat[0] +
                          (int64_t)l->theta_dot[1] * l->tau_hat[1];
    l->reflex_us += c->period_us;
    l->reflex_tau_sum[0] += l->tau_hat[0];
    l->reflex_tau_sum[1] += l->tau_hat[1];
    if ((l->reflex_us >= c->reflex_min_us && along >= 0) || l->reflex_us >= c->reflex_max_us) {
        l->reflex = 0;
        /* step 4 */
        const int64_t ticks = l->reflex_us / c->period_us;
        const q16_t mean[2] = { (q16_t)(l->reflex_tau_sum[0] / ticks), (q16_t)(l->reflex_tau_sum[1] / ticks) };
        if (acc_norm2(mean) >= c->contact_on) {
            (void)hnav_learn(&l->nav, l->theta, mean, &l->sat);
        }
        return 0;
    }
    /* step 2: theta_ddot_s = -theta_dot / T_R (rad/s^2), tau = M^ theta_ddot_s + K_R tau^ */
    q16_t m[4], cor[ARM_DOF];   /* M from the model's precomputed terms (C unused) */
    arm_inertia_coriolis(&l->arm_model, l->theta, l->theta_dot, m, cor, &l->sat);
    q16_t acc[ARM_DOF];
    for (int i = 0; i < ARM_DOF; i++) {
        acc[i] = q16_sat_from_q32_16(-((int64_t)l->theta_dot[i] * 1000000) / c->reflex_stop_us, &l->sat);
    }
    int64_t worst = Q16_ONE;   /* Q16: the largest |tau_i| / tau_max_i, at least 1 */
    for (int i = 0; i < ARM_DOF; i++) {
        const q16_t inertial = q16_sadd(q16_smul(m[2 * i], acc[0], &l->sat),
                                        q16_smul(m[2 * i + 1], acc[1], &l->sat), &l->sat);
        tau[i] = q16_sadd(inertial, q16_smul(c->reflex_gain, l->tau_hat[i], &l->sat), &l->sat);
        const int64_t mag = tau[i] < 0 ? -(int64_t)tau[i] : tau[i];
        const int64_t ratio = (mag * Q16_ONE + c->gains.tau_max[i] - 1) / c->gains.tau_max[i];   /* up */
        worst = ratio > worst ? ratio : worst;
    }
    for (int i = 0; i < ARM_DOF; i++) {
        /* the direction kept; loop_step's clamp then counts nothing for this torque */
        tau[i] = (q16_t)((int64_t)tau[i] * Q16_ONE / worst);
    }
    return 1;
}
