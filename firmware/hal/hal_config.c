/*
 * hal_config.c - the firmware's command line (hal_args_t, SI units in double) turned into
 * the core's loop_config_t and joint trajectory (q16, Q1.30): the one place both
 * build/bin/firmware and its PIL bridge (--target m3, which sends the result to the board)
 * and tickbench build a configuration.
 */
#include "hal/hal_config.h"

#include <stdio.h>
#include <string.h>

#include "hal/hal_lcm.h"

static int to_q16(double x, q16_t *out, const char *what)
{
    fix_err_t e = hal_q16_from_double(x, out);
    if (e != FIX_OK) {
        fprintf(stderr, "firmware: %s = %g not representable in Q15.16\n", what, x);
        return 0;
    }
    return 1;
}

/* Waypoints (a, b, T) of --waypoints or --path -> traj_t; flag names the option and
 * c1, c2 the coordinates in messages. 0 after printing the reason. */
static int waypoints_to_traj(const double (*w)[3], int n, const char *flag, const char *c1,
                             const char *c2, traj_t *out)
{
    traj_waypoint_t wp[TRAJ_MAX_WAYPOINTS];
    memset(wp, 0, sizeof wp);
    char what[3][48];
    snprintf(what[0], sizeof what[0], "%s %s", flag, c1);
    snprintf(what[1], sizeof what[1], "%s %s", flag, c2);
    snprintf(what[2], sizeof what[2], "%s T", flag);
    for (int k = 0; k < n; k++) {
        if (!to_q16(w[k][0], &wp[k].theta[0], what[0]) ||
            !to_q16(w[k][1], &wp[k].theta[1], what[1]) ||
            !to_q16(k > 0 ? w[k][2] : 1.0, &wp[k].duration, what[2])) {
            return 0;
        }
        if (k > 0 && wp[k].duration <= 0) {
            fprintf(stderr, "firmware: %s: waypoint %d: T = %g s rounds to 0 in Q15.16\n", flag,
                    k + 1, w[k][2]);
            return 0;
        }
    }
    if (traj_init(out, wp, n) != FIX_OK) {
        fprintf(stderr, "firmware: %s: refused by traj_init (a segment too short for its "
                "distance: peak speed or acceleration beyond the Q15.16 range)\n", flag);
        return 0;
    }
    return 1;
}

/* Path mode: the end-point path and the compensator (H0 goes to um/N, T to us). */
static int build_path(const hal_args_t *a, loop_config_t *cfg, traj_t *traj)
{
    if (!waypoints_to_traj(a->path, a->n_path, "--path", "x", "y", &cfg->path)) {
        return 0;
    }
    *traj = cfg->path;
    cfg->path_mode = 1;
    cfg->elbow = a->elbow;
    if (!to_q16(a->wall_normal[0], &cfg->comp.normal[0], "--wall-normal") ||
        !to_q16(a->wall_normal[1], &cfg->comp.normal[1], "--wall-normal") ||
        !to_q16(a->h0 * 1e6, &cfg->comp.h0_um_per_n, "--h0") ||
        !to_q16(a->contact_force[0], &cfg->comp.force_on, "--contact-force") ||
        !to_q16(a->contact_force[1], &cfg->comp.force_off, "--contact-force")) {
        return 0;
    }
    cfg->comp.t_us = (int32_t)(a->h_time_constant * 1e6 + 0.5);
    return 1;
}

