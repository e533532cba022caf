/*
 * test_sim_plant.c - the plant is not the model: presets (exact = the firmware's model, bit for
 * bit; identified = the listed factors), the plant's dynamics in ODE (scaled parameters plus
 * the extra tool mass), encoder quantisation, the rate sensing lag, the current lag, Coulomb
 * joint friction, the force sensor bias and the tool's inertial force.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "../../sim/sim_arm.h"
#include "../../sim/sim_plant.h"

/* Tolerances (stated once, used below). */
#define TOL_ACCEL_REL 1e-6     /* one-step acceleration vs the analytic model (test_sim_arm) */
#define TOL_LAG 1e-13          /* lagged output vs 1 - e^(-t/tau) */
#define TOL_IMPULSE_REL 1e-5   /* joint rate ratio with/without current lag vs the analytic */
#define TOL_FRICTION_REL 1e-6  /* sliding acceleration vs (tau - fc) / M11 */
#define TOL_INERTIAL 1e-3      /* N: sensor force vs -m_tool a_tool */

static void test_exact_preset_is_the_model_exactly(void **state)
{
    (void)state;
    sim_plant_t p;
    sim_plant_preset(SIM_PLANT_EXACT, &p);
    sim_arm_params_t got, model;
    assert_int_equal(sim_plant_params(&p, &got, NULL, 0), 0);
    sim_arm_params_default(&model);
    assert_memory_equal(&got, &model, sizeof(got));
    for (int i = 0; i < SIM_PLANT_SCALE_N; i++)
        assert_true(p.scale[i] == 1.0);
    assert_true(p.tool_mass == 0.0 && p.encoder_bits == 0 && p.velocity_lag_ms == 0.0 &&
                p.current_lag_ms == 0.0 && p.wrench_noise == 0.0);
    for (int i = 0; i < 2; i++)
        assert_true(p.joint_damping[i] == 0.0 && p.coulomb[i] == 0.0 && p.wrench_bias[i] == 0.0);
    /* and the arm config it gives is sim_arm_config_default's */
    sim_arm_config_t c, d;
    sim_arm_config_default(&c);
    sim_arm_config_default(&d);
    assert_int_equal(sim_plant_arm_config(&p, &c, NULL, 0), 0);
    assert_memory_equal(&c, &d, sizeof(c));
    assert_string_equal(sim_plant_preset_name(SIM_PLANT_EXACT), "exact");
}

static void test_identified_preset_has_the_listed_values(void **state)
{
    (void)state;
    sim_plant_t p;
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &p);
    static const double k[SIM_PLANT_SCALE_N] = {1.04, 0.96, 0.98, 1.05, 1.06, 0.95};
    for (int i = 0; i < SIM_PLANT_SCALE_N; i++)
        assert_true(p.scale[i] == k[i]);
    assert_true(p.tool_mass == 0.25);
    assert_true(p.joint_damping[0] == 0.3 && p.joint_damping[1] == 0.1);
    assert_true(p.coulomb[0] == 0.5 && p.coulomb[1] == 0.2);
    assert_int_equal(p.encoder_bits, 16);
    assert_true(p.velocity_lag_ms == 0.5 && p.current_lag_ms == 0.3);
    assert_true(p.wrench_bias[0] == 0.1 && p.wrench_bias[1] == -0.05);
    assert_true(p.wrench_noise == 0.05);
    sim_arm_params_t got, m;
    assert_int_equal(sim_plant_params(&p, &got, NULL, 0), 0);
    sim_arm_params_default(&m);
    assert_true(got.l1 == m.l1 && got.l2 == m.l2);
    assert_true(got.m1 == m.m1 * 1.04 && got.m2 == m.m2 * 0.96);
    assert_true(got.lc1 == m.lc1 * 0.98 && got.lc2 == m.lc2 * 1.05);
    assert_true(got.i1 == m.i1 * 1.06 && got.i2 == m.i2 * 0.95);
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    assert_int_equal(sim_plant_arm_config(&p, &c, NULL, 0), 0);
    assert_true(c.tool_mass == 0.25 && c.current_lag_s == 0.3e-3);
    assert_true(c.damping[0] == 0.3 && c.coulomb[1] == 0.2);
    assert_string_equal(sim_plant_preset_name(SIM_PLANT_IDENTIFIED), "identified");
}

