/*
 * test_harmonic.c - the harmonic field (firmware/harmonic/): relaxation
 * against analytic solutions and a double-precision reference solved here,
 * solver agreement, Neumann walls, no local minima, no-path exactness,
 * periodic wrap, run-time obstacles, budgets, saturation, the k = 1 precision
 * loss in a long corridor, lookup and streamlines.
 *
 * Units: potentials in Q1.30 (LSB = 2^-30 = 9.3e-10); tolerances below are in
 * potential units unless they say LSB.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "harmonic/harmonic.h"

#define Q30 1073741824.0
#define LSB (1.0 / Q30)
#define MAXC HARMONIC_MAX_CELLS

#define assert_near(a, b, tol)                                                                  \
    do {                                                                                        \
        const double a_ = (a), b_ = (b), t_ = (tol);                                            \
        if (!(fabs(a_ - b_) <= t_))                                                             \
            fail_msg("%s = %.12g, expected %.12g +- %.3g (diff %.3g)", #a, a_, b_, t_, a_ - b_); \
    } while (0)

/* Large state lives in static storage (the fixture points at it). */
typedef struct {
    harmonic_t h, h2;
    double ref_d[MAXC], ref_n[MAXC];
    double work[5][MAXC];
    uint8_t unk[MAXC];
    uint32_t cells[4 * 4096];
    q16_t pts[2 * 4 * 4096];
} fixture_t;

static fixture_t g_fx;

static int setup(void **state)
{
    memset(&g_fx, 0, sizeof g_fx);
    *state = &g_fx;
    return 0;
}

static double phi_of(const harmonic_t *h, int32_t i) { return harmonic_cell_phi(h, i) / Q30; }

/* ------------------------------------------------------------------------- */
/* maps */

static uint64_t g_rng;
static uint32_t rnd(void)
{
    g_rng = g_rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return (uint32_t)(g_rng >> 33);
}

/* Map from text rows ('#', 'G', 'S', '.'); returns the start index or -1. */
static int32_t load_rows(harmonic_t *h, const char *const *rows, int32_t nrows, uint8_t wrap)
{
    int32_t ncols = (int32_t)strlen(rows[0]);
    assert_int_equal(harmonic_init(h, nrows, ncols, wrap), FIX_OK);
    int32_t s = -1;
    for (int32_t r = 0; r < nrows; r++) {
        for (int32_t c = 0; c < ncols; c++) {
            char ch = rows[r][c];
            harmonic_set_cell(h, r, c, ch == '#' ? HARMONIC_OBSTACLE : ch == 'G' ? HARMONIC_GOAL : HARMONIC_FREE);
            if (ch == 'S') {
                s = r * ncols + c;
            }
        }
    }
    if (s >= 0) {
        assert_int_equal(harmonic_set_source(h, s / ncols, s % ncols), FIX_OK);
    }
    return s;
}

/* Obstacle cells in rows r0 .. r0 + hh - 1 and columns c0 .. c0 + ww - 1, clipped to the
 * rows x cols grid. */
static void set_obstacle_block(harmonic_t *h, int32_t rows, int32_t cols, int32_t r0, int32_t c0, int32_t hh,
                               int32_t ww)
{
    for (int32_t i = r0; i < r0 + hh && i < rows; i++) {
        for (int32_t j = c0; j < c0 + ww && j < cols; j++) {
            harmonic_set_cell(h, i, j, HARMONIC_OBSTACLE);
        }
    }
}

/* Random clutter on an initialised R x C grid, drawn from g_rng in this order: obstacle
 * cells with probability dens %, then first_block + (0..5) blocks of sides 1..side, then 1-3
 * goals. */
static void random_clutter(harmonic_t *h, int32_t R, int32_t C, int dens, int first_block, uint32_t side)
{
    for (int32_t i = 0; i < R * C; i++) {
        if ((int)(rnd() % 100u) < dens) {
            harmonic_set_cell(h, i / C, i % C, HARMONIC_OBSTACLE);
        }
    }
    for (int b = first_block + (int)(rnd() % 6u); b > 0; b--) {
        int32_t r0 = (int32_t)(rnd() % (uint32_t)R), c0 = (int32_t)(rnd() % (uint32_t)C);
        int32_t hh = 1 + (int32_t)(rnd() % side), ww = 1 + (int32_t)(rnd() % side);
        set_obstacle_block(h, R, C, r0, c0, hh, ww);
    }
    for (int g = 1 + (int)(rnd() % 3u); g > 0; g--) {
        harmonic_set_cell(h, (int32_t)(rnd() % (uint32_t)R), (int32_t)(rnd() % (uint32_t)C), HARMONIC_GOAL);
    }
}

/* Random map: boxes (~20 % cover) plus scattered cells, two goals, a start. */
static int32_t random_map(harmonic_t *h, int32_t rows, int32_t cols, uint64_t seed, uint8_t wrap)
{
    g_rng = seed;
    assert_int_equal(harmonic_init(h, rows, cols, wrap), FIX_OK);
    int nb = rows * cols / 60;
    for (int b = 0; b < nb; b++) {
        int32_t r = (int32_t)(rnd() % (uint32_t)rows), c = (int32_t)(rnd() % (uint32_t)cols);
        int32_t hh = 1 + (int32_t)(rnd() % 5u), ww = 1 + (int32_t)(rnd() % 5u);
        set_obstacle_block(h, rows, cols, r, c, hh, ww);
    }
    for (int q = 0; q < rows * cols / 40; q++) {
        harmonic_set_cell(h, (int32_t)(rnd() % (uint32_t)rows), (int32_t)(rnd() % (uint32_t)cols), HARMONIC_OBSTACLE);
    }
    harmonic_set_cell(h, rows / 5, cols / 5, HARMONIC_GOAL);
    harmonic_set_cell(h, rows > 1 ? rows / 5 + 1 : 0, cols / 5 + (rows > 1 ? 0 : 1), HARMONIC_GOAL);
    harmonic_set_cell(h, rows > 3 ? rows - 3 : 0, cols / 2, HARMONIC_GOAL);
    int32_t sr = rows > 4 ? rows - rows / 5 : rows - 1, sc = cols - cols / 5;
    harmonic_set_cell(h, sr, sc, HARMONIC_FREE);
    assert_int_equal(harmonic_set_source(h, sr, sc), FIX_OK);
    return sr * cols + sc;
}

static void set_k(harmonic_t *h, double k)
{
    assert_int_equal(harmonic_set_k(h, (hq30_t)llround(k * Q30)), FIX_OK);
}

static int solve(harmonic_t *h, harmonic_solver_t s, hq30_t tol)
{
    assert_int_equal(harmonic_set_solver(h, s), FIX_OK);
    assert_int_equal(harmonic_set_tol(h, tol), FIX_OK);
    harmonic_report_t rep;
    int ok = harmonic_relax(h, (int64_t)1 << 40, &rep);
    assert_true(ok);
    assert_true(rep.residual <= tol);
    return ok;
}

/* ------------------------------------------------------------------------- */
/* double reference: the same discrete problem, conjugate gradients to 1e-15 */

static int32_t nbr_ref(const harmonic_t *h, int32_t i, int k)
{
    int32_t R = h->rows, C = h->cols, r = i / C, c = i % C;
    int32_t rr = r + (k == 0 ? -1 : k == 1 ? 1 : 0), cc = c + (k == 2 ? -1 : k == 3 ? 1 : 0);
    if (h->wrap & HARMONIC_WRAP_Y) {
        rr = (rr + R) % R;
    }
    if (h->wrap & HARMONIC_WRAP_X) {
        cc = (cc + C) % C;
    }
    if (rr < 0 || rr >= R || cc < 0 || cc >= C) {
        return -1;
    }
    return rr * C + cc;
}

static harmonic_cell_t type_ref(const harmonic_t *h, int32_t i)
{
    return harmonic_get_cell(h, i / h->cols, i % h->cols);
}

/* Solve field f (0 = Dirichlet, 1 = Neumann with the source at 1) in double.
 * Reachability by BFS here (independent of the module's labelling). */
