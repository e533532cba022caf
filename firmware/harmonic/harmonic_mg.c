/*
 * harmonic_mg.c - aggregation multigrid V-cycle in integer arithmetic: the
 * smoothers, restriction and prolongation, the coarse cycle. The hierarchy and
 * the coarse operators A_l it runs on are built by harmonic_mg_build.c (whose
 * header describes them).
 *
 * Cycle: nu1 red-black Gauss-Seidel sweeps, residual r = b - A v restricted by
 * summation (R = P^T), coarse correction from zero, prolongation scaled by
 * the energy-minimising step alpha = (E.R)/(E^T A_c E) in [0, 2] (the
 * piecewise-constant correction is about a factor 2 short for smooth
 * Dirichlet modes but exact for the near-constant Neumann mode, so a fixed
 * over-correction such as Braess's 7/4 compounds over the levels and makes
 * phi_N oscillate), nu2 sweeps in the reverse colour order (symmetric cycle). On the coarsest
 * level 24 Gauss-Seidel sweeps. The projection of the fine update onto [0, 1]
 * is the only non-linearity; it is inactive near the solution.
 *
 * Scaling and overflow: fine residuals are <= 2^32 in magnitude and are
 * restricted as r << 8 (HARMONIC_MG_XBITS: 8 extra fractional bits for the
 * corrections); a level-l residual sums at most 4^l of them, <= 2^(40 + 2 l)
 * = 2^56 for the 256 x 256 grid (l = 8): int64 headroom 2^7. Corrections
 * approximate the fine error (|error| <= 1 = 2^38 at this scale) and coarse
 * sums w * e stay below 2^(8 + 2 + 39) = 2^49. Restriction sums saturate at
 * +-2^60 (counted in h->sat; never reached on a legal grid).
 */
#include "harmonic/harmonic_mg_internal.h"

#if HARMONIC_WITH_MULTIGRID

#define MG_SUM_LIMIT ((int64_t)1 << 60)

static int64_t sat_add(harmonic_t *h, int64_t a, int64_t b)
{
    int64_t s = a + b;   /* |a|, |b| <= 2^61: no overflow */
    if (s > MG_SUM_LIMIT) {
        h->sat.count++;
        return MG_SUM_LIMIT;
    }
    if (s < -MG_SUM_LIMIT) {
        h->sat.count++;
        return -MG_SUM_LIMIT;
    }
    return s;
}

/* Red-black Gauss-Seidel sweep on the fine field, colours in the given order. */
static void fine_gs(harmonic_t *h, int f, int first_colour)
{
    for (int k = 0; k < 2; k++) {
        int colour = first_colour ^ k;
        for (int32_t r = 0; r < h->rows; r++) {
            (void)harmonic_kernel_row(h, HKERN_SWEEP, f, r, (r + colour) & 1, h->cols, 2, 1 << 24, 0);
        }
    }
}

/* Sum of w * e over the coarse neighbours of (r, c) at level l. */
static inline int64_t coarse_nsum(const harmonic_t *h, int f, int l, int32_t r, int32_t c)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    const uint16_t *we = h->mg_we[f], *ws = h->mg_ws[f];
    const int64_t *e = h->mg_e;
    int32_t I = lv->off + r * lv->cols + c;
    int64_t s = 0;
    int32_t ce = hnb(c, 1, lv->cols, wrap_x(h));
    int32_t cw = hnb(c, -1, lv->cols, wrap_x(h));
    int32_t rs = hnb(r, 1, lv->rows, wrap_y(h));
    int32_t rn = hnb(r, -1, lv->rows, wrap_y(h));
    if (ce >= 0) {
        s += (int64_t)we[I] * e[lv->off + r * lv->cols + ce];
    }
    if (cw >= 0) {
        int32_t W = lv->off + r * lv->cols + cw;
        s += (int64_t)we[W] * e[W];
    }
    if (rs >= 0) {
        s += (int64_t)ws[I] * e[lv->off + rs * lv->cols + c];
    }
    if (rn >= 0) {
        int32_t N = lv->off + rn * lv->cols + c;
        s += (int64_t)ws[N] * e[N];
    }
    return s;
}

