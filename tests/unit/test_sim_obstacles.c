/*
 * test_sim_obstacles.c - workspace obstacles and whole-arm force sensing: the box parser and
 * its errors, the signed box-segment distance, the start-overlap check, J_p^T F against the
 * analytic Jacobian of a point on link 1 and on link 2, a capsule-box contact (one contact
 * joint, the force along the box normal), static equilibrium against a box on link 1, link 2
 * and the wall (tau_ext = -tau_motor), the penetration ground truth for the limit, and tau_ext
 * = 0 in free space.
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
#include "sim_fixture.h"
#include "../../sim/sim_obstacles.h"

/* Tolerances (stated once, used below). */
#define TOL_FORMULA 1e-12       /* N m, m: closed forms, a few ulp of values ~1 */
#define TOL_EQ_REL 1e-4         /* |tau_ext + tau_motor| / |tau_motor| at rest (3 s settled) */
#define TOL_NORMAL_REL 1e-9     /* tangential / normal force of a frictionless contact */
#define TOL_DEPTH 1e-4          /* m: reported depth vs -min_clearance, soft box */

#define TH1 0.0
#define TH3 1.2

typedef sim_fixture_t fixture_t;

static int setup(void **state)
{
    static fixture_t f;
    sim_fixture_reset(&f);
    f.cfg.theta0[0] = TH1;
    f.cfg.theta0[1] = TH3;
    sim_obstacles_config_default(&f.cfg.obstacles);
    *state = &f;
    return 0;
}

static void add_box(sim_obstacles_config_t *c, int hidden, double x0, double y0, double x1,
                    double y1)
{
    const sim_box_t b = {x0, y0, x1, y1};
    if (hidden)
        c->hidden[c->n_hidden++] = b;
    else
        c->known[c->n_known++] = b;
}

static void start(fixture_t *f)
{
    f->cfg.obstacles_enabled = sim_obstacles_count(&f->cfg.obstacles) > 0;
    sim_fixture_start(f);
}

/* The motor torque tau_ff - kp (theta - theta0) - d theta_dot, held for each of n control
 * periods of 1 ms (10 physics steps each). */
static void servo(sim_arm_t *a, const double tau_ff[2], const double kp[2], const double d[2],
                  int n)
{
    for (int k = 0; k < n; k++) {
        double rate[2];
        sim_arm_joint_rates(a, rate);
        const double *th = a->theta, *th0 = a->cfg.theta0;
        const double tau[2] = {tau_ff[0] - kp[0] * (th[0] - th0[0]) - d[0] * rate[0],
                               tau_ff[1] - kp[1] * (th[1] - th0[1]) - d[1] * rate[1]};
        sim_arm_set_torque(a, tau);
        for (int i = 0; i < 10; i++)
            sim_arm_step(a);
    }
}

/* tau_ff - d theta_dot: a damper, no position term (at rest the motor torque is tau_ff). */
static void push(sim_arm_t *a, const double tau_ff[2], const double d[2], int n)
{
    const double kp[2] = {0.0, 0.0};
    servo(a, tau_ff, kp, d, n);
}

static void jacobian_point(double l1, const double th[2], double s, int on_link2, double j[4])
{
    /* the point at distance s along link 1 (on_link2 = 0) or along link 2 from the elbow */
    const double s1 = sin(th[0]), c1 = cos(th[0]);
    const double s13 = sin(th[0] + th[1]), c13 = cos(th[0] + th[1]);
    if (!on_link2) {
        j[0] = -s * s1;
        j[1] = 0.0;
        j[2] = s * c1;
        j[3] = 0.0;
        return;
    }
    j[0] = -l1 * s1 - s * s13;
    j[1] = -s * s13;
    j[2] = l1 * c1 + s * c13;
    j[3] = s * c13;
}

