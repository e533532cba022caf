/*
 * sim_arm.c - ODE model of the two driven joints of the Minnesota direct-drive arm.
 * Contract and modelling choices: sim_arm.h.
 */
#include "sim_arm.h"

#include <math.h>
#include <string.h>

/* dInitODE2 may not be called twice without dCloseODE: count the live worlds. */
#define SIM_ARM_TWO_PI 6.283185307179586476925

static unsigned s_ode_users;

static void ode_acquire(void)
{
    if (s_ode_users++ == 0) {
        dInitODE2(0);
        dAllocateODEDataForThread(dAllocateMaskAll);
    }
}

static void ode_release(void)
{
    if (s_ode_users > 0 && --s_ode_users == 0)
        dCloseODE();
}

void sim_arm_params_default(sim_arm_params_t *p)
{
    p->l1 = 0.50;
    p->l2 = 0.45;
    p->m1 = 7.0;
    p->lc1 = 0.20;
    p->i1 = 0.37;
    p->m2 = 3.5;
    p->lc2 = 0.30;
    p->i2 = 0.12;
}

void sim_arm_config_default(sim_arm_config_t *c)
{
    memset(c, 0, sizeof(*c));
    sim_arm_params_default(&c->p);
    c->physics_hz = 10000.0;
    c->theta0[0] = 0.0;
    c->theta0[1] = 1.2;
    c->tau_max[0] = 150.0;
    c->tau_max[1] = 50.0;
}

/* Split link 2 (m2, lc2, I2 incl. the tool) into the link2 body and the tool at the end point. */
static void link2_body(const sim_arm_params_t *p, double *mass, double *lc, double *izz)
{
    const double mt = SIM_ARM_TOOL_MASS;
    *mass = p->m2 - mt;
    *lc = (p->m2 * p->lc2 - mt * p->l2) / *mass;
    const double db = p->lc2 - *lc;
    const double dt = p->l2 - p->lc2;
    *izz = p->i2 - SIM_ARM_TOOL_IZZ - *mass * db * db - mt * dt * dt;
}

static int finite_pos(double x)
{
    return isfinite(x) && x > 0.0;
}

double sim_arm_max_damping(const sim_arm_config_t *cfg)
{
    /* M_22 = I2 + m2 lc2^2 is the smallest diagonal entry of M for every configuration */
    const sim_arm_params_t *p = &cfg->p;
    return SIM_ARM_DAMPING_HMAX * (p->i2 + p->m2 * p->lc2 * p->lc2) * cfg->physics_hz;
}

static int config_valid(const sim_arm_config_t *c)
{
    const sim_arm_params_t *p = &c->p;
    if (!finite_pos(p->l1) || !finite_pos(p->l2) || !finite_pos(p->m1) || !finite_pos(p->i1) ||
        !finite_pos(p->i2) || !finite_pos(p->lc1) || !finite_pos(p->lc2))
        return 0;
    if (p->lc1 > p->l1 || p->lc2 > p->l2 || !(p->m2 > 2.0 * SIM_ARM_TOOL_MASS) || !isfinite(p->m2))
        return 0;
    double mb, lcb, izz;
    link2_body(p, &mb, &lcb, &izz);
    if (!(lcb > 0.0) || !(izz > 0.0))
        return 0;
    if (!isfinite(c->physics_hz) || c->physics_hz < 100.0 || c->physics_hz > 1e6)
        return 0;
    const double bmax = sim_arm_max_damping(c);
    if (!isfinite(c->tool_mass) || c->tool_mass < 0.0 || c->tool_mass > SIM_ARM_TOOL_MASS_MAX)
        return 0;
    if (!isfinite(c->current_lag_s) || c->current_lag_s < 0.0 ||
        c->current_lag_s > SIM_ARM_CURRENT_LAG_MAX)
        return 0;
    if (c->wall_enabled && !sim_wall_config_valid(&c->wall))
        return 0;
    if (c->obstacles_enabled && !sim_obstacles_config_valid(&c->obstacles))
        return 0;
    for (int i = 0; i < SIM_ARM_DOF; i++) {
        if (!isfinite(c->theta0[i]) || !isfinite(c->theta_dot0[i]))
            return 0;
        if (!isfinite(c->coulomb[i]) || c->coulomb[i] < 0.0 || c->coulomb[i] > SIM_ARM_COULOMB_MAX)
            return 0;
        if (!finite_pos(c->tau_max[i]) || c->tau_max[i] > SIM_ARM_TAU_ABSURD)
            return 0;
        if (!isfinite(c->damping[i]) || c->damping[i] < 0.0 || c->damping[i] > bmax)
            return 0;
    }
    return 1;
}

