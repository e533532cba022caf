/*
 * test_fixed_mat.c - fixed/fixed_mat.c and fixed/fixed_eig.c against double
 * references computed here: Gaussian elimination with partial pivoting (solve,
 * inverse), the 2x2 closed form and cyclic Jacobi in double (symmetric
 * eigenvalues).
 * The q16 inputs are exact in double, so the references are the exact answers
 * for the same inputs (up to ~1e-12 relative).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "fixed/fixed.h"

#define NMAX FIX_MAT_MAX

/* Tolerances (LSB = 2^-16), stated once. */
#define TOL_MUL_LSB    (0.5 + 1e-6)  /* one rounding of the exact sum */
#define TOL_SOLVE_LSB  0.51          /* 0.5 rounding (iterative refinement), cond_inf <= 200 */
#define TOL_SOLVE_ILL_LSB 0.6        /* cond_inf 1e3..1e5; the double reference itself is off
                                        by up to cond * 2^-52 * |x| ~ 0.05 LSB here */
#define TOL_SYM2_LSB   0.51          /* |a - c|, 2|b| <= 32768 */
#define TOL_SYM2_BIG_LSB 0.51        /* anywhere in the q16 range, unsaturated */
#define TOL_EIG_LSB    0.51          /* n <= 6, max |a_ij| <= 5000 */
#define COND_MAX       200.0

/* uniform q16 in [-range, range] (range in q16 units, < 2^31) */
static q16_t rng_q16_in(rng_t *r, int64_t range)
{
    return (q16_t)((int64_t)(rng_next(r) % (uint64_t)(2 * range + 1)) - range);
}

static double qd(q16_t x)
{
    return (double)x * LSB;
}

/* Fixture: one RNG per test, reproducible. */
typedef struct {
    rng_t rng;
} fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    f.rng.s = 0x9E3779B97F4A7C15ull;
    *state = &f;
    return 0;
}

/* ---------- double references ---------- */

/* Solve a x = b (n x n, b n x m) in double with partial pivoting; returns 0 if
 * singular. a and b are copied. */
static int ref_solve(const double *a_in, const double *b_in, double *x, int n, int m)
{
    double a[NMAX][NMAX], b[NMAX][NMAX];
    int i, j, k, c;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            a[i][j] = a_in[i * n + j];
        }
        for (j = 0; j < m; j++) {
            b[i][j] = b_in[i * m + j];
        }
    }
    for (k = 0; k < n; k++) {
        int p = k;
        for (i = k + 1; i < n; i++) {
            if (fabs(a[i][k]) > fabs(a[p][k])) {
                p = i;
            }
        }
        if (a[p][k] == 0.0) {
            return 0;
        }
        for (j = 0; j < n; j++) {
            double t = a[k][j]; a[k][j] = a[p][j]; a[p][j] = t;
        }
        for (j = 0; j < m; j++) {
            double t = b[k][j]; b[k][j] = b[p][j]; b[p][j] = t;
        }
        for (i = k + 1; i < n; i++) {
            double l = a[i][k] / a[k][k];
            for (j = k; j < n; j++) {
                a[i][j] -= l * a[k][j];
            }
            for (j = 0; j < m; j++) {
                b[i][j] -= l * b[k][j];
            }
        }
    }
    for (c = 0; c < m; c++) {
        for (i = n - 1; i >= 0; i--) {
            double s = b[i][c];
            for (j = i + 1; j < n; j++) {
                s -= a[i][j] * x[j * m + c];
            }
            x[i * m + c] = s / a[i][i];
        }
    }
    return 1;
}

static double norm_inf(const double *a, int n)
{
    double best = 0.0;
    int i, j;
    for (i = 0; i < n; i++) {
        double s = 0.0;
        for (j = 0; j < n; j++) {
            s += fabs(a[i * n + j]);
        }
        if (s > best) {
            best = s;
        }
    }
    return best;
}

