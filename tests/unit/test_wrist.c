/*
 * test_wrist.c - accommodation synthesis (firmware/wrist/wrist.c) against
 * binary64 references and the paper's numbers (Goswami & Peshkin 1999):
 * eq. (18) from the planar geometry, eq. (20) and the Fig. 11 damper values
 * from eq. (19)'s A_t = diag(3, 1, 6) at (0.1, 0.6), exact basis
 * reconstruction (eq. 4), refusal of non-dominant requests with row and
 * deficit, forward/inverse transforms, the Stewart Jacobian.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "wrist/wrist.h"

/* Planar J_leg: sqrt(3)/2 carries 2.4e-6 (0.16 LSB), the unit vectors <= 1.5 LSB,
 * r x l one more rounding: 2 LSB against the exact geometry. */
#define TOL_JAC (2.0 * LSB)
/* A_j of eq. (17) vs binary64 on the exact geometry: J = J_leg J_off rounded (0.5
 * LSB per entry, entries <= 1.5), then the congruence (0.5 LSB + tiny); the J
 * errors of ~2.5 LSB enter through |J| |A_t| |J| with A_t entries up to 6:
 * about 2 * 2.5 LSB * 6 * 1.5 ~ 45 LSB worst case; 64 LSB (1e-3) stated. */
#define TOL_AJ (64.0 * LSB)
/* The paper prints two decimals (and uses 0.867, 0.433): 0.005 + their J rounding. */
#define TOL_PAPER 0.0075

typedef struct {
    wrist_planar_geom_t g;
    q16_t jleg[9];
    fix_sat_t sat;
} fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    wrist_planar_nominal(&f.g);
    const q16_t pose[3] = { 0, 0, 0 };
    assert_int_equal(wrist_jac_planar(&f.g, pose, f.jleg, &f.sat), WRIST_OK);
    *state = &f;
    return 0;
}

/* binary64 reference: J_leg of the exact nominal geometry, J_off, A_j = J At J^T */
static void ref_jleg(double j[9])
{
    const double s = 0.5, q = sqrt(3.0) / 2.0, w = 0.5 * q;
    const double r[9] = { s, q, -w, -s, q, -w, s, q, w };
    memcpy(j, r, sizeof r);
}

static void ref_aj(double tx, double ty, const double at_diag[3], double aj[9])
{
    double jl[9], jo[9] = { 1, 0, ty, 0, 1, -tx, 0, 0, 1 }, jt[9];
    ref_jleg(jl);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) {
            jt[i * 3 + k] = 0;
            for (int c = 0; c < 3; c++)
                jt[i * 3 + k] += jl[i * 3 + c] * jo[c * 3 + k];
        }
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) {
            aj[i * 3 + k] = 0;
            for (int c = 0; c < 3; c++)
                aj[i * 3 + k] += jt[i * 3 + c] * at_diag[c] * jt[k * 3 + c];
        }
}

static void design_planar(const fixture_t *f, double tx, double ty, const double diag[3], wrist_design_t *out,
                          fix_sat_t *sat)
{
    const q16_t t[2] = { q(tx), q(ty) };
    q16_t off[9], at[9] = { 0 };
    assert_int_equal(wrist_jac_task_offset(3, t, off, sat), 0);
    for (int i = 0; i < 3; i++)
        at[i * 3 + i] = q(diag[i]);
    (void)wrist_design(f->jleg, off, at, 3, out, sat);
}

static void planar_jacobian_is_eq18(void **state)
{
    fixture_t *f = *state;
    double r[9];
    ref_jleg(r);
    /* eq. (18) as printed: 0.5, 0.867, 0.433 (sin 60 deg = 0.86603 printed as 0.867) */
    const double paper[9] = { 0.5, 0.867, -0.433, -0.5, 0.867, -0.433, 0.5, 0.867, 0.433 };
    for (int i = 0; i < 9; i++) {
        assert_near(d(f->jleg[i]), r[i], TOL_JAC);
        assert_near(d(f->jleg[i]), paper[i], 0.0011);
    }
    assert_int_equal(f->sat.count, 0);
}

