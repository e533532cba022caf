/*
 * test_loop.c - the controller tick (firmware/loop/loop.c): mode transitions,
 * watchdog timing in ticks, input validation, latching SAFE_STOP and its brake,
 * output limits under garbage input, and a closed loop against a double model
 * of the arm (docs/interfaces.md) integrated in this file.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "loop/loop.h"

/* Tolerances (stated once, used below). */
#define PI_D 3.14159265358979323846
#define TOL_TAU_NM 2e-3        /* N m: eq. (29) / brake vs double, few-LSB products of gains ~1e3 */
#define TOL_REF_RAD 1e-4       /* rad: reference vs the double min-jerk formula */
#define TOL_CFG (2.0 * LSB)    /* default config values vs their double definitions */
#define TOL_CLOSED_RAD 0.01    /* rad: worst tracking error of the closed loop */


typedef struct {
    loop_config_t cfg;
    traj_t traj;
    loop_t l;
    loop_input_t in;
    loop_output_t out;
    int64_t seq;
} fixture_t;

/* Trajectory used by most tests: (0, 1.2) -> (0.5, 1.5) in 1 s. */
static void make_traj(traj_t *t, double t1)
{
    traj_waypoint_t wp[2];
    memset(wp, 0, sizeof wp);
    wp[0].theta[0] = q(0.0);
    wp[0].theta[1] = q(1.2);
    wp[0].duration = Q16_ONE;
    wp[1].theta[0] = q(0.5);
    wp[1].theta[1] = q(1.5);
    wp[1].duration = q(t1);
    assert_int_equal(traj_init(t, wp, 2), FIX_OK);
}

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    loop_config_default(&f.cfg);
    make_traj(&f.traj, 1.0);
    assert_int_equal(loop_init(&f.l, &f.cfg, &f.traj), FIX_OK);
    f.seq = 0;
    *state = &f;
    return 0;
}

/* One tick with a valid state (fresh seq). */
static void tick_state(fixture_t *f, double th1, double th3, double w1, double w3)
{
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = f->seq++;
    f->in.conv_err = FIX_OK;
    f->in.theta[0] = q(th1);
    f->in.theta[1] = q(th3);
    f->in.theta_dot[0] = q(w1);
    f->in.theta_dot[1] = q(w3);
    loop_step(&f->l, &f->in, &f->out);
}

static void tick_absent(fixture_t *f)
{
    memset(&f->in, 0, sizeof f->in);
    loop_step(&f->l, &f->in, &f->out);
}

static void assert_tau_zero(const loop_output_t *o)
{
    assert_int_equal(o->tau[0], 0);
    assert_int_equal(o->tau[1], 0);
}

/* ---- configuration and init ---------------------------------------------- */

static void test_config_default_values_match_the_contract(void **state)
{
    (void)state;
    loop_config_t c;
    loop_config_default(&c);
    assert_int_equal(c.period_us, 1000);
    assert_int_equal(c.state_timeout_us, 20000);
    assert_near(d(c.theta_min[0]), -PI_D - 0.1, TOL_CFG);
    assert_near(d(c.theta_max[0]), PI_D + 0.1, TOL_CFG);
    assert_near(d(c.theta_min[1]), -2.9, TOL_CFG);
    assert_near(d(c.theta_max[1]), 2.9, TOL_CFG);
    assert_near(d(c.theta_dot_max), 20.0, TOL_CFG);
    assert_near(d(c.track_err_max), 0.35, TOL_CFG);
    assert_int_equal(c.recover_states, 50);
    assert_int_equal(c.frozen_states, 20);
    assert_near(d(c.frozen_rate), 0.1, TOL_CFG);
    arm_gains_t g;
    arm_gains_default(&g);
    assert_memory_equal(&c.gains, &g, sizeof g);
    arm_params_t p;
    arm_params_default(&p);
    assert_memory_equal(&c.arm, &p, sizeof p);
}

typedef void (*spoil_fn)(loop_config_t *c, traj_t *t);
static void spoil_period(loop_config_t *c, traj_t *t) { (void)t; c->period_us = 0; }
static void spoil_timeout(loop_config_t *c, traj_t *t) { (void)t; c->state_timeout_us = c->period_us - 1; }
static void spoil_range(loop_config_t *c, traj_t *t) { (void)t; c->theta_min[1] = c->theta_max[1]; }
static void spoil_rate(loop_config_t *c, traj_t *t) { (void)t; c->theta_dot_max = 0; }
static void spoil_track(loop_config_t *c, traj_t *t) { (void)t; c->track_err_max = -1; }
static void spoil_taumax(loop_config_t *c, traj_t *t) { (void)t; c->gains.tau_max[0] = 0; }
static void spoil_kv(loop_config_t *c, traj_t *t) { (void)t; c->gains.kv[1] = -Q16_ONE; }
static void spoil_len(loop_config_t *c, traj_t *t) { (void)t; c->arm.l2 = 0; }
static void spoil_n0(loop_config_t *c, traj_t *t) { (void)c; t->n = 0; }
static void spoil_n17(loop_config_t *c, traj_t *t) { (void)c; t->n = TRAJ_MAX_WAYPOINTS + 1; }
static void spoil_dur(loop_config_t *c, traj_t *t) { (void)c; t->wp[1].duration = 0; }
static void spoil_wp(loop_config_t *c, traj_t *t) { (void)c; t->wp[1].theta[1] = q(3.0); }
/* hand-built traj_t (not through traj_init): 0.5 rad in one LSB of time (15 us), a peak speed
 * beyond the q16 range that traj_init refuses */
static void spoil_fast(loop_config_t *c, traj_t *t) { (void)c; t->wp[1].duration = 1; }

/* Every byte of the default configuration is defined, whatever the memory held before (the
 * PIL link sends the configuration byte for byte: garbage made its packed size vary). */
static void test_config_default_defines_every_byte(void **state)
{
    (void)state;
    static loop_config_t a, b;
    memset(&a, 0x00, sizeof a);
    memset(&b, 0xa5, sizeof b);
    loop_config_default(&a);
    loop_config_default(&b);
    assert_memory_equal(&a, &b, sizeof a);
}

