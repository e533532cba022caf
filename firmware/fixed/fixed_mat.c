/*
 * fixed_mat.c - small dense q16 matrices (1..6), row-major, no allocation.
 *
 * Internal formats:
 * - products (mul): exact int64 split accumulation via q16_sdot, one rounding.
 * - solve/inv: Gaussian elimination with partial pivoting on an augmented
 *   matrix held in Q31.32 (int64, resolution 2^-32, range +-2^31). Products
 *   and quotients of two Q31.32 values are formed exactly (96-/128-bit via
 *   32-bit limbs) and rounded once (ties away from zero); overflow saturates
 *   and is reported as FIX_ESAT.
 * - sym_eig: the matrix is scaled by a power of two so that its largest entry
 *   is in [2^44, 2^45) (int64, always a left shift: no input bit is lost),
 *   cyclic Jacobi rotations with c, s, t in Q30, then scaled back with one
 *   rounding.
 * Accuracy (tests/unit/test_fixed_mat.c): solve/inv within 1 LSB of the exact
 * solution of the q16 inputs for condition numbers up to ~1e3 (error grows as
 * cond * 2^-30 relative); sym2_eig <= 0.51 LSB; sym_eig <= 1 LSB for n <= 6.
 */
#include "fixed/fixed.h"

#define M32 ((uint64_t)0xFFFFFFFFu)
#define Q32_ONE ((int64_t)1 << 32)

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

/* Q31.32 product round(a * b / 2^32), ties away from zero.
 * Scaling and overflow: the 128-bit product of the magnitudes is formed from
 * four 32x32 partial products (each < 2^64) with explicit carries; a result
 * magnitude >= 2^63 saturates to +-INT64_MAX and sets *ovf. */
