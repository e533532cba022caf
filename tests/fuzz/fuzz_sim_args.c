/*
 * fuzz_sim_args.c - the sim's command line (sim/sim_args.c sim_args_parse): the input is its
 * arguments, one per line. Every outcome is 0, 1 (help) or -1 with a NUL-terminated message.
 */
#include "fuzz_util.h"
#include "sim_args.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    static char buf[8192];
    char *argv[64];
    const int argc = fuzz_argv(data, n, "sim", buf, sizeof buf, argv, 64);
    static sim_args_t a;
    char err[1024];
    memset(err, 0x55, sizeof err);
    sim_args_default(&a);
    const int rc = sim_args_parse(argc, argv, &a, err, sizeof err);
    FUZZ_CHECK(rc == 0 || rc == 1 || rc == -1);
    if (rc != 0) {
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL);
    } else {
        FUZZ_CHECK(memchr(a.lcm_url, '\0', sizeof a.lcm_url) != NULL);
        FUZZ_CHECK(a.physics_hz >= 100 && a.control_hz >= 1);
    }
    return 0;
}
