/*
 * test_sim_drive.c - the servo drive's watchdog and brake rules (sim/sim_drive.h): the N-th
 * period without a fresh command brakes, a brake request brakes at once, fresh commands
 * resume, 0 switches the watchdog off, the latest episode's record (start, cause, rest,
 * stopping angle), and init's refusals.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "../../sim/sim_drive.h"

static const double k_theta[2] = { 0.1, 1.2 };
static const double k_rate[2] = { 0.5, -0.3 };
static const double k_still[2] = { 0.0, 0.0 };

static void init_default(sim_drive_t *d, int32_t timeout)
{
    sim_drive_config_t c;
    sim_drive_config_default(&c);
    assert_int_equal(c.timeout_periods, SIM_DRIVE_TIMEOUT_PERIODS);
    c.timeout_periods = timeout;
    assert_int_equal(sim_drive_init(d, &c), 0);
    assert_int_equal(d->episodes, 0);
    assert_true(d->brake_t < 0.0 && d->rest_t < 0.0);
}

static void watchdog_brakes_in_the_nth_missed_period_and_fresh_commands_resume(void **state)
{
    (void)state;
    sim_drive_t d;
    init_default(&d, 5);
    assert_int_equal(sim_drive_period(&d, 1, 0, 0.000, k_theta, k_rate), 0);
    for (int k = 1; k <= 4; k++)
        assert_int_equal(sim_drive_period(&d, 0, 0, 0.001 * k, k_theta, k_rate), 0);
    assert_int_equal(sim_drive_period(&d, 0, 0, 0.005, k_theta, k_rate), 1);   /* 5th */
    assert_int_equal(d.cause, SIM_DRIVE_WATCHDOG);
    assert_int_equal(d.episodes, 1);
    assert_true(d.brake_t == 0.005);
    assert_true(d.rate0[0] == 0.5 && d.rate0[1] == -0.3);
    assert_int_equal(sim_drive_period(&d, 0, 0, 0.006, k_theta, k_rate), 1);   /* stays */
    assert_int_equal(sim_drive_period(&d, 1, 0, 0.007, k_theta, k_rate), 0);   /* resumes */
    assert_int_equal(d.episodes, 1);
}

static void brake_request_brakes_at_once_without_state(void **state)
{
    (void)state;
    sim_drive_t d;
    init_default(&d, 5);
    assert_int_equal(sim_drive_period(&d, 1, 0, 0.0, k_theta, k_rate), 0);
    assert_int_equal(sim_drive_period(&d, 1, 1, 0.001, k_theta, k_rate), 1);
    assert_int_equal(d.cause, SIM_DRIVE_REQUEST);
    /* requests keep it braking; a silence after them keeps it braking too */
    assert_int_equal(sim_drive_period(&d, 1, 1, 0.002, k_theta, k_rate), 1);
    for (int k = 0; k < 20; k++)
        assert_int_equal(sim_drive_period(&d, 0, 0, 0.003 + 0.001 * k, k_theta, k_rate), 1);
    assert_int_equal(d.episodes, 1);
    assert_int_equal(d.cause, SIM_DRIVE_REQUEST);
}

static void timeout_zero_is_no_watchdog(void **state)
{
    (void)state;
    sim_drive_t d;
    init_default(&d, 0);
    for (int k = 0; k < 100; k++)
        assert_int_equal(sim_drive_period(&d, 0, 0, 0.001 * k, k_theta, k_rate), 0);
    assert_int_equal(d.episodes, 0);
    assert_int_equal(sim_drive_period(&d, 1, 1, 0.1, k_theta, k_rate), 1);   /* requests still act */
}