static void test_scale_outside_range_or_link_refused_with_reason(void **state)
{
    (void)state;
    sim_plant_t p;
    sim_plant_preset(SIM_PLANT_EXACT, &p);
    sim_arm_params_t out;
    char err[200];
    p.scale[SIM_PLANT_LC2] = 1.6; /* 0.48 m > l2 = 0.45 m */
    assert_int_equal(sim_plant_params(&p, &out, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "lc2 factor 1.6"));
    assert_non_null(strstr(err, "beyond its length 0.45 m"));
    p.scale[SIM_PLANT_LC2] = 1.5; /* exactly at the tip: allowed */
    assert_int_equal(sim_plant_params(&p, &out, err, sizeof(err)), 0);
    p.scale[SIM_PLANT_I1] = 0.4;
    assert_int_equal(sim_plant_params(&p, &out, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "i1 factor 0.4 is outside [0.5, 2]"));
    p.scale[SIM_PLANT_I1] = NAN;
    assert_int_equal(sim_plant_params(&p, &out, err, sizeof(err)), -1);
}

/* The arm built from the identified plant is that plant, not the model: its one-step
 * accelerations from rest match M_plant^-1 tau, where M_plant uses the scaled parameters with
 * the extra tool mass folded into link 2, and differ from the model's by several percent. */
static void test_identified_arm_accelerates_as_the_plant_not_the_model(void **state)
{
    (void)state;
    sim_plant_t p;
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &p);
    p.coulomb[0] = p.coulomb[1] = 0.0;     /* pure inertia here: friction is tested below */
    p.joint_damping[0] = p.joint_damping[1] = 0.0;
    p.current_lag_ms = 0.0;
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    assert_int_equal(sim_plant_arm_config(&p, &c, NULL, 0), 0);
    /* link 2 + extra tool as one body: mass, COM and inertia about the COM */
    sim_arm_params_t eq = c.p;
    const double mt = p.tool_mass, r = SIM_TOOL_RADIUS;
    eq.m2 = c.p.m2 + mt;
    eq.lc2 = (c.p.m2 * c.p.lc2 + mt * c.p.l2) / eq.m2;
    eq.i2 = c.p.i2 + c.p.m2 * (c.p.lc2 - eq.lc2) * (c.p.lc2 - eq.lc2) +
            mt * (c.p.l2 - eq.lc2) * (c.p.l2 - eq.lc2) + 0.4 * mt * r * r;
    sim_arm_params_t model;
    sim_arm_params_default(&model);
    const double cfgs[][2] = {{0.0, 1.2}, {0.7, 1.83}, {-1.3, 2.5}};
    const double tau[2] = {10.0, 3.0};
    double worst = 0.0, differ = 1e9;
    for (size_t k = 0; k < sizeof(cfgs) / sizeof(cfgs[0]); k++) {
        c.theta0[0] = cfgs[k][0];
        c.theta0[1] = cfgs[k][1];
        sim_arm_t a;
        assert_int_equal(sim_arm_init(&a, &c), 0);
        sim_arm_set_torque(&a, tau);
        sim_arm_step(&a);
        sim_arm_reading_t rd;
        sim_arm_read(&a, &rd);
        sim_arm_destroy(&a);
        const double zero[2] = {0.0, 0.0};
        double ref[2], mod[2];
        sim_arm_model_accel(&eq, cfgs[k], zero, tau, ref);
        sim_arm_model_accel(&model, cfgs[k], zero, tau, mod);
        const double hz = c.physics_hz;
        const double scale = fabs(ref[0]) + fabs(ref[1]);
        for (int i = 0; i < 2; i++) {
            const double e = fabs(rd.theta_dot[i] * hz - ref[i]) / scale;
            const double dm = fabs(rd.theta_dot[i] * hz - mod[i]) / scale;
            if (e > worst)
                worst = e;
            if (dm < differ && i == 1)
                differ = dm;
        }
    }
    print_message("plant vs its own M: worst %.2g (tol %.0e); vs the model's M: joint 3 at least "
                  "%.3f\n", worst, TOL_ACCEL_REL, differ);
    assert_true(worst < TOL_ACCEL_REL);
    assert_true(differ > 0.02);
}

