/*
 * pil_wire.c - the leaf lists of what crosses the PIL link (pil_wire.h). Each io_*
 * function walks one struct; with io->pack it writes the leaves, otherwise it reads them
 * into the struct, so both ends use the same order by construction.
 */
#include "pil/pil_wire.h"

#include <string.h>

typedef struct {
    int pack;
    pil_wr_t w;
    pil_rd_t r;
} pil_io_t;

/* One integer leaf of any integer or enum type, as a zigzag varint of its value (the value
 * of an unsigned 32-bit leaf is taken as its int32_t bits, so both ends agree on every width). */
#define LEAF(x)                                                                              \
    do {                                                                                     \
        if (io->pack) {                                                                      \
            pil_put_var(&io->w, sizeof(x) == 8 ? (int64_t)(x) : (int64_t)(int32_t)(x));      \
        } else {                                                                             \
            (x) = (__typeof__(x))pil_get_var(&io->r);                                        \
        }                                                                                    \
    } while (0)
#define ARR(a)                                                                               \
    do {                                                                                     \
        for (size_t i_ = 0; i_ < sizeof(a) / sizeof((a)[0]); i_++) {                         \
            LEAF((a)[i_]);                                                                   \
        }                                                                                    \
    } while (0)

static void io_bytes(pil_io_t *io, void *p, size_t n)
{
    if (io->pack) {
        pil_put_bytes(&io->w, p, n);
    } else {
        pil_get_bytes(&io->r, p, n);
    }
}

static void io_traj(pil_io_t *io, traj_t *t)
{
    for (int k = 0; k < TRAJ_MAX_WAYPOINTS; k++) {
        ARR(t->wp[k].theta);
        LEAF(t->wp[k].duration);
        ARR(t->r1[k]);
        ARR(t->r2[k]);
    }
    LEAF(t->n);
    LEAF(t->total);
    ARR(t->end_us);
}

static void io_nav_config(pil_io_t *io, hnav_config_t *n)
{
    hcs_config_t *c = &n->cs;
    LEAF(n->rows);
    LEAF(n->cols);
    LEAF(c->l1);
    LEAF(c->l2);
    ARR(c->link_radius);
    ARR(c->lo);
    ARR(c->hi);
    LEAF(c->wrap);
    ARR(c->limit_lo);
    ARR(c->limit_hi);
    LEAF(c->det_min);
    for (int b = 0; b < HCS_MAX_BOXES; b++) {
        LEAF(c->boxes[b].x_min);
        LEAF(c->boxes[b].y_min);
        LEAF(c->boxes[b].x_max);
        LEAF(c->boxes[b].y_max);
    }
    LEAF(c->n_boxes);
    for (int s = 0; s < HCS_MAX_SEGMENTS; s++) {
        LEAF(c->segs[s].ax);
        LEAF(c->segs[s].ay);
        LEAF(c->segs[s].bx);
        LEAF(c->segs[s].by);
        LEAF(c->segs[s].radius);
    }
    LEAF(c->n_segs);
    LEAF(n->goal_ws);
    LEAF(n->n_goals);
    for (int g = 0; g < HNAV_MAX_GOALS; g++) {
        ARR(n->goal[g]);
    }
    LEAF(n->goal_radius);
    LEAF(n->k);
    LEAF(n->start_tol);
    LEAF(n->tol);
    LEAF(n->start_budget);
    LEAF(n->tick_budget);
    LEAF(n->tick_cost);
    LEAF(n->speed);
    LEAF(n->slow_radius);
}

static void io_setup(pil_io_t *io, void *obj)
{
    pil_setup_t *s = obj;
    loop_config_t *c = &s->cfg;
    LEAF(c->period_us);
    LEAF(c->state_timeout_us);
    ARR(c->theta_min);
    ARR(c->theta_max);
    LEAF(c->theta_dot_max);
    LEAF(c->track_err_max);
    LEAF(c->goal_tol);
    LEAF(c->goal_rate_tol);
    LEAF(c->arm.l1);
    LEAF(c->arm.l2);
    LEAF(c->arm.m1);
    LEAF(c->arm.m2);
    LEAF(c->arm.lc1);
    LEAF(c->arm.lc2);
    LEAF(c->arm.i1);
    LEAF(c->arm.i2);
    ARR(c->gains.kp);
    ARR(c->gains.kv);
    ARR(c->gains.tau_max);
    LEAF(c->path_mode);
    io_traj(io, &c->path);
    LEAF(c->elbow);
    LEAF(c->comp.h0_um_per_n);
    LEAF(c->comp.t_us);
    LEAF(c->comp.period_us);
    ARR(c->comp.normal);
    LEAF(c->comp.force_on);
    LEAF(c->comp.force_off);
    LEAF(c->comp.delta_max);
    LEAF(c->field_mode);
    io_nav_config(io, &c->nav);
    ARR(c->field_start);
    ARR(c->accommodation.a);
    LEAF(c->contact_sensing);
    LEAF(c->observer_gain);
    LEAF(c->current_lag_us);
    LEAF(c->tau_filter_us);
    LEAF(c->reflex_on);
    LEAF(c->reflex_gain);
    LEAF(c->reflex_stop_us);
    LEAF(c->following_force);
    LEAF(c->reflex_min_us);
    LEAF(c->reflex_max_us);
    LEAF(c->contact_on);
    LEAF(c->contact_off);
    LEAF(c->release_us);
    LEAF(c->learn_us);
    LEAF(c->leash);
    LEAF(c->accel_max);
    LEAF(c->stuck_us);
    LEAF(c->stuck_dist);
    LEAF(c->recover_states);
    LEAF(c->frozen_states);
    LEAF(c->frozen_rate);
    io_traj(io, &s->traj);
    LEAF(s->realtime);
}

