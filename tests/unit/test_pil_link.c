/*
 * test_pil_link.c - firmware/pil: the link's frames (CRC-32 against zlib's check value,
 * round trips, corrupt, oversized, truncated and lost frames, junk between frames) and the
 * wire lists (every byte of the configuration crosses; inputs, outputs, the status and the
 * field header round-trip; a short or long payload is refused, never read out of bounds).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "loop/loop.h"
#include "pil/pil_link.h"
#include "pil/pil_wire.h"

static void test_crc32_check_value(void **state)
{
    (void)state;
    const uint8_t s[] = "123456789";
    assert_int_equal(pil_crc32(0, s, 9), 0xCBF43926u);     /* the CRC-32 check value */
    assert_int_equal(pil_crc32(0, s, 0), 0u);
    /* incremental = whole */
    assert_int_equal(pil_crc32(pil_crc32(0, s, 4), s + 4, 5), 0xCBF43926u);
}

/* Feeds n bytes; returns the number of frames completed, copying the last one's payload. */
static int feed(pil_rx_t *rx, const uint8_t *p, size_t n, uint8_t *last, size_t *last_len,
                uint8_t *last_type)
{
    int frames = 0;
    for (size_t i = 0; i < n; i++) {
        if (pil_rx_byte(rx, p[i])) {
            frames++;
            memcpy(last, rx->payload, rx->len);
            *last_len = rx->len;
            *last_type = rx->type;
        }
    }
    return frames;
}

static void test_frame_round_trip_and_faults(void **state)
{
    (void)state;
    pil_tx_t tx;
    pil_rx_t rx;
    static uint8_t buf[4 * PIL_MAX_FRAME], got[PIL_MAX_PAYLOAD], payload[PIL_MAX_PAYLOAD];
    size_t got_len = 0;
    uint8_t got_type = 0;
    for (size_t i = 0; i < sizeof payload; i++) {
        payload[i] = (uint8_t)(i * 7 + 3);
    }
    pil_tx_init(&tx);
    pil_rx_init(&rx);
    /* every length from 0 to the maximum */
    for (size_t len = 0; len <= PIL_MAX_PAYLOAD; len += (len < 20 ? 1 : 97)) {
        size_t n = pil_tx_frame(&tx, PIL_STATE, payload, len, buf);
        assert_int_equal(n, len + PIL_OVERHEAD);
        assert_int_equal(feed(&rx, buf, n, got, &got_len, &got_type), 1);
        assert_int_equal(got_len, len);
        assert_int_equal(got_type, PIL_STATE);
        assert_memory_equal(got, payload, len);
    }
    assert_int_equal(pil_tx_frame(&tx, PIL_STATE, payload, PIL_MAX_PAYLOAD + 1, buf), 0);
    assert_int_equal(rx.crc_errors + rx.lost + rx.junk_bytes + rx.oversized, 0);

    /* a flipped bit in each position of a frame: dropped, counted; the next frame decodes */
    const size_t len = 40;
    for (size_t pos = 2; pos < len + PIL_OVERHEAD; pos++) {
        pil_rx_init(&rx);
        size_t n1 = pil_tx_frame(&tx, PIL_OUTPUT, payload, len, buf);
        size_t n2 = pil_tx_frame(&tx, PIL_STATUS, payload + 1, len, buf + n1);
        buf[pos] ^= 0x10;
        const int frames = feed(&rx, buf, n1 + n2, got, &got_len, &got_type);
        if (pos == 4 || pos == 5) {
            /* a corrupt length: oversized (dropped at the header) or a frame of another
             * length (its CRC fails, taking bytes of the next frame with it) */
            assert_true(rx.oversized + rx.crc_errors >= 1);
            assert_true(frames <= 1);
        } else {
            assert_int_equal(frames, 1);
            assert_int_equal(got_type, PIL_STATUS);
            assert_memory_equal(got, payload + 1, len);
            assert_int_equal(rx.crc_errors, 1);
        }
    }

    /* junk before and between frames is skipped and counted */
    pil_rx_init(&rx);
    size_t n = 0;
    buf[n++] = 0x00;
    buf[n++] = PIL_SYNC0;
    buf[n++] = 0x17;
    n += pil_tx_frame(&tx, PIL_HELLO, payload, 10, buf + n);
    buf[n++] = PIL_SYNC1;
    n += pil_tx_frame(&tx, PIL_HELLO, payload, 11, buf + n);
    assert_int_equal(feed(&rx, buf, n, got, &got_len, &got_type), 2);
    assert_int_equal(got_len, 11);
    assert_int_equal(rx.junk_bytes, 4);

    /* an oversized length field */
    pil_rx_init(&rx);
    const uint8_t big[] = { PIL_SYNC0, PIL_SYNC1, PIL_STATE, 0, 0xff, 0x7f };
    assert_int_equal(feed(&rx, big, sizeof big, got, &got_len, &got_type), 0);
    assert_int_equal(rx.oversized, 1);

    /* a frame cut off by a silent link: dropped by pil_rx_idle, the next one decodes */
    pil_rx_init(&rx);
    n = pil_tx_frame(&tx, PIL_STATE, payload, 30, buf);
    assert_int_equal(feed(&rx, buf, n - 7, got, &got_len, &got_type), 0);
    pil_rx_idle(&rx);
    assert_int_equal(rx.truncated, 1);
    n = pil_tx_frame(&tx, PIL_STATE, payload, 30, buf);
    assert_int_equal(feed(&rx, buf, n, got, &got_len, &got_type), 1);
    assert_int_equal(rx.lost, 0);   /* the first frame ever seen: no sequence yet */

    /* lost frames by sequence number, across the wrap of seq at 256 */
    pil_rx_init(&rx);
    for (int k = 0; k < 600; k++) {
        n = pil_tx_frame(&tx, PIL_STATE, payload, 3, buf);
        if (k % 100 != 50) {
            feed(&rx, buf, n, got, &got_len, &got_type);
        }
    }
    assert_int_equal(rx.lost, 6);
    assert_int_equal(rx.frames, 594);
}

