/*
 * fixed.h - Q-format fixed-point arithmetic for the firmware core.
 *
 * One type, one prefix: q16_t is a signed Q15.16 number in an int32_t
 * (resolution 2^-16 = 1.53e-5, range [-32768, 32768 - 2^-16]). It carries
 * metres, radians, seconds, newtons, newton-metres and their rates; the unit is
 * stated where each value is declared.
 *
 * Saturation is in the name: q16_sadd/ssub/smul saturate to [Q16_MIN, Q16_MAX]
 * and count the event in a caller-owned fix_sat_t (no globals in the core).
 * Operations that can fail for a reason other than range (division by zero,
 * sqrt of a negative, NaN on the wire, singular matrix) return a fix_err_t and
 * write their result through a pointer; on error the output is left unaltered
 * unless the function says otherwise. There is no sentinel value.
 *
 * Scaling and overflow (all q16 binary ops): products and quotients are formed
 * in int64_t, rounded to nearest with ties away from zero, then narrowed through
 * q16_sat_from_q32_16() which saturates and counts.
 *
 * No floating point, no heap allocation, no libc I/O: this file is part of the core that
 * cross-compiles for a Cortex-M3 without FPU.
 */
#ifndef HC_FIXED_H
#define HC_FIXED_H

#include <stdint.h>
#include <stddef.h>

typedef int32_t q16_t;                 /* Q15.16 */
#define Q16_FRAC_BITS 16
#define Q16_ONE   ((q16_t)0x00010000)  /* 1.0 */
#define Q16_HALF  ((q16_t)0x00008000)  /* 0.5 */
#define Q16_MAX   ((q16_t)INT32_MAX)   /* 32767.99998 */
#define Q16_MIN   ((q16_t)INT32_MIN)   /* -32768.0 */
#define Q16_PI    ((q16_t)205887)      /* pi rounded: 3.14159 (error 1.5e-6) */
#define Q16_TWO_PI ((q16_t)411775)     /* 2*pi rounded */
#define Q16_HALF_PI ((q16_t)102944)    /* pi/2 rounded */

/* Compile-time constant from an integer numerator/denominator, rounded to
 * nearest, ties away from zero (also for negative ratios; no shift of a
 * negative value). |num/den| < 32768. */
#define Q16_RATIO_X2_(num, den) ((int64_t)(num) * 131072 / (den))   /* trunc(2^17 num/den) */
#define Q16_RATIO(num, den) \
    ((q16_t)((Q16_RATIO_X2_(num, den) + (Q16_RATIO_X2_(num, den) < 0 ? -1 : 1)) / 2))
#define Q16_INT(i) ((q16_t)((int32_t)(i) * 65536))

typedef enum {
    FIX_OK = 0,
    FIX_ESAT,        /* result saturated (also counted in fix_sat_t) */
    FIX_EDIVZERO,    /* division by zero */
    FIX_EDOMAIN,     /* argument outside the function's domain (sqrt(<0)) */
    FIX_ENAN,        /* wire value is NaN or infinite */
    FIX_ERANGE,      /* wire value finite but outside the q16 range */
    FIX_ESINGULAR    /* matrix singular or too ill-conditioned for q16 */
} fix_err_t;

/* Saturation event counter, owned by the caller (one per module state). */
typedef struct {
    uint32_t count;  /* saturating operations that clipped; wraps at 2^32 */
} fix_sat_t;

/* The seven primitives below are defined here as C99 inline definitions, so every caller
 * can inline them (they were out-of-line calls in fixed.c: a fifth of the instructions of a
 * tick went to call overhead; docs/performance.md). Not static: fixed.c holds the one
 * external definition of each (its `extern` declarations), so a caller that the compiler
 * does not inline into (-Os on the Cortex-M3) calls that one copy instead of a private copy
 * per module (they were 12 copies of fix_rshift_round_s64 in the M3 image). Same code, same
 * results. */

/* Narrowing helper: int64 value in Q47.16 -> q16, saturating; counts into *sat
 * (sat may be NULL: then the event is not counted).
 * Scaling and overflow: input any int64 interpreted as Q47.16; output clipped to
 * [Q16_MIN, Q16_MAX]; one count per clip (uint32_t: wraps at 2^32). No rounding. */
inline q16_t q16_sat_from_q32_16(int64_t x, fix_sat_t *sat)
{
    if (x > (int64_t)Q16_MAX) {
        if (sat != NULL) {
            sat->count++;
        }
        return Q16_MAX;
    }
    if (x < (int64_t)Q16_MIN) {
        if (sat != NULL) {
            sat->count++;
        }
        return Q16_MIN;
    }
    return (q16_t)x;
}

/* Rounding arithmetic right shift of a signed 64-bit value, ties away from
 * zero; shift in [1, 62] (outside it is clamped into it).
 * Scaling and overflow: works on |x| in uint64 (|x| <= 2^63, plus half
 * <= 2^63 + 2^61 < 2^64: no wrap); result magnitude <= 2^62, never overflows. */
