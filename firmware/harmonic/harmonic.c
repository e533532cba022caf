/*
 * harmonic.c - grid setup, component labelling, and the resumable relaxation
 * engine (Jacobi, red-black SOR, dispatch to the multigrid V-cycle).
 *
 * Scaling and overflow (all kernels): field values are Q1.30 in [0, 2^30]
 * (projected, see harmonic.h). A neighbour sum is <= 4 * 2^30 = 2^32 in int64;
 * sum - den * phi is within +-2^32; the SOR step delta * omega (|delta| <=
 * 2^30, omega_q24 < 2^25) is < 2^55; the projected result fits int32 by
 * construction. Nothing here can saturate; the fix_sat_t counter stays 0.
 */
#include <string.h>

#include "harmonic/harmonic_cost.h"
#include "harmonic/harmonic_internal.h"

#define PHASE_IDLE 0
#define PHASE_SWEEP 1
#define PHASE_CHECK 2

/* pi in Q2.30 (3.14159265 * 2^30, rounded). */
#define HQ30_PI 3373259426LL

static uint64_t isqrt_u64(uint64_t x)
{
    return fix_isqrt_u64(x);
}

int32_t harmonic_omega_opt(int32_t rows, int32_t cols, int neumann)
{
    /* sigma = pi * sqrt((a^2 + b^2) / 2) / (a b), a = rows + 1, b = cols + 1:
     * sqrt(1 - rho^2) for the Jacobi spectral radius
     * rho = (cos(pi/a) + cos(pi/b)) / 2, to second order in 1/a, 1/b;
     * halved for the Neumann field. omega = 2 / (1 + sigma). All in
     * integers: sqrt in Q16, sigma in Q30. */
    int64_t a = (int64_t)rows + 1, b = (int64_t)cols + 1;
    uint64_t x = (uint64_t)((a * a + b * b) << 31);         /* ((a^2+b^2)/2) in Q32 */
    uint64_t rt = isqrt_u64(x);                             /* Q16 */
    int64_t sigma = (int64_t)((HQ30_PI * (int64_t)rt) / (a * b)) >> 16; /* Q30 */
    if (neumann) {
        sigma >>= 1;
    }
    if (sigma > HQ30_ONE) {
        sigma = HQ30_ONE;
    }
    /* omega in Q24 = 2 * 2^24 * 2^30 / (2^30 + sigma) */
    int64_t om = (((int64_t)2 << 54) + (((int64_t)HQ30_ONE + sigma) >> 1)) / ((int64_t)HQ30_ONE + sigma);
    if (om >= ((int64_t)2 << 24)) {
        om = ((int64_t)2 << 24) - 1;
    }
    if (om < ((int64_t)1 << 24)) {
        om = (int64_t)1 << 24;
    }
    return (int32_t)om;
}

fix_err_t harmonic_init(harmonic_t *h, int32_t rows, int32_t cols, uint8_t wrap)
{
    if (rows < 1 || cols < 1 || rows > HARMONIC_MAX_DIM || cols > HARMONIC_MAX_DIM ||
        (wrap & ~(unsigned)(HARMONIC_WRAP_X | HARMONIC_WRAP_Y)) != 0u) {
        return FIX_EDOMAIN;
    }
    h->rows = rows;
    h->cols = cols;
    h->wrap = wrap;
    h->source = -1;
    int32_t n = rows * cols;
    for (int32_t i = 0; i < n; i++) {
        h->cell[i] = HARMONIC_FREE;
        h->phi_d[i] = HQ30_ONE;
        h->phi_n[i] = HQ30_ONE;
    }
    h->k = HQ30_RATIO(98, 100);
    h->tol = HQ30_RATIO(1, 1000000);
    h->omega_q24[0] = harmonic_omega_opt(rows, cols, 0);
    h->omega_q24[1] = harmonic_omega_opt(rows, cols, 1);
    h->solver = HARMONIC_SOR;
    h->topo_dirty = 1;
    h->residual = HQ30_ONE;
    h->estimate = HQ30_ONE;
    h->cur.phase = PHASE_IDLE;
    h->cur.field = 0;
    h->cur.colour = 0;
    h->cur.r = 0;
    h->cur.c = 0;
    h->cur.est = 0;
    h->cur.chk = 0;
    h->converged = 0;
    h->gen++;                /* (any value: a cache of an earlier field must not match) */
    h->work = 0;
    h->sweeps = 0;
    h->vcycles = 0;
    h->checks = 0;
    h->clamps = 0;
    h->relabels = 0;
    h->local_learns = 0;
    h->cost = 0;
    h->n_learn_rows = 0;
    memset(&h->cnt, 0, sizeof h->cnt);
    h->lab.phase = 0;
    h->lab.dir = 0;
    h->lab.changed = 0;
    h->lab.q = 0;
    h->sat.count = 0;
#if !HARMONIC_KERNEL_COMPACT
    h->plain_kernels = 0;
#endif
#if HARMONIC_WITH_MULTIGRID
    h->mg_nlevels = 1;
    h->mg_cost = 0;
    h->mg_dirty = 1;
#if !HARMONIC_KERNEL_COMPACT
    h->mg_generic = 0;
#endif
#endif
    return FIX_OK;
}