static void rest_time_and_stopping_angle_of_the_latest_episode(void **state)
{
    (void)state;
    sim_drive_t d;
    init_default(&d, 1);
    assert_int_equal(sim_drive_period(&d, 0, 0, 1.0, k_theta, k_rate), 1);
    const double th1[2] = { 0.11, 1.19 };
    sim_drive_observe(&d, 1.001, th1, k_rate);
    assert_true(d.rest_t < 0.0);
    assert_true(fabs(d.stop_angle[0] - 0.01) < 1e-12 && fabs(d.stop_angle[1] - 0.01) < 1e-12);
    const double slow[2] = { 0.9 * SIM_DRIVE_REST_RATE, -0.9 * SIM_DRIVE_REST_RATE };
    const double th2[2] = { 0.12, 1.17 };
    sim_drive_observe(&d, 1.2, th2, slow);
    assert_true(d.rest_t == 1.2);
    sim_drive_observe(&d, 1.3, k_theta, k_still);             /* rest is the first time */
    assert_true(d.rest_t == 1.2);
    assert_true(fabs(d.stop_angle[0] - 0.02) < 1e-12 && fabs(d.stop_angle[1] - 0.03) < 1e-12);
    /* resume, then a second episode replaces the record */
    assert_int_equal(sim_drive_period(&d, 1, 0, 2.0, k_theta, k_rate), 0);
    assert_int_equal(sim_drive_period(&d, 0, 0, 2.001, k_theta, k_rate), 1);
    assert_int_equal(d.episodes, 2);
    assert_true(d.brake_t == 2.001 && d.rest_t < 0.0);
}

/* Fresh commands that end an episode before rest freeze its record at the release: the
 * stopping angle is what the brake let the arm travel, not where the arm went afterwards. */
static void a_release_before_rest_freezes_the_record(void **state)
{
    (void)state;
    sim_drive_t d;
    init_default(&d, 1);
    assert_int_equal(sim_drive_period(&d, 0, 0, 1.0, k_theta, k_rate), 1);
    const double th1[2] = { 0.11, 1.19 };
    sim_drive_observe(&d, 1.001, th1, k_rate);
    assert_true(d.release_t < 0.0);
    assert_int_equal(sim_drive_period(&d, 1, 0, 1.002, th1, k_rate), 0);   /* released */
    assert_true(d.release_t == 1.002 && d.rest_t < 0.0);
    const double far[2] = { 1.5, -0.4 };
    sim_drive_observe(&d, 1.003, far, k_still);   /* moving on, then still: not the brake's rest */
    sim_drive_observe(&d, 5.0, far, k_still);
    assert_true(d.rest_t < 0.0);
    assert_true(fabs(d.stop_angle[0] - 0.01) < 1e-12 && fabs(d.stop_angle[1] - 0.01) < 1e-12);
    /* a new episode starts a new record */
    assert_int_equal(sim_drive_period(&d, 0, 0, 6.0, far, k_rate), 1);
    assert_true(d.release_t < 0.0 && d.brake_t == 6.0);
    sim_drive_observe(&d, 6.001, far, k_still);
    assert_true(d.rest_t == 6.001);
}

static void init_refuses_bad_configs(void **state)
{
    (void)state;
    sim_drive_t d;
    sim_drive_config_t c;
    sim_drive_config_default(&c);
    c.timeout_periods = -1;
    assert_int_equal(sim_drive_init(&d, &c), -1);
    c.timeout_periods = SIM_DRIVE_TIMEOUT_MAX + 1;
    assert_int_equal(sim_drive_init(&d, &c), -1);
    sim_drive_config_default(&c);
    c.b[1] = 0.0;
    assert_int_equal(sim_drive_init(&d, &c), -1);
    c.b[1] = NAN;
    assert_int_equal(sim_drive_init(&d, &c), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(watchdog_brakes_in_the_nth_missed_period_and_fresh_commands_resume),
        cmocka_unit_test(brake_request_brakes_at_once_without_state),
        cmocka_unit_test(timeout_zero_is_no_watchdog),
        cmocka_unit_test(rest_time_and_stopping_angle_of_the_latest_episode),
        cmocka_unit_test(a_release_before_rest_freezes_the_record),
        cmocka_unit_test(init_refuses_bad_configs),
    };
    return cmocka_run_group_tests_name("sim_drive", tests, NULL, NULL);
}
