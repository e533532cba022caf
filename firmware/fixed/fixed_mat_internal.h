/*
 * fixed_mat_internal.h - what fixed_mat.c (products, solve, inverse) and fixed_eig.c
 * (eigenvalues) share: the dimension check, |x| as uint64 and the exact 64 x 64-bit
 * products rounded by a shift. Included by those two only. Not part of the module's
 * contract.
 */
#ifndef HC_FIXED_MAT_INTERNAL_H
#define HC_FIXED_MAT_INTERNAL_H

#include "fixed/fixed.h"

#define M32 ((uint64_t)0xFFFFFFFFu)

static inline uint64_t mag_u64(int64_t x)
{
    return x < 0 ? (uint64_t)0 - (uint64_t)x : (uint64_t)x;
}

static inline int dims_ok(int n)
{
    return n >= 1 && n <= FIX_MAT_MAX;
}

/* Full 128-bit product of two uint64 as (hi, lo), from four 32x32 partial
 * products (each < 2^64) with explicit carries. */
static inline void mul_u64x64(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo)
{
    uint64_t a0 = a & M32, a1 = a >> 32;
    uint64_t b0 = b & M32, b1 = b >> 32;
    uint64_t p00 = a0 * b0;
    uint64_t p01 = a0 * b1;
    uint64_t p10 = a1 * b0;
    uint64_t p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & M32) + (p10 & M32);   /* < 3 * 2^32 */
    *lo = (mid << 32) | (p00 & M32);
    *hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

/* round(a * b / 2^sh) for unsigned a, b and sh in [1, 63], rounding half up.
 * Scaling and overflow: exact 128-bit product; the rounding carry propagates
 * into hi; *big is set if the result is >= 2^63 (it is then still exact when
 * below 2^64 - callers that need an int64 treat it as overflow). */
static inline uint64_t mulshift_u(uint64_t a, uint64_t b, unsigned sh, int *big)
{
    uint64_t hi;
    uint64_t lo;
    uint64_t lo2;
    mul_u64x64(a, b, &hi, &lo);
    lo2 = lo + ((uint64_t)1 << (sh - 1u));
    if (lo2 < lo) {
        hi++;
    }
    if ((hi >> (sh - 1u)) != 0u) {
        *big = 1;
    }
    return (hi << (64u - sh)) | (lo2 >> sh);
}

/* Signed round(a * b / 2^sh), ties away from zero; a result beyond int64
 * saturates to +-INT64_MAX and sets *ovf. */
static inline int64_t mulshift_s(int64_t a, int64_t b, unsigned sh, int *ovf)
{
    int big = 0;
    uint64_t r = mulshift_u(mag_u64(a), mag_u64(b), sh, &big);
    int neg = (a < 0) != (b < 0);
    if (big) {
        *ovf = 1;
        return neg ? -INT64_MAX : INT64_MAX;
    }
    return neg ? -(int64_t)r : (int64_t)r;
}

#endif