/* Gauss-Seidel update of coarse cell (r, c) of level l (any cell: wrap, edges, diag 0). */
static inline void coarse_gs_cell(harmonic_t *h, int f, int l, int32_t r, int32_t c)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    int32_t I = lv->off + r * lv->cols + c;
    int32_t d = h->mg_diag[f][I];
    if (d > 0) {
        h->mg_e[I] = hdiv_round(h->mg_r[I] + coarse_nsum(h, f, l, r, c), d);
    }
}

#if !HARMONIC_KERNEL_COMPACT
#include "harmonic/harmonic_mg_fast.inc"
#endif

/* One red-black Gauss-Seidel sweep on coarse level l, colour first_colour first (the
 * generic code; the host's fast path runs whole sweep sequences, coarse_gs_fast). */
static void coarse_gs(harmonic_t *h, int f, int l, int first_colour)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    for (int k = 0; k < 2; k++) {
        int colour = first_colour ^ k;
        for (int32_t r = 0; r < lv->rows; r++) {
            for (int32_t c = (r + colour) & 1; c < lv->cols; c += 2) {
                coarse_gs_cell(h, f, l, r, c);
            }
        }
    }
}

static int bitlen(uint64_t x) { return (int)fix_bitlen_u64(x); }

/* Energy-minimising step for the coarse correction E of level l (its
 * right-hand side R still in mg_r): alpha = (E . R) / (E^T A_l E), which is
 * (P E . r) / (P E . A P E) on the finer level, in Q16, clamped to (0, 2];
 * 0 (no correction) when E . R <= 0, where any positive step raises the energy.
 * The sums are formed on copies scaled down to |E| <= 2^21, |R| <= 2^25 so
 * that each sum stays below 2^62 (cells_l * |E| * (|R| or 2 diag_max |E|),
 * cells_l * 4^(l+1) <= 4 * 2^16 for a 256 x 256 grid). */
static int64_t step_q16(harmonic_t *h, int f, int l)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    const int32_t *diag = h->mg_diag[f];
    uint64_t me = 0, mr = 0;
    int32_t n = lv->rows * lv->cols;
#if !HARMONIC_KERNEL_COMPACT
    const int fast = mg_fast(h, l);
    if (fast) {
        /* only bitlen(max) and max == 0 are used: the OR of the magnitudes has both; the
         * cells with diag 0 hold e = r = 0 */
        const int64_t *e = h->mg_e + lv->off, *rr = h->mg_r + lv->off;
        for (int32_t i = 0; i < n; i++) {
            me |= (uint64_t)(e[i] < 0 ? -e[i] : e[i]);
            mr |= (uint64_t)(rr[i] < 0 ? -rr[i] : rr[i]);
        }
    } else
#endif
    {
        for (int32_t i = lv->off; i < lv->off + n; i++) {
            if (diag[i] > 0) {
                uint64_t ae = (uint64_t)(h->mg_e[i] < 0 ? -h->mg_e[i] : h->mg_e[i]);
                uint64_t ar = (uint64_t)(h->mg_r[i] < 0 ? -h->mg_r[i] : h->mg_r[i]);
                me = ae > me ? ae : me;
                mr = ar > mr ? ar : mr;
            }
        }
    }
    if (me == 0u) {
        return 1 << 16;
    }
    int se = bitlen(me) > 21 ? bitlen(me) - 21 : 0;
    int sr = bitlen(mr) > 25 ? bitlen(mr) - 25 : 0;
    int64_t num = 0, den = 0;
#if !HARMONIC_KERNEL_COMPACT
    mg_row_t w = { 0 };