static void ref_solve(fixture_t *fx, const harmonic_t *h, int f, double *x)
{
    int32_t n = h->rows * h->cols;
    static int32_t queue[MAXC];
    static uint8_t reach[MAXC];
    double *b = fx->work[0], *r = fx->work[1], *p = fx->work[2], *ap = fx->work[3], *dg = fx->work[4];
    int32_t qh = 0, qt = 0;
    memset(reach, 0, (size_t)n);
    for (int32_t i = 0; i < n; i++) {
        if (type_ref(h, i) == HARMONIC_GOAL) {
            reach[i] = 1;
            queue[qt++] = i;
        }
    }
    while (qh < qt) {
        int32_t i = queue[qh++];
        for (int k = 0; k < 4; k++) {
            int32_t j = nbr_ref(h, i, k);
            if (j >= 0 && !reach[j] && type_ref(h, j) == HARMONIC_FREE) {
                reach[j] = 1;
                queue[qt++] = j;
            }
        }
    }
    for (int32_t i = 0; i < n; i++) {
        harmonic_cell_t t = type_ref(h, i);
        x[i] = t == HARMONIC_GOAL ? 0.0 : 1.0;
        fx->unk[i] = reach[i] && t == HARMONIC_FREE && !(f == 1 && i == h->source);
    }
    for (int32_t i = 0; i < n; i++) {
        if (!fx->unk[i]) {
            continue;
        }
        double s = 0;
        int d = 0;
        for (int k = 0; k < 4; k++) {
            int32_t j = nbr_ref(h, i, k);
            int ob = j < 0 || type_ref(h, j) == HARMONIC_OBSTACLE;
            if (f == 0) {
                d++;
                s += ob ? 1.0 : (fx->unk[j] ? 0.0 : x[j]);
            } else if (!ob) {
                d++;
                s += fx->unk[j] ? 0.0 : x[j];
            }
        }
        b[i] = s;
        dg[i] = d;
        x[i] = 0.5;
    }
#define APPLY(v, o)                                                   \
    for (int32_t i = 0; i < n; i++) {                                 \
        if (!fx->unk[i]) {                                            \
            (o)[i] = 0;                                               \
            continue;                                                 \
        }                                                             \
        double s_ = dg[i] * (v)[i];                                   \
        for (int k = 0; k < 4; k++) {                                 \
            int32_t j = nbr_ref(h, i, k);                             \
            if (j >= 0 && fx->unk[j]) {                               \
                s_ -= (v)[j];                                         \
            }                                                         \
        }                                                             \
        (o)[i] = s_;                                                  \
    }
    APPLY(x, ap);
    double rr = 0;
    for (int32_t i = 0; i < n; i++) {
        r[i] = fx->unk[i] ? b[i] - ap[i] : 0;
        p[i] = r[i];
        rr += r[i] * r[i];
    }
    for (int it = 0; it < 20 * n && rr > 1e-30; it++) {
        APPLY(p, ap);
        double pap = 0;
        for (int32_t i = 0; i < n; i++) {
            pap += p[i] * ap[i];
        }
        double a = rr / pap, rn = 0;
        for (int32_t i = 0; i < n; i++) {
            if (fx->unk[i]) {
                x[i] += a * p[i];
            }
            r[i] -= a * ap[i];
            rn += r[i] * r[i];
        }
        double be = rn / rr;
        rr = rn;
        for (int32_t i = 0; i < n; i++) {
            p[i] = r[i] + be * p[i];
        }
    }
#undef APPLY
    for (int32_t i = 0; i < n; i++) {
        if (!fx->unk[i]) {
            harmonic_cell_t t = type_ref(h, i);
            x[i] = t == HARMONIC_GOAL ? 0.0 : 1.0;   /* obstacles, unreached, the source */
        }
    }
}

/* Max |phi - (k ref_d + (1-k) ref_n)| over non-obstacle cells. */
static double ref_error(fixture_t *fx, const harmonic_t *h, double k)
{
    ref_solve(fx, h, 0, fx->ref_d);
    ref_solve(fx, h, 1, fx->ref_n);
    double mx = 0;
    for (int32_t i = 0; i < h->rows * h->cols; i++) {
        if (type_ref(h, i) == HARMONIC_OBSTACLE) {
            continue;
        }
        double e = fabs(phi_of(h, i) - (k * fx->ref_d[i] + (1 - k) * fx->ref_n[i]));
        mx = e > mx ? e : mx;
    }
    return mx;
}

/* ------------------------------------------------------------------------- */
/* analytic problems */

/* 1 x N ring in y (rows wrap onto themselves), bounded in x: goal at column 0,
 * the edge beyond column N-1 is the obstacle (1). phi_D(c) = c / N. */
static void relax_1d_dirichlet_is_linear_all_solvers(void **state)
{
    fixture_t *fx = *state;
    const int32_t n = 64;
    /* here 4 * residual = |phi(c-1) + phi(c+1) - 2 phi(c)| (the row's up and
     * down neighbour is the cell itself), and the 1-D Green's function sums to
     * <= N^2/8: |error| <= N^2/2 * residual */
    const hq30_t tol = 8;
    const double bound = n * n / 2.0 * 8 * LSB + 4 * LSB;
    for (int s = 0; s < 3; s++) {
        harmonic_t *h = &fx->h;
        assert_int_equal(harmonic_init(h, 1, n, HARMONIC_WRAP_Y), FIX_OK);
        harmonic_set_cell(h, 0, 0, HARMONIC_GOAL);
        set_k(h, 1.0);
        solve(h, (harmonic_solver_t)s, tol);
        for (int32_t c = 0; c < n; c++) {
            assert_near(phi_of(h, c), (double)c / n, bound);
        }
    }
}

/* Corridor of width 1 between two obstacle rows: goal at column 0, source at
 * column N-1, Neumann walls: phi_N(c) = c / (N - 1). */
static void relax_1d_neumann_corridor_is_linear_all_solvers(void **state)
{
    fixture_t *fx = *state;
    enum { N = 48 };
    char row0[N + 1], row1[N + 1];
    memset(row0, '#', N);
    memset(row1, '.', N);
    row0[N] = row1[N] = '\0';
    row1[0] = 'G';
    row1[N - 1] = 'S';
    const char *rows[3] = { row0, row1, row0 };
    for (int s = 0; s < 3; s++) {
        harmonic_t *h = &fx->h;
        load_rows(h, rows, 3, 0);
        set_k(h, 0.0);
        solve(h, (harmonic_solver_t)s, 8);
        for (int32_t c = 0; c < N; c++) {
            /* 1-D: |error| <= (N-1)^2/8 * 4 * residual */
            assert_near(phi_of(h, N + c), (double)c / (N - 1), (N - 1) * (N - 1) / 2.0 * 8 * LSB + 4 * LSB);
        }
    }
}

/* Annulus: goal disc r <= a, obstacle r >= b, phi_D = ln(r/a) / ln(b/a).
 * The circles are staircases, so the effective radii differ from a and b by
 * up to half a cell: the profile ln(r/a')/ln(b'/a') with a', b' fitted within
 * +-1 cell of a, b (minimax over 6 <= ... <= 44, step 0.05) must match to
 * 0.004 over a + 2 <= r <= b - 2 (measured 0.0019 at a' = 5.70, b' = 44.25);
 * with the nominal radii
 * the error is 0.022, at r = a + 2. */
static void annulus_dirichlet_matches_log_profile(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    const int32_t n = 97, c0 = 48;
    const double a = 6.0, b = 44.0;
    assert_int_equal(harmonic_init(h, n, n, 0), FIX_OK);
    for (int32_t r = 0; r < n; r++) {
        for (int32_t c = 0; c < n; c++) {
            double rad = hypot(r - c0, c - c0);
            if (rad <= a) {
                harmonic_set_cell(h, r, c, HARMONIC_GOAL);
            } else if (rad >= b) {
                harmonic_set_cell(h, r, c, HARMONIC_OBSTACLE);
            }
        }
    }
    set_k(h, 1.0);
    solve(h, HARMONIC_MULTIGRID, 4);
    double best = 1e9, ba = 0, bb = 0;
    for (double ea = a - 1; ea <= a + 1 + 1e-9; ea += 0.05) {
        for (double eb = b - 1; eb <= b + 1 + 1e-9; eb += 0.05) {
            double mx = 0;
            for (int32_t r = 0; r < n && mx < best; r++) {
                for (int32_t c = 0; c < n; c++) {
                    double rad = hypot(r - c0, c - c0);
                    if (rad >= a + 2 && rad <= b - 2) {
                        double e = fabs(phi_of(h, r * n + c) - log(rad / ea) / log(eb / ea));
                        mx = e > mx ? e : mx;
                    }
                }
            }
            if (mx < best) {
                best = mx;
                ba = ea;
                bb = eb;
            }
        }
    }
    print_message("annulus: max |phi - ln(r/a')/ln(b'/a')| = %.4g with a' = %.2f, b' = %.2f\n", best, ba, bb);
    assert_true(best < 0.004);
}

/* ------------------------------------------------------------------------- */
/* reference comparisons and agreement */

/* Random 40 x 40 maps (bounded, periodic x, periodic xy), k in {1, 0.98, 0.5,
 * 0}: multigrid to 2 LSB against the double reference. Measured worst error
 * 2.1e-7 (228 LSB); tolerance 5e-7 (537 LSB). */
static void random_maps_match_double_reference(void **state)
{
    fixture_t *fx = *state;
    const double ks[4] = { 1.0, 0.98, 0.5, 0.0 };
    const uint8_t wraps[3] = { 0, HARMONIC_WRAP_X, HARMONIC_WRAP_X | HARMONIC_WRAP_Y };
    double worst = 0;
    for (uint64_t seed = 1; seed <= 4; seed++) {
        for (int w = 0; w < 3; w++) {
            for (int q = 0; q < 4; q++) {
                harmonic_t *h = &fx->h;
                random_map(h, 40, 40, seed * 31 + (uint64_t)w, wraps[w]);
                set_k(h, ks[q]);
                solve(h, HARMONIC_MULTIGRID, 2);
                double e = ref_error(fx, h, ks[q]);
                worst = e > worst ? e : worst;
                assert_true(e < 5e-7);
            }
        }
    }
    print_message("random maps vs double reference: worst |error| = %.3g (%.0f LSB)\n", worst, worst / LSB);
}

/* The default tolerance 1e-6: the algebraic error is larger (the residual
 * bounds it only through the condition of the grid); stated here so the
 * number in docs/harmonic_field_solver.md is checked: 64 x 64 random map, k = 0.98. */
static void default_tolerance_error_is_bounded(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    random_map(h, 64, 64, 99, 0);
    set_k(h, 0.98);
    solve(h, HARMONIC_MULTIGRID, HQ30_RATIO(1, 1000000));
    double e = ref_error(fx, h, 0.98);
    print_message("64x64, k = 0.98, multigrid to 1e-6: |error| = %.3g\n", e);
    assert_true(e < 1e-4);
}