static void test_encoder_quantises_to_exact_counts(void **state)
{
    (void)state;
    static const int bits[] = {8, 12, 16, 24};
    rng_t g = {0x9e3779b97f4a7c15ull};
    for (size_t b = 0; b < sizeof(bits) / sizeof(bits[0]); b++) {
        const double q = 2.0 * PI_D / (double)(1L << bits[b]);
        for (int n = 0; n < 20000; n++) {
            const double th = ((double)(rng_next(&g) >> 11) / 9007199254740992.0 - 0.5) * 40.0;
            const double y = sim_plant_quantise(th, bits[b]);
            const double cnt = round(th / q);
            assert_true(y == cnt * q);                      /* a whole count times 2 pi / 2^B */
            assert_true(fabs(y / q - cnt) < 1e-6);
            assert_true(fabs(y - th) <= 0.5 * q * (1.0 + 1e-12)); /* the nearest one */
        }
    }
    const double q8 = 2.0 * PI_D / 256.0;
    assert_true(sim_plant_quantise(0.6 * q8, 8) == q8);
    assert_true(sim_plant_quantise(0.4 * q8, 8) == 0.0);
    assert_true(sim_plant_quantise(-0.6 * q8, 8) == -q8);
    assert_true(sim_plant_quantise(2.0 * PI_D + 3.4 * q8, 8) == 259.0 * q8); /* unwrapped */
    assert_near(2.0 * PI_D / 65536.0, 9.587e-5, 1e-8);                       /* 16 bit */
    assert_true(sim_plant_quantise(0.123456789, 0) == 0.123456789);
}

/* The rate sensing: a step of the true rate reaches the output as 1 - e^(-t/tau) (updated
 * every physics step); the angles are quantised, the wrench gets the bias on x, y. */
static void test_sensor_rate_lag_step_and_reading(void **state)
{
    (void)state;
    sim_plant_t p;
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &p);
    p.wrench_noise = 0.0;
    const double h = 1e-4, tau = 0.5e-3;
    sim_sensor_t s;
    assert_int_equal(sim_sensor_init(&s, &p, h), 0);
    const double zero[2] = {0.0, 0.0};
    sim_sensor_reset(&s, zero);
    const double step[2] = {2.0, -3.0};
    sim_arm_reading_t truth, out;
    memset(&truth, 0, sizeof(truth));
    truth.theta[0] = 0.3;
    truth.theta[1] = 1.2;
    truth.wrench[0] = -5.0;
    truth.wrench[1] = 1.0;
    truth.wrench[2] = 0.25;
    double worst = 0.0;
    for (int n = 1; n <= 100; n++) {
        sim_sensor_step(&s, step);
        truth.theta_dot[0] = step[0];
        truth.theta_dot[1] = step[1];
        sim_sensor_read(&s, &truth, NULL, &out);
        const double g = -expm1(-n * h / tau);
        for (int i = 0; i < 2; i++) {
            const double e = fabs(out.theta_dot[i] - step[i] * g);
            if (e > worst)
                worst = e;
        }
    }
    print_message("rate lag: worst |rate - step (1 - e^-t/tau)| %.2g\n", worst);
    assert_true(worst < TOL_LAG);
    assert_true(out.theta[0] == sim_plant_quantise(0.3, 16) && out.theta[0] != 0.3);
    assert_true(out.theta[1] == sim_plant_quantise(1.2, 16));
    assert_true(out.wrench[0] == -5.0 + 0.1 && out.wrench[1] == 1.0 - 0.05);
    assert_true(out.wrench[2] == 0.25 && out.wrench[3] == 0.0);
    /* velocity lag 0 reads the true rate */
    p.velocity_lag_ms = 0.0;
    assert_int_equal(sim_sensor_init(&s, &p, h), 0);
    sim_sensor_read(&s, &truth, NULL, &out);
    assert_true(out.theta_dot[0] == 2.0 && out.theta_dot[1] == -3.0);
    /* the exact plant's sensing is the identity */
    sim_plant_preset(SIM_PLANT_EXACT, &p);
    assert_int_equal(sim_sensor_init(&s, &p, h), 0);
    sim_sensor_read(&s, &truth, NULL, &out);
    assert_memory_equal(&out, &truth, sizeof(out));
}

/* Noise draws N(0, sigma^2) per component from the caller's generator, after the bias. */
static void test_sensor_noise_is_deterministic_and_sized(void **state)
{
    (void)state;
    sim_plant_t p;
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &p);
    sim_sensor_t s;
    assert_int_equal(sim_sensor_init(&s, &p, 1e-4), 0);
    sim_rng_t g1, g2;
    sim_rng_seed(&g1, 3);
    sim_rng_seed(&g2, 3);
    sim_arm_reading_t truth, out;
    memset(&truth, 0, sizeof(truth));
    double sum = 0.0, sum2 = 0.0;
    const int n = 20000;
    for (int k = 0; k < n; k++) {
        sim_sensor_read(&s, &truth, &g1, &out);
        for (int i = 0; i < 6; i++) {
            const double want = (i == 0 ? 0.1 : i == 1 ? -0.05 : 0.0) + 0.05 * sim_rng_gauss(&g2);
            assert_true(out.wrench[i] == want);
        }
        sum += out.wrench[2];
        sum2 += out.wrench[2] * out.wrench[2];
    }
    const double sd = sqrt(sum2 / n - (sum / n) * (sum / n));
    assert_near(sd, 0.05, 0.05 * 0.03); /* 3 %: > 5 standard errors (0.5 %) */
}

