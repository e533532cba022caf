/*
 * harmonic_mg_build.c - the multigrid's hierarchy and coarse-level operators
 * (harmonic_mg_build: the levels, the Galerkin operators of both fields, on the
 * host the reciprocals of their diagonals) and the cost of one cycle
 * (harmonic_mg_cycle_cost). The cycle that runs on them: harmonic_mg.c.
 *
 * Hierarchy: level 0 is the grid; level l+1 has ceil(rows_l / 2) x
 * ceil(cols_l / 2) cells, cell (r, c) aggregating the (up to four) cells
 * (2r..2r+1, 2c..2c+1) of level l; periodic axes stay periodic. Coarsening
 * stops at 2 x 2 (or HARMONIC_MG_MAX_LEVELS levels).
 *
 * Operators: the fine operator of field f on the relaxed cells is
 *   (A v)_i = den_i v_i - sum_{relaxed neighbours j} v_j
 * (den_i = 4 for phi_D; the number of non-obstacle neighbours for phi_N), with
 * the Dirichlet neighbours (obstacles and edges for phi_D, goals, the source)
 * on the right-hand side. With P the piecewise-constant prolongation (a coarse
 * cell's value to all its relaxed children) the Galerkin operator A_{l+1} =
 * P^T A_l P is again a 5-point stencil: the coupling between two neighbouring
 * aggregates is the sum of the fine couplings across their common face, the
 * diagonal is the sum of the children's diagonals minus twice their internal
 * couplings. All weights are small integers (<= 2^l per face, diagonal <=
 * 4^(l+1)), so obstacles, goals, the source, Neumann faces and wrap are
 * represented exactly at every level; a coarse cell without relaxed children
 * has diagonal 0 and is skipped.
 */
#include "harmonic/harmonic_mg_internal.h"

#if HARMONIC_WITH_MULTIGRID

/* Operator of field f on coarse level l to zero. */
static void clear_ops(harmonic_t *h, int f, int l)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    for (int32_t i = lv->off; i < lv->off + lv->rows * lv->cols; i++) {
        h->mg_diag[f][i] = 0;
        h->mg_we[f][i] = 0;
        h->mg_ws[f][i] = 0;
    }
}

static void build_level1(harmonic_t *h, int f)
{
    int32_t *diag = h->mg_diag[f];
    uint16_t *we = h->mg_we[f], *ws = h->mg_ws[f];
    clear_ops(h, f, 1);
    for (int32_t r = 0; r < h->rows; r++) {
        for (int32_t c = 0; c < h->cols; c++) {
            int32_t i = r * h->cols + c;
            if (!hcell_relaxed(h->cell[i], f)) {
                continue;
            }
            int32_t nb[4];
            hnbrs(h, r, c, nb);
            int32_t den = 4;
            if (f == HFIELD_N) {
                den = 0;
                for (int q = 0; q < 4; q++) {
                    if (nb[q] >= 0 && hcell_type(h->cell[nb[q]]) != HARMONIC_OBSTACLE) {
                        den++;
                    }
                }
            }
            int32_t I = parent(h, 0, r, c);
            diag[I] += den;
            /* east (nb[3]) and south (nb[1]) edges, each fine edge once */
            if (nb[3] >= 0 && hcell_relaxed(h->cell[nb[3]], f)) {
                int32_t J = parent(h, 0, r, nb[3] % h->cols);
                if (J == I) {
                    diag[I] -= 2;
                } else {
                    we[I]++;
                }
            }
            if (nb[1] >= 0 && hcell_relaxed(h->cell[nb[1]], f)) {
                int32_t J = parent(h, 0, nb[1] / h->cols, c);
                if (J == I) {
                    diag[I] -= 2;
                } else {
                    ws[I]++;
                }
            }
        }
    }
}

