/*
 * harmonic.h - the harmonic field over a configuration-space grid: a software
 * resistive grid (Connolly & Grupen 1992, sections 2, 3 and 5; Tarassenko &
 * Blake 1991). The user-level description, figures and
 * measured numbers are in docs/harmonic_field_solver.md.
 *
 * Grid. rows x cols cells, row-major, cell (r, c) has index r*cols + c. The
 * column axis is "x" (theta1 in the arm's c-space), the row axis is "y"
 * (theta3). Each axis is bounded (the cells beyond the edge are obstacles) or
 * periodic (a revolute joint without limits). Cells are FREE, OBSTACLE or GOAL.
 * One free cell may be the SOURCE (the start configuration) of the Neumann
 * field, see below.
 *
 * Potentials: hq30_t, signed Q1.30 in an int32_t (1.0 = 2^30, LSB = 9.3e-10).
 *   Why: every potential lies in [0, 1] (maximum principle), so one integer
 *   bit is all the range needed and the remaining 30 bits are all precision
 *   (the design asks for >= 30 fractional bits). int32 storage halves the RAM
 *   of an int64 format (two 256 x 256 fields: 512 KiB instead of 1 MiB; two
 *   64 x 64 fields on the Cortex-M3: 32 KiB). Sums of the four neighbours and
 *   all products are formed in int64 (headroom >= 2^28, see harmonic.c).
 *   Every relaxation update is projected onto [0, 1] (the box that holds the
 *   solution, so the projected iteration converges to the same field); the
 *   projections are counted in harmonic_t.clamps, and no narrowing to int32
 *   can overflow. Saturation events (fix_sat_t) therefore stay 0 on every
 *   legal input; the counter exists to prove it (tests/unit/test_harmonic.c).
 *
 * The two fields and their blend (paper 3.3):
 *   phi_D  Dirichlet: obstacles (and bounded edges) at 1, goals at 0.
 *   phi_N  Neumann: values reflected across obstacle faces and bounded edges
 *          (n . grad phi = 0: an obstacle neighbour is a removed resistor),
 *          goals at 0, the SOURCE cell at 1 (the current injected at the start
 *          of Tarassenko & Blake's grid). Without a source the Neumann problem
 *          has only the goals as data and phi_N is identically 0 wherever a
 *          goal is reachable: the blend then carries only k phi_D.
 *   phi = k phi_D + (1 - k) phi_N,  k in [0, 1] (hq30_t), default 0.98 (paper 7).
 *   Only the fields with a non-zero weight are relaxed.
 *
 * No path (paper 3.2, Conjecture 1). A connected-component pass (4-connected,
 * through free cells, wrapping on periodic axes) marks every cell of a
 * component that holds a goal REACHED. Unreached free cells are not relaxed:
 * both fields hold exactly 1 there, so phi is exactly 1 and grad phi exactly 0,
 * and lookups there return HARMONIC_NO_PATH.
 *
 * Residual (the stopping measure), in Q1.30:
 *   res = max over relaxed cells i of ceil(|sum_j phit_j - 4 phi_i| / 4)
 *       = max_i |phi_i - mean of the four (ghost) neighbour values|,
 * where phit_j is neighbour j's value after the boundary condition: for phi_D
 * an obstacle or bounded edge contributes 1; for phi_N it contributes phi_i
 * itself (the mirror value); goals contribute 0, the source 1, a periodic axis
 * wraps. The residual of the blend is the maximum over the relaxed fields.
 *
 * Solvers (harmonic.c, harmonic_mg.c, harmonic_mg_build.c):
 *   JACOBI     every cell to the mean of its neighbours' old values, what the
 *              analog grid does; in place with three line buffers.
 *   SOR        red-black successive over-relaxation, omega = 2/(1 + sigma),
 *              sigma = pi sqrt((1/a^2 + 1/b^2)/2), a = rows + 1, b = cols + 1:
 *              the optimum for the obstacle-free Dirichlet grid (for a square
 *              grid sigma = pi h ~ sin(pi h), h = 1/(n+1)); obstacles shrink the
 *              effective domain, so this omega is on the safe (large) side.
 *              phi_N uses sigma / 2: with Dirichlet data only at the goals and
 *              the source its slowest mode is a quarter wave, as in a grid
 *              twice as long (measured on maps/rooms_128.map, k = 0: 1478
 *              sweeps instead of 2861 with the Dirichlet omega). The
 *              over-relaxation excess is truncated toward zero, so SOR
 *              reaches a 1-LSB residual like Jacobi (harmonic_internal.h).
 *   MULTIGRID  W-cycles (MG_GAMMA, harmonic_mg_internal.h; counted in "vcycles") of
 *              an aggregation multigrid: 2 x 2 aggregates,
 *              piecewise-constant transfer and the Galerkin coarse operator
 *              P^T A P, which is again a 5-point stencil with small integer
 *              weights and takes obstacles, goals, the source, Neumann faces
 *              and periodic wrap into account exactly at every level;
 *              red-black Gauss-Seidel smoothing, coarse correction scaled by
 *              the energy-minimising step (E.R)/(E^T A_c E), computed on the
 *              coarse level. Convergence is guaranteed (symmetric smoother,
 *              energy-non-increasing coarse correction). Weak for phi_N on
 *              mazes and dense clutter (see docs/harmonic_field_solver.md).
 *
 * Anytime operation. harmonic_relax() takes a budget in cell visits (one
 * visit = one cell position of one field looked at by a sweep or a residual
 * pass) and never spends more on relaxation. Not counted: after a topology
 * change (set_cell, set_source) the call first re-labels the components
 * (raster passes until nothing changes: measured 0.8 sweep-times on
 * maps/rooms_256.map, 3.6 on the 15-leg maps/maze.map; about one pass per
 * corridor turn in the worst case) and, for multigrid, rebuilds the coarse
 * operators (about 1 sweep-time). Jacobi and SOR resume mid-sweep at the next
 * call. A multigrid V-cycle is atomic: it runs only if its whole cost fits the
 * remaining budget; a smaller remainder is spent on red-black SOR visits, so a
 * tick budget below one V-cycle still converges (at SOR speed). Setting cells
 * marks the topology dirty: the next call re-labels the components and
 * rebuilds the coarse operators, and relaxation continues from the current
 * field (no restart).
 *
 * Inside the tick (harmonic_relax_cost, harmonic_cost.h): also at most a cost
 * in Cortex-M3 instructions, charged per row step, run and cell by its class,
 * so that a tick's relaxation is bounded in what the board really spends; no
 * V-cycles and no multigrid rebuild there (red-black SOR only). A learned
 * obstacle (harmonic_add_obstacle, harmonic_label.c) is applied at once when
 * its 8-ring keeps every path, else by a labelling resumable across calls
 * inside the same cost limit; the field is usable meanwhile.
 *
 * Lookup (harmonic_lookup.c): phi and grad phi at a continuous point (cell
 * centres at integer coordinates) by bilinear interpolation of the cell values
 * and of their central differences, the steepest-descent streamline.
 *
 * Storage is static, sized at compile time: HARMONIC_MAX_DIM bounds rows and
 * cols (default 256 on the host, 64 when compiled for an M-profile ARM, i.e.
 * the Cortex-M3 size build; override with -DHARMONIC_MAX_DIM=N), and
 * -DHARMONIC_WITH_MULTIGRID=0 drops the multigrid arrays. sizeof(harmonic_t):
 *   MAX_DIM 256: 1 844 160 B (725 448 without multigrid)
 *   MAX_DIM 128:   469 440 B (182 728)
 *   MAX_DIM  64:   122 048 B  (46 536)
 *   MAX_DIM  32:    33 344 B  (12 232)
 * (2 bytes per cell of that are the run classes of the row kernels, and 18
 * bytes per coarse cell the reciprocals of the multigrid's host fast path;
 * with HARMONIC_KERNEL_COMPACT, the M-profile default, none of the
 * reciprocals, the red-black row buffer line_tmp (4 x MAX_DIM bytes), the
 * HARMONIC_ROW_PAD slack or plain_kernels: 94 376 B at 64.)
 * The caller owns the struct (static storage: it is too big for a stack).
 *
 * No floating point, no heap allocation, no libc I/O.
 */
