/*
 * fuzz_operator_stop.c - the firmware's OPERATOR_STOP receive path (firmware/hal/hal_opstop.c
 * on_stop): the signature check of firmware/hal/hal_sign.c on raw bytes (fingerprint, length,
 * key id, MAC, counter rules), then lcm-gen's hc_operator_stop_t decoder. A random input
 * practically never carries a valid MAC, so the decoder also runs on every input (it is what
 * a key holder's malformed message would reach). Fixed-size type: it never allocates.
 */
#include "fuzz_util.h"
#include "hal/hal_sign.h"
#include "hc_operator_stop_t.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    static hal_sign_key_t key;
    static hal_sign_rx_t rx;
    static int ready;
    if (!ready) {
        uint8_t raw[HAL_SIGN_KEY_LEN];
        for (int i = 0; i < HAL_SIGN_KEY_LEN; i++)
            raw[i] = (uint8_t)i;
        char err[100];
        FUZZ_CHECK(hal_sign_init(err, sizeof err) == 0);
        hal_sign_key_set(&key, raw);
        hal_sign_rx_init(&rx, &key, "OPERATOR_STOP", __hc_operator_stop_t_get_hash());
        ready = 1;
    }
    if (n > 1u << 20)
        return 0;
    const int64_t before = rx.accepted + hal_sign_rejected_total(&rx);
    const hal_sign_reason_t r = hal_sign_check(&rx, data, n);
    FUZZ_CHECK(rx.accepted + hal_sign_rejected_total(&rx) == before + 1);   /* always counted */
    FUZZ_CHECK(r == HAL_SIGN_OK || (r >= 0 && r < HAL_SIGN_NREASONS));
    hc_operator_stop_t msg;
    memset(&msg, 0, sizeof msg);
    fuzz_count_mallocs();
    const size_t mallocs = fuzz_mallocs;
    const int got = hc_operator_stop_t_decode(data, 0, (int)n, &msg);
    FUZZ_CHECK(fuzz_mallocs == mallocs);
    if (got < 0 || (size_t)got != n)
        return 0;
    FUZZ_ROUNDTRIP(operator_stop_t, &msg, data, n);
    hc_operator_stop_t_decode_cleanup(&msg);
    return 0;
}