static void test_tau_ext_is_jt_f_at_a_point_on_link_1_and_link_2(void **state)
{
    (void)state;
    const double l1 = 0.5;
    static const double th[][2] = {{0.0, 1.2}, {0.7, -0.4}, {-2.5, 2.1}};
    static const double f[][2] = {{3.0, -4.0}, {-10.0, 0.5}, {0.0, 7.0}};
    for (size_t k = 0; k < 3; k++) {
        const double *t = th[k];
        const double elbow[2] = {l1 * cos(t[0]), l1 * sin(t[0])};
        /* link 1 at s = 0.31 m from the base */
        const double p1[2] = {0.31 * cos(t[0]), 0.31 * sin(t[0])};
        double tau[2] = {0.0, 0.0}, j[4];
        sim_tau_ext_add(p1, f[k], elbow, 0, tau);
        jacobian_point(l1, t, 0.31, 0, j);
        assert_near(tau[0], j[0] * f[k][0] + j[2] * f[k][1], TOL_FORMULA);
        assert_near(tau[1], 0.0, TOL_FORMULA);
        /* link 2 at s = 0.17 m from the elbow */
        const double p2[2] = {elbow[0] + 0.17 * cos(t[0] + t[1]),
                              elbow[1] + 0.17 * sin(t[0] + t[1])};
        tau[0] = tau[1] = 0.0;
        sim_tau_ext_add(p2, f[k], elbow, 1, tau);
        jacobian_point(l1, t, 0.17, 1, j);
        assert_near(tau[0], j[0] * f[k][0] + j[2] * f[k][1], TOL_FORMULA);
        assert_near(tau[1], j[1] * f[k][0] + j[3] * f[k][1], TOL_FORMULA);
    }
    /* one case by hand: F = (0, 10) N at (0.5, 0) on link 1: tau1 = 5 N m */
    const double p[2] = {0.5, 0.0}, ff[2] = {0.0, 10.0}, e[2] = {0.5, 0.0};
    double tau[2] = {0.0, 0.0};
    sim_tau_ext_add(p, ff, e, 1, tau);
    assert_near(tau[0], 5.0, TOL_FORMULA);
    assert_near(tau[1], 0.0, TOL_FORMULA);
}

static void test_segment_distance_apart_touching_and_inside(void **state)
{
    (void)state;
    const sim_box_t b = {1.0, 1.0, 2.0, 3.0};
    const double a[2] = {0.0, 2.0}, c[2] = {0.5, 2.0};
    assert_near(sim_box_segment_distance(&b, a, c), 0.5, TOL_FORMULA);         /* to a face */
    const double a2[2] = {0.0, 0.0}, c2[2] = {0.0, 0.0};
    assert_near(sim_box_segment_distance(&b, a2, c2), sqrt(2.0), TOL_FORMULA); /* to a corner */
    const double a3[2] = {0.0, 4.0}, c3[2] = {4.0, 0.0};                     /* x + y = 4 */
    /* inside for x in [1, 2]: depth min(x - 1, 2 - x, 3 - x, x - 1), deepest 0.5 at x = 1.5 */
    assert_near(sim_box_segment_distance(&b, a3, c3), -0.5, TOL_FORMULA);
    const double a4[2] = {0.0, 2.0}, c4[2] = {3.0, 2.0};                     /* right through */
    assert_near(sim_box_segment_distance(&b, a4, c4), -0.5, TOL_FORMULA);
    const double a5[2] = {1.0, 0.0}, c5[2] = {1.0, 5.0};                     /* along a side */
    assert_near(sim_box_segment_distance(&b, a5, c5), 0.0, TOL_FORMULA);
    const double a6[2] = {1.2, 1.5}, c6[2] = {1.2, 1.5};                     /* point inside */
    assert_near(sim_box_segment_distance(&b, a6, c6), -0.2, TOL_FORMULA);
    const double a7[2] = {2.5, 0.0}, c7[2] = {3.0, 0.5};                     /* past a corner */
    assert_near(sim_box_segment_distance(&b, a7, c7), 0.75 * sqrt(2.0), TOL_FORMULA);
    const double a8[2] = {1.5, 0.0}, c8[2] = {2.5, 0.0};                     /* below a face */
    assert_near(sim_box_segment_distance(&b, a8, c8), 1.0, TOL_FORMULA);
    const double a9[2] = {2.5, 1.5}, c9[2] = {3.0, 0.5};                     /* a corner's side */
    assert_near(sim_box_segment_distance(&b, a9, c9), 0.5, TOL_FORMULA);
}