#endif
    for (int32_t r = 0; r < lv->rows; r++) {
        int32_t c = 0;
#if !HARMONIC_KERNEL_COMPACT
        int32_t lo = lv->cols, hi = lv->cols - 1;
        if (fast) {
            mg_row_at(h, f, l, r, &w);
            lo = w.lo;
            hi = w.hi;
        }
#endif
        for (; c < lv->cols; c++) {
#if !HARMONIC_KERNEL_COMPACT
            if (c == lo) {
                /* straight formula */
                for (; c <= hi; c++) {
                    if (w.dg[c] <= 0) {
                        continue;
                    }
                    int64_t es = rshr(w.e[c], se), rs = rshr(w.rr[c], sr), ns = rshr(row_nsum(&w, c), se);
                    num += es * rs;
                    den += es * ((int64_t)w.dg[c] * es - ns);
                }
                if (c >= lv->cols) {
                    break;
                }
            }
#endif
            int32_t I = lv->off + r * lv->cols + c;
            if (diag[I] <= 0) {
                continue;
            }
            /* A E at I from the scaled copies (coarse_nsum on scaled values) */
            int64_t es = se > 0 ? fix_rshift_round_s64(h->mg_e[I], (unsigned)se) : h->mg_e[I];
            int64_t rs = sr > 0 ? fix_rshift_round_s64(h->mg_r[I], (unsigned)sr) : h->mg_r[I];
            int64_t nsum = coarse_nsum(h, f, l, r, c);
            int64_t ns = se > 0 ? fix_rshift_round_s64(nsum, (unsigned)se) : nsum;
            num += es * rs;
            den += es * ((int64_t)diag[I] * es - ns);
        }
    }
    if (num <= 0) {
        return 0;   /* E does not descend (E.R <= 0): skip the correction */
    }
    if (den <= 0) {
        return 1 << 16;   /* only round-off can make E^T A E <= 0 */
    }
    /* alpha = num / den * 2^(sr - se), in Q16: mantissas < 2^31, then one
     * division of (nm << 31) / dm and a shift by the exponent. */
    int ex = 16 + sr - se;
    while (num >= ((int64_t)1 << 31)) {
        num >>= 1;
        ex++;
    }
    while (den >= ((int64_t)1 << 31)) {
        den >>= 1;
        ex--;
    }
    if (den == 0) {
        return 2 << 16;
    }
    int64_t q = (num << 31) / den;   /* ratio * 2^31, < 2^62 */
    ex -= 31;
    if (ex >= 0) {
        q = (ex > 20 || q > ((int64_t)(2 << 16) >> (ex > 20 ? 0 : ex))) ? (2 << 16) : q << ex;
    } else {
        q = ex < -62 ? 0 : q >> (-ex);
    }
    if (q > (2 << 16)) {
        q = 2 << 16;
    }
    return q < 1 ? 1 : q;
}

static void zero_level(harmonic_t *h, int l)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    for (int32_t i = lv->off; i < lv->off + lv->rows * lv->cols; i++) {
        h->mg_e[i] = 0;
        h->mg_r[i] = 0;
    }
}

/* Restriction from coarse level l to l + 1: zeroes level l + 1, then sums the residual of
 * level l's correction problem into its parents. */
static void coarse_restrict(harmonic_t *h, int f, int l)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    const int32_t *diag = h->mg_diag[f];
#if !HARMONIC_KERNEL_COMPACT
    const harmonic_level_t *pl = &h->mg_level[l + 1];
    const int fast = mg_fast(h, l);
#endif
    zero_level(h, l + 1);
#if !HARMONIC_KERNEL_COMPACT
    mg_row_t w = { 0 };
