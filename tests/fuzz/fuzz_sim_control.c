/*
 * fuzz_sim_control.c - the sim's SIM_CONTROL receive path (sim/sim_run.c on_control):
 * sim_wire_decode_control, the pre-decode check in front of lcm-gen's hc_sim_control_t
 * decoder (sim/sim_wire.h). Built with -DFUZZ_RAW it fuzzes the bare generated decoder the
 * sim called before (the finding: malloc of the wire's string length, unchecked).
 */
#include "fuzz_util.h"
#include "sim_wire.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    if (n > 1u << 20)
        return 0;
    hc_sim_control_t msg;
    memset(&msg, 0, sizeof msg);
#ifdef FUZZ_RAW
    const int got = hc_sim_control_t_decode(data, 0, (int)n, &msg);
    free(msg.scenario);   /* as the sim did: a failed decode may have allocated it */
    (void)got;
    return 0;
#else
    const char *why = NULL;
    fuzz_count_mallocs();
    const size_t mallocs = fuzz_mallocs;
    if (sim_wire_decode_control(data, n, &msg, &why) != 0) {
        FUZZ_CHECK(msg.scenario == NULL && why != NULL);
        FUZZ_CHECK(fuzz_mallocs == mallocs);   /* refused before anything was allocated */
        return 0;
    }
    FUZZ_CHECK(fuzz_mallocs == mallocs + 1);   /* the scenario string, bounded */
    FUZZ_CHECK(strlen(msg.scenario) <= SIM_CONTROL_SCENARIO_MAX);
    FUZZ_ROUNDTRIP(sim_control_t, &msg, data, n);
    hc_sim_control_t_decode_cleanup(&msg);
    return 0;
#endif
}
