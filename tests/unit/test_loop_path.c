/*
 * test_loop_path.c - the tick in Cartesian path mode (firmware/loop/loop.c with
 * admittance/compliance and cart_ref): init checks and the eq. (39) bound along
 * the path, CONTACT transitions driven by the sensed force, and a closed loop
 * against a binary64 arm pressing on a unilateral spring-damper wall, whose
 * steady normal force is checked against the static prediction
 *     f = push / (c_nn + H0 + 1/k_wall),   c_nn = n^T J Kp^-1 J^T n
 * (the arm's servo compliance along the wall normal, eq. 37 of Kazerooni et al.).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "loop/loop.h"

#define WALL_X 0.45      /* m: wall plane x = WALL_X, the arm on x < WALL_X, normal (-1, 0) */
#define PATH_Y -0.30     /* m: theta = (-85, 111) deg, the stiff direction of J^-T Kp J^-1 within 4 deg of the normal */

typedef struct {
    loop_config_t cfg;
    loop_t l;
    loop_input_t in;
    loop_output_t out;
    int64_t seq;
} fixture_t;

/* (WALL_X - 0.05, PATH_Y) -> (WALL_X + push, PATH_Y) in 1 s, hold. */
static void make_path(loop_config_t *c, double push, double h0)
{
    loop_config_default(c);
    traj_waypoint_t wp[2];
    memset(wp, 0, sizeof wp);
    wp[0].theta[0] = q(WALL_X - 0.05);
    wp[0].theta[1] = q(PATH_Y);
    wp[0].duration = Q16_ONE;
    wp[1].theta[0] = q(WALL_X + push);
    wp[1].theta[1] = q(PATH_Y);
    wp[1].duration = Q16_ONE;
    assert_int_equal(traj_init(&c->path, wp, 2), FIX_OK);
    c->path_mode = 1;
    c->elbow = 1;
    c->comp.h0_um_per_n = q(h0 * 1e6);
}

/* binary64 IK, elbow up */
static void ik(double x, double y, double th[2])
{
    const double l1 = 0.5, l2 = 0.45;
    const double c3 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2);
    th[1] = acos(c3);
    th[0] = atan2(y, x) - atan2(l2 * sin(th[1]), l1 + l2 * cos(th[1]));
}

static void tick(fixture_t *f, const double th[2], const double w[2], double fx, double fy)
{
    memset(&f->in, 0, sizeof f->in);
    f->in.present = 1;
    f->in.seq = f->seq++;
    f->in.conv_err = FIX_OK;
    for (int i = 0; i < 2; i++) {
        f->in.theta[i] = q(th[i]);
        f->in.theta_dot[i] = q(w[i]);
    }
    f->in.wrench[0] = q(fx);
    f->in.wrench[1] = q(fy);
    loop_step(&f->l, &f->in, &f->out);
}

/* The bound along the path: 3e-4 < inf sigma_min < 5e-4 m/N in the wall region
 * (docs/arm.md: 3.76e-4 .. 4.17e-4 for theta3 in [95, 125] deg), H0 = 3e-4
 * satisfies it, 5e-4 violates it; an unreachable path is refused. */
static void init_computes_the_eq39_bound_along_the_path(void **state)
{
    (void)state;
    static fixture_t f;
    make_path(&f.cfg, 0.004, 0.0003);
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_OK);
    const double b = d(f.l.bound.inf_sigma_min_um) * 1e-6;
    print_message("path bound %.4g m/N at t = %.3f s\n", b, d(f.l.bound.t_inf));
    assert_true(b > 3e-4 && b < 5e-4);
    assert_int_equal(f.l.h0_ok, 1);
    make_path(&f.cfg, 0.004, 0.0005);
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_OK);
    assert_int_equal(f.l.h0_ok, 0);
    /* out of reach */
    make_path(&f.cfg, 0.004, 0.0003);
    f.cfg.path.wp[1].theta[0] = q(0.9);
    f.cfg.path.wp[1].theta[1] = q(0.5);
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_EDOMAIN);
    /* compensator period must be the tick's */
    make_path(&f.cfg, 0.004, 0.0003);
    f.cfg.comp.period_us = 500;
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_EDOMAIN);
    make_path(&f.cfg, 0.004, 0.0003);
    f.cfg.elbow = 0;
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_EDOMAIN);
}

/* Modes follow the force: TRACKING, CONTACT above 2 N, back to TRACKING below
 * 0.5 N, AT_GOAL after the path with a small error, CONTACT again on force. */
