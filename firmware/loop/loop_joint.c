/*
 * loop_joint.c - the joint mode's reference law (loop.c's tick rules): the
 * trajectory in joint space, the tracking check and eq. (29); and rule 9's
 * re-plan from the measured theta.
 */
#include "loop/loop_check.h"
#include "loop/loop_modes.h"

/* Reference, tracking check and eq. (29) for TRACKING / AT_GOAL. */
void joint_track(loop_t *l, q16_t tau[ARM_DOF])
{
    const loop_config_t *c = &l->cfg;
    arm_ref_t ref;
    int moving = traj_eval(&l->traj, l->traj_t_us, &ref, &l->sat);
    l->traj_t_us += c->period_us;
    l->ref = ref;
    arm_fk(&c->arm, ref.theta, l->x_cmd, &l->sat);
    l->x_path[0] = l->x_cmd[0];
    l->x_path[1] = l->x_cmd[1];
    int near;
    if (!check_tracking(l, &near)) {
        return;
    }
    arm_torque_eq29_m(&l->arm_model, &c->gains, &ref, l->theta, l->theta_dot, tau, &l->torque_clamps, &l->sat);
    if (!moving && near && l->mode == LOOP_MODE_TRACKING) {
        l->mode = LOOP_MODE_AT_GOAL;
    }
}

/* Joint mode, rule 9: the rest of the trajectory from the measured theta. 1 on success. */
int joint_replan(loop_t *l)
{
    const traj_t *t = &l->traj;
    traj_waypoint_t wp[TRAJ_MAX_WAYPOINTS];
    const int64_t now_q16 = l->traj_t_us * 65536 / 1000000;   /* s, Q16 */
    int64_t cum = 0;
    int k0 = t->n;
    for (int k = 1; k < t->n; k++) {
        cum += t->wp[k].duration;
        if (cum > now_q16) {
            k0 = k;
            break;
        }
    }
    int n = 0;
    wp[n].theta[0] = l->theta[0];
    wp[n].theta[1] = l->theta[1];
    wp[n].duration = Q16_ONE;
    n++;
    if (k0 >= t->n) {                       /* finished: back to the final point */
        wp[n] = t->wp[t->n - 1];
        wp[n].duration = (t->n > 1 && t->wp[t->n - 1].duration > Q16_ONE) ? t->wp[t->n - 1].duration
                                                                          : Q16_ONE;
        n++;
    } else {
        for (int k = k0; k < t->n; k++) {
            wp[n++] = t->wp[k];
        }
    }
    traj_t nt;
    if (traj_init(&nt, wp, n) != FIX_OK) {
        return 0;
    }
    l->traj = nt;
    l->traj_t_us = 0;
    return 1;
}