static void set_body_mass(dBodyID b, double mass, double izz, double ixx, double iyy)
{
    dMass m;
    dMassSetZero(&m);
    dMassSetParameters(&m, mass, 0.0, 0.0, 0.0, ixx, iyy, izz, 0.0, 0.0, 0.0);
    dBodySetMass(b, &m);
}

static void set_body_planar(dBodyID b, double x, double y, double phi, double vx, double vy,
                            double w)
{
    dMatrix3 r;
    dRFromAxisAndAngle(r, 0.0, 0.0, 1.0, phi);
    dBodySetPosition(b, x, y, 0.0);
    dBodySetRotation(b, r);
    dBodySetLinearVel(b, vx, vy, 0.0);
    dBodySetAngularVel(b, 0.0, 0.0, w);
    dBodySetForce(b, 0.0, 0.0, 0.0);
    dBodySetTorque(b, 0.0, 0.0, 0.0);
}

/* Place all bodies at configuration theta with rates theta_dot (exact rigid-body kinematics). */
static void place(sim_arm_t *a, const double th[SIM_ARM_DOF], const double thd[SIM_ARM_DOF])
{
    const sim_arm_params_t *p = &a->cfg.p;
    const double c1 = cos(th[0]), s1 = sin(th[0]);
    const double c12 = cos(th[0] + th[1]), s12 = sin(th[0] + th[1]);
    const double w1 = thd[0], w12 = thd[0] + thd[1];
    const double jx = p->l1 * c1, jy = p->l1 * s1;      /* joint 3 */
    const double jvx = -w1 * jy, jvy = w1 * jx;

    set_body_planar(a->link1, p->lc1 * c1, p->lc1 * s1, th[0], -w1 * p->lc1 * s1,
                    w1 * p->lc1 * c1, w1);
    set_body_planar(a->link2, jx + a->lcb2 * c12, jy + a->lcb2 * s12, th[0] + th[1],
                    jvx - w12 * a->lcb2 * s12, jvy + w12 * a->lcb2 * c12, w12);
    set_body_planar(a->tool, jx + p->l2 * c12, jy + p->l2 * s12, th[0] + th[1],
                    jvx - w12 * p->l2 * s12, jvy + w12 * p->l2 * c12, w12);
    for (int i = 0; i < SIM_ARM_DOF; i++)
        a->theta[i] = th[i];
}

