/*
 * test_cart_ref.c - admittance/cart_ref.c: Cartesian reference -> joint reference
 * (IK, J^-1 x_dot, J^-1 (x_ddot - Jdot theta_dot)) against a binary64 reference
 * of the same equations, over the reachable workspace away from singularities.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "unit_util.h"

#include "admittance/cart_ref.h"

static double urand(rng_t *r, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(rng_next(r) >> 11) / 9007199254740992.0);
}

/* 20000 random references with |sin theta3| >= 0.2: theta within 3 LSB of the
 * binary64 IK; theta_dot within (1e-4 rad/s + 5e-5 relative) / |sin theta3| and
 * theta_ddot within (2e-3 rad/s^2 + 5e-4 relative) / sin^2 theta3: the q16
 * Jacobian's 1-LSB entries are amplified by the conditioning of J (det = l1 l2
 * sin theta3). */
static void random_references_match_double(void **state)
{
    (void)state;
    arm_params_t p;
    arm_params_default(&p);
    const double l1 = d(p.l1), l2 = d(p.l2);
    rng_t r = { 0xC0FFEEull };
    fix_sat_t sat = {0};
    double worst_th = 0, worst_v = 0, worst_a = 0;
    for (int n = 0; n < 20000; n++) {
        const double t1 = urand(&r, -3.0, 3.0), t3 = urand(&r, 0.2, 2.9);
        if (fabs(sin(t3)) < 0.2) {
            continue;
        }
        const double x = l1 * cos(t1) + l2 * cos(t1 + t3), y = l1 * sin(t1) + l2 * sin(t1 + t3);
        const double vx = urand(&r, -1, 1), vy = urand(&r, -1, 1);
        const double ax = urand(&r, -5, 5), ay = urand(&r, -5, 5);
        const q16_t xq[2] = { q(x), q(y) }, vq[2] = { q(vx), q(vy) }, aq[2] = { q(ax), q(ay) };
        arm_ref_t ref;
        fix_err_t e = cart_ref_to_joint(&p, 1, xq, vq, aq, &ref, &sat);
        assert_int_equal(e, FIX_OK);
        /* double reference from the q16 inputs */
        const double X = d(xq[0]), Y = d(xq[1]);
        const double c3 = (X * X + Y * Y - l1 * l1 - l2 * l2) / (2 * l1 * l2);
        const double th3 = acos(fmax(-1.0, fmin(1.0, c3)));
        const double th1 = atan2(Y, X) - atan2(l2 * sin(th3), l1 + l2 * cos(th3));
        const double dth1 = remainder(d(ref.theta[0]) - th1, 2 * PI_D), dth3 = d(ref.theta[1]) - th3;
        worst_th = fmax(worst_th, fmax(fabs(dth1), fabs(dth3)) / LSB);
        assert_near(dth1, 0.0, 3 * LSB);
        assert_near(dth3, 0.0, 3 * LSB);
        const double s1 = sin(th1), c1 = cos(th1), s13 = sin(th1 + th3), c13 = cos(th1 + th3);
        const double j11 = -l1 * s1 - l2 * s13, j12 = -l2 * s13, j21 = l1 * c1 + l2 * c13, j22 = l2 * c13;
        const double det = j11 * j22 - j12 * j21;
        const double w1 = (j22 * d(vq[0]) - j12 * d(vq[1])) / det;
        const double w3 = (-j21 * d(vq[0]) + j11 * d(vq[1])) / det;
        const double w13 = w1 + w3;
        const double bx = d(aq[0]) + l1 * c1 * w1 * w1 + l2 * c13 * w13 * w13;
        const double by = d(aq[1]) + l1 * s1 * w1 * w1 + l2 * s13 * w13 * w13;
        const double a1 = (j22 * bx - j12 * by) / det, a3 = (-j21 * bx + j11 * by) / det;
        const double ev = fmax(fabs(d(ref.theta_dot[0]) - w1), fabs(d(ref.theta_dot[1]) - w3));
        const double ea = fmax(fabs(d(ref.theta_ddot[0]) - a1), fabs(d(ref.theta_ddot[1]) - a3));
        worst_v = fmax(worst_v, ev);
        worst_a = fmax(worst_a, ea);
        const double s3 = fabs(sin(th3));           /* conditioning of J: det = l1 l2 sin theta3 */
        assert_near(d(ref.theta_dot[0]), w1, (1e-4 + 5e-5 * fabs(w1)) / s3);
        assert_near(d(ref.theta_dot[1]), w3, (1e-4 + 5e-5 * fabs(w3)) / s3);
        assert_near(d(ref.theta_ddot[0]), a1, (2e-3 + 5e-4 * fabs(a1)) / (s3 * s3));
        assert_near(d(ref.theta_ddot[1]), a3, (2e-3 + 5e-4 * fabs(a3)) / (s3 * s3));
    }
    print_message("cart_ref: worst theta %.2f LSB, theta_dot %.3g rad/s, theta_ddot %.3g rad/s^2\n",
                  worst_th, worst_v, worst_a);
}

/* Elbow -1 gives theta3 < 0 with the same end point. */
static void elbow_branch_is_respected(void **state)
{
    (void)state;
    arm_params_t p;
    arm_params_default(&p);
    const q16_t x[2] = { q(0.45), q(0.2) }, z[2] = { 0, 0 };
    arm_ref_t up, dn;
    assert_int_equal(cart_ref_to_joint(&p, 1, x, z, z, &up, NULL), FIX_OK);
    assert_int_equal(cart_ref_to_joint(&p, -1, x, z, z, &dn, NULL), FIX_OK);
    assert_true(up.theta[1] > 0 && dn.theta[1] < 0);
    assert_near(d(up.theta[1]), -d(dn.theta[1]), 2 * LSB);
    assert_int_equal(up.theta_dot[0], 0);
    assert_int_equal(up.theta_ddot[1], 0);
}

/* Out of reach -> FIX_EDOMAIN, near the stretched singularity -> FIX_ESINGULAR;
 * ref unaltered in both. */
static void unreachable_and_singular_are_refused_ref_unaltered(void **state)
{
    (void)state;
    arm_params_t p;
    arm_params_default(&p);
    arm_ref_t ref;
    for (size_t k = 0; k < sizeof ref; k++) {
        ((unsigned char *)&ref)[k] = 0xA5;
    }
    const arm_ref_t keep = ref;
    const q16_t z[2] = { 0, 0 };
    const q16_t far[2] = { q(0.96), 0 };
    assert_int_equal(cart_ref_to_joint(&p, 1, far, z, z, &ref, NULL), FIX_EDOMAIN);
    const q16_t near_straight[2] = { q(0.9495), 0 };   /* theta3 = 0.067 rad: det 0.015, accepted */
    const q16_t straight[2] = { q(0.9499), 0 };         /* theta3 = 0.030 rad: det 0.0067 */
    arm_ref_t ok;
    assert_int_equal(cart_ref_to_joint(&p, 1, near_straight, z, z, &ok, NULL), FIX_OK);
    assert_int_equal(cart_ref_to_joint(&p, 1, straight, z, z, &ref, NULL), FIX_ESINGULAR);
    assert_memory_equal(&ref, &keep, sizeof ref);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_references_match_double),
        cmocka_unit_test(elbow_branch_is_respected),
        cmocka_unit_test(unreachable_and_singular_are_refused_ref_unaltered),
    };
    return cmocka_run_group_tests_name("cart_ref", tests, NULL, NULL);
}
