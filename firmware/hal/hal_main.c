/*
 * hal_main.c - build/bin/firmware: the host shell around loop_step().
 *
 * realtime: ticks on absolute deadlines (CLOCK_MONOTONIC, TIMER_ABSTIME) and
 *   uses the newest ARM_STATE that arrived since the previous tick; LCM is
 *   serviced with select() on lcm_get_fileno() until shortly before each
 *   deadline. A tick misses its deadline if it finishes after the next
 *   release time; after an overrun of more than one period the missed
 *   releases are skipped (counted) instead of run back to back.
 * lockstep: one tick per new ARM_STATE; a re-sent seq is answered by
 *   re-publishing the previous answer without ticking; an older seq is
 *   dropped (counted as rejected). After the first state, every period of
 *   wall time without one runs a wait tick (loop_input_t.wait_tick) so the
 *   watchdog fires; a wait tick publishes nothing unless it stops the loop.
 *   For bit-identical logs ARM_COMMAND.tick_us is 0 in lockstep (the timing
 *   probe is in CONTROLLER_STATUS).
 * Both: CONTROLLER_STATUS at --status-hz of wall time, and a final one with
 *   is_final = 1 on SIGINT/SIGTERM (exit 0).
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hal/hal_fw.h"
#include "hal/hal_pil.h"
#include "hal/hal_args.h"
#include "hal/hal_clock.h"
#include "hal/hal_config.h"
#include "hal/hal_lcm.h"
#include "hal/hal_opstop.h"
#include "hal/hal_sign.h"
#include "hal/hal_wrist.h"

/* Margin before a deadline where select() hands over to clock_nanosleep(). */
#define WAKE_MARGIN_NS 200000

volatile sig_atomic_t g_quit;

static void on_signal(int sig)
{
    (void)sig;
    g_quit = 1;
}


static fw_t g_fw;   /* one instance, static storage */
static harmonic_t g_field;   /* field mode: the harmonic field (1.3 MB at 256 x 256) */
/* HARMONIC_FIELD message buffers */
int8_t g_cells[HARMONIC_MAX_CELLS];
float g_phi[HARMONIC_MAX_CELLS];
static int32_t g_learned[HNAV_MAX_LEARNED];
/* What g_cells / g_phi were last built from: they are rebuilt only when the field may have
 * changed (harmonic_t.gen, which every setter, the labelling and every relax call that works
 * change), another field or grid size, or another list of learned cells; else the arrays of
 * the last build are published again (building 256 x 256 cells took ~1.3 ms on the
 * firmware's thread). */
static struct {
    int valid;
    const harmonic_t *h;
    uint32_t gen;
    int32_t n_cells, n_learned;
} g_field_built;
hal_wrist_t g_wrist;   /* --- wrist: WRIST_CONFIG (hal_wrist.h) --- */
static hal_sign_key_t g_key;  /* --- signed messages: the bus key (hal_sign.h) --- */
hal_opstop_t g_opstop; /* --- OPERATOR_STOP (hal_opstop.h) --- */

/* A signed operator stop that arrived since the last tick stops the loop (SAFE_STOP,
 * OPERATOR, brake) before the tick runs. */
static void operator_stop(fw_t *fw)
{
    if (hal_opstop_take(&g_opstop)) {
        loop_request_stop(&fw->loop);
    }
}

static int32_t ns_to_us32(int64_t ns)
{
    int64_t us = (ns + 500) / 1000;
    return us > INT32_MAX ? INT32_MAX : (int32_t)us;
}

/* ---- one tick ------------------------------------------------------------- */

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

void fill_command(fw_t *fw, const loop_output_t *out, int64_t utime, int64_t state_seq,
                         int32_t tick_us, hc_arm_command_t *c)
{
    memset(c, 0, sizeof *c);
    c->utime = utime;
    c->seq = fw->cmd_seq++;
    c->state_seq = state_seq;
    for (int i = 0; i < ARM_DOF; i++) {
        c->tau[i] = hal_q16_to_double(out->tau[i]);
        c->theta_d[i] = hal_q16_to_double(out->ref.theta[i]);
        c->theta_dot_d[i] = hal_q16_to_double(out->ref.theta_dot[i]);
        c->x_path[i] = hal_q16_to_double(fw->loop.x_path[i]);
        c->x_cmd[i] = hal_q16_to_double(fw->loop.x_cmd[i]);
        c->tau_ext_hat[i] = hal_q16_to_double(fw->loop.tau_hat[i]);
    }
    c->mode = (int8_t)out->mode;
    c->tick_us = tick_us;
    c->brake = (int8_t)(out->brake != 0);
}

