/*
 * sim_run.c - the simulator process loop. Contract: sim_run.h.
 */
#include "sim_run.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <time.h>

#include <lcm/lcm.h>

#include "hc_arm_command_t.h"
#include "hc_arm_state_t.h"
#include "hc_sim_control_t.h"
#include "hc_sim_status_t.h"
#include "sim_arm.h"
#include "sim_cmdq.h"
#include "sim_drive.h"
#include "sim_fault.h"
#include "sim_plant.h"
#include "sim_rng.h"
#include "sim_wire.h"
#include "sim_wrist_run.h"   /* --- wrist (passive only) --- */
#include "hal/hal_sign.h"    /* --- signed messages (docs/signing.md) --- */

#define CH_STATE "ARM_STATE"
#define CH_COMMAND "ARM_COMMAND"
#define CH_STATUS "SIM_STATUS"
#define CH_CONTROL "SIM_CONTROL"

typedef struct {
    const sim_args_t *a;
    volatile sig_atomic_t *stop;
    lcm_t *lcm;
    sim_arm_t arm;
    sim_sensor_t sensor;        /* encoders, rate sensing, force sensor bias/noise */
    sim_cmdq_t cmdq;            /* commands in flight (--command-delay) */
    sim_rng_t rng;
    sim_rng_t rng_tau_ext;      /* tau_ext noise: its own stream (from --seed), so the other
                                 * noise sequences are those of a run without it */
    int steps_per_period;       /* physics_hz / control_hz */
    int64_t periods_total;      /* control periods in --duration */
    int64_t seq;                /* seq of the next ARM_STATE = control periods completed */
    int64_t last_pub_seq;       /* highest ARM_STATE seq published, -1 none */
    hc_arm_state_t state_msg;   /* state of the current period (re-sent unchanged) */
    /* lockstep inbox */
    int64_t expect_seq;         /* state seq whose answer is awaited, -1 none */
    /* the servo drive (sim_drive.h) */
    sim_drive_t drive;
    int rx_fresh, rx_brake;     /* realtime: a valid command arrived since the period began, and
                                 * the newest one's brake request */
    double last_tau[2];         /* N m: torque applied in the last period (held by the drive
                                 * while ARM_STATE is dropped and nothing is due) */
    int dropping;               /* --fault-drop-state-at reached */
    double drop_done_wall;      /* s, monotonic: dropping run reached its duration, -1 not yet */
    /* realtime held command (the newest one due, taken from cmdq at a period start) */
    int held;
    double held_tau[2];         /* N m */
    double held_wall;           /* s, monotonic: its arrival + (N - 1) periods */
    /* counters */
    int64_t commands_received, commands_rejected, command_timeouts;
    int64_t commands_malformed;      /* ARM_COMMAND payloads that did not decode (also rejected) */
    int64_t controls_malformed;      /* SIM_CONTROL payloads that did not decode (ignored) */
    int64_t n_state, n_status, overruns;
    /* SIM_CONTROL */
    int paused, quit, reset;
    int64_t step_requests;
    /* health */
    double wall_start, next_status;  /* s, monotonic */
    double ke;                       /* J, after the last period */
    int silenced;
    double silence_wall;             /* s, monotonic: when ARM_STATE stopped */
    int8_t status;
    char detail[300];
    /* --- wrist: --wrist passive only (sim_wrist_run.h) --- */
    int has_wrist;
    sim_wrist_run_t wrist;
    /* --- signed messages: SIM_CONTROL's signature, checked before sim_wire (hal_sign.h) --- */
    hal_sign_key_t key;
    hal_sign_rx_t rx_control;
    /* --- fault injection (--faults, sim_fault.h): ARM_STATE out, ARM_COMMAND in --- */
    sim_fault_chan_t fs, fc;
    sim_fault_out_t fs_out, fc_out;  /* scratch: deliveries of one pass */
    int64_t max_pub_seq;        /* highest ARM_STATE seq published (faults may re-send older) */
    hc_arm_state_t await_msg;   /* lockstep: the message whose answer is awaited (re-sent as is) */
    int exchange_done;          /* lockstep: its answer arrived, whatever the faults did to it */
    int period_fresh, period_brake; /* lockstep: a valid command was taken this period, its brake */
    double last_wall;           /* s, monotonic: end of the previous lockstep period */
    int64_t last_cmd_seq;       /* ARM_COMMAND.seq of the last command taken, -1 none */
    int64_t last_cmd_state_seq; /* its state_seq (the newest answered state applied), -1 none */
    int64_t rej_duplicate, rej_stale, rej_invalid;  /* commands refused, by reason */
} run_t;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + (int64_t)ts.tv_nsec;
}

