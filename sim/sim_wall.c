/*
 * sim_wall.c - wall contact (ODE sphere vs plane, soft contact joint). Contract: sim_wall.h.
 */
#include "sim_wall.h"

#include <math.h>
#include <string.h>

void sim_wall_config_default(sim_wall_config_t *c)
{
    c->x = 0.0;
    c->stiffness = SIM_WALL_STIFFNESS_DEFAULT;
    c->damping = SIM_WALL_DAMPING_DEFAULT;
    c->friction = SIM_WALL_FRICTION_DEFAULT;
    c->max_penetration = SIM_WALL_MAX_PEN_DEFAULT;
}

int sim_contact_erp_cfm(double k, double c, double h, double *erp, double *cfm)
{
    if (!isfinite(k) || !(k > 0.0) || !isfinite(c) || c < 0.0 || !isfinite(h) || !(h > 0.0))
        return -1;
    const double hk = h * k;
    const double den = hk + c;
    if (!isfinite(den))
        return -1;
    *erp = hk / den;
    *cfm = 1.0 / den;
    return 0;
}

int sim_wall_config_valid(const sim_wall_config_t *c)
{
    return isfinite(c->x) && fabs(c->x) <= 1e3 && isfinite(c->stiffness) && c->stiffness > 0.0 &&
           c->stiffness <= 1e8 && isfinite(c->damping) && c->damping >= 0.0 &&
           c->damping <= 1e5 && isfinite(c->friction) && c->friction >= 0.0 &&
           c->friction <= 2.0 && isfinite(c->max_penetration) && c->max_penetration > 0.0 &&
           c->max_penetration <= 0.1;
}

static double tool_depth(const sim_wall_t *w)
{
    const double d = dBodyGetPosition(w->tool)[0] - w->cfg.x;
    return d > 0.0 ? d : 0.0;
}

int sim_wall_init(sim_wall_t *w, const sim_wall_config_t *cfg, dWorldID world, dBodyID tool,
                  double h)
{
    memset(w, 0, sizeof(*w));
    if (!sim_wall_config_valid(cfg) ||
        sim_contact_erp_cfm(cfg->stiffness, cfg->damping, h, &w->erp, &w->cfm) != 0)
        return -1;
    w->cfg = *cfg;
    w->world = world;
    w->tool = tool;
    w->space = dSimpleSpaceCreate(0);
    /* plane a x + b y + c z = d with outward normal (a, b, c) = -x: -x = -(x_wall + r) */
    w->plane = dCreatePlane(w->space, -1.0, 0.0, 0.0, -(cfg->x + SIM_TOOL_RADIUS));
    w->sphere = dCreateSphere(w->space, SIM_TOOL_RADIUS);
    dGeomSetBody(w->sphere, tool);
    w->group = dJointGroupCreate(0);
    /* depth 0 until sim_wall_reset: the caller places the arm (sim_arm_reset) after this */
    return 0;
}

void sim_wall_destroy(sim_wall_t *w)
{
    if (w->space) {
        dJointGroupDestroy(w->group);
        dSpaceDestroy(w->space); /* cleanup mode on: destroys the geoms too */
        w->space = 0;
        w->group = 0;
    }
}

void sim_wall_before_step(sim_wall_t *w)
{
    dJointGroupEmpty(w->group);
    w->contact = 0;
    w->geom_depth = 0.0;
    dContactGeom cg;
    if (dCollide(w->sphere, w->plane, 1, &cg, (int)sizeof(cg)) < 1)
        return;
    dContact c;
    memset(&c, 0, sizeof(c));
    c.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1 | dContactMu2 |
                     dContactFDir1;
    c.surface.mu = w->cfg.friction;
    c.surface.mu2 = 0.0;
    c.surface.bounce = 0.0;
    c.surface.soft_erp = w->erp;
    c.surface.soft_cfm = w->cfm;
    c.geom = cg;
    c.fdir1[0] = 0.0;
    c.fdir1[1] = 1.0;
    c.fdir1[2] = 0.0;
    for (int i = 0; i < 3; i++) {
        w->normal[i] = cg.normal[i];
        w->pos[i] = cg.pos[i];
        w->fdir[i] = c.fdir1[i];
    }
    w->geom_depth = cg.depth;
    w->contact = dJointCreateContact(w->world, w->group, &c);
    /* geom 1 is the sphere (the tool), geom 2 the static plane: body1 = tool, body2 = world;
     * the normal points into body 1 and the feedback f1 is the force on the tool */
    dJointAttach(w->contact, dGeomGetBody(cg.g1), dGeomGetBody(cg.g2));
    memset(&w->fb, 0, sizeof(w->fb));
    dJointSetFeedback(w->contact, &w->fb);
}

/* Out of contact: no force. */
static void no_contact(sim_wall_t *w)
{
    w->normal_force = 0.0;
    w->friction_force = 0.0;
    w->in_contact = 0;
}

/* The depth (and its maximum) from the tool's position. */
static void track_depth(sim_wall_t *w)
{
    w->depth = tool_depth(w);
    if (w->depth > w->max_depth)
        w->max_depth = w->depth;
}

void sim_wall_after_step(sim_wall_t *w)
{
    if (w->contact) {
        const double n = w->fb.f1[0] * w->normal[0] + w->fb.f1[1] * w->normal[1] +
                         w->fb.f1[2] * w->normal[2];
        w->normal_force = n > 0.0 ? n : 0.0; /* an LCP row >= 0; clip round-off below zero */
        w->friction_force = w->fb.f1[1];
        w->in_contact = 1;
        w->contact_steps++;
    } else {
        no_contact(w);
    }
    track_depth(w);
}

void sim_wall_reset(sim_wall_t *w)
{
    dJointGroupEmpty(w->group);
    w->contact = 0;
    no_contact(w);
    track_depth(w);
}