static void note_tick_time(fw_t *fw, int64_t dt_ns)
{
    fw->last_tick_us = ns_to_us32(dt_ns);
    if (fw->last_tick_us > fw->max_tick_us) {
        fw->max_tick_us = fw->last_tick_us;
    }
    fw->hist[fw->last_tick_us < HIST_BINS - 1 ? fw->last_tick_us : HIST_BINS - 1]++;
    fw->timed_ticks++;
    fw->sum_tick_ns += dt_ns;
    if (fw->loop.cfg.field_mode && fw->loop.relax_work > 0) {
        fw->hist_relax[fw->last_tick_us < HIST_BINS - 1 ? fw->last_tick_us : HIST_BINS - 1]++;
        fw->relax_ticks++;
        if (fw->last_tick_us > fw->max_tick_relax_us) {
            fw->max_tick_relax_us = fw->last_tick_us;
        }
    }
}

/* Realtime: how late a tick started after its release time (jitter, make bench). */
static void note_start_late(fw_t *fw, int64_t late_ns)
{
    const int32_t us = ns_to_us32(late_ns < 0 ? 0 : late_ns);
    fw->hist_late[us < HIST_BINS - 1 ? us : HIST_BINS - 1]++;
    fw->late_ticks++;
    if (us > fw->max_late_us) {
        fw->max_late_us = us;
    }
}

/* Smallest duration (us) that at least frac_permille/1000 of the n ticks counted in hist
 * do not exceed. */
static int hist_percentile(const uint32_t *hist, int64_t n, int frac_permille)
{
    int64_t need = (n * frac_permille + 999) / 1000, acc = 0;
    for (int k = 0; k < HIST_BINS; k++) {
        acc += hist[k];
        if (acc >= need && acc > 0) {
            return k;
        }
    }
    return 0;
}

static int tick_percentile(const fw_t *fw, int frac_permille)
{
    return hist_percentile(fw->hist, fw->timed_ticks, frac_permille);
}

/* The same over the ticks that relaxed the field. */
static int relax_percentile(const fw_t *fw, int frac_permille)
{
    return hist_percentile(fw->hist_relax, fw->relax_ticks, frac_permille);
}

/* ---- status ------------------------------------------------------------------ */

/* Rejected by the loop (invalid, stale), by the lockstep HAL (older than the
 * last answer) and by the decoder (malformed payloads). */
static int64_t states_rejected_total(const fw_t *fw)
{
    return fw->loop.states_rejected + fw->hal_rejected + fw->io.states_malformed;
}

