/*
 * loop.c - one controller tick: input validation, state watchdog, mode machine
 * (IDLE -> TRACKING -> AT_GOAL, SAFE_STOP latching), eq. (29) along the
 * trajectory, output cleaning. Pure function of (loop_t, loop_input_t); no OS,
 * no floating point, no libc I/O. Stop details are formatted by the small
 * integer formatter of loop_fmt.c into loop_t.detail.
 * This file holds the tick itself (input rules 1-3, the watchdog, the mode
 * machine, the SAFE_STOP brake, output cleaning), the names, the configuration
 * and loop_init. Each mode's reference law is apart (loop_modes.h): joint mode
 * in loop_joint.c, path mode in loop_path.c, field mode in loop_field.c, rule 9
 * in loop_recovery.c; the SAFE_STOP entry and the tracking check they share in
 * loop_check.c.
 *
 * Tick rules (controller time now = l->t_us, advanced by period_us per tick):
 * 1. A present state with seq == last accepted seq is a duplicate, with
 *    seq < last accepted seq stale (late, reordered or replayed), with a newer
 *    seq but utime < the last accepted utime out of time order: rejected,
 *    counted by reason (rej_duplicate, rej_stale, rej_time) and treated as
 *    absent (the watchdog keeps counting). Never acted on.
 * 2. A present state that failed the wire conversion, lies outside
 *    [theta_min, theta_max] or has |theta_dot| > theta_dot_max is rejected
 *    (rej_invalid) and stops the loop in the same tick (STATE_INVALID, tau = 0).
 * 3. Frozen sensor: frozen_states consecutive in-order states whose theta is
 *    bit for bit that of the state before while some |theta_dot| >= frozen_rate
 *    (a moving arm whose angles do not change) -> rejected (rej_frozen) and
 *    STATE_INVALID; later such states stay rejected until theta changes.
 * - Watchdog: after the first valid state, a tick without a valid state at
 *   now - last_state_t_us > state_timeout_us stops the loop (STATE_TIMEOUT).
 *   With period P and timeout N*P, a state accepted at tick k and none after
 *   it: ticks k+1..k+N run, tick k+N+1 stops: one tick after the timeout
 *   (stop_latency_ticks keeps the worst, rounded up).
 * - IDLE until the first valid state (tau = 0); that tick enters TRACKING with
 *   the trajectory clock at 0 and already computes eq. (29).
 * - TRACKING / AT_GOAL: reference = traj_eval(trajectory clock); if any
 *   |theta_d - theta| > track_err_max -> SAFE_STOP (TRACKING_ERROR), else
 *   tau = eq. (29) with the newest valid state. Trajectory finished, every
 *   |theta_d - theta| <= goal_tol and every |theta_dot| <= goal_rate_tol ->
 *   AT_GOAL, which keeps holding the final point with eq. (29).
 * - SAFE_STOP latches (only loop_init leaves it, or rule 9); the first reason
 *   and detail are kept. tau = -Kv theta_dot (damping brake) if the newest state message
 *   was valid and is at most one period old, else tau = 0. Every SAFE_STOP
 *   output also sets brake = 1: the request to the servo drive to brake
 *   dynamically (shorted windings), which needs no state at all.
 * - Every tau is clamped to +-tau_max (counted in torque_clamps).
 * 9. Recovery (recover_states > 0, joint and field modes): a SAFE_STOP with
 *    reason STATE_TIMEOUT or STATE_INVALID ends after recover_states
 *    consecutive accepted states, each with seq = the previous accepted seq + 1
 *    (the first after a gap counts 1; any rejected state restarts at 0). The
 *    tick of the last one re-initialises the reference at the measured theta
 *    with zero velocity (joint mode: a minimum-jerk segment from there to the
 *    next waypoint not yet reached, with that segment's duration, then the rest
 *    of the trajectory; field mode: the integrated reference and the commanded
 *    velocity reset as at the start), so theta_d starts at theta and does not
 *    jump; mode TRACKING in that same tick. TRACKING_ERROR, SATURATION and
 *    OPERATOR stops, and every stop in path mode, stay latched.
 * Path mode (cfg.path_mode, the wall experiments of Kazerooni et al. 1990):
 * - The reference is the end-point path r(t) = traj_eval(cfg.path) through the
 *   compliance compensator (admittance/compliance.h): e = r - H(f), with the
 *   wrench of the newest valid state; theta_d = IK(e), theta_dot_d = J^-1 r_dot,
 *   theta_ddot_d = J^-1 (r_ddot - Jdot theta_dot_d) (admittance/cart_ref.h);
 *   then the tracking check and eq. (29) exactly as above. e out of reach or
 *   |det J| too small -> SAFE_STOP (TRACKING_ERROR, detail names the point). theta1_d
 *   is kept continuous with the previous reference (IK wraps at +-pi).
 * - CONTACT while the compensator's contact flag is set (normal force above
 *   force_on until it falls below force_off); otherwise TRACKING, and AT_GOAL
 *   once the path is finished and the goal test above holds. AT_GOAL and
 *   CONTACT are left when the contact flag changes.
 * - The compensator is not advanced on wait ticks (no new force sample).
 * Both modes: sigma_min(J Kp^-1 J^T) of eq. (39) at the measured configuration
 * every tick that computes a torque, and its infimum over those ticks.
 */
