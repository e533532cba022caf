/*
 * sim_run.c - the simulator process loop. Contract: sim_run.h.
 */
#include "sim_run_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>

/* --- physics ------------------------------------------------------------------------------ */

static void set_end(run_t *r, int8_t status, const char *detail)
{
    r->status = status;
    snprintf(r->detail, sizeof(r->detail), "%s", detail);
}

static void blowup(run_t *r, const char *msg)
{
    set_end(r, HC_SIM_STATUS_T_STATUS_BLOWUP, msg);
    fprintf(stderr, "sim: BLOWUP: %s; simulation stopped\n", msg);
}

/* The drive's decision for the coming period (sim_drive.h): brake or let tau through. */
static void drive_begin(run_t *r, int fresh, int brake_req)
{
    double rate[2];
    sim_arm_joint_rates(&r->arm, rate);
    const int braking = sim_drive_period(&r->drive, fresh, brake_req, sim_time(r), r->arm.theta,
                                         rate);
    sim_arm_set_brake(&r->arm, braking ? r->drive.cfg.b : NULL);
}

/* One control period with motor torque command tau (ignored while the drive brakes). Returns
 * -1 on blow-up (status set). */
static int period(run_t *r, const double tau[2])
{
    sim_arm_set_torque(&r->arm, tau);
    r->last_tau[0] = tau[0];
    r->last_tau[1] = tau[1];
    if (r->a->torque_noise > 0.0) {
        const double d[2] = {r->a->torque_noise * sim_rng_gauss(&r->rng),
                             r->a->torque_noise * sim_rng_gauss(&r->rng)};
        sim_arm_set_disturbance(&r->arm, d);
    }
    const sim_wall_t *w = sim_arm_wall(&r->arm);
    const sim_obstacles_t *o = sim_arm_obstacles(&r->arm);
    char msg[300];
    for (int k = 0; k < r->steps_per_period; k++) {
        sim_arm_step(&r->arm);
        double rate[2];
        sim_arm_joint_rates(&r->arm, rate);
        sim_sensor_step(&r->sensor, rate);
        if (w && w->depth > w->cfg.max_penetration) {
            snprintf(msg, sizeof(msg),
                     "wall penetration %.6g m beyond --wall-max-penetration %g m at t=%.4f s: "
                     "the controller pushes too hard or the wall is too soft",
                     w->depth, w->cfg.max_penetration, sim_time(r));
            r->seq++;
            r->ke = sim_arm_kinetic_energy(&r->arm);
            blowup(r, msg);
            return -1;
        }
        if (o && o->depth > o->cfg.max_penetration) {
            char box[120];
            sim_obstacles_box_name(&o->cfg, o->depth_box, box, sizeof(box));
            snprintf(msg, sizeof(msg),
                     "obstacle penetration %.6g m of %s into %s beyond "
                     "--obstacle-max-penetration %g m at t=%.4f s: the controller pushes too "
                     "hard or the obstacle is too soft",
                     o->depth, sim_obstacles_geom_name(o->depth_geom), box,
                     o->cfg.max_penetration, sim_time(r));
            r->seq++;
            r->ke = sim_arm_kinetic_energy(&r->arm);
            blowup(r, msg);
            return -1;
        }
    }
    r->seq++;
    r->ke = sim_arm_kinetic_energy(&r->arm);
    double rate_end[2];
    sim_arm_joint_rates(&r->arm, rate_end);
    sim_drive_observe(&r->drive, sim_time(r), r->arm.theta, rate_end);
    /* --- wrist --- */
    if (r->has_wrist && sim_wrist_run_period(&r->wrist, sim_time(r), sim_utime(r), r->seq) != 0) {
        snprintf(msg, sizeof(msg), "NaN/Inf in the wrist platform state at t=%.4f s", sim_time(r));
        blowup(r, msg);
        return -1;
    }
    if (!sim_arm_state_finite(&r->arm) || !isfinite(r->ke)) {
        snprintf(msg, sizeof(msg), "NaN/Inf in the ODE state at t=%.4f s", sim_time(r));
    } else if (r->ke > r->a->max_energy) {
        snprintf(msg, sizeof(msg), "kinetic energy %.6g J above --max-energy %.6g J at t=%.4f s",
                 r->ke, r->a->max_energy, sim_time(r));
    } else {
        return 0;
    }
    blowup(r, msg);
    return -1;
}

