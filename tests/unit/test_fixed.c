/*
 * test_fixed.c - fixed/fixed.c: saturating q16 arithmetic, rounding, square
 * roots, the binary64 wire conversion and the saturation counter.
 *
 * Saturation and rounding cases are exact tables (MIN, MAX, +-1 LSB, carry
 * and tie boundaries). Random cases are checked against a double reference:
 * an unsaturated mul/div/sqrt result is within TOL_ROUND_LSB of the exact
 * value (round to nearest; the ties-away-from-zero rule is pinned by tables).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "fixed/fixed.h"

/* 0.5 LSB plus the double reference's own rounding (products up to 2^62 are
 * rounded to 53 bits in the reference: 2^-7 LSB at most). */
#define TOL_ROUND_LSB (0.5 + 1.0 / 128.0)
#define N_RANDOM 200000

/* Deterministic xorshift64* generator (no libc rand: reproducible everywhere). */

/* A q16 with a random magnitude scale (2^0 .. 2^31 LSB), so small and large
 * values are both well represented. */
static q16_t rng_q16(rng_t *r)
{
    uint64_t v = rng_next(r);
    unsigned bits = (unsigned)(v >> 59);        /* 0..31 */
    uint32_t m = (uint32_t)v & (bits >= 31u ? 0xFFFFFFFFu : ((1u << (bits + 1u)) - 1u));
    return (q16_t)m;                            /* two's complement reinterpretation */
}

static double qd(q16_t x)
{
    return (double)x * LSB;
}

static uint64_t dbits(double d)
{
    uint64_t b;
    memcpy(&b, &d, sizeof b);
    return b;
}

static double bitsd(uint64_t b)
{
    double d;
    memcpy(&d, &b, sizeof d);
    return d;
}

typedef struct {
    q16_t a, b, expect;
    uint32_t sat;       /* expected saturation events (0 or 1) */
} binop_case_t;

static void run_binop_table(const binop_case_t *t, size_t n,
                            q16_t (*op)(q16_t, q16_t, fix_sat_t *), const char *name)
{
    size_t i;
    for (i = 0; i < n; i++) {
        fix_sat_t sat = { 0 };
        q16_t r = op(t[i].a, t[i].b, &sat);
        if (r != t[i].expect || sat.count != t[i].sat) {
            fail_msg("%s row %zu: (%ld, %ld) -> %ld sat %u, expected %ld sat %u", name, i,
                     (long)t[i].a, (long)t[i].b, (long)r, sat.count, (long)t[i].expect, t[i].sat);
        }
    }
}

static void sadd_saturates_at_limits_and_keeps_carries(void **state)
{
    static const binop_case_t t[] = {
        { Q16_MAX, 1, Q16_MAX, 1 },
        { Q16_MAX, Q16_MAX, Q16_MAX, 1 },
        { Q16_MAX - 1, 1, Q16_MAX, 0 },
        { Q16_MAX, 0, Q16_MAX, 0 },
        { Q16_MIN, -1, Q16_MIN, 1 },
        { Q16_MIN, Q16_MIN, Q16_MIN, 1 },
        { Q16_MIN + 1, -1, Q16_MIN, 0 },
        { Q16_MIN, Q16_MAX, -1, 0 },
        { 0x0000FFFF, 1, Q16_ONE, 0 },          /* carry out of the fraction */
        { 0x7FFF0000, 0x0000FFFF, Q16_MAX, 0 },
        { 0x7FFF0000, 0x00010000, Q16_MAX, 1 }, /* integer part overflows by exactly 1 LSB */
        { -1, 1, 0, 0 },
        { -Q16_ONE, -Q16_ONE, Q16_INT(-2), 0 },
    };
    (void)state;
    run_binop_table(t, sizeof t / sizeof t[0], q16_sadd, "sadd");
}

static void ssub_saturates_at_limits_including_zero_minus_min(void **state)
{
    static const binop_case_t t[] = {
        { Q16_MIN, 1, Q16_MIN, 1 },
        { Q16_MIN + 1, 1, Q16_MIN, 0 },
        { Q16_MAX, -1, Q16_MAX, 1 },
        { Q16_MAX - 1, -1, Q16_MAX, 0 },
        { 0, Q16_MIN, Q16_MAX, 1 },             /* -MIN does not exist */
        { -1, Q16_MIN, Q16_MAX, 0 },
        { 0, Q16_MAX, Q16_MIN + 1, 0 },
        { -1, Q16_MAX, Q16_MIN, 0 },
        { -2, Q16_MAX, Q16_MIN, 1 },
        { Q16_ONE, 1, 0x0000FFFF, 0 },          /* borrow into the fraction */
        { Q16_MAX, Q16_MIN, Q16_MAX, 1 },
        { Q16_MIN, Q16_MAX, Q16_MIN, 1 },
    };
    (void)state;
    run_binop_table(t, sizeof t / sizeof t[0], q16_ssub, "ssub");
}