static void test_init_rejects_bad_config_and_leaves_the_loop_unaltered(void **state)
{
    fixture_t *f = *state;
    static const spoil_fn spoil[] = { spoil_period, spoil_timeout, spoil_range, spoil_rate,
                                      spoil_track, spoil_taumax, spoil_kv, spoil_len,
                                      spoil_n0, spoil_n17, spoil_dur, spoil_wp, spoil_fast };
    for (size_t k = 0; k < sizeof spoil / sizeof spoil[0]; k++) {
        loop_config_t c = f->cfg;
        traj_t t = f->traj;
        spoil[k](&c, &t);
        static loop_t l, before;
        memset(&l, 0xA5, sizeof l);
        before = l;
        if (loop_init(&l, &c, &t) != FIX_EDOMAIN) {
            fail_msg("spoiled config %u was accepted", (unsigned)k);
        }
        assert_memory_equal(&l, &before, sizeof l);
    }
    assert_int_equal(loop_init(NULL, &f->cfg, &f->traj), FIX_EDOMAIN);
    assert_int_equal(loop_init(&f->l, NULL, &f->traj), FIX_EDOMAIN);
}

static void test_init_clears_state_and_starts_idle(void **state)
{
    fixture_t *f = *state;
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
    assert_int_equal(f->l.mode, LOOP_MODE_IDLE);
    assert_int_equal(f->l.tick, 0);
    assert_int_equal(f->l.t_us, 0);
    assert_int_equal(f->l.last_seq, -1);
    assert_int_equal(f->l.have_state, 0);
    assert_int_equal(f->l.states_received, 0);
}

/* ---- modes ------------------------------------------------------------------ */

static void test_idle_before_first_state_gives_zero_torque_and_no_watchdog(void **state)
{
    fixture_t *f = *state;
    for (int k = 0; k < 200; k++) {          /* 10 x the watchdog time: no state yet */
        tick_absent(f);
        assert_int_equal(f->out.mode, LOOP_MODE_IDLE);
        assert_int_equal(f->out.stop_reason, LOOP_STOP_NONE);
        assert_string_equal(f->out.stop_detail, "");
        assert_tau_zero(&f->out);
    }
    assert_int_equal(f->l.tick, 200);
    assert_int_equal(f->l.t_us, 200 * 1000);
}

static void test_first_valid_state_enters_tracking_with_eq29_in_the_same_tick(void **state)
{
    fixture_t *f = *state;
    tick_absent(f);
    assert_int_equal(f->out.mode, LOOP_MODE_IDLE);
    /* At t = 0 the reference is wp[0] at rest, so eq. (29) is -Kp e - Kv w (C(., 0) = 0). */
    const double e1 = 0.01, e3 = -0.02, w1 = 0.3, w3 = -0.4;
    tick_state(f, 0.0 + e1, 1.2 + e3, w1, w3);
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    const double kp0 = d(f->cfg.gains.kp[0]), kp1 = d(f->cfg.gains.kp[1]);
    const double kv0 = d(f->cfg.gains.kv[0]), kv1 = d(f->cfg.gains.kv[1]);
    /* Reference from the q16 values the loop saw (input quantization is not the loop's). */
    const double qe1 = d(f->in.theta[0]) - d(f->traj.wp[0].theta[0]);
    const double qe3 = d(f->in.theta[1]) - d(f->traj.wp[0].theta[1]);
    assert_near(d(f->out.tau[0]), -kp0 * qe1 - kv0 * d(f->in.theta_dot[0]), TOL_TAU_NM);
    assert_near(d(f->out.tau[1]), -kp1 * qe3 - kv1 * d(f->in.theta_dot[1]), TOL_TAU_NM);
    assert_near(qe1, e1, LSB);
    assert_near(d(f->in.theta_dot[1]), w3, LSB);
    assert_near(d(f->out.ref.theta[0]), 0.0, TOL_REF_RAD);
    assert_near(d(f->out.ref.theta[1]), 1.2, TOL_REF_RAD);
    assert_int_equal(f->l.states_received, 1);
}