static int64_t sim_utime(const run_t *r)
{
    return (int64_t)(r->arm.steps * 1000000ULL / (uint64_t)r->a->physics_hz);
}

static double sim_time(const run_t *r)
{
    return (double)r->arm.steps / (double)r->a->physics_hz;
}

/* --- bus ---------------------------------------------------------------------------------- */

/* A payload that does not decode as the expected type (another type's fingerprint, truncated,
 * trailing bytes): counted in *count by the caller; the first one is described on stderr. The
 * lcm-gen subscription stubs would print every one and count none, so both channels are
 * subscribed raw and decoded here. Returns 1 if the payload decoded exactly. */
static int decoded(const lcm_recv_buf_t *rbuf, const char *channel, int n, const char *type,
                   int64_t *malformed)
{
    if (n >= 0 && (uint32_t)n == rbuf->data_size)
        return 1;
    if ((*malformed)++ == 0)
        fprintf(stderr, "sim: %s: dropped a %u-byte message that is not a valid %s (%s); further "
                "ones are only counted\n", channel, (unsigned)rbuf->data_size, type,
                n < 0 ? "fingerprint mismatch or truncated" : "trailing bytes");
    return 0;
}

/* One ARM_COMMAND as delivered (after the fault channel): order first, then values.
 * Refused: seq == the last taken one (duplicate); an older seq, a state_seq older than the
 * newest applied one or newer than any published state, and in lockstep a command that answers
 * no state (stale); tau non-finite or absurd (invalid: held torque becomes zero when due). */
static void take_command(run_t *r, const hc_arm_command_t *m)
{
    const int lock = r->a->clock == SIM_CLOCK_LOCKSTEP;
    if (m->seq == r->last_cmd_seq) {
        r->rej_duplicate++;
        r->commands_rejected++;
        return;
    }
    if (m->seq < r->last_cmd_seq || m->state_seq > r->max_pub_seq || (lock && m->state_seq < 0) ||
        (m->state_seq >= 0 && m->state_seq < r->last_cmd_state_seq)) {
        r->rej_stale++;
        r->commands_rejected++;
        return;
    }
    if (!sim_arm_torque_valid(m->tau)) {
        r->rej_invalid++;
        r->commands_rejected++;
        const double zero[2] = {0.0, 0.0};
        const int64_t s = m->state_seq < r->last_pub_seq ? m->state_seq : r->last_pub_seq;
        sim_cmdq_push(&r->cmdq, lock ? m->state_seq : s, zero, lock ? 0.0 : now_s());
        return;
    }
    r->last_cmd_seq = m->seq;
    if (m->state_seq >= 0)
        r->last_cmd_state_seq = m->state_seq;
    r->commands_received++;
    if (lock) {
        r->period_fresh = 1;
        r->period_brake = m->brake != 0;
        sim_cmdq_push(&r->cmdq, m->state_seq, m->tau, 0.0);
    } else {
        r->rx_fresh = 1;
        r->rx_brake = m->brake != 0;
        sim_cmdq_push(&r->cmdq, m->state_seq, m->tau, now_s());
    }
}

