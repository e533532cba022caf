/*
 * sim_obstacles.c - boxes in the workspace, link capsules, soft contacts, J_p^T F.
 * Contract: sim_obstacles.h.
 */
#include "sim_obstacles.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_wall.h"

#define ALLOWED                                                                               \
    "allowed 'x0,y0,x1,y1;x0,y0,x1,y1;...' in m with x0 < x1, y0 < y1, each finite with "    \
    "|c| <= 5 m, at most 16 boxes"

void sim_obstacles_config_default(sim_obstacles_config_t *c)
{
    memset(c, 0, sizeof(*c));
    c->link_radius[0] = SIM_LINK_RADIUS_DEFAULT;
    c->link_radius[1] = SIM_LINK_RADIUS_DEFAULT;
    c->stiffness = SIM_OBST_STIFFNESS_DEFAULT;
    c->damping = SIM_OBST_DAMPING_DEFAULT;
    c->friction = SIM_OBST_FRICTION_DEFAULT;
    c->max_penetration = SIM_OBST_MAX_PEN_DEFAULT;
}

int sim_box_valid(const sim_box_t *b)
{
    const double v[4] = {b->x0, b->y0, b->x1, b->y1};
    for (int i = 0; i < 4; i++)
        if (!isfinite(v[i]) || fabs(v[i]) > SIM_OBST_COORD_MAX)
            return 0;
    return b->x0 < b->x1 && b->y0 < b->y1;
}

int sim_obstacles_count(const sim_obstacles_config_t *c)
{
    return c->n_known + c->n_hidden;
}

int sim_obstacles_config_valid(const sim_obstacles_config_t *c)
{
    if (c->n_known < 0 || c->n_known > SIM_OBST_MAX || c->n_hidden < 0 ||
        c->n_hidden > SIM_OBST_MAX)
        return 0;
    for (int i = 0; i < c->n_known; i++)
        if (!sim_box_valid(&c->known[i]))
            return 0;
    for (int i = 0; i < c->n_hidden; i++)
        if (!sim_box_valid(&c->hidden[i]))
            return 0;
    for (int i = 0; i < 2; i++)
        if (!isfinite(c->link_radius[i]) || c->link_radius[i] < SIM_LINK_RADIUS_MIN ||
            c->link_radius[i] > SIM_LINK_RADIUS_MAX)
            return 0;
    return isfinite(c->stiffness) && c->stiffness > 0.0 && c->stiffness <= 1e8 &&
           isfinite(c->damping) && c->damping >= 0.0 && c->damping <= 1e5 &&
           isfinite(c->friction) && c->friction >= 0.0 && c->friction <= 2.0 &&
           isfinite(c->max_penetration) && c->max_penetration > 0.0 &&
           c->max_penetration <= 0.1;
}