static double minjerk(double a, double b, double u)
{
    return a + (b - a) * u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

static void test_tracking_reference_runs_on_time_since_tracking_began(void **state)
{
    fixture_t *f = *state;
    for (int k = 0; k < 37; k++) {           /* 37 ms in IDLE must not advance the trajectory */
        tick_absent(f);
    }
    for (int k = 0; k <= 600; k++) {
        double u = k / 1000.0;
        double r1 = minjerk(0.0, 0.5, u), r3 = minjerk(1.2, 1.5, u);
        tick_state(f, r1, r3, 0.0, 0.0);
        assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
        assert_near(d(f->out.ref.theta[0]), r1, TOL_REF_RAD);
        assert_near(d(f->out.ref.theta[1]), r3, TOL_REF_RAD);
    }
}

static void test_trajectory_end_with_small_error_enters_at_goal_and_holds_eq29(void **state)
{
    fixture_t *f = *state;
    int k = 0;
    for (; k < 1000; k++) {                  /* perfect plant: state = reference (at rest) */
        double u = k / 1000.0;
        tick_state(f, minjerk(0.0, 0.5, u), minjerk(1.2, 1.5, u), 0.0, 0.0);
        assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    }
    tick_state(f, 0.5, 1.5, 0.0, 0.0);       /* t = 1 s: finished */
    assert_int_equal(f->out.mode, LOOP_MODE_AT_GOAL);
    /* Pushed off by 0.005 rad: still AT_GOAL, restoring torque -Kp e. */
    tick_state(f, 0.505, 1.495, 0.0, 0.0);
    assert_int_equal(f->out.mode, LOOP_MODE_AT_GOAL);
    assert_near(d(f->out.tau[0]), -d(f->cfg.gains.kp[0]) * (d(f->in.theta[0]) - 0.5), TOL_TAU_NM);
    assert_near(d(f->out.tau[1]), -d(f->cfg.gains.kp[1]) * (d(f->in.theta[1]) - 1.5), TOL_TAU_NM);
    assert_near(d(f->out.ref.theta[0]), 0.5, TOL_REF_RAD);
}

static void test_finished_trajectory_with_large_error_or_motion_stays_tracking(void **state)
{
    fixture_t *f = *state;
    for (int k = 0; k < 1000; k++) {
        double u = k / 1000.0;
        tick_state(f, minjerk(0.0, 0.5, u), minjerk(1.2, 1.5, u), 0.0, 0.0);
    }
    tick_state(f, 0.5 + 0.05, 1.5, 0.0, 0.0);   /* error 0.05 > goal_tol */
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    tick_state(f, 0.5, 1.5, 0.0, 0.5);          /* at the point but moving */
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    tick_state(f, 0.5, 1.5, 0.0, 0.0);
    assert_int_equal(f->out.mode, LOOP_MODE_AT_GOAL);
}

/* ---- watchdog ---------------------------------------------------------------- */

static void watchdog_case(fixture_t *f, int32_t period_us, int32_t timeout_us)
{
    f->cfg.period_us = period_us;
    f->cfg.state_timeout_us = timeout_us;
    assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    const int n = timeout_us / period_us;     /* ticks that may pass without a state */
    for (int k = 1; k <= n; k++) {
        tick_absent(f);
        if (f->out.mode != LOOP_MODE_TRACKING) {
            fail_msg("period %d us timeout %d us: stopped early at tick %d", period_us, timeout_us, k);
        }
    }
    tick_absent(f);
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
    assert_tau_zero(&f->out);
    assert_int_equal(f->l.safe_stops, 1);
}

static void test_watchdog_fires_on_the_first_tick_past_the_timeout(void **state)
{
    fixture_t *f = *state;
    watchdog_case(f, 1000, 20000);
    assert_string_equal(f->out.stop_detail, "no valid ARM_STATE for 21 ms (timeout 20 ms)");
    f->seq = 0;
    watchdog_case(f, 1000, 5000);
    assert_string_equal(f->out.stop_detail, "no valid ARM_STATE for 6 ms (timeout 5 ms)");
    f->seq = 0;
    watchdog_case(f, 500, 1500);
    assert_string_equal(f->out.stop_detail, "no valid ARM_STATE for 2 ms (timeout 1.5 ms)");
    f->seq = 0;
    watchdog_case(f, 1000, 1000);             /* timeout of one period: the second empty tick */
}

static void test_watchdog_counts_wait_ticks_but_they_do_not_move_the_trajectory(void **state)
{
    fixture_t *f = *state;
    loop_output_t ref_out;
    /* Reference run: states at ticks 0..10 without waits. */
    fixture_t g = *f;
    for (int k = 0; k <= 10; k++) {
        tick_state(&g, 0.0, 1.2, 0.0, 0.0);
    }
    ref_out = g.out;
    /* Same states with 5 wait ticks after each: identical reference and torque. */
    for (int k = 0; k <= 10; k++) {
        tick_state(f, 0.0, 1.2, 0.0, 0.0);
        q16_t tau0 = f->out.tau[0];
        for (int w = 0; w < 5; w++) {
            memset(&f->in, 0, sizeof f->in);
            f->in.wait_tick = 1;
            loop_step(&f->l, &f->in, &f->out);
            assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
            assert_int_equal(f->out.tau[0], tau0);      /* the previous torque is repeated */
        }
    }
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    tick_state(&g, 0.0, 1.2, 0.0, 0.0);
    ref_out = g.out;
    assert_memory_equal(&f->out.ref, &ref_out.ref, sizeof ref_out.ref);
    assert_memory_equal(f->out.tau, ref_out.tau, sizeof ref_out.tau);
    assert_int_equal(f->l.wait_ticks, 55);
    /* The watchdog counts wait ticks: 20 pass, the 21st stops. */
    for (int w = 0; w < 20; w++) {
        memset(&f->in, 0, sizeof f->in);
        f->in.wait_tick = 1;
        loop_step(&f->l, &f->in, &f->out);
        assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    }
    memset(&f->in, 0, sizeof f->in);
    f->in.wait_tick = 1;
    loop_step(&f->l, &f->in, &f->out);
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
    assert_tau_zero(&f->out);
}

/* ---- input validation -------------------------------------------------------- */

typedef struct {
    fix_err_t conv_err;
    int conv_field;
    double th1, th3, w1, w3;
    const char *detail;
} bad_state_t;

static const bad_state_t k_bad[] = {
    { FIX_ENAN, 1, 0.0, 1.2, 0.0, 0.0, "ARM_STATE theta[0] is NaN/Inf (seq 1)" },
    { FIX_ENAN, 4, 0.0, 1.2, 0.0, 0.0, "ARM_STATE theta_dot[1] is NaN/Inf (seq 1)" },
    { FIX_ERANGE, 7, 0.0, 1.2, 0.0, 0.0, "ARM_STATE wrench[2] is beyond the Q15.16 range (seq 1)" },
    { FIX_ENAN, 0, 0.0, 1.2, 0.0, 0.0, "ARM_STATE a field is NaN/Inf (seq 1)" },
    { FIX_OK, 0, 0.0, 3.0, 0.0, 0.0, "ARM_STATE theta[1] = 3.000 rad out of range [-2.900, 2.900]" },
    { FIX_OK, 0, -3.3, 1.2, 0.0, 0.0, "ARM_STATE theta[0] = -3.300 rad out of range [-3.242, 3.242]" },
    { FIX_OK, 0, 0.0, 1.2, -20.5, 0.0, "ARM_STATE theta_dot[0] = -20.500 rad/s beyond +-20.000" },
    { FIX_OK, 0, 0.0, 1.2, 0.0, 25.0, "ARM_STATE theta_dot[1] = 25.000 rad/s beyond +-20.000" },
};

static void test_invalid_state_stops_in_the_same_tick_with_zero_torque_and_the_reason(void **state)
{
    fixture_t *f = *state;
    for (size_t k = 0; k < sizeof k_bad / sizeof k_bad[0]; k++) {
        const bad_state_t *b = &k_bad[k];
        assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
        f->seq = 0;
        tick_state(f, 0.0, 1.2, 0.5, 0.5);     /* tracking, non-zero torque */
        assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
        memset(&f->in, 0, sizeof f->in);
        f->in.present = 1;
        f->in.seq = f->seq++;
        f->in.conv_err = b->conv_err;
        f->in.conv_field = b->conv_field;
        f->in.theta[0] = q(b->th1);
        f->in.theta[1] = q(b->th3);
        f->in.theta_dot[0] = q(b->w1);
        f->in.theta_dot[1] = q(b->w3);
        loop_step(&f->l, &f->in, &f->out);
        assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
        assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_INVALID);
        assert_tau_zero(&f->out);
        assert_string_equal(f->out.stop_detail, b->detail);
        assert_int_equal(f->l.states_rejected, 1);
        assert_int_equal(f->l.states_received, 1);
        /* The rejected state was not used: the held state is still the first one. */
        assert_int_equal(f->l.theta[1], q(1.2));
    }
}

