/*
 * harmonic_internal.h - helpers shared by harmonic.c, harmonic_kernel.c,
 * harmonic_label.c, harmonic_lookup.c and the multigrid (harmonic_mg.c,
 * harmonic_mg_build.c, through harmonic_mg_internal.h). Not part of the module's
 * contract.
 */
#ifndef HC_HARMONIC_INTERNAL_H
#define HC_HARMONIC_INTERNAL_H

#include "harmonic/harmonic.h"

/* HARMONIC_KERNEL_COMPACT: harmonic.h */

#define HCELL_TYPE 3u        /* bits 0-1: harmonic_cell_t */
#define HCELL_REACHED 4u     /* component holds a goal (goals themselves too) */
#define HCELL_SOURCE 8u      /* the Neumann source */
#define HCELL_NEWREACH 16u   /* the pending labelling's REACHED (harmonic_label.c) */

#define HFIELD_D 0
#define HFIELD_N 1

/* Extra fractional bits of the coarse-level corrections (Q1.30 LSB << 8). */
#define HARMONIC_MG_XBITS 8
#define HARMONIC_MG_NU1 2        /* pre-smoothing sweeps (red-black Gauss-Seidel) */
#define HARMONIC_MG_NU2 2        /* post-smoothing sweeps */
#define HARMONIC_MG_COARSEST 24  /* Gauss-Seidel sweeps on the coarsest level (<= 2 x 2) */

static inline unsigned hcell_type(uint8_t c) { return (unsigned)c & HCELL_TYPE; }

/* Cell i is relaxed in field f: FREE and REACHED (and, for phi_N, not the source). */
static inline int hcell_relaxed(uint8_t c, int f)
{
    unsigned m = (unsigned)c & (HCELL_TYPE | HCELL_REACHED | HCELL_SOURCE);
    return f == HFIELD_D ? (m & (HCELL_TYPE | HCELL_REACHED)) == HCELL_REACHED
                         : m == HCELL_REACHED;
}

/* Neighbour row/column with wrap; -1 beyond a bounded edge. */
static inline int32_t hnb(int32_t i, int32_t d, int32_t n, int wrap)
{
    int32_t j = i + d;
    if (j < 0) {
        return wrap ? n - 1 : -1;
    }
    if (j >= n) {
        return wrap ? 0 : -1;
    }
    return j;
}

/* The four neighbour indices (up, down, left, right) of (r, c), -1 at a
 * bounded edge. */
void hnbrs(const harmonic_t *h, int32_t r, int32_t c, int32_t nb[4]);   /* harmonic.c */

/* Which fields the blend needs: bit f set if field f has a non-zero weight. */
static inline unsigned hfields(const harmonic_t *h)
{
    return (h->k > 0 ? 1u : 0u) | (h->k < HQ30_ONE ? 2u : 0u);
}

/* How many fields the blend needs (1 or 2). */
static inline int32_t hnfields(const harmonic_t *h)
{
    return (h->k > 0 ? 1 : 0) + (h->k < HQ30_ONE ? 1 : 0);
}

static inline hq30_t *hfield(harmonic_t *h, int f) { return f == HFIELD_D ? h->phi_d : h->phi_n; }
static inline const hq30_t *hfield_c(const harmonic_t *h, int f) { return f == HFIELD_D ? h->phi_d : h->phi_n; }

/* Operator row of relaxed cell i in field f, on the values v (current field):
 * *s = sum of the neighbour values the update averages (phi_D: all four, an
 * edge counted as 1; phi_N: the non-obstacle ones), *den = their count, so
 * that mean = s / den and residual*4 = s - den*v[i] (exact: for phi_N the
 * mirror terms cancel). 0 <= s <= 4 * 2^30. Out of line (harmonic.c): only
 * the cells the row kernels do not cover take it, and one copy saves flash. */
void hrow(const harmonic_t *h, int f, const hq30_t *v, int32_t r, int32_t c, int64_t *s, int32_t *den);

