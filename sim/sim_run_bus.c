/*
 * sim_run_bus.c - the simulator's message handling (sim_run_internal.h): ARM_COMMAND and
 * SIM_CONTROL in (decoded raw, checked, faults applied), ARM_STATE and SIM_STATUS out.
 */
#include "sim_run_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>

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

void run_on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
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

void run_on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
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

void run_publish_status(run_t *r, int is_final)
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

void run_status_if_due(run_t *r)
{
    const double t = now_s();
    if (t >= r->next_status) {
        run_publish_status(r, 0);
        r->next_status += SIM_RUN_STATUS_PERIOD;
        if (r->next_status <= t)
            r->next_status = t + SIM_RUN_STATUS_PERIOD;
    }
}

/* Fill state_msg for the current period (noise drawn once, so a re-send is identical). */
void run_prepare_state(run_t *r)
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
    /* the drives' current sensors: the motor torque with the sensor's offset and noise (its
     * own stream: the other noise is the same whatever this noise is) */
    const sim_plant_t *pl = &r->a->plant;
    for (int i = 0; i < 2; i++)
        m->tau_motor[i] = rd.tau_applied[i] + pl->motor_torque_bias[i] +
                          (pl->motor_torque_noise[i] > 0.0
                               ? pl->motor_torque_noise[i] * sim_rng_gauss(&r->rng_tau_motor)
                               : 0.0);
    int contact = 0;
    sim_arm_truth_take(&r->arm, &m->truth_contact_force, &contact);
    m->truth_contact = (int8_t)contact;
    if (r->a->fault_nan_at >= 0.0 && sim_time(r) >= r->a->fault_nan_at)
        m->theta[0] = (double)NAN;   /* NAN is a float constant */
}

void run_publish_msg(run_t *r, const hc_arm_state_t *m)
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
int run_publish_faulted(run_t *r, hc_arm_state_t *awaited)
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
        run_publish_msg(r, &m);
        if (news) {
            *awaited = m;
            fresh = 1;
        }
    }
    return fresh;
}

/* Delayed ARM_COMMANDs that are due at the start of this period. */
void run_release_commands(run_t *r)
{
    sim_fault_pass(&r->fc, r->seq, sim_time(r), NULL, &r->fc_out);
    deliver_commands(r, &r->fc_out);
}