static void test_invalid_first_state_stops_from_idle_without_tracking(void **state)
{
    fixture_t *f = *state;
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = 0;
    f->in.conv_err = FIX_ENAN;
    f->in.conv_field = 1;
    loop_step(&f->l, &f->in, &f->out);
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_INVALID);
    assert_tau_zero(&f->out);
    assert_int_equal(f->l.have_state, 0);
}

static void test_state_at_the_range_edge_is_accepted(void **state)
{
    fixture_t *f = *state;
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.theta[0] = f->cfg.theta_min[0];           /* limits themselves are valid ... */
    f->in.theta[1] = f->cfg.theta_max[1];
    f->in.theta_dot[0] = f->cfg.theta_dot_max;      /* ... and so is |theta_dot| == max */
    f->in.theta_dot[1] = -f->cfg.theta_dot_max;
    loop_step(&f->l, &f->in, &f->out);
    assert_int_equal(f->l.states_received, 1);
    assert_int_equal(f->l.states_rejected, 0);
    /* Accepted, then stopped because it is far from the first waypoint. */
    assert_int_equal(f->out.stop_reason, LOOP_STOP_TRACKING_ERROR);
}

static void test_duplicate_and_stale_seq_are_rejected_counted_and_do_not_feed_the_watchdog(void **state)
{
    fixture_t *f = *state;
    f->seq = 5;
    tick_state(f, 0.0, 1.2, 0.0, 0.0);       /* seq 5 accepted */
    assert_int_equal(f->l.last_seq, 5);
    for (int k = 1; k <= 20; k++) {
        memset(&f->in, 0, sizeof f->in);
        f->in.present = 1;
        f->in.seq = (k % 2) ? 5 : 3;          /* duplicate, stale, duplicate, ... */
        f->in.theta[0] = q(0.2);              /* different content: must not be used */
        f->in.theta[1] = q(1.2);
        loop_step(&f->l, &f->in, &f->out);
        assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
        assert_int_equal(f->l.theta[0], 0);
    }
    assert_int_equal(f->l.states_rejected, 20);
    assert_int_equal(f->l.states_received, 1);
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = 5;
    f->in.theta[1] = q(1.2);
    loop_step(&f->l, &f->in, &f->out);       /* 21 ms after the last accepted state */
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
    assert_int_equal(f->l.states_rejected, 21);
}


/* ---- transport faults (loop.c rules 1-3, 9; docs/faults.md) ----------------------- */

/* The watchdog bound of issue 9: a state at tick k, none after it -> SAFE_STOP at the first tick
 * whose controller time is past last + timeout, which is at most 2 ticks after last + timeout
 * (exactly 1 when the timeout is a whole number of periods), for every period and timeout. */
static void test_watchdog_stops_within_two_ticks_of_the_timeout_exactly(void **state)
{
    fixture_t *f = *state;
    static const int32_t periods[] = { 1000, 500, 250, 2000, 333 };
    for (size_t p = 0; p < sizeof periods / sizeof periods[0]; p++) {
        for (int32_t to = periods[p]; to <= 40 * periods[p]; to += periods[p] / 3 + 1) {
            f->cfg.period_us = periods[p];
            f->cfg.comp.period_us = periods[p];
            f->cfg.state_timeout_us = to;
            f->cfg.reflex_stop_us = 3 * periods[p];   /* at least two periods (config_ok) */
            assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
            f->seq = 0;
            for (int k = 0; k < 3; k++) {
                tick_state(f, 0.0, 1.2, 0.0, 0.0);
            }
            const int64_t last = f->l.last_state_t_us;
            int64_t stop_t = -1;
            for (int k = 0; k < 200 && stop_t < 0; k++) {
                const int64_t now = f->l.t_us;
                tick_absent(f);
                if (f->out.mode == LOOP_MODE_SAFE_STOP) {
                    stop_t = now;
                }
            }
            assert_true(stop_t >= 0);
            assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
            /* past the timeout, and the tick before was not */
            assert_true(stop_t - last > to);
            assert_true(stop_t - periods[p] - last <= to);
            const int64_t late = stop_t - last - to;          /* us after last + timeout */
            assert_true(late > 0 && late <= 2 * (int64_t)periods[p]);
            assert_int_equal(f->l.stop_latency_ticks, (late + periods[p] - 1) / periods[p]);
            assert_true(f->l.stop_latency_ticks <= 2);
            if (to % periods[p] == 0) {
                assert_int_equal(f->l.stop_latency_ticks, 1);
            }
        }
    }
}

static void state_in(fixture_t *f, int64_t seq, int64_t utime, double th1, double th3, double w1,
                     double w3)
{
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = seq;
    f->in.utime = utime;
    f->in.theta[0] = q(th1);
    f->in.theta[1] = q(th3);
    f->in.theta_dot[0] = q(w1);
    f->in.theta_dot[1] = q(w3);
    loop_step(&f->l, &f->in, &f->out);
}

static void test_duplicate_stale_and_out_of_time_states_are_counted_by_reason_and_never_used(void **state)
{
    fixture_t *f = *state;
    state_in(f, 10, 10000, 0.0, 1.2, 0.0, 0.0);
    state_in(f, 10, 10000, 0.1, 1.3, 1.0, 1.0);      /* duplicate */
    state_in(f, 9, 9000, 0.1, 1.3, 1.0, 1.0);        /* stale (reordered) */
    state_in(f, 2, 2000, 0.1, 1.3, 1.0, 1.0);        /* replayed */
    state_in(f, 11, 9500, 0.1, 1.3, 1.0, 1.0);       /* newer seq, older utime */
    assert_int_equal(f->l.rej_duplicate, 1);
    assert_int_equal(f->l.rej_stale, 2);
    assert_int_equal(f->l.rej_time, 1);
    assert_int_equal(f->l.states_rejected, 4);
    assert_int_equal(f->l.states_received, 1);
    assert_int_equal(f->l.last_seq, 10);
    assert_int_equal(f->l.theta[0], 0);              /* never acted on: the held state */
    assert_int_equal(f->l.theta_dot[0], 0);
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    state_in(f, 12, 12000, 0.0, 1.2, 0.0, 0.0);     /* fresh again: accepted */
    assert_int_equal(f->l.states_received, 2);
    assert_int_equal(f->l.last_seq, 12);
    /* equal utime with a newer seq is accepted (two samples in one clock tick) */
    state_in(f, 13, 12000, 0.0, 1.2, 0.0, 0.0);
    assert_int_equal(f->l.states_received, 3);
    assert_int_equal(f->l.rej_time, 1);
}

