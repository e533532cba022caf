/*
 * harmonic_kernel_avx2.inc - the host's AVX2 row loop of harmonic_kernel.c (the
 * row kernels' overhead in intrinsics, chosen at run time; the same results bit
 * for bit as the plain C loop). Included by harmonic_kernel.c inside
 * #if HARMONIC_KERNEL_CLONES, never compiled on its own: it is one translation
 * unit with the scalar kernels so that it shares their static inline helpers
 * (res_of, rows_of, other_cell, hk_line_start, HK_CELL32) and harmonic_kernel.c's
 * -O3, and the Cortex-M3 build never sees it. The design is at the top of
 * harmonic_kernel.c and in docs/performance_harmonic.md, "Kernel, round 3/4".
 */
#include <immintrin.h>

/* AVX2 row loop (host only). Same runs, same arithmetic (HK_CELL32 on 8
 * lanes), same results; what differs is the overhead: no scalar remainder
 * (the last chunk of a run is computed whole and kept only on the run's own
 * cells: a lane mask on the residual, a blend on the stores), one vector of
 * residual maxima for the whole row (reduced once), and red-black runs in
 * place with two contiguous loads per row and operand (de-interleaved by
 * shuffles, re-interleaved for the stores: no row buffer, no copy back). The
 * last chunk reads up to 16 cells past a run: HARMONIC_ROW_PAD pads the
 * fields and line buffers; cells past the run are stored back unchanged. */
#define HK_AVX2 __attribute__((target("avx2")))
#ifndef HK_GATHER_MIN
#define HK_GATHER_MIN 2
#endif
#define HK_LD(ptr) _mm256_loadu_si256((const __m256i *)(const void *)(ptr))
#define HK_ST(ptr, x) _mm256_storeu_si256((__m256i *)(void *)(ptr), (x))

/* hk_first + 8 - k: the lane mask of the first k lanes (1 <= k <= 8) */
static const int32_t hk_first[16] = { -1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0 };

/* Lanes 0..7 of the even (c = 0x88) or odd (0xDD) cells of the 16 at a, b:
 * a[0] a[2] b[0] b[2] | a[4] a[6] b[4] b[6] (per 128-bit half, so that
 * unpacking with the other colour restores a and b). */
#define HK_EVEN(a, b) \
    _mm256_castps_si256(_mm256_shuffle_ps(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b), 0x88))
#define HK_ODD(a, b) \
    _mm256_castps_si256(_mm256_shuffle_ps(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b), 0xDD))

/* HK_CELL32 on 8 lanes: returns the rounded means, *res = the residuals
 * max(ceil(s/4) - v, v - floor(s/4)) (>= 0). */
HK_AVX2 static inline __m256i hk8_cell1(__m256i l, __m256i rt, __m256i up, __m256i dn, __m256i v, __m256i *res,
                                        const __m256i one)
{
    __m256i u = _mm256_add_epi32(l, rt);
    __m256i w = _mm256_add_epi32(up, dn);
    __m256i x = _mm256_xor_si256(u, w);
    __m256i a = _mm256_add_epi32(_mm256_and_si256(u, w), _mm256_srli_epi32(x, 1));
    __m256i a1 = _mm256_add_epi32(a, one);
    __m256i hi = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_add_epi32(a1, _mm256_and_si256(x, one)), 1), v);
    __m256i lo = _mm256_sub_epi32(v, _mm256_srli_epi32(a, 1));
    *res = _mm256_max_epi32(hi, lo);
    return _mm256_srli_epi32(a1, 1);
}

HK_AVX2 static inline __m256i hk8_cell(__m256i l, __m256i rt, __m256i up, __m256i dn, __m256i v, __m256i *res)
{
    return hk8_cell1(l, rt, up, dn, v, res, _mm256_set1_epi32(1));
}

/* x as an opaque value: kept in a register or on the stack, not
 * rebuilt from an immediate in every block that uses it (GCC does that to
 * the splatted constants in the last chunk of a run). */
#define HK_OPAQUE(x) __asm__("" : "+x"(x))

/* The constants of the red-black row loops (HK_OPAQUE, from hk_row_avx2):
 * 1, 2^30 and w8 (hk8_sor_step) in every lane. */
typedef struct {
    __m256i one, onev, w8;
} hk_k_t;

/* Jacobi over n contiguous simple cells (as jacobi_run); acc: lane maxima. */
HK_AVX2 static inline __m256i hk8_jacobi(hq30_t *out, const hq30_t *cur, const hq30_t *up, const hq30_t *dn,
                                         int32_t n, __m256i acc)
{
    const hq30_t *const end = cur + (n & ~7);
    const ptrdiff_t dout = out - cur, dup = up - cur, ddn = dn - cur;
    __m256i res, mean;
    for (; cur < end; cur += 8) {
        mean = hk8_cell(HK_LD(cur - 1), HK_LD(cur + 1), HK_LD(cur + dup), HK_LD(cur + ddn), HK_LD(cur), &res);
        acc = _mm256_max_epi32(acc, res);
        HK_ST(cur + dout, mean);
    }
    if ((n & 7) != 0) {
        __m256i keep = HK_LD(hk_first + 8 - (n & 7));
        mean = hk8_cell(HK_LD(cur - 1), HK_LD(cur + 1), HK_LD(cur + dup), HK_LD(cur + ddn), HK_LD(cur), &res);
        acc = _mm256_max_epi32(acc, _mm256_and_si256(res, keep));
        HK_ST(cur + dout, _mm256_blendv_epi8(HK_LD(cur + dout), mean, keep));
    }
    return acc;
}

