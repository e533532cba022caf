/*
 * test_hal_args.c - the firmware's command-line parser (firmware/hal/hal_args.c):
 * defaults, both "--flag value" and "--flag=value", every class of refusal with the
 * message a user sees (which flag, which value, what is allowed), the cross-flag rules
 * (mode conflicts, watchdog >= one period, status rate <= control rate), non-finite and
 * overflowing numbers, and that a short error buffer is never overrun.
 * The fuzz harness tests/fuzz/fuzz_hal_args.c covers arbitrary argv; this file pins the
 * behaviour a user relies on.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "hal/hal_args.h"
#include "harmonic/harmonic.h"
#include "unit_util.h"

#define MAX_ARGV 32

static hal_args_t g_args;
static char g_err[1024];
static char g_last[512];   /* the arguments of the last parse, for messages */

/* Parses the NULL-terminated list of arguments (argv[0] supplied). */
static hal_args_rc_t parse(const char *first, ...)
{
    char *argv[MAX_ARGV];
    int argc = 0;
    argv[argc++] = (char *)"firmware";
    va_list ap;
    va_start(ap, first);
    g_last[0] = '\0';
    for (const char *s = first; s != NULL && argc < MAX_ARGV; s = va_arg(ap, const char *)) {
        argv[argc++] = (char *)s;
        strncat(g_last, s, sizeof g_last - strlen(g_last) - 2);
        strcat(g_last, " ");
    }
    va_end(ap);
    memset(g_err, 0, sizeof g_err);
    return hal_args_parse(argc, argv, &g_args, g_err, sizeof g_err);
}

/* The parse is refused and the message contains every given fragment. */
static void expect_bad(hal_args_rc_t rc, const char *frag1, const char *frag2)
{
    if (rc != HAL_ARGS_BAD) {
        fail_msg("expected HAL_ARGS_BAD, got %d (args: %s ...)", (int)rc, g_last);
    }
    if (frag1 != NULL && strstr(g_err, frag1) == NULL) {
        fail_msg("message '%s' lacks '%s'", g_err, frag1);
    }
    if (frag2 != NULL && strstr(g_err, frag2) == NULL) {
        fail_msg("message '%s' lacks '%s'", g_err, frag2);
    }
}

static const char *const WP = "0,0,0;0.5,-0.5,2";

static void test_defaults(void **state)
{
    (void)state;
    assert_int_equal(parse("--waypoints", WP, NULL), HAL_ARGS_OK);
    assert_string_equal(g_args.lcm_url, HAL_DEFAULT_URL);
    assert_int_equal(g_args.lockstep, 0);
    assert_int_equal(g_args.rate_hz, 1000);
    assert_int_equal(g_args.status_hz, 50);
    assert_int_equal(g_args.state_timeout_ms, 20);
    assert_int_equal(g_args.have_kp + g_args.have_kv + g_args.have_tau_max, 0);
    assert_int_equal(g_args.n_wp, 2);
    assert_int_equal(g_args.n_path, 0);
    assert_int_equal(g_args.field_mode, 0);
    assert_int_equal(g_args.have_wrist, 0);
    assert_near(g_args.wp[1][0], 0.5, 0.0);
    assert_near(g_args.wp[1][1], -0.5, 0.0);
    assert_near(g_args.wp[1][2], 2.0, 0.0);
    assert_near(g_args.wp[0][2], 0.0, 0.0);        /* the first waypoint's T is ignored */
    assert_near(g_args.h_time_constant, 0.05, 0.0);
    assert_near(g_args.contact_force[0], 2.0, 0.0);
    assert_near(g_args.contact_force[1], 0.5, 0.0);
    assert_int_equal(g_args.field_cells, 64);
    assert_int_equal(g_args.relax_budget, 4096);
    assert_near(g_args.field_k, 0.98, 0.0);
    assert_near(g_args.wrist_center[2], 0.001, 0.0);
}

