/*
 * test_loop_limits.c - the limits property of the whole tick (issue 9 section 3):
 * loop_step() over LIMITS_TICKS random inputs, in random configurations within the
 * ranges loop_init accepts, in all three modes (joint trajectory, Cartesian path with
 * the compliance compensator, harmonic field on a small grid). Every output is checked:
 * - |tau[i]| <= tau_max[i] (q16 is always finite: the check is the range);
 * - outside SAFE_STOP the reference theta_d lies inside [theta_min, theta_max];
 * - SAFE_STOP latches (except a STATE_TIMEOUT / STATE_INVALID stop that loop.c rule 9
 *   recovered, counted), has a stop reason, and requests the drive brake (brake = 1 exactly
 *   in SAFE_STOP);
 * - no counter explosion: torque_clamps grows by at most LIMITS_CLAMPS_PER_TICK and the
 *   saturation counter by at most LIMITS_SAT_PER_TICK per tick.
 * Inputs: valid states, states at and beyond the accepted range, states through the
 * HAL's q16_from_f64_bits() path with random binary64 encodings (NaN, +-Inf, huge,
 * subnormal, +-0, ordinary), stale/duplicate/jumping seq, absent and lockstep wait
 * ticks, operator stops. Deterministic: a fixed xorshift seed.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include <cmocka.h>

#include "unit_util.h"

#include "loop/loop.h"

#define LIMITS_TICKS 1000000        /* whole ticks in total, the 10^6 */
#define LIMITS_EPISODE_TICKS 2000   /* ticks per configuration (then a new random one) */
#define LIMITS_FIELD_EVERY 25       /* every 25th episode in field mode (its init relaxes) */
#define LIMITS_CLAMPS_PER_TICK 4u   /* eq. (29)'s own clamp count (2) + the output clamp (2) */
#define LIMITS_SAT_PER_TICK 256u    /* saturating ops per tick: a few dozen at most in practice */

static harmonic_t g_field;
static loop_t g_loop;

static double urand(rng_t *r) { return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0); }
static double uniform(rng_t *r, double a, double b) { return a + (b - a) * urand(r); }
static q16_t qrand(rng_t *r, q16_t a, q16_t b)
{
    return (q16_t)(a + (int64_t)(rng_next(r) % (uint64_t)((int64_t)b - a + 1)));
}

