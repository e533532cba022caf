/*
 * fixed_eig.c - eigenvalues of small symmetric q16 matrices: the closed form for
 * 2 x 2 (q16_sym2_eig) and cyclic Jacobi for n x n, n <= 6 (q16_sym_eig).
 * (The other matrix routines: fixed_mat.c.)
 *
 * Internal format:
 * - sym_eig: the matrix is scaled by a power of two so that its largest entry
 *   is in [2^44, 2^45) (int64, always a left shift: no input bit is lost),
 *   cyclic Jacobi rotations with the tangent in Q30 and cos/sin in Q62
 *   (128-bit products), applied exactly to first order, then scaled back with
 *   one rounding.
 * Accuracy (measured by tests/unit/test_fixed_mat.c against a binary64 reference):
 *   sym2_eig <= 0.5 + 2^-8 LSB over the whole range (measured 0.502);
 *   sym_eig <= 0.51 LSB for n <= 6 and |a_ij| <= 5000 (measured 0.5000).
 */
#include "fixed/fixed_mat_internal.h"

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