static void test_both_value_forms_agree(void **state)
{
    (void)state;
    assert_int_equal(parse("--waypoints", WP, "--kp", "100,50", "--clock", "lockstep",
                           "--rate-hz", "500", NULL), HAL_ARGS_OK);
    const hal_args_t a = g_args;
    assert_int_equal(parse("--waypoints=0,0,0;0.5,-0.5,2", "--kp=100,50", "--clock=lockstep",
                           "--rate-hz=500", NULL), HAL_ARGS_OK);
    assert_memory_equal(&a, &g_args, sizeof a);
    assert_int_equal(g_args.lockstep, 1);
    assert_int_equal(g_args.rate_hz, 500);
    assert_int_equal(g_args.have_kp, 1);
    assert_near(g_args.kp[0], 100.0, 0.0);
    assert_near(g_args.kp[1], 50.0, 0.0);
}

static void test_help(void **state)
{
    (void)state;
    assert_int_equal(parse("--help", NULL), HAL_ARGS_HELP);
    assert_int_equal(parse("--waypoints", WP, "-h", NULL), HAL_ARGS_HELP);
}

static void test_unknown_missing_twice(void **state)
{
    (void)state;
    expect_bad(parse("--waypoints", WP, "--bogus", "1", NULL), "unknown flag '--bogus'", "--rate-hz");
    expect_bad(parse("--waypoints", WP, "stray", NULL), "unexpected argument 'stray'", NULL);
    expect_bad(parse("--waypoints", WP, "--kp", NULL), "--kp needs a value", "[0, 10000]");
    expect_bad(parse("--waypoints", WP, "--kp", "1,1", "--kp=2,2", NULL), "--kp given twice",
               "'2,2'");
    /* a prefix of a flag is not the flag */
    expect_bad(parse("--waypoints", WP, "--rate", "1000", NULL), "unknown flag '--rate'", NULL);
}

static void test_numbers_finite_and_in_range(void **state)
{
    (void)state;
    static const char *const bad_kp[] = { "nan,1", "1,inf", "-inf,1", "1e400,1", "1,", ",1", "1,2,3",
                                          "1", "", "0x10,1", "1 ,1x", "-1,1", "10001,1" };
    for (size_t i = 0; i < sizeof bad_kp / sizeof bad_kp[0]; i++) {
        expect_bad(parse("--waypoints", WP, "--kp", bad_kp[i], NULL), "--kp: bad value", "expected two numbers");
    }
    assert_int_equal(parse("--waypoints", WP, "--kp", "0,10000", NULL), HAL_ARGS_OK);
    /* tau-max excludes 0 */
    expect_bad(parse("--waypoints", WP, "--tau-max", "0,10", NULL), "--tau-max: bad value '0,10'", "(0, 1000]");
    assert_int_equal(parse("--waypoints", WP, "--tau-max", "1000,0.001", NULL), HAL_ARGS_OK);
    expect_bad(parse("--waypoints", WP, "--track-err-max", "nan", NULL), "--track-err-max", "(0, 3.14]");
    expect_bad(parse("--waypoints", WP, "--track-err-max", "0", NULL), "--track-err-max", NULL);
}

static void test_rate_and_watchdog(void **state)
{
    (void)state;
    assert_int_equal(parse("--waypoints", WP, "--rate-hz", "10000", "--state-timeout-ms", "1", NULL),
                     HAL_ARGS_OK);
    expect_bad(parse("--waypoints", WP, "--rate-hz", "3000", NULL), "--rate-hz: bad value '3000'",
               "divides 1000000");
    expect_bad(parse("--waypoints", WP, "--rate-hz", "10001", NULL), "--rate-hz", NULL);
    expect_bad(parse("--waypoints", WP, "--rate-hz", "0", NULL), "--rate-hz", NULL);
    expect_bad(parse("--waypoints", WP, "--rate-hz", "1000.0", NULL), "--rate-hz", NULL);
    /* 100 Hz: one period is 10 ms; a 5 ms watchdog could never see a state */
    expect_bad(parse("--waypoints", WP, "--rate-hz", "100", "--state-timeout-ms", "5", "--status-hz", "50",
                     NULL), "at least one control period", "10000 us at --rate-hz 100");
    assert_int_equal(parse("--waypoints", WP, "--rate-hz", "100", "--state-timeout-ms", "10",
                           "--status-hz", "50", NULL), HAL_ARGS_OK);
    expect_bad(parse("--waypoints", WP, "--rate-hz", "10", "--state-timeout-ms", "100", NULL),
               "--status-hz: bad value '50'", "at most --rate-hz (10)");
    expect_bad(parse("--waypoints", WP, "--state-timeout-ms", "10001", NULL), "--state-timeout-ms", NULL);
}

