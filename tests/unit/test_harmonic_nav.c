/*
 * test_harmonic_nav.c - firmware/harmonic/harmonic_nav: the field as the
 * controller uses it. Build and start quality, the streamline velocity (its
 * speed, slowing near the goal, its direction against the binary64 gradient
 * of the field's own cell values), no path (an enclosed start), refused
 * configurations, the learning rule (which neighbour, never the arm's cell,
 * never a goal) and the per-tick budget after learned cells dirty the field.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "harmonic/harmonic_nav.h"

static harmonic_t g_h;
static hnav_t g_n;

static hnav_config_t small_config(void)
{
    hnav_config_t c;
    hnav_config_default(&c);
    c.rows = c.cols = 32;
    c.goal[0][0] = q(1.5);
    c.goal[0][1] = q(1.0);
    return c;
}

static void test_build_free_map(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    assert_true(g_n.start_converged);
    assert_true(g_n.start_residual <= c.start_tol);
    assert_int_equal(g_h.tol, c.tol);               /* the ticks refine from here */
    assert_true(g_n.goal_cells >= 1);
    assert_true(g_n.obstacle_cells > 0);          /* theta3 limits and the singular band */
    assert_false(harmonic_cell_no_path(&g_h, g_n.start_cell));
    /* the start has full speed toward the goal: theta1 increases */
    hq30_t phi;
    q16_t v[2];
    assert_int_equal(hnav_velocity(&g_n, start, &phi, v, NULL), HARMONIC_OK);
    assert_near(hypot(d(v[0]), d(v[1])), 0.5, 1e-3);
    assert_true(d(v[0]) > 0.3);
    assert_true(phi > 0 && phi < HQ30_ONE);
}

/* Direction against a binary64 central difference of the blended cell values. */
static void test_direction_matches_the_field(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    c.start_tol = c.tol;
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    const int n = 32;
    const double h = 2 * PI_D / n;
    int checked = 0;
    for (int r = 2; r < n - 2; r++) {
        for (int cc = 2; cc < n - 2; cc++) {
            int ok = 1;
            for (int dr = -1; dr <= 1 && ok; dr++) {
                for (int dc = -1; dc <= 1 && ok; dc++) {
                    ok = harmonic_get_cell(&g_h, r + dr, cc + dc) == HARMONIC_FREE;
                }
            }
            if (!ok) {
                continue;
            }
            const double gx = ((double)harmonic_cell_phi(&g_h, r * n + cc + 1) -
                               (double)harmonic_cell_phi(&g_h, r * n + cc - 1)) / 2.0;
            const double gy = ((double)harmonic_cell_phi(&g_h, (r + 1) * n + cc) -
                               (double)harmonic_cell_phi(&g_h, (r - 1) * n + cc)) / 2.0;
            if (hypot(gx, gy) < 1e4) {
                continue;                        /* a nearly flat cell: direction ill-defined */
            }
            const q16_t th[2] = { q(-PI_D + (cc + 0.5) * h), q(-PI_D + (r + 0.5) * h) };
            hq30_t phi;
            q16_t v[2];
            if (hnav_velocity(&g_n, th, &phi, v, NULL) != HARMONIC_OK || (v[0] == 0 && v[1] == 0)) {
                continue;
            }
            const double ang = atan2(d(v[0]) * -gy - d(v[1]) * -gx, d(v[0]) * -gx + d(v[1]) * -gy);
            assert_near(ang, 0.0, 0.01);
            checked++;
        }
    }
    assert_true(checked > 100);
}

static void test_slowing_near_the_goal(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    /* 0.2 rad before the goal point along theta1, outside the goal region (radius 0.1) */
    const q16_t th[2] = { q(1.3), q(1.0) };
    hq30_t phi;
    q16_t v[2];
    harmonic_status_t st = hnav_velocity(&g_n, th, &phi, v, NULL);
    if (st == HARMONIC_OK) {
        const double dist = d(hnav_goal_distance(&g_n, th, NULL));
        assert_near(dist, 0.2, 2 * LSB);
        assert_near(hypot(d(v[0]), d(v[1])), 0.5 * dist / 0.3, 2e-3);
    } else {
        assert_int_equal(st, HARMONIC_AT_GOAL);
        assert_int_equal(v[0], 0);
    }
    /* theta1 wraps: the distance across +-pi */
    const q16_t far[2] = { q(-3.0), q(1.0) };
    assert_near(d(hnav_goal_distance(&g_n, far, NULL)), 2 * PI_D - 4.5, 1e-3);
}

