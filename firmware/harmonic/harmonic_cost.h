/*
 * harmonic_cost.h - the cost model of the relaxation inside the tick, in
 * Cortex-M3 instructions (docs/m3_target.md, "The field tick on the budget").
 *
 * Why a model: the tick's relaxation is bounded before it runs, the same way on
 * the host and on the board (one code; the command streams stay bit-identical),
 * so the bound cannot be a clock reading. Counting cell visits is not enough:
 * on the M3 a simple cell (the plain 5-point mean, sor_run) costs ~65
 * instructions, a cell next to an obstacle or on the grid's ring ~200, a
 * skipped cell next to nothing, and a row step and a run ~350 and ~70 (before
 * this model, 4096 visits took 234,154 instructions in open space and 410,425
 * near the box). The model charges each
 * row step, each run and each cell by its class; harmonic_relax_cost() spends
 * at most its cost limit and stops at the first cell that would not fit.
 *
 * The constants are about 1.2 times what the board's code takes per item: a
 * least-squares fit of the tickcount plugin's per-tick counts on netduino2 on
 * the items of each tick (tools/m3cost RUN; docs/m3_target.md has the table).
 * tools/m3cost also checks what matters for the budget, that every field tick
 * less its modelled relaxation fits m3_tick_budget - relax_cost; test_pil and
 * make pil run it, make bench prints the fits beside these constants. Units:
 * M3 instructions.
 */
#ifndef HC_HARMONIC_COST_H
#define HC_HARMONIC_COST_H

/* one row call: fine_work's cursor logic, the cost cut, the kernel's set-up */
#define HCOST_ROW 360
/* one run of simple cells (entering sor_run / the check loop) or of skipped cells */
#define HCOST_RUN 150
/* one simple cell in a red-black SOR half sweep (sor_run: int64 on a 32-bit core) */
#define HCOST_SIMPLE 72
/* one simple cell in a residual check pass */
#define HCOST_SIMPLE_CHECK 50
/* one other relaxed cell (ring, next to an obstacle for phi_N): the generic update */
#define HCOST_OTHER 250
/* one cell looked at by the resumable component labelling (harmonic_label_step);
 * at most HCOST_LEARN_PER_COL (HNAV_TICK_COST_MIN relies on it) */
#define HCOST_LABEL 220
/* a learned obstacle applied locally: the run classes of three rows of both fields (the
 * relax call after harmonic_add_obstacle), per column */
#define HCOST_LEARN_BASE 4000
#define HCOST_LEARN_PER_COL 300

#endif