#ifndef HC_HARMONIC_H
#define HC_HARMONIC_H

#include <stdint.h>

#include "fixed/fixed.h"

#ifndef HARMONIC_MAX_DIM
#if defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M'
#define HARMONIC_MAX_DIM 64     /* Cortex-M (tools/firmware-size): 92 KiB with multigrid */
#else
#define HARMONIC_MAX_DIM 256
#endif
#endif
/* HARMONIC_KERNEL_COMPACT (default on M-profile ARM, where flash is the
 * limit): one red-black row kernel (the SOR one, exact for omega = 1 too),
 * the generic update everywhere else; the host build adds the Jacobi,
 * Gauss-Seidel and check kernels and their row buffer (harmonic_kernel.c).
 * Same results either way. */
#ifndef HARMONIC_KERNEL_COMPACT
#if (defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M') || !defined(__SIZEOF_INT128__)
/* (also on a host without unsigned __int128, e.g. 32-bit: the multigrid's host fast path
 * forms its reciprocal quotients in 128 bits) */
#define HARMONIC_KERNEL_COMPACT 1
#else
#define HARMONIC_KERNEL_COMPACT 0
#endif
#endif
/* Cells past the end of the fields and Jacobi line buffers that the host's
 * vector row kernels may read (harmonic_kernel.c); none with the compact set. */
