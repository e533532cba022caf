/*
 * test_sim_wall.c - the wall: the N/m, N s/m -> ERP/CFM conversion, and the contact as the
 * ODE arm feels it at 10 kHz (steady depth F/K, the sensor reading, Coulomb friction at the
 * wall, the implicit-Euler spring-damper dynamics, one-sidedness, the penetration ground truth)
 * and with a PD joint controller at 1 kHz sampling with a one-period delay on the identified
 * plant (its sensing chain included).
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
#include "../../sim/sim_plant.h"
#include "../../sim/sim_wall.h"

/* Tolerances (stated once, used below). */
#define TOL_ERP_CFM_REL 1e-15    /* pure formula: a few ulp */
#define TOL_DEPTH_REL 2e-3       /* settled depth vs F/K (J changes by ~1e-4 over the depth) */
#define TOL_FORCE_REL 2e-3       /* settled normal force and sensor reading vs F */
#define TOL_KP_REL 1e-6          /* normal force vs K * depth once settled (lambda = K p) */
#define TOL_STICK_M 1e-6         /* tangential creep while friction holds, over 0.2 s */
#define TOL_SLIDE_MU_REL 1e-2    /* sliding friction force vs mu N */
#define TOL_RECURRENCE 0.005     /* |p_ode - p_ref| / (F/K) over the first 0.1 s */

#define TH1 0.3
#define TH3 1.83 /* 105 deg: the wall region of docs/arm.md */

static void jacobian(const sim_arm_params_t *p, const double th[2], double j[4])
{
    const double s1 = sin(th[0]), c1 = cos(th[0]);
    const double s13 = sin(th[0] + th[1]), c13 = cos(th[0] + th[1]);
    j[0] = -p->l1 * s1 - p->l2 * s13;
    j[1] = -p->l2 * s13;
    j[2] = p->l1 * c1 + p->l2 * c13;
    j[3] = p->l2 * c13;
}

/* tau = J^T f: the motors push on the environment with f (N, world x, y) at the end point. */
static void jt(const sim_arm_params_t *p, const double th[2], const double f[2], double tau[2])
{
    double j[4];
    jacobian(p, th, j);
    tau[0] = j[0] * f[0] + j[2] * f[1];
    tau[1] = j[1] * f[0] + j[3] * f[1];
}

/* Endpoint mass along x with y held (Lambda_xx, Lambda = (J M^-1 J^T)^-1), kg. */
static double mass_x(const sim_arm_params_t *p, const double th[2])
{
    double m[4], j[4];
    sim_arm_model_inertia(p, th, m);
    jacobian(p, th, j);
    const double det = m[0] * m[3] - m[1] * m[2];
    const double mi[4] = {m[3] / det, -m[1] / det, -m[2] / det, m[0] / det};
    double a[4]; /* J M^-1 */
    a[0] = j[0] * mi[0] + j[1] * mi[2];
    a[1] = j[0] * mi[1] + j[1] * mi[3];
    a[2] = j[2] * mi[0] + j[3] * mi[2];
    a[3] = j[2] * mi[1] + j[3] * mi[3];
    const double g[4] = {a[0] * j[0] + a[1] * j[1], a[0] * j[2] + a[1] * j[3],
                         a[2] * j[0] + a[3] * j[1], a[2] * j[2] + a[3] * j[3]};
    return g[3] / (g[0] * g[3] - g[1] * g[2]);
}

typedef sim_fixture_t fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    sim_fixture_reset(&f);
    f.cfg.theta0[0] = TH1;
    f.cfg.theta0[1] = TH3;
    f.cfg.wall_enabled = 1;
    sim_wall_config_default(&f.cfg.wall);
    double e[2];
    sim_arm_model_endpoint(&f.cfg.p, f.cfg.theta0, e);
    f.cfg.wall.x = e[0]; /* touching at rest */
    *state = &f;
    return 0;
}