fix_err_t harmonic_set_cell(harmonic_t *h, int32_t r, int32_t c, harmonic_cell_t t)
{
    if (r < 0 || c < 0 || r >= h->rows || c >= h->cols ||
        (t != HARMONIC_FREE && t != HARMONIC_OBSTACLE && t != HARMONIC_GOAL)) {
        return FIX_EDOMAIN;
    }
    int32_t i = r * h->cols + c;
    if (hcell_type(h->cell[i]) == (unsigned)t) {
        return FIX_OK;
    }
    if (t != HARMONIC_FREE && i == h->source) {
        h->source = -1;
    }
    h->cell[i] = (uint8_t)t;
    if (t == HARMONIC_OBSTACLE) {
        h->phi_d[i] = HQ30_ONE;
        h->phi_n[i] = HQ30_ONE;
    } else if (t == HARMONIC_GOAL) {
        h->phi_d[i] = 0;
        h->phi_n[i] = 0;
    }
    h->topo_dirty = 1;
    hinvalidate(h);
    return FIX_OK;
}

harmonic_cell_t harmonic_get_cell(const harmonic_t *h, int32_t r, int32_t c)
{
    if (r < 0 || c < 0 || r >= h->rows || c >= h->cols) {
        return HARMONIC_OBSTACLE;
    }
    return (harmonic_cell_t)hcell_type(h->cell[r * h->cols + c]);
}

fix_err_t harmonic_set_source(harmonic_t *h, int32_t r, int32_t c)
{
    if (r == -1) {
        h->source = -1;
        h->topo_dirty = 1;
        hinvalidate(h);
        return FIX_OK;
    }
    if (r < 0 || c < 0 || r >= h->rows || c >= h->cols ||
        hcell_type(h->cell[r * h->cols + c]) != HARMONIC_FREE) {
        return FIX_EDOMAIN;
    }
    h->source = r * h->cols + c;
    h->phi_n[h->source] = HQ30_ONE;
    h->topo_dirty = 1;
    hinvalidate(h);
    return FIX_OK;
}

fix_err_t harmonic_set_k(harmonic_t *h, hq30_t k)
{
    if (k < 0 || k > HQ30_ONE) {
        return FIX_EDOMAIN;
    }
    if (k != h->k) {
        h->k = k;
        hinvalidate(h);
#if HARMONIC_WITH_MULTIGRID
        h->mg_dirty = 1;   /* the V-cycle cost depends on the relaxed fields */
#endif
    }
    return FIX_OK;
}

fix_err_t harmonic_set_tol(harmonic_t *h, hq30_t tol)
{
    if (tol <= 0) {
        return FIX_EDOMAIN;
    }
    h->tol = tol;
    hinvalidate(h);
    return FIX_OK;
}

fix_err_t harmonic_set_solver(harmonic_t *h, harmonic_solver_t s)
{
    if (s != HARMONIC_JACOBI && s != HARMONIC_SOR && s != HARMONIC_MULTIGRID) {
        return FIX_EDOMAIN;
    }
#if !HARMONIC_WITH_MULTIGRID
    if (s == HARMONIC_MULTIGRID) {
        return FIX_EDOMAIN;
    }
#endif
#if !HARMONIC_WITH_JACOBI
    if (s == HARMONIC_JACOBI) {
        return FIX_EDOMAIN;
    }
#endif
    if (s != h->solver) {
        h->solver = s;
        h->cur.phase = PHASE_IDLE;   /* abandon a partial sweep; the field stays valid */
    }
    return FIX_OK;
}

fix_err_t harmonic_set_omega(harmonic_t *h, int32_t omega_q24)
{
    if (omega_q24 < (1 << 24) || omega_q24 >= (2 << 24)) {
        return FIX_EDOMAIN;
    }
    h->omega_q24[0] = omega_q24;
    h->omega_q24[1] = omega_q24;
    return FIX_OK;
}

