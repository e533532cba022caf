/*
 * harmonic_nav.c - the field in the controller: build, relax per tick,
 * streamline velocity, goal distance, learning. See harmonic_nav.h.
 */
#include "harmonic/harmonic_nav.h"

void hnav_config_default(hnav_config_t *c)
{
    c->rows = 64;
    c->cols = 64;
    hcs_config_default(&c->cs);
    /* theta1 bounded at +-pi (the loop accepts theta1 within +-(pi + 0.1): the arm does not
     * turn through the wrap), theta3 periodic. Its limits +-2.8 are set, but hcs applies
     * limits on bounded axes only, so they mark no cell (docs/harmonic_navigation.md §8:
     * marking them slows the shipped paths); the loop keeps its reference within them */
    c->cs.wrap = HARMONIC_WRAP_Y;
    c->cs.limit_lo[1] = -Q16_RATIO(28, 10);
    c->cs.limit_hi[1] = Q16_RATIO(28, 10);
    /* |det J| = l1 l2 |sin theta3| below l1 l2 sin(0.1): the virtual obstacle */
    c->cs.det_min = q16_smul(q16_smul(c->cs.l1, c->cs.l2, NULL), q16_sin(Q16_RATIO(1, 10)), NULL);
    c->goal_ws = 0;
    c->n_goals = 1;
    c->goal[0][0] = 0;
    c->goal[0][1] = Q16_RATIO(12, 10);
    c->goal_radius = Q16_RATIO(1, 10);
    c->k = HQ30_RATIO(98, 100);
    c->start_tol = HQ30_RATIO(1, 10000000);
    c->tol = HQ30_RATIO(1, 10000000);
    c->start_budget = 200000000;
    c->tick_budget = 4096;
    c->tick_cost = HNAV_TICK_COST_DEFAULT;
    c->speed = Q16_HALF;
    c->slow_radius = Q16_RATIO(3, 10);
}

const char *hnav_err_name(hnav_err_t e)
{
    switch (e) {
    case HNAV_OK:            return "ok";
    case HNAV_BAD_CONFIG:    return "a field parameter is out of range";
    case HNAV_BAD_MAP:       return "the c-space mapping was refused";
    case HNAV_NO_GOAL_CELL:  return "no goal cell: every goal lies in an obstacle";
    case HNAV_START_BLOCKED: return "the start configuration lies in an obstacle cell of the map";
    }
    return "unknown";
}

/* Index i on an axis of n cells: wrapped on a periodic axis, -1 beyond a bounded one. */
static int32_t axis_index(int32_t i, int32_t n, int wrap)
{
    if (wrap) {
        return i < 0 ? i + n : (i >= n ? i - n : i);
    }
    return (i < 0 || i >= n) ? -1 : i;
}

int32_t hnav_cell_of(const hnav_t *n, const q16_t theta[2])
{
    q16_t y, x;
    const harmonic_t *h = n->h;
    if (hcs_theta_to_cell(&n->cfg.cs, h->rows, h->cols, theta, &y, &x) != FIX_OK) {
        return -1;
    }
    int32_t r = (y + Q16_HALF) >> Q16_FRAC_BITS, c = (x + Q16_HALF) >> Q16_FRAC_BITS;
    /* theta exactly on a bounded axis' far edge rounds to the cell beyond it: the last one */
    if (!(h->wrap & HARMONIC_WRAP_X) && c == h->cols) {
        c = h->cols - 1;
    }
    if (!(h->wrap & HARMONIC_WRAP_Y) && r == h->rows) {
        r = h->rows - 1;
    }
    r = axis_index(r, h->rows, (h->wrap & HARMONIC_WRAP_Y) != 0u);
    c = axis_index(c, h->cols, (h->wrap & HARMONIC_WRAP_X) != 0u);
    if (r < 0 || c < 0) {
        return -1;
    }
    return r * h->cols + c;
}

int hnav_blocked(const hnav_t *n, const q16_t theta[2])
{
    const int32_t i = hnav_cell_of(n, theta);
    if (i < 0) {
        return 1;
    }
    const harmonic_t *h = n->h;
    return (h->cell[i] & 3) == HARMONIC_OBSTACLE || harmonic_cell_no_path(h, i);
}