static void sneg_and_sabs_saturate_only_min(void **state)
{
    static const struct { q16_t x, neg, abs; uint32_t sat; } t[] = {
        { Q16_MIN, Q16_MAX, Q16_MAX, 1 },
        { Q16_MIN + 1, Q16_MAX, Q16_MAX, 0 },
        { Q16_MAX, Q16_MIN + 1, Q16_MAX, 0 },
        { 0, 0, 0, 0 },
        { -1, 1, 1, 0 },
        { 1, -1, 1, 0 },
        { -Q16_ONE, Q16_ONE, Q16_ONE, 0 },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        fix_sat_t s1 = { 0 }, s2 = { 0 };
        assert_int_equal(q16_sneg(t[i].x, &s1), t[i].neg);
        assert_int_equal(q16_sabs(t[i].x, &s2), t[i].abs);
        assert_int_equal(s1.count, t[i].sat);
        assert_int_equal(s2.count, t[i].sat);
    }
}

static void smul_table_saturation_and_ties_away_from_zero(void **state)
{
    static const binop_case_t t[] = {
        { Q16_MAX, Q16_MAX, Q16_MAX, 1 },
        { Q16_MIN, Q16_MIN, Q16_MAX, 1 },
        { Q16_MIN, Q16_MAX, Q16_MIN, 1 },
        { Q16_MIN, Q16_ONE, Q16_MIN, 0 },
        { Q16_MIN, -Q16_ONE, Q16_MAX, 1 },
        { Q16_MAX, Q16_ONE, Q16_MAX, 0 },
        { Q16_MAX, -Q16_ONE, -Q16_MAX, 0 },
        { Q16_INT(256), Q16_INT(128), Q16_MAX, 1 },     /* 32768: one LSB past MAX */
        { Q16_INT(-256), Q16_INT(128), Q16_MIN, 0 },    /* -32768 = MIN exactly */
        { Q16_INT(181), Q16_INT(181), Q16_INT(32761), 0 },
        { 1, 1, 0, 0 },                 /* 2^-32 rounds to 0 */
        { 1, Q16_HALF, 1, 0 },          /* exactly 0.5 LSB: away from zero */
        { -1, Q16_HALF, -1, 0 },
        { 1, -Q16_HALF, -1, 0 },
        { 1, Q16_HALF - 1, 0, 0 },      /* just below the tie */
        { -1, Q16_HALF - 1, 0, 0 },
        { 3, Q16_HALF, 2, 0 },          /* 1.5 LSB -> 2, not to even */
        { 5, Q16_HALF, 3, 0 },          /* 2.5 LSB -> 3 */
        { -5, Q16_HALF, -3, 0 },
        { 0, Q16_MIN, 0, 0 },
    };
    (void)state;
    run_binop_table(t, sizeof t / sizeof t[0], q16_smul, "smul");
}

static void smul_random_within_half_lsb_of_double(void **state)
{
    rng_t r = { 0x1234567887654321ull };
    int i;
    double worst = 0.0;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        fix_sat_t sat = { 0 };
        q16_t a = rng_q16(&r), b = rng_q16(&r);
        double exact = qd(a) * qd(b);
        q16_t p = q16_smul(a, b, &sat);
        if (exact >= qd(Q16_MAX) + 0.5 * LSB) {
            assert_int_equal(p, Q16_MAX);
            assert_int_equal(sat.count, 1);
        } else if (exact < qd(Q16_MIN) - 0.5 * LSB) {
            assert_int_equal(p, Q16_MIN);
            assert_int_equal(sat.count, 1);
        } else if (fabs(exact) < 32767.0) {
            double e = fabs(qd(p) - exact) / LSB;
            if (e > worst) {
                worst = e;
            }
            assert_int_equal(sat.count, 0);
        }
    }
    print_message("smul: max error %.4f LSB over %d random pairs\n", worst, N_RANDOM);
    assert_true(worst <= TOL_ROUND_LSB);
}