static void test_erp_cfm_match_the_implicit_euler_formulas(void **state)
{
    (void)state;
    static const double cases[][3] = {{2e5, 200.0, 1e-4}, {1e8, 0.0, 1e-4}, {1e3, 1e5, 1e-3},
                                      {5e4, 50.0, 1e-5}, {1.0, 0.0, 1e-6}};
    for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
        const double K = cases[k][0], C = cases[k][1], h = cases[k][2];
        double erp = -1.0, cfm = -1.0;
        assert_int_equal(sim_contact_erp_cfm(K, C, h, &erp, &cfm), 0);
        assert_near(erp, h * K / (h * K + C), TOL_ERP_CFM_REL * erp);
        assert_near(cfm, 1.0 / (h * K + C), TOL_ERP_CFM_REL * cfm);
        assert_true(cfm > 0.0 && erp > 0.0 && erp <= 1.0);
        /* and back: the spring and damper they stand for (ODE manual) */
        assert_near(erp / (h * cfm), K, 1e-12 * K);
        assert_near((1.0 - erp) / cfm, C, 1e-9 * (C + 1.0));
    }
    double erp, cfm;
    assert_int_equal(sim_contact_erp_cfm(2e5, 200.0, 1e-4, &erp, &cfm), 0);
    assert_near(erp, 20.0 / 220.0, 1e-15);
    assert_near(cfm, 1.0 / 220.0, 1e-15);
    static const double bad[][3] = {{0.0, 200.0, 1e-4}, {-1.0, 200.0, 1e-4},
                                    {2e5, -1.0, 1e-4},  {2e5, 200.0, 0.0},
                                    {2e5, 200.0, -1e-4}, {NAN, 200.0, 1e-4},
                                    {2e5, INFINITY, 1e-4}, {INFINITY, 0.0, 1e-4},
                                    {2e5, 200.0, NAN},  {0.0, 0.0, 1e-4}};
    for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        erp = cfm = 7.0;
        assert_int_equal(sim_contact_erp_cfm(bad[k][0], bad[k][1], bad[k][2], &erp, &cfm), -1);
        assert_true(erp == 7.0 && cfm == 7.0); /* untouched */
    }
}

static void test_config_ranges(void **state)
{
    (void)state;
    sim_wall_config_t c;
    sim_wall_config_default(&c);
    assert_true(c.stiffness == 2e5 && c.damping == 50.0 && c.friction == 0.2 &&
                c.max_penetration == 0.01);
    assert_true(sim_wall_config_valid(&c));
    const sim_wall_config_t ok = c;
    c.stiffness = 0.0;
    assert_false(sim_wall_config_valid(&c));
    c = ok, c.stiffness = 1.1e8;
    assert_false(sim_wall_config_valid(&c));
    c = ok, c.damping = -1.0;
    assert_false(sim_wall_config_valid(&c));
    c = ok, c.friction = 2.5;
    assert_false(sim_wall_config_valid(&c));
    c = ok, c.max_penetration = 0.0;
    assert_false(sim_wall_config_valid(&c));
    c = ok, c.x = NAN;
    assert_false(sim_wall_config_valid(&c));
}

/* Away from the wall nothing happens: no contact joint, no force, depth 0. */
static void test_no_contact_in_free_space(void **state)
{
    fixture_t *f = *state;
    f->cfg.wall.x += 0.05;
    sim_fixture_start(f);
    sim_fixture_steps(&f->arm, 100);
    const sim_wall_t *w = sim_arm_wall(&f->arm);
    assert_non_null(w);
    assert_int_equal((int)w->contact_steps, 0);
    assert_true(w->depth == 0.0 && w->max_depth == 0.0 && w->normal_force == 0.0);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_true(fabs(r.wrench[0]) < 1e-9 && fabs(r.wrench[1]) < 1e-9);
}

/* Run the constant push F (N, +x) from touching at rest for n steps; returns the wall. */
static const sim_wall_t *push(fixture_t *f, double fx, double fy, int n)
{
    const double fv[2] = {fx, fy};
    double tau[2];
    jt(&f->cfg.p, f->cfg.theta0, fv, tau);
    assert_int_equal(sim_arm_set_torque(&f->arm, tau), 0);
    sim_fixture_steps(&f->arm, n);
    return sim_arm_wall(&f->arm);
}

/* The arm pushes with F = 20 N along +x through its motors (tau = J^T F): after 1 s the tool
 * sits at depth F/K, the contact's normal force is K depth = F, and the sensor reads the force
 * of the environment on the arm: -F along x. The friction holds the tangential residual. */
