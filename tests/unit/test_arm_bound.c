/*
 * test_arm_bound.c - eq. (39) along a path (firmware/arm/arm_bound.c):
 * sigma_max(J Kp^-1 J^T) against a double reference, sigma_max >= sigma_min,
 * and arm_bound_along_path against a double computation of the same samples
 * (double minimum-jerk, double IK, closed-form eigenvalues).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "arm/arm_bound.h"

/* sigma_max, relative: J carries <= 2 LSB per entry (arm.c) on entries of
 * ~0.1..1 m/rad, so the eigenvalue (~|J|^2 / Kp, no cancellation, also at
 * singular J) is off by ~2 * 2 LSB / |J| relative: <= 2e-4. */
#define TOLMAX_REL 2e-4
/* sigma_min as in test_arm_torque.c (|sin theta3| >= 0.2 on the paths below). */
#define TOLMIN_REL 1e-3
/* Path positions: traj_eval <= 1 LSB; the double reference evaluates the
 * quintic at the same microsecond, so 1.5 LSB. Angles: IK of a point that is
 * off by <= 1.5 LSB, conditioned by 1/|det J| (~5 for these paths): 12 LSB. */
#define TOLPOS (1.5 * LSB)
#define TOLANG (12.0 * LSB)
/* One LSB of the internal Q30 m/N format, in um/N (the um/N q16 output is finer). */
#define Q30_UM (1e6 / 1073741824.0)

typedef struct {
    arm_params_t p;
    arm_gains_t g;
    double l1, l2, k0, k1;
    fix_sat_t sat;
} fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    arm_params_default(&f.p);
    arm_gains_default(&f.g);
    f.l1 = d(f.p.l1);
    f.l2 = d(f.p.l2);
    f.k0 = d(f.g.kp[0]);
    f.k1 = d(f.g.kp[1]);
    *state = &f;
    return 0;
}

/* Both eigenvalues of J Kp^-1 J^T at (t1, t3), double J; lo without cancellation. */
static void eig_ref(const fixture_t *f, double t1, double t3, double *lo, double *hi)
{
    double j00 = -f->l1 * sin(t1) - f->l2 * sin(t1 + t3), j01 = -f->l2 * sin(t1 + t3);
    double j10 = f->l1 * cos(t1) + f->l2 * cos(t1 + t3), j11 = f->l2 * cos(t1 + t3);
    double a = j00 * j00 / f->k0 + j01 * j01 / f->k1, b = j00 * j10 / f->k0 + j01 * j11 / f->k1,
           c = j10 * j10 / f->k0 + j11 * j11 / f->k1;
    *hi = 0.5 * (a + c) + sqrt(0.25 * (a - c) * (a - c) + b * b);
    *lo = (a * c - b * b) / *hi;
}

/* Double IK (same conventions as arm_ik): theta3 sign = elbow. */
static void ik_ref(const fixture_t *f, double x, double y, int elbow, double *t1, double *t3)
{
    double c3 = (x * x + y * y - f->l1 * f->l1 - f->l2 * f->l2) / (2 * f->l1 * f->l2);
    c3 = c3 > 1 ? 1 : (c3 < -1 ? -1 : c3);
    *t3 = elbow * acos(c3);
    *t1 = atan2(y, x) - atan2(f->l2 * sin(*t3), f->l1 + f->l2 * cos(*t3));
    *t1 = atan2(sin(*t1), cos(*t1));
}

/* ---- sigma_max at one configuration ------------------------------------------ */

