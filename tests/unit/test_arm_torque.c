/*
 * test_arm_torque.c - eq. (29) torque law and eq. (39) bound
 * (firmware/arm/arm_torque.c) against double references, and a closed loop:
 * the fixed-point law at 1 kHz (zero-order hold) on a double-precision plant
 * M(theta) theta'' + C(theta, theta') = tau integrated by RK4 at dt = 1e-4 s
 * along a minimum-jerk trajectory from firmware/arm/traj.c.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "arm/arm.h"
#include "arm/traj.h"

#define PI 3.14159265358979323846
/* eq. (29): one rounding (0.5 LSB) + M error (<= 4 LSB, test_arm_kin) x |theta_ddot_d|
 * + C error (<= 1 + 1.2 |v| LSB) + 1 LSB slack. */
#define TOL29_BASE (2.5 * LSB)
#define TOL29_PER_ACC (4.0 * LSB)
#define TOL29_PER_V (1.2 * LSB)
/* eq. (39), relative: J carries <= 1 LSB per entry; the bound ~ det(J)^2 so its
 * relative error grows like |J| LSB / |det J|: 1e-3 for |sin theta3| >= 0.2,
 * 1 % for |sin theta3| >= 0.05. */
#define TOL39_REL_WELL 1e-3
#define TOL39_REL_NEAR_SINGULAR 1e-2

typedef struct {
    double l1, l2, m1, m2, lc1, lc2, i1, i2;
} dparams_t;

typedef struct {
    arm_params_t p;
    arm_gains_t g;
    dparams_t dp;          /* the exact q16 parameters in double */
    fix_sat_t sat;
    uint32_t clamps;
    uint64_t lcg;
} fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    arm_params_default(&f.p);
    arm_gains_default(&f.g);
    f.dp = (dparams_t){d(f.p.l1), d(f.p.l2), d(f.p.m1), d(f.p.m2), d(f.p.lc1), d(f.p.lc2), d(f.p.i1),
                       d(f.p.i2)};
    f.lcg = 12345u;
    *state = &f;
    return 0;
}

static double uni(fixture_t *f, double lo, double hi)   /* deterministic LCG in [lo, hi) */
{
    f->lcg = f->lcg * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * (double)(f->lcg >> 11) / 9007199254740992.0;
}

static void mass_ref(const dparams_t *p, double t3, double m[4])
{
    double c3 = cos(t3);
    m[0] = p->i1 + p->i2 + p->m1 * p->lc1 * p->lc1 +
           p->m2 * (p->l1 * p->l1 + p->lc2 * p->lc2 + 2 * p->l1 * p->lc2 * c3);
    m[1] = m[2] = p->i2 + p->m2 * (p->lc2 * p->lc2 + p->l1 * p->lc2 * c3);
    m[3] = p->i2 + p->m2 * p->lc2 * p->lc2;
}

static void coriolis_ref(const dparams_t *p, double t3, double w1, double w3, double c[2])
{
    double h = p->m2 * p->l1 * p->lc2 * sin(t3);
    c[0] = -h * (2 * w1 * w3 + w3 * w3);
    c[1] = h * w1 * w1;
}

