/*
 * test_fixed_trig_tables.c - the compressed tables of fixed/fixed_trig.c, entry by entry.
 *
 * fixed_trig.c stores SIN_Q30[k] = round(2^30 sin(k pi / 512)), k = 0..256, as its even
 * entries plus int8 corrections of a midpoint prediction, and ATAN_Q30[i] =
 * round(2^30 atan(i / 512)), i = 0..512, as anchors, cell midpoints and int8 remainders.
 * The error-bound tests of test_fixed_trig.c cannot see a one-LSB slip of an entry (2^-30
 * against a q16 result rounded to 2^-16), so this file includes fixed_trig.c itself (its
 * decoders are static) and compares every decoded entry with the definition, computed in
 * long double (64-bit mantissa: the values are ~2^30, so the reference is good to ~1e-10
 * LSB, far from any rounding tie). Linking: this object defines all of fixed_trig.o's
 * symbols, so the archive's copy is not pulled in.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "fixed/fixed_trig.c"

static const long double PI_L = 3.14159265358979323846264338327950288L;

static int64_t round_q30(long double v)
{
    return (int64_t)llroundl(ldexpl(v, 30));
}

/* cell_sin_cos(idx) gives SIN_Q30[idx] and SIN_Q30[256 - idx] for idx in 0..255: all 257
 * entries (the last, sin(pi/2) = 2^30, as the cosine of cell 0). */
static void sin_table_entries_are_round_2p30_sin(void **state)
{
    (void)state;
    int64_t expect[257];
    for (int k = 0; k <= 256; k++) {
        expect[k] = round_q30(sinl((long double)k * PI_L / 512.0L));
    }
    assert_int_equal(expect[256], (int64_t)1 << 30);
    for (uint32_t idx = 0; idx < 256u; idx++) {
        int64_t sa = 0, ca = 0;
        cell_sin_cos(idx, &sa, &ca);
        assert_int_equal(sa, expect[idx]);
        assert_int_equal(ca, expect[256u - idx]);
    }
}

static void atan_table_entries_are_round_2p30_atan(void **state)
{
    (void)state;
    for (uint32_t i = 0; i <= 512u; i++) {
        assert_int_equal((int64_t)atan_q30(i), round_q30(atanl((long double)i / 512.0L)));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sin_table_entries_are_round_2p30_sin),
        cmocka_unit_test(atan_table_entries_are_round_2p30_atan),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