static void test_sigma_max_matches_double_incl_singular(void **state)
{
    fixture_t *f = *state;
    static const double special[] = {0.0, 1e-3, -1e-3, 0.01, -0.01, 0.05, 3.14159, -3.14159, 3.13, -3.13};
    double worst = 0, worst_sing = 0;
    for (double t1 = -3.0; t1 <= 3.0; t1 += 0.6) {
        for (int k = 0; k < 629 + 10; k++) {
            double t3 = k < 629 ? -3.14 + 0.01 * k : special[k - 629];
            q16_t th[2] = {q(t1), q(t3)}, um = -1;
            double lo, hi;
            eig_ref(f, d(th[0]), d(th[1]), &lo, &hi);
            assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_OK);
            double rel = fabs(d(um) * 1e-6 - hi) / hi;
            if (!(rel <= TOLMAX_REL)) {
                fail_msg("theta = (%.4f, %.4f): sigma_max %.9e vs %.9e (rel %.2e)", t1, t3, d(um) * 1e-6, hi, rel);
            }
            worst = fmax(worst, rel);
            if (fabs(sin(t3)) < 0.05) {
                worst_sing = fmax(worst_sing, rel);
            }
        }
    }
    print_message("sigma_max worst relative error %.2e (%.2e where |sin theta3| < 0.05)\n", worst, worst_sing);
    assert_int_equal(f->sat.count, 0);
}

static void test_sigma_max_at_least_sigma_min_and_trace(void **state)
{
    /* sigma_max >= sigma_min everywhere; their sum is trace(A) = sum_k |J_col k|^2 / Kp_k
     * = (l1^2 + l2^2 + 2 l1 l2 c3) / Kp1 + l2^2 / Kp3 (independent of the eigen-solver). */
    fixture_t *f = *state;
    double worst = 0;
    for (double t1 = -2.5; t1 <= 2.5; t1 += 1.25) {
        for (double t3 = -3.14; t3 <= 3.14; t3 += 0.005) {
            q16_t th[2] = {q(t1), q(t3)}, mn, mx;
            assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &mn, &f->sat), FIX_OK);
            assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &mx, &f->sat), FIX_OK);
            assert_true(mx >= mn);
            assert_true(mn >= 0);
            double c3 = cos(d(th[1]));
            double tr = (f->l1 * f->l1 + f->l2 * f->l2 + 2 * f->l1 * f->l2 * c3) / f->k0 + f->l2 * f->l2 / f->k1;
            double rel = fabs((d(mn) + d(mx)) * 1e-6 - tr) / tr;
            assert_true(rel <= TOLMAX_REL);
            worst = fmax(worst, rel);
        }
    }
    /* at the singularity sigma_min vanishes and sigma_max is the whole trace */
    q16_t th0[2] = {q(0.7), 0}, mn, mx;
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th0, &mn, &f->sat), FIX_OK);
    assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th0, &mx, &f->sat), FIX_OK);
    assert_true(d(mn) * 1e-6 < 1e-8);
    assert_near(d(mx) * 1e-6, (0.95 * 0.95) / f->k0 + f->l2 * f->l2 / f->k1, 1e-7);
    print_message("sigma_min + sigma_max vs trace: worst relative error %.2e\n", worst);
}

static void test_sigma_max_scales_inversely_with_kp_and_refuses_bad_kp(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), q(1.9)}, a, b, keep = 4321;
    assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &a, &f->sat), FIX_OK);
    f->g.kp[0] *= 2;
    f->g.kp[1] *= 2;
    assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &b, &f->sat), FIX_OK);
    /* rounding of the Q30 entries (0.5 LSB each, 2 terms) on both sides */
    assert_near(d(b), d(a) / 2, 2.0 * Q30_UM);
    f->g.kp[1] = 0;
    assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &keep, &f->sat), FIX_EDOMAIN);
    assert_int_equal(keep, 4321);
    f->g.kp[1] = -Q16_ONE;
    assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &keep, &f->sat), FIX_EDOMAIN);
    assert_int_equal(keep, 4321);
    assert_int_equal(f->sat.count, 0);
}

static void test_sigma_max_saturates_and_counts_beyond_um_range(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), q(1.9)}, um = 0;
    f->g.kp[0] = f->g.kp[1] = Q16_INT(2);   /* sigma_max ~0.3 m/N > 0.0327, entries < 1 m/N */
    assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_ESAT);
    assert_int_equal(um, Q16_MAX);
    assert_int_equal(f->sat.count, 1);
}

/* ---- along a path ------------------------------------------------------------ */