#if HARMONIC_KERNEL_COMPACT
#define HARMONIC_ROW_PAD 0
#else
#define HARMONIC_ROW_PAD 16
#endif
#ifndef HARMONIC_WITH_MULTIGRID
#define HARMONIC_WITH_MULTIGRID 1
#endif
/* HARMONIC_WITH_JACOBI (default 1; 0 on M-profile ARM, where flash is the limit): the
 * Jacobi solver. The firmware relaxes with MULTIGRID (hnav_build) and its red-black SOR
 * fallback only, so its image leaves Jacobi out; harmonic_set_solver then refuses
 * HARMONIC_JACOBI (FIX_EDOMAIN). The line buffers stay (harmonic_t keeps its layout). */
#ifndef HARMONIC_WITH_JACOBI
#if defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M'
#define HARMONIC_WITH_JACOBI 0
#else
#define HARMONIC_WITH_JACOBI 1
#endif
#endif
#define HARMONIC_MAX_CELLS (HARMONIC_MAX_DIM * HARMONIC_MAX_DIM)
#define HARMONIC_MG_MAX_LEVELS 12
/* Cells of all coarse levels together: sum_{l>=1} ceil(R/2^l) ceil(C/2^l)
 * < R C / 3 + (R + C) + levels. */
#define HARMONIC_MG_CELLS (HARMONIC_MAX_CELLS / 3 + 2 * HARMONIC_MAX_DIM + HARMONIC_MG_MAX_LEVELS)

typedef int32_t hq30_t;                      /* Q1.30: potentials, residuals, gradients per cell, k */
#define HQ30_FRAC_BITS 30
#define HQ30_ONE ((hq30_t)0x40000000)         /* 1.0 */
/* Compile-time constant num/den in Q1.30, rounded (den > 0, |num/den| < 2). */
#define HQ30_RATIO(num, den) ((hq30_t)((((int64_t)(num) << 31) / (den) + 1) >> 1))

typedef enum { HARMONIC_FREE = 0, HARMONIC_OBSTACLE = 1, HARMONIC_GOAL = 2 } harmonic_cell_t;

/* Axis flags for harmonic_init(). */
#define HARMONIC_WRAP_X 1u   /* columns wrap: cell (r, cols-1) neighbours (r, 0) */
#define HARMONIC_WRAP_Y 2u   /* rows wrap */

typedef enum { HARMONIC_JACOBI = 0, HARMONIC_SOR = 1, HARMONIC_MULTIGRID = 2 } harmonic_solver_t;

typedef enum {
    HARMONIC_OK = 0,
    HARMONIC_NO_PATH,      /* in a free component without a goal: phi = 1, grad = 0 exactly */
    HARMONIC_IN_OBSTACLE,  /* the point's cell is an obstacle */
    HARMONIC_AT_GOAL,      /* the point's cell is a goal (streamline: reached) */
    HARMONIC_OUTSIDE,      /* beyond a bounded axis */
    HARMONIC_STALLED,      /* streamline: no step and no neighbour cell lowers phi (a flat plateau) */
    HARMONIC_MAX_STEPS     /* streamline: step limit reached */
} harmonic_status_t;

