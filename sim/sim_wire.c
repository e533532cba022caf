/*
 * sim_wire.c - pre-decode checks of inbound payloads. Contract: sim_wire.h.
 */
#include "sim_wire.h"

#include <stdint.h>
#include <string.h>

static int refuse(hc_sim_control_t *m, const char **why, const char *reason)
{
    memset(m, 0, sizeof *m);
    if (why != NULL)
        *why = reason;
    return -1;
}

int sim_wire_decode_control(const void *buf, size_t n, hc_sim_control_t *m, const char **why)
{
    const uint8_t *b = buf;
    memset(m, 0, sizeof *m);
    if (n < SIM_WIRE_CONTROL_LEN_AT + 4)
        return refuse(m, why, "truncated");
    const int64_t fp = __hc_sim_control_t_get_hash();
    for (int i = 0; i < 8; i++) {
        if (b[i] != (uint8_t)((uint64_t)fp >> (56 - 8 * i)))
            return refuse(m, why, "fingerprint mismatch");
    }
    const uint32_t len = ((uint32_t)b[SIM_WIRE_CONTROL_LEN_AT] << 24) |
                         ((uint32_t)b[SIM_WIRE_CONTROL_LEN_AT + 1] << 16) |
                         ((uint32_t)b[SIM_WIRE_CONTROL_LEN_AT + 2] << 8) |
                         (uint32_t)b[SIM_WIRE_CONTROL_LEN_AT + 3];
    if (len < 1u || len > SIM_CONTROL_SCENARIO_MAX + 1u)
        return refuse(m, why, "scenario length out of range");
    const size_t want = SIM_WIRE_CONTROL_LEN_AT + 4u + len + SIM_WIRE_CONTROL_SIG_LEN;
    if (n < want)
        return refuse(m, why, "truncated");
    if (n > want)
        return refuse(m, why, "trailing bytes");
    const uint8_t *s = b + SIM_WIRE_CONTROL_LEN_AT + 4;
    if (s[len - 1] != 0u || memchr(s, 0, len - 1) != NULL)
        return refuse(m, why, "scenario not a NUL-terminated string");
    const int got = hc_sim_control_t_decode(buf, 0, (int)n, m);
    if (got < 0 || (size_t)got != n) {   /* not reached after the checks above */
        hc_sim_control_t_decode_cleanup(m);
        return refuse(m, why, "does not decode");
    }
    return 0;
}
