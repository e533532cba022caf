/*
 * test_arm_kin.c - arm kinematics and rigid-body model (firmware/arm/arm.c)
 * against double references computed here from the formulas of
 * docs/interfaces.md, evaluated at the exact q16 inputs.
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

#define PI 3.14159265358979323846
/* Tolerances, in q16 LSB (2^-16), derived in the comments of arm.c:
 * sin/cos <= 0.53 LSB each, one rounding per smac2/smul. */
#define TOL_FK (2.0 * LSB)        /* m: l1 c1 + l2 c13, one rounding + trig errors x (l1 + l2) */
#define TOL_JAC (2.0 * LSB)       /* m/rad, vs central differences of the double FK (h = 1e-5, truncation ~1e-11) */
#define TOL_DET (1.5 * LSB)       /* m^2: two roundings + trig error x l1 l2 */
#define TOL_IK_XY (3.0 * LSB)     /* m: FK(IK(p)) - p, atan2 <= 0.53 LSB + q16 rounding of both angles */
#define TOL_IK_TH (2.0 * LSB)     /* rad: IK(FK(theta)) - theta, plus |J^-1|_F x 0.71 LSB for the
                                   * q16 rounding of the end point fed to IK */
#define TOL_M (4.0 * LSB)         /* kg m^2 */
#define FD_H 1e-5

typedef struct {
    arm_params_t p;
    double l1, l2, m1, m2, lc1, lc2, i1, i2;   /* the same parameters, as the exact q16 values */
    fix_sat_t sat;
} fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    arm_params_default(&f.p);
    f.l1 = d(f.p.l1); f.l2 = d(f.p.l2); f.m1 = d(f.p.m1); f.m2 = d(f.p.m2);
    f.lc1 = d(f.p.lc1); f.lc2 = d(f.p.lc2); f.i1 = d(f.p.i1); f.i2 = d(f.p.i2);
    *state = &f;
    return 0;
}

static void fk_ref(const fixture_t *f, double t1, double t3, double xy[2])
{
    xy[0] = f->l1 * cos(t1) + f->l2 * cos(t1 + t3);
    xy[1] = f->l1 * sin(t1) + f->l2 * sin(t1 + t3);
}

static void mass_ref(const fixture_t *f, double t3, double m[4])
{
    double c3 = cos(t3);
    m[0] = f->i1 + f->i2 + f->m1 * f->lc1 * f->lc1 +
           f->m2 * (f->l1 * f->l1 + f->lc2 * f->lc2 + 2 * f->l1 * f->lc2 * c3);
    m[1] = m[2] = f->i2 + f->m2 * (f->lc2 * f->lc2 + f->l1 * f->lc2 * c3);
    m[3] = f->i2 + f->m2 * f->lc2 * f->lc2;
}

static void test_defaults_match_interfaces_table(void **state)
{
    const fixture_t *f = *state;
    arm_gains_t g;
    arm_gains_default(&g);
    assert_near(f->l1, 0.50, 0.5 * LSB);
    assert_near(f->l2, 0.45, 0.5 * LSB);
    assert_near(f->m1, 7.0, 0.5 * LSB);
    assert_near(f->lc1, 0.20, 0.5 * LSB);
    assert_near(f->i1, 0.37, 0.5 * LSB);
    assert_near(f->m2, 3.5, 0.5 * LSB);
    assert_near(f->lc2, 0.30, 0.5 * LSB);
    assert_near(f->i2, 0.12, 0.5 * LSB);
    /* Kp is 400/200, not the first draft's 800/400: docs/arm.md "Gains". */
    assert_int_equal(g.kp[0], Q16_INT(400));
    assert_int_equal(g.kp[1], Q16_INT(200));
    assert_int_equal(g.kv[0], Q16_INT(40));
    assert_int_equal(g.kv[1], Q16_INT(15));
    assert_int_equal(g.tau_max[0], Q16_INT(150));
    assert_int_equal(g.tau_max[1], Q16_INT(50));
}

static void test_fk_matches_double_over_sweep(void **state)
{
    fixture_t *f = *state;
    double worst = 0;
    for (double t1 = -3.5; t1 <= 3.5; t1 += 0.173) {
        for (double t3 = -3.3; t3 <= 3.3; t3 += 0.191) {
            q16_t th[2] = {q(t1), q(t3)}, xy[2];
            double r[2];
            arm_fk(&f->p, th, xy, &f->sat);
            fk_ref(f, d(th[0]), d(th[1]), r);
            assert_near(d(xy[0]), r[0], TOL_FK);
            assert_near(d(xy[1]), r[1], TOL_FK);
            worst = fmax(worst, fmax(fabs(d(xy[0]) - r[0]), fabs(d(xy[1]) - r[1])));
        }
    }
    print_message("fk worst error %.2f LSB\n", worst / LSB);
    assert_int_equal(f->sat.count, 0);
}