static void planar_jacobian_moves_with_pose(void **state)
{
    fixture_t *f = *state;
    /* pose (0.05, -0.02, 0.1 rad): binary64 geometry, same formulas */
    const double x = 0.05, y = -0.02, th = 0.1;
    const q16_t pose[3] = { q(x), q(y), q(th) };
    q16_t j[9];
    fix_sat_t sat = { 0 };
    assert_int_equal(wrist_jac_planar(&f->g, pose, j, &sat), WRIST_OK);
    for (int i = 0; i < 3; i++) {
        const double px = d(f->g.p[i][0]), py = d(f->g.p[i][1]);
        const double rx = cos(th) * px - sin(th) * py, ry = sin(th) * px + cos(th) * py;
        const double dx = x + rx - d(f->g.b[i][0]), dy = y + ry - d(f->g.b[i][1]);
        const double len = hypot(dx, dy), lx = dx / len, ly = dy / len;
        assert_near(d(j[i * 3 + 0]), lx, 3.0 * LSB);
        assert_near(d(j[i * 3 + 1]), ly, 3.0 * LSB);
        assert_near(d(j[i * 3 + 2]), rx * ly - ry * lx, 4.0 * LSB);
    }
}

static void eq20_joint_accommodation(void **state)
{
    fixture_t *f = *state;
    const double diag[3] = { 3, 1, 6 };
    const double paper[9] = { 1.79, 1.08, 0.65, 1.08, 5.53, -3.18, 0.65, -3.18, 4.01 };
    double r[9];
    ref_aj(0.1, 0.6, diag, r);
    wrist_design_t out;
    fix_sat_t sat = { 0 };
    design_planar(f, 0.1, 0.6, diag, &out, &sat);
    assert_int_equal(out.why.reason, WRIST_OK);
    assert_int_equal(out.dominant, 1);
    assert_int_equal(sat.count, 0);
    for (int i = 0; i < 9; i++) {
        assert_near(d(out.aj[i]), r[i], TOL_AJ);
        assert_near(d(out.aj[i]), paper[i], TOL_PAPER);
    }
    /* symmetric exactly */
    assert_int_equal(out.aj[1], out.aj[3]);
    assert_int_equal(out.aj[2], out.aj[6]);
    assert_int_equal(out.aj[5], out.aj[7]);
}

static void fig11_damper_values(void **state)
{
    fixture_t *f = *state;
    const double diag[3] = { 3, 1, 6 };
    double r[9];
    ref_aj(0.1, 0.6, diag, r);
    wrist_design_t out;
    fix_sat_t sat = { 0 };
    design_planar(f, 0.1, 0.6, diag, &out, &sat);
    assert_int_equal(out.dominant, 1);
    const wrist_dampers_t *dm = &out.dampers;
    /* Fig. 11: a1 0.06, a2 1.27, a3 0.18; a12 cross 2.16, a13 cross 1.30, a23 parallel 6.36 */
    const double own_paper[3] = { 0.06, 1.27, 0.18 };
    for (int i = 0; i < 3; i++) {
        double ref = r[i * 3 + i];
        for (int k = 0; k < 3; k++)
            if (k != i)
                ref -= fabs(r[i * 3 + k]);
        /* a margin sums three A_j errors */
        assert_near(d(dm->own[i]), ref, 3.0 * TOL_AJ);
        assert_near(d(dm->own[i]), own_paper[i], 0.015);
        assert_near(d(out.margins[i]), d(dm->own[i]), 0.0);
    }
    assert_near(d(dm->cross[0][1]), 2.16, 0.015);
    assert_near(d(dm->cross[0][2]), 1.30, 0.015);
    assert_near(d(dm->parallel[1][2]), 6.36, 0.015);
    assert_near(d(dm->cross[0][1]), 2.0 * r[1], 2.0 * TOL_AJ);
    assert_near(d(dm->parallel[1][2]), -2.0 * r[5], 2.0 * TOL_AJ);
    /* the unused arms are exactly zero */
    assert_int_equal(dm->parallel[0][1], 0);
    assert_int_equal(dm->parallel[0][2], 0);
    assert_int_equal(dm->cross[1][2], 0);
    /* and exactly 2 x the basis coefficients (eqs. 11-13 vs 2-3) */
    assert_int_equal(out.alpha[0], dm->own[0]);
    assert_int_equal(out.alpha[3], dm->cross[0][1] / 2);
    assert_int_equal(out.alpha[4], 0);
    assert_int_equal(out.alpha[8], dm->parallel[1][2] / 2);
}