/* The deliveries of one pass of the command channel, with their value faults. */
static void deliver_commands(run_t *r, const sim_fault_out_t *o)
{
    for (int i = 0; i < o->n; i++) {
        const sim_fault_item_t *it = &o->item[i];
        hc_arm_command_t m;
        if (it->garbage) {
            memset(&m, 0, sizeof(m));
            const int n = hc_arm_command_t_decode(it->bytes, 0, (int)it->len, &m);
            if (n < 0 || (size_t)n != it->len) {
                r->commands_malformed++;
                r->commands_rejected++;
                continue;
            }
        } else {
            memcpy(&m, it->bytes, sizeof(m));
            if (it->mangle & SIM_FAULT_MANGLE_FREEZE) {
                hc_arm_command_t f;
                memcpy(&f, r->fc.frozen, sizeof(f));
                f.utime = m.utime;
                f.seq = m.seq;
                f.state_seq = m.state_seq;
                m = f;
            }
            if (it->mangle & SIM_FAULT_MANGLE_NAN)
                m.tau[0] = (double)NAN;
            if (it->mangle & SIM_FAULT_MANGLE_INF)
                m.tau[1] = (double)INFINITY;
            if (it->mangle & SIM_FAULT_MANGLE_RANGE)
                m.tau[0] = 2.0 * SIM_ARM_TAU_ABSURD;
        }
        take_command(r, &m);
    }
}

static void on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    run_t *r = user;
    hc_arm_command_t m;
    memset(&m, 0, sizeof(m));
    const int n = hc_arm_command_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m);
    if (!decoded(rbuf, channel, n, "hc.arm_command_t", &r->commands_malformed)) {
        r->commands_rejected++; /* not an answer to anything: lockstep keeps waiting */
        return;
    }
    /* lockstep: the awaited answer ends the exchange even if a fault then loses it */
    if (r->a->clock == SIM_CLOCK_LOCKSTEP && r->expect_seq >= 0 && m.state_seq == r->expect_seq)
        r->exchange_done = 1;
    sim_fault_pass(&r->fc, r->seq, sim_time(r), &m, &r->fc_out);
    deliver_commands(r, &r->fc_out);
}

static void on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    run_t *r = user;
    hc_sim_control_t m;
    const char *why = NULL;
    const hal_sign_reason_t sr = hal_sign_check(&r->rx_control, rbuf->data, rbuf->data_size);
    if (sr != HAL_SIGN_OK) {   /* unsigned, forged, replayed: never decoded (docs/signing.md) */
        if (r->rx_control.rejected[sr] == 1)
            fprintf(stderr, "sim: %s: rejected a %u-byte message: %s (reason '%s'; further ones "
                    "are only counted)\n", channel, (unsigned)rbuf->data_size,
                    hal_sign_reason_text(sr), hal_sign_reason_name(sr));
        return;
    }
    /* Checked before lcm-gen's decoder runs (sim_wire.h: it would malloc the scenario length
     * read from the wire unchecked); a refused payload allocated nothing. */
    if (sim_wire_decode_control(rbuf->data, rbuf->data_size, &m, &why) != 0) {
        if (r->controls_malformed++ == 0)
            fprintf(stderr, "sim: %s: dropped a %u-byte message that is not a valid "
                    "hc.sim_control_t (%s); further ones are only counted\n", channel,
                    (unsigned)rbuf->data_size, why);
        return;
    }
    hc_sim_control_t_decode_cleanup(&m);   /* the scenario string is not used */
    switch (m.command) {
    case HC_SIM_CONTROL_T_CMD_PAUSE:
        r->paused = 1;
        break;
    case HC_SIM_CONTROL_T_CMD_RESUME:
        r->paused = 0;
        r->step_requests = 0;
        break;
    case HC_SIM_CONTROL_T_CMD_STEP:
        if (r->paused)
            r->step_requests++;
        break;
    case HC_SIM_CONTROL_T_CMD_QUIT:
        r->quit = 1;
        break;
    case HC_SIM_CONTROL_T_CMD_RESET:
        r->reset = 1;
        break;
    default:
        break;
    }
}

