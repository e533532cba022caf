/*
 * harmonic_mg_fast.inc - the host's fast path of the multigrid's coarse levels
 * (harmonic_mg.c; h->mg_generic = 0): row pointers instead of per-cell wrap
 * tests, reciprocals instead of the division. Included by harmonic_mg.c inside
 * #if !HARMONIC_KERNEL_COMPACT, never compiled on its own: it shares the file's
 * static helpers (coarse_gs_cell) and harmonic_mg_internal.h's (wrap_x/y,
 * mg_u128), and the Cortex-M3 build never sees it. The reciprocals it
 * reads are built by build_rcp (harmonic_mg_build.c). Same results bit for bit as
 * the generic code (tests/unit/test_harmonic.c compares the two).
 */
/* Host fast path of the coarse levels (h->mg_generic = 0): the same sums and quotients as
 * the generic code, without its per-cell wrap tests and division.
 *
 * Rows: each row of a level is read through row pointers (mg_row_t) to the correction of the
 * row itself and of its north and south rows (the wrapped ones on a periodic y axis, the same
 * row twice when a periodic level has one or two rows, as in coarse_nsum) and to the three
 * rows of couplings; a missing neighbour row (bounded y) points at zero couplings. A pass
 * over the rows in order steps the pointers from row to row (mg_row_at).
 * Columns lo .. hi of the row take the straight formula: all of them when x is bounded (the
 * east coupling of the last column is 0 there, so the row-major neighbours I - 1 and I + 1
 * of the first and the last column, in the previous and the next row, enter with weight 0),
 * except the very first and last cells of the coarse arrays; 1 .. cols-2 when x wraps. The
 * other columns take the generic cell. Cells with diag 0 (no relaxed children) are skipped
 * as in the generic code; they hold e = r = 0 and have no couplings (what the step length's
 * OR of magnitudes relies on).
 *
 * Division: hdiv_round(n, d) = sign(n) floor(a / d), a = |n| + floor(d/2), as
 * floor(a m / 2^sh) with m = ceil(2^sh / d), sh = 62 + lg, lg = ceil(log2 d) (mg_rcp,
 * mg_rsh = lg, harmonic_mg_build): m d - 2^sh = e in [0, d), so a m / 2^sh = a/d +
 * a e / (d 2^sh) and the extra term is < 2^62 / 2^sh <= 1/d for a < 2^62, which cannot carry
 * floor(a/d) over the next integer (the fraction of a/d is at most (d-1)/d): exact for every
 * a < 2^62, larger a (never on a legal grid: |n| <= 2^61) divides. m <= 2^63; formed as
 * the high word of (4 a) m (< 2^127) shifted by lg. */
static const uint16_t mg_zero_w[HARMONIC_MAX_DIM];

typedef struct {
    int64_t *e;                 /* correction of the row (column 0) */
    const int64_t *en, *es;     /* of the north and south rows (the row itself when missing) */
    const int64_t *rr;          /* right-hand side of the row */
    const uint16_t *we, *ws;    /* east and south couplings of the row */
    const uint16_t *wn;         /* south couplings of the north row (zeros when missing) */
    const int32_t *dg;          /* diagonal */
    const uint64_t *m;          /* reciprocal of the diagonal */
    const uint8_t *lg;          /* its shift */
    int32_t lo, hi;             /* columns of the straight formula */
} mg_row_t;

static inline int mg_fast(const harmonic_t *h, int l)
{
    (void)l;
    return h->mg_generic == 0u;
}

static void mg_row(harmonic_t *h, int f, int l, int32_t r, mg_row_t *w)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    const int32_t cols = lv->cols, base = lv->off + r * cols;
    int32_t rn = hnb(r, -1, lv->rows, wrap_y(h));
    int32_t rs = hnb(r, 1, lv->rows, wrap_y(h));
    w->e = h->mg_e + base;
    w->rr = h->mg_r + base;
    w->we = h->mg_we[f] + base;
    w->ws = rs >= 0 ? h->mg_ws[f] + base : mg_zero_w;
    w->es = rs >= 0 ? h->mg_e + lv->off + rs * cols : w->e;
    w->wn = rn >= 0 ? h->mg_ws[f] + lv->off + rn * cols : mg_zero_w;
    w->en = rn >= 0 ? h->mg_e + lv->off + rn * cols : w->e;
    w->dg = h->mg_diag[f] + base;
    w->m = h->mg_rcp[f] + base;
    w->lg = h->mg_rsh[f] + base;
    if (wrap_x(h)) {
        w->lo = 1;
        w->hi = cols - 2;
    } else {
        w->lo = base == 0 ? 1 : 0;
        w->hi = base + cols >= HARMONIC_MG_CELLS ? cols - 2 : cols - 1;
    }
}

/* Row r of a pass over the rows in order (w holds row r - 1 for 1 < r < rows - 1): the
 * rows between the second and the last have their neighbours one row further on. */
