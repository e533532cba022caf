/*
 * harmonic_nav.h - the harmonic field as the controller uses it (Connolly &
 * Grupen 1992, sections 5-8): the c-space field of the scenario built and
 * relaxed at start, kept relaxing inside the tick on a fixed budget, the
 * streamline velocity at the measured configuration, goals, no-path, and
 * obstacle cells learned from persistent contact.
 *
 * Field. A rows x cols grid over theta1 (columns, [-pi, pi], bounded: the
 * arm does not turn through the wrap, and the loop's state check accepts
 * theta1 within +-(pi + 0.1) only) and theta3 (rows, [-pi, pi), periodic) built by harmonic_cspace.c from the
 * workspace boxes the controller knows (links thickened by their radius), the
 * joint limits of theta3 and the virtual-obstacle band around the elbow
 * singularities (|det J| < det_min). Goals: joint-space points with a radius
 * (a box of half-width radius around each) or one workspace point with a
 * radius (every configuration whose end point lies within it: both elbow
 * branches). If a goal region holds no cell centre, the cell containing the
 * goal point is the goal. The Neumann source is the start cell.
 *
 * Start quality (documented in docs/harmonic_navigation.md): hnav_build relaxes
 * with the multigrid solver until the residual is <= start_tol (default 1e-7, the ticks' own)
 * or start_budget cell visits are spent; the ticks then continue with the same
 * solver down to tol (default 1e-7) at tick_budget visits and at most tick_cost Cortex-M3
 * instructions of the cost model per tick (harmonic_cost.h: red-black SOR, no V-cycles inside
 * the tick). A learned cell is applied locally when that keeps every path, else by the
 * resumable labelling, inside the same limit (harmonic_label.c); the arm steers by the field
 * as it is meanwhile, with the learned cell already an obstacle in it.
 *
 * Streamline velocity (section 5): v_psi = -speed * s * g / |g|, g = grad phi
 * at the measured configuration converted from per-cell to per-radian
 * (dphi/dtheta1 = dphi/dcol * cols / 2 pi, same for rows), s = min(1, d /
 * slow_radius) with d the joint-space distance (rad, theta1 wrapped) to the
 * nearest goal point: full speed far away, slowing linearly near the goal.
 * The direction is normalised because |grad phi| spans orders of magnitude
 * (the Dirichlet field is nearly flat far from the goal); the field sets the
 * direction, the speed limit the magnitude.
 *
 * Learning (section 8, Fig. 19): the caller decides when contact is
 * persistent; hnav_learn marks as OBSTACLE the cell next to the arm's cell in
 * the direction of -f (the contact torque points out of the obstacle, so the
 * obstacle lies on the -f side), rounded to one of the 8 neighbours. It never
 * marks the arm's own cell or a goal, and keeps the list of learned cells.
 *
 * Units: theta rad (Q15.16), speeds rad/s (Q15.16), potentials Q1.30.
 * No floating point, no heap: the harmonic_t is the caller's (static).
 */
#ifndef HC_HARMONIC_NAV_H
#define HC_HARMONIC_NAV_H

#include "harmonic/harmonic.h"
#include "harmonic/harmonic_cspace.h"
#include "harmonic/harmonic_cost.h"

#define HNAV_MAX_GOALS 4
#define HNAV_MAX_LEARNED 512
/* Default cost limit of the tick's relaxation (M3 instructions): the tick budget of 60,000
 * (docs/m3_target.md) less the rest of a field tick on the board (measured worst ~15,000:
 * lookup, admittance, the link's decode and encode) with room to spare. */
#define HNAV_TICK_COST_DEFAULT 36000
/* The least cost limit for a grid of `cols` columns (harmonic_cost.h): a learned obstacle
 * (whose cost the tick's limit includes) and then a row step and one generic cell; it also
 * covers a row of the labelling's last phase (HCOST_LABEL <= HCOST_LEARN_PER_COL), so that
 * every tick makes progress. 23,810 at 64 columns. */
#define HNAV_TICK_COST_MIN(cols) \
    (HCOST_LEARN_BASE + HCOST_ROW + HCOST_OTHER + (int64_t)HCOST_LEARN_PER_COL * (cols))

