/*
 * sim_arm.h - the Minnesota direct-drive arm as an ODE rigid-body model (double precision).
 *
 * Bodies (each placed at its own centre of mass, as ODE requires):
 *   link1  - joint 1 -> joint 3, mass m1, COM at lc1 along the link.
 *   link2  - joint 3 -> end point, link 2 minus the tool body below, so that link2 + tool
 *            together have exactly m2, lc2 and I2 of docs/interfaces.md.
 *   tool   - a small body (SIM_ARM_TOOL_MASS) at the end point, fixed to link2 by a
 *            dJointFixed with dJointFeedback: the 6-axis force/torque sensor. The plant's
 *            extra tool mass (cfg.tool_mass, a tool/wrist beyond the sensor that the
 *            firmware's model leaves out) is added to this body as a solid sphere of radius
 *            SIM_TOOL_RADIUS, so link2 + tool then weigh m2 + tool_mass.
 * Joints:
 *   hinge1 - world <-> link1 at the origin, axis +z. theta1 = absolute link-1 angle.
 *   hinge2 - link1 <-> link2 at (l1 c1, l1 s1), axis +z. theta3 = link-2 angle relative to link 1.
 *   Joint 2 of the real robot (between joints 1 and 3, Kazerooni et al. 1990 sec. 5) is locked
 *   in all experiments; it is modelled as rigid: link1 is one rigid body through it.
 * Gravity is -9.81 m/s^2 along z and is carried by the hinge constraints: the arm moves in the
 * horizontal plane and is statically balanced, so gravity does no work and produces no torque
 * about the joint axes. The Izz of link1 is I1; Izz(link2) + Izz(tool) + parallel-axis terms = I2.
 *
 * Solver: dWorldStep (direct factorisation of the constraint system) rather than
 * dWorldQuickStep (SOR, fixed iteration count): 3 bodies and 16 constraint rows make the direct
 * solve cheap, it satisfies the joints exactly each step (no iteration error that would leak
 * into the joint accelerations, the energy balance and the sensor reading) and it copes with the
 * 1:70 mass ratio between tool and link2, where SOR converges slowly.
 * ERP = 0.2 and CFM = 1e-12 (world defaults for all joints). CFM regularises the constraint
 * solve; its compliance leaks into the free joint motion in proportion to CFM: measured
 * relative error of the one-step joint accelerations roughly 1e-4 at 1e-9, 5e-7 at 1e-11 and
 * 5e-8 at 1e-12 (test_sim_arm). As a spring, kp = ERP/(h CFM) = 2e15 N/m: rigid. ERP 0.2 removes 20 % of
 * the (round-off sized) joint drift per step; energy drift over 1 s of free motion is < 1e-6.
 * The wall contact (cfg.wall_enabled, sim_wall.h) carries its own per-contact ERP/CFM
 * (stiffness and damping); its contact joint is rebuilt before every dWorldStep.
 * Cost: about 1.8 us per dWorldStep on this machine (10 kHz -> 1.8 % of one core).
 *
 * Force/torque sensor (arm_state_t.wrench): the force and torque the tool exerts on link 2 at
 * the end point, world frame, tared for the tool weight (as a real sensor is zeroed at rest),
 * sign "by the environment on the arm". In free space it reads -m_tool a_tool (the tool's own
 * inertial force, m_tool = SIM_ARM_TOOL_MASS + cfg.tool_mass), below 0.05 N at 1 m/s^2 without
 * the extra tool mass. Against the wall it reads the contact force. Sensor bias and noise are
 * added by the sensing model (sim_plant.h), not here.
 *
 * Motor torques: the command is clamped to |tau_i| <= tau_max_i (amplifier current limit,
 * counted); the motor torque follows it through the current loop, a first-order lag of time
 * constant cfg.current_lag_s (sim_lag.h: exact for the held command; the torque applied over a
 * physics step is the lag's exact mean over that step, so the joint impulse is exact);
 * current_lag_s = 0 applies the command directly (the motor torque is the command, also before
 * any step). Joint viscous friction -b_i theta_dot_i is added explicitly each physics step
 * (direct drive, no gearbox). Explicit damping is stable for b_i h / M_ii < 2; sim_arm_init
 * refuses b_i h > SIM_ARM_DAMPING_HMAX * M_min so it stays far inside that.
 * Coulomb joint friction cfg.coulomb[i] (N m) is a stick-slip model solved by ODE itself: each
 * hinge's built-in motor with target rate 0 and maximum torque dParamFMax = coulomb[i] is a
 * bounded LCP row, so a joint sticks while the torque needed to hold it is below coulomb[i] and
 * slides against exactly -coulomb[i] sign(rate) otherwise. Being part of the implicit constraint
 * solve it is stable at any step (no tanh(rate/eps) stiffness, no creep at rest); 0 adds no row.
 * Obstacles (cfg.obstacles_enabled, sim_obstacles.h): boxes in the workspace, capsule geoms on
 * the links, soft contact joints rebuilt before every dWorldStep like the wall's.
 * External joint torques (sim_arm_reading_t.tau_ext): after every step, J_p^T F of every
 * contact on the arm (each obstacle contact joint's feedback at its contact point, the wall
 * contact at its point) plus the external test force f_ext at the end point, with p and the
 * elbow taken at the start of the step (where the contacts were found). Ground truth, no noise:
 * the sensing model adds that (sim_run). Like the wrench it is the value of the last step.
 * Storage: sim_arm_t is caller-owned; sim_arm_init allocates the ODE world inside it and
 * sim_arm_destroy frees it.
 */
