/*
 * test_sim_arm.c - the ODE arm against the analytic model of docs/interfaces.md.
 * The reference is computed here in double: M(theta)^-1 (tau - C), RK4 for trajectories.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "../../sim/sim_arm.h"
#include "sim_fixture.h"

/* Tolerances (stated once, used below). */
#define TOL_ACCEL_REL 1e-6   /* one-step joint acceleration vs M^-1 tau, relative to |accel| */
#define TOL_ENERGY_REL 1e-5  /* |E(t) - E(0)| / E(0) over 1 s of free motion at 10 kHz */
#define TOL_TRAJ_RAD 4e-4    /* |theta_ode - theta_rk4| after 0.5 s of constant torque, 10 kHz */
#define TOL_WRENCH_REST 1e-6 /* N, N m: sensor at rest, no torque */
#define TOL_WRENCH_INERTIAL 1e-3 /* N: sensor force vs -m_tool a_tool while accelerating */


typedef sim_fixture_t fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    sim_fixture_reset(&f);
    *state = &f;
    return 0;
}

static void test_reads_initial_configuration_any_quadrant(void **state)
{
    fixture_t *f = *state;
    const double cfgs[][2] = {{0.0, 1.2}, {2.5, -1.0}, {-3.0, 3.0}, {7.0, -2.9}};
    for (size_t k = 0; k < sizeof(cfgs) / sizeof(cfgs[0]); k++) {
        f->cfg.theta0[0] = cfgs[k][0];
        f->cfg.theta0[1] = cfgs[k][1];
        sim_fixture_start(f);
        sim_arm_reading_t r;
        sim_arm_read(&f->arm, &r);
        assert_near(r.theta[0], cfgs[k][0], 1e-12);
        assert_near(r.theta[1], cfgs[k][1], 1e-12);
        sim_fixture_steps(&f->arm, 10);
        sim_arm_read(&f->arm, &r);
        /* at rest without torque nothing moves; hinge angles unwrap to the same values */
        assert_near(r.theta[0], cfgs[k][0], 1e-9);
        assert_near(r.theta[1], cfgs[k][1], 1e-9);
        const sim_arm_params_t *p = &f->cfg.p;
        const double t1 = cfgs[k][0], t13 = cfgs[k][0] + cfgs[k][1];
        assert_near(r.endpoint[0], p->l1 * cos(t1) + p->l2 * cos(t13), 1e-9);
        assert_near(r.endpoint[1], p->l1 * sin(t1) + p->l2 * sin(t13), 1e-9);
    }
}

/* From rest, one semi-implicit Euler step gives theta_dot = h * M(theta0)^-1 tau. */
static void test_accel_from_rest_matches_inverse_inertia(void **state)
{
    fixture_t *f = *state;
    const double cfgs[][2] = {{0.0, 1.2}, {0.7, 0.05}, {-1.3, 2.9}, {2.0, -1.6}, {0.0, 0.0}};
    const double taus[][2] = {{10.0, 0.0}, {0.0, 5.0}, {-40.0, 12.0}, {150.0, -50.0}};
    double worst = 0.0;
    for (size_t k = 0; k < sizeof(cfgs) / sizeof(cfgs[0]); k++) {
        for (size_t t = 0; t < sizeof(taus) / sizeof(taus[0]); t++) {
            f->cfg.theta0[0] = cfgs[k][0];
            f->cfg.theta0[1] = cfgs[k][1];
            sim_fixture_start(f);
            assert_int_equal(sim_arm_set_torque(&f->arm, taus[t]), 0);
            sim_arm_step(&f->arm);
            sim_arm_reading_t r;
            sim_arm_read(&f->arm, &r);
            const double zero[2] = {0.0, 0.0};
            double ref[2];
            sim_arm_model_accel(&f->cfg.p, cfgs[k], zero, taus[t], ref);
            const double h = 1.0 / f->cfg.physics_hz;
            const double scale = fabs(ref[0]) + fabs(ref[1]);
            for (int i = 0; i < 2; i++) {
                const double err = fabs(r.theta_dot[i] / h - ref[i]) / scale;
                if (err > worst)
                    worst = err;
                if (!(err < TOL_ACCEL_REL))
                    fail_msg("theta (%g, %g) tau (%g, %g) joint %d: accel %.9g, model %.9g",
                             cfgs[k][0], cfgs[k][1], taus[t][0], taus[t][1], i,
                             r.theta_dot[i] / h, ref[i]);
            }
        }
    }
    print_message("worst relative accel error %.3g (tol %.1g)\n", worst, TOL_ACCEL_REL);
}