/* Cartesian path through n waypoints {x, y, T} (T of the first ignored). */
static void make_path(traj_t *t, const double (*w)[3], int n)
{
    traj_waypoint_t wp[TRAJ_MAX_WAYPOINTS];
    for (int i = 0; i < n; i++) {
        wp[i].theta[0] = q(w[i][0]);
        wp[i].theta[1] = q(w[i][1]);
        wp[i].duration = i == 0 ? 0 : q(w[i][2]);
    }
    assert_int_equal(traj_init(t, wp, n), FIX_OK);
}

/* The double reference of one sample at time t_s (s): minimum-jerk position
 * between the q16 waypoints, double IK, both eigenvalues. */
typedef struct {
    double x, y, t1, t3, lo, hi;
} dsample_t;

static dsample_t ref_at(const fixture_t *f, const traj_t *t, double t_s, int elbow)
{
    dsample_t s;
    double start = 0;
    int k = 1;
    for (; k < t->n; k++) {
        double seg_end = start + d(t->wp[k].duration);
        if (t_s < seg_end || k == t->n - 1) {
            break;
        }
        start = seg_end;
    }
    if (t->n == 1) {
        s.x = d(t->wp[0].theta[0]);
        s.y = d(t->wp[0].theta[1]);
    } else {
        double T = d(t->wp[k].duration), u = (t_s - start) / T;
        u = u < 0 ? 0 : (u > 1 ? 1 : u);
        double sv = u * u * u * (10 - 15 * u + 6 * u * u);
        s.x = d(t->wp[k - 1].theta[0]) + (d(t->wp[k].theta[0]) - d(t->wp[k - 1].theta[0])) * sv;
        s.y = d(t->wp[k - 1].theta[1]) + (d(t->wp[k].theta[1]) - d(t->wp[k - 1].theta[1])) * sv;
    }
    ik_ref(f, s.x, s.y, elbow, &s.t1, &s.t3);
    eig_ref(f, s.t1, s.t3, &s.lo, &s.hi);
    return s;
}

#define NS 201
static const double k_wall[2][3] = {{0.45, 0.10, 0}, {0.45, 0.35, 2.0}};

static void test_wall_path_bound_matches_double(void **state)
{
    /* The wall path of the paper's experiments: x = 0.45 m, y from 0.10 to
     * 0.35 m in 2 s, elbow +1, Kp = 400, 200. theta3 runs 122 -> 106 deg, so
     * sigma_min rises from 3.94e-4 to a peak of 4.17e-4 (theta3 ~ 111 deg) and
     * falls to 4.12e-4: the infimum is at the start, 3.94e-4 m/N. */
    fixture_t *f = *state;
    static arm_bound_sample_t out[NS];
    traj_t t;
    arm_bound_path_t r;
    make_path(&t, k_wall, 2);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, out, &r, &f->sat), FIX_OK);
    assert_int_equal(r.n, NS);
    double inf = 1, sup = 0, t_inf = -1, wmin = 0, wmax = 0;
    for (int i = 0; i < NS; i++) {
        double ts = (double)llround(i * 2000000.0 / (NS - 1)) * 1e-6;   /* the us grid */
        dsample_t s = ref_at(f, &t, ts, 1);
        assert_near(d(out[i].t), ts, 0.5 * LSB);
        assert_near(d(out[i].xy[0]), s.x, TOLPOS);
        assert_near(d(out[i].xy[1]), s.y, TOLPOS);
        assert_near(d(out[i].theta[0]), s.t1, TOLANG);
        assert_near(d(out[i].theta[1]), s.t3, TOLANG);
        double emin = fabs(d(out[i].sigma_min_um) * 1e-6 - s.lo) / s.lo;
        double emax = fabs(d(out[i].sigma_max_um) * 1e-6 - s.hi) / s.hi;
        assert_true(emin <= TOLMIN_REL);
        assert_true(emax <= TOLMAX_REL);
        wmin = fmax(wmin, emin);
        wmax = fmax(wmax, emax);
        if (s.lo < inf) {
            inf = s.lo;
            t_inf = ts;
        }
        sup = fmax(sup, s.hi);
    }
    /* the continuous infimum (dense double sampling) is the same: it sits at an end */
    double dense = 1;
    for (int i = 0; i <= 20000; i++) {
        dense = fmin(dense, ref_at(f, &t, 2.0 * i / 20000, 1).lo);
    }
    print_message("wall path: inf sigma_min %.6e m/N (double %.6e, continuous %.6e) at t = %.4f s; "
                  "sup sigma_max %.6e (double %.6e); worst rel err min %.1e, max %.1e\n",
                  d(r.inf_sigma_min_um) * 1e-6, inf, dense, d(r.t_inf), d(r.sup_sigma_max_um) * 1e-6, sup, wmin,
                  wmax);
    assert_true(inf > 3.9e-4 && inf < 4.0e-4);   /* 3.94e-4 m/N: H0 = 0.0003 satisfies, 0.0005 violates */
    assert_near(dense, inf, 1e-12);
    assert_near(d(r.inf_sigma_min_um) * 1e-6, inf, inf * TOLMIN_REL);
    assert_near(d(r.sup_sigma_max_um) * 1e-6, sup, sup * TOLMAX_REL);
    /* t_inf: the minimum-jerk start is flat (the point moves 4e-5 m in the first
     * 0.05 s), so the fixed-point argmin is any sample whose true value is within
     * the rounding of the infimum; here the double argmin is t = 0 */
    assert_near(t_inf, 0.0, 1e-12);
    assert_true(ref_at(f, &t, d(r.t_inf), 1).lo <= inf * (1 + 2 * TOLMIN_REL));
    /* res is the min / max over out, first attaining sample */
    int first = -1;
    for (int i = 0; i < NS; i++) {
        assert_true(out[i].sigma_min_um >= r.inf_sigma_min_um);
        assert_true(out[i].sigma_max_um <= r.sup_sigma_max_um);
        if (first < 0 && out[i].sigma_min_um == r.inf_sigma_min_um) {
            first = i;
        }
    }
    assert_int_equal(out[first].t, r.t_inf);
    assert_int_equal(f->sat.count, 0);
}

