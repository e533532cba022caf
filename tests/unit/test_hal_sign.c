/*
 * test_hal_sign.c - signed control messages (firmware/hal/hal_sign.h): HMAC-SHA256 against
 * RFC 4231's known answers (full and truncated to 128 bits), the channel-bound truncated MAC
 * and the key id against Python's hmac / hashlib (vectors printed by
 *   python3 -c "import hmac,hashlib; k=bytes(range(32)); c=bytes((7*i+3)&255 for i in range(40));
 *               print(hmac.new(k, b'SIM_CONTROL\0'+c, hashlib.sha256).digest()[:16].hex())"),
 * sealing a real hc.sim_control_t, each receiver rule (unsigned, key id, MAC, replay, stale,
 * another channel's signature), the counter's monotonicity, and the key file's checks.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "hal/hal_sign.h"
#include "hc_operator_stop_t.h"
#include "hc_sim_control_t.h"

static void hex(const char *s, uint8_t *out, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        unsigned v = 0;
        assert_int_equal(sscanf(s + 2 * i, "%2x", &v), 1);
        out[i] = (uint8_t)v;
    }
}

/* RFC 4231 section 4: test cases 1, 2, 6 (full HMAC-SHA-256) and 5 (truncated to 128 bits). */
static void test_hmac_rfc4231_known_answers(void **state)
{
    (void)state;
    uint8_t key[131], want[32], got[32];
    memset(key, 0x0b, 20);
    hal_sign_hmac_sha256(key, 20, (const uint8_t *)"Hi There", 8, got);
    hex("b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7", want, 32);
    assert_memory_equal(got, want, 32);

    const char *d2 = "what do ya want for nothing?";
    hal_sign_hmac_sha256((const uint8_t *)"Jefe", 4, (const uint8_t *)d2, strlen(d2), got);
    hex("5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843", want, 32);
    assert_memory_equal(got, want, 32);

    memset(key, 0x0c, 20);
    const char *d5 = "Test With Truncation";
    hal_sign_hmac_sha256(key, 20, (const uint8_t *)d5, strlen(d5), got);
    hex("a3b6167473100ee06e0c796c2955552b", want, 16);
    assert_memory_equal(got, want, 16);

    memset(key, 0xaa, 131);
    const char *d6 = "Test Using Larger Than Block-Size Key - Hash Key First";
    hal_sign_hmac_sha256(key, 131, (const uint8_t *)d6, strlen(d6), got);
    hex("60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54", want, 32);
    assert_memory_equal(got, want, 32);
}

static void test_key(hal_sign_key_t *k)
{
    uint8_t raw[HAL_SIGN_KEY_LEN];
    for (int i = 0; i < HAL_SIGN_KEY_LEN; i++) {
        raw[i] = (uint8_t)i;
    }
    memset(k, 0, sizeof *k);
    hal_sign_key_set(k, raw);
}

/* The channel-bound, truncated MAC and the key id, as Python's hmac/hashlib compute them. */
static void test_mac_matches_python_hmac(void **state)
{
    (void)state;
    hal_sign_key_t k;
    test_key(&k);
    assert_int_equal(k.id, 99);   /* hashlib.sha256(bytes(range(32))).digest()[0] */
    uint8_t cov[40], mac[16];
    for (int i = 0; i < 40; i++) {
        cov[i] = (uint8_t)((7 * i + 3) & 255);
    }
    const uint8_t want_sc[16] = { 0xc4, 0x23, 0x6f, 0x9e, 0xe6, 0x17, 0xb1, 0xb7,
                                  0x17, 0x07, 0xfd, 0x3f, 0x26, 0x2b, 0x60, 0xce };
    const uint8_t want_os[16] = { 0xd4, 0x86, 0x23, 0x4e, 0xb5, 0x9e, 0x3c, 0x8a,
                                  0x87, 0x87, 0x78, 0xef, 0xf1, 0x86, 0xa7, 0x39 };
    hal_sign_mac(&k, "SIM_CONTROL", cov, sizeof cov, mac);
    assert_memory_equal(mac, want_sc, 16);
    hal_sign_mac(&k, "OPERATOR_STOP", cov, sizeof cov, mac);
    assert_memory_equal(mac, want_os, 16);
}

/* A sealed hc.sim_control_t: 25 trailer bytes at the end of what lcm-gen encodes. */
static int encode_control(uint8_t *buf, int cap)
{
    hc_sim_control_t m;
    memset(&m, 0, sizeof m);
    m.utime = 1;
    m.seq = 2;
    m.command = HC_SIM_CONTROL_T_CMD_PAUSE;
    m.scenario = (char *)"x";
    return hc_sim_control_t_encode(buf, 0, cap, &m);
}