static void test_constant_push_settles_at_f_over_k_and_sensor_reads_minus_f(void **state)
{
    fixture_t *f = *state;
    static const double ks[] = {2e5, 1e6, 5e4};
    for (size_t k = 0; k < sizeof(ks) / sizeof(ks[0]); k++) {
        f->cfg.wall.stiffness = ks[k];
        f->cfg.wall.damping = 200.0;   /* settles within the 1 s (the 50 N s/m default rings longer) */
        sim_fixture_start(f);
        const double F = 20.0, K = ks[k];
        const sim_wall_t *w = push(f, F, 0.0, 10000);
        sim_arm_reading_t r;
        sim_arm_read(&f->arm, &r);
        print_message("K %.0e N/m: depth %.6e m (F/K %.6e), normal force %.6f N, sensor "
                      "(%.6f, %.6f) N, friction %.2e N, max depth %.3e m\n",
                      K, w->depth, F / K, w->normal_force, r.wrench[0], r.wrench[1],
                      w->friction_force, w->max_depth);
        assert_true(w->in_contact);
        assert_near(w->depth, F / K, TOL_DEPTH_REL * F / K);
        assert_near(w->normal_force, F, TOL_FORCE_REL * F);
        assert_near(w->normal_force, K * w->depth, TOL_KP_REL * F);
        assert_near(r.wrench[0], -F, TOL_FORCE_REL * F);
        assert_true(fabs(r.wrench[1]) < TOL_FORCE_REL * F);
        assert_true(fabs(r.wrench[2]) < 1e-6);
        /* the first push overshoots (little damping): deeper than F/K, below 2 F/K */
        assert_true(w->max_depth > 1.2 * F / K && w->max_depth < 2.0 * F / K);
        /* in contact from the first or second step on (touching: depth 0 +- round-off) */
        assert_true(w->contact_steps + 1 >= f->arm.steps);
        /* the arm is at rest: all of the motors' work went into the wall's spring */
        assert_true(sim_arm_kinetic_energy(&f->arm) < 1e-9);
    }
}

/* Friction at the wall: pressed with 20 N, a tangential push of half mu N is held (no creep),
 * one of 1.5 mu N slides with the friction force mu N opposing the motion. */
static void test_friction_holds_below_mu_n_and_slides_above(void **state)
{
    fixture_t *f = *state;
    const double F = 20.0, mu = f->cfg.wall.friction;
    sim_fixture_start(f);
    push(f, F, 0.0, 10000);
    const double y0 = dBodyGetPosition(f->arm.tool)[1];
    const sim_wall_t *w = push(f, F, 0.5 * mu * F, 2000);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    const double creep = fabs(dBodyGetPosition(f->arm.tool)[1] - y0);
    print_message("tangential %.1f N (mu N %.1f): creep %.2e m, friction %.4f N, sensor y %.4f\n",
                  0.5 * mu * F, mu * F, creep, w->friction_force, r.wrench[1]);
    assert_true(creep < TOL_STICK_M);
    assert_near(w->friction_force, -0.5 * mu * F, TOL_FORCE_REL * F);
    assert_near(r.wrench[1], -0.5 * mu * F, TOL_FORCE_REL * F);

    w = push(f, F, 1.5 * mu * F, 500);
    const double moved = dBodyGetPosition(f->arm.tool)[1] - y0;
    const double vy = dBodyGetLinearVel(f->arm.tool)[1];
    print_message("tangential %.1f N: slid %.3e m in 0.05 s, v_y %.3f m/s, friction %.4f N, "
                  "normal %.4f N, ratio %.5f\n",
                  1.5 * mu * F, moved, vy, w->friction_force, w->normal_force,
                  -w->friction_force / w->normal_force);
    assert_true(moved > 1e-4 && vy > 0.0);
    assert_true(w->in_contact);
    assert_near(-w->friction_force, mu * w->normal_force, TOL_SLIDE_MU_REL * mu * w->normal_force);
}

/* 1-DOF reference of the contact: implicit Euler of m p'' = F - K p - C p' (the ODE soft
 * contact with ERP/CFM of sim_contact_erp_cfm), contact only while p >= 0 at a step's start. */
