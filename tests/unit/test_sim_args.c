/*
 * test_sim_args.c - command line of build/bin/sim: values, both syntaxes, and the messages
 * that name the flag, the value and what is allowed.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "../../sim/sim_args.h"
#include "../../sim/sim_rng.h"

typedef struct {
    sim_args_t a;
    char err[8192];
} fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof(f));
    sim_args_default(&f.a);
    *state = &f;
    return 0;
}

/* argv is NULL-terminated; argv[0] is the program name. */
static int parse_argv(fixture_t *f, char *const argv[])
{
    int argc = 0;
    while (argv[argc])
        argc++;
    return sim_args_parse(argc, argv, &f->a, f->err, sizeof(f->err));
}
#define PARSE(f, ...) parse_argv((f), (char *const[]){"sim", __VA_ARGS__, NULL})

static void test_defaults_match_interfaces_doc(void **state)
{
    fixture_t *f = *state;
    char *const argv[] = {"sim"};
    assert_int_equal(sim_args_parse(1, argv, &f->a, f->err, sizeof(f->err)), 0);
    assert_string_equal(f->a.lcm_url, "udpm://239.255.76.67:7667?ttl=0");
    assert_int_equal(f->a.clock, SIM_CLOCK_REALTIME);
    assert_int_equal(f->a.physics_hz, 10000);
    assert_int_equal(f->a.control_hz, 1000);
    assert_true(f->a.theta0[0] == 0.0 && f->a.theta0[1] == 1.2);
    assert_true(f->a.tau_max[0] == 150.0 && f->a.tau_max[1] == 50.0);
    assert_true(f->a.max_energy == 1000.0);
    assert_true(f->a.fault_silence_at < 0.0 && f->a.fault_nan_at < 0.0);
    assert_true(f->a.resend_ms == 500.0 && f->a.give_up_s == 10.0);
    /* the identified plant, one period of command delay, no wall */
    assert_int_equal(f->a.plant_preset, SIM_PLANT_IDENTIFIED);
    sim_plant_t id;
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &id);
    assert_memory_equal(&f->a.plant, &id, sizeof(id));
    assert_int_equal(f->a.command_delay, 1);
    assert_false(f->a.wall_enabled);
    assert_true(f->a.wall.stiffness == 2e5 && f->a.wall.damping == 50.0 &&
                f->a.wall.friction == 0.2 && f->a.wall.max_penetration == 0.01);
}

static void test_new_plant_and_wall_flags_both_syntaxes(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--plant", "exact", "--plant-scale=1.1,0.9,1,1.2,0.5,2",
                           "--tool-mass", "0.5", "--coulomb-friction=1.5,0.25", "--encoder-bits",
                           "12", "--velocity-lag-ms=2", "--current-lag-ms", "0.1",
                           "--wrench-bias=-1,2.5", "--command-delay", "3", "--wall-x=0.45",
                           "--wall-stiffness", "1e6", "--wall-damping=50", "--wall-friction",
                           "0.7", "--wall-max-penetration=0.002"),
                     0);
    const sim_plant_t *p = &f->a.plant;
    assert_int_equal(f->a.plant_preset, SIM_PLANT_EXACT);
    static const double k[6] = {1.1, 0.9, 1.0, 1.2, 0.5, 2.0};
    for (int i = 0; i < 6; i++)
        assert_true(p->scale[i] == k[i]);
    assert_true(p->tool_mass == 0.5);
    assert_true(p->coulomb[0] == 1.5 && p->coulomb[1] == 0.25);
    assert_int_equal(p->encoder_bits, 12);
    assert_true(p->velocity_lag_ms == 2.0 && p->current_lag_ms == 0.1);
    assert_true(p->wrench_bias[0] == -1.0 && p->wrench_bias[1] == 2.5);
    /* not given: the exact preset's */
    assert_true(p->joint_damping[0] == 0.0 && p->joint_damping[1] == 0.0);
    assert_true(p->wrench_noise == 0.0);
    assert_int_equal(f->a.command_delay, 3);
    assert_true(f->a.wall_enabled);
    assert_true(f->a.wall.x == 0.45 && f->a.wall.stiffness == 1e6 && f->a.wall.damping == 50.0 &&
                f->a.wall.friction == 0.7 && f->a.wall.max_penetration == 0.002);
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--encoder-bits", "0", "--encoder-bits=24", "--command-delay",
                           "10", "--wall-x", "-2"),
                     0);
    assert_int_equal(f->a.plant.encoder_bits, 24); /* the last one given counts */
    assert_int_equal(f->a.command_delay, 10);
    assert_true(f->a.wall.x == -2.0);
}