static void test_energy_conserved_free_motion_one_second(void **state)
{
    fixture_t *f = *state;
    const double rates[][2] = {{2.0, -3.0}, {-1.0, 4.0}, {0.5, 0.5}};
    for (size_t k = 0; k < sizeof(rates) / sizeof(rates[0]); k++) {
        f->cfg.theta0[0] = 0.3;
        f->cfg.theta0[1] = 1.0;
        f->cfg.theta_dot0[0] = rates[k][0];
        f->cfg.theta_dot0[1] = rates[k][1];
        sim_fixture_start(f);
        const double e0 = sim_arm_kinetic_energy(&f->arm);
        double m[4];
        sim_arm_model_inertia(&f->cfg.p, f->cfg.theta0, m);
        const double *w = rates[k];
        const double e_model =
            0.5 * (m[0] * w[0] * w[0] + 2.0 * m[1] * w[0] * w[1] + m[3] * w[1] * w[1]);
        assert_near(e0, e_model, 1e-9 * e_model);
        double worst = 0.0;
        const int n = (int)f->cfg.physics_hz;
        for (int i = 0; i < n; i++) {
            sim_arm_step(&f->arm);
            const double d = fabs(sim_arm_kinetic_energy(&f->arm) - e0) / e0;
            if (d > worst)
                worst = d;
        }
        print_message("E0 %.4f J, worst relative drift over 1 s %.3g (tol %.1g)\n", e0, worst,
                      TOL_ENERGY_REL);
        assert_true(worst < TOL_ENERGY_REL);
        /* the motion really happened (energy exchange between the joints) */
        sim_arm_reading_t r;
        sim_arm_read(&f->arm, &r);
        assert_true(fabs(r.theta[0] - 0.3) + fabs(r.theta[1] - 1.0) > 0.1);
    }
}

static void test_energy_decays_with_joint_damping(void **state)
{
    fixture_t *f = *state;
    f->cfg.theta_dot0[0] = 2.0;
    f->cfg.theta_dot0[1] = -1.0;
    f->cfg.damping[0] = 2.0;
    f->cfg.damping[1] = 1.0;
    sim_fixture_start(f);
    const double e0 = sim_arm_kinetic_energy(&f->arm);
    sim_fixture_steps(&f->arm, 5000);
    const double e1 = sim_arm_kinetic_energy(&f->arm);
    assert_true(e1 < 0.9 * e0);
    assert_true(e1 > 0.0);
}

static void test_wrench_zero_at_rest_free_space(void **state)
{
    fixture_t *f = *state;
    sim_fixture_start(f);
    sim_fixture_steps(&f->arm, 100);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    for (int i = 0; i < 6; i++)
        assert_true(fabs(r.wrench[i]) < TOL_WRENCH_REST);
}

/* Accelerating in free space the sensor sees only the tool's inertia: F = -m_tool a_tool. */
static void test_wrench_is_tool_inertia_while_accelerating(void **state)
{
    fixture_t *f = *state;
    f->cfg.theta0[0] = 0.4;
    f->cfg.theta0[1] = 1.5;
    sim_fixture_start(f);
    const double tau[2] = {60.0, -20.0};
    assert_int_equal(sim_arm_set_torque(&f->arm, tau), 0);
    sim_fixture_steps(&f->arm, 200);
    const dReal *v = dBodyGetLinearVel(f->arm.tool);
    const double v0[2] = {v[0], v[1]};
    sim_arm_step(&f->arm);
    const double h = 1.0 / f->cfg.physics_hz;
    const double acc[2] = {(v[0] - v0[0]) / h, (v[1] - v0[1]) / h};
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    const double an = hypot(acc[0], acc[1]);
    print_message("tool accel %.2f m/s^2, sensor force (%.4f, %.4f, %.2g) N\n", an,
                  r.wrench[0], r.wrench[1], r.wrench[2]);
    assert_true(an > 10.0); /* a real acceleration, not a trivially zero reading */
    assert_near(r.wrench[0], -SIM_ARM_TOOL_MASS * acc[0], TOL_WRENCH_INERTIAL);
    assert_near(r.wrench[1], -SIM_ARM_TOOL_MASS * acc[1], TOL_WRENCH_INERTIAL);
    assert_true(fabs(r.wrench[2]) < TOL_WRENCH_REST);
    /* small compared with the forces of interest (contact: tens of newtons) */
    assert_true(hypot(r.wrench[0], r.wrench[1]) < 0.06 * an);
}