static inline void mg_row_at(harmonic_t *h, int f, int l, int32_t r, mg_row_t *w)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    if (r <= 1 || r >= lv->rows - 1) {
        mg_row(h, f, l, r, w);
        return;
    }
    const int32_t n = lv->cols;
    w->e += n;
    w->en += n;
    w->es += n;
    w->rr += n;
    w->we += n;
    w->ws += n;
    w->wn += n;
    w->dg += n;
    w->m += n;
    w->lg += n;
}

/* coarse_nsum of column c (lo <= c <= hi) of the row. */
static inline int64_t row_nsum(const mg_row_t *w, int32_t c)
{
    return (int64_t)w->we[c] * w->e[c + 1] + (int64_t)w->we[c - 1] * w->e[c - 1] + (int64_t)w->ws[c] * w->es[c] +
           (int64_t)w->wn[c] * w->en[c];
}

/* s > 0 ? fix_rshift_round_s64(x, s) : x, for 0 <= s <= 62 (rounded half away from 0). */
static inline int64_t rshr(int64_t x, int s)
{
    if (s == 0) {
        return x;
    }
    uint64_t m = x < 0 ? (uint64_t)0 - (uint64_t)x : (uint64_t)x;
    m = (m + ((uint64_t)1 << (s - 1))) >> s;
    return x < 0 ? -(int64_t)m : (int64_t)m;
}

/* Gauss-Seidel updates of columns c, c + 2, ... <= hi of the row (the row pointers are
 * copied to locals: the stores to e could otherwise alias *w and reload them per cell). */
static inline void gs_row_fast(const mg_row_t *w, int32_t c)
{
    int64_t *e = w->e;
    const int64_t *en = w->en, *es = w->es, *rr = w->rr;
    const uint16_t *we = w->we, *ws = w->ws, *wn = w->wn;
    const int32_t *dg = w->dg;
    const uint64_t *m = w->m;
    const uint8_t *lg = w->lg;
    const int32_t hi = w->hi;
    for (; c <= hi; c += 2) {
        int32_t d = dg[c];
        if (d <= 0) {
            continue;   /* no relaxed children (obstacle regions: a test is cheaper than the sum) */
        }
        int64_t s = rr[c] + (int64_t)we[c] * e[c + 1] + (int64_t)we[c - 1] * e[c - 1] + (int64_t)ws[c] * es[c] +
                    (int64_t)wn[c] * en[c];
        uint64_t a = (s < 0 ? (uint64_t)0 - (uint64_t)s : (uint64_t)s) + (uint64_t)(uint32_t)(d >> 1);
        if (a >= ((uint64_t)1 << 62)) {
            e[c] = hdiv_round(s, d);
            continue;
        }
        uint64_t q = (uint64_t)(((mg_u128)(a << 2) * m[c]) >> 64) >> lg[c];
        e[c] = s < 0 ? -(int64_t)q : (int64_t)q;
    }
}

/* Red-black Gauss-Seidel half sweep of colour `colour` over row r (its pointers in w). */
static inline void gs_row_colour(harmonic_t *h, int f, int l, int32_t r, const mg_row_t *w, int colour)
{
    const int32_t cols = h->mg_level[l].cols;
    int32_t c = (r + colour) & 1;
    for (; c < w->lo; c += 2) {
        coarse_gs_cell(h, f, l, r, c);
    }
    gs_row_fast(w, c);
    c += w->hi >= c ? 2 * ((w->hi - c) / 2 + 1) : 0;
    for (; c < cols; c += 2) {
        coarse_gs_cell(h, f, l, r, c);
    }
}

/* Rows of a level whose row pointers coarse_gs_fast keeps for all its sweeps (the small
 * levels of the W-cycle, visited most often: the coarsest one 24 sweeps a visit). */
#define MG_ROW_CACHE 8

static void coarse_gs_fast(harmonic_t *h, int f, int l, int n, int alt, int first)
{
    const harmonic_level_t *lv = &h->mg_level[l];
    if (lv->rows <= MG_ROW_CACHE) {
        mg_row_t wr[MG_ROW_CACHE];
        for (int32_t r = 0; r < lv->rows; r++) {
            mg_row(h, f, l, r, &wr[r]);
        }
        for (int s = 0; s < n; s++) {
            int first_colour = alt ? (s & 1) : first;
            for (int k = 0; k < 2; k++) {
                for (int32_t r = 0; r < lv->rows; r++) {
                    gs_row_colour(h, f, l, r, &wr[r], first_colour ^ k);
                }
            }
        }
        return;
    }
    mg_row_t w = { 0 };
    for (int s = 0; s < n; s++) {
        int first_colour = alt ? (s & 1) : first;
        for (int k = 0; k < 2; k++) {
            for (int32_t r = 0; r < lv->rows; r++) {
                mg_row_at(h, f, l, r, &w);
                gs_row_colour(h, f, l, r, &w, first_colour ^ k);
            }
        }
    }
}