static void do_reset(run_t *r)
{
    r->reset = 0;
    sim_arm_reset(&r->arm);
    double rate[2];
    sim_arm_joint_rates(&r->arm, rate);
    sim_sensor_reset(&r->sensor, rate);
    sim_cmdq_reset(&r->cmdq); /* commands in flight are dropped with the held torque */
    r->held = 0;
    r->held_tau[0] = r->held_tau[1] = 0.0;
    r->last_tau[0] = r->last_tau[1] = 0.0;
    (void)sim_drive_init(&r->drive, &r->drive.cfg);   /* validated at start */
    r->ke = sim_arm_kinetic_energy(&r->arm);
    if (r->has_wrist)
        sim_wrist_run_reset(&r->wrist);   /* --- wrist --- */
}

/* Ends of a run that are not errors. Returns 1 (with status DONE) when the run is over. */
static int finished(run_t *r)
{
    if (*r->stop) {
        set_end(r, HC_SIM_STATUS_T_STATUS_DONE, "stopped by signal");
        return 1;
    }
    if (r->quit) {
        set_end(r, HC_SIM_STATUS_T_STATUS_DONE, "quit requested on SIM_CONTROL");
        return 1;
    }
    if (r->seq >= r->periods_total) {
        /* a dropping run gives the firmware the silence tail of wall time to notice */
        if (r->dropping) {
            if (r->drop_done_wall < 0.0)
                r->drop_done_wall = now_s();
            if (now_s() - r->drop_done_wall < SIM_RUN_SILENCE_TAIL)
                return 0;
        }
        set_end(r, HC_SIM_STATUS_T_STATUS_DONE, "duration reached");
        return 1;
    }
    if (r->silenced && now_s() - r->silence_wall >= SIM_RUN_SILENCE_TAIL) {
        char msg[200];
        snprintf(msg, sizeof(msg), "fault: ARM_STATE silenced at t=%.4f s (--fault-silence-at)",
                 r->a->fault_silence_at);
        set_end(r, HC_SIM_STATUS_T_STATUS_DONE, msg);
        return 1;
    }
    return 0;
}

static void drop_if_due(run_t *r)
{
    if (!r->dropping && r->a->fault_drop_state_at >= 0.0 && sim_time(r) >= r->a->fault_drop_state_at)
        r->dropping = 1;
}

static void silence_if_due(run_t *r)
{
    if (!r->silenced && r->a->fault_silence_at >= 0.0 && sim_time(r) >= r->a->fault_silence_at) {
        r->silenced = 1;
        r->silence_wall = now_s();
    }
}

/* Handle bus traffic for up to timeout_ms (lcm_handle_timeout), keeping the status going. */
static void idle(run_t *r, int timeout_ms)
{
    lcm_handle_timeout(r->lcm, timeout_ms);
    run_status_if_due(r);
}

static int ms_until(double t_wall)
{
    const double ms = (t_wall - now_s()) * 1e3;
    if (ms <= 0.0)
        return 0;
    return ms > 1e6 ? 1000000 : (int)ceil(ms);
}

/* --- lockstep ----------------------------------------------------------------------------- */