/* An environment force F on the end point, held by the motors with tau = -J^T F: the arm stays
 * at rest and the sensor reads F (sign: by the environment on the arm) with no moment. */
static void test_wrench_reads_external_force_in_static_balance(void **state)
{
    fixture_t *f = *state;
    const double cfgs[][2] = {{0.3, 1.2}, {-1.0, -0.7}, {2.2, 2.0}};
    const double forces[][3] = {{20.0, 0.0, 0.0}, {-5.0, 12.0, 0.0}, {0.0, -30.0, 8.0}};
    const sim_arm_params_t *p = &f->cfg.p;
    for (size_t k = 0; k < sizeof(cfgs) / sizeof(cfgs[0]); k++) {
        f->cfg.theta0[0] = cfgs[k][0];
        f->cfg.theta0[1] = cfgs[k][1];
        sim_fixture_start(f);
        const double *F = forces[k];
        const double s1 = sin(cfgs[k][0]), c1 = cos(cfgs[k][0]);
        const double s13 = sin(cfgs[k][0] + cfgs[k][1]), c13 = cos(cfgs[k][0] + cfgs[k][1]);
        const double j[4] = {-p->l1 * s1 - p->l2 * s13, -p->l2 * s13, p->l1 * c1 + p->l2 * c13,
                             p->l2 * c13};
        const double tau[2] = {-(j[0] * F[0] + j[2] * F[1]), -(j[1] * F[0] + j[3] * F[1])};
        assert_int_equal(sim_arm_set_torque(&f->arm, tau), 0);
        sim_arm_set_external_force(&f->arm, F);
        sim_fixture_steps(&f->arm, 1000);
        sim_arm_reading_t r;
        sim_arm_read(&f->arm, &r);
        assert_near(r.theta[0], cfgs[k][0], 1e-9);
        assert_near(r.theta[1], cfgs[k][1], 1e-9);
        for (int i = 0; i < 3; i++) {
            assert_near(r.wrench[i], F[i], 1e-6);
            assert_near(r.wrench[3 + i], 0.0, 1e-6);
        }
    }
}

/* Analytic model integrated with RK4 at the same step. */
static void rk4(const sim_arm_params_t *p, double th[2], double w[2], const double tau[2],
                double h, int n)
{
    for (int s = 0; s < n; s++) {
        double k1t[2], k1w[2], k2t[2], k2w[2], k3t[2], k3w[2], k4t[2], k4w[2], tt[2], ww[2];
        sim_arm_model_accel(p, th, w, tau, k1w);
        k1t[0] = w[0], k1t[1] = w[1];
        for (int i = 0; i < 2; i++)
            tt[i] = th[i] + 0.5 * h * k1t[i], ww[i] = w[i] + 0.5 * h * k1w[i];
        sim_arm_model_accel(p, tt, ww, tau, k2w);
        k2t[0] = ww[0], k2t[1] = ww[1];
        for (int i = 0; i < 2; i++)
            tt[i] = th[i] + 0.5 * h * k2t[i], ww[i] = w[i] + 0.5 * h * k2w[i];
        sim_arm_model_accel(p, tt, ww, tau, k3w);
        k3t[0] = ww[0], k3t[1] = ww[1];
        for (int i = 0; i < 2; i++)
            tt[i] = th[i] + h * k3t[i], ww[i] = w[i] + h * k3w[i];
        sim_arm_model_accel(p, tt, ww, tau, k4w);
        k4t[0] = ww[0], k4t[1] = ww[1];
        for (int i = 0; i < 2; i++) {
            th[i] += h / 6.0 * (k1t[i] + 2.0 * k2t[i] + 2.0 * k3t[i] + k4t[i]);
            w[i] += h / 6.0 * (k1w[i] + 2.0 * k2w[i] + 2.0 * k3w[i] + k4w[i]);
        }
    }
}

/* |theta_ode - theta_ref| after 0.5 s of constant torque from (0.2, 1.2) rad, (0.5, -0.3) rad/s;
 * reference: RK4 of the analytic model at h = 1e-5 s. Returns the moved distance. */