static void test_parse_accepts_boxes_and_names_flag_box_and_value_in_errors(void **state)
{
    (void)state;
    sim_box_t b[SIM_OBST_MAX];
    int n = -1;
    char err[600];
    assert_int_equal(sim_obstacles_parse("--obstacles", "0.1,0.2,0.3,0.4; -1,-2, 1e-3 ,5;", b,
                                         &n, err, sizeof(err)),
                     0);
    assert_int_equal(n, 2);
    assert_true(b[0].x0 == 0.1 && b[0].y0 == 0.2 && b[0].x1 == 0.3 && b[0].y1 == 0.4);
    assert_true(b[1].x0 == -1.0 && b[1].y0 == -2.0 && b[1].x1 == 1e-3 && b[1].y1 == 5.0);
    assert_int_equal(sim_obstacles_parse("--obstacles", "", b, &n, err, sizeof(err)), 0);
    assert_int_equal(n, 0);
    static const struct {
        const char *text, *box, *why;
    } bad[] = {
        {"0.3,0.2,0.1,0.4", "box 1", "x0 is not below x1"},
        {"0,0,1,1;0,0.5,1,0.5", "box 2", "y0 is not below y1"},
        {"0,0,1,1;0,0,1", "box 2", "does not have 4 numbers"},
        {"0,0,1,1,2", "box 1", "does not have 4 numbers"},
        {"0,0,x,1", "box 1", "'x' is not a finite number"},
        {"0,0,nan,1", "box 1", "is not a finite number"},
        {"0,0,inf,1", "box 1", "is not a finite number"},
        {"0,0,5.5,1", "box 1", "beyond 5 m"},
        {"0,0,1,1;;2,2,3,3", "box 2", "is empty"},
    };
    for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        n = 7;
        b[0].x0 = 42.0;
        assert_int_equal(sim_obstacles_parse("--hidden-obstacles", bad[k].text, b, &n, err,
                                             sizeof(err)),
                         -1);
        assert_int_equal(n, 7); /* untouched */
        assert_true(b[0].x0 == 42.0);
        char value[80];
        snprintf(value, sizeof(value), "'%s'", bad[k].text);
        if (!strstr(err, "--hidden-obstacles") || !strstr(err, bad[k].box) ||
            !strstr(err, bad[k].why) || !strstr(err, value) || !strstr(err, "x0 < x1"))
            fail_msg("case %zu: %s", k, err);
    }
    /* 16 boxes are fine, 17 are not */
    char many[1200] = "";
    for (int i = 0; i < 17; i++) {
        char one[40];
        snprintf(one, sizeof(one), "%s%g,0,%g,1", i ? ";" : "", -4.0 + 0.5 * i,
                 -3.75 + 0.5 * i);
        strcat(many, one);
        if (i == 15)
            assert_int_equal(sim_obstacles_parse("--obstacles", many, b, &n, err, sizeof(err)), 0);
    }
    assert_int_equal(n, 16);
    assert_int_equal(sim_obstacles_parse("--obstacles", many, b, &n, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "box 17 is one too many"));
    assert_non_null(strstr(err, "at most 16"));
}