/* Eigenvalues of a symmetric matrix by cyclic Jacobi in double, ascending. */
static void ref_sym_eig(const double *a_in, double *eig, int n)
{
    double a[NMAX][NMAX];
    int i, j, p, q, sweep;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            a[i][j] = 0.5 * (a_in[i * n + j] + a_in[j * n + i]);
        }
    }
    for (sweep = 0; sweep < 100; sweep++) {
        double off = 0.0;
        for (p = 0; p < n; p++) {
            for (q = p + 1; q < n; q++) {
                off += a[p][q] * a[p][q];
            }
        }
        if (off < 1e-30) {
            break;
        }
        for (p = 0; p < n - 1; p++) {
            for (q = p + 1; q < n; q++) {
                double th, t, c, s;
                int r;
                if (a[p][q] == 0.0) {
                    continue;
                }
                th = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                t = (th >= 0.0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                s = t * c;
                a[p][p] -= t * a[p][q];
                a[q][q] += t * a[p][q];
                a[p][q] = a[q][p] = 0.0;
                for (r = 0; r < n; r++) {
                    double arp, arq;
                    if (r == p || r == q) {
                        continue;
                    }
                    arp = a[r][p];
                    arq = a[r][q];
                    a[r][p] = a[p][r] = c * arp - s * arq;
                    a[r][q] = a[q][r] = s * arp + c * arq;
                }
            }
        }
    }
    for (i = 0; i < n; i++) {
        eig[i] = a[i][i];
    }
    for (i = 1; i < n; i++) {
        double key = eig[i];
        j = i - 1;
        while (j >= 0 && eig[j] > key) {
            eig[j + 1] = eig[j];
            j--;
        }
        eig[j + 1] = key;
    }
}

/* A random well-conditioned n x n q16 matrix with entries in [-4, 4]
 * (rejection sampling on cond_inf <= COND_MAX); also its double copy. */
static void random_well_conditioned(rng_t *r, int n, q16_t *a, double *ad)
{
    for (;;) {
        double inv[NMAX * NMAX], eye[NMAX * NMAX];
        int i;
        for (i = 0; i < n * n; i++) {
            a[i] = rng_q16_in(r, Q16_INT(4));
            ad[i] = qd(a[i]);
            eye[i] = 0.0;
        }
        for (i = 0; i < n; i++) {
            eye[i * n + i] = 1.0;
        }
        if (ref_solve(ad, eye, inv, n, n) && norm_inf(ad, n) * norm_inf(inv, n) <= COND_MAX) {
            return;
        }
    }
}

/* ---------- multiply, transpose ---------- */

static void mat_mul_random_6x6_and_2x3x2_within_half_lsb(void **state)
{
    fixture_t *f = *state;
    static const int dims[][3] = { { 6, 6, 6 }, { 2, 3, 2 }, { 3, 3, 3 }, { 1, 6, 1 }, { 6, 1, 6 } };
    double worst = 0.0;
    size_t d;
    int trial;
    for (d = 0; d < sizeof dims / sizeof dims[0]; d++) {
        int ra = dims[d][0], ca = dims[d][1], cb = dims[d][2];
        for (trial = 0; trial < 300; trial++) {
            q16_t a[36], b[36], c[36];
            fix_sat_t sat = { 0 };
            int i, j, k;
            for (i = 0; i < ra * ca; i++) {
                a[i] = rng_q16_in(&f->rng, Q16_INT(50));
            }
            for (i = 0; i < ca * cb; i++) {
                b[i] = rng_q16_in(&f->rng, Q16_INT(50));
            }
            q16_mat_mul(a, b, c, ra, ca, cb, &sat);
            assert_int_equal(sat.count, 0);
            for (i = 0; i < ra; i++) {
                for (j = 0; j < cb; j++) {
                    double s = 0.0;
                    for (k = 0; k < ca; k++) {
                        s += qd(a[i * ca + k]) * qd(b[k * cb + j]);
                    }
                    if (fabs(qd(c[i * cb + j]) - s) / LSB > worst) {
                        worst = fabs(qd(c[i * cb + j]) - s) / LSB;
                    }
                }
            }
        }
    }
    print_message("mat_mul: max error %.4f LSB\n", worst);
    assert_true(worst <= TOL_MUL_LSB);
}