static void contact_mode_follows_the_sensed_force(void **state)
{
    (void)state;
    static fixture_t f;
    make_path(&f.cfg, 0.004, 0.0003);
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_OK);
    double th[2];
    const double w0[2] = { 0, 0 };
    ik(WALL_X - 0.05, PATH_Y, th);
    tick(&f, th, w0, 0.0, 0.0);
    assert_int_equal(f.out.mode, LOOP_MODE_TRACKING);
    tick(&f, th, w0, -1.9, 0.0);
    assert_int_equal(f.out.mode, LOOP_MODE_TRACKING);
    tick(&f, th, w0, -2.5, 0.0);                  /* the wall pushes the arm along +n = -x */
    assert_int_equal(f.out.mode, LOOP_MODE_CONTACT);
    tick(&f, th, w0, -1.0, 0.0);
    assert_int_equal(f.out.mode, LOOP_MODE_CONTACT);
    tick(&f, th, w0, -0.4, 0.0);
    assert_int_equal(f.out.mode, LOOP_MODE_TRACKING);
    assert_int_equal(f.l.comp.entries, 1);
    assert_int_equal(f.l.comp.exits, 1);
    /* a tangential force alone is not contact */
    tick(&f, th, w0, 0.0, 30.0);
    assert_int_equal(f.out.mode, LOOP_MODE_TRACKING);
    /* follow the reference to the end of the path */
    for (int k = 0; k < 2100; k++) {
        double r[2];
        ik(d(f.l.x_cmd[0]), d(f.l.x_cmd[1]), r);
        tick(&f, r, w0, 0.0, 0.0);
    }
    assert_int_equal(f.out.mode, LOOP_MODE_AT_GOAL);
    ik(d(f.l.x_cmd[0]), d(f.l.x_cmd[1]), th);
    tick(&f, th, w0, -5.0, 0.0);
    assert_int_equal(f.out.mode, LOOP_MODE_CONTACT);
    assert_int_equal(f.l.stop_reason, LOOP_STOP_NONE);
}

/* ---- closed loop on a wall --------------------------------------------------- */

typedef struct { double th[2], w[2]; } plant_t;

static void fk(const double th[2], double p[2])
{
    p[0] = 0.5 * cos(th[0]) + 0.45 * cos(th[0] + th[1]);
    p[1] = 0.5 * sin(th[0]) + 0.45 * sin(th[0] + th[1]);
}

static void jac(const double th[2], double j[4])
{
    const double s1 = sin(th[0]), c1 = cos(th[0]), s13 = sin(th[0] + th[1]), c13 = cos(th[0] + th[1]);
    j[0] = -0.5 * s1 - 0.45 * s13;
    j[1] = -0.45 * s13;
    j[2] = 0.5 * c1 + 0.45 * c13;
    j[3] = 0.45 * c13;
}

/* wall force on the arm (N, x) for the end point at p moving at v */
static double wall_fx(const double p[2], const double v[2], double k, double c)
{
    const double pen = p[0] - WALL_X;
    if (pen <= 0) {
        return 0.0;
    }
    const double f = k * pen + c * v[0];
    return f > 0 ? -f : 0.0;
}

/* dynamics of docs/arm.md with tau + J^T f_wall */
static void deriv(const plant_t *s, const double tau[2], double k, double c, plant_t *ds)
{
    const double m1 = 7.0, m2 = 3.5, l1 = 0.5, lc1 = 0.2, lc2 = 0.3, i1 = 0.37, i2 = 0.12;
    const double c3 = cos(s->th[1]), s3 = sin(s->th[1]);
    const double m11 = i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c3);
    const double m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c3), m22 = i2 + m2 * lc2 * lc2;
    const double h = m2 * l1 * lc2 * s3;
    double j[4], p[2], v[2];
    jac(s->th, j);
    fk(s->th, p);
    v[0] = j[0] * s->w[0] + j[1] * s->w[1];
    v[1] = j[2] * s->w[0] + j[3] * s->w[1];
    const double fx = wall_fx(p, v, k, c);
    const double r0 = tau[0] + h * (2 * s->w[0] * s->w[1] + s->w[1] * s->w[1]) + j[0] * fx;
    const double r1 = tau[1] - h * s->w[0] * s->w[0] + j[1] * fx;
    const double det = m11 * m22 - m12 * m12;
    ds->th[0] = s->w[0];
    ds->th[1] = s->w[1];
    ds->w[0] = (m22 * r0 - m12 * r1) / det;
    ds->w[1] = (-m12 * r0 + m11 * r1) / det;
}

/* Runs 3 s at 1 kHz (the torque of state n acts during period n, 20 sub-steps
 * of RK4); returns mean and peak-to-peak of the wall force over the last 0.5 s
 * and the servo compliance c_nn at the final pose. */
