/*
 * fixed_mat.c - small dense q16 matrices (1..6), row-major, no allocation.
 *
 * Internal formats:
 * - products (mul): exact int64 split accumulation via q16_sdot, one rounding.
 * - solve/inv: Gaussian elimination with partial pivoting (LU kept in place)
 *   on an augmented matrix held in Q31.32 (int64, resolution 2^-32, range
 *   +-2^31), then iterative refinement with exact 128-bit residuals. Products
 *   and quotients of two Q31.32 values are formed exactly (96-/128-bit via
 *   32-bit limbs) and rounded once (ties away from zero); overflow saturates
 *   and is reported as FIX_ESAT.
 * - sym_eig: the matrix is scaled by a power of two so that its largest entry
 *   is in [2^44, 2^45) (int64, always a left shift: no input bit is lost),
 *   cyclic Jacobi rotations with the tangent in Q30 and cos/sin in Q62
 *   (128-bit products), applied exactly to first order, then scaled back with
 *   one rounding.
 * Accuracy (measured by tests/unit/test_fixed_mat.c against a binary64 reference):
 *   mul <= 0.5 LSB (exact sum, one rounding);
 *   solve/inv: iterative refinement with exact residuals brings the result to
 *   the final rounding: measured 0.5000 LSB for cond_inf <= 1e4, 0.55 LSB at
 *   1e5..1e6 (test bounds 0.51 for cond <= 200, 0.6 for cond 1e3..1e5);
 *   sym2_eig <= 0.5 + 2^-8 LSB over the whole range (measured 0.502);
 *   sym_eig <= 0.51 LSB for n <= 6 and |a_ij| <= 5000 (measured 0.5000).
 */
#include "fixed/fixed.h"

#define M32 ((uint64_t)0xFFFFFFFFu)

static uint64_t mag_u64(int64_t x)
{
    return x < 0 ? (uint64_t)0 - (uint64_t)x : (uint64_t)x;
}

static void count_sat(fix_sat_t *sat)
{
    if (sat != NULL) {
        sat->count++;
    }
}

static int dims_ok(int n)
{
    return n >= 1 && n <= FIX_MAT_MAX;
}


/* Square root of x rounded to nearest. */
static uint64_t isqrt_round(uint64_t x)
{
    uint64_t r = fix_isqrt_u64(x);
    if (x - r * r > r) {
        r++;
    }
    return r;
}

/* Scaling and overflow: each element is one q16_sdot (exact accumulation,
 * one rounding, saturated and counted). Invalid dimensions: c untouched. */
void q16_mat_mul(const q16_t *a, const q16_t *b, q16_t *c,
                 int rows_a, int cols_a, int cols_b, fix_sat_t *sat)
{
    q16_t col[FIX_MAT_MAX];
    int i;
    int j;
    int k;
    if (!dims_ok(rows_a) || !dims_ok(cols_a) || !dims_ok(cols_b)) {
        return;
    }
    for (j = 0; j < cols_b; j++) {
        for (k = 0; k < cols_a; k++) {
            col[k] = b[k * cols_b + j];
        }
        for (i = 0; i < rows_a; i++) {
            c[i * cols_b + j] = q16_sdot(&a[i * cols_a], col, (size_t)cols_a, sat);
        }
    }
}

/* Exact (copies). Invalid dimensions: at untouched. */
void q16_mat_transpose(const q16_t *a, q16_t *at, int rows, int cols)
{
    int i;
    int j;
    if (!dims_ok(rows) || !dims_ok(cols)) {
        return;
    }
    for (i = 0; i < rows; i++) {
        for (j = 0; j < cols; j++) {
            at[j * rows + i] = a[i * cols + j];
        }
    }
}

/* Full 128-bit product of two uint64 as (hi, lo), from four 32x32 partial
 * products (each < 2^64) with explicit carries. */
static void mul_u64x64(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo)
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
static uint64_t mulshift_u(uint64_t a, uint64_t b, unsigned sh, int *big)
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
static int64_t mulshift_s(int64_t a, int64_t b, unsigned sh, int *ovf)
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