static void test_interior_infimum_and_its_time(void **state)
{
    /* x = 0.30, y from -0.30 to 0.30: |p| is smallest (theta3 largest, ~144 deg)
     * in the middle, so the bound is attained at t = T/2 = 1.5 s. */
    fixture_t *f = *state;
    static const double w[2][3] = {{0.30, -0.30, 0}, {0.30, 0.30, 3.0}};
    static arm_bound_sample_t out[NS];
    traj_t t;
    arm_bound_path_t r;
    make_path(&t, w, 2);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, out, &r, &f->sat), FIX_OK);
    dsample_t mid = ref_at(f, &t, 1.5, 1);
    print_message("x = 0.30 path: inf sigma_min %.6e m/N at t = %.4f s (double %.6e at 1.5 s)\n",
                  d(r.inf_sigma_min_um) * 1e-6, d(r.t_inf), mid.lo);
    assert_near(d(r.inf_sigma_min_um) * 1e-6, mid.lo, mid.lo * TOLMIN_REL);
    /* the minimum is flat at the middle: a neighbouring sample may round lower */
    assert_near(d(r.t_inf), 1.5, 0.03);
    assert_true(ref_at(f, &t, d(r.t_inf), 1).lo <= mid.lo * (1 + 2 * TOLMIN_REL));
}

static void test_null_out_gives_the_same_result(void **state)
{
    fixture_t *f = *state;
    static arm_bound_sample_t out[NS];
    traj_t t;
    arm_bound_path_t a, b;
    make_path(&t, k_wall, 2);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, out, &a, &f->sat), FIX_OK);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, NULL, &b, &f->sat), FIX_OK);
    assert_memory_equal(&a, &b, sizeof a);
}

