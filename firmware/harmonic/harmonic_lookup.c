/*
 * harmonic_lookup.c - phi and grad phi at a continuous point, and the
 * steepest-descent streamline.
 *
 * Cell-centre gradient: central differences (v(+1) - v(-1)) / 2 per axis, the
 * neighbour values taken with the field's boundary condition (phi_D: an
 * obstacle or bounded edge is 1; phi_N: it mirrors the cell's own value), then
 * blended with k. In a component without a goal every such value is exactly 1,
 * so the blended gradient is exactly 0 and phi exactly 1.
 *
 * Interpolation at (y, x): bilinear over the four surrounding cell centres,
 * using only corners that are not obstacles, lie inside bounded axes, and
 * belong to the same kind of component (reached or not) as the nearest cell,
 * and not the corner opposite the nearest one when both side corners are
 * unusable (two obstacles meeting at a corner close the grid there); the
 * weights are renormalised over the corners used. The nearest cell
 * (round(y), round(x)) carries weight >= 1/4, so the sum is never 0.
 *
 * Scaling and overflow: weights are Q0.16 (<= 2^16), values and gradients
 * Q1.30 (|.| <= 2^30): sums of four products < 2^48 in int64. Blend:
 * k * v <= 2^60. Gradient magnitude: g_y^2 + g_x^2 <= 2^61 in uint64.
 */
#include "harmonic/harmonic_internal.h"

static hq30_t blend(hq30_t k, hq30_t d, hq30_t n)
{
    int64_t s = (int64_t)k * d + (int64_t)(HQ30_ONE - k) * n;
    return (hq30_t)fix_rshift_round_s64(s, HQ30_FRAC_BITS);
}

/* Blended cell-centre value and gradient at cell (r, c), Q1.30: each field's value and
 * central differences (the field's boundary condition at an obstacle or a bounded edge),
 * then blended with k. The two fields share the neighbour indices and their obstacle test
 * (computed once per cell, not once per field: docs/performance.md). */
static void cell_blend(const harmonic_t *h, int32_t r, int32_t c, hq30_t *val, hq30_t g[2])
{
    const int32_t i = r * h->cols + c;
    int32_t nb[4];
    hnbrs(h, r, c, nb);
    int open[4];
    for (int q = 0; q < 4; q++) {
        open[q] = nb[q] >= 0 && hcell_type(h->cell[nb[q]]) != HARMONIC_OBSTACLE;
    }
    const unsigned m = hfields(h);
    hq30_t vf[2] = { 0, 0 }, gf[2][2] = { { 0, 0 }, { 0, 0 } };
    for (int f = 0; f < 2; f++) {
        if ((m & (1u << f)) == 0u) {
            continue;
        }
        const hq30_t *v = hfield_c(h, f);
        const int64_t edge = f == HFIELD_D ? (int64_t)HQ30_ONE : (int64_t)v[i];
        int64_t nv[4];
        for (int q = 0; q < 4; q++) {
            nv[q] = open[q] ? (int64_t)v[nb[q]] : edge;
        }
        vf[f] = v[i];
        gf[f][0] = (hq30_t)fix_rshift_round_s64(nv[1] - nv[0], 1);
        gf[f][1] = (hq30_t)fix_rshift_round_s64(nv[3] - nv[2], 1);
    }
    *val = blend(h->k, vf[HFIELD_D], vf[HFIELD_N]);
    g[0] = blend(h->k, gf[HFIELD_D][0], gf[HFIELD_N][0]);
    g[1] = blend(h->k, gf[HFIELD_D][1], gf[HFIELD_N][1]);
}

/* floor(v) of a q16 value, without right-shifting a negative number. */
static int32_t floor_q16(int64_t v)
{
    return v >= 0 ? (int32_t)(v >> 16) : -(int32_t)((-v + 65535) >> 16);
}