static void test_enclosed_start_has_no_path(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    /* a ring of obstacle cells around the start, through a joint-space goal elsewhere:
     * simplest on the grid itself, after a build with no boxes */
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    const int32_t s = g_n.start_cell, r0 = s / 32, c0 = s % 32;
    for (int dr = -2; dr <= 2; dr++) {
        for (int dc = -2; dc <= 2; dc++) {
            if (dr == -2 || dr == 2 || dc == -2 || dc == 2) {
                harmonic_set_cell(&g_h, r0 + dr, c0 + dc, HARMONIC_OBSTACLE);
            }
        }
    }
    while (!harmonic_relax(&g_h, 1000000, NULL)) {
    }
    hq30_t phi;
    q16_t v[2];
    assert_int_equal(hnav_velocity(&g_n, start, &phi, v, NULL), HARMONIC_NO_PATH);
    assert_int_equal(phi, HQ30_ONE);
    assert_int_equal(v[0], 0);
    assert_int_equal(v[1], 0);
}

static void test_refused_configurations(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    const q16_t start[2] = { 0, q(1.2) };
    hnav_config_t bad = c;
    bad.rows = 2;
    assert_int_equal(hnav_build(&g_n, &g_h, &bad, start, NULL), HNAV_BAD_CONFIG);
    bad = c;
    bad.speed = 0;
    assert_int_equal(hnav_build(&g_n, &g_h, &bad, start, NULL), HNAV_BAD_CONFIG);
    /* a start in the singular band */
    const q16_t singular[2] = { 0, q(0.02) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, singular, NULL), HNAV_START_BLOCKED);
    /* a goal beyond the theta3 limit only */
    bad = c;
    bad.goal[0][1] = q(3.0);
    bad.goal_radius = q(0.05);
    assert_int_equal(hnav_build(&g_n, &g_h, &bad, start, NULL), HNAV_NO_GOAL_CELL);
    /* a box on the start: link 1 through (0.25, 0) */
    bad = c;
    bad.cs.n_boxes = 1;
    bad.cs.boxes[0].x_min = q(0.2);
    bad.cs.boxes[0].x_max = q(0.3);
    bad.cs.boxes[0].y_min = q(-0.05);
    bad.cs.boxes[0].y_max = q(0.05);
    assert_int_equal(hnav_build(&g_n, &g_h, &bad, start, NULL), HNAV_START_BLOCKED);
}

/* hnav_velocity's corner cache: after a learned cell (a field change) and after ticks of
 * relaxation, the velocity is the one a fresh cache gives; within one block of an unchanged
 * field the cache is used. The goal distance is the root of the least squared distance. */
static void test_velocity_cache_follows_learning_and_relaxation(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    c.tick_budget = 500;
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    q16_t th[2] = { q(-1.0), q(1.5) };
    hq30_t phi, phi2;
    q16_t v[2], v2[2];
    for (int t = 0; t < 60; t++) {
        if (t == 20) {
            const q16_t f[2] = { q(5.0), q(0.5) };
            assert_true(hnav_learn(&g_n, th, f, NULL) >= 0);
            assert_true(g_n.sample_cache.gen != g_h.gen);   /* the field changed */
        }
        if (t >= 20) {
            (void)hnav_relax_tick(&g_n);
        }
        th[0] += q(0.004);                                  /* a slow motion: blocks shared */
        const harmonic_status_t s = hnav_velocity(&g_n, th, &phi, v, NULL);
        assert_int_equal(g_n.sample_cache.gen, g_h.gen);
        harmonic_sample_cache_t saved = g_n.sample_cache;
        harmonic_sample_cache_reset(&g_n.sample_cache);
        assert_int_equal(hnav_velocity(&g_n, th, &phi2, v2, NULL), s);
        assert_int_equal(phi2, phi);
        assert_int_equal(v2[0], v[0]);
        assert_int_equal(v2[1], v[1]);
        g_n.sample_cache = saved;
    }
    /* the goal distance (theta1 wrapped: -2.0 - 1.5 is 2 pi - 3.5) */
    const q16_t far[2] = { q(-2.0), q(-1.0) };
    const double dd = hypot(2 * 3.14159265358979 - 3.5, d(far[1]) - 1.0);
    assert_near(d(hnav_goal_distance(&g_n, far, NULL)), dd, 1e-4);
}

