/*
 * test_sim_wire.c - SIM_CONTROL's pre-decode check (sim/sim_wire.h): a wire string length
 * beyond the documented maximum, negative, or 2 GiB is refused before anything is allocated;
 * the longest allowed string, truncation, trailing bytes, a missing or early NUL, another
 * type's fingerprint; the 25-byte signature trailer after the string (firmware/hal/hal_sign.h:
 * checked before, not here). Regression of the fuzz finding (tests/fuzz/corpus/fuzz_sim_control/
 * regress-huge-length).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "../../sim/sim_wire.h"
#include "hc_arm_command_t.h"

/* Encodes a sim_control_t with a scenario of len 'x' bytes into buf; returns the size. */
static int encode(uint8_t *buf, int cap, int len)
{
    char s[1024];
    memset(s, 'x', (size_t)len);
    s[len] = '\0';
    hc_sim_control_t m;
    memset(&m, 0, sizeof m);
    m.utime = 7;
    m.seq = 3;
    m.command = HC_SIM_CONTROL_T_CMD_QUIT;
    m.scenario = s;
    const int n = hc_sim_control_t_encode(buf, 0, cap, &m);
    assert_int_equal(n, SIM_WIRE_CONTROL_LEN_AT + 4 + len + 1 + SIM_WIRE_CONTROL_SIG_LEN);
    return n;
}

static void set_len(uint8_t *buf, uint32_t len)
{
    buf[SIM_WIRE_CONTROL_LEN_AT] = (uint8_t)(len >> 24);
    buf[SIM_WIRE_CONTROL_LEN_AT + 1] = (uint8_t)(len >> 16);
    buf[SIM_WIRE_CONTROL_LEN_AT + 2] = (uint8_t)(len >> 8);
    buf[SIM_WIRE_CONTROL_LEN_AT + 3] = (uint8_t)len;
}

static void refused(const uint8_t *buf, size_t n, const char *reason)
{
    hc_sim_control_t m;
    const char *why = NULL;
    memset(&m, 0x5a, sizeof m);
    assert_int_equal(sim_wire_decode_control(buf, n, &m, &why), -1);
    assert_null(m.scenario);          /* nothing allocated */
    assert_non_null(why);
    assert_string_equal(why, reason);
}

static void test_valid_and_longest_scenario_decode(void **state)
{
    (void)state;
    uint8_t buf[1024];
    const int lens[] = {0, 1, 20, SIM_CONTROL_SCENARIO_MAX};
    for (size_t i = 0; i < sizeof lens / sizeof lens[0]; i++) {
        const int n = encode(buf, sizeof buf, lens[i]);
        hc_sim_control_t m;
        assert_int_equal(sim_wire_decode_control(buf, (size_t)n, &m, NULL), 0);
        assert_int_equal(m.command, HC_SIM_CONTROL_T_CMD_QUIT);
        assert_true(m.seq == 3 && m.utime == 7);
        assert_int_equal((int)strlen(m.scenario), lens[i]);
        hc_sim_control_t_decode_cleanup(&m);
    }
}

static void test_huge_negative_and_over_max_lengths_refused_before_alloc(void **state)
{
    (void)state;
    uint8_t buf[1024];
    const int n = encode(buf, sizeof buf, 20);
    const uint32_t bad[] = {0u, 0x7fffffffu, 0x80000000u, 0xffffffffu,
                            SIM_CONTROL_SCENARIO_MAX + 2u, 100000u};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        set_len(buf, bad[i]);
        refused(buf, (size_t)n, "scenario length out of range");
    }
    /* one over the maximum, with the bytes really there */
    const int n2 = encode(buf, sizeof buf, SIM_CONTROL_SCENARIO_MAX + 1);
    refused(buf, (size_t)n2, "scenario length out of range");
}

static void test_truncated_trailing_nul_and_fingerprint_refused(void **state)
{
    (void)state;
    uint8_t buf[1024];
    const int n = encode(buf, sizeof buf, 20);
    refused(buf, (size_t)n - 1, "truncated");
    refused(buf, 10, "truncated");
    refused(buf, 0, "truncated");
    buf[n] = 0;
    refused(buf, (size_t)n + 1, "trailing bytes");
    const int end = n - 1 - SIM_WIRE_CONTROL_SIG_LEN;   /* the string's last byte */
    buf[end] = 'x';                           /* no NUL at the end */
    refused(buf, (size_t)n, "scenario not a NUL-terminated string");
    buf[end] = 0;
    buf[SIM_WIRE_CONTROL_LEN_AT + 4 + 5] = 0; /* an early NUL */
    refused(buf, (size_t)n, "scenario not a NUL-terminated string");
    hc_arm_command_t c;
    memset(&c, 0, sizeof c);
    const int nc = hc_arm_command_t_encode(buf, 0, sizeof buf, &c);
    refused(buf, (size_t)nc, "fingerprint mismatch");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_and_longest_scenario_decode),
        cmocka_unit_test(test_huge_negative_and_over_max_lengths_refused_before_alloc),
        cmocka_unit_test(test_truncated_trailing_nul_and_fingerprint_refused),
    };
    return cmocka_run_group_tests_name("sim_wire", tests, NULL, NULL);
}