#ifndef HC_SIM_ARM_H
#define HC_SIM_ARM_H

#include <stdint.h>

#include <ode/ode.h>

#include "sim_lag.h"
#include "sim_obstacles.h"
#include "sim_wall.h"

#define SIM_ARM_DOF 2
#define SIM_ARM_GRAVITY 9.81          /* m/s^2, along -z */
#define SIM_ARM_TOOL_MASS 0.05        /* kg: sensor flange + tool body beyond the sensor */
#define SIM_ARM_TOOL_IZZ 1.8e-5       /* kg m^2: about its COM (solid sphere r = 0.03 m) */
#define SIM_ARM_ERP 0.2
#define SIM_ARM_CFM 1e-12
#define SIM_ARM_TAU_ABSURD 1.0e4      /* N m: |tau| above this (or non-finite) is rejected */
#define SIM_ARM_DAMPING_HMAX 0.1      /* max b h / M_min accepted by sim_arm_init */
#define SIM_ARM_TOOL_MASS_MAX 5.0     /* kg: largest extra tool mass */
#define SIM_ARM_COULOMB_MAX 50.0      /* N m: largest Coulomb friction torque */
#define SIM_ARM_CURRENT_LAG_MAX 0.02  /* s: largest current-loop time constant */

typedef struct {
    double l1, l2;    /* m: link lengths (joint 1 -> joint 3, joint 3 -> end point) */
    double m1, m2;    /* kg: link masses; m2 includes sensor + tool */
    double lc1, lc2;  /* m: COM distance from the proximal joint */
    double i1, i2;    /* kg m^2: inertia about the COM, vertical axis (rotors included) */
} sim_arm_params_t;

typedef struct {
    sim_arm_params_t p;
    double physics_hz;                  /* Hz: ODE step rate, h = 1/physics_hz */
    double theta0[SIM_ARM_DOF];         /* rad: initial theta1, theta3 */
    double theta_dot0[SIM_ARM_DOF];     /* rad/s: initial rates */
    double tau_max[SIM_ARM_DOF];        /* N m: motor torque limits (> 0) */
    double damping[SIM_ARM_DOF];        /* N m s/rad: joint viscous friction (>= 0) */
    double coulomb[SIM_ARM_DOF];        /* N m: Coulomb joint friction, [0, 50] */
    double tool_mass;                   /* kg: extra tool mass beyond the sensor, [0, 5] */
    double current_lag_s;               /* s: current-loop time constant, [0, 0.02] */
    int wall_enabled;                   /* 1: a wall (cfg.wall) is in the world */
    sim_wall_config_t wall;
    int obstacles_enabled;              /* 1: cfg.obstacles (at least one box) are in the world */
    sim_obstacles_config_t obstacles;
} sim_arm_config_t;

