/*
 * harmonic_kernel.c - the row kernels of the relaxation sweeps (Jacobi,
 * red-black Gauss-Seidel / SOR, the residual check): plain scalar C, which the
 * Cortex-M3 build (HARMONIC_KERNEL_COMPACT: the SOR row kernel only) and a host
 * without AVX2 run, and on a host with AVX2 an intrinsics row loop chosen at
 * run time (below), with the same results bit for bit.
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
 * residual terms are in [-2^30, 2^30]. The scalar SOR kernel (sor_run, the
 * plain C and Cortex-M3 path) does the same in 32 bits and forms only the
 * product delta (omega - 1) (up to 54 bits) as one 32 x 32 -> 64 multiply. The AVX2 path below does the same SOR step in 32-bit lanes
 * (hk8_sor_step): |delta| <= 2^30 times w << 8 (w = omega_q24 - 2^24 <
 * 2^24) by vpmuludq, the high halves of the 64-bit products, the sign put
 * back with vpsignd (truncation toward zero), the projection and its count
 * by compare masks; bit-for-bit the int64 result.
 *
 * Host with AVX2 (GCC, x86-64 Linux, chosen at run time): the row loop
 * hk_row_avx2 in intrinsics, for the overhead around the arithmetic: whole
 * 8-lane chunks with a masked last one (no scalar remainder; the fields and
 * line buffers have HARMONIC_ROW_PAD cells of slack for the reads past a run),
 * red-black runs in place (two contiguous loads per row and operand,
 * de-interleaved by shuffles), runs of other cells with one neighbour mask on
 * 8 lanes, the remaining other cells of a row 8 at a time with gathers, and
 * harmonic_kernel_rows taking all the whole rows of a half sweep that the
 * budget covers in one call; one copy of the row loop per mode (check,
 * Jacobi, Gauss-Seidel, SOR with omega > 1), SOR through the same runs,
 * masked runs and gathers as Gauss-Seidel. docs/performance_harmonic.md,
 * "Kernel, round 3" and "Kernel, round 4".
 */
#include <string.h>

#include "harmonic/harmonic_cost.h"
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

/* SOR (omega_q24 > 1 << 24, w = omega_q24 - 2^24 < 2^24) over columns c, c + 2,
 * ... < e of the row at p (n = row length), all simple; returns max(res, the
 * largest residual before the update); counts projections in *clamps. The
 * right neighbour of one cell is the left one of the next (same colour cells
 * are never neighbours): three loads per cell. In 32-bit lanes as HK_CELL32
 * (the mean, the residual), delta = mean - v (|delta| <= 2^30) and the
 * over-relaxation excess delta w >> 24 truncated toward zero from one 32 x 32
 * -> 64-bit product (SMULL on the Cortex-M3: the int64 form took ~90
 * instructions a cell there, this ~40; harmonic_cost.h); y = mean + excess is in
 * (-2^30, 2^31), so int32 holds it before the projection. */
static hq30_t sor_run(hq30_t *p, int32_t n, int32_t c, int32_t e, int32_t w, hq30_t res, int64_t *clamps)
{
    hq30_t *q = p + c;
    hq30_t *const end = p + e;
    int32_t hi = res, lo = res, nclamp = 0;
    uint32_t left = (uint32_t)q[-1];
    for (; q < end; q += 2) {
        uint32_t right = (uint32_t)q[1];
        uint32_t u = left + right, wv = (uint32_t)q[-n] + (uint32_t)q[n];
        int32_t v = q[0];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, wv, v, mean, rhi, rlo);
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
        int64_t ex = (int64_t)((int32_t)mean - v) * w;
        ex = (ex + (ex < 0 ? ((int64_t)1 << 24) - 1 : 0)) >> 24;   /* truncated toward zero */
        int32_t y = (int32_t)mean + (int32_t)ex;
        nclamp += (y < 0) + (y > HQ30_ONE);
        y = y < 0 ? 0 : y;
        y = y > HQ30_ONE ? HQ30_ONE : y;
        q[0] = y;
        left = right;
    }
    *clamps += nclamp;
    return hi > lo ? hi : lo;
}

#if HARMONIC_KERNEL_COMPACT
/* An "other" cell of phi_N off the grid's outer ring (the compact build's fast path; the
 * generic hsor_cell / harmonic_check_cell give the same bits, ~300 instructions on the M3):
 * its neighbours are at -1, +1, -n, +n, and it has at least one obstacle neighbour (else it
 * would be simple) and, being reached, at least one that is not, so den is 1..3 and the sum
 * of the den values in [0, 2^30] fits 32 bits. w >= 0: the SOR step (w = omega_q24 - 2^24,
 * the excess truncated toward zero, projected, counted); w < 0: the residual only. Returns
 * the residual before the update, ceil(|s - den v| / 4). */