/* Field mode: the map, goals and control parameters (SI -> q16 / Q1.30). */
static int build_field(const hal_args_t *a, loop_config_t *cfg, harmonic_t *field)
{
    hnav_config_t *n = &cfg->nav;
    cfg->field_mode = 1;
    cfg->field = field;
    n->rows = n->cols = a->field_cells;
    n->cs.n_boxes = a->n_obstacles;
    for (int b = 0; b < a->n_obstacles; b++) {
        if (!to_q16(a->obstacles[b][0], &n->cs.boxes[b].x_min, "--obstacles") ||
            !to_q16(a->obstacles[b][1], &n->cs.boxes[b].y_min, "--obstacles") ||
            !to_q16(a->obstacles[b][2], &n->cs.boxes[b].x_max, "--obstacles") ||
            !to_q16(a->obstacles[b][3], &n->cs.boxes[b].y_max, "--obstacles")) {
            return 0;
        }
    }
    for (int i = 0; i < 2; i++) {
        if (!to_q16(a->link_radius[i], &n->cs.link_radius[i], "--link-radius") ||
            !to_q16(a->field_start[i], &cfg->field_start[i], "--field-start")) {
            return 0;
        }
    }
    n->goal_ws = a->goal_ws;
    n->n_goals = a->n_goals;
    for (int g = 0; g < a->n_goals; g++) {
        if (!to_q16(a->goal[g][0], &n->goal[g][0], a->goal_ws ? "--goal-ws" : "--goal") ||
            !to_q16(a->goal[g][1], &n->goal[g][1], a->goal_ws ? "--goal-ws" : "--goal")) {
            return 0;
        }
    }
    if (!to_q16(a->goal_radius, &n->goal_radius, "--goal-radius") ||
        !to_q16(a->speed, &n->speed, "--speed")) {
        return 0;
    }
    n->k = (hq30_t)(a->field_k * (double)HQ30_ONE + 0.5);
    n->tick_budget = a->relax_budget;
    n->tick_cost = a->relax_cost;
    cfg->contact_sensing = a->contact_sensing_ideal ? LOOP_SENSING_IDEAL : LOOP_SENSING_OBSERVER;
    cfg->observer_gain = a->observer_gain;
    cfg->reflex_on = a->reflex_on;
    if (!to_q16(a->reflex_gain, &cfg->reflex_gain, "--reflex-gain")) {
        return 0;
    }
    if (!to_q16(a->following_force, &cfg->following_force, "--following-force")) {
        return 0;
    }
    cfg->reflex_stop_us = (int32_t)(a->reflex_stop_ms * 1000.0 + 0.5);
    if (!a->have_reflex_stop && cfg->reflex_stop_us < 2 * cfg->period_us) {
        cfg->reflex_stop_us = 2 * cfg->period_us;   /* the default at a slow rate: two periods */
    }
    if (cfg->reflex_on && cfg->reflex_stop_us < 2 * cfg->period_us) {
        fprintf(stderr, "firmware: --reflex-stop-ms %.6g: %s (the period is %d us)\n", a->reflex_stop_ms,
                "the reflex's stop needs at least two periods", (int)cfg->period_us);
        return 0;
    }
    for (int i = 0; i < 3; i++) {
        if (!to_q16(a->admittance[i], &cfg->accommodation.a[i], "--admittance")) {
            return 0;
        }
    }
    return 1;
}

int hal_build_config(const hal_args_t *a, loop_config_t *cfg, traj_t *traj, harmonic_t *field)
{
    loop_config_default(cfg);
    cfg->period_us = 1000000 / a->rate_hz;
    cfg->state_timeout_us = a->state_timeout_ms * 1000;
    cfg->recover_states = a->recover_states;
    for (int i = 0; i < ARM_DOF; i++) {
        if ((a->have_kp && !to_q16(a->kp[i], &cfg->gains.kp[i], "--kp")) ||
            (a->have_kv && !to_q16(a->kv[i], &cfg->gains.kv[i], "--kv")) ||
            (a->have_tau_max && !to_q16(a->tau_max[i], &cfg->gains.tau_max[i], "--tau-max"))) {
            return 0;
        }
    }
    if (a->have_track_err_max && !to_q16(a->track_err_max, &cfg->track_err_max, "--track-err-max")) {
        return 0;
    }
    cfg->comp.period_us = cfg->period_us;
    if (a->field_mode) {
        traj->n = 0;
        traj->total = 0;
        return build_field(a, cfg, field);
    }
    if (a->n_path > 0) {
        return build_path(a, cfg, traj);
    }
    return waypoints_to_traj(a->wp, a->n_wp, "--waypoints", "q1", "q3", traj);
}