typedef struct {
    double theta[SIM_ARM_DOF];       /* rad: theta1 (absolute), theta3 (relative), unwrapped */
    double theta_dot[SIM_ARM_DOF];   /* rad/s */
    double wrench[6];                /* N, N m: [fx fy fz tx ty tz], world frame, env on arm */
    double tau_applied[SIM_ARM_DOF]; /* N m: actual motor torque (limited command after the
                                      * current lag) at the end of the last step */
    double endpoint[2];              /* m: end point x, y (tool body position) */
    double tau_ext[SIM_ARM_DOF];     /* N m: external joint torques J_p^T F of the last step's
                                      * contacts (obstacles, wall) and f_ext, ground truth */
} sim_arm_reading_t;

typedef struct {
    sim_arm_config_t cfg;
    dWorldID world;
    dBodyID link1, link2, tool;
    dJointID hinge1, hinge2, sensor;
    dJointFeedback sensor_fb;        /* filled by ODE on every step */
    double lcb2;                     /* m: COM distance of the link2 body alone */
    double tool_mass;                /* kg: mass of the tool body (SIM_ARM_TOOL_MASS + extra) */
    double h;                        /* s: physics step */
    double tau_cmd[SIM_ARM_DOF];     /* N m: motor torque command being held (limited) */
    sim_lag_t current[SIM_ARM_DOF];  /* current loops: output = actual motor torque, N m */
    int has_wall;
    sim_wall_t wall;                 /* valid if has_wall */
    int has_obstacles;
    sim_obstacles_t obstacles;       /* valid if has_obstacles */
    double tau_ext[SIM_ARM_DOF];     /* N m: J_p^T F of the last step's contacts and f_ext */
    double tau_noise[SIM_ARM_DOF];   /* N m: additive torque disturbance (noise), not limited */
    double f_ext[3];                 /* N: external force on the tool at the end point, world */
    double theta[SIM_ARM_DOF];       /* rad: unwrapped joint angles, updated every step */
    double brake[SIM_ARM_DOF];       /* N m s/rad: dynamic-brake coefficient, 0 = not braking
                                      * (sim_arm_set_brake) */
    double brake_tau[SIM_ARM_DOF];   /* N m: brake torque of the last step (0 when not braking) */
    uint64_t steps;                  /* physics steps since init (reset keeps counting) */
    double truth_force;              /* N: ground truth since the last sim_arm_truth_take: the
                                      * largest contact force magnitude on the arm in a step
                                      * (boxes: the largest joint's; the wall: its contact
                                      * joint's, normal and friction together, not only the
                                      * normal force wall.normal_force) */
    int truth_contact;               /* 1: some step since then had a contact */
    uint64_t clamps;                 /* torque components clamped to tau_max */
    /* --- wrist hook: called right before every dWorldStep when set (NULL after init), so a
     * module owning extra bodies in this world (sim_wrist_run.h) adds its forces --- */
    void (*pre_step)(void *ctx);
    void *pre_step_ctx;
} sim_arm_t;

/* Defaults of docs/interfaces.md: l1 0.50, l2 0.45, m1 7.0, lc1 0.20, I1 0.37,
 * m2 3.5, lc2 0.30, I2 0.12. */
void sim_arm_params_default(sim_arm_params_t *p);
/* Defaults: params above, 10 kHz, theta0 (0, 1.2), rest, tau_max (150, 50), no damping, no
 * Coulomb friction, no extra tool mass, no current lag, no wall (the firmware's model). */
void sim_arm_config_default(sim_arm_config_t *c);

/* Largest joint damping (N m s/rad) sim_arm_init accepts for cfg's physics_hz and params:
 * SIM_ARM_DAMPING_HMAX * min_theta M_22 * physics_hz. */
double sim_arm_max_damping(const sim_arm_config_t *cfg);

/* Build the world. Returns 0, or -1 if the config is invalid (non-positive masses/lengths,
 * lc outside the link, physics_hz outside [100, 1e6], damping negative or too stiff for the
 * explicit step, tau_max <= 0, coulomb, tool_mass or current_lag_s outside their ranges, an
 * invalid wall or obstacles config); nothing is allocated then. An arm that starts inside an
 * obstacle is not refused here (sim_obstacles_overlap; sim_run refuses it). */