/* Current loop: after a step of the command the reported motor torque is u (1 - e^(-t/tau))
 * at every physics step, and the joint rate from rest is reduced by exactly the lost impulse:
 * omega_lag / omega_direct = (t - tau (1 - e^(-t/tau))) / t. (The torque is small so that M
 * hardly changes over the 2 ms: the two arms move by different amounts, ~3e-6 rad, which
 * shifts M by ~1e-6 relative.) */
static void test_current_lag_step_response_and_impulse(void **state)
{
    (void)state;
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    const double tau_c = 0.3e-3, h = 1.0 / c.physics_hz;
    const double u[2] = {4.0, -1.2};
    sim_arm_t direct, lagged;
    assert_int_equal(sim_arm_init(&direct, &c), 0);
    c.current_lag_s = tau_c;
    assert_int_equal(sim_arm_init(&lagged, &c), 0);
    sim_arm_set_torque(&direct, u);
    sim_arm_set_torque(&lagged, u);
    sim_arm_reading_t rd, rl;
    sim_arm_read(&lagged, &rl);
    assert_true(rl.tau_applied[0] == 0.0); /* not yet: the current has to build up */
    sim_arm_read(&direct, &rd);
    assert_true(rd.tau_applied[0] == u[0]); /* without lag the torque is the command at once */
    double worst = 0.0;
    for (int n = 1; n <= 20; n++) {
        sim_arm_step(&direct);
        sim_arm_step(&lagged);
        sim_arm_read(&lagged, &rl);
        const double g = -expm1(-n * h / tau_c);
        for (int i = 0; i < 2; i++)
            if (fabs(rl.tau_applied[i] - u[i] * g) > worst)
                worst = fabs(rl.tau_applied[i] - u[i] * g);
    }
    sim_arm_read(&direct, &rd);
    const double t = 20 * h;
    const double want = (t + tau_c * expm1(-t / tau_c)) / t;
    print_message("current lag: worst |tau - u (1 - e^-t/tau)| %.2g N m; rate ratio %.7f, %.7f "
                  "(analytic %.7f)\n", worst, rl.theta_dot[0] / rd.theta_dot[0],
                  rl.theta_dot[1] / rd.theta_dot[1], want);
    assert_true(worst < TOL_LAG * 100.0);
    for (int i = 0; i < 2; i++)
        assert_near(rl.theta_dot[i] / rd.theta_dot[i], want, TOL_IMPULSE_REL);
    sim_arm_destroy(&direct);
    sim_arm_destroy(&lagged);
}

/* Coulomb friction, joint 1 alone (joint 3 held by a 50 N m friction, so M11 is constant and
 * there is no velocity coupling): below the friction torque the joint sticks; above it it
 * accelerates at (tau - fc sign) / M11 in the direction of tau; coasting it decelerates at
 * fc / M11 against its rate and stops without reversing or creeping. */