#endif
    for (int32_t r = 0; r < lv->rows; r++) {
        int32_t c = 0;
#if !HARMONIC_KERNEL_COMPACT
        int64_t *pr = h->mg_r + pl->off + (r >> 1) * pl->cols;
        int32_t lo = lv->cols, hi = lv->cols - 1;
        if (fast) {
            mg_row_at(h, f, l, r, &w);
            lo = w.lo;
            hi = w.hi;
        }
#endif
        for (; c < lv->cols; c++) {
#if !HARMONIC_KERNEL_COMPACT
            if (c == lo) {
                /* straight formula */
                for (; c <= hi; c++) {
                    if (w.dg[c] <= 0) {
                        continue;
                    }
                    int64_t res = w.rr[c] + row_nsum(&w, c) - (int64_t)w.dg[c] * w.e[c];
                    pr[c >> 1] = sat_add(h, pr[c >> 1], res);
                }
                if (c >= lv->cols) {
                    break;
                }
            }
#endif
            int32_t I = lv->off + r * lv->cols + c;
            if (diag[I] > 0) {
                int64_t res = h->mg_r[I] + coarse_nsum(h, f, l, r, c) - (int64_t)diag[I] * h->mg_e[I];
                int32_t P = parent(h, l, r, c);
                h->mg_r[P] = sat_add(h, h->mg_r[P], res);
            }
        }
    }
}

/* Prolongation of level l + 1's correction into level l, with its step length. */
static void coarse_prolong(harmonic_t *h, int f, int l)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    const int32_t *diag = h->mg_diag[f];
    int64_t alpha = step_q16(h, f, l + 1);
#if !HARMONIC_KERNEL_COMPACT
    if (h->mg_generic == 0u) {
        /* the parent row through a pointer */
        const harmonic_level_t *pl = &h->mg_level[l + 1];
        for (int32_t r = 0; r < lv->rows; r++) {
            const int64_t *pe = h->mg_e + pl->off + (r >> 1) * pl->cols;
            int64_t *er = h->mg_e + lv->off + r * lv->cols;
            const int32_t *dr = diag + lv->off + r * lv->cols;
            for (int32_t c = 0; c < lv->cols; c++) {
                if (dr[c] > 0) {
                    er[c] += fix_rshift_round_s64(pe[c >> 1] * alpha, 16);
                }
            }
        }
        return;
    }
#endif
    for (int32_t r = 0; r < lv->rows; r++) {
        for (int32_t c = 0; c < lv->cols; c++) {
            int32_t I = lv->off + r * lv->cols + c;
            if (diag[I] > 0) {
                int64_t ec = h->mg_e[parent(h, l, r, c)];
                h->mg_e[I] += fix_rshift_round_s64(ec * alpha, 16);
            }
        }
    }
}

/* The correction cycle on the coarse levels 1 .. L-1 (L = mg_nlevels >= 2): mg_r of level 1
 * holds the right-hand side, mg_e of level 1 starts at 0. A visit of level l < L-1 is NU1
 * pre-smoothing sweeps, then MG_GAMMA times: restrict to l + 1, visit l + 1, prolong, NU2
 * post-smoothing sweeps; a visit of L-1 is HARMONIC_MG_COARSEST sweeps. Written as a loop over
 * an explicit level index and per-level visit counts instead of recursion (the core does not
 * recurse, docs/architecture.md); it ends after sum over l of MG_GAMMA^(l-1) level visits,
 * L <= HARMONIC_MG_MAX_LEVELS. */
static void coarse_cycle(harmonic_t *h, int f)
{
    const int last = h->mg_nlevels - 1;
    int done[HARMONIC_MG_MAX_LEVELS] = { 0 };   /* corrections applied in the current visit of l */
    int l = 1;
    int entering = 1;                           /* 1: arriving at l from l - 1; 0: from l + 1 */
    for (;;) {
        if (entering && l == last) {
#if !HARMONIC_KERNEL_COMPACT
            if (mg_fast(h, l)) {
                coarse_gs_fast(h, f, l, HARMONIC_MG_COARSEST, 1, 0);
            } else
#endif
            {
                for (int s = 0; s < HARMONIC_MG_COARSEST; s++) {
                    coarse_gs(h, f, l, s & 1);
                }
            }
            if (l == 1) {
                return;
            }
            entering = 0;
            l--;
            continue;
        }
        if (entering) {
#if !HARMONIC_KERNEL_COMPACT
            if (mg_fast(h, l)) {
                coarse_gs_fast(h, f, l, HARMONIC_MG_NU1, 0, 0);
            } else
#endif
            {
                for (int s = 0; s < HARMONIC_MG_NU1; s++) {
                    coarse_gs(h, f, l, 0);
                }
            }
            done[l] = 0;
            coarse_restrict(h, f, l);
            l++;
            continue;
        }
        coarse_prolong(h, f, l);
#if !HARMONIC_KERNEL_COMPACT
        if (mg_fast(h, l)) {
            coarse_gs_fast(h, f, l, HARMONIC_MG_NU2, 0, 1);
        } else
#endif
        {
            for (int s = 0; s < HARMONIC_MG_NU2; s++) {
                coarse_gs(h, f, l, 1);
            }
        }
        if (++done[l] < MG_GAMMA) {
            coarse_restrict(h, f, l);
            entering = 1;
            l++;
            continue;
        }
        if (l == 1) {
            return;
        }
        l--;
    }
}