static void build_coarser(harmonic_t *h, int f, int l)
{
    const harmonic_level_t *Ll = &h->mg_level[l];
    int32_t *diag = h->mg_diag[f];
    uint16_t *we = h->mg_we[f], *ws = h->mg_ws[f];
    clear_ops(h, f, l + 1);
    for (int32_t r = 0; r < Ll->rows; r++) {
        for (int32_t c = 0; c < Ll->cols; c++) {
            int32_t I = Ll->off + r * Ll->cols + c;
            if (diag[I] == 0) {
                continue;
            }
            int32_t P = parent(h, l, r, c);
            diag[P] += diag[I];
            int32_t ce = hnb(c, 1, Ll->cols, wrap_x(h));
            if (ce >= 0 && we[I] != 0u) {
                int32_t Q = parent(h, l, r, ce);
                if (Q == P) {
                    diag[P] -= 2 * (int32_t)we[I];
                } else {
                    we[P] = (uint16_t)(we[P] + we[I]);
                }
            }
            int32_t rs = hnb(r, 1, Ll->rows, wrap_y(h));
            if (rs >= 0 && ws[I] != 0u) {
                int32_t Q = parent(h, l, rs, c);
                if (Q == P) {
                    diag[P] -= 2 * (int32_t)ws[I];
                } else {
                    ws[P] = (uint16_t)(ws[P] + ws[I]);
                }
            }
        }
    }
}

#if !HARMONIC_KERNEL_COMPACT
/* Reciprocals of the diagonals of field f (all coarse levels). */
static void build_rcp(harmonic_t *h, int f)
{
    const harmonic_level_t *lt = &h->mg_level[h->mg_nlevels - 1];
    int32_t n = lt->off + lt->rows * lt->cols;
    for (int32_t i = 0; i < n; i++) {
        int32_t d = h->mg_diag[f][i];
        if (d <= 0) {
            h->mg_rcp[f][i] = 0;
            h->mg_rsh[f][i] = 0;
            continue;
        }
        unsigned lg = d == 1 ? 0u : fix_bitlen_u64((uint64_t)d - 1u);   /* ceil(log2 d) */
        mg_u128 p = (mg_u128)1 << (62u + lg);
        h->mg_rcp[f][i] = (uint64_t)((p + (mg_u128)(d - 1)) / (mg_u128)d);
        h->mg_rsh[f][i] = (uint8_t)lg;
    }
}
#endif

int64_t harmonic_mg_cycle_cost(const harmonic_t *h)
{
    int64_t cost = 0;
    int L = h->mg_nlevels;
    int64_t visits = 1;   /* times level l is visited per cycle: MG_GAMMA^(l-1) for l >= 1 */
    for (int l = 0; l < L; l++) {
        if (l >= 2) {
            visits *= MG_GAMMA;
        }
        int64_t n = (int64_t)h->mg_level[l].rows * h->mg_level[l].cols * visits;
        cost += l == L - 1 ? n * HARMONIC_MG_COARSEST : n * (HARMONIC_MG_NU1 + HARMONIC_MG_NU2 + 2);
        if (l > 0) {
            cost += 2 * n;   /* the two passes of the step length */
        }
    }
    return cost + (int64_t)h->rows * h->cols;   /* + the exact residual check */
}

void harmonic_mg_build(harmonic_t *h)
{
    harmonic_level_t *lv = h->mg_level;
    lv[0].rows = h->rows;
    lv[0].cols = h->cols;
    lv[0].off = 0;
    int L = 1;
    int32_t off = 0;
    while (L < HARMONIC_MG_MAX_LEVELS && (lv[L - 1].rows > 2 || lv[L - 1].cols > 2)) {
        lv[L].rows = (lv[L - 1].rows + 1) / 2;
        lv[L].cols = (lv[L - 1].cols + 1) / 2;
        lv[L].off = off;
        off += lv[L].rows * lv[L].cols;
        L++;
    }
    h->mg_nlevels = L;
    for (int f = 0; f < 2; f++) {
        if (L > 1) {
            build_level1(h, f);
            for (int l = 1; l + 1 < L; l++) {
                build_coarser(h, f, l);
            }
        }
        for (int l = 1; l < L; l++) {
            int32_t n = 0;
            for (int32_t i = lv[l].off; i < lv[l].off + lv[l].rows * lv[l].cols; i++) {
                n += h->mg_diag[f][i] > 0 ? 1 : 0;
            }
            lv[l].unknowns[f] = n;
        }
#if !HARMONIC_KERNEL_COMPACT
        if (L > 1) {
            build_rcp(h, f);
        }
#endif
    }
    h->mg_cost = harmonic_mg_cycle_cost(h) * hnfields(h);
    h->mg_dirty = 0;
}

#else

void harmonic_mg_build(harmonic_t *h) { (void)h; }
int64_t harmonic_mg_cycle_cost(const harmonic_t *h) { (void)h; return 0; }

#endif