static void mat_mul_identity_exact_and_saturation_counted_per_element(void **state)
{
    q16_t eye[9] = { Q16_ONE, 0, 0, 0, Q16_ONE, 0, 0, 0, Q16_ONE };
    q16_t a[9] = { 1, -1, Q16_MAX, Q16_MIN, 12345, -54321, Q16_ONE, Q16_HALF, 7 };
    q16_t c[9];
    q16_t big[4] = { Q16_INT(200), Q16_INT(200), Q16_INT(-200), Q16_INT(200) };
    q16_t c2[4];
    fix_sat_t sat = { 0 };
    int i;
    (void)state;
    q16_mat_mul(eye, a, c, 3, 3, 3, &sat);
    for (i = 0; i < 9; i++) {
        assert_int_equal(c[i], a[i]);
    }
    q16_mat_mul(a, eye, c, 3, 3, 3, &sat);
    for (i = 0; i < 9; i++) {
        assert_int_equal(c[i], a[i]);
    }
    assert_int_equal(sat.count, 0);
    /* [[200,200],[-200,200]]^2 = [[0, 80000], [-80000, 0]]: two clipped elements */
    q16_mat_mul(big, big, c2, 2, 2, 2, &sat);
    assert_int_equal(c2[0], 0);
    assert_int_equal(c2[1], Q16_MAX);
    assert_int_equal(c2[2], Q16_MIN);
    assert_int_equal(c2[3], 0);
    assert_int_equal(sat.count, 2);
}

static void mat_transpose_2x3_exact(void **state)
{
    const q16_t a[6] = { 1, 2, 3, 4, 5, 6 };
    const q16_t expect[6] = { 1, 4, 2, 5, 3, 6 };
    q16_t at[6];
    int i;
    (void)state;
    q16_mat_transpose(a, at, 2, 3);
    for (i = 0; i < 6; i++) {
        assert_int_equal(at[i], expect[i]);
    }
}

/* ---------- solve, inverse ---------- */

static void mat_solve_random_well_conditioned_within_half_lsb(void **state)
{
    fixture_t *f = *state;
    static const int sizes[] = { 1, 2, 3, 4, 6 };
    double worst = 0.0;
    size_t s;
    for (s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        int n = sizes[s], trial;
        for (trial = 0; trial < 400; trial++) {
            q16_t a[36], b[12], x[12];
            double ad[36], bd[12], xd[12];
            fix_sat_t sat = { 0 };
            int m = 1 + trial % 2, i;
            random_well_conditioned(&f->rng, n, a, ad);
            for (i = 0; i < n * m; i++) {
                b[i] = rng_q16_in(&f->rng, Q16_INT(4));
                bd[i] = qd(b[i]);
            }
            assert_int_equal(ref_solve(ad, bd, xd, n, m), 1);
            assert_int_equal(q16_mat_solve(a, b, x, n, m, &sat), FIX_OK);
            assert_int_equal(sat.count, 0);
            for (i = 0; i < n * m; i++) {
                double e = fabs(qd(x[i]) - xd[i]) / LSB;
                if (e > worst) {
                    worst = e;
                }
            }
        }
    }
    print_message("mat_solve: max error %.4f LSB (cond_inf <= %.0f)\n", worst, COND_MAX);
    assert_true(worst <= TOL_SOLVE_LSB);
}

static void mat_inv_random_well_conditioned_within_half_lsb_and_may_alias(void **state)
{
    fixture_t *f = *state;
    static const int sizes[] = { 2, 3, 6 };
    double worst = 0.0;
    size_t s;
    for (s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        int n = sizes[s], trial;
        for (trial = 0; trial < 300; trial++) {
            q16_t a[36], ainv[36];
            double ad[36], eye[36], inv[36];
            fix_sat_t sat = { 0 };
            int i;
            random_well_conditioned(&f->rng, n, a, ad);
            for (i = 0; i < n * n; i++) {
                eye[i] = (i % (n + 1) == 0) ? 1.0 : 0.0;
            }
            assert_int_equal(ref_solve(ad, eye, inv, n, n), 1);
            memcpy(ainv, a, sizeof a);
            assert_int_equal(q16_mat_inv(ainv, ainv, n, &sat), FIX_OK);   /* in place */
            assert_int_equal(sat.count, 0);
            for (i = 0; i < n * n; i++) {
                double e = fabs(qd(ainv[i]) - inv[i]) / LSB;
                if (e > worst) {
                    worst = e;
                }
            }
        }
    }
    print_message("mat_inv: max error %.4f LSB\n", worst);
    assert_true(worst <= TOL_SOLVE_LSB);
}