/* Jacobi, SOR and multigrid converge to the same field: each within the
 * reference bound of the others (k = 1 on 32 x 32, k = 0.98 on 20 x 20). */
static void jacobi_sor_multigrid_agree(void **state)
{
    fixture_t *fx = *state;
    static hq30_t keep[3][MAXC];
    for (int pass = 0; pass < 2; pass++) {
        int32_t n = pass == 0 ? 32 : 20;
        double k = pass == 0 ? 1.0 : 0.98;
        for (int s = 0; s < 3; s++) {
            harmonic_t *h = &fx->h;
            random_map(h, n, n, 5 + (uint64_t)pass, HARMONIC_WRAP_X);
            set_k(h, k);
            solve(h, (harmonic_solver_t)s, 2);
            for (int32_t i = 0; i < n * n; i++) {
                keep[s][i] = harmonic_cell_phi(h, i);
            }
        }
        double mx = 0;
        for (int32_t i = 0; i < n * n; i++) {
            for (int s = 1; s < 3; s++) {
                double d = fabs((double)keep[s][i] - keep[0][i]) * LSB;
                mx = d > mx ? d : mx;
            }
        }
        print_message("%d x %d, k = %g: max |jacobi - sor|, |jacobi - multigrid| = %.3g\n", n, n, k, mx);
        assert_true(mx < 2e-7);
    }
}

/* ------------------------------------------------------------------------- */
/* boundary behaviour */

/* Along a straight wall, the wall-face normal derivative (second-order
 * one-sided, from the three cells below the face: -2 v1 + 3 v2 - v3) of
 * phi_N is small compared with the tangential derivative, while for phi_D it
 * dominates: measured ratios 0.0097 (Neumann) and 2.8 (Dirichlet). */
static void neumann_reflection_gives_zero_normal_derivative_at_walls(void **state)
{
    fixture_t *fx = *state;
    static const char *const rows[] = {
        "................................",
        "..G.............................",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "......######################....",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "................................",
        "..............................S.",
        "................................",
    };
    double ratio[2];
    for (int f = 0; f < 2; f++) {
        harmonic_t *h = &fx->h;
        load_rows(h, rows, 20, 0);
        set_k(h, f == 0 ? 1.0 : 0.0);
        solve(h, HARMONIC_MULTIGRID, 2);
        double sn = 0, st = 0;
        for (int32_t c = 9; c <= 24; c++) {   /* away from the wall's ends */
            double v1 = phi_of(h, 9 * 32 + c), v2 = phi_of(h, 10 * 32 + c), v3 = phi_of(h, 11 * 32 + c);
            sn += fabs(-2 * v1 + 3 * v2 - v3);
            st += fabs(phi_of(h, 9 * 32 + c + 1) - phi_of(h, 9 * 32 + c - 1)) / 2;
        }
        ratio[f] = sn / st;
    }
    print_message("wall face |d/dn| / |d/dt|: Dirichlet %.3g, Neumann %.3g\n", ratio[0], ratio[1]);
    assert_true(ratio[1] < 0.05);
    assert_true(ratio[0] > 1.0);
}

/* Every free cell of a goal component has a strictly lower 4-neighbour
 * (goals included): harmonic functions have no local minima. The exception is
 * a flat plateau in a dead end, where phi_N is exactly constant (no current
 * flows there) and 1 - phi_D has fallen below one LSB (see the precision test):
 * such cells must have all neighbours within 4 LSB (flat, never a pit); they
 * are counted (k = 1: every cell reading exactly 1 is skipped as well). */
static void no_local_minima_after_convergence(void **state)
{
    fixture_t *fx = *state;
    const double ks[2] = { 1.0, 0.98 };
    int plateau[2] = { 0, 0 };
    for (uint64_t seed = 11; seed <= 16; seed++) {
        for (int q = 0; q < 2; q++) {
            harmonic_t *h = &fx->h;
            random_map(h, 48, 48, seed, seed % 2 ? HARMONIC_WRAP_X | HARMONIC_WRAP_Y : 0);
            set_k(h, ks[q]);
            solve(h, HARMONIC_MULTIGRID, 2);
            for (int32_t r = 0; r < 48; r++) {
                for (int32_t c = 0; c < 48; c++) {
                    int32_t i = r * 48 + c;
                    if (harmonic_get_cell(h, r, c) != HARMONIC_FREE || harmonic_cell_no_path(h, i)) {
                        continue;
                    }
                    hq30_t v = harmonic_cell_phi(h, i);
                    if (q == 0 && v == HQ30_ONE) {
                        plateau[0]++;
                        continue;
                    }
                    int lower = 0;
                    for (int k = 0; k < 4; k++) {
                        int32_t j = nbr_ref(h, i, k);
                        if (j >= 0 && type_ref(h, j) != HARMONIC_OBSTACLE && harmonic_cell_phi(h, j) < v) {
                            lower = 1;
                        }
                    }
                    if (!lower) {
                        /* allowed only on a flat plateau: all neighbours within 4 LSB */
                        for (int k = 0; k < 4; k++) {
                            int32_t j = nbr_ref(h, i, k);
                            if (j >= 0 && type_ref(h, j) != HARMONIC_OBSTACLE &&
                                harmonic_cell_phi(h, j) - v > 4) {
                                fail_msg("seed %llu k %g: cell (%d, %d) phi %.12f is a local minimum",
                                         (unsigned long long)seed, ks[q], r, c, v / Q30);
                            }
                        }
                        plateau[q]++;
                    }
                }
            }
        }
    }
    print_message("no local minima; cells on flat dead-end plateaus: k = 1: %d, k = 0.98: %d (of 6 maps)\n",
                  plateau[0], plateau[1]);
}

/* Problem B of the paper (Figs. 11-13): two goals, two obstacles, a pocket
 * and a corner cut off from both goals. phi is exactly 1 and grad exactly 0
 * in them, with every solver and k; starts there report NO_PATH; a start
 * outside reaches a goal. */
static const char *const problem_b[] = {
    "................................................",
    "..........................................GGGG..",
    "..........................................GGGG..",
    "................................................",
    "........##############..........................",
    "........##..........##..........................",
    "........##..........##..........................",
    "........##..........##..........................",
    "........##..........##..........................",
    "........##############..........................",
    "................................................",
    "..................................##############",
    "..................................##............",
    "..GGGG............................##............",
    "..GGGG............................##............",
    "..................................##............",
};

static void no_path_in_isolated_regions_is_exact(void **state)
{
    fixture_t *fx = *state;
    const double ks[3] = { 1.0, 0.98, 0.0 };
    for (int s = 0; s < 3; s++) {
        for (int q = 0; q < 3; q++) {
            harmonic_t *h = &fx->h;
            load_rows(h, problem_b, 16, 0);
            assert_int_equal(harmonic_set_source(h, 7, 14), FIX_OK);   /* start inside the pocket */
            set_k(h, ks[q]);
            solve(h, (harmonic_solver_t)s, 4);
            int pocket = 0;
            for (int32_t r = 0; r < 16; r++) {
                for (int32_t c = 0; c < 48; c++) {
                    int inside = (r >= 5 && r <= 8 && c >= 10 && c <= 19) || (r >= 12 && c >= 36);
                    int32_t i = r * 48 + c;
                    if (!inside) {
                        continue;
                    }
                    pocket++;
                    assert_true(harmonic_cell_no_path(h, i));
                    assert_int_equal(h->phi_d[i], HQ30_ONE);
                    assert_int_equal(h->phi_n[i], HQ30_ONE);
                    assert_int_equal(harmonic_cell_phi(h, i), HQ30_ONE);
                }
            }
            assert_int_equal(pocket, 40 + 48);
            /* continuous lookups anywhere in the pocket: exact */
            const q16_t ys[3] = { 7 << 16, (6 << 16) + 12345, (8 << 16) - 1 };
            const q16_t xs[3] = { 14 << 16, (10 << 16) + 40000, (19 << 16) - 7 };
            for (int p = 0; p < 3; p++) {
                hq30_t phi, g[2];
                assert_int_equal(harmonic_sample(h, ys[p], xs[p], &phi, g), HARMONIC_NO_PATH);
                assert_int_equal(phi, HQ30_ONE);
                assert_int_equal(g[0], 0);
                assert_int_equal(g[1], 0);
            }
            harmonic_path_t path = { fx->cells, 4096, 0, fx->pts, 4096, 0, 0, 0 };
            assert_int_equal(harmonic_streamline(h, 14 << 16, 40 << 16, 1 << 14, 10000, &path), HARMONIC_NO_PATH);
            if (q < 2) {
                assert_int_equal(harmonic_streamline(h, 10 << 16, 24 << 16, 1 << 14, 10000, &path), HARMONIC_AT_GOAL);
            } else {
                /* k = 0 with the source in the pocket: the goal components'
                 * Neumann problem has only the goals as data, phi_N = 0 there
                 * (up to the algebraic error left at this residual) */
                assert_true(phi_of(h, 10 * 48 + 24) < 0.01);
            }
        }
    }
}

/* ------------------------------------------------------------------------- */
/* periodic axes */

/* Jacobi is order-independent, so on a grid periodic in x the field of a map
 * rolled by s columns is, bit for bit, the rolled field of the map. */