static void test_rejected_states_give_the_same_torque_as_absent_ones(void **state)
{
    fixture_t *f = *state;
    fixture_t g = *f;
    state_in(f, 0, 0, 0.0, 1.2, 0.0, 0.0);
    state_in(&g, 0, 0, 0.0, 1.2, 0.0, 0.0);
    for (int k = 1; k <= 15; k++) {
        state_in(f, k % 2 ? 0 : -1, 0, 0.3, 1.0, 2.0, -2.0);   /* duplicates and stale */
        tick_absent(&g);
        assert_int_equal(f->out.tau[0], g.out.tau[0]);
        assert_int_equal(f->out.tau[1], g.out.tau[1]);
        assert_int_equal(f->out.ref.theta[0], g.out.ref.theta[0]);
    }
}

static void test_frozen_theta_while_moving_stops_with_state_invalid(void **state)
{
    fixture_t *f = *state;
    /* moving: theta changes every state -> never frozen */
    double th = 0.0;
    int64_t seq = 0;
    for (int k = 0; k < 100; k++) {
        state_in(f, seq++, 0, th, 1.2, 0.2, 0.0);
        th += 0.2e-3;
    }
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    assert_int_equal(f->l.rej_frozen, 0);
    /* at rest with the same theta: not frozen (indistinguishable from rest) */
    for (int k = 0; k < 100; k++) {
        state_in(f, seq++, 0, th, 1.2, 0.0, 0.05);
    }
    assert_int_equal(f->l.rej_frozen, 0);
    /* stuck theta with |theta_dot| = frozen_rate: the 20th repeat stops */
    for (int k = 1; k <= 20; k++) {
        state_in(f, seq++, 0, th, 1.2, 0.0, 0.1);
        if (k < 20) {
            assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
        }
    }
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_INVALID);
    assert_string_equal(f->out.stop_detail, "ARM_STATE frozen: theta unchanged for 20 states while moving (seq 219)");
    assert_int_equal(f->l.rej_frozen, 1);
    assert_tau_zero(&f->out);                         /* the frozen rate is not braked on */
    state_in(f, seq++, 0, th, 1.2, 0.0, 0.1);
    assert_int_equal(f->l.rej_frozen, 2);
    assert_tau_zero(&f->out);
}

/* Rule 9: stop by timeout, then fresh in-sequence states: the recover_states-th one recovers, the
 * reference starts exactly at the measured theta (no jump) with zero velocity and then moves on
 * to the goal. */
static void test_recovery_after_timeout_takes_n_in_sequence_states_and_starts_at_the_measured_pose(void **state)
{
    fixture_t *f = *state;
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    for (int k = 1; k < 300; k++) {                   /* 0.3 s into the 1 s move */
        tick_state(f, d(f->out.ref.theta[0]), d(f->out.ref.theta[1]), 0.0, 0.0);
    }
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    for (int k = 0; k < 21; k++) {
        tick_absent(f);
    }
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
    f->seq += 500;                                    /* a gap: the first state counts 1 */
    const double m1 = 0.0, m3 = 1.2;                  /* measured, ~0.08 rad from the old reference */
    for (int k = 1; k < f->cfg.recover_states; k++) {
        tick_state(f, m1, m3, 0.0, 0.0);
        assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
        assert_int_equal(f->l.good_run, k);
    }
    tick_state(f, m1, m3, 0.0, 0.0);
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_NONE);
    assert_string_equal(f->out.stop_detail, "");
    assert_int_equal(f->l.recoveries, 1);
    assert_int_equal(f->out.brake, 0);
    assert_int_equal(f->out.ref.theta[0], q(m1));    /* exactly the measured pose */
    assert_int_equal(f->out.ref.theta[1], q(m3));
    assert_int_equal(f->out.ref.theta_dot[0], 0);
    assert_int_equal(f->out.ref.theta_dot[1], 0);
    /* the old reference was ~0.08 rad away: the jump a plain resume would have made */
    assert_true(d(f->l.ref_jump_avoided) > 0.05);
    /* then the rest of the move (0.7 s of it was left; the segment keeps its 1 s) to the goal */
    double prev0 = d(f->out.ref.theta[0]), max_step = 0.0;
    for (int k = 0; k < 1200; k++) {
        tick_state(f, d(f->out.ref.theta[0]), d(f->out.ref.theta[1]), 0.0, 0.0);
        const double st = fabs(d(f->out.ref.theta[0]) - prev0);
        max_step = st > max_step ? st : max_step;
        prev0 = d(f->out.ref.theta[0]);
    }
    assert_int_equal(f->out.mode, LOOP_MODE_AT_GOAL);
    assert_near(d(f->out.ref.theta[0]), 0.5, TOL_REF_RAD);
    assert_near(d(f->out.ref.theta[1]), 1.5, TOL_REF_RAD);
    /* min-jerk over 1 s from 0 to 0.5: peak rate 1.875 * 0.5 rad/s, per 1 ms tick */
    assert_true(max_step <= 1.875 * 0.5 * 1e-3 + TOL_REF_RAD);
}

static void test_recovery_count_restarts_on_a_rejected_state_and_after_an_invalid_stop(void **state)
{
    fixture_t *f = *state;
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = f->seq++;
    f->in.conv_err = FIX_ENAN;
    f->in.conv_field = 1;
    loop_step(&f->l, &f->in, &f->out);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_INVALID);
    for (int k = 0; k < 30; k++) {
        tick_state(f, 0.0, 1.2, 0.0, 0.0);
    }
    assert_int_equal(f->l.good_run, 30);
    state_in(f, f->seq - 1, 0, 0.0, 1.2, 0.0, 0.0);  /* a duplicate: restart */
    assert_int_equal(f->l.good_run, 0);
    for (int k = 0; k < 49; k++) {
        tick_state(f, 0.0, 1.2, 0.0, 0.0);
        assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    }
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    assert_int_equal(f->out.mode, LOOP_MODE_TRACKING);
    assert_int_equal(f->l.recoveries, 1);
    assert_int_equal(f->l.safe_stops, 1);
}

