/*
 * test_harmonic_cspace.c - workspace -> c-space mapping of the 2R arm
 * (firmware/harmonic/harmonic_cspace.c): the q16 geometry kernels against a
 * double reference, known configurations, joint limits, the det J band, the
 * cell <-> angle mapping, goal regions, and a whole grid against a
 * double-precision rebuild of the same rules.
 *
 * Units: metres and radians; squared distances in Q32 m^2.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "harmonic/harmonic_cspace.h"

#define PI 3.14159265358979323846


typedef struct {
    harmonic_t h;
    hcs_config_t cfg;
    fix_sat_t sat;
} fixture_t;

static fixture_t g_fx;

static int setup(void **state)
{
    memset(&g_fx, 0, sizeof g_fx);
    hcs_config_default(&g_fx.cfg);
    *state = &g_fx;
    return 0;
}

static uint64_t g_rng = 1;
static double urand(double lo, double hi)
{
    g_rng = g_rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * (double)(g_rng >> 11) / 9007199254740992.0;
}

/* --- double reference geometry ------------------------------------------- */

static double ref_d2_point_seg(double px, double py, double ax, double ay, double bx, double by)
{
    double dx = bx - ax, dy = by - ay, l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / l2 : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double ex = px - (ax + t * dx), ey = py - (ay + t * dy);
    return ex * ex + ey * ey;
}

/* Exact segment-segment and segment-box distances in double: 0 if they
 * intersect (orientation tests, including touching), else the minimum over
 * vertex-to-other-set distances (disjoint convex sets). */
static int ref_orient(double ax, double ay, double bx, double by, double cx, double cy)
{
    double v = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    return (v > 0) - (v < 0);
}

static int ref_on(double px, double py, double ax, double ay, double bx, double by)
{
    return px >= fmin(ax, bx) && px <= fmax(ax, bx) && py >= fmin(ay, by) && py <= fmax(ay, by);
}

static int ref_cross(double ax, double ay, double bx, double by, double cx, double cy, double dx, double dy)
{
    int o1 = ref_orient(ax, ay, bx, by, cx, cy), o2 = ref_orient(ax, ay, bx, by, dx, dy);
    int o3 = ref_orient(cx, cy, dx, dy, ax, ay), o4 = ref_orient(cx, cy, dx, dy, bx, by);
    if (o1 * o2 < 0 && o3 * o4 < 0) {
        return 1;
    }
    return (o1 == 0 && ref_on(cx, cy, ax, ay, bx, by)) || (o2 == 0 && ref_on(dx, dy, ax, ay, bx, by)) ||
           (o3 == 0 && ref_on(ax, ay, cx, cy, dx, dy)) || (o4 == 0 && ref_on(bx, by, cx, cy, dx, dy));
}

static double ref_d2_seg_seg(double ax, double ay, double bx, double by, double cx, double cy, double dx, double dy)
{
    if (ref_cross(ax, ay, bx, by, cx, cy, dx, dy)) {
        return 0;
    }
    double v[4] = { ref_d2_point_seg(ax, ay, cx, cy, dx, dy), ref_d2_point_seg(bx, by, cx, cy, dx, dy),
                    ref_d2_point_seg(cx, cy, ax, ay, bx, by), ref_d2_point_seg(dx, dy, ax, ay, bx, by) };
    return fmin(fmin(v[0], v[1]), fmin(v[2], v[3]));
}

static double ref_d2_point_box(double px, double py, const double b[4])
{
    double ex = px < b[0] ? b[0] - px : px > b[2] ? px - b[2] : 0;
    double ey = py < b[1] ? b[1] - py : py > b[3] ? py - b[3] : 0;
    return ex * ex + ey * ey;
}

