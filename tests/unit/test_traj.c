/*
 * test_traj.c - minimum-jerk joint trajectory (firmware/arm/traj.c) against a
 * double evaluation of the same quintic on the same microsecond time grid.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "arm/traj.h"

/* Tolerances vs the double quintic (traj.c, "Scaling and overflow"): the Q28
 * polynomial carries ~1e-8 relative, delta/T and delta/T^2 are rounded to
 * 0.5 LSB before multiplying by s' <= 1.875 and s'' <= 5.78, plus the final
 * rounding. */
#define TOL_POS (1.0 * LSB)
#define TOL_VEL (2.0 * LSB)
#define TOL_ACC (4.0 * LSB)
/* Across a boundary, 1 us either side: |theta'| <= 1e-6 s x peak accel; the
 * position moves by less than 1 LSB; the acceleration is continuous too
 * (both sides ~ 60 delta/T^3 x 1e-6 s). */
#define TOL_BOUNDARY_POS (1.0 * LSB)
#define TOL_BOUNDARY_VEL (1.0 * LSB)
#define TOL_BOUNDARY_ACC (2.0 * LSB)

typedef struct {
    traj_waypoint_t wp[TRAJ_MAX_WAYPOINTS + 1];
    int n;
    traj_t t;
    int64_t end_us[TRAJ_MAX_WAYPOINTS];   /* end_us[k]: end of the segment into waypoint k */
    fix_sat_t sat;
} fixture_t;

static void set_wp(fixture_t *f, int k, double a, double b, double dur)
{
    f->wp[k].theta[0] = q(a);
    f->wp[k].theta[1] = q(b);
    f->wp[k].duration = q(dur);
}

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    set_wp(&f, 0, 0.2, 1.9, 0);
    set_wp(&f, 1, 1.0, 0.9, 1.0);
    set_wp(&f, 2, 1.0, 1.6, 0.35);    /* joint 1 stays: delta = 0 */
    set_wp(&f, 3, -0.7, 2.4, 1.7);
    set_wp(&f, 4, -0.7001, 2.4, 0.01);  /* tiny and fast */
    f.n = 5;
    {
        int64_t cum = 0;
        f.end_us[0] = 0;
        for (int k = 1; k < f.n; k++) {
            cum += f.wp[k].duration;
            f.end_us[k] = llround((double)cum * 1e6 / 65536.0);
        }
    }
    *state = &f;
    return 0;
}

/* The same quintic in double on the same microsecond grid. */
static void ref_eval(const fixture_t *f, int64_t t_us, double th[2], double w[2], double a[2])
{
    int k;
    for (k = 1; k < f->n; k++) {
        if (t_us < f->end_us[k]) {
            break;
        }
    }
    if (k >= f->n) {
        for (int i = 0; i < 2; i++) {
            th[i] = d(f->wp[f->n - 1].theta[i]);
            w[i] = a[i] = 0;
        }
        return;
    }
    double T = (double)(f->end_us[k] - f->end_us[k - 1]) * 1e-6;
    double u = (double)(t_us - f->end_us[k - 1]) * 1e-6 / T;
    double s = u * u * u * (10 - 15 * u + 6 * u * u);
    double s1 = 30 * u * u * (1 - u) * (1 - u), s2 = 60 * u * (1 - u) * (1 - 2 * u);
    for (int i = 0; i < 2; i++) {
        double a0 = d(f->wp[k - 1].theta[i]), dl = d(f->wp[k].theta[i]) - a0;
        th[i] = a0 + dl * s;
        w[i] = dl / T * s1;
        a[i] = dl / (T * T) * s2;
    }
}