/* Q31.32 product round(a * b / 2^32), ties away from zero; overflow
 * saturates to +-INT64_MAX and sets *ovf. */
static int64_t q32_mul(int64_t a, int64_t b, int *ovf)
{
    return mulshift_s(a, b, 32u, ovf);
}

/* Q31.32 quotient round(num * 2^32 / den), ties away from zero; den != 0.
 * Scaling and overflow: integer part by one uint64 division (quotient must be
 * < 2^31, else saturate to +-INT64_MAX and set *ovf), then 32 fraction bits by
 * restoring long division (remainder < den <= 2^63, so 2*rem < 2^64). */
static int64_t q32_div(int64_t num, int64_t den, int *ovf)
{
    uint64_t un = mag_u64(num);
    uint64_t ud = mag_u64(den);
    uint64_t q = un / ud;
    uint64_t rem = un % ud;
    int neg = (num < 0) != (den < 0);
    int i;
    if (q >= ((uint64_t)1 << 31)) {
        *ovf = 1;
        return neg ? -INT64_MAX : INT64_MAX;
    }
    for (i = 0; i < 32; i++) {
        uint64_t r2 = rem << 1;        /* rem < ud <= 2^63 */
        q <<= 1;
        if (r2 >= ud || (rem >> 63) != 0u) {
            rem = r2 - ud;
            q |= 1u;
        } else {
            rem = r2;
        }
    }
    if (rem >= ud - rem) {             /* 2 rem >= ud, without overflow */
        q++;
    }
    if (q > (uint64_t)INT64_MAX) {     /* only 2^63 after rounding up */
        *ovf = 1;
        return neg ? -INT64_MAX : INT64_MAX;
    }
    return neg ? -(int64_t)q : (int64_t)q;
}

/* Saturating int64 subtraction for the Q31.32 work matrix. */
static int64_t sub_sat64(int64_t a, int64_t b, int *ovf)
{
    if (b < 0 && a > INT64_MAX + b) {
        *ovf = 1;
        return INT64_MAX;
    }
    if (b > 0 && a < INT64_MIN + b) {
        *ovf = 1;
        return INT64_MIN;
    }
    return a - b;
}

/* Signed 128-bit accumulator in two's complement (value = hi * 2^64 + lo),
 * for exact residuals. */
typedef struct {
    uint64_t hi;
    uint64_t lo;
} acc128_t;

/* acc += a * b, exact (|a|, |b| <= 2^63). */
static void acc128_add_mul(acc128_t *acc, int64_t a, int64_t b)
{
    uint64_t hi;
    uint64_t lo;
    uint64_t nlo;
    mul_u64x64(mag_u64(a), mag_u64(b), &hi, &lo);
    if ((a < 0) != (b < 0)) {
        lo = ~lo + 1u;
        hi = ~hi + (lo == 0u ? 1u : 0u);
    }
    nlo = acc->lo + lo;
    acc->hi += hi + (nlo < lo ? 1u : 0u);
    acc->lo = nlo;
}

/* round(acc * 2^sh) for sh in [-63, 63] as int64; *ovf if it does not fit. */
static int64_t acc128_to_s64(acc128_t acc, int sh, int *ovf)
{
    int neg = (int)(acc.hi >> 63);
    uint64_t hi = acc.hi;
    uint64_t lo = acc.lo;
    if (neg) {
        lo = ~lo + 1u;
        hi = ~hi + (lo == 0u ? 1u : 0u);
    }
    if (sh < 0) {
        unsigned r = (unsigned)-sh;
        uint64_t nlo = lo + ((uint64_t)1 << (r - 1u));   /* round half up on |acc| */
        hi += (nlo < lo) ? 1u : 0u;
        lo = (nlo >> r) | (hi << (64u - r));
        hi >>= r;
    } else if (sh > 0) {
        unsigned l = (unsigned)sh;
        if ((hi >> (64u - l)) != 0u) {
            *ovf = 1;
            return 0;
        }
        hi = (hi << l) | (lo >> (64u - l));
        lo <<= l;
    }
    if (hi != 0u || lo > (uint64_t)INT64_MAX) {
        *ovf = 1;
        return 0;
    }
    return neg ? -(int64_t)lo : (int64_t)lo;
}