static double ref_d2_seg_box(double ax, double ay, double bx, double by, const double b[4])
{
    if (ref_d2_point_box(ax, ay, b) == 0 || ref_d2_point_box(bx, by, b) == 0) {
        return 0;
    }
    const double cx[4] = { b[0], b[2], b[2], b[0] }, cy[4] = { b[1], b[1], b[3], b[3] };
    double best = fmin(ref_d2_point_box(ax, ay, b), ref_d2_point_box(bx, by, b));
    for (int k = 0; k < 4; k++) {
        if (ref_cross(ax, ay, bx, by, cx[k], cy[k], cx[(k + 1) & 3], cy[(k + 1) & 3])) {
            return 0;
        }
        best = fmin(best, ref_d2_point_seg(cx[k], cy[k], ax, ay, bx, by));
    }
    return best;
}

/* Cross-check of the closed-form references by dense sampling (1e-6 m). */
static double sampled_d2_seg_seg(double ax, double ay, double bx, double by, double cx, double cy, double dx, double dy)
{
    double best = 1e30;
    for (int i = 0; i <= 200000; i++) {
        double t = i / 200000.0;
        best = fmin(best, ref_d2_point_seg(ax + t * (bx - ax), ay + t * (by - ay), cx, cy, dx, dy));
    }
    return best;
}

/* --- kernels ---------------------------------------------------------------- */

/* Squared distances in Q32 against the double reference (evaluated at the
 * same q16 inputs) on 2000 random cases in a 2 m square: |error| <= 2e-8 m^2
 * + 4e-5 m * d (one rounding of the projected point); intersections give
 * exactly 0 in both. */
static void geometry_kernels_match_double_reference(void **state)
{
    (void)state;
    double worst = 0;
    for (int n = 0; n < 2000; n++) {
        q16_t p[8];
        for (int k = 0; k < 8; k++) {
            p[k] = q(urand(-1.0, 1.0));
        }
        double v[8];
        for (int k = 0; k < 8; k++) {
            v[k] = d(p[k]);
        }
        double e1 = hcs_dist2_point_segment(p[0], p[1], p[2], p[3], p[4], p[5]) / 4294967296.0;
        double r1 = ref_d2_point_seg(v[0], v[1], v[2], v[3], v[4], v[5]);
        double e2 = hcs_dist2_segment_segment(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]) / 4294967296.0;
        double r2 = ref_d2_seg_seg(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]);
        hcs_box_t bx = { p[4] < p[6] ? p[4] : p[6], p[5] < p[7] ? p[5] : p[7], p[4] < p[6] ? p[6] : p[4],
                         p[5] < p[7] ? p[7] : p[5] };
        double bd[4] = { d(bx.x_min), d(bx.y_min), d(bx.x_max), d(bx.y_max) };
        double e3 = hcs_dist2_segment_box(p[0], p[1], p[2], p[3], &bx) / 4294967296.0;
        double r3 = ref_d2_seg_box(v[0], v[1], v[2], v[3], bd);
        if (n < 50) {   /* the closed form against sampling (step 1.4e-5 m at most) */
            double sm = sampled_d2_seg_seg(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]);
            assert_true(sm >= r2 - 1e-15 && sqrt(sm) - sqrt(r2) <= 1e-5);
        }
        const double es[3] = { e1, e2, e3 }, rs[3] = { r1, r2, r3 };
        for (int k = 0; k < 3; k++) {
            double tol = 2e-8 + 4e-5 * sqrt(rs[k]);
            double err = fabs(es[k] - rs[k]);
            worst = err > worst ? err : worst;
            if (!(err <= tol)) {
                fail_msg("case %d kernel %d: %.9g vs reference %.9g", n, k, es[k], rs[k]);
            }
        }
    }
    print_message("geometry kernels: worst |d^2 - reference| = %.3g m^2\n", worst);
}

/* --- configurations ----------------------------------------------------------- */