static void test_matches_double_quintic_everywhere(void **state)
{
    fixture_t *f = *state;
    double wp_ = 0, wv = 0, wa = 0;
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    for (int64_t t_us = 0; t_us <= f->end_us[f->n - 1] + 5000; t_us += 997) {
        arm_ref_t r;
        double th[2], w[2], a[2];
        traj_eval(&f->t, t_us, &r, &f->sat);
        ref_eval(f, t_us, th, w, a);
        for (int i = 0; i < 2; i++) {
            assert_near(d(r.theta[i]), th[i], TOL_POS);
            assert_near(d(r.theta_dot[i]), w[i], TOL_VEL);
            assert_near(d(r.theta_ddot[i]), a[i], TOL_ACC);
            wp_ = fmax(wp_, fabs(d(r.theta[i]) - th[i]));
            wv = fmax(wv, fabs(d(r.theta_dot[i]) - w[i]));
            wa = fmax(wa, fabs(d(r.theta_ddot[i]) - a[i]));
        }
    }
    print_message("traj worst error: pos %.2f, vel %.2f, acc %.2f LSB\n", wp_ / LSB, wv / LSB, wa / LSB);
    assert_int_equal(f->sat.count, 0);
}

static void test_fine_time_sweep_of_fast_segment_matches_double(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    for (int64_t t_us = f->end_us[3]; t_us <= f->end_us[4]; t_us += 7) {
        arm_ref_t r;
        double th[2], w[2], a[2];
        traj_eval(&f->t, t_us, &r, &f->sat);
        ref_eval(f, t_us, th, w, a);
        assert_near(d(r.theta[0]), th[0], TOL_POS);
        assert_near(d(r.theta_dot[0]), w[0], TOL_VEL);
        assert_near(d(r.theta_ddot[0]), a[0], TOL_ACC);
    }
}

static void test_waypoints_hit_exactly_at_segment_ends(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    for (int k = 0; k < f->n; k++) {
        arm_ref_t r;
        traj_eval(&f->t, f->end_us[k], &r, &f->sat);
        assert_int_equal(r.theta[0], f->wp[k].theta[0]);
        assert_int_equal(r.theta[1], f->wp[k].theta[1]);
        assert_int_equal(r.theta_dot[0], 0);
        assert_int_equal(r.theta_dot[1], 0);
        assert_int_equal(r.theta_ddot[0], 0);
        assert_int_equal(r.theta_ddot[1], 0);
    }
}

static void test_position_velocity_acceleration_continuous_across_boundaries(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    for (int k = 1; k < f->n - 1; k++) {
        arm_ref_t before, at, after;
        traj_eval(&f->t, f->end_us[k] - 1, &before, &f->sat);
        traj_eval(&f->t, f->end_us[k], &at, &f->sat);
        traj_eval(&f->t, f->end_us[k] + 1, &after, &f->sat);
        for (int i = 0; i < 2; i++) {
            assert_near(d(before.theta[i]), d(at.theta[i]), TOL_BOUNDARY_POS);
            assert_near(d(after.theta[i]), d(at.theta[i]), TOL_BOUNDARY_POS);
            assert_near(d(before.theta_dot[i]), 0, TOL_BOUNDARY_VEL);
            assert_near(d(after.theta_dot[i]), 0, TOL_BOUNDARY_VEL);
            /* the acceleration goes to 0 from both sides: 60 delta/T^2 x (1 us / T) */
            {
                double tb = (double)(f->end_us[k] - f->end_us[k - 1]) * 1e-6;
                double ta = (double)(f->end_us[k + 1] - f->end_us[k]) * 1e-6;
                double db = fabs(d(f->wp[k].theta[i]) - d(f->wp[k - 1].theta[i]));
                double da = fabs(d(f->wp[k + 1].theta[i]) - d(f->wp[k].theta[i]));
                assert_near(d(before.theta_ddot[i]), 0, TOL_BOUNDARY_ACC + 60 * db / (tb * tb) * 1e-6 / tb);
                assert_near(d(after.theta_ddot[i]), 0, TOL_BOUNDARY_ACC + 60 * da / (ta * ta) * 1e-6 / ta);
            }
        }
    }
}