static void periodic_wrap_is_shift_equivariant(void **state)
{
    fixture_t *fx = *state;
    const int32_t R = 24, C = 30, shift = 11;
    harmonic_t *a = &fx->h, *b = &fx->h2;
    random_map(a, R, C, 77, HARMONIC_WRAP_X);
    assert_int_equal(harmonic_init(b, R, C, HARMONIC_WRAP_X), FIX_OK);
    for (int32_t r = 0; r < R; r++) {
        for (int32_t c = 0; c < C; c++) {
            harmonic_set_cell(b, r, (c + shift) % C, harmonic_get_cell(a, r, c));
        }
    }
    assert_int_equal(harmonic_set_source(b, a->source / C, (a->source % C + shift) % C), FIX_OK);
    for (int q = 0; q < 2; q++) {
        harmonic_t *h = q ? b : a;
        set_k(h, 0.98);
        assert_int_equal(harmonic_set_solver(h, HARMONIC_JACOBI), FIX_OK);
        assert_int_equal(harmonic_set_tol(h, 1), FIX_OK);
        harmonic_report_t rep;
        harmonic_relax(h, (int64_t)R * C * 2 * 3000, &rep);   /* the same number of sweeps */
    }
    assert_int_equal(a->sweeps, b->sweeps);
    for (int32_t r = 0; r < R; r++) {
        for (int32_t c = 0; c < C; c++) {
            assert_int_equal(a->phi_d[r * C + c], b->phi_d[r * C + (c + shift) % C]);
            assert_int_equal(a->phi_n[r * C + c], b->phi_n[r * C + (c + shift) % C]);
        }
    }
}

/* A wall blocks the direct way; with x periodic the streamline goes through
 * the seam (and is shorter than the detour in the bounded grid). */
static void periodic_streamline_crosses_the_seam(void **state)
{
    fixture_t *fx = *state;
    static const char *const rows[] = {
        "..........#...........",
        "..........#...........",
        "..........#...........",
        ".G........#........S..",
        "..........#...........",
        "..........#...........",
        "......................",
    };
    double len[2];
    for (int w = 0; w < 2; w++) {
        harmonic_t *h = &fx->h;
        load_rows(h, rows, 7, w ? HARMONIC_WRAP_X : 0);
        set_k(h, 0.98);
        solve(h, HARMONIC_MULTIGRID, 2);
        harmonic_path_t path = { fx->cells, 4096, 0, fx->pts, 4096, 0, 0, 0 };
        assert_int_equal(harmonic_streamline(h, 3 << 16, 19 << 16, 1 << 14, 10000, &path), HARMONIC_AT_GOAL);
        int seam = 0;
        for (int32_t i = 1; i < path.n_cells; i++) {
            int32_t c0 = (int32_t)(path.cells[i - 1] % 22), c1 = (int32_t)(path.cells[i] % 22);
            seam |= (c0 == 21 && c1 == 0) || (c0 == 0 && c1 == 21);
        }
        assert_int_equal(seam, w);
        len[w] = path.length / 65536.0;
    }
    assert_true(len[1] < len[0]);
    assert_true(len[1] < 8.0);   /* 19 -> 21 -> 0 -> 1: about 4 cells */
}

/* ------------------------------------------------------------------------- */
/* run-time obstacles, budgets, saturation */

/* Solve, then add obstacles while relaxing with a small per-call budget
 * (anytime mode): a blob, and a wall that cuts a region off. The result
 * equals a fresh solve of the final map (within the reference bound), the
 * cut-off region is exactly 1, and re-converging from the old field takes
 * fewer sweeps than the fresh solve. */
static void incremental_obstacles_converge_to_fresh_solve(void **state)
{
    fixture_t *fx = *state;
    const int32_t n = 48;
    for (int s = 1; s < 3; s++) {
        harmonic_t *h = &fx->h, *fresh = &fx->h2;
        random_map(h, n, n, 123, 0);
        set_k(h, 0.98);
        solve(h, (harmonic_solver_t)s, 16);
        int64_t work0 = h->work;
        /* learned obstacles: a blob and a wall around the top-right corner */
        for (int32_t r = 20; r < 26; r++) {
            for (int32_t c = 14; c < 20; c++) {
                harmonic_set_cell(h, r, c, HARMONIC_OBSTACLE);
            }
        }
        for (int32_t q = 0; q < 12; q++) {
            harmonic_set_cell(h, 11, n - 12 + q, HARMONIC_OBSTACLE);
            harmonic_set_cell(h, q, n - 12, HARMONIC_OBSTACLE);
        }
        harmonic_set_cell(h, 3, n - 3, HARMONIC_FREE);   /* make sure the corner holds a free cell */
        harmonic_report_t rep;
        int calls = 0;
        /* per-tick budgets: SOR 700 visits, multigrid one V-cycle's worth */
        const int64_t budget = s == HARMONIC_SOR ? 700 : 50000;
        while (!harmonic_relax(h, budget, &rep)) {
            assert_true(rep.work <= budget);
            calls++;
            assert_true(calls < 1000000);
        }
        int64_t work_incr = h->work - work0;
        assert_true(harmonic_cell_no_path(h, 3 * n + n - 3));
        assert_int_equal(harmonic_cell_phi(h, 3 * n + n - 3), HQ30_ONE);
        /* fresh solve of the same final map */
        assert_int_equal(harmonic_init(fresh, n, n, 0), FIX_OK);
        for (int32_t r = 0; r < n; r++) {
            for (int32_t c = 0; c < n; c++) {
                harmonic_set_cell(fresh, r, c, harmonic_get_cell(h, r, c));
            }
        }
        assert_int_equal(harmonic_set_source(fresh, h->source / n, h->source % n), FIX_OK);
        set_k(fresh, 0.98);
        solve(fresh, (harmonic_solver_t)s, 16);
        double mx = 0;
        for (int32_t i = 0; i < n * n; i++) {
            double d = fabs((double)harmonic_cell_phi(h, i) - harmonic_cell_phi(fresh, i)) * LSB;
            mx = d > mx ? d : mx;
        }
        print_message("%s: incremental vs fresh max |diff| %.3g; work %lld vs %lld\n",
                      harmonic_solver_name((harmonic_solver_t)s), mx, (long long)work_incr, (long long)fresh->work);
        assert_true(mx < 1e-6);
        assert_true(work_incr < fresh->work);
    }
}

/* SOR reaches a residual of 1 LSB (the floor of a rounded mean) on random
 * maps, every k and wrap, within 20 000 sweeps (measured at most 5 100 on
 * maps/rooms_64.map). Rounding omega * delta to nearest made 1-LSB limit
 * cycles (omega >= 1.5 turns a correction of 1 into 2) and floored the
 * residual at about 9 LSB: this test then ran out of budget. */
static void sor_reaches_a_one_lsb_residual(void **state)
{
    fixture_t *fx = *state;
    const double ks[3] = { 1.0, 0.98, 0.0 };
    const uint8_t wraps[3] = { 0, HARMONIC_WRAP_X, HARMONIC_WRAP_X | HARMONIC_WRAP_Y };
    for (int q = 0; q < 3; q++) {
        harmonic_t *h = &fx->h;
        random_map(h, 40, 40, 500 + (uint64_t)q, wraps[q]);
        set_k(h, ks[q]);
        assert_int_equal(harmonic_set_solver(h, HARMONIC_SOR), FIX_OK);
        assert_int_equal(harmonic_set_tol(h, 1), FIX_OK);
        harmonic_report_t rep;
        assert_true(harmonic_relax(h, (int64_t)40 * 40 * 2 * 20000, &rep));
        assert_true(harmonic_residual(h) <= 1);
    }
}

/* A call never spends more than its budget, for every solver, including a
 * multigrid budget smaller than one V-cycle (SOR work then), and the field
 * still converges. */
static void relax_never_exceeds_the_budget(void **state)
{
    fixture_t *fx = *state;
    const int64_t budgets[4] = { 1, 97, 1000, 50000 };
    for (int s = 0; s < 3; s++) {
        for (int b = 0; b < 4; b++) {
            harmonic_t *h = &fx->h;
            random_map(h, 16, 16, 3, 0);
            set_k(h, 0.98);
            assert_int_equal(harmonic_set_solver(h, (harmonic_solver_t)s), FIX_OK);
            assert_int_equal(harmonic_set_tol(h, 64), FIX_OK);
            harmonic_report_t rep;
            int64_t total = 0;
            int done = 0;
            for (int call = 0; call < 2000000 && !done; call++) {
                done = harmonic_relax(h, budgets[b], &rep);
                assert_true(rep.work <= budgets[b]);
                total += rep.work;
            }
            assert_true(done);
            assert_true(h->work == total);
            assert_true(harmonic_residual(h) <= 64);
        }
    }
}

/* Host: the vector row kernels (AVX2, where the CPU has it) against the plain
 * C ones, bit for bit, call by call: random maps (odd and 1-cell-wide sizes,
 * every wrap, sparse to dense obstacles), every solver, several k and omega,
 * small to large budgets (partial rows), an obstacle change mid-relaxation.
 * Without AVX2 both sides run the plain kernels and the test is trivial. */
#if !HARMONIC_KERNEL_COMPACT
/* One harmonic_relax of a (vector kernels) and of b (plain C) with the same budget: the
 * result, the work, both fields and the counters must agree. Returns a's result. */
static int relax_both_equal(harmonic_t *a, harmonic_t *b, int64_t budget)
{
    const size_t bytes = (size_t)a->rows * (size_t)a->cols * sizeof(hq30_t);
    harmonic_report_t ra, rb;
    int da = harmonic_relax(a, budget, &ra), db = harmonic_relax(b, budget, &rb);
    assert_int_equal(da, db);
    assert_int_equal(ra.work, rb.work);
    assert_true(memcmp(a->phi_d, b->phi_d, bytes) == 0);
    assert_true(memcmp(a->phi_n, b->phi_n, bytes) == 0);
    assert_int_equal(a->sweeps, b->sweeps);
    assert_int_equal(a->vcycles, b->vcycles);
    assert_int_equal(a->clamps, b->clamps);
    assert_int_equal(a->residual, b->residual);
    assert_int_equal(a->estimate, b->estimate);
    return da;
}