int sim_arm_init(sim_arm_t *a, const sim_arm_config_t *cfg)
{
    memset(a, 0, sizeof(*a));
    if (!config_valid(cfg))
        return -1;
    a->cfg = *cfg;
    a->h = 1.0 / cfg->physics_hz;
    const sim_arm_params_t *p = &cfg->p;

    ode_acquire();
    a->world = dWorldCreate();
    dWorldSetGravity(a->world, 0.0, 0.0, -SIM_ARM_GRAVITY);
    dWorldSetERP(a->world, SIM_ARM_ERP);
    dWorldSetCFM(a->world, SIM_ARM_CFM);
    dWorldSetAutoDisableFlag(a->world, 0);

    double mb, izzb;
    link2_body(p, &mb, &a->lcb2, &izzb);
    /* the extra tool mass: a solid sphere of the tool radius at the end point */
    a->tool_mass = SIM_ARM_TOOL_MASS + cfg->tool_mass;
    const double tool_izz =
        SIM_ARM_TOOL_IZZ + 0.4 * cfg->tool_mass * SIM_TOOL_RADIUS * SIM_TOOL_RADIUS;

    a->link1 = dBodyCreate(a->world);
    a->link2 = dBodyCreate(a->world);
    a->tool = dBodyCreate(a->world);
    /* Izz as specified; a link is a slender beam along its local x axis: Iyy ~ Izz, Ixx small. */
    set_body_mass(a->link1, p->m1, p->i1, 0.1 * p->i1, p->i1);
    set_body_mass(a->link2, mb, izzb, 0.1 * izzb, izzb);
    set_body_mass(a->tool, a->tool_mass, tool_izz, tool_izz, tool_izz);

    /* Joints are defined at theta = (0, 0) so that the hinge angles read 0 there, i.e. they
     * are the absolute theta1 and the relative theta3; then the arm is moved to theta0. */
    const double zero[SIM_ARM_DOF] = {0.0, 0.0};
    place(a, zero, zero);

    a->hinge1 = dJointCreateHinge(a->world, 0);
    dJointAttach(a->hinge1, a->link1, 0);
    dJointSetHingeAnchor(a->hinge1, 0.0, 0.0, 0.0);
    dJointSetHingeAxis(a->hinge1, 0.0, 0.0, 1.0);

    /* body1 = link2, body2 = link1: the angle and rate are link 2 relative to link 1 and
     * dJointAddHingeTorque(+tau) turns link 2 positively with the reaction on link 1. */
    a->hinge2 = dJointCreateHinge(a->world, 0);
    dJointAttach(a->hinge2, a->link2, a->link1);
    dJointSetHingeAnchor(a->hinge2, p->l1, 0.0, 0.0);
    dJointSetHingeAxis(a->hinge2, 0.0, 0.0, 1.0);

    /* Coulomb friction: the hinge motor holds rate 0 with at most coulomb[i] (no row if 0) */
    const dJointID hinges[SIM_ARM_DOF] = {a->hinge1, a->hinge2};
    for (int i = 0; i < SIM_ARM_DOF; i++) {
        if (cfg->coulomb[i] > 0.0) {
            dJointSetHingeParam(hinges[i], dParamVel, 0.0);
            dJointSetHingeParam(hinges[i], dParamFMax, cfg->coulomb[i]);
        }
        sim_lag_init(&a->current[i], cfg->current_lag_s, a->h, 0.0);
    }

    /* body1 = tool: feedback f1/t1 is what link 2 applies to the tool (about the end point). */
    a->sensor = dJointCreateFixed(a->world, 0);
    dJointAttach(a->sensor, a->tool, a->link2);
    dJointSetFixed(a->sensor);
    dJointSetFeedback(a->sensor, &a->sensor_fb);

    if (cfg->wall_enabled) {
        if (sim_wall_init(&a->wall, &cfg->wall, a->world, a->tool, a->h) != 0) {
            dWorldDestroy(a->world);
            a->world = 0;
            ode_release();
            return -1;
        }
        a->has_wall = 1;
    }
    if (cfg->obstacles_enabled) {
        if (sim_obstacles_init(&a->obstacles, &cfg->obstacles, a->world, a->link1, p->l1, p->lc1,
                               a->link2, p->l2, a->lcb2, a->tool, a->h) != 0) {
            if (a->has_wall) {
                sim_wall_destroy(&a->wall);
                a->has_wall = 0;
            }
            dWorldDestroy(a->world);
            a->world = 0;
            ode_release();
            return -1;
        }
        a->has_obstacles = 1;
    }
    sim_arm_reset(a);
    return 0;
}

void sim_arm_destroy(sim_arm_t *a)
{
    if (a->has_wall) {
        sim_wall_destroy(&a->wall); /* before the world: its geom is attached to the tool */
        a->has_wall = 0;
    }
    if (a->has_obstacles) {
        sim_obstacles_destroy(&a->obstacles); /* before the world: geoms on the bodies */
        a->has_obstacles = 0;
    }
    if (a->world) {
        dWorldDestroy(a->world); /* also destroys the bodies and joints */
        a->world = 0;
        ode_release();
    }
}

