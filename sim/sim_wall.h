/*
 * sim_wall.h - a stiff vertical wall for the tool: ODE collision (sphere vs plane), one soft
 * contact joint per physics step, and the ground truth of the contact (docs/arm.md, "The wall").
 *
 * Geometry: the tool is a sphere of radius SIM_TOOL_RADIUS centred at the end point (the tool
 * body of sim_arm). The wall is the plane x = x_wall + SIM_TOOL_RADIUS (ODE plane with normal
 * -x, solid on the x > side), so the END POINT touches it when its x equals x_wall; the arm
 * works on the x < x_wall side. Penetration depth = max(0, x_endpoint - x_wall) (m).
 *
 * Contact: before every dWorldStep the contact joint group is emptied and dCollide(sphere,
 * plane) is asked for one contact point; if the sphere touches (depth >= 0) one dContact joint
 * is created between the tool body and the static world with
 *   mode = dContactSoftERP | dContactSoftCFM | dContactApprox1 | dContactMu2 | dContactFDir1,
 *   soft_erp, soft_cfm from sim_contact_erp_cfm(K, C, h)  (a spring K and damper C),
 *   mu = friction coefficient, fdir1 = +y (the horizontal direction in the wall), mu2 = 0,
 *   bounce = 0.
 * dContactApprox1 makes mu a coefficient: each step the friction force along y is bounded by
 * mu times that step's normal force (without it ODE reads mu as a force in N). The second
 * friction direction is the vertical z, which the hinges already hold rigidly: mu2 = 0 gives it
 * no row, so the friction is exact Coulomb |f_y| <= mu N in the plane of motion (a pyramid
 * and a cone coincide with one tangential direction). The friction row is rigid (world CFM):
 * the tool sticks below mu N and slides above.
 *
 * Spring-damper: with ERP = h K / (h K + C) and CFM = 1 / (h K + C), ODE's contact row gives
 * the normal force lambda = K p_k + (h K + C) v_{k+1} (p penetration at the start of the step,
 * v the penetration rate after it), i.e. m (v_{k+1} - v_k)/h = F - K p_{k+1} - C v_{k+1}:
 * implicit Euler of m p'' = F - K p - C p'. It is unconditionally stable for any K, C, h
 * (ODE manual, "How do I make spring and damper constraints?"). The row is a one-sided
 * (lambda >= 0) LCP row: the wall pushes, never pulls. In steady state lambda = K p exactly.
 *
 * Ground truth after each step: penetration depth and its maximum, the normal force the
 * contact joint applied (dJointFeedback, >= 0; 0 when there was no contact joint), the
 * friction force, and the number of steps with a contact joint.
 * Storage: sim_wall_t is caller-owned (inside sim_arm_t); sim_wall_init creates the ODE space,
 * geoms and joint group in it, sim_wall_destroy frees them.
 */
#ifndef HC_SIM_WALL_H
#define HC_SIM_WALL_H

#include <stdint.h>

#include <ode/ode.h>

#define SIM_TOOL_RADIUS 0.02              /* m: the tool tip, a sphere at the end point */
#define SIM_WALL_STIFFNESS_DEFAULT 2.0e5  /* N/m */
#define SIM_WALL_DAMPING_DEFAULT 50.0     /* N s/m (docs/arm.md §11-§12) */
#define SIM_WALL_FRICTION_DEFAULT 0.2     /* Coulomb coefficient */
#define SIM_WALL_MAX_PEN_DEFAULT 0.01     /* m */

typedef struct {
    double x;               /* m: the end point's x when it touches the wall */
    double stiffness;       /* N/m: K, in (0, 1e8] */
    double damping;         /* N s/m: C, in [0, 1e5] */
    double friction;        /* Coulomb coefficient mu, in [0, 2] */
    double max_penetration; /* m: deeper than this is a blow-up (checked by the caller) */
} sim_wall_config_t;

typedef struct {
    sim_wall_config_t cfg;
    dWorldID world;
    dBodyID tool;
    dSpaceID space;
    dGeomID plane, sphere;
    dJointGroupID group;
    dJointID contact;              /* the contact joint of the current step, 0 if none */
    dJointFeedback fb;             /* filled by ODE for the contact joint */
    double normal[3];              /* contact normal of the current step (into the tool) */
    double pos[3];                 /* m: contact point of the current step, world */
    double fdir[3];                /* unit: its friction direction 1 (+y), world */
    double geom_depth;             /* m: its dContactGeom depth (0 without a contact) */
    double erp, cfm;               /* soft_erp (1), soft_cfm (m/(N s)) of the contact */
    double depth;                  /* m: penetration after the last step (>= 0) */
    double max_depth;              /* m: deepest penetration since init */
    double normal_force;           /* N: normal force of the last step's contact (>= 0) */
    double friction_force;         /* N: wall friction on the tool along +y, last step */
    int in_contact;                /* 1 if the last step had a contact joint */
    uint64_t contact_steps;        /* steps with a contact joint since init */
} sim_wall_t;

/* Defaults: x 0 (not meaningful: give it), K 2e5 N/m, C 50 N s/m, mu 0.2, 0.01 m. */
void sim_wall_config_default(sim_wall_config_t *c);

/* The implicit-Euler spring-damper as ODE soft-contact parameters for step h (s):
 * ERP = h k / (h k + c) (dimensionless), CFM = 1 / (h k + c) (m/(N s)). k in N/m must be > 0
 * and c in N s/m >= 0 (so CFM > 0 and ERP in (0, 1]), h > 0, all finite. Returns 0, or -1 on
 * invalid input (outputs untouched). */
int sim_contact_erp_cfm(double k, double c, double h, double *erp, double *cfm);

/* 1 if the config is valid (ranges above, x finite). */
int sim_wall_config_valid(const sim_wall_config_t *c);

/* Attach a wall to world for the body tool (its position = the end point), physics step h.
 * Returns 0, or -1 on an invalid config or h (nothing created). Depth and maximum start at 0:
 * call sim_wall_reset once the tool is where it starts. */
int sim_wall_init(sim_wall_t *w, const sim_wall_config_t *cfg, dWorldID world, dBodyID tool,
                  double h);
void sim_wall_destroy(sim_wall_t *w);
/* Before dWorldStep: replace the contact joint of the previous step by this step's (if any). */
void sim_wall_before_step(sim_wall_t *w);
/* After dWorldStep: update depth, maximum, forces, contact_steps. */
void sim_wall_after_step(sim_wall_t *w);
/* Drop the contact joint and the last-step forces (arm reset); depth from the tool position;
 * max_depth and contact_steps keep counting. */
void sim_wall_reset(sim_wall_t *w);

#endif