/* Bit length of |acc| (0 for 0). */
static unsigned acc128_bitlen(acc128_t acc)
{
    if (acc.hi >> 63) {
        acc.lo = ~acc.lo + 1u;
        acc.hi = ~acc.hi + (acc.lo == 0u ? 1u : 0u);
    }
    return acc.hi != 0u ? 64u + fix_bitlen_u64(acc.hi) : fix_bitlen_u64(acc.lo);
}

/* Solve the factored system for one right-hand side y (Q31.32, permuted and
 * eliminated in place by the recorded pivots and multipliers), back
 * substitution into x. Returns 0 on internal overflow. */
static int lu_solve_vec(int64_t w[FIX_MAT_MAX][2 * FIX_MAT_MAX], const int *piv, int n,
                        int64_t *y, int64_t *x)
{
    int ovf = 0;
    int i;
    int j;
    int k;
    /* the stored multipliers moved with their rows in every later swap
     * (P A = L U): apply the whole permutation first, then L */
    for (k = 0; k < n; k++) {
        if (piv[k] != k) {
            int64_t t = y[k];
            y[k] = y[piv[k]];
            y[piv[k]] = t;
        }
    }
    for (k = 0; k < n; k++) {
        for (i = k + 1; i < n; i++) {
            y[i] = sub_sat64(y[i], q32_mul(w[i][k], y[k], &ovf), &ovf);
        }
    }
    for (i = n - 1; i >= 0; i--) {
        int64_t acc = y[i];
        for (j = i + 1; j < n; j++) {
            acc = sub_sat64(acc, q32_mul(w[i][j], x[j], &ovf), &ovf);
        }
        x[i] = q32_div(acc, w[i][i], &ovf);
    }
    return !ovf;
}

#define SOLVE_REFINE_STEPS 2

/* Scaling and overflow: inputs q16 -> Q31.32 by a left shift of 16 (exact,
 * <= 2^47). Pivot growth with partial pivoting is <= 2^(n-1) = 32, so the
 * factors stay <= 2^52, far from the 2^63 limit; multipliers |l| <= 1 are
 * kept below the diagonal (LU in place). Each solution column is then
 * improved by up to two steps of iterative refinement: the residual
 * r = b - A x is formed exactly from the q16 inputs (128-bit products and
 * sums, Q16 * Q32 = Q48), scaled by a power of two to the magnitude of b,
 * solved with the same factors and added back; this removes the cond * 2^-32
 * error of the working format (any internal overflow just stops refining).
 * Solution components are clipped to the q16 range (FIX_ESAT, counted once
 * per clipped component) and rounded once to q16. A pivot is "vanishing"
 * when |p| <= max|a_ij| * 2^-20 + 2^-24 (the inverse would then exceed the
 * q16 range or be dominated by rounding): FIX_ESINGULAR, x unaltered. x may
 * alias a or b (the inputs are read until the end, x is written last). */