/* 8 red-black cells z[0], z[2], ..., z[14] (rows above and below at z + du,
 * z + dd): the means and residuals in the lane order of HK_EVEN, the
 * untouched other colour in *rt. */
HK_AVX2 static inline __m256i hk8_gs16(const hq30_t *z, ptrdiff_t du, ptrdiff_t dd, __m256i *v, __m256i *rt,
                                       __m256i *res, const __m256i one)
{
    __m256i a = HK_LD(z), b = HK_LD(z + 8);
    *v = HK_EVEN(a, b);
    *rt = HK_ODD(a, b);
    __m256i lt = HK_EVEN(HK_LD(z - 1), HK_LD(z + 7));
    __m256i uu = HK_EVEN(HK_LD(z + du), HK_LD(z + du + 8));
    __m256i dn = HK_EVEN(HK_LD(z + dd), HK_LD(z + dd + 8));
    return hk8_cell1(lt, *rt, uu, dn, *v, res, one);
}

/* The SOR step of sor_run on 8 lanes, from the Gauss-Seidel means and the
 * old values v: delta = mean - v (|delta| <= 2^30), ex = trunc0(delta w /
 * 2^24) with w = omega_q24 - 2^24 in [1, 2^24): w8 = w << 8 (< 2^32) in
 * every 32-bit lane; vpmuludq of |delta| by w8 on the even and on the odd
 * lanes (< 2^62) leaves floor(|delta| w / 2^24) (< 2^30) in the high half of
 * each 64-bit product, moved down on the even lanes and blended; then the
 * sign of delta put back (vpsignd: truncation toward zero, 0 when delta is
 * 0); y = mean + ex in (-2^30, 2^31) (|ex| < |delta|) fits int32 and is
 * projected onto [0, 2^30]. *eq: -1 in the lanes that were not projected
 * (the clamps are the other lanes: hk_cnt_t). */
HK_AVX2 static inline __m256i hk8_sor_step1(__m256i mean, __m256i v, __m256i w8, __m256i *eq, const __m256i onev)
{
    const __m256i zero = _mm256_setzero_si256();
    __m256i delta = _mm256_sub_epi32(mean, v);
    __m256i ad = _mm256_abs_epi32(delta);
    __m256i ev = _mm256_srli_epi64(_mm256_mul_epu32(ad, w8), 32);
    __m256i od = _mm256_mul_epu32(_mm256_srli_epi64(ad, 32), w8);
    __m256i y = _mm256_add_epi32(mean, _mm256_sign_epi32(_mm256_blend_epi32(ev, od, 0xAA), delta));
    __m256i yc = _mm256_min_epi32(_mm256_max_epi32(y, zero), onev);
    *eq = _mm256_cmpeq_epi32(yc, y);
    return yc;
}

HK_AVX2 static inline __m256i hk8_sor_step(__m256i mean, __m256i v, __m256i w8, __m256i *eq)
{
    return hk8_sor_step1(mean, v, w8, eq, _mm256_set1_epi32(HQ30_ONE));
}

/* The projections of the SOR updates of a row on 8 lanes: n updates counted,
 * eq = -(the updates not projected) per lane; clamps = n + the sum of eq. */
typedef struct {
    __m256i eq;
    int32_t n;
} hk_cnt_t;

/* hk_gs_keep[k]: the lane mask of the first k red-black cells in the lane
 * order of HK_EVEN (cells 0, 1, 4, 5, 2, 3, 6, 7 of the 8). */
static const int32_t hk_gs_keep[8][8] = {
    { 0, 0, 0, 0, 0, 0, 0, 0 },     { -1, 0, 0, 0, 0, 0, 0, 0 },     { -1, -1, 0, 0, 0, 0, 0, 0 },
    { -1, -1, 0, 0, -1, 0, 0, 0 },  { -1, -1, 0, 0, -1, -1, 0, 0 },  { -1, -1, -1, 0, -1, -1, 0, 0 },
    { -1, -1, -1, -1, -1, -1, 0, 0 }, { -1, -1, -1, -1, -1, -1, -1, 0 },
};

/* Gauss-Seidel (sor 0) or SOR (sor 1: the step above with k->w8, the
 * projections counted in *cn) in place over the m cells q[0], q[2], ...,
 * q[2m - 2] (as gs_run and sor_run), rows above and below at q + du and
 * q + dd. */