/* One case of host_vector_kernels_match_plain_c: the same map (R x C, wrap,
 * obstacles: blocks and scattered cells, goals, a source) in both, k, the
 * solver (Jacobi or SOR) and omega (0: the default of harmonic_init for the
 * grid; 1 << 24 is Gauss-Seidel), relaxed call by call with the vector kernels
 * (a) and the plain C ones (b); returns a's clamps. */
static int64_t vector_case(fixture_t *fx, uint64_t seed, int32_t R, int32_t C, uint8_t wrap, hq30_t k,
                           harmonic_solver_t solver, int32_t omega, int64_t budget)
{
    harmonic_t *hs[2] = { &fx->h, &fx->h2 };
    for (int q = 0; q < 2; q++) {
        harmonic_t *h = hs[q];
        g_rng = seed;
        assert_int_equal(harmonic_init(h, R, C, wrap), FIX_OK);
        int dens = (int)(rnd() % 12u);
        random_clutter(h, R, C, dens, 1, 12u);
        int32_t sr = (int32_t)(rnd() % (uint32_t)R), sc = (int32_t)(rnd() % (uint32_t)C);
        harmonic_set_cell(h, sr, sc, HARMONIC_FREE);
        assert_int_equal(harmonic_set_source(h, sr, sc), FIX_OK);
        assert_int_equal(harmonic_set_k(h, k), FIX_OK);
        assert_int_equal(harmonic_set_solver(h, solver), FIX_OK);
        assert_int_equal(harmonic_set_tol(h, 1), FIX_OK);
        if (omega != 0) {
            assert_int_equal(harmonic_set_omega(h, omega), FIX_OK);
        }
        h->plain_kernels = (uint8_t)q;
    }
    harmonic_t *a = hs[0], *b = hs[1];
    for (int call = 0; call < 12; call++) {
        if (relax_both_equal(a, b, budget)) {
            break;
        }
    }
    assert_int_equal(harmonic_residual(a), harmonic_residual(b));
    return a->clamps;
}
#endif

static void host_vector_kernels_match_plain_c(void **state)
{
#if !HARMONIC_KERNEL_COMPACT
    fixture_t *fx = *state;
    harmonic_t *hs[2] = { &fx->h, &fx->h2 };
    for (int cs = 0; cs < 160; cs++) {
        uint64_t seed = 12345 + (uint64_t)cs * 7919u;
        int64_t budget = 0;
        int ncall = 0;
        for (int q = 0; q < 2; q++) {
            harmonic_t *h = hs[q];
            g_rng = seed;
            int32_t R = 1 + (int32_t)(rnd() % 60u), C = 1 + (int32_t)(rnd() % 60u);
            if (rnd() % 8u == 0) {
                R = 1 + (int32_t)(rnd() % 3u);
            }
            if (rnd() % 8u == 0) {
                C = 1 + (int32_t)(rnd() % 3u);
            }
            assert_int_equal(harmonic_init(h, R, C, (uint8_t)(rnd() % 4u)), FIX_OK);
            int dens = (int)(rnd() % 50u);
            random_clutter(h, R, C, dens, 0, 8u);
            if (rnd() % 4u != 0) {
                int32_t sr = (int32_t)(rnd() % (uint32_t)R), sc = (int32_t)(rnd() % (uint32_t)C);
                harmonic_set_cell(h, sr, sc, HARMONIC_FREE);
                assert_int_equal(harmonic_set_source(h, sr, sc), FIX_OK);
            }
            static const hq30_t ks[4] = { 0, HQ30_ONE / 2, HQ30_RATIO(98, 100), HQ30_ONE };
            hq30_t k = rnd() % 5u == 0 ? (hq30_t)(rnd() % (uint32_t)HQ30_ONE) : ks[rnd() % 4u];
            assert_int_equal(harmonic_set_k(h, k), FIX_OK);
            assert_int_equal(harmonic_set_solver(h, (harmonic_solver_t)(rnd() % 3u)), FIX_OK);
            assert_int_equal(harmonic_set_tol(h, (hq30_t)(1 + rnd() % 3000u)), FIX_OK);
            if (rnd() % 3u == 0) {
                assert_int_equal(harmonic_set_omega(h, (1 << 24) + (int32_t)(rnd() % (1u << 24))), FIX_OK);
            }
            uint32_t bk = rnd() % 3u;
            budget = bk == 0 ? 1 + (int64_t)(rnd() % 50u) : bk == 1 ? 1 + (int64_t)(rnd() % 3000u)
                                                             : 1 + (int64_t)(rnd() % 200000u);
            ncall = 1 + (int)(rnd() % (bk == 2 ? 8u : 40u));
            h->plain_kernels = (uint8_t)q;
        }
        harmonic_t *a = hs[0], *b = hs[1];
        for (int call = 0; call < ncall; call++) {
            int da = relax_both_equal(a, b, budget);
            if (call == 5) {   /* an obstacle change mid-relaxation (same cell in both) */
                int32_t i = (int32_t)(rnd() % (uint32_t)(a->rows * a->cols));
                harmonic_cell_t t = harmonic_get_cell(a, i / a->cols, i % a->cols) == HARMONIC_OBSTACLE
                                        ? HARMONIC_FREE : HARMONIC_OBSTACLE;
                harmonic_set_cell(a, i / a->cols, i % a->cols, t);
                harmonic_set_cell(b, i / b->cols, i % b->cols, t);
            }
            if (da && call > 5) {
                break;
            }
        }
        assert_int_equal(harmonic_residual(a), harmonic_residual(b));
    }
    /* Red-black SOR (omega > 1, the AVX2 SOR step) in particular: omegas
     * (the default for the grid, near 1, in between, near 2), k = 1 and 0.98,
     * every wrap, odd and even column counts (the odd x seam), rows long
     * enough for whole 8-lane chunks and masked last ones, partial and whole
     * half sweeps; some omegas near 2 must project (clamps). */
    static const int32_t omegas[6] = { 0, (1 << 24) + 1, (1 << 24) + (1 << 14), 3 << 23, (2 << 24) - (1 << 16),
                                       (2 << 24) - 1 };
    static const int32_t dims[4][2] = { { 40, 64 }, { 37, 71 }, { 23, 90 }, { 64, 33 } };
    int64_t clamps = 0;
    for (int cs = 0; cs < 6 * 2 * 4 * 4; cs++) {
        int wi = cs % 6, ki = (cs / 6) % 2, wr = (cs / 12) % 4, di = cs / 48;
        int64_t budget = cs % 3 == 0 ? 997 : cs % 3 == 1 ? 20011 : 400000;
        clamps += vector_case(fx, 777 + (uint64_t)cs * 104729u, dims[di][0], dims[di][1], (uint8_t)wr,
                              ki == 0 ? HQ30_ONE : HQ30_RATIO(98, 100), HARMONIC_SOR, omegas[wi], budget);
    }
    assert_true(clamps > 0);
    /* Full width: rows of HARMONIC_MAX_DIM cells (the last chunk of a row ends in the
     * padding), Jacobi (its line buffers, line_first with y wrapping), Gauss-Seidel and SOR,
     * k = 0.98, no wrap, y and xy. Results only: a read past an array that stays inside
     * harmonic_t is invisible here and to ASan (the padding is sized by inspection of the
     * kernels' reads, harmonic_kernel.c). */
    static const int32_t wide[3][2] = { { HARMONIC_MAX_DIM, HARMONIC_MAX_DIM },
                                        { HARMONIC_MAX_DIM - 1, HARMONIC_MAX_DIM },
                                        { HARMONIC_MAX_DIM, HARMONIC_MAX_DIM - 1 } };
    static const uint8_t wraps[3] = { 0, HARMONIC_WRAP_Y, HARMONIC_WRAP_X | HARMONIC_WRAP_Y };
    for (int cs = 0; cs < 3 * 3 * 3; cs++) {
        const int si = cs % 3, di = (cs / 3) % 3, wi = cs / 9;
        (void)vector_case(fx, 4242 + (uint64_t)cs * 7919u, wide[di][0], wide[di][1], wraps[wi],
                          HQ30_RATIO(98, 100), si == 0 ? HARMONIC_JACOBI : HARMONIC_SOR,
                          si == 1 ? 1 << 24 : 0, 300000);
    }
#else
    (void)state;
#endif
}

/* Legal inputs never saturate: random, periodic, degenerate maps (1 x 1,
 * all goal, all obstacle, one free cell), every solver and k; all values stay
 * in [0, 1]; lookups and streamlines do not count saturation either. */