/* Two nearly dependent columns: cond_inf between 1e3 and 1e5. Without the
 * refinement the Q31.32 working format alone gives errors of ~cond * 2^-31 |x|
 * (tens to thousands of LSB here). */
static void mat_solve_ill_conditioned_refined_to_rounding(void **state)
{
    fixture_t *f = *state;
    double worst = 0.0;
    int done = 0;
    while (done < 3000) {
        q16_t a[36], b[6], x[6];
        double ad[36], bd[6], xd[6], inv[36], eye[36];
        double cond, scale = 1e-2 / (double)(1 + rng_next(&f->rng) % 100);
        fix_sat_t sat = { 0 };
        int i, ok = 1;
        for (i = 0; i < 36; i++) {
            a[i] = rng_q16_in(&f->rng, Q16_INT(4));
            eye[i] = (i % 7 == 0) ? 1.0 : 0.0;
        }
        for (i = 0; i < 6; i++) {
            double jitter = scale * ((double)(rng_next(&f->rng) % 2001) / 1000.0 - 1.0);
            a[i * 6 + 5] = (q16_t)lround((double)a[i * 6 + 4] * (1.0 + jitter));
            b[i] = rng_q16_in(&f->rng, Q16_INT(4));
            bd[i] = qd(b[i]);
        }
        for (i = 0; i < 36; i++) {
            ad[i] = qd(a[i]);
        }
        if (!ref_solve(ad, eye, inv, 6, 6) || !ref_solve(ad, bd, xd, 6, 1)) {
            continue;
        }
        cond = norm_inf(ad, 6) * norm_inf(inv, 6);
        for (i = 0; i < 6; i++) {
            ok &= fabs(xd[i]) < 30000.0;
        }
        if (!ok || cond < 1e3 || cond > 1e5) {
            continue;
        }
        assert_int_equal(q16_mat_solve(a, b, x, 6, 1, &sat), FIX_OK);
        for (i = 0; i < 6; i++) {
            worst = fmax(worst, fabs(qd(x[i]) - xd[i]) / LSB);
        }
        done++;
    }
    print_message("mat_solve: max error %.4f LSB (cond_inf 1e3..1e5, 6x6)\n", worst);
    assert_true(worst <= TOL_SOLVE_ILL_LSB);
}

static void mat_solve_singular_is_esingular_and_x_unaltered(void **state)
{
    /* exactly singular in q16: proportional rows, a row that is the sum of
     * two others, a zero column, the zero matrix */
    const q16_t s2[4] = { Q16_ONE, Q16_INT(2), Q16_INT(2), Q16_INT(4) };
    const q16_t s3[9] = { Q16_INT(1), Q16_RATIO(1, 3), -Q16_INT(2),
                          Q16_RATIO(7, 4), Q16_INT(3), Q16_RATIO(-5, 8),
                          Q16_INT(1) + Q16_RATIO(7, 4), Q16_RATIO(1, 3) + Q16_INT(3),
                          -Q16_INT(2) + Q16_RATIO(-5, 8) };
    q16_t s6[36];
    const q16_t zero[4] = { 0, 0, 0, 0 };
    const q16_t b[6] = { Q16_ONE, Q16_ONE, Q16_ONE, Q16_ONE, Q16_ONE, Q16_ONE };
    q16_t x[36];
    fix_sat_t sat = { 0 };
    fixture_t *f = *state;
    int i;
    for (i = 0; i < 36; i++) {
        x[i] = 999;
        s6[i] = rng_q16_in(&f->rng, Q16_INT(3));
    }
    for (i = 0; i < 6; i++) {
        s6[i * 6 + 4] = s6[i * 6 + 1];     /* duplicate column */
    }
    assert_int_equal(q16_mat_solve(s2, b, x, 2, 1, &sat), FIX_ESINGULAR);
    assert_int_equal(q16_mat_solve(s3, b, x, 3, 1, &sat), FIX_ESINGULAR);
    assert_int_equal(q16_mat_solve(s6, b, x, 6, 1, &sat), FIX_ESINGULAR);
    assert_int_equal(q16_mat_solve(zero, b, x, 2, 1, &sat), FIX_ESINGULAR);
    assert_int_equal(q16_mat_inv(s3, x, 3, &sat), FIX_ESINGULAR);
    assert_int_equal(q16_mat_inv(s6, x, 6, &sat), FIX_ESINGULAR);
    for (i = 0; i < 36; i++) {
        assert_int_equal(x[i], 999);
    }
    assert_int_equal(sat.count, 0);
}