HK_AVX2 static inline __m256i hk8_gs(hq30_t *q, ptrdiff_t du, ptrdiff_t dd, int32_t m, __m256i acc,
                                     const int sor, const hk_k_t *k, hk_cnt_t *cn)
{
    hq30_t *const end = q + 2 * (m & ~7);
    __m256i v, rt, res, mean, cl;
    if (sor) {
        cn->n += m;
    }
    for (; q < end; q += 16) {
        mean = hk8_gs16(q, du, dd, &v, &rt, &res, k->one);
        acc = _mm256_max_epi32(acc, res);
        if (sor) {
            mean = hk8_sor_step1(mean, v, k->w8, &cl, k->onev);
            cn->eq = _mm256_add_epi32(cn->eq, cl);
        }
        HK_ST(q, _mm256_unpacklo_epi32(mean, rt));
        HK_ST(q + 8, _mm256_unpackhi_epi32(mean, rt));
    }
    if ((m & 7) != 0) {
        __m256i keep = HK_LD(hk_gs_keep[m & 7]);
        mean = hk8_gs16(q, du, dd, &v, &rt, &res, k->one);
        acc = _mm256_max_epi32(acc, _mm256_and_si256(res, keep));
        if (sor) {
            mean = hk8_sor_step1(mean, v, k->w8, &cl, k->onev);
            cn->eq = _mm256_add_epi32(cn->eq, _mm256_and_si256(cl, keep));
        }
        mean = _mm256_blendv_epi8(v, mean, keep);
        HK_ST(q, _mm256_unpacklo_epi32(mean, rt));
        HK_ST(q + 8, _mm256_unpackhi_epi32(mean, rt));
    }
    return acc;
}

/* Residual over n contiguous simple cells at q (row length rl), as check_run. */
HK_AVX2 static inline __m256i hk8_check(const hq30_t *q, int32_t rl, int32_t n, __m256i acc)
{
    int32_t j = 0;
    __m256i res;
    for (; j + 8 <= n; j += 8) {
        (void)hk8_cell(HK_LD(q + j - 1), HK_LD(q + j + 1), HK_LD(q + j - rl), HK_LD(q + j + rl), HK_LD(q + j), &res);
        acc = _mm256_max_epi32(acc, res);
    }
    if (j < n) {
        __m256i keep = HK_LD(hk_first + 8 - (n - j));
        (void)hk8_cell(HK_LD(q + j - 1), HK_LD(q + j + 1), HK_LD(q + j - rl), HK_LD(q + j + rl), HK_LD(q + j), &res);
        acc = _mm256_max_epi32(acc, _mm256_and_si256(res, keep));
    }
    return acc;
}

/* The other cells of one row call, collected by hk_row_avx2 (the order of
 * the updates within a call does not matter: Jacobi reads the old values,
 * a red-black half sweep the other colour, except across an odd x seam:
 * hk_row_avx2), in one loop per mode (HK_M_*)
 * and field, from the neighbour mask in the run byte (HRUN_OTHER | m << 1,
 * m bits 0-3 for up, down, left, right: that neighbour is in the operator
 * row). The same s and den as other_cell, so the same update, branch-free:
 * all four neighbours are loaded (vu and vd point at some row when absent,
 * the columns wrap) and the mask selects. The rounded quotient s / den is
 * (s + den/2) * M[den] >> 33 with M = 2^33 / den rounded up, exact for
 * s + den/2 < 2^32 (den 3; den 1, 2, 4 are shifts). The means lie in
 * [0, 1] (s <= den), so only SOR can project. */
#define HK_M_CHECK 0
#define HK_M_JACOBI 1
#define HK_M_GS 2
#define HK_M_SOR 3
static const uint64_t hk_recip[5] = { 0, (uint64_t)1 << 33, (uint64_t)1 << 32, 0xAAAAAAABu, (uint64_t)1 << 31 };

typedef struct {
    harmonic_t *h;
    hq30_t *p;                     /* the row, updated */
    const hq30_t *vu, *vd, *vc;    /* the values read (never NULL) */
    int32_t C, om;
} hk_oth_t;