void harmonic_reset_field(harmonic_t *h)
{
    int32_t n = h->rows * h->cols;
    for (int32_t i = 0; i < n; i++) {
        unsigned t = hcell_type(h->cell[i]);
        hq30_t v = t == HARMONIC_GOAL ? 0 : HQ30_ONE;
        h->phi_d[i] = v;
        h->phi_n[i] = v;
    }
    h->residual = HQ30_ONE;
    hinvalidate(h);
}

int harmonic_cell_no_path(const harmonic_t *h, int32_t i)
{
    uint8_t c = h->cell[i];
    return hcell_type(c) == HARMONIC_FREE && (c & HCELL_REACHED) == 0u;
}

hq30_t harmonic_cell_phi(const harmonic_t *h, int32_t i)
{
    int64_t v = (int64_t)h->k * h->phi_d[i] + (int64_t)(HQ30_ONE - h->k) * h->phi_n[i];
    return (hq30_t)fix_rshift_round_s64(v, HQ30_FRAC_BITS);
}

void hnbrs(const harmonic_t *h, int32_t r, int32_t c, int32_t nb[4])
{
    int32_t ru = hnb(r, -1, h->rows, (h->wrap & HARMONIC_WRAP_Y) != 0u);
    int32_t rd = hnb(r, 1, h->rows, (h->wrap & HARMONIC_WRAP_Y) != 0u);
    int32_t cl = hnb(c, -1, h->cols, (h->wrap & HARMONIC_WRAP_X) != 0u);
    int32_t cr = hnb(c, 1, h->cols, (h->wrap & HARMONIC_WRAP_X) != 0u);
    nb[0] = ru < 0 ? -1 : ru * h->cols + c;
    nb[1] = rd < 0 ? -1 : rd * h->cols + c;
    nb[2] = cl < 0 ? -1 : r * h->cols + cl;
    nb[3] = cr < 0 ? -1 : r * h->cols + cr;
}

void hrow(const harmonic_t *h, int f, const hq30_t *v, int32_t r, int32_t c,
                        int64_t *s, int32_t *den)
{
    int32_t nb[4];
    int64_t sum = 0;
    int32_t n = 0;
    hnbrs(h, r, c, nb);
    for (int q = 0; q < 4; q++) {
        int32_t j = nb[q];
        if (f == HFIELD_D) {
            sum += j < 0 ? (int64_t)HQ30_ONE : (int64_t)v[j];
            n++;
        } else if (j >= 0 && hcell_type(h->cell[j]) != HARMONIC_OBSTACLE) {
            sum += v[j];
            n++;
        }
    }
    *s = sum;
    *den = n;
}

/* First field to relax at or after f (given the mask), or 2 if none. */
static int next_field(unsigned mask, int f)
{
    while (f < 2 && (mask & (1u << f)) == 0u) {
        f++;
    }
    return f;
}

static void start_phase(harmonic_t *h, uint8_t phase)
{
    h->cur.phase = phase;
    h->cur.field = (uint8_t)next_field(hfields(h), 0);
    h->cur.colour = 0;
    h->cur.r = 0;
    h->cur.c = 0;
    h->cur.est = 0;
    h->cur.chk = 0;
}

/* Old (pre-sweep) value of (rr, cc) while Jacobi updates row r in place. */
static inline hq30_t jac_old(const harmonic_t *h, const hq30_t *v, int32_t rr, int32_t cc, int32_t r)
{
    if (rr == r) {
        return h->line_cur[cc];
    }
    if (rr < r) {
        return rr == r - 1 ? h->line_prev[cc] : h->line_first[cc];
    }
    return v[rr * h->cols + cc];
}

/* Jacobi update of (r, c) from the old values; returns the old residual. */
hq30_t harmonic_jacobi_cell(harmonic_t *h, int f, hq30_t *v, int32_t r, int32_t c)
{
    int32_t nb[4];
    hnbrs(h, r, c, nb);
    int64_t s = 0;
    int32_t den = 0;
    for (int q = 0; q < 4; q++) {
        int32_t j = nb[q];
        if (j < 0) {
            if (f == HFIELD_D) {
                s += HQ30_ONE;
                den++;
            }
            continue;
        }
        if (f == HFIELD_N && hcell_type(h->cell[j]) == HARMONIC_OBSTACLE) {
            continue;
        }
        s += jac_old(h, v, j / h->cols, j % h->cols, r);
        den++;
    }
    int64_t old = h->line_cur[c];
    v[r * h->cols + c] = hproject(h, hdiv_small(s, den));
    return hres4(s - (int64_t)den * old);
}

