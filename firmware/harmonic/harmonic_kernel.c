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
 * holds 0 in goals and 1 at the source. harmonic_label() marks the simple
 * cells and stores, per field, the length of the run of simple cells that
 * starts at each cell (harmonic_t.run, capped at 255); the kernels below walk
 * those runs without any per-cell test. Every other relaxed cell goes through
 * the generic update, so results are bit-for-bit those of the generic code
 * (tests/unit/test_harmonic.c compares both on every map, solver and k).
 *
 * Arithmetic per simple cell (exactly the generic update with den = 4):
 *   s     = sum of the four neighbours           (int64, 0..2^32)
 *   d4    = s - 4 v                              (4 x residual, |d4| <= 2^32)
 *   mean  = (s + 2) >> 2                         (rounded, in [0, 2^30]: no projection)
 *   delta = mean - v = (d4 + 2) >> 2
 *   SOR:  v + delta + trunc0(delta (omega - 1))  projected onto [0, 1], counted
 * The residual estimate keeps the extremes of d4 and converts once per row:
 * ceil(|d4| / 4) is monotone in |d4|, so the maximum is the same.
 */
#include "harmonic/harmonic_internal.h"

/* HARMONIC_KERNEL_COMPACT: harmonic_internal.h */

/* Running extremes of d4 over a row: max |d4| = max(hi, -lo); tracking both
 * costs two compare-and-move pairs per cell, one less than |d4| then max. */
typedef struct {
    int64_t hi, lo;
} hk_ext_t;

/* Max |d4|, converted to the Q1.30 residual ceil(|d4| / 4). */
static inline hq30_t res_of(const hk_ext_t *x)
{
    int64_t m = x->hi > -x->lo ? x->hi : -x->lo;
    return (hq30_t)((m + 3) >> 2);
}

#if !HARMONIC_KERNEL_COMPACT
/* Gauss-Seidel (omega = 1) over columns c, c + 2, ... < e of the row at p
 * (n = row length), all simple. The right neighbour of one cell is the left
 * one of the next (same colour cells are never neighbours): three loads per
 * cell. */
static void gs_run(hq30_t *p, int32_t n, int32_t c, int32_t e, hk_ext_t *x)
{
    hq30_t *q = p + c;
    hq30_t *const end = p + e;
    int64_t hi = x->hi, lo = x->lo;
    int64_t left = q[-1];
    for (; q < end; q += 2) {
        int64_t right = q[1];
        int64_t s = left + right + q[-n] + q[n];
        int64_t d4 = s - 4 * (int64_t)q[0];
        hi = d4 > hi ? d4 : hi;
        lo = d4 < lo ? d4 : lo;
        q[0] = (hq30_t)((s + 2) >> 2);
        left = right;
    }
    x->hi = hi;
    x->lo = lo;
}

#endif

/* SOR (omega_q24 > 1 << 24, w = omega_q24 - 2^24) over the same run; counts
 * projections in *clamps. */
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
/* Jacobi over columns c..e-1 (stride 1), all simple: old values of this row
 * in cur, of the row above in up; the row below is still old in p + n. */
static void jacobi_run(hq30_t *p, const hq30_t *up, const hq30_t *cur, int32_t n, int32_t c, int32_t e,
                       hk_ext_t *x)
{
    int64_t hi = x->hi, lo = x->lo;
    int64_t left = cur[c - 1], mid = cur[c];
    for (; c < e; c++) {
        int64_t right = cur[c + 1];
        int64_t s = left + right + up[c] + p[c + n];
        int64_t d4 = s - 4 * mid;
        hi = d4 > hi ? d4 : hi;
        lo = d4 < lo ? d4 : lo;
        p[c] = (hq30_t)((s + 2) >> 2);
        left = mid;
        mid = right;
    }
    x->hi = hi;
    x->lo = lo;
}

/* Residual check over columns c, c + step, ... < e, all simple. */
static void check_run(const hq30_t *p, int32_t n, int32_t c, int32_t e, int32_t step, hk_ext_t *x)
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

#endif

hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est)
{
    hq30_t *v = hfield(h, f);
    const int32_t n = h->cols;
    const int32_t base = r * n;
    hq30_t *p = v + base;
    const uint8_t *run = h->run[f] + base;
    const uint8_t *cell = h->cell + base;
    const int64_t w = (int64_t)om - (1 << 24);
    hk_ext_t x = { 0, 0 };
    while (c < e) {
        int32_t len = run[c];
        if (len > 0 && ((kind == HKERN_SWEEP && step == 2) || !HARMONIC_KERNEL_COMPACT)) {
            int32_t end = c + len < e ? c + len : e;
#if HARMONIC_KERNEL_COMPACT
            sor_run(p, n, c, end, w, &x, &h->clamps);
#else
            if (kind != HKERN_SWEEP) {
                check_run(p, n, c, end, step, &x);
            } else if (step == 1) {
                jacobi_run(p, h->line_prev, h->line_cur, n, c, end, &x);
            } else if (w != 0) {
                sor_run(p, n, c, end, w, &x, &h->clamps);
            } else {
                gs_run(p, n, c, end, &x);
            }
#endif
            c += step == 1 ? end - c : (end - c + 1) & ~1;   /* first column of the stride at or after end */
            continue;
        }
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
        c += step;
    }
    hq30_t rm = res_of(&x);
    return rm > est ? rm : est;
}

/* Run lengths of the simple cells of both fields (after the labelling). */
void harmonic_kernel_runs(harmonic_t *h)
{
    const int32_t R = h->rows, C = h->cols;
    for (int f = 0; f < 2; f++) {
        uint8_t *run = h->run[f];
        for (int32_t r = 0; r < R; r++) {
            int32_t len = 0;
            for (int32_t c = C - 1; c >= 0; c--) {
                int32_t i = r * C + c;
                int simple = r > 0 && r < R - 1 && c > 0 && c < C - 1 && hcell_relaxed(h->cell[i], f);
                if (simple && f == HFIELD_N) {
                    simple = hcell_type(h->cell[i - 1]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i + 1]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i - C]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i + C]) != HARMONIC_OBSTACLE;
                }
                len = simple ? (len < 255 ? len + 1 : 255) : 0;
                run[i] = (uint8_t)len;
            }
        }
    }
}
