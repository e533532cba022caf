/*
 * harmonic_kernel.c - the row kernels of the relaxation sweeps (Jacobi,
 * red-black Gauss-Seidel / SOR, the residual check), in plain scalar C: the
 * same code on the host and on the Cortex-M3.
 *
 * Why: the generic cell update (hsor_cell, jacobi_cell in harmonic.c) finds
 * its four neighbours through the wrap/edge logic, tests each neighbour's type
 * and divides by a variable count: about 170 instructions per cell update on
 * x86-64 (callgrind, maps/rooms_256.map). Most relaxed cells are "simple":
 * not on the grid's outer ring and, for phi_N, without an obstacle neighbour.
 * For them the update is the plain 5-point mean of the four stored neighbour
 * values, because the stored values already are the boundary values: phi_D
 * holds 1 in obstacles (and in unreached free cells) and 0 in goals; phi_N
 * holds 0 in goals and 1 at the source. harmonic_label() classifies the cells
 * of each row into runs (harmonic_t.run, HRUN_* in harmonic_internal.h):
 * simple cells, cells that field f does not relax (skipped in one step), and
 * the other relaxed cells (ring, next to an obstacle for phi_N), which take
 * the general update (other_cell below: the same sums as hrow, without the
 * out-of-line calls). Results are bit-for-bit those of the generic code.
 *
 * Arithmetic per simple cell (exactly the generic update with den = 4):
 *   s     = sum of the four neighbours           (0..2^32)
 *   mean  = (s + 2) >> 2                         (rounded, in [0, 2^30]: no projection)
 *   res   = ceil(|s - 4 v| / 4) = max(ceil(s/4) - v, v - floor(s/4))
 *   SOR:  v + delta + trunc0(delta (omega - 1))  projected onto [0, 1], counted
 * The Jacobi, Gauss-Seidel and check kernels work in 32-bit unsigned lanes
 * (which the host compiler vectorises; harmonic_kernel.o is built with -O3):
 * every stored value is in [0, 2^30] (all updates are projected, the
 * boundary values are 0 and 1), so u = a + b and w = c + d are <= 2^31 and
 *   A = floor(s/2) = (u & w) + ((u ^ w) >> 1)   (the carry-free average), b = s & 1 = (u ^ w) & 1
 *   floor(s/4) = A >> 1,  mean = (A + 1) >> 1,  ceil(s/4) = (A + b + 1) >> 1
 * (floor((t + 2)/4) = floor((floor(t/2) + 1)/2) for t >= 0), and both
 * residual terms are in [-2^30, 2^30]. The SOR kernel keeps int64 (the
 * product delta (omega - 1) needs 55 bits).
 */
#include <string.h>

#include "harmonic/harmonic_internal.h"

/* Running extremes of d4 = s - 4 v over a row (SOR kernel): max |d4| =
 * max(hi, -lo); tracking both costs two compare-and-move pairs per cell, one
 * less than |d4| then max. */
typedef struct {
    int64_t hi, lo;
} hk_ext_t;

/* Max |d4|, converted to the Q1.30 residual ceil(|d4| / 4). */
static inline hq30_t res_of(const hk_ext_t *x)
{
    int64_t m = x->hi > -x->lo ? x->hi : -x->lo;
    return (hq30_t)((m + 3) >> 2);
}

/* SOR (omega_q24 > 1 << 24, w = omega_q24 - 2^24) over columns c, c + 2, ...
 * < e of the row at p (n = row length), all simple; counts projections in
 * *clamps. The right neighbour of one cell is the left one of the next (same
 * colour cells are never neighbours): three loads per cell. */
static void sor_run(hq30_t *p, int32_t n, int32_t c, int32_t e, int64_t w, hk_ext_t *x, int64_t *clamps)
{
    hq30_t *q = p + c;
    hq30_t *const end = p + e;
    int64_t hi = x->hi, lo = x->lo, nclamp = 0;
    int64_t left = q[-1];
    for (; q < end; q += 2) {
        int64_t right = q[1];
        int64_t s = left + right + q[-n] + q[n];
        int64_t old = q[0];
        int64_t d4 = s - 4 * old;
        hi = d4 > hi ? d4 : hi;
        lo = d4 < lo ? d4 : lo;
        int64_t delta = (d4 + 2) >> 2;
        int64_t ex = delta * w;
        ex = (ex + (ex < 0 ? ((int64_t)1 << 24) - 1 : 0)) >> 24;   /* truncated toward zero */
        int64_t y = old + delta + ex;
        nclamp += (y < 0) + (y > (int64_t)HQ30_ONE);
        y = y < 0 ? 0 : y;
        y = y > (int64_t)HQ30_ONE ? (int64_t)HQ30_ONE : y;
        q[0] = (hq30_t)y;
        left = right;
    }
    *clamps += nclamp;
    x->hi = hi;
    x->lo = lo;
}