static void test_tracking_error_operator_and_recovery_off_stay_latched(void **state)
{
    fixture_t *f = *state;
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    tick_state(f, 0.5, 1.2, 0.0, 0.0);               /* 0.5 rad off: TRACKING_ERROR */
    assert_int_equal(f->out.stop_reason, LOOP_STOP_TRACKING_ERROR);
    for (int k = 0; k < 200; k++) {
        tick_state(f, 0.0, 1.2, 0.0, 0.0);
    }
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->l.recoveries, 0);
    assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    loop_request_stop(&f->l);
    for (int k = 0; k < 200; k++) {
        tick_state(f, 0.0, 1.2, 0.0, 0.0);
    }
    assert_int_equal(f->out.stop_reason, LOOP_STOP_OPERATOR);
    f->cfg.recover_states = 0;
    assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    for (int k = 0; k < 21; k++) {
        tick_absent(f);
    }
    for (int k = 0; k < 200; k++) {
        tick_state(f, 0.0, 1.2, 0.0, 0.0);
    }
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
    assert_int_equal(f->l.recoveries, 0);
}

static void test_init_rejects_negative_fault_settings(void **state)
{
    fixture_t *f = *state;
    loop_config_t c = f->cfg;
    c.recover_states = -1;
    assert_int_equal(loop_init(&f->l, &c, &f->traj), FIX_EDOMAIN);
    c = f->cfg;
    c.frozen_states = -1;
    assert_int_equal(loop_init(&f->l, &c, &f->traj), FIX_EDOMAIN);
    c = f->cfg;
    c.frozen_rate = 0;
    assert_int_equal(loop_init(&f->l, &c, &f->traj), FIX_EDOMAIN);
}

/* ---- SAFE_STOP ----------------------------------------------------------------- */

static void test_safe_stop_latches_when_good_states_resume_and_brakes_with_them(void **state)
{
    fixture_t *f = *state;
    /* recovery off (rule 9 has its own tests); the states below brake a 'moving' arm at a
     * constant theta, which the frozen-sensor rule would reject: off too */
    f->cfg.recover_states = 0;
    f->cfg.frozen_states = 0;
    assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    for (int k = 0; k < 21; k++) {
        tick_absent(f);
    }
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    for (int k = 0; k < 100; k++) {
        const double w1 = 0.5 - 0.01 * k, w3 = -1.0 + 0.02 * k;
        tick_state(f, 0.0, 1.2, w1, w3);
        assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
        assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
        assert_string_equal(f->out.stop_detail, "no valid ARM_STATE for 21 ms (timeout 20 ms)");
        assert_near(d(f->out.tau[0]), -d(f->cfg.gains.kv[0]) * d(f->in.theta_dot[0]), TOL_TAU_NM);
        assert_near(d(f->out.tau[1]), -d(f->cfg.gains.kv[1]) * d(f->in.theta_dot[1]), TOL_TAU_NM);
    }
    /* A later invalid state or operator stop does not change the first reason. */
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = f->seq++;
    f->in.conv_err = FIX_ENAN;
    loop_step(&f->l, &f->in, &f->out);
    loop_request_stop(&f->l);
    tick_absent(f);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_STATE_TIMEOUT);
    assert_int_equal(f->l.safe_stops, 1);
    assert_tau_zero(&f->out);
}

static void test_safe_stop_brake_is_clamped_and_drops_to_zero_when_state_goes_stale(void **state)
{
    fixture_t *f = *state;
    f->cfg.gains.tau_max[0] = q(5.0);
    f->cfg.gains.tau_max[1] = q(2.0);
    assert_int_equal(loop_init(&f->l, &f->cfg, &f->traj), FIX_OK);
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    assert_int_equal(f->out.brake, 0);        /* TRACKING: no drive brake request */
    loop_request_stop(&f->l);
    tick_state(f, 0.0, 1.2, 19.0, -19.0);    /* Kv w = 760, 285 N m: clamped */
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.brake, 1);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_OPERATOR);
    assert_string_equal(f->out.stop_detail, "stop requested by the operator");
    assert_int_equal(f->out.tau[0], -q(5.0));
    assert_int_equal(f->out.tau[1], q(2.0));
    uint32_t clamps = f->l.torque_clamps;
    assert_true(clamps >= 2);
    tick_absent(f);                           /* state one period old: still braking */
    assert_int_equal(f->out.tau[0], -q(5.0));
    tick_absent(f);                           /* two periods old: not fresh, tau = 0 */
    assert_tau_zero(&f->out);
    assert_int_equal(f->out.brake, 1);        /* the drive brake needs no state */
}

static void test_tracking_error_stops_in_the_same_tick_and_brakes(void **state)
{
    fixture_t *f = *state;
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    tick_state(f, 0.0, 1.2 - 0.36, 0.0, 0.8);  /* |e| = 0.36 > 0.35 */
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_TRACKING_ERROR);
    assert_string_equal(f->out.stop_detail, "tracking error theta[1] = 0.360 rad beyond +-0.350");
    assert_int_equal(f->out.tau[0], 0);
    assert_near(d(f->out.tau[1]), -d(f->cfg.gains.kv[1]) * d(f->in.theta_dot[1]), TOL_TAU_NM);
    assert_int_equal(f->l.states_received, 2);
}

static void test_start_far_from_the_first_waypoint_stops_on_the_first_state(void **state)
{
    fixture_t *f = *state;
    tick_state(f, 1.0, 1.2, 0.0, 0.0);
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_TRACKING_ERROR);
    assert_tau_zero(&f->out);                /* at rest: the brake is zero */
}

static void test_operator_stop_latches_from_idle(void **state)
{
    fixture_t *f = *state;
    loop_request_stop(&f->l);
    tick_state(f, 0.0, 1.2, 0.0, 0.0);
    assert_int_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(f->out.stop_reason, LOOP_STOP_OPERATOR);
    loop_request_stop(&f->l);
    assert_int_equal(f->l.safe_stops, 1);
}