/* The preset gives every plant setting not given explicitly, whatever the order. */
static void test_preset_fills_only_what_is_not_given(void **state)
{
    fixture_t *f = *state;
    sim_plant_t ex, id;
    sim_plant_preset(SIM_PLANT_EXACT, &ex);
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &id);
    assert_int_equal(PARSE(f, "--plant", "exact"), 0);
    assert_memory_equal(&f->a.plant, &ex, sizeof(ex));
    /* an explicit setting wins before and after --plant */
    static const char *const orders[2][4] = {{"--tool-mass", "0.1", "--plant", "exact"},
                                             {"--plant", "exact", "--tool-mass", "0.1"}};
    for (int o = 0; o < 2; o++) {
        sim_args_default(&f->a);
        assert_int_equal(PARSE(f, (char *)orders[o][0], (char *)orders[o][1],
                               (char *)orders[o][2], (char *)orders[o][3]),
                         0);
        sim_plant_t want = ex;
        want.tool_mass = 0.1;
        assert_memory_equal(&f->a.plant, &want, sizeof(want));
    }
    /* the identified preset with the scenario runner's explicit damping 0 and noise 0 */
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--joint-damping", "0,0", "--wrench-noise", "0"), 0);
    sim_plant_t want = id;
    want.joint_damping[0] = want.joint_damping[1] = 0.0;
    want.wrench_noise = 0.0;
    assert_memory_equal(&f->a.plant, &want, sizeof(want));
    /* every setting explicit: the preset changes nothing */
    char *const all[] = {"sim", "--plant-scale", "1,1,1,1,1,1", "--tool-mass", "0",
                         "--joint-damping", "0", "--coulomb-friction", "0,0", "--encoder-bits",
                         "0", "--velocity-lag-ms", "0", "--current-lag-ms", "0", "--wrench-bias",
                         "0,0", "--wrench-noise", "0", "--motor-torque-bias", "0,0",
                         "--motor-torque-noise", "0,0", NULL};
    sim_args_default(&f->a);
    assert_int_equal(parse_argv(f, all), 0);
    assert_memory_equal(&f->a.plant, &ex, sizeof(ex));
    /* torque noise and command delay are not part of a preset */
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--plant", "exact", "--torque-noise", "0.2"), 0);
    assert_int_equal(f->a.command_delay, 1);
    assert_true(f->a.torque_noise == 0.2);
}

static void test_command_delay_zero_only_in_lockstep(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--command-delay", "0"), -1); /* realtime is the default */
    assert_non_null(strstr(f->err, "bad value '0' for --command-delay with --clock realtime"));
    assert_non_null(strstr(f->err, "cannot act before it is computed"));
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--clock", "realtime", "--command-delay=0"), -1);
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--command-delay", "0", "--clock", "lockstep"), 0);
    assert_int_equal(f->a.command_delay, 0);
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--clock", "realtime", "--command-delay", "1"), 0);
}

/* A scale whose centre of mass leaves its link is refused at parse time, with the reason. */
static void test_plant_scale_outside_the_link_refused(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--plant-scale", "1,1,1,1.6,1,1"), -1);
    assert_non_null(strstr(f->err, "bad value '1,1,1,1.6,1,1' for --plant-scale"));
    assert_non_null(strstr(f->err, "lc2 factor 1.6"));
    assert_non_null(strstr(f->err, "beyond its length 0.45 m"));
}

