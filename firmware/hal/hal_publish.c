/*
 * hal_publish.c - what the host firmware puts on the bus besides its tick loops' sends:
 * ARM_COMMAND filled from a tick's output, CONTROLLER_STATUS, HARMONIC_FIELD (its cell and
 * phi arrays rebuilt only when the field may have changed) and their rates (status_if_due:
 * --status-hz, --field-hz). The same code publishes the board's state for --target m3
 * (hal_pil.c), where fw->loop is the mirror of the board's loop.
 */
#include <string.h>

#include "hal/hal_fw.h"
#include "hal/hal_pil.h"
#include "hal/hal_lcm.h"
#include "hal/hal_opstop.h"
#include "hal/hal_publish.h"
#include "hal/hal_sign.h"
#include "hal/hal_wrist.h"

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

/* ---- ARM_COMMAND ------------------------------------------------------------- */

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

/* ---- status ------------------------------------------------------------------ */

int64_t states_rejected_total(const fw_t *fw)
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

/* ---- field ------------------------------------------------------------------- */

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

/* ---- rates ------------------------------------------------------------------- */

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