static void smac2_single_rounding_and_no_int64_overflow(void **state)
{
    fix_sat_t sat = { 0 };
    (void)state;
    /* two 0.5 LSB products: one rounding gives 1, two roundings would give 2 */
    assert_int_equal(q16_smac2(1, Q16_HALF, 1, Q16_HALF, &sat), 1);
    assert_int_equal(q16_smac2(-1, Q16_HALF, -1, Q16_HALF, &sat), -1);
    /* 0.5 + (-0.5) LSB = 0 exactly */
    assert_int_equal(q16_smac2(1, Q16_HALF, -1, Q16_HALF, &sat), 0);
    assert_int_equal(sat.count, 0);
    /* the only int64 overflow of the raw sum: 2^62 + 2^62 */
    assert_int_equal(q16_smac2(Q16_MIN, Q16_MIN, Q16_MIN, Q16_MIN, &sat), Q16_MAX);
    assert_int_equal(sat.count, 1);
    assert_int_equal(q16_smac2(Q16_MIN, Q16_MIN, Q16_MAX, Q16_MAX, &sat), Q16_MAX);
    assert_int_equal(sat.count, 2);
    assert_int_equal(q16_smac2(Q16_MIN, Q16_MAX, Q16_MIN, Q16_MAX, &sat), Q16_MIN);
    assert_int_equal(sat.count, 3);
    /* huge cancellation is exact: MAX^2 - MAX^2 */
    assert_int_equal(q16_smac2(Q16_MAX, Q16_MAX, Q16_MAX, -Q16_MAX, &sat), 0);
    /* MIN^2 + MAX*MIN = 2^31 (Q30.32) = 0.5 exactly, in range */
    assert_int_equal(q16_smac2(Q16_MIN, Q16_MIN, Q16_MAX, Q16_MIN, &sat), Q16_HALF);
    assert_int_equal(q16_smac2(Q16_MIN, Q16_MIN, Q16_MIN, Q16_MAX, &sat), Q16_HALF);
    assert_int_equal(sat.count, 3);
    /* 1.0 * 1.0 + 2.0 * 3.0 */
    assert_int_equal(q16_smac2(Q16_ONE, Q16_ONE, Q16_INT(2), Q16_INT(3), &sat), Q16_INT(7));
    assert_int_equal(sat.count, 3);
}

static void sdot_exact_accumulation_survives_int64_overflow_of_partials(void **state)
{
    q16_t a[64] = { 0 }, b[64] = { 0 };
    fix_sat_t sat = { 0 };
    int i;
    (void)state;
    assert_int_equal(q16_sdot(a, b, 0, &sat), 0);
    /* 32 terms of +MAX^2 then 32 of -MAX^2: the running sum of a naive int64
     * loop would reach 32 * 2^62 = 2^67 and wrap; the exact answer is 0 */
    for (i = 0; i < 64; i++) {
        a[i] = Q16_MAX;
        b[i] = (i < 32) ? Q16_MAX : -Q16_MAX;
    }
    assert_int_equal(q16_sdot(a, b, 64, &sat), 0);
    assert_int_equal(sat.count, 0);
    b[63] = 0;        /* now the sum is +MAX^2: saturates once */
    assert_int_equal(q16_sdot(a, b, 64, &sat), Q16_MAX);
    assert_int_equal(sat.count, 1);
    for (i = 0; i < 64; i++) {
        b[i] = Q16_MIN;
    }
    assert_int_equal(q16_sdot(a, b, 64, &sat), Q16_MIN);
    assert_int_equal(sat.count, 2);
    /* three 0.5 LSB products: 1.5 -> 2 ; negatives -1.5 -> -2; 2.5 -> 3 */
    for (i = 0; i < 5; i++) {
        a[i] = 1;
        b[i] = Q16_HALF;
    }
    assert_int_equal(q16_sdot(a, b, 3, &sat), 2);
    assert_int_equal(q16_sdot(a, b, 5, &sat), 3);
    for (i = 0; i < 5; i++) {
        b[i] = -Q16_HALF;
    }
    assert_int_equal(q16_sdot(a, b, 3, &sat), -2);
    assert_int_equal(q16_sdot(a, b, 1, &sat), -1);
    assert_int_equal(q16_sdot(a, b, 2, &sat), -1);
    assert_int_equal(sat.count, 2);
}