#if !HARMONIC_KERNEL_COMPACT
/* Host only: GCC on x86-64 also compiles the three 32-bit run kernels for
 * AVX2 (8 lanes, vpmaxsd, three-operand forms) and picks the version at load
 * time (target_clones: an ifunc resolver reads CPUID); the C is the same, so
 * the results are too. Elsewhere (Cortex-M3, clang, other hosts) a plain
 * function. HARMONIC_KERNEL_CLONES=0 turns it off. */
#ifndef HARMONIC_KERNEL_CLONES
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define HARMONIC_KERNEL_CLONES 1
#else
#define HARMONIC_KERNEL_CLONES 0
#endif
#endif
#if HARMONIC_KERNEL_CLONES
#define HK_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HK_CLONES
#endif

/* The 32-bit cell arithmetic (see the top of the file): from the pair sums u
 * (left + right) and w (up + down) and the old value v, the rounded mean and
 * the two residual terms ceil(s/4) - v and v - floor(s/4). */
#define HK_CELL32(u, w, v, mean, rhi, rlo)                                  \
    do {                                                                    \
        uint32_t a_ = ((u) & (w)) + (((u) ^ (w)) >> 1);                     \
        uint32_t a1_ = a_ + 1u;                                             \
        (mean) = a1_ >> 1;                                                  \
        (rhi) = (int32_t)((a1_ + (((u) ^ (w)) & 1u)) >> 1) - (v);           \
        (rlo) = (v) - (int32_t)(a_ >> 1);                                   \
    } while (0)

/* Jacobi over n contiguous simple cells: old values of the row in cur (cur[-1]
 * and cur[n] are read), of the row above in up, of the row below in dn; the
 * new values go to out. Returns the largest residual (>= *res). */
HK_CLONES static hq30_t jacobi_run(hq30_t *restrict out, const hq30_t *restrict cur, const hq30_t *restrict up,
                         const hq30_t *restrict dn, int32_t n, hq30_t res)
{
    int32_t hi = res, lo = res;
    for (int32_t j = 0; j < n; j++) {
        uint32_t u = (uint32_t)cur[j - 1] + (uint32_t)cur[j + 1];
        uint32_t w = (uint32_t)up[j] + (uint32_t)dn[j];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, w, cur[j], mean, rhi, rlo);
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
        out[j] = (hq30_t)mean;
    }
    return hi > lo ? hi : lo;
}

/* Gauss-Seidel (omega = 1) over the m cells q[0], q[2], ..., q[2m - 2] of one
 * colour (all simple; q[-1] and q[2m - 1] are read), rows above and below at
 * up and dn: the new values and the untouched other colour go to t[0 .. 2m - 1]
 * (contiguous stores, which vectorise), copied back by the caller. Same
 * result as the in-place update: a cell's four neighbours are of the other
 * colour. */
HK_CLONES static hq30_t gs_run(hq30_t *restrict t, const hq30_t *restrict q, const hq30_t *restrict up,
                     const hq30_t *restrict dn, int32_t m, hq30_t res)
{
    int32_t hi = res, lo = res;
    for (int32_t k = 0; k < m; k++) {
        uint32_t u = (uint32_t)q[2 * k - 1] + (uint32_t)q[2 * k + 1];
        uint32_t w = (uint32_t)up[2 * k] + (uint32_t)dn[2 * k];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, w, q[2 * k], mean, rhi, rlo);
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
        t[2 * k] = (hq30_t)mean;
        t[2 * k + 1] = q[2 * k + 1];
    }
    return hi > lo ? hi : lo;
}

/* Residual over n contiguous simple cells at q (row length rl). */
HK_CLONES static hq30_t check_run(const hq30_t *q, int32_t rl, int32_t n, hq30_t res)
{
    int32_t hi = res, lo = res;
    for (int32_t j = 0; j < n; j++) {
        uint32_t u = (uint32_t)q[j - 1] + (uint32_t)q[j + 1];
        uint32_t w = (uint32_t)q[j - rl] + (uint32_t)q[j + rl];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, w, q[j], mean, rhi, rlo);
        (void)mean;
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
    }
    return hi > lo ? hi : lo;
}

/* Check over columns c, c + step, ... < e (step 2: a red-black check), all
 * simple, in int64. */