static void publish_status(run_t *r, int is_final)
{
    static char ch_state[] = CH_STATE, ch_status[] = CH_STATUS, ch_wrist[] = "WRIST_STATE";
    char *names[3] = {ch_state, ch_status, ch_wrist};
    int64_t counts[3] = {r->n_state, r->n_status + 1, r->has_wrist ? r->wrist.published : 0};
    const double wall = now_s() - r->wall_start;
    hc_sim_status_t s;
    memset(&s, 0, sizeof(s));
    s.utime = sim_utime(r);
    s.seq = r->n_status;
    s.physics_steps = (int64_t)r->arm.steps;
    s.physics_hz = r->a->physics_hz;
    s.control_hz = r->a->control_hz;
    s.lockstep = (int8_t)(r->a->clock == SIM_CLOCK_LOCKSTEP);
    s.realtime_factor = wall > 0.0 ? sim_time(r) / wall : 0.0;
    s.kinetic_energy = r->ke;
    s.commands_received = r->commands_received;
    s.commands_rejected = r->commands_rejected;
    s.command_timeouts = r->command_timeouts;
    s.overruns = r->overruns;
    const sim_wall_t *w = sim_arm_wall(&r->arm);
    s.max_penetration = w ? w->max_depth : 0.0;
    s.contact_force = w ? w->normal_force : 0.0;
    s.contact_steps = w ? (int64_t)w->contact_steps : 0;
    const sim_obstacles_t *o = sim_arm_obstacles(&r->arm);
    s.min_clearance = o ? o->min_clearance : SIM_OBST_NO_CLEARANCE;
    s.obstacle_force = o ? o->force : 0.0;
    s.max_obstacle_force = o ? o->max_force : 0.0;
    s.obstacle_contact_steps = o ? (int64_t)o->contact_steps : 0;
    s.obstacle_contacts = o ? o->contacts : 0;
    s.link_touched[0] = (int8_t)(o ? o->link_touched[0] != 0 : 0);
    s.link_touched[1] = (int8_t)(o ? o->link_touched[1] != 0 : 0);
    s.hidden_touched = (int8_t)(o ? o->hidden_touched != 0 : 0);
    s.status = r->status;
    s.detail = r->detail;
    if (!is_final && r->status == HC_SIM_STATUS_T_STATUS_RUNNING)
        s.detail = r->paused ? "paused"
                   : r->silenced ? "fault: ARM_STATE silenced"
                   : r->dropping ? "fault: ARM_STATE dropped, physics running" : "";
    const sim_drive_t *d = &r->drive;
    s.drive_braking = (int8_t)d->braking;
    s.drive_brake_episodes = d->episodes;
    s.drive_brake_cause = (int8_t)d->cause;
    s.drive_brake_t = d->brake_t;
    s.drive_rest_t = d->rest_t;
    for (int i = 0; i < 2; i++) {
        s.drive_rate_at_brake[i] = d->rate0[i];
        s.drive_stop_angle[i] = d->stop_angle[i];
    }
    s.signed_accepted = r->rx_control.accepted + (r->has_wrist ? r->wrist.rx.accepted : 0);
    for (int i = 0; i < HAL_SIGN_NREASONS; i++)
        s.signed_rejected[i] = r->rx_control.rejected[i] + (r->has_wrist ? r->wrist.rx.rejected[i] : 0);
    static char fnames[2 * SIM_FAULT_KINDS][24];
    static char *fname_ptr[2 * SIM_FAULT_KINDS];
    static int64_t fcounts[2 * SIM_FAULT_KINDS];
    int nf = 0;
    for (int dir = 0; dir < 2; dir++) {
        const sim_fault_chan_t *c = dir == 0 ? &r->fs : &r->fc;
        for (int k = 0; k < SIM_FAULT_KINDS; k++) {
            int planned = 0;
            for (int i = 0; i < c->n; i++)
                planned |= (int)c->w[i].kind == k;
            if (!planned)
                continue;
            sim_fault_window_t fw = {(sim_fault_kind_t)k, (sim_fault_dir_t)dir, 0.0, 0.0, 0.0};
            sim_fault_window_name(&fw, fnames[nf], sizeof(fnames[nf]));
            fname_ptr[nf] = fnames[nf];
            fcounts[nf] = c->injected[k];
            nf++;
        }
    }
    s.num_faults = nf;
    s.fault_name = fname_ptr;
    s.fault_count = fcounts;
    s.commands_rejected_duplicate = r->rej_duplicate;
    s.commands_rejected_stale = r->rej_stale;
    s.commands_rejected_invalid = r->rej_invalid;
    s.commands_rejected_malformed = r->commands_malformed;
    s.num_published = r->has_wrist ? 3 : 2;
    s.published_channel = names;
    s.published_count = counts;
    s.is_final = (int8_t)(is_final != 0);
    hc_sim_status_t_publish(r->lcm, CH_STATUS, &s);
    r->n_status++;
}