/* A binary64 encoding, raw bits: special values and random ones. */
static uint64_t random_bits(rng_t *r, double typical)
{
    double v;
    switch (rng_next(r) % 10u) {
    case 0: return 0x7FF8000000000000ull | (rng_next(r) & 0xFFFFFFFFFFFFull);   /* NaN */
    case 1: return (rng_next(r) & 1u ? 0xFFF0000000000000ull : 0x7FF0000000000000ull); /* Inf */
    case 2: return rng_next(r);                                   /* anything */
    case 3: return rng_next(r) & 0x800FFFFFFFFFFFFFull;           /* +-0, subnormal */
    case 4: v = (rng_next(r) & 1u ? -1.0 : 1.0) * ldexp(1.0, 14 + (int)(rng_next(r) % 8u)); break;
    default: v = uniform(r, -typical, typical); break;
    }
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

/* The HAL's conversion (hal_state_to_input): the first failing field sets conv_err. */
static void convert(rng_t *r, loop_input_t *in, const double typical[12])
{
    q16_t *dst[12] = { &in->theta[0], &in->theta[1], &in->theta_dot[0], &in->theta_dot[1],
                       &in->wrench[0], &in->wrench[1], &in->wrench[2], &in->wrench[3],
                       &in->wrench[4], &in->wrench[5], &in->tau_ext[0], &in->tau_ext[1] };
    in->conv_err = FIX_OK;
    in->conv_field = 0;
    for (int k = 0; k < 12; k++) {
        q16_t v = 0;
        fix_err_t e = q16_from_f64_bits(random_bits(r, typical[k]), &v);
        if (e != FIX_OK && in->conv_err == FIX_OK) {
            in->conv_err = e;
            in->conv_field = k + 1;
        }
        *dst[k] = v;
    }
}

static void random_gains(rng_t *r, loop_config_t *c)
{
    for (int i = 0; i < ARM_DOF; i++) {
        c->gains.kp[i] = q(uniform(r, 0.0, 2000.0));
        c->gains.kv[i] = q(uniform(r, 0.0, 200.0));
        c->gains.tau_max[i] = qrand(r, 1, Q16_INT(500));
    }
    c->theta_dot_max = q(uniform(r, 0.5, 100.0));
    c->track_err_max = q(uniform(r, 0.01, 2.0));
    c->goal_tol = q(uniform(r, 0.001, 0.1));
    c->goal_rate_tol = q(uniform(r, 0.001, 0.5));
    c->state_timeout_us = c->period_us * (int32_t)(1 + rng_next(r) % 40u);
}

/* A random joint trajectory inside the accepted ranges. */
static int init_joint(rng_t *r, loop_config_t *c)
{
    traj_waypoint_t wp[4];
    traj_t t;
    memset(wp, 0, sizeof wp);
    const int n = 1 + (int)(rng_next(r) % 4u);
    for (int k = 0; k < n; k++) {
        for (int i = 0; i < ARM_DOF; i++) {
            wp[k].theta[i] = qrand(r, c->theta_min[i], c->theta_max[i]);
        }
        wp[k].duration = q(uniform(r, 0.05, 3.0));
    }
    if (traj_init(&t, wp, n) != FIX_OK) {
        return 0;
    }
    return loop_init(&g_loop, c, &t) == FIX_OK;
}

/* The wall path of the scenarios with random push and H0 (loop_init may refuse it). */
static int init_path(rng_t *r, loop_config_t *c)
{
    traj_waypoint_t wp[2];
    memset(wp, 0, sizeof wp);
    const double x0 = uniform(r, 0.3, 0.6), y = uniform(r, 0.3, 0.6);
    wp[0].theta[0] = q(x0);
    wp[0].theta[1] = q(y);
    wp[0].duration = Q16_ONE;
    wp[1].theta[0] = q(x0 + uniform(r, -0.1, 0.1));
    wp[1].theta[1] = q(y + uniform(r, -0.1, 0.1));
    wp[1].duration = q(uniform(r, 0.2, 2.0));
    if (traj_init(&c->path, wp, 2) != FIX_OK) {
        return 0;
    }
    c->path_mode = 1;
    c->elbow = (rng_next(r) & 1u) ? 1 : -1;
    c->comp.period_us = c->period_us;
    c->comp.h0_um_per_n = q(uniform(r, 0.0, 3000.0));
    return loop_init(&g_loop, c, NULL) == FIX_OK;
}

static int init_field(rng_t *r, loop_config_t *c)
{
    c->field_mode = 1;
    c->field = &g_field;
    c->nav.rows = c->nav.cols = 16;
    c->nav.goal[0][0] = q(uniform(r, -2.5, 2.5));
    c->nav.goal[0][1] = q(uniform(r, 0.5, 2.5));
    c->nav.tick_budget = 64;
    c->field_start[0] = q(uniform(r, -2.5, 2.5));
    c->field_start[1] = q(uniform(r, 0.5, 2.5));
    return loop_init(&g_loop, c, NULL) == FIX_OK;
}

/* One tick's input. With probability fault_ppm / 10^6 a fault: absent (half of them
 * lockstep wait ticks), stale/duplicate/jumping seq, the HAL path with random binary64
 * encodings, extremes (the q16 range, the range edges), a random state anywhere in the
 * accepted range. Otherwise the state an arm following the last reference would report
 * (ref +- a few mrad, clipped to the accepted range), so the loop keeps controlling. */
static void random_input(rng_t *r, const loop_config_t *c, uint32_t fault_ppm, const arm_ref_t *ref,
                         int64_t *seq, loop_input_t *in)
{
    static const double typical[12] = { 4, 4, 30, 30, 500, 500, 500, 50, 50, 50, 100, 100 };
    memset(in, 0, sizeof *in);
    const int fault = (uint32_t)(rng_next(r) % 1000000u) < fault_ppm;
    const unsigned kind = fault ? (unsigned)(rng_next(r) % 5u) : 5u;
    if (kind == 0) {
        in->wait_tick = (int)(rng_next(r) & 1u);
        return;
    }
    in->present = 1;
    if (kind == 1) {
        in->seq = (rng_next(r) & 1u) ? *seq - (int64_t)(rng_next(r) % 3u)      /* stale, duplicate */
                                     : (*seq = *seq + (int64_t)(rng_next(r) >> 20)); /* a jump */
    } else {
        in->seq = ++*seq;
    }
    in->utime = *seq * c->period_us;
    if (kind == 2) {
        convert(r, in, typical);
        return;
    }
    in->conv_err = FIX_OK;
    for (int i = 0; i < ARM_DOF; i++) {
        if (kind == 3) {
            const q16_t ext[5] = { Q16_MIN, Q16_MAX, c->theta_min[i], c->theta_max[i], 0 };
            in->theta[i] = ext[rng_next(r) % 5u];
            in->theta_dot[i] = ext[rng_next(r) % 5u];
        } else if (kind == 4) {
            in->theta[i] = qrand(r, c->theta_min[i], c->theta_max[i]);
            in->theta_dot[i] = qrand(r, -c->theta_dot_max, c->theta_dot_max);
        } else {
            int64_t th = (int64_t)ref->theta[i] + qrand(r, -Q16_RATIO(5, 1000), Q16_RATIO(5, 1000));
            th = th < c->theta_min[i] ? c->theta_min[i] : (th > c->theta_max[i] ? c->theta_max[i] : th);
            int64_t w = (int64_t)ref->theta_dot[i] + qrand(r, -Q16_RATIO(5, 100), Q16_RATIO(5, 100));
            w = w < -c->theta_dot_max ? -c->theta_dot_max : (w > c->theta_dot_max ? c->theta_dot_max : w);
            in->theta[i] = (q16_t)th;
            in->theta_dot[i] = (q16_t)w;
        }
        in->tau_ext[i] = kind == 3 ? ((rng_next(r) & 1u) ? Q16_MAX : Q16_MIN)
                                   : qrand(r, -Q16_INT(20), Q16_INT(20));
    }
    for (int k = 0; k < 6; k++) {
        in->wrench[k] = kind == 3 ? ((rng_next(r) & 1u) ? Q16_MAX : Q16_MIN)
                                  : qrand(r, -Q16_INT(200), Q16_INT(200));
    }
}

static void whole_tick_keeps_its_limits_for_random_inputs(void **state)
{
    (void)state;
    rng_t r = { 0x9E3779B97F4A7C15ull };
    int64_t ticks = 0, running_ticks = 0, episodes = 0, per_mode[3] = { 0, 0, 0 }, stops = 0, refused = 0,
            recoveries = 0;
    uint32_t max_clamps = 0, max_sat = 0;
    const clock_t t0 = clock();
    while (ticks < LIMITS_TICKS) {
        loop_config_t c;
        loop_config_default(&c);
        c.period_us = (int32_t)(250 * (1 + rng_next(&r) % 8u));
        random_gains(&r, &c);
        int mode = (episodes % LIMITS_FIELD_EVERY == LIMITS_FIELD_EVERY - 1) ? 2
                                                                             : (int)(rng_next(&r) % 2u);
        episodes++;
        int ok = mode == 0 ? init_joint(&r, &c) : mode == 1 ? init_path(&r, &c) : init_field(&r, &c);
        if (!ok) {
            refused++;
            continue;
        }
        per_mode[mode]++;
        static const uint32_t fault_ppm[5] = { 0, 500, 5000, 50000, 300000 };
        const uint32_t ppm = fault_ppm[rng_next(&r) % 5u];
        arm_ref_t ref = g_loop.ref;
        int64_t seq = -1;
        int stopped = 0;
        const int stop_at = (rng_next(&r) % 10u == 0u) ? (int)(rng_next(&r) % LIMITS_EPISODE_TICKS) : -1;
        for (int k = 0; k < LIMITS_EPISODE_TICKS && ticks < LIMITS_TICKS; k++, ticks++) {
            loop_input_t in;
            loop_output_t out;
            random_input(&r, &c, ppm, &ref, &seq, &in);
            if (k == stop_at) {
                loop_request_stop(&g_loop);
            }
            const uint32_t clamps0 = g_loop.torque_clamps, sat0 = g_loop.sat.count;
            const loop_stop_t reason0 = g_loop.stop_reason;
            const int32_t rec0 = g_loop.recoveries;
            loop_step(&g_loop, &in, &out);
            ref = out.ref;
            running_ticks += out.mode != LOOP_MODE_SAFE_STOP;
            for (int i = 0; i < ARM_DOF; i++) {
                if (out.tau[i] > c.gains.tau_max[i] || out.tau[i] < -c.gains.tau_max[i]) {
                    fail_msg("tick %lld mode %d: tau[%d] = %d LSB beyond +-%d", (long long)ticks,
                             mode, i, out.tau[i], c.gains.tau_max[i]);
                }
                if (out.mode != LOOP_MODE_SAFE_STOP &&
                    (out.ref.theta[i] < c.theta_min[i] || out.ref.theta[i] > c.theta_max[i])) {
                    fail_msg("tick %lld mode %d (%s): theta_d[%d] = %.4f rad outside [%.4f, %.4f]",
                             (long long)ticks, mode, loop_mode_name(out.mode), i, d(out.ref.theta[i]),
                             d(c.theta_min[i]), d(c.theta_max[i]));
                }
            }
            /* a stop latches, except a transport stop that rule 9 ended (counted, in sequence) */
            const int recovered = g_loop.recoveries == rec0 + 1 &&
                                  (reason0 == LOOP_STOP_STATE_TIMEOUT || reason0 == LOOP_STOP_STATE_INVALID);
            if (stopped && out.mode != LOOP_MODE_SAFE_STOP && !recovered) {
                fail_msg("tick %lld: SAFE_STOP did not latch (mode %s)", (long long)ticks,
                         loop_mode_name(out.mode));
            }
            if (recovered) {
                stopped = 0;
                recoveries++;
            }
            if ((out.mode == LOOP_MODE_SAFE_STOP) != (out.brake == 1) || (out.brake & ~1) != 0) {
                fail_msg("tick %lld: brake %d in mode %s", (long long)ticks, out.brake,
                         loop_mode_name(out.mode));
            }
            if (out.mode == LOOP_MODE_SAFE_STOP) {
                assert_true(out.stop_reason != LOOP_STOP_NONE);
                if (!stopped) {
                    stops++;
                }
                stopped = 1;
            }
            const uint32_t dc = g_loop.torque_clamps - clamps0, ds = g_loop.sat.count - sat0;
            max_clamps = dc > max_clamps ? dc : max_clamps;
            max_sat = ds > max_sat ? ds : max_sat;
            if (dc > LIMITS_CLAMPS_PER_TICK || ds > LIMITS_SAT_PER_TICK) {
                fail_msg("tick %lld mode %d: %u clamps, %u saturations in one tick", (long long)ticks,
                         mode, dc, ds);
            }
        }
    }
    const double s = (double)(clock() - t0) / CLOCKS_PER_SEC;
    print_message("limits: %lld ticks in %.2f s CPU, %lld configurations (joint %lld, path %lld, "
                  "field %lld; %lld refused by loop_init), %lld ticks outside SAFE_STOP, %lld safe stops (%lld recovered), at most %u "
                  "clamps and %u saturations in one tick\n",
                  (long long)ticks, s, (long long)(per_mode[0] + per_mode[1] + per_mode[2]),
                  (long long)per_mode[0], (long long)per_mode[1], (long long)per_mode[2],
                  (long long)refused, (long long)running_ticks, (long long)stops, (long long)recoveries,
                  max_clamps, max_sat);
    assert_true(ticks >= LIMITS_TICKS);
    assert_true(per_mode[0] > 0 && per_mode[1] > 0 && per_mode[2] > 0);
    assert_true(running_ticks > LIMITS_TICKS / 4);   /* the control paths were exercised */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(whole_tick_keeps_its_limits_for_random_inputs),
    };
    return cmocka_run_group_tests_name("loop_limits", tests, NULL, NULL);
}