hq30_t harmonic_check_cell(const harmonic_t *h, int f, const hq30_t *v, int32_t r, int32_t c)
{
    int64_t s;
    int32_t den;
    hrow(h, f, v, r, c, &s, &den);
    return hres4(s - (int64_t)den * v[r * h->cols + c]);
}

/* Exact residual of the relaxed fields (one full pass per field). */
static hq30_t residual_pass(const harmonic_t *h)
{
    hq30_t res = 0;
    for (int f = 0; f < 2; f++) {
        if ((hfields(h) & (1u << f)) == 0u) {
            continue;
        }
        for (int32_t r = 0; r < h->rows; r++) {
            /* the check kind only reads (h is not const for the kernel's signature) */
            res = harmonic_kernel_row((harmonic_t *)(uintptr_t)h, HKERN_CHECK, f, r, 0, h->cols, 1, 1 << 24, res);
        }
    }
    return res;
}

/* Advance the cursor after finishing a row. */
static void end_row(harmonic_t *h, int jacobi)
{
    harmonic_cursor_t *cu = &h->cur;
    cu->c = 0;
    cu->r++;
    if (cu->r < h->rows) {
        return;
    }
    cu->r = 0;
    if (cu->phase == PHASE_SWEEP && !jacobi && cu->colour == 0) {
        cu->colour = 1;
        return;
    }
    cu->colour = 0;
    int f = next_field(hfields(h), cu->field + 1);
    if (f < 2) {
        cu->field = (uint8_t)f;
        return;
    }
    if (cu->phase == PHASE_SWEEP) {
        h->sweeps++;
        hq30_t est = cu->est;
        h->estimate = est;
        start_phase(h, est <= h->tol ? PHASE_CHECK : PHASE_SWEEP);
    } else {
        h->checks++;
        h->residual = cu->chk;
        if (cu->chk <= h->tol) {
            h->converged = 1;
            cu->phase = PHASE_IDLE;
        } else {
            start_phase(h, PHASE_SWEEP);
        }
    }
}

/* Spend up to `left` visits (> 0) of fine-level work at the cursor, inside
 * the current row, and with a cost limit (*cost_left, NULL: none) at most
 * that much of the cost model (subtracted from it). Returns the visits spent;
 * *stuck = 1 when the cost limit does not cover the next position. */