static void test_fk_zero_angles_is_full_reach_on_x(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {0, 0}, xy[2];
    arm_fk(&f->p, th, xy, &f->sat);
    assert_int_equal(xy[0], f->p.l1 + f->p.l2);
    assert_int_equal(xy[1], 0);
}

static void test_jacobian_matches_central_differences(void **state)
{
    fixture_t *f = *state;
    double worst = 0;
    for (double t1 = -3.1; t1 <= 3.1; t1 += 0.37) {
        for (double t3 = -3.1; t3 <= 3.1; t3 += 0.29) {
            q16_t th[2] = {q(t1), q(t3)}, j[4];
            double a = d(th[0]), b = d(th[1]), p1[2], m1[2], p3[2], m3[2], ref[4];
            arm_jacobian(&f->p, th, j, &f->sat);
            fk_ref(f, a + FD_H, b, p1);
            fk_ref(f, a - FD_H, b, m1);
            fk_ref(f, a, b + FD_H, p3);
            fk_ref(f, a, b - FD_H, m3);
            ref[0] = (p1[0] - m1[0]) / (2 * FD_H);
            ref[1] = (p3[0] - m3[0]) / (2 * FD_H);
            ref[2] = (p1[1] - m1[1]) / (2 * FD_H);
            ref[3] = (p3[1] - m3[1]) / (2 * FD_H);
            for (int k = 0; k < 4; k++) {
                assert_near(d(j[k]), ref[k], TOL_JAC);
                worst = fmax(worst, fabs(d(j[k]) - ref[k]));
            }
        }
    }
    print_message("jacobian worst error vs central differences %.2f LSB\n", worst / LSB);
    assert_int_equal(f->sat.count, 0);
}

static void test_det_matches_l1_l2_sin_theta3(void **state)
{
    fixture_t *f = *state;
    for (double t3 = -3.2; t3 <= 3.2; t3 += 0.05) {
        q16_t th[2] = {q(0.7), q(t3)};
        assert_near(d(arm_jacobian_det(&f->p, th, &f->sat)), f->l1 * f->l2 * sin(d(th[1])), TOL_DET);
    }
}

static void test_det_is_exactly_zero_when_arm_stretched_theta3_zero(void **state)
{
    fixture_t *f = *state;
    for (double t1 = -3.0; t1 <= 3.0; t1 += 0.5) {
        q16_t th[2] = {q(t1), 0}, j[4];
        assert_int_equal(arm_jacobian_det(&f->p, th, &f->sat), 0);
        /* the Jacobian columns are parallel: J00 J11 - J01 J10 ~ 0 within rounding */
        arm_jacobian(&f->p, th, j, &f->sat);
        assert_near(d(j[0]) * d(j[3]) - d(j[1]) * d(j[2]), 0.0, 2.0 * LSB);
    }
}

static void test_ik_round_trip_both_elbows(void **state)
{
    fixture_t *f = *state;
    double worst_xy = 0, worst_th = 0;
    for (double t1 = -3.0; t1 <= 3.0; t1 += 0.23) {
        for (double t3 = 0.1; t3 <= 3.04; t3 += 0.17) {
            for (int sgn = -1; sgn <= 1; sgn += 2) {
                q16_t th[2] = {q(t1), q(sgn * t3)}, xy[2], back[2];
                double r[2], pr[2];
                fk_ref(f, d(th[0]), d(th[1]), r);
                xy[0] = q(r[0]);
                xy[1] = q(r[1]);
                assert_int_equal(arm_ik(&f->p, xy, sgn, back, &f->sat), FIX_OK);
                assert_true(sgn * back[1] >= 0);
                fk_ref(f, d(back[0]), d(back[1]), pr);
                assert_near(pr[0], d(xy[0]), TOL_IK_XY);
                assert_near(pr[1], d(xy[1]), TOL_IK_XY);
                {
                    /* |J^-1|_F = |J|_F / |det J| for a 2x2 */
                    double a = d(th[0]), b = d(th[1]);
                    double j00 = -f->l1 * sin(a) - f->l2 * sin(a + b), j01 = -f->l2 * sin(a + b);
                    double j10 = f->l1 * cos(a) + f->l2 * cos(a + b), j11 = f->l2 * cos(a + b);
                    double jinv = sqrt(j00 * j00 + j01 * j01 + j10 * j10 + j11 * j11) /
                                  fabs(j00 * j11 - j01 * j10);
                    double tol = TOL_IK_TH + jinv * 0.71 * LSB;
                    assert_near(d(back[0]), d(th[0]), tol);
                    assert_near(d(back[1]), d(th[1]), tol);
                    worst_th = fmax(worst_th, fmax(fabs(d(back[0]) - d(th[0])),
                                                   fabs(d(back[1]) - d(th[1]))) / tol);
                }
                worst_xy = fmax(worst_xy, fmax(fabs(pr[0] - d(xy[0])), fabs(pr[1] - d(xy[1]))));
            }
        }
    }
    print_message("ik round trip worst: end point %.2f LSB, angles %.2f of their tolerance\n",
                  worst_xy / LSB, worst_th);
}

