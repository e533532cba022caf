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
 * Accuracy (measured by tests/unit/test_fixed_mat.c against a binary64 reference):
 *   mul <= 0.5 LSB (exact sum, one rounding);
 *   solve/inv: iterative refinement with exact residuals brings the result to
 *   the final rounding: measured 0.5000 LSB for cond_inf <= 1e4, 0.55 LSB at
 *   1e5..1e6 (test bounds 0.51 for cond <= 200, 0.6 for cond 1e3..1e5).
 */
#include "fixed/fixed_mat_internal.h"

static void count_sat(fix_sat_t *sat)
{
    if (sat != NULL) {
        sat->count++;
    }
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