static int64_t fine_work(harmonic_t *h, int64_t left, int64_t *cost_left, int *stuck)
{
    harmonic_cursor_t *cu = &h->cur;
    int jacobi = HARMONIC_WITH_JACOBI && h->solver == HARMONIC_JACOBI;
    int f = cu->field;
    hq30_t *v = hfield(h, f);
    int32_t r = cu->r;
    int32_t step = (cu->phase == PHASE_SWEEP && !jacobi) ? 2 : 1;
    int32_t c = cu->c;
    if (step == 2 && ((r + c) & 1) != cu->colour) {
        c++;
    }
    if (c >= h->cols) {
        end_row(h, jacobi);
        return 0;
    }
#if !HARMONIC_KERNEL_COMPACT
    if (cu->c == 0 && r + 1 < h->rows) {
        /* host: the whole rows before the last one that the budget covers, in
         * one call (the same row steps as below, one by one) */
        int kind_ = cu->phase == PHASE_CHECK ? HKERN_CHECK : HKERN_SWEEP;
        int64_t used = 0;
        hq30_t m = 0;
        int32_t lim = h->rows - 1;
        int64_t rows_cost = 0;
        harmonic_count_t rows_cnt = { 0, 0, 0, 0, 0, 0, 0 };
        if (cost_left != NULL) {
            /* the whole rows the cost limit covers, their cost and items */
            for (lim = r; lim < h->rows - 1; lim++) {
                int64_t rc;
                harmonic_count_t k = rows_cnt;
                int32_t c0 = step == 2 ? (lim + cu->colour) & 1 : 0;
                if (harmonic_cost_cut(h, kind_, f, lim, c0, h->cols, step, *cost_left - rows_cost, &rc, &k) <
                    h->cols) {
                    break;
                }
                rows_cost += rc;
                rows_cnt = k;
            }
        }
        int32_t done = lim > r ? harmonic_kernel_rows(h, kind_, f, r, lim, step, cu->colour, h->omega_q24[f],
                                                      left, &used, &m)
                               : 0;
        if (done > 0 && cost_left != NULL) {
            if (done < lim - r) {
                /* the visit budget ended it first (rare under a cost limit): count those rows */
                rows_cost = 0;
                memset(&rows_cnt, 0, sizeof rows_cnt);
                for (int32_t rr = r; rr < r + done; rr++) {
                    int64_t rc;
                    (void)harmonic_cost_cut(h, kind_, f, rr, step == 2 ? (rr + cu->colour) & 1 : 0, h->cols,
                                            step, INT64_MAX, &rc, &rows_cnt);
                    rows_cost += rc;
                }
            }
            *cost_left -= rows_cost;
            h->cnt.rows += rows_cnt.rows;
            h->cnt.runs += rows_cnt.runs;
            h->cnt.simple += rows_cnt.simple;
            h->cnt.simple_check += rows_cnt.simple_check;
            h->cnt.other += rows_cnt.other;
        }
        if (done > 0) {
            cu->r += done;
            if (kind_ == HKERN_CHECK) {
                cu->chk = m > cu->chk ? m : cu->chk;
            } else {
                cu->est = m > cu->est ? m : cu->est;
            }
            return used;
        }
    }
#endif
    if (cu->phase == PHASE_SWEEP && jacobi && c == 0) {
        /* row start: keep the old values of this row (and of row 0) */
        const hq30_t *row = v + r * h->cols;
        size_t bytes = (size_t)h->cols * sizeof(hq30_t);
        if (r > 0) {
            memcpy(h->line_prev, h->line_cur, bytes);
        }
        memcpy(h->line_cur, row, bytes);
        if (r == 0) {
            memcpy(h->line_first, row, bytes);
        }
    }
    /* positions c, c + step, ... below cols, at most `left` of them */
    int32_t maxlen = (h->cols - c + step - 1) >> (step - 1);   /* step is 1 or 2 */
    int64_t spent = left < maxlen ? left : maxlen;
    int32_t e = (int32_t)(c + (spent - 1) * step + 1);
    int kind = cu->phase == PHASE_CHECK ? HKERN_CHECK : HKERN_SWEEP;
    if (cost_left != NULL) {
        int64_t cost;
        int32_t cut = harmonic_cost_cut(h, kind, f, r, c, e, step, *cost_left, &cost, &h->cnt);
        if (cut <= c) {
            *stuck = 1;
            return 0;
        }
        if (cut < e) {
            e = cut;
            spent = (e - c + step - 1) / step;
        }
        *cost_left -= cost;
    }
    hq30_t res = harmonic_kernel_row(h, kind, f, r, c, e, step, h->omega_q24[f], 0);
    if (kind == HKERN_CHECK) {
        cu->chk = res > cu->chk ? res : cu->chk;
    } else {
        cu->est = res > cu->est ? res : cu->est;
    }
    c = (int32_t)(c + spent * step);
    cu->c = c;
    if (c >= h->cols) {
        end_row(h, jacobi);
    }
    return spent;
}

/* A call that can do nothing (the cost limit does not cover the learned rows). */
static int harmonic_relax_nothing(const harmonic_t *h, harmonic_report_t *rep)
{
    if (rep != NULL) {
        rep->work = 0;
        rep->cost = 0;
        rep->sweeps = 0;
        rep->vcycles = 0;
        rep->residual = h->residual;
        rep->converged = h->converged;
    }
    return h->converged;
}