#include "loop/loop.h"

#include <string.h>

#include "admittance/cart_ref.h"
#include "loop/loop_check.h"
#include "loop/loop_modes.h"

/* ---- names --------------------------------------------------------------- */

const char *loop_mode_name(loop_mode_t m)
{
    switch (m) {
    case LOOP_MODE_IDLE:      return "IDLE";
    case LOOP_MODE_TRACKING:  return "TRACKING";
    case LOOP_MODE_CONTACT:   return "CONTACT";
    case LOOP_MODE_AT_GOAL:   return "AT_GOAL";
    case LOOP_MODE_NO_PATH:   return "NO_PATH";
    case LOOP_MODE_SAFE_STOP: return "SAFE_STOP";
    }
    return "UNKNOWN";
}

const char *loop_stop_name(loop_stop_t r)
{
    switch (r) {
    case LOOP_STOP_NONE:           return "NONE";
    case LOOP_STOP_STATE_TIMEOUT:  return "STATE_TIMEOUT";
    case LOOP_STOP_STATE_INVALID:  return "STATE_INVALID";
    case LOOP_STOP_TRACKING_ERROR: return "TRACKING_ERROR";
    case LOOP_STOP_SATURATION:     return "SATURATION";
    case LOOP_STOP_OPERATOR:       return "OPERATOR";
    }
    return "UNKNOWN";
}

/* Names of the loop_input_t fields by conv_field number (1-based). */
static const char *const field_name[15] = {
    "a field", "theta[0]", "theta[1]", "theta_dot[0]", "theta_dot[1]",
    "wrench[0]", "wrench[1]", "wrench[2]", "wrench[3]", "wrench[4]", "wrench[5]",
    "tau_ext[0]", "tau_ext[1]", "tau_motor[0]", "tau_motor[1]"
};

/* ---- configuration --------------------------------------------------------- */

