/*
 * test_sim_lag.c - the exact zero-order-hold first-order lag against the continuous solution.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "unit_util.h"

#include "../../sim/sim_lag.h"

#define TOL_EXACT 1e-13 /* discrete vs continuous solution: round-off over a few 1000 steps */

/* Unit step from 0: y_k = 1 - e^(-k h / tau), at every step, for several tau/h ratios. */
static void test_step_response_is_one_minus_exp(void **state)
{
    (void)state;
    static const double taus[] = {0.5e-3, 0.3e-3, 1e-5, 20e-3, 1e-4};
    const double h = 1e-4;
    for (size_t k = 0; k < sizeof(taus) / sizeof(taus[0]); k++) {
        sim_lag_t l;
        assert_int_equal(sim_lag_init(&l, taus[k], h, 0.0), 0);
        double worst = 0.0;
        for (int n = 1; n <= 5000; n++) {
            const double y = sim_lag_step(&l, 1.0, NULL);
            const double ref = -expm1(-n * h / taus[k]);
            if (fabs(y - ref) > worst)
                worst = fabs(y - ref);
        }
        print_message("tau %.2g s: worst |y - (1 - e^-t/tau)| %.2g\n", taus[k], worst);
        assert_true(worst < TOL_EXACT);
    }
}

/* The mean over each step integrates to the continuous impulse u (t - tau (1 - e^-t/tau)),
 * and from a non-zero start the output decays as y0 e^(-t/tau). */
static void test_mean_gives_the_exact_impulse_and_decay_from_y0(void **state)
{
    (void)state;
    const double tau = 0.3e-3, h = 1e-4, u = 7.5;
    sim_lag_t l;
    assert_int_equal(sim_lag_init(&l, tau, h, 0.0), 0);
    double impulse = 0.0, mean = 0.0;
    for (int n = 1; n <= 30; n++) {
        sim_lag_step(&l, u, &mean);
        impulse += mean * h;
        const double t = n * h;
        assert_near(impulse, u * (t + tau * expm1(-t / tau)), 1e-15 * u + 1e-12 * impulse);
        assert_true(mean < l.y); /* rising: the mean lies below the end value */
    }
    sim_lag_set(&l, 2.0);
    for (int n = 1; n <= 20; n++) {
        const double y = sim_lag_step(&l, 0.0, &mean);
        assert_near(y, 2.0 * exp(-n * h / tau), 1e-14);
    }
}

/* tau = 0 passes the input through exactly (no rounding), mean included. */
static void test_zero_tau_is_an_exact_pass_through(void **state)
{
    (void)state;
    sim_lag_t l;
    assert_int_equal(sim_lag_init(&l, 0.0, 1e-4, 3.0), 0);
    static const double us[] = {0.1, 0.3, -1e-300, 12345.678, -0.0};
    for (size_t k = 0; k < sizeof(us) / sizeof(us[0]); k++) {
        double mean = 99.0;
        const double y = sim_lag_step(&l, us[k], &mean);
        assert_memory_equal(&y, &us[k], sizeof(y));
        assert_memory_equal(&mean, &us[k], sizeof(mean));
    }
}

/* A decay reaches its target exactly (after ~2130 steps of e^(-1/3) from 3 N m), not a stuck
 * subnormal. */
static void test_decay_reaches_the_target_exactly(void **state)
{
    (void)state;
    sim_lag_t l;
    assert_int_equal(sim_lag_init(&l, 0.3e-3, 1e-4, -3.0), 0);
    int n = 0;
    while (l.y != 0.0 && n < 10000) {
        sim_lag_step(&l, 0.0, NULL);
        n++;
        assert_true(l.y == 0.0 || fabs(l.y) >= 2.2250738585072014e-308); /* never subnormal */
    }
    print_message("-3 decays to exactly 0 in %d steps\n", n);
    assert_true(l.y == 0.0);
    assert_true(n > 2000 && n < 2300); /* ln(3 / 2.2e-308) / (1/3) = 2128 */
}

static void test_invalid_arguments_refused(void **state)
{
    (void)state;
    sim_lag_t l;
    assert_int_equal(sim_lag_init(&l, -1e-3, 1e-4, 0.0), -1);
    assert_int_equal(sim_lag_init(&l, NAN, 1e-4, 0.0), -1);
    assert_int_equal(sim_lag_init(&l, 1e-3, 0.0, 0.0), -1);
    assert_int_equal(sim_lag_init(&l, 1e-3, -1e-4, 0.0), -1);
    assert_int_equal(sim_lag_init(&l, 1e-3, 1e-4, INFINITY), -1);
    /* refused means a pass-through from 0 */
    assert_true(sim_lag_step(&l, 4.0, NULL) == 4.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_step_response_is_one_minus_exp),
        cmocka_unit_test(test_mean_gives_the_exact_impulse_and_decay_from_y0),
        cmocka_unit_test(test_zero_tau_is_an_exact_pass_through),
        cmocka_unit_test(test_decay_reaches_the_target_exactly),
        cmocka_unit_test(test_invalid_arguments_refused),
    };
    return cmocka_run_group_tests_name("sim_lag", tests, NULL, NULL);
}