static double reference_depth(double m, double K, double C, double F, double h, int n,
                              double *pmax)
{
    double p = 0.0, u = 0.0;
    *pmax = 0.0;
    for (int k = 0; k < n; k++) {
        if (p >= 0.0)
            u = (u + h / m * (F - K * p)) / (1.0 + h / m * (h * K + C));
        else
            u += h / m * F;
        p += h * u;
        if (p > *pmax)
            *pmax = p;
    }
    return p;
}

/* The wall's dynamics are the implicit-Euler spring-damper of its ERP/CFM: the penetration of
 * the arm pushed from touching follows the 1-DOF recurrence with the end point's mass along x,
 * for little, strong and no damping. The arm is turned (theta1) so that x is a principal axis
 * of its end-point mobility J M^-1 J^T: a push along x then accelerates it along x only, and
 * the x motion is a 1-DOF system of mass 1 / (J M^-1 J^T)_xx. */
static void test_contact_dynamics_follow_the_spring_damper(void **state)
{
    fixture_t *f = *state;
    f->cfg.wall.friction = 0.0; /* nothing along y */
    double m[4], j[4];
    const double th0[2] = {0.0, TH3};
    sim_arm_model_inertia(&f->cfg.p, th0, m);
    jacobian(&f->cfg.p, th0, j);
    const double det = m[0] * m[3] - m[1] * m[2];
    const double mi[4] = {m[3] / det, -m[1] / det, -m[2] / det, m[0] / det};
    const double a[4] = {j[0] * mi[0] + j[1] * mi[2], j[0] * mi[1] + j[1] * mi[3],
                         j[2] * mi[0] + j[3] * mi[2], j[2] * mi[1] + j[3] * mi[3]};
    const double gxx = a[0] * j[0] + a[1] * j[1], gxy = a[0] * j[2] + a[1] * j[3];
    const double gyy = a[2] * j[2] + a[3] * j[3];
    f->cfg.theta0[0] = -0.5 * atan2(2.0 * gxy, gxx - gyy); /* principal axis onto x */
    double e[2];
    sim_arm_model_endpoint(&f->cfg.p, f->cfg.theta0, e);
    f->cfg.wall.x = e[0];
    static const double cs[] = {200.0, 2000.0, 0.0};
    const double F = 20.0, K = f->cfg.wall.stiffness, h = 1.0 / f->cfg.physics_hz;
    const double mx = mass_x(&f->cfg.p, f->cfg.theta0);
    for (size_t k = 0; k < sizeof(cs) / sizeof(cs[0]); k++) {
        f->cfg.wall.damping = cs[k];
        sim_fixture_start(f);
        double worst = 0.0, pmax_ode = 0.0, pmax_ref = 0.0;
        const double fv[2] = {F, 0.0};
        double tau[2];
        jt(&f->cfg.p, f->cfg.theta0, fv, tau);
        sim_arm_set_torque(&f->arm, tau);
        for (int n = 1; n <= 1000; n++) {
            sim_arm_step(&f->arm);
            const double p = dBodyGetPosition(f->arm.tool)[0] - f->cfg.wall.x;
            double pm;
            const double pr = reference_depth(mx, K, cs[k], F, h, n, &pm);
            if (fabs(p - pr) > worst)
                worst = fabs(p - pr);
            if (p > pmax_ode)
                pmax_ode = p;
            pmax_ref = pm;
        }
        const double zeta = cs[k] / (2.0 * sqrt(K * mx));
        print_message("C %.0f N s/m (zeta %.3f, m_x %.3f kg): peak depth %.4e m (reference "
                      "%.4e), worst |p - p_ref| %.2e m = %.2f %% of F/K\n",
                      cs[k], zeta, mx, pmax_ode, pmax_ref, worst, 100.0 * worst / (F / K));
        assert_true(worst < TOL_RECURRENCE * F / K);
        assert_near(pmax_ode, pmax_ref, TOL_RECURRENCE * F / K);
    }
}

/* The wall pushes, never pulls: pulled away, the tool leaves and the force drops to zero. */
static void test_wall_does_not_pull(void **state)
{
    fixture_t *f = *state;
    sim_fixture_start(f);
    push(f, 20.0, 0.0, 5000);
    const sim_wall_t *w = push(f, -5.0, 0.0, 2000);
    assert_false(w->in_contact);
    assert_true(w->normal_force == 0.0 && w->depth == 0.0);
    assert_true(dBodyGetPosition(f->arm.tool)[0] < f->cfg.wall.x - 1e-3);
    assert_true(w->max_depth > 1e-4); /* the maximum is remembered */
    const uint64_t n = w->contact_steps;
    sim_fixture_steps(&f->arm, 10);
    assert_true(w->contact_steps == n);
}

