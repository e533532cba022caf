/*
 * sim_wrist_contact.h - the wrist platform's implicit damper step solved together with its wall
 * contact (double precision).
 *
 * Why: the damper forces F_d = -D (J v+ - u) are applied to the platform as ordinary forces
 * before dWorldStep, so v+ (the platform twist at the end of the step) has to be predicted.
 * Predicted without the contact, a platform at rest on the wall gets v+ = h (M + hC)^-1 w
 * (w the spring wrench that the wall balances), the damper force -C v+ cancels a fraction
 * hC/(M + hC) of w and the wall receives only M/(M + hC) of it (1-D: m/(m + h d), 66 % for
 * wall_wrist at 10 kHz, 0.1 % for a 1e6 N s/m damper): a damper at rest carrying force.
 * Here the prediction contains the contact rows that ODE's step will solve, with the same
 * parameters, so the v+ (and the contact forces) are those of ODE's step: at rest v+ = 0, the
 * damper force is zero and the wall receives the whole spring force, at any step and damping.
 *
 * The system (one step, platform twist v = [v; w] at the body origin, world frame):
 *     (M + h C) v+ = b + h J_c^T lambda,        b = M v + h (w_ext + J^T (F_spring + D u) + tau_gyro)
 * (C = J^T D J, ODE's dWorldStep equation M (v+ - v) = h (f + J_c^T lambda) with the damper
 * force f_d = J^T D (u - J v+) moved to the left). The contact joint (ODE contact.cpp, body 1 =
 * the platform, body 2 = the static world) gives up to two rows, each J_k = [d_k; c x d_k]
 * (c = contact point - body origin): the normal row d = n, which ODE solves as
 *     w_n = J_n v+ - c_n + cfm_n lambda_n >= 0,  lambda_n >= 0,  w_n lambda_n = 0,
 *     c_n = min(erp (depth - surface layer)+ / h, max correcting velocity)
 * (with ERP, CFM from a spring K and damper C_w this is implicit Euler of the wall's K p + C_w p':
 * sim_wall.h), and the friction row d = fdir1 (only if mu > 0), rigid up to the world CFM:
 *     w_f = J_f v+ + cfm_f lambda_f,  |lambda_f| <= mu lambda_n (dContactApprox1: mu a coefficient),
 *     lambda_f = +mu lambda_n -> w_f <= 0,  lambda_f = -mu lambda_n -> w_f >= 0,  else w_f = 0.
 * With Y = (M + hC)^-1 [b, J_n^T, J_f^T]: w = G lambda + r, G = h J_c (M + hC)^-1 J_c^T +
 * diag(cfm_n, cfm_f), r = J_c (M + hC)^-1 b - [c_n; 0]: a 2 x 2 box LCP, solved exactly by its
 * cases (no contact force; sticking; sliding either way), the first that satisfies all the
 * conditions; then v+ = (M + hC)^-1 (b + h J_c^T lambda).
 */
#ifndef HC_SIM_WRIST_CONTACT_H
#define HC_SIM_WRIST_CONTACT_H

typedef struct {
    int active;          /* 1: a contact joint on the platform this step */
    double normal[3];    /* unit, world: into the platform (ODE contact normal, body 1) */
    double fdir[3];      /* unit, world: friction direction 1 (perpendicular to normal) */
    double arm[3];       /* m: contact point - platform origin, world */
    double depth;        /* m: penetration of the contact geom (dContactGeom.depth) */
    double layer;        /* m: world contact surface layer (dWorldGetContactSurfaceLayer) */
    double max_vel;      /* m/s: world max correcting velocity (dWorldGetContactMaxCorrectingVel) */
    double erp;          /* 1: soft ERP of the normal row */
    double cfm;          /* m/(N s): soft CFM of the normal row */
    double mu;           /* 1: Coulomb coefficient (dContactApprox1); 0: no friction row */
    double cfm_f;        /* m/(N s): CFM of the friction row (the world's) */
} sim_wrist_contact_t;

/* Solve the system above. lhs = M + h C (6 x 6 row-major, symmetric positive definite; not
 * modified), b as above (N s), h the step (s), c the contact (NULL or !active: no rows).
 * Out: v (the twist v+, m/s and rad/s), lambda[0] normal force (N, >= 0), lambda[1] friction
 * force along fdir (N). Returns 0, or -1 if lhs is singular (outputs undefined). */
int sim_wrist_contact_solve(const double lhs[36], const double b[6], double h, const sim_wrist_contact_t *c,
                            double v[6], double lambda[2]);

#endif