static inline __attribute__((always_inline)) hq30_t hk_others_t(const hk_oth_t *o, const int mode, const int fd,
                                                                const uint32_t *oc, int32_t no, hq30_t est)
{
    hq30_t *const p = o->p;
    const hq30_t *const vu = o->vu, *const vd = o->vd, *const vc = o->vc;
    const int32_t C = o->C;
    const uint32_t fill = fd ? (uint32_t)HQ30_ONE : 0u;
    for (int32_t i = 0; i < no; i++) {
        const int32_t c = (int32_t)(oc[i] & 0xFFFFu);
        const unsigned b = oc[i] >> 16;
        const int32_t cl = c > 0 ? c - 1 : C - 1, cr = c < C - 1 ? c + 1 : 0;
        uint32_t su = (uint32_t)vu[c], sd = (uint32_t)vd[c], sl = (uint32_t)vc[cl], sr = (uint32_t)vc[cr];
        su = (b & 2u) != 0u ? su : fill;
        sd = (b & 4u) != 0u ? sd : fill;
        sl = (b & 8u) != 0u ? sl : fill;
        sr = (b & 16u) != 0u ? sr : fill;
        const int64_t s = (int64_t)(su + sd) + (int64_t)(sl + sr);   /* pair sums <= 2^31 */
        const int32_t den = fd ? 4 : hk_den[(b >> 1) & 15u];
        const int64_t old = mode == HK_M_JACOBI ? vc[c] : p[c];
        const hq30_t res = hres4(s - (int64_t)den * old);
        est = res > est ? res : est;
        if (mode == HK_M_CHECK) {
            continue;
        }
        const int64_t mean = fd ? (s + 2) >> 2
                                : (int64_t)(((uint64_t)s + (uint64_t)(den >> 1)) * hk_recip[den] >> 33);
        if (mode != HK_M_SOR) {
            p[c] = (hq30_t)mean;
            continue;
        }
        int64_t delta = mean - old;
        if (delta != 0) {
            int64_t ex = delta * (int64_t)(o->om - (1 << 24));
            ex = ex >= 0 ? ex >> 24 : -((-ex) >> 24);
            p[c] = hproject(o->h, old + delta + ex);
        }
    }
    return est;
}

__attribute__((noinline)) static hq30_t hk_others(const hk_oth_t *o, int mode, int f, const uint32_t *oc, int32_t no,
                                                  hq30_t est)
{
    int fd = f == HFIELD_D;
    switch (mode * 2 + fd) {
    case HK_M_CHECK * 2: return hk_others_t(o, HK_M_CHECK, 0, oc, no, est);
    case HK_M_CHECK * 2 + 1: return hk_others_t(o, HK_M_CHECK, 1, oc, no, est);
    case HK_M_JACOBI * 2: return hk_others_t(o, HK_M_JACOBI, 0, oc, no, est);
    case HK_M_JACOBI * 2 + 1: return hk_others_t(o, HK_M_JACOBI, 1, oc, no, est);
    case HK_M_GS * 2: return hk_others_t(o, HK_M_GS, 0, oc, no, est);
    case HK_M_GS * 2 + 1: return hk_others_t(o, HK_M_GS, 1, oc, no, est);
    case HK_M_SOR * 2: return hk_others_t(o, HK_M_SOR, 0, oc, no, est);
    default: return hk_others_t(o, HK_M_SOR, 1, oc, no, est);
    }
}

/* A run of other cells with the same neighbour mask (the run byte b) at
 * columns c, c + step, ..., < c + len, on 8 lanes: the cells in between (the
 * other colour when step is 2) are computed and not kept. phi_D (den 4): the
 * absent neighbours read as 1, then HK_CELL32; phi_N (den = 1, 2, 3, from
 * the mask; the caller sends no other den): s = the masked sum (< 2^32),
 * mean = (s + den/2) / den as in hk_others (den 3: (s + 1) * M >> 33 on the
 * even and odd lanes), residual ceil(|s - den v| / 4) with |.| the unsigned
 * max - min. Jacobi reads vc (the old row), stores to p; SOR: hk8_sor_step
 * on the means, the projections counted in *cn. */