static int run_lockstep(run_t *r)
{
    while (!finished(r)) {
        run_status_if_due(r);
        if (r->reset)
            do_reset(r);
        if (r->paused && r->step_requests == 0) {
            idle(r, ms_until(r->next_status));
            continue;
        }
        silence_if_due(r);
        if (r->silenced) { /* nothing to step against: wait out the tail */
            idle(r, ms_until(r->next_status));
            continue;
        }
        if (r->paused)
            r->step_requests--;
        drop_if_due(r);
        if (r->dropping) {
            /* ARM_STATE dropped on its way to the firmware: nothing is awaited, the physics
             * keeps stepping with what is due (the answers already in flight) or the held
             * torque, and the drive's watchdog decides; commands that arrive answer no awaited
             * state and are rejected, so the run stays deterministic */
            if (r->seq >= r->periods_total) {
                idle(r, ms_until(r->next_status));
                continue;
            }
            lcm_handle_timeout(r->lcm, 0);
            sim_cmdq_entry_t due;
            double tau[2] = {r->last_tau[0], r->last_tau[1]};
            if (sim_cmdq_take(&r->cmdq, r->seq - r->a->command_delay, &due)) {
                tau[0] = due.tau[0];
                tau[1] = due.tau[1];
            }
            drive_begin(r, 0, 0);
            if (period(r, tau) != 0)
                return SIM_EXIT_BLOWUP;
            continue;
        }

        run_prepare_state(r);
        r->period_fresh = 0;
        r->period_brake = 0;
        run_release_commands(r);
        if (run_publish_faulted(r, &r->await_msg)) {
            r->expect_seq = r->await_msg.seq;
            r->exchange_done = 0;
            const double t_first = now_s();
            double t_sent = t_first;
            while (!r->exchange_done) {
                if (*r->stop || r->quit)
                    break;
                const double t = now_s();
                if (t - t_first >= r->a->give_up_s) {
                    char msg[200];
                    snprintf(msg, sizeof(msg),
                             "lockstep: no ARM_COMMAND answering state seq %lld within %.3g s",
                             (long long)r->expect_seq, r->a->give_up_s);
                    set_end(r, HC_SIM_STATUS_T_STATUS_ERROR, msg);
                    fprintf(stderr, "sim: ERROR: %s; giving up\n", msg);
                    r->expect_seq = -1;
                    return SIM_EXIT_GIVE_UP;
                }
                if (t - t_sent >= 1e-3 * r->a->resend_ms) {
                    r->command_timeouts++;
                    run_publish_msg(r, &r->await_msg);
                    t_sent = t;
                }
                double wake = t_sent + 1e-3 * r->a->resend_ms;
                if (r->next_status < wake)
                    wake = r->next_status;
                idle(r, ms_until(wake));
            }
            r->expect_seq = -1;
            if (!r->exchange_done)
                continue; /* stop or quit while waiting: finished() ends the run */
        } else {
            /* nothing new reached the firmware: no answer to wait for; the period takes one
             * control period of wall time, so the firmware's wall-clock watchdog sees the gap
             * as the plant lives it */
            const double next = r->last_wall + 1.0 / r->a->control_hz;
            while (!*r->stop && !r->quit && now_s() < next)
                idle(r, ms_until(next));
        }
        r->last_wall = now_s();
        /* sample and hold: period n applies the newest answer to a state <= n - N; nothing due
         * (first N periods, or a lost answer): the drive holds the last torque */
        sim_cmdq_entry_t due;
        double tau[2] = {r->last_tau[0], r->last_tau[1]};
        if (sim_cmdq_take(&r->cmdq, r->seq - r->a->command_delay, &due)) {
            tau[0] = due.tau[0];
            tau[1] = due.tau[1];
        }
        drive_begin(r, r->period_fresh, r->period_brake);
        if (period(r, tau) != 0)
            return SIM_EXIT_BLOWUP;
    }
    return SIM_EXIT_OK;
}

/* --- realtime ----------------------------------------------------------------------------- */

/* Service the bus until the absolute deadline (ns, CLOCK_MONOTONIC). */
static void service_until(run_t *r, int64_t deadline)
{
    const int fd = lcm_get_fileno(r->lcm);
    for (;;) {
        run_status_if_due(r);
        const int64_t t = now_ns();
        if (t >= deadline || *r->stop)
            return;
        int64_t wake = deadline;
        const int64_t st = (int64_t)(r->next_status * 1e9);
        if (st < wake)
            wake = st > t ? st : t;
        const int64_t dt = wake - t;
        struct timespec ts = {(time_t)(dt / 1000000000LL), (long)(dt % 1000000000LL)};
        fd_set rfds;
        FD_ZERO(&rfds);
        FD_SET(fd, &rfds);
        const int n = pselect(fd + 1, &rfds, NULL, NULL, &ts, NULL);
        if (n > 0 && FD_ISSET(fd, &rfds))
            lcm_handle(r->lcm);
        else if (n < 0 && errno != EINTR)
            return;
    }
}

