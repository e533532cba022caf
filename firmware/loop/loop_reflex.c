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
 *   2. the torque is the damping of eq. (29) about the arm at rest plus K_R times the sensed
 *      external torque, tau = -Kv theta_dot + K_R tau^ (clamped to tau_max): the motors push
 *      along the force the obstacle exerts, the arm's approach is braked by K_R + 1 times what
 *      the contact alone would do (a torque reflex in the sense of Haddadin, De Luca &
 *      Albu-Schaeffer 2017, sec. VI);
 *   3. it ends when the arm no longer moves into the obstacle (theta_dot . tau^ >= 0, after
 *      reflex_min_us at least) or after reflex_max_us; the reference restarts at the measured
 *      configuration and the following of loop_field.c resumes.
 * The tick's mode is CONTACT throughout. Counted in reflexes.
 */
#include "loop/loop_modes.h"

void reflex_begin(loop_t *l)
{
    l->reflex = 1;
    l->reflex_us = 0;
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
    if ((l->reflex_us >= c->reflex_min_us && along >= 0) || l->reflex_us >= c->reflex_max_us) {
        l->reflex = 0;
        return 0;
    }
    for (int i = 0; i < ARM_DOF; i++) {
        const q16_t damp = q16_sneg(q16_smul(c->gains.kv[i], l->theta_dot[i], &l->sat), &l->sat);
        /* clamped to tau_max, and counted, with every tick's torque in loop_step */
        tau[i] = q16_sadd(damp, q16_smul(c->reflex_gain, l->tau_hat[i], &l->sat), &l->sat);
    }
    return 1;
}