static void check_run_strided(const hq30_t *p, int32_t n, int32_t c, int32_t e, int32_t step, hk_ext_t *x)
{
    int64_t hi = x->hi, lo = x->lo;
    for (; c < e; c += step) {
        int64_t s = (int64_t)p[c - 1] + p[c + 1] + p[c - n] + p[c + n];
        int64_t d4 = s - 4 * (int64_t)p[c];
        hi = d4 > hi ? d4 : hi;
        lo = d4 < lo ? d4 : lo;
    }
    x->hi = hi;
    x->lo = lo;
}

/* Where the neighbours of the cells of row r are: the rows above and below
 * (-1 beyond a bounded edge) and the values the update reads there (Jacobi:
 * the old values, as jac_old in harmonic.c; otherwise the field in place). */
typedef struct {
    int32_t ru, rd;
    const hq30_t *vu, *vd, *vc;   /* values of rows ru, rd, r (NULL beyond an edge) */
} hk_rows_t;

static const hq30_t *old_row(const harmonic_t *h, const hq30_t *v, int32_t rr, int32_t r)
{
    if (rr == r) {
        return h->line_cur;
    }
    if (rr < r) {
        return rr == r - 1 ? h->line_prev : h->line_first;
    }
    return v + rr * h->cols;
}

static void rows_of(const harmonic_t *h, const hq30_t *v, int32_t r, int jacobi, hk_rows_t *w)
{
    int wy = (h->wrap & HARMONIC_WRAP_Y) != 0u;
    w->ru = hnb(r, -1, h->rows, wy);
    w->rd = hnb(r, 1, h->rows, wy);
    if (jacobi) {
        w->vu = w->ru < 0 ? NULL : old_row(h, v, w->ru, r);
        w->vd = w->rd < 0 ? NULL : old_row(h, v, w->rd, r);
        w->vc = h->line_cur;
    } else {
        w->vu = w->ru < 0 ? NULL : v + w->ru * h->cols;
        w->vd = w->rd < 0 ? NULL : v + w->rd * h->cols;
        w->vc = v + r * h->cols;
    }
}

/* A relaxed cell that is not simple: the operator row of hrow (phi_D: all
 * four neighbours, an edge counted as 1; phi_N: the in-range non-obstacle
 * ones) from the rows in w, then exactly the update of harmonic_check_cell,
 * harmonic_jacobi_cell or hsor_cell. Returns the cell's residual. */
static hq30_t other_cell(harmonic_t *h, int kind, int f, hq30_t *v, const hk_rows_t *w, int32_t r, int32_t c,
                         int32_t step, int32_t om)
{
    const int32_t C = h->cols;
    int wx = (h->wrap & HARMONIC_WRAP_X) != 0u;
    int32_t cl = hnb(c, -1, C, wx), cr = hnb(c, 1, C, wx);
    int64_t s;
    int32_t den;
    if (f == HFIELD_D) {
        s = (int64_t)(w->vu != NULL ? w->vu[c] : HQ30_ONE) + (w->vd != NULL ? w->vd[c] : HQ30_ONE) +
            (cl >= 0 ? w->vc[cl] : HQ30_ONE) + (cr >= 0 ? w->vc[cr] : HQ30_ONE);
        den = 4;
    } else {
        const uint8_t *ct = h->cell + r * C;
        int in[4];
        in[0] = w->ru >= 0 && hcell_type(h->cell[w->ru * C + c]) != HARMONIC_OBSTACLE;
        in[1] = w->rd >= 0 && hcell_type(h->cell[w->rd * C + c]) != HARMONIC_OBSTACLE;
        in[2] = cl >= 0 && hcell_type(ct[cl]) != HARMONIC_OBSTACLE;
        in[3] = cr >= 0 && hcell_type(ct[cr]) != HARMONIC_OBSTACLE;
        s = (in[0] ? (int64_t)w->vu[c] : 0) + (in[1] ? (int64_t)w->vd[c] : 0) + (in[2] ? (int64_t)w->vc[cl] : 0) +
            (in[3] ? (int64_t)w->vc[cr] : 0);
        den = in[0] + in[1] + in[2] + in[3];
    }
    hq30_t *cell = v + r * C + c;
    if (kind != HKERN_SWEEP) {
        return hres4(s - (int64_t)den * *cell);
    }
    if (step == 1) {
        int64_t old = h->line_cur[c];
        *cell = hproject(h, hdiv_small(s, den));
        return hres4(s - (int64_t)den * old);
    }
    int64_t old = *cell;
    int64_t delta = hdiv_small(s, den) - old;
    if (delta != 0) {
        int64_t ex = delta * (int64_t)(om - (1 << 24));
        ex = ex >= 0 ? ex >> 24 : -((-ex) >> 24);
        *cell = hproject(h, old + delta + ex);
    }
    return hres4(s - (int64_t)den * old);
}
#endif

hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est)
{
    hq30_t *v = hfield(h, f);
    const int32_t n = h->cols;
    const int32_t base = r * n;
    hq30_t *p = v + base;
    const uint8_t *run = h->run[f] + base;
    const int64_t w = (int64_t)om - (1 << 24);
    hk_ext_t x = { 0, 0 };
#if !HARMONIC_KERNEL_COMPACT
    int jacobi = HARMONIC_WITH_JACOBI && kind == HKERN_SWEEP && step == 1;
    hk_rows_t rw;
    rows_of(h, v, r, jacobi, &rw);
#else
    const uint8_t *cell = h->cell + base;
#endif
    while (c < e) {
        unsigned b = run[c];
        if (b >= HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SIMPLE);
            int32_t end = c + len < e ? c + len : e;
#if HARMONIC_KERNEL_COMPACT
            if (kind == HKERN_SWEEP && step == 2) {
                sor_run(p, n, c, end, w, &x, &h->clamps);
                c += (end - c + 1) & ~1;   /* first column of the stride at or after end */
                continue;
            }
#else
            if (kind != HKERN_SWEEP) {
                if (step == 1) {
                    est = check_run(p + c, n, end - c, est);
                } else {
                    check_run_strided(p, n, c, end, step, &x);
                }
            } else if (step == 1) {
                est = jacobi_run(p + c, h->line_cur + c, h->line_prev + c, p + n + c, end - c, est);
            } else if (w != 0) {
                sor_run(p, n, c, end, w, &x, &h->clamps);
            } else {
                int32_t m = (end - c + 1) >> 1;
                est = gs_run(h->line_tmp, p + c, p + c - n, p + c + n, m, est);
                memcpy(p + c, h->line_tmp, (size_t)(2 * m - 1) * sizeof(hq30_t));
            }
            c += step == 1 ? end - c : (end - c + 1) & ~1;   /* first column of the stride at or after end */
            continue;
#endif
        }
        if (b >= HRUN_SKIP && b < HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SKIP);
            c += step == 1 ? len : (len + 1) & ~1;
            continue;
        }
        /* HRUN_OTHER (and, compact, a simple cell outside the red-black sweep) */
#if HARMONIC_KERNEL_COMPACT
        if (hcell_relaxed(cell[c], f)) {
            hq30_t res;
            if (kind != HKERN_SWEEP) {
                res = harmonic_check_cell(h, f, v, r, c);
            } else if (step == 1) {
                res = harmonic_jacobi_cell(h, f, v, r, c);
            } else {
                res = hsor_cell(h, f, v, r, c, om);
            }
            est = res > est ? res : est;
        }
#else
        {
            hq30_t res = other_cell(h, kind, f, v, &rw, r, c, step, om);
            est = res > est ? res : est;
        }
#endif
        c += step;
    }
    hq30_t rm = res_of(&x);
    return rm > est ? rm : est;
}

/* Run classes of the cells of both fields (after the labelling). */
void harmonic_kernel_runs(harmonic_t *h)
{
    const int32_t R = h->rows, C = h->cols;
    for (int f = 0; f < 2; f++) {
        uint8_t *run = h->run[f];
        for (int32_t r = 0; r < R; r++) {
            unsigned prev = 0;   /* class of the cell to the right */
            int32_t len = 0;
            for (int32_t c = C - 1; c >= 0; c--) {
                int32_t i = r * C + c;
                int relaxed = hcell_relaxed(h->cell[i], f);
                int simple = relaxed && r > 0 && r < R - 1 && c > 0 && c < C - 1;
                if (simple && f == HFIELD_N) {
                    simple = hcell_type(h->cell[i - 1]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i + 1]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i - C]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i + C]) != HARMONIC_OBSTACLE;
                }
                unsigned cls = simple ? HRUN_SIMPLE : relaxed ? HRUN_OTHER : HRUN_SKIP;
                int32_t cap = cls == HRUN_SIMPLE ? 127 : 63;
                len = cls == prev && len < cap ? len + 1 : 1;
                prev = cls;
                run[i] = (uint8_t)(cls == HRUN_OTHER ? HRUN_OTHER : cls | (unsigned)len);
            }
        }
    }
}