void sim_arm_reset(sim_arm_t *a)
{
    place(a, a->cfg.theta0, a->cfg.theta_dot0);
    memset(&a->sensor_fb, 0, sizeof(a->sensor_fb));
    /* a resting tool reads its weight on the sensor: start from that (tared to zero) */
    a->sensor_fb.f1[2] = a->tool_mass * SIM_ARM_GRAVITY;
    for (int i = 0; i < SIM_ARM_DOF; i++) {
        a->tau_cmd[i] = 0.0;
        a->tau_noise[i] = 0.0;
        a->brake[i] = 0.0;
        a->brake_tau[i] = 0.0;
        sim_lag_set(&a->current[i], 0.0);
    }
    a->f_ext[0] = a->f_ext[1] = a->f_ext[2] = 0.0;
    a->tau_ext[0] = a->tau_ext[1] = 0.0;
    if (a->has_wall)
        sim_wall_reset(&a->wall);
    if (a->has_obstacles)
        sim_obstacles_reset(&a->obstacles);
}

int sim_arm_torque_valid(const double tau[SIM_ARM_DOF])
{
    for (int i = 0; i < SIM_ARM_DOF; i++)
        if (!isfinite(tau[i]) || fabs(tau[i]) > SIM_ARM_TAU_ABSURD)
            return 0;
    return 1;
}

int sim_arm_set_torque(sim_arm_t *a, const double tau[SIM_ARM_DOF])
{
    if (!sim_arm_torque_valid(tau)) {
        a->tau_cmd[0] = a->tau_cmd[1] = 0.0;
        for (int i = 0; i < SIM_ARM_DOF; i++)
            if (a->current[i].decay == 0.0) /* no current lag: the torque is the command */
                sim_lag_set(&a->current[i], 0.0);
        return -1;
    }
    int n = 0;
    for (int i = 0; i < SIM_ARM_DOF; i++) {
        const double lim = a->cfg.tau_max[i];
        double t = tau[i];
        if (t > lim) {
            t = lim;
            n++;
        } else if (t < -lim) {
            t = -lim;
            n++;
        }
        a->tau_cmd[i] = t;
        if (a->current[i].decay == 0.0)
            sim_lag_set(&a->current[i], t);
    }
    a->clamps += (uint64_t)n;
    return n;
}

void sim_arm_set_brake(sim_arm_t *a, const double b[SIM_ARM_DOF])
{
    for (int i = 0; i < SIM_ARM_DOF; i++)
        a->brake[i] = (b != NULL && isfinite(b[i]) && b[i] > 0.0) ? b[i] : 0.0;
}

void sim_arm_set_disturbance(sim_arm_t *a, const double tau[SIM_ARM_DOF])
{
    for (int i = 0; i < SIM_ARM_DOF; i++)
        a->tau_noise[i] = isfinite(tau[i]) ? tau[i] : 0.0;
}

void sim_arm_set_external_force(sim_arm_t *a, const double f[3])
{
    for (int i = 0; i < 3; i++)
        a->f_ext[i] = isfinite(f[i]) ? f[i] : 0.0;
}