static void mat_solve_out_of_range_solution_saturates_and_counts(void **state)
{
    /* 1 LSB * x = 1.0 -> x = 65536: clipped to MAX, FIX_ESAT, one event;
     * a small but regular pivot (2^-10) is accepted exactly */
    const q16_t tiny[1] = { 1 };
    const q16_t one[1] = { Q16_ONE };
    const q16_t diag[4] = { Q16_ONE, 0, 0, 64 };
    const q16_t b2[2] = { Q16_INT(3), -Q16_INT(5) };
    q16_t x[2];
    fix_sat_t sat = { 0 };
    (void)state;
    assert_int_equal(q16_mat_solve(tiny, one, x, 1, 1, &sat), FIX_ESAT);
    assert_int_equal(x[0], Q16_MAX);
    assert_int_equal(sat.count, 1);
    assert_int_equal(q16_mat_solve(diag, b2, x, 2, 1, &sat), FIX_OK);
    assert_int_equal(x[0], Q16_INT(3));
    assert_int_equal(x[1], -Q16_INT(5 * 1024));
    assert_int_equal(sat.count, 1);
    assert_int_equal(q16_mat_solve(diag, b2, x, 7, 1, &sat), FIX_EDOMAIN);
}

/* ---------- eigenvalues ---------- */

static void sym2_eig_closed_form_table(void **state)
{
    static const struct { q16_t a, b, c, lo, hi; uint32_t sat; } t[] = {
        { Q16_INT(2), Q16_ONE, Q16_INT(2), Q16_ONE, Q16_INT(3), 0 },
        { Q16_INT(3), 0, -Q16_INT(1), -Q16_INT(1), Q16_INT(3), 0 },
        { 0, 0, 0, 0, 0, 0 },
        { 5, 0, 5, 5, 5, 0 },
        { 0, Q16_ONE, 0, -Q16_ONE, Q16_ONE, 0 },
        { Q16_MAX, 0, Q16_MIN, Q16_MIN, Q16_MAX, 0 },     /* |a - c| = 2^32 - 1 LSB */
        { Q16_MAX, Q16_MAX, Q16_MAX, 0, Q16_MAX, 1 },     /* hi = 2 MAX: clipped */
        { Q16_MIN, Q16_MIN, Q16_MIN, Q16_MIN, 0, 1 },
        { 1, 1, 1, 0, 2, 0 },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof t / sizeof t[0]; i++) {
        fix_sat_t sat = { 0 };
        q16_t lo = 1234, hi = 1234;
        q16_sym2_eig(t[i].a, t[i].b, t[i].c, &lo, &hi, &sat);
        if (lo != t[i].lo || hi != t[i].hi || sat.count != t[i].sat) {
            fail_msg("row %zu: lo %ld hi %ld sat %u", i, (long)lo, (long)hi, sat.count);
        }
    }
}