static void test_learning_rule(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    const q16_t th[2] = { q(-1.0), q(1.5) };
    const int32_t own = hnav_cell_of(&g_n, th), r = own / 32, col = own % 32;
    /* torque +theta1 (the obstacle pushes toward +theta1): the obstacle is at column - 1 */
    const q16_t f1[2] = { q(5.0), q(0.5) };
    assert_int_equal(hnav_learn(&g_n, th, f1, NULL), r * 32 + col - 1);
    assert_int_equal(harmonic_get_cell(&g_h, r, col - 1), HARMONIC_OBSTACLE);
    assert_int_equal(harmonic_get_cell(&g_h, r, col), HARMONIC_FREE);
    /* diagonal: -f = (+, +) */
    const q16_t f2[2] = { q(-3.0), q(-3.0) };
    assert_int_equal(hnav_learn(&g_n, th, f2, NULL), (r + 1) * 32 + col + 1);
    /* the same cell again: not FREE any more, nothing marked */
    assert_int_equal(hnav_learn(&g_n, th, f1, NULL), -1);
    /* no force: nothing */
    const q16_t f0[2] = { 0, 0 };
    assert_int_equal(hnav_learn(&g_n, th, f0, NULL), -1);
    assert_int_equal(g_n.n_learned, 2);
    assert_int_equal(g_n.learned[0], (uint32_t)(r * 32 + col - 1));
    /* a goal is never learned: next to the goal cell, pushing toward it */
    int32_t gi = -1;
    for (int32_t i = 0; i < 32 * 32 && gi < 0; i++) {
        if ((g_h.cell[i] & 3) == HARMONIC_GOAL) {
            gi = i;
        }
    }
    assert_true(gi >= 0);
    const q16_t near_goal[2] = { q(-PI_D + (gi % 32 + 0.5 - 1) * 2 * PI_D / 32),
                                 q(-PI_D + (gi / 32 + 0.5) * 2 * PI_D / 32) };
    const q16_t toward[2] = { q(-5.0), 0 };      /* the obstacle at column + 1: the goal cell */
    assert_int_equal(hnav_learn(&g_n, near_goal, toward, NULL), -1);
    assert_int_equal(g_h.cell[gi] & 3, HARMONIC_GOAL);
}

/* theta1 is a bounded axis: its edges do not wrap (the arm does not turn through +-pi). */
static void test_bounded_theta1_edges(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    const q16_t hi[2] = { Q16_PI, q(1.2) }, lo[2] = { -Q16_PI, q(1.2) };
    assert_int_equal(hnav_cell_of(&g_n, hi) % 32, 31);
    assert_int_equal(hnav_cell_of(&g_n, lo) % 32, 0);
    const q16_t beyond[2] = { Q16_PI + q(0.05), q(1.2) };
    assert_int_equal(hnav_cell_of(&g_n, beyond), -1);
    assert_true(hnav_blocked(&g_n, beyond));
    /* at the +pi edge, an obstacle on the +theta1 side is beyond the grid: nothing learned,
     * and in particular nothing at the -pi edge */
    const q16_t push[2] = { q(-5.0), 0 };
    const int32_t before = g_n.n_learned;
    assert_int_equal(hnav_learn(&g_n, hi, push, NULL), -1);
    assert_int_equal(g_n.n_learned, before);
    assert_int_equal(harmonic_get_cell(&g_h, hnav_cell_of(&g_n, hi) / 32, 0), HARMONIC_FREE);
    /* theta3 is periodic: across -pi/pi it wraps */
    const q16_t top[2] = { 0, Q16_PI - q(0.01) }, bottom[2] = { 0, -Q16_PI + q(0.01) };
    assert_true(hnav_cell_of(&g_n, top) >= 0 && hnav_cell_of(&g_n, bottom) >= 0);
}

static void test_tick_budget_is_never_exceeded(void **state)
{
    (void)state;
    hnav_config_t c = small_config();
    c.tick_budget = 300;
    const q16_t start[2] = { 0, q(1.2) };
    assert_int_equal(hnav_build(&g_n, &g_h, &c, start, NULL), HNAV_OK);
    /* the ticks refine from start_tol to tol, then have nothing to do */
    int refine = 0;
    while (!(g_h.converged && !g_h.topo_dirty) && refine < 100000) {
        assert_true(hnav_relax_tick(&g_n) <= 300);
        refine++;
    }
    assert_true(refine > 1);
    assert_true(g_h.residual <= c.tol);
    assert_int_equal(hnav_relax_tick(&g_n), 0);
    const q16_t th[2] = { q(1.0), q(1.1) };
    const q16_t f[2] = { q(-5.0), 0 };
    assert_true(hnav_learn(&g_n, th, f, NULL) >= 0);
    int64_t total = 0;
    int ticks = 0;
    while (!(g_h.converged && !g_h.topo_dirty) && ticks < 100000) {
        const int64_t w = hnav_relax_tick(&g_n);
        assert_true(w <= 300);
        total += w;
        ticks++;
    }
    assert_true(g_h.converged);
    assert_true(ticks > 1);
    assert_true(g_n.tick_work_max <= 300);
    assert_true(total > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_build_free_map),
        cmocka_unit_test(test_direction_matches_the_field),
        cmocka_unit_test(test_slowing_near_the_goal),
        cmocka_unit_test(test_enclosed_start_has_no_path),
        cmocka_unit_test(test_refused_configurations),
        cmocka_unit_test(test_learning_rule),
        cmocka_unit_test(test_velocity_cache_follows_learning_and_relaxation),
        cmocka_unit_test(test_bounded_theta1_edges),
        cmocka_unit_test(test_tick_budget_is_never_exceeded),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