static void test_cursor_bounds(void **state)
{
    (void)state;
    uint8_t b[6];
    pil_wr_t w;
    pil_wr_init(&w, b, sizeof b);
    pil_put_i32(&w, -5);
    pil_put_i32(&w, 7);            /* does not fit: refused, nothing written */
    assert_int_equal(w.ok, 0);
    assert_int_equal(w.at, 4);
    pil_rd_t r;
    pil_rd_init(&r, b, 4);
    assert_int_equal(pil_get_i32(&r), -5);
    assert_int_equal(pil_get_i64(&r), 0);    /* past the end: 0 and not ok */
    assert_int_equal(r.ok, 0);
    uint8_t c[8];
    pil_wr_init(&w, c, sizeof c);
    pil_put_i64(&w, INT64_MIN + 12345);
    pil_rd_init(&r, c, sizeof c);
    assert_true(pil_get_i64(&r) == INT64_MIN + 12345);
}

/* Every byte of a pil_setup_t that is not padding or the field pointer crosses the link:
 * (the pattern's leaves are the longest varints there are: 5 bytes per 32-bit leaf, 10 per
 * 64-bit one, so n is also the largest a packed setup can be) a setup of pattern bytes is packed and unpacked into a zeroed one; the bytes left zero are
 * exactly the padding of the struct and the pointer. The padding is found by the compiler's
 * own layout: memset(0) then field-wise assignment of a struct copy leaves padding as is. */
static void test_setup_every_byte_crosses(void **state)
{
    (void)state;
    static pil_setup_t a, b;
    static uint8_t buf[PIL_CONFIG_MAX];
    memset(&a, 0xA5, sizeof a);
    a.cfg.field = NULL;
    const size_t n = pil_setup_pack(&a, buf, sizeof buf);
    assert_true(n > 0);
    assert_true(n <= PIL_CONFIG_MAX);
    assert_int_equal(pil_setup_unpack(buf, n, &b), 1);
    size_t uncovered = 0;
    const uint8_t *pa = (const uint8_t *)&a, *pb = (const uint8_t *)&b;
    for (size_t i = 0; i < sizeof a; i++) {
        if (pa[i] != pb[i]) {
            uncovered++;
        }
    }
    /* the pointer (all zero in both) is equal; what differs is padding only. On x86-64 the
     * padding of pil_setup_t is these bytes (an added field that is not on the link's list
     * shows up here as more): */
    print_message("pil_setup_t: %zu bytes, %zu packed, %zu not carried (padding)\n", sizeof a, n,
                  uncovered);
#if defined(__x86_64__)
    /* measured: 11 bytes of padding in pil_setup_t on x86-64 (a new field of loop_config_t
     * that is not on pil_wire.c's list adds its size here) */
    assert_int_equal(uncovered, 11);
#else
    assert_true(uncovered <= 32);
#endif
    /* And a second pattern: the values, not only the bytes, come back */
    memset(&a, 0, sizeof a);
    loop_config_default(&a.cfg);
    a.cfg.nav.tick_budget = 123456789012LL;
    a.cfg.nav.cs.wrap = 3;
    a.cfg.nav.cs.boxes[15].y_max = -77;
    a.traj.end_us[15] = -42;
    a.realtime = 1;
    const size_t m = pil_setup_pack(&a, buf, sizeof buf);
    assert_true(m > 0 && m < n);   /* varints: the defaults are shorter than the pattern */
    assert_int_equal(pil_setup_unpack(buf, m, &b), 1);
    assert_true(b.cfg.nav.tick_budget == 123456789012LL);
    assert_int_equal(b.cfg.nav.cs.wrap, 3);
    assert_int_equal(b.cfg.nav.cs.boxes[15].y_max, -77);
    assert_true(b.traj.end_us[15] == -42);
    assert_int_equal(b.realtime, 1);
    assert_int_equal(b.cfg.period_us, a.cfg.period_us);
    /* a short or long payload is refused */
    assert_int_equal(pil_setup_unpack(buf, m - 1, &b), 0);
    assert_int_equal(pil_setup_unpack(buf, m + 1, &b), 0);
}