static void sdot_random_within_half_lsb_of_double(void **state)
{
    rng_t r = { 42 };
    q16_t a[64], b[64];
    int trial;
    double worst = 0.0;
    (void)state;
    for (trial = 0; trial < 2000; trial++) {
        size_t n = (size_t)(1u + rng_next(&r) % 64u);
        size_t i;
        long double exact = 0.0L;   /* 64-bit mantissa on x86: enough here */
        fix_sat_t sat = { 0 };
        q16_t d;
        for (i = 0; i < n; i++) {
            a[i] = (q16_t)((int32_t)rng_next(&r) >> 10);    /* |a| < 32 */
            b[i] = (q16_t)((int32_t)rng_next(&r) >> 10);
            exact += (long double)a[i] * (long double)b[i];
        }
        d = q16_sdot(a, b, n, &sat);
        exact /= 65536.0L;          /* in LSB */
        assert_int_equal(sat.count, 0);
        if (fabsl((long double)d - exact) > (long double)worst) {
            worst = (double)fabsl((long double)d - exact);
        }
    }
    print_message("sdot: max error %.4f LSB\n", worst);
    assert_true(worst <= TOL_ROUND_LSB);
}

static void div_by_zero_returns_edivzero_and_leaves_out_unaltered(void **state)
{
    static const q16_t nums[] = { 0, 1, -1, Q16_ONE, Q16_MAX, Q16_MIN };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof nums / sizeof nums[0]; i++) {
        fix_sat_t sat = { 0 };
        q16_t out = 12345;
        assert_int_equal(q16_div(nums[i], 0, &out, &sat), FIX_EDIVZERO);
        assert_int_equal(out, 12345);
        assert_int_equal(sat.count, 0);
    }
}

static void div_table_saturation_and_rounding(void **state)
{
    static const struct { q16_t a, b, expect; fix_err_t err; uint32_t sat; } t[] = {
        { Q16_MAX, 1, Q16_MAX, FIX_ESAT, 1 },
        { Q16_MIN, 1, Q16_MIN, FIX_ESAT, 1 },
        { Q16_MIN, -1, Q16_MAX, FIX_ESAT, 1 },
        { Q16_MIN, -Q16_ONE, Q16_MAX, FIX_ESAT, 1 },   /* 32768 */
        { Q16_MIN, Q16_ONE, Q16_MIN, FIX_OK, 0 },
        { Q16_MAX, Q16_ONE, Q16_MAX, FIX_OK, 0 },
        { Q16_MAX, -Q16_ONE, -Q16_MAX, FIX_OK, 0 },
        { Q16_INT(16384), Q16_HALF, Q16_MAX, FIX_ESAT, 1 },
        { Q16_INT(-16384), Q16_HALF, Q16_MIN, FIX_OK, 0 },
        { Q16_MAX, Q16_MAX, Q16_ONE, FIX_OK, 0 },
        { Q16_MIN, Q16_MIN, Q16_ONE, FIX_OK, 0 },
        { 1, Q16_INT(2), 1, FIX_OK, 0 },       /* 0.5 LSB: away from zero */
        { -1, Q16_INT(2), -1, FIX_OK, 0 },
        { 1, Q16_INT(-2), -1, FIX_OK, 0 },
        { 3, Q16_INT(2), 2, FIX_OK, 0 },       /* 1.5 -> 2 */
        { 5, Q16_INT(2), 3, FIX_OK, 0 },       /* 2.5 -> 3 */
        { 1, Q16_INT(3), 0, FIX_OK, 0 },
        { 2, Q16_INT(3), 1, FIX_OK, 0 },
        { Q16_ONE, Q16_INT(3), 21845, FIX_OK, 0 },
        { -Q16_ONE, Q16_INT(3), -21845, FIX_OK, 0 },
        { Q16_INT(2), Q16_INT(3), 43691, FIX_OK, 0 },
        { 0, Q16_MIN, 0, FIX_OK, 0 },
        { 1, Q16_MAX, 0, FIX_OK, 0 },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        fix_sat_t sat = { 0 };
        q16_t out = 777;
        fix_err_t e = q16_div(t[i].a, t[i].b, &out, &sat);
        if (e != t[i].err || out != t[i].expect || sat.count != t[i].sat) {
            fail_msg("div row %zu: %ld / %ld -> %ld err %d sat %u", i, (long)t[i].a,
                     (long)t[i].b, (long)out, (int)e, sat.count);
        }
    }
}