static void test_start_overlap_names_the_link_and_the_box(void **state)
{
    (void)state;
    sim_obstacles_config_t c;
    sim_obstacles_config_default(&c);
    const double th[2] = {0.0, 1.2}; /* elbow (0.5, 0), end (0.663, 0.419) */
    int g = -1, b = -1;
    double cl = 0.0;
    add_box(&c, 0, 0.45, 0.25, 0.52, 0.35);  /* near link 2, 0.07 m clear */
    assert_int_equal(sim_obstacles_overlap(&c, 0.5, 0.45, th, &g, &b, &cl), 0);
    add_box(&c, 1, 0.2, 0.02, 0.3, 0.1);     /* 0.02 m above link 1's axis: radius 0.03 */
    assert_int_equal(sim_obstacles_overlap(&c, 0.5, 0.45, th, &g, &b, &cl), 1);
    assert_int_equal(g, 0);
    assert_int_equal(b, 1); /* flat index: the first hidden box after the known one */
    assert_near(cl, -0.01, TOL_FORMULA);
    char name[120];
    sim_obstacles_box_name(&c, b, name, sizeof(name));
    assert_string_equal(name, "hidden box 1 (0.2,0.02,0.3,0.1)");
    assert_string_equal(sim_obstacles_geom_name(g), "link 1");
    /* the base: link 1's capsule starts at (0, 0) */
    sim_obstacles_config_default(&c);
    add_box(&c, 0, -0.2, -0.2, -0.02, 0.2);
    assert_int_equal(sim_obstacles_overlap(&c, 0.5, 0.45, th, &g, &b, &cl), 1);
    assert_int_equal(g, 0);
    assert_near(cl, -0.01, TOL_FORMULA);
    /* link 2 only */
    sim_obstacles_config_default(&c);
    add_box(&c, 0, 0.55, 0.1, 0.6, 0.15);
    assert_int_equal(sim_obstacles_overlap(&c, 0.5, 0.45, th, &g, &b, &cl), 1);
    assert_int_equal(g, 1);
    assert_string_equal(sim_obstacles_geom_name(g), "link 2");
}

static void test_config_ranges(void **state)
{
    (void)state;
    sim_obstacles_config_t c;
    sim_obstacles_config_default(&c);
    assert_true(sim_obstacles_config_valid(&c));
    assert_true(c.stiffness == 5e4 && c.damping == 100.0 && c.friction == 0.2 &&
                c.max_penetration == 0.02 && c.link_radius[0] == 0.03 &&
                c.link_radius[1] == 0.03);
    c.stiffness = 0.0;
    assert_false(sim_obstacles_config_valid(&c));
    sim_obstacles_config_default(&c);
    c.link_radius[1] = 0.0;
    assert_false(sim_obstacles_config_valid(&c));
    sim_obstacles_config_default(&c);
    c.n_known = 1;
    c.known[0] = (sim_box_t){0.0, 0.0, 0.0, 1.0};
    assert_false(sim_obstacles_config_valid(&c));
    double erp, cfm; /* CFM > 0 for every allowed K, C */
    assert_int_equal(sim_contact_erp_cfm(1e8, 1e5, 1e-6, &erp, &cfm), 0);
    assert_true(cfm > 0.0);
}

static void test_free_space_tau_ext_is_zero(void **state)
{
    fixture_t *f = *state;
    add_box(&f->cfg.obstacles, 1, 2.0, 2.0, 2.5, 2.5); /* far out of reach */
    start(f);
    const double tau[2] = {20.0, -8.0}, d[2] = {0.0, 0.0};
    push(&f->arm, tau, d, 300);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_true(r.tau_ext[0] == 0.0 && r.tau_ext[1] == 0.0);
    const sim_obstacles_t *o = sim_arm_obstacles(&f->arm);
    assert_non_null(o);
    assert_int_equal(o->contact_steps, 0);
    assert_int_equal(o->contacts, 0);
    assert_true(o->min_clearance > 1.0);
    assert_false(o->link_touched[0] || o->link_touched[1] || o->hidden_touched);
}

/* Static equilibrium: at rest, motor torque + external torque = 0 (gravity does no work). */
static void assert_equilibrium(const sim_arm_t *a)
{
    sim_arm_reading_t r;
    sim_arm_read(a, &r);
    const double scale = hypot(r.tau_applied[0], r.tau_applied[1]);
    print_message("    tau_ext %.6f, %.6f N m, motor %.6f, %.6f N m, rates %.2e, %.2e rad/s\n",
                  r.tau_ext[0], r.tau_ext[1], r.tau_applied[0], r.tau_applied[1],
                  r.theta_dot[0], r.theta_dot[1]);
    assert_near(r.tau_ext[0], -r.tau_applied[0], TOL_EQ_REL * scale);
    assert_near(r.tau_ext[1], -r.tau_applied[1], TOL_EQ_REL * scale);
}

