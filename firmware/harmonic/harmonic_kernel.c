/*
 * harmonic_kernel.c - the row kernels of the relaxation sweeps (Jacobi,
 * red-black Gauss-Seidel / SOR, the residual check): plain scalar C, which the
 * Cortex-M3 build (HARMONIC_KERNEL_COMPACT: the SOR row kernel only) and a host
 * without AVX2 run, and on a host with AVX2 an intrinsics row loop chosen at
 * run time (below), with the same results bit for bit.
 *
 * Why: the generic cell update (hsor_cell, jacobi_cell in harmonic.c) finds
 * its four neighbours through the wrap/edge logic, tests each neighbour's type
 * and divides by a variable count: about 170 instructions per cell update on
 * x86-64 (callgrind, maps/rooms_256.map). Most relaxed cells are "simple":
 * not on the grid's outer ring and, for phi_N, without an obstacle neighbour.
 * For them the update is the plain 5-point mean of the four stored neighbour
 * values, because the stored values already are the boundary values: phi_D
 * holds 1 in obstacles (and in unreached free cells) and 0 in goals; phi_N
 * holds 0 in goals and 1 at the source. harmonic_label() classifies the cells
 * of each row into runs (harmonic_t.run, HRUN_* in harmonic_internal.h):
 * simple cells, cells that field f does not relax (skipped in one step), and
 * the other relaxed cells (ring, next to an obstacle for phi_N), which take
 * the general update (other_cell below: the same sums as hrow, without the
 * out-of-line calls). Results are bit-for-bit those of the generic code.
 *
 * Arithmetic per simple cell (exactly the generic update with den = 4):
 *   s     = sum of the four neighbours           (0..2^32)
 *   mean  = (s + 2) >> 2                         (rounded, in [0, 2^30]: no projection)
 *   res   = ceil(|s - 4 v| / 4) = max(ceil(s/4) - v, v - floor(s/4))
 *   SOR:  v + delta + trunc0(delta (omega - 1))  projected onto [0, 1], counted
 * The Jacobi, Gauss-Seidel and check kernels work in 32-bit unsigned lanes
 * (which the host compiler vectorises; harmonic_kernel.o is built with -O3):
 * every stored value is in [0, 2^30] (all updates are projected, the
 * boundary values are 0 and 1), so u = a + b and w = c + d are <= 2^31 and
 *   A = floor(s/2) = (u & w) + ((u ^ w) >> 1)   (the carry-free average), b = s & 1 = (u ^ w) & 1
 *   floor(s/4) = A >> 1,  mean = (A + 1) >> 1,  ceil(s/4) = (A + b + 1) >> 1
 * (floor((t + 2)/4) = floor((floor(t/2) + 1)/2) for t >= 0), and both
 * residual terms are in [-2^30, 2^30]. The scalar SOR kernel (sor_run, the
 * plain C and Cortex-M3 path) does the same in 32 bits and forms only the
 * product delta (omega - 1) (up to 54 bits) as one 32 x 32 -> 64 multiply. The AVX2 path below does the same SOR step in 32-bit lanes
 * (hk8_sor_step): |delta| <= 2^30 times w << 8 (w = omega_q24 - 2^24 <
 * 2^24) by vpmuludq, the high halves of the 64-bit products, the sign put
 * back with vpsignd (truncation toward zero), the projection and its count
 * by compare masks; bit-for-bit the int64 result.
 *
 * Host with AVX2 (GCC, x86-64 Linux, chosen at run time): the row loop
 * hk_row_avx2 in intrinsics, for the overhead around the arithmetic: whole
 * 8-lane chunks with a masked last one (no scalar remainder; the fields and
 * line buffers have HARMONIC_ROW_PAD cells of slack for the reads past a run),
 * red-black runs in place (two contiguous loads per row and operand,
 * de-interleaved by shuffles), runs of other cells with one neighbour mask on
 * 8 lanes, the remaining other cells of a row 8 at a time with gathers, and
 * harmonic_kernel_rows taking all the whole rows of a half sweep that the
 * budget covers in one call; one copy of the row loop per mode (check,
 * Jacobi, Gauss-Seidel, SOR with omega > 1), SOR through the same runs,
 * masked runs and gathers as Gauss-Seidel. docs/performance_harmonic.md,
 * "Kernel, round 3" and "Kernel, round 4".
 */
