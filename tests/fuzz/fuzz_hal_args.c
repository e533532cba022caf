/*
 * fuzz_hal_args.c - the firmware's command line (firmware/hal/hal_args.c hal_args_parse):
 * the input is its arguments, one per line. Every outcome is HELP, OK or BAD; BAD leaves a
 * NUL-terminated one-line message; OK satisfies the documented limits checked here.
 */
#include "fuzz_util.h"
#include "hal/hal_args.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    static char buf[8192];
    char *argv[64];
    const int argc = fuzz_argv(data, n, "firmware", buf, sizeof buf, argv, 64);
    static hal_args_t a;
    char err[512];
    memset(err, 0x55, sizeof err);
    const hal_args_rc_t rc = hal_args_parse(argc, argv, &a, err, sizeof err);
    FUZZ_CHECK(rc == HAL_ARGS_OK || rc == HAL_ARGS_HELP || rc == HAL_ARGS_BAD);
    if (rc == HAL_ARGS_BAD) {
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL && err[0] != '\0');
    }
    if (rc == HAL_ARGS_OK) {
        FUZZ_CHECK(memchr(a.lcm_url, '\0', sizeof a.lcm_url) != NULL);
        FUZZ_CHECK(a.rate_hz >= 1 && a.rate_hz <= 10000 && 1000000 % a.rate_hz == 0);
        FUZZ_CHECK(a.n_wp >= 0 && a.n_wp <= TRAJ_MAX_WAYPOINTS);
        FUZZ_CHECK(a.n_path >= 0 && a.n_path <= TRAJ_MAX_WAYPOINTS);
        FUZZ_CHECK(a.n_goals >= 0 && a.n_goals <= HAL_MAX_GOALS);
        FUZZ_CHECK(a.n_obstacles >= 0 && a.n_obstacles <= HAL_MAX_BOXES);
        FUZZ_CHECK(a.status_hz >= 1 && a.status_hz <= a.rate_hz);
    }
    return 0;
}
