/*
 * hal_report.c - what the host firmware tells on stderr about its run (firmware.log): the
 * configuration it runs (field mode, path mode, the clock and gains), every mode change as
 * it happens, and at exit the tick counts and durations, the signed messages and the tick
 * histogram (tools/run, tools/plot and make bench read some of these lines: the texts are
 * an interface).
 */
#include <stdio.h>

#include "hal/hal_fw.h"
#include "hal/hal_pil.h"
#include "hal/hal_lcm.h"
#include "hal/hal_opstop.h"
#include "hal/hal_publish.h"
#include "hal/hal_report.h"
#include "hal/hal_sign.h"
#include "hal/hal_tick_stats.h"

/* ---- start ------------------------------------------------------------------- */

void hal_report_config(const fw_t *fw, const loop_config_t *cfg)
{
    if (cfg->field_mode) {
        const hnav_t *n = &fw->loop.nav;
        fprintf(stderr, "firmware: field mode: %d x %d cells over theta1 in [-pi, pi] (bounded), theta3 in [-pi, pi) (periodic), "
                "%d known box(es), %d obstacle cells, %d goal cells, k = %.4g; start (%.4g, %.4g) "
                "rad: relaxed at start to residual %.3g (start quality %.3g) in %lld cell visits (%s), "
                "%lld V-cycles, then inside the ticks to %.3g at %lld cell visits per tick; %s; speed %.4g rad/s, A = [%.4g %.4g; %.4g %.4g] rad/(s N m)\n",
                (int)n->h->rows, (int)n->h->cols, (int)cfg->nav.cs.n_boxes, (int)n->obstacle_cells,
                (int)n->goal_cells, (double)cfg->nav.k / (double)HQ30_ONE,
                hal_q16_to_double(cfg->field_start[0]), hal_q16_to_double(cfg->field_start[1]),
                (double)n->start_residual / (double)HQ30_ONE,
                (double)cfg->nav.start_tol / (double)HQ30_ONE, (long long)n->start_work,
                n->start_converged ? "converged" : "NOT converged: budget spent",
                (long long)n->h->vcycles, (double)cfg->nav.tol / (double)HQ30_ONE,
                (long long)cfg->nav.tick_budget,
                (fw->target_m3 ? fw->start_no_path : harmonic_cell_no_path(n->h, n->start_cell))
                    ? "the start has NO PATH to a goal"
                                                           : "the start has a path to a goal",
                hal_q16_to_double(cfg->nav.speed),
                hal_q16_to_double(cfg->accommodation.a[0]), hal_q16_to_double(cfg->accommodation.a[1]),
                hal_q16_to_double(cfg->accommodation.a[1]), hal_q16_to_double(cfg->accommodation.a[2]));
    }
    if (cfg->path_mode) {
        const loop_t *l = &fw->loop;
        fprintf(stderr, "firmware: path mode: %d end-point waypoints (%.3f s), elbow %d, wall normal "
                "(%.4g, %.4g), H0 = %.6g m/N, T = %.4g s, contact above %.3g N until below %.3g N; "
                "eq. (39): inf sigma_min(J Kp^-1 J^T) along the path = %.6g m/N at t = %.3f s, "
                "sup sigma_max = %.6g m/N: H0 %s the bound\n",
                cfg->path.n, hal_q16_to_double(cfg->path.total), (int)cfg->elbow,
                hal_q16_to_double(cfg->comp.normal[0]), hal_q16_to_double(cfg->comp.normal[1]),
                hal_q16_to_double(cfg->comp.h0_um_per_n) * 1e-6, (double)cfg->comp.t_us * 1e-6,
                hal_q16_to_double(cfg->comp.force_on), hal_q16_to_double(cfg->comp.force_off),
                hal_q16_to_double(l->bound.inf_sigma_min_um) * 1e-6, hal_q16_to_double(l->bound.t_inf),
                hal_q16_to_double(l->bound.sup_sigma_max_um) * 1e-6,
                l->h0_ok ? "satisfies" : "violates");
    }
}

void hal_report_clock(const fw_t *fw, const loop_config_t *cfg, const traj_t *traj)
{
    fprintf(stderr, "firmware: clock=%s rate=%d Hz (period %d us) url=%s waypoints=%d (%.3f s) "
            "kp=%.4g,%.4g kv=%.4g,%.4g tau_max=%.4g,%.4g state_timeout=%d ms track_err_max=%.4g rad "
            "status=%d Hz\n",
            fw->args.lockstep ? "lockstep" : "realtime", (int)fw->args.rate_hz, (int)cfg->period_us,
            fw->args.lcm_url, traj->n, hal_q16_to_double(traj->total),
            hal_q16_to_double(cfg->gains.kp[0]), hal_q16_to_double(cfg->gains.kp[1]),
            hal_q16_to_double(cfg->gains.kv[0]), hal_q16_to_double(cfg->gains.kv[1]),
            hal_q16_to_double(cfg->gains.tau_max[0]), hal_q16_to_double(cfg->gains.tau_max[1]),
            (int)fw->args.state_timeout_ms, hal_q16_to_double(cfg->track_err_max),
            (int)fw->args.status_hz);
}

/* ---- mode changes ------------------------------------------------------------ */