static double clampd(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

/* ---- eq. (29) ---------------------------------------------------------------- */

static void test_eq29_matches_double_reference(void **state)
{
    fixture_t *f = *state;
    double worst = 0;
    for (int n = 0; n < 4000; n++) {
        arm_ref_t r;
        q16_t th[2], wd[2], tau[2];
        double m[4], c[2], ref[2];
        r.theta[0] = q(uni(f, -3, 3));
        r.theta[1] = q(uni(f, -3, 3));
        r.theta_dot[0] = q(uni(f, -3, 3));
        r.theta_dot[1] = q(uni(f, -4, 4));
        r.theta_ddot[0] = q(uni(f, -10, 10));
        r.theta_ddot[1] = q(uni(f, -20, 20));
        th[0] = q(d(r.theta[0]) + uni(f, -0.05, 0.05));
        th[1] = q(d(r.theta[1]) + uni(f, -0.05, 0.05));
        wd[0] = q(d(r.theta_dot[0]) + uni(f, -0.5, 0.5));
        wd[1] = q(d(r.theta_dot[1]) + uni(f, -0.5, 0.5));
        arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
        mass_ref(&f->dp, d(r.theta[1]), m);
        coriolis_ref(&f->dp, d(r.theta[1]), d(r.theta_dot[0]), d(r.theta_dot[1]), c);
        for (int i = 0; i < 2; i++) {
            double raw = d(f->g.kp[i]) * (d(r.theta[i]) - d(th[i])) +
                         d(f->g.kv[i]) * (d(r.theta_dot[i]) - d(wd[i])) +
                         m[2 * i] * d(r.theta_ddot[0]) + m[2 * i + 1] * d(r.theta_ddot[1]) + c[i];
            double v = fabs(d(r.theta_dot[1]) * (2 * d(r.theta_dot[0]) + d(r.theta_dot[1]))) +
                       d(r.theta_dot[0]) * d(r.theta_dot[0]);
            double tol = TOL29_BASE + TOL29_PER_ACC * (fabs(d(r.theta_ddot[0])) + fabs(d(r.theta_ddot[1]))) +
                         TOL29_PER_V * v;
            ref[i] = clampd(raw, d(f->g.tau_max[i]));
            assert_near(d(tau[i]), ref[i], tol);
            assert_true(fabs(d(tau[i])) <= d(f->g.tau_max[i]));
            worst = fmax(worst, fabs(d(tau[i]) - ref[i]) / tol);
        }
    }
    print_message("eq29 worst error %.2f of tolerance, %u clamps in the sweep\n", worst,
                  (unsigned)f->clamps);
    assert_int_equal(f->sat.count, 0);
}

static void test_eq29_zero_error_at_rest_gives_zero_torque(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r = {{q(0.4), q(1.7)}, {0, 0}, {0, 0}};
    q16_t tau[2] = {99, 99};
    arm_torque_eq29(&f->p, &f->g, &r, r.theta, r.theta_dot, tau, &f->clamps, &f->sat);
    assert_int_equal(tau[0], 0);
    assert_int_equal(tau[1], 0);
    assert_int_equal(f->clamps, 0);
}

static void test_eq29_pure_position_error_is_kp_times_error_exactly(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r = {{q(0.4), q(1.7)}, {0, 0}, {0, 0}};
    q16_t th[2] = {r.theta[0] - q(0.01), r.theta[1] + q(0.02)}, wd[2] = {0, 0}, tau[2];
    arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
    /* Kp is an integer in q16: Kp e is exact */
    assert_int_equal(tau[0], 400 * q(0.01));
    assert_int_equal(tau[1], -200 * q(0.02));
}

static void test_eq29_clamps_to_tau_max_and_counts_each_joint(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r = {{q(1.0), q(-1.0)}, {0, 0}, {0, 0}};
    q16_t th[2] = {q(0.0), q(0.0)}, wd[2] = {0, 0}, tau[2];
    /* Kp e = 400 N m and -200 N m: beyond 150 and 50 */
    arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
    assert_int_equal(tau[0], f->g.tau_max[0]);
    assert_int_equal(tau[1], -f->g.tau_max[1]);
    assert_int_equal(f->clamps, 2);
    /* NULL counter accepted */
    arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, NULL, &f->sat);
    assert_int_equal(tau[0], f->g.tau_max[0]);
    /* one LSB inside the limit is not a clamp */
    r.theta[0] = q(0.1);
    r.theta[1] = 0;
    th[0] = r.theta[0] - (f->g.tau_max[0] / 400 - 1);
    arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
    assert_true(tau[0] < f->g.tau_max[0]);
    assert_int_equal(f->clamps, 2);
}

static void test_eq29_saturated_sum_is_still_clamped(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r = {{Q16_MAX, Q16_MIN}, {Q16_MAX, Q16_MIN}, {Q16_MAX, Q16_MAX}};
    q16_t th[2] = {Q16_MIN, Q16_MAX}, wd[2] = {Q16_MIN, Q16_MAX}, tau[2];
    arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
    assert_true(f->sat.count > 0);
    assert_true(tau[0] >= -f->g.tau_max[0] && tau[0] <= f->g.tau_max[0]);
    assert_true(tau[1] >= -f->g.tau_max[1] && tau[1] <= f->g.tau_max[1]);
}