void publish_status(fw_t *fw, int is_final)
{
    if (fw->target_m3 && hal_pil_status(fw) != 0) {
        return;                                   /* the board did not answer: no status */
    }
    const loop_t *l = &fw->loop;
    hc_controller_status_t st;
    memset(&st, 0, sizeof st);
    st.utime = l->t_us;
    st.seq = fw->status_seq++;
    st.tick = l->tick;
    st.mode = (int8_t)l->mode;
    st.mode_name = (char *)loop_mode_name(l->mode);
    st.stop_reason = (int8_t)l->stop_reason;
    st.stop_detail = (char *)(l->mode == LOOP_MODE_SAFE_STOP ? l->detail : "");
    st.safe_stops = l->safe_stops;
    st.deadline_misses = fw->deadline_misses;
    st.last_tick_us = fw->last_tick_us;
    st.max_tick_us = fw->max_tick_us;
    st.tick_period_us = l->cfg.period_us;
    st.states_received = l->states_received;
    st.states_rejected = states_rejected_total(fw);
    st.saturations = (int64_t)l->sat.count;
    for (int i = 0; i < ARM_DOF; i++) {
        st.tracking_err[i] = hal_q16_to_double(l->track_err[i]);
    }
    st.path_mode = (int8_t)l->cfg.path_mode;
    st.h0 = hal_q16_to_double(l->comp.cfg.h0_um_per_n) * 1e-6;
    st.h_time_constant = (double)l->comp.cfg.t_us * 1e-6;
    st.h0_bound = l->cfg.path_mode ? hal_q16_to_double(l->bound.inf_sigma_min_um) * 1e-6 : 0.0;
    st.h0_bound_t = l->cfg.path_mode ? hal_q16_to_double(l->bound.t_inf) : 0.0;
    st.h0_satisfies_bound = (int8_t)(l->cfg.path_mode && l->h0_ok);
    st.sigma_min_now = hal_q16_to_double(l->sigma_now_um) * 1e-6;
    st.sigma_min_inf = l->sigma_inf_um == Q16_MAX ? 0.0 : hal_q16_to_double(l->sigma_inf_um) * 1e-6;
    st.normal_force = hal_q16_to_double(l->comp.f_n);
    st.normal_force_filtered = hal_q16_to_double(comp_filtered_force(&l->comp));
    st.compensator_offset = hal_q16_to_double(l->comp.delta);
    st.contact_entries = (int32_t)(l->comp.entries > INT32_MAX ? INT32_MAX : l->comp.entries);
    st.contact_exits = (int32_t)(l->comp.exits > INT32_MAX ? INT32_MAX : l->comp.exits);
    st.field_mode = (int8_t)l->cfg.field_mode;
    if (l->cfg.field_mode) {
        st.field_status = (int8_t)l->field_status;
        st.phi = (double)l->phi / (double)HQ30_ONE;
        for (int i = 0; i < ARM_DOF; i++) {
            st.v_psi[i] = hal_q16_to_double(l->v_psi[i]);
            st.v_phi[i] = hal_q16_to_double(l->v_phi[i]);
            st.v_cmd[i] = hal_q16_to_double(l->v_cmd[i]);
            st.f_ext[i] = hal_q16_to_double(l->f_ext[i]);
        }
        st.contact = (int8_t)l->contact;
        st.contacts = (int32_t)(l->contacts > INT32_MAX ? INT32_MAX : l->contacts);
        st.equipotential_ticks = l->equipotential_ticks;
        st.singular_ticks = l->singular_ticks;
        st.side_flips = (int32_t)(l->side_flips > INT32_MAX ? INT32_MAX : l->side_flips);
        st.virtual_blocks = l->virtual_blocks;
        st.learned_cells = l->nav.n_learned;
        st.field_residual = (double)l->nav.h->residual / (double)HQ30_ONE;
        st.relax_work_max = (int32_t)(l->nav.tick_work_max > INT32_MAX ? INT32_MAX : l->nav.tick_work_max);
        st.relax_budget = (int32_t)l->cfg.nav.tick_budget;
        st.relax_ticks = fw->relax_ticks;
        st.max_tick_relax_us = fw->max_tick_relax_us;
    }
    st.rejected_duplicate = l->rej_duplicate + fw->resends_answered;
    st.rejected_stale = l->rej_stale + fw->hal_rejected;
    st.rejected_time = l->rej_time;
    st.rejected_invalid = l->rej_invalid;
    st.rejected_frozen = l->rej_frozen;
    st.rejected_malformed = fw->io.states_malformed;
    st.recoveries = l->recoveries;
    st.recover_states = l->cfg.recover_states;
    st.stop_latency_ticks = l->stop_latency_ticks;
    st.ref_jump_avoided = hal_q16_to_double(l->ref_jump_avoided);
    st.is_final = (int8_t)is_final;
    st.signed_accepted = g_opstop.rx.accepted;
    for (int i = 0; i < HAL_SIGN_NREASONS; i++) {
        st.signed_rejected[i] = g_opstop.rx.rejected[i];
    }
    hal_lcm_publish_status(&fw->io, &st);
    hal_wrist_publish_repeat(&g_wrist, fw->io.lcm, l->t_us);   /* --- wrist --- */
}