static void test_ik_on_reach_boundary_gives_stretched_arm(void **state)
{
    fixture_t *f = *state;
    q16_t xy[2] = {f->p.l1 + f->p.l2, 0}, th[2] = {123, 456};
    assert_int_equal(arm_ik(&f->p, xy, 1, th, &f->sat), FIX_OK);
    assert_int_equal(th[0], 0);
    assert_int_equal(th[1], 0);
    xy[0] = 0;
    xy[1] = -(f->p.l1 + f->p.l2);
    assert_int_equal(arm_ik(&f->p, xy, -1, th, &f->sat), FIX_OK);
    assert_near(d(th[0]), -PI / 2, 1.0 * LSB);
    assert_int_equal(th[1], 0);
}

static void test_ik_out_of_reach_is_edomain_and_theta_unaltered(void **state)
{
    fixture_t *f = *state;
    const q16_t reach = f->p.l1 + f->p.l2, inner = f->p.l1 - f->p.l2;
    q16_t th[2] = {111, 222};
    q16_t far1[2] = {reach + 1, 0};                 /* one LSB beyond full reach */
    q16_t far2[2] = {q(0.7), q(0.7)};               /* |p| = 0.99 > 0.95 */
    q16_t near1[2] = {0, inner - 1};                /* one LSB inside the inner hole */
    q16_t origin[2] = {0, 0};
    q16_t huge[2] = {Q16_MAX, Q16_MIN};
    assert_int_equal(arm_ik(&f->p, far1, 1, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(arm_ik(&f->p, far2, 1, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(arm_ik(&f->p, near1, -1, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(arm_ik(&f->p, origin, 1, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(arm_ik(&f->p, huge, 1, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(th[0], 111);
    assert_int_equal(th[1], 222);
    /* the inner boundary itself is reachable: folded arm, theta3 = pi */
    near1[1] = inner;
    assert_int_equal(arm_ik(&f->p, near1, 1, th, &f->sat), FIX_OK);
    assert_near(d(th[1]), PI, 1.0 * LSB);
}

static void test_ik_rejects_bad_elbow_sign_and_links(void **state)
{
    fixture_t *f = *state;
    q16_t xy[2] = {q(0.5), q(0.4)}, th[2] = {7, 8};
    arm_params_t bad = f->p;
    assert_int_equal(arm_ik(&f->p, xy, 0, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(arm_ik(&f->p, xy, 2, th, &f->sat), FIX_EDOMAIN);
    bad.l2 = 0;
    assert_int_equal(arm_ik(&bad, xy, 1, th, &f->sat), FIX_EDOMAIN);
    bad.l2 = Q16_INT(8);   /* l1 + l2 > ARM_IK_MAX_REACH */
    assert_int_equal(arm_ik(&bad, xy, 1, th, &f->sat), FIX_EDOMAIN);
    assert_int_equal(th[0], 7);
    assert_int_equal(th[1], 8);
}

static void test_inertia_symmetric_positive_definite_and_matches_double(void **state)
{
    fixture_t *f = *state;
    double worst = 0;
    for (double t3 = -2 * PI; t3 <= 2 * PI; t3 += 0.013) {
        q16_t th[2] = {q(1.3), q(t3)}, m[4];
        double r[4];
        arm_inertia(&f->p, th, m, &f->sat);
        assert_int_equal(m[1], m[2]);
        assert_true(m[0] > 0 && m[3] > 0);
        /* det in int64 Q32: exact */
        assert_true((int64_t)m[0] * m[3] - (int64_t)m[1] * m[2] > 0);
        mass_ref(f, d(th[1]), r);
        for (int k = 0; k < 4; k++) {
            assert_near(d(m[k]), r[k], TOL_M);
            worst = fmax(worst, fabs(d(m[k]) - r[k]));
        }
    }
    print_message("inertia worst error %.2f LSB\n", worst / LSB);
    assert_int_equal(f->sat.count, 0);
}

static void test_inertia_does_not_depend_on_theta1(void **state)
{
    fixture_t *f = *state;
    q16_t a[2] = {q(-2.0), q(0.9)}, b[2] = {q(2.5), q(0.9)}, ma[4], mb[4];
    arm_inertia(&f->p, a, ma, &f->sat);
    arm_inertia(&f->p, b, mb, &f->sat);
    assert_memory_equal(ma, mb, sizeof ma);
}

static void test_coriolis_matches_double(void **state)
{
    fixture_t *f = *state;
    double worst = 0;
    for (double t3 = -3.2; t3 <= 3.2; t3 += 0.21) {
        for (double w1 = -6; w1 <= 6; w1 += 1.3) {
            for (double w3 = -8; w3 <= 8; w3 += 1.7) {
                q16_t th[2] = {q(0.3), q(t3)}, wd[2] = {q(w1), q(w3)}, c[2];
                double a = d(wd[0]), b = d(wd[1]), h = f->m2 * f->l1 * f->lc2 * sin(d(th[1]));
                double v1 = b * (2 * a + b), v2 = a * a;
                arm_coriolis(&f->p, th, wd, c, &f->sat);
                /* h s3 carries ~1.1 LSB (rounding + sin), times |v|; plus the
                 * roundings of v and of the product: 1 + 1.2 |v| LSB */
                assert_near(d(c[0]), -h * v1, (1.0 + 1.2 * fabs(v1)) * LSB);
                assert_near(d(c[1]), h * v2, (1.0 + 1.2 * fabs(v2)) * LSB);
                worst = fmax(worst, fmax(fabs(d(c[0]) + h * v1) / (1 + fabs(v1)),
                                         fabs(d(c[1]) - h * v2) / (1 + fabs(v2))));
            }
        }
    }
    print_message("coriolis worst error %.2f LSB per (1 + |v|)\n", worst / LSB);
    assert_int_equal(f->sat.count, 0);
}

static void test_coriolis_zero_at_rest_and_when_stretched(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {q(0.3), q(1.1)}, rest[2] = {0, 0}, wd[2] = {q(3), q(-2)}, c[2];
    arm_coriolis(&f->p, th, rest, c, &f->sat);
    assert_int_equal(c[0], 0);
    assert_int_equal(c[1], 0);
    th[1] = 0;
    arm_coriolis(&f->p, th, wd, c, &f->sat);
    assert_int_equal(c[0], 0);
    assert_int_equal(c[1], 0);
}

static void test_coriolis_saturates_and_counts_at_absurd_speed(void **state)
{
    fixture_t *f = *state;
    q16_t th[2] = {0, q(1.5)}, wd[2] = {Q16_INT(30000), Q16_INT(30000)}, c[2];
    arm_coriolis(&f->p, th, wd, c, &f->sat);
    assert_true(f->sat.count > 0);
    /* v1 = w3 (2 w1 + w3) overflows q16: C1 = -(h s3) Q16_MAX, C2 = +(h s3) Q16_MAX */
    assert_true(c[0] < 0);
    assert_true(c[1] > 0);
    assert_int_equal(c[0], -c[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_defaults_match_interfaces_table, setup),
        cmocka_unit_test_setup(test_fk_matches_double_over_sweep, setup),
        cmocka_unit_test_setup(test_fk_zero_angles_is_full_reach_on_x, setup),
        cmocka_unit_test_setup(test_jacobian_matches_central_differences, setup),
        cmocka_unit_test_setup(test_det_matches_l1_l2_sin_theta3, setup),
        cmocka_unit_test_setup(test_det_is_exactly_zero_when_arm_stretched_theta3_zero, setup),
        cmocka_unit_test_setup(test_ik_round_trip_both_elbows, setup),
        cmocka_unit_test_setup(test_ik_on_reach_boundary_gives_stretched_arm, setup),
        cmocka_unit_test_setup(test_ik_out_of_reach_is_edomain_and_theta_unaltered, setup),
        cmocka_unit_test_setup(test_ik_rejects_bad_elbow_sign_and_links, setup),
        cmocka_unit_test_setup(test_inertia_symmetric_positive_definite_and_matches_double, setup),
        cmocka_unit_test_setup(test_inertia_does_not_depend_on_theta1, setup),
        cmocka_unit_test_setup(test_coriolis_matches_double, setup),
        cmocka_unit_test_setup(test_coriolis_zero_at_rest_and_when_stretched, setup),
        cmocka_unit_test_setup(test_coriolis_saturates_and_counts_at_absurd_speed, setup),
    };
    return cmocka_run_group_tests_name("arm_kin", tests, NULL, NULL);
}