static void test_coulomb_friction_sticks_slides_and_stops(void **state)
{
    (void)state;
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    c.coulomb[0] = 0.5;
    c.coulomb[1] = SIM_ARM_COULOMB_MAX;
    double m[4];
    sim_arm_model_inertia(&c.p, c.theta0, m);
    const double h = 1.0 / c.physics_hz;
    sim_arm_t a;
    assert_int_equal(sim_arm_init(&a, &c), 0);
    sim_arm_reading_t r;
    const double below[2] = {0.45, 0.0};
    sim_arm_set_torque(&a, below);
    for (int n = 0; n < 1000; n++)
        sim_arm_step(&a);
    sim_arm_read(&a, &r);
    assert_true(fabs(r.theta_dot[0]) < 1e-9 && fabs(r.theta[0] - c.theta0[0]) < 1e-9);
    static const double taus[] = {2.0, -2.0};
    for (size_t k = 0; k < 2; k++) {
        sim_arm_reset(&a);
        const double tau[2] = {taus[k], 0.0};
        sim_arm_set_torque(&a, tau);
        for (int n = 0; n < 1000; n++)
            sim_arm_step(&a);
        sim_arm_read(&a, &r);
        const double acc = r.theta_dot[0] / (1000 * h);
        const double want = (taus[k] - copysign(0.5, taus[k])) / m[0];
        print_message("tau1 %+.1f N m: accel %.7f rad/s^2 (want %.7f), joint 3 rate %.1e\n",
                      taus[k], acc, want, r.theta_dot[1]);
        assert_near(acc, want, TOL_FRICTION_REL * fabs(want));
        assert_true(fabs(r.theta_dot[1]) < 1e-9);
    }
    /* coasting: 0.1 s of +2 N m, then no torque */
    sim_arm_reset(&a);
    const double push[2] = {2.0, 0.0}, none[2] = {0.0, 0.0};
    sim_arm_set_torque(&a, push);
    for (int n = 0; n < 1000; n++)
        sim_arm_step(&a);
    sim_arm_read(&a, &r);
    const double w0 = r.theta_dot[0];
    sim_arm_set_torque(&a, none);
    for (int n = 0; n < 1000; n++)
        sim_arm_step(&a);
    sim_arm_read(&a, &r);
    assert_near((r.theta_dot[0] - w0) / (1000 * h), -0.5 / m[0], TOL_FRICTION_REL * 0.5 / m[0]);
    const double stop_t = w0 * m[0] / 0.5; /* s: 3 s at the end of the 0.1 s push */
    for (int n = 0; n < (int)(stop_t / h) + 2000; n++)
        sim_arm_step(&a);
    sim_arm_read(&a, &r);
    const double th_stop = r.theta[0];
    assert_true(fabs(r.theta_dot[0]) < 1e-9);
    for (int n = 0; n < 5000; n++)
        sim_arm_step(&a);
    sim_arm_read(&a, &r);
    assert_true(fabs(r.theta[0] - th_stop) < 1e-12); /* no creep, no reversal */
    sim_arm_destroy(&a);
}

/* The extra tool mass sits beyond the sensor: in free space the sensor reads its inertial
 * force -(m_sensor_tool + tool_mass) a_tool (about 6x the bare tool's). */
static void test_tool_mass_inertial_force_on_the_sensor(void **state)
{
    (void)state;
    sim_arm_config_t c;
    sim_arm_config_default(&c);
    c.tool_mass = 0.25;
    c.theta0[0] = 0.4;
    c.theta0[1] = 1.5;
    sim_arm_t a;
    assert_int_equal(sim_arm_init(&a, &c), 0);
    const double tau[2] = {60.0, -20.0};
    sim_arm_set_torque(&a, tau);
    for (int n = 0; n < 200; n++)
        sim_arm_step(&a);
    const dReal *v = dBodyGetLinearVel(a.tool);
    const double v0[2] = {v[0], v[1]};
    sim_arm_step(&a);
    const double hz = c.physics_hz;
    const double acc[2] = {(v[0] - v0[0]) * hz, (v[1] - v0[1]) * hz};
    sim_arm_reading_t r;
    sim_arm_read(&a, &r);
    const double mt = SIM_ARM_TOOL_MASS + 0.25;
    print_message("tool accel %.2f m/s^2, sensor (%.4f, %.4f) N, -m a (%.4f, %.4f) N\n",
                  hypot(acc[0], acc[1]), r.wrench[0], r.wrench[1], -mt * acc[0], -mt * acc[1]);
    assert_true(hypot(acc[0], acc[1]) > 10.0);
    assert_near(r.wrench[0], -mt * acc[0], TOL_INERTIAL);
    assert_near(r.wrench[1], -mt * acc[1], TOL_INERTIAL);
    assert_true(fabs(r.wrench[2]) < 1e-6); /* its weight is tared */
    sim_arm_destroy(&a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_preset_is_the_model_exactly),
        cmocka_unit_test(test_identified_preset_has_the_listed_values),
        cmocka_unit_test(test_scale_outside_range_or_link_refused_with_reason),
        cmocka_unit_test(test_identified_arm_accelerates_as_the_plant_not_the_model),
        cmocka_unit_test(test_encoder_quantises_to_exact_counts),
        cmocka_unit_test(test_sensor_rate_lag_step_and_reading),
        cmocka_unit_test(test_sensor_noise_is_deterministic_and_sized),
        cmocka_unit_test(test_current_lag_step_response_and_impulse),
        cmocka_unit_test(test_coulomb_friction_sticks_slides_and_stops),
        cmocka_unit_test(test_tool_mass_inertial_force_on_the_sensor),
    };
    return cmocka_run_group_tests_name("sim_plant", tests, NULL, NULL);
}
