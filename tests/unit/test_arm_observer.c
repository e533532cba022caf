/*
 * test_arm_observer.c - the generalised-momentum observer (firmware/arm/arm_observer.c)
 * against an independent double-precision reference: the 2R arm's dynamics written out here
 * (M, c of the planar arm, not the firmware's arm.c), integrated by RK4 at 1e-5 s with the
 * motor torque held over each 1 ms period (zero-order hold, as the drives deliver it), the
 * states sampled at 1 kHz and rounded to q16 for the observer. The reference of r is the
 * discrete first-order response the observer must realise:
 *     r_ref,k = (1 - K_O dt) r_ref,k-1 + K_O dt tau_ext,k       (arm_observer.h)
 * Tolerances are stated at each check (the discrete observer's own error: the rectangle rule on
 * the continuous n(theta, theta_dot), O(dt |n_dot|), plus q16 rounding of the inputs).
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
#include "arm/arm_observer.h"

#define DT 1e-3          /* s: the state period */
#define SUB 100          /* RK4 steps per period */

typedef struct {
    double m11c, m22, h;
} dmodel_t;

static dmodel_t dmodel(void)
{
    arm_params_t p;
    arm_params_default(&p);
    const double m2 = d(p.m2), l1 = d(p.l1), lc2 = d(p.lc2), m1 = d(p.m1), lc1 = d(p.lc1);
    dmodel_t m;
    m.h = m2 * l1 * lc2;
    m.m22 = d(p.i2) + m2 * lc2 * lc2;
    m.m11c = d(p.i1) + m.m22 + m1 * lc1 * lc1 + m2 * l1 * l1;
    return m;
}

/* x = [th1, th3, w1, w3]; xdot for the torque tau (motor + external). */
static void deriv(const dmodel_t *m, const double x[4], const double tau[2], double dx[4])
{
    const double c3 = cos(x[1]), s3 = sin(x[1]);
    const double M11 = m->m11c + 2 * m->h * c3, M12 = m->m22 + m->h * c3, M22 = m->m22;
    const double c1 = -m->h * s3 * (2 * x[2] * x[3] + x[3] * x[3]), c2 = m->h * s3 * x[2] * x[2];
    const double b1 = tau[0] - c1, b2 = tau[1] - c2, det = M11 * M22 - M12 * M12;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (M22 * b1 - M12 * b2) / det;
    dx[3] = (-M12 * b1 + M11 * b2) / det;
}