int sim_arm_init(sim_arm_t *a, const sim_arm_config_t *cfg);
void sim_arm_destroy(sim_arm_t *a);
/* Back to cfg.theta0 / cfg.theta_dot0 with zero motor torque (command and current loops);
 * the wall's max depth and contact step count keep counting. */
void sim_arm_reset(sim_arm_t *a);

/* 1 if tau is finite and |tau_i| <= SIM_ARM_TAU_ABSURD, else 0. */
int sim_arm_torque_valid(const double tau[SIM_ARM_DOF]);
/* Set the motor torque command held for the following steps, clamped to +-tau_max (the motor
 * torque follows it through the current lag). Returns the number of clamped components. A
 * torque that fails sim_arm_torque_valid is not applied: the command becomes zero and -1 is
 * returned. */
int sim_arm_set_torque(sim_arm_t *a, const double tau[SIM_ARM_DOF]);
/* Additive joint torque disturbance (e.g. noise), applied on top of the limited motor torque. */
/* Dynamic braking (sim_drive.h): while b[i] > 0 joint i gets -b[i] theta_dot_i, evaluated at
 * the start of every physics step (explicit, like the joint damping, and stable under the same
 * bound: callers keep b[i] <= sim_arm_max_damping), instead of the motor torque; the current
 * loop is held at 0 (the amplifier is disconnected), so after the brake it starts from 0.
 * tau_applied reports the brake torque while braking. b = NULL, 0 or non-finite: no brake. */
void sim_arm_set_brake(sim_arm_t *a, const double b[SIM_ARM_DOF]);
void sim_arm_set_disturbance(sim_arm_t *a, const double tau[SIM_ARM_DOF]);

/* External force (N, world frame) applied to the tool at the end point on every following step,
 * as an environment would push (tests, future push scenarios); non-finite components -> 0. */
void sim_arm_set_external_force(sim_arm_t *a, const double f[3]);

/* One ODE step of h = 1/physics_hz (with the wall's contact joint, if any). */
void sim_arm_step(sim_arm_t *a);

/* The ground truth of the steps since the last call (truth_force, truth_contact), then both
 * reset: what ARM_STATE.truth_contact_force / truth_contact report for a control period. */
void sim_arm_truth_take(sim_arm_t *a, double *force, int *contact);
void sim_arm_read(const sim_arm_t *a, sim_arm_reading_t *r);
/* The true joint rates theta1', theta3' (rad/s), as sim_arm_read gives them, cheaper. */
void sim_arm_joint_rates(const sim_arm_t *a, double rate[SIM_ARM_DOF]);
/* Kinetic energy of all bodies, J (from the ODE body velocities). */
double sim_arm_kinetic_energy(const sim_arm_t *a);
/* 1 if every body position, orientation and velocity is finite. */
int sim_arm_state_finite(const sim_arm_t *a);
/* The wall and its ground truth (depth, forces), or NULL without a wall. */
const sim_wall_t *sim_arm_wall(const sim_arm_t *a);
/* The obstacles and their ground truth, or NULL without obstacles. */
const sim_obstacles_t *sim_arm_obstacles(const sim_arm_t *a);

/* Analytic model of docs/interfaces.md (double), for tests and reference. */
void sim_arm_model_inertia(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF], double m[4]);
void sim_arm_model_coriolis(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF],
                            const double theta_dot[SIM_ARM_DOF], double c[SIM_ARM_DOF]);
/* End point (m) of the model: (l1 c1 + l2 c13, l1 s1 + l2 s13). */
void sim_arm_model_endpoint(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF],
                            double xy[2]);
/* theta_ddot = M^-1 (tau - C). */
void sim_arm_model_accel(const sim_arm_params_t *p, const double theta[SIM_ARM_DOF],
                         const double theta_dot[SIM_ARM_DOF], const double tau[SIM_ARM_DOF],
                         double theta_ddot[SIM_ARM_DOF]);

#endif