#include <string.h>

#include "harmonic/harmonic_cost.h"
#include "harmonic/harmonic_internal.h"

/* Running extremes of d4 = s - 4 v over a row (SOR kernel): max |d4| =
 * max(hi, -lo); tracking both costs two compare-and-move pairs per cell, one
 * less than |d4| then max. */
typedef struct {
    int64_t hi, lo;
} hk_ext_t;

/* Max |d4|, converted to the Q1.30 residual ceil(|d4| / 4). */
static inline hq30_t res_of(const hk_ext_t *x)
{
    int64_t m = x->hi > -x->lo ? x->hi : -x->lo;
    return (hq30_t)((m + 3) >> 2);
}

/* The 32-bit cell arithmetic (see the top of the file): from the pair sums u
 * (left + right) and w (up + down) and the old value v, the rounded mean and
 * the two residual terms ceil(s/4) - v and v - floor(s/4). */
#define HK_CELL32(u, w, v, mean, rhi, rlo)                                  \
    do {                                                                    \
        uint32_t a_ = ((u) & (w)) + (((u) ^ (w)) >> 1);                     \
        uint32_t a1_ = a_ + 1u;                                             \
        (mean) = a1_ >> 1;                                                  \
        (rhi) = (int32_t)((a1_ + (((u) ^ (w)) & 1u)) >> 1) - (v);           \
        (rlo) = (v) - (int32_t)(a_ >> 1);                                   \
    } while (0)

/* SOR (omega_q24 > 1 << 24, w = omega_q24 - 2^24 < 2^24) over columns c, c + 2,
 * ... < e of the row at p (n = row length), all simple; returns max(res, the
 * largest residual before the update); counts projections in *clamps. The
 * right neighbour of one cell is the left one of the next (same colour cells
 * are never neighbours): three loads per cell. In 32-bit lanes as HK_CELL32
 * (the mean, the residual), delta = mean - v (|delta| <= 2^30) and the
 * over-relaxation excess delta w >> 24 truncated toward zero from one 32 x 32
 * -> 64-bit product (SMULL on the Cortex-M3: the int64 form took ~90
 * instructions a cell there, this ~40; harmonic_cost.h); y = mean + excess is in
 * (-2^30, 2^31), so int32 holds it before the projection. */
static hq30_t sor_run(hq30_t *p, int32_t n, int32_t c, int32_t e, int32_t w, hq30_t res, int64_t *clamps)
{
    hq30_t *q = p + c;
    hq30_t *const end = p + e;
    int32_t hi = res, lo = res, nclamp = 0;
    uint32_t left = (uint32_t)q[-1];
    for (; q < end; q += 2) {
        uint32_t right = (uint32_t)q[1];
        uint32_t u = left + right, wv = (uint32_t)q[-n] + (uint32_t)q[n];
        int32_t v = q[0];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, wv, v, mean, rhi, rlo);
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
        int64_t ex = (int64_t)((int32_t)mean - v) * w;
        ex = (ex + (ex < 0 ? ((int64_t)1 << 24) - 1 : 0)) >> 24;   /* truncated toward zero */
        int32_t y = (int32_t)mean + (int32_t)ex;
        nclamp += (y < 0) + (y > HQ30_ONE);
        y = y < 0 ? 0 : y;
        y = y > HQ30_ONE ? HQ30_ONE : y;
        q[0] = y;
        left = right;
    }
    *clamps += nclamp;
    return hi > lo ? hi : lo;
}

#if HARMONIC_KERNEL_COMPACT
/* An "other" cell of phi_N off the grid's outer ring (the compact build's fast path; the
 * generic hsor_cell / harmonic_check_cell give the same bits, ~300 instructions on the M3):
 * its neighbours are at -1, +1, -n, +n, and it has at least one obstacle neighbour (else it
 * would be simple) and, being reached, at least one that is not, so den is 1..3 and the sum
 * of the den values in [0, 2^30] fits 32 bits. w >= 0: the SOR step (w = omega_q24 - 2^24,
 * the excess truncated toward zero, projected, counted); w < 0: the residual only. Returns
 * the residual before the update, ceil(|s - den v| / 4). */