/* Rounded quotient of a non-negative numerator by den in 1..4. s is a sum of den values in
 * [0, 2^30], so for den = 3, s + 1 < 2^32: a 32-bit division (one UDIV on the Cortex-M3; the
 * 64-bit one is a library call of ~100 instructions there). */
static inline int64_t hdiv_small(int64_t s, int32_t den)
{
    switch (den) {
    case 4: return (s + 2) >> 2;
    case 3: return (int64_t)((uint32_t)(s + 1) / 3u);
    case 2: return (s + 1) >> 1;
    default: return s;
    }
}

/* Rounded signed quotient n/d, d > 0, ties away from zero. */
static inline int64_t hdiv_round(int64_t n, int64_t d)
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

/* |x|/4 rounded up, as Q1.30 (|x| <= 2^33). */
static inline hq30_t hres4(int64_t x)
{
    int64_t m = x < 0 ? -x : x;
    return (hq30_t)((m + 3) >> 2);
}

/* Store an update of a relaxed cell: projected onto [0, 1], projections counted. */
static inline hq30_t hproject(harmonic_t *h, int64_t x)
{
    if (x < 0) {
        h->clamps++;
        return 0;
    }
    if (x > (int64_t)HQ30_ONE) {
        h->clamps++;
        return HQ30_ONE;
    }
    return (hq30_t)x;
}

/* One red-black SOR half sweep's cell update (omega in Q8.24, >= 1); returns
 * the cell's residual before the update (Q1.30). The step is the Gauss-Seidel
 * step delta plus the over-relaxation excess (omega - 1) delta truncated
 * toward zero: near the solution (|delta| < 1/(omega - 1) LSB) it is plain
 * Gauss-Seidel. Rounding omega delta to nearest instead overshoots every
 * 1-LSB correction by one LSB when omega >= 1.5 and makes limit cycles that
 * floor the residual at ~9 LSB. The fixed points are those of the rounded
 * mean either way (no bias). |delta (omega - 1)| < 2^30 * 2^24 = 2^54. */
static inline hq30_t hsor_cell(harmonic_t *h, int f, hq30_t *v, int32_t r, int32_t c, int32_t omega_q24)
{
    int64_t s;
    int32_t den;
    int32_t i = r * h->cols + c;
    hrow(h, f, v, r, c, &s, &den);
    int64_t old = v[i];
    int64_t delta = hdiv_small(s, den) - old;
    if (delta != 0) {
        /* |delta| <= 2^30 and omega - 1 < 2^24: one 32 x 32 -> 64-bit product */
        int64_t ex = (int64_t)(int32_t)delta * (int32_t)(omega_q24 - (1 << 24));
        ex = ex >= 0 ? ex >> 24 : -((-ex) >> 24);
        v[i] = hproject(h, old + delta + ex);
    }
    return hres4(s - (int64_t)den * old);
}

/* harmonic.c: the generic (any cell) Jacobi update and residual of (r, c). */
hq30_t harmonic_jacobi_cell(harmonic_t *h, int f, hq30_t *v, int32_t r, int32_t c);
hq30_t harmonic_check_cell(const harmonic_t *h, int f, const hq30_t *v, int32_t r, int32_t c);

/* Row kernels (harmonic_kernel.c). kind HKERN_SWEEP updates the relaxed cells
 * of field f at columns c, c + step, ... < e of row r (step 1: Jacobi from the
 * line buffers; step 2: red-black, omega om in Q8.24, 1 << 24 = Gauss-Seidel),
 * HKERN_CHECK only measures; returns max(est, the largest residual met), Q1.30. */
#define HKERN_SWEEP 0
#define HKERN_CHECK 1
hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est);
#if !HARMONIC_KERNEL_COMPACT
/* Host: the whole rows r, r + 1, ... < lim of field f (as fine_work would
 * take them one by one from the cursor at the start of row r: positions
 * of colour `colour` for step 2, the Jacobi row-start copies of the line
 * buffers for a Jacobi sweep) while the budget `left` covers each row. Returns
 * the rows done; *spent = their visits, *est = max(*est, their residuals). */