/* Relaxation cursor (internal; resumable sweeps). */
typedef struct {
    uint8_t phase;         /* 0 idle/converged, 1 sweep, 2 residual check */
    uint8_t field;         /* 0 = phi_D, 1 = phi_N */
    uint8_t colour;        /* red-black colour of the current half sweep */
    int32_t r, c;          /* next cell */
    hq30_t est;            /* running max |update residual| of the sweep */
    hq30_t chk;            /* running max residual of the check pass */
} harmonic_cursor_t;

/* What the cost model (harmonic_cost.h) charged, item by item, since init: the work the
 * tick's relaxation did, by class (make bench regresses the board's instruction counts on
 * these; docs/m3_target.md). */
typedef struct {
    int64_t rows;          /* row steps */
    int64_t runs;          /* runs of simple or of skipped cells entered */
    int64_t simple;        /* simple cells swept */
    int64_t simple_check;  /* simple cells checked */
    int64_t other;         /* other relaxed cells (generic update or check) */
    int64_t label;         /* cells looked at by the resumable labelling */
    int64_t learn;         /* learned obstacles applied locally */
} harmonic_count_t;

/* Learned obstacles applied locally and waiting for the next relax call (more between two
 * calls: the resumable labelling instead). */
#define HARMONIC_LEARN_ROWS 4

/* Resumable component labelling (internal; harmonic_label.c). */
typedef struct {
    uint8_t phase;         /* 0 none pending, 1 clear the new flags, 2 raster passes, 3 put in force */
    uint8_t dir;           /* raster pass direction: 0 forward, 1 backward */
    uint8_t changed;       /* the current pass marked a cell */
    int32_t q;             /* next position (cell; row in phase 3) */
} harmonic_labelling_t;

typedef struct {
    int32_t rows, cols;             /* grid size per level */
    int32_t off;                    /* first cell of the level in the coarse arrays */
    int32_t unknowns[2];            /* coarse cells with a relaxed child, per field */
} harmonic_level_t;