/* Arm stretched along +x (theta = 0, 0): the end point is at 0.95 m. */
static void known_configurations_collide_as_expected(void **state)
{
    fixture_t *fx = *state;
    hcs_config_t *cfg = &fx->cfg;
    const q16_t straight[2] = { 0, 0 };
    cfg->n_boxes = 1;
    cfg->boxes[0] = (hcs_box_t){ q(0.80), q(-0.05), q(0.90), q(0.05) };   /* on link 2 */
    assert_true(hcs_config_blocked(cfg, straight, &fx->sat));
    cfg->boxes[0] = (hcs_box_t){ q(0.97), q(-0.05), q(1.05), q(0.05) };   /* 2 cm beyond the tip, radius 3 cm */
    assert_true(hcs_config_blocked(cfg, straight, &fx->sat));
    cfg->boxes[0] = (hcs_box_t){ q(1.00), q(-0.05), q(1.05), q(0.05) };   /* 5 cm beyond the tip */
    assert_false(hcs_config_blocked(cfg, straight, &fx->sat));
    cfg->boxes[0] = (hcs_box_t){ q(0.20), q(0.04), q(0.30), q(0.10) };    /* 4 cm beside link 1 */
    assert_false(hcs_config_blocked(cfg, straight, &fx->sat));
    cfg->link_radius[0] = q(0.05);                                         /* thicker link 1 */
    assert_true(hcs_config_blocked(cfg, straight, &fx->sat));
    cfg->link_radius[0] = q(0.03);
    /* a thin wall (segment) crossing link 2's path when the elbow bends by +90 deg */
    cfg->n_boxes = 0;
    cfg->n_segs = 1;
    cfg->segs[0] = (hcs_segment_t){ q(0.40), q(0.30), q(0.60), q(0.30), q(0.0) };
    const q16_t bent[2] = { 0, q(PI / 2) };   /* link 2 from (0.5, 0) to (0.5, 0.45) */
    assert_true(hcs_config_blocked(cfg, bent, &fx->sat));
    const q16_t down[2] = { 0, q(-PI / 2) };
    assert_false(hcs_config_blocked(cfg, down, &fx->sat));
    assert_int_equal(fx->sat.count, 0);
}

/* |det J| = l1 l2 |sin theta3| < det_min is an obstacle (virtual obstacle
 * band at theta3 = 0 and pi); joint limits on bounded axes. */
static void singular_band_and_joint_limits(void **state)
{
    fixture_t *fx = *state;
    hcs_config_t *cfg = &fx->cfg;
    cfg->det_min = q(0.02);   /* l1 l2 = 0.225: |sin theta3| < 0.0889, |theta3| < 0.089 rad */
    const double th3[6] = { 0.0, 0.08, 0.10, PI - 0.08, PI - 0.10, -0.5 };
    const int blocked[6] = { 1, 1, 0, 1, 0, 0 };
    for (int k = 0; k < 6; k++) {
        const q16_t th[2] = { q(0.3), q(th3[k]) };
        assert_int_equal(hcs_config_blocked(cfg, th, &fx->sat), blocked[k]);
    }
    cfg->det_min = 0;
    cfg->wrap = 0;
    cfg->limit_lo[0] = q(-1.0);
    cfg->limit_hi[0] = q(2.0);
    const q16_t in[2] = { q(1.9), q(0.5) }, out[2] = { q(2.1), q(0.5) };
    assert_false(hcs_config_blocked(cfg, in, &fx->sat));
    assert_true(hcs_config_blocked(cfg, out, &fx->sat));
}

/* Cell centres and their continuous coordinates round-trip (within the
 * 0.5-LSB rounding of theta, 5 q16 LSB of a cell coordinate at 64 cells);
 * periodic axes wrap; a bounded axis refuses angles outside its range. */