static void test_link_1_against_a_box_tau_ext_balances_the_motor(void **state)
{
    fixture_t *f = *state;
    add_box(&f->cfg.obstacles, 0, 0.2, 0.035, 0.3, 0.1); /* 5 mm above link 1's capsule */
    start(f);
    const double tau[2] = {5.0, 0.0}, kp[2] = {0.0, 50.0}, d[2] = {5.0, 5.0};
    servo(&f->arm, tau, kp, d, 3000);
    const sim_obstacles_t *o = sim_arm_obstacles(&f->arm);
    assert_true(o->in_contact);
    assert_int_equal(o->contact[0].geom, 0);
    assert_true(o->link_touched[0] && !o->link_touched[1] && !o->hidden_touched);
    assert_equilibrium(&f->arm);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_true(r.tau_ext[0] < -4.9);               /* the box pushes link 1 back (cw) */
    assert_near(r.tau_ext[1], 0.0, 1e-9);           /* a link-1 contact does not reach joint 3 */
    /* |F| = 5 N m / 0.3 m at the box's outer corner (x = 0.3) */
    assert_near(o->force, 5.0 / 0.3, 0.02 * 5.0 / 0.3);
    assert_true(o->min_clearance < 0.0);
}

static void test_link_2_against_a_hidden_box_tau_ext_balances_the_motor(void **state)
{
    fixture_t *f = *state;
    add_box(&f->cfg.obstacles, 1, 0.45, 0.25, 0.52, 0.35); /* left of link 2, 0.07 m clear */
    start(f);
    const double tau[2] = {0.0, 4.0}, kp[2] = {200.0, 0.0}, d[2] = {20.0, 1.0};
    servo(&f->arm, tau, kp, d, 3000); /* joint 1 held near 0 by a PD */
    const sim_obstacles_t *o = sim_arm_obstacles(&f->arm);
    assert_true(o->in_contact);
    assert_int_equal(o->contact[0].geom, 1);
    assert_true(!o->link_touched[0] && o->link_touched[1] && o->hidden_touched);
    assert_true(o->contacts >= 1); /* the impact may bounce: several episodes */
    assert_equilibrium(&f->arm);
    sim_arm_reading_t r;
    sim_arm_read(&f->arm, &r);
    assert_true(r.tau_ext[1] < -3.9); /* the box turns link 2 back (cw) */
}

static void test_capsule_box_contact_is_one_joint_with_the_force_along_the_normal(void **state)
{
    fixture_t *f = *state;
    f->cfg.obstacles.friction = 0.0;
    /* a face x = 0.70 to the right of the end point (0.663, 0.419): 7 mm beyond the capsule
     * cap (radius 0.03) */
    add_box(&f->cfg.obstacles, 0, 0.70, 0.2, 0.9, 0.6);
    start(f);
    const double th[2] = {TH1, TH3};
    double j[4];
    jacobian_point(f->cfg.p.l1, th, f->cfg.p.l2, 1, j);
    const double fx = 20.0;
    const double tau[2] = {j[0] * fx, j[1] * fx}, d[2] = {0.0, 0.0};
    const sim_obstacles_t *o = sim_arm_obstacles(&f->arm);
    int n = 0;
    while (!o->in_contact && n < 3000) {
        push(&f->arm, tau, d, 1);
        n++;
    }
    assert_true(o->in_contact);
    for (int k = 0; k < 200; k++) { /* a few steps into the contact */
        sim_arm_step(&f->arm);
        if (o->force > 1.0)
            break;
    }
    assert_int_equal(o->ncontact, 1);
    const sim_obst_contact_t *c = &o->contact[0];
    assert_int_equal(c->geom, 1); /* the link-2 capsule's end cap covers the tool sphere */
    assert_near(c->normal[0], -1.0, 1e-12);
    assert_near(c->normal[1], 0.0, 1e-12);
    assert_near(c->normal[2], 0.0, 1e-12);
    assert_true(c->fb.f1[0] < -1.0);                              /* pushed back along -x */
    assert_near(c->fb.f1[1], 0.0, TOL_NORMAL_REL * -c->fb.f1[0]); /* no tangential part */
    assert_near(c->fb.f1[2], 0.0, TOL_NORMAL_REL * -c->fb.f1[0]);
    assert_near(c->pos[0], 0.70, 0.003);
    assert_near(o->force, -c->fb.f1[0], 1e-12);
    assert_true(o->max_force >= o->force);
}