static void test_samples_are_the_per_configuration_functions(void **state)
{
    /* each sample's sigma values are bit-identical to the public functions at its angles */
    fixture_t *f = *state;
    static arm_bound_sample_t out[37];
    traj_t t;
    arm_bound_path_t r;
    static const double w[3][3] = {{0.45, 0.10, 0}, {0.45, 0.35, 2.0}, {0.30, 0.40, 0.7}};
    make_path(&t, w, 3);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, 37, out, &r, &f->sat), FIX_OK);
    for (int i = 0; i < 37; i++) {
        q16_t mn, mx;
        assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, out[i].theta, &mn, &f->sat), FIX_OK);
        assert_int_equal(arm_eq39_sigma_max_um_per_n(&f->p, &f->g, out[i].theta, &mx, &f->sat), FIX_OK);
        assert_int_equal(out[i].sigma_min_um, mn);
        assert_int_equal(out[i].sigma_max_um, mx);
    }
    /* both ends are the waypoints, exactly */
    assert_int_equal(out[0].t, 0);
    assert_int_equal(out[36].t, t.total);
    assert_int_equal(out[0].xy[0], t.wp[0].theta[0]);
    assert_int_equal(out[0].xy[1], t.wp[0].theta[1]);
    assert_int_equal(out[36].xy[0], t.wp[2].theta[0]);
    assert_int_equal(out[36].xy[1], t.wp[2].theta[1]);
}

static void test_elbow_down_gives_the_same_bound(void **state)
{
    /* the eigenvalues depend on theta3 only through cos theta3 and sin^2: the
     * mirrored elbow has the same bound (up to IK rounding) */
    fixture_t *f = *state;
    traj_t t;
    arm_bound_path_t up, down;
    make_path(&t, k_wall, 2);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, NULL, &up, &f->sat), FIX_OK);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, -1, NS, NULL, &down, &f->sat), FIX_OK);
    assert_near(d(down.inf_sigma_min_um), d(up.inf_sigma_min_um), d(up.inf_sigma_min_um) * TOLMIN_REL);
    assert_near(d(down.sup_sigma_max_um), d(up.sup_sigma_max_um), d(up.sup_sigma_max_um) * TOLMAX_REL);
}

static void test_single_waypoint_path_is_one_point(void **state)
{
    fixture_t *f = *state;
    static const double w[1][3] = {{0.45, 0.20, 0}};
    arm_bound_sample_t out[4];
    traj_t t;
    arm_bound_path_t r;
    make_path(&t, w, 1);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, 4, out, &r, &f->sat), FIX_OK);
    for (int i = 0; i < 4; i++) {
        assert_int_equal(out[i].t, 0);
        assert_int_equal(out[i].sigma_min_um, r.inf_sigma_min_um);
    }
    assert_int_equal(r.t_inf, 0);
    assert_int_equal(r.n, 4);
}

static void test_out_of_reach_path_refused_res_unaltered(void **state)
{
    fixture_t *f = *state;
    /* the second half of the segment is beyond l1 + l2 = 0.95 m */
    static const double far[2][3] = {{0.45, 0.10, 0}, {1.20, 0.10, 1.0}};
    /* endpoints reachable, the chord passes through the inner hole |p| < 0.05 m */
    static const double hole[2][3] = {{-0.20, 0.01, 0}, {0.20, 0.01, 1.0}};
    traj_t t;
    arm_bound_path_t r, keep;
    static arm_bound_sample_t out[NS];
    memset(&keep, 0x5a, sizeof keep);
    r = keep;
    make_path(&t, far, 2);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, out, &r, &f->sat), FIX_EDOMAIN);
    assert_memory_equal(&r, &keep, sizeof r);
    make_path(&t, hole, 2);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, NS, out, &r, &f->sat), FIX_EDOMAIN);
    assert_memory_equal(&r, &keep, sizeof r);
    /* ... but 2 samples (the reachable ends only) do not see the hole */
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, 2, out, &r, &f->sat), FIX_OK);
}

