/*
 * unit_util.h - helpers shared by the unit tests (tests only: doubles are fine here).
 * q16 <-> double conversion, a comparison that reports the difference in LSB, and a
 * deterministic xorshift64* generator (no libc rand: the same sequence everywhere).
 * Include after <cmocka.h>.
 */
#ifndef HC_UNIT_UTIL_H
#define HC_UNIT_UTIL_H

#include <math.h>
#include <stdint.h>

#include "fixed/fixed.h"

#define LSB (1.0 / 65536.0)
#ifndef PI_D
#define PI_D 3.14159265358979323846
#endif

/* |a - b| <= tol, in double (cmocka 1.1's assert_float_equal compares in float). */
#define assert_near(a, b, tol)                                                          \
    do {                                                                                \
        const double a_ = (a), b_ = (b), t_ = (tol);                                    \
        if (!(fabs(a_ - b_) <= t_))                                                     \
            fail_msg("%s = %.12g, expected %.12g +- %.3g (diff %.3g LSB)", #a, a_, b_, t_, \
                     (a_ - b_) / LSB);                                                  \
    } while (0)

/* double -> nearest q16 (no range check: test inputs are in range); q16 -> exact double. */
static inline q16_t q(double x) { return (q16_t)llround(x * 65536.0); }
static inline double d(q16_t x) { return (double)x / 65536.0; }

typedef struct {
    uint64_t s;   /* state, never 0 */
} rng_t;

static inline uint64_t rng_next(rng_t *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return r->s * 2685821657736338717ull;
}

/* uniform in [lo, hi) */
static inline double rng_uniform(rng_t *r, double lo, double hi)
{
    return lo + (hi - lo) * (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

#endif