typedef struct {
    int32_t rows, cols;             /* grid size, 4..HARMONIC_MAX_DIM */
    hcs_config_t cs;                /* c-space mapping and the known workspace boxes */
    int      goal_ws;               /* 0: goals are joint points; 1: one workspace point */
    int32_t  n_goals;               /* joint goals: 1..HNAV_MAX_GOALS; workspace: 1 */
    q16_t    goal[HNAV_MAX_GOALS][2]; /* rad (theta1, theta3), or m (x, y) for goal_ws */
    q16_t    goal_radius;           /* rad (joint) or m (workspace), > 0 */
    hq30_t   k;                     /* blend weight of phi_D, [0, 1] */
    hq30_t   start_tol;             /* start quality: relaxed at start until residual <= this */
    hq30_t   tol;                   /* then relaxed inside the ticks until residual <= this */
    int64_t  start_budget;          /* cell visits at most at start (> 0) */
    int64_t  tick_budget;           /* cell visits per tick (>= 0; 0 = no relaxation in the tick) */
    int64_t  tick_cost;             /* and at most this much of the cost model per tick, in Cortex-M3
                                     * instructions (harmonic_cost.h; 0 = no cost limit, else
                                     * >= HNAV_TICK_COST_MIN(cols)) */
    q16_t    speed;                 /* rad/s: |v_psi| far from the goal (> 0) */
    q16_t    slow_radius;           /* rad: slowing begins this close to a goal point (> 0) */
} hnav_config_t;

typedef enum {
    HNAV_OK = 0,
    HNAV_BAD_CONFIG,      /* a value outside its range (grid size, radius, k, speed, budgets) */
    HNAV_BAD_MAP,         /* harmonic_cspace refused the mapping */
    HNAV_NO_GOAL_CELL,    /* a goal lies in an obstacle (or outside): no goal cell at all */
    HNAV_START_BLOCKED    /* the start configuration's cell is an obstacle */
} hnav_err_t;

typedef struct {
    hnav_config_t cfg;
    harmonic_t *h;                  /* the field (caller's static storage) */
    q16_t  goal_theta[2 * HNAV_MAX_GOALS][2];  /* rad: goal points in joint space (IK of a
                                                   workspace goal: both elbow branches) */
    int32_t n_goal_theta;
    int32_t goal_cells;             /* goal cells set */
    int32_t obstacle_cells;         /* obstacle cells of the map (before learning) */
    int32_t start_cell;             /* cell index of the start */
    int    start_converged;         /* 1 if the start relaxation met tol */
    int64_t start_work;             /* cell visits spent at start */
    hq30_t  start_residual;         /* Q1.30: residual after the start relaxation */
    uint32_t learned[HNAV_MAX_LEARNED]; /* cell indices learned, in order */
    int32_t n_learned;
    int64_t tick_work_max;          /* largest cell visits spent in one tick */
    harmonic_sample_cache_t sample_cache; /* hnav_velocity's corners (harmonic.h): valid while
                                           * the arm stays in one 2 x 2 block of an unchanged
                                           * field (h->gen) */
} hnav_t;

/* Defaults: 64 x 64, hcs defaults with theta3 limits [-2.8, 2.8] (periodic: no cell marked,
 * harmonic_nav.c) and the band
 * |sin theta3| < 0.1, joint goal (0, 1.2) radius 0.1 rad, k 0.98, start_tol
 * 1e-7, tol 1e-7,
 * start budget 2e8 visits, tick budget 4096 (one sweep of 64 x 64), tick cost 36,000, speed
 * 0.5 rad/s, slow radius 0.3 rad. */
void hnav_config_default(hnav_config_t *c);
const char *hnav_err_name(hnav_err_t e);

/* Builds the field on h: map, goals, source at theta0, relaxation to the start
 * quality. On error the field is not usable (n->h is still set). */
hnav_err_t hnav_build(hnav_t *n, harmonic_t *h, const hnav_config_t *cfg, const q16_t theta0[2],
                      fix_sat_t *sat);

/* One tick's relaxation at the configured budget; returns the visits spent. */
int64_t hnav_relax_tick(hnav_t *n);

/* The field at theta: status of harmonic_sample (OK, NO_PATH, IN_OBSTACLE,
 * AT_GOAL, OUTSIDE), phi (Q1.30) and the streamline velocity v_psi (rad/s,
 * 0 unless OK or AT_GOAL ... AT_GOAL gives 0 as well: the goal is reached). */
harmonic_status_t hnav_velocity(hnav_t *n, const q16_t theta[2], hq30_t *phi, q16_t v_psi[2],
                                fix_sat_t *sat);

/* Joint-space distance (rad) from theta to the nearest goal point. */
q16_t hnav_goal_distance(const hnav_t *n, const q16_t theta[2], fix_sat_t *sat);

/* Learn: marks the neighbour of theta's cell on the -f side. Returns the cell
 * index marked, or -1 (f = 0, the neighbour is not FREE, the list is full). */
int32_t hnav_learn(hnav_t *n, const q16_t theta[2], const q16_t f[2], fix_sat_t *sat);

/* 1 if theta's cell is an obstacle (map, band, limit or learned), a free cell without a
 * path to a goal, or outside the grid: where the reference must not go. */
int hnav_blocked(const hnav_t *n, const q16_t theta[2]);

/* Cell index of theta (nearest cell centre), -1 if outside. */
int32_t hnav_cell_of(const hnav_t *n, const q16_t theta[2]);

#endif