void loop_config_default(loop_config_t *cfg)
{
    const q16_t margin = Q16_RATIO(1, 10);          /* 0.1 rad beyond the joint limits */
    /* every byte defined: the fields no default names (the unused part of the path, the map's
     * box list beyond its count) were the caller's stack, and the PIL link sent them to the
     * board (the configuration's packed size varied from run to run: 1067-1081 bytes) */
    memset(cfg, 0, sizeof *cfg);
    cfg->period_us = 1000;
    cfg->state_timeout_us = 20000;
    cfg->theta_min[0] = -Q16_PI - margin;           /* theta1 limits [-pi, pi] */
    cfg->theta_max[0] = Q16_PI + margin;
    cfg->theta_min[1] = -Q16_RATIO(28, 10) - margin; /* theta3 limits [-2.8, 2.8] */
    cfg->theta_max[1] = Q16_RATIO(28, 10) + margin;
    cfg->theta_dot_max = Q16_INT(20);
    cfg->track_err_max = Q16_RATIO(35, 100);
    cfg->goal_tol = Q16_RATIO(1, 100);
    cfg->goal_rate_tol = Q16_RATIO(5, 100);
    arm_params_default(&cfg->arm);
    arm_gains_default(&cfg->gains);
    cfg->path_mode = 0;
    cfg->path.n = 0;
    cfg->path.total = 0;
    cfg->elbow = 1;
    comp_config_default(&cfg->comp);
    cfg->comp.period_us = cfg->period_us;
    cfg->field_mode = 0;
    cfg->field = NULL;
    hnav_config_default(&cfg->nav);
    cfg->field_start[0] = 0;
    cfg->field_start[1] = Q16_RATIO(12, 10);
    cfg->accommodation.a[0] = Q16_RATIO(5, 100);   /* rad/(s N m) */
    cfg->accommodation.a[1] = 0;
    cfg->accommodation.a[2] = Q16_RATIO(5, 100);
    cfg->contact_sensing = LOOP_SENSING_OBSERVER;
    cfg->observer_gain = LOOP_OBSERVER_GAIN_DEFAULT;
    cfg->current_lag_us = LOOP_CURRENT_LAG_US;
    cfg->tau_filter_us = 20000;
    cfg->reflex_on = 1;
    cfg->reflex_gain = 0;
    cfg->reflex_stop_us = 3000;
    cfg->following_force = Q16_INT(8);
    cfg->reflex_min_us = 5000;
    cfg->reflex_max_us = 50000;

    cfg->contact_on = Q16_INT(2);
    cfg->contact_off = Q16_INT(1);
    cfg->release_us = 150000;
    cfg->learn_us = 100000;
    cfg->leash = Q16_RATIO(5, 100);
    cfg->accel_max = Q16_INT(2);
    cfg->stuck_us = 500000;
    cfg->stuck_dist = Q16_RATIO(2, 100);
    cfg->recover_states = 50;
    cfg->frozen_states = 20;
    cfg->frozen_rate = Q16_RATIO(1, 10);
}

static int config_ok(const loop_config_t *c)
{
    if (c->period_us <= 0 || c->state_timeout_us < c->period_us) {
        return 0;
    }
    if (c->recover_states < 0 || c->frozen_states < 0 || c->frozen_rate <= 0) {
        return 0;
    }
    for (int i = 0; i < ARM_DOF; i++) {
        if (c->theta_min[i] >= c->theta_max[i]) {
            return 0;
        }
        if (c->gains.kp[i] < 0 || c->gains.kv[i] < 0 || c->gains.tau_max[i] <= 0) {
            return 0;
        }
    }
    if (c->reflex_gain < 0 || (c->reflex_on && c->reflex_stop_us < 2 * c->period_us) ||
        c->following_force < 0) {
        return 0;
    }
    if (c->theta_dot_max <= 0 || c->track_err_max <= 0 || c->goal_tol <= 0 || c->goal_rate_tol <= 0) {
        return 0;
    }
    const arm_params_t *p = &c->arm;
    if (p->l1 <= 0 || p->l2 <= 0 || p->m1 <= 0 || p->m2 <= 0 || p->i1 <= 0 || p->i2 <= 0 ||
        p->lc1 < 0 || p->lc2 < 0) {
        return 0;
    }
    return 1;
}

