/*
 * sim_wrist.h - the passive hydraulic Stewart wrist (Goswami & Peshkin, IJRR 1999, Fig. 2) as an
 * ODE body on a base body (double precision).
 *
 * Mechanics: a platform body (mass SIM_WRIST_MASS, solid-disc inertia, its origin {p} at its
 * centre of mass) on six massless prismatic legs with ball ends: leg i from base attachment b_i
 * (fixed in the base body) to platform attachment p_i (fixed in the platform). The legs carry
 * only axial forces F_i (N, positive = pushing the platform away from the base), so the platform
 * receives the wrench J^T F at {p} (J the leg Jacobian, row i = [l_i^T, (r_i x l_i)^T], world
 * frame, l_i the unit leg direction, r_i = p_i - {p}) and the base the opposite forces at the b_i.
 * The legs are coupled by the 66-damper network (sim_damper_net.h): F = -D qdot, D = A_j^-1,
 * qdot = J v_p - u the leg rates (v_p = platform twist [v; w] at {p}, u_i = l_i . velocity of
 * the base at b_i). Beyond +-SIM_WRIST_STROKE of the nominal leg length an end stop adds
 * -SIM_WRIST_K_STOP (excess) to F_i; an optional centring spring per leg (k_center, N/m, default 0
 * = the pure damper wrist of the paper) adds -k_center (q_i - q0_i). The platform's weight is not carried by the dampers (they
 * would let it sink): its gravity is off (a counterbalance spring, not modelled, in the real
 * wrist); everything else in the world acts on it (contacts with the wall).
 *
 * Stiff damping, implicit, with the contact: before every dWorldStep sim_wrist_pre_step solves
 * the linearly implicit (backward Euler) platform velocity together with the wall contact that
 * ODE's step will apply to the platform (sim_wrist_contact.h):
 *     (M + h J^T D J) v+ = M v + h (w_ext + J^T F_el) + h J^T D u + h J_c^T lambda,
 *     lambda = the contact rows' forces (normal >= 0, Coulomb friction), the same rows, ERP and
 *     CFM as ODE's contact joint (a 2 x 2 box LCP, solved exactly)
 * (M = diag(m I, R I_body R^T), h the physics step, w_ext the applied push, F_el the elastic leg
 * forces: centring spring and end stops) and applies the damper forces F_d = -D (J v+ - u) it
 * implies, as ordinary forces (equal and opposite on the base). ODE's step then solves the same
 * contact rows for the platform (its own island: the legs are forces, not joints) and arrives at
 * the same lambda and v+: the damper force is the one of the platform's actual velocity. At rest
 * on the wall v+ = 0, F_d = 0 and the wall carries the whole elastic force J^T F_el, at every step
 * and every damping (D up to 1/SIM_NET_A_MIN = 1e6 N s/m). (Predicted without the contact, as
 * before, v+ = h (M + hC)^-1 J^T F_el at rest: the damper then cancelled hC/(M + hC) of the spring
 * force and the wall got only M/(M + hC) of it, 1-D m/(m + h d): 66 % in wall_wrist at 10 kHz.)
 * With the base held and no contact this is exactly backward Euler for the damper:
 * v+ = (M + hC)^-1 (M v + h w), C = J^T D J >= 0, whose velocity map has all eigenvalues in
 * (0, 1]: unconditionally stable and never overshooting, for any damping at any step. Explicit
 * damping would need h lambda_max(M^-1 C) < 2: for this platform (0.1 kg, 8e-5 kg m^2) and a leg
 * damping of 1000 N s/m that is h < 1e-4 s already, and the synthesis routinely asks for
 * near-zero accommodations (rigid directions). The base's motion enters at its start-of-step
 * velocity u (first order, like the rest of the step); the gyroscopic torque is left out of the
 * prediction (it is second order in the platform's rate). The elastic forces are explicit
 * (k h^2 / m = 2e-4 for the end stop: far inside the stability limit 4).
 *
 * Storage: caller-owned sim_wrist_t; the platform body lives in the caller's world and is
 * destroyed with it (or by sim_wrist_destroy).
 */
#ifndef HC_SIM_WRIST_H
#define HC_SIM_WRIST_H

#include <stdint.h>

#include <ode/ode.h>

#include "sim_damper_net.h"
#include "sim_wall.h"
#include "sim_wrist_contact.h"

#define SIM_WRIST_LEGS 6
#define SIM_WRIST_MASS 0.1            /* kg: platform + tool */
#define SIM_WRIST_RADIUS_B 0.06       /* m: base attachment circle */
#define SIM_WRIST_RADIUS_P 0.04       /* m: platform attachment circle */
#define SIM_WRIST_HEIGHT 0.05         /* m: platform above the base plane, nominal */
#define SIM_WRIST_STROKE 0.01         /* m: free leg travel either side of nominal */
#define SIM_WRIST_K_STOP 2.0e4        /* N/m: end-stop stiffness beyond the stroke */