static void div_random_within_half_lsb_of_double(void **state)
{
    rng_t r = { 99 };
    int i;
    double worst = 0.0;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        fix_sat_t sat = { 0 };
        q16_t a = rng_q16(&r), b = rng_q16(&r), out = 0;
        double exact;
        fix_err_t e;
        if (b == 0) {
            continue;
        }
        exact = qd(a) / qd(b);
        e = q16_div(a, b, &out, &sat);
        if (fabs(exact) < 32767.0) {
            double err = fabs(qd(out) - exact) / LSB;
            assert_int_equal(e, FIX_OK);
            if (err > worst) {
                worst = err;
            }
        } else if (exact > 32768.0) {
            assert_int_equal(e, FIX_ESAT);
            assert_int_equal(out, Q16_MAX);
            assert_int_equal(sat.count, 1);
        } else if (exact < -32769.0) {
            assert_int_equal(e, FIX_ESAT);
            assert_int_equal(out, Q16_MIN);
        }
    }
    print_message("div: max error %.4f LSB over %d random pairs\n", worst, N_RANDOM);
    assert_true(worst <= TOL_ROUND_LSB);
}

static void sqrt_negative_is_edomain_and_out_unaltered(void **state)
{
    q16_t out = 4242;
    (void)state;
    assert_int_equal(q16_sqrt(-1, &out), FIX_EDOMAIN);
    assert_int_equal(q16_sqrt(Q16_MIN, &out), FIX_EDOMAIN);
    assert_int_equal(out, 4242);
}

static void sqrt_exactly_rounded_table_and_sweep(void **state)
{
    q16_t out = 0;
    int64_t x;
    (void)state;
    assert_int_equal(q16_sqrt(0, &out), FIX_OK);
    assert_int_equal(out, 0);
    assert_int_equal(q16_sqrt(Q16_ONE, &out), FIX_OK);
    assert_int_equal(out, Q16_ONE);
    assert_int_equal(q16_sqrt(1, &out), FIX_OK);         /* sqrt(2^-16) = 2^-8 */
    assert_int_equal(out, 256);
    assert_int_equal(q16_sqrt(2, &out), FIX_OK);         /* 362.04 */
    assert_int_equal(out, 362);
    assert_int_equal(q16_sqrt(Q16_INT(4), &out), FIX_OK);
    assert_int_equal(out, Q16_INT(2));
    assert_int_equal(q16_sqrt(Q16_MAX, &out), FIX_OK);   /* 181.02 */
    assert_int_equal(out, 11863283);
    /* exact rounding: (2r - 1)^2 < 4 X < (2r + 1)^2 with X = x * 2^16 */
    for (x = 0; x <= Q16_MAX; x += 997) {
        uint64_t big = (uint64_t)x << 16, r;
        assert_int_equal(q16_sqrt((q16_t)x, &out), FIX_OK);
        r = (uint64_t)out;
        if (r > 0) {
            assert_true((2 * r - 1) * (2 * r - 1) < 4 * big);
        }
        assert_true(4 * big < (2 * r + 1) * (2 * r + 1));
    }
}

static void isqrt_floor_at_perfect_square_boundaries(void **state)
{
    static const struct { uint64_t x; uint32_t r; } t[] = {
        { 0, 0 }, { 1, 1 }, { 2, 1 }, { 3, 1 }, { 4, 2 }, { 8, 2 }, { 9, 3 },
        { 0xFFFFFFFFFFFFFFFFull, 0xFFFFFFFFu },
        { 0xFFFFFFFE00000001ull, 0xFFFFFFFFu },        /* (2^32 - 1)^2 */
        { 0xFFFFFFFE00000000ull, 0xFFFFFFFEu },        /* one below */
        { 1ull << 62, 1u << 31 },
        { (1ull << 62) - 1, (1u << 31) - 1 },
    };
    rng_t r = { 7 };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        assert_int_equal(fix_isqrt_u64(t[i].x), t[i].r);
    }
    for (i = 0; i < 100000; i++) {
        uint64_t x = rng_next(&r) >> (rng_next(&r) % 64u);
        uint64_t s = fix_isqrt_u64(x);
        assert_true(s * s <= x);
        assert_true(x - s * s <= 2 * s);               /* x < (s + 1)^2 */
    }
}

static void rshift_round_ties_away_and_extremes(void **state)
{
    static const struct { int64_t x; unsigned sh; int64_t r; } t[] = {
        { 3, 1, 2 }, { -3, 1, -2 }, { 1, 1, 1 }, { -1, 1, -1 },
        { 2, 2, 1 }, { -2, 2, -1 }, { 1, 2, 0 }, { -1, 2, 0 }, { 5, 2, 1 }, { 6, 2, 2 },
        { INT64_MIN, 62, -2 }, { INT64_MAX, 62, 2 }, { INT64_MAX, 1, 1ll << 62 },
        { INT64_MIN, 1, -(1ll << 62) }, { 0x17FFF, 16, 1 }, { 0x18000, 16, 2 },
        { -0x18000, 16, -2 },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        assert_int_equal(fix_rshift_round_s64(t[i].x, t[i].sh), t[i].r);
    }
}