static void sym2_eig_random_vs_double_closed_form(void **state)
{
    fixture_t *f = *state;
    static const int64_t ranges[] = { 64, Q16_ONE, Q16_INT(100), Q16_INT(8000), Q16_MAX };
    double worst_small = 0.0, worst_big = 0.0;
    size_t k;
    int i;
    for (k = 0; k < sizeof ranges / sizeof ranges[0]; k++) {
        for (i = 0; i < 50000; i++) {
            q16_t a = rng_q16_in(&f->rng, ranges[k]);
            q16_t b = rng_q16_in(&f->rng, ranges[k]);
            q16_t c = rng_q16_in(&f->rng, ranges[k]);
            double m = 0.5 * (qd(a) + qd(c)), rr = hypot(0.5 * (qd(a) - qd(c)), qd(b));
            double lo_d = m - rr, hi_d = m + rr;
            fix_sat_t sat = { 0 };
            q16_t lo, hi;
            double e;
            q16_sym2_eig(a, b, c, &lo, &hi, &sat);
            assert_true(lo <= hi);
            if (lo_d < -32767.0 || hi_d > 32767.0) {
                continue;   /* saturating cases are covered by the table */
            }
            assert_int_equal(sat.count, 0);
            e = fmax(fabs(qd(lo) - lo_d), fabs(qd(hi) - hi_d)) / LSB;
            if (fabs((double)a - (double)c) <= 2147483648.0 && 2.0 * fabs((double)b) <= 2147483648.0) {
                worst_small = fmax(worst_small, e);
            } else {
                worst_big = fmax(worst_big, e);
            }
        }
    }
    print_message("sym2_eig: max error %.4f LSB (|a-c|, 2|b| <= 32768), %.4f LSB beyond\n",
                  worst_small, worst_big);
    assert_true(worst_small <= TOL_SYM2_LSB);
    assert_true(worst_big <= TOL_SYM2_BIG_LSB);
}

static void random_symmetric(rng_t *r, int n, int64_t range, q16_t *a, double *ad)
{
    int i, j;
    for (i = 0; i < n; i++) {
        for (j = i; j < n; j++) {
            a[i * n + j] = a[j * n + i] = rng_q16_in(r, range);
        }
    }
    for (i = 0; i < n * n; i++) {
        ad[i] = qd(a[i]);
    }
}

static void sym_eig_3x3_and_6x6_vs_double_jacobi(void **state)
{
    fixture_t *f = *state;
    static const int sizes[] = { 2, 3, 4, 6 };
    static const int64_t ranges[] = { 100, Q16_ONE, Q16_INT(10), Q16_INT(100), Q16_INT(1000),
                                      Q16_INT(5000) };
    double worst = 0.0;
    size_t s, k;
    for (s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        for (k = 0; k < sizeof ranges / sizeof ranges[0]; k++) {
            int trial;
            for (trial = 0; trial < 200; trial++) {
                int n = sizes[s], i;
                q16_t a[36], eig[6];
                double ad[36], ref[6];
                fix_sat_t sat = { 0 };
                random_symmetric(&f->rng, n, ranges[k], a, ad);
                ref_sym_eig(ad, ref, n);
                assert_int_equal(q16_sym_eig(a, eig, n, &sat), FIX_OK);
                assert_int_equal(sat.count, 0);
                for (i = 0; i < n; i++) {
                    double e = fabs(qd(eig[i]) - ref[i]) / LSB;
                    if (i > 0) {
                        assert_true(eig[i - 1] <= eig[i]);
                    }
                    if (e > worst) {
                        worst = e;
                    }
                }
            }
        }
    }
    print_message("sym_eig: max error %.4f LSB (n <= 6, |a_ij| <= 5000)\n", worst);
    assert_true(worst <= TOL_EIG_LSB);
}