static hq30_t other_n_interior(hq30_t *q, const uint8_t *cl, int32_t n, int32_t w, int64_t *clamps)
{
    uint32_t s = 0;
    int32_t den = 0;
    const int32_t off[4] = { -1, 1, -n, n };
    for (int k = 0; k < 4; k++) {
        if (hcell_type(cl[off[k]]) != HARMONIC_OBSTACLE) {
            s += (uint32_t)q[off[k]];
            den++;
        }
    }
    const int32_t old = q[0];
    const int64_t d = (int64_t)s - (int64_t)den * old;
    if (w >= 0) {
        int32_t mean = (int32_t)(den == 3 ? (s + 1u) / 3u : den == 2 ? (s + 1u) >> 1 : s);
        int32_t delta = mean - old;
        if (delta != 0) {
            int64_t ex = (int64_t)delta * w;
            ex = (ex + (ex < 0 ? ((int64_t)1 << 24) - 1 : 0)) >> 24;   /* truncated toward zero */
            int32_t y = mean + (int32_t)ex;
            *clamps += (y < 0) + (y > HQ30_ONE);
            y = y < 0 ? 0 : y;
            q[0] = y > HQ30_ONE ? HQ30_ONE : y;
        }
    }
    return hres4(d);
}
#endif

/* Check over columns c, c + step, ... < e (step 2: a red-black check), all
 * simple, in int64 (the compact build's check pass too: the generic check of
 * a simple cell gives the same residual). */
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


#if !HARMONIC_KERNEL_COMPACT
/* Jacobi row start (as fine_work): keep the old values of row r of field f (and of row 0). */
static void hk_line_start(harmonic_t *h, int f, int32_t r)
{
    const hq30_t *row = hfield(h, f) + r * h->cols;
    size_t bytes = (size_t)h->cols * sizeof(hq30_t);
    if (r > 0) {
        memcpy(h->line_prev, h->line_cur, bytes);
    }
    memcpy(h->line_cur, row, bytes);
    if (r == 0) {
        memcpy(h->line_first, row, bytes);
    }
}

/* hk_den[m]: how many neighbours a mask m (bits 0-3) has: the den of the cell. */
static const uint8_t hk_den[16] = { 0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4 };

/* Host only: with GCC on x86-64 Linux the row loop has an AVX2 version
 * written with intrinsics (hk_row_avx2 below), chosen per call when the CPU
 * has AVX2 (__builtin_cpu_supports); the plain C kernels are the fallback
 * (and the only version elsewhere: Cortex-M3, clang, other hosts).
 * HARMONIC_KERNEL_CLONES=0 turns the AVX2 version off. */
#ifndef HARMONIC_KERNEL_CLONES
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define HARMONIC_KERNEL_CLONES 1
#else
#define HARMONIC_KERNEL_CLONES 0
#endif
#endif


/* Jacobi over n contiguous simple cells: old values of the row in cur (cur[-1]
 * and cur[n] are read), of the row above in up, of the row below in dn; the
 * new values go to out. Returns the largest residual (>= *res). */