static void test_holds_last_waypoint_after_end_and_reports_finished(void **state)
{
    fixture_t *f = *state;
    int64_t end = f->end_us[f->n - 1];
    arm_ref_t r;
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    assert_int_equal(traj_eval(&f->t, end - 1, &r, &f->sat), 1);
    assert_int_equal(traj_eval(&f->t, end, &r, &f->sat), 0);
    assert_int_equal(traj_eval(&f->t, end + 3600ll * 1000000, &r, &f->sat), 0);
    assert_int_equal(r.theta[0], f->wp[f->n - 1].theta[0]);
    assert_int_equal(r.theta[1], f->wp[f->n - 1].theta[1]);
    assert_int_equal(r.theta_dot[0], 0);
    assert_int_equal(r.theta_ddot[1], 0);
    assert_int_equal(traj_eval(&f->t, INT64_MAX, &r, &f->sat), 0);
    assert_int_equal(r.theta[1], f->wp[f->n - 1].theta[1]);
}

static void test_before_start_holds_first_waypoint(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r;
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    assert_int_equal(traj_eval(&f->t, -5000, &r, &f->sat), 1);
    assert_int_equal(r.theta[0], f->wp[0].theta[0]);
    assert_int_equal(r.theta_dot[0], 0);
    assert_int_equal(traj_eval(&f->t, INT64_MIN, &r, &f->sat), 1);
    assert_int_equal(r.theta[1], f->wp[0].theta[1]);
}

static void test_single_waypoint_is_finished_at_once(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r;
    assert_int_equal(traj_init(&f->t, f->wp, 1), FIX_OK);
    assert_int_equal(f->t.total, 0);
    assert_int_equal(traj_eval(&f->t, 0, &r, &f->sat), 0);
    assert_int_equal(r.theta[0], f->wp[0].theta[0]);
    assert_int_equal(r.theta[1], f->wp[0].theta[1]);
}

static void test_total_duration_is_sum_and_first_duration_ignored(void **state)
{
    fixture_t *f = *state;
    f->wp[0].duration = -Q16_ONE;   /* ignored for the first waypoint */
    assert_int_equal(traj_init(&f->t, f->wp, f->n), FIX_OK);
    assert_int_equal(f->t.n, f->n);
    assert_int_equal(f->t.total, f->wp[1].duration + f->wp[2].duration + f->wp[3].duration + f->wp[4].duration);
}

static void test_peak_velocity_is_15_8_delta_over_t(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r;
    assert_int_equal(traj_init(&f->t, f->wp, 2), FIX_OK);
    traj_eval(&f->t, f->end_us[1] / 2, &r, &f->sat);   /* u = 1/2 */
    assert_near(d(r.theta_dot[0]), 1.875 * (d(f->wp[1].theta[0]) - d(f->wp[0].theta[0])) / 1.0, TOL_VEL);
    assert_near(d(r.theta_ddot[0]), 0, TOL_ACC);
    assert_near(d(r.theta[0]), 0.5 * (d(f->wp[1].theta[0]) + d(f->wp[0].theta[0])), TOL_POS);
}

static void assert_rejected(fixture_t *f, const traj_waypoint_t *wp, int n)
{
    traj_t before;
    memset(&f->t, 0x5a, sizeof f->t);
    before = f->t;
    assert_int_equal(traj_init(&f->t, wp, n), FIX_EDOMAIN);
    assert_memory_equal(&f->t, &before, sizeof before);
}

static void test_invalid_waypoints_rejected_and_traj_unaltered(void **state)
{
    fixture_t *f = *state;
    traj_waypoint_t w[TRAJ_MAX_WAYPOINTS + 1];
    memcpy(w, f->wp, sizeof w);
    assert_rejected(f, w, 0);
    assert_rejected(f, w, -1);
    assert_rejected(f, w, TRAJ_MAX_WAYPOINTS + 1);
    assert_rejected(f, NULL, 2);
    assert_int_equal(traj_init(NULL, w, 2), FIX_EDOMAIN);
    w[2].duration = 0;
    assert_rejected(f, w, 3);
    w[2].duration = -1;
    assert_rejected(f, w, 3);
    /* ... but a bad duration beyond n is not looked at */
    assert_int_equal(traj_init(&f->t, w, 2), FIX_OK);
}