static int config_ok(const hnav_config_t *c)
{
    if (c->rows < 4 || c->cols < 4 || c->rows > HARMONIC_MAX_DIM || c->cols > HARMONIC_MAX_DIM) {
        return 0;
    }
    if (c->n_goals < 1 || c->n_goals > HNAV_MAX_GOALS || (c->goal_ws && c->n_goals != 1)) {
        return 0;
    }
    if (c->goal_radius <= 0 || c->k < 0 || c->k > HQ30_ONE || c->tol <= 0 || c->start_tol < c->tol ||
        c->start_budget <= 0 ||
        c->tick_budget < 0 || (c->tick_cost != 0 && c->tick_cost < HNAV_TICK_COST_MIN(c->cols)) || c->speed <= 0 || c->slow_radius <= 0) {
        return 0;
    }
    return 1;
}

hnav_err_t hnav_build(hnav_t *n, harmonic_t *h, const hnav_config_t *cfg, const q16_t theta0[2],
                      fix_sat_t *sat)
{
    n->h = h;
    harmonic_sample_cache_reset(&n->sample_cache);
    n->n_learned = 0;
    n->tick_work_max = 0;
    n->start_converged = 0;
    n->start_work = 0;
    n->goal_cells = 0;
    n->n_goal_theta = 0;
    if (!config_ok(cfg)) {
        return HNAV_BAD_CONFIG;
    }
    n->cfg = *cfg;
    if (harmonic_init(h, cfg->rows, cfg->cols, cfg->cs.wrap) != FIX_OK) {
        return HNAV_BAD_CONFIG;
    }
    n->obstacle_cells = hcs_build(h, &cfg->cs, sat);
    if (n->obstacle_cells < 0) {
        return HNAV_BAD_MAP;
    }
    if (cfg->goal_ws) {
        n->goal_cells = hcs_goal_workspace(h, &cfg->cs, cfg->goal[0][0], cfg->goal[0][1],
                                           cfg->goal_radius, sat);
        arm_params_t p;
        arm_params_default(&p);
        p.l1 = cfg->cs.l1;
        p.l2 = cfg->cs.l2;
        for (int e = 1; e >= -1; e -= 2) {
            if (arm_ik(&p, cfg->goal[0], e, n->goal_theta[n->n_goal_theta], sat) == FIX_OK) {
                n->n_goal_theta++;
            }
        }
    } else {
        for (int32_t g = 0; g < cfg->n_goals; g++) {
            const q16_t lo[2] = { q16_ssub(cfg->goal[g][0], cfg->goal_radius, sat),
                                  q16_ssub(cfg->goal[g][1], cfg->goal_radius, sat) };
            const q16_t hi[2] = { q16_sadd(cfg->goal[g][0], cfg->goal_radius, sat),
                                  q16_sadd(cfg->goal[g][1], cfg->goal_radius, sat) };
            int32_t set = hcs_goal_joint(h, &cfg->cs, lo, hi);
            if (set == 0) {
                /* a region smaller than a cell: the goal point's own cell */
                const int32_t i = hnav_cell_of(n, cfg->goal[g]);
                if (i >= 0 && harmonic_get_cell(h, i / h->cols, i % h->cols) == HARMONIC_FREE) {
                    harmonic_set_cell(h, i / h->cols, i % h->cols, HARMONIC_GOAL);
                    set = 1;
                }
            }
            n->goal_cells += set;
            n->goal_theta[n->n_goal_theta][0] = cfg->goal[g][0];
            n->goal_theta[n->n_goal_theta][1] = cfg->goal[g][1];
            n->n_goal_theta++;
        }
    }
    if (n->goal_cells == 0) {
        return HNAV_NO_GOAL_CELL;
    }
    n->start_cell = hnav_cell_of(n, theta0);
    if (n->start_cell < 0 ||
        harmonic_get_cell(h, n->start_cell / h->cols, n->start_cell % h->cols) == HARMONIC_OBSTACLE) {
        return HNAV_START_BLOCKED;
    }
    if (harmonic_get_cell(h, n->start_cell / h->cols, n->start_cell % h->cols) == HARMONIC_FREE) {
        (void)harmonic_set_source(h, n->start_cell / h->cols, n->start_cell % h->cols);
    }
    (void)harmonic_set_k(h, cfg->k);
    (void)harmonic_set_tol(h, cfg->start_tol);
#if HARMONIC_WITH_MULTIGRID
    (void)harmonic_set_solver(h, HARMONIC_MULTIGRID);
#endif
    harmonic_report_t rep;
    n->start_converged = harmonic_relax(h, cfg->start_budget, &rep);
    n->start_work = rep.work;
    n->start_residual = h->residual;
    (void)harmonic_set_tol(h, cfg->tol);          /* the ticks take it on from here */
    return HNAV_OK;
}

