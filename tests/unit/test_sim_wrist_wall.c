/*
 * test_sim_wrist_wall.c - the passive wrist (sim/sim_wrist.c, sim_wrist_contact.c) pressed
 * against the wall (sim/sim_wall.c) by a base that ODE moves kinematically: the force the wall
 * receives at rest is the whole elastic leg force (the dampers carry nothing at rest), at every
 * step and damping, and the transient follows an independent reference.
 *
 * References, none of them using the code under test:
 *  - 1-D: the wrist turned so that its axis of symmetry (z) is the wall normal, every leg the
 *    same damper d (an uncoupled network) and centring spring k: by the geometry's D3 symmetry
 *    the platform moves along the axis only, all six legs alike. The test's own model: leg length
 *    L(z) = sqrt(rho^2 + (H + z)^2), axial force 6 (-k (L - L0) - d L') (H + z) / L, the wall a
 *    penalty spring-damper max(0, K p + C p') for p > 0 (the continuous limit of ODE's soft
 *    contact row), integrated by RK4 at a step 0.02 / (fastest rate); the rest force from the
 *    static equation by bisection.
 *  - 6 legs, the wall normal along the wrist's x (as in the sim): the static equilibrium under
 *    uniform centring springs by Newton on the test's own leg geometry (the documented stewart6
 *    numbers written out again); by the geometry's mirror symmetry y -> -y it lies in the x-z
 *    plane: unknowns the platform's x, z and rotation about y.
 * The force through the legs is recomputed here from the bodies' poses in ODE (the test's leg
 * geometry) and compared with the contact joint's feedback.
 *
 * `test_sim_wrist_wall --table` prints docs/wrist.md's step-size table instead of testing.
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
#include "../../sim/sim_wall.h"
#include "../../sim/sim_wrist.h"
#include "wrist/wrist.h"

#define K_CENTER 2000.0     /* N/m per leg: wall_wrist's wrist_spring */
#define WALL_K 2.0e5        /* N/m: the sim's default wall */
#define WALL_C 50.0         /* N s/m */
#define WALL_MU 0.2
#define GAP 5e-4            /* m: platform to wall at the start (nominal pose) */
#define BASE_V 0.02         /* m/s: the base's approach, for BASE_T */
#define BASE_T 0.05         /* s: 1 mm of travel: a preload of BASE_V BASE_T - GAP = 0.5 mm */
#define PRELOAD (BASE_V * BASE_T - GAP)
#define AX_TRAVEL 5e-4      /* m: 1-D: the base's travel into the wall (= the preload) */
#define AX_T 0.2            /* s: 1-D: its duration */
#define H_GEOM 0.05         /* m: platform plane above the base plane */
#define MOUNT_Z 0.06        /* m: {p} above the base body's origin */
/* The requirement (issue 17 §3): at rest the wall's force and the legs' agree within 1 %. */
#define TOL_REST 0.01

typedef struct {
    dWorldID world;
    dBodyID base;
    sim_wrist_t w;
    sim_wall_t wall;
    double h;
    double axis[3];          /* world: the wrist's z axis */
} rig_t;

/* The base (kinematic, at the origin) with the wrist; axial = 1: the wrist's z along world +x
 * (the wall normal), else its z up and the wall normal along its x. The wall touches the
 * nominal platform's sphere `gap` ahead of it (gap < 0: it overlaps). coupled = 0 solves the
 * dampers without the contact (the behaviour before sim_wrist_contact). */
