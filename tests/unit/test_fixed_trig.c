/*
 * test_fixed_trig.c - fixed/fixed_trig.c against <math.h> in double.
 *
 * The bounds asserted here are the ones documented at the top of
 * fixed_trig.c (LSB = 2^-16); the input angle is taken as exactly x / 2^16.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "unit_util.h"

#include "fixed/fixed.h"

#define TOL_SINCOS_LSB 0.502
#define TOL_ATAN2_LSB 0.53
#define TOL_WRAP_LSB 0.5000001   /* exact rounding; the slack covers the double reference */
#define FOUR_PI_LSB ((int64_t)823550)   /* ceil(4 pi * 2^16) */

static double qd(q16_t x)
{
    return (double)x * LSB;
}

typedef struct {
    double sin_err, cos_err;     /* LSB */
    q16_t sin_at, cos_at;
} sweep_t;

static void check_angle(sweep_t *w, q16_t x)
{
    q16_t s, c;
    double es, ec;
    q16_sincos(x, &s, &c);
    /* the single-output functions agree bit for bit with sincos */
    assert_int_equal(q16_sin(x), s);
    assert_int_equal(q16_cos(x), c);
    assert_true(s >= -Q16_ONE && s <= Q16_ONE);
    assert_true(c >= -Q16_ONE && c <= Q16_ONE);
    es = fabs((double)s - 65536.0 * sin(qd(x)));
    ec = fabs((double)c - 65536.0 * cos(qd(x)));
    if (es > w->sin_err) {
        w->sin_err = es;
        w->sin_at = x;
    }
    if (ec > w->cos_err) {
        w->cos_err = ec;
        w->cos_at = x;
    }
}

static void sincos_every_7th_angle_in_4pi_within_bound(void **state)
{
    sweep_t w = { 0.0, 0.0, 0, 0 };
    int64_t x;
    (void)state;
    for (x = -FOUR_PI_LSB; x <= FOUR_PI_LSB; x += 7) {
        check_angle(&w, (q16_t)x);
    }
    print_message("sin max %.5f LSB at %ld, cos max %.5f LSB at %ld (every 7th, +-4pi)\n",
                  w.sin_err, (long)w.sin_at, w.cos_err, (long)w.cos_at);
    assert_true(w.sin_err <= TOL_SINCOS_LSB);
    assert_true(w.cos_err <= TOL_SINCOS_LSB);
}

static void sincos_full_q16_range_sparse_sweep_error_does_not_grow(void **state)
{
    sweep_t w = { 0.0, 0.0, 0, 0 };
    int64_t x;
    (void)state;
    for (x = INT32_MIN; x <= INT32_MAX; x += 4099) {
        check_angle(&w, (q16_t)x);
    }
    print_message("sin max %.5f LSB, cos max %.5f LSB (every 4099th over all q16)\n",
                  w.sin_err, w.cos_err);
    assert_true(w.sin_err <= TOL_SINCOS_LSB);
    assert_true(w.cos_err <= TOL_SINCOS_LSB);
}

/* q16_cos is q16_sincos's cosine and q16_sin its sine (today thin wrappers of it: this keeps
 * them equal if either gets its own code again); the table entries themselves are checked
 * one by one in test_fixed_trig_tables.c. */
static void sin_cos_agree_with_sincos(void **state)
{
    (void)state;
    for (int64_t x = INT32_MIN; x <= INT32_MAX; x += 40009) {
        q16_t s, c;
        q16_sincos((q16_t)x, &s, &c);
        assert_int_equal(q16_cos((q16_t)x), c);
        assert_int_equal(q16_sin((q16_t)x), s);
    }
}

static void sincos_edge_angles(void **state)
{
    static const q16_t edges[] = {
        0, 1, -1, Q16_MAX, Q16_MIN, Q16_MIN + 1, Q16_PI, -Q16_PI, Q16_HALF_PI, -Q16_HALF_PI,
        Q16_TWO_PI, -Q16_TWO_PI, Q16_PI + 1, Q16_PI - 1, Q16_HALF_PI + 1, Q16_HALF_PI - 1,
        3 * Q16_HALF_PI, 51472 /* pi/4 */, Q16_ONE, -Q16_ONE,
    };
    sweep_t w = { 0.0, 0.0, 0, 0 };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        check_angle(&w, edges[i]);
    }
    assert_true(w.sin_err <= TOL_SINCOS_LSB);
    assert_true(w.cos_err <= TOL_SINCOS_LSB);
    /* exact values where the true result is within 0.5 LSB of a q16 */
    assert_int_equal(q16_sin(0), 0);
    assert_int_equal(q16_cos(0), Q16_ONE);
    assert_int_equal(q16_sin(Q16_HALF_PI), Q16_ONE);
    assert_int_equal(q16_cos(Q16_PI), -Q16_ONE);
    assert_int_equal(q16_sin(1), 1);
    assert_int_equal(q16_sin(-1), -1);
}

static void atan2_dense_circle_sweep_within_bound(void **state)
{
    /* every 7th angle LSB on circles of radius 2^-6 .. 2^15 (and near the q16
     * limit), with the double reference taken at the rounded integer point */
    static const double radii[] = { 0.015625, 0.5, 1.0, 3.0, 100.0, 4096.0, 32767.0 };
    double worst = 0.0;
    q16_t wx = 0, wy = 0;
    size_t k;
    (void)state;
    for (k = 0; k < sizeof radii / sizeof radii[0]; k++) {
        int64_t t;
        for (t = -205887; t <= 205887; t += 7) {
            double th = qd((q16_t)t);
            q16_t x = (q16_t)lround(radii[k] * 65536.0 * cos(th));
            q16_t y = (q16_t)lround(radii[k] * 65536.0 * sin(th));
            double e;
            if (x == 0 && y == 0) {
                continue;
            }
            e = fabs((double)q16_atan2(y, x) - 65536.0 * atan2((double)y, (double)x));
            if (e > worst) {
                worst = e;
                wx = x;
                wy = y;
            }
        }
    }
    print_message("atan2 max %.5f LSB at (y=%ld, x=%ld)\n", worst, (long)wy, (long)wx);
    assert_true(worst <= TOL_ATAN2_LSB);
}