typedef struct {
    hal_sign_key_t key;
    hal_sign_tx_t tx;
    hal_sign_rx_t rx;
    uint8_t buf[128];
    int n;
} fx_t;

static int setup(void **state)
{
    static fx_t f;
    memset(&f, 0, sizeof f);
    test_key(&f.key);
    hal_sign_tx_init(&f.tx, &f.key);
    hal_sign_rx_init(&f.rx, &f.key, "SIM_CONTROL", __hc_sim_control_t_get_hash());
    f.n = encode_control(f.buf, sizeof f.buf);
    assert_int_equal(f.n, 8 + 8 + 8 + 1 + 4 + 2 + HAL_SIGN_TRAILER_LEN);
    *state = &f;
    return 0;
}

static void test_seal_then_accept_and_decode(void **state)
{
    fx_t *f = *state;
    assert_int_equal(hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n), 0);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_OK);
    assert_int_equal(f->rx.accepted, 1);
    hc_sim_control_t m;
    assert_int_equal(hc_sim_control_t_decode(f->buf, 0, f->n, &m), f->n);
    assert_int_equal(m.sig.key_id, (int8_t)f->key.id);
    assert_int_equal(m.sig.counter, f->rx.last);
    assert_int_equal(m.command, HC_SIM_CONTROL_T_CMD_PAUSE);
    hc_sim_control_t_decode_cleanup(&m);
}

static void test_replayed_counter_rejected(void **state)
{
    fx_t *f = *state;
    hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n);
    uint8_t first[128];
    memcpy(first, f->buf, (size_t)f->n);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_OK);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_REPLAY);
    hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n);      /* a newer one */
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_OK);
    assert_int_equal(hal_sign_check(&f->rx, first, (size_t)f->n), HAL_SIGN_REPLAY);  /* older */
    assert_int_equal(f->rx.accepted, 2);
    assert_int_equal(f->rx.rejected[HAL_SIGN_REPLAY], 2);
}

/* Two seals within one 10 us tick still get increasing counters. */
static void test_seal_counter_strictly_increases(void **state)
{
    fx_t *f = *state;
    int64_t prev = -1;
    for (int i = 0; i < 1000; i++) {
        hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n);
        assert_true(f->tx.last > prev);
        prev = f->tx.last;
        assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_OK);
    }
    assert_int_equal(f->rx.accepted, 1000);
}

static void test_forged_altered_mac_rejected(void **state)
{
    fx_t *f = *state;
    hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n);
    for (int at = 0; at < f->n; at++) {     /* any single changed byte */
        if (at == f->n - HAL_SIGN_TRAILER_LEN) {
            continue;                       /* the key id: its own reason, below */
        }
        uint8_t b[128];
        memcpy(b, f->buf, (size_t)f->n);
        b[at] ^= 0x01;
        const hal_sign_reason_t r = hal_sign_check(&f->rx, b, (size_t)f->n);
        assert_int_equal(r, at < 8 ? HAL_SIGN_UNSIGNED : HAL_SIGN_MAC);
    }
    assert_int_equal(f->rx.accepted, 0);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_OK);
}

static void test_unsigned_short_and_foreign_type_rejected(void **state)
{
    fx_t *f = *state;
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_UNSIGNED); /* id 0 */
    hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, 32), HAL_SIGN_UNSIGNED);           /* short */
    assert_int_equal(hal_sign_check(&f->rx, f->buf, 0), HAL_SIGN_UNSIGNED);
    hc_operator_stop_t s;
    memset(&s, 0, sizeof s);
    uint8_t b[64];
    const int n = hc_operator_stop_t_encode(b, 0, sizeof b, &s);
    hal_sign_seal(&f->tx, "SIM_CONTROL", b, (size_t)n);     /* valid MAC, another type */
    assert_int_equal(hal_sign_check(&f->rx, b, (size_t)n), HAL_SIGN_UNSIGNED);
    assert_int_equal(f->rx.rejected[HAL_SIGN_UNSIGNED], 4);
    assert_int_equal(hal_sign_rejected_total(&f->rx), 4);
}

static void test_wrong_key_id_and_other_key_rejected(void **state)
{
    fx_t *f = *state;
    hal_sign_key_t other;
    uint8_t raw[HAL_SIGN_KEY_LEN];
    memset(raw, 0x5a, sizeof raw);
    hal_sign_key_set(&other, raw);
    assert_int_not_equal(other.id, f->key.id);
    hal_sign_tx_t tx2;
    hal_sign_tx_init(&tx2, &other);
    hal_sign_seal(&tx2, "SIM_CONTROL", f->buf, (size_t)f->n);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_KEY_ID);
    f->buf[f->n - HAL_SIGN_TRAILER_LEN] = f->key.id;            /* our id, their MAC */
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_MAC);
}