static void rk4(const dmodel_t *m, double x[4], const double tau[2], double h)
{
    double k1[4], k2[4], k3[4], k4[4], y[4];
    deriv(m, x, tau, k1);
    for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k1[i];
    deriv(m, y, tau, k2);
    for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k2[i];
    deriv(m, y, tau, k3);
    for (int i = 0; i < 4; i++) y[i] = x[i] + h * k3[i];
    deriv(m, y, tau, k4);
    for (int i = 0; i < 4; i++) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

typedef struct {
    double worst_free;      /* N m: max |r - r_ref| over the run */
    double worst_after;     /* N m: max |r - tau_ext| from 5 / K_O after the step on */
} result_t;

/* The firmware's model of the default arm (what the observer runs on). */
static void default_model(arm_model_t *mdl)
{
    arm_params_t p;
    arm_params_default(&p);
    arm_model_init(&p, mdl);
}

/* A swinging arm: tau_m a pair of sines, tau_ext a step at t_step (0 = none). */
static result_t run(int32_t gain, double t_step, const double ext[2], double seconds)
{
    const dmodel_t dm = dmodel();
    arm_model_t mdl;
    default_model(&mdl);
    arm_observer_t o;
    assert_int_equal(arm_observer_init(&o, gain, 1000), FIX_OK);
    fix_sat_t sat = {0};
    double x[4] = {-0.8, 1.4, 0.0, 0.0};
    double r_ref[2] = {0, 0};
    result_t res = {0, 0};
    const int n = (int)(seconds / DT);
    double tau_held[2] = {0, 0};
    for (int k = 0; k <= n; k++) {
        const double t = k * DT;
        /* the state at t_k; the torque reported with it is the one held over (t_k-1, t_k] */
        /* tau_ext over the period that ends at t_k: on from the period that begins at t_step */
        const int on = t_step > 0 && t > t_step + 1e-9;
        const double te[2] = {on ? ext[0] : 0.0, on ? ext[1] : 0.0};
        const q16_t th[2] = {q(x[0]), q(x[1])}, w[2] = {q(x[2]), q(x[3])};
        const q16_t tm[2] = {q(tau_held[0]), q(tau_held[1])};
        const q16_t *r = arm_observer_step(&o, &mdl, th, w, tm, 1000, &sat);
        if (k > 0) {
            const double a = gain * DT;
            for (int i = 0; i < 2; i++) {
                r_ref[i] = (1 - a) * r_ref[i] + a * te[i];
                const double err = fabs(d(r[i]) - r_ref[i]);
                res.worst_free = err > res.worst_free ? err : res.worst_free;
                if (t_step > 0 && t >= t_step + 5.0 / gain) {
                    const double e2 = fabs(d(r[i]) - te[i]);
                    res.worst_after = e2 > res.worst_after ? e2 : res.worst_after;
                }
            }
        }
        /* the next period: motor torque held, tau_ext as it will be over it */
        tau_held[0] = 6.0 * sin(2 * PI_D * 0.7 * t) + 2.0;
        tau_held[1] = 2.5 * sin(2 * PI_D * 1.1 * t + 0.5);
        const int on_next = t_step > 0 && t + DT > t_step + 1e-9;
        const double te_next[2] = {on_next ? ext[0] : 0.0, on_next ? ext[1] : 0.0};
        const double tau[2] = {tau_held[0] + te_next[0], tau_held[1] + te_next[1]};
        for (int s = 0; s < SUB; s++) rk4(&dm, x, tau, DT / SUB);
    }
    assert_int_equal(sat.count, 0);
    return res;
}

/* The observer's own error bound in free motion, N m, for gain K_O: what the q16 inputs give
 * (theta_dot rounded to 1.5e-5 rad/s: |M| 1.5e-5 per state, times K_O; 0.057 N m seen at 800,
 * 0.0025 at 50) plus the trapezoid on n (O(dt^2)). */
static double tol_free(int32_t gain) { return 0.004 + 8e-5 * gain; }

/* Free motion at up to ~3 rad/s: r stays at the reference 0 within tol_free. */
static void test_free_motion_residual_is_zero(void **state)
{
    (void)state;
    static const int32_t gains[] = {50, 200, 500, 1000};
    for (size_t g = 0; g < sizeof gains / sizeof gains[0]; g++) {
        const result_t r = run(gains[g], 0.0, (const double[2]){0, 0}, 3.0);
        if (!(r.worst_free < tol_free(gains[g])))
            fail_msg("K_O %d: |r| up to %.4g N m in free motion (allowed %.4g)", (int)gains[g],
                     r.worst_free, tol_free(gains[g]));
    }
}

/* A step of external torque: r follows the discrete first-order reference within tol_free, and
 * from 5 / K_O after the step on it equals tau_ext within tol_free + 1 % (e^-5 = 0.7 %). */
static void test_step_of_external_torque_is_first_order(void **state)
{
    (void)state;
    static const int32_t gains[] = {50, 200, 500, 1000};
    for (size_t g = 0; g < sizeof gains / sizeof gains[0]; g++) {
        const double ext[2] = {4.0, -1.5};
        const result_t r = run(gains[g], 0.5, ext, 1.5);
        if (!(r.worst_free < tol_free(gains[g]) && r.worst_after < tol_free(gains[g]) + 0.01 * 4.0))
            fail_msg("K_O %d: |r - r_ref| %.4g, |r - tau_ext| after 5/K_O %.4g N m", (int)gains[g],
                     r.worst_free, r.worst_after);
    }
}

static void test_gain_limits(void **state)
{
    (void)state;
    arm_observer_t o;
    memset(&o, 0x5a, sizeof o);
    assert_int_equal(arm_observer_init(&o, 0, 1000), FIX_EDOMAIN);
    assert_int_equal(arm_observer_init(&o, 1001, 1000), FIX_EDOMAIN);   /* K_O dt > 1 */
    assert_int_equal(arm_observer_init(&o, 1000, 0), FIX_EDOMAIN);
    assert_int_equal(arm_observer_init(&o, ARM_OBSERVER_GAIN_MAX + 1, 1), FIX_EDOMAIN);
    assert_int_equal(arm_observer_init(&o, 1000, 1000), FIX_OK);
    assert_int_equal(o.have, 0);
    assert_int_equal(o.r[0], 0);
}

/* A gap between two states with K_O dt > 1 (or dt <= 0) restarts the observer: r = 0, counted;
 * the first state after init gives r = 0. */
static void test_gap_restarts(void **state)
{
    (void)state;
    arm_model_t mdl;
    default_model(&mdl);
    arm_observer_t o;
    assert_int_equal(arm_observer_init(&o, 500, 1000), FIX_OK);
    fix_sat_t sat = {0};
    const q16_t th[2] = {q(0.1), q(1.0)}, w[2] = {q(0.5), q(-0.2)}, tm[2] = {q(3.0), q(1.0)};
    const q16_t *r = arm_observer_step(&o, &mdl, th, w, tm, 1000, &sat);
    assert_int_equal(r[0], 0);
    r = arm_observer_step(&o, &mdl, th, w, tm, 1000, &sat);   /* constant p with tau_m: r = -K dt tau */
    assert_near(d(r[0]), -0.5 * 3.0, 0.01);
    r = arm_observer_step(&o, &mdl, th, w, tm, 2001, &sat);   /* K_O dt > 1 */
    assert_int_equal(o.restarts, 1);
    assert_int_equal(r[0], 0);
    assert_int_equal(r[1], 0);
    r = arm_observer_step(&o, &mdl, th, w, tm, 0, &sat);
    assert_int_equal(o.restarts, 2);
}

/* Saturation: an absurd torque saturates r at the q16 range, counted, without wrapping; the
 * integral does not wind up (one normal state later r is back to a finite value). */
static void test_saturation_is_counted(void **state)
{
    (void)state;
    arm_model_t mdl;
    default_model(&mdl);
    arm_observer_t o;
    assert_int_equal(arm_observer_init(&o, 1000, 1000), FIX_OK);
    fix_sat_t sat = {0};
    const q16_t th[2] = {0, q(1.0)}, w[2] = {0, 0};
    const q16_t big[2] = {Q16_MAX, Q16_MIN}, zero[2] = {0, 0};
    (void)arm_observer_step(&o, &mdl, th, w, zero, 1000, &sat);
    for (int k = 0; k < 3; k++)
        (void)arm_observer_step(&o, &mdl, th, w, big, 1000, &sat);
    assert_true(o.r[0] < 0 && o.r[1] > 0);   /* the momentum did not follow the torque */
    assert_true(sat.count > 0);
    const q16_t *r = arm_observer_step(&o, &mdl, th, w, zero, 1000, &sat);
    assert_true(r[0] > Q16_MIN && r[0] <= 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_free_motion_residual_is_zero),
        cmocka_unit_test(test_step_of_external_torque_is_first_order),
        cmocka_unit_test(test_gain_limits),
        cmocka_unit_test(test_gap_restarts),
        cmocka_unit_test(test_saturation_is_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