typedef struct {
    /* geometry */
    int32_t rows, cols;             /* 1..HARMONIC_MAX_DIM */
    uint8_t wrap;                   /* HARMONIC_WRAP_X | HARMONIC_WRAP_Y */
    int32_t source;                 /* cell index of the Neumann source, -1 none */
    /* cell[i]: bits 0-1 harmonic_cell_t, bit 2 REACHED (component holds a goal) */
    uint8_t cell[HARMONIC_MAX_CELLS];
    /* (HARMONIC_ROW_PAD: cells the host row kernels may read past a run, never change) */
    hq30_t phi_d[HARMONIC_MAX_CELLS + HARMONIC_ROW_PAD];   /* Q1.30 Dirichlet field; obstacles 1, goals 0 */
    hq30_t phi_n[HARMONIC_MAX_CELLS + HARMONIC_ROW_PAD];   /* Q1.30 Neumann field; goals 0, source 1, obstacles 1 (unused) */
    /* run[f][i]: the class of cell i for field f and the length of the run
     * of that class that starts at i in its row (HRUN_* in
     * harmonic_internal.h): "simple" (relaxed, off the outer ring, for phi_N
     * no obstacle neighbour: the plain 5-point update applies), not relaxed,
     * or another relaxed cell; set by the labelling, read by the row kernels
     * (harmonic_kernel.c) */
    uint8_t run[2][HARMONIC_MAX_CELLS];
    /* parameters */
    hq30_t k;                       /* Q1.30 blend weight of phi_D, [0, 1] */
    hq30_t tol;                     /* Q1.30 stop when residual <= tol (default 1e-6 = 1074 LSB) */
    int32_t omega_q24[2];           /* SOR omega per field (phi_D, phi_N), Q8.24, [1, 2) */
    harmonic_solver_t solver;
    /* relaxation state */
    int topo_dirty;                 /* cells changed since the last labelling */
    int converged;                  /* 1 when the last check pass met tol and nothing changed since */
    hq30_t residual;                /* Q1.30 last exact residual (check pass), HQ30_ONE before any */
    hq30_t estimate;                /* Q1.30 max update residual of the last completed sweep (Jacobi:
                                     * the exact residual of the field before that sweep) */
    harmonic_cursor_t cur;
    harmonic_labelling_t lab;       /* the labelling in progress (learned obstacle, cost limit) */
    int32_t learn_row[HARMONIC_LEARN_ROWS]; /* learned obstacles whose rows' run classes the
                                     * next relax call redoes first (harmonic_add_obstacle) */
    int32_t n_learn_rows;
    /* generation of the field: changes (wrapping) whenever a cell, a field value, the
     * labelling, the source, k or tol may have changed (those setters, init, the labelling,
     * every relax call that works; not set_solver / set_omega, which change no value);
     * a harmonic_sample_cache_t holds only entries of one generation */
    uint32_t gen;
    hq30_t line_prev[HARMONIC_MAX_DIM + HARMONIC_ROW_PAD];  /* Jacobi: old values of row r-1 */
    hq30_t line_cur[HARMONIC_MAX_DIM + HARMONIC_ROW_PAD];   /* Jacobi: old values of row r */
    hq30_t line_first[HARMONIC_MAX_DIM + HARMONIC_ROW_PAD]; /* Jacobi: old values of row 0 (periodic y) */
#if !HARMONIC_KERNEL_COMPACT
    hq30_t line_tmp[HARMONIC_MAX_DIM];   /* red-black row kernel: the new run, copied back */
    uint8_t plain_kernels;          /* host: 1 = the plain C row kernels even where the CPU has
                                     * AVX2 (0 after init; the tests compare the two) */
#endif
    /* statistics (since init; never reset by relax) */
    int64_t work;                   /* cell visits spent */
    int64_t sweeps;                 /* completed fine sweeps over all relaxed fields (Jacobi/SOR) */
    int64_t vcycles;                /* completed V-cycles (each over all relaxed fields) */
    int64_t checks;                 /* completed residual check passes */
    int64_t clamps;                 /* updates projected onto [0, 1] */
    int64_t relabels;               /* component labellings */
    int64_t local_learns;           /* obstacles added with the local update (harmonic_add_obstacle) */
    int64_t cost;                   /* model cost spent under a cost limit (harmonic_relax_cost) */
    harmonic_count_t cnt;           /* the items of that cost */
    fix_sat_t sat;                  /* saturation events: 0 on legal input */
#if HARMONIC_WITH_MULTIGRID
    int32_t mg_nlevels;             /* levels including the fine one (>= 1) */
    int64_t mg_cost;                /* cell visits of one V-cycle over the relaxed fields + check */
    harmonic_level_t mg_level[HARMONIC_MG_MAX_LEVELS];
    /* Galerkin coarse operators, per field, per coarse cell: diag = 0 marks a
     * cell without relaxed children. Integer weights (unitless conductances). */
    int32_t mg_diag[2][HARMONIC_MG_CELLS];
    uint16_t mg_we[2][HARMONIC_MG_CELLS]; /* coupling to the east neighbour */
    uint16_t mg_ws[2][HARMONIC_MG_CELLS]; /* coupling to the south neighbour */
    int64_t mg_e[HARMONIC_MG_CELLS];      /* correction, Q1.30 LSB << HARMONIC_MG_XBITS */
    int64_t mg_r[HARMONIC_MG_CELLS];      /* restricted residual, same scale */
    int mg_dirty;                   /* coarse operators out of date */
#if !HARMONIC_KERNEL_COMPACT
    /* Host fast path of the coarse levels (harmonic_mg.c): per field and coarse
     * cell, the exact reciprocal of diag (m = ceil(2^sh / diag), sh = 62 +
     * ceil(log2 diag); 0 where diag = 0), so that the Gauss-Seidel division is
     * a multiplication. mg_generic = 1 (tests) runs the generic code instead. */
    uint64_t mg_rcp[2][HARMONIC_MG_CELLS];  /* m above (<= 2^63) */
    uint8_t mg_rsh[2][HARMONIC_MG_CELLS];   /* lg = ceil(log2 diag) (sh = 62 + lg), 0..31 */
    uint8_t mg_generic;             /* 1 = the generic coarse code (tests compare the two) */
#endif
#endif
} harmonic_t;

