/*
 * fixed.c - Q15.16 saturating arithmetic, rounding shifts, integer square
 * root and the IEEE-754 binary64 wire conversion (integer operations only).
 *
 * Conventions used throughout (see fixed.h):
 * - Rounding is to nearest, ties away from zero, done on magnitudes in
 *   unsigned arithmetic so that no signed overflow (undefined behaviour) and
 *   no right shift of a negative value (implementation-defined) occurs.
 * - Results are narrowed to q16 through q16_sat_from_q32_16(), the one
 *   saturating helper; every clip increments the caller's fix_sat_t.
 */
#include "fixed/fixed.h"

/* Magnitude of a signed 64-bit value as uint64 (|INT64_MIN| = 2^63 is fine). */
static uint64_t mag_u64(int64_t x)
{
    return x < 0 ? (uint64_t)0 - (uint64_t)x : (uint64_t)x;
}

/* Signed value from sign and magnitude; requires mag <= 2^63 (and mag < 2^63
 * when neg == 0). */
static int64_t from_mag(int neg, uint64_t mag)
{
    if (!neg) {
        return (int64_t)mag;
    }
    if (mag == ((uint64_t)1 << 63)) {
        return INT64_MIN;
    }
    return -(int64_t)mag;
}

static void count_sat(fix_sat_t *sat)
{
    if (sat != NULL) {
        sat->count++;   /* uint32_t: wraps at 2^32 by definition */
    }
}

/* The external definitions of the inline primitives of fixed.h (C99: an inline
 * definition plus one `extern` declaration in one translation unit). */
extern inline q16_t q16_sat_from_q32_16(int64_t x, fix_sat_t *sat);
extern inline int64_t fix_rshift_round_s64(int64_t x, unsigned shift);
extern inline q16_t q16_sadd(q16_t a, q16_t b, fix_sat_t *sat);
extern inline q16_t q16_ssub(q16_t a, q16_t b, fix_sat_t *sat);
extern inline q16_t q16_smul(q16_t a, q16_t b, fix_sat_t *sat);
extern inline q16_t q16_sneg(q16_t a, fix_sat_t *sat);
extern inline q16_t q16_sabs(q16_t a, fix_sat_t *sat);
extern inline unsigned fix_bitlen_u64(uint64_t x);
extern inline q16_t q16_smac2(q16_t a, q16_t b, q16_t c, q16_t d, fix_sat_t *sat);

/* Scaling and overflow: each Q30.32 product p (|p| <= 2^62) is split exactly
 * into p = hi*2^16 + lo with 0 <= lo < 2^16; hi (|hi| <= 2^46) and lo are
 * summed in separate int64 accumulators (|sum hi| <= n 2^46, sum lo < n 2^16:
 * exact for n <= 2^17, far beyond the n <= 64 contract), so the exact sum is
 * kept without a 128-bit type and any intermediate cancellation is harmless.
 * One rounding of the exact sum (ties away from zero), saturated. Terms
 * beyond 2^17 are ignored (outside the contract). */
q16_t q16_sdot(const q16_t *a, const q16_t *b, size_t n, fix_sat_t *sat)
{
    int64_t hi = 0;
    int64_t lo = 0;
    int64_t q;
    int64_t rem;
    size_t i;
    if (n > ((size_t)1 << 17)) {
        n = (size_t)1 << 17;
    }
    /* Fast path: when the running int64 sum never overflows it is the exact sum, and
     * fix_rshift_round_s64 rounds it as the split below does (to nearest, ties away from
     * zero): the same result in a third of the instructions (docs/performance.md). */
    {
        int64_t acc = 0;
        int ovf = 0;
        for (i = 0; i < n; i++) {
            ovf |= __builtin_add_overflow(acc, (int64_t)a[i] * (int64_t)b[i], &acc);
        }
        if (!ovf) {
            return q16_sat_from_q32_16(fix_rshift_round_s64(acc, 16u), sat);
        }
    }
    for (i = 0; i < n; i++) {
        int64_t p = (int64_t)a[i] * (int64_t)b[i];
        int64_t l = (int64_t)((uint64_t)p & 0xFFFFu);
        hi += (p - l) / 65536;   /* exact: p - l is a multiple of 2^16 */
        lo += l;
    }
    /* value = (hi + lo / 2^16) LSB = q + rem / 2^16, 0 <= rem < 2^16 */
    q = hi + lo / 65536;
    rem = lo % 65536;
    if (q >= 0) {
        q += (rem >= 32768) ? 1 : 0;
    } else {
        q += (rem > 32768) ? 1 : 0;  /* a tie rounds away from zero: stays at q */
    }
    return q16_sat_from_q32_16(q, sat);
}