/* Axis coordinate -> cell index (wrap or -1 outside a bounded axis). */
static int32_t axis_cell(int32_t i, int32_t n, int wrap)
{
    if (wrap) {
        i %= n;
        return i < 0 ? i + n : i;
    }
    return (i < 0 || i >= n) ? -1 : i;
}

#define HSC_BLOCK 0x10u   /* cache->have: the block's axes and corner cells are filled */

void harmonic_sample_cache_reset(harmonic_sample_cache_t *c)
{
    c->y0 = 0;
    c->x0 = 0;
    c->gen = 0;
    c->have = 0;   /* empty: nothing is taken from it */
}

/* The lookup; cache NULL: a fresh one for this call (harmonic_sample). The block data (the
 * corners' axis indices and cells) and each corner's blend come from the cache while the
 * block and h->gen are the same; they are the values a fresh lookup computes. */
static harmonic_status_t sample(const harmonic_t *h, harmonic_sample_cache_t *cache, q16_t y, q16_t x,
                                hq30_t *phi, hq30_t grad[2])
{
    harmonic_sample_cache_t local;
    *phi = HQ30_ONE;
    grad[0] = 0;
    grad[1] = 0;
    const int32_t y0 = floor_q16(y), x0 = floor_q16(x);
    if (cache == NULL) {
        cache = &local;
        local.have = 0;
    }
    if ((cache->have & HSC_BLOCK) == 0u || cache->y0 != y0 || cache->x0 != x0 || cache->gen != h->gen) {
        /* another block or another field: start afresh. Corner q = (row bit << 1) | column
         * bit; a corner beyond a bounded axis counts as an obstacle */
        const int wy = (h->wrap & HARMONIC_WRAP_Y) != 0u, wx = (h->wrap & HARMONIC_WRAP_X) != 0u;
        cache->y0 = y0;
        cache->x0 = x0;
        cache->gen = h->gen;
        cache->have = HSC_BLOCK;
        for (int t = 0; t < 2; t++) {
            cache->ay[t] = axis_cell(y0 + t, h->rows, wy);
            cache->ax[t] = axis_cell(x0 + t, h->cols, wx);
        }
        cache->use = 0;
        for (int q = 0; q < 4; q++) {
            const int32_t ry = cache->ay[q >> 1], rx = cache->ax[q & 1];
            const uint8_t cc = (ry < 0 || rx < 0) ? (uint8_t)HARMONIC_OBSTACLE : h->cell[ry * h->cols + rx];
            cache->cell[q] = cc;
            /* usable if inside, not an obstacle, in a goal component */
            if (hcell_type(cc) != HARMONIC_OBSTACLE && (cc & HCELL_REACHED) != 0u) {
                cache->use |= (uint8_t)(1u << q);
            }
        }
    }
    const int32_t *ay = cache->ay, *ax = cache->ax;
    /* the offsets in the block, [0, 2^16) (unsigned: y0 * 2^16 may be -2^31) */
    const uint32_t fy = (uint32_t)y - ((uint32_t)y0 << 16), fx = (uint32_t)x - ((uint32_t)x0 << 16);
    /* the nearest cell, (round(y), round(x)) = (y0 + by, x0 + bx): a corner of the block */
    const int by = fy >= Q16_HALF, bx = fx >= Q16_HALF;
    const int32_t ny = ay[by], nx = ax[bx];
    if (ny < 0 || nx < 0) {
        return HARMONIC_OUTSIDE;
    }
    const uint8_t cn = cache->cell[(by << 1) | bx];
    if (hcell_type(cn) == HARMONIC_OBSTACLE) {
        return HARMONIC_IN_OBSTACLE;
    }
    if ((cn & HCELL_REACHED) == 0u) {
        return HARMONIC_NO_PATH;   /* the component's cells are exactly 1, gradient 0 */
    }
    /* the corner opposite the nearest one is dropped when both side corners
     * are obstacles: the grid is closed there (4-connected), and mixing in
     * the far side's values would pull the streamline into the gap */
    uint32_t use = cache->use;
    const int qn = (ny != ay[0] ? 2 : 0) | (nx != ax[0] ? 1 : 0);
    if ((use & ((1u << (qn ^ 1)) | (1u << (qn ^ 2)))) == 0u) {
        use &= ~(1u << (qn ^ 3));
    }
    /* the entries the sums need (a corner of weight 0 adds nothing to them, so it may be
     * computed or not: computed here, the sums below need no test of the weight) */
    for (int q = 0; q < 4 && (use & ~cache->have) != 0u; q++) {
        if ((use & ~cache->have & (1u << q)) != 0u) {
            cell_blend(h, ay[q >> 1], ax[q & 1], &cache->val[q], cache->g[q]);
            cache->have |= 1u << q;
        }
    }
    const int64_t wy[2] = { 65536 - (int64_t)fy, fy }, wx[2] = { 65536 - (int64_t)fx, fx };   /* <= 2^16 */
    int64_t sw = 0, sv = 0, sg0 = 0, sg1 = 0;
    for (int q = 0; q < 4; q++) {
        if ((use & (1u << q)) != 0u) {
            const int64_t w = (wy[q >> 1] * wx[q & 1] + 32768) >> 16;
            sw += w;
            sv += w * cache->val[q];
            sg0 += w * cache->g[q][0];
            sg1 += w * cache->g[q][1];
        }
    }
    if (sw <= 0) {
        return HARMONIC_IN_OBSTACLE;   /* unreachable: the nearest cell has weight >= 1/4 */
    }
    *phi = (hq30_t)hdiv_round(sv, sw);
    grad[0] = (hq30_t)hdiv_round(sg0, sw);
    grad[1] = (hq30_t)hdiv_round(sg1, sw);
    return hcell_type(cn) == HARMONIC_GOAL ? HARMONIC_AT_GOAL : HARMONIC_OK;
}

