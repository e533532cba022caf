/*
 * test_accommodation.c - firmware/admittance/accommodation: the PSD test of A,
 * V = V0 + A F against binary64, equation 1 of Connolly & Grupen (1992)
 * against its binary64 form c (f |v|^2 - v (v . f)) (direction within 1e-4
 * rad, magnitude within 1e-3 of the speed, orthogonal to v_psi within 2e-4 of
 * the speed), its singular case, the regulated following's force error
 * F (1 - F_d/|F|) against binary64, the damping along the contact's normal
 * -(n^T M n / T)(n . theta_dot) n against binary64 (and nothing along the face), and the exact-ZOH low-pass against
 * 1 - exp(-kP/T).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "unit_util.h"

#include "admittance/accommodation.h"

static acc_matrix_t mat(double a11, double a12, double a22)
{
    acc_matrix_t m = { { q(a11), q(a12), q(a22) } };
    return m;
}

static void test_psd_check(void **state)
{
    (void)state;
    acc_matrix_t m = mat(0.05, 0.0, 0.05);
    assert_int_equal(acc_check(&m), ACC_OK);
    m = mat(0.0, 0.0, 0.0);                     /* semidefinite: zero is allowed */
    assert_int_equal(acc_check(&m), ACC_OK);
    m = mat(1.0, 1.0, 1.0);                     /* det 0: an eigenvalue 0 */
    assert_int_equal(acc_check(&m), ACC_OK);
    m = mat(1.0, 1.01, 1.0);
    assert_int_equal(acc_check(&m), ACC_NOT_PSD);
    m = mat(-0.1, 0.0, 1.0);
    assert_int_equal(acc_check(&m), ACC_NEGATIVE_DIAGONAL);
    m = mat(101.0, 0.0, 1.0);
    assert_int_equal(acc_check(&m), ACC_TOO_LARGE);
    assert_string_equal(acc_check_name(ACC_NOT_PSD), "not positive semidefinite (A11 A22 < A12^2)");
}

static void test_law_matches_binary64(void **state)
{
    (void)state;
    rng_t r = { 0x9E3779B97F4A7C15ull };
    for (int k = 0; k < 1000; k++) {
        const double a11 = rng_uniform(&r, 0.0, 0.5), a22 = rng_uniform(&r, 0.0, 0.5);
        const double a12 = rng_uniform(&r, -1.0, 1.0) * sqrt(a11 * a22);
        const acc_matrix_t m = mat(a11, a12, a22);
        assert_int_equal(acc_check(&m), ACC_OK);
        const q16_t v0[2] = { q(rng_uniform(&r, -1, 1)), q(rng_uniform(&r, -1, 1)) };
        const q16_t f[2] = { q(rng_uniform(&r, -20, 20)), q(rng_uniform(&r, -20, 20)) };
        q16_t v[2];
        fix_sat_t sat = { 0 };
        acc_law(&m, v0, f, v, &sat);
        const double A[3] = { d(m.a[0]), d(m.a[1]), d(m.a[2]) };
        assert_near(d(v[0]), d(v0[0]) + A[0] * d(f[0]) + A[1] * d(f[1]), 3 * LSB);
        assert_near(d(v[1]), d(v0[1]) + A[1] * d(f[0]) + A[2] * d(f[1]), 3 * LSB);
        assert_int_equal(sat.count, 0);
    }
}

static void test_equipotential_matches_eq1(void **state)
{
    (void)state;
    rng_t r = { 12345 };
    const double speed = 0.5;
    int side = 1;
    for (int k = 0; k < 2000; k++) {
        const double vp[2] = { rng_uniform(&r, -1, 1), rng_uniform(&r, -1, 1) };
        const double f[2] = { rng_uniform(&r, -30, 30), rng_uniform(&r, -30, 30) };
        const q16_t qv[2] = { q(vp[0]), q(vp[1]) }, qf[2] = { q(f[0]), q(f[1]) };
        /* binary64 eq. 1 from the quantised inputs */
        const double v[2] = { d(qv[0]), d(qv[1]) }, ff[2] = { d(qf[0]), d(qf[1]) };
        const double vv = v[0] * v[0] + v[1] * v[1], vf = v[0] * ff[0] + v[1] * ff[1];
        const double e[2] = { ff[0] * vv - v[0] * vf, ff[1] * vv - v[1] * vf };
        const double ne = hypot(e[0], e[1]), nf = hypot(ff[0], ff[1]);
        if (vv < 1e-4 || ne <= 0.06 * nf * vv) {
            continue;                                  /* near-singular: tested below */
        }
        q16_t out[2];
        fix_sat_t sat = { 0 };
        assert_int_equal(acc_equipotential(qv, qf, q(speed), &side, out, &sat), 0);
        const double o[2] = { d(out[0]), d(out[1]) };
        assert_near(hypot(o[0], o[1]), speed, 1e-3);
        /* same direction as eq. 1 */
        const double ang = atan2(o[0] * e[1] - o[1] * e[0], o[0] * e[0] + o[1] * e[1]);
        assert_near(ang, 0.0, 1e-4);
        /* on the equipotential: orthogonal to the streamline */
        assert_near((o[0] * v[0] + o[1] * v[1]) / sqrt(vv), 0.0, 2e-4 * speed);
    }
}