/* Wall settings without --wall-x are accepted and leave the wall off (a caller may always
 * pass them); --wall-x turns it on. */
static void test_wall_settings_without_wall_x_leave_it_off(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--wall-stiffness", "5e4", "--wall-friction", "0"), 0);
    assert_false(f->a.wall_enabled);
    assert_true(f->a.wall.stiffness == 5e4 && f->a.wall.friction == 0.0);
    assert_int_equal(PARSE(f, "--wall-x", "0.6"), 0);
    assert_true(f->a.wall_enabled && f->a.wall.x == 0.6);
    assert_int_equal(PARSE(f, "--wall-x"), -1);
    assert_string_equal(f->err, "sim: missing value for --wall-x");
}

static void test_all_flags_both_syntaxes(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--lcm-url", "udpm://239.255.76.67:17999?ttl=0", "--clock=lockstep",
                           "--duration", "2.5", "--physics-hz=20000", "--control-hz", "500",
                           "--theta0", "-0.5,2", "--tau-max=100,40", "--joint-damping", "0.3",
                           "--torque-noise", "0.1", "--wrench-noise=0.5", "--fault-silence-at",
                           "1.5", "--fault-nan-at=0", "--seed", "42", "--max-energy", "50",
                           "--resend-ms", "20", "--give-up-s", "0.5"),
                     0);
    assert_string_equal(f->a.lcm_url, "udpm://239.255.76.67:17999?ttl=0");
    assert_int_equal(f->a.clock, SIM_CLOCK_LOCKSTEP);
    assert_true(f->a.duration == 2.5);
    assert_int_equal(f->a.physics_hz, 20000);
    assert_int_equal(f->a.control_hz, 500);
    assert_true(f->a.theta0[0] == -0.5 && f->a.theta0[1] == 2.0);
    assert_true(f->a.tau_max[0] == 100.0 && f->a.tau_max[1] == 40.0);
    assert_true(f->a.plant.joint_damping[0] == 0.3 && f->a.plant.joint_damping[1] == 0.3); /* one value: both */
    assert_true(f->a.torque_noise == 0.1 && f->a.plant.wrench_noise == 0.5);
    assert_true(f->a.fault_silence_at == 1.5 && f->a.fault_nan_at == 0.0);
    assert_true(f->a.seed == 42u);
    assert_true(f->a.max_energy == 50.0);
    assert_true(f->a.resend_ms == 20.0 && f->a.give_up_s == 0.5);
}

static void test_unknown_flag_named_in_message(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--clock", "lockstep", "--frobnicate", "3"), -1);
    assert_non_null(strstr(f->err, "unknown flag '--frobnicate'"));
    assert_non_null(strstr(f->err, "--theta0")); /* lists what is allowed */
    assert_int_equal(PARSE(f, "--frobnicate"), -1); /* last argument, no value */
    assert_non_null(strstr(f->err, "unknown flag '--frobnicate'"));
}

