/*
 * test_compliance.c - admittance/compliance.c: H = H0/(Ts+1) on the wall-normal
 * force (Kazerooni et al. 1990, eq. 40), e = r - H(f), contact hysteresis.
 *
 * The filter is checked against the continuous step response
 * F (1 - exp(-t/T)) at the sample instants (exact for a zero-order-hold input)
 * and against a binary64 run of the same recursion for a random force.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "unit_util.h"

#include "admittance/compliance.h"

static comp_config_t cfg_with(double h0, double nx, double ny)
{
    comp_config_t c;
    comp_config_default(&c);
    c.h0_um_per_n = q(h0 * 1e6);
    c.normal[0] = q(nx);
    c.normal[1] = q(ny);
    return c;
}

/* A 10 N step pushing on a wall with normal -x (wrench +10 N in... the wall pushes
 * back along +normal): g follows 10 (1 - exp(-kP/T)) within 2e-6 N (Q24 state, Q30
 * coefficient, rounding dead band 1.5e-6 N) and delta = H0 g within 1 LSB. */
static void step_response_matches_the_continuous_filter(void **state)
{
    (void)state;
    comp_t c;
    comp_config_t k = cfg_with(0.0005, -1.0, 0.0);
    assert_int_equal(comp_init(&c, &k), FIX_OK);
    fix_sat_t sat = {0};
    const q16_t w[2] = { q(-10.0), 0 };      /* env on arm: -x, i.e. along +normal: f_n = +10 N */
    double worst = 0.0;
    for (int tick = 0; tick <= 1000; tick++) {
        const double t = tick * 1e-3;
        const double ref = 10.0 * (1.0 - exp(-t / 0.05));
        const double g = (double)c.g / 16777216.0;
        if (fabs(g - ref) > worst) {
            worst = fabs(g - ref);
        }
        assert_near(g, ref, 2e-6);
        q16_t off[2];
        comp_step(&c, w, off, &sat);
        /* delta of this tick = H0 * g before the update; offset along +normal = -x */
        assert_near(d(c.delta), 0.0005 * g, 1.0 * LSB);
        assert_near(d(off[0]), -d(c.delta), 1.0 * LSB);
        assert_int_equal(off[1], 0);
        assert_near(d(c.f_n), 10.0, 0.5 * LSB);
    }
    print_message("step response: worst |g - F(1 - exp(-t/T))| = %.3g N over 1 s\n", worst);
    assert_int_equal(sat.count, 0);
    assert_near(d(comp_filtered_force(&c)), 10.0, 1e-3);
}

/* Random force against the same recursion in binary64 (a = exp(-P/T) exactly):
 * the fixed-point filter stays within 1e-5 N of it over 5000 ticks (f_n is rounded to
 * 0.5 LSB = 7.6e-6 N each tick, the filter averages it; plus the 1.5e-6 N dead band). */
static void random_force_tracks_a_double_reference(void **state)
{
    (void)state;
    comp_t c;
    comp_config_t k = cfg_with(0.0003, 0.6, 0.8);
    k.t_us = 20000;
    assert_int_equal(comp_init(&c, &k), FIX_OK);
    rng_t r = { 0x1234567ull };
    const double a = exp(-1e-3 / 0.02);
    double g = 0.0;
    fix_sat_t sat = {0};
    for (int tick = 0; tick < 5000; tick++) {
        const double fx = ((double)(rng_next(&r) >> 11) / 9007199254740992.0 - 0.5) * 200.0;
        const double fy = ((double)(rng_next(&r) >> 11) / 9007199254740992.0 - 0.5) * 200.0;
        const q16_t w[2] = { q(fx), q(fy) };
        q16_t off[2];
        comp_step(&c, w, off, &sat);
        const double fn = d(k.normal[0]) * d(w[0]) + d(k.normal[1]) * d(w[1]);  /* q16 normal */
        g = a * g + (1.0 - a) * fn;
        assert_near((double)c.g / 16777216.0, g, 1e-5);
    }
    assert_int_equal(sat.count, 0);
}

