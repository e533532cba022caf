/*
 * test_arm_sim_agree.c - the arm exists twice: the firmware's fixed-point model
 * (firmware/arm/arm.c, arm_params_default / arm_gains_default) and the plant
 * (sim/sim_arm.c, sim_arm_params_default / sim_arm_config_default, double).
 * They must describe the same arm, or eq. (29)'s feedforward fights the plant.
 * This test links both and compares the parameters and the model they give.
 *
 * A real mismatch is large on this scale: 1 g of m2 moves M11 by ~0.3 g m^2 = 20 LSB,
 * 1 mm of lc2 by ~3e-3 kg m^2 = 200 LSB.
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

#include "arm/arm.h"
#include "../../sim/sim_arm.h"

/* A q16 parameter is the sim's decimal rounded to nearest. */
#define TOL_PARAM (0.5 * LSB)
/* arm_inertia's documented accuracy (arm.c: <= 4 LSB for the default parameters) against
 * the exact model; here the exact model is the sim's, with unrounded parameters, whose
 * rounding (<= 0.5 LSB each, weighted by lengths < 1 m) stays inside the same bound. */
#define TOL_M (4.0 * LSB)
/* arm_coriolis: <= 1 + 1.2 |v| LSB (arm.c), v the velocity product; +0.5 for the
 * parameter rounding scaled by |v|. */
#define TOL_C_CONST (1.0 * LSB)
#define TOL_C_PER_V (1.7 * LSB)
#define N_SWEEP 4001

static void test_link_parameters_agree_to_half_an_lsb(void **state)
{
    (void)state;
    arm_params_t fw;
    sim_arm_params_t sim;
    arm_params_default(&fw);
    sim_arm_params_default(&sim);
    assert_near(d(fw.l1), sim.l1, TOL_PARAM);
    assert_near(d(fw.l2), sim.l2, TOL_PARAM);
    assert_near(d(fw.m1), sim.m1, TOL_PARAM);
    assert_near(d(fw.m2), sim.m2, TOL_PARAM);
    assert_near(d(fw.lc1), sim.lc1, TOL_PARAM);
    assert_near(d(fw.lc2), sim.lc2, TOL_PARAM);
    assert_near(d(fw.i1), sim.i1, TOL_PARAM);
    assert_near(d(fw.i2), sim.i2, TOL_PARAM);
}

static void test_firmware_torque_limits_equal_the_simulated_motor_limits(void **state)
{
    (void)state;
    arm_gains_t g;
    sim_arm_config_t c;
    arm_gains_default(&g);
    sim_arm_config_default(&c);
    for (int i = 0; i < ARM_DOF; i++) {
        assert_near(d(g.tau_max[i]), c.tau_max[i], TOL_PARAM);
    }
}

static void test_firmware_inertia_matches_the_sim_model_over_theta3(void **state)
{
    (void)state;
    arm_params_t fw;
    sim_arm_params_t sim;
    fix_sat_t sat = { 0 };
    double worst = 0.0;
    arm_params_default(&fw);
    sim_arm_params_default(&sim);
    for (int k = 0; k < N_SWEEP; k++) {
        const double th3 = -PI_D + 2.0 * PI_D * k / (N_SWEEP - 1);
        const q16_t tq[ARM_DOF] = { q(0.3), q(th3) };
        const double td[SIM_ARM_DOF] = { d(tq[0]), d(tq[1]) };   /* the exact q16 angle */
        q16_t mq[4];
        double md[4];
        arm_inertia(&fw, tq, mq, &sat);
        sim_arm_model_inertia(&sim, td, md);
        for (int e = 0; e < 4; e++) {
            assert_near(d(mq[e]), md[e], TOL_M);
            worst = fmax(worst, fabs(d(mq[e]) - md[e]) / LSB);
        }
    }
    assert_int_equal(sat.count, 0);
    printf("firmware vs sim inertia: worst %.2f LSB\n", worst);
}

static void test_firmware_coriolis_matches_the_sim_model(void **state)
{
    (void)state;
    static const double rates[][2] = { { 0.0, 0.0 }, { 1.0, 0.0 }, { 0.0, 1.0 }, { -2.0, 3.0 },
                                       { 5.0, -5.0 }, { 10.0, 10.0 } };
    arm_params_t fw;
    sim_arm_params_t sim;
    fix_sat_t sat = { 0 };
    arm_params_default(&fw);
    sim_arm_params_default(&sim);
    for (size_t r = 0; r < sizeof rates / sizeof rates[0]; r++) {
        for (int k = 0; k < 721; k++) {
            const double th3 = -PI_D + 2.0 * PI_D * k / 720.0;
            const q16_t tq[ARM_DOF] = { 0, q(th3) };
            const q16_t wq[ARM_DOF] = { q(rates[r][0]), q(rates[r][1]) };
            const double td[SIM_ARM_DOF] = { 0.0, d(tq[1]) };
            const double wd[SIM_ARM_DOF] = { d(wq[0]), d(wq[1]) };
            const double v[2] = { fabs(wd[1] * (2.0 * wd[0] + wd[1])), wd[0] * wd[0] };
            q16_t cq[ARM_DOF];
            double cd[SIM_ARM_DOF];
            arm_coriolis(&fw, tq, wq, cq, &sat);
            sim_arm_model_coriolis(&sim, td, wd, cd);
            for (int i = 0; i < ARM_DOF; i++) {
                assert_near(d(cq[i]), cd[i], TOL_C_CONST + TOL_C_PER_V * v[i]);
            }
        }
    }
    assert_int_equal(sat.count, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_link_parameters_agree_to_half_an_lsb),
        cmocka_unit_test(test_firmware_torque_limits_equal_the_simulated_motor_limits),
        cmocka_unit_test(test_firmware_inertia_matches_the_sim_model_over_theta3),
        cmocka_unit_test(test_firmware_coriolis_matches_the_sim_model),
    };
    return cmocka_run_group_tests_name("arm_sim_agree", tests, NULL, NULL);
}