static int traj_ok(const loop_config_t *c, const traj_t *t)
{
    if (t->n < 1 || t->n > TRAJ_MAX_WAYPOINTS || t->total < 0) {
        return 0;
    }
    for (int k = 0; k < t->n; k++) {
        if (k > 0 && t->wp[k].duration <= 0) {
            return 0;
        }
        for (int i = 0; i < ARM_DOF; i++) {
            if (t->wp[k].theta[i] < c->theta_min[i] || t->wp[k].theta[i] > c->theta_max[i]) {
                return 0;
            }
        }
    }
    return 1;
}

/* Path mode: re-checks the path and the compensator, computes the eq. (39)
 * bound along the path. 1 if all is well. */
static int path_ok(const loop_config_t *c, traj_t *path, comp_t *comp, arm_bound_path_t *bound)
{
    fix_sat_t sat = { 0 };
    if (c->elbow != 1 && c->elbow != -1) {
        return 0;
    }
    if (traj_init(path, c->path.wp, c->path.n) != FIX_OK || comp_init(comp, &c->comp) != FIX_OK ||
        c->comp.period_us != c->period_us) {
        return 0;
    }
    if (arm_bound_along_path(&c->arm, &c->gains, path, c->elbow, LOOP_BOUND_SAMPLES, NULL, bound,
                             &sat) != FIX_OK) {
        return 0;
    }
    /* every sample must also map through cart_ref (reach and det J margin), lie inside the
     * accepted joint ranges, and follow the previous one without a 2 pi jump of theta1 (the
     * IK's atan2 wraps at +-pi; the tick unwraps, but a path across the wrap would leave the
     * range) */
    q16_t prev1 = 0;
    for (int k = 0; k < LOOP_BOUND_SAMPLES; k++) {
        arm_ref_t cart, ref;
        int64_t t_us = (int64_t)path->total * 1000000 / 65536 * k / (LOOP_BOUND_SAMPLES - 1);
        traj_eval(path, t_us, &cart, &sat);
        if (cart_ref_to_joint(&c->arm, c->elbow, cart.theta, cart.theta_dot, cart.theta_ddot, &ref,
                              &sat) != FIX_OK) {
            return 0;
        }
        for (int i = 0; i < ARM_DOF; i++) {
            if (ref.theta[i] < c->theta_min[i] || ref.theta[i] > c->theta_max[i]) {
                return 0;
            }
        }
        if (k > 0 && q16_sabs(q16_ssub(ref.theta[0], prev1, &sat), &sat) > Q16_PI) {
            return 0;
        }
        prev1 = ref.theta[0];
    }
    return 1;
}

