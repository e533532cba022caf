/*
 * loop_recovery.c - rule 9 of loop.c's tick rules: a SAFE_STOP for
 * STATE_TIMEOUT or STATE_INVALID ends after recover_states consecutive
 * accepted states; the reference restarts at the measured theta (joint mode:
 * joint_replan; field mode: field_start).
 */
#include "loop/loop_modes.h"

static q16_t max_abs_diff(const q16_t a[ARM_DOF], const q16_t b[ARM_DOF], fix_sat_t *sat)
{
    q16_t m = 0;
    for (int i = 0; i < ARM_DOF; i++) {
        const q16_t e = q16_sabs(q16_ssub(a[i], b[i], sat), sat);
        m = e > m ? e : m;
    }
    return m;
}

/* Rule 9 after an accepted state (l->theta is its theta; in_sequence: its seq was the
 * previous accepted seq + 1). */
void recovery_update(loop_t *l, int in_sequence)
{
    const loop_config_t *c = &l->cfg;
    if (l->mode != LOOP_MODE_SAFE_STOP || c->recover_states <= 0 || c->path_mode ||
        (l->stop_reason != LOOP_STOP_STATE_TIMEOUT && l->stop_reason != LOOP_STOP_STATE_INVALID)) {
        l->good_run = 0;
        return;
    }
    l->good_run = (in_sequence && l->good_run < INT32_MAX) ? l->good_run + 1 : 1;
    if (l->good_run < c->recover_states) {
        return;
    }
    if (c->field_mode) {
        q16_t old[ARM_DOF];
        for (int i = 0; i < ARM_DOF; i++) {
            old[i] = (q16_t)(l->theta_ref_q32[i] / 65536);
        }
        l->ref_jump_avoided = max_abs_diff(old, l->theta, &l->sat);
        field_start(l);
    } else {
        arm_ref_t old;
        traj_eval(&l->traj, l->traj_t_us, &old, &l->sat);
        l->ref_jump_avoided = max_abs_diff(old.theta, l->theta, &l->sat);
        if (!joint_replan(l)) {
            return;                          /* stays stopped */
        }
    }
    l->mode = LOOP_MODE_TRACKING;
    l->stop_reason = LOOP_STOP_NONE;
    l->detail[0] = '\0';
    l->good_run = 0;
    l->recoveries = l->recoveries < INT32_MAX ? l->recoveries + 1 : INT32_MAX;
}