static void test_segment_needing_out_of_range_accel_rejected(void **state)
{
    fixture_t *f = *state;
    traj_waypoint_t w[2] = {{{0, 0}, 0}, {{q(1.0), 0}, q(0.01)}};
    /* 1 rad in 10 ms: peak 5.77e4 rad/s^2 > q16 range */
    assert_rejected(f, w, 2);
    /* 0.5 rad in 10 ms: 2.9e4 rad/s^2 fits */
    w[1].theta[0] = q(0.5);
    assert_int_equal(traj_init(&f->t, w, 2), FIX_OK);
    {
        arm_ref_t r;
        for (int64_t t_us = 0; t_us <= 10000; t_us += 13) {
            traj_eval(&f->t, t_us, &r, &f->sat);
        }
        assert_int_equal(f->sat.count, 0);
    }
    /* a speed beyond q16: 30000 rad in 1 s */
    w[1].theta[0] = Q16_INT(30000);
    w[1].duration = Q16_INT(1);
    assert_rejected(f, w, 2);
}

static void test_total_beyond_q16_range_rejected(void **state)
{
    fixture_t *f = *state;
    traj_waypoint_t w[3] = {{{0, 0}, 0}, {{q(0.1), 0}, Q16_INT(20000)}, {{q(0.2), 0}, Q16_INT(20000)}};
    assert_rejected(f, w, 3);
    w[2].duration = Q16_INT(12000);
    assert_int_equal(traj_init(&f->t, w, 3), FIX_OK);
    {
        /* long segments: u = t / T with T = 2e10 us stays exact at the end */
        arm_ref_t r;
        int64_t end = llround((double)(Q16_INT(20000)) * 1e6 / 65536.0);
        traj_eval(&f->t, end, &r, &f->sat);
        assert_int_equal(r.theta[0], q(0.1));
        traj_eval(&f->t, end / 2, &r, &f->sat);
        assert_near(d(r.theta[0]), 0.05, TOL_POS);
    }
}

static void test_full_sixteen_waypoints_accepted(void **state)
{
    fixture_t *f = *state;
    traj_waypoint_t w[TRAJ_MAX_WAYPOINTS];
    arm_ref_t r;
    int64_t cum = 0;
    for (int k = 0; k < TRAJ_MAX_WAYPOINTS; k++) {
        w[k].theta[0] = q(0.1 * k);
        w[k].theta[1] = q(-0.05 * k);
        w[k].duration = q(0.25);
        if (k > 0) {
            cum += w[k].duration;
        }
    }
    assert_int_equal(traj_init(&f->t, w, TRAJ_MAX_WAYPOINTS), FIX_OK);
    traj_eval(&f->t, llround((double)cum * 1e6 / 65536.0), &r, &f->sat);
    assert_int_equal(r.theta[0], w[TRAJ_MAX_WAYPOINTS - 1].theta[0]);
    assert_int_equal(r.theta[1], w[TRAJ_MAX_WAYPOINTS - 1].theta[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_matches_double_quintic_everywhere, setup),
        cmocka_unit_test_setup(test_fine_time_sweep_of_fast_segment_matches_double, setup),
        cmocka_unit_test_setup(test_waypoints_hit_exactly_at_segment_ends, setup),
        cmocka_unit_test_setup(test_position_velocity_acceleration_continuous_across_boundaries, setup),
        cmocka_unit_test_setup(test_holds_last_waypoint_after_end_and_reports_finished, setup),
        cmocka_unit_test_setup(test_before_start_holds_first_waypoint, setup),
        cmocka_unit_test_setup(test_single_waypoint_is_finished_at_once, setup),
        cmocka_unit_test_setup(test_total_duration_is_sum_and_first_duration_ignored, setup),
        cmocka_unit_test_setup(test_peak_velocity_is_15_8_delta_over_t, setup),
        cmocka_unit_test_setup(test_invalid_waypoints_rejected_and_traj_unaltered, setup),
        cmocka_unit_test_setup(test_segment_needing_out_of_range_accel_rejected, setup),
        cmocka_unit_test_setup(test_total_beyond_q16_range_rejected, setup),
        cmocka_unit_test_setup(test_full_sixteen_waypoints_accepted, setup),
    };
    return cmocka_run_group_tests_name("traj", tests, NULL, NULL);
}