/* Per-call report of harmonic_relax(). */
typedef struct {
    int64_t work;          /* cell visits spent in this call (<= budget) */
    int64_t cost;          /* model cost spent in this call (harmonic_relax_cost; 0 without a limit) */
    int32_t sweeps;        /* fine sweeps completed in this call */
    int32_t vcycles;       /* V-cycles completed in this call */
    hq30_t residual;       /* Q1.30 last exact residual */
    int converged;         /* residual <= tol, confirmed by a check pass */
} harmonic_report_t;

/* All cells FREE, no source, fields at their start value (1 in free cells),
 * k = 0.98, tol = 1e-6, solver SOR, omega for this grid.
 * FIX_EDOMAIN if rows or cols is outside 1..HARMONIC_MAX_DIM or wrap has
 * other bits (h unaltered then). */
fix_err_t harmonic_init(harmonic_t *h, int32_t rows, int32_t cols, uint8_t wrap);

/* Set one cell (setup, or at run time: a learned obstacle). Out-of-range
 * coordinates: FIX_EDOMAIN, nothing changes. An obstacle or goal on the source
 * cell removes the source. The field value of a new obstacle or goal is set
 * (1 or 0), other cells keep theirs; the next relax re-labels. */
fix_err_t harmonic_set_cell(harmonic_t *h, int32_t r, int32_t c, harmonic_cell_t t);
harmonic_cell_t harmonic_get_cell(const harmonic_t *h, int32_t r, int32_t c);
/* The Neumann source (start cell), a FREE cell; r = -1 clears it.
 * FIX_EDOMAIN if out of range or not FREE. */
fix_err_t harmonic_set_source(harmonic_t *h, int32_t r, int32_t c);
/* k in [0, HQ30_ONE], else FIX_EDOMAIN. */
fix_err_t harmonic_set_k(harmonic_t *h, hq30_t k);
/* tol > 0, else FIX_EDOMAIN. */
fix_err_t harmonic_set_tol(harmonic_t *h, hq30_t tol);
/* FIX_EDOMAIN for an unknown solver, or MULTIGRID when built without it. */
fix_err_t harmonic_set_solver(harmonic_t *h, harmonic_solver_t s);
/* Override the SOR omega of both fields (Q8.24, in [1, 2)), else FIX_EDOMAIN. */
fix_err_t harmonic_set_omega(harmonic_t *h, int32_t omega_q24);
/* The omega harmonic_init() picks for a rows x cols grid (Q8.24), for phi_D
 * (neumann = 0) or phi_N (neumann = 1). */
int32_t harmonic_omega_opt(int32_t rows, int32_t cols, int neumann);
/* Field back to the start value (free cells 1): a fresh solve follows. */
void harmonic_reset_field(harmonic_t *h);

/* Relax with the selected solver until converged or the budget (cell visits,
 * > 0) is spent. Returns 1 if converged, 0 if the budget ran out. */
int harmonic_relax(harmonic_t *h, int64_t budget, harmonic_report_t *rep);
/* The same inside a tick: also at most `cost` (> 0) of the cost model of
 * harmonic_cost.h (Cortex-M3 instructions), less what learned obstacles have
 * cost since the last call; a pending labelling takes the cost first. Under a
 * cost limit there are no V-cycles and no multigrid rebuild (their cost is
 * not modelled: red-black SOR only), and a topology change is labelled by the
 * resumable labelling. cost <= 0: harmonic_relax. */
int harmonic_relax_cost(harmonic_t *h, int64_t budget, int64_t cost, harmonic_report_t *rep);
/* A learned obstacle at (r, c), a FREE cell (else FIX_EDOMAIN): the cell at once (an
 * obstacle at 1 in both fields: what lookups see from now on), and the rest in the next
 * relax call, inside its cost: where the cell keeps every path (harmonic_label.c) the run
 * classes of its rows, else the resumable labelling; the general harmonic_set_cell path
 * for the source cell or before the first labelling. A few hundred instructions here. */
fix_err_t harmonic_add_obstacle(harmonic_t *h, int32_t r, int32_t c);
/* Exact residual of the relaxed fields now (a full pass; does not touch the
 * statistics). Labels first if the topology changed (not const). */
hq30_t harmonic_residual(harmonic_t *h);