HK_AVX2 static inline __m256i hk8_masked(const hk_oth_t *o, int mode, int fd, int32_t c, int32_t len, unsigned b,
                                         int32_t den, __m256i acc, hk_cnt_t *cn)
{
    const hq30_t *vu = o->vu + c, *vd = o->vd + c, *vc = o->vc + c;
    hq30_t *out = o->p + c;
    const __m256i mu = _mm256_set1_epi32(-(int32_t)((b >> 1) & 1u)), md = _mm256_set1_epi32(-(int32_t)((b >> 2) & 1u));
    const __m256i ml = _mm256_set1_epi32(-(int32_t)((b >> 3) & 1u)), mr = _mm256_set1_epi32(-(int32_t)((b >> 4) & 1u));
    const __m256i colour = mode == HK_M_GS || mode == HK_M_SOR ? _mm256_setr_epi32(-1, 0, -1, 0, -1, 0, -1, 0)
                                                                : _mm256_set1_epi32(-1);
    const __m256i w8 = _mm256_set1_epi32((int32_t)((uint32_t)(o->om - (1 << 24)) << 8));
    const __m256i onev = _mm256_set1_epi32(HQ30_ONE);
    const __m256i magic = _mm256_set1_epi32((int32_t)0xAAAAAAABu);
    if (mode == HK_M_SOR) {
        cn->n += (len + 1) >> 1;
    }
    for (int32_t j = 0; j < len; j += 8) {
        __m256i keep = colour;
        if (len - j < 8) {
            keep = _mm256_and_si256(keep, HK_LD(hk_first + 8 - (len - j)));
        }
        __m256i u = HK_LD(vu + j), d = HK_LD(vd + j), l = HK_LD(vc + j - 1), r = HK_LD(vc + j + 1);
        __m256i v = HK_LD(vc + j);
        __m256i mean, res;
        if (fd) {
            u = _mm256_blendv_epi8(onev, u, mu);
            d = _mm256_blendv_epi8(onev, d, md);
            l = _mm256_blendv_epi8(onev, l, ml);
            r = _mm256_blendv_epi8(onev, r, mr);
            mean = hk8_cell(l, r, u, d, v, &res);
        } else {
            __m256i sum = _mm256_add_epi32(_mm256_add_epi32(_mm256_and_si256(u, mu), _mm256_and_si256(d, md)),
                                           _mm256_add_epi32(_mm256_and_si256(l, ml), _mm256_and_si256(r, mr)));
            __m256i t;
            if (den == 3) {
                __m256i x = _mm256_add_epi32(sum, _mm256_set1_epi32(1));
                __m256i ev = _mm256_srli_epi64(_mm256_mul_epu32(x, magic), 33);
                __m256i od = _mm256_srli_epi64(_mm256_mul_epu32(_mm256_srli_epi64(x, 32), magic), 33);
                mean = _mm256_or_si256(ev, _mm256_slli_epi64(od, 32));
                t = _mm256_add_epi32(v, _mm256_add_epi32(v, v));
            } else if (den == 2) {
                mean = _mm256_srli_epi32(_mm256_add_epi32(sum, _mm256_set1_epi32(1)), 1);
                t = _mm256_add_epi32(v, v);
            } else {
                mean = sum;
                t = v;
            }
            __m256i ad = _mm256_sub_epi32(_mm256_max_epu32(sum, t), _mm256_min_epu32(sum, t));
            res = _mm256_srli_epi32(_mm256_add_epi32(ad, _mm256_set1_epi32(3)), 2);
        }
        acc = _mm256_max_epi32(acc, _mm256_and_si256(res, keep));
        if (mode == HK_M_SOR) {
            __m256i cl;
            mean = hk8_sor_step(mean, v, w8, &cl);
            cn->eq = _mm256_add_epi32(cn->eq, _mm256_and_si256(cl, keep));
        }
        if (mode != HK_M_CHECK) {
            __m256i cur = mode == HK_M_JACOBI ? HK_LD(out + j) : v;
            HK_ST(out + j, _mm256_blendv_epi8(cur, mean, keep));
        }
    }
    return acc;
}

/* The collected other cells (column | run byte << 16, as for hk_others) 8
 * at a time: the neighbours and old values gathered (the columns wrap; vu
 * and vd point at some row when absent), the same arithmetic as
 * hk8_masked with per-lane masks (phi_N: den 0-3 per lane, the mean chosen
 * among s, (s + 1) >> 1 and (s + 1) * M >> 33), the new values stored one by
 * one; SOR: hk8_sor_step on the means. Not for phi_N cells with den 4 (s
 * may reach 2^32). */