static void cell_theta_mapping_round_trips(void **state)
{
    fixture_t *fx = *state;
    hcs_config_t *cfg = &fx->cfg;
    const int32_t rows = 48, cols = 64;
    for (int32_t r = 0; r < rows; r += 5) {
        for (int32_t c = 0; c < cols; c += 7) {
            q16_t th[2], y, x;
            hcs_cell_theta(cfg, rows, cols, r, c, th);
            assert_true(fabs(d(th[0]) - (-PI + (c + 0.5) * 2 * PI / cols)) <= 2 * LSB);
            assert_true(fabs(d(th[1]) - (-PI + (r + 0.5) * 2 * PI / rows)) <= 2 * LSB);
            assert_int_equal(hcs_theta_to_cell(cfg, rows, cols, th, &y, &x), FIX_OK);
            /* theta is rounded to 0.5 LSB: n / span cells per radian scale it */
            double span = cfg->hi[0] - (double)cfg->lo[0];
            assert_true(abs(y - r * 65536) <= 0.5 * rows * 65536 / span + 1);
            assert_true(abs(x - c * 65536) <= 0.5 * cols * 65536 / span + 1);
            /* one span (2 pi as the grid has it) later: the same point */
            q16_t th2[2] = { (q16_t)(th[0] + (cfg->hi[0] - cfg->lo[0])), (q16_t)(th[1] - (cfg->hi[1] - cfg->lo[1])) };
            q16_t y2, x2;
            assert_int_equal(hcs_theta_to_cell(cfg, rows, cols, th2, &y2, &x2), FIX_OK);
            assert_true(abs(y2 - y) <= 1 && abs(x2 - x) <= 1);
        }
    }
    cfg->wrap = 0;
    cfg->lo[0] = q(-1.0);
    cfg->hi[0] = q(1.0);
    q16_t bad[2] = { q(1.5), 0 }, y, x;
    assert_int_equal(hcs_theta_to_cell(cfg, rows, cols, bad, &y, &x), FIX_EDOMAIN);
}

/* The whole grid against a double-precision rebuild of the rules (FK in
 * double, the same distance tests): cells may differ only where a link is
 * within 1e-4 m of touching (q16 trig and rounding); none do outside that. */
static void grid_matches_double_rebuild(void **state)
{
    fixture_t *fx = *state;
    hcs_config_t *cfg = &fx->cfg;
    harmonic_t *h = &fx->h;
    cfg->n_boxes = 2;
    cfg->boxes[0] = (hcs_box_t){ q(0.35), q(0.25), q(0.60), q(0.45) };
    cfg->boxes[1] = (hcs_box_t){ q(-0.70), q(-0.20), q(-0.55), q(0.10) };
    cfg->n_segs = 1;
    cfg->segs[0] = (hcs_segment_t){ q(0.0), q(-0.8), q(0.6), q(-0.5), q(0.02) };
    cfg->det_min = q(0.02);
    const int32_t rows = 64, cols = 72;
    assert_int_equal(harmonic_init(h, rows, cols, cfg->wrap), FIX_OK);
    int32_t nobs = hcs_build(h, cfg, &fx->sat);
    assert_true(nobs > 200 && nobs < rows * cols / 2);
    int mismatch = 0, near = 0;
    for (int32_t r = 0; r < rows; r++) {
        for (int32_t c = 0; c < cols; c++) {
            q16_t th[2];
            hcs_cell_theta(cfg, rows, cols, r, c, th);
            double t1 = d(th[0]), t3 = d(th[1]);
            double ex = 0.5 * cos(t1), ey = 0.5 * sin(t1);
            double px = ex + 0.45 * cos(t1 + t3), py = ey + 0.45 * sin(t1 + t3);
            double seg[2][4] = { { 0, 0, ex, ey }, { ex, ey, px, py } };
            double margin = 1e30;   /* min over tests of (distance - radius) */
            for (int k = 0; k < 2; k++) {
                for (int b = 0; b < 2; b++) {
                    double bd[4] = { d(cfg->boxes[b].x_min), d(cfg->boxes[b].y_min), d(cfg->boxes[b].x_max),
                                     d(cfg->boxes[b].y_max) };
                    double m = sqrt(ref_d2_seg_box(seg[k][0], seg[k][1], seg[k][2], seg[k][3], bd)) - 0.03;
                    margin = m < margin ? m : margin;
                }
                double m = sqrt(ref_d2_seg_seg(seg[k][0], seg[k][1], seg[k][2], seg[k][3], 0.0, -0.8, 0.6, -0.5)) -
                           0.05;
                margin = m < margin ? m : margin;
            }
            double dm = fabs(0.225 * sin(t3)) - 0.02;
            int expect = margin <= 0 || dm < 0;
            int got = harmonic_get_cell(h, r, c) == HARMONIC_OBSTACLE;
            if (fabs(margin) < 1e-4 || fabs(dm) < 1e-4) {
                near++;
                continue;
            }
            mismatch += expect != got;
        }
    }
    print_message("c-space grid: %d obstacle cells of %d, %d near-boundary cells skipped, %d mismatches\n", nobs,
                  rows * cols, near, mismatch);
    assert_int_equal(mismatch, 0);
    assert_int_equal(fx->sat.count, 0);
}