static void saturation_never_happens_on_legal_inputs(void **state)
{
    fixture_t *fx = *state;
    const double ks[4] = { 1.0, 0.98, 0.5, 0.0 };
    for (int m = 0; m < 7; m++) {
        for (int s = 0; s < 3; s++) {
            for (int q = 0; q < 4; q++) {
                harmonic_t *h = &fx->h;
                switch (m) {
                case 0: random_map(h, 30, 30, 1000 + (uint64_t)s, 0); break;
                case 1: random_map(h, 30, 31, 2000 + (uint64_t)s, HARMONIC_WRAP_X | HARMONIC_WRAP_Y); break;
                case 2: random_map(h, 1, 40, 3000, HARMONIC_WRAP_Y); break;
                case 3: assert_int_equal(harmonic_init(h, 1, 1, 0), FIX_OK); break;
                case 4:
                    assert_int_equal(harmonic_init(h, 5, 5, 0), FIX_OK);
                    for (int32_t i = 0; i < 25; i++) {
                        harmonic_set_cell(h, i / 5, i % 5, HARMONIC_GOAL);
                    }
                    break;
                case 5:
                    assert_int_equal(harmonic_init(h, 5, 5, HARMONIC_WRAP_X), FIX_OK);
                    for (int32_t i = 0; i < 25; i++) {
                        harmonic_set_cell(h, i / 5, i % 5, HARMONIC_OBSTACLE);
                    }
                    break;
                default:
                    assert_int_equal(harmonic_init(h, 3, 3, HARMONIC_WRAP_X | HARMONIC_WRAP_Y), FIX_OK);
                    harmonic_set_cell(h, 0, 0, HARMONIC_GOAL);
                    break;
                }
                set_k(h, ks[q]);
                solve(h, (harmonic_solver_t)s, 16);
                for (int32_t i = 0; i < h->rows * h->cols; i++) {
                    assert_true(h->phi_d[i] >= 0 && h->phi_d[i] <= HQ30_ONE);
                    assert_true(h->phi_n[i] >= 0 && h->phi_n[i] <= HQ30_ONE);
                }
                harmonic_path_t path = { fx->cells, 4096, 0, fx->pts, 4096, 0, 0, 0 };
                for (int32_t i = 0; i < h->rows * h->cols; i += 7) {
                    hq30_t phi, g[2];
                    harmonic_sample(h, (i / h->cols) << 16, ((i % h->cols) << 16) + 30000, &phi, g);
                    harmonic_streamline(h, (i / h->cols) << 16, (i % h->cols) << 16, 1 << 14, 2000, &path);
                }
                assert_int_equal(h->sat.count, 0);
            }
        }
    }
}

/* ------------------------------------------------------------------------- */
/* precision: k = 1 in a long corridor */

/* A serpentine corridor of width 1 (15 legs of 60 cells). With k = 1 the
 * Dirichlet field 1 - phi_D decays by 2 - sqrt(3) = 0.27 per cell, below one
 * Q1.30 LSB after ~16 cells: the start (900 cells away) sees phi exactly 1 and
 * grad exactly 0 although a path exists (not NO_PATH), and the streamline
 * stalls. With k = 0.98 the Neumann part (source at the start) keeps a
 * gradient of about 0.02 / 900 per cell and the streamline reaches the goal. */
static int32_t build_maze(harmonic_t *h, int32_t *sr, int32_t *sc)
{
    enum { R = 31, C = 64 };
    assert_int_equal(harmonic_init(h, R, C, 0), FIX_OK);
    for (int32_t r = 0; r < R; r++) {
        for (int32_t c = 0; c < C; c++) {
            int open = (r % 2 == 1 && c >= 1 && c <= C - 2);
            harmonic_set_cell(h, r, c, open ? HARMONIC_FREE : HARMONIC_OBSTACLE);
        }
    }
    for (int32_t k = 0, r = 2; r < R - 2; r += 2, k++) {
        harmonic_set_cell(h, r, k % 2 == 0 ? C - 2 : 1, HARMONIC_FREE);
    }
    harmonic_set_cell(h, 1, 1, HARMONIC_GOAL);
    *sr = R - 2;
    *sc = C - 2;
    assert_int_equal(harmonic_set_source(h, *sr, *sc), FIX_OK);
    return C;
}

static void precision_k1_loses_gradient_in_corridor_blend_keeps_it(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    int32_t sr, sc;
    build_maze(h, &sr, &sc);
    set_k(h, 1.0);
    solve(h, HARMONIC_MULTIGRID, 2);
    hq30_t phi, g[2];
    assert_int_equal(harmonic_sample(h, sr << 16, sc << 16, &phi, g), HARMONIC_OK);   /* a path exists */
    assert_int_equal(phi, HQ30_ONE);
    assert_int_equal(g[0], 0);
    assert_int_equal(g[1], 0);
    harmonic_path_t path = { fx->cells, 4096, 0, fx->pts, 4096, 0, 0, 0 };
    assert_int_equal(harmonic_streamline(h, sr << 16, sc << 16, 1 << 14, 20000, &path), HARMONIC_STALLED);
    /* the double reference agrees that 1 - phi_D is below one LSB there:
     * where the fixed-point field first reads exactly 1 along the first leg */
    ref_solve(fx, h, 0, fx->ref_d);
    int32_t c1 = -1;
    for (int32_t c = 1; c < 63; c++) {
        if (h->phi_d[64 + c] == HQ30_ONE) {
            c1 = c;
            break;
        }
    }
    assert_true(c1 > 5 && c1 < 30);
    assert_true(1.0 - fx->ref_d[64 + c1] < LSB);
    assert_true(1.0 - fx->ref_d[64 + c1 - 2] > LSB);
    print_message("k = 1: phi_D reads exactly 1 from corridor cell %d on (true 1 - phi = %.2g there)\n", c1,
                  1.0 - fx->ref_d[64 + c1]);

    set_k(h, 0.98);
    solve(h, HARMONIC_MULTIGRID, 2);
    assert_int_equal(harmonic_sample(h, sr << 16, sc << 16, &phi, g), HARMONIC_OK);
    /* the last leg runs towards smaller columns from the start (29, 62) */
    assert_true(g[1] > 1000);   /* > 1e-6 per cell: ~1e-5 measured */
    assert_int_equal(harmonic_streamline(h, sr << 16, sc << 16, 1 << 14, 20000, &path), HARMONIC_AT_GOAL);
    print_message("k = 0.98: grad at start (%.3g, %.3g) per cell, path %d cells\n", g[0] / Q30, g[1] / Q30,
                  path.n_cells);
}

/* ------------------------------------------------------------------------- */
/* lookup and streamline */

/* At cell centres the lookup returns the cell value and its central
 * differences exactly; between centres it is the bilinear mix. */
static void sample_interpolates_cell_values_and_central_differences(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    random_map(h, 20, 20, 8, 0);
    for (int32_t r = 0; r < 20; r++) {
        for (int32_t c = 0; c < 20; c++) {
            harmonic_set_cell(h, r, c, r == 2 && c == 3 ? HARMONIC_GOAL : HARMONIC_FREE);
        }
    }
    set_k(h, 0.5);
    solve(h, HARMONIC_MULTIGRID, 2);
    hq30_t phi, g[2], p2, g2[2];
    int32_t r = 9, c = 11, i = r * 20 + c;
    assert_int_equal(harmonic_sample(h, r << 16, c << 16, &phi, g), HARMONIC_OK);
    assert_int_equal(phi, harmonic_cell_phi(h, i));
    double gd = (h->phi_d[i + 20] - (double)h->phi_d[i - 20]) / 2, gn = (h->phi_n[i + 20] - (double)h->phi_n[i - 20]) / 2;
    assert_near(g[0], 0.5 * gd + 0.5 * gn, 1.5);
    /* midpoint between (9, 11) and (9, 12): the average */
    assert_int_equal(harmonic_sample(h, r << 16, (c << 16) + 32768, &p2, g2), HARMONIC_OK);
    assert_near(p2, (harmonic_cell_phi(h, i) + (double)harmonic_cell_phi(h, i + 1)) / 2, 1.0);
    /* outside a bounded axis */
    assert_int_equal(harmonic_sample(h, -(1 << 16), 0, &phi, g), HARMONIC_OUTSIDE);
}

/* harmonic_sample_cached gives harmonic_sample's results bit for bit: walks of small steps
 * through blocks (bounded and periodic axes, over the periodic seam), jumps, points exactly
 * on cell lines and centres, and field changes in between (cells, relaxation, k). */
static void sample_cache_matches_the_lookup(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    harmonic_sample_cache_t c;
    harmonic_sample_cache_reset(&c);
    long kept = 0;
    for (uint8_t w = 0; w < 4; w++) {
        const int32_t rows = 24, cols = 30;
        random_map(h, rows, cols, 40u + w, w);
        set_k(h, 0.9);
        solve(h, HARMONIC_MULTIGRID, 2);
        q16_t y = 12 << 16, x = 15 << 16;
        for (int t = 0; t < 4000; t++) {
            const uint32_t r = rnd();
            if (r % 97 == 0) {
                y = (q16_t)((int32_t)(rnd() % (uint32_t)((rows + 2) << 16)) - (1 << 16));
                x = (q16_t)((int32_t)(rnd() % (uint32_t)((cols + 2) << 16)) - (1 << 16));
            } else if (r % 89 == 0) {
                y = (q16_t)(((int32_t)(rnd() % (uint32_t)rows) << 16) + (int32_t)(rnd() % 3u) * 32768);
                x = (q16_t)(((int32_t)(rnd() % (uint32_t)cols) << 16) + (int32_t)(rnd() % 3u) * 32768);
            } else if (r % 83 == 0) {
                harmonic_set_cell(h, (int32_t)(rnd() % (uint32_t)rows), (int32_t)(rnd() % (uint32_t)cols),
                                  (harmonic_cell_t)(rnd() % 3u));
            } else if (r % 79 == 0) {
                harmonic_report_t rep;
                (void)harmonic_relax(h, 1 + (int64_t)(rnd() % 3000u), &rep);
            } else if (r % 73 == 0) {
                set_k(h, (rnd() % 100u) / 100.0);
            } else {
                y = (q16_t)(y + (int32_t)(rnd() % 6001u) - 3000);
                x = (q16_t)(x + (int32_t)(rnd() % 6001u) - 3000);
                if ((w & HARMONIC_WRAP_Y) != 0u && y < -32768) {
                    y += rows << 16;
                }
                if ((w & HARMONIC_WRAP_Y) != 0u && y >= (rows << 16) - 32768) {
                    y -= rows << 16;
                }
                if ((w & HARMONIC_WRAP_X) != 0u && x < -32768) {
                    x += cols << 16;
                }
                if ((w & HARMONIC_WRAP_X) != 0u && x >= (cols << 16) - 32768) {
                    x -= cols << 16;
                }
            }
            hq30_t p0, g0[2], p1, g1[2];
            /* a lookup the cache can serve: its block and generation hold entries */
            const int servable = (c.have & 0x10u) != 0u && c.y0 == (y >> 16) && c.x0 == (x >> 16) &&
                                 c.gen == h->gen && (c.have & 0xFu) != 0u;
            const harmonic_status_t s0 = harmonic_sample(h, y, x, &p0, g0);
            const harmonic_status_t s1 = harmonic_sample_cached(h, &c, y, x, &p1, g1);
            kept += servable;
            assert_int_equal(s1, s0);
            assert_int_equal(p1, p0);
            assert_int_equal(g1[0], g0[0]);
            assert_int_equal(g1[1], g0[1]);
        }
    }
    /* most lookups were ones the cache could serve, so the comparison above covers the
     * cached path, not only fresh blocks (that it does serve them, rather than start
     * afresh, is the next test's) */
    assert_true(kept > 8000);
}