static void io_input(pil_io_t *io, void *obj)
{
    loop_input_t *in = obj;
    LEAF(in->present);
    LEAF(in->seq);
    LEAF(in->utime);
    LEAF(in->conv_err);
    LEAF(in->conv_field);
    LEAF(in->wait_tick);
    ARR(in->theta);
    ARR(in->theta_dot);
    ARR(in->wrench);
    ARR(in->tau_ext);
    ARR(in->tau_motor);
}

static void io_ref(pil_io_t *io, arm_ref_t *r)
{
    ARR(r->theta);
    ARR(r->theta_dot);
    ARR(r->theta_ddot);
}

static void io_output(pil_io_t *io, void *obj)
{
    pil_output_t *o = obj;
    LEAF(o->utime);
    LEAF(o->state_seq);
    LEAF(o->tick);
    ARR(o->out.tau);
    io_ref(io, &o->out.ref);
    LEAF(o->out.mode);
    LEAF(o->out.stop_reason);
    LEAF(o->out.brake);
    ARR(o->x_path);
    ARR(o->x_cmd);
    ARR(o->tau_hat);
    LEAF(o->relax_work);
    LEAF(o->missed);
    if (o->out.mode == LOOP_MODE_SAFE_STOP) {   /* the detail only where it says something */
        io_bytes(io, o->detail, sizeof o->detail);
        if (!io->pack) {
            o->detail[sizeof o->detail - 1] = '\0';
        }
    } else if (!io->pack) {
        o->detail[0] = '\0';
    }
    if (!io->pack) {
        o->out.stop_detail = o->detail;
    }
}

/* The loop_t leaves behind the status (hal_publish.c publish_status; hal_report.c
 * print_mode_change and the exit lines). */
static void io_status(pil_io_t *io, loop_t *l, harmonic_t *h, int32_t *start_no_path)
{
    LEAF(l->mode);
    LEAF(l->stop_reason);
    LEAF(l->tick);
    LEAF(l->t_us);
    LEAF(l->last_state_t_us);
    LEAF(l->last_seq);
    LEAF(l->have_state);
    ARR(l->theta);
    ARR(l->theta_dot);
    ARR(l->track_err);
    LEAF(l->safe_stops);
    LEAF(l->states_received);
    LEAF(l->states_rejected);
    LEAF(l->torque_clamps);
    LEAF(l->sat.count);
    LEAF(l->traj_t_us);
    LEAF(l->wait_ticks);
    LEAF(l->last_input_bad);
    io_ref(io, &l->ref);
    ARR(l->tau);
    io_bytes(io, l->detail, sizeof l->detail);
    if (!io->pack) {
        l->detail[sizeof l->detail - 1] = '\0';
    }
    LEAF(l->comp.one_minus_a);
    LEAF(l->comp.g);
    LEAF(l->comp.f_n);
    LEAF(l->comp.delta);
    LEAF(l->comp.contact);
    LEAF(l->comp.entries);
    LEAF(l->comp.exits);
    LEAF(l->comp.clamps);
    ARR(l->wrench);
    ARR(l->x_path);
    ARR(l->x_cmd);
    LEAF(l->bound.inf_sigma_min_um);
    LEAF(l->bound.sup_sigma_max_um);
    LEAF(l->bound.t_inf);
    LEAF(l->bound.n);
    LEAF(l->h0_ok);
    LEAF(l->sigma_now_um);
    LEAF(l->sigma_inf_um);
    LEAF(l->nav.goal_cells);
    LEAF(l->nav.obstacle_cells);
    LEAF(l->nav.start_cell);
    LEAF(l->nav.start_converged);
    LEAF(l->nav.start_work);
    LEAF(l->nav.start_residual);
    LEAF(l->nav.n_learned);
    LEAF(l->nav.tick_work_max);
    ARR(l->tau_ext);
    ARR(l->f_ext);
    ARR(l->v_cmd);
    ARR(l->v_psi);
    ARR(l->v_phi);
    LEAF(l->phi);
    LEAF(l->field_status);
    LEAF(l->contact);
    LEAF(l->eq_side);
    LEAF(l->contacts);
    LEAF(l->equipotential_ticks);
    LEAF(l->singular_ticks);
    LEAF(l->leash_ticks);
    LEAF(l->side_flips);
    LEAF(l->virtual_blocks);
    LEAF(l->field_lost_ticks);
    LEAF(l->relax_work);
    LEAF(l->rej_stale);
    LEAF(l->rej_duplicate);
    LEAF(l->rej_time);
    LEAF(l->rej_invalid);
    LEAF(l->rej_frozen);
    LEAF(l->recoveries);
    LEAF(l->stop_latency_ticks);
    LEAF(l->ref_jump_avoided);
    LEAF(*start_no_path);
    if (h != NULL) {
        LEAF(h->rows);
        LEAF(h->cols);
        LEAF(h->k);
        LEAF(h->residual);
        LEAF(h->converged);
        LEAF(h->work);
        LEAF(h->sweeps);
        LEAF(h->vcycles);
        LEAF(h->relabels);
    }
}