static hq30_t other_n_interior(hq30_t *q, const uint8_t *cl, int32_t n, int32_t w, int64_t *clamps)
{
    uint32_t s = 0;
    int32_t den = 0;
    const int32_t off[4] = { -1, 1, -n, n };
    for (int k = 0; k < 4; k++) {
        if (hcell_type(cl[off[k]]) != HARMONIC_OBSTACLE) {
            s += (uint32_t)q[off[k]];
            den++;
        }
    }
    const int32_t old = q[0];
    const int64_t d = (int64_t)s - (int64_t)den * old;
    if (w >= 0) {
        int32_t mean = (int32_t)(den == 3 ? (s + 1u) / 3u : den == 2 ? (s + 1u) >> 1 : s);
        int32_t delta = mean - old;
        if (delta != 0) {
            int64_t ex = (int64_t)delta * w;
            ex = (ex + (ex < 0 ? ((int64_t)1 << 24) - 1 : 0)) >> 24;   /* truncated toward zero */
            int32_t y = mean + (int32_t)ex;
            *clamps += (y < 0) + (y > HQ30_ONE);
            y = y < 0 ? 0 : y;
            q[0] = y > HQ30_ONE ? HQ30_ONE : y;
        }
    }
    return hres4(d);
}
#endif

/* Check over columns c, c + step, ... < e (step 2: a red-black check), all
 * simple, in int64 (the compact build's check pass too: the generic check of
 * a simple cell gives the same residual). */
static void check_run_strided(const hq30_t *p, int32_t n, int32_t c, int32_t e, int32_t step, hk_ext_t *x)
{
    int64_t hi = x->hi, lo = x->lo;
    for (; c < e; c += step) {
        int64_t s = (int64_t)p[c - 1] + p[c + 1] + p[c - n] + p[c + n];
        int64_t d4 = s - 4 * (int64_t)p[c];
        hi = d4 > hi ? d4 : hi;
        lo = d4 < lo ? d4 : lo;
    }
    x->hi = hi;
    x->lo = lo;
}


#if !HARMONIC_KERNEL_COMPACT
/* Jacobi row start (as fine_work): keep the old values of row r of field f (and of row 0). */
static void hk_line_start(harmonic_t *h, int f, int32_t r)
{
    const hq30_t *row = hfield(h, f) + r * h->cols;
    size_t bytes = (size_t)h->cols * sizeof(hq30_t);
    if (r > 0) {
        memcpy(h->line_prev, h->line_cur, bytes);
    }
    memcpy(h->line_cur, row, bytes);
    if (r == 0) {
        memcpy(h->line_first, row, bytes);
    }
}

/* hk_den[m]: how many neighbours a mask m (bits 0-3) has: the den of the cell. */
static const uint8_t hk_den[16] = { 0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4 };

/* Host only: with GCC on x86-64 Linux the row loop has an AVX2 version
 * written with intrinsics (hk_row_avx2 below), chosen per call when the CPU
 * has AVX2 (__builtin_cpu_supports); the plain C kernels are the fallback
 * (and the only version elsewhere: Cortex-M3, clang, other hosts).
 * HARMONIC_KERNEL_CLONES=0 turns the AVX2 version off. */
#ifndef HARMONIC_KERNEL_CLONES
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define HARMONIC_KERNEL_CLONES 1
#else
#define HARMONIC_KERNEL_CLONES 0
#endif
#endif


/* Jacobi over n contiguous simple cells: old values of the row in cur (cur[-1]
 * and cur[n] are read), of the row above in up, of the row below in dn; the
 * new values go to out. Returns the largest residual (>= *res). */
static hq30_t jacobi_run(hq30_t *restrict out, const hq30_t *restrict cur, const hq30_t *restrict up,
                         const hq30_t *restrict dn, int32_t n, hq30_t res)
{
    int32_t hi = res, lo = res;
    for (int32_t j = 0; j < n; j++) {
        uint32_t u = (uint32_t)cur[j - 1] + (uint32_t)cur[j + 1];
        uint32_t w = (uint32_t)up[j] + (uint32_t)dn[j];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, w, cur[j], mean, rhi, rlo);
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
        out[j] = (hq30_t)mean;
    }
    return hi > lo ? hi : lo;
}