harmonic_status_t harmonic_sample(const harmonic_t *h, q16_t y, q16_t x, hq30_t *phi, hq30_t grad[2])
{
    return sample(h, NULL, y, x, phi, grad);
}

harmonic_status_t harmonic_sample_cached(const harmonic_t *h, harmonic_sample_cache_t *c, q16_t y, q16_t x,
                                         hq30_t *phi, hq30_t grad[2])
{
    return sample(h, c, y, x, phi, grad);
}

static void path_add_cell(harmonic_path_t *p, uint32_t cell)
{
    if (p->n_cells > 0 && p->last_cell == cell) {
        return;
    }
    if (p->cells != NULL && p->n_cells < p->cap) {
        p->cells[p->n_cells] = cell;
    }
    p->last_cell = cell;
    p->n_cells++;
}

static void path_add_pt(harmonic_path_t *p, q16_t y, q16_t x)
{
    if (p->pts != NULL && p->n_pts < p->pts_cap) {
        p->pts[2 * p->n_pts] = y;
        p->pts[2 * p->n_pts + 1] = x;
    }
    p->n_pts++;
}

/* Wrap a coordinate on a periodic axis into [-0.5, n - 0.5). */
static q16_t wrap_coord(q16_t v, int32_t n, int wrap)
{
    if (!wrap) {
        return v;
    }
    int64_t span = (int64_t)n << 16, lo = -(int64_t)Q16_HALF;
    int64_t w = ((int64_t)v - lo) % span;
    if (w < 0) {
        w += span;
    }
    return (q16_t)(w + lo);
}

static uint32_t nearest_cell(const harmonic_t *h, q16_t y, q16_t x)
{
    int32_t ny = axis_cell(floor_q16((int64_t)y + Q16_HALF), h->rows, (h->wrap & HARMONIC_WRAP_Y) != 0u);
    int32_t nx = axis_cell(floor_q16((int64_t)x + Q16_HALF), h->cols, (h->wrap & HARMONIC_WRAP_X) != 0u);
    return (uint32_t)(ny * h->cols + nx);
}

