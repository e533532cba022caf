/*
 * harmonic_label.c - which free cells can reach a goal (Connolly & Grupen
 * 1992, section 3.2, Conjecture 1: no path), kept up to date as obstacles are
 * learned at run time, inside the tick's cost limit.
 *
 * REACHED = 4-connected (with wrap) through FREE cells to a GOAL. Unreached
 * free cells hold exactly 1 in both fields (phi = 1, grad phi = 0: NO_PATH).
 *
 * The labelling: forward and backward raster passes, each marking a free cell
 * with a marked neighbour, until a pass marks nothing: no queue (no RAM beyond
 * the cell bytes); each pair of passes follows at least two monotone legs of
 * any corridor, so a map needs about (number of corridor turns) passes. It
 * marks a separate bit (HCELL_NEWREACH) while the old REACHED flags stay in
 * force, and is resumable at any cell: harmonic_label_step() does as many
 * cells as a cost limit covers (HCOST_LABEL each), so on the target it is
 * spread over ticks. Its last phase, row by row, makes the new flags the
 * REACHED flags, sets the boundary values (obstacles and unreached cells 1,
 * goals 0) and the row kernels' run classes of that row. harmonic_label()
 * runs all of it at once (setup, or a topology change without a cost limit).
 *
 * A learned obstacle (harmonic_add_obstacle) usually needs no labelling: if
 * the reached 4-neighbours of the new obstacle cell all lie on one arc of
 * reached cells of its 8-ring, every path through the cell can go round it
 * (the cell is "simple" in the sense of digital topology), so no cell loses
 * its path and the REACHED flags stay exact. Then only the cell itself (now 1)
 * and the run classes of its row and the two next to it change: a few
 * thousand instructions on the M3 instead of 2.95 M for the full labelling and
 * the multigrid rebuild. Otherwise the resumable labelling starts; until it
 * finishes the arm steers by the field as it is, the new obstacle already at 1
 * in it (the relaxation waits: the labelling takes the tick's cost first), and
 * NO_PATH is reported once the labelling has finished.
 */
#include "harmonic/harmonic_cost.h"
#include "harmonic/harmonic_internal.h"

#define LAB_NONE 0
#define LAB_INIT 1
#define LAB_PASS 2
#define LAB_FINISH 3

static void label_start(harmonic_t *h)
{
    h->lab.phase = LAB_INIT;
    h->lab.dir = 0;
    h->lab.changed = 0;
    h->lab.q = 0;
}

/* Cell i marked in the labelling's new flags: goals, and free cells with a marked neighbour. */
static int pass_cell(harmonic_t *h, int32_t i)
{
    uint8_t ci = h->cell[i];
    if (hcell_type(ci) != HARMONIC_FREE || (ci & HCELL_NEWREACH) != 0u) {
        return 0;
    }
    int32_t nb[4];
    /* cols >= 1 (harmonic_init); the analyzer does not see n = rows * cols > 0 imply it */
    /* NOLINTNEXTLINE(clang-analyzer-core.DivideZero) */
    hnbrs(h, i / h->cols, i % h->cols, nb);
    for (int k = 0; k < 4; k++) {
        if (nb[k] >= 0 && (h->cell[nb[k]] & HCELL_NEWREACH) != 0u) {
            h->cell[i] = (uint8_t)(ci | HCELL_NEWREACH);
            return 1;
        }
    }
    return 0;
}

/* The new flags of row r in force: REACHED, SOURCE, the boundary values, the run classes. */
static void finish_row(harmonic_t *h, int32_t r)
{
    for (int32_t i = r * h->cols; i < (r + 1) * h->cols; i++) {
        uint8_t ci = h->cell[i];
        unsigned t = hcell_type(ci);
        uint8_t nc = (uint8_t)t;
        if ((ci & HCELL_NEWREACH) != 0u) {
            nc |= HCELL_REACHED;
        }
        if (i == h->source) {
            nc |= HCELL_SOURCE;
        }
        h->cell[i] = nc;
        /* unreached free cells and obstacles: both fields at the boundary value 1 */
        if ((t == HARMONIC_FREE && (nc & HCELL_REACHED) == 0u) || t == HARMONIC_OBSTACLE) {
            h->phi_d[i] = HQ30_ONE;
            h->phi_n[i] = HQ30_ONE;
        } else if (t == HARMONIC_GOAL) {
            h->phi_d[i] = 0;
            h->phi_n[i] = 0;
        }
    }
    if (h->source >= r * h->cols && h->source < (r + 1) * h->cols) {
        h->phi_n[h->source] = HQ30_ONE;
    }
    harmonic_kernel_runs_rows(h, r, r);
}