static void narrowing_helper_saturates_and_tolerates_null_counter(void **state)
{
    fix_sat_t sat = { 0 };
    (void)state;
    assert_int_equal(q16_sat_from_q32_16(INT32_MAX, &sat), Q16_MAX);
    assert_int_equal(q16_sat_from_q32_16(INT32_MIN, &sat), Q16_MIN);
    assert_int_equal(sat.count, 0);
    assert_int_equal(q16_sat_from_q32_16((int64_t)INT32_MAX + 1, &sat), Q16_MAX);
    assert_int_equal(q16_sat_from_q32_16((int64_t)INT32_MIN - 1, &sat), Q16_MIN);
    assert_int_equal(q16_sat_from_q32_16(INT64_MAX, &sat), Q16_MAX);
    assert_int_equal(q16_sat_from_q32_16(INT64_MIN, &sat), Q16_MIN);
    assert_int_equal(sat.count, 4);
    assert_int_equal(q16_sat_from_q32_16(INT64_MIN, NULL), Q16_MIN);
    assert_int_equal(q16_smul(Q16_MAX, Q16_MAX, NULL), Q16_MAX);
}

static void clamp_bounds_inclusive(void **state)
{
    (void)state;
    assert_int_equal(q16_clamp(5, -3, 4), 4);
    assert_int_equal(q16_clamp(-5, -3, 4), -3);
    assert_int_equal(q16_clamp(4, -3, 4), 4);
    assert_int_equal(q16_clamp(-3, -3, 4), -3);
    assert_int_equal(q16_clamp(0, -3, 4), 0);
    assert_int_equal(q16_clamp(Q16_MIN, Q16_MIN, Q16_MAX), Q16_MIN);
    assert_int_equal(q16_clamp(Q16_MAX, Q16_MIN, Q16_MAX), Q16_MAX);
}

static void saturation_counter_counts_each_clip_exactly_and_wraps(void **state)
{
    fix_sat_t sat = { 0 };
    q16_t out;
    int i;
    (void)state;
    for (i = 0; i < 10; i++) {
        (void)q16_sadd(Q16_MAX, 1, &sat);      /* clips */
        (void)q16_sadd(Q16_MAX, -1, &sat);     /* does not */
        (void)q16_smul(Q16_INT(200), Q16_INT(200), &sat);   /* clips */
        (void)q16_div(Q16_ONE, 0, &out, &sat); /* error, not a clip */
        (void)q16_div(Q16_MAX, Q16_HALF, &out, &sat);       /* clips */
        (void)q16_sneg(Q16_MIN + 1, &sat);     /* does not */
    }
    assert_int_equal(sat.count, 30);
    sat.count = UINT32_MAX;
    (void)q16_ssub(Q16_MIN, 1, &sat);
    assert_int_equal(sat.count, 0);
}

static void wire_nan_and_inf_are_enan_out_unaltered(void **state)
{
    static const uint64_t t[] = {
        0x7FF8000000000000ull,  /* quiet NaN */
        0x7FF0000000000001ull,  /* signalling NaN */
        0xFFF8000000000000ull,  /* negative NaN */
        0x7FFFFFFFFFFFFFFFull,
        0x7FF0000000000000ull,  /* +Inf */
        0xFFF0000000000000ull,  /* -Inf */
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        q16_t out = 31337;
        assert_int_equal(q16_from_f64_bits(t[i], &out), FIX_ENAN);
        assert_int_equal(out, 31337);
    }
    {
        q16_t out = 31337;
        assert_int_equal(q16_from_f64_bits(dbits(nan("")), &out), FIX_ENAN);
        assert_int_equal(q16_from_f64_bits(dbits(-HUGE_VAL), &out), FIX_ENAN);
        assert_int_equal(out, 31337);
    }
}