static void rig_init(rig_t *r, const sim_net_t *net, double h, int axial, double gap, int coupled)
{
    memset(r, 0, sizeof *r);
    r->h = h;
    r->world = dWorldCreate();
    dWorldSetGravity(r->world, 0, 0, -SIM_ARM_GRAVITY);
    dWorldSetERP(r->world, SIM_ARM_ERP);
    dWorldSetCFM(r->world, SIM_ARM_CFM);
    r->base = dBodyCreate(r->world);
    dMass m;
    dMassSetSphereTotal(&m, 1.0, 0.05);
    dBodySetMass(r->base, &m);
    dBodySetKinematic(r->base);
    dBodySetPosition(r->base, 0, 0, 0);
    if (axial) {
        dMatrix3 rot;
        dRFromAxisAndAngle(rot, 0, 1, 0, PI_D / 2);   /* body z -> world x */
        dBodySetRotation(r->base, rot);
        r->axis[0] = 1.0;
    } else {
        r->axis[2] = 1.0;
    }
    const double mount[3] = { 0, 0, MOUNT_Z };
    assert_int_equal(sim_wrist_init(&r->w, r->world, r->base, mount, net, h), 0);
    assert_int_equal(sim_wrist_set_center_spring(&r->w, K_CENTER), 0);
    sim_wall_config_t cfg;
    sim_wall_config_default(&cfg);
    cfg.x = dBodyGetPosition(r->w.plat)[0] + gap;
    cfg.stiffness = WALL_K;
    cfg.damping = WALL_C;
    cfg.friction = WALL_MU;
    assert_int_equal(sim_wall_init(&r->wall, &cfg, r->world, r->w.plat, h), 0);
    sim_wall_reset(&r->wall);
    sim_wrist_set_wall(&r->w, coupled ? &r->wall : NULL);
}

static void rig_free(rig_t *r)
{
    sim_wall_destroy(&r->wall);
    sim_wrist_destroy(&r->w);
    dWorldDestroy(r->world);
}

static void rig_step(rig_t *r)
{
    sim_wall_before_step(&r->wall);
    sim_wrist_pre_step(&r->w);
    dWorldStep(r->world, r->h);
    sim_wall_after_step(&r->wall);
}