/* Goal regions: in joint coordinates (box) and in the workspace (disc around
 * an end point): every goal cell's end point is within the radius (double
 * FK) and goal cells are never obstacles. An invalid config changes nothing. */
static void goal_regions_and_invalid_configs(void **state)
{
    fixture_t *fx = *state;
    hcs_config_t *cfg = &fx->cfg;
    harmonic_t *h = &fx->h;
    cfg->n_boxes = 1;
    cfg->boxes[0] = (hcs_box_t){ q(0.35), q(0.25), q(0.60), q(0.45) };
    assert_int_equal(harmonic_init(h, 64, 64, cfg->wrap), FIX_OK);
    assert_true(hcs_build(h, cfg, &fx->sat) > 0);
    int32_t n = hcs_goal_workspace(h, cfg, q(0.2), q(0.7), q(0.08), &fx->sat);
    assert_true(n > 0);
    int32_t counted = 0;
    for (int32_t r = 0; r < 64; r++) {
        for (int32_t c = 0; c < 64; c++) {
            if (harmonic_get_cell(h, r, c) != HARMONIC_GOAL) {
                continue;
            }
            counted++;
            q16_t th[2];
            hcs_cell_theta(cfg, 64, 64, r, c, th);
            double px = 0.5 * cos(d(th[0])) + 0.45 * cos(d(th[0]) + d(th[1]));
            double py = 0.5 * sin(d(th[0])) + 0.45 * sin(d(th[0]) + d(th[1]));
            assert_true(hypot(px - 0.2, py - 0.7) <= 0.08 + 1e-4);
            assert_false(hcs_config_blocked(cfg, th, &fx->sat));
        }
    }
    assert_int_equal(counted, n);
    const q16_t lo[2] = { q(-0.3), q(-2.0) }, hi[2] = { q(0.3), q(-1.5) };
    int32_t nj = hcs_goal_joint(h, cfg, lo, hi);
    assert_true(nj > 0 && nj <= 7 * 6);
    /* invalid: periodic axis not spanning 2 pi; wrap differing from the grid */
    cfg->hi[0] = q(2.0);
    assert_int_equal(hcs_build(h, cfg, &fx->sat), -1);
    hcs_config_default(cfg);
    cfg->wrap = 0;
    assert_int_equal(hcs_build(h, cfg, &fx->sat), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(geometry_kernels_match_double_reference, setup),
        cmocka_unit_test_setup(known_configurations_collide_as_expected, setup),
        cmocka_unit_test_setup(singular_band_and_joint_limits, setup),
        cmocka_unit_test_setup(cell_theta_mapping_round_trips, setup),
        cmocka_unit_test_setup(grid_matches_double_rebuild, setup),
        cmocka_unit_test_setup(goal_regions_and_invalid_configs, setup),
    };
    return cmocka_run_group_tests_name("harmonic_cspace", tests, NULL, NULL);
}