inline int64_t fix_rshift_round_s64(int64_t x, unsigned shift)
{
    uint64_t m;
    if (shift < 1u) {
        shift = 1u;
    } else if (shift > 62u) {
        shift = 62u;
    }
    m = x < 0 ? (uint64_t)0 - (uint64_t)x : (uint64_t)x;
    m = (m + ((uint64_t)1 << (shift - 1u))) >> shift;
    return x < 0 ? -(int64_t)m : (int64_t)m;     /* m <= 2^62: the negation is exact */
}

/* Scaling and overflow: sum in int64 (|a+b| <= 2^32, exact), saturated. */
inline q16_t q16_sadd(q16_t a, q16_t b, fix_sat_t *sat)
{
    return q16_sat_from_q32_16((int64_t)a + (int64_t)b, sat);
}

/* Scaling and overflow: difference in int64 (exact), saturated. */
inline q16_t q16_ssub(q16_t a, q16_t b, fix_sat_t *sat)
{
    return q16_sat_from_q32_16((int64_t)a - (int64_t)b, sat);
}

/* Scaling and overflow: Q15.16 x Q15.16 = Q30.32 in int64 (|a*b| <= 2^62,
 * exact); rounded shift by 16 (ties away from zero); saturated. Error of an
 * unsaturated result <= 0.5 LSB. */
inline q16_t q16_smul(q16_t a, q16_t b, fix_sat_t *sat)
{
    int64_t p = (int64_t)a * (int64_t)b;
    return q16_sat_from_q32_16(fix_rshift_round_s64(p, 16u), sat);
}

/* Scaling and overflow: only -Q16_MIN overflows; it saturates to Q16_MAX. */
inline q16_t q16_sneg(q16_t a, fix_sat_t *sat)
{
    return q16_sat_from_q32_16(-(int64_t)a, sat);
}

/* Scaling and overflow: only |Q16_MIN| overflows; it saturates to Q16_MAX. */
inline q16_t q16_sabs(q16_t a, fix_sat_t *sat)
{
    int64_t w = a;
    return q16_sat_from_q32_16(w < 0 ? -w : w, sat);
}

/* a*b + c*d with one rounding (int64 accumulation) - the dot-product kernel.
 * Scaling and overflow: two Q30.32 products, each |p| <= 2^62; their sum can reach 2^63
 * (only a = b = c = d = Q16_MIN), which would overflow int64: an overflowing sum (the
 * products then share p2's sign) is far beyond the q16 range and saturates to that side,
 * counted. Else one rounding (ties away from zero), saturated. An inline definition like
 * those above (it was a call: the same results and counts as the explicit range tests it
 * had); fixed.c holds its external definition. */
inline q16_t q16_smac2(q16_t a, q16_t b, q16_t c, q16_t d, fix_sat_t *sat)
{
    const int64_t p1 = (int64_t)a * (int64_t)b, p2 = (int64_t)c * (int64_t)d;
    int64_t s;
    if (__builtin_add_overflow(p1, p2, &s)) {
        if (sat != NULL) {
            sat->count++;
        }
        return p2 > 0 ? Q16_MAX : Q16_MIN;
    }
    return q16_sat_from_q32_16(fix_rshift_round_s64(s, 16u), sat);
}
/* sum_i a[i]*b[i], int64 accumulation, one rounding, n <= 64. */
q16_t q16_sdot(const q16_t *a, const q16_t *b, size_t n, fix_sat_t *sat);
/* a/b; FIX_EDIVZERO if b == 0 (out unaltered); FIX_ESAT if clipped (out = limit). */
fix_err_t q16_div(q16_t a, q16_t b, q16_t *out, fix_sat_t *sat);
/* sqrt(x), exact rounding to nearest; FIX_EDOMAIN if x < 0. */
fix_err_t q16_sqrt(q16_t x, q16_t *out);
q16_t q16_clamp(q16_t x, q16_t lo, q16_t hi);
/* Integer square root of a 64-bit value: floor(sqrt(x)). */
uint32_t fix_isqrt_u64(uint64_t x);

/* Number of significant bits of x: the least n with x < 2^n (0 for 0), from the
 * count-leading-zeros instruction (one CLZ on the Cortex-M3 and x86-64) instead of a loop
 * of one shift per bit. The one bit-length primitive of the core (fixed_mat.c's and
 * fixed_eig.c's matrix scaling, the multigrid's step length, the navigation's
 * normalisation, atan2's argument scaling, fix_isqrt_u64's first guess). An inline definition like those above; fixed.c
 * holds its external definition. */
inline unsigned fix_bitlen_u64(uint64_t x)
{
    return x == 0u ? 0u : 64u - (unsigned)__builtin_clzll(x);
}