#if !HARMONIC_KERNEL_COMPACT
/* Plain 5-point residual (as hrow with den 4) of simple cell c of the row vr (C columns). */
static inline int64_t res5(const hq30_t *vr, int32_t c, int32_t C)
{
    const hq30_t *q = vr + c;
    return (int64_t)q[-1] + q[1] + q[-C] + q[C] - 4 * (int64_t)q[0];
}

/* The fine residual summed into level 1 (mg_r zeroed), row by row along the run classes:
 * simple runs by the plain 5-point residual, two cells of one parent added together;
 * skipped runs jumped; the other relaxed cells by hrow. A level-1 sum of four residuals
 * |res| <= 2^41 cannot reach the saturation limit, so the order of the additions does not
 * matter: the same sums as the generic loop. */
static void fine_restrict_fast(harmonic_t *h, int f, const hq30_t *v)
{
    const int32_t R = h->rows, C = h->cols;
    const harmonic_level_t *l1 = &h->mg_level[1];
    const int64_t x = (int64_t)1 << HARMONIC_MG_XBITS;
    for (int32_t r = 0; r < R; r++) {
        const uint8_t *run = h->run[f] + r * C;
        const hq30_t *vr = v + r * C;
        int64_t *pr = h->mg_r + l1->off + (r >> 1) * l1->cols;
        int32_t c = 0;
        while (c < C) {
            unsigned b = run[c];
            if (hrun_simple((uint8_t)b)) {
                int32_t e = c + (int32_t)(b & 0x7fu);
                if ((c & 1) != 0) {
                    pr[c >> 1] += res5(vr, c, C) * x;
                    c++;
                }
                for (; c + 1 < e; c += 2) {
                    pr[c >> 1] += (res5(vr, c, C) + res5(vr, c + 1, C)) * x;
                }
                if (c < e) {
                    pr[c >> 1] += res5(vr, c, C) * x;
                    c++;
                }
                continue;
            }
            if ((b & HRUN_SKIP) != 0u) {
                c += (int32_t)(b & 0x3fu);
                continue;
            }
            int64_t s;
            int32_t den;
            hrow(h, f, v, r, c, &s, &den);
            pr[c >> 1] = sat_add(h, pr[c >> 1], (s - (int64_t)den * vr[c]) * x);
            c++;
        }
    }
}

/* The level-1 correction times alpha added to the relaxed fine cells (the simple and the
 * other runs; skipped runs are not relaxed), one rounded correction per parent and row
 * pair, projected where it is not 0: as the generic loop. */