/* Scaling and overflow: |a| * 2^16 <= 2^47 and |b| in uint64; quotient of the
 * magnitudes rounded to nearest, ties away from zero (adding floor(|b|/2)
 * before the division is exact for both odd and even |b|); sign applied
 * afterwards; saturated (FIX_ESAT, counted) if it leaves the q16 range.
 * Error of an unsaturated result <= 0.5 LSB. Uses one 64-bit unsigned division
 * (__aeabi_uldivmod on Cortex-M3, integer). */
fix_err_t q16_div(q16_t a, q16_t b, q16_t *out, fix_sat_t *sat)
{
    uint64_t na;
    uint64_t nb;
    uint64_t q;
    int neg;
    if (b == 0) {
        return FIX_EDIVZERO;
    }
    na = mag_u64(a) << 16;
    nb = mag_u64(b);
    q = (na + nb / 2u) / nb;
    neg = (a < 0) != (b < 0);
    if (neg) {
        if (q > (uint64_t)1 << 31) {
            count_sat(sat);
            *out = Q16_MIN;
            return FIX_ESAT;
        }
        *out = (q16_t)from_mag(1, q);
    } else {
        if (q > (uint64_t)INT32_MAX) {
            count_sat(sat);
            *out = Q16_MAX;
            return FIX_ESAT;
        }
        *out = (q16_t)q;
    }
    return FIX_OK;
}

/* floor(sqrt(x)) by integer Newton steps from above (the digit-by-digit method it replaced
 * took one iteration per result bit, ~300 instructions per call; docs/performance.md).
 * Seed: with k = ceil(bits(x) / 2), sqrt(x) = sqrt((x / 2^k) 2^k) <= (x / 2^k + 2^k) / 2
 * (AM-GM), so r0 = floor((floor(x / 2^k) + 1 + 2^k) / 2) >= floor(sqrt(x)) = s, within 25 %
 * of sqrt(x). Step: r' = floor((r + floor(x / r)) / 2); for r > s it gives s <= r' < r, for
 * r = s it gives r' >= r, which ends the loop with r = s. The error shrinks quadratically
 * (25 % -> 2.8 % -> 4e-4 -> 7e-8 -> below one unit): at most 6 steps (the bound is 8).
 * Same results as the digit-by-digit root (27 M inputs: every x < 2^24, squares and their
 * neighbours over all magnitudes, random inputs of every bit length).
 * Scaling and overflow: k <= 32, so r0 <= 2^32 + 1 and x / r <= 2^32 + 2 for r >= s:
 * the sum < 2^34 in uint64; r >= s >= 1 (x > 0): no division by zero. */
uint32_t fix_isqrt_u64(uint64_t x)
{
    uint64_t r;
    unsigned k;
    if (x == 0u) {
        return 0;
    }
    k = (fix_bitlen_u64(x) + 1u) >> 1;
    r = ((x >> k) + 1u + ((uint64_t)1 << k)) >> 1;
    for (int i = 0; i < 8; i++) {
        const uint64_t y = (r + x / r) >> 1;
        if (y >= r) {
            break;
        }
        r = y;
    }
    return (uint32_t)r;
}

/* Scaling and overflow: sqrt(x / 2^16) * 2^16 = sqrt(x * 2^16); X = x << 16
 * <= 2^47 in uint64; r = floor(sqrt(X)); rounded up iff X - r^2 > r (a tie,
 * X = (r + 1/2)^2, is impossible for integers). Result <= 11863283 < 2^24:
 * never saturates. Exactly rounded. */
fix_err_t q16_sqrt(q16_t x, q16_t *out)
{
    uint64_t big;
    uint64_t r;
    if (x < 0) {
        return FIX_EDOMAIN;
    }
    big = (uint64_t)x << 16;
    r = fix_isqrt_u64(big);
    if (big - r * r > r) {
        r++;
    }
    *out = (q16_t)r;
    return FIX_OK;
}

/* Scaling and overflow: comparisons only. Precondition lo <= hi; if it is
 * violated, hi wins. */
q16_t q16_clamp(q16_t x, q16_t lo, q16_t hi)
{
    if (x < lo) {
        x = lo;
    }
    if (x > hi) {
        x = hi;
    }
    return x;
}