/* exp(-num/den) in Q30 (*out = round(2^30 exp(-x)), x = num/den), for the exact
 * zero-order-hold coefficients of first-order filters (exp(-P/T)). Domain:
 * 0 <= num < 2^31, 0 < den < 2^31, x <= 16 (else FIX_EDOMAIN, out unaltered).
 * Scaling and overflow: x is formed in Q32 (int64), halved k times until
 * x/2^k < 1/16 (k = 0 for x < 1/16, at most 9), exp(-x/2^k) summed as a
 * Taylor series in Q30 (terms < 2^30, products < 2^56: no overflow) and
 * squared back k times in Q30 (products < 2^60). Error: <= 2 LSB of Q30 for
 * x < 1/16, growing about 2x per squaring (tested: <= 2^(k+1) LSB). */
fix_err_t fix_exp_neg_ratio_q30(int64_t num, int64_t den, int64_t *out);

/* round(b x / 2^30) for 0 <= b <= 2^30 (a Q30 coefficient such as 1 - exp(-P/T))
 * and |x| <= 2^41, in two partial products < 2^56 (no int128 on a Cortex-M3):
 * the update of an exact-ZOH first-order filter, g += (1 - a)(x - g). */
int64_t fix_mul_q30_s64(int64_t b, int64_t x);

/* Trigonometry (fixed/fixed_trig.c). Angles in radians, any q16 value.
 * Max error is documented there and tested (LSB = 2^-16). */
q16_t q16_sin(q16_t rad);
q16_t q16_cos(q16_t rad);
void  q16_sincos(q16_t rad, q16_t *s, q16_t *c);
/* sin and cos in Q1.30 (the values q16_sincos rounds), each in [-2^30, 2^30]. */
void  q30_sincos(q16_t rad, int32_t *s, int32_t *c);
q16_t q16_atan2(q16_t y, q16_t x);   /* in (-pi, pi]; atan2(0,0) = 0 */
q16_t q16_wrap_pi(q16_t rad);        /* wrap to [-pi, pi) */

/* Wire conversion without floating point: an IEEE-754 binary64 given as its
 * bit pattern (the HAL memcpys the wire value into a uint64_t) -> q16, rounded to
 * nearest. NaN/Inf -> FIX_ENAN, |x| beyond the q16 range -> FIX_ERANGE; out
 * unaltered on error. q16 -> binary64 bits is exact. */
fix_err_t q16_from_f64_bits(uint64_t bits, q16_t *out);
uint64_t  q16_to_f64_bits(q16_t x);

/* Small dense matrices (fixed/fixed_mat.c; the eigenvalues: fixed/fixed_eig.c), row-major,
 * dimensions 1..6.
 * All products accumulate exactly and round once per element (<= 0.5 LSB).
 * Dimensions outside 1..6: the void functions do nothing, the others return
 * FIX_EDOMAIN; outputs are unaltered in both cases. */
#define FIX_MAT_MAX 6
void q16_mat_mul(const q16_t *a, const q16_t *b, q16_t *c,
                 int rows_a, int cols_a, int cols_b, fix_sat_t *sat);   /* c = a*b, c must not alias */
void q16_mat_transpose(const q16_t *a, q16_t *at, int rows, int cols); /* must not alias */
/* Solve a*x = b (n x n, b and x n x m) by Gaussian elimination with partial
 * pivoting in a wider internal format (Q31.32) plus iterative refinement;
 * FIX_ESINGULAR if a pivot vanishes (|p| <= max|a_ij| 2^-20 + 2^-24; x
 * unaltered); FIX_ESAT if a solution component left the q16 range (clipped,
 * counted). x may alias a or b. Error <= 0.5 LSB + rounding for
 * cond_inf(a) up to ~1e5 (see fixed_mat.c). */
fix_err_t q16_mat_solve(const q16_t *a, const q16_t *b, q16_t *x, int n, int m, fix_sat_t *sat);
fix_err_t q16_mat_inv(const q16_t *a, q16_t *ainv, int n, fix_sat_t *sat);  /* = solve(a, I) */
/* Eigenvalues of a symmetric 2x2 [[a, b], [b, c]]: lo <= hi (closed form,
 * <= 0.5 + 2^-8 LSB; results clipped to the q16 range and counted). */
void q16_sym2_eig(q16_t a, q16_t b, q16_t c, q16_t *lo, q16_t *hi, fix_sat_t *sat);
/* Eigenvalues of a symmetric n x n matrix (n <= 6) by cyclic Jacobi rotations,
 * ascending in eig[0..n-1]. Uses (a + a^T)/2, so a slightly asymmetric input
 * (rounding in J K J^T) is fine. FIX_ESAT if an eigenvalue left the q16 range
 * (clipped, counted). Error <= 0.51 LSB for |a_ij| <= 5000. */
fix_err_t q16_sym_eig(const q16_t *a, q16_t *eig, int n, fix_sat_t *sat);

#endif
