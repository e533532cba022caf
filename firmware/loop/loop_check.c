/*
 * loop_check.c - the SAFE_STOP entry and the tracking check that the tick and
 * every mode's reference law (joint, path, field) use (loop_check.h).
 */
#include "loop/loop_check.h"

/* Enters SAFE_STOP; returns 1 if this call made the transition (the caller
 * then writes the detail), 0 if the loop was already stopped. */
int stop_begin(loop_t *l, loop_stop_t reason, fmt_t *f)
{
    if (l->mode == LOOP_MODE_SAFE_STOP) {
        return 0;
    }
    l->mode = LOOP_MODE_SAFE_STOP;
    l->stop_reason = reason;
    l->safe_stops = l->safe_stops < INT32_MAX ? l->safe_stops + 1 : INT32_MAX;
    fmt_begin(f, l->detail, sizeof l->detail);
    return 1;
}

/* Tracking check on l->ref against the newest state; 1 if within the limit
 * (near = the goal test), 0 after entering SAFE_STOP. */
int check_tracking(loop_t *l, int *near)
{
    const loop_config_t *c = &l->cfg;
    *near = 1;
    for (int i = 0; i < ARM_DOF; i++) {
        l->track_err[i] = q16_ssub(l->ref.theta[i], l->theta[i], &l->sat);
        q16_t a = q16_sabs(l->track_err[i], &l->sat);
        if (a > c->track_err_max) {
            fmt_t f;
            if (stop_begin(l, LOOP_STOP_TRACKING_ERROR, &f)) {
                fmt_str(&f, "tracking error theta[");
                fmt_i64(&f, i);
                fmt_str(&f, "] = ");
                fmt_q16(&f, l->track_err[i]);
                fmt_str(&f, " rad beyond +-");
                fmt_q16(&f, c->track_err_max);
            }
            return 0;
        }
        if (a > c->goal_tol || q16_sabs(l->theta_dot[i], &l->sat) > c->goal_rate_tol) {
            *near = 0;
        }
    }
    return 1;
}