/* The cache keeps a block's corners between lookups in that block and starts afresh in
 * another block or when the field changes: seen by changing a value behind the field's back
 * (no generation change: the same block still gives the old value, another block the new
 * one) and then through a setter (generation changes: the new value in the same block). */
static void sample_cache_keeps_a_block_and_drops_it_on_a_move_or_a_field_change(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    assert_int_equal(harmonic_init(h, 12, 12, 0), FIX_OK);
    assert_int_equal(harmonic_set_cell(h, 2, 3, HARMONIC_GOAL), FIX_OK);
    assert_int_equal(harmonic_set_source(h, 9, 9), FIX_OK);
    set_k(h, 0.5);
    solve(h, HARMONIC_MULTIGRID, 2);
    harmonic_sample_cache_t c;
    harmonic_sample_cache_reset(&c);
    hq30_t p, g[2], pe, ge[2], pn, gn[2];
    /* block (5, 5): all four corners computed */
    assert_int_equal(harmonic_sample_cached(h, &c, (5 << 16) + 20000, (5 << 16) + 20000, &p, g), HARMONIC_OK);
    assert_int_equal(c.have & 0xFu, 0xFu);
    /* another point of the block, from the field as it is now */
    const q16_t y = (5 << 16) + 30000, x = (5 << 16) + 50000;
    assert_int_equal(harmonic_sample(h, y, x, &pe, ge), HARMONIC_OK);
    /* change cell (4, 6) behind the field's back: it enters the gradient of corner (5, 6) */
    const uint32_t gen = h->gen;
    h->phi_d[4 * 12 + 6] += 1 << 20;
    h->phi_n[4 * 12 + 6] += 1 << 20;
    assert_int_equal(harmonic_sample(h, y, x, &pn, gn), HARMONIC_OK);
    assert_true(gn[0] != ge[0]);                 /* (the change shows in a fresh lookup) */
    assert_int_equal(harmonic_sample_cached(h, &c, y, x, &p, g), HARMONIC_OK);
    assert_int_equal(h->gen, gen);
    assert_int_equal(p, pe);                     /* the same block: the kept corners */
    assert_int_equal(g[0], ge[0]);
    assert_int_equal(g[1], ge[1]);
    /* block (5, 6), which shares corner (5, 6): computed afresh */
    const q16_t x2 = (6 << 16) + 10000;
    hq30_t p2, g2[2];
    assert_int_equal(harmonic_sample(h, y, x2, &p2, g2), HARMONIC_OK);
    assert_int_equal(harmonic_sample_cached(h, &c, y, x2, &p, g), HARMONIC_OK);
    assert_int_equal(p, p2);
    assert_int_equal(g[0], g2[0]);
    assert_int_equal(g[1], g2[1]);
    /* back in block (5, 5), changed again behind the back, then a setter that changes
     * nothing in the field starts a new generation: the fresh value */
    assert_int_equal(harmonic_sample_cached(h, &c, y, x, &p, g), HARMONIC_OK);
    h->phi_d[4 * 12 + 6] += 1 << 20;
    h->phi_n[4 * 12 + 6] += 1 << 20;
    assert_int_equal(harmonic_sample(h, y, x, &pn, gn), HARMONIC_OK);
    assert_int_equal(harmonic_set_tol(h, 2), FIX_OK);
    assert_true(h->gen != gen);
    assert_int_equal(harmonic_sample_cached(h, &c, y, x, &p, g), HARMONIC_OK);
    assert_int_equal(p, pn);
    assert_int_equal(g[0], gn[0]);
    assert_int_equal(g[1], gn[1]);
}

/* h->gen changes with every change of cells, values or k, and not on a relax call that
 * finds the field converged and its topology clean. */
static void field_generation_follows_every_change(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    random_map(h, 16, 16, 5, 0);
    set_k(h, 0.98);
    solve(h, HARMONIC_MULTIGRID, 2);
    harmonic_report_t rep;
    uint32_t g = h->gen;
    assert_int_equal(harmonic_relax(h, 1000, &rep), 1);       /* converged: nothing changes */
    assert_int_equal(h->gen, g);
    assert_int_equal(harmonic_set_cell(h, 8, 8, HARMONIC_OBSTACLE), FIX_OK);
    assert_true(h->gen != g);
    g = h->gen;
    (void)harmonic_relax(h, 1000, &rep);                     /* relabels and sweeps */
    assert_true(h->gen != g);
    g = h->gen;
    set_k(h, 0.5);
    assert_true(h->gen != g);
    g = h->gen;
    set_k(h, 0.5);                                           /* the same k: no change */
    assert_int_equal(h->gen, g);
    assert_int_equal(harmonic_set_source(h, -1, 0), FIX_OK);
    assert_true(h->gen != g);
    g = h->gen;
    harmonic_reset_field(h);
    assert_true(h->gen != g);
}

/* Streamlines from a lattice of starts on random maps reach a goal, never
 * sample inside an obstacle and descend monotonically. */
static void streamlines_descend_to_a_goal_and_avoid_obstacles(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    random_map(h, 40, 40, 21, 0);
    set_k(h, 0.98);
    solve(h, HARMONIC_MULTIGRID, 2);
    int reached = 0, tried = 0;
    for (int32_t r = 2; r < 40; r += 6) {
        for (int32_t c = 2; c < 40; c += 6) {
            if (harmonic_get_cell(h, r, c) != HARMONIC_FREE || harmonic_cell_no_path(h, r * 40 + c)) {
                continue;
            }
            tried++;
            harmonic_path_t path = { fx->cells, 4096, 0, fx->pts, 4096, 0, 0, 0 };
            harmonic_status_t st = harmonic_streamline(h, r << 16, c << 16, 1 << 14, 20000, &path);
            reached += st == HARMONIC_AT_GOAL;
            if (st != HARMONIC_AT_GOAL) {
                print_message("start (%d, %d): %s after %d cells\n", r, c, harmonic_status_name(st), path.n_cells);
            }
            hq30_t last = HQ30_ONE + 1;
            for (int32_t p = 0; p < path.n_pts && p < 4096; p++) {
                hq30_t phi, g[2];
                harmonic_status_t ss = harmonic_sample(h, path.pts[2 * p], path.pts[2 * p + 1], &phi, g);
                assert_true(ss == HARMONIC_OK || ss == HARMONIC_AT_GOAL);
                assert_true(phi < last || ss == HARMONIC_AT_GOAL);
                last = phi;
            }
            for (int32_t q = 0; q < path.n_cells && q < 4096; q++) {
                assert_true(type_ref(h, (int32_t)path.cells[q]) != HARMONIC_OBSTACLE);
            }
        }
    }
    print_message("streamlines: %d of %d starts reached a goal\n", reached, tried);
    assert_true(tried >= 10);
    assert_int_equal(reached, tried);
}

/* A wall of cells that touch only at their corners (an anti-diagonal
 * staircase) is closed for the 4-connected grid: no streamline may step
 * diagonally between two cells one of which is an obstacle (before the fix:
 * 330 such steps), nor be pulled into the gap by values interpolated across
 * it. Starts from every free cell behind the wall, k = 1, 0.98, 0: all reach
 * the goal but the k = 0 starts on the symmetry diagonal (see below). */