static void test_eq29_nonpositive_tau_max_gives_zero_torque(void **state)
{
    fixture_t *f = *state;
    arm_ref_t r = {{q(0.5), q(0.5)}, {0, 0}, {0, 0}};
    q16_t th[2] = {0, 0}, wd[2] = {0, 0}, tau[2];
    f->g.tau_max[0] = 0;
    f->g.tau_max[1] = -Q16_ONE;
    arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
    assert_int_equal(tau[0], 0);
    assert_int_equal(tau[1], 0);
    assert_int_equal(f->clamps, 2);
}

/* ---- eq. (39) ---------------------------------------------------------------- */

/* sigma_min of J Kp^-1 J^T with the double J at the q16 angles (symmetric 2x2
 * closed form; the matrix is PSD so eigenvalue = singular value). */
static double eq39_ref(const fixture_t *f, q16_t t1q, q16_t t3q)
{
    const dparams_t *p = &f->dp;
    double t1 = d(t1q), t3 = d(t3q);
    double j00 = -p->l1 * sin(t1) - p->l2 * sin(t1 + t3), j01 = -p->l2 * sin(t1 + t3);
    double j10 = p->l1 * cos(t1) + p->l2 * cos(t1 + t3), j11 = p->l2 * cos(t1 + t3);
    double k0 = d(f->g.kp[0]), k1 = d(f->g.kp[1]);
    double a = j00 * j00 / k0 + j01 * j01 / k1, b = j00 * j10 / k0 + j01 * j11 / k1,
           c = j10 * j10 / k0 + j11 * j11 / k1;
    double hi = 0.5 * (a + c) + sqrt(0.25 * (a - c) * (a - c) + b * b);
    return (a * c - b * b) / hi;   /* = lambda_min without cancellation */
}

static void test_eq39_um_per_n_matches_double_over_sweep(void **state)
{
    fixture_t *f = *state;
    double worst_well = 0, worst_near = 0;
    for (double t1 = -3.0; t1 <= 3.0; t1 += 0.7) {
        for (double t3 = -3.1; t3 <= 3.1; t3 += 0.01) {
            q16_t th[2] = {q(t1), q(t3)}, um = -1;
            double s3 = fabs(sin(t3)), ref = eq39_ref(f, th[0], th[1]);
            if (s3 < 0.05) {
                continue;
            }
            assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_OK);
            double rel = fabs(d(um) * 1e-6 - ref) / ref;
            if (s3 >= 0.2) {
                assert_true(rel <= TOL39_REL_WELL);
                worst_well = fmax(worst_well, rel);
            } else {
                assert_true(rel <= TOL39_REL_NEAR_SINGULAR);
                worst_near = fmax(worst_near, rel);
            }
            /* the coarse q16 m/N variant: the same value, one rounding */
            assert_near(d(arm_sigma_min_jkj(&f->p, &f->g, th, &f->sat)), ref, 0.5 * LSB + ref * 1e-3);
        }
    }
    print_message("eq39 worst relative error: %.2e (|s3| >= 0.2), %.2e (0.05 <= |s3| < 0.2)\n",
                  worst_well, worst_near);
    assert_int_equal(f->sat.count, 0);
}

static void test_eq39_default_gains_put_the_wall_region_between_h0_values(void **state)
{
    /* The paper's experiments need 0.0003 < bound < 0.0005 m/N along the wall
     * (0.0003 satisfies eq. (39), 0.0005 violates it). docs/arm.md puts the wall
     * where theta3 spans 95..125 deg; the bound does not depend on theta1. */
    fixture_t *f = *state;
    double lo = 1, hi = 0;
    for (double t3d = 95; t3d <= 125; t3d += 1) {
        q16_t th[2] = {q(-0.4), q(t3d * PI / 180)}, um;
        assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_OK);
        lo = fmin(lo, d(um) * 1e-6);
        hi = fmax(hi, d(um) * 1e-6);
    }
    print_message("eq39 bound over theta3 in [95, 125] deg: %.3e .. %.3e m/N\n", lo, hi);
    assert_true(lo > 3.0e-4);
    assert_true(hi < 5.0e-4);
}