/* Gauss-Seidel (omega = 1) over the m cells q[0], q[2], ..., q[2m - 2] of one
 * colour (all simple; q[-1] and q[2m - 1] are read), rows above and below at
 * up and dn: the new values and the untouched other colour go to t[0 .. 2m - 1]
 * (contiguous stores, which vectorise), copied back by the caller. Same
 * result as the in-place update: a cell's four neighbours are of the other
 * colour. */
static hq30_t gs_run(hq30_t *restrict t, const hq30_t *restrict q, const hq30_t *restrict up,
                     const hq30_t *restrict dn, int32_t m, hq30_t res)
{
    int32_t hi = res, lo = res;
    for (int32_t k = 0; k < m; k++) {
        uint32_t u = (uint32_t)q[2 * k - 1] + (uint32_t)q[2 * k + 1];
        uint32_t w = (uint32_t)up[2 * k] + (uint32_t)dn[2 * k];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, w, q[2 * k], mean, rhi, rlo);
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
        t[2 * k] = (hq30_t)mean;
        t[2 * k + 1] = q[2 * k + 1];
    }
    return hi > lo ? hi : lo;
}

/* Residual over n contiguous simple cells at q (row length rl). */
static hq30_t check_run(const hq30_t *q, int32_t rl, int32_t n, hq30_t res)
{
    int32_t hi = res, lo = res;
    for (int32_t j = 0; j < n; j++) {
        uint32_t u = (uint32_t)q[j - 1] + (uint32_t)q[j + 1];
        uint32_t w = (uint32_t)q[j - rl] + (uint32_t)q[j + rl];
        uint32_t mean;
        int32_t rhi, rlo;
        HK_CELL32(u, w, q[j], mean, rhi, rlo);
        (void)mean;
        hi = rhi > hi ? rhi : hi;
        lo = rlo > lo ? rlo : lo;
    }
    return hi > lo ? hi : lo;
}

/* Where the neighbours of the cells of row r are: the rows above and below
 * (-1 beyond a bounded edge) and the values the update reads there (Jacobi:
 * the old values, as jac_old in harmonic.c; otherwise the field in place). */
typedef struct {
    int32_t ru, rd;
    const hq30_t *vu, *vd, *vc;   /* values of rows ru, rd, r (NULL beyond an edge) */
} hk_rows_t;

static const hq30_t *old_row(const harmonic_t *h, const hq30_t *v, int32_t rr, int32_t r)
{
    if (rr == r) {
        return h->line_cur;
    }
    if (rr < r) {
        return rr == r - 1 ? h->line_prev : h->line_first;
    }
    return v + rr * h->cols;
}

static void rows_of(const harmonic_t *h, const hq30_t *v, int32_t r, int jacobi, hk_rows_t *w)
{
    int wy = (h->wrap & HARMONIC_WRAP_Y) != 0u;
    w->ru = hnb(r, -1, h->rows, wy);
    w->rd = hnb(r, 1, h->rows, wy);
    if (jacobi) {
        w->vu = w->ru < 0 ? NULL : old_row(h, v, w->ru, r);
        w->vd = w->rd < 0 ? NULL : old_row(h, v, w->rd, r);
        w->vc = h->line_cur;
    } else {
        w->vu = w->ru < 0 ? NULL : v + w->ru * h->cols;
        w->vd = w->rd < 0 ? NULL : v + w->rd * h->cols;
        w->vc = v + r * h->cols;
    }
}

/* A relaxed cell that is not simple: the operator row of hrow (phi_D: all
 * four neighbours, an edge counted as 1; phi_N: the in-range non-obstacle
 * ones) from the rows in w, then exactly the update of harmonic_check_cell,
 * harmonic_jacobi_cell or hsor_cell. Returns the cell's residual. */