static void status_if_due(run_t *r)
{
    const double t = now_s();
    if (t >= r->next_status) {
        publish_status(r, 0);
        r->next_status += SIM_RUN_STATUS_PERIOD;
        if (r->next_status <= t)
            r->next_status = t + SIM_RUN_STATUS_PERIOD;
    }
}

/* Fill state_msg for the current period (noise drawn once, so a re-send is identical). */
static void prepare_state(run_t *r)
{
    sim_arm_reading_t rd;
    sim_arm_read(&r->arm, &rd);
    sim_sensor_read(&r->sensor, &rd, &r->rng, &rd);
    hc_arm_state_t *m = &r->state_msg;
    m->utime = sim_utime(r);
    m->seq = r->seq;
    for (int i = 0; i < 2; i++) {
        m->theta[i] = rd.theta[i];
        m->theta_dot[i] = rd.theta_dot[i];
        m->tau_applied[i] = rd.tau_applied[i];
        m->endpoint[i] = rd.endpoint[i];
    }
    for (int i = 0; i < 6; i++)
        m->wrench[i] = rd.wrench[i];
    /* the joint-torque sensors: the contacts' J_p^T F of the period's last step, + noise */
    for (int i = 0; i < 2; i++)
        m->tau_ext[i] = rd.tau_ext[i] + (r->a->tau_ext_noise > 0.0
                                             ? r->a->tau_ext_noise * sim_rng_gauss(&r->rng_tau_ext)
                                             : 0.0);
    if (r->a->fault_nan_at >= 0.0 && sim_time(r) >= r->a->fault_nan_at)
        m->theta[0] = (double)NAN;   /* NAN is a float constant */
}

static void publish_msg(run_t *r, const hc_arm_state_t *m)
{
    hc_arm_state_t_publish(r->lcm, CH_STATE, m);
    r->n_state++;
    r->last_pub_seq = m->seq;
    if (m->seq > r->max_pub_seq)
        r->max_pub_seq = m->seq;
}

/* state_msg through the ARM_STATE fault channel: publishes what it delivers, in order. Returns
 * 1 with *awaited set to the last delivered message that is news to the firmware (seq above
 * every one published before), 0 if none is (lost, delayed, held, or only old ones). */