/* Wire conversion. binary64: sign (1 bit), biased exponent E (11 bits),
 * fraction F (52 bits). Normal numbers are (2^52 + F) * 2^(E - 1075), so the
 * q16 value (times 2^16) is M * 2^(E - 1059) with M = 2^52 + F < 2^53.
 * Scaling and overflow: for E >= 1059 the value is >= 2^53 LSB: ERANGE; for
 * a right shift s = 1059 - E in [1, 63] the magnitude is rounded (ties away
 * from zero) in uint64 (M + 2^62 < 2^64); s >= 64 gives 0 (value < 2^-64 LSB
 * < 0.5 LSB). Subnormals and +-0 are below 2^-1022: exactly 0 after rounding.
 * The rounded magnitude is range-checked with the sign: [-2^31, 2^31 - 1]. */
fix_err_t q16_from_f64_bits(uint64_t bits, q16_t *out)
{
    int neg = (int)(bits >> 63);
    uint32_t e = (uint32_t)((bits >> 52) & 0x7FFu);
    uint64_t f = bits & (((uint64_t)1 << 52) - 1u);
    uint64_t m;
    uint32_t s;
    if (e == 0x7FFu) {
        return FIX_ENAN;
    }
    if (e == 0u) {
        *out = 0;
        return FIX_OK;
    }
    if (e >= 1059u) {
        return FIX_ERANGE;
    }
    m = ((uint64_t)1 << 52) | f;
    s = 1059u - e;
    if (s >= 64u) {
        m = 0;
    } else {
        m = (m + ((uint64_t)1 << (s - 1u))) >> s;
    }
    if (neg) {
        if (m > ((uint64_t)1 << 31)) {
            return FIX_ERANGE;
        }
        *out = (q16_t)from_mag(1, m);
    } else {
        if (m > (uint64_t)INT32_MAX) {
            return FIX_ERANGE;
        }
        *out = (q16_t)m;
    }
    return FIX_OK;
}

/* Exact: |x| < 2^32 fits the 53-bit significand. Zero maps to +0.0. */
uint64_t q16_to_f64_bits(q16_t x)
{
    uint64_t sign = 0;
    uint64_t m;
    uint32_t p = 0;
    if (x == 0) {
        return 0;
    }
    if (x < 0) {
        sign = (uint64_t)1 << 63;
    }
    m = mag_u64(x);           /* 1 .. 2^31 */
    while ((m >> (p + 1u)) != 0u) {
        p++;                  /* p = index of the leading one, 0..31 */
    }
    /* value = m * 2^-16 = 1.f * 2^(p - 16) */
    m = (m << (52u - p)) & (((uint64_t)1 << 52) - 1u);
    return sign | ((uint64_t)(p + 1023u - 16u) << 52) | m;
}

/* ---- exp(-x) for filter coefficients ------------------------------------- */

#define Q30_ONE ((int64_t)1 << 30)

fix_err_t fix_exp_neg_ratio_q30(int64_t num, int64_t den, int64_t *out)
{
    if (num < 0 || den <= 0 || num >= ((int64_t)1 << 31) || den >= ((int64_t)1 << 31) ||
        num > 16 * den) {
        return FIX_EDOMAIN;
    }
    /* x in Q32, rounded: num * 2^32 < 2^63 */
    int64_t x = (int64_t)(((uint64_t)num << 32) + (uint64_t)(den / 2)) / den;
    unsigned k = 0;
    while (x >= ((int64_t)1 << 28)) {          /* x >= 1/16 */
        x = (x + 1) >> 1;
        k++;
    }
    const int64_t y = fix_rshift_round_s64(x, 2);   /* Q30, < 2^26 */
    /* exp(-y) = sum (-y)^n / n!, |terms| decrease fast: y < 1/16 -> 8 terms leave < 2^-50 */
    int64_t sum = Q30_ONE, term = Q30_ONE;
    for (int n = 1; n <= 8; n++) {
        term = -fix_rshift_round_s64(term * y, 30) / n;
        sum += term;
    }
    for (unsigned s = 0; s < k; s++) {
        sum = fix_rshift_round_s64(sum * sum, 30);
    }
    *out = sum;
    return FIX_OK;
}

int64_t fix_mul_q30_s64(int64_t b, int64_t x)
{
    const int64_t hi = b >> 15, lo = b & 0x7FFF;
    const int64_t t = hi * x + fix_rshift_round_s64(lo * x, 15);   /* Q(30 - 15) scaled */
    return fix_rshift_round_s64(t, 15);
}