fix_err_t q16_mat_solve(const q16_t *a, const q16_t *b, q16_t *x, int n, int m, fix_sat_t *sat)
{
    int64_t w[FIX_MAT_MAX][2 * FIX_MAT_MAX];
    int piv[FIX_MAT_MAX];
    q16_t res[FIX_MAT_MAX * FIX_MAT_MAX];
    const int64_t lim_hi = (int64_t)Q16_MAX * 65536;
    const int64_t lim_lo = (int64_t)Q16_MIN * 65536;
    uint64_t amax = 0;
    uint64_t thresh;
    int ovf = 0;
    int clipped = 0;
    int cols = n + m;
    int i;
    int j;
    int k;
    int r;
    int c;
    if (!dims_ok(n) || !dims_ok(m)) {
        return FIX_EDOMAIN;
    }
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            w[i][j] = (int64_t)a[i * n + j] * 65536;
            if (mag_u64(w[i][j]) > amax) {
                amax = mag_u64(w[i][j]);
            }
        }
        for (j = 0; j < m; j++) {
            w[i][n + j] = (int64_t)b[i * m + j] * 65536;
        }
    }
    thresh = (amax >> 20) + ((uint64_t)1 << 8);
    for (k = 0; k < n; k++) {
        uint64_t best = mag_u64(w[k][k]);
        piv[k] = k;
        for (r = k + 1; r < n; r++) {
            if (mag_u64(w[r][k]) > best) {
                best = mag_u64(w[r][k]);
                piv[k] = r;
            }
        }
        if (best <= thresh) {
            return FIX_ESINGULAR;
        }
        if (piv[k] != k) {
            for (j = 0; j < cols; j++) {
                int64_t t = w[k][j];
                w[k][j] = w[piv[k]][j];
                w[piv[k]][j] = t;
            }
        }
        for (r = k + 1; r < n; r++) {
            int64_t l = q32_div(w[r][k], w[k][k], &ovf);   /* |l| <= 1 */
            w[r][k] = l;
            if (l == 0) {
                continue;
            }
            for (j = k + 1; j < cols; j++) {
                w[r][j] = sub_sat64(w[r][j], q32_mul(l, w[k][j], &ovf), &ovf);
            }
        }
    }
    for (c = 0; c < m; c++) {
        int64_t xs[FIX_MAT_MAX];
        int col_clipped = 0;
        int step;
        uint64_t bmax = 0;
        for (i = n - 1; i >= 0; i--) {
            int64_t acc = w[i][n + c];
            for (j = i + 1; j < n; j++) {
                acc = sub_sat64(acc, q32_mul(w[i][j], xs[j], &ovf), &ovf);
            }
            acc = q32_div(acc, w[i][i], &ovf);
            if (acc > lim_hi || acc < lim_lo) {
                /* clip now so later rows see a bounded value; no refinement */
                acc = acc > lim_hi ? lim_hi : lim_lo;
                col_clipped = 1;
            }
            xs[i] = acc;
        }
        for (i = 0; i < n; i++) {
            uint64_t mb = mag_u64((int64_t)b[i * m + c] * 65536);
            bmax = mb > bmax ? mb : bmax;
        }
        for (step = 0; step < SOLVE_REFINE_STEPS && !col_clipped && !ovf && bmax != 0u; step++) {
            acc128_t rr[FIX_MAT_MAX];
            int64_t y[FIX_MAT_MAX];
            int64_t d[FIX_MAT_MAX];
            unsigned rbits = 0;
            int sh;
            int bad = 0;
            int changed = 0;
            for (i = 0; i < n; i++) {
                rr[i].hi = 0;
                rr[i].lo = 0;
                acc128_add_mul(&rr[i], (int64_t)b[i * m + c], (int64_t)1 << 32);   /* Q48 */
                for (j = 0; j < n; j++) {
                    acc128_add_mul(&rr[i], -(int64_t)a[i * n + j], xs[j]);
                }
                if (acc128_bitlen(rr[i]) > rbits) {
                    rbits = acc128_bitlen(rr[i]);
                }
            }
            if (rbits == 0u) {
                break;                                  /* exact already */
            }
            /* y = r * 2^s in Q32 with max|y| ~ max|b|: sh = s - 16 */
            sh = (int)fix_bitlen_u64(bmax) - (int)rbits;
            if (sh > 46) {
                sh = 46;                                /* s <= 62 */
            } else if (sh < -16) {
                sh = -16;                               /* s >= 0 */
            }
            for (i = 0; i < n; i++) {
                y[i] = acc128_to_s64(rr[i], sh, &bad);
            }
            if (bad || !lu_solve_vec(w, piv, n, y, d)) {
                break;
            }
            for (i = 0; i < n; i++) {
                int64_t corr = (sh + 16 > 0) ? fix_rshift_round_s64(d[i], (unsigned)(sh + 16)) : d[i];
                int64_t nx;
                if ((corr > 0 && xs[i] > INT64_MAX - corr) || (corr < 0 && xs[i] < INT64_MIN - corr)) {
                    bad = 1;
                    break;
                }
                nx = xs[i] + corr;
                changed |= (corr != 0);
                xs[i] = nx;
            }
            if (bad || !changed) {
                break;
            }
        }
        for (i = 0; i < n; i++) {
            if (xs[i] > lim_hi || xs[i] < lim_lo) {
                xs[i] = xs[i] > lim_hi ? lim_hi : lim_lo;
                col_clipped = 1;
            }
            if (col_clipped && (xs[i] == lim_hi || xs[i] == lim_lo)) {
                count_sat(sat);
            }
            res[i * m + c] = (q16_t)fix_rshift_round_s64(xs[i], 16u);
        }
        clipped |= col_clipped;
    }
    if (ovf && !clipped) {
        count_sat(sat);   /* internal overflow: one event for the whole solve */
    }
    for (i = 0; i < n * m; i++) {
        x[i] = res[i];
    }
    return (clipped || ovf) ? FIX_ESAT : FIX_OK;
}