/* HARMONIC_FIELD: the grid, cell types (learned and no-path cells marked), phi. */
void publish_field(fw_t *fw, int is_final)
{
    const loop_t *l = &fw->loop;
    const harmonic_t *h = l->nav.h;
    if (!l->cfg.field_mode || h == NULL) {
        return;
    }
    if (fw->target_m3 && hal_pil_field(fw) != 0) {   /* fills h's figures, g_cells, g_phi */
        return;
    }
    hc_harmonic_field_t m;
    memset(&m, 0, sizeof m);
    m.utime = l->t_us;
    m.seq = fw->field_seq++;
    m.rows = h->rows;
    m.cols = h->cols;
    for (int a = 0; a < 2; a++) {
        m.theta_lo[a] = hal_q16_to_double(l->cfg.nav.cs.lo[a]);
        m.theta_hi[a] = hal_q16_to_double(l->cfg.nav.cs.hi[a]);
        m.start[a] = hal_q16_to_double(l->cfg.field_start[a]);
        m.theta[a] = hal_q16_to_double(l->theta[a]);
    }
    m.k = (double)h->k / (double)HQ30_ONE;
    m.residual = (double)h->residual / (double)HQ30_ONE;
    m.converged = (int8_t)h->converged;
    m.sweeps = h->sweeps;
    m.vcycles = h->vcycles;
    m.work = h->work;
    m.n_cells = h->rows * h->cols;
    const int rebuild = fw->target_m3 || !g_field_built.valid || g_field_built.h != h ||
                        g_field_built.gen != h->gen || g_field_built.n_cells != m.n_cells ||
                        g_field_built.n_learned != l->nav.n_learned;
    if (rebuild) {
        for (int32_t i = 0; i < m.n_cells && !fw->target_m3; i++) {
            const int t = h->cell[i] & 3;
            g_cells[i] = (int8_t)(t == HARMONIC_FREE && harmonic_cell_no_path(h, i) ? 4 : t);
            g_phi[i] = (float)((double)harmonic_cell_phi(h, i) / (double)HQ30_ONE);
        }
        for (int32_t k = 0; k < l->nav.n_learned; k++) {
            g_learned[k] = (int32_t)l->nav.learned[k];
            g_cells[l->nav.learned[k]] = 3;
        }
        /* (the board fills g_cells / g_phi itself on every dump: never cached there) */
        g_field_built.valid = !fw->target_m3;
        g_field_built.h = h;
        g_field_built.gen = h->gen;
        g_field_built.n_cells = m.n_cells;
        g_field_built.n_learned = l->nav.n_learned;
    }
    m.cell = g_cells;
    m.phi = g_phi;
    m.n_learned = l->nav.n_learned;
    m.learned = g_learned;
    m.is_final = (int8_t)is_final;
    hal_lcm_publish_field(&fw->io, &m);
}

void status_if_due(fw_t *fw, int64_t now)
{
    if (fw->target_m3 && fw->args.lockstep && fw->loop.tick > 0) {
        /* the board in lockstep runs 5-50x slower than real time and each status or field
         * dump crosses its link (a few kB/s): once it ticks, the rates are of the controller's
         * time, not of wall time, or the dumps would fill the link and stall the lockstep
         * (before the first tick, while tools/run waits for the first status: wall time) */
        now = fw->start_ns + fw->loop.tick * fw->period_ns;
        if (!fw->rates_on_ticks) {
            fw->rates_on_ticks = 1;
            fw->next_status_ns = now;
            fw->next_field_ns = now;
        }
    }
    if (fw->loop.cfg.field_mode && now >= fw->next_field_ns) {
        publish_field(fw, 0);
        fw->next_field_ns += fw->field_period_ns;
        if (fw->next_field_ns <= now) {
            fw->next_field_ns = now + fw->field_period_ns;
        }
    }
    if (now < fw->next_status_ns) {
        return;
    }
    publish_status(fw, 0);
    fw->next_status_ns += fw->status_period_ns;
    if (fw->next_status_ns <= now) {
        fw->next_status_ns = now + fw->status_period_ns;
    }
}

/* ---- realtime ---------------------------------------------------------------- */