static void test_eq39_vanishes_at_singular_configuration(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), 0}, um = -1;
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_OK);
    /* J entries carry ~1 LSB: the computed det(J Kp^-1 J^T) is a rounding residue */
    assert_true(um >= 0);
    assert_true(d(um) * 1e-6 < 1e-8);
    assert_int_equal(arm_sigma_min_jkj(&f->p, &f->g, th, &f->sat), 0);
}

static void test_eq39_scales_inversely_with_kp(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), q(1.9)}, a, b;
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &a, &f->sat), FIX_OK);
    f->g.kp[0] *= 2;
    f->g.kp[1] *= 2;
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &b, &f->sat), FIX_OK);
    /* internal Q30 m/N resolution (9.3e-10 m/N) is coarser than the um/N LSB */
    assert_near(d(b), 0.5 * d(a), 1e-5 * d(a));
}

static void test_eq39_rejects_nonpositive_kp_and_leaves_output(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), q(1.9)}, um = 777;
    f->g.kp[1] = 0;
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_EDOMAIN);
    assert_int_equal(um, 777);
    assert_int_equal(arm_sigma_min_jkj(&f->p, &f->g, th, &f->sat), 0);
    f->g.kp[1] = -Q16_ONE;
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_EDOMAIN);
    f->g.kp[1] = 1;   /* 1.5e-5 N m/rad: entries ~1e4 m/N, beyond the Q30 range */
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_EDOMAIN);
    assert_int_equal(um, 777);
}

static void test_eq39_saturates_and_counts_beyond_um_range(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), q(1.9)}, um = 0;
    f->g.kp[0] = f->g.kp[1] = Q16_INT(1);   /* bound ~0.1 m/N > 0.0327 */
    assert_int_equal(arm_eq39_sigma_min_um_per_n(&f->p, &f->g, th, &um, &f->sat), FIX_ESAT);
    assert_int_equal(um, Q16_MAX);
    assert_int_equal(f->sat.count, 1);
}

/* ---- closed loop ------------------------------------------------------------- */

typedef struct {
    double th[2], w[2];
} plant_t;

static void plant_deriv(const dparams_t *p, const plant_t *s, const double tau[2], plant_t *ds)
{
    double m[4], c[2], rhs[2], det;
    mass_ref(p, s->th[1], m);
    coriolis_ref(p, s->th[1], s->w[0], s->w[1], c);
    rhs[0] = tau[0] - c[0];
    rhs[1] = tau[1] - c[1];
    det = m[0] * m[3] - m[1] * m[2];
    ds->th[0] = s->w[0];
    ds->th[1] = s->w[1];
    ds->w[0] = (m[3] * rhs[0] - m[1] * rhs[1]) / det;
    ds->w[1] = (-m[2] * rhs[0] + m[0] * rhs[1]) / det;
}

static void plant_rk4(const dparams_t *p, plant_t *s, const double tau[2], double dt)
{
    plant_t k1, k2, k3, k4, t;
    plant_deriv(p, s, tau, &k1);
    for (int i = 0; i < 2; i++) { t.th[i] = s->th[i] + 0.5 * dt * k1.th[i]; t.w[i] = s->w[i] + 0.5 * dt * k1.w[i]; }
    plant_deriv(p, &t, tau, &k2);
    for (int i = 0; i < 2; i++) { t.th[i] = s->th[i] + 0.5 * dt * k2.th[i]; t.w[i] = s->w[i] + 0.5 * dt * k2.w[i]; }
    plant_deriv(p, &t, tau, &k3);
    for (int i = 0; i < 2; i++) { t.th[i] = s->th[i] + dt * k3.th[i]; t.w[i] = s->w[i] + dt * k3.w[i]; }
    plant_deriv(p, &t, tau, &k4);
    for (int i = 0; i < 2; i++) {
        s->th[i] += dt / 6 * (k1.th[i] + 2 * k2.th[i] + 2 * k3.th[i] + k4.th[i]);
        s->w[i] += dt / 6 * (k1.w[i] + 2 * k2.w[i] + 2 * k3.w[i] + k4.w[i]);
    }
}