typedef struct {
    dWorldID world;
    dBodyID base;                          /* not owned */
    dBodyID plat;                          /* owned (created in world) */
    double mount[3];                       /* m: {p} at nominal, in the base body frame */
    double b[SIM_WRIST_LEGS][3];           /* m: base attachments, base body frame */
    double p[SIM_WRIST_LEGS][3];           /* m: platform attachments, platform frame ({p} origin) */
    double q0[SIM_WRIST_LEGS];             /* m: nominal leg lengths */
    double h;                              /* s: physics step */
    sim_net_t net;                         /* damper values in force */
    double aj[36];                         /* m/(N s): the network's port accommodation */
    double dmp[36];                        /* N s/m: D = (A_j + A_MIN I)^-1 */
    double w_ext[6];                       /* N, N m: push on the platform at {p}, world frame */
    double len[SIM_WRIST_LEGS];            /* m: leg lengths at the last pre-step */
    double rate[SIM_WRIST_LEGS];           /* m/s: leg rates implied by the implicit step */
    double force[SIM_WRIST_LEGS];          /* N: leg forces applied in the last step */
    double force_el[SIM_WRIST_LEGS];       /* N: their elastic part (centring spring + end stop) */
    const sim_wall_t *wall;                /* the wall contact on the platform (NULL: none) */
    sim_wrist_contact_t contact;           /* its rows in the last pre-step (active 0: none) */
    double contact_force[2];               /* N: normal, friction (along contact.fdir) predicted */
    uint64_t stops;                        /* steps with a leg on its end stop */
    double k_center;                       /* N/m: centring spring per leg (0: pure dampers) */
} sim_wrist_t;

/* The project's nominal Stewart geometry (the firmware's wrist_stewart_nominal in binary64):
 * relative to {p}, base points at radius 0.06 m, z = -0.05 m, at 120 k + 10 s degrees, platform
 * points at radius 0.04 m, z = 0, at 120 k + 50 s degrees (leg 2k + (s+1)/2, s = -1, +1). */
void sim_wrist_nominal(double b[SIM_WRIST_LEGS][3], double p[SIM_WRIST_LEGS][3]);

/* Create the platform in `world` on `base`, {p} at base-frame point mount (its axes parallel to
 * the base body's), at rest relative to the base, with net (validated: sim_net_valid) in force.
 * h = the physics step (s). Returns 0, or -1 (invalid net, h <= 0; nothing created). */
int sim_wrist_init(sim_wrist_t *w, dWorldID world, dBodyID base, const double mount[3], const sim_net_t *net,
                   double h);
void sim_wrist_destroy(sim_wrist_t *w);

/* New damper values (from wrist_config_t). Returns 0, or -1 (invalid; the old values stay). */
int sim_wrist_set_net(sim_wrist_t *w, const sim_net_t *net);

/* Centring spring per leg, N/m, [0, 1e5] (explicit like the end stop: k h^2 / m <= 1e-2).
 * Returns 0 or -1 (out of range; unchanged). */
int sim_wrist_set_center_spring(sim_wrist_t *w, double k);

/* The wall whose contact joint ODE's step applies to the platform (its tool body must be w->plat;
 * NULL: none). Its rows are solved with the dampers in every following pre-step; the wall must
 * outlive the wrist or be detached. Without it (NULL) the damper velocity is predicted without the
 * contact, i.e. the behaviour before this was added (docs/wrist.md's comparison). */
void sim_wrist_set_wall(sim_wrist_t *w, const sim_wall_t *wall);

/* Back to the nominal pose relative to the base, at the base's velocity; push cleared. */
void sim_wrist_reset(sim_wrist_t *w);

/* The push (wrench at {p}, world frame, N and N m) applied on every following step. */
void sim_wrist_set_push(sim_wrist_t *w, const double wrench[6]);

/* Call right before each dWorldStep, after the wall's sim_wall_before_step (its contact joint of
 * this step exists): leg kinematics, the implicit damper forces solved with the contact, end
 * stops, the push; adds the forces to platform and base. */
void sim_wrist_pre_step(sim_wrist_t *w);

/* Leg Jacobian (6 x 6, row-major, world frame, twist at {p}) at the current pose. */
void sim_wrist_jacobian(const sim_wrist_t *w, double jac[36]);

/* Platform twist relative to the base (world frame): [v_p - v_base(p); w_p - w_base]. */
void sim_wrist_relative_twist(const sim_wrist_t *w, double tw[6]);

/* Platform pose relative to its nominal pose in the base frame: position (m) and the rotation
 * vector (rad, small-angle: the axis-angle of R_nominal^T R), base frame. */
void sim_wrist_pose(const sim_wrist_t *w, double pose[6]);

/* The task-space accommodation the network realises at the current pose, task frame at t (m,
 * relative to {p}, world axes): A_t = K^-1 A_j K^-T, K = J J_off(t). Returns 0 or -1 (J singular). */
int sim_wrist_realised_at(const sim_wrist_t *w, const double t[3], double at[36]);

/* The 6 x 6 task-frame offset of eq. (18) in binary64: v_p = v_t + t x w. */
void sim_wrist_task_offset(const double t[3], double off[36]);

#endif