/* Ground truth of a hard push: the depth is the real one for a soft wall too (lambda = K p),
 * so the caller's --wall-max-penetration check sees it (here ~0.012 m for 120 N on 1e4 N/m,
 * beyond the default limit of 0.01 m). */
static void test_soft_wall_depth_is_reported_for_the_penetration_limit(void **state)
{
    fixture_t *f = *state;
    f->cfg.wall.stiffness = 1e4;
    f->cfg.wall.damping = 500.0;
    sim_fixture_start(f);
    const sim_wall_t *w = push(f, 120.0, 0.0, 20000); /* 2 s: the slow overdamped pole */
    print_message("120 N on 1e4 N/m: depth %.5f m, max %.5f m, normal force %.3f N\n", w->depth,
                  w->max_depth, w->normal_force);
    assert_true(w->max_depth > w->cfg.max_penetration);
    assert_near(w->depth, dBodyGetPosition(f->arm.tool)[0] - f->cfg.wall.x, 1e-15);
    assert_near(w->normal_force, w->cfg.stiffness * w->depth, TOL_KP_REL * 120.0);
    assert_near(w->normal_force, 120.0, 0.02 * 120.0); /* J turns by ~1 % over 1.2 cm */
}

/* The wall with the arm on it under 1 kHz control: a joint PD (the firmware's gains) sampled
 * every 1 ms, the torque of state n applied in period n + 1, on the identified plant with its
 * sensing (16-bit angles, lagged rates, current lag, Coulomb friction, extra tool mass). The
 * reference is the contact configuration offset by Kp^-1 J^T (F, 0): the servo presses with
 * F = 10 N along the wall normal once the tool is on the wall, after 2 mm of free approach.
 * It must settle on the wall without chatter: the last 0.5 s of 3 s stay in contact with a
 * normal-force spread below 0.05 N; the settled normal force is F up to what the joints'
 * stiction can hold (J^-T of +-0.5, +-0.2 N m, +10 %); the statics balance: each joint's
 * |tau_servo + (J^T f_wall)_i| <= Coulomb_i + Kp_i q / 2 (q the encoder count) + 1e-3 N m. */