/* A genuine signature for another channel does not verify here. */
static void test_other_channel_signature_rejected(void **state)
{
    fx_t *f = *state;
    hal_sign_seal(&f->tx, "SIM_CONTROL_2", f->buf, (size_t)f->n);
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_MAC);
    hal_sign_seal(&f->tx, "SIM_CONTRO", f->buf, (size_t)f->n);   /* a prefix of the name */
    assert_int_equal(hal_sign_check(&f->rx, f->buf, (size_t)f->n), HAL_SIGN_MAC);
    assert_int_equal(f->rx.rejected[HAL_SIGN_MAC], 2);
}

/* Counter window: 60 s before the receiver started, 60 s after now. */
static void test_stale_counter_rejected(void **state)
{
    fx_t *f = *state;
    const int64_t now = f->rx.start;
    const int64_t cases[][2] = {
        { now - HAL_SIGN_WINDOW - 1, HAL_SIGN_STALE },
        { now - HAL_SIGN_WINDOW, HAL_SIGN_OK },
        { now + HAL_SIGN_WINDOW + 1, HAL_SIGN_STALE },
        { now + HAL_SIGN_WINDOW, HAL_SIGN_OK },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        f->tx.last = cases[i][0] - 1;      /* seal uses max(now, last + 1): force the value */
        if (cases[i][0] - 1 < hal_sign_now()) {
            /* an old counter: write it by hand and sign */
            uint8_t *t = f->buf + f->n - HAL_SIGN_TRAILER_LEN;
            t[0] = f->key.id;
            for (int b = 0; b < 8; b++) {
                t[1 + b] = (uint8_t)((uint64_t)cases[i][0] >> (56 - 8 * b));
            }
            hal_sign_mac(&f->key, "SIM_CONTROL", f->buf, (size_t)f->n - 16, f->buf + f->n - 16);
        } else {
            hal_sign_seal(&f->tx, "SIM_CONTROL", f->buf, (size_t)f->n);
        }
        f->rx.last = -1;
        assert_int_equal(hal_sign_check_at(&f->rx, f->buf, (size_t)f->n, now), cases[i][1]);
    }
    assert_int_equal(f->rx.rejected[HAL_SIGN_STALE], 2);
}

static void test_reason_names(void **state)
{
    (void)state;
    assert_string_equal(hal_sign_reason_name(HAL_SIGN_UNSIGNED), "unsigned");
    assert_string_equal(hal_sign_reason_name(HAL_SIGN_KEY_ID), "key_id");
    assert_string_equal(hal_sign_reason_name(HAL_SIGN_MAC), "mac");
    assert_string_equal(hal_sign_reason_name(HAL_SIGN_REPLAY), "replay");
    assert_string_equal(hal_sign_reason_name(HAL_SIGN_STALE), "stale");
    assert_string_equal(hal_sign_reason_name(HAL_SIGN_OK), "ok");
}

/* ---- key file ---------------------------------------------------------------------------- */

static char g_dir[64];

static int key_setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/test_hal_sign.XXXXXX");
    assert_non_null(mkdtemp(g_dir));
    return 0;
}

static int key_teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    assert_int_equal(system(cmd), 0);
    return 0;
}

static void write_file(const char *path, const void *data, size_t n, mode_t mode)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    fclose(f);
    assert_int_equal(chmod(path, mode), 0);
}

static void test_key_generated_on_first_use_mode_0600(void **state)
{
    (void)state;
    char path[128], err[300];
    snprintf(path, sizeof path, "%s/a/b/bus.key", g_dir);
    hal_sign_key_t k1, k2;
    assert_int_equal(hal_sign_key_load(path, 0, &k1, err, sizeof err), -1);   /* missing */
    assert_non_null(strstr(err, "No such file"));
    assert_int_equal(hal_sign_key_load(path, 1, &k1, err, sizeof err), 0);
    assert_int_equal(k1.created, 1);
    struct stat sb;
    assert_int_equal(stat(path, &sb), 0);
    assert_int_equal(sb.st_mode & 0777, 0600);
    assert_int_equal(sb.st_size, HAL_SIGN_KEY_LEN);
    assert_int_equal(hal_sign_key_load(path, 1, &k2, err, sizeof err), 0);   /* same key again */
    assert_int_equal(k2.created, 0);
    assert_memory_equal(k1.key, k2.key, HAL_SIGN_KEY_LEN);
    assert_int_equal(k1.id, k2.id);
    uint8_t zero[HAL_SIGN_KEY_LEN] = { 0 };
    assert_memory_not_equal(k1.key, zero, HAL_SIGN_KEY_LEN);
}