static hq30_t jacobi_run(hq30_t *restrict out, const hq30_t *restrict cur, const hq30_t *restrict up,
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
static hq30_t gs_run(hq30_t *restrict t, const hq30_t *restrict q, const hq30_t *restrict up,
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
static hq30_t check_run(const hq30_t *q, int32_t rl, int32_t n, hq30_t res)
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

#if HARMONIC_KERNEL_CLONES
#include "harmonic/harmonic_kernel_avx2.inc"
#endif
#endif

#if HARMONIC_KERNEL_CLONES
static hq30_t kernel_row_c(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est);

hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est)
{
    if (h->plain_kernels == 0u && __builtin_cpu_supports("avx2")) {
        return hk_row1_avx2(h, kind, f, r, c, e, step, om, est);
    }
    return kernel_row_c(h, kind, f, r, c, e, step, om, est);
}

/* The plain C row loop (no AVX2). */
__attribute__((noinline)) static hq30_t kernel_row_c(harmonic_t *h, int kind, int f, int32_t r, int32_t c,
                                                     int32_t e, int32_t step, int32_t om, hq30_t est)
#else
hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est)
#endif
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
                est = sor_run(p, n, c, end, (int32_t)w, est, &h->clamps);
                c += (end - c + 1) & ~1;   /* first column of the stride at or after end */
                continue;
            }
            if (kind != HKERN_SWEEP) {
                check_run_strided(p, n, c, end, step, &x);
                c += step == 1 ? end - c : (end - c + 1) & ~1;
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
                est = sor_run(p, n, c, end, (int32_t)w, est, &h->clamps);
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
            if (f == HFIELD_N && r > 0 && r < h->rows - 1 && c > 0 && c < n - 1 && (kind != HKERN_SWEEP || step == 2)) {
                res = other_n_interior(p + c, cell + c, n, kind == HKERN_SWEEP ? (int32_t)w : -1, &h->clamps);
            } else if (kind != HKERN_SWEEP) {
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

#if !HARMONIC_KERNEL_COMPACT
/* Which of the four neighbours (bits 0-3: up, down, left, right) are in the
 * operator row of relaxed cell (r, c) of field f (as in other_cell). */
static unsigned other_mask(const harmonic_t *h, int f, int32_t r, int32_t c)
{
    int32_t nb[4];
    hnbrs(h, r, c, nb);
    unsigned m = 0;
    for (int q = 0; q < 4; q++) {
        int in = nb[q] >= 0 && (f == HFIELD_D || hcell_type(h->cell[nb[q]]) != HARMONIC_OBSTACLE);
        m |= in ? 1u << q : 0u;
    }
    return m;
}
#endif

/* Run classes of the cells of both fields (after the labelling). */
void harmonic_kernel_runs(harmonic_t *h)
{
    harmonic_kernel_runs_rows(h, 0, h->rows - 1);
}

void harmonic_kernel_runs_rows(harmonic_t *h, int32_t r0, int32_t r1)
{
    const int32_t R = h->rows, C = h->cols;
    for (int f = 0; f < 2; f++) {
        uint8_t *run = h->run[f];
        for (int32_t r = r0; r <= r1; r++) {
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
#if HARMONIC_KERNEL_COMPACT
                run[i] = (uint8_t)(cls == HRUN_OTHER ? HRUN_OTHER : cls | (unsigned)len);
#else
                unsigned byte = cls == HRUN_OTHER ? HRUN_OTHER | other_mask(h, f, r, c) << 1 : cls | (unsigned)len;
                if (cls == HRUN_OTHER && c >= 1 && c + 2 <= C - 2 && (run[i + 1] & ~HRUN_VEC) == byte &&
                    (run[i + 2] & ~HRUN_VEC) == byte &&
                    (f == HFIELD_D || (hk_den[(byte >> 1) & 15u] >= 1 && hk_den[(byte >> 1) & 15u] <= 3))) {
                    byte |= HRUN_VEC;
                }
                run[i] = (uint8_t)byte;
#endif
            }
        }
    }
}

#if !HARMONIC_KERNEL_COMPACT
int32_t harmonic_kernel_rows(harmonic_t *h, int kind, int f, int32_t r, int32_t lim, int32_t step, int colour,
                             int32_t om, int64_t left, int64_t *spent, hq30_t *est)
{
#if HARMONIC_KERNEL_CLONES
    if (h->plain_kernels == 0u && __builtin_cpu_supports("avx2")) {
        return hk_rows_avx2(h, kind, f, r, lim, step, colour, om, left, spent, est);
    }
#endif
    int32_t r0 = r;
    int64_t used = 0;
    for (; r < lim; r++) {
        int32_t c0 = step == 2 ? (r + colour) & 1 : 0;
        int32_t len = c0 >= h->cols ? 0 : (h->cols - c0 + step - 1) >> (step - 1);
        if (len > left - used) {
            break;
        }
        if (kind == HKERN_SWEEP && step == 1) {
            hk_line_start(h, f, r);
        }
        if (len > 0) {
            *est = harmonic_kernel_row(h, kind, f, r, c0, c0 + (len - 1) * step + 1, step, om, *est);
        }
        used += len;
    }
    *spent = used;
    return r - r0;
}
#endif

int32_t harmonic_cost_cut(const harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                          int64_t cost_left, int64_t *cost, harmonic_count_t *cnt)
{
    harmonic_count_t k = { 0, 0, 0, 0, 0, 0, 0 };
    /* walks the runs as harmonic_kernel_row does (the same classes, the same strides) */
    const uint8_t *run = h->run[f] + r * h->cols;
    const int64_t simple = kind == HKERN_SWEEP ? HCOST_SIMPLE : HCOST_SIMPLE_CHECK;
    const int32_t c0 = c;
    int64_t acc = HCOST_ROW;
    if (acc > cost_left) {
        *cost = 0;
        return c;
    }
    while (c < e) {
        unsigned b = run[c];
        if (b >= HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SIMPLE);
            int32_t end = c + len < e ? c + len : e;
            int64_t cells = step == 1 ? end - c : (end - c + 1) >> 1;
            int64_t room = (cost_left - acc - HCOST_RUN) / simple;
            if (room < cells) {
                if (room > 0) {
                    acc += HCOST_RUN + room * simple;
                    c += (int32_t)room * step;
                    k.runs++;
                    *(kind == HKERN_SWEEP ? &k.simple : &k.simple_check) += room;
                }
                break;
            }
            acc += HCOST_RUN + cells * simple;
            k.runs++;
            *(kind == HKERN_SWEEP ? &k.simple : &k.simple_check) += cells;
            c += step == 1 ? end - c : (end - c + 1) & ~1;
            continue;
        }
        if (b >= HRUN_SKIP) {
            if (acc + HCOST_RUN > cost_left) {
                break;
            }
            int32_t len = (int32_t)(b - HRUN_SKIP);
            acc += HCOST_RUN;
            k.runs++;
            c += step == 1 ? len : (len + 1) & ~1;
            continue;
        }
        if (acc + HCOST_OTHER > cost_left) {
            break;
        }
        acc += HCOST_OTHER;
        k.other++;
        c += step;
    }
    if (c > e) {
        c = e;
    }
    *cost = c > c0 ? acc : 0;
    if (cnt != NULL && c > c0) {
        cnt->rows++;
        cnt->runs += k.runs;
        cnt->simple += k.simple;
        cnt->simple_check += k.simple_check;
        cnt->other += k.other;
    }
    return c;
}
