/*
 * test_loop_field.c - the tick in field mode (firmware/loop/loop_field.c):
 * against a kinematic plant (the arm is where the previous tick's reference
 * was, or held by a simulated obstacle), the streamline reaches AT_GOAL; a
 * sensed external torque enters CONTACT and the commanded velocity follows
 * the equipotential (orthogonal to v_psi); the force going away leaves it
 * after release_us; persistent contact in one cell learns a cell; the leash
 * keeps the reference within its bound of a blocked arm; a start without a
 * path is NO_PATH and the arm is not moved; the relaxation budget holds in
 * every tick; a non-PSD A is refused with the reason.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "loop/loop.h"

static harmonic_t g_field;

typedef struct {
    loop_config_t cfg;
    loop_t l;
    loop_input_t in;
    loop_output_t out;
    int64_t seq;
} fixture_t;

static fixture_t g_fx;

static void setup_field(fixture_t *fx, double g1, double g3)
{
    memset(fx, 0, sizeof *fx);
    loop_config_default(&fx->cfg);
    fx->cfg.field_mode = 1;
    fx->cfg.field = &g_field;
    /* these tests hand the loop its external torques (ARM_STATE.tau_ext) and check the
     * following logic: ideal sensing, and the reflex only where a test turns it on */
    fx->cfg.contact_sensing = LOOP_SENSING_IDEAL;
    fx->cfg.reflex_on = 0;
    fx->cfg.following_force = 0;   /* the plain law V0 + A F; one test sets F_d */
    fx->cfg.nav.rows = fx->cfg.nav.cols = 32;
    fx->cfg.nav.goal[0][0] = q(g1);
    fx->cfg.nav.goal[0][1] = q(g3);
    fx->cfg.field_start[0] = 0;
    fx->cfg.field_start[1] = q(1.2);
    fx->in.theta[0] = 0;
    fx->in.theta[1] = q(1.2);
}

/* One tick with the state in fx->in (fresh seq), then the kinematic plant:
 * the arm moves to the reference unless held. */
static void tick(fixture_t *fx, int held)
{
    fx->in.present = 1;
    fx->in.seq = fx->seq++;
    fx->in.conv_err = FIX_OK;
    loop_step(&fx->l, &fx->in, &fx->out);
    if (!held) {
        for (int i = 0; i < 2; i++) {
            fx->in.theta_dot[i] = fx->out.ref.theta_dot[i];
            fx->in.theta[i] = fx->out.ref.theta[i];
        }
    } else {
        fx->in.theta_dot[0] = fx->in.theta_dot[1] = 0;
    }
}

static void test_streamline_reaches_the_goal(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    int k;
    for (k = 0; k < 20000 && fx->out.mode != LOOP_MODE_AT_GOAL; k++) {
        tick(fx, 0);
        assert_true(fx->out.mode == LOOP_MODE_TRACKING || fx->out.mode == LOOP_MODE_AT_GOAL);
        assert_true(fx->l.relax_work <= fx->cfg.nav.tick_budget);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_AT_GOAL);
    /* about 1.5 rad at 0.5 rad/s plus the slowing: 3 to 8 s */
    assert_true(k > 3000 && k < 8000);
    assert_near(d(fx->in.theta[0]), 1.5, 0.2);
    assert_near(d(fx->in.theta[1]), 1.0, 0.2);
    /* AT_GOAL holds */
    const q16_t th0 = fx->in.theta[0];
    for (int j = 0; j < 500; j++) {
        tick(fx, 0);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_AT_GOAL);
    assert_near(d(fx->in.theta[0]), d(th0), 1e-3);
    assert_int_equal(fx->l.equipotential_ticks, 0);
}