static void test_pd_at_1khz_with_delay_settles_on_the_wall(void **state)
{
    fixture_t *f = *state;
    sim_plant_t plant;
    sim_plant_preset(SIM_PLANT_IDENTIFIED, &plant);
    assert_int_equal(sim_plant_arm_config(&plant, &f->cfg, NULL, 0), 0);
    double e[2];
    sim_arm_model_endpoint(&f->cfg.p, f->cfg.theta0, e);
    f->cfg.wall.x = e[0] + 0.002; /* 2 mm of free approach */
    f->cfg.wall.friction = 0.5;   /* holds the small tangential servo residual */
    sim_fixture_start(f);
    sim_sensor_t sens;
    assert_int_equal(sim_sensor_init(&sens, &plant, 1.0 / f->cfg.physics_hz), 0);
    sim_rng_t rng;
    sim_rng_seed(&rng, 1);
    const double kp[2] = {400.0, 200.0}, kv[2] = {40.0, 15.0};
    /* theta_c: touching (one Newton step of 2 mm along +x); theta_d = theta_c + Kp^-1 J^T F */
    const double F = 10.0;
    double j[4];
    jacobian(&f->cfg.p, f->cfg.theta0, j);
    const double det = j[0] * j[3] - j[1] * j[2];
    const double dx = 0.002;
    const double thc[2] = {f->cfg.theta0[0] + j[3] * dx / det,
                           f->cfg.theta0[1] - j[2] * dx / det};
    const double fv[2] = {F, 0.0};
    double tf[2];
    jt(&f->cfg.p, thc, fv, tf);
    const double thd[2] = {thc[0] + tf[0] / kp[0], thc[1] + tf[1] / kp[1]};
    double held[2] = {0.0, 0.0};
    double fmin = 1e9, fmax = -1e9;
    int out_of_contact_late = 0;
    const int periods = 3000, per = (int)(f->cfg.physics_hz / 1000.0);
    sim_arm_reading_t r;
    for (int n = 0; n < periods; n++) {
        sim_arm_read(&f->arm, &r);
        sim_sensor_read(&sens, &r, &rng, &r);
        const double tau[2] = {kp[0] * (thd[0] - r.theta[0]) - kv[0] * r.theta_dot[0],
                               kp[1] * (thd[1] - r.theta[1]) - kv[1] * r.theta_dot[1]};
        sim_arm_set_torque(&f->arm, held); /* period n runs with the answer to state n-1 */
        held[0] = tau[0];
        held[1] = tau[1];
        for (int k = 0; k < per; k++) {
            sim_arm_step(&f->arm);
            double rate[2];
            sim_arm_joint_rates(&f->arm, rate);
            sim_sensor_step(&sens, rate);
        }
        const sim_wall_t *w = sim_arm_wall(&f->arm);
        assert_true(w->depth < w->cfg.max_penetration);
        if (n >= periods - 500) {
            out_of_contact_late += !w->in_contact;
            if (w->normal_force < fmin)
                fmin = w->normal_force;
            if (w->normal_force > fmax)
                fmax = w->normal_force;
        }
    }
    const sim_wall_t *w = sim_arm_wall(&f->arm);
    sim_arm_read(&f->arm, &r); /* the true state */
    jacobian(&f->cfg.p, r.theta, j);
    const double dj = j[0] * j[3] - j[1] * j[2];
    /* the force the joints' stiction can hold at the wall: |(J^-T tau_c)_x| over the signs */
    double hold = 0.0;
    for (int sgn = 0; sgn < 4; sgn++) {
        const double c0 = (sgn & 1 ? 1.0 : -1.0) * plant.coulomb[0];
        const double c1 = (sgn & 2 ? 1.0 : -1.0) * plant.coulomb[1];
        const double fx = fabs((j[3] * c0 - j[1] * c1) / dj);
        if (fx > hold)
            hold = fx;
    }
    const double q = ldexp(2.0 * PI_D, -plant.encoder_bits);
    const double fw[2] = {-w->normal_force, w->friction_force}; /* wall on the tool */
    double twall[2];
    jt(&f->cfg.p, r.theta, fw, twall);
    print_message("PD on the wall: normal force %.3f N (servo F %.1f N, stiction can hold "
                  "%.3f N), friction %.3f N, spread %.2e N over the last 0.5 s, depth %.3e m, "
                  "max %.3e m, %d periods out of contact late\n",
                  w->normal_force, F, hold, w->friction_force, fmax - fmin, w->depth,
                  w->max_depth, out_of_contact_late);
    assert_int_equal(out_of_contact_late, 0);
    assert_true(fmax - fmin < 0.05);
    assert_near(w->normal_force, F, 1.1 * hold);
    assert_near(w->depth, w->normal_force / w->cfg.stiffness, 1e-3 * w->depth);
    for (int i = 0; i < 2; i++) {
        const double servo = kp[i] * (thd[i] - r.theta[i]) - kv[i] * r.theta_dot[i];
        const double resid = fabs(servo + twall[i]);
        print_message("joint %d: servo %.4f N m, wall %.4f N m, residual %.4f N m (bound %.4f)\n",
                      i, servo, twall[i], resid, plant.coulomb[i] + 0.5 * kp[i] * q + 1e-3);
        assert_true(resid <= plant.coulomb[i] + 0.5 * kp[i] * q + 1e-3);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_erp_cfm_match_the_implicit_euler_formulas),
        cmocka_unit_test(test_config_ranges),
        cmocka_unit_test_setup_teardown(test_no_contact_in_free_space, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_constant_push_settles_at_f_over_k_and_sensor_reads_minus_f, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_friction_holds_below_mu_n_and_slides_above, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_contact_dynamics_follow_the_spring_damper, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_wall_does_not_pull, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_soft_wall_depth_is_reported_for_the_penetration_limit, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_pd_at_1khz_with_delay_settles_on_the_wall, setup, sim_fixture_teardown),
    };
    return cmocka_run_group_tests_name("sim_wall", tests, NULL, NULL);
}