/* Solve a * ainv = I (see q16_mat_solve for scaling, errors and aliasing:
 * ainv may alias a; on FIX_ESINGULAR ainv is unaltered). */
fix_err_t q16_mat_inv(const q16_t *a, q16_t *ainv, int n, fix_sat_t *sat)
{
    q16_t eye[FIX_MAT_MAX * FIX_MAT_MAX];
    int i;
    if (!dims_ok(n)) {
        return FIX_EDOMAIN;
    }
    for (i = 0; i < n * n; i++) {
        eye[i] = 0;
    }
    for (i = 0; i < n; i++) {
        eye[i * n + i] = Q16_ONE;
    }
    return q16_mat_solve(a, eye, ainv, n, n, sat);
}

/* lambda = (a + c)/2 -+ sqrt((a - c)^2 + 4 b^2)/2.
 * Scaling and overflow: u = |a - c| and v = 2|b| (<= 2^32, uint64) are
 * shifted left by k so that max(u, v) is in [2^30, 2^31] (exact), then
 * u^2 + v^2 <= 2^63; if max(u, v) > 2^31 the sum of squares would need 65
 * bits and floor((u^2 + v^2) / 4) is formed exactly from the halves instead.
 * The root is taken with 8 fraction bits (floor root plus a rounded
 * remainder quotient), brought to units of 2^-8 LSB, combined with
 * (a + c) * 256 (<= 2^41) and rounded once (ties away from zero); results
 * saturated and counted. Error <= 0.5 + 2^-8 LSB over the whole range. */
void q16_sym2_eig(q16_t a, q16_t b, q16_t c, q16_t *lo, q16_t *hi, fix_sat_t *sat)
{
    int64_t diff = (int64_t)a - (int64_t)c;
    uint64_t u = mag_u64(diff);
    uint64_t v = 2u * mag_u64(b);
    uint64_t mx = u > v ? u : v;
    int64_t sum256 = ((int64_t)a + (int64_t)c) * 256;
    int64_t r256 = 0;
    if (mx != 0u) {
        int k;
        uint64_t sq;
        uint64_t r;
        uint64_t rem;
        uint64_t r8;
        if (mx > ((uint64_t)1 << 31)) {
            /* u^2 + v^2 may need 65 bits: take floor((u^2 + v^2) / 4) exactly
             * from the halves, u = 2 u1 + u0 (the dropped part is < 1/2,
             * i.e. < 2^-32 relative in the root) */
            uint64_t u1 = u >> 1, v1 = v >> 1;
            k = -1;
            sq = u1 * u1 + v1 * v1 + u1 * (u & 1u) + v1 * (v & 1u);
        } else {
            k = 31 - (int)fix_bitlen_u64(mx);   /* 0..30 */
            u <<= k;
            v <<= k;
            sq = u * u + v * v;
        }
        r = fix_isqrt_u64(sq);
        rem = sq - r * r;                   /* <= 2r <= 2^32.5 */
        r8 = (r << 8) + ((rem << 8) + r) / (2u * r + 1u);   /* root in Q8 */
        if (k < 0) {
            r256 = (int64_t)(r8 << 1);
        } else if (k == 0) {
            r256 = (int64_t)r8;
        } else {
            r256 = fix_rshift_round_s64((int64_t)r8, (unsigned)k);
        }
    }
    *lo = q16_sat_from_q32_16(fix_rshift_round_s64(sum256 - r256, 9u), sat);
    *hi = q16_sat_from_q32_16(fix_rshift_round_s64(sum256 + r256, 9u), sat);
}