/* ---- names -------------------------------------------------------------------- */

static void test_mode_and_stop_names_match_the_wire_constants(void **state)
{
    (void)state;
    assert_string_equal(loop_mode_name(LOOP_MODE_IDLE), "IDLE");
    assert_string_equal(loop_mode_name(LOOP_MODE_TRACKING), "TRACKING");
    assert_string_equal(loop_mode_name(LOOP_MODE_CONTACT), "CONTACT");
    assert_string_equal(loop_mode_name(LOOP_MODE_AT_GOAL), "AT_GOAL");
    assert_string_equal(loop_mode_name(LOOP_MODE_NO_PATH), "NO_PATH");
    assert_string_equal(loop_mode_name(LOOP_MODE_SAFE_STOP), "SAFE_STOP");
    assert_string_equal(loop_mode_name((loop_mode_t)42), "UNKNOWN");
    assert_string_equal(loop_stop_name(LOOP_STOP_STATE_TIMEOUT), "STATE_TIMEOUT");
    assert_string_equal(loop_stop_name(LOOP_STOP_STATE_INVALID), "STATE_INVALID");
    assert_string_equal(loop_stop_name(LOOP_STOP_TRACKING_ERROR), "TRACKING_ERROR");
    assert_string_equal(loop_stop_name(LOOP_STOP_OPERATOR), "OPERATOR");
    assert_int_equal(LOOP_MODE_SAFE_STOP, 5);
    assert_int_equal(LOOP_STOP_OPERATOR, 5);
}

/* ---- garbage in, bounded torque out ------------------------------------------------- */

static uint32_t xorshift32(uint32_t *s)
{
    uint32_t x = *s;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *s = x;
    return x;
}

static q16_t rnd_q16(uint32_t *s)
{
    switch (xorshift32(s) % 4u) {
    case 0:  return (q16_t)xorshift32(s);                                  /* anything */
    case 1:  return (q16_t)((int32_t)(xorshift32(s) % 400000u) - 200000);  /* about +-3 */
    case 2:  return (q16_t)((int32_t)(xorshift32(s) % 2000u) - 1000);      /* near 0 */
    default: return (xorshift32(s) & 1u) ? Q16_MAX : Q16_MIN;
    }
}

static void test_torque_within_limits_under_random_garbage_input(void **state)
{
    fixture_t *f = *state;
    uint32_t seed = 0x1234567u;
    for (int run = 0; run < 300; run++) {
        loop_config_t c = f->cfg;
        c.gains.tau_max[0] = (q16_t)(1 + xorshift32(&seed) % (uint32_t)Q16_INT(200));
        c.gains.tau_max[1] = (q16_t)(1 + xorshift32(&seed) % (uint32_t)Q16_INT(200));
        c.gains.kp[0] = (q16_t)(xorshift32(&seed) % (uint32_t)Q16_INT(10000));
        c.gains.kv[1] = (q16_t)(xorshift32(&seed) % (uint32_t)Q16_INT(1000));
        c.track_err_max = (q16_t)(1 + xorshift32(&seed) % (uint32_t)Q16_INT(3));
        assert_int_equal(loop_init(&f->l, &c, &f->traj), FIX_OK);
        int64_t seq = 0;
        int had_state = 0;
        for (int k = 0; k < 400; k++) {
            loop_input_t in;
            memset(&in, 0, sizeof in);
            uint32_t r = xorshift32(&seed);
            in.present = (r & 3u) != 0u;
            in.wait_tick = !in.present && (r & 4u);
            seq += (int64_t)((r >> 3) % 3u) - ((r & 0x100u) ? 1 : 0);
            in.seq = seq;
            in.conv_err = (r & 0x600u) == 0x600u ? (fix_err_t)(1 + (r >> 11) % 6u) : FIX_OK;
            in.conv_field = (int)((r >> 14) % 13u) - 1;
            int sane = (r & 0x18000u) != 0u;  /* 3 in 4: near the reference */
            for (int i = 0; i < ARM_DOF; i++) {
                in.theta[i] = sane ? q(i ? 1.2 : 0.0) + (q16_t)((int32_t)(xorshift32(&seed) % 20000u) - 10000)
                                   : rnd_q16(&seed);
                in.theta_dot[i] = sane ? (q16_t)((int32_t)(xorshift32(&seed) % 200000u) - 100000)
                                       : rnd_q16(&seed);
            }
            for (int i = 0; i < 6; i++) {
                in.wrench[i] = rnd_q16(&seed);
            }
            if ((r >> 20) % 997u == 0u) {
                loop_request_stop(&f->l);
            }
            int64_t rejected = f->l.states_rejected;
            loop_step(&f->l, &in, &f->out);
            int bad_now = f->l.states_rejected > rejected && f->l.last_input_bad;
            had_state |= f->l.have_state;
            for (int i = 0; i < ARM_DOF; i++) {
                if (f->out.tau[i] > c.gains.tau_max[i] || f->out.tau[i] < -c.gains.tau_max[i]) {
                    fail_msg("run %d tick %d: tau[%d] = %d beyond %d", run, k, i, f->out.tau[i],
                             c.gains.tau_max[i]);
                }
                if (!had_state || bad_now) {
                    assert_int_equal(f->out.tau[i], 0);
                }
            }
            assert_true(f->out.mode <= LOOP_MODE_SAFE_STOP);
            assert_non_null(f->out.stop_detail);
            assert_true(memchr(f->l.detail, '\0', sizeof f->l.detail) != NULL);
            assert_true((f->out.mode == LOOP_MODE_SAFE_STOP) == (f->out.stop_reason != LOOP_STOP_NONE));
            assert_true(f->l.safe_stops <= 1);
        }
    }
}

/* ---- closed loop against a double model of the arm ---------------------------------- */

typedef struct {
    double l1, m1, m2, lc1, lc2, i1, i2;
} plant_t;