int64_t hnav_relax_tick(hnav_t *n)
{
    if (n->cfg.tick_budget <= 0 ||
        (n->h->converged && !n->h->topo_dirty && n->h->lab.phase == 0 && n->h->n_learn_rows == 0)) {
        return 0;
    }
    harmonic_report_t rep;
    (void)harmonic_relax_cost(n->h, n->cfg.tick_budget, n->cfg.tick_cost, &rep);
    if (rep.work > n->tick_work_max) {
        n->tick_work_max = rep.work;
    }
    return rep.work;
}

/* |a - b| on axis 0 wrapped to [-pi, pi), as a Q16 difference vector. */
static void diff_wrapped(const q16_t a[2], const q16_t b[2], q16_t d[2], fix_sat_t *sat)
{
    d[0] = q16_wrap_pi(q16_ssub(a[0], b[0], sat));
    d[1] = q16_ssub(a[1], b[1], sat);
}

/* Squared joint-space distance (Q32 rad^2, as uint64) from theta to the nearest goal point;
 * UINT64_MAX without goal points. isqrt is monotone, so the isqrt of the least square is the
 * least isqrt: hnav_goal_distance's value, and hnav_velocity can compare the square with
 * slow_radius^2 instead of taking the root far from the goals (floor(sqrt(s)) < r iff
 * s < r^2 for integers r >= 0). */
static uint64_t goal_dist2(const hnav_t *n, const q16_t theta[2], fix_sat_t *sat)
{
    uint64_t best = UINT64_MAX;
    for (int32_t g = 0; g < n->n_goal_theta; g++) {
        q16_t d[2];
        diff_wrapped(theta, n->goal_theta[g], d, sat);
        const uint64_t s = (uint64_t)((int64_t)d[0] * d[0]) + (uint64_t)((int64_t)d[1] * d[1]);
        if (s < best) {
            best = s;
        }
    }
    return best;
}

q16_t hnav_goal_distance(const hnav_t *n, const q16_t theta[2], fix_sat_t *sat)
{
    const uint64_t s = goal_dist2(n, theta, sat);
    if (s == UINT64_MAX) {
        return Q16_MAX;
    }
    const uint64_t r = fix_isqrt_u64(s);
    return r < (uint64_t)Q16_MAX ? (q16_t)r : Q16_MAX;
}