fix_err_t loop_init(loop_t *l, const loop_config_t *cfg, const traj_t *traj)
{
    traj_t checked;   /* traj re-validated by traj_init: a hand-built traj_t whose segments are
                         too fast for q16 would overflow int64 in traj_eval */
    traj_t path;
    comp_t comp;
    arm_bound_path_t bound = { 0, 0, 0, 0 };
    if (l == NULL || cfg == NULL || !config_ok(cfg)) {
        return FIX_EDOMAIN;
    }
    if (cfg->path_mode && cfg->field_mode) {
        return FIX_EDOMAIN;
    }
    if (cfg->path_mode) {
        if (!path_ok(cfg, &path, &comp, &bound)) {
            return FIX_EDOMAIN;
        }
    } else if (cfg->field_mode) {
        comp_config_t cc;
        comp_config_default(&cc);
        cc.period_us = cfg->period_us;
        if (cfg->field == NULL || comp_init(&comp, &cc) != FIX_OK) {
            return FIX_EDOMAIN;
        }
    } else {
        if (traj == NULL || !traj_ok(cfg, traj) || traj_init(&checked, traj->wp, traj->n) != FIX_OK) {
            return FIX_EDOMAIN;
        }
        comp_config_t cc = cfg->comp;
        cc.period_us = cfg->period_us;
        if (comp_init(&comp, &cc) != FIX_OK) {
            comp_config_default(&cc);
            cc.period_us = cfg->period_us;
            if (comp_init(&comp, &cc) != FIX_OK) {
                return FIX_EDOMAIN;
            }
        }
    }
    /* Field-by-field clear: no libc, no compound literal of a large struct. */
    unsigned char *b = (unsigned char *)l;
    for (size_t k = 0; k < sizeof *l; k++) {
        b[k] = 0;
    }
    l->cfg = *cfg;
    arm_model_init(&cfg->arm, &l->arm_model);
    l->mode = LOOP_MODE_IDLE;
    l->stop_reason = LOOP_STOP_NONE;
    l->stop_detail = "";
    l->last_seq = -1;
    l->comp = comp;
    l->sigma_inf_um = Q16_MAX;
    if (cfg->path_mode) {
        l->cfg.path = path;
        l->traj = path;                 /* unused in path mode; keeps traj_t_us semantics */
        l->bound = bound;
        l->h0_ok = cfg->comp.h0_um_per_n < bound.inf_sigma_min_um;
        arm_ref_t cart;
        traj_eval(&l->cfg.path, 0, &cart, &l->sat);
        (void)cart_ref_to_joint(&cfg->arm, cfg->elbow, cart.theta, cart.theta_dot, cart.theta_ddot,
                                &l->ref, &l->sat);
        l->x_path[0] = l->x_cmd[0] = cart.theta[0];
        l->x_path[1] = l->x_cmd[1] = cart.theta[1];
    } else if (cfg->field_mode) {
        if (field_init(l, cfg) != FIX_OK) {
            l->stop_detail = l->detail;     /* why (loop_field.c wrote it) */
            return FIX_EDOMAIN;
        }
    } else {
        /* cppcheck-suppress uninitStructMember ; traj_init filled it in this same (joint) mode */
        l->traj = checked;
        l->ref.theta[0] = traj->wp[0].theta[0];
        l->ref.theta[1] = traj->wp[0].theta[1];
        arm_fk(&cfg->arm, l->ref.theta, l->x_cmd, &l->sat);
        l->x_path[0] = l->x_cmd[0];
        l->x_path[1] = l->x_cmd[1];
    }
    return FIX_OK;
}

/* ---- the tick ---------------------------------------------------------------- */

void loop_request_stop(loop_t *l)
{
    fmt_t f;
    if (stop_begin(l, LOOP_STOP_OPERATOR, &f)) {
        fmt_str(&f, "stop requested by the operator");
    }
}

/* Checks a present, non-stale state; on failure stops the loop with a detail. */
static int state_accept(loop_t *l, const loop_input_t *in)
{
    fmt_t f;
    const loop_config_t *c = &l->cfg;
    if (in->conv_err != FIX_OK) {
        if (stop_begin(l, LOOP_STOP_STATE_INVALID, &f)) {
            int k = (in->conv_field >= 1 && in->conv_field <= 14) ? in->conv_field : 0;
            fmt_str(&f, "ARM_STATE ");
            fmt_str(&f, field_name[k]);
            if (in->conv_err == FIX_ENAN) {
                fmt_str(&f, " is NaN/Inf");
            } else if (in->conv_err == FIX_ERANGE) {
                fmt_str(&f, " is beyond the Q15.16 range");
            } else {
                fmt_str(&f, " not convertible");
            }
            fmt_str(&f, " (seq ");
            fmt_i64(&f, in->seq);
            fmt_str(&f, ")");
        }
        return 0;
    }
    for (int i = 0; i < ARM_DOF; i++) {
        if (in->theta[i] < c->theta_min[i] || in->theta[i] > c->theta_max[i]) {
            if (stop_begin(l, LOOP_STOP_STATE_INVALID, &f)) {
                fmt_str(&f, "ARM_STATE ");
                fmt_str(&f, field_name[1 + i]);
                fmt_str(&f, " = ");
                fmt_q16(&f, in->theta[i]);
                fmt_str(&f, " rad out of range [");
                fmt_q16(&f, c->theta_min[i]);
                fmt_str(&f, ", ");
                fmt_q16(&f, c->theta_max[i]);
                fmt_str(&f, "]");
            }
            return 0;
        }
    }
    for (int i = 0; i < ARM_DOF; i++) {
        q16_t a = q16_sabs(in->theta_dot[i], &l->sat);
        if (a > c->theta_dot_max) {
            if (stop_begin(l, LOOP_STOP_STATE_INVALID, &f)) {
                fmt_str(&f, "ARM_STATE ");
                fmt_str(&f, field_name[3 + i]);
                fmt_str(&f, " = ");
                fmt_q16(&f, in->theta_dot[i]);
                fmt_str(&f, " rad/s beyond +-");
                fmt_q16(&f, c->theta_dot_max);
            }
            return 0;
        }
    }
    return 1;
}