static int run_realtime(run_t *r)
{
    const int64_t period_ns_num = 1000000000LL; /* deadline k = t0 + k * 1e9 / control_hz */
    int64_t t0 = now_ns();
    int64_t k = 0;
    int rebase = 0;
    while (!finished(r)) {
        if (r->reset)
            do_reset(r);
        if (r->paused && r->step_requests == 0) {
            service_until(r, now_ns() + 100000000LL);
            rebase = 1;
            continue;
        }
        int stepping = 0;
        if (r->paused) {
            r->step_requests--;
            stepping = 1;
        }
        if (rebase) {
            t0 = now_ns();
            k = 0;
            rebase = 0;
        }
        silence_if_due(r);
        drop_if_due(r);
        run_release_commands(r);
        if (!r->silenced && !r->dropping) {
            hc_arm_state_t unused;
            run_prepare_state(r);
            (void)run_publish_faulted(r, &unused);
        }
        /* sample and hold: the newest command answering a state <= n - N is due now; its age
         * counts from arrival + (N - 1) periods (N = 1: from its arrival, as an amplifier
         * watchdog would; the further N - 1 periods are the modelled pipeline, not staleness) */
        sim_cmdq_entry_t due;
        if (sim_cmdq_take(&r->cmdq, r->seq - r->a->command_delay, &due)) {
            r->held = 1;
            r->held_tau[0] = due.tau[0];
            r->held_tau[1] = due.tau[1];
            r->held_wall = due.t_arrival + (double)(r->a->command_delay - 1) / r->a->control_hz;
        }
        double tau[2] = {0.0, 0.0};
        if (r->held && (now_s() - r->held_wall) * 1e3 <= SIM_RUN_STALE_MS) {
            tau[0] = r->held_tau[0];
            tau[1] = r->held_tau[1];
        }
        drive_begin(r, r->rx_fresh, r->rx_brake);
        r->rx_fresh = 0;
        if (period(r, tau) != 0)
            return SIM_EXIT_BLOWUP;
        if (stepping) {
            rebase = 1;
            continue;
        }
        if (++k == r->a->control_hz) { /* keep k * 1e9 far from overflow */
            t0 += period_ns_num;
            k = 0;
        }
        const int64_t deadline = t0 + k * period_ns_num / r->a->control_hz;
        const int64_t t = now_ns();
        if (t > deadline) {
            r->overruns++;
            if (t - deadline > (int64_t)(SIM_RUN_MAX_LAG * 1e9)) {
                t0 = t;
                k = 0;
            }
        }
        service_until(r, deadline);
    }
    return SIM_EXIT_OK;
}

/* --- entry -------------------------------------------------------------------------------- */

