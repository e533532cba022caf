/*
 * fuzz_arm_command.c - the sim's ARM_COMMAND receive path (sim/sim_run.c on_command):
 * lcm-gen's hc_arm_command_t decoder on raw bytes, accepted only when it consumes the whole
 * payload. Fixed-size type: the decoder never allocates.
 */
#include "fuzz_util.h"
#include "hc_arm_command_t.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    if (n > 1u << 20)
        return 0;
    hc_arm_command_t msg;
    memset(&msg, 0, sizeof msg);
    fuzz_count_mallocs();
    const size_t mallocs = fuzz_mallocs;
    const int got = hc_arm_command_t_decode(data, 0, (int)n, &msg);
    FUZZ_CHECK(fuzz_mallocs == mallocs);   /* fixed-size: the decoder never allocates */
    if (got < 0 || (size_t)got != n)
        return 0;
    FUZZ_ROUNDTRIP(arm_command_t, &msg, data, n);
    hc_arm_command_t_decode_cleanup(&msg);
    return 0;
}