/* H0 = 0: the compensator never moves the command, whatever the force. */
static void zero_h0_gives_zero_offset(void **state)
{
    (void)state;
    comp_t c;
    comp_config_t k = cfg_with(0.0, -1.0, 0.0);
    assert_int_equal(comp_init(&c, &k), FIX_OK);
    const q16_t w[2] = { q(-500.0), q(30.0) };
    for (int i = 0; i < 300; i++) {
        q16_t off[2] = { 1, 1 };
        comp_step(&c, w, off, NULL);
        assert_int_equal(off[0], 0);
        assert_int_equal(off[1], 0);
    }
}

/* |H(f)| is clamped to delta_max and each clamped tick counted. */
static void displacement_clamps_at_delta_max_and_counts(void **state)
{
    (void)state;
    comp_t c;
    comp_config_t k = cfg_with(0.0015, -1.0, 0.0);
    k.delta_max = q(0.01);
    assert_int_equal(comp_init(&c, &k), FIX_OK);
    const q16_t w[2] = { q(-100.0), 0 };     /* 0.15 m at DC, far beyond 0.01 */
    q16_t off[2];
    for (int i = 0; i < 1000; i++) {
        comp_step(&c, w, off, NULL);
    }
    assert_int_equal(c.delta, q(0.01));
    assert_int_equal(off[0], -q(0.01));
    assert_true(c.clamps > 500 && c.clamps < 1000);
}

/* CONTACT transitions: on above force_on, off below force_off, nothing in between. */
static void contact_hysteresis_transitions(void **state)
{
    (void)state;
    comp_t c;
    comp_config_t k = cfg_with(0.0003, -1.0, 0.0);   /* on 2 N, off 0.5 N */
    assert_int_equal(comp_init(&c, &k), FIX_OK);
    const double seq[] = { 0.0, 1.9, 2.0, 2.01, 1.0, 0.6, 0.5, 0.49, 1.5, 2.5, 0.0 };
    const int want[] =   { 0,   0,   0,   1,    1,   1,   1,   0,    0,   1,   0 };
    q16_t off[2];
    for (size_t i = 0; i < sizeof seq / sizeof seq[0]; i++) {
        const q16_t w[2] = { q(-seq[i]), 0 };
        comp_step(&c, w, off, NULL);
        if (c.contact != want[i]) {
            fail_msg("step %zu: f_n = %.2f N: contact %d, expected %d", i, seq[i], c.contact, want[i]);
        }
    }
    assert_int_equal(c.entries, 2);
    assert_int_equal(c.exits, 2);
    /* pulling (negative f_n) never counts as contact */
    const q16_t pull[2] = { q(40.0), 0 };
    comp_step(&c, pull, off, NULL);
    assert_int_equal(c.contact, 0);
}

static void bad_configs_are_refused(void **state)
{
    (void)state;
    comp_t c;
    comp_config_t k;
    k = cfg_with(-0.001, -1.0, 0.0);
    assert_int_equal(comp_init(&c, &k), FIX_EDOMAIN);
    k = cfg_with(0.0003, -0.9, 0.0);                 /* not a unit normal */
    assert_int_equal(comp_init(&c, &k), FIX_EDOMAIN);
    k = cfg_with(0.0003, -1.0, 0.0);
    k.t_us = 0;
    assert_int_equal(comp_init(&c, &k), FIX_EDOMAIN);
    k = cfg_with(0.0003, -1.0, 0.0);
    k.t_us = 50;                                     /* P/T = 20 > 16 */
    assert_int_equal(comp_init(&c, &k), FIX_EDOMAIN);
    k = cfg_with(0.0003, -1.0, 0.0);
    k.force_off = k.force_on;
    assert_int_equal(comp_init(&c, &k), FIX_EDOMAIN);
    k = cfg_with(0.0003, -1.0, 0.0);
    k.delta_max = 0;
    assert_int_equal(comp_init(&c, &k), FIX_EDOMAIN);
    k = cfg_with(0.0003, 0.70710678, -0.70710678);   /* a diagonal unit normal is fine */
    assert_int_equal(comp_init(&c, &k), FIX_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(step_response_matches_the_continuous_filter),
        cmocka_unit_test(random_force_tracks_a_double_reference),
        cmocka_unit_test(zero_h0_gives_zero_offset),
        cmocka_unit_test(displacement_clamps_at_delta_max_and_counts),
        cmocka_unit_test(contact_hysteresis_transitions),
        cmocka_unit_test(bad_configs_are_refused),
    };
    return cmocka_run_group_tests_name("compliance", tests, NULL, NULL);
}