harmonic_status_t hnav_velocity(hnav_t *n, const q16_t theta[2], hq30_t *phi, q16_t v_psi[2],
                                fix_sat_t *sat)
{
    const harmonic_t *h = n->h;
    q16_t y, x;
    hq30_t g[2];
    v_psi[0] = v_psi[1] = 0;
    *phi = HQ30_ONE;
    if (hcs_theta_to_cell(&n->cfg.cs, h->rows, h->cols, theta, &y, &x) != FIX_OK) {
        return HARMONIC_OUTSIDE;
    }
    const harmonic_status_t st = harmonic_sample_cached(h, &n->sample_cache, y, x, phi, g);
    if (st != HARMONIC_OK) {
        return st;
    }
    /* grad per radian ~ (g_col cols / span1, g_row rows / span3); both spans are 2 pi here but
     * the general ratio is kept: direction d = -(g_col cols span3, g_row rows span1) */
    const int64_t s1 = (int64_t)n->cfg.cs.hi[0] - n->cfg.cs.lo[0];
    const int64_t s3 = (int64_t)n->cfg.cs.hi[1] - n->cfg.cs.lo[1];
    /* |g| <= 2^30, cols <= 2^8, span < 2^20 (16 rad): products < 2^58 */
    int64_t d0 = -(int64_t)g[1] * h->cols * s3, d1 = -(int64_t)g[0] * h->rows * s1;
    /* normalise: halve both (truncating toward zero) until neither exceeds 2^30 in magnitude.
     * k halvings truncate |d| to floor(|d| / 2^k), so k is the least k with
     * floor(max(|d0|, |d1|) / 2^k) <= 2^30, found from the bit length b of the larger
     * magnitude (k = b - 31, or one more when that leaves more than 2^30) instead of one
     * loop pass per halving (~25 of them; docs/performance.md). |d| < 2^58. */
    {
        const uint64_t a0 = d0 < 0 ? (uint64_t)-d0 : (uint64_t)d0, a1 = d1 < 0 ? (uint64_t)-d1 : (uint64_t)d1;
        const uint64_t big = a0 > a1 ? a0 : a1;
        const unsigned b = fix_bitlen_u64(big);
        unsigned k = b > 31u ? b - 31u : 0u;
        if ((big >> k) > ((uint64_t)1 << 30)) {
            k++;
        }
        d0 = d0 < 0 ? -(int64_t)(a0 >> k) : (int64_t)(a0 >> k);
        d1 = d1 < 0 ? -(int64_t)(a1 >> k) : (int64_t)(a1 >> k);
    }
    const uint64_t m2 = (uint64_t)(d0 * d0) + (uint64_t)(d1 * d1);
    const int64_t m = (int64_t)fix_isqrt_u64(m2);
    if (m == 0) {
        return HARMONIC_OK;              /* a flat point (saddle): no direction, v_psi = 0 */
    }
    /* speed scaled by min(1, distance / slow_radius) */
    const uint64_t dist2 = goal_dist2(n, theta, sat);
    q16_t sp = n->cfg.speed;
    if (dist2 < (uint64_t)((int64_t)n->cfg.slow_radius * n->cfg.slow_radius)) {
        /* closer than slow_radius (<= Q16_MAX): the root fits a q16 */
        const q16_t dist = (q16_t)fix_isqrt_u64(dist2);
        sp = (q16_t)((int64_t)sp * dist / n->cfg.slow_radius);
    }
    v_psi[0] = (q16_t)((int64_t)sp * d0 / m);
    v_psi[1] = (q16_t)((int64_t)sp * d1 / m);
    return HARMONIC_OK;
}

int32_t hnav_learn(hnav_t *n, const q16_t theta[2], const q16_t f[2], fix_sat_t *sat)
{
    (void)sat;
    harmonic_t *h = n->h;
    if (n->n_learned >= HNAV_MAX_LEARNED || (f[0] == 0 && f[1] == 0)) {
        return -1;
    }
    const int32_t own = hnav_cell_of(n, theta);
    if (own < 0) {
        return -1;
    }
    /* -f rounded to one of the 8 neighbours: a component counts when it is at least
     * tan(22.5 deg) ~ 0.414 of the larger one (in cells: theta1 is the column axis) */
    const int64_t a0 = f[0] < 0 ? -(int64_t)f[0] : f[0], a1 = f[1] < 0 ? -(int64_t)f[1] : f[1];
    const int64_t big = a0 > a1 ? a0 : a1;
    const int32_t dc = (a0 * 1000 >= big * 414) ? (f[0] > 0 ? -1 : 1) : 0;
    const int32_t dr = (a1 * 1000 >= big * 414) ? (f[1] > 0 ? -1 : 1) : 0;
    const int32_t r = axis_index(own / h->cols + dr, h->rows, (h->wrap & HARMONIC_WRAP_Y) != 0u);
    const int32_t c = axis_index(own % h->cols + dc, h->cols, (h->wrap & HARMONIC_WRAP_X) != 0u);
    if (r < 0 || c < 0) {
        return -1;                       /* beyond a bounded edge: already an obstacle there */
    }
    const int32_t i = r * h->cols + c;
    if (i == own || harmonic_get_cell(h, r, c) != HARMONIC_FREE) {
        return -1;
    }
    if (harmonic_add_obstacle(h, r, c) != FIX_OK) {
        return -1;
    }
    n->learned[n->n_learned++] = (uint32_t)i;
    return i;
}