static void sym_eig_diagonal_repeated_and_degenerate_inputs(void **state)
{
    const q16_t d3[9] = { Q16_INT(3), 0, 0, 0, -Q16_INT(1), 0, 0, 0, Q16_INT(2) };
    const q16_t ones[9] = { Q16_ONE, Q16_ONE, Q16_ONE, Q16_ONE, Q16_ONE, Q16_ONE,
                            Q16_ONE, Q16_ONE, Q16_ONE };   /* eigenvalues 0, 0, 3 */
    const q16_t zero[4] = { 0, 0, 0, 0 };
    const q16_t one[1] = { -77 };
    q16_t eig[6] = { 5, 5, 5, 5, 5, 5 };
    fix_sat_t sat = { 0 };
    (void)state;
    assert_int_equal(q16_sym_eig(d3, eig, 3, &sat), FIX_OK);
    assert_int_equal(eig[0], -Q16_INT(1));
    assert_int_equal(eig[1], Q16_INT(2));
    assert_int_equal(eig[2], Q16_INT(3));
    assert_int_equal(q16_sym_eig(ones, eig, 3, &sat), FIX_OK);
    assert_int_equal(eig[0], 0);
    assert_int_equal(eig[1], 0);
    assert_int_equal(eig[2], Q16_INT(3));
    assert_int_equal(q16_sym_eig(zero, eig, 2, &sat), FIX_OK);
    assert_int_equal(eig[0], 0);
    assert_int_equal(eig[1], 0);
    assert_int_equal(q16_sym_eig(one, eig, 1, &sat), FIX_OK);
    assert_int_equal(eig[0], -77);
    assert_int_equal(sat.count, 0);
    eig[0] = 5;
    assert_int_equal(q16_sym_eig(one, eig, 0, &sat), FIX_EDOMAIN);
    assert_int_equal(q16_sym_eig(one, eig, 7, &sat), FIX_EDOMAIN);
    assert_int_equal(eig[0], 5);
}

static void sym_eig_out_of_range_eigenvalue_saturates_and_counts(void **state)
{
    /* [[30000, 30000], [30000, 30000]]: eigenvalues 0 and 60000 */
    const q16_t a[4] = { Q16_INT(30000), Q16_INT(30000), Q16_INT(30000), Q16_INT(30000) };
    q16_t eig[2];
    fix_sat_t sat = { 0 };
    (void)state;
    assert_int_equal(q16_sym_eig(a, eig, 2, &sat), FIX_ESAT);
    assert_int_equal(eig[0], 0);
    assert_int_equal(eig[1], Q16_MAX);
    assert_int_equal(sat.count, 1);
}

static void sym_eig_2x2_agrees_with_closed_form(void **state)
{
    fixture_t *f = *state;
    int i;
    for (i = 0; i < 20000; i++) {
        q16_t a[4], eig[2], lo, hi;
        double ad[4];
        fix_sat_t sat = { 0 };
        random_symmetric(&f->rng, 2, Q16_INT(50), a, ad);
        q16_sym2_eig(a[0], a[1], a[3], &lo, &hi, &sat);
        assert_int_equal(q16_sym_eig(a, eig, 2, &sat), FIX_OK);
        /* both are within ~0.5 LSB of the truth: at most 1 LSB apart */
        assert_true(eig[0] - lo <= 1 && lo - eig[0] <= 1);
        assert_true(eig[1] - hi <= 1 && hi - eig[1] <= 1);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(mat_mul_random_6x6_and_2x3x2_within_half_lsb, setup),
        cmocka_unit_test(mat_mul_identity_exact_and_saturation_counted_per_element),
        cmocka_unit_test(mat_transpose_2x3_exact),
        cmocka_unit_test_setup(mat_solve_random_well_conditioned_within_half_lsb, setup),
        cmocka_unit_test_setup(mat_inv_random_well_conditioned_within_half_lsb_and_may_alias, setup),
        cmocka_unit_test_setup(mat_solve_ill_conditioned_refined_to_rounding, setup),
        cmocka_unit_test_setup(mat_solve_singular_is_esingular_and_x_unaltered, setup),
        cmocka_unit_test(mat_solve_out_of_range_solution_saturates_and_counts),
        cmocka_unit_test(sym2_eig_closed_form_table),
        cmocka_unit_test_setup(sym2_eig_random_vs_double_closed_form, setup),
        cmocka_unit_test_setup(sym_eig_3x3_and_6x6_vs_double_jacobi, setup),
        cmocka_unit_test(sym_eig_diagonal_repeated_and_degenerate_inputs),
        cmocka_unit_test(sym_eig_out_of_range_eigenvalue_saturates_and_counts),
        cmocka_unit_test_setup(sym_eig_2x2_agrees_with_closed_form, setup),
    };
    return cmocka_run_group_tests_name("fixed_mat", tests, NULL, NULL);
}