static int publish_faulted(run_t *r, hc_arm_state_t *awaited)
{
    sim_fault_out_t *o = &r->fs_out;
    sim_fault_pass(&r->fs, r->seq, sim_time(r), &r->state_msg, o);
    int fresh = 0;
    for (int i = 0; i < o->n; i++) {
        const sim_fault_item_t *it = &o->item[i];
        if (it->garbage) {
            lcm_publish(r->lcm, CH_STATE, it->bytes, (unsigned)it->len);
            r->n_state++;
            continue;
        }
        hc_arm_state_t m;
        memcpy(&m, it->bytes, sizeof(m));
        if (it->mangle & SIM_FAULT_MANGLE_FREEZE) {
            hc_arm_state_t f;
            memcpy(&f, r->fs.frozen, sizeof(f));
            f.utime = m.utime;
            f.seq = m.seq;
            m = f;
        }
        if (it->mangle & SIM_FAULT_MANGLE_NAN)
            m.theta[0] = (double)NAN;
        if (it->mangle & SIM_FAULT_MANGLE_INF)
            m.theta_dot[1] = (double)INFINITY;
        if (it->mangle & SIM_FAULT_MANGLE_RANGE)
            m.theta[1] = SIM_RUN_FAULT_RANGE_RAD;
        const int news = m.seq > r->max_pub_seq;
        publish_msg(r, &m);
        if (news) {
            *awaited = m;
            fresh = 1;
        }
    }
    return fresh;
}