static void test_bad_values_name_flag_value_and_allowed(void **state)
{
    fixture_t *f = *state;
    static const struct {
        const char *flag, *val, *allowed;
    } cases[] = {
        {"--clock", "fast", "realtime or lockstep"},
        {"--duration", "0", "[1e-6, 1e7]"},
        {"--duration", "nan", "[1e-6, 1e7]"},
        {"--duration", "1s", "[1e-6, 1e7]"},
        {"--physics-hz", "10000.5", "integer"},
        {"--control-hz", "0", "[1, 100000]"},
        {"--theta0", "1", "a,b"},
        {"--theta0", "1,2,3", "a,b"},
        {"--theta0", ",2", "a,b"},
        {"--theta0", "1e300,0", "[-100, 100]"},
        {"--tau-max", "0,10", "[0.001, 1000]"},
        {"--joint-damping", "-1", "[0, 100]"},
        {"--torque-noise", "-0.1", "[0, 100]"},
        {"--fault-silence-at", "-1", "[0, 1e7]"},
        {"--seed", "-3", "2^63-1"},
        {"--max-energy", "inf", "[1e-9, 1e9]"},
        {"--lcm-url", "http://example.com", "udpm://"},
        {"--plant", "real", "identified or exact"},
        {"--plant", "", "identified or exact"},
        {"--plant-scale", "1,1,1,1,1", "six factors m1,m2,lc1,lc2,i1,i2"},
        {"--plant-scale", "1,1,1,1,1,1,1", "each in [0.5, 2]"},
        {"--plant-scale", "1,1,1,1,0.4,1", "each in [0.5, 2]"},
        {"--plant-scale", "1,1,,1,1,1", "each in [0.5, 2]"},
        {"--plant-scale", "1,1,1,1,1,2.5", "each in [0.5, 2]"},
        {"--tool-mass", "-0.1", "kg in [0, 5]"},
        {"--tool-mass", "5.5", "kg in [0, 5]"},
        {"--joint-damping", "1,2,3", "[0, 100]"},
        {"--coulomb-friction", "0.5", "a,b in N m, each in [0, 50]"},
        {"--coulomb-friction", "0.5,51", "a,b in N m, each in [0, 50]"},
        {"--coulomb-friction", "-1,0", "a,b in N m, each in [0, 50]"},
        {"--encoder-bits", "7", "0 (exact angles) or an integer in [8, 24]"},
        {"--encoder-bits", "25", "0 (exact angles) or an integer in [8, 24]"},
        {"--encoder-bits", "16.0", "0 (exact angles) or an integer in [8, 24]"},
        {"--encoder-bits", "-1", "0 (exact angles) or an integer in [8, 24]"},
        {"--velocity-lag-ms", "20.5", "ms in [0, 20]"},
        {"--velocity-lag-ms", "-0.1", "ms in [0, 20]"},
        {"--current-lag-ms", "nan", "ms in [0, 20]"},
        {"--current-lag-ms", "21", "ms in [0, 20]"},
        {"--wrench-bias", "0.1", "fx,fy in N, each in [-100, 100]"},
        {"--wrench-bias", "0,-101", "fx,fy in N, each in [-100, 100]"},
        {"--wrench-noise", "-1", "[0, 1000]"},
        {"--command-delay", "11", "[0, 10]"},
        {"--command-delay", "-1", "[0, 10]"},
        {"--command-delay", "1.5", "[0, 10]"},
        {"--wall-x", "2.5", "in [-2, 2]"},
        {"--wall-x", "wall", "in [-2, 2]"},
        {"--wall-stiffness", "0", "N/m in (0, 1e8]"},
        {"--wall-stiffness", "2e8", "N/m in (0, 1e8]"},
        {"--wall-damping", "-1", "N s/m in [0, 1e5]"},
        {"--wall-damping", "1e6", "N s/m in [0, 1e5]"},
        {"--wall-friction", "2.1", "coefficient in [0, 2]"},
        {"--wall-friction", "-0.1", "coefficient in [0, 2]"},
        {"--wall-max-penetration", "0", "m in (0, 0.1]"},
        {"--wall-max-penetration", "0.2", "m in (0, 0.1]"},
    };
    for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
        sim_args_default(&f->a);
        char *const argv[] = {"sim", (char *)cases[k].flag, (char *)cases[k].val};
        assert_int_equal(sim_args_parse(3, argv, &f->a, f->err, sizeof(f->err)), -1);
        char want[128];
        snprintf(want, sizeof(want), "bad value '%s' for %s", cases[k].val, cases[k].flag);
        if (!strstr(f->err, want) || !strstr(f->err, cases[k].allowed))
            fail_msg("case %zu: message '%s' lacks '%s' or '%s'", k, f->err, want,
                     cases[k].allowed);
    }
}