HK_AVX2 static inline __attribute__((always_inline)) __m256i hk8_gather_t(const hk_oth_t *o, const int mode,
                                                                         const int fd, const uint32_t *oc, int32_t no,
                                                                         __m256i acc, hk_cnt_t *cn)
{
    const int *vu = (const int *)o->vu, *vd = (const int *)o->vd, *vc = (const int *)o->vc;
    const __m256i zero = _mm256_setzero_si256(), one = _mm256_set1_epi32(1), lo16 = _mm256_set1_epi32(0xFFFF);
    const __m256i last = _mm256_set1_epi32(o->C - 1), onev = _mm256_set1_epi32(HQ30_ONE);
    const __m256i b2 = _mm256_set1_epi32(2), b4 = _mm256_set1_epi32(4), b8 = _mm256_set1_epi32(8);
    const __m256i b16 = _mm256_set1_epi32(16), magic = _mm256_set1_epi32((int32_t)0xAAAAAAABu);
    const __m256i w8 = _mm256_set1_epi32((int32_t)((uint32_t)(o->om - (1 << 24)) << 8));
    int32_t out[8];
    if (mode == HK_M_SOR) {
        cn->n += no;
    }
    for (int32_t i = 0; i < no; i += 8) {
        int32_t cnt = no - i < 8 ? no - i : 8;
        __m256i keep = HK_LD(hk_first + 8 - cnt);
        __m256i en = _mm256_and_si256(HK_LD(oc + i), keep);   /* lanes past no: column 0, mask 0 */
        __m256i c = _mm256_and_si256(en, lo16), b = _mm256_srli_epi32(en, 16);
        __m256i cl = _mm256_blendv_epi8(_mm256_sub_epi32(c, one), last, _mm256_cmpeq_epi32(c, zero));
        __m256i cr = _mm256_blendv_epi8(_mm256_add_epi32(c, one), zero, _mm256_cmpeq_epi32(c, last));
        __m256i u = _mm256_i32gather_epi32(vu, c, 4), d = _mm256_i32gather_epi32(vd, c, 4);
        __m256i l = _mm256_i32gather_epi32(vc, cl, 4), r = _mm256_i32gather_epi32(vc, cr, 4);
        __m256i v = _mm256_i32gather_epi32(vc, c, 4);
        __m256i mu = _mm256_cmpeq_epi32(_mm256_and_si256(b, b2), b2), md = _mm256_cmpeq_epi32(_mm256_and_si256(b, b4), b4);
        __m256i ml = _mm256_cmpeq_epi32(_mm256_and_si256(b, b8), b8);
        __m256i mr = _mm256_cmpeq_epi32(_mm256_and_si256(b, b16), b16);
        __m256i mean, res;
        if (fd) {
            u = _mm256_blendv_epi8(onev, u, mu);
            d = _mm256_blendv_epi8(onev, d, md);
            l = _mm256_blendv_epi8(onev, l, ml);
            r = _mm256_blendv_epi8(onev, r, mr);
            mean = hk8_cell(l, r, u, d, v, &res);
        } else {
            __m256i sum = _mm256_add_epi32(_mm256_add_epi32(_mm256_and_si256(u, mu), _mm256_and_si256(d, md)),
                                           _mm256_add_epi32(_mm256_and_si256(l, ml), _mm256_and_si256(r, mr)));
            __m256i den = _mm256_sub_epi32(zero, _mm256_add_epi32(_mm256_add_epi32(mu, md), _mm256_add_epi32(ml, mr)));
            __m256i x = _mm256_add_epi32(sum, one);
            __m256i ev = _mm256_srli_epi64(_mm256_mul_epu32(x, magic), 33);
            __m256i od = _mm256_srli_epi64(_mm256_mul_epu32(_mm256_srli_epi64(x, 32), magic), 33);
            __m256i q3 = _mm256_or_si256(ev, _mm256_slli_epi64(od, 32));
            mean = _mm256_blendv_epi8(sum, _mm256_srli_epi32(x, 1), _mm256_cmpeq_epi32(den, b2));
            mean = _mm256_blendv_epi8(mean, q3, _mm256_cmpgt_epi32(den, b2));
            __m256i t = _mm256_mullo_epi32(v, den);
            __m256i ad = _mm256_sub_epi32(_mm256_max_epu32(sum, t), _mm256_min_epu32(sum, t));
            res = _mm256_srli_epi32(_mm256_add_epi32(ad, _mm256_set1_epi32(3)), 2);
        }
        acc = _mm256_max_epi32(acc, _mm256_and_si256(res, keep));
        if (mode == HK_M_SOR) {
            __m256i pr;
            mean = hk8_sor_step(mean, v, w8, &pr);
            cn->eq = _mm256_add_epi32(cn->eq, _mm256_and_si256(pr, keep));
        }
        if (mode != HK_M_CHECK) {
            HK_ST(out, mean);
            for (int32_t k = 0; k < cnt; k++) {
                o->p[oc[i + k] & 0xFFFFu] = out[k];
            }
        }
    }
    return acc;
}

/* hk8_gather_t, one copy per mode and field. */
HK_AVX2 __attribute__((noinline)) static __m256i hk8_gather(const hk_oth_t *o, int mode, int fd, const uint32_t *oc,
                                                            int32_t no, __m256i acc, hk_cnt_t *cn)
{
    switch (mode * 2 + fd) {
    case HK_M_CHECK * 2: return hk8_gather_t(o, HK_M_CHECK, 0, oc, no, acc, cn);
    case HK_M_CHECK * 2 + 1: return hk8_gather_t(o, HK_M_CHECK, 1, oc, no, acc, cn);
    case HK_M_JACOBI * 2: return hk8_gather_t(o, HK_M_JACOBI, 0, oc, no, acc, cn);
    case HK_M_JACOBI * 2 + 1: return hk8_gather_t(o, HK_M_JACOBI, 1, oc, no, acc, cn);
    case HK_M_GS * 2: return hk8_gather_t(o, HK_M_GS, 0, oc, no, acc, cn);
    case HK_M_GS * 2 + 1: return hk8_gather_t(o, HK_M_GS, 1, oc, no, acc, cn);
    case HK_M_SOR * 2: return hk8_gather_t(o, HK_M_SOR, 0, oc, no, acc, cn);
    default: return hk8_gather_t(o, HK_M_SOR, 1, oc, no, acc, cn);
    }
}