/* t_us: controller time (realtime) or plant time of the last answered state (lockstep). */
void print_mode_change(fw_t *fw, const loop_output_t *out, int64_t t_us)
{
    if (out->mode == fw->prev_mode) {
        return;
    }
    if (fw->target_m3 && fw->args.lockstep) {
        hal_pil_status(fw);   /* the texts use the loop's counters (real time: as of the last
                               * status; a request here would nest in the output's dispatch) */
    }
    double t = (double)t_us / 1e6;
    if (fw->prev_mode == LOOP_MODE_SAFE_STOP) {
        fprintf(stderr, "firmware: t=%.3f s tick %lld: recovered after %d consecutive in-sequence "
                "states (recovery %d); reference re-initialised at the measured theta (%.4f, %.4f) "
                "rad, %.4g rad from where the old one was\n", t, (long long)(fw->loop.tick - 1),
                (int)fw->loop.cfg.recover_states, (int)fw->loop.recoveries,
                hal_q16_to_double(fw->loop.theta[0]), hal_q16_to_double(fw->loop.theta[1]),
                hal_q16_to_double(fw->loop.ref_jump_avoided));
    }
    if (out->mode == LOOP_MODE_SAFE_STOP) {
        fprintf(stderr, "firmware: t=%.3f s tick %lld: %s -> %s (%s: %s)\n", t,
                (long long)(fw->loop.tick - 1), loop_mode_name(fw->prev_mode),
                loop_mode_name(out->mode), loop_stop_name(out->stop_reason), out->stop_detail);
    } else {
        fprintf(stderr, "firmware: t=%.3f s tick %lld: %s -> %s\n", t, (long long)(fw->loop.tick - 1),
                loop_mode_name(fw->prev_mode), loop_mode_name(out->mode));
    }
    fw->prev_mode = out->mode;
}

/* ---- exit -------------------------------------------------------------------- */

/* The p-th permille of every timed tick's duration. */
static int tick_percentile(const fw_t *fw, int frac_permille)
{
    return hist_percentile(fw->hist, fw->timed_ticks, frac_permille);
}

/* The same over the ticks that relaxed the field. */
static int relax_percentile(const fw_t *fw, int frac_permille)
{
    return hist_percentile(fw->hist_relax, fw->relax_ticks, frac_permille);
}

void hal_report_exit(const fw_t *fw)
{
    const loop_t *l = &fw->loop;
    fprintf(stderr, "firmware: exit: mode %s, %lld ticks (%lld wait), states %lld accepted %lld "
            "rejected (%lld malformed), deadline misses %lld (releases skipped %lld), tick us: "
            "mean %.1f p50 %d p99 %d max %d (%lld timed), resends answered %lld, saturations %lu, torque clamps %lu\n",
            loop_mode_name(l->mode), (long long)l->tick, (long long)l->wait_ticks,
            (long long)l->states_received, (long long)states_rejected_total(fw),
            (long long)fw->io.states_malformed,
            (long long)fw->deadline_misses, (long long)fw->releases_skipped,
            fw->timed_ticks > 0 ? (double)fw->sum_tick_ns / 1e3 / (double)fw->timed_ticks : 0.0,
            tick_percentile(fw, 500), tick_percentile(fw, 990), (int)fw->max_tick_us,
            (long long)fw->timed_ticks, (long long)fw->resends_answered, (unsigned long)l->sat.count,
            (unsigned long)l->torque_clamps);
    if (l->cfg.field_mode) {
        fprintf(stderr, "firmware: field: %lld of %lld timed ticks relaxed the field (at most %d of "
                "%lld cell visits each): tick us p50 %d p99 %d max %d; %d learned cell(s), residual "
                "%.3g\n", (long long)fw->relax_ticks, (long long)fw->timed_ticks,
                (int)l->nav.tick_work_max, (long long)l->cfg.nav.tick_budget,
                relax_percentile(fw, 500), relax_percentile(fw, 990), (int)fw->max_tick_relax_us,
                (int)l->nav.n_learned, (double)l->nav.h->residual / (double)HQ30_ONE);
    }
    if (fw->late_ticks > 0) {   /* realtime: tick-start jitter (make bench parses this line) */
        fprintf(stderr, "firmware: tick start late us: p50 %d p99 %d p999 %d max %d (%lld ticks)\n",
                hist_percentile(fw->hist_late, fw->late_ticks, 500),
                hist_percentile(fw->hist_late, fw->late_ticks, 990),
                hist_percentile(fw->hist_late, fw->late_ticks, 999), (int)fw->max_late_us,
                (long long)fw->late_ticks);
    }
    {
        const hal_sign_rx_t *x = &g_opstop.rx;
        fprintf(stderr, "firmware: signed %s: %lld accepted (%lld stop(s)), %lld rejected: "
                "unsigned %lld, key_id %lld, mac %lld, replay %lld, stale %lld; %lld signed but "
                "malformed\n", HAL_CH_OPERATOR_STOP, (long long)x->accepted,
                (long long)g_opstop.stops, (long long)hal_sign_rejected_total(x),
                (long long)x->rejected[HAL_SIGN_UNSIGNED], (long long)x->rejected[HAL_SIGN_KEY_ID],
                (long long)x->rejected[HAL_SIGN_MAC], (long long)x->rejected[HAL_SIGN_REPLAY],
                (long long)x->rejected[HAL_SIGN_STALE], (long long)g_opstop.malformed);
    }
    /* Every timed tick's duration (tools/plot's histogram in lockstep, where tick_us is 0 on
     * the wire): the non-empty 1 us bins as us:count; the last bin holds all longer ticks. */
    fprintf(stderr, "firmware: tick histogram us:count");
    for (int k = 0; k < HIST_BINS; k++) {
        if (fw->hist[k] != 0) {
            fprintf(stderr, " %d:%lu", k, (unsigned long)fw->hist[k]);
        }
    }
    fprintf(stderr, "\n");
}