static void run_realtime(fw_t *fw)
{
    int64_t release = hal_now_ns();
    while (!g_quit) {
        hal_lcm_drain(&fw->io);
        loop_input_t in;
        hc_arm_state_t s;
        int64_t state_seq = -1;
        if (hal_lcm_take_state(&fw->io, &s)) {
            hal_state_to_input(&s, &in);
            state_seq = s.seq;
        } else {
            memset(&in, 0, sizeof in);
        }
        const int64_t utime = fw->loop.t_us;
        loop_output_t out;
        hc_arm_command_t c;
        operator_stop(fw);
        const int64_t t0 = hal_now_ns();
        note_start_late(fw, t0 - release);        /* release = this tick's release time */
        loop_step(&fw->loop, &in, &out);
        fill_command(fw, &out, utime, state_seq, fw->last_tick_us, &c);
        hal_wrist_publish_first(&g_wrist, fw->io.lcm, utime);   /* --- wrist: before it --- */
        hal_lcm_publish_command(&fw->io, &c);
        const int64_t t1 = hal_now_ns();
        note_tick_time(fw, t1 - t0);

        release += fw->period_ns;                 /* = this tick's deadline */
        if (t1 > release) {
            fw->deadline_misses++;
        }
        if (t1 > release + fw->period_ns) {       /* more than a period behind: skip */
            int64_t k = (t1 - release) / fw->period_ns;
            release += k * fw->period_ns;
            fw->releases_skipped += k;
        }
        print_mode_change(fw, &out, utime);
        status_if_due(fw, t1);

        for (;;) {
            int64_t rem = release - WAKE_MARGIN_NS - hal_now_ns();
            if (g_quit || rem <= 0) {
                break;
            }
            if (hal_lcm_wait(&fw->io, rem) < 0 && errno == EINTR) {
                continue;
            }
        }
        if (!g_quit) {
            hal_sleep_until_ns(release);
        }
    }
}

/* ---- lockstep ---------------------------------------------------------------- */

/* One lockstep tick, here or (--target m3) on the board, after the signed operator stop
 * that arrived since the last tick (operator_stop, or PIL_STOP to the board). 0, or -1 when
 * the board did not answer (hal_pil.c printed why; fw->failed is set). */
static int lockstep_tick(fw_t *fw, const loop_input_t *in, loop_output_t *out)
{
    if (fw->target_m3) {
        return hal_pil_tick(fw, in, out);
    }
    loop_step(&fw->loop, in, out);
    if (fw->cost_trace != NULL && fw->loop.cfg.field != NULL) {
        const harmonic_count_t *k = &fw->loop.cfg.field->cnt;
        fprintf(fw->cost_trace, "%lld %d %lld %lld %lld %lld %lld %lld %lld\n", (long long)fw->loop.tick,
                in->wait_tick ? 0 : 1,
                (long long)k->rows, (long long)k->runs, (long long)k->simple, (long long)k->simple_check,
                (long long)k->other, (long long)k->label, (long long)k->learn);
    }
    return 0;
}

static void lockstep_stop(fw_t *fw)
{
    if (fw->target_m3) {
        hal_pil_operator_stop(fw);
    } else {
        operator_stop(fw);
    }
}

static void lockstep_state(fw_t *fw, const hc_arm_state_t *s, int64_t *last_tick_ns)
{
    if (fw->have_answer && s->seq == fw->answered_seq) {
        hal_lcm_publish_command(&fw->io, &fw->answer);
        fw->resends_answered++;
        return;
    }
    if (fw->have_answer && s->seq < fw->answered_seq) {
        fw->hal_rejected++;
        return;
    }
    loop_input_t in;
    hal_state_to_input(s, &in);
    loop_output_t out;
    lockstep_stop(fw);
    const int64_t t0 = hal_now_ns();
    if (lockstep_tick(fw, &in, &out) != 0) {
        return;
    }
    fill_command(fw, &out, s->utime, s->seq, 0, &fw->answer);
    hal_wrist_publish_first(&g_wrist, fw->io.lcm, s->utime);   /* --- wrist: before it --- */
    hal_lcm_publish_command(&fw->io, &fw->answer);
    const int64_t t1 = hal_now_ns();
    if (!fw->target_m3) {          /* on the M3 the plugin counts the tick (hal_pil.h) */
        note_tick_time(fw, t1 - t0);
    }
    fw->have_answer = 1;
    fw->answered_seq = s->seq;
    *last_tick_ns = t1;
    print_mode_change(fw, &out, s->utime);
}