/* harmonic_relax (cost < 0: no cost limit) and harmonic_relax_cost. */
static int relax(harmonic_t *h, int64_t budget, int64_t cost, harmonic_report_t *rep)
{
    int64_t left = budget;
    int64_t sweeps0 = h->sweeps, vc0 = h->vcycles;
    const int limited = cost >= 0;
    int64_t cost_left = limited ? cost : 0;
    if (h->n_learn_rows > 0) {
        /* learned obstacles since the last call: their rows' run classes first (the kernels
         * read them), as many as the cost covers; the relaxation waits until all are done */
        const int64_t each = HCOST_LEARN_BASE + (int64_t)HCOST_LEARN_PER_COL * h->cols;
        while (h->n_learn_rows > 0 && (!limited || cost_left >= each)) {
            harmonic_learn_row(h, h->learn_row[--h->n_learn_rows]);
            cost_left -= limited ? each : 0;
        }
        if (h->n_learn_rows > 0) {
            h->cost += cost - cost_left;
            if (rep != NULL) {
                (void)harmonic_relax_nothing(h, rep);
                rep->cost = cost - cost_left;
            }
            return h->converged;
        }
    }
    if (h->topo_dirty || !h->converged || harmonic_label_pending(h)) {
        h->gen++;            /* the labelling or the sweeps below change the field */
    }
    if (h->topo_dirty && !harmonic_label_pending(h)) {
        if (limited) {
            harmonic_label_begin(h);       /* resumable: spread over the calls */
        } else {
            harmonic_label(h);
        }
    }
    if (harmonic_label_pending(h)) {
        if (limited) {
            cost_left -= cost_left > 0 ? harmonic_label_step(h, cost_left) : 0;
        } else {
            (void)harmonic_label_step(h, INT64_MAX);
        }
    }
    if (hfields(h) == 0u) {
        h->converged = 1;   /* cannot happen: k in [0, 1] needs one field */
    }
    int stuck = harmonic_label_pending(h) || (limited && cost_left <= 0);
    while (left > 0 && !h->converged && !stuck) {
        if (h->cur.phase == PHASE_IDLE) {
            start_phase(h, PHASE_SWEEP);
        }
#if HARMONIC_WITH_MULTIGRID
        if (!limited && h->solver == HARMONIC_MULTIGRID && h->cur.phase == PHASE_SWEEP) {
            if (h->mg_dirty && (h->mg_cost == 0 || h->mg_cost <= left)) {
                harmonic_mg_build(h);      /* (mg_cost 0: never built; a rebuild keeps it nearly) */
            }
            if (!h->mg_dirty && h->mg_cost <= left) {
                /* a partial SOR sweep left by a smaller budget is simply abandoned
                 * (every prefix of a Gauss-Seidel sweep is a valid iterate) */
                start_phase(h, PHASE_SWEEP);
                int64_t spent = 0;
                for (int f = 0; f < 2; f++) {
                    if ((hfields(h) & (1u << f)) != 0u) {
                        spent += harmonic_mg_vcycle(h, f);
                    }
                }
                h->vcycles++;
                /* exact residual of the result (the check pass is part of the cost) */
                hq30_t res = residual_pass(h);
                spent += (int64_t)h->rows * h->cols * hnfields(h);
                h->checks++;
                h->residual = res;
                if (res <= h->tol) {
                    h->converged = 1;
                    h->cur.phase = PHASE_IDLE;
                }
                left -= spent;
                h->work += spent;
                continue;
            }
        }
#endif
        int64_t spent = fine_work(h, left, limited ? &cost_left : NULL, &stuck);
        left -= spent;
        h->work += spent;
    }
    if (limited) {
        h->cost += cost - cost_left;
    }
    if (rep != NULL) {
        rep->work = budget - left;
        rep->cost = limited ? cost - cost_left : 0;
        rep->sweeps = (int32_t)(h->sweeps - sweeps0);
        rep->vcycles = (int32_t)(h->vcycles - vc0);
        rep->residual = h->residual;
        rep->converged = h->converged;
    }
    return h->converged;
}

int harmonic_relax(harmonic_t *h, int64_t budget, harmonic_report_t *rep)
{
    return relax(h, budget, -1, rep);
}

int harmonic_relax_cost(harmonic_t *h, int64_t budget, int64_t cost, harmonic_report_t *rep)
{
    return relax(h, budget, cost > 0 ? cost : -1, rep);
}

hq30_t harmonic_residual(harmonic_t *h)
{
    if (h->topo_dirty) {
        harmonic_label(h);
    }
    return residual_pass(h);
}

const char *harmonic_status_name(harmonic_status_t s)
{
    switch (s) {
    case HARMONIC_OK: return "ok";
    case HARMONIC_NO_PATH: return "no_path";
    case HARMONIC_IN_OBSTACLE: return "in_obstacle";
    case HARMONIC_AT_GOAL: return "at_goal";
    case HARMONIC_OUTSIDE: return "outside";
    case HARMONIC_STALLED: return "stalled";
    case HARMONIC_MAX_STEPS: return "max_steps";
    }
    return "unknown";
}

const char *harmonic_solver_name(harmonic_solver_t s)
{
    switch (s) {
    case HARMONIC_JACOBI: return "jacobi";
    case HARMONIC_SOR: return "sor";
    case HARMONIC_MULTIGRID: return "multigrid";
    }
    return "unknown";
}