static void random_dominant(rng_t *rg, int n, q16_t *a)
{
    /* off-diagonals in +-2, then diagonals = row sum of |off| + [0, 1) (and some exactly 0) */
    for (int i = 0; i < n; i++)
        for (int k = i + 1; k < n; k++) {
            const uint64_t u = rng_next(rg);
            q16_t v = (q16_t)((int64_t)(u % (4u * 65536u + 1u)) - 2 * 65536);
            if (u % 7 == 0)
                v = 0;
            a[i * n + k] = v;
            a[k * n + i] = v;
        }
    for (int i = 0; i < n; i++) {
        int64_t s = 0;
        for (int k = 0; k < n; k++)
            if (k != i)
                s += a[i * n + k] < 0 ? -(int64_t)a[i * n + k] : a[i * n + k];
        const uint64_t u = rng_next(rg);
        a[i * n + i] = (q16_t)(s + (u % 3 == 0 ? 0 : (int64_t)(u % 65536u)));
    }
}

static void basis_coefficients_reconstruct_exactly(void **state)
{
    (void)state;
    rng_t rg = { 0x9e3779b97f4a7c15ull };
    for (int trial = 0; trial < 600; trial++) {
        const int n = 1 + trial % WRIST_N_MAX;
        q16_t a[36], alpha[36], e[36];
        int64_t sum[36] = { 0 };
        random_dominant(&rg, n, a);
        fix_sat_t sat = { 0 };
        wrist_refusal_t why;
        assert_int_equal(wrist_basis_coeffs(a, n, alpha, &why, &sat), WRIST_OK);
        for (int b = 0; b < n * n; b++) {
            assert_true(alpha[b] >= 0);
            assert_int_equal(wrist_basis_matrix(n, b, e), 0);
            for (int i = 0; i < n * n; i++)
                sum[i] += (int64_t)alpha[b] * e[i] / 65536;   /* e entries are 0, +-1.0 exactly */
        }
        for (int i = 0; i < n * n; i++)
            assert_int_equal(sum[i], a[i]);
        /* each basis matrix is dominant with zero margins (rank 1) */
        for (int b = 0; b < n * n; b++) {
            q16_t m[6];
            assert_int_equal(wrist_basis_matrix(n, b, e), 0);
            assert_int_equal(wrist_dominant(e, n, m, NULL, NULL), 1);
        }
        assert_int_equal(sat.count, 0);
    }
    q16_t e[4];
    assert_int_equal(wrist_basis_matrix(2, 4, e), -1);
    assert_int_equal(wrist_basis_matrix(7, 0, e), -1);
}

static void dampers_round_trip_exactly(void **state)
{
    (void)state;
    rng_t rg = { 0x1234567ull };
    for (int trial = 0; trial < 600; trial++) {
        const int n = 1 + trial % WRIST_N_MAX;
        q16_t a[36], back[36];
        wrist_dampers_t dm;
        random_dominant(&rg, n, a);
        assert_int_equal(wrist_dampers(a, n, &dm, NULL, NULL), WRIST_OK);
        /* every element non-negative, at most one of each pair's arms in use */
        for (int i = 0; i < n; i++) {
            assert_true(dm.own[i] >= 0);
            for (int k = i + 1; k < n; k++) {
                assert_true(dm.parallel[i][k] >= 0 && dm.cross[i][k] >= 0);
                assert_true(dm.parallel[i][k] == 0 || dm.cross[i][k] == 0);
            }
        }
        wrist_dampers_to_matrix(&dm, back, NULL);
        for (int i = 0; i < n * n; i++)
            assert_int_equal(back[i], a[i]);
    }
}

