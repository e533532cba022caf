/*
 * test_sim_wrist.c - the passive Stewart wrist in ODE (sim/sim_wrist.c) on a base held by the
 * world: the accommodation measured from steady twists under known constant pushes equals the
 * one commanded through the firmware's synthesis (firmware/wrist: A_t -> eq. (17) A_j -> eqs.
 * (2)-(3) dampers -> the 66-element network); the implicit damper is stable and monotone for
 * damping far beyond the explicit limit; end stops hold the platform; the leg Jacobian equals
 * the firmware's at the nominal pose.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "../../sim/sim_wrist.h"
#include "wrist/wrist.h"

#define H 1e-4   /* s: the sim's 10 kHz physics step */
/* Measured vs commanded A_t, relative to the largest entry of its 3 x 3 block (translation,
 * rotation; the coupling blocks relative to sqrt(max_trans max_rot)): q16 rounding of A_j
 * (0.5 LSB of 0.04 m/(N s) entries, amplified by |J^-1|^2 ~ 100 in the rotational block),
 * the platform moving 0.04 mm / 0.4 mrad during the push (J changes by ~1e-3), the settling
 * tail e^-8: 1 % stated. */
#define TOL_AT_REL 0.01

typedef struct {
    dWorldID world;
    dBodyID base;
    dJointID hold;
    sim_wrist_t w;
} rig_t;

static void rig_init(rig_t *r, const sim_net_t *net)
{
    r->world = dWorldCreate();
    dWorldSetGravity(r->world, 0, 0, -9.81);
    r->base = dBodyCreate(r->world);
    dMass m;
    dMassSetSphereTotal(&m, 1.0, 0.05);
    dBodySetMass(r->base, &m);
    dBodySetPosition(r->base, 0.3, 0.2, 0.0);
    r->hold = dJointCreateFixed(r->world, 0);
    dJointAttach(r->hold, r->base, 0);
    dJointSetFixed(r->hold);
    const double mount[3] = { 0, 0, 0.06 };
    assert_int_equal(sim_wrist_init(&r->w, r->world, r->base, mount, net, H), 0);
}

static void rig_free(rig_t *r)
{
    sim_wrist_destroy(&r->w);
    dWorldDestroy(r->world);
}

static void rig_step(rig_t *r, int n)
{
    for (int i = 0; i < n; i++) {
        sim_wrist_pre_step(&r->w);
        dWorldStep(r->world, H);
    }
}

static int ode_setup(void **state)
{
    (void)state;
    dInitODE2(0);
    return 0;
}

static int ode_teardown(void **state)
{
    (void)state;
    dCloseODE();
    return 0;
}