static void run_wall(double h0, double kw, double cw, double push, double *mean, double *pp,
                     double *cnn, int *mode)
{
    static fixture_t f;
    memset(&f, 0, sizeof f);
    make_path(&f.cfg, push, h0);
    assert_int_equal(loop_init(&f.l, &f.cfg, NULL), FIX_OK);
    plant_t s;
    ik(WALL_X - 0.05, PATH_Y, s.th);
    s.w[0] = s.w[1] = 0;
    double fmin = 1e9, fmax = -1e9, sum = 0;
    int n = 0;
    for (int k = 0; k < 3000; k++) {
        double j[4], p[2], v[2];
        jac(s.th, j);
        fk(s.th, p);
        v[0] = j[0] * s.w[0] + j[1] * s.w[1];
        v[1] = j[2] * s.w[0] + j[3] * s.w[1];
        const double fx = wall_fx(p, v, kw, cw);
        tick(&f, s.th, s.w, fx, 0.0);
        const double tau[2] = { d(f.out.tau[0]), d(f.out.tau[1]) };
        for (int sub = 0; sub < 20; sub++) {
            plant_t k1, k2, k3, k4, t;
            const double dt = 5e-5;
            deriv(&s, tau, kw, cw, &k1);
            for (int i = 0; i < 2; i++) { t.th[i] = s.th[i] + 0.5 * dt * k1.th[i]; t.w[i] = s.w[i] + 0.5 * dt * k1.w[i]; }
            deriv(&t, tau, kw, cw, &k2);
            for (int i = 0; i < 2; i++) { t.th[i] = s.th[i] + 0.5 * dt * k2.th[i]; t.w[i] = s.w[i] + 0.5 * dt * k2.w[i]; }
            deriv(&t, tau, kw, cw, &k3);
            for (int i = 0; i < 2; i++) { t.th[i] = s.th[i] + dt * k3.th[i]; t.w[i] = s.w[i] + dt * k3.w[i]; }
            deriv(&t, tau, kw, cw, &k4);
            for (int i = 0; i < 2; i++) {
                s.th[i] += dt / 6 * (k1.th[i] + 2 * k2.th[i] + 2 * k3.th[i] + k4.th[i]);
                s.w[i] += dt / 6 * (k1.w[i] + 2 * k2.w[i] + 2 * k3.w[i] + k4.w[i]);
            }
        }
        if (k >= 2500) {
            fmin = fmin < -fx ? fmin : -fx;
            fmax = fmax > -fx ? fmax : -fx;
            sum += -fx;
            n++;
        }
    }
    double j[4];
    jac(s.th, j);
    /* n = (-1, 0): c_nn = sum_i J[0][i]^2 / Kp_i */
    *cnn = j[0] * j[0] / 400.0 + j[1] * j[1] / 200.0;
    *mean = sum / n;
    *pp = fmax - fmin;
    *mode = (int)f.out.mode;
}

/* H0 = 3e-4 (satisfies eq. 39), wall 2e5 N/m: steady contact, force within 3 %
 * of push / (c_nn + H0 + 1/k) and peak-to-peak below 1 % of it. H0 = 0 gives
 * the larger force push / (c_nn + 1/k): the compensator makes the arm softer. */
static void closed_loop_wall_force_matches_the_static_prediction(void **state)
{
    (void)state;
    const double push = 0.004, kw = 2e5, cw = 200;
    double mean, pp, cnn;
    int mode;
    run_wall(0.0003, kw, cw, push, &mean, &pp, &cnn, &mode);
    const double want = push / (cnn + 0.0003 + 1 / kw);
    print_message("H0 3e-4: mean %.3f N (static %.3f N), p-p %.4f N, c_nn %.4g m/N\n", mean, want, pp, cnn);
    assert_near(mean, want, 0.03 * want);
    assert_true(pp < 0.01 * want);
    assert_int_equal(mode, LOOP_MODE_CONTACT);
    double mean0, pp0, cnn0;
    run_wall(0.0, kw, cw, push, &mean0, &pp0, &cnn0, &mode);
    const double want0 = push / (cnn0 + 1 / kw);
    print_message("H0 0: mean %.3f N (static %.3f N), p-p %.4f N\n", mean0, want0, pp0);
    assert_near(mean0, want0, 0.03 * want0);
    assert_true(mean0 > 1.5 * mean);
}

/* H0 = 0.0015 (5x the bound's order) on the same wall: the contact force
 * oscillates (peak-to-peak above half its mean) - the paper's second
 * experiment, in this idealised loop. */
static void closed_loop_large_h0_oscillates(void **state)
{
    (void)state;
    double mean, pp, cnn;
    int mode;
    run_wall(0.0015, 2e5, 200, 0.004, &mean, &pp, &cnn, &mode);
    print_message("H0 1.5e-3: mean %.3f N, p-p %.3f N\n", mean, pp);
    assert_true(pp > 0.5 * mean);
    assert_true(mean > 1.0);                        /* it is still pushing on the wall ... */
    assert_int_not_equal(mode, LOOP_MODE_SAFE_STOP);  /* ... and has not stopped */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(init_computes_the_eq39_bound_along_the_path),
        cmocka_unit_test(contact_mode_follows_the_sensed_force),
        cmocka_unit_test(closed_loop_wall_force_matches_the_static_prediction),
        cmocka_unit_test(closed_loop_large_h0_oscillates),
    };
    return cmocka_run_group_tests_name("loop_path", tests, NULL, NULL);
}