/* Tracking bound during the motion. With exact feedforward the error is
 * driven by the zero-order hold: the torque lags its continuous value by half
 * a period on average, a disturbance ~ (P/2) M jerk_d, P = 1 ms. Min-jerk
 * segments have |jerk| <= 60 |delta| / T^3 (at the segment ends). The estimate
 * e_i = (P/2) sum_j max|M_ij| max|jerk_j| / Kp_i is computed from the
 * waypoints below (max|M| over theta3: M11 <= 3.01, |M12| <= 0.96,
 * M22 = 0.435 kg m^2); the test asserts the error stays below 2 e_i (the
 * model mismatch between M(theta_d) and M(theta) is second order in e).
 * After the end: the discrete PD converges (spectral radius ~0.99 per ms,
 * tools/arm_numbers.py); 1 s later the error is down to the q16 quantisation
 * floor of the state and torque (a few LSB): bound 5e-5 rad, |theta'| 1e-3 rad/s. */
#define CL_PERIOD_S 1e-3
#define CL_ZOH_MARGIN 2.0
#define CL_FINAL_ERR 5e-5
#define CL_FINAL_RATE 1e-3

static void test_closed_loop_tracks_min_jerk_and_converges(void **state)
{
    fixture_t *f = *state;
    /* the plant uses the nominal (decimal) parameters, not the q16-rounded ones */
    const dparams_t plant_p = {0.50, 0.45, 7.0, 3.5, 0.20, 0.30, 0.37, 0.12};
    const traj_waypoint_t wp[5] = {
        {{q(0.2), q(1.9)}, 0},
        {{q(1.0), q(0.9)}, q(1.0)},
        {{q(-0.2), q(1.6)}, q(1.2)},
        {{q(-0.1), q(2.2)}, q(0.6)},
        {{q(1.1), q(1.2)}, q(0.7)},   /* fast: joint 1 peaks at 14 rad/s^2 */
    };
    const double mmax[4] = {3.01, 0.96, 0.96, 0.435};
    traj_t t;
    plant_t s = {{d(wp[0].theta[0]), d(wp[0].theta[1])}, {0, 0}};
    double track_max[2] = {0, 0}, bound[2] = {0, 0}, jerk[2] = {0, 0};
    double final_err = 0, final_rate = 0, tau_peak[2] = {0, 0};
    int64_t end_us, t_us;
    assert_int_equal(traj_init(&t, wp, 5), FIX_OK);
    for (int k = 1; k < 5; k++) {
        double tk = d(wp[k].duration);
        for (int j = 0; j < 2; j++) {
            jerk[j] = fmax(jerk[j], 60 * fabs(d(wp[k].theta[j]) - d(wp[k - 1].theta[j])) / (tk * tk * tk));
        }
    }
    for (int i = 0; i < 2; i++) {
        bound[i] = CL_ZOH_MARGIN * 0.5 * CL_PERIOD_S * (mmax[2 * i] * jerk[0] + mmax[2 * i + 1] * jerk[1]) /
                   d(f->g.kp[i]);
    }
    end_us = llround(d(t.total) * 1e6);
    for (t_us = 0; t_us < end_us + 1500000; t_us += 1000) {
        arm_ref_t r;
        q16_t th[2] = {q(s.th[0]), q(s.th[1])}, wd[2] = {q(s.w[0]), q(s.w[1])}, tau[2];
        double taud[2];
        traj_eval(&t, t_us, &r, &f->sat);
        arm_torque_eq29(&f->p, &f->g, &r, th, wd, tau, &f->clamps, &f->sat);
        taud[0] = d(tau[0]);
        taud[1] = d(tau[1]);
        tau_peak[0] = fmax(tau_peak[0], fabs(taud[0]));
        tau_peak[1] = fmax(tau_peak[1], fabs(taud[1]));
        {
            double e0 = fabs(d(r.theta[0]) - s.th[0]), e1 = fabs(d(r.theta[1]) - s.th[1]);
            if (t_us <= end_us) {
                track_max[0] = fmax(track_max[0], e0);
                track_max[1] = fmax(track_max[1], e1);
            }
            if (t_us >= end_us + 1000000) {
                final_err = fmax(final_err, fmax(e0, e1));
                final_rate = fmax(final_rate, fmax(fabs(s.w[0]), fabs(s.w[1])));
            }
        }
        for (int k = 0; k < 10; k++) {
            plant_rk4(&plant_p, &s, taud, 1e-4);
        }
    }
    print_message("closed loop: max tracking error %.3e / %.3e rad (bounds %.3e / %.3e), after end+1 s "
                  "%.3e rad, |w| %.2e rad/s, peak tau %.1f / %.1f N m\n", track_max[0], track_max[1],
                  bound[0], bound[1], final_err, final_rate, tau_peak[0], tau_peak[1]);
    assert_true(track_max[0] < bound[0]);
    assert_true(track_max[1] < bound[1]);
    assert_true(final_err < CL_FINAL_ERR);
    assert_true(final_rate < CL_FINAL_RATE);
    assert_int_equal(f->clamps, 0);
    assert_int_equal(f->sat.count, 0);
}