static void test_bad_arguments_refused_res_unaltered(void **state)
{
    fixture_t *f = *state;
    traj_t t;
    arm_bound_path_t r, keep;
    arm_bound_sample_t out[4];
    memset(&keep, 0x5a, sizeof keep);
    r = keep;
    make_path(&t, k_wall, 2);
    for (int n = -1; n < 2; n++) {
        assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, n, out, &r, &f->sat), FIX_EDOMAIN);
        assert_int_equal(arm_bound_sample_us(&t, n, 0), -1);
    }
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 0, 4, out, &r, &f->sat), FIX_EDOMAIN);   /* elbow */
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, 4, out, NULL, &f->sat), FIX_EDOMAIN);
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, NULL, 1, 4, out, &r, &f->sat), FIX_EDOMAIN);
    f->g.kp[0] = 0;   /* the sigma functions refuse */
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, 4, out, &r, &f->sat), FIX_EDOMAIN);
    assert_memory_equal(&r, &keep, sizeof r);
    assert_int_equal(arm_bound_sample_us(&t, 4, 4), -1);
    assert_int_equal(arm_bound_sample_us(&t, 4, -1), -1);
}

static void test_sample_instants_uniform_and_overflow_free(void **state)
{
    (void)state;
    traj_t t;
    traj_waypoint_t wp[2] = {{{q(0.45), q(0.1)}, 0}, {{q(0.45), q(0.35)}, q(2.0)}};
    assert_int_equal(traj_init(&t, wp, 2), FIX_OK);
    assert_int_equal(arm_bound_sample_us(&t, 201, 0), 0);
    assert_int_equal(arm_bound_sample_us(&t, 201, 100), 1000000);
    assert_int_equal(arm_bound_sample_us(&t, 201, 200), 2000000);
    assert_int_equal(arm_bound_sample_us(&t, 3, 1), 1000000);
    /* huge n and the longest q16 duration: exact rounding of i T / (n - 1), no overflow */
    t.total = Q16_MAX;
    int64_t T = llround(d(Q16_MAX) * 1e6);
    assert_int_equal(arm_bound_sample_us(&t, INT32_MAX, INT32_MAX - 1), T);
    assert_int_equal(arm_bound_sample_us(&t, INT32_MAX, (INT32_MAX - 1) / 2), (T + 1) / 2);
    int64_t i = 123456789;
    double exact = (double)T * (double)i / (double)(INT32_MAX - 1);
    assert_true(fabs((double)arm_bound_sample_us(&t, INT32_MAX, (int)i) - exact) <= 0.5 + 1e-3);
}

static void test_clipped_sigma_reported_as_esat(void **state)
{
    fixture_t *f = *state;
    traj_t t;
    arm_bound_path_t r;
    make_path(&t, k_wall, 2);
    f->g.kp[0] = f->g.kp[1] = Q16_INT(10);   /* sigma_max ~0.05 m/N > 0.0327 */
    assert_int_equal(arm_bound_along_path(&f->p, &f->g, &t, 1, 11, NULL, &r, &f->sat), FIX_ESAT);
    assert_int_equal(r.sup_sigma_max_um, Q16_MAX);
    assert_true(r.inf_sigma_min_um < Q16_MAX);
    assert_true(f->sat.count > 0);
    assert_int_equal(r.n, 11);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_sigma_max_matches_double_incl_singular, setup),
        cmocka_unit_test_setup(test_sigma_max_at_least_sigma_min_and_trace, setup),
        cmocka_unit_test_setup(test_sigma_max_scales_inversely_with_kp_and_refuses_bad_kp, setup),
        cmocka_unit_test_setup(test_sigma_max_saturates_and_counts_beyond_um_range, setup),
        cmocka_unit_test_setup(test_wall_path_bound_matches_double, setup),
        cmocka_unit_test_setup(test_interior_infimum_and_its_time, setup),
        cmocka_unit_test_setup(test_null_out_gives_the_same_result, setup),
        cmocka_unit_test_setup(test_samples_are_the_per_configuration_functions, setup),
        cmocka_unit_test_setup(test_elbow_down_gives_the_same_bound, setup),
        cmocka_unit_test_setup(test_single_waypoint_path_is_one_point, setup),
        cmocka_unit_test_setup(test_out_of_reach_path_refused_res_unaltered, setup),
        cmocka_unit_test_setup(test_bad_arguments_refused_res_unaltered, setup),
        cmocka_unit_test_setup(test_sample_instants_uniform_and_overflow_free, setup),
        cmocka_unit_test_setup(test_clipped_sigma_reported_as_esat, setup),
    };
    return cmocka_run_group_tests_name("arm_bound", tests, NULL, NULL);
}