static double traj_error(fixture_t *f, double hz, const double tau[2], double err[2])
{
    f->cfg.physics_hz = hz;
    f->cfg.theta0[0] = 0.2;
    f->cfg.theta0[1] = 1.2;
    f->cfg.theta_dot0[0] = 0.5;
    f->cfg.theta_dot0[1] = -0.3;
    sim_fixture_start(f);
    assert_int_equal(sim_arm_set_torque(&f->arm, tau), 0);
    sim_fixture_steps(&f->arm, (int)(0.5 * hz));
    double th[2] = {f->cfg.theta0[0], f->cfg.theta0[1]};
    double w[2] = {f->cfg.theta_dot0[0], f->cfg.theta_dot0[1]};
    rk4(&f->cfg.p, th, w, tau, 1e-5, 50000);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    err[0] = fabs(r.theta[0] - th[0]);
    err[1] = fabs(r.theta[1] - th[1]);
    return fabs(th[0] - f->cfg.theta0[0]) + fabs(th[1] - f->cfg.theta0[1]);
}

/* ODE's step is first-order (semi-implicit Euler): the residual must be within TOL_TRAJ_RAD at
 * 10 kHz and halve at 20 kHz, which shows it is discretisation error, not a model mismatch. */
static void test_constant_torque_trajectory_matches_model(void **state)
{
    fixture_t *f = *state;
    const double taus[][2] = {{5.0, 0.0}, {0.0, 2.0}, {-8.0, 3.0}};
    for (size_t k = 0; k < sizeof(taus) / sizeof(taus[0]); k++) {
        double e10[2], e20[2];
        const double moved = traj_error(f, 10000.0, taus[k], e10);
        traj_error(f, 20000.0, taus[k], e20);
        print_message("tau (%.0f, %.0f): moved %.3f rad, error 10 kHz (%.2g, %.2g), "
                      "20 kHz (%.2g, %.2g) rad\n",
                      taus[k][0], taus[k][1], moved, e10[0], e10[1], e20[0], e20[1]);
        assert_true(moved > 0.2);
        for (int i = 0; i < 2; i++) {
            assert_true(e10[i] < TOL_TRAJ_RAD);
            const double ratio = e20[i] / e10[i];
            assert_true(ratio > 0.4 && ratio < 0.6);
        }
    }
}

static void test_theta_unwraps_past_pi(void **state)
{
    fixture_t *f = *state;
    f->cfg.theta0[0] = 3.0;
    f->cfg.theta0[1] = 0.0;
    f->cfg.theta_dot0[0] = 5.0;
    f->cfg.theta_dot0[1] = 0.0;
    sim_fixture_start(f);
    sim_fixture_steps(&f->arm, 2000); /* 0.2 s at about 5 rad/s: well past pi and 2 pi */
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_true(r.theta[0] > 3.5);
    assert_true(fabs(r.theta[0] - (3.0 + 0.2 * 5.0)) < 1e-3); /* straight arm: constant rate */
}

static void test_invalid_torques_rejected_not_applied(void **state)
{
    fixture_t *f = *state;
    sim_fixture_start(f);
    const double good[2] = {10.0, 5.0};
    assert_int_equal(sim_arm_set_torque(&f->arm, good), 0);
    const double bad[][2] = {{NAN, 0.0}, {0.0, INFINITY}, {-INFINITY, 1.0},
                             {1.0e5, 0.0}, {0.0, -2.0e4}};
    for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        assert_false(sim_arm_torque_valid(bad[k]));
        assert_int_equal(sim_arm_set_torque(&f->arm, bad[k]), -1);
        sim_arm_reading_t r;
        sim_arm_read(&f->arm, &r);
        assert_true(r.tau_applied[0] == 0.0 && r.tau_applied[1] == 0.0);
    }
    sim_fixture_steps(&f->arm, 100);
    assert_true(sim_arm_kinetic_energy(&f->arm) < 1e-20); /* round-off of the constraints */
    assert_true(sim_arm_state_finite(&f->arm));
}

static void test_torque_clamped_to_limits(void **state)
{
    fixture_t *f = *state;
    sim_fixture_start(f);
    const double big[2] = {400.0, -60.0};
    assert_true(sim_arm_torque_valid(big));
    assert_int_equal(sim_arm_set_torque(&f->arm, big), 2);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_true(r.tau_applied[0] == 150.0);
    assert_true(r.tau_applied[1] == -50.0);
    const double edge[2] = {150.0, -50.0};
    assert_int_equal(sim_arm_set_torque(&f->arm, edge), 0);
    assert_int_equal((int)f->arm.clamps, 2);
}

