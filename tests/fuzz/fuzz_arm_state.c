/*
 * fuzz_arm_state.c - the firmware's ARM_STATE receive path (firmware/hal/hal_lcm.c
 * on_state_raw): lcm-gen's hc_arm_state_t decoder on raw bytes, accepted only when it consumes
 * the whole payload, then the wire-to-q16 conversion of every field (hal_state_to_input).
 * hc.arm_state_t is fixed-size: its decoder never allocates.
 */
#include "fuzz_util.h"
#include "hal/hal_lcm.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    if (n > 1u << 20)
        return 0;
    hc_arm_state_t msg;
    memset(&msg, 0, sizeof msg);
    fuzz_count_mallocs();
    const size_t mallocs = fuzz_mallocs;
    const int got = hc_arm_state_t_decode(data, 0, (int)n, &msg);
    FUZZ_CHECK(fuzz_mallocs == mallocs);   /* fixed-size: the decoder never allocates */
    if (got < 0 || (size_t)got != n)
        return 0;
    FUZZ_ROUNDTRIP(arm_state_t, &msg, data, n);
    loop_input_t in;
    hal_state_to_input(&msg, &in);
    FUZZ_CHECK(in.present == 1 && in.seq == msg.seq);
    FUZZ_CHECK((in.conv_err == FIX_OK) == (in.conv_field == 0));
    return 0;
}