/* steps for t seconds (t a multiple of h) */
static long steps_of(double t, double h)
{
    return lround(t / h);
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

/* --- the independent geometry ------------------------------------------------------------ */

/* stewart6 (docs/wrist.md §1) relative to the nominal {p}: base points at radius 0.06 m,
 * z = -0.05 m, 120 k -+ 10 deg; platform points at radius 0.04 m, z = 0, 120 k -+ 50 deg */
static void geom(double b[6][3], double p[6][3])
{
    for (int k = 0; k < 3; k++)
        for (int s = 0; s < 2; s++) {
            const int i = 2 * k + s;
            const double sg = s ? 1.0 : -1.0;
            const double ab = (120.0 * k + 10.0 * sg) * PI_D / 180.0, ap = (120.0 * k + 50.0 * sg) * PI_D / 180.0;
            b[i][0] = 0.06 * cos(ab);
            b[i][1] = 0.06 * sin(ab);
            b[i][2] = -H_GEOM;
            p[i][0] = 0.04 * cos(ap);
            p[i][1] = 0.04 * sin(ap);
            p[i][2] = 0.0;
        }
}

static void rotmul(const dReal *r, const double v[3], double o[3])
{
    for (int i = 0; i < 3; i++)
        o[i] = r[i * 4] * v[0] + r[i * 4 + 1] * v[1] + r[i * 4 + 2] * v[2];
}

/* leg directions, lengths and their nominal lengths from the bodies' poses in ODE */
static void legs_from_ode(const rig_t *r, double l[6][3], double len[6], double len0[6])
{
    double b[6][3], p[6][3];
    geom(b, p);
    const dReal *pb = dBodyGetPosition(r->base), *rb = dBodyGetRotation(r->base);
    const dReal *pp = dBodyGetPosition(r->w.plat), *rp = dBodyGetRotation(r->w.plat);
    for (int i = 0; i < 6; i++) {
        double bl[3] = { b[i][0], b[i][1], b[i][2] + MOUNT_Z }, bw[3], pw[3], dd[3];
        rotmul(rb, bl, bw);
        rotmul(rp, p[i], pw);
        double s = 0, s0 = 0;
        for (int c = 0; c < 3; c++) {
            dd[c] = pp[c] + pw[c] - pb[c] - bw[c];
            s += dd[c] * dd[c];
            s0 += (p[i][c] - b[i][c]) * (p[i][c] - b[i][c]);
        }
        len[i] = sqrt(s);
        len0[i] = sqrt(s0);
        for (int c = 0; c < 3; c++)
            l[i][c] = dd[c] / len[i];
    }
}

/* force on the platform through the legs: the elastic part (recomputed: -k (L - L0) along each
 * leg) and the total the wrist applied (its leg forces along the test's leg directions) */
static void leg_forces(const rig_t *r, double f_el[3], double f_all[3])
{
    double l[6][3], len[6], len0[6];
    legs_from_ode(r, l, len, len0);
    for (int c = 0; c < 3; c++) {
        f_el[c] = 0;
        f_all[c] = 0;
        for (int i = 0; i < 6; i++) {
            f_el[c] += -K_CENTER * (len[i] - len0[i]) * l[i][c];
            f_all[c] += r->w.force[i] * l[i][c];
        }
    }
}

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* |f_wall + f| / |f_wall|: 0 when f balances the wall's force exactly */
static double mismatch(const double f_wall[3], const double f[3])
{
    const double e[3] = { f_wall[0] + f[0], f_wall[1] + f[1], f_wall[2] + f[2] };
    return norm3(e) / norm3(f_wall);
}

/* --- the damper programmes --------------------------------------------------------------- */

/* the firmware's design of diag(at) at centre (0, 0, 0.001) -> network (binary64) */
static void design(const double at_diag[6], sim_net_t *net)
{
    wrist_stewart_geom_t g;
    wrist_stewart_nominal(&g);
    q16_t jleg[36], joff[36], at[36] = { 0 };
    const q16_t tq[3] = { 0, 0, q(0.001) };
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
}

/* every leg its own damper a (m/(N s)), no coupling; a = 0: 1/SIM_NET_A_MIN = 1e6 N s/m */
static void uniform(double a, sim_net_t *net)
{
    memset(net, 0, sizeof *net);
    net->n = 6;
    for (int i = 0; i < 6; i++)
        net->own[i] = a;
}

enum { PROG_WALL_WRIST, PROG_IDENTIFY, PROG_OWN_1E3, PROG_RIGID, PROGS };
static const char *const prog_name[PROGS] = { "wall_wrist A_t", "wrist_identify A_t", "own 1e-3", "rigid 1e6" };

static void programme(int k, sim_net_t *net)
{
    static const double ww[6] = { 0.002, 0.002, 0.001, 1, 1, 1 }, wi[6] = { 0.05, 0.05, 0.015, 20, 20, 12 };
    switch (k) {
    case PROG_WALL_WRIST: design(ww, net); break;
    case PROG_IDENTIFY: design(wi, net); break;
    case PROG_OWN_1E3: uniform(1e-3, net); break;
    default: uniform(0.0, net); break;
    }
}

/* --- 6 legs: the static equilibrium by Newton ---------------------------------------------- */

/* residual of the platform at x-offset u[0], z-offset u[1], rotation u[2] about y (base at the
 * origin, axes the world's; the wall touching the nominal sphere -preload ahead, i.e. the
 * penetration is preload + u[0]): spring force x minus the wall's K p, spring force z, spring
 * moment about {p} around y */
static void residual(const double u[3], double preload, double res[3])
{
    double b[6][3], p[6][3];
    geom(b, p);
    const double c = cos(u[2]), s = sin(u[2]);
    double f[3] = { 0 }, mo[3] = { 0 };
    for (int i = 0; i < 6; i++) {
        const double rp[3] = { c * p[i][0] + s * p[i][2], p[i][1], -s * p[i][0] + c * p[i][2] };
        const double dd[3] = { u[0] + rp[0] - b[i][0], rp[1] - b[i][1], u[1] + rp[2] - b[i][2] };
        double s0 = 0;
        for (int k = 0; k < 3; k++)
            s0 += (p[i][k] - b[i][k]) * (p[i][k] - b[i][k]);
        const double len = norm3(dd), fi = -K_CENTER * (len - sqrt(s0));
        const double fl[3] = { fi * dd[0] / len, fi * dd[1] / len, fi * dd[2] / len };
        for (int k = 0; k < 3; k++)
            f[k] += fl[k];
        mo[1] += rp[2] * fl[0] - rp[0] * fl[2];
    }
    res[0] = f[0] - WALL_K * (preload + u[0]);
    res[1] = f[2];
    res[2] = mo[1];
}

/* the equilibrium; returns the wall's normal force K p there (N) */
static double equilibrium(double preload, double u[3])
{
    u[0] = u[1] = u[2] = 0.0;
    for (int it = 0; it < 50; it++) {
        double r0[3], jac[9];
        residual(u, preload, r0);
        if (fabs(r0[0]) + fabs(r0[1]) + fabs(r0[2]) < 1e-13)
            break;
        for (int k = 0; k < 3; k++) {
            double up[3] = { u[0], u[1], u[2] }, r1[3];
            const double du = 1e-9;
            up[k] += du;
            residual(up, preload, r1);
            for (int i = 0; i < 3; i++)
                jac[i * 3 + k] = (r1[i] - r0[i]) / du;
        }
        double x[3] = { -r0[0], -r0[1], -r0[2] };
        assert_int_equal(sim_net_solve(jac, x, 3, 1), 0);   /* a 3 x 3 LU: not the wrist's code */
        for (int k = 0; k < 3; k++)
            u[k] += x[k];
    }
    return WALL_K * (preload + u[0]);
}

/* the platform put at the equilibrium u, at rest */
static void place(rig_t *r, const double u[3])
{
    dBodySetPosition(r->w.plat, u[0], 0.0, MOUNT_Z + u[1]);
    dMatrix3 rot;
    dRFromAxisAndAngle(rot, 0, 1, 0, u[2]);
    dBodySetRotation(r->w.plat, rot);
    dBodySetLinearVel(r->w.plat, 0, 0, 0);
    dBodySetAngularVel(r->w.plat, 0, 0, 0);
}

typedef struct {
    double fn_wall;        /* N: the wall's normal force (contact feedback) */
    double ratio;          /* 1: fn_wall / the elastic legs' force along the normal */
    double err_el;         /* |f_wall + f_el| / |f_wall| */
    double err_all;        /* |f_wall + J^T F| / |f_wall| (F: the wrist's leg forces) */
    double damper;         /* N: largest |F - F_el| over the legs */
} rest_t;

static void measure(const rig_t *r, rest_t *o)
{
    double f_el[3], f_all[3];
    leg_forces(r, f_el, f_all);
    const double fw[3] = { r->wall.fb.f1[0], r->wall.fb.f1[1], r->wall.fb.f1[2] };
    o->fn_wall = r->wall.normal_force;
    o->ratio = o->fn_wall / f_el[0];             /* the normal is -x: the legs push along +x */
    o->err_el = mismatch(fw, f_el);
    o->err_all = mismatch(fw, f_all);
    o->damper = 0;
    for (int i = 0; i < 6; i++)
        o->damper = fmax(o->damper, fabs(r->w.force[i] - r->w.force_el[i]));
}

/* from the exact equilibrium, t_run seconds */
static void rest_from_equilibrium(int prog, double h, int coupled, double t_run, rest_t *o, double *fn_ref)
{
    sim_net_t net;
    programme(prog, &net);
    double u[3];
    *fn_ref = equilibrium(PRELOAD, u);
    rig_t r;
    rig_init(&r, &net, h, 0, -PRELOAD, coupled);
    place(&r, u);
    for (long s = steps_of(t_run, h); s > 0; s--)
        rig_step(&r);
    measure(&r, o);
    rig_free(&r);
}

static const double steps[3] = { 1e-3, 1e-4, 1e-5 };

/* (b) every programme, every step: started at rest at the equilibrium, the platform stays there
 * and the wall receives the legs' whole elastic force */
static void rest_force_equals_wall_every_programme_and_step(void **state)
{
    (void)state;
    double worst = 0;
    for (int k = 0; k < PROGS; k++)
        for (int j = 0; j < 3; j++) {
            rest_t o;
            double fn_ref;
            rest_from_equilibrium(k, steps[j], 1, 0.02, &o, &fn_ref);
            print_message("rest %-18s h %.0e: wall %.6f N (Newton %.6f), |f_wall + f_el| %.2e, "
                          "|f_wall + J^T F| %.2e, damper %.2e N\n", prog_name[k], steps[j], o.fn_wall, fn_ref,
                          o.err_el, o.err_all, o.damper);
            assert_true(o.err_el <= TOL_REST);
            assert_true(o.err_all <= TOL_REST);
            assert_true(fabs(o.fn_wall - fn_ref) <= TOL_REST * fn_ref);
            worst = fmax(worst, fmax(o.err_el, o.err_all));
        }
    print_message("worst mismatch %.2e (tolerance %.0e)\n", worst, TOL_REST);
}

/* the same check catches the contact-free prediction (the behaviour before): the wall got
 * m/(m + h D)-like fractions of the spring force */
static void rest_check_detects_contact_free_prediction(void **state)
{
    (void)state;
    rest_t o;
    double fn_ref;
    rest_from_equilibrium(PROG_WALL_WRIST, 1e-4, 0, 0.02, &o, &fn_ref);
    print_message("contact-free prediction, h 1e-4: wall/elastic %.4f\n", o.ratio);
    assert_true(o.ratio < 0.9);
    assert_true(o.err_el > TOL_REST);
}

/* (b) the approach: the base moves the platform into the wall and stops; once at rest the wall
 * force is the Newton equilibrium's and the legs' */
static void approach_to_rest_matches_equilibrium(void **state)
{
    (void)state;
    double u[3];
    const double fn_ref = equilibrium(PRELOAD, u);
    for (int j = 0; j < 3; j++) {
        const double h = steps[j];
        sim_net_t net;
        programme(PROG_WALL_WRIST, &net);
        rig_t r;
        rig_init(&r, &net, h, 0, GAP, 1);
        dBodySetLinearVel(r.base, BASE_V, 0, 0);
        for (long s = steps_of(BASE_T, h); s > 0; s--)
            rig_step(&r);
        dBodySetLinearVel(r.base, 0, 0, 0);
        for (long s = steps_of(1.5, h); s > 0; s--)
            rig_step(&r);
        rest_t o;
        measure(&r, &o);
        print_message("approach h %.0e: wall %.6f N (Newton %.6f), |f_wall + f_el| %.2e, |f_wall + J^T F| %.2e\n",
                      h, o.fn_wall, fn_ref, o.err_el, o.err_all);
        assert_true(fabs(o.fn_wall - fn_ref) <= TOL_REST * fn_ref);
        assert_true(o.err_el <= TOL_REST);
        assert_true(o.err_all <= TOL_REST);
        rig_free(&r);
    }
}

/* --- (a) 1-D -------------------------------------------------------------------------------- */

typedef struct {
    double rho, len0, d, m;   /* m, m, N s/m per leg, kg */
} axial_t;

static void axial_model(double a, axial_t *x)
{
    double b[6][3], p[6][3];
    geom(b, p);
    x->rho = hypot(p[0][0] - b[0][0], p[0][1] - b[0][1]);
    x->len0 = hypot(x->rho, H_GEOM);
    x->d = 1.0 / (a + SIM_NET_A_MIN);
    x->m = SIM_WRIST_MASS;
}

/* axial force of the six legs on the platform at z (from nominal, towards the wall), rate zd */
static double axial_legs(const axial_t *x, double z, double zd)
{
    const double len = hypot(x->rho, H_GEOM + z), c = (H_GEOM + z) / len;
    return 6.0 * (-K_CENTER * (len - x->len0) - x->d * c * zd) * c;
}

/* the base's travel along the axis: 0 -> AX_TRAVEL over AX_T with a sin^2 velocity (smooth start
 * and stop), starting with the platform touching the wall */
static double base_x(double t)
{
    if (t >= AX_T)
        return AX_TRAVEL;
    return AX_TRAVEL * (t / AX_T - sin(2.0 * PI_D * t / AX_T) / (2.0 * PI_D));
}

static double base_v(double t)
{
    return t >= AX_T ? 0.0 : AX_TRAVEL / AX_T * (1.0 - cos(2.0 * PI_D * t / AX_T));
}

/* wall force on the platform (towards -x) at absolute position xp, velocity vp; the wall touches
 * when xp = x_touch */
static double penalty(double xp, double vp, double x_touch)
{
    const double pen = xp - x_touch;
    if (pen <= 0.0)
        return 0.0;
    return fmax(0.0, WALL_K * pen + WALL_C * vp);
}

/* d/dt (xp, vp) */
static void axial_rhs(const axial_t *x, double t, const double s[2], double x_touch, double ds[2])
{
    const double z = s[0] - base_x(t) - MOUNT_Z, zd = s[1] - base_v(t);
    ds[0] = s[1];
    ds[1] = (axial_legs(x, z, zd) - penalty(s[0], s[1], x_touch)) / x->m;
}

/* the rest force: the legs' axial force = K (preload + z), z in [-preload, 0], by bisection */
static double axial_rest(const axial_t *x, double preload)
{
    double lo = -preload, hi = 0.0;
    for (int i = 0; i < 200; i++) {
        const double z = 0.5 * (lo + hi);
        if (axial_legs(x, z, 0.0) - WALL_K * (preload + z) > 0.0)
            lo = z;
        else
            hi = z;
    }
    return WALL_K * (preload + 0.5 * (lo + hi));
}

typedef struct {
    double rest_err;   /* |F(end) - F_rest| / F_rest */
    double tr_err;     /* max over the run |F_sim - F_ref| / max F_ref */
    double pred_err;   /* max |predicted - ODE's normal force| / max F_ref */
    double ratio_end;  /* F(end) / F_rest */
    double peak;       /* N: max F_ref */
} axial_result_t;

static void axial_run(double a, double h, double t_end, int coupled, axial_result_t *o)
{
    axial_t x;
    axial_model(a, &x);
    const double f_rest = axial_rest(&x, AX_TRAVEL);
    sim_net_t net;
    uniform(a, &net);
    rig_t r;
    rig_init(&r, &net, h, 1, 0.0, coupled);
    const double x_touch = r.wall.cfg.x;
    /* the reference, RK4 at h_ref dividing h (h_ref * fastest rate <= 0.02) */
    const double fast = (6.0 * x.d + WALL_C) / x.m + sqrt((6.0 * K_CENTER + WALL_K) / x.m);
    const long sub = (long)ceil(h * fast / 0.02);
    const double hr = h / (double)sub;
    double s[2] = { MOUNT_Z, 0.0 }, t = 0.0, err = 0.0, pred = 0.0;
    memset(o, 0, sizeof *o);
    const long n = steps_of(t_end, h);
    double f_sim = 0;
    for (long k = 0; k < n; k++) {
        /* the kinematic base at the mean velocity of the step: its positions are base_x's */
        const double t0 = (double)k * h;
        dBodySetLinearVel(r.base, (base_x(t0 + h) - base_x(t0)) / h, 0, 0);
        rig_step(&r);
        for (long i = 0; i < sub; i++) {
            double k1[2], k2[2], k3[2], k4[2], q2[2];
            axial_rhs(&x, t, s, x_touch, k1);
            for (int c = 0; c < 2; c++)
                q2[c] = s[c] + 0.5 * hr * k1[c];
            axial_rhs(&x, t + 0.5 * hr, q2, x_touch, k2);
            for (int c = 0; c < 2; c++)
                q2[c] = s[c] + 0.5 * hr * k2[c];
            axial_rhs(&x, t + 0.5 * hr, q2, x_touch, k3);
            for (int c = 0; c < 2; c++)
                q2[c] = s[c] + hr * k3[c];
            axial_rhs(&x, t + hr, q2, x_touch, k4);
            for (int c = 0; c < 2; c++)
                s[c] += hr / 6.0 * (k1[c] + 2 * k2[c] + 2 * k3[c] + k4[c]);
        }
        t = (double)(k + 1) * h;
        f_sim = r.wall.normal_force;   /* backward Euler: the force of the step's end */
        const double f_ref = penalty(s[0], s[1], x_touch);
        o->peak = fmax(o->peak, f_ref);
        err = fmax(err, fabs(f_sim - f_ref));
        if (r.w.contact.active)
            pred = fmax(pred, fabs(r.w.contact_force[0] - f_sim));
    }
    o->tr_err = err / o->peak;
    o->pred_err = pred / o->peak;
    o->ratio_end = f_sim / f_rest;
    o->rest_err = fabs(f_sim - f_rest) / f_rest;
    rig_free(&r);
}

/* (a) the transient and the rest. The base pushes 0.5 mm into the wall over 0.2 s (sin^2
 * velocity), the platform touching the wall from the start: the wall force rises with the base's
 * motion through the damper (its time constant (d_z + C) / (k_z + K) = 9 ms for a = 2e-3 m/(N s)
 * per leg, 90 ms for 2e-4) and relaxes to the spring's preload force. Rest: measured 1.5e-6 and
 * 4.3e-6 of F_rest at every step (the model's floor, not the step), bound 1e-3. Transient: the
 * scheme is first order (backward Euler, the base at its mean step velocity): measured
 * max |F - F_ref| / max F_ref = 3.3 h/s (a = 2e-3) and 4.9 h/s (a = 2e-4) at h = 1e-3, 1e-4, 1e-5;
 * bound 10 h/s, and each tenth of the step at most a fifth of the error. The contact force ODE's
 * step applied equals the one predicted with the dampers (measured 5e-16 of the peak; bound 1e-9). */
static void axial_rest_and_transient(void **state)
{
    (void)state;
    static const double acc[2] = { 2e-3, 2e-4 }, t_end[2] = { 0.3, 1.5 };
    for (int i = 0; i < 2; i++) {
        double prev = INFINITY;
        for (int j = 0; j < 3; j++) {
            axial_result_t o;
            const double tol = 10.0 * steps[j];
            axial_run(acc[i], steps[j], t_end[i], 1, &o);
            print_message("1-D a %.0e h %.0e: peak %.3f N, rest %.3e, transient %.3e (bound %.0e), predicted vs ODE "
                          "%.1e\n", acc[i], steps[j], o.peak, o.rest_err, o.tr_err, tol, o.pred_err);
            assert_true(o.rest_err <= 1e-3);
            assert_true(o.tr_err <= tol);
            assert_true(o.tr_err < 0.2 * prev);    /* first order in the step */
            assert_true(o.pred_err <= 1e-9);       /* ODE's step solved what was predicted */
            prev = o.tr_err;
        }
    }
}

/* --- docs/wrist.md's table ------------------------------------------------------------------ */

static void print_table(void)
{
    static const double hs[5] = { 1e-3, 3e-4, 1e-4, 3e-5, 1e-5 };
    axial_t x;
    axial_model(2e-3, &x);
    const double dz = 6.0 * x.d * (H_GEOM / x.len0) * (H_GEOM / x.len0);
    printf("wall force / elastic leg force at rest (tests/unit/test_sim_wrist_wall.c --table)\n");
    printf("1-D: wrist axis = wall normal, own dampers 2e-3 m/(N s) (d_z = %.0f N s/m), base 0.5 mm into the wall over 0.2 s, at 0.3 s\n", dz);
    printf("%-8s %-12s %-12s %-12s\n", "h (s)", "m/(m+h d_z)", "before", "after");
    for (int j = 0; j < 5; j++) {
        axial_result_t b, a;
        axial_run(2e-3, hs[j], 0.3, 0, &b);
        axial_run(2e-3, hs[j], 0.3, 1, &a);
        printf("%-8.0e %-12.4f %-12.4f %-12.6f\n", hs[j], x.m / (x.m + hs[j] * dz), b.ratio_end, a.ratio_end);
    }
    printf("6 legs, wall normal along the wrist's x, placed at rest at the static equilibrium (Newton), after 0.2 s\n");
    printf("%-8s", "h (s)");
    for (int k = 0; k < PROGS; k++)
        printf(" %-9s %-9s", k == PROG_WALL_WRIST ? "ww before" : k == PROG_IDENTIFY ? "wi before" :
               k == PROG_OWN_1E3 ? "1e-3 bef." : "1e6 bef.", "after");
    printf("\n");
    for (int j = 0; j < 5; j++) {
        printf("%-8.0e", hs[j]);
        for (int k = 0; k < PROGS; k++) {
            rest_t b, a;
            double fn;
            rest_from_equilibrium(k, hs[j], 0, 0.2, &b, &fn);
            rest_from_equilibrium(k, hs[j], 1, 0.2, &a, &fn);
            printf(" %-9.4f %-9.6f", b.ratio, a.ratio);
        }
        printf("\n");
    }
    printf("(programmes: ww = wall_wrist's A_t, wi = wrist_identify's, 1e-3 = own dampers 1e-3 m/(N s), "
           "1e6 = all dampers 0: 1e6 N s/m)\n");
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--table") == 0) {
        dInitODE2(0);
        print_table();
        dCloseODE();
        return 0;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rest_force_equals_wall_every_programme_and_step),
        cmocka_unit_test(rest_check_detects_contact_free_prediction),
        cmocka_unit_test(approach_to_rest_matches_equilibrium),
        cmocka_unit_test(axial_rest_and_transient),
    };
    return cmocka_run_group_tests_name("sim_wrist_wall", tests, ode_setup, ode_teardown);
}