static void fine_prolong_fast(harmonic_t *h, int f, hq30_t *v, int64_t alpha)
{
    const int32_t R = h->rows, C = h->cols;
    const harmonic_level_t *l1 = &h->mg_level[1];
    int64_t d[(HARMONIC_MAX_DIM + 1) / 2] = { 0 };   /* (all set below: l1->cols = ceil(C / 2)) */
    for (int32_t r = 0; r < R; r++) {
        if ((r & 1) == 0) {
            const int64_t *pe = h->mg_e + l1->off + (r >> 1) * l1->cols;
            for (int32_t k = 0; k < l1->cols; k++) {
                d[k] = fix_rshift_round_s64(pe[k] * alpha, 16 + HARMONIC_MG_XBITS);
            }
        }
        const uint8_t *run = h->run[f] + r * C;
        hq30_t *vr = v + r * C;
        int32_t c = 0;
        while (c < C) {
            unsigned b = run[c];
            int32_t e = c + 1;
            if (hrun_simple((uint8_t)b)) {
                e = c + (int32_t)(b & 0x7fu);
            } else if ((b & HRUN_SKIP) != 0u) {
                c += (int32_t)(b & 0x3fu);
                continue;
            }
            for (; c < e; c++) {
                int64_t dc = d[c >> 1];
                if (dc != 0) {
                    vr[c] = hproject(h, (int64_t)vr[c] + dc);
                }
            }
        }
    }
}
#endif

int64_t harmonic_mg_vcycle(harmonic_t *h, int f)
{
    hq30_t *v = hfield(h, f);
    if (h->mg_nlevels == 1) {
        for (int s = 0; s < HARMONIC_MG_COARSEST; s++) {
            fine_gs(h, f, s & 1);
        }
        return harmonic_mg_cycle_cost(h) - (int64_t)h->rows * h->cols;
    }
    for (int s = 0; s < HARMONIC_MG_NU1; s++) {
        fine_gs(h, f, 0);
    }
    zero_level(h, 1);
#if !HARMONIC_KERNEL_COMPACT
    if (h->mg_generic == 0u) {
        fine_restrict_fast(h, f, v);
    } else
#endif
    {
        for (int32_t r = 0; r < h->rows; r++) {
            const uint8_t *run = h->run[f] + r * h->cols;
            for (int32_t c = 0; c < h->cols; c++) {
                int32_t i = r * h->cols + c;
                if (!HARMONIC_KERNEL_COMPACT && hrun_simple(run[c])) {
                    /* simple cells: plain 5-point residual (as hrow with den 4); a
                     * level-1 sum of four |res| <= 2^40 cannot reach the saturation limit */
                    const hq30_t *q = v + i;
                    int64_t rs = (int64_t)q[-1] + q[1] + q[-h->cols] + q[h->cols] - 4 * (int64_t)q[0];
                    h->mg_r[parent(h, 0, r, c)] += rs * ((int64_t)1 << HARMONIC_MG_XBITS);
                    continue;
                }
                if (!hcell_relaxed(h->cell[i], f)) {
                    continue;
                }
                int64_t s;
                int32_t den;
                hrow(h, f, v, r, c, &s, &den);
                int64_t res = (s - (int64_t)den * v[i]) * ((int64_t)1 << HARMONIC_MG_XBITS);
                int32_t P = parent(h, 0, r, c);
                h->mg_r[P] = sat_add(h, h->mg_r[P], res);
            }
        }
    }
    coarse_cycle(h, f);
    int64_t alpha = step_q16(h, f, 1);
#if !HARMONIC_KERNEL_COMPACT
    if (h->mg_generic == 0u) {
        fine_prolong_fast(h, f, v, alpha);
    } else
#endif
    {
        for (int32_t r = 0; r < h->rows; r++) {
            for (int32_t c = 0; c < h->cols; c++) {
                int32_t i = r * h->cols + c;
                if (hcell_relaxed(h->cell[i], f)) {
                    int64_t ec = h->mg_e[parent(h, 0, r, c)];
                    int64_t d = fix_rshift_round_s64(ec * alpha, 16 + HARMONIC_MG_XBITS);
                    if (d != 0) {
                        v[i] = hproject(h, (int64_t)v[i] + d);
                    }
                }
            }
        }
    }
    for (int s = 0; s < HARMONIC_MG_NU2; s++) {
        fine_gs(h, f, 1);
    }
    return harmonic_mg_cycle_cost(h) - (int64_t)h->rows * h->cols;
}

#else

int64_t harmonic_mg_vcycle(harmonic_t *h, int f) { (void)h; (void)f; return 0; }

#endif