static void test_singular_case_moves_along_the_last_side(void **state)
{
    (void)state;
    const q16_t v[2] = { q(0.5), 0 };
    int side = 1;
    q16_t out[2];
    /* f exactly against the streamline: singular, turned +90 degrees on the default side */
    const q16_t f_against[2] = { q(-10.0), 0 };
    assert_int_equal(acc_equipotential(v, f_against, q(0.5), &side, out, NULL), 1);
    assert_near(d(out[0]), 0.0, 2 * LSB);
    assert_near(d(out[1]), 0.5, 2 * LSB);
    /* a regular case on the other side sets side = -1 ... */
    const q16_t f_down[2] = { q(-10.0), q(-5.0) };
    assert_int_equal(acc_equipotential(v, f_down, q(0.5), &side, out, NULL), 0);
    assert_int_equal(side, -1);
    assert_true(d(out[1]) < -0.49);
    /* ... which the next singular case keeps: never a stall */
    assert_int_equal(acc_equipotential(v, f_against, q(0.5), &side, out, NULL), 1);
    assert_near(d(out[1]), -0.5, 2 * LSB);
    /* within 3 degrees of the streamline is singular too */
    const q16_t f_close[2] = { q(-10.0), q(-10.0 * tan(2.0 * PI_D / 180.0)) };
    assert_int_equal(acc_equipotential(v, f_close, q(0.5), &side, out, NULL), 1);
    /* no force: singular, still moving */
    const q16_t f0[2] = { 0, 0 };
    assert_int_equal(acc_equipotential(v, f0, q(0.5), &side, out, NULL), 1);
    assert_near(hypot(d(out[0]), d(out[1])), 0.5, 2 * LSB);
    /* no streamline: along f; nothing at all: zero */
    const q16_t v0[2] = { 0, 0 };
    assert_int_equal(acc_equipotential(v0, f_down, q(0.5), &side, out, NULL), 0);
    assert_near(d(out[0]), -0.5 * 2 / sqrt(5.0), 1e-4);
    assert_int_equal(acc_equipotential(v0, f0, q(0.5), &side, out, NULL), 1);
    assert_int_equal(out[0], 0);
    assert_int_equal(out[1], 0);
}

/* e = F (1 - F_d / |F|) against binary64 within (2 + |F_i| F_d / |F|^2) LSB per component
 * (|F| is rounded down by up to 1 LSB, which moves e_i by |F_i| F_d / |F|^2 of it; the
 * division's rounding 1 more), over directions and magnitudes on both sides of F_d; F_d = 0 gives F
 * exactly, F = 0 gives 0, and a saturated F does not overflow. */
static void test_force_error_matches_binary64(void **state)
{
    (void)state;
    const double fd = 8.0;
    for (int k = 0; k < 24; k++) {
        const double ang = -3.0 + 0.25 * k, mag[] = { 0.5, 4.0, 7.99, 8.0, 12.0, 150.0 };
        for (size_t j = 0; j < sizeof mag / sizeof mag[0]; j++) {
            const q16_t f[2] = { q(mag[j] * cos(ang)), q(mag[j] * sin(ang)) };
            q16_t e[2];
            acc_force_error(f, q(fd), e);
            const double m = hypot(d(f[0]), d(f[1]));
            for (int i = 0; i < 2; i++) {
                assert_near(d(e[i]), d(f[i]) * (1.0 - fd / m), (2.0 + fabs(d(f[i])) * fd / (m * m)) * LSB);
            }
            /* below the target it presses along -F, above it retreats along F */
            const double dot = d(e[0]) * d(f[0]) + d(e[1]) * d(f[1]);
            assert_true(mag[j] < fd - 0.01 ? dot < 0 : (mag[j] > fd + 0.01 ? dot > 0 : 1));
            acc_force_error(f, 0, e);
            assert_int_equal(e[0], f[0]);
            assert_int_equal(e[1], f[1]);
        }
    }
    const q16_t zero[2] = { 0, 0 }, big[2] = { Q16_MIN, Q16_MAX };
    q16_t e[2];
    acc_force_error(zero, q(fd), e);
    assert_int_equal(e[0], 0);
    assert_int_equal(e[1], 0);
    acc_force_error(big, q(fd), e);
    assert_true(e[0] < 0 && e[1] > 0);
}

/* tau = -(n^T M n / T)(n . theta_dot) n, n = F/|F|, against binary64 within 0.01 N m over
 * force directions and rates (M of a 2R arm at theta3 = 1.5) with |F| above f_full; a rate along
 * the face (n . w = 0) gives no torque; below f_full it is |F| / f_full of that; F = 0, f_full = 0
 * or T = 0 gives 0. */