/* One number of a box: the whole (trimmed) text, finite. */
static int box_number(const char *s, size_t len, double *out)
{
    char buf[64];
    while (len > 0 && (*s == ' ' || *s == '\t')) {
        s++;
        len--;
    }
    while (len > 0 && (s[len - 1] == ' ' || s[len - 1] == '\t'))
        len--;
    if (len == 0 || len >= sizeof(buf))
        return -1;
    memcpy(buf, s, len);
    buf[len] = '\0';
    char *end = NULL;
    errno = 0;
    const double v = strtod(buf, &end);
    if (end == buf || *end != '\0' || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int only_space(const char *s, size_t len)
{
    for (size_t i = 0; i < len; i++)
        if (s[i] != ' ' && s[i] != '\t')
            return 0;
    return 1;
}

int sim_obstacles_parse(const char *flag, const char *text, sim_box_t out[SIM_OBST_MAX], int *n,
                        char *err, size_t errlen)
{
    sim_box_t boxes[SIM_OBST_MAX];
    int count = 0;
    const char *p = text;
    int number = 0;
    while (*p != '\0') {
        const char *semi = strchr(p, ';');
        const size_t len = semi ? (size_t)(semi - p) : strlen(p);
        number++;
        if (only_space(p, len)) {
            if (!semi) /* trailing ';' (or blanks) */
                break;
            snprintf(err, errlen, "sim: bad value '%s' for %s: box %d is empty; " ALLOWED, text,
                     flag, number);
            return -1;
        }
        if (count == SIM_OBST_MAX) {
            snprintf(err, errlen, "sim: bad value '%s' for %s: box %d is one too many; " ALLOWED,
                     text, flag, number);
            return -1;
        }
        double v[4];
        const char *q = p;
        const char *end = p + len;
        for (int k = 0; k < 4; k++) {
            const char *comma = memchr(q, ',', (size_t)(end - q));
            const int last = k == 3;
            if ((comma == NULL) != last) {
                snprintf(err, errlen,
                         "sim: bad value '%s' for %s: box %d ('%.*s') does not have 4 numbers; "
                         ALLOWED,
                         text, flag, number, (int)len, p);
                return -1;
            }
            const size_t l = comma ? (size_t)(comma - q) : (size_t)(end - q);
            if (box_number(q, l, &v[k]) != 0) {
                snprintf(err, errlen,
                         "sim: bad value '%s' for %s: box %d ('%.*s'): '%.*s' is not a finite "
                         "number; " ALLOWED,
                         text, flag, number, (int)len, p, (int)l, q);
                return -1;
            }
            q = comma ? comma + 1 : end;
        }
        const sim_box_t b = {v[0], v[1], v[2], v[3]};
        const char *why = NULL;
        for (int k = 0; k < 4; k++)
            if (fabs(v[k]) > SIM_OBST_COORD_MAX)
                why = "a coordinate beyond 5 m";
        if (!why && !(b.x0 < b.x1))
            why = "x0 is not below x1";
        if (!why && !(b.y0 < b.y1))
            why = "y0 is not below y1";
        if (why) {
            snprintf(err, errlen, "sim: bad value '%s' for %s: box %d ('%.*s'): %s; " ALLOWED,
                     text, flag, number, (int)len, p, why);
            return -1;
        }
        boxes[count++] = b;
        if (!semi)
            break;
        p = semi + 1;
    }
    for (int i = 0; i < count; i++)
        out[i] = boxes[i];
    *n = count;
    return 0;
}

/* --- geometry (pure) ---------------------------------------------------------------------- */

/* Depth of p inside the box along each side's inward normal: [x - x0, x1 - x, y - y0, y1 - y]. */
static void side_depths(const sim_box_t *b, const double p[2], double f[4])
{
    f[0] = p[0] - b->x0;
    f[1] = b->x1 - p[0];
    f[2] = p[1] - b->y0;
    f[3] = b->y1 - p[1];
}

static double min4(const double f[4])
{
    double m = f[0];
    for (int k = 1; k < 4; k++)
        if (f[k] < m)
            m = f[k];
    return m;
}

static double point_box_outside(const sim_box_t *b, const double p[2])
{
    const double dx = fmax(fmax(b->x0 - p[0], 0.0), p[0] - b->x1);
    const double dy = fmax(fmax(b->y0 - p[1], 0.0), p[1] - b->y1);
    return hypot(dx, dy);
}

static double point_segment(const double p[2], const double a[2], const double c[2])
{
    const double ux = c[0] - a[0], uy = c[1] - a[1];
    const double len2 = ux * ux + uy * uy;
    double t = 0.0;
    if (len2 > 0.0) {
        t = ((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / len2;
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    }
    return hypot(p[0] - (a[0] + t * ux), p[1] - (a[1] + t * uy));
}

double sim_box_segment_distance(const sim_box_t *b, const double a[2], const double c[2])
{
    /* The inside depth min_k f_k(t) along p(t) = a + t (c - a) is concave and piecewise affine:
     * its maximum over [0, 1] is at an end or where two of the f_k cross. */
    double f0[4], f1[4];
    side_depths(b, a, f0);
    side_depths(b, c, f1);
    double best = fmax(min4(f0), min4(f1));
    for (int i = 0; i < 4; i++) {
        for (int j = i + 1; j < 4; j++) {
            const double den = (f1[j] - f0[j]) - (f1[i] - f0[i]);
            if (den == 0.0)
                continue;
            const double t = (f0[i] - f0[j]) / den;
            if (!(t > 0.0 && t < 1.0))
                continue;
            double f[4];
            for (int k = 0; k < 4; k++)
                f[k] = f0[k] + t * (f1[k] - f0[k]);
            const double m = min4(f);
            if (m > best)
                best = m;
        }
    }
    if (best >= 0.0)
        return -best;
    /* apart: the closest pair has a segment end or a box corner in it */
    double d = fmin(point_box_outside(b, a), point_box_outside(b, c));
    const double corner[4][2] = {{b->x0, b->y0}, {b->x1, b->y0}, {b->x0, b->y1}, {b->x1, b->y1}};
    for (int k = 0; k < 4; k++)
        d = fmin(d, point_segment(corner[k], a, c));
    return d;
}

void sim_tau_ext_add(const double p[2], const double f[2], const double elbow[2], int on_link2,
                     double tau[2])
{
    tau[0] += p[0] * f[1] - p[1] * f[0];
    if (on_link2)
        tau[1] += (p[0] - elbow[0]) * f[1] - (p[1] - elbow[1]) * f[0];
}

/* Box i of the flat list (known first, then hidden). */
static const sim_box_t *flat_box(const sim_obstacles_config_t *c, int i, int *hidden, int *number)
{
    if (i < c->n_known) {
        *hidden = 0;
        *number = i + 1;
        return &c->known[i];
    }
    *hidden = 1;
    *number = i - c->n_known + 1;
    return &c->hidden[i - c->n_known];
}

int sim_obstacles_overlap(const sim_obstacles_config_t *c, double l1, double l2,
                          const double theta[2], int *geom, int *box, double *clearance)
{
    const double base[2] = {0.0, 0.0};
    const double elbow[2] = {l1 * cos(theta[0]), l1 * sin(theta[0])};
    const double end[2] = {elbow[0] + l2 * cos(theta[0] + theta[1]),
                           elbow[1] + l2 * sin(theta[0] + theta[1])};
    const double *seg[SIM_OBST_GEOMS][2] = {{base, elbow}, {elbow, end}, {end, end}};
    const double radius[SIM_OBST_GEOMS] = {c->link_radius[0], c->link_radius[1],
                                           SIM_TOOL_RADIUS};
    const int n = sim_obstacles_count(c);
    for (int i = 0; i < n; i++) {
        int hidden, number;
        const sim_box_t *b = flat_box(c, i, &hidden, &number);
        for (int g = 0; g < SIM_OBST_GEOMS; g++) {
            const double cl = sim_box_segment_distance(b, seg[g][0], seg[g][1]) - radius[g];
            if (cl < 0.0) {
                *geom = g;
                *box = i;
                *clearance = cl;
                return 1;
            }
        }
    }
    return 0;
}

void sim_obstacles_box_name(const sim_obstacles_config_t *c, int i, char *buf, size_t n)
{
    int hidden, number;
    const sim_box_t *b = flat_box(c, i, &hidden, &number);
    snprintf(buf, n, "%s box %d (%g,%g,%g,%g)", hidden ? "hidden" : "known", number, b->x0,
             b->y0, b->x1, b->y1);
}

const char *sim_obstacles_geom_name(int geom)
{
    static const char *const k_names[SIM_OBST_GEOMS] = {"link 1", "link 2", "the tool"};
    return geom >= 0 && geom < SIM_OBST_GEOMS ? k_names[geom] : "?";
}

/* --- ODE ---------------------------------------------------------------------------------- */

int sim_obstacles_init(sim_obstacles_t *o, const sim_obstacles_config_t *cfg, dWorldID world,
                       dBodyID link1, double l1, double lc1, dBodyID link2, double l2,
                       double lcb2, dBodyID tool, double h)
{
    memset(o, 0, sizeof(*o));
    if (!sim_obstacles_config_valid(cfg) ||
        sim_contact_erp_cfm(cfg->stiffness, cfg->damping, h, &o->erp, &o->cfm) != 0)
        return -1;
    o->cfg = *cfg;
    o->world = world;
    o->space = dSimpleSpaceCreate(0);
    /* capsules: ODE's axis is the geom's z; turn it onto the link's x (rotation about y) */
    dMatrix3 r;
    dRFromAxisAndAngle(r, 0.0, 1.0, 0.0, 0.5 * 3.14159265358979323846);
    o->radius[0] = cfg->link_radius[0];
    o->radius[1] = cfg->link_radius[1];
    o->radius[2] = SIM_TOOL_RADIUS;
    o->half_len[0] = 0.5 * l1;
    o->half_len[1] = 0.5 * l2;
    o->geom[0] = dCreateCapsule(o->space, cfg->link_radius[0], l1);
    dGeomSetBody(o->geom[0], link1);
    dGeomSetOffsetPosition(o->geom[0], 0.5 * l1 - lc1, 0.0, 0.0);
    dGeomSetOffsetRotation(o->geom[0], r);
    o->geom[1] = dCreateCapsule(o->space, cfg->link_radius[1], l2);
    dGeomSetBody(o->geom[1], link2);
    dGeomSetOffsetPosition(o->geom[1], 0.5 * l2 - lcb2, 0.0, 0.0);
    dGeomSetOffsetRotation(o->geom[1], r);
    o->geom[2] = dCreateSphere(o->space, SIM_TOOL_RADIUS);
    dGeomSetBody(o->geom[2], tool);
    o->nbox = sim_obstacles_count(cfg);
    for (int i = 0; i < o->nbox; i++) {
        sim_obst_box_t *ob = &o->box[i];
        ob->b = *flat_box(cfg, i, &ob->hidden, &ob->number);
        ob->geom = dCreateBox(o->space, ob->b.x1 - ob->b.x0, ob->b.y1 - ob->b.y0,
                              SIM_OBST_HEIGHT);
        dGeomSetPosition(ob->geom, 0.5 * (ob->b.x0 + ob->b.x1), 0.5 * (ob->b.y0 + ob->b.y1),
                         0.0);
    }
    o->group = dJointGroupCreate(0);
    o->min_clearance = SIM_OBST_NO_CLEARANCE;
    return 0;
}

void sim_obstacles_destroy(sim_obstacles_t *o)
{
    if (o->space) {
        dJointGroupDestroy(o->group);
        dSpaceDestroy(o->space); /* cleanup mode on: destroys the geoms too */
        o->space = 0;
        o->group = 0;
    }
}

/* The geom's segment in the x-y plane: the capsule's axis, or the sphere's centre. */
static void geom_segment(const sim_obstacles_t *o, int g, double a[2], double c[2])
{
    const dReal *p = dGeomGetPosition(o->geom[g]);
    const dReal *R = dGeomGetRotation(o->geom[g]); /* 3x4 row-major; column 2 = local z */
    const double hl = o->half_len[g];
    a[0] = p[0] - hl * R[2];
    a[1] = p[1] - hl * R[6];
    c[0] = p[0] + hl * R[2];
    c[1] = p[1] + hl * R[6];
}

/* A lower bound (m) of the distance between the segment a-c and the box: the larger gap
 * between their bounding boxes along x and y (<= 0 when these overlap). */
static double aabb_gap(const sim_box_t *b, const double a[2], const double c[2])
{
    const double gx = fmax(b->x0 - fmax(a[0], c[0]), fmin(a[0], c[0]) - b->x1);
    const double gy = fmax(b->y0 - fmax(a[1], c[1]), fmin(a[1], c[1]) - b->y1);
    return fmax(gx, gy);
}

/* Clearances from the current positions; min_clearance and the current depth with them. A pair
 * whose bounding-box gap already exceeds both the contact gate and min_clearance can neither
 * touch nor lower the minimum: its lower bound stands in for the exact distance. */
static void track_clearance(sim_obstacles_t *o)
{
    o->depth = 0.0;
    o->depth_geom = o->depth_box = -1;
    for (int g = 0; g < SIM_OBST_GEOMS; g++) {
        double a[2], c[2];
        geom_segment(o, g, a, c);
        for (int i = 0; i < o->nbox; i++) {
            const double lb = aabb_gap(&o->box[i].b, a, c) - o->radius[g];
            if (lb > SIM_OBST_GATE && lb >= o->min_clearance) {
                o->clearance[g][i] = lb;
                continue;
            }
            const double cl = sim_box_segment_distance(&o->box[i].b, a, c) - o->radius[g];
            o->clearance[g][i] = cl;
            if (cl < o->min_clearance)
                o->min_clearance = cl;
            if (-cl > o->depth) {
                o->depth = -cl;
                o->depth_geom = g;
                o->depth_box = i;
            }
        }
    }
}

static void add_contact(sim_obstacles_t *o, int g, int i, const dContactGeom *cg)
{
    if (o->ncontact == SIM_OBST_CONTACTS_MAX) {
        o->dropped_contacts++;
        return;
    }
    sim_obst_contact_t *k = &o->contact[o->ncontact++];
    dContact c;
    memset(&c, 0, sizeof(c));
    c.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1 | dContactMu2;
    c.surface.soft_erp = o->erp;
    c.surface.soft_cfm = o->cfm;
    c.surface.bounce = 0.0;
    c.surface.mu2 = 0.0;
    c.geom = *cg;
    const double tn = hypot(cg->normal[0], cg->normal[1]);
    if (tn > 1e-9) { /* friction along the in-plane tangent */
        c.surface.mode |= dContactFDir1;
        c.surface.mu = o->cfg.friction;
        c.fdir1[0] = -cg->normal[1] / tn;
        c.fdir1[1] = cg->normal[0] / tn;
        c.fdir1[2] = 0.0;
    } else {
        c.surface.mu = 0.0;
    }
    for (int d = 0; d < 3; d++) {
        k->pos[d] = cg->pos[d];
        k->normal[d] = cg->normal[d];
    }
    k->geom = g;
    k->box = i;
    k->joint = dJointCreateContact(o->world, o->group, &c);
    /* g1 is the arm's geom, g2 the static box: body1 = the arm's body, body2 = world; the
     * normal points into body 1 and the feedback f1 is the force on the arm */
    dJointAttach(k->joint, dGeomGetBody(cg->g1), dGeomGetBody(cg->g2));
    memset(&k->fb, 0, sizeof(k->fb));
    dJointSetFeedback(k->joint, &k->fb);
}

void sim_obstacles_before_step(sim_obstacles_t *o)
{
    dJointGroupEmpty(o->group);
    o->ncontact = 0;
    for (int g = 0; g < SIM_OBST_GEOMS; g++) {
        for (int i = 0; i < o->nbox; i++) {
            if (o->clearance[g][i] > SIM_OBST_GATE)
                continue;
            dContactGeom cg[SIM_OBST_PAIR_CONTACTS];
            const int n = dCollide(o->geom[g], o->box[i].geom, SIM_OBST_PAIR_CONTACTS, cg,
                                   (int)sizeof(cg[0]));
            for (int k = 0; k < n; k++)
                add_contact(o, g, i, &cg[k]);
        }
    }
}

void sim_obstacles_after_step(sim_obstacles_t *o, const double elbow[2], double tau[2])
{
    double fmax_step = 0.0;
    for (int k = 0; k < o->ncontact; k++) {
        const sim_obst_contact_t *c = &o->contact[k];
        const double f[2] = {c->fb.f1[0], c->fb.f1[1]};
        sim_tau_ext_add(c->pos, f, elbow, c->geom != 0, tau);
        const double mag = sqrt(c->fb.f1[0] * c->fb.f1[0] + c->fb.f1[1] * c->fb.f1[1] +
                                c->fb.f1[2] * c->fb.f1[2]);
        if (mag > fmax_step)
            fmax_step = mag;
        o->link_touched[c->geom == 0 ? 0 : 1] = 1;
        if (o->box[c->box].hidden)
            o->hidden_touched = 1;
    }
    o->force = fmax_step;
    if (fmax_step > o->max_force)
        o->max_force = fmax_step;
    const int touching = o->ncontact > 0;
    if (touching) {
        o->contact_steps++;
        if (!o->in_contact)
            o->contacts++;
    }
    o->in_contact = touching;
    track_clearance(o);
}

void sim_obstacles_reset(sim_obstacles_t *o)
{
    dJointGroupEmpty(o->group);
    o->ncontact = 0;
    o->force = 0.0;
    o->in_contact = 0;
    track_clearance(o);
}