static void wire_out_of_range_is_erange_with_half_lsb_edges(void **state)
{
    static const struct { double d; fix_err_t err; q16_t q; } t[] = {
        { 1e10, FIX_ERANGE, 0 },
        { -1e10, FIX_ERANGE, 0 },
        { 1e300, FIX_ERANGE, 0 },
        { -1.7976931348623157e308, FIX_ERANGE, 0 },
        { 32768.0, FIX_ERANGE, 0 },
        { -32768.0, FIX_OK, Q16_MIN },
        { 32767.0 + 65535.0 / 65536.0, FIX_OK, Q16_MAX },
        { 32767.0 + 65535.5 / 65536.0, FIX_ERANGE, 0 },        /* MAX + 0.5 LSB rounds out */
        { 32767.0 + 65535.49 / 65536.0, FIX_OK, Q16_MAX },
        { -32768.0 - 0.5 / 65536.0, FIX_ERANGE, 0 },           /* MIN - 0.5 LSB: away */
        { -32768.0 - 0.49 / 65536.0, FIX_OK, Q16_MIN },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        q16_t out = 99;
        fix_err_t e = q16_from_f64_bits(dbits(t[i].d), &out);
        if (e != t[i].err || (e == FIX_OK && out != t[i].q) || (e != FIX_OK && out != 99)) {
            fail_msg("row %zu: %.17g -> err %d out %ld", i, t[i].d, (int)e, (long)out);
        }
    }
}

static void wire_zero_negative_zero_and_subnormals_give_zero(void **state)
{
    static const uint64_t t[] = {
        0x0000000000000000ull,  /* +0 */
        0x8000000000000000ull,  /* -0 */
        0x0000000000000001ull,  /* smallest subnormal */
        0x800FFFFFFFFFFFFFull,  /* largest negative subnormal */
        0x0010000000000000ull,  /* DBL_MIN (normal) */
        0x8010000000000000ull,
        0x3BF0000000000000ull,  /* 2^-64 */
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        q16_t out = 5;
        assert_int_equal(q16_from_f64_bits(t[i], &out), FIX_OK);
        assert_int_equal(out, 0);
    }
}

static void wire_half_lsb_ties_round_away_from_zero(void **state)
{
    static const struct { double lsb; q16_t q; } t[] = {
        { 0.5, 1 }, { -0.5, -1 }, { 1.5, 2 }, { 2.5, 3 }, { -2.5, -3 },
        { 0.49999999999, 0 }, { -0.49999999999, 0 }, { 0.50000000001, 1 },
        { 65536.5, 65537 }, { 65535.5, 65536 }, { 0.25, 0 }, { 0.75, 1 },
        { 1e-300, 0 },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        q16_t out = 77;
        assert_int_equal(q16_from_f64_bits(dbits(t[i].lsb * LSB), &out), FIX_OK);
        if (out != t[i].q) {
            fail_msg("%.17g LSB -> %ld, expected %ld", t[i].lsb, (long)out, (long)t[i].q);
        }
    }
}

static void wire_random_doubles_match_round_half_away(void **state)
{
    rng_t r = { 2024 };
    int i;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        /* uniform in [-32768, 32768) at a random scale */
        double d = ((double)(int64_t)rng_next(&r) / 9223372036854775808.0) * 32768.0 /
                   (double)(1ull << (rng_next(&r) % 40u));
        double ref = round(d * 65536.0);   /* round(): halfway cases away from zero */
        q16_t out = 0;
        assert_int_equal(q16_from_f64_bits(dbits(d), &out), FIX_OK);
        if ((double)out != ref) {
            fail_msg("%.17g -> %ld, expected %.0f", d, (long)out, ref);
        }
    }
}

static void wire_q16_to_f64_is_exact_and_round_trips(void **state)
{
    static const q16_t edge[] = { 0, 1, -1, Q16_MAX, Q16_MIN, Q16_ONE, -Q16_ONE, Q16_HALF,
                                  Q16_PI, 0x7FFF0000, (q16_t)0x80000001 };
    rng_t r = { 5 };
    size_t i;
    (void)state;
    assert_int_equal(q16_to_f64_bits(0), 0u);           /* +0.0 */
    for (i = 0; i < sizeof edge / sizeof edge[0] + (size_t)N_RANDOM; i++) {
        q16_t x = i < sizeof edge / sizeof edge[0] ? edge[i] : (q16_t)(uint32_t)rng_next(&r);
        q16_t back = 0;
        uint64_t b = q16_to_f64_bits(x);
        if (bitsd(b) != (double)x * LSB) {
            fail_msg("%ld -> %.17g", (long)x, bitsd(b));
        }
        assert_int_equal(q16_from_f64_bits(b, &back), FIX_OK);
        assert_int_equal(back, x);
    }
}