int32_t harmonic_kernel_rows(harmonic_t *h, int kind, int f, int32_t r, int32_t lim, int32_t step, int colour,
                             int32_t om, int64_t left, int64_t *spent, hq30_t *est);
#endif
/* Fill h->run from the cell flags (end of harmonic_label). run[f][i], per
 * cell of a row, read left to right from any column:
 *   HRUN_SIMPLE | n  cells i .. i+n-1 (n 1..127) are simple (the plain 5-point mean)
 *   HRUN_SKIP | n    cells i .. i+n-1 (n 1..63) are not relaxed in field f
 *   HRUN_OTHER       cell i is relaxed but not simple (the general update); on
 *                    the host ORed with m << 1, m bits 0-3: the neighbours up,
 *                    down, left, right that are in the operator row, and with
 *                    HRUN_VEC if cells i + 1 and i + 2 have the same mask (a run
 *                    for the 8-lane kernel; columns 1 .. C - 2, den 1-3 for phi_N) */
#define HRUN_SIMPLE 0x80u
#define HRUN_SKIP 0x40u
#define HRUN_OTHER 0x01u
#define HRUN_VEC 0x20u
static inline int hrun_simple(uint8_t b) { return b >= HRUN_SIMPLE; }
void harmonic_kernel_runs(harmonic_t *h);
/* The same for rows r0 .. r1 (inclusive, 0 <= r0 <= r1 < rows) only: a cell's class depends
 * on its own flags and its four neighbours' types, so a changed cell changes its own row and
 * the rows above and below (harmonic_add_obstacle). */
void harmonic_kernel_runs_rows(harmonic_t *h, int32_t r0, int32_t r1);
/* The cost model (harmonic_cost.h) of the row step over positions c, c + step, ... < e of
 * row r of field f (kind HKERN_SWEEP or HKERN_CHECK), cut to what `cost_left` covers: returns
 * the end column e' (c <= e' <= e, e' = c + k step for the k whole positions that fit, or e)
 * and *cost = the model cost of [c, e') including the row step (0 if e' = c); its items are
 * added to *cnt (NULL: not counted). */
int32_t harmonic_cost_cut(const harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                          int64_t cost_left, int64_t *cost, harmonic_count_t *cnt);

/* Multigrid (harmonic_mg_build.c: the levels, their operators, the cost of a cycle;
 * harmonic_mg.c: the cycle). */
void harmonic_mg_build(harmonic_t *h);
/* One V-cycle on field f; returns the cell visits spent. */
int64_t harmonic_mg_vcycle(harmonic_t *h, int f);
/* Visits of one V-cycle on one field (after harmonic_mg_build). */
int64_t harmonic_mg_cycle_cost(const harmonic_t *h);

/* harmonic_label.c: component labelling, all at once (setup) or resumable (the tick). */
void harmonic_label(harmonic_t *h);
/* Start (or restart) the resumable labelling; the old REACHED flags stay in force. */
void harmonic_label_begin(harmonic_t *h);
int harmonic_label_pending(const harmonic_t *h);
/* Continue the pending labelling for at most cost_left (harmonic_cost.h); returns the cost
 * spent. When it finishes, the new flags are in force and the relaxation starts afresh. */
int64_t harmonic_label_step(harmonic_t *h, int64_t cost_left);
/* The run classes of row r of a learned obstacle and of its neighbours' rows. */
void harmonic_learn_row(harmonic_t *h, int32_t r);

/* Cells, values or k changed: sample caches start afresh, the relaxation restarts its sweep
 * and is not converged (the cursor's phase 0 is idle). */
static inline void hinvalidate(harmonic_t *h)
{
    h->gen++;
    h->converged = 0;
    h->cur.phase = 0;
}

#endif