static void dominance_boundary_exact(void **state)
{
    (void)state;
    q16_t a[4] = { Q16_ONE, -Q16_ONE, -Q16_ONE, Q16_ONE };   /* margins exactly 0: dominant */
    q16_t m[2];
    wrist_refusal_t why;
    assert_int_equal(wrist_dominant(a, 2, m, &why, NULL), 1);
    assert_int_equal(m[0], 0);
    assert_int_equal(why.reason, WRIST_OK);
    a[3] = Q16_ONE - 1;   /* row 1 misses by one LSB */
    assert_int_equal(wrist_dominant(a, 2, m, &why, NULL), 0);
    assert_int_equal(why.reason, WRIST_NOT_DOMINANT);
    assert_int_equal(why.row, 1);
    assert_int_equal(why.deficit, 1);
    assert_int_equal(why.rows_failing, 1);
    assert_int_equal(m[1], -1);
    a[3] = Q16_ONE;
    a[2] = -Q16_ONE + 1;   /* asymmetric by one LSB */
    assert_int_equal(wrist_dominant(a, 2, m, &why, NULL), 0);
    assert_int_equal(why.reason, WRIST_ASYMMETRIC);
    assert_int_equal(why.row, 0);
    assert_int_equal(why.col, 1);
    /* extremes: a diagonal Q16_MAX with off-diagonals Q16_MIN+1... margins formed in int64 */
    q16_t b[4] = { Q16_MAX, Q16_MIN, Q16_MIN, Q16_MAX };
    fix_sat_t sat = { 0 };
    assert_int_equal(wrist_dominant(b, 2, m, &why, &sat), 0);
    assert_int_equal(why.deficit, 1);   /* 2^31 - 1 - 2^31 = -1 LSB */
    assert_int_equal(sat.count, 0);
    assert_int_equal(wrist_dominant(b, 0, m, &why, NULL), 0);
    assert_int_equal(why.reason, WRIST_BAD_DIM);
    assert_int_equal(wrist_dominant(b, 7, m, &why, NULL), 0);
}

static void non_dominant_request_refused_sends_nothing(void **state)
{
    fixture_t *f = *state;
    /* (1.0, 0.6) lies outside the Fig. 10 parallelogram for diag(3, 1, 6) */
    const double diag[3] = { 3, 1, 6 };
    double r[9];
    ref_aj(1.0, 0.6, diag, r);
    int worst = -1;
    double worst_m = 0;
    for (int i = 0; i < 3; i++) {
        double m = r[i * 3 + i];
        for (int k = 0; k < 3; k++)
            if (k != i)
                m -= fabs(r[i * 3 + k]);
        if (m < worst_m) {
            worst_m = m;
            worst = i;
        }
    }
    assert_true(worst >= 0);
    wrist_design_t out;
    memset(&out, 0x5a, sizeof out);
    fix_sat_t sat = { 0 };
    design_planar(f, 1.0, 0.6, diag, &out, &sat);
    assert_int_equal(out.why.reason, WRIST_NOT_DOMINANT);
    assert_int_equal(out.dominant, 0);
    assert_int_equal(out.why.row, worst);
    assert_near(d(out.why.deficit), -worst_m, 3.0 * TOL_AJ);
    /* nothing to send: every damper value zero */
    for (int i = 0; i < WRIST_N_MAX; i++) {
        assert_int_equal(out.dampers.own[i], 0);
        for (int k = 0; k < WRIST_N_MAX; k++) {
            assert_int_equal(out.dampers.parallel[i][k], 0);
            assert_int_equal(out.dampers.cross[i][k], 0);
        }
    }
    /* wrist_dampers leaves its output unaltered */
    wrist_dampers_t dm;
    memset(&dm, 0x33, sizeof dm);
    wrist_dampers_t copy = dm;
    wrist_refusal_t why;
    assert_int_equal(wrist_dampers(out.aj, 3, &dm, &why, NULL), WRIST_NOT_DOMINANT);
    assert_memory_equal(&dm, &copy, sizeof dm);
    /* an asymmetric A_t is refused before any transform */
    q16_t at[9] = { q(3), q(0.1), 0, 0, q(1), 0, 0, 0, q(6) };
    assert_int_equal(wrist_design(f->jleg, NULL, at, 3, &out, NULL), WRIST_ASYMMETRIC);
    assert_int_equal(out.why.row, 0);
    assert_int_equal(out.why.col, 1);
}