static void plant_accel(const plant_t *p, const double th[2], const double w[2], const double tau[2],
                        double acc[2])
{
    const double c3 = cos(th[1]), s3 = sin(th[1]);
    const double m11 = p->i1 + p->i2 + p->m1 * p->lc1 * p->lc1 +
                       p->m2 * (p->l1 * p->l1 + p->lc2 * p->lc2 + 2.0 * p->l1 * p->lc2 * c3);
    const double m12 = p->i2 + p->m2 * (p->lc2 * p->lc2 + p->l1 * p->lc2 * c3);
    const double m22 = p->i2 + p->m2 * p->lc2 * p->lc2;
    const double h = p->m2 * p->l1 * p->lc2 * s3;
    const double c1 = -h * (2.0 * w[0] * w[1] + w[1] * w[1]), cc3 = h * w[0] * w[0];
    const double r1 = tau[0] - c1, r3 = tau[1] - cc3;
    const double det = m11 * m22 - m12 * m12;
    acc[0] = (m22 * r1 - m12 * r3) / det;
    acc[1] = (-m12 * r1 + m11 * r3) / det;
}

static void test_closed_loop_tracks_the_trajectory_and_reaches_at_goal(void **state)
{
    fixture_t *f = *state;
    plant_t p = { d(f->cfg.arm.l1), d(f->cfg.arm.m1), d(f->cfg.arm.m2), d(f->cfg.arm.lc1),
                  d(f->cfg.arm.lc2), d(f->cfg.arm.i1), d(f->cfg.arm.i2) };
    double th[2] = { 0.0, 1.2 }, w[2] = { 0.0, 0.0 };
    double worst = 0.0;
    int at_goal_tick = -1;
    for (int k = 0; k < 2000; k++) {
        tick_state(f, th[0], th[1], w[0], w[1]);
        assert_int_not_equal(f->out.mode, LOOP_MODE_SAFE_STOP);
        if (f->out.mode == LOOP_MODE_AT_GOAL && at_goal_tick < 0) {
            at_goal_tick = k;
        }
        for (int i = 0; i < 2; i++) {
            double e = fabs(d(f->l.track_err[i]));
            worst = e > worst ? e : worst;
        }
        const double tau[2] = { d(f->out.tau[0]), d(f->out.tau[1]) };
        for (int s = 0; s < 10; s++) {        /* 10 kHz semi-implicit Euler, torque held */
            double acc[2];
            plant_accel(&p, th, w, tau, acc);
            for (int i = 0; i < 2; i++) {
                w[i] += 1e-4 * acc[i];
                th[i] += 1e-4 * w[i];
            }
        }
    }
    if (worst > TOL_CLOSED_RAD) {
        fail_msg("worst tracking error %.5f rad > %.3f", worst, TOL_CLOSED_RAD);
    }
    assert_true(at_goal_tick >= 1000 && at_goal_tick < 1500);
    assert_int_equal(f->out.mode, LOOP_MODE_AT_GOAL);
    assert_near(th[0], 0.5, d(f->cfg.goal_tol));
    assert_near(th[1], 1.5, d(f->cfg.goal_tol));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_config_default_values_match_the_contract, setup),
        cmocka_unit_test(test_config_default_defines_every_byte),
        cmocka_unit_test_setup(test_init_rejects_bad_config_and_leaves_the_loop_unaltered, setup),
        cmocka_unit_test_setup(test_init_clears_state_and_starts_idle, setup),
        cmocka_unit_test_setup(test_idle_before_first_state_gives_zero_torque_and_no_watchdog, setup),
        cmocka_unit_test_setup(test_first_valid_state_enters_tracking_with_eq29_in_the_same_tick, setup),
        cmocka_unit_test_setup(test_tracking_reference_runs_on_time_since_tracking_began, setup),
        cmocka_unit_test_setup(test_trajectory_end_with_small_error_enters_at_goal_and_holds_eq29, setup),
        cmocka_unit_test_setup(test_finished_trajectory_with_large_error_or_motion_stays_tracking, setup),
        cmocka_unit_test_setup(test_watchdog_fires_on_the_first_tick_past_the_timeout, setup),
        cmocka_unit_test_setup(test_watchdog_counts_wait_ticks_but_they_do_not_move_the_trajectory, setup),
        cmocka_unit_test_setup(test_invalid_state_stops_in_the_same_tick_with_zero_torque_and_the_reason, setup),
        cmocka_unit_test_setup(test_invalid_first_state_stops_from_idle_without_tracking, setup),
        cmocka_unit_test_setup(test_state_at_the_range_edge_is_accepted, setup),
        cmocka_unit_test_setup(test_duplicate_and_stale_seq_are_rejected_counted_and_do_not_feed_the_watchdog, setup),
        cmocka_unit_test_setup(test_watchdog_stops_within_two_ticks_of_the_timeout_exactly, setup),
        cmocka_unit_test_setup(test_duplicate_stale_and_out_of_time_states_are_counted_by_reason_and_never_used, setup),
        cmocka_unit_test_setup(test_rejected_states_give_the_same_torque_as_absent_ones, setup),
        cmocka_unit_test_setup(test_frozen_theta_while_moving_stops_with_state_invalid, setup),
        cmocka_unit_test_setup(test_recovery_after_timeout_takes_n_in_sequence_states_and_starts_at_the_measured_pose, setup),
        cmocka_unit_test_setup(test_recovery_count_restarts_on_a_rejected_state_and_after_an_invalid_stop, setup),
        cmocka_unit_test_setup(test_tracking_error_operator_and_recovery_off_stay_latched, setup),
        cmocka_unit_test_setup(test_init_rejects_negative_fault_settings, setup),
        cmocka_unit_test_setup(test_safe_stop_latches_when_good_states_resume_and_brakes_with_them, setup),
        cmocka_unit_test_setup(test_safe_stop_brake_is_clamped_and_drops_to_zero_when_state_goes_stale, setup),
        cmocka_unit_test_setup(test_tracking_error_stops_in_the_same_tick_and_brakes, setup),
        cmocka_unit_test_setup(test_start_far_from_the_first_waypoint_stops_on_the_first_state, setup),
        cmocka_unit_test_setup(test_operator_stop_latches_from_idle, setup),
        cmocka_unit_test_setup(test_mode_and_stop_names_match_the_wire_constants, setup),
        cmocka_unit_test_setup(test_torque_within_limits_under_random_garbage_input, setup),
        cmocka_unit_test_setup(test_closed_loop_tracks_the_trajectory_and_reaches_at_goal, setup),
    };
    return cmocka_run_group_tests_name("loop", tests, NULL, NULL);
}