static void test_closed_loop_without_feedforward_tracks_worse(void **state)
{
    /* The same loop with M^ = 0, C^ = 0 (pure PD) must track clearly worse:
     * proves the feedforward terms of eq. (29) are doing the work above. */
    fixture_t *f = *state;
    const dparams_t plant_p = {0.50, 0.45, 7.0, 3.5, 0.20, 0.30, 0.37, 0.12};
    const traj_waypoint_t wp[2] = {{{q(0.2), q(1.9)}, 0}, {{q(1.0), q(0.9)}, q(1.0)}};
    arm_params_t nomodel = f->p;
    traj_t t;
    double worst[2] = {0, 0};
    nomodel.m1 = nomodel.m2 = nomodel.i1 = nomodel.i2 = 0;
    assert_int_equal(traj_init(&t, wp, 2), FIX_OK);
    for (int variant = 0; variant < 2; variant++) {
        plant_t s = {{d(wp[0].theta[0]), d(wp[0].theta[1])}, {0, 0}};
        for (int64_t t_us = 0; t_us <= 1000000; t_us += 1000) {
            arm_ref_t r;
            q16_t th[2] = {q(s.th[0]), q(s.th[1])}, wd[2] = {q(s.w[0]), q(s.w[1])}, tau[2];
            double taud[2];
            traj_eval(&t, t_us, &r, &f->sat);
            arm_torque_eq29(variant ? &nomodel : &f->p, &f->g, &r, th, wd, tau, NULL, &f->sat);
            taud[0] = d(tau[0]);
            taud[1] = d(tau[1]);
            worst[variant] = fmax(worst[variant], fmax(fabs(d(r.theta[0]) - s.th[0]), fabs(d(r.theta[1]) - s.th[1])));
            for (int k = 0; k < 10; k++) {
                plant_rk4(&plant_p, &s, taud, 1e-4);
            }
        }
    }
    print_message("max tracking error: eq. 29 %.3e rad, PD only %.3e rad\n", worst[0], worst[1]);
    assert_true(worst[1] > 10 * worst[0]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_eq29_matches_double_reference, setup),
        cmocka_unit_test_setup(test_eq29_zero_error_at_rest_gives_zero_torque, setup),
        cmocka_unit_test_setup(test_eq29_pure_position_error_is_kp_times_error_exactly, setup),
        cmocka_unit_test_setup(test_eq29_clamps_to_tau_max_and_counts_each_joint, setup),
        cmocka_unit_test_setup(test_eq29_saturated_sum_is_still_clamped, setup),
        cmocka_unit_test_setup(test_eq29_nonpositive_tau_max_gives_zero_torque, setup),
        cmocka_unit_test_setup(test_eq39_um_per_n_matches_double_over_sweep, setup),
        cmocka_unit_test_setup(test_eq39_default_gains_put_the_wall_region_between_h0_values, setup),
        cmocka_unit_test_setup(test_eq39_vanishes_at_singular_configuration, setup),
        cmocka_unit_test_setup(test_eq39_scales_inversely_with_kp, setup),
        cmocka_unit_test_setup(test_eq39_rejects_nonpositive_kp_and_leaves_output, setup),
        cmocka_unit_test_setup(test_eq39_saturates_and_counts_beyond_um_range, setup),
        cmocka_unit_test_setup(test_closed_loop_tracks_min_jerk_and_converges, setup),
        cmocka_unit_test_setup(test_closed_loop_without_feedforward_tracks_worse, setup),
    };
    return cmocka_run_group_tests_name("arm_torque", tests, NULL, NULL);
}