static hq30_t other_cell(harmonic_t *h, int kind, int f, hq30_t *v, const hk_rows_t *w, int32_t r, int32_t c,
                         int32_t step, int32_t om)
{
    const int32_t C = h->cols;
    int wx = (h->wrap & HARMONIC_WRAP_X) != 0u;
    int32_t cl = hnb(c, -1, C, wx), cr = hnb(c, 1, C, wx);
    int64_t s;
    int32_t den;
    if (f == HFIELD_D) {
        s = (int64_t)(w->vu != NULL ? w->vu[c] : HQ30_ONE) + (w->vd != NULL ? w->vd[c] : HQ30_ONE) +
            (cl >= 0 ? w->vc[cl] : HQ30_ONE) + (cr >= 0 ? w->vc[cr] : HQ30_ONE);
        den = 4;
    } else {
        const uint8_t *ct = h->cell + r * C;
        int in[4];
        in[0] = w->ru >= 0 && hcell_type(h->cell[w->ru * C + c]) != HARMONIC_OBSTACLE;
        in[1] = w->rd >= 0 && hcell_type(h->cell[w->rd * C + c]) != HARMONIC_OBSTACLE;
        in[2] = cl >= 0 && hcell_type(ct[cl]) != HARMONIC_OBSTACLE;
        in[3] = cr >= 0 && hcell_type(ct[cr]) != HARMONIC_OBSTACLE;
        s = (in[0] ? (int64_t)w->vu[c] : 0) + (in[1] ? (int64_t)w->vd[c] : 0) + (in[2] ? (int64_t)w->vc[cl] : 0) +
            (in[3] ? (int64_t)w->vc[cr] : 0);
        den = in[0] + in[1] + in[2] + in[3];
    }
    hq30_t *cell = v + r * C + c;
    if (kind != HKERN_SWEEP) {
        return hres4(s - (int64_t)den * *cell);
    }
    if (step == 1) {
        int64_t old = h->line_cur[c];
        *cell = hproject(h, hdiv_small(s, den));
        return hres4(s - (int64_t)den * old);
    }
    int64_t old = *cell;
    int64_t delta = hdiv_small(s, den) - old;
    if (delta != 0) {
        int64_t ex = delta * (int64_t)(om - (1 << 24));
        ex = ex >= 0 ? ex >> 24 : -((-ex) >> 24);
        *cell = hproject(h, old + delta + ex);
    }
    return hres4(s - (int64_t)den * old);
}

#if HARMONIC_KERNEL_CLONES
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
#endif
#endif

#if HARMONIC_KERNEL_CLONES
static hq30_t kernel_row_c(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est);

hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est)
{
    if (h->plain_kernels == 0u && __builtin_cpu_supports("avx2")) {
        return hk_row1_avx2(h, kind, f, r, c, e, step, om, est);
    }
    return kernel_row_c(h, kind, f, r, c, e, step, om, est);
}

/* The plain C row loop (no AVX2). */
__attribute__((noinline)) static hq30_t kernel_row_c(harmonic_t *h, int kind, int f, int32_t r, int32_t c,
                                                     int32_t e, int32_t step, int32_t om, hq30_t est)
#else
hq30_t harmonic_kernel_row(harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                           int32_t om, hq30_t est)
#endif
{
    hq30_t *v = hfield(h, f);
    const int32_t n = h->cols;
    const int32_t base = r * n;
    hq30_t *p = v + base;
    const uint8_t *run = h->run[f] + base;
    const int64_t w = (int64_t)om - (1 << 24);
    hk_ext_t x = { 0, 0 };
#if !HARMONIC_KERNEL_COMPACT
    int jacobi = HARMONIC_WITH_JACOBI && kind == HKERN_SWEEP && step == 1;
    hk_rows_t rw;
    rows_of(h, v, r, jacobi, &rw);
#else
    const uint8_t *cell = h->cell + base;
#endif
    while (c < e) {
        unsigned b = run[c];
        if (b >= HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SIMPLE);
            int32_t end = c + len < e ? c + len : e;
#if HARMONIC_KERNEL_COMPACT
            if (kind == HKERN_SWEEP && step == 2) {
                est = sor_run(p, n, c, end, (int32_t)w, est, &h->clamps);
                c += (end - c + 1) & ~1;   /* first column of the stride at or after end */
                continue;
            }
            if (kind != HKERN_SWEEP) {
                check_run_strided(p, n, c, end, step, &x);
                c += step == 1 ? end - c : (end - c + 1) & ~1;
                continue;
            }
#else
            if (kind != HKERN_SWEEP) {
                if (step == 1) {
                    est = check_run(p + c, n, end - c, est);
                } else {
                    check_run_strided(p, n, c, end, step, &x);
                }
            } else if (step == 1) {
                est = jacobi_run(p + c, h->line_cur + c, h->line_prev + c, p + n + c, end - c, est);
            } else if (w != 0) {
                est = sor_run(p, n, c, end, (int32_t)w, est, &h->clamps);
            } else {
                int32_t m = (end - c + 1) >> 1;
                est = gs_run(h->line_tmp, p + c, p + c - n, p + c + n, m, est);
                memcpy(p + c, h->line_tmp, (size_t)(2 * m - 1) * sizeof(hq30_t));
            }
            c += step == 1 ? end - c : (end - c + 1) & ~1;   /* first column of the stride at or after end */
            continue;
#endif
        }
        if (b >= HRUN_SKIP && b < HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SKIP);
            c += step == 1 ? len : (len + 1) & ~1;
            continue;
        }
        /* HRUN_OTHER (and, compact, a simple cell outside the red-black sweep) */