/* Delayed ARM_COMMANDs that are due at the start of this period. */
static void release_commands(run_t *r)
{
    sim_fault_pass(&r->fc, r->seq, sim_time(r), NULL, &r->fc_out);
    deliver_commands(r, &r->fc_out);
}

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
    status_if_due(r);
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
        status_if_due(r);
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

        prepare_state(r);
        r->period_fresh = 0;
        r->period_brake = 0;
        release_commands(r);
        if (publish_faulted(r, &r->await_msg)) {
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
                    publish_msg(r, &r->await_msg);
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
        status_if_due(r);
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
        release_commands(r);
        if (!r->silenced && !r->dropping) {
            hc_arm_state_t unused;
            prepare_state(r);
            (void)publish_faulted(r, &unused);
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

/* "x0,y0,x1,y1; ..." of n boxes, appended at buf + *used. */
static void append_boxes(const sim_box_t *b, int n, char *buf, size_t len, size_t *used)
{
    for (int i = 0; i < n && *used < len; i++) {
        const int k = snprintf(buf + *used, len - *used, "%s%g,%g,%g,%g", i ? "; " : "", b[i].x0,
                               b[i].y0, b[i].x1, b[i].y1);
        if (k < 0)
            return;
        *used += (size_t)k;
    }
}

/* The obstacles line of the banner: every box of both kinds, the contact, the tau_ext noise. */
static void describe_obstacles(const sim_args_t *a, char *buf, size_t n)
{
    const sim_obstacles_config_t *c = &a->obstacles;
    size_t used = 0;
    int k;
    if (sim_obstacles_count(c) == 0) {
        k = snprintf(buf, n, "no obstacles");
    } else {
        double erp = 0.0, cfm = 0.0;
        sim_contact_erp_cfm(c->stiffness, c->damping, 1.0 / a->physics_hz, &erp, &cfm);
        k = snprintf(buf, n, "obstacles: %d known [", c->n_known);
        if (k < 0 || (size_t)k >= n)
            return;
        used = (size_t)k;
        append_boxes(c->known, c->n_known, buf, n, &used);
        if (used < n)
            used += (size_t)snprintf(buf + used, n - used, "], %d hidden [", c->n_hidden);
        append_boxes(c->hidden, c->n_hidden, buf, n, &used);
        if (used < n)
            snprintf(buf + used, n - used,
                     "], link radius %g,%g m, stiffness %g N/m, damping %g N s/m (ERP %.4g, CFM "
                     "%.4g m/(N s)), friction %g, max penetration %g m",
                     c->link_radius[0], c->link_radius[1], c->stiffness, c->damping, erp, cfm,
                     c->friction, c->max_penetration);
        k = (int)strlen(buf);
    }
    if (k >= 0 && (size_t)k < n)
        snprintf(buf + k, n - (size_t)k, "; tau_ext noise %g N m", a->tau_ext_noise);
}

/* The resolved plant, every value, for the banner (so every sim.log records it). */
static void describe_plant(const sim_args_t *a, const sim_arm_params_t *pp, char *buf, size_t n)
{
    const sim_plant_t *p = &a->plant;
    char wall[300];
    if (a->wall_enabled) {
        double erp = 0.0, cfm = 0.0;
        sim_contact_erp_cfm(a->wall.stiffness, a->wall.damping, 1.0 / a->physics_hz, &erp, &cfm);
        snprintf(wall, sizeof(wall),
                 "wall at end-point x %g m (plane x %g m, tool radius %g m), stiffness %g N/m, "
                 "damping %g N s/m (ERP %.4g, CFM %.4g m/(N s)), friction %g, max penetration "
                 "%g m",
                 a->wall.x, a->wall.x + SIM_TOOL_RADIUS, SIM_TOOL_RADIUS, a->wall.stiffness,
                 a->wall.damping, erp, cfm, a->wall.friction, a->wall.max_penetration);
    } else {
        snprintf(wall, sizeof(wall), "no wall");
    }
    char obst[1400];
    describe_obstacles(a, obst, sizeof(obst));
    snprintf(buf, n,
             "plant %s: scale m1,m2,lc1,lc2,i1,i2 %g,%g,%g,%g,%g,%g (m1 %.6g kg, m2 %.6g kg, "
             "lc1 %.6g m, lc2 %.6g m, i1 %.6g kg m^2, i2 %.6g kg m^2, l1 %g m, l2 %g m), tool "
             "mass +%g kg, joint damping %g,%g N m s/rad, coulomb friction %g,%g N m, encoder "
             "%d bit%s, velocity lag %g ms, current lag %g ms, wrench bias %g,%g N, wrench noise "
             "%g N, torque noise %g N m; command delay %d period%s; drive watchdog %d period%s%s, "
             "dynamic brake %g,%g N m s/rad; %s; %s",
             sim_plant_preset_name(a->plant_preset), p->scale[0], p->scale[1], p->scale[2],
             p->scale[3], p->scale[4], p->scale[5], pp->m1, pp->m2, pp->lc1, pp->lc2, pp->i1,
             pp->i2, pp->l1, pp->l2, p->tool_mass, p->joint_damping[0], p->joint_damping[1],
             p->coulomb[0], p->coulomb[1], (int)p->encoder_bits,
             p->encoder_bits ? "s" : "s (exact angles)", p->velocity_lag_ms, p->current_lag_ms,
             p->wrench_bias[0], p->wrench_bias[1], p->wrench_noise, a->torque_noise,
             (int)a->command_delay, a->command_delay == 1 ? "" : "s", (int)a->drive_timeout_periods,
             a->drive_timeout_periods == 1 ? "" : "s", a->drive_timeout_periods == 0 ? " (off)" : "",
             a->drive_brake[0], a->drive_brake[1], wall, obst);
}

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
    lcm_subscription_t *sub_cmd = lcm_subscribe(r.lcm, CH_COMMAND, on_command, &r);
    lcm_subscription_t *sub_ctl = lcm_subscribe(r.lcm, CH_CONTROL, on_control, &r);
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
    describe_plant(args, &cfg.p, plant, sizeof(plant));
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
    publish_status(&r, 1);

    static const char *const k_names[] = {"RUNNING", "DONE", "BLOWUP", "ERROR"};
    const double wall = now_s() - r.wall_start;
    const sim_wall_t *w = sim_arm_wall(&r.arm);
    char contact[1000] = "";
    int used = 0;
    if (w)
        used = snprintf(contact, sizeof(contact),
                        ", wall: max penetration %.4g m, %llu contact steps, last normal force "
                        "%.4g N",
                        w->max_depth, (unsigned long long)w->contact_steps, w->normal_force);
    const sim_obstacles_t *ob = sim_arm_obstacles(&r.arm);
    if (ob && used >= 0 && (size_t)used < sizeof(contact)) {
        const int k = snprintf(contact + used, sizeof(contact) - (size_t)used,
                               ", obstacles: min clearance %.4g m, %d contact%s (%llu steps), "
                               "max force %.4g N, last force %.4g N, links touched %d,%d, hidden "
                               "touched %d%s",
                               ob->min_clearance, (int)ob->contacts, ob->contacts == 1 ? "" : "s",
                               (unsigned long long)ob->contact_steps, ob->max_force, ob->force,
                               ob->link_touched[0], ob->link_touched[1], ob->hidden_touched,
                               ob->dropped_contacts ? " (contacts dropped: too many)" : "");
        used = k < 0 ? -1 : used + k;
    }
    if (r.cmdq.dropped > 0 && used >= 0 && (size_t)used < sizeof(contact)) {
        const int k = snprintf(contact + used, sizeof(contact) - (size_t)used,
                               ", %llu commands dropped from a full delay queue",
                               (unsigned long long)r.cmdq.dropped);
        used = k < 0 ? -1 : used + k;
    }
    if (r.drive.episodes > 0 && used >= 0 && (size_t)used < sizeof(contact)) {
        static const char *const causes[] = {"none", "watchdog", "request"};
        snprintf(contact + used, sizeof(contact) - (size_t)used,
                 ", drive: %d braking episode%s, latest by %s at t=%.4f s from %.4g,%.4g rad/s, "
                 "%s%.4f s, stopping angle %.4g,%.4g rad",
                 (int)r.drive.episodes, r.drive.episodes == 1 ? "" : "s",
                 causes[r.drive.cause % 3], r.drive.brake_t, r.drive.rate0[0], r.drive.rate0[1],
                 r.drive.rest_t >= 0.0      ? "at rest at t="
                 : r.drive.release_t >= 0.0 ? "released by fresh commands before rest at t="
                                            : "not at rest yet, t=",
                 r.drive.rest_t >= 0.0      ? r.drive.rest_t
                 : r.drive.release_t >= 0.0 ? r.drive.release_t
                                            : sim_time(&r),
                 r.drive.stop_angle[0],
                 r.drive.stop_angle[1]);
    }
    printf("sim: %s (%s): t %.3f s, %llu physics steps, real-time factor %.3g, states %lld, "
           "commands %lld ok / %lld rejected (%lld malformed), %lld timeouts, %lld overruns%s\n",
           k_names[r.status & 3], r.detail, sim_time(&r), (unsigned long long)r.arm.steps,
           wall > 0.0 ? sim_time(&r) / wall : 0.0, (long long)r.n_state,
           (long long)r.commands_received, (long long)r.commands_rejected,
           (long long)r.commands_malformed,
           (long long)r.command_timeouts, (long long)r.overruns, contact);
    {   /* --- signed messages --- */
        const hal_sign_rx_t *x[2] = {&r.rx_control, r.has_wrist ? &r.wrist.rx : NULL};
        for (int i = 0; i < 2; i++)
            if (x[i] != NULL)
                printf("sim: signed %s: %lld accepted, %lld rejected: unsigned %lld, key_id %lld, "
                       "mac %lld, replay %lld, stale %lld\n", x[i]->channel,
                       (long long)x[i]->accepted, (long long)hal_sign_rejected_total(x[i]),
                       (long long)x[i]->rejected[HAL_SIGN_UNSIGNED],
                       (long long)x[i]->rejected[HAL_SIGN_KEY_ID],
                       (long long)x[i]->rejected[HAL_SIGN_MAC],
                       (long long)x[i]->rejected[HAL_SIGN_REPLAY],
                       (long long)x[i]->rejected[HAL_SIGN_STALE]);
    }
    fflush(stdout);
    if (r.has_wrist)
        sim_wrist_run_destroy(&r.wrist);   /* --- wrist --- */
    lcm_unsubscribe(r.lcm, sub_cmd);
    lcm_unsubscribe(r.lcm, sub_ctl);
    lcm_destroy(r.lcm);
    sim_arm_destroy(&r.arm);
    return rc;
}
