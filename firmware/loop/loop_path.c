/*
 * loop_path.c - the path mode's reference law (loop.c's tick rules, "Path mode"):
 * the end-point path through the compliance compensator, cart_ref, the
 * tracking check and eq. (29); modes CONTACT / TRACKING / AT_GOAL.
 */
#include "admittance/cart_ref.h"
#include "loop/loop_check.h"
#include "loop/loop_modes.h"

/* Path mode: r(t) through the compensator, cart_ref, tracking check, eq. (29). */
void path_track(loop_t *l, q16_t tau[ARM_DOF])
{
    const loop_config_t *c = &l->cfg;
    arm_ref_t cart, ref;
    int moving = traj_eval(&c->path, l->traj_t_us, &cart, &l->sat);
    l->traj_t_us += c->period_us;
    q16_t off[2];
    comp_step(&l->comp, l->wrench, off, &l->sat);
    const q16_t e[2] = { q16_sadd(cart.theta[0], off[0], &l->sat),
                         q16_sadd(cart.theta[1], off[1], &l->sat) };
    l->x_path[0] = cart.theta[0];
    l->x_path[1] = cart.theta[1];
    l->x_cmd[0] = e[0];
    l->x_cmd[1] = e[1];
    fix_err_t err = cart_ref_to_joint(&c->arm, c->elbow, e, cart.theta_dot, cart.theta_ddot, &ref,
                                      &l->sat);
    if (err == FIX_EDOMAIN || err == FIX_ESINGULAR) {
        fmt_t f;
        if (stop_begin(l, LOOP_STOP_TRACKING_ERROR, &f)) {
            fmt_str(&f, err == FIX_EDOMAIN ? "reference out of reach at (" :
                        "reference too close to a singular J at (");
            fmt_q16(&f, e[0]);
            fmt_str(&f, ", ");
            fmt_q16(&f, e[1]);
            fmt_str(&f, ") m");
        }
        return;
    }
    /* theta1 from the IK is in (-pi, pi]: keep it continuous with the previous reference
     * (the offset can only come from H(f) pushing e across the wrap: init refused paths
     * that cross it) */
    const q16_t jump = q16_ssub(ref.theta[0], l->ref.theta[0], &l->sat);
    if (jump > Q16_PI) {
        ref.theta[0] = q16_ssub(ref.theta[0], Q16_TWO_PI, &l->sat);
    } else if (jump < -Q16_PI) {
        ref.theta[0] = q16_sadd(ref.theta[0], Q16_TWO_PI, &l->sat);
    }
    l->ref = ref;
    int near;
    if (!check_tracking(l, &near)) {
        return;
    }
    arm_torque_eq29_m(&l->arm_model, &c->gains, &ref, l->theta, l->theta_dot, tau, &l->torque_clamps, &l->sat);
    if (l->comp.contact) {
        l->mode = LOOP_MODE_CONTACT;
    } else if (l->mode == LOOP_MODE_CONTACT) {
        l->mode = LOOP_MODE_TRACKING;
    }
    if (!moving && near && l->mode == LOOP_MODE_TRACKING) {
        l->mode = LOOP_MODE_AT_GOAL;
    }
}