static void test_waypoint_messages(void **state)
{
    (void)state;
    expect_bad(parse("--waypoints", "0,0,0;0.5,3,2", NULL), "waypoint 2: q3 = 3 outside [-2.8, 2.8]", NULL);
    expect_bad(parse("--waypoints", "0,0,0;3.2,0,2", NULL), "waypoint 2: q1 = 3.2 outside [-pi, pi]", NULL);
    expect_bad(parse("--waypoints", "0,0,0;0,0,0", NULL), "waypoint 2: T = 0 s outside (0, 600]", NULL);
    expect_bad(parse("--waypoints", "0,0,0;0,0", NULL), "waypoint 2 is not three numbers q1,q3,T", NULL);
    expect_bad(parse("--waypoints", "0,0,0;0,nan,1", NULL), "waypoint 2 is not three numbers", NULL);
    expect_bad(parse("--waypoints", "", NULL), "waypoint 1 is not three numbers", NULL);
    expect_bad(parse("--path", "0.5,0.5,0;9,0,1", NULL), "waypoint 2: x = 9 outside [-2, 2] m", NULL);
    /* a trailing ';' is fine; the first waypoint's T may be anything finite */
    assert_int_equal(parse("--waypoints", "0,0,-5;0.1,0.1,1;", NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.n_wp, 2);
    /* at most TRAJ_MAX_WAYPOINTS */
    char many[1024] = "";
    for (int k = 0; k <= TRAJ_MAX_WAYPOINTS; k++) {
        strcat(many, "0,0,1;");
    }
    expect_bad(parse("--waypoints", many, NULL), "more than", "waypoints");
    many[strlen(many) - 6] = '\0'; /* exactly the maximum */
    assert_int_equal(parse("--waypoints", many, NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.n_wp, TRAJ_MAX_WAYPOINTS);
}

static void test_mode_conflicts(void **state)
{
    (void)state;
    expect_bad(parse(NULL), "--waypoints, --path or --goal is required", NULL);
    expect_bad(parse("--waypoints", WP, "--path", "0.5,0.5,0", NULL), "--waypoints and --path both given", NULL);
    expect_bad(parse("--waypoints", WP, "--h0", "0.001", NULL), "--h0 applies to the end-point path only",
               NULL);
    assert_int_equal(parse("--path", "0.5,0.5,0;0.6,0.5,1", "--h0", "0.001", "--elbow", "-1", NULL),
                     HAL_ARGS_OK);
    assert_int_equal(g_args.elbow, -1);
    assert_int_equal(g_args.n_path, 2);
    expect_bad(parse("--path", "0.5,0.5,0", "--elbow", "2", NULL), "--elbow: bad value '2'", "1 or -1");
    expect_bad(parse("--path", "0.5,0.5,0", "--wall-normal", "1,1", NULL), "--wall-normal", "unit vector");
    assert_int_equal(parse("--path", "0.5,0.5,0", "--wall-normal", "0.6,-0.8", NULL), HAL_ARGS_OK);
    expect_bad(parse("--path", "0.5,0.5,0", "--contact-force", "1,2", NULL), "--contact-force",
               "0 <= off < on");
    expect_bad(parse("--waypoints", WP, "--speed", "1", NULL), "--speed applies to the field mode only", NULL);
    expect_bad(parse("--waypoints", WP, "--wrist-center", "0,0,0", NULL), "--wrist-center needs --wrist-task",
               NULL);
}

static void test_field_mode(void **state)
{
    (void)state;
    assert_int_equal(parse("--goal", "1,1;-1,-1", "--field-start", "0,0.5", NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.field_mode, 1);
    assert_int_equal(g_args.goal_ws, 0);
    assert_int_equal(g_args.n_goals, 2);
    assert_near(g_args.goal_radius, 0.1, 0.0);
    assert_near(g_args.goal[1][1], -1.0, 0.0);

    assert_int_equal(parse("--goal-ws", "0.5,0.3", "--field-start", "0,0.5", NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.goal_ws, 1);
    assert_near(g_args.goal_radius, 0.05, 0.0);      /* the workspace default, metres */
    assert_int_equal(parse("--goal-ws", "0.5,0.3", "--field-start", "0,0.5", "--goal-radius", "0.2", NULL),
                     HAL_ARGS_OK);
    assert_near(g_args.goal_radius, 0.2, 0.0);       /* an explicit radius wins */

    expect_bad(parse("--goal", "1,1", NULL), "field mode needs --field-start", NULL);
    expect_bad(parse("--goal", "1,1", "--goal-ws", "0.5,0.3", "--field-start", "0,0", NULL),
               "--goal and --goal-ws both given", NULL);
    expect_bad(parse("--goal", "1,1", "--waypoints", WP, "--field-start", "0,0", NULL),
               "--goal and --waypoints both given", NULL);
    expect_bad(parse("--goal", "3.5,1", "--field-start", "0,0", NULL), "goal 1: 3.5 is beyond +-2.8", NULL);
    expect_bad(parse("--goal", "1,1;2.9,0", "--field-start", "0,0", NULL), "goal 2:", NULL);
    expect_bad(parse("--goal", "1,1;1,1;1,1;1,1;1,1", "--field-start", "0,0", NULL), "more than 4 goals", NULL);
    expect_bad(parse("--goal", "1,1", "--field-start", "0,2.9", NULL), "--field-start", "[-2.8, 2.8]");
    expect_bad(parse("--goal", "1,1", "--field-start", "0,0", "--admittance", "1,2,1", NULL),
               "not positive semidefinite", "a11*a22 >= a12^2");
    assert_int_equal(parse("--goal", "1,1", "--field-start", "0,0", "--admittance", "1,1,1", NULL),
                     HAL_ARGS_OK); /* singular PSD is allowed */
    expect_bad(parse("--goal", "1,1", "--field-start", "0,0", "--obstacles", "0,0,1,1;1,1,0.5,2", NULL),
               "box 2: needs x0 < x1 and y0 < y1", NULL);
    assert_int_equal(parse("--goal", "1,1", "--field-start", "0,0", "--obstacles", "", NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.n_obstacles, 0);      /* an empty map is allowed */
    char cells[16];
    snprintf(cells, sizeof cells, "%d", HARMONIC_MAX_DIM + 1);
    expect_bad(parse("--goal", "1,1", "--field-start", "0,0", "--field-cells", cells, NULL), "at most",
               "cells");
    expect_bad(parse("--goal", "1,1", "--field-start", "0,0", "--field-k", "1.01", NULL), "--field-k", "[0, 1]");
}

static void test_wrist_flags(void **state)
{
    (void)state;
    assert_int_equal(parse("--waypoints", WP, "--wrist-task", "3,1,6,0,0,0", "--wrist-center", "0.1,0.6,0",
                           NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.have_wrist, 1);
    assert_near(g_args.wrist_task[2], 6.0, 0.0);
    assert_near(g_args.wrist_center[1], 0.6, 0.0);
    expect_bad(parse("--waypoints", WP, "--wrist-task", "3,1,6,0,0", NULL), "--wrist-task", "six numbers");
    expect_bad(parse("--waypoints", WP, "--wrist-task", "3,1,6,0,0,-1", NULL), "--wrist-task", NULL);
}

static void test_url_and_clock(void **state)
{
    (void)state;
    assert_int_equal(parse("--waypoints", WP, "--lcm-url", "udpm://239.255.76.67:7700?ttl=0", NULL),
                     HAL_ARGS_OK);
    assert_string_equal(g_args.lcm_url, "udpm://239.255.76.67:7700?ttl=0");
    expect_bad(parse("--waypoints", WP, "--lcm-url", "239.255.76.67", NULL), "--lcm-url", "provider://");
    char longurl[HAL_URL_MAX + 8];
    memset(longurl, 'a', sizeof longurl);
    memcpy(longurl, "udpm://", 7);
    longurl[sizeof longurl - 1] = '\0';
    expect_bad(parse("--waypoints", WP, "--lcm-url", longurl, NULL), "--lcm-url", "...");
    /* the long value is shown shortened to 60 characters */
    const char *shown = strstr(g_err, "'udpm://");
    assert_non_null(shown);
    const char *end = strchr(shown + 1, '\'');
    assert_non_null(end);
    assert_int_equal((int)(end - shown - 1), 60);
    expect_bad(parse("--waypoints", WP, "--clock", "fast", NULL), "--clock: bad value 'fast'",
               "realtime or lockstep");
}

static void test_target_and_m3_paths(void **state)
{
    (void)state;
    assert_int_equal(parse("--waypoints", WP, NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.target_m3, 0);
    assert_string_equal(g_args.m3_image, "build/m3img/pil_main.elf");
    assert_string_equal(g_args.m3_counts, "");
    assert_int_equal(parse("--waypoints", WP, "--target", "m3", "--m3-image", "/x/y.elf",
                           "--m3-counts", "out/c.txt", NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.target_m3, 1);
    assert_string_equal(g_args.m3_image, "/x/y.elf");
    assert_string_equal(g_args.m3_counts, "out/c.txt");
    assert_int_equal(parse("--waypoints", WP, "--target", "host", NULL), HAL_ARGS_OK);
    assert_int_equal(g_args.target_m3, 0);
    expect_bad(parse("--waypoints", WP, "--target", "m4", NULL), "--target: bad value 'm4'",
               "host or m3");
    expect_bad(parse("--waypoints", WP, "--m3-image", "", NULL), "--m3-image", "ELF image");
    char longpath[HAL_PATH_MAX + 1];
    memset(longpath, 'p', sizeof longpath);
    longpath[sizeof longpath - 1] = '\0';
    expect_bad(parse("--waypoints", WP, "--m3-counts", longpath, NULL), "--m3-counts",
               "shorter than 512");
}

static void test_short_error_buffer_not_overrun(void **state)
{
    (void)state;
    char err[12];
    memset(err, 'X', sizeof err);
    char canary[8];
    memset(canary, 'C', sizeof canary);
    char *argv[] = { (char *)"firmware", (char *)"--bogus-flag-with-a-long-name", NULL };
    hal_args_t a;
    assert_int_equal(hal_args_parse(2, argv, &a, err, 8), HAL_ARGS_BAD);
    assert_int_equal((int)strlen(err), 7);          /* truncated, terminated */
    assert_int_equal(err[8], 'X');                  /* nothing written past errlen */
    for (size_t i = 0; i < sizeof canary; i++) {
        assert_int_equal(canary[i], 'C');
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_both_value_forms_agree),
        cmocka_unit_test(test_help),
        cmocka_unit_test(test_unknown_missing_twice),
        cmocka_unit_test(test_numbers_finite_and_in_range),
        cmocka_unit_test(test_rate_and_watchdog),
        cmocka_unit_test(test_waypoint_messages),
        cmocka_unit_test(test_mode_conflicts),
        cmocka_unit_test(test_field_mode),
        cmocka_unit_test(test_wrist_flags),
        cmocka_unit_test(test_url_and_clock),
        cmocka_unit_test(test_target_and_m3_paths),
        cmocka_unit_test(test_short_error_buffer_not_overrun),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