#if HARMONIC_KERNEL_COMPACT
        if (hcell_relaxed(cell[c], f)) {
            hq30_t res;
            if (f == HFIELD_N && r > 0 && r < h->rows - 1 && c > 0 && c < n - 1 && (kind != HKERN_SWEEP || step == 2)) {
                res = other_n_interior(p + c, cell + c, n, kind == HKERN_SWEEP ? (int32_t)w : -1, &h->clamps);
            } else if (kind != HKERN_SWEEP) {
                res = harmonic_check_cell(h, f, v, r, c);
            } else if (step == 1) {
                res = harmonic_jacobi_cell(h, f, v, r, c);
            } else {
                res = hsor_cell(h, f, v, r, c, om);
            }
            est = res > est ? res : est;
        }
#else
        {
            hq30_t res = other_cell(h, kind, f, v, &rw, r, c, step, om);
            est = res > est ? res : est;
        }
#endif
        c += step;
    }
    hq30_t rm = res_of(&x);
    return rm > est ? rm : est;
}

#if !HARMONIC_KERNEL_COMPACT
/* Which of the four neighbours (bits 0-3: up, down, left, right) are in the
 * operator row of relaxed cell (r, c) of field f (as in other_cell). */
static unsigned other_mask(const harmonic_t *h, int f, int32_t r, int32_t c)
{
    int32_t nb[4];
    hnbrs(h, r, c, nb);
    unsigned m = 0;
    for (int q = 0; q < 4; q++) {
        int in = nb[q] >= 0 && (f == HFIELD_D || hcell_type(h->cell[nb[q]]) != HARMONIC_OBSTACLE);
        m |= in ? 1u << q : 0u;
    }
    return m;
}
#endif

/* Run classes of the cells of both fields (after the labelling). */
void harmonic_kernel_runs(harmonic_t *h)
{
    harmonic_kernel_runs_rows(h, 0, h->rows - 1);
}

void harmonic_kernel_runs_rows(harmonic_t *h, int32_t r0, int32_t r1)
{
    const int32_t R = h->rows, C = h->cols;
    for (int f = 0; f < 2; f++) {
        uint8_t *run = h->run[f];
        for (int32_t r = r0; r <= r1; r++) {
            unsigned prev = 0;   /* class of the cell to the right */
            int32_t len = 0;
            for (int32_t c = C - 1; c >= 0; c--) {
                int32_t i = r * C + c;
                int relaxed = hcell_relaxed(h->cell[i], f);
                int simple = relaxed && r > 0 && r < R - 1 && c > 0 && c < C - 1;
                if (simple && f == HFIELD_N) {
                    simple = hcell_type(h->cell[i - 1]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i + 1]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i - C]) != HARMONIC_OBSTACLE &&
                             hcell_type(h->cell[i + C]) != HARMONIC_OBSTACLE;
                }
                unsigned cls = simple ? HRUN_SIMPLE : relaxed ? HRUN_OTHER : HRUN_SKIP;
                int32_t cap = cls == HRUN_SIMPLE ? 127 : 63;
                len = cls == prev && len < cap ? len + 1 : 1;
                prev = cls;
#if HARMONIC_KERNEL_COMPACT
                run[i] = (uint8_t)(cls == HRUN_OTHER ? HRUN_OTHER : cls | (unsigned)len);
#else
                unsigned byte = cls == HRUN_OTHER ? HRUN_OTHER | other_mask(h, f, r, c) << 1 : cls | (unsigned)len;
                if (cls == HRUN_OTHER && c >= 1 && c + 2 <= C - 2 && (run[i + 1] & ~HRUN_VEC) == byte &&
                    (run[i + 2] & ~HRUN_VEC) == byte &&
                    (f == HFIELD_D || (hk_den[(byte >> 1) & 15u] >= 1 && hk_den[(byte >> 1) & 15u] <= 3))) {
                    byte |= HRUN_VEC;
                }
                run[i] = (uint8_t)byte;
#endif
            }
        }
    }
}