static void test_missing_value_and_positional_refused(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--duration"), -1);
    assert_string_equal(f->err, "sim: missing value for --duration");
    assert_int_equal(PARSE(f, "lockstep"), -1);
    assert_non_null(strstr(f->err, "unexpected argument 'lockstep'"));
}

static void test_physics_rate_must_be_multiple_of_control_rate(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--physics-hz", "10001"), -1);
    assert_non_null(strstr(f->err, "--physics-hz"));
    assert_non_null(strstr(f->err, "multiple"));
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--physics-hz", "500"), -1); /* below control 1000 */
    sim_args_default(&f->a);
    assert_int_equal(PARSE(f, "--physics-hz", "1000"), 0); /* one step per period is allowed */
}

static void test_help_returns_usage(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(PARSE(f, "--help"), 1);
    assert_non_null(strstr(f->err, "usage: sim"));
    assert_non_null(strstr(f->err, "exit: 0 done"));
    /* the presets and their values */
    assert_non_null(strstr(f->err, "--plant identified|exact"));
    assert_non_null(strstr(f->err, "1.04,0.96,0.98,1.05,1.06,0.95"));
    assert_non_null(strstr(f->err, "--wall-max-penetration"));
    assert_non_null(strstr(f->err, "--command-delay"));
}

/* The noise source: deterministic for a seed, different seeds differ, moments near N(0,1). */
static void test_rng_deterministic_and_normal(void **state)
{
    (void)state;
    sim_rng_t a, b, c;
    sim_rng_seed(&a, 7);
    sim_rng_seed(&b, 7);
    sim_rng_seed(&c, 8);
    int differ = 0;
    double sum = 0.0, sum2 = 0.0;
    const int n = 100000;
    for (int i = 0; i < n; i++) {
        const double x = sim_rng_gauss(&a);
        assert_true(x == sim_rng_gauss(&b));
        differ += x != sim_rng_gauss(&c);
        assert_true(isfinite(x));
        sum += x;
        sum2 += x * x;
    }
    assert_true(differ > n - 10);
    const double mean = sum / n, var = sum2 / n - mean * mean;
    /* standard errors: mean 1/sqrt(n) = 0.003, variance sqrt(2/n) = 0.0045; 5 sigma */
    assert_true(fabs(mean) < 0.016);
    assert_true(fabs(var - 1.0) < 0.023);
}

static void test_obstacle_flags(void **state)
{
    fixture_t *f = *state;
    const sim_obstacles_config_t *o = &f->a.obstacles;
    /* defaults: no boxes, 0.03 m capsules, 5e4 N/m, 100 N s/m, 0.2, 0.02 m, tau_ext noise 0.02 */
    assert_int_equal(o->n_known + o->n_hidden, 0);
    assert_true(o->link_radius[0] == 0.03 && o->link_radius[1] == 0.03);
    assert_true(o->stiffness == 5e4 && o->damping == 100.0 && o->friction == 0.2 &&
                o->max_penetration == 0.02 && f->a.tau_ext_noise == 0.02);
    assert_int_equal(PARSE(f, "--obstacles", "0.1,0.2,0.3,0.4;1,1,2,2",
                           "--hidden-obstacles=-1,-1,0,0",
                           "--link-radius", "0.02,0.05", "--obstacle-stiffness=1e5",
                           "--obstacle-damping", "0", "--obstacle-friction=0.5",
                           "--obstacle-max-penetration", "0.01", "--tau-ext-noise=0"),
                     0);
    assert_int_equal(o->n_known, 2);
    assert_int_equal(o->n_hidden, 1);
    assert_true(o->known[1].x0 == 1.0 && o->known[1].y1 == 2.0 && o->hidden[0].x0 == -1.0);
    assert_true(o->link_radius[0] == 0.02 && o->link_radius[1] == 0.05);
    assert_true(o->stiffness == 1e5 && o->damping == 0.0 && o->friction == 0.5 &&
                o->max_penetration == 0.01 && f->a.tau_ext_noise == 0.0);
    assert_int_equal(PARSE(f, "--obstacles", ""), 0); /* empty: no boxes */
    assert_int_equal(o->n_known, 0);
    assert_int_equal(PARSE(f, "--obstacles", "0.1,0.2,0.3"), -1);
    assert_non_null(strstr(f->err, "--obstacles"));
    assert_non_null(strstr(f->err, "box 1"));
    static char *const bad[][2] = {{"--link-radius", "0"},
                                   {"--link-radius", "0.03"},
                                   {"--obstacle-stiffness", "0"},
                                   {"--obstacle-damping", "-1"},
                                   {"--obstacle-friction", "3"},
                                   {"--obstacle-max-penetration", "0"},
                                   {"--tau-ext-noise", "-0.1"}};
    for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        assert_int_equal(PARSE(f, bad[k][0], bad[k][1]), -1);
        char want[120];
        snprintf(want, sizeof(want), "bad value '%s' for %s: allowed", bad[k][1], bad[k][0]);
        if (!strstr(f->err, want))
            fail_msg("%s: %s", want, f->err);
    }
}