static void forward_inverse_round_trip_planar(void **state)
{
    fixture_t *f = *state;
    const q16_t t[2] = { q(0.1), q(0.6) };
    q16_t off[9], at[9] = { q(3), q(0.2), q(-0.1), q(0.2), q(1), q(0.05), q(-0.1), q(0.05), q(6) }, aj[9], back[9];
    fix_sat_t sat = { 0 };
    wrist_jac_task_offset(3, t, off, &sat);
    assert_int_equal(wrist_task_to_joint(f->jleg, off, at, 3, aj, &sat), WRIST_OK);
    assert_int_equal(wrist_joint_to_task(f->jleg, off, aj, 3, back, &sat), WRIST_OK);
    /* J^-1 of eq. (18) has entries ~1.2: the round trip loses ~ cond(J) (|A| |J|) LSB */
    for (int i = 0; i < 9; i++)
        assert_near(d(back[i]), d(at[i]), 48.0 * LSB);
    assert_int_equal(sat.count, 0);
}

static void stewart_jacobian_and_round_trip(void **state)
{
    (void)state;
    wrist_stewart_geom_t g;
    wrist_stewart_nominal(&g);
    q16_t j[36];
    fix_sat_t sat = { 0 };
    assert_int_equal(wrist_jac_stewart_geom(&g, j, &sat), WRIST_OK);
    for (int i = 0; i < 6; i++) {
        double l[3], r[3], len = 0;
        for (int c = 0; c < 3; c++) {
            l[c] = d(g.p[i][c]) - d(g.b[i][c]);
            r[c] = d(g.p[i][c]);
            len += l[c] * l[c];
        }
        len = sqrt(len);
        for (int c = 0; c < 3; c++)
            l[c] /= len;
        const double rl[3] = { r[1] * l[2] - r[2] * l[1], r[2] * l[0] - r[0] * l[2], r[0] * l[1] - r[1] * l[0] };
        for (int c = 0; c < 3; c++) {
            assert_near(d(j[i * 6 + c]), l[c], 2.0 * LSB);
            assert_near(d(j[i * 6 + 3 + c]), rl[c], 1.0 * LSB);
        }
        /* nominal geometry: radii 0.06 / 0.04 m, height 0.05 m */
        assert_near(hypot(d(g.b[i][0]), d(g.b[i][1])), 0.06, 2.0 * LSB);
        assert_near(hypot(d(g.p[i][0]), d(g.p[i][1])), 0.04, 2.0 * LSB);
    }
    /* a diagonal A_t (0.5 m/(N s), 20 rad/(N m s)) at an offset centre round-trips */
    const q16_t t[3] = { q(0.0), q(0.0), q(0.03) };
    q16_t off[36], at[36] = { 0 }, aj[36], back[36];
    assert_int_equal(wrist_jac_task_offset(6, t, off, &sat), 0);
    for (int i = 0; i < 6; i++)
        at[i * 6 + i] = i < 3 ? q(0.5) : q(20.0);
    assert_int_equal(wrist_task_to_joint(j, off, at, 6, aj, &sat), WRIST_OK);
    assert_int_equal(wrist_joint_to_task(j, off, aj, 6, back, &sat), WRIST_OK);
    /* The forward transform goes through J^-1 (entries up to ~11, cond(J) ~ 36, the
     * rotational columns 0.02..0.04 m): the q16 A_j rounding (0.5 LSB) comes back
     * amplified by |J^-1|^2 ~ 100: stated tolerance 2.5e-4 of the largest A_t entry
     * (20: 0.005), measured 0.003 (197 LSB). */
    for (int i = 0; i < 36; i++)
        assert_near(d(back[i]), d(at[i]), 2.5e-4 * 20.0);
    assert_int_equal(sat.count, 0);
}