#if !HARMONIC_KERNEL_COMPACT
int32_t harmonic_kernel_rows(harmonic_t *h, int kind, int f, int32_t r, int32_t lim, int32_t step, int colour,
                             int32_t om, int64_t left, int64_t *spent, hq30_t *est)
{
#if HARMONIC_KERNEL_CLONES
    if (h->plain_kernels == 0u && __builtin_cpu_supports("avx2")) {
        return hk_rows_avx2(h, kind, f, r, lim, step, colour, om, left, spent, est);
    }
#endif
    int32_t r0 = r;
    int64_t used = 0;
    for (; r < lim; r++) {
        int32_t c0 = step == 2 ? (r + colour) & 1 : 0;
        int32_t len = c0 >= h->cols ? 0 : (h->cols - c0 + step - 1) >> (step - 1);
        if (len > left - used) {
            break;
        }
        if (kind == HKERN_SWEEP && step == 1) {
            hk_line_start(h, f, r);
        }
        if (len > 0) {
            *est = harmonic_kernel_row(h, kind, f, r, c0, c0 + (len - 1) * step + 1, step, om, *est);
        }
        used += len;
    }
    *spent = used;
    return r - r0;
}
#endif

int32_t harmonic_cost_cut(const harmonic_t *h, int kind, int f, int32_t r, int32_t c, int32_t e, int32_t step,
                          int64_t cost_left, int64_t *cost, harmonic_count_t *cnt)
{
    harmonic_count_t k = { 0, 0, 0, 0, 0, 0, 0 };
    /* walks the runs as harmonic_kernel_row does (the same classes, the same strides) */
    const uint8_t *run = h->run[f] + r * h->cols;
    const int64_t simple = kind == HKERN_SWEEP ? HCOST_SIMPLE : HCOST_SIMPLE_CHECK;
    const int32_t c0 = c;
    int64_t acc = HCOST_ROW;
    if (acc > cost_left) {
        *cost = 0;
        return c;
    }
    while (c < e) {
        unsigned b = run[c];
        if (b >= HRUN_SIMPLE) {
            int32_t len = (int32_t)(b - HRUN_SIMPLE);
            int32_t end = c + len < e ? c + len : e;
            int64_t cells = step == 1 ? end - c : (end - c + 1) >> 1;
            int64_t room = (cost_left - acc - HCOST_RUN) / simple;
            if (room < cells) {
                if (room > 0) {
                    acc += HCOST_RUN + room * simple;
                    c += (int32_t)room * step;
                    k.runs++;
                    *(kind == HKERN_SWEEP ? &k.simple : &k.simple_check) += room;
                }
                break;
            }
            acc += HCOST_RUN + cells * simple;
            k.runs++;
            *(kind == HKERN_SWEEP ? &k.simple : &k.simple_check) += cells;
            c += step == 1 ? end - c : (end - c + 1) & ~1;
            continue;
        }
        if (b >= HRUN_SKIP) {
            if (acc + HCOST_RUN > cost_left) {
                break;
            }
            int32_t len = (int32_t)(b - HRUN_SKIP);
            acc += HCOST_RUN;
            k.runs++;
            c += step == 1 ? len : (len + 1) & ~1;
            continue;
        }
        if (acc + HCOST_OTHER > cost_left) {
            break;
        }
        acc += HCOST_OTHER;
        k.other++;
        c += step;
    }
    if (c > e) {
        c = e;
    }
    *cost = c > c0 ? acc : 0;
    if (cnt != NULL && c > c0) {
        cnt->rows++;
        cnt->runs += k.runs;
        cnt->simple += k.simple;
        cnt->simple_check += k.simple_check;
        cnt->other += k.other;
    }
    return c;
}