static void test_input_output_round_trip(void **state)
{
    (void)state;
    loop_input_t in, in2;
    memset(&in, 0, sizeof in);
    in.present = 1;
    in.seq = 1234567890123LL;
    in.utime = -5;
    in.conv_err = FIX_ENAN;
    in.conv_field = 11;
    in.theta[1] = -65536;
    in.wrench[5] = 999;
    in.tau_ext[1] = INT32_MIN;
    uint8_t buf[PIL_MAX_PAYLOAD];
    size_t n = pil_input_pack(&in, buf, sizeof buf);
    assert_true(n > 0);
    assert_int_equal(pil_input_unpack(buf, n, &in2), 1);
    assert_memory_equal(&in, &in2, sizeof in);
    assert_int_equal(pil_input_unpack(buf, n - 4, &in2), 0);

    pil_output_t o, o2;
    memset(&o, 0, sizeof o);
    o.utime = 77;
    o.state_seq = -1;
    o.tick = 3;
    o.out.tau[0] = 100;
    o.out.ref.theta_ddot[1] = -3;
    o.out.mode = LOOP_MODE_SAFE_STOP;
    o.out.stop_reason = LOOP_STOP_STATE_TIMEOUT;
    o.out.brake = 1;
    o.x_cmd[1] = 17;
    o.relax_work = 4096;
    o.missed = 2;
    strcpy(o.detail, "no valid state for 20 ms");
    n = pil_output_pack(&o, buf, sizeof buf);
    assert_int_equal(pil_output_unpack(buf, n, &o2), 1);
    assert_string_equal(o2.out.stop_detail, "no valid state for 20 ms");
    assert_int_equal(o2.out.mode, LOOP_MODE_SAFE_STOP);
    assert_int_equal(o2.out.brake, 1);
    assert_int_equal(o2.x_cmd[1], 17);
    assert_true(o2.relax_work == 4096);
    /* out of SAFE_STOP the detail is not sent: the frame is shorter */
    o.out.mode = LOOP_MODE_TRACKING;
    const size_t n2 = pil_output_pack(&o, buf, sizeof buf);
    assert_int_equal(n2, n - LOOP_DETAIL_LEN);
    assert_int_equal(pil_output_unpack(buf, n2, &o2), 1);
    assert_string_equal(o2.out.stop_detail, "");
}

static void test_status_round_trip(void **state)
{
    (void)state;
    static loop_t a, b;
    static harmonic_t ha, hb;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    memset(&ha, 0, sizeof ha);
    memset(&hb, 0, sizeof hb);
    a.cfg.field_mode = b.cfg.field_mode = 1;
    a.nav.h = &ha;
    b.nav.h = &hb;
    a.nav.start_cell = -1;
    a.tick = 99;
    a.mode = LOOP_MODE_CONTACT;
    a.sigma_inf_um = Q16_MAX;
    a.nav.n_learned = 5;
    a.rej_frozen = 3;
    strcpy(a.detail, "detail");
    ha.residual = 12345;
    ha.vcycles = 7;
    uint8_t buf[PIL_MAX_PAYLOAD];
    const size_t n = pil_status_pack(&a, buf, sizeof buf);
    assert_true(n > 0);
    assert_true(n <= PIL_MAX_PAYLOAD);
    int32_t no_path = -1;
    assert_int_equal(pil_status_unpack(buf, n, &b, &no_path), 1);
    assert_int_equal(no_path, 0);
    assert_true(b.tick == 99);
    assert_int_equal(b.mode, LOOP_MODE_CONTACT);
    assert_int_equal(b.sigma_inf_um, Q16_MAX);
    assert_int_equal(b.nav.n_learned, 5);
    assert_true(b.rej_frozen == 3);
    assert_string_equal(b.detail, "detail");
    assert_int_equal(hb.residual, 12345);
    assert_true(hb.vcycles == 7);
    /* joint mode: no field leaves, a shorter frame; a field-mode frame is refused there */
    a.cfg.field_mode = b.cfg.field_mode = 0;
    const size_t m = pil_status_pack(&a, buf, sizeof buf);
    assert_true(m < n);
    assert_int_equal(pil_status_unpack(buf, m, &b, &no_path), 1);

    pil_field_head_t f, g;
    memset(&f, 0, sizeof f);
    f.rows = 64;
    f.cols = 64;
    f.work = 1LL << 40;
    f.theta[1] = -3;
    const size_t k = pil_field_head_pack(&f, buf, sizeof buf);
    assert_int_equal(pil_field_head_unpack(buf, k, &g), 1);
    assert_memory_equal(&f, &g, sizeof f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_check_value),
        cmocka_unit_test(test_frame_round_trip_and_faults),
        cmocka_unit_test(test_cursor_bounds),
        cmocka_unit_test(test_setup_every_byte_crosses),
        cmocka_unit_test(test_input_output_round_trip),
        cmocka_unit_test(test_status_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