static void task_offset_matrices(void **state)
{
    (void)state;
    const q16_t t3[2] = { q(0.1), q(0.6) };
    q16_t o[36];
    assert_int_equal(wrist_jac_task_offset(3, t3, o, NULL), 0);
    const q16_t e3[9] = { Q16_ONE, 0, q(0.6), 0, Q16_ONE, -q(0.1), 0, 0, Q16_ONE };
    assert_memory_equal(o, e3, sizeof e3);
    const q16_t t6[3] = { q(1), q(2), q(3) };
    assert_int_equal(wrist_jac_task_offset(6, t6, o, NULL), 0);
    /* v_p = v_t + t x w: row 0 of [t]x = (0, -tz, ty) */
    assert_int_equal(o[0 * 6 + 3], 0);
    assert_int_equal(o[0 * 6 + 4], -q(3));
    assert_int_equal(o[0 * 6 + 5], q(2));
    assert_int_equal(o[1 * 6 + 3], q(3));
    assert_int_equal(o[1 * 6 + 5], -q(1));
    assert_int_equal(o[2 * 6 + 3], -q(2));
    assert_int_equal(o[2 * 6 + 4], q(1));
    assert_int_equal(o[5 * 6 + 5], Q16_ONE);
    assert_int_equal(wrist_jac_task_offset(2, t6, o, NULL), -1);
}

static void congruence_saturates_and_reports(void **state)
{
    (void)state;
    q16_t k[4] = { q(100), 0, 0, q(100) }, a[4] = { q(1000), 0, 0, q(-1000) }, out[4];
    fix_sat_t sat = { 0 };
    assert_int_equal(wrist_congruence(k, a, 2, out, &sat), WRIST_RANGE);
    assert_int_equal(out[0], Q16_MAX);
    assert_int_equal(out[3], Q16_MIN);
    assert_int_equal(out[1], 0);
    assert_int_equal(sat.count, 2);
    assert_int_equal(wrist_congruence(k, a, 0, out, &sat), WRIST_BAD_DIM);
    /* exact small case: K = [[1, 2], [0, 1]], A = I -> K K^T = [[5, 2], [2, 1]] */
    q16_t k2[4] = { Q16_ONE, 2 * Q16_ONE, 0, Q16_ONE }, i2[4] = { Q16_ONE, 0, 0, Q16_ONE };
    assert_int_equal(wrist_congruence(k2, i2, 2, out, &sat), WRIST_OK);
    assert_int_equal(out[0], 5 * Q16_ONE);
    assert_int_equal(out[1], 2 * Q16_ONE);
    assert_int_equal(out[2], 2 * Q16_ONE);
    assert_int_equal(out[3], Q16_ONE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(planar_jacobian_is_eq18, setup),
        cmocka_unit_test_setup(planar_jacobian_moves_with_pose, setup),
        cmocka_unit_test_setup(eq20_joint_accommodation, setup),
        cmocka_unit_test_setup(fig11_damper_values, setup),
        cmocka_unit_test(basis_coefficients_reconstruct_exactly),
        cmocka_unit_test(dampers_round_trip_exactly),
        cmocka_unit_test(dominance_boundary_exact),
        cmocka_unit_test_setup(non_dominant_request_refused_sends_nothing, setup),
        cmocka_unit_test_setup(forward_inverse_round_trip_planar, setup),
        cmocka_unit_test(stewart_jacobian_and_round_trip),
        cmocka_unit_test(task_offset_matrices),
        cmocka_unit_test(congruence_saturates_and_reports),
    };
    return cmocka_run_group_tests_name("wrist", tests, NULL, NULL);
}