/* Largest lane. */
HK_AVX2 static inline int32_t hk8_max(__m256i a)
{
    __m128i m = _mm_max_epi32(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
    m = _mm_max_epi32(m, _mm_shuffle_epi32(m, 0x4E));
    m = _mm_max_epi32(m, _mm_shuffle_epi32(m, 0xB1));
    return _mm_cvtsi128_si32(m);
}

/* Sum of the lanes (counts). */
HK_AVX2 static inline int32_t hk8_sum(__m256i a)
{
    __m128i m = _mm_add_epi32(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
    m = _mm_add_epi32(m, _mm_shuffle_epi32(m, 0x4E));
    m = _mm_add_epi32(m, _mm_shuffle_epi32(m, 0xB1));
    return _mm_cvtsi128_si32(m);
}

/* The mode (HK_M_*) of a row call. */
#define HK_MODE(kind, step, om) \
    ((kind) != HKERN_SWEEP ? HK_M_CHECK : (step) == 1 ? HK_M_JACOBI : (om) == 1 << 24 ? HK_M_GS : HK_M_SOR)

/* What the row calls of one field and half sweep share, read once (the
 * stores through int32_t pointers would make the compiler reload them). */
typedef struct {
    hq30_t *v;               /* the field */
    const uint8_t *run;      /* its run bytes */
    int32_t n, rows;
    int seam;                /* red-black, wrapped in x, odd number of columns */
} hk_rc_t;

static inline void hk_rc_init(harmonic_t *h, int f, int32_t step, hk_rc_t *rc)
{
    rc->v = hfield(h, f);
    rc->run = h->run[f];
    rc->n = h->cols;
    rc->rows = h->rows;
    rc->seam = step == 2 && (h->wrap & HARMONIC_WRAP_X) != 0u && (h->cols & 1) != 0;
}

/* harmonic_kernel_row (host part) with the AVX2 run kernels, for a mode
 * known at compile time (one copy per mode: hk_row1_avx2, hk_rows_avx2). */
HK_AVX2 static inline __attribute__((always_inline)) hq30_t hk_row_avx2(harmonic_t *h, const hk_rc_t *rc,
                                                                        const int mode, int f, int32_t r, int32_t c,
                                                                        int32_t e, int32_t step, int32_t om, hq30_t est)
{
    hq30_t *v = rc->v;
    const int32_t n = rc->n;
    hq30_t *p = v + r * n;
    const uint8_t *run = rc->run + r * n;
    hk_oth_t o = { h, p, NULL, NULL, NULL, n, om };
    if (r > 0 && r < rc->rows - 1) {
        o.vu = mode == HK_M_JACOBI ? h->line_prev : p - n;
        o.vd = p + n;
        o.vc = mode == HK_M_JACOBI ? h->line_cur : p;
    } else {
        hk_rows_t rw;
        rows_of(h, v, r, mode == HK_M_JACOBI, &rw);
        o.vc = rw.vc;
        o.vu = rw.vu != NULL ? rw.vu : rw.vc;   /* absent: masked out */
        o.vd = rw.vd != NULL ? rw.vd : rw.vc;
    }
    hk_ext_t x = { 0, 0 };
    __m256i acc = _mm256_setzero_si256();
    hk_cnt_t cn = { _mm256_setzero_si256(), 0 };
    hk_k_t kk = { _mm256_set1_epi32(1), _mm256_set1_epi32(HQ30_ONE),
                  _mm256_set1_epi32((int32_t)((uint32_t)(om - (1 << 24)) << 8)) };
    HK_OPAQUE(kk.one);
    HK_OPAQUE(kk.onev);
    /* With an odd number of columns wrapped in x, cells 0 and C - 1 are
     * neighbours of one colour: the update of C - 1 reads the new value of 0
     * (as in the generic order), so C - 1 goes to the scalar list, after the
     * gathers (below the loop). */
    /* the other cells met (column | run byte << 16): for hk8_gather (8 slack
     * entries for its loads) and for hk_others */
    uint32_t oc[HARMONIC_MAX_DIM + 8], os[HARMONIC_MAX_DIM];
    int32_t no = 0, ns = 0;
    while (c < e) {
        unsigned b = run[c];
        if (b >= HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SIMPLE);
            int32_t end = c + len < e ? c + len : e;
            switch (mode) {
            case HK_M_CHECK:
                if (step == 1) {
                    acc = hk8_check(p + c, n, end - c, acc);
                } else {
                    check_run_strided(p, n, c, end, step, &x);
                }
                break;
            case HK_M_JACOBI:
                acc = hk8_jacobi(p + c, h->line_cur + c, h->line_prev + c, p + n + c, end - c, acc);
                break;
            case HK_M_GS:
                acc = hk8_gs(p + c, -(ptrdiff_t)n, n, (end - c + 1) >> 1, acc, 0, &kk, &cn);
                break;
            default:
                acc = hk8_gs(p + c, -(ptrdiff_t)n, n, (end - c + 1) >> 1, acc, 1, &kk, &cn);
                break;
            }
            c += step == 1 ? end - c : (end - c + 1) & ~1;   /* first column of the stride at or after end */
            continue;
        }
        if (b >= HRUN_SKIP) {
            int32_t len = (int32_t)(b - HRUN_SKIP);
            c += step == 1 ? len : (len + 1) & ~1;
            continue;
        }
        if ((b & HRUN_VEC) != 0u) {
            /* a run of other cells with the same mask (not in columns 0 and
             * C - 1, whose neighbours may wrap): on 8 lanes */
            unsigned bm = b & ~HRUN_VEC;
            int32_t k = c + step;
            while (k < e && k < n - 1 && (run[k] & ~HRUN_VEC) == bm) {
                k += step;
            }
            int32_t den = f == HFIELD_D ? 4 : hk_den[(b >> 1) & 15u];
            acc = hk8_masked(&o, mode, f == HFIELD_D, c, k - step + 1 - c, b, den, acc, &cn);
            c = k;
            continue;
        }
        if (f == HFIELD_N && hk_den[(b >> 1) & 15u] == 4) {
            os[ns++] = (uint32_t)c | (uint32_t)b << 16;
        } else {
            oc[no++] = (uint32_t)c | (uint32_t)b << 16;
        }
        c += step;
    }
    if (rc->seam && no > 0 && (oc[no - 1] & 0xFFFFu) == (uint32_t)(n - 1)) {
        os[ns++] = oc[--no];   /* the odd x seam: column C - 1 after column 0 */
    }
    if (no >= HK_GATHER_MIN) {
        hk_cnt_t g = { _mm256_setzero_si256(), 0 };   /* (cn does not escape) */
        acc = hk8_gather(&o, mode, f == HFIELD_D, oc, no, acc, &g);
        cn.eq = _mm256_add_epi32(cn.eq, g.eq);
        cn.n += g.n;
    } else if (no > 0) {
        est = hk_others(&o, mode, f, oc, no, est);
    }
    if (ns > 0) {
        est = hk_others(&o, mode, f, os, ns, est);
    }
    if (mode == HK_M_SOR) {
        h->clamps += cn.n + hk8_sum(cn.eq);
    }
    hq30_t am = hk8_max(acc);
    est = am > est ? am : est;
    hq30_t rm = res_of(&x);
    return rm > est ? rm : est;
}

/* One row, out of line (harmonic_kernel_row). */
HK_AVX2 __attribute__((noinline)) static hq30_t hk_row1_avx2(harmonic_t *h, int kind, int f, int32_t r, int32_t c,
                                                             int32_t e, int32_t step, int32_t om, hq30_t est)
{
    hk_rc_t rc;
    hk_rc_init(h, f, step, &rc);
    switch (HK_MODE(kind, step, om)) {
    case HK_M_CHECK: return hk_row_avx2(h, &rc, HK_M_CHECK, f, r, c, e, step, om, est);
    case HK_M_JACOBI: return hk_row_avx2(h, &rc, HK_M_JACOBI, f, r, c, e, step, om, est);
    case HK_M_GS: return hk_row_avx2(h, &rc, HK_M_GS, f, r, c, e, step, om, est);
    default: return hk_row_avx2(h, &rc, HK_M_SOR, f, r, c, e, step, om, est);
    }
}

/* harmonic_kernel_rows with the AVX2 row loop inlined (one call for the rows:
 * the set-up of the call and of fine_work once, not per row). */
HK_AVX2 static inline __attribute__((always_inline)) int32_t hk_rows_m(harmonic_t *h, const int mode, int f, int32_t r,
                                                                       int32_t lim, int32_t step, int colour,
                                                                       int32_t om, int64_t left, int64_t *spent,
                                                                       hq30_t *est)
{
    int32_t r0 = r;
    int64_t used = 0;
    hq30_t m = *est;
    hk_rc_t rc;
    hk_rc_init(h, f, step, &rc);
    for (; r < lim; r++) {
        int32_t c0 = step == 2 ? (r + colour) & 1 : 0;
        int32_t len = c0 >= rc.n ? 0 : (rc.n - c0 + step - 1) >> (step - 1);
        if (len > left - used) {
            break;
        }
        if (mode == HK_M_JACOBI) {
            hk_line_start(h, f, r);
        }
        if (len > 0) {
            m = hk_row_avx2(h, &rc, mode, f, r, c0, c0 + (len - 1) * step + 1, step, om, m);
        }
        used += len;
    }
    *spent = used;
    *est = m;
    return r - r0;
}

HK_AVX2 __attribute__((noinline)) static int32_t hk_rows_avx2(harmonic_t *h, int kind, int f, int32_t r,
                                                              int32_t lim, int32_t step, int colour, int32_t om,
                                                              int64_t left, int64_t *spent, hq30_t *est)
{
    switch (HK_MODE(kind, step, om)) {
    case HK_M_CHECK: return hk_rows_m(h, HK_M_CHECK, f, r, lim, step, colour, om, left, spent, est);
    case HK_M_JACOBI: return hk_rows_m(h, HK_M_JACOBI, f, r, lim, step, colour, om, left, spent, est);
    case HK_M_GS: return hk_rows_m(h, HK_M_GS, f, r, lim, step, colour, om, left, spent, est);
    default: return hk_rows_m(h, HK_M_SOR, f, r, lim, step, colour, om, left, spent, est);
    }
}