static q16_t clamp_count(q16_t x, q16_t lim, uint32_t *clamps)
{
    if (x > lim || x < -lim) {
        if (*clamps != UINT32_MAX) {
            (*clamps)++;              /* saturates, as arm_torque_eq29's count does */
        }
        return x > lim ? lim : -lim;
    }
    return x;
}

/* eq. (39) at the measured configuration, and its infimum over the ticks. */
static void sigma_update(loop_t *l)
{
    q16_t s;
    if (arm_eq39_sigma_min_um_per_n(&l->cfg.arm, &l->cfg.gains, l->theta, &s, &l->sat) == FIX_OK) {
        l->sigma_now_um = s;
        if (s < l->sigma_inf_um) {
            l->sigma_inf_um = s;
        }
    }
}

/* Rule 3 on a state that passed state_accept; 1 = frozen (rejected, loop stopped). */
static int frozen_check(loop_t *l, const loop_input_t *in)
{
    const loop_config_t *c = &l->cfg;
    const int prev = l->states_received + l->rej_frozen > 0;
    const int same = prev && in->theta[0] == l->frozen_theta[0] && in->theta[1] == l->frozen_theta[1];
    int moving = 0;
    for (int i = 0; i < ARM_DOF; i++) {
        if (q16_sabs(in->theta_dot[i], &l->sat) >= c->frozen_rate) {
            moving = 1;
        }
        l->frozen_theta[i] = in->theta[i];
    }
    if (!same || !moving) {
        l->frozen_run = 0;
        return 0;
    }
    if (l->frozen_run < INT32_MAX) {
        l->frozen_run++;
    }
    if (c->frozen_states == 0 || l->frozen_run < c->frozen_states) {
        return 0;
    }
    fmt_t f;
    if (stop_begin(l, LOOP_STOP_STATE_INVALID, &f)) {
        fmt_str(&f, "ARM_STATE frozen: theta unchanged for ");
        fmt_i64(&f, l->frozen_run);
        fmt_str(&f, " states while moving (seq ");
        fmt_i64(&f, in->seq);
        fmt_str(&f, ")");
    }
    return 1;
}