/* the firmware's design of diag(at) at centre t -> network (binary64) */
static void design(const double at_diag[6], const double t[3], sim_net_t *net, double at_cmd[36])
{
    wrist_stewart_geom_t g;
    wrist_stewart_nominal(&g);
    q16_t jleg[36], joff[36], at[36] = { 0 };
    const q16_t tq[3] = { q(t[0]), q(t[1]), q(t[2]) };
    assert_int_equal(wrist_jac_stewart_geom(&g, jleg, NULL), WRIST_OK);
    assert_int_equal(wrist_jac_task_offset(6, tq, joff, NULL), 0);
    for (int i = 0; i < 6; i++)
        at[i * 6 + i] = q(at_diag[i]);
    wrist_design_t dsg;
    assert_int_equal(wrist_design(jleg, joff, at, 6, &dsg, NULL), WRIST_OK);
    memset(net, 0, sizeof *net);
    net->n = 6;
    for (int i = 0; i < 6; i++) {
        net->own[i] = d(dsg.dampers.own[i]);
        for (int k = i + 1; k < 6; k++) {
            net->parallel[i][k] = d(dsg.dampers.parallel[i][k]);
            net->cross[i][k] = d(dsg.dampers.cross[i][k]);
        }
    }
    for (int i = 0; i < 36; i++)
        at_cmd[i] = d(at[i]);
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static void jacobian_matches_firmware(void **state)
{
    (void)state;
    const double at[6] = { 0.05, 0.05, 0.015, 20, 20, 12 }, t[3] = { 0, 0, 0.001 };
    sim_net_t net;
    double cmd[36];
    design(at, t, &net, cmd);
    rig_t r;
    rig_init(&r, &net);
    double j[36];
    sim_wrist_jacobian(&r.w, j);
    wrist_stewart_geom_t g;
    wrist_stewart_nominal(&g);
    q16_t jq[36];
    wrist_jac_stewart_geom(&g, jq, NULL);
    for (int i = 0; i < 36; i++)
        /* q16 attachment points carry ~1 LSB = 1.5e-5 m on legs of 0.06 m: 2.5e-4 in a direction */
        assert_near(j[i], d(jq[i]), 4e-4);
    rig_free(&r);
}

static void measured_accommodation_equals_commanded(void **state)
{
    (void)state;
    const double at[6] = { 0.05, 0.05, 0.015, 20, 20, 12 }, t[3] = { 0, 0, 0.001 };
    sim_net_t net;
    double cmd[36], meas[36];
    design(at, t, &net, cmd);
    rig_t r;
    rig_init(&r, &net);
    /* push magnitudes: 0.02 N (v ~ 1 mm/s), 5e-4 N m (w ~ 0.01 rad/s) */
    const double mag[6] = { 0.02, 0.02, 0.02, 5e-4, 5e-4, 5e-4 };
    for (int k = 0; k < 6; k++) {
        sim_wrist_reset(&r.w);
        double wt[6] = { 0 }, wp[6];
        wt[k] = mag[k];
        /* wrench at t -> at {p}: tau_p = tau_t + t x f */
        double txf[3];
        cross3(t, wt, txf);
        for (int c = 0; c < 3; c++) {
            wp[c] = wt[c];
            wp[3 + c] = wt[3 + c] + txf[c];
        }
        sim_wrist_set_push(&r.w, wp);
        rig_step(&r, 400);
        double tw[6], txw[3];
        sim_wrist_relative_twist(&r.w, tw);
        cross3(t, &tw[3], txw);
        for (int c = 0; c < 3; c++)
            tw[c] -= txw[c];   /* twist at t: v_t = v_p - t x w */
        for (int i = 0; i < 6; i++)
            meas[i * 6 + k] = tw[i] / mag[k];
    }
    double mt = 0, mr = 0;
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) {
            mt = fmax(mt, fabs(cmd[i * 6 + k]));
            mr = fmax(mr, fabs(cmd[(3 + i) * 6 + 3 + k]));
        }
    double worst = 0;
    for (int i = 0; i < 6; i++)
        for (int k = 0; k < 6; k++) {
            const double scale = (i < 3 && k < 3) ? mt : (i >= 3 && k >= 3) ? mr : sqrt(mt * mr);
            const double e = fabs(meas[i * 6 + k] - cmd[i * 6 + k]) / scale;
            worst = fmax(worst, e);
            if (e > TOL_AT_REL)
                fail_msg("A_t[%d][%d] measured %.6g, commanded %.6g (rel %.3g)", i, k, meas[i * 6 + k],
                         cmd[i * 6 + k], e);
        }
    print_message("sim wrist: measured vs commanded A_t, worst relative error %.3g (diag meas %.5g %.5g %.5g %.5g %.5g %.5g)\n",
                  worst, meas[0], meas[7], meas[14], meas[21], meas[28], meas[35]);
    /* the analytic realised A_t at the final pose agrees as well */
    double real[36];
    assert_int_equal(sim_wrist_realised_at(&r.w, t, real), 0);
    for (int i = 0; i < 6; i++)
        assert_near(real[i * 6 + i], cmd[i * 6 + i], TOL_AT_REL * (i < 3 ? mt : mr));
    rig_free(&r);
}

static void stiff_damping_implicit_stable(void **state)
{
    (void)state;
    /* A_j = 1e-4 I: leg damping 1e4 N s/m, h lambda(M^-1 C) ~ 1e-4 * 1e4 / 0.1 * ~2 = 20 >> 2 */
    sim_net_t net;
    memset(&net, 0, sizeof net);
    net.n = 6;
    for (int i = 0; i < 6; i++)
        net.own[i] = 1e-4;
    rig_t r;
    rig_init(&r, &net);
    dBodySetLinearVel(r.w.plat, 0.1, -0.05, 0.02);
    dBodySetAngularVel(r.w.plat, 1.0, 0.5, -2.0);
    double prev = INFINITY;
    for (int s = 0; s < 2000; s++) {
        rig_step(&r, 1);
        double tw[6];
        sim_wrist_relative_twist(&r.w, tw);
        double e = 0;
        for (int i = 0; i < 6; i++) {
            assert_true(isfinite(tw[i]));
            e += tw[i] * tw[i];
        }
        assert_true(e <= prev * (1.0 + 1e-9) + 1e-30);   /* monotone: no overshoot */
        prev = e;
    }
    assert_true(prev < 1e-12);
    rig_free(&r);
}

static void end_stop_holds_platform(void **state)
{
    (void)state;
    const double at[6] = { 0.05, 0.05, 0.015, 20, 20, 12 }, t[3] = { 0, 0, 0.001 };
    sim_net_t net;
    double cmd[36];
    design(at, t, &net, cmd);
    rig_t r;
    rig_init(&r, &net);
    const double push[6] = { 0, 0, -20.0, 0, 0, 0 };   /* 20 N down: 1 m/s without stops */
    sim_wrist_set_push(&r.w, push);
    rig_step(&r, 5000);
    double pose[6];
    sim_wrist_pose(&r.w, pose);
    assert_true(r.w.stops > 0);
    /* stroke 10 mm plus the stop's give 20 N / (k 2e4 N/m * ~6 legs' share): < 15 mm */
    assert_true(fabs(pose[2]) < 0.015);
    for (int i = 0; i < 6; i++)
        assert_true(isfinite(pose[i]));
    rig_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(jacobian_matches_firmware),
        cmocka_unit_test(measured_accommodation_equals_commanded),
        cmocka_unit_test(stiff_damping_implicit_stable),
        cmocka_unit_test(end_stop_holds_platform),
    };
    return cmocka_run_group_tests_name("sim_wrist", tests, ode_setup, ode_teardown);
}