static void atan2_small_integer_grid_and_random_pairs_within_bound(void **state)
{
    rng_t r = { 77 };
    double worst = 0.0;
    int x, y, i;
    (void)state;
    for (y = -40; y <= 40; y++) {
        for (x = -40; x <= 40; x++) {
            double e;
            if (x == 0 && y == 0) {
                continue;
            }
            e = fabs((double)q16_atan2(y, x) - 65536.0 * atan2((double)y, (double)x));
            if (e > worst) {
                worst = e;
            }
        }
    }
    for (i = 0; i < 300000; i++) {
        q16_t a = (q16_t)(uint32_t)rng_next(&r), b = (q16_t)(uint32_t)rng_next(&r);
        double e;
        if (a == 0 && b == 0) {
            continue;
        }
        e = fabs((double)q16_atan2(a, b) - 65536.0 * atan2((double)a, (double)b));
        if (e > worst) {
            worst = e;
        }
    }
    print_message("atan2 max %.5f LSB (grid + random)\n", worst);
    assert_true(worst <= TOL_ATAN2_LSB);
}

static void atan2_axes_origin_and_branch_cut(void **state)
{
    (void)state;
    assert_int_equal(q16_atan2(0, 0), 0);
    assert_int_equal(q16_atan2(0, 1), 0);
    assert_int_equal(q16_atan2(0, Q16_MAX), 0);
    assert_int_equal(q16_atan2(0, -1), Q16_PI);            /* (-pi, pi]: +pi on the cut */
    assert_int_equal(q16_atan2(0, Q16_MIN), Q16_PI);
    assert_int_equal(q16_atan2(1, 0), Q16_HALF_PI);
    assert_int_equal(q16_atan2(Q16_MAX, 0), Q16_HALF_PI);
    assert_int_equal(q16_atan2(-1, 0), -Q16_HALF_PI);
    assert_int_equal(q16_atan2(Q16_MIN, 0), -Q16_HALF_PI);
    assert_int_equal(q16_atan2(Q16_MAX, Q16_MAX), 51472);  /* pi/4 */
    assert_int_equal(q16_atan2(Q16_MIN, Q16_MIN), -154416); /* -3pi/4 */
    assert_int_equal(q16_atan2(1, Q16_MIN), Q16_PI);       /* just below the cut */
    assert_int_equal(q16_atan2(-1, Q16_MIN), -Q16_PI);     /* just above -pi */
    assert_int_equal(q16_atan2(Q16_MIN, Q16_MAX), -51472);
}

static void wrap_pi_exactly_rounded_and_in_range(void **state)
{
    static const q16_t edges[] = { 0, 1, -1, Q16_PI, -Q16_PI, Q16_PI + 1, -Q16_PI - 1,
                                   Q16_TWO_PI, -Q16_TWO_PI, Q16_MAX, Q16_MIN, 205888, -205888 };
    double worst = 0.0;
    int64_t x;
    size_t i;
    (void)state;
    for (i = 0; i < sizeof edges / sizeof edges[0] + 500000u; i++) {
        q16_t v = i < sizeof edges / sizeof edges[0]
                  ? edges[i] : (q16_t)(INT32_MIN + (int64_t)(i - sizeof edges / sizeof edges[0]) * 8589);
        q16_t w = q16_wrap_pi(v);
        double e = fabs((double)w - 65536.0 * remainder(qd(v), 2.0 * PI_D));
        assert_true(w >= -Q16_PI && w <= Q16_PI);
        if (e > worst) {
            worst = e;
        }
    }
    for (x = -FOUR_PI_LSB; x <= FOUR_PI_LSB; x += 7) {
        double e = fabs((double)q16_wrap_pi((q16_t)x) - 65536.0 * remainder(qd((q16_t)x), 2.0 * PI_D));
        if (e > worst) {
            worst = e;
        }
    }
    print_message("wrap_pi max %.6f LSB\n", worst);
    assert_true(worst <= TOL_WRAP_LSB);
    /* inside (-pi, pi) the wrap is the identity */
    assert_int_equal(q16_wrap_pi(Q16_PI), Q16_PI);
    assert_int_equal(q16_wrap_pi(-Q16_PI), -Q16_PI);
    assert_int_equal(q16_wrap_pi(12345), 12345);
    /* 3pi/2 -> -pi/2 */
    assert_int_equal(q16_wrap_pi(308831), -102944);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sincos_every_7th_angle_in_4pi_within_bound),
        cmocka_unit_test(sincos_full_q16_range_sparse_sweep_error_does_not_grow),
        cmocka_unit_test(sincos_edge_angles),
        cmocka_unit_test(sin_cos_agree_with_sincos),
        cmocka_unit_test(atan2_dense_circle_sweep_within_bound),
        cmocka_unit_test(atan2_small_integer_grid_and_random_pairs_within_bound),
        cmocka_unit_test(atan2_axes_origin_and_branch_cut),
        cmocka_unit_test(wrap_pi_exactly_rounded_and_in_range),
    };
    return cmocka_run_group_tests_name("fixed_trig", tests, NULL, NULL);
}