/* exp(-num/den) in Q30 against binary64: <= 2 LSB below x = 1/16 (no squaring),
 * <= 2^(k+1) LSB after k squarings, over a sweep of x in (0, 16]; refusals. */
static void exp_neg_ratio_q30_matches_double_within_stated_lsb(void **state)
{
    (void)state;
    double worst_small = 0.0, worst_any = 0.0;
    for (int64_t num = 0; num <= 16000; num += 7) {
        const int64_t den = 1000;
        int64_t out = -1;
        assert_int_equal(fix_exp_neg_ratio_q30(num, den, &out), FIX_OK);
        const double x = (double)num / (double)den;
        const double ref = exp(-x) * 1073741824.0;
        const double err = fabs((double)out - ref);
        int k = 0;
        for (double y = x; y >= 1.0 / 16.0; y /= 2.0) {
            k++;
        }
        if (!(err <= ldexp(1.0, k + 1))) {
            fail_msg("x = %.6f: exp error %.2f LSB of Q30 (k = %d)", x, err, k);
        }
        if (k == 0 && err > worst_small) {
            worst_small = err;
        }
        if (err > worst_any) {
            worst_any = err;
        }
    }
    /* the tick's coefficient: P = 1 ms, T = 50 ms */
    int64_t a = 0;
    assert_int_equal(fix_exp_neg_ratio_q30(1000, 50000, &a), FIX_OK);
    assert_true(fabs((double)a - exp(-0.02) * 1073741824.0) <= 2.0);
    assert_int_equal(fix_exp_neg_ratio_q30(0, 5, &a), FIX_OK);
    assert_int_equal(a, (int64_t)1 << 30);
    print_message("exp_neg: worst %.2f LSB below x = 1/16, %.2f LSB overall\n", worst_small,
                  worst_any);
    int64_t keep = 12345;
    assert_int_equal(fix_exp_neg_ratio_q30(-1, 5, &keep), FIX_EDOMAIN);
    assert_int_equal(fix_exp_neg_ratio_q30(1, 0, &keep), FIX_EDOMAIN);
    assert_int_equal(fix_exp_neg_ratio_q30(17, 1, &keep), FIX_EDOMAIN);
    assert_int_equal(fix_exp_neg_ratio_q30((int64_t)1 << 31, (int64_t)1 << 30, &keep), FIX_EDOMAIN);
    assert_int_equal(keep, 12345);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sadd_saturates_at_limits_and_keeps_carries),
        cmocka_unit_test(ssub_saturates_at_limits_including_zero_minus_min),
        cmocka_unit_test(sneg_and_sabs_saturate_only_min),
        cmocka_unit_test(smul_table_saturation_and_ties_away_from_zero),
        cmocka_unit_test(smul_random_within_half_lsb_of_double),
        cmocka_unit_test(smac2_single_rounding_and_no_int64_overflow),
        cmocka_unit_test(sdot_exact_accumulation_survives_int64_overflow_of_partials),
        cmocka_unit_test(sdot_random_within_half_lsb_of_double),
        cmocka_unit_test(div_by_zero_returns_edivzero_and_leaves_out_unaltered),
        cmocka_unit_test(div_table_saturation_and_rounding),
        cmocka_unit_test(div_random_within_half_lsb_of_double),
        cmocka_unit_test(sqrt_negative_is_edomain_and_out_unaltered),
        cmocka_unit_test(sqrt_exactly_rounded_table_and_sweep),
        cmocka_unit_test(isqrt_floor_at_perfect_square_boundaries),
        cmocka_unit_test(rshift_round_ties_away_and_extremes),
        cmocka_unit_test(narrowing_helper_saturates_and_tolerates_null_counter),
        cmocka_unit_test(clamp_bounds_inclusive),
        cmocka_unit_test(saturation_counter_counts_each_clip_exactly_and_wraps),
        cmocka_unit_test(wire_nan_and_inf_are_enan_out_unaltered),
        cmocka_unit_test(wire_out_of_range_is_erange_with_half_lsb_edges),
        cmocka_unit_test(wire_zero_negative_zero_and_subnormals_give_zero),
        cmocka_unit_test(wire_half_lsb_ties_round_away_from_zero),
        cmocka_unit_test(wire_random_doubles_match_round_half_away),
        cmocka_unit_test(wire_q16_to_f64_is_exact_and_round_trips),
        cmocka_unit_test(exp_neg_ratio_q30_matches_double_within_stated_lsb),
    };
    return cmocka_run_group_tests_name("fixed", tests, NULL, NULL);
}