void sim_arm_step(sim_arm_t *a)
{
    const dJointID j[SIM_ARM_DOF] = {a->hinge1, a->hinge2};
    for (int i = 0; i < SIM_ARM_DOF; i++) {
        const double rate = dJointGetHingeAngleRate(j[i]);
        double motor;
        if (a->brake[i] > 0.0) {                /* shorted windings: -B w, amplifier off */
            motor = -a->brake[i] * rate;
            sim_lag_set(&a->current[i], 0.0);
            a->brake_tau[i] = motor;
        } else {
            sim_lag_step(&a->current[i], a->tau_cmd[i], &motor); /* mean over this step */
            a->brake_tau[i] = 0.0;
        }
        dJointAddHingeTorque(j[i], motor + a->tau_noise[i] - a->cfg.damping[i] * rate);
    }
    /* the points where forces act, at the start of the step (J_p^T F below) */
    dVector3 elbow3;
    dJointGetHingeAnchor(a->hinge2, elbow3);
    const double elbow[2] = {elbow3[0], elbow3[1]};
    const dReal *pt = dBodyGetPosition(a->tool);
    const double tool_p[2] = {pt[0], pt[1]};
    const int pushed = a->f_ext[0] != 0.0 || a->f_ext[1] != 0.0 || a->f_ext[2] != 0.0;
    if (pushed)
        dBodyAddForce(a->tool, a->f_ext[0], a->f_ext[1], a->f_ext[2]);
    if (a->has_wall)
        sim_wall_before_step(&a->wall);
    if (a->has_obstacles)
        sim_obstacles_before_step(&a->obstacles);
    /* --- wrist hook (sim_wrist_run.h): forces of bodies added to this world --- */
    if (a->pre_step != NULL)
        a->pre_step(a->pre_step_ctx);
    /* --- end wrist hook --- */
    dWorldStep(a->world, a->h);
    double tau[SIM_ARM_DOF] = {0.0, 0.0};
    if (a->has_wall) {
        sim_wall_after_step(&a->wall);
        if (a->wall.contact) {
            const double f[2] = {a->wall.fb.f1[0], a->wall.fb.f1[1]};
            sim_tau_ext_add(a->wall.pos, f, elbow, 1, tau);
        }
    }
    if (a->has_obstacles)
        sim_obstacles_after_step(&a->obstacles, elbow, tau);
    if (pushed)
        sim_tau_ext_add(tool_p, a->f_ext, elbow, 1, tau);
    a->tau_ext[0] = tau[0];
    a->tau_ext[1] = tau[1];
    if (a->has_obstacles && a->obstacles.in_contact) {
        a->truth_contact = 1;
        a->truth_force = fmax(a->truth_force, a->obstacles.force);
    }
    if (a->has_wall && a->wall.contact) {
        const double *f = a->wall.fb.f1;
        a->truth_contact = 1;
        a->truth_force = fmax(a->truth_force, sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
    }
    a->steps++;
    for (int i = 0; i < SIM_ARM_DOF; i++) {
        /* hinge angles are wrapped to (-pi, pi]: follow them continuously (|step| << pi) */
        const double wrapped = dJointGetHingeAngle(j[i]);
        a->theta[i] += remainder(wrapped - a->theta[i], SIM_ARM_TWO_PI);
    }
}

void sim_arm_truth_take(sim_arm_t *a, double *force, int *contact)
{
    *force = a->truth_force;
    *contact = a->truth_contact;
    a->truth_force = 0.0;
    a->truth_contact = 0;
}

void sim_arm_read(const sim_arm_t *a, sim_arm_reading_t *r)
{
    r->theta[0] = a->theta[0];
    r->theta[1] = a->theta[1];
    r->theta_dot[0] = dJointGetHingeAngleRate(a->hinge1);
    r->theta_dot[1] = dJointGetHingeAngleRate(a->hinge2);
    /* force on link 2 from the tool = -f1; tare the tool weight (+m g z on the tool at rest) */
    const dJointFeedback *fb = &a->sensor_fb;
    r->wrench[0] = -fb->f1[0];
    r->wrench[1] = -fb->f1[1];
    r->wrench[2] = -fb->f1[2] + a->tool_mass * SIM_ARM_GRAVITY;
    r->wrench[3] = -fb->t1[0];
    r->wrench[4] = -fb->t1[1];
    r->wrench[5] = -fb->t1[2];
    r->tau_applied[0] = a->brake[0] > 0.0 ? a->brake_tau[0] : a->current[0].y;
    r->tau_applied[1] = a->brake[1] > 0.0 ? a->brake_tau[1] : a->current[1].y;
    const dReal *pe = dBodyGetPosition(a->tool);
    r->endpoint[0] = pe[0];
    r->endpoint[1] = pe[1];
    r->tau_ext[0] = a->tau_ext[0];
    r->tau_ext[1] = a->tau_ext[1];
}

void sim_arm_joint_rates(const sim_arm_t *a, double rate[SIM_ARM_DOF])
{
    rate[0] = dJointGetHingeAngleRate(a->hinge1);
    rate[1] = dJointGetHingeAngleRate(a->hinge2);
}

static double body_energy(dBodyID b)
{
    dMass m;
    dBodyGetMass(b, &m);
    const dReal *v = dBodyGetLinearVel(b);
    const dReal *w = dBodyGetAngularVel(b);
    const dReal *R = dBodyGetRotation(b); /* 3x4 row-major, body -> world */
    /* omega in body frame: wb = R^T w */
    double wb[3];
    for (int k = 0; k < 3; k++)
        wb[k] = R[0 * 4 + k] * w[0] + R[1 * 4 + k] * w[1] + R[2 * 4 + k] * w[2];
    double rot = 0.0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            rot += wb[r] * m.I[r * 4 + c] * wb[c];
    return 0.5 * m.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 0.5 * rot;
}

double sim_arm_kinetic_energy(const sim_arm_t *a)
{
    return body_energy(a->link1) + body_energy(a->link2) + body_energy(a->tool);
}

static int vec_finite(const dReal *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

int sim_arm_state_finite(const sim_arm_t *a)
{
    const dBodyID b[3] = {a->link1, a->link2, a->tool};
    for (int i = 0; i < 3; i++) {
        if (!vec_finite(dBodyGetPosition(b[i]), 3) || !vec_finite(dBodyGetQuaternion(b[i]), 4) ||
            !vec_finite(dBodyGetLinearVel(b[i]), 3) || !vec_finite(dBodyGetAngularVel(b[i]), 3))
            return 0;
    }
    return isfinite(a->theta[0]) && isfinite(a->theta[1]);
}

const sim_wall_t *sim_arm_wall(const sim_arm_t *a)
{
    return a->has_wall ? &a->wall : NULL;
}

const sim_obstacles_t *sim_arm_obstacles(const sim_arm_t *a)
{
    return a->has_obstacles ? &a->obstacles : NULL;
}

void sim_arm_model_endpoint(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF],
                            double xy[2])
{
    xy[0] = p->l1 * cos(theta[0]) + p->l2 * cos(theta[0] + theta[1]);
    xy[1] = p->l1 * sin(theta[0]) + p->l2 * sin(theta[0] + theta[1]);
}

void sim_arm_model_inertia(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF], double m[4])
{
    const double c3 = cos(theta[1]);
    m[0] = p->i1 + p->i2 + p->m1 * p->lc1 * p->lc1 +
           p->m2 * (p->l1 * p->l1 + p->lc2 * p->lc2 + 2.0 * p->l1 * p->lc2 * c3);
    m[1] = p->i2 + p->m2 * (p->lc2 * p->lc2 + p->l1 * p->lc2 * c3);
    m[2] = m[1];
    m[3] = p->i2 + p->m2 * p->lc2 * p->lc2;
}

void sim_arm_model_coriolis(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF],
                            const double theta_dot[SIM_ARM_DOF], double c[SIM_ARM_DOF])
{
    const double h = p->m2 * p->l1 * p->lc2 * sin(theta[1]);
    c[0] = -h * (2.0 * theta_dot[0] * theta_dot[1] + theta_dot[1] * theta_dot[1]);
    c[1] = h * theta_dot[0] * theta_dot[0];
}

void sim_arm_model_accel(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF],
                         const double theta_dot[SIM_ARM_DOF], const double tau[SIM_ARM_DOF],
                         double theta_ddot[SIM_ARM_DOF])
{
    double m[4], c[2];
    sim_arm_model_inertia(p, theta, m);
    sim_arm_model_coriolis(p, theta, theta_dot, c);
    const double r0 = tau[0] - c[0], r1 = tau[1] - c[1];
    const double det = m[0] * m[3] - m[1] * m[2];
    theta_ddot[0] = (m[3] * r0 - m[1] * r1) / det;
    theta_ddot[1] = (-m[2] * r0 + m[0] * r1) / det;
}