static void test_wrist_flags(void **state)
{
    fixture_t *f = *state;
    assert_int_equal(f->a.wrist_passive, 0);   /* default rigid: no wrist body */
    assert_int_equal(PARSE(f, "--wrist", "passive", "--wrist-center", "0.01,-0.02,0.03",
                           "--wrist-identify=1", "--wrist-spring", "2000"), 0);
    assert_int_equal(f->a.wrist_passive, 1);
    assert_true(f->a.wrist_center[0] == 0.01 && f->a.wrist_center[1] == -0.02 &&
                f->a.wrist_center[2] == 0.03);
    assert_int_equal(f->a.wrist_identify, 1);
    assert_true(f->a.wrist_spring == 2000.0);
    assert_int_equal(PARSE(f, "--wrist", "soft"), -1);
    assert_non_null(strstr(f->err, "'soft' for --wrist: allowed rigid or passive"));
    assert_int_equal(PARSE(f, "--wrist-center", "0,0"), -1);
    assert_non_null(strstr(f->err, "--wrist-center"));
    assert_int_equal(PARSE(f, "--wrist-spring", "-1"), -1);
    assert_non_null(strstr(f->err, "--wrist-spring"));
    assert_int_equal(PARSE(f, "--wrist-identify", "2"), -1);
    assert_non_null(strstr(f->err, "0 or 1"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_defaults_match_interfaces_doc, setup),
        cmocka_unit_test_setup(test_all_flags_both_syntaxes, setup),
        cmocka_unit_test_setup(test_new_plant_and_wall_flags_both_syntaxes, setup),
        cmocka_unit_test_setup(test_preset_fills_only_what_is_not_given, setup),
        cmocka_unit_test_setup(test_command_delay_zero_only_in_lockstep, setup),
        cmocka_unit_test_setup(test_plant_scale_outside_the_link_refused, setup),
        cmocka_unit_test_setup(test_wall_settings_without_wall_x_leave_it_off, setup),
        cmocka_unit_test_setup(test_unknown_flag_named_in_message, setup),
        cmocka_unit_test_setup(test_bad_values_name_flag_value_and_allowed, setup),
        cmocka_unit_test_setup(test_missing_value_and_positional_refused, setup),
        cmocka_unit_test_setup(test_physics_rate_must_be_multiple_of_control_rate, setup),
        cmocka_unit_test_setup(test_help_returns_usage, setup),
        cmocka_unit_test_setup(test_obstacle_flags, setup),
        cmocka_unit_test_setup(test_wrist_flags, setup),
        cmocka_unit_test(test_rng_deterministic_and_normal),
    };
    return cmocka_run_group_tests_name("sim_args", tests, NULL, NULL);
}
