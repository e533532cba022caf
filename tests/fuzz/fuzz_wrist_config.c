/*
 * fuzz_wrist_config.c - the sim's WRIST_CONFIG receive path (sim/sim_wrist_run.c on_config):
 * lcm-gen's hc_wrist_config_t decoder on raw bytes, accepted only when it consumes the whole
 * payload. Fixed-size type (6 x 6 arrays): the decoder never allocates.
 */
#include "fuzz_util.h"
#include "hc_wrist_config_t.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    if (n > 1u << 20)
        return 0;
    hc_wrist_config_t msg;
    memset(&msg, 0, sizeof msg);
    fuzz_count_mallocs();
    const size_t mallocs = fuzz_mallocs;
    const int got = hc_wrist_config_t_decode(data, 0, (int)n, &msg);
    FUZZ_CHECK(fuzz_mallocs == mallocs);   /* fixed-size: the decoder never allocates */
    if (got < 0 || (size_t)got != n)
        return 0;
    FUZZ_ROUNDTRIP(wrist_config_t, &msg, data, n);
    hc_wrist_config_t_decode_cleanup(&msg);
    return 0;
}