static int64_t q32_mul(int64_t a, int64_t b, int *ovf)
{
    uint64_t ua = mag_u64(a);
    uint64_t ub = mag_u64(b);
    uint64_t a0 = ua & M32, a1 = ua >> 32;
    uint64_t b0 = ub & M32, b1 = ub >> 32;
    uint64_t p00 = a0 * b0;
    uint64_t p01 = a0 * b1;
    uint64_t p10 = a1 * b0;
    uint64_t p11 = a1 * b1;            /* a1, b1 <= 2^31: p11 <= 2^62 */
    uint64_t lo = (p00 >> 32) + ((p00 >> 31) & 1u);   /* rounding bit of the dropped half */
    uint64_t mid = lo + (p01 & M32) + (p10 & M32);    /* < 3 * 2^32 + 1 */
    uint64_t hi = (mid >> 32) + (p01 >> 32) + (p10 >> 32) + p11;
    uint64_t r;
    int neg = (a < 0) != (b < 0);
    if (hi >= ((uint64_t)1 << 31)) {
        *ovf = 1;
        return neg ? -INT64_MAX : INT64_MAX;
    }
    r = (hi << 32) | (mid & M32);
    return neg ? -(int64_t)r : (int64_t)r;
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

/* Scaling and overflow: inputs q16 -> Q31.32 by a left shift of 16 (exact,
 * <= 2^47). Pivot growth with partial pivoting is <= 2^(n-1) = 32, so the
 * work matrix stays <= 2^52, far from the 2^63 limit; multipliers |l| <= 1.
 * Solution components are clipped to the q16 range (FIX_ESAT, counted once
 * per clipped component) and rounded once to q16. A pivot is "vanishing" when
 * |p| <= max|a_ij| * 2^-20 + 2^-24 (the inverse would then exceed the q16
 * range or be dominated by rounding): FIX_ESINGULAR, x unaltered. x may alias
 * b (the inputs are copied first). */
fix_err_t q16_mat_solve(const q16_t *a, const q16_t *b, q16_t *x, int n, int m, fix_sat_t *sat)
{
    int64_t w[FIX_MAT_MAX][2 * FIX_MAT_MAX];
    int64_t xs[FIX_MAT_MAX];
    q16_t res[FIX_MAT_MAX * FIX_MAT_MAX];
    int64_t q16_lim_hi = (int64_t)Q16_MAX * 65536;
    int64_t q16_lim_lo = (int64_t)Q16_MIN * 65536;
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
        int piv = k;
        uint64_t best = mag_u64(w[k][k]);
        for (r = k + 1; r < n; r++) {
            if (mag_u64(w[r][k]) > best) {
                best = mag_u64(w[r][k]);
                piv = r;
            }
        }
        if (best <= thresh) {
            return FIX_ESINGULAR;
        }
        if (piv != k) {
            for (j = 0; j < cols; j++) {
                int64_t t = w[k][j];
                w[k][j] = w[piv][j];
                w[piv][j] = t;
            }
        }
        for (r = k + 1; r < n; r++) {
            int64_t l;
            if (w[r][k] == 0) {
                continue;
            }
            l = q32_div(w[r][k], w[k][k], &ovf);   /* |l| <= 1 */
            w[r][k] = 0;
            for (j = k + 1; j < cols; j++) {
                w[r][j] = sub_sat64(w[r][j], q32_mul(l, w[k][j], &ovf), &ovf);
            }
        }
    }
    for (c = 0; c < m; c++) {
        for (i = n - 1; i >= 0; i--) {
            int64_t s = w[i][n + c];
            for (j = i + 1; j < n; j++) {
                s = sub_sat64(s, q32_mul(w[i][j], xs[j], &ovf), &ovf);
            }
            s = q32_div(s, w[i][i], &ovf);
            if (s > q16_lim_hi) {
                s = q16_lim_hi;
                clipped = 1;
                count_sat(sat);
            } else if (s < q16_lim_lo) {
                s = q16_lim_lo;
                clipped = 1;
                count_sat(sat);
            }
            xs[i] = s;
        }
        for (i = 0; i < n; i++) {
            /* |xs| <= (2^31 - 1) * 2^16: rounding can reach Q16_MAX + 1 only
             * for the clipped value; the narrowing helper keeps it in range */
            res[i * m + c] = q16_sat_from_q32_16(fix_rshift_round_s64(xs[i], 16u), NULL);
        }
    }
    for (i = 0; i < n * m; i++) {
        x[i] = res[i];
    }
    if (ovf && !clipped) {
        count_sat(sat);   /* internal overflow: one event for the whole solve */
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

/* Number of significant bits of x (0 for 0). */
static unsigned bitlen_u64(uint64_t x)
{
    unsigned n = 0;
    while (x != 0u) {
        x >>= 1;
        n++;
    }
    return n;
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

/* lambda = (a + c)/2 -+ sqrt((a - c)^2 + 4 b^2)/2.
 * Scaling and overflow: u = |a - c| and v = 2|b| (<= 2^32, uint64) are
 * shifted by k so that max(u, v) is in [2^30, 2^31] (left shift, exact, for
 * small inputs; a rounded right shift by 1 only if max(u, v) > 2^31, i.e.
 * |a - c| or 2|b| beyond 32768); u^2 + v^2 <= 2^63. The root is taken with 8
 * fraction bits (floor root plus a rounded remainder quotient), brought to
 * units of 2^-8 LSB, combined with (a + c) * 256 (<= 2^41) and rounded once
 * (ties away from zero); results saturated and counted. Error <= 0.51 LSB
 * while |a - c|, 2|b| <= 32768, <= 1 LSB otherwise. */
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
            k = -1;
            u = (u + 1u) >> 1;
            v = (v + 1u) >> 1;
        } else {
            k = 31 - (int)bitlen_u64(mx);   /* 0..30 */
            u <<= k;
            v <<= k;
        }
        sq = u * u + v * v;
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

/* round(v * c / 2^30) for |v| < 2^50, |c| <= 2^30.
 * Scaling and overflow: |v| split into 32-bit limbs; limb products < 2^48 and
 * < 2^62; recombined exactly (the low limb's product is rounded, the high
 * one is a multiple of 2^32). Ties away from zero. */
static int64_t mul_q30(int64_t v, int32_t c)
{
    uint64_t uv = mag_u64(v);
    uint64_t uc = mag_u64(c);
    uint64_t ph = (uv >> 32) * uc;
    uint64_t pl = (uv & M32) * uc;
    uint64_t r = (ph << 2) + ((pl + ((uint64_t)1 << 29)) >> 30);
    return ((v < 0) != (c < 0)) ? -(int64_t)r : (int64_t)r;
}

#define EIG_TOP_BIT   44   /* largest |entry| scaled into [2^44, 2^45) */
#define EIG_TINY      16   /* off-diagonal at most this (2^-40 of the largest entry): zeroed */
#define EIG_SWEEPS    30

/* Cyclic Jacobi. The matrix used is (a + a^T)/2 (exact after scaling).
 * Scaling and overflow: entries scaled by 2^L (L >= 12) into [2^44, 2^45); all
 * entries of the rotated matrix stay below n * 2^45 < 2^48 (bounded by the
 * spectral radius). Rotation: tan t = sgn(d) 2 a_pq / (|d| + sqrt(d^2 + 4 a_pq^2)),
 * d = a_qq - a_pp, evaluated on operands reduced below 2^31 (squares < 2^63);
 * t, c = 1/sqrt(1 + t^2), s = t c in Q30 (|t| <= 1); updates a_pp -= t a_pq,
 * a_qq += t a_pq, a_pq = 0, rows/columns r by (c, -s; s, c) through mul_q30.
 * Eigenvalues rounded once back to q16, saturated and counted (FIX_ESAT).
 * Error: rounding of c, s (2^-31) perturbs eigenvalues by about
 * 2^-31 * |a| per rotation: <= 1 LSB for max|a_ij| below ~1000 (see tests).
 * FIX_EDOMAIN for n outside 1..6 (eig unaltered). */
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
    shift = (unsigned)(EIG_TOP_BIT + 1) - bitlen_u64(amax);   /* >= 12 */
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
                uint64_t ud;
                uint64_t ua;
                uint64_t mx;
                uint64_t root;
                uint64_t den;
                uint64_t ut;
                uint64_t sq;
                int64_t t;
                int32_t t30;
                int32_t c30;
                int32_t s30;
                unsigned sh;
                int r;
                if (mag_u64(apq) <= (uint64_t)EIG_TINY) {
                    w[p][q] = 0;
                    w[q][p] = 0;
                    continue;
                }
                d = w[q][q] - w[p][p];
                ud = mag_u64(d);
                ua = 2u * mag_u64(apq);
                mx = ud > ua ? ud : ua;
                sh = bitlen_u64(mx) > 31u ? bitlen_u64(mx) - 31u : 0u;
                ud >>= sh;
                ua >>= sh;
                root = isqrt_round(ud * ud + ua * ua);
                den = ud + root;                       /* >= ua, > 0 */
                ut = ((ua << 30) + den / 2u) / den;    /* |t| in Q30, <= 2^30 */
                if (ut == 0u) {
                    /* |a_pq| / |d| < 2^-31: zeroing it moves the eigenvalues
                     * by a_pq^2 / |d|, far below the working resolution */
                    w[p][q] = 0;
                    w[q][p] = 0;
                    continue;
                }
                active = 1;
                t = ((d < 0) != (apq < 0)) ? -(int64_t)ut : (int64_t)ut;
                t30 = (int32_t)t;
                sq = isqrt_round(ut * ut + ((uint64_t)1 << 60));   /* sqrt(1 + t^2), Q30 */
                c30 = (int32_t)((((uint64_t)1 << 60) + sq / 2u) / sq);
                s30 = (int32_t)fix_rshift_round_s64(t * c30, 30u);
                w[p][p] -= mul_q30(apq, t30);
                w[q][q] += mul_q30(apq, t30);
                w[p][q] = 0;
                w[q][p] = 0;
                for (r = 0; r < n; r++) {
                    int64_t arp;
                    int64_t arq;
                    if (r == p || r == q) {
                        continue;
                    }
                    arp = w[r][p];
                    arq = w[r][q];
                    w[r][p] = mul_q30(arp, c30) - mul_q30(arq, s30);
                    w[r][q] = mul_q30(arp, s30) + mul_q30(arq, c30);
                    w[p][r] = w[r][p];
                    w[q][r] = w[r][q];
                }
            }
        }
        if (!active) {
            break;
        }
    }
    for (i = 0; i < n; i++) {
        int64_t e = fix_rshift_round_s64(w[i][i], shift + 1u);
        if (e > (int64_t)Q16_MAX || e < (int64_t)Q16_MIN) {
            clipped = 1;
        }
        w[i][0] = q16_sat_from_q32_16(e, sat);   /* row 0.. reused as output scratch */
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