/* 1 if the move from the cell nearest (y, x) to the cell nearest (ny, nx)
 * is diagonal and one of the two side cells is an obstacle: the move would
 * pass through that obstacle's corner (two obstacles meeting at a corner
 * close the gap, as in the 4-connected labelling). */
static int cuts_corner(const harmonic_t *h, q16_t y, q16_t x, q16_t ny, q16_t nx)
{
    uint32_t a = nearest_cell(h, y, x), b = nearest_cell(h, ny, nx);
    int32_t ar = (int32_t)a / h->cols, ac = (int32_t)a % h->cols;
    int32_t br = (int32_t)b / h->cols, bc = (int32_t)b % h->cols;
    if (ar == br || ac == bc) {
        return 0;
    }
    return hcell_type(h->cell[br * h->cols + ac]) == HARMONIC_OBSTACLE ||
           hcell_type(h->cell[ar * h->cols + bc]) == HARMONIC_OBSTACLE;
}

static int64_t sgn_q16(int64_t v) { return v > 0 ? 65536 : v < 0 ? -65536 : 0; }

harmonic_status_t harmonic_streamline(const harmonic_t *h, q16_t y0, q16_t x0, q16_t step,
                                      int32_t max_steps, harmonic_path_t *path)
{
    int wy = (h->wrap & HARMONIC_WRAP_Y) != 0u, wx = (h->wrap & HARMONIC_WRAP_X) != 0u;
    path->n_cells = 0;
    path->n_pts = 0;
    path->length = 0;
    hq30_t phi, g[2];
    q16_t y = wrap_coord(y0, h->rows, wy), x = wrap_coord(x0, h->cols, wx);
    harmonic_status_t st = harmonic_sample(h, y, x, &phi, g);
    if (st == HARMONIC_OUTSIDE || st == HARMONIC_IN_OBSTACLE) {
        return st;
    }
    path_add_cell(path, nearest_cell(h, y, x));
    path_add_pt(path, y, x);
    if (st != HARMONIC_OK) {
        return st;   /* NO_PATH or AT_GOAL */
    }
    if (step <= 0) {
        return HARMONIC_STALLED;
    }
    int64_t len = 0;
    for (int32_t n = 0; n < max_steps; n++) {
        uint64_t g2 = (uint64_t)((int64_t)g[0] * g[0]) + (uint64_t)((int64_t)g[1] * g[1]);
        int64_t mag = (int64_t)fix_isqrt_u64(g2);   /* Q1.30; 0 at a saddle too: the fallback below */
        /* unit descent direction, q16 */
        int64_t dy = mag > 0 ? -(((int64_t)g[0] * 65536) / mag) : 0;
        int64_t dx = mag > 0 ? -(((int64_t)g[1] * 65536) / mag) : 0;
        int moved = 0;
        for (int halve = 0; halve < 4 && !moved && mag > 0; halve++) {
            int64_t s = (int64_t)step >> halve;
            /* full direction, then the two axis directions (sliding along a
             * wall at the full step: a slide by the bare component could
             * crawl by a few q16 units per step, lowering phi by an LSB) */
            int64_t cand[3][2] = { { dy, dx }, { sgn_q16(dy), 0 }, { 0, sgn_q16(dx) } };
            int order[3] = { 0, 1, 2 };
            if ((dx < 0 ? -dx : dx) > (dy < 0 ? -dy : dy)) {
                order[1] = 2;
                order[2] = 1;
            }
            for (int q = 0; q < 3 && !moved; q++) {
                int64_t cy = cand[order[q]][0], cx = cand[order[q]][1];
                if (cy == 0 && cx == 0) {
                    continue;
                }
                q16_t ny = wrap_coord((q16_t)(y + fix_rshift_round_s64(s * cy, 16)), h->rows, wy);
                q16_t nx = wrap_coord((q16_t)(x + fix_rshift_round_s64(s * cx, 16)), h->cols, wx);
                hq30_t nphi, ng[2];
                harmonic_status_t ns = harmonic_sample(h, ny, nx, &nphi, ng);
                if (ns != HARMONIC_OK && ns != HARMONIC_AT_GOAL) {
                    continue;
                }
                if ((ns == HARMONIC_OK && nphi >= phi) || cuts_corner(h, y, x, ny, nx)) {
                    continue;   /* no descent (round-off plateau or overshoot), or a corner */
                }
                int64_t ml = (int64_t)fix_isqrt_u64((uint64_t)(cy * cy + cx * cx)); /* q16 */
                len += (s * ml) >> 16;
                y = ny;
                x = nx;
                phi = nphi;
                g[0] = ng[0];
                g[1] = ng[1];
                moved = 1;
                path_add_cell(path, nearest_cell(h, y, x));
                path_add_pt(path, y, x);
                if (ns == HARMONIC_AT_GOAL) {
                    path->length = (q16_t)(len > Q16_MAX ? Q16_MAX : len);
                    return HARMONIC_AT_GOAL;
                }
            }
        }
        if (!moved) {
            /* No gradient step descends (the interpolated gradient near an
             * obstacle corner can point uphill, or is 0 at a saddle): move to the lowest
             * neighbouring cell centre below phi, diagonals only when both
             * side cells are free. None: a true plateau, STALLED. */
            int32_t best = -1;
            hq30_t bphi = phi;
            int32_t cy = floor_q16((int64_t)y + Q16_HALF), cx = floor_q16((int64_t)x + Q16_HALF);
            q16_t by = 0, bx = 0;
            for (int oy_ = -1; oy_ <= 1; oy_++) {
                for (int dxx = -1; dxx <= 1; dxx++) {
                    int32_t ry = axis_cell(cy + oy_, h->rows, wy), rx = axis_cell(cx + dxx, h->cols, wx);
                    if ((oy_ == 0 && dxx == 0) || ry < 0 || rx < 0) {
                        continue;
                    }
                    if (hcell_type(h->cell[ry * h->cols + rx]) == HARMONIC_OBSTACLE) {
                        continue;
                    }
                    int32_t oy = axis_cell(cy, h->rows, wy), ox = axis_cell(cx, h->cols, wx);
                    if (oy_ != 0 && dxx != 0 && (hcell_type(h->cell[ry * h->cols + ox]) == HARMONIC_OBSTACLE ||
                                                 hcell_type(h->cell[oy * h->cols + rx]) == HARMONIC_OBSTACLE)) {
                        continue;
                    }
                    hq30_t v = harmonic_cell_phi(h, ry * h->cols + rx);
                    if (v < bphi) {
                        bphi = v;
                        best = ry * h->cols + rx;
                        by = (q16_t)((cy + oy_) * 65536);
                        bx = (q16_t)((cx + dxx) * 65536);
                    }
                }
            }
            if (best < 0) {
                path->length = (q16_t)(len > Q16_MAX ? Q16_MAX : len);
                return HARMONIC_STALLED;
            }
            int64_t ddy = (int64_t)by - y, ddx = (int64_t)bx - x;
            len += (int64_t)fix_isqrt_u64((uint64_t)(ddy * ddy + ddx * ddx));
            y = wrap_coord(by, h->rows, wy);
            x = wrap_coord(bx, h->cols, wx);
            harmonic_status_t ns = harmonic_sample(h, y, x, &phi, g);
            path_add_cell(path, nearest_cell(h, y, x));
            path_add_pt(path, y, x);
            if (ns == HARMONIC_AT_GOAL) {
                path->length = (q16_t)(len > Q16_MAX ? Q16_MAX : len);
                return HARMONIC_AT_GOAL;
            }
        }
    }
    path->length = (q16_t)(len > Q16_MAX ? Q16_MAX : len);
    return HARMONIC_MAX_STEPS;
}