static void test_contact_follows_the_equipotential_and_releases(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    for (int k = 0; k < 500; k++) {
        tick(fx, 0);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_TRACKING);
    /* an obstacle against the motion, a little off the streamline */
    fx->in.tau_ext[0] = q(-6.0);
    fx->in.tau_ext[1] = q(-2.0);
    for (int k = 0; k < 300; k++) {
        tick(fx, 0);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
    assert_true(fx->l.equipotential_ticks > 200);
    assert_int_equal(fx->l.contacts, 1);
    /* v_phi on the equipotential: orthogonal to v_psi, at the speed */
    const double vp[2] = { d(fx->l.v_psi[0]), d(fx->l.v_psi[1]) };
    const double ve[2] = { d(fx->l.v_phi[0]), d(fx->l.v_phi[1]) };
    assert_near((vp[0] * ve[0] + vp[1] * ve[1]) / hypot(vp[0], vp[1]), 0.0, 1e-3);
    assert_near(hypot(ve[0], ve[1]), 0.5, 1e-3);
    /* and on the side of the force's tangential part: f . v_phi > 0 */
    assert_true(-6.0 * ve[0] - 2.0 * ve[1] > 0);
    /* the force goes away: CONTACT is kept for release_us, then TRACKING */
    fx->in.tau_ext[0] = fx->in.tau_ext[1] = 0;
    int k;
    for (k = 0; k < 2000 && fx->out.mode == LOOP_MODE_CONTACT; k++) {
        tick(fx, 0);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_TRACKING);
    /* filter decay from ~6.3 N m below 1 N m (about 37 ms at T = 20 ms) + 150 ms release */
    assert_true(k > 150 && k < 260);
}

static void test_persistent_contact_learns_and_the_leash_holds(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    fx->cfg.accommodation.a[0] = fx->cfg.accommodation.a[2] = 0;  /* no back-off: pure push */
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    tick(fx, 0);
    /* the arm blocked where it is, a force against +theta1 */
    fx->in.tau_ext[0] = q(-8.0);
    fx->in.tau_ext[1] = q(-0.3);
    for (int k = 0; k < 1000; k++) {
        tick(fx, 1);
        for (int i = 0; i < 2; i++) {
            assert_true(abs(fx->out.ref.theta[i] - fx->in.theta[i]) <= fx->cfg.leash + 1);
        }
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
    assert_true(fx->l.leash_ticks > 0);
    /* 1 s in one cell at learn_us = 0.1 s: learned, each a distinct cell on the -f side */
    assert_true(fx->l.nav.n_learned >= 1);
    const int32_t own = (int32_t)(fx->l.nav.learned[0]);
    q16_t y, x;
    assert_int_equal(hcs_theta_to_cell(&fx->cfg.nav.cs, 32, 32, fx->in.theta, &y, &x), FIX_OK);
    const int32_t col = (x + Q16_HALF) >> 16;
    assert_int_equal(own % 32, col + 1);           /* -f points to +theta1: the next column */
    assert_int_equal(harmonic_get_cell(&g_field, own / 32, own % 32), HARMONIC_OBSTACLE);
    assert_true(fx->l.tick > 0);
}

/* Learning takes the direction of F's mean over the dwell, not the last tick's F: a bouncing
 * contact (an impact toward -theta1 every 50 ms, then F's tail and a small torque the other
 * way) learns the cell behind the impacts; a dwell whose mean |F| stays below contact_off
 * (the arm did not press on average) learns nothing. */
static void test_learning_takes_the_dwell_mean_of_f(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    fx->cfg.accommodation.a[0] = fx->cfg.accommodation.a[2] = 0;
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    tick(fx, 0);
    q16_t y, x;
    assert_int_equal(hcs_theta_to_cell(&fx->cfg.nav.cs, 32, 32, fx->in.theta, &y, &x), FIX_OK);
    const int32_t col = (x + Q16_HALF) >> 16, row = (y + Q16_HALF) >> 16;
    /* learn_us = 100 ms: ticks 0..99 of each period; the last tick of the dwell is 99 */
    const int learn_ticks = (int)(fx->cfg.learn_us / fx->cfg.period_us);
    assert_int_equal(learn_ticks, 100);
    q16_t f_last[2] = { 0, 0 };
    for (int k = 0; k < 2 * learn_ticks && fx->l.nav.n_learned == 0; k++) {
        /* 5 ms of 30 N m along +theta1 at ticks 0 and 50, then in the dwell's last 20 ticks
         * a small torque along -theta3: the filter's tail has decayed, and the last tick's F
         * alone would point at the cell diagonally up and back */
        fx->in.tau_ext[0] = (k < 80 && k % 50 < 5) ? q(30.0) : 0;
        fx->in.tau_ext[1] = k >= learn_ticks - 20 ? q(-0.5) : 0;
        tick(fx, 1);
        f_last[0] = fx->l.f_ext[0];
        f_last[1] = fx->l.f_ext[1];
    }
    assert_int_equal(fx->l.nav.n_learned, 1);
    /* the impacts push toward +theta1: the obstacle is the column before, same row */
    assert_int_equal((int32_t)fx->l.nav.learned[0], row * 32 + col - 1);
    /* and the last tick's F would have marked another cell (-F rounded: up and back) */
    assert_true(f_last[0] > 0 && f_last[1] < 0);
    assert_true(labs((long)f_last[1]) * 1000 >= labs((long)f_last[0]) * 414);
    assert_true(labs((long)f_last[0]) * 1000 >= labs((long)f_last[1]) * 414);

    /* a dwell that never pressed on average: a single 3 ms blip of 20 N m (F passes
     * contact_on) and nothing else keeps the contact (release_us 1 s), but F's mean over the
     * dwell is about 60 N m ms / 100 ms = 0.6 N m, below contact_off */
    setup_field(fx, 1.5, 1.0);
    fx->cfg.accommodation.a[0] = fx->cfg.accommodation.a[2] = 0;
    fx->cfg.release_us = 1000000;
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    tick(fx, 0);
    for (int k = 0; k < 3 * learn_ticks; k++) {
        fx->in.tau_ext[0] = k < 3 ? q(20.0) : 0;
        fx->in.tau_ext[1] = 0;
        tick(fx, 1);
        if (k == 2) {
            assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
        }
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
    assert_int_equal(fx->l.nav.n_learned, 0);
}

/* The reference stays LOOP_REF_MARGIN inside the accepted state range: a contact force that
 * pushes the elbow toward its limit (A F along +theta3, the arm following its reference)
 * brings theta_d to theta_max - 0.1 rad and no further, and the arm's state stays valid. */
static void test_the_reference_keeps_its_margin_to_the_state_range(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    fx->cfg.field_start[1] = q(2.5);
    fx->in.theta[1] = q(2.5);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    tick(fx, 0);
    const q16_t top = fx->cfg.theta_max[1] - LOOP_REF_MARGIN;
    q16_t highest = 0;
    for (int k = 0; k < 3000; k++) {
        fx->in.tau_ext[0] = 0;
        fx->in.tau_ext[1] = q(10.0);             /* A F = 0.5 rad/s along +theta3 */
        tick(fx, 0);
        assert_true(fx->out.ref.theta[1] <= top);
        highest = fx->out.ref.theta[1] > highest ? fx->out.ref.theta[1] : highest;
        assert_int_not_equal(fx->out.mode, LOOP_MODE_SAFE_STOP);
    }
    assert_true(highest >= top - 1);              /* it went there */
    assert_near(d(top), 2.8, 1e-4);
}

/* The model's M(theta3) in binary64, from the configuration's q16 parameters (arm.h's form). */
static void model_inertia(const arm_params_t *p, double th3, double m[4])
{
    const double m2 = d(p->m2), lc2 = d(p->lc2), l1 = d(p->l1), h = m2 * l1 * lc2;
    const double m22 = d(p->i2) + m2 * lc2 * lc2;
    const double m11c = d(p->i1) + m22 + d(p->m1) * d(p->lc1) * d(p->lc1) + m2 * l1 * l1;
    m[0] = m11c + 2.0 * h * cos(th3);
    m[1] = m[2] = m22 + h * cos(th3);
    m[3] = m22;
}

/* The reflex's torque in binary64: M (-theta_dot / T_R) + K_R tau^, scaled down as a whole
 * when a joint would pass tau_max. */
static void reflex_reference(const loop_config_t *c, const double th[2], const double w[2],
                             const double th_hat[2], double kr, double out[2])
{
    double m[4];
    model_inertia(&c->arm, th[1], m);
    const double t_r = c->reflex_stop_us * 1e-6, worst_min = 1.0;
    double worst = worst_min;
    for (int i = 0; i < 2; i++) {
        out[i] = m[2 * i] * (-w[0] / t_r) + m[2 * i + 1] * (-w[1] / t_r) + kr * th_hat[i];
        const double r = fabs(out[i]) / d(c->gains.tau_max[i]);
        worst = r > worst ? r : worst;
    }
    out[0] /= worst;
    out[1] /= worst;
}

/* The collision reflex (loop_reflex.c): on the contact's first tick the reference stops at
 * the measured configuration and the motors stop the whole arm, tau = M^ (-theta_dot / T_R)
 * + K_R tau^, scaled down as a whole to the torque limits (direction kept); checked against
 * binary64 within 0.05 N m (q16 M and the Q16 acceleration). It lasts while the arm moves into
 * the obstacle, at least reflex_min_us, at most reflex_max_us; the mode is CONTACT; at its end
 * the mean tau^ over it learns the cell on its -tau^ side; then the following resumes. */
static void test_reflex_stops_the_arm_and_learns_the_impact(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    fx->cfg.reflex_on = 1;
    fx->cfg.reflex_gain = q(2.0);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    for (int k = 0; k < 300; k++) {
        tick(fx, 0);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_TRACKING);
    /* moving at theta_dot = (0.08, 0.05) rad/s (below the frozen-sensor rule's 0.1: the test's
     * plant holds theta) into an obstacle that pushes back (-6, -2) N m */
    fx->in.theta_dot[0] = q(0.08);
    fx->in.theta_dot[1] = q(0.05);
    fx->in.tau_ext[0] = q(-6.0);
    fx->in.tau_ext[1] = q(-2.0);
    const uint32_t clamps0 = fx->l.torque_clamps;
    tick(fx, 1);
    assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
    assert_int_equal(fx->l.reflexes, 1);
    assert_int_equal(fx->l.reflex, 1);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(fx->out.ref.theta[i], fx->in.theta[i]);
        assert_int_equal(fx->out.ref.theta_dot[i], 0);
    }
    const double th[2] = { d(fx->in.theta[0]), d(fx->in.theta[1]) };
    double ref[2];
    reflex_reference(&fx->cfg, th, (const double[2]){ 0.08, 0.05 }, (const double[2]){ -6.0, -2.0 }, 2.0, ref);
    assert_true(fabs(ref[0]) < d(fx->cfg.gains.tau_max[0]));     /* this one does not saturate */
    assert_near(d(fx->out.tau[0]), ref[0], 0.05);
    assert_near(d(fx->out.tau[1]), ref[1], 0.05);
    assert_int_equal(fx->l.torque_clamps, clamps0);
    /* still moving into it: the reflex goes on to reflex_max_us (50 ms) */
    int k;
    for (k = 1; k < 100 && fx->l.reflex; k++) {
        fx->in.theta_dot[0] = q(0.08);
        fx->in.theta_dot[1] = q(0.05);
        tick(fx, 1);
    }
    assert_int_equal(k, 50);
    assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
    /* its end learned the cell on the -tau^ side of the arm's: (-6, -2) rounds to (+1, 0) */
    assert_int_equal(fx->l.nav.n_learned, 1);
    const int32_t own = hnav_cell_of(&fx->l.nav, fx->in.theta);
    const int32_t cols = fx->cfg.nav.cols;
    assert_int_equal((int32_t)fx->l.nav.learned[0], (own / cols) * cols + (own % cols + 1) % cols);

    /* a stop beyond the limits (lowered to 20, 5 N m here: the test's plant needs rates below
     * 0.1 rad/s): scaled as a whole, one joint at its limit, no clamp counted */
    setup_field(fx, 1.5, 1.0);
    fx->cfg.reflex_on = 1;
    fx->cfg.gains.tau_max[0] = q(20.0);
    fx->cfg.gains.tau_max[1] = q(5.0);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    for (k = 0; k < 300; k++) {
        tick(fx, 0);
    }
    const uint32_t clamps1 = fx->l.torque_clamps;
    fx->in.theta_dot[0] = q(0.09);
    fx->in.theta_dot[1] = q(-0.09);
    fx->in.tau_ext[0] = q(-30.0);
    fx->in.tau_ext[1] = q(-1.0);
    tick(fx, 1);
    const double th2[2] = { d(fx->in.theta[0]), d(fx->in.theta[1]) };
    reflex_reference(&fx->cfg, th2, (const double[2]){ 0.09, -0.09 }, (const double[2]){ -30.0, -1.0 }, 0.0, ref);
    assert_near(d(fx->out.tau[0]), ref[0], 0.05);
    assert_near(d(fx->out.tau[1]), ref[1], 0.05);
    assert_true(fabs(d(fx->out.tau[0])) > 0.999 * d(fx->cfg.gains.tau_max[0]) ||
                fabs(d(fx->out.tau[1])) > 0.999 * d(fx->cfg.gains.tau_max[1]));
    assert_int_equal(fx->l.torque_clamps, clamps1);
    /* the arm moving away (theta_dot . tau^ >= 0): the reflex ends after reflex_min_us (5 ms) */
    for (k = 1; k < 100 && fx->l.reflex; k++) {
        fx->in.theta_dot[0] = q(-0.09);
        fx->in.theta_dot[1] = 0;
        tick(fx, 1);
    }
    assert_int_equal(k, 5);
}

/* Regulated following (following_force F_d, step 6): V = V0 + A F (1 - F_d/|F|). Against the
 * same contact with F_d = 0 (the default: V0 + A F), the reference's rate differs by exactly
 * -A F_d F/|F| (A = 0.05 I rad/(s N m) here): it presses along -F by 0.05 F_d rad/s more, for a
 * contact torque below F_d and above it alike (V0, the equipotential, is the same in both). */
static double following_rate(fixture_t *fx, double force, double fd)
{
    setup_field(fx, 1.5, 1.0);
    fx->cfg.following_force = q(fd);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    for (int k = 0; k < 300; k++) {
        tick(fx, 0);
    }
    /* a force along -theta1 (the obstacle on the +theta1 side), held for 1 s */
    fx->in.tau_ext[0] = q(-force);
    fx->in.tau_ext[1] = 0;
    double rate = 0;   /* the reference's mean theta1 rate over the last 0.2 s */
    for (int k = 0; k < 1000; k++) {
        tick(fx, 1);
        if (k >= 100) {   /* the 20 ms low-pass of tau^ is past contact_on by then */
            assert_int_equal(fx->out.mode, LOOP_MODE_CONTACT);
        }
        if (k >= 800) {
            rate += d(fx->l.v_cmd[0]) / 200;
        }
    }
    return rate;
}

static void test_following_force_presses_along_minus_f_by_a_f_d(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    const double forces[] = { 4.0, 12.0 }, fd = 8.0;
    for (int c = 0; c < 2; c++) {
        const double plain = following_rate(fx, forces[c], 0.0);
        const double regulated = following_rate(fx, forces[c], fd);
        /* -A F_d F/|F| = -0.05 * 8 * (-1, 0) = +0.4 rad/s on theta1 */
        assert_near(regulated - plain, 0.05 * fd, 0.01);
    }
}

static void test_no_path_does_not_move(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    /* the start in the theta3 < 0 half, the goal in theta3 > 0: the singular bands at
     * theta3 = 0 and +-pi separate them (the map has no elbow limit: harmonic_cspace
     * applies limits on bounded axes only, docs/harmonic_navigation.md section 8) */
    fx->cfg.field_start[1] = q(-1.2);
    fx->in.theta[1] = q(-1.2);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    for (int k = 0; k < 2000; k++) {
        tick(fx, 0);
        assert_int_equal(fx->out.mode, LOOP_MODE_NO_PATH);
        assert_int_equal(fx->out.ref.theta[0], 0);
        assert_int_equal(fx->out.ref.theta[1], q(-1.2));
    }
    assert_int_equal(fx->in.theta[0], 0);
}

/* Learning that closes the last passage: the arm held (by an obstacle) while the leashed
 * reference runs ahead of it; its four neighbours learned; once the labelling has run the
 * mode is NO_PATH and the reference is the measured configuration at rest, so the arm no
 * longer presses on what closed the way; it stays there. */
static void test_no_path_by_learning_holds_the_reference_at_the_arm(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_OK);
    for (int k = 0; k < 400; k++) {
        tick(fx, 1);                                 /* the arm does not move */
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_TRACKING);
    q16_t gap = 0;
    for (int i = 0; i < 2; i++) {
        const q16_t e = (q16_t)abs(fx->out.ref.theta[i] - fx->in.theta[i]);
        gap = e > gap ? e : gap;
    }
    assert_true(gap > fx->cfg.leash / 2);            /* the reference is ahead: it presses */
    /* the four neighbours of the arm's cell: -f points at each */
    const q16_t push[4][2] = { { q(-5.0), 0 }, { q(5.0), 0 }, { 0, q(-5.0) }, { 0, q(5.0) } };
    for (int k = 0; k < 4; k++) {
        assert_true(hnav_learn(&fx->l.nav, fx->in.theta, push[k], NULL) >= 0);
    }
    int k;
    for (k = 0; k < 5000 && fx->out.mode != LOOP_MODE_NO_PATH; k++) {
        tick(fx, 1);
    }
    assert_int_equal(fx->out.mode, LOOP_MODE_NO_PATH);
    for (k = 0; k < 500; k++) {
        assert_int_equal(fx->out.ref.theta[0], fx->in.theta[0]);
        assert_int_equal(fx->out.ref.theta[1], fx->in.theta[1]);
        assert_int_equal(fx->out.ref.theta_dot[0], 0);
        assert_int_equal(fx->out.ref.theta_dot[1], 0);
        tick(fx, 1);
        assert_int_equal(fx->out.mode, LOOP_MODE_NO_PATH);
    }
}

static void test_bad_accommodation_is_refused_with_the_reason(void **state)
{
    (void)state;
    fixture_t *fx = &g_fx;
    setup_field(fx, 1.5, 1.0);
    fx->cfg.accommodation.a[1] = q(1.0);           /* 0.05 * 0.05 < 1 */
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_EDOMAIN);
    assert_non_null(strstr(fx->l.detail, "positive semidefinite"));
    setup_field(fx, 1.5, 1.0);
    fx->cfg.field = NULL;
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_EDOMAIN);
    setup_field(fx, 1.5, 1.0);
    fx->cfg.path_mode = 1;                          /* one mode at a time */
    assert_int_equal(loop_init(&fx->l, &fx->cfg, NULL), FIX_EDOMAIN);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_streamline_reaches_the_goal),
        cmocka_unit_test(test_contact_follows_the_equipotential_and_releases),
        cmocka_unit_test(test_persistent_contact_learns_and_the_leash_holds),
        cmocka_unit_test(test_learning_takes_the_dwell_mean_of_f),
        cmocka_unit_test(test_the_reference_keeps_its_margin_to_the_state_range),
        cmocka_unit_test(test_reflex_stops_the_arm_and_learns_the_impact),
        cmocka_unit_test(test_following_force_presses_along_minus_f_by_a_f_d),
        cmocka_unit_test(test_no_path_does_not_move),
        cmocka_unit_test(test_no_path_by_learning_holds_the_reference_at_the_arm),
        cmocka_unit_test(test_bad_accommodation_is_refused_with_the_reason),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