#define EIG_TOP_BIT   44   /* largest |entry| scaled into [2^44, 2^45) */
#define EIG_TINY      16   /* off-diagonal at most this (2^-40 of the largest entry): zeroed */
#define EIG_SWEEPS    30
#define Q62_ONE       ((uint64_t)1 << 62)

/* Rotation for the (p, q) plane: t = tan(theta) in Q30 (the angle is chosen
 * to annihilate a_pq up to the Q30 rounding of t) and c = cos, s = sin in Q62
 * with tan = s/c = t to 2^-60 and c^2 + s^2 = 1 to 2^-60.
 * Scaling and overflow: d and 2 a_pq are reduced below 2^31 (squares < 2^62);
 * c starts as 2^60 / sqrt(2^60 + t^2) in Q30 and is refined by two Newton steps
 * for 1/sqrt(x), y <- y (3 - x y^2) / 2, on uint64 Q62 values (x = 1 + t^2 <= 2,
 * y <= 1) with exact 128-bit products. Returns 0 if |t| <= 2^-29 (then a_pq
 * is negligible: zeroing it moves eigenvalues by a_pq^2 / |d| < 2^-29 |a_pq|). */
static int jacobi_rotation(int64_t app, int64_t aqq, int64_t apq,
                           int32_t *t30, int64_t *c62, int64_t *s62)
{
    int64_t d = aqq - app;
    uint64_t ud = mag_u64(d);
    uint64_t ua = 2u * mag_u64(apq);
    uint64_t mx = ud > ua ? ud : ua;
    unsigned sh = fix_bitlen_u64(mx) > 31u ? fix_bitlen_u64(mx) - 31u : 0u;
    uint64_t root;
    uint64_t den;
    uint64_t ut;
    uint64_t x62;
    uint64_t y;
    int dummy = 0;
    int it;
    ud >>= sh;
    ua >>= sh;
    root = isqrt_round(ud * ud + ua * ua);
    den = ud + root;                       /* >= ua, > 0 since apq != 0 */
    ut = ((ua << 30) + den / 2u) / den;    /* |t| in Q30, <= 2^30 */
    if (ut <= 2u) {
        return 0;
    }
    *t30 = (int32_t)(((d < 0) != (apq < 0)) ? -(int64_t)ut : (int64_t)ut);
    x62 = ut * ut + ((uint64_t)1 << 60);                         /* (1 + t^2) in Q60 */
    root = isqrt_round(x62);                                     /* sqrt(1 + t^2) in Q30 */
    x62 <<= 2;                                                   /* Q62, <= 2^63 */
    y = ((((uint64_t)1 << 60) + root / 2u) / root) << 32;        /* 1/sqrt: Q30 -> Q62 */
    for (it = 0; it < 2; it++) {
        uint64_t yy = mulshift_u(y, y, 62u, &dummy);
        uint64_t h = mulshift_u(x62, yy, 62u, &dummy);          /* x y^2 ~ 1 */
        y = mulshift_u(y, 3u * Q62_ONE - h, 63u, &dummy);
    }
    if (y > Q62_ONE) {
        y = Q62_ONE;
    }
    *c62 = (int64_t)y;
    *s62 = mulshift_s((int64_t)*t30, (int64_t)y, 30u, &dummy);
    return 1;
}

/* Cyclic Jacobi. The matrix used is (a + a^T)/2 (exact after scaling).
 * Scaling and overflow: entries scaled by 2^L (L >= 12) into [2^44, 2^45); all
 * entries of the rotated matrix stay below n * 2^45 < 2^48 (bounded by the
 * spectral radius). Each rotation is applied exactly to first order: with
 * d = a_qq - a_pp and R = c^2 ((1 - t^2) a_pq - t d) (the part of a_pq the
 * Q30 tangent leaves, O(2^-31 d)), a_pp -= t a_pq + t R, a_qq += t a_pq + t R,
 * a_pq = R; other rows/columns by (c, -s; s, c) in Q62 with 128-bit products,
 * one rounding each. Errors are then roundings of ~1 unit at 2^-44 of the
 * largest entry per operation. Eigenvalues rounded once back to q16,
 * saturated and counted (FIX_ESAT). FIX_EDOMAIN for n outside 1..6 (eig
 * unaltered). */