static void streamlines_do_not_cut_obstacle_corners(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    enum { N = 24 };
    const double ks[3] = { 1.0, 0.98, 0.0 };
    int cuts = 0, starts = 0, reached = 0, ridge = 0;
    for (int q = 0; q < 3; q++) {
        assert_int_equal(harmonic_init(h, N, N, 0), FIX_OK);
        for (int32_t r = 3; r <= 20; r++) {
            harmonic_set_cell(h, r, N - 1 - r, HARMONIC_OBSTACLE);
        }
        harmonic_set_cell(h, 1, 1, HARMONIC_GOAL);
        assert_int_equal(harmonic_set_source(h, N - 2, N - 2), FIX_OK);
        set_k(h, ks[q]);
        solve(h, HARMONIC_MULTIGRID, 2);
        for (int32_t r = 0; r < N; r++) {
            for (int32_t c = N - r; c < N; c++) {
                if (harmonic_get_cell(h, r, c) != HARMONIC_FREE) {
                    continue;
                }
                harmonic_path_t path = { fx->cells, 4096, 0, NULL, 0, 0, 0, 0 };
                harmonic_status_t st = harmonic_streamline(h, r << 16, c << 16, 1 << 14, 20000, &path);
                starts++;
                if (st == HARMONIC_AT_GOAL) {
                    reached++;
                } else {
                    /* only on the symmetry diagonal at k = 0: the Neumann
                     * streamline runs head-on into the wall's middle, a
                     * stagnation point where the cell's two free neighbours
                     * are mirror images and phi_N is exactly flat */
                    assert_int_equal(st, HARMONIC_STALLED);
                    assert_true(ks[q] == 0.0 && r == c);
                    ridge++;
                }
                for (int32_t p = 1; p < path.n_cells && p < 4096; p++) {
                    int32_t r0 = (int32_t)path.cells[p - 1] / N, c0 = (int32_t)path.cells[p - 1] % N;
                    int32_t r1 = (int32_t)path.cells[p] / N, c1 = (int32_t)path.cells[p] % N;
                    if (r0 != r1 && c0 != c1 &&
                        (harmonic_get_cell(h, r1, c0) == HARMONIC_OBSTACLE ||
                         harmonic_get_cell(h, r0, c1) == HARMONIC_OBSTACLE)) {
                        cuts++;
                    }
                }
            }
        }
    }
    print_message("staircase wall: %d starts, %d reached the goal, %d stalled on the k = 0 ridge, %d corner cuts\n",
                  starts, reached, ridge, cuts);
    assert_int_equal(cuts, 0);
    assert_true(ridge <= 12);   /* (12, 12) ... (23, 23) */
}

/* Parameter checks: nothing changes on refusal. */
static void setters_reject_out_of_range_values(void **state)
{
    fixture_t *fx = *state;
    harmonic_t *h = &fx->h;
    assert_int_equal(harmonic_init(h, 0, 10, 0), FIX_EDOMAIN);
    assert_int_equal(harmonic_init(h, 10, HARMONIC_MAX_DIM + 1, 0), FIX_EDOMAIN);
    assert_int_equal(harmonic_init(h, 10, 10, 4), FIX_EDOMAIN);
    assert_int_equal(harmonic_init(h, 10, 10, 0), FIX_OK);
    assert_int_equal(harmonic_set_cell(h, 10, 0, HARMONIC_GOAL), FIX_EDOMAIN);
    assert_int_equal(harmonic_set_cell(h, 0, -1, HARMONIC_GOAL), FIX_EDOMAIN);
    assert_int_equal(harmonic_set_k(h, HQ30_ONE + 1), FIX_EDOMAIN);
    assert_int_equal(harmonic_set_k(h, -1), FIX_EDOMAIN);
    assert_int_equal(h->k, HQ30_RATIO(98, 100));
    assert_int_equal(harmonic_set_tol(h, 0), FIX_EDOMAIN);
    assert_int_equal(harmonic_set_omega(h, 2 << 24), FIX_EDOMAIN);
    assert_int_equal(harmonic_set_solver(h, (harmonic_solver_t)7), FIX_EDOMAIN);
    harmonic_set_cell(h, 4, 4, HARMONIC_OBSTACLE);
    assert_int_equal(harmonic_set_source(h, 4, 4), FIX_EDOMAIN);
    assert_int_equal(h->source, -1);
    /* omega = 2 / (1 + sigma), sigma = pi sqrt((1/a^2 + 1/b^2)/2), a = rows + 1,
     * b = cols + 1, halved for phi_N (harmonic.h), within 1e-6; for a square
     * grid within 3e-3 of the exact Dirichlet optimum 2 / (1 + sin(pi/(n+1)))
     * once n >= 16 */
    const int32_t dims[5][2] = { { 8, 8 }, { 16, 64 }, { 64, 64 }, { 31, 200 }, { 256, 256 } };
    for (int d = 0; d < 5; d++) {
        double a = dims[d][0] + 1.0, b = dims[d][1] + 1.0;
        double sigma = 3.14159265358979 * sqrt((1 / (a * a) + 1 / (b * b)) / 2);
        assert_near(harmonic_omega_opt(dims[d][0], dims[d][1], 0) / 16777216.0, 2.0 / (1.0 + sigma), 1e-6);
        assert_near(harmonic_omega_opt(dims[d][0], dims[d][1], 1) / 16777216.0, 2.0 / (1.0 + sigma / 2), 1e-6);
    }
    for (int32_t n = 16; n <= 256; n *= 2) {
        assert_near(harmonic_omega_opt(n, n, 0) / 16777216.0, 2.0 / (1.0 + sin(3.14159265358979 / (n + 1))), 3e-3);
    }
}

/* The host fast path of the multigrid's coarse levels (reciprocal division, straight
 * row formulas, harmonic_mg.c) gives bit for bit the generic path's fields and counters:
 * odd and even sizes, every wrap, both fields, a fixed budget of cycles (converged or not),
 * and the 256 x 256 grid whose coarse arrays are nearly full (there only no wrap and xy,
 * for time). */
static void multigrid_fast_path_matches_generic(void **state)
{
#if !HARMONIC_KERNEL_COMPACT
    fixture_t *fx = *state;
    static const int32_t dims[][2] = { { 37, 53 }, { 64, 64 }, { 9, 130 }, { 256, 256 } };
    for (size_t d = 0; d < sizeof dims / sizeof dims[0]; d++) {
        for (uint8_t wrap = 0; wrap < 4; wrap++) {
            if (d == 3 && wrap != 0 && wrap != 3) {
                continue;
            }
            const int32_t R = dims[d][0], C = dims[d][1];
            for (int q = 0; q < 2; q++) {
                harmonic_t *h = q ? &fx->h2 : &fx->h;
                random_map(h, R, C, 1000 + d * 10 + wrap, wrap);
                h->mg_generic = (uint8_t)q;
                set_k(h, 0.98);
                assert_int_equal(harmonic_set_solver(h, HARMONIC_MULTIGRID), FIX_OK);
                assert_int_equal(harmonic_set_tol(h, 1), FIX_OK);
                harmonic_report_t rep;
                harmonic_relax(h, (int64_t)R * C * 2 * 14 * 6, &rep);   /* about 6 cycles */
            }
            const harmonic_t *a = &fx->h, *b = &fx->h2;
            assert_true(a->vcycles > 0);
            assert_int_equal(a->vcycles, b->vcycles);
            assert_int_equal(a->work, b->work);
            assert_int_equal(a->clamps, b->clamps);
            assert_int_equal(a->sat.count, b->sat.count);
            assert_int_equal(a->residual, b->residual);
            assert_memory_equal(a->phi_d, b->phi_d, (size_t)R * C * sizeof a->phi_d[0]);
            assert_memory_equal(a->phi_n, b->phi_n, (size_t)R * C * sizeof a->phi_n[0]);
        }
    }
#else
    (void)state;
    print_message("skip: built with HARMONIC_KERNEL_COMPACT: there is no fast path to compare\n");
    skip();
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(relax_1d_dirichlet_is_linear_all_solvers, setup),
        cmocka_unit_test_setup(relax_1d_neumann_corridor_is_linear_all_solvers, setup),
        cmocka_unit_test_setup(annulus_dirichlet_matches_log_profile, setup),
        cmocka_unit_test_setup(random_maps_match_double_reference, setup),
        cmocka_unit_test_setup(default_tolerance_error_is_bounded, setup),
        cmocka_unit_test_setup(jacobi_sor_multigrid_agree, setup),
        cmocka_unit_test_setup(neumann_reflection_gives_zero_normal_derivative_at_walls, setup),
        cmocka_unit_test_setup(no_local_minima_after_convergence, setup),
        cmocka_unit_test_setup(no_path_in_isolated_regions_is_exact, setup),
        cmocka_unit_test_setup(periodic_wrap_is_shift_equivariant, setup),
        cmocka_unit_test_setup(periodic_streamline_crosses_the_seam, setup),
        cmocka_unit_test_setup(incremental_obstacles_converge_to_fresh_solve, setup),
        cmocka_unit_test_setup(sor_reaches_a_one_lsb_residual, setup),
        cmocka_unit_test_setup(relax_never_exceeds_the_budget, setup),
        cmocka_unit_test_setup(host_vector_kernels_match_plain_c, setup),
        cmocka_unit_test_setup(saturation_never_happens_on_legal_inputs, setup),
        cmocka_unit_test_setup(precision_k1_loses_gradient_in_corridor_blend_keeps_it, setup),
        cmocka_unit_test_setup(sample_interpolates_cell_values_and_central_differences, setup),
        cmocka_unit_test_setup(sample_cache_matches_the_lookup, setup),
        cmocka_unit_test_setup(sample_cache_keeps_a_block_and_drops_it_on_a_move_or_a_field_change, setup),
        cmocka_unit_test_setup(field_generation_follows_every_change, setup),
        cmocka_unit_test_setup(streamlines_descend_to_a_goal_and_avoid_obstacles, setup),
        cmocka_unit_test_setup(streamlines_do_not_cut_obstacle_corners, setup),
        cmocka_unit_test_setup(setters_reject_out_of_range_values, setup),
        cmocka_unit_test_setup(multigrid_fast_path_matches_generic, setup),
    };
    return cmocka_run_group_tests_name("harmonic", tests, NULL, NULL);
}