static void io_field_head(pil_io_t *io, void *obj)
{
    pil_field_head_t *f = obj;
    LEAF(f->t_us);
    LEAF(f->rows);
    LEAF(f->cols);
    LEAF(f->k);
    LEAF(f->residual);
    LEAF(f->converged);
    LEAF(f->sweeps);
    LEAF(f->vcycles);
    LEAF(f->work);
    LEAF(f->n_learned);
    ARR(f->theta);
}

/* One packing and one unpacking for every walker. Packing only reads through obj (each
 * walker writes only when !io->pack). */
typedef void (*pil_walk_t)(pil_io_t *io, void *obj);

static size_t pack(pil_walk_t walk, const void *obj, uint8_t *buf, size_t n)
{
    pil_io_t io = { .pack = 1 };
    pil_wr_init(&io.w, buf, n);
    walk(&io, (void *)(uintptr_t)obj);
    return io.w.ok ? io.w.at : 0;
}

/* 1 if buf holds exactly one packed obj (zeroed first: a refused one is all zero). */
static int unpack(pil_walk_t walk, void *obj, size_t size, const uint8_t *buf, size_t n)
{
    pil_io_t io = { .pack = 0 };
    memset(obj, 0, size);
    pil_rd_init(&io.r, buf, n);
    walk(&io, obj);
    return io.r.ok && io.r.at == io.r.n;
}

size_t pil_setup_pack(const pil_setup_t *s, uint8_t *buf, size_t n)
{
    return pack(io_setup, s, buf, n);
}

int pil_setup_unpack(const uint8_t *buf, size_t n, pil_setup_t *s)
{
    const int ok = unpack(io_setup, s, sizeof *s, buf, n);
    s->cfg.field = NULL;
    return ok;
}

size_t pil_input_pack(const loop_input_t *in, uint8_t *buf, size_t n)
{
    return pack(io_input, in, buf, n);
}

int pil_input_unpack(const uint8_t *buf, size_t n, loop_input_t *in)
{
    return unpack(io_input, in, sizeof *in, buf, n);
}

size_t pil_output_pack(const pil_output_t *o, uint8_t *buf, size_t n)
{
    return pack(io_output, o, buf, n);
}

int pil_output_unpack(const uint8_t *buf, size_t n, pil_output_t *o)
{
    return unpack(io_output, o, sizeof *o, buf, n);
}

size_t pil_field_head_pack(const pil_field_head_t *f, uint8_t *buf, size_t n)
{
    return pack(io_field_head, f, buf, n);
}

int pil_field_head_unpack(const uint8_t *buf, size_t n, pil_field_head_t *f)
{
    return unpack(io_field_head, f, sizeof *f, buf, n);
}

/* The status walks the loop and its field (and a derived flag), so it has a pair of its own;
 * unpacking fills the mirror's listed leaves only (the rest of the mirror is the host's). */
size_t pil_status_pack(const loop_t *l, uint8_t *buf, size_t n)
{
    loop_t *lv = (loop_t *)(uintptr_t)l;
    harmonic_t *h = l->cfg.field_mode ? l->nav.h : NULL;
    int32_t no_path = h != NULL && l->nav.start_cell >= 0
                          ? (int32_t)harmonic_cell_no_path(h, l->nav.start_cell) : 0;
    pil_io_t io = { .pack = 1 };
    pil_wr_init(&io.w, buf, n);
    io_status(&io, lv, h, &no_path);
    return io.w.ok ? io.w.at : 0;
}

int pil_status_unpack(const uint8_t *buf, size_t n, loop_t *mirror, int32_t *start_no_path)
{
    pil_io_t io = { .pack = 0 };
    pil_rd_init(&io.r, buf, n);
    io_status(&io, mirror, mirror->cfg.field_mode ? mirror->nav.h : NULL, start_no_path);
    return io.r.ok && io.r.at == io.r.n;
}