void loop_step(loop_t *l, const loop_input_t *in, loop_output_t *out)
{
    const loop_config_t *c = &l->cfg;
    const int64_t now = l->t_us;
    const int wait = !in->present && in->wait_tick;
    int fresh = 0;
    fmt_t f;

    if (in->present) {
        int64_t *why = NULL;
        if (in->seq == l->last_seq) {
            why = &l->rej_duplicate;              /* rule 1: as if absent */
        } else if (in->seq < l->last_seq) {
            why = &l->rej_stale;
        } else if (l->have_state && in->utime < l->last_utime) {
            why = &l->rej_time;
        } else if (!state_accept(l, in)) {
            why = &l->rej_invalid;                /* rule 2 */
            l->last_input_bad = 1;
            l->frozen_run = 0;
        } else if (frozen_check(l, in)) {
            why = &l->rej_frozen;                 /* rule 3 */
            l->last_input_bad = 1;
        }
        if (why != NULL) {
            (*why)++;
            l->states_rejected++;
            l->good_run = 0;
        } else {
            const int in_sequence = in->seq == l->last_seq + 1;
            for (int i = 0; i < ARM_DOF; i++) {
                l->theta[i] = in->theta[i];
                l->theta_dot[i] = in->theta_dot[i];
                l->wrench[i] = in->wrench[i];
                l->tau_ext[i] = in->tau_ext[i];
                l->tau_motor[i] = in->tau_motor[i];
            }
            l->last_seq = in->seq;
            l->last_utime = in->utime;
            l->last_state_t_us = now;
            l->have_state = 1;
            l->last_input_bad = 0;
            l->states_received++;
            fresh = 1;
            recovery_update(l, in_sequence);
        }
    }

    if (l->have_state && !fresh && now - l->last_state_t_us > c->state_timeout_us) {
        if (stop_begin(l, LOOP_STOP_STATE_TIMEOUT, &f)) {
            const int64_t late = now - l->last_state_t_us - c->state_timeout_us;
            const int64_t ticks = (late + c->period_us - 1) / c->period_us;
            if (ticks > l->stop_latency_ticks) {
                l->stop_latency_ticks = ticks > INT32_MAX ? INT32_MAX : (int32_t)ticks;
            }
            fmt_str(&f, "no valid ARM_STATE for ");
            fmt_ms(&f, now - l->last_state_t_us);
            fmt_str(&f, " (timeout ");
            fmt_ms(&f, c->state_timeout_us);
            fmt_str(&f, ")");
        }
    }

    if (l->mode == LOOP_MODE_IDLE && fresh) {
        l->mode = LOOP_MODE_TRACKING;
        l->traj_t_us = 0;
        if (c->field_mode) {
            field_start(l);
        }
    }

    q16_t tau[ARM_DOF] = { 0, 0 };
    switch (l->mode) {
    case LOOP_MODE_NO_PATH:
        if (!c->field_mode) {
            break;
        }
        /* the field mode holds the arm where NO_PATH was found */
        /* fall through */
    case LOOP_MODE_TRACKING:
    case LOOP_MODE_AT_GOAL:
    case LOOP_MODE_CONTACT:
        if (wait) {
            tau[0] = l->tau[0];
            tau[1] = l->tau[1];
        } else {
            if (c->field_mode) {
                field_tick(l, tau);
            } else if (c->path_mode) {
                path_track(l, tau);
            } else {
                joint_track(l, tau);
            }
            sigma_update(l);
        }
        break;
    case LOOP_MODE_IDLE:
    case LOOP_MODE_SAFE_STOP:
        break;
    }

    if (l->mode == LOOP_MODE_SAFE_STOP) {
        int brake = l->have_state && !l->last_input_bad && now - l->last_state_t_us <= c->period_us;
        for (int i = 0; i < ARM_DOF; i++) {
            tau[i] = brake ? q16_sneg(q16_smul(c->gains.kv[i], l->theta_dot[i], &l->sat), &l->sat) : 0;
        }
    }
    for (int i = 0; i < ARM_DOF; i++) {
        tau[i] = clamp_count(tau[i], c->gains.tau_max[i], &l->torque_clamps);
        l->tau[i] = tau[i];
        out->tau[i] = tau[i];
    }
    out->ref = l->ref;
    out->mode = l->mode;
    out->stop_reason = l->stop_reason;
    out->brake = l->mode == LOOP_MODE_SAFE_STOP;
    l->stop_detail = l->mode == LOOP_MODE_SAFE_STOP ? l->detail : "";
    out->stop_detail = l->stop_detail;

    l->tick++;
    if (wait) {
        l->wait_ticks++;
    }
    l->t_us += c->period_us;
}