static void test_normal_damping_matches_binary64(void **state)
{
    (void)state;
    const double md[4] = { 1.95, 0.55, 0.55, 0.45 };
    const q16_t m[4] = { q(md[0]), q(md[1]), q(md[2]), q(md[3]) };
    const int32_t t_us = 20000;
    for (int k = 0; k < 16; k++) {
        const double ang = -3.1 + 0.4 * k, n0 = cos(ang), n1 = sin(ang);
        const q16_t f[2] = { q(12.0 * n0), q(12.0 * n1) };
        const double ws[3][2] = { { 0.3, -0.2 }, { -0.05, 0.4 }, { 0.0, 0.0 } };
        for (int j = 0; j < 3; j++) {
            const q16_t w[2] = { q(ws[j][0]), q(ws[j][1]) };
            q16_t tau[2];
            acc_normal_damping(f, q(2.0), m, w, t_us, tau, NULL);
            const double mn = md[0] * n0 * n0 + 2 * md[1] * n0 * n1 + md[3] * n1 * n1;
            const double vn = n0 * ws[j][0] + n1 * ws[j][1];
            assert_near(d(tau[0]), -(mn / 0.02) * vn * n0, 0.01);
            assert_near(d(tau[1]), -(mn / 0.02) * vn * n1, 0.01);
        }
        /* along the face: w orthogonal to n */
        const q16_t w_face[2] = { q(-0.3 * n1), q(0.3 * n0) };
        q16_t tau[2];
        acc_normal_damping(f, q(2.0), m, w_face, t_us, tau, NULL);
        assert_near(d(tau[0]), 0.0, 0.01);
        assert_near(d(tau[1]), 0.0, 0.01);
        /* below f_full it fades with |F|: |F| = 12 N m against f_full = 48 is a quarter */
        const q16_t w1[2] = { q(0.3), q(-0.2) };
        q16_t full[2], quarter[2];
        acc_normal_damping(f, q(2.0), m, w1, t_us, full, NULL);
        acc_normal_damping(f, q(48.0), m, w1, t_us, quarter, NULL);
        assert_near(d(quarter[0]), 0.25 * d(full[0]), 0.005);
        assert_near(d(quarter[1]), 0.25 * d(full[1]), 0.005);
        acc_normal_damping(f, 0, m, w1, t_us, tau, NULL);
        assert_int_equal(tau[0], 0);
        assert_int_equal(tau[1], 0);
        acc_normal_damping(f, q(2.0), m, w_face, t_us, tau, NULL);
        assert_near(d(tau[0]), 0.0, 0.01);
        assert_near(d(tau[1]), 0.0, 0.01);
    }
    const q16_t zero[2] = { 0, 0 }, f[2] = { q(5.0), 0 }, w[2] = { q(0.2), q(0.1) };
    q16_t tau[2] = { 1, 1 };
    acc_normal_damping(zero, q(2.0), m, w, t_us, tau, NULL);
    assert_int_equal(tau[0], 0);
    assert_int_equal(tau[1], 0);
    tau[0] = tau[1] = 1;
    acc_normal_damping(f, q(2.0), m, w, 0, tau, NULL);
    assert_int_equal(tau[0], 0);
    assert_int_equal(tau[1], 0);
}

static void test_norm_never_overflows(void **state)
{
    (void)state;
    const q16_t big[2] = { Q16_MIN, Q16_MIN };
    assert_int_equal(acc_norm2(big), Q16_MAX);
    const q16_t v[2] = { q(3.0), q(4.0) };
    assert_near(d(acc_norm2(v)), 5.0, LSB);
    const q16_t w[2] = { q(-20000.0), q(10.0) };
    assert_near(d(acc_norm2(w)), hypot(20000.0, 10.0), 4 * LSB);
}

static void test_filter_step_response(void **state)
{
    (void)state;
    acc_filter_t f;
    assert_int_equal(acc_filter_init(&f, 1000, 20000), FIX_OK);
    const q16_t x[2] = { q(10.0), q(-4.0) };
    q16_t out[2];
    for (int k = 1; k <= 200; k++) {
        acc_filter_step(&f, x, out);
        const double want = 1.0 - exp(-(double)k * 0.001 / 0.02);
        assert_near(d(out[0]), 10.0 * want, 2e-4);
        assert_near(d(out[1]), -4.0 * want, 2e-4);
    }
    assert_int_equal(acc_filter_init(&f, 0, 20000), FIX_EDOMAIN);
    assert_int_equal(acc_filter_init(&f, 1000, 0), FIX_EDOMAIN);
    assert_int_equal(acc_filter_init(&f, 1000000, 1000), FIX_EDOMAIN);   /* P/T > 16 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_psd_check),
        cmocka_unit_test(test_law_matches_binary64),
        cmocka_unit_test(test_equipotential_matches_eq1),
        cmocka_unit_test(test_singular_case_moves_along_the_last_side),
        cmocka_unit_test(test_force_error_matches_binary64),
        cmocka_unit_test(test_normal_damping_matches_binary64),
        cmocka_unit_test(test_norm_never_overflows),
        cmocka_unit_test(test_filter_step_response),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