static void test_wall_contact_is_in_tau_ext(void **state)
{
    fixture_t *f = *state;
    f->cfg.wall_enabled = 1;
    sim_wall_config_default(&f->cfg.wall);
    double e[2];
    sim_arm_model_endpoint(&f->cfg.p, f->cfg.theta0, e);
    f->cfg.wall.x = e[0] + 0.002;
    start(f);
    assert_null(sim_arm_obstacles(&f->arm));
    const double th[2] = {TH1, TH3};
    double j[4];
    jacobian_point(f->cfg.p.l1, th, f->cfg.p.l2, 1, j);
    const double tau[2] = {j[0] * 15.0, j[1] * 15.0}, d[2] = {5.0, 1.0};
    push(&f->arm, tau, d, 3000);
    assert_true(f->arm.wall.in_contact);
    assert_equilibrium(&f->arm);
}

static void test_soft_box_depth_is_reported_for_the_penetration_limit(void **state)
{
    fixture_t *f = *state;
    f->cfg.obstacles.stiffness = 1000.0;
    f->cfg.obstacles.damping = 20.0;
    add_box(&f->cfg.obstacles, 1, 0.45, 0.25, 0.52, 0.35);
    start(f);
    const sim_obstacles_t *o = sim_arm_obstacles(&f->arm);
    const double tau[2] = {0.0, 6.0}, kp[2] = {200.0, 0.0}, d[2] = {20.0, 1.0};
    double deepest = 0.0;
    int geom = -1, box = -1;
    for (int k = 0; k < 1500; k++) {
        servo(&f->arm, tau, kp, d, 1);
        if (o->depth > deepest) {
            deepest = o->depth;
            geom = o->depth_geom;
            box = o->depth_box;
            assert_near(o->depth, -o->clearance[1][0], TOL_FORMULA);
        }
    }
    /* 6 N m / ~0.25 m = ~24 N on 1000 N/m: ~24 mm, beyond the default 20 mm limit */
    print_message("    deepest %.4f m, min clearance %.4f m\n", deepest, o->min_clearance);
    assert_true(deepest > f->cfg.obstacles.max_penetration);
    assert_int_equal(geom, 1);
    assert_int_equal(box, 0);
    assert_near(o->min_clearance, -deepest, TOL_DEPTH);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tau_ext_is_jt_f_at_a_point_on_link_1_and_link_2),
        cmocka_unit_test(test_segment_distance_apart_touching_and_inside),
        cmocka_unit_test(test_parse_accepts_boxes_and_names_flag_box_and_value_in_errors),
        cmocka_unit_test(test_start_overlap_names_the_link_and_the_box),
        cmocka_unit_test(test_config_ranges),
        cmocka_unit_test_setup_teardown(test_free_space_tau_ext_is_zero, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_link_1_against_a_box_tau_ext_balances_the_motor,
                                        setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            test_link_2_against_a_hidden_box_tau_ext_balances_the_motor, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            test_capsule_box_contact_is_one_joint_with_the_force_along_the_normal, setup,
            sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(test_wall_contact_is_in_tau_ext, setup, sim_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            test_soft_box_depth_is_reported_for_the_penetration_limit, setup, sim_fixture_teardown),
    };
    return cmocka_run_group_tests_name("sim_obstacles", tests, NULL, NULL);
}