static void lockstep_wait_tick(fw_t *fw, int64_t *last_tick_ns)
{
    loop_input_t in;
    memset(&in, 0, sizeof in);
    in.wait_tick = 1;
    loop_output_t out;
    lockstep_stop(fw);
    if (lockstep_tick(fw, &in, &out) != 0) {   /* not timed: no state, nothing published */
        return;
    }
    if (out.mode != fw->prev_mode) {
        hc_arm_command_t c;
        fill_command(fw, &out, fw->answer.utime, -1, 0, &c);
        hal_lcm_publish_command(&fw->io, &c);
    }
    const int64_t t1 = hal_now_ns();
    *last_tick_ns += fw->period_ns;
    if (*last_tick_ns + fw->period_ns <= t1) {
        *last_tick_ns = t1;                       /* descheduled: no burst of wait ticks */
    }
    print_mode_change(fw, &out, fw->answer.utime);
}

static void run_lockstep(fw_t *fw)
{
    int64_t last_tick_ns = 0;
    while (!g_quit && !fw->failed) {
        int64_t now = hal_now_ns();
        int64_t wait = fw->next_status_ns - now;
        if (fw->have_answer) {
            int64_t w = last_tick_ns + fw->period_ns - now;
            if (w < wait) {
                wait = w;
            }
        }
        int rc = hal_lcm_wait(&fw->io, wait);
        hc_arm_state_t s;
        if (rc == 1 && hal_lcm_take_state(&fw->io, &s)) {
            lockstep_state(fw, &s, &last_tick_ns);
        }
        now = hal_now_ns();
        if (fw->have_answer && now >= last_tick_ns + fw->period_ns && !fw->failed) {
            lockstep_wait_tick(fw, &last_tick_ns);
        }
        status_if_due(fw, hal_now_ns());
    }
}

/* ---- main -------------------------------------------------------------------- */