static void test_bad_key_files_refused(void **state)
{
    (void)state;
    char path[128], err[300];
    hal_sign_key_t k;
    uint8_t raw[64] = { 1 };
    snprintf(path, sizeof path, "%s/k", g_dir);

    write_file(path, raw, 31, 0600);                          /* wrong size */
    assert_int_equal(hal_sign_key_load(path, 1, &k, err, sizeof err), -1);
    assert_non_null(strstr(err, "31 bytes; expected exactly 32"));
    write_file(path, raw, 33, 0600);
    assert_int_equal(hal_sign_key_load(path, 1, &k, err, sizeof err), -1);
    assert_non_null(strstr(err, "33 bytes"));

    write_file(path, raw, 32, 0644);                          /* others may read it */
    assert_int_equal(hal_sign_key_load(path, 1, &k, err, sizeof err), -1);
    assert_non_null(strstr(err, "mode 0644"));
    assert_int_equal(chmod(path, 0640), 0);
    assert_int_equal(hal_sign_key_load(path, 1, &k, err, sizeof err), -1);
    assert_int_equal(chmod(path, 0400), 0);                   /* read-only for the owner: ok */
    assert_int_equal(hal_sign_key_load(path, 1, &k, err, sizeof err), 0);

    char link_path[140];
    snprintf(link_path, sizeof link_path, "%s/link", g_dir);  /* a symlink is not followed */
    assert_int_equal(symlink(path, link_path), 0);
    assert_int_equal(hal_sign_key_load(link_path, 1, &k, err, sizeof err), -1);
    assert_non_null(strstr(err, link_path));

    assert_int_equal(hal_sign_key_load(g_dir, 1, &k, err, sizeof err), -1);   /* a directory */
    assert_non_null(strstr(err, "not a regular file"));

    if (geteuid() != 0) {                                     /* root reads anything */
        assert_int_equal(chmod(path, 0000), 0);
        assert_int_equal(hal_sign_key_load(path, 1, &k, err, sizeof err), -1);
        assert_non_null(strstr(err, "Permission denied"));
    }
}

static void test_key_path_precedence(void **state)
{
    (void)state;
    char out[HAL_SIGN_PATH_MAX], err[200];
    setenv("HC_BUS_KEY", "/env/key", 1);
    setenv("XDG_CONFIG_HOME", "/xdg", 1);
    setenv("HOME", "/home/u", 1);
    assert_int_equal(hal_sign_key_path("/arg/key", out, sizeof out, err, sizeof err), 0);
    assert_string_equal(out, "/arg/key");
    assert_int_equal(hal_sign_key_path(NULL, out, sizeof out, err, sizeof err), 0);
    assert_string_equal(out, "/env/key");
    unsetenv("HC_BUS_KEY");
    assert_int_equal(hal_sign_key_path("", out, sizeof out, err, sizeof err), 0);
    assert_string_equal(out, "/xdg/harmonic-compliance/bus.key");
    unsetenv("XDG_CONFIG_HOME");
    assert_int_equal(hal_sign_key_path(NULL, out, sizeof out, err, sizeof err), 0);
    assert_string_equal(out, "/home/u/.config/harmonic-compliance/bus.key");
    unsetenv("HOME");
    assert_int_equal(hal_sign_key_path(NULL, out, sizeof out, err, sizeof err), -1);
    assert_non_null(strstr(err, "--bus-key"));
    char longp[HAL_SIGN_PATH_MAX + 10];
    memset(longp, 'a', sizeof longp - 1);
    longp[0] = '/';
    longp[sizeof longp - 1] = '\0';
    assert_int_equal(hal_sign_key_path(longp, out, sizeof out, err, sizeof err), -1);
}

int main(void)
{
    char err[100];
    if (hal_sign_init(err, sizeof err) != 0) {
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hmac_rfc4231_known_answers),
        cmocka_unit_test(test_mac_matches_python_hmac),
        cmocka_unit_test_setup(test_seal_then_accept_and_decode, setup),
        cmocka_unit_test_setup(test_replayed_counter_rejected, setup),
        cmocka_unit_test_setup(test_seal_counter_strictly_increases, setup),
        cmocka_unit_test_setup(test_forged_altered_mac_rejected, setup),
        cmocka_unit_test_setup(test_unsigned_short_and_foreign_type_rejected, setup),
        cmocka_unit_test_setup(test_wrong_key_id_and_other_key_rejected, setup),
        cmocka_unit_test_setup(test_other_channel_signature_rejected, setup),
        cmocka_unit_test_setup(test_stale_counter_rejected, setup),
        cmocka_unit_test(test_reason_names),
        cmocka_unit_test_setup_teardown(test_key_generated_on_first_use_mode_0600, key_setup,
                                        key_teardown),
        cmocka_unit_test_setup_teardown(test_bad_key_files_refused, key_setup, key_teardown),
        cmocka_unit_test(test_key_path_precedence),
    };
    return cmocka_run_group_tests_name("hal_sign", tests, NULL, NULL);
}