/* 1 if cell i is FREE and its component holds no goal (valid after a relax). */
int harmonic_cell_no_path(const harmonic_t *h, int32_t i);
/* Blended potential of cell i (Q1.30). */
hq30_t harmonic_cell_phi(const harmonic_t *h, int32_t i);

/* Lookup at a continuous point (y = row, x = column, q16 cells; cell centres
 * at integers). phi and grad = (dphi/drow, dphi/dcol) per cell, Q1.30.
 * Returns OK, NO_PATH (phi = 1, grad = 0 exactly), IN_OBSTACLE (phi = 1,
 * grad = 0), AT_GOAL (values still filled) or OUTSIDE. */
harmonic_status_t harmonic_sample(const harmonic_t *h, q16_t y, q16_t x, hq30_t *phi, hq30_t grad[2]);

/* harmonic_sample with a cache of the four corners' blended cell values and gradients
 * (the costly part of a lookup): the same results as harmonic_sample, bit for bit. The
 * entries belong to one 2 x 2 block (y0 = floor(y), x0 = floor(x)) and one field
 * generation (h->gen); a lookup in another block or after the field changed starts
 * afresh, and a corner is computed only when a lookup needs it. Between lookups in the
 * same block of an unchanged field (a controller whose field has converged, sampling at
 * a slowly moving configuration) only the weights, the sums and the divisions remain.
 * A cache serves one field: reset it (harmonic_sample_cache_reset) before using it on
 * another harmonic_t. */
typedef struct {
    int32_t  y0, x0;       /* the block (floor of the lookup point, before wrapping) */
    uint32_t gen;          /* h->gen of the entries */
    uint32_t have;         /* bit q: corner q's entry is computed; bit 4: the block data; 0: empty */
    int32_t  ay[2], ax[2]; /* the block's row and column indices (wrapped; -1 beyond a bounded axis) */
    uint8_t  cell[4];      /* the corners' cell bytes (an obstacle beyond a bounded axis) */
    uint8_t  use;          /* bit q: corner q is usable (inside, not an obstacle, reached) */
    hq30_t   val[4];       /* corner q = (row bit << 1) | column bit: blended value, Q1.30 */
    hq30_t   g[4][2];      /* and gradient (per row, per column), Q1.30 */
} harmonic_sample_cache_t;
void harmonic_sample_cache_reset(harmonic_sample_cache_t *c);
harmonic_status_t harmonic_sample_cached(const harmonic_t *h, harmonic_sample_cache_t *c, q16_t y, q16_t x,
                                         hq30_t *phi, hq30_t grad[2]);

/* Streamline by steepest descent from (y0, x0) with step `step` (q16 cells,
 * > 0; 0.25 is a good value), at most max_steps steps. Writes the distinct
 * cells it passes (index, in order, starting with the start cell) to cells
 * (capacity cap; n_cells counts all, even beyond cap) and, if pts != NULL, the
 * points (y, x pairs, q16; capacity pts_cap points; n_pts counts all).
 * length = arc length in q16 cells. Returns AT_GOAL when a goal cell is
 * entered, NO_PATH, IN_OBSTACLE/OUTSIDE (start not free), STALLED or
 * MAX_STEPS. Never steps into an obstacle cell, nor diagonally past one
 * (two obstacles meeting at a corner close the grid, as in the labelling).
 * Each step goes along -grad phi (else along one axis at the full step:
 * sliding along a wall; then halving the step, down to 1/8) and must lower
 * phi; if none does (the interpolated gradient next to an obstacle corner
 * can point uphill; grad phi = 0 at a saddle), the streamline moves to the
 * lowest neighbouring cell centre below phi; if there is none it is on a
 * flat plateau: STALLED. phi strictly decreases along the points. */
typedef struct {
    uint32_t *cells; int32_t cap; int32_t n_cells;
    q16_t *pts; int32_t pts_cap; int32_t n_pts;
    q16_t length;
    uint32_t last_cell;   /* internal */
} harmonic_path_t;
harmonic_status_t harmonic_streamline(const harmonic_t *h, q16_t y0, q16_t x0, q16_t step,
                                      int32_t max_steps, harmonic_path_t *path);

const char *harmonic_status_name(harmonic_status_t s);
const char *harmonic_solver_name(harmonic_solver_t s);

#endif
