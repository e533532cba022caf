/*
 * sim_wire.h - checks of the sim's inbound LCM payloads before lcm-gen's decoder sees them.
 *
 * lcm-gen 1.5.3's C decoder of a string (lcm_coretypes.h __string_decode_array) mallocs the
 * int32 length read from the wire before it knows the payload holds that many bytes (a
 * negative or 2 GiB length is passed to malloc as it is), leaks that block when the payload
 * then turns out shorter, and does not check that the string ends in NUL. Of the types the
 * sim consumes only hc.sim_control_t has a variable-length field (ARM_COMMAND and
 * WRIST_CONFIG are fixed-size: their decoders never allocate), so SIM_CONTROL goes through
 * sim_wire_decode_control and never reaches the generated decoder unchecked.
 */
#ifndef HC_SIM_WIRE_H
#define HC_SIM_WIRE_H

#include <stddef.h>

#include "hc_sim_control_t.h"

/* Longest sim_control_t.scenario, bytes without the NUL (documented in lcmtypes/
 * sim_control_t.lcm); a longer one is refused before anything is allocated. */
#define SIM_CONTROL_SCENARIO_MAX 255

/* Offset of the scenario length (int32, big-endian) in a SIM_CONTROL payload: fingerprint,
 * utime, seq (8 bytes each), command (1). The string's bytes follow it. */
#define SIM_WIRE_CONTROL_LEN_AT 25

/* Bytes after the scenario string: the hc.signature_t (key id, counter, mac; hal_sign.h). */
#define SIM_WIRE_CONTROL_SIG_LEN 25

/* Decodes one SIM_CONTROL payload of n bytes (its signature is checked before, by
 * hal_sign_check: this is the decoder's own guard). It is accepted only if it is exactly one
 * hc.sim_control_t: the fingerprint matches, the scenario length L is in
 * [1, SIM_CONTROL_SCENARIO_MAX + 1] (the NUL included), n = 29 + L + 25, and the string's last byte
 * is its only NUL. Then returns 0 with *m decoded (m->scenario allocated, at most
 * SIM_CONTROL_SCENARIO_MAX + 1 bytes: release it with hc_sim_control_t_decode_cleanup).
 * Otherwise returns -1, *m is zeroed, nothing is allocated, and *why (if why is not NULL)
 * names the reason in a few words (static storage). */
int sim_wire_decode_control(const void *buf, size_t n, hc_sim_control_t *m, const char **why);

#endif