int64_t harmonic_label_step(harmonic_t *h, int64_t cost_left)
{
    const int32_t n = h->rows * h->cols;
    int64_t spent = 0;
    while (h->lab.phase != LAB_NONE) {
        if (h->lab.phase == LAB_INIT || h->lab.phase == LAB_PASS) {
            if (spent + HCOST_LABEL > cost_left) {
                break;
            }
            int32_t i = h->lab.dir == 0 ? h->lab.q : n - 1 - h->lab.q;
            if (h->lab.phase == LAB_INIT) {
                uint8_t ci = (uint8_t)(h->cell[i] & ~HCELL_NEWREACH);
                h->cell[i] = hcell_type(ci) == HARMONIC_GOAL ? (uint8_t)(ci | HCELL_NEWREACH) : ci;
            } else if (pass_cell(h, i)) {
                h->lab.changed = 1;
            }
            spent += HCOST_LABEL;
            h->cnt.label++;
            if (++h->lab.q < n) {
                continue;
            }
            h->lab.q = 0;
            if (h->lab.phase == LAB_INIT) {
                h->lab.phase = LAB_PASS;
                h->lab.changed = 0;
            } else if (h->lab.changed) {
                h->lab.changed = 0;
                h->lab.dir ^= 1u;
            } else {
                h->lab.phase = LAB_FINISH;
                h->lab.dir = 0;
            }
            continue;
        }
        /* LAB_FINISH, one row at a time */
        const int64_t row_cost = (int64_t)HCOST_LABEL * h->cols;
        if (spent + row_cost > cost_left) {
            break;
        }
        finish_row(h, h->lab.q);
        spent += row_cost;
        h->cnt.label += h->cols;
        h->gen++;                  /* values of this row changed: sample caches start afresh */
        if (++h->lab.q < h->rows) {
            continue;
        }
        h->lab.phase = LAB_NONE;
        h->lab.q = 0;
        h->topo_dirty = 0;
        h->relabels++;
#if HARMONIC_WITH_MULTIGRID
        h->mg_dirty = 1;
#endif
        hinvalidate(h);
    }
    return spent;
}

void harmonic_label(harmonic_t *h)
{
    label_start(h);
    (void)harmonic_label_step(h, INT64_MAX);
}

void harmonic_label_begin(harmonic_t *h)
{
    label_start(h);
}

void harmonic_learn_row(harmonic_t *h, int32_t r)
{
    const int wy = (h->wrap & HARMONIC_WRAP_Y) != 0u;
    const int32_t ru = hnb(r, -1, h->rows, wy), rd = hnb(r, 1, h->rows, wy);
    harmonic_kernel_runs_rows(h, r, r);
    if (ru >= 0 && ru != r) {
        harmonic_kernel_runs_rows(h, ru, ru);
    }
    if (rd >= 0 && rd != r && rd != ru) {
        harmonic_kernel_runs_rows(h, rd, rd);
    }
    h->cnt.learn++;
}

int harmonic_label_pending(const harmonic_t *h)
{
    return h->lab.phase != LAB_NONE;
}

/* 1 if every reached 4-neighbour of (r, c) lies on one arc of reached cells of the 8-ring
 * around it (ring order N, NE, E, SE, S, SW, W, NW: consecutive cells are 4-neighbours, so
 * an arc is a 4-connected chain that avoids (r, c)). 0 on a grid too small for a ring. */
static int ring_simple(const harmonic_t *h, int32_t r, int32_t c)
{
    static const int8_t dr[8] = { -1, -1, 0, 1, 1, 1, 0, -1 };
    static const int8_t dc[8] = { 0, 1, 1, 1, 0, -1, -1, -1 };
    if (h->rows < 3 || h->cols < 3) {
        return 0;
    }
    int open[8];
    int closed_at = -1;
    for (int k = 0; k < 8; k++) {
        int32_t rr = hnb(r, dr[k], h->rows, (h->wrap & HARMONIC_WRAP_Y) != 0u);
        int32_t cc = hnb(c, dc[k], h->cols, (h->wrap & HARMONIC_WRAP_X) != 0u);
        open[k] = rr >= 0 && cc >= 0 && (h->cell[rr * h->cols + cc] & HCELL_REACHED) != 0u;
        if (!open[k]) {
            closed_at = k;
        }
    }
    if (closed_at < 0) {
        return 1;                       /* the whole ring is reached: one cycle */
    }
    int arcs = 0, has4 = 0;
    for (int j = 1; j <= 8; j++) {      /* from just after a closed cell, round to it */
        int k = (closed_at + j) & 7;
        if (open[k]) {
            has4 |= (k & 1) == 0;       /* even positions are the 4-neighbours */
        } else {
            arcs += has4;
            has4 = 0;
        }
    }
    return arcs <= 1;
}

fix_err_t harmonic_add_obstacle(harmonic_t *h, int32_t r, int32_t c)
{
    if (r < 0 || c < 0 || r >= h->rows || c >= h->cols ||
        hcell_type(h->cell[r * h->cols + c]) != HARMONIC_FREE) {
        return FIX_EDOMAIN;
    }
    const int32_t i = r * h->cols + c;
    if (h->topo_dirty || i == h->source) {
        /* the general path: the next relax labels (and the source goes) */
        return harmonic_set_cell(h, r, c, HARMONIC_OBSTACLE);
    }
    const int keeps_paths = (h->cell[i] & HCELL_REACHED) == 0u || ring_simple(h, r, c);
    h->cell[i] = (uint8_t)HARMONIC_OBSTACLE;
    h->phi_d[i] = HQ30_ONE;
    h->phi_n[i] = HQ30_ONE;
    if (keeps_paths && h->lab.phase == LAB_NONE && h->n_learn_rows < HARMONIC_LEARN_ROWS) {
        h->learn_row[h->n_learn_rows++] = r;   /* the next relax call redoes the run classes */
        h->local_learns++;
    } else {
        /* a path may be cut (or a labelling is pending, which may have passed here, or too
         * many are waiting): the labelling, whose last phase redoes every row's classes */
        label_start(h);
    }
#if HARMONIC_WITH_MULTIGRID
    h->mg_dirty = 1;
#endif
    hinvalidate(h);
    return FIX_OK;
}