fix_err_t q16_sym_eig(const q16_t *a, q16_t *eig, int n, fix_sat_t *sat)
{
    int64_t w[FIX_MAT_MAX][FIX_MAT_MAX];
    uint64_t amax = 0;
    unsigned shift;
    int sweep;
    int i;
    int j;
    int p;
    int q;
    int clipped = 0;
    int ovf = 0;
    if (!dims_ok(n)) {
        return FIX_EDOMAIN;
    }
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            w[i][j] = (int64_t)a[i * n + j] + (int64_t)a[j * n + i];   /* 2 * symmetric part */
            if (mag_u64(w[i][j]) > amax) {
                amax = mag_u64(w[i][j]);
            }
        }
    }
    if (amax == 0u) {
        for (i = 0; i < n; i++) {
            eig[i] = 0;
        }
        return FIX_OK;
    }
    shift = (unsigned)(EIG_TOP_BIT + 1) - fix_bitlen_u64(amax);   /* >= 12 */
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            w[i][j] *= (int64_t)1 << shift;
        }
    }
    for (sweep = 0; sweep < EIG_SWEEPS; sweep++) {
        int active = 0;
        for (p = 0; p < n - 1; p++) {
            for (q = p + 1; q < n; q++) {
                int64_t apq = w[p][q];
                int64_t d;
                int64_t x;
                int64_t res;
                int64_t tr;
                int64_t c62;
                int64_t s62;
                int32_t t30;
                int r;
                if (mag_u64(apq) <= (uint64_t)EIG_TINY ||
                    !jacobi_rotation(w[p][p], w[q][q], apq, &t30, &c62, &s62)) {
                    w[p][q] = 0;
                    w[q][p] = 0;
                    continue;
                }
                active = 1;
                d = w[q][q] - w[p][p];
                x = mulshift_s(apq, t30, 30u, &ovf);                       /* t a_pq */
                res = apq - mulshift_s(x + d, t30, 30u, &ovf);             /* (1 - t^2) a_pq - t d */
                res = mulshift_s(mulshift_s(res, c62, 62u, &ovf), c62, 62u, &ovf);
                tr = mulshift_s(res, t30, 30u, &ovf);
                w[p][p] -= x + tr;
                w[q][q] += x + tr;
                w[p][q] = res;
                w[q][p] = res;
                for (r = 0; r < n; r++) {
                    int64_t arp;
                    int64_t arq;
                    if (r == p || r == q) {
                        continue;
                    }
                    arp = w[r][p];
                    arq = w[r][q];
                    w[r][p] = mulshift_s(arp, c62, 62u, &ovf) - mulshift_s(arq, s62, 62u, &ovf);
                    w[r][q] = mulshift_s(arp, s62, 62u, &ovf) + mulshift_s(arq, c62, 62u, &ovf);
                    w[p][r] = w[r][p];
                    w[q][r] = w[r][q];
                }
            }
        }
        if (!active) {
            break;
        }
    }
    (void)ovf;   /* cannot happen: all operands stay below 2^49 (see above) */
    for (i = 0; i < n; i++) {
        int64_t e = fix_rshift_round_s64(w[i][i], shift + 1u);
        if (e > (int64_t)Q16_MAX || e < (int64_t)Q16_MIN) {
            clipped = 1;
        }
        w[i][0] = q16_sat_from_q32_16(e, sat);   /* column 0 reused as output scratch */
    }
    /* ascending insertion sort of the results (now in w[i][0]) */
    for (i = 1; i < n; i++) {
        int64_t key = w[i][0];
        j = i - 1;
        while (j >= 0 && w[j][0] > key) {
            w[j + 1][0] = w[j][0];
            j--;
        }
        w[j + 1][0] = key;
    }
    for (i = 0; i < n; i++) {
        eig[i] = (q16_t)w[i][0];
    }
    return clipped ? FIX_ESAT : FIX_OK;
}