int sim_run(const sim_args_t *args, volatile sig_atomic_t *stop)
{
    static run_t r; /* large (ODE handles, message); one run per process */
    memset(&r, 0, sizeof(r));
    r.a = args;
    r.stop = stop;
    r.last_pub_seq = -1;
    r.expect_seq = -1;
    r.drop_done_wall = -1.0;
    r.max_pub_seq = -1;
    r.last_cmd_seq = -1;
    r.last_cmd_state_seq = -1;
    if (sim_fault_chan_init(&r.fs, &args->faults, SIM_FAULT_STATE, sizeof(hc_arm_state_t),
                            args->seed) != 0 ||
        sim_fault_chan_init(&r.fc, &args->faults, SIM_FAULT_COMMAND, sizeof(hc_arm_command_t),
                            args->seed) != 0) {
        fprintf(stderr, "sim: message too large for the fault channel\n");
        return SIM_EXIT_STARTUP;
    }
    r.steps_per_period = args->physics_hz / args->control_hz;
    r.periods_total = (int64_t)ceil(args->duration * args->control_hz - 1e-9);
    if (r.periods_total < 1)
        r.periods_total = 1;
    sim_rng_seed(&r.rng, args->seed);
    sim_rng_seed(&r.rng_tau_ext, args->seed ^ SIM_RUN_TAU_EXT_STREAM);
    sim_rng_seed(&r.rng_tau_motor, args->seed ^ SIM_RUN_TAU_MOTOR_STREAM);

    sim_arm_config_t cfg;
    sim_arm_config_default(&cfg);
    cfg.physics_hz = args->physics_hz;
    for (int i = 0; i < 2; i++) {
        cfg.theta0[i] = args->theta0[i];
        cfg.tau_max[i] = args->tau_max[i];
    }
    char why[200];
    if (sim_plant_arm_config(&args->plant, &cfg, why, sizeof(why)) != 0) {
        fprintf(stderr, "sim: bad plant: %s\n", why); /* sim_args_parse checks this first */
        return SIM_EXIT_USAGE;
    }
    const double *jd = args->plant.joint_damping;
    const double bmax = sim_arm_max_damping(&cfg);
    if (jd[0] > bmax || jd[1] > bmax) {
        fprintf(stderr,
                "sim: bad value '%g,%g' for --joint-damping with --physics-hz %d: allowed each in "
                "[0, %.4g] (explicit damping step)\n",
                jd[0], jd[1], (int)args->physics_hz, bmax);
        return SIM_EXIT_USAGE;
    }
    {
        sim_drive_config_t dc;
        dc.timeout_periods = args->drive_timeout_periods;
        dc.b[0] = args->drive_brake[0];
        dc.b[1] = args->drive_brake[1];
        if (dc.b[0] > bmax || dc.b[1] > bmax || sim_drive_init(&r.drive, &dc) != 0) {
            fprintf(stderr,
                    "sim: bad value '%g,%g' for --drive-brake with --physics-hz %d: allowed each "
                    "in [0.001, %.4g] (explicit brake step), with --drive-timeout-periods in "
                    "[0, %d]\n",
                    dc.b[0], dc.b[1], (int)args->physics_hz, bmax, SIM_DRIVE_TIMEOUT_MAX);
            return SIM_EXIT_USAGE;
        }
    }
    if (args->wall_enabled) {
        cfg.wall_enabled = 1;
        cfg.wall = args->wall;
        double e[2];
        sim_arm_model_endpoint(&cfg.p, cfg.theta0, e);
        if (e[0] > args->wall.x) {
            fprintf(stderr,
                    "sim: bad value '%g' for --wall-x with --theta0 %g,%g: the end point starts "
                    "at x = %.4g m, inside the wall; allowed a wall at x >= %.4g m (the arm is on "
                    "the x < wall side)\n",
                    args->wall.x, args->theta0[0], args->theta0[1], e[0], e[0]);
            return SIM_EXIT_USAGE;
        }
    }
    if (sim_obstacles_count(&args->obstacles) > 0) {
        cfg.obstacles_enabled = 1;
        cfg.obstacles = args->obstacles;
        int g, b;
        double cl;
        if (sim_obstacles_overlap(&args->obstacles, cfg.p.l1, cfg.p.l2, cfg.theta0, &g, &b,
                                  &cl)) {
            char box[120];
            sim_obstacles_box_name(&args->obstacles, b, box, sizeof(box));
            fprintf(stderr,
                    "sim: bad value '%g,%g' for --theta0 with --%sobstacles: %s starts inside "
                    "%s (penetration %.4g m, link radius %g,%g m); allowed a start where no link "
                    "overlaps a box\n",
                    args->theta0[0], args->theta0[1],
                    b >= args->obstacles.n_known ? "hidden-" : "", sim_obstacles_geom_name(g),
                    box, -cl, args->obstacles.link_radius[0], args->obstacles.link_radius[1]);
            return SIM_EXIT_USAGE;
        }
    }
    if (sim_arm_init(&r.arm, &cfg) != 0) {
        fprintf(stderr, "sim: cannot build the ODE arm with this configuration\n");
        return SIM_EXIT_STARTUP;
    }
    if (sim_sensor_init(&r.sensor, &args->plant, 1.0 / args->physics_hz) != 0) {
        fprintf(stderr, "sim: cannot set up the sensing model with this configuration\n");
        sim_arm_destroy(&r.arm);
        return SIM_EXIT_STARTUP;
    }
    sim_cmdq_init(&r.cmdq);
    char keyline[HAL_SIGN_PATH_MAX + 128] = "";
    {   /* --- signed messages: the bus key (docs/signing.md); a bad key file is fatal --- */
        char path[HAL_SIGN_PATH_MAX], err[700];
        if (hal_sign_key_path(args->bus_key, path, sizeof(path), err, sizeof(err)) != 0 ||
            hal_sign_key_load(path, 1, &r.key, err, sizeof(err)) != 0) {
            fprintf(stderr, "sim: --bus-key: %s\n", err);
            sim_arm_destroy(&r.arm);
            return SIM_EXIT_STARTUP;
        }
        hal_sign_rx_init(&r.rx_control, &r.key, CH_CONTROL, __hc_sim_control_t_get_hash());
        /* printed after the banner, which stays the first line (the tests read it there) */
        snprintf(keyline, sizeof(keyline), "sim: bus key %s (key id %d%s): SIM_CONTROL%s verified\n",
                 r.key.path, (int)r.key.id, r.key.created ? ", generated now" : "",
                 args->wrist_passive ? " and WRIST_CONFIG" : "");
    }
    r.lcm = lcm_create(args->lcm_url);
    if (!r.lcm) {
        fprintf(stderr, "sim: cannot open LCM URL '%s'\n", args->lcm_url);
        sim_arm_destroy(&r.arm);
        return SIM_EXIT_STARTUP;
    }
    lcm_subscription_t *sub_cmd = lcm_subscribe(r.lcm, CH_COMMAND, run_on_command, &r);
    lcm_subscription_t *sub_ctl = lcm_subscribe(r.lcm, CH_CONTROL, run_on_control, &r);
    if (!sub_cmd || !sub_ctl) {
        fprintf(stderr, "sim: cannot subscribe %s / %s\n", CH_COMMAND, CH_CONTROL);
        if (sub_cmd)
            lcm_unsubscribe(r.lcm, sub_cmd);
        if (sub_ctl)
            lcm_unsubscribe(r.lcm, sub_ctl);
        lcm_destroy(r.lcm);
        sim_arm_destroy(&r.arm);
        return SIM_EXIT_STARTUP;
    }
    lcm_subscription_set_queue_capacity(sub_ctl, SIM_SIGN_QUEUE_CAPACITY);   /* docs/signing.md */

    /* --- wrist: --wrist passive builds the platform (sim_wrist_run.h) --- */
    if (args->wrist_identify && !args->wrist_passive) {
        fprintf(stderr, "sim: bad value '1' for --wrist-identify: allowed only with --wrist passive\n");
        lcm_unsubscribe(r.lcm, sub_cmd);
        lcm_unsubscribe(r.lcm, sub_ctl);
        lcm_destroy(r.lcm);
        sim_arm_destroy(&r.arm);
        return SIM_EXIT_USAGE;
    }
    if (args->wrist_passive) {
        if (sim_wrist_run_init(&r.wrist, &r.arm, r.lcm, args, &r.key) != 0) {
            lcm_unsubscribe(r.lcm, sub_cmd);
            lcm_unsubscribe(r.lcm, sub_ctl);
            lcm_destroy(r.lcm);
            sim_arm_destroy(&r.arm);
            return SIM_EXIT_STARTUP;
        }
        r.has_wrist = 1;
        printf("sim: wrist passive: Stewart platform %g kg on 6 legs, 66-damper network, task frame "
               "(%g, %g, %g) m, identification %s\n", SIM_WRIST_MASS, args->wrist_center[0],
               args->wrist_center[1], args->wrist_center[2], args->wrist_identify ? "on" : "off");
    }
    /* --- end wrist --- */
    char plant[2900];
    run_describe_plant(args, &cfg.p, plant, sizeof(plant));
    printf("sim: %s clock, physics %d Hz, control %d Hz, duration %g s, theta0 (%g, %g) rad, "
           "tau_max (%g, %g) N m, lcm %s; %s\n",
           args->clock == SIM_CLOCK_LOCKSTEP ? "lockstep" : "realtime", (int)args->physics_hz,
           (int)args->control_hz, args->duration, args->theta0[0], args->theta0[1],
           args->tau_max[0], args->tau_max[1], args->lcm_url, plant);
    fputs(keyline, stdout);
    fflush(stdout);

    r.wall_start = now_s();
    r.next_status = r.wall_start;
    r.status = HC_SIM_STATUS_T_STATUS_RUNNING;
    const int rc = args->clock == SIM_CLOCK_LOCKSTEP ? run_lockstep(&r) : run_realtime(&r);
    if (r.has_wrist)
        sim_wrist_run_final(&r.wrist, sim_utime(&r));   /* --- wrist --- */
    run_publish_status(&r, 1);

    run_report_final(&r);
    if (r.has_wrist)
        sim_wrist_run_destroy(&r.wrist);   /* --- wrist --- */
    lcm_unsubscribe(r.lcm, sub_cmd);
    lcm_unsubscribe(r.lcm, sub_ctl);
    lcm_destroy(r.lcm);
    sim_arm_destroy(&r.arm);
    return rc;
}