int main(int argc, char **argv)
{
    fw_t *fw = &g_fw;
    char err[512];
    hal_args_rc_t rc = hal_args_parse(argc, argv, &fw->args, err, sizeof err);
    if (rc == HAL_ARGS_HELP) {
        hal_args_usage(stdout);
        return 0;
    }
    if (rc != HAL_ARGS_OK) {
        fprintf(stderr, "firmware: %s\n", err);
        if (argc < 2) {
            hal_args_usage(stderr);
        } else {
            fprintf(stderr, "firmware: see 'firmware --help'\n");
        }
        return 2;
    }
    loop_config_t cfg;
    traj_t traj;
    if (!hal_build_config(&fw->args, &cfg, &traj, &g_field)) {
        return 2;
    }
    if (cfg.path_mode && (int64_t)cfg.period_us > 16 * (int64_t)cfg.comp.t_us) {
        fprintf(stderr, "firmware: --h-time-constant: bad value '%g'; expected at least 1/16 of the "
                "control period (%d us at --rate-hz %d)\n", fw->args.h_time_constant,
                (int)cfg.period_us, (int)fw->args.rate_hz);
        return 2;
    }
    fw->target_m3 = fw->args.target_m3;
    fix_err_t init_rc;
    if (fw->target_m3) {   /* loop_init runs on the board (hal_pil.c); its refusal is told
                            * below as the host's is, after the link's counters */
        const int prc = hal_pil_start(fw, &cfg, &traj);
        if (prc != 0) {
            hal_pil_close(fw);
        }
        if (prc == 1) {
            return 1;
        }
        init_rc = prc == 0 ? FIX_OK : FIX_EDOMAIN;
    } else {
        init_rc = loop_init(&fw->loop, &cfg, &traj);
        const char *trace = getenv("HC_COST_TRACE");
        if (init_rc == FIX_OK && trace != NULL && trace[0] != '\0' && cfg.field_mode) {
            fw->cost_trace = fopen(trace, "w");   /* a developer's instrument: docs/m3_target.md */
            if (fw->cost_trace == NULL) {
                fprintf(stderr, "firmware: HC_COST_TRACE=%s: cannot open for writing: %s\n", trace,
                        strerror(errno));
                return 1;
            }
            fprintf(fw->cost_trace, "# tick state rows runs simple simple_check other label learn (state 1: a state, 0: a wait tick; then the totals so far)\n");
        }
    }
    if (init_rc != FIX_OK) {
        if (cfg.path_mode) {
            fprintf(stderr, "firmware: the configuration was refused by loop_init: the --path must "
                    "stay reachable, away from singular J (|det J| >= 0.01 m^2), inside the joint "
                    "ranges and without crossing theta1 = +-pi, with --elbow %d, at every one of "
                    "%d samples (build/bin/hbound --path ... shows where it leaves the workspace); "
                    "or check gains and timeout\n", (int)cfg.elbow, LOOP_BOUND_SAMPLES);
        } else if (cfg.field_mode) {
            fprintf(stderr, "firmware: the field-mode configuration was refused: %s\n",
                    fw->loop.detail[0] != '\0' ? fw->loop.detail : "check gains and timeout");
        } else {
            fprintf(stderr, "firmware: the configuration was refused by loop_init (check waypoints "
                    "against the joint ranges, gains and timeout)\n");
        }
        return 2;
    }
    if (cfg.field_mode) {
        const hnav_t *n = &fw->loop.nav;
        fprintf(stderr, "firmware: field mode: %d x %d cells over theta1 in [-pi, pi] (bounded), theta3 in [-pi, pi) (periodic), "
                "%d known box(es), %d obstacle cells, %d goal cells, k = %.4g; start (%.4g, %.4g) "
                "rad: relaxed at start to residual %.3g (start quality %.3g) in %lld cell visits (%s), "
                "%lld V-cycles, then inside the ticks to %.3g at %lld cell visits per tick; %s; speed %.4g rad/s, A = [%.4g %.4g; %.4g %.4g] rad/(s N m)\n",
                (int)n->h->rows, (int)n->h->cols, (int)cfg.nav.cs.n_boxes, (int)n->obstacle_cells,
                (int)n->goal_cells, (double)cfg.nav.k / (double)HQ30_ONE,
                hal_q16_to_double(cfg.field_start[0]), hal_q16_to_double(cfg.field_start[1]),
                (double)n->start_residual / (double)HQ30_ONE,
                (double)cfg.nav.start_tol / (double)HQ30_ONE, (long long)n->start_work,
                n->start_converged ? "converged" : "NOT converged: budget spent",
                (long long)n->h->vcycles, (double)cfg.nav.tol / (double)HQ30_ONE,
                (long long)cfg.nav.tick_budget,
                (fw->target_m3 ? fw->start_no_path : harmonic_cell_no_path(n->h, n->start_cell))
                    ? "the start has NO PATH to a goal"
                                                           : "the start has a path to a goal",
                hal_q16_to_double(cfg.nav.speed),
                hal_q16_to_double(cfg.accommodation.a[0]), hal_q16_to_double(cfg.accommodation.a[1]),
                hal_q16_to_double(cfg.accommodation.a[1]), hal_q16_to_double(cfg.accommodation.a[2]));
    }
    if (cfg.path_mode) {
        const loop_t *l = &fw->loop;
        fprintf(stderr, "firmware: path mode: %d end-point waypoints (%.3f s), elbow %d, wall normal "
                "(%.4g, %.4g), H0 = %.6g m/N, T = %.4g s, contact above %.3g N until below %.3g N; "
                "eq. (39): inf sigma_min(J Kp^-1 J^T) along the path = %.6g m/N at t = %.3f s, "
                "sup sigma_max = %.6g m/N: H0 %s the bound\n",
                cfg.path.n, hal_q16_to_double(cfg.path.total), (int)cfg.elbow,
                hal_q16_to_double(cfg.comp.normal[0]), hal_q16_to_double(cfg.comp.normal[1]),
                hal_q16_to_double(cfg.comp.h0_um_per_n) * 1e-6, (double)cfg.comp.t_us * 1e-6,
                hal_q16_to_double(cfg.comp.force_on), hal_q16_to_double(cfg.comp.force_off),
                hal_q16_to_double(l->bound.inf_sigma_min_um) * 1e-6, hal_q16_to_double(l->bound.t_inf),
                hal_q16_to_double(l->bound.sup_sigma_max_um) * 1e-6,
                l->h0_ok ? "satisfies" : "violates");
    }

    if (hal_wrist_setup(&g_wrist, &fw->args) == 2) {   /* --- wrist (a refusal is not fatal) --- */
        return 2;
    }
    {   /* --- signed messages: the bus key (docs/signing.md); a bad key file is fatal --- */
        char path[HAL_SIGN_PATH_MAX];
        if (hal_sign_key_path(fw->args.bus_key, path, sizeof path, err, sizeof err) != 0 ||
            hal_sign_key_load(path, 1, &g_key, err, sizeof err) != 0) {
            fprintf(stderr, "firmware: --bus-key: %s\n", err);
            return 2;
        }
        fprintf(stderr, "firmware: bus key %s (key id %d%s): WRIST_CONFIG signed, OPERATOR_STOP "
                "verified\n", g_key.path, (int)g_key.id, g_key.created ? ", generated now" : "");
        hal_wrist_set_key(&g_wrist, &g_key);
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;                              /* no SA_RESTART: waits return EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    hal_clock_setup();
    if (hal_lcm_open(&fw->io, fw->args.lcm_url) != 0) {   /* its receive thread blocks signals */
        return 2;
    }
    if (hal_opstop_open(&g_opstop, fw->io.lcm, &g_key) != 0) {
        hal_lcm_close(&fw->io);
        return 2;
    }
    fw->period_ns = (int64_t)cfg.period_us * HAL_NS_PER_US;
    fw->status_period_ns = HAL_NS_PER_S / fw->args.status_hz;
    fw->start_ns = hal_now_ns();
    fw->next_status_ns = fw->start_ns + fw->status_period_ns;
    fw->field_period_ns = HAL_NS_PER_S / fw->args.field_hz;
    fw->next_field_ns = fw->start_ns;
    fw->prev_mode = LOOP_MODE_IDLE;
    fw->answered_seq = -1;

    fprintf(stderr, "firmware: clock=%s rate=%d Hz (period %d us) url=%s waypoints=%d (%.3f s) "
            "kp=%.4g,%.4g kv=%.4g,%.4g tau_max=%.4g,%.4g state_timeout=%d ms track_err_max=%.4g rad "
            "status=%d Hz\n",
            fw->args.lockstep ? "lockstep" : "realtime", (int)fw->args.rate_hz, (int)cfg.period_us,
            fw->args.lcm_url, traj.n, hal_q16_to_double(traj.total),
            hal_q16_to_double(cfg.gains.kp[0]), hal_q16_to_double(cfg.gains.kp[1]),
            hal_q16_to_double(cfg.gains.kv[0]), hal_q16_to_double(cfg.gains.kv[1]),
            hal_q16_to_double(cfg.gains.tau_max[0]), hal_q16_to_double(cfg.gains.tau_max[1]),
            (int)fw->args.state_timeout_ms, hal_q16_to_double(cfg.track_err_max),
            (int)fw->args.status_hz);

    int exit_rc = 0;
    if (fw->args.lockstep) {
        run_lockstep(fw);                         /* here or, one tick each, on the board */
    } else if (fw->target_m3) {
        hal_pil_run_realtime(fw);                 /* the board ticks on its own SysTick */
    } else {
        run_realtime(fw);
    }
    exit_rc = fw->failed ? 1 : 0;

    hal_lcm_drain(&fw->io);
    publish_field(fw, 1);
    publish_status(fw, 1);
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
    /* Every timed tick's duration (tools/plot's histogram in lockstep, where tick_us is 0 on
     * the wire): the non-empty 1 us bins as us:count; the last bin holds all longer ticks. */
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
    fprintf(stderr, "firmware: tick histogram us:count");
    for (int k = 0; k < HIST_BINS; k++) {
        if (fw->hist[k] != 0) {
            fprintf(stderr, " %d:%lu", k, (unsigned long)fw->hist[k]);
        }
    }
    fprintf(stderr, "\n");
    if (fw->target_m3) {
        hal_pil_close(fw);
    }
    if (fw->cost_trace != NULL && fclose(fw->cost_trace) != 0) {
        fprintf(stderr, "firmware: HC_COST_TRACE: writing failed: %s\n", strerror(errno));
        exit_rc = exit_rc != 0 ? exit_rc : 1;
    }
    hal_opstop_close(&g_opstop);
    hal_lcm_close(&fw->io);
    return exit_rc;
}