static void test_reset_returns_to_initial_state(void **state)
{
    fixture_t *f = *state;
    sim_fixture_start(f);
    const double tau[2] = {20.0, 5.0};
    sim_arm_set_torque(&f->arm, tau);
    sim_fixture_steps(&f->arm, 1000);
    sim_arm_reset(&f->arm);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_near(r.theta[0], f->cfg.theta0[0], 1e-12);
    assert_near(r.theta[1], f->cfg.theta0[1], 1e-12);
    assert_near(r.theta_dot[0], 0.0, 1e-12);
    assert_true(r.tau_applied[0] == 0.0);
    assert_true(sim_arm_kinetic_energy(&f->arm) == 0.0);
}

static void test_same_inputs_bit_identical(void **state)
{
    fixture_t *f = *state;
    sim_arm_t b;
    sim_fixture_start(f);
    assert_int_equal(sim_arm_init(&b, &f->cfg), 0);
    for (int k = 0; k < 300; k++) {
        const double tau[2] = {30.0 * sin(0.01 * k), 10.0 * cos(0.02 * k)};
        sim_arm_set_torque(&f->arm, tau);
        sim_arm_set_torque(&b, tau);
        sim_arm_step(&f->arm);
        sim_arm_step(&b);
    }
    sim_arm_reading_t ra, rb;
    sim_arm_read(&f->arm, &ra);
    sim_arm_read(&b, &rb);
    sim_arm_destroy(&b);
    assert_memory_equal(&ra, &rb, sizeof(ra));
}

static void test_init_rejects_invalid_config(void **state)
{
    fixture_t *f = *state;
    sim_arm_t a;
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    c.physics_hz = 0.0;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.p.m2 = -1.0;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.p.lc1 = 0.6; /* beyond l1 */
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.damping[0] = -0.1;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.damping[1] = 1e6; /* explicit damping would be unstable */
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.theta0[0] = NAN;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    (void)f;
}

/* The plant extensions have ranges too: Coulomb friction [0, 50] N m, extra tool mass [0, 5] kg,
 * current lag [0, 0.02] s, a valid wall; the defaults are all off (the model). */
static void test_init_rejects_invalid_plant_extensions(void **state)
{
    (void)state;
    sim_arm_t a;
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    assert_true(c.coulomb[0] == 0.0 && c.coulomb[1] == 0.0 && c.tool_mass == 0.0 &&
                c.current_lag_s == 0.0 && !c.wall_enabled);
    c.coulomb[1] = -0.1;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.coulomb[0] = 50.5;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.tool_mass = 5.1;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.tool_mass = NAN;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.current_lag_s = 0.021;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    sim_arm_config_default(&c);
    c.wall_enabled = 1;
    sim_wall_config_default(&c.wall);
    c.wall.stiffness = 0.0;
    assert_int_equal(sim_arm_init(&a, &c), -1);
    c.wall.stiffness = 2e5; /* and a valid one builds and tears down */
    c.wall.x = 2.0;
    c.coulomb[0] = 50.0;
    c.tool_mass = 5.0;
    c.current_lag_s = 0.02;
    assert_int_equal(sim_arm_init(&a, &c), 0);
    assert_non_null(sim_arm_wall(&a));
    sim_arm_destroy(&a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_reads_initial_configuration_any_quadrant, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_accel_from_rest_matches_inverse_inertia, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_energy_conserved_free_motion_one_second, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_energy_decays_with_joint_damping, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_wrench_zero_at_rest_free_space, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_wrench_is_tool_inertia_while_accelerating, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_wrench_reads_external_force_in_static_balance, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_constant_torque_trajectory_matches_model, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_theta_unwraps_past_pi, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_invalid_torques_rejected_not_applied, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_torque_clamped_to_limits, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_reset_returns_to_initial_state, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_same_inputs_bit_identical, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_init_rejects_invalid_config, setup, sim_fixture_teardown),
        cmocka_unit_test(test_init_rejects_invalid_plant_extensions),
    };
    return cmocka_run_group_tests_name("sim_arm", tests, NULL, NULL);
}
