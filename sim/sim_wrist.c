/*
 * sim_wrist.c - the passive Stewart wrist on ODE. Contract: sim_wrist.h.
 */
#include "sim_wrist.h"

#include <math.h>
#include <string.h>

#define PI_D 3.14159265358979323846

void sim_wrist_nominal(double b[SIM_WRIST_LEGS][3], double p[SIM_WRIST_LEGS][3])
{
    for (int k = 0; k < 3; k++) {
        for (int s = 0; s < 2; s++) {
            const int leg = 2 * k + s;
            const double sign = s == 0 ? -1.0 : 1.0;
            const double ab = (120.0 * k + 10.0 * sign) * PI_D / 180.0;
            const double ap = (120.0 * k + 50.0 * sign) * PI_D / 180.0;
            b[leg][0] = SIM_WRIST_RADIUS_B * cos(ab);
            b[leg][1] = SIM_WRIST_RADIUS_B * sin(ab);
            b[leg][2] = -SIM_WRIST_HEIGHT;
            p[leg][0] = SIM_WRIST_RADIUS_P * cos(ap);
            p[leg][1] = SIM_WRIST_RADIUS_P * sin(ap);
            p[leg][2] = 0.0;
        }
    }
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* R (ODE dMatrix3: 3 x 4 row-major) times v */
static void rot(const dReal *r, const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++) {
        out[i] = r[i * 4 + 0] * v[0] + r[i * 4 + 1] * v[1] + r[i * 4 + 2] * v[2];
    }
}

static int set_net(sim_wrist_t *w, const sim_net_t *net)
{
    double a[36], dm[36];
    if (net == NULL || net->n != SIM_WRIST_LEGS || sim_net_port_accommodation(net, a) != 0 ||
        sim_net_port_damping(net, dm) != 0) {
        return -1;
    }
    w->net = *net;
    memcpy(w->aj, a, sizeof a);
    memcpy(w->dmp, dm, sizeof dm);
    return 0;
}

int sim_wrist_init(sim_wrist_t *w, dWorldID world, dBodyID base, const double mount[3], const sim_net_t *net,
                   double h)
{
    memset(w, 0, sizeof *w);
    if (!(h > 0.0) || set_net(w, net) != 0) {
        return -1;
    }
    w->world = world;
    w->base = base;
    w->h = h;
    memcpy(w->mount, mount, sizeof w->mount);
    double bp[SIM_WRIST_LEGS][3], pp[SIM_WRIST_LEGS][3];
    sim_wrist_nominal(bp, pp);
    for (int i = 0; i < SIM_WRIST_LEGS; i++) {
        double dsq = 0.0;
        for (int c = 0; c < 3; c++) {
            w->b[i][c] = mount[c] + bp[i][c];
            w->p[i][c] = pp[i][c];
            dsq += (pp[i][c] - bp[i][c]) * (pp[i][c] - bp[i][c]);
        }
        w->q0[i] = sqrt(dsq);
    }
    w->plat = dBodyCreate(world);
    dMass m;
    /* solid disc of radius 0.045 m, 0.01 m thick: Izz = m r^2 / 2 */
    dMassSetCylinderTotal(&m, SIM_WRIST_MASS, 3, 0.045, 0.01);
    dBodySetMass(w->plat, &m);
    dBodySetGravityMode(w->plat, 0);
    sim_wrist_reset(w);
    return 0;
}

void sim_wrist_destroy(sim_wrist_t *w)
{
    if (w->plat != NULL) {
        dBodyDestroy(w->plat);
        w->plat = NULL;
    }
}

int sim_wrist_set_net(sim_wrist_t *w, const sim_net_t *net)
{
    return set_net(w, net);
}

int sim_wrist_set_center_spring(sim_wrist_t *w, double k)
{
    if (!(k >= 0.0 && k <= 1e5))
        return -1;
    w->k_center = k;
    return 0;
}

void sim_wrist_set_wall(sim_wrist_t *w, const sim_wall_t *wall)
{
    w->wall = wall;
    memset(&w->contact, 0, sizeof w->contact);
}

void sim_wrist_reset(sim_wrist_t *w)
{
    const dReal *pb = dBodyGetPosition(w->base), *rb = dBodyGetRotation(w->base);
    double m[3];
    rot(rb, w->mount, m);
    dBodySetPosition(w->plat, pb[0] + m[0], pb[1] + m[1], pb[2] + m[2]);
    dBodySetRotation(w->plat, rb);
    dVector3 v;
    dBodyGetPointVel(w->base, pb[0] + m[0], pb[1] + m[1], pb[2] + m[2], v);
    dBodySetLinearVel(w->plat, v[0], v[1], v[2]);
    const dReal *wb = dBodyGetAngularVel(w->base);
    dBodySetAngularVel(w->plat, wb[0], wb[1], wb[2]);
    memset(w->w_ext, 0, sizeof w->w_ext);
}

void sim_wrist_set_push(sim_wrist_t *w, const double wrench[6])
{
    for (int i = 0; i < 6; i++) {
        w->w_ext[i] = isfinite(wrench[i]) ? wrench[i] : 0.0;
    }
}

/* leg geometry in the world: l (unit), r (from {p}), base point B, leg length */
static void legs(const sim_wrist_t *w, double l[6][3], double r[6][3], double bw[6][3], double len[6])
{
    const dReal *pb = dBodyGetPosition(w->base), *rb = dBodyGetRotation(w->base);
    const dReal *pp = dBodyGetPosition(w->plat), *rp = dBodyGetRotation(w->plat);
    for (int i = 0; i < SIM_WRIST_LEGS; i++) {
        double bb[3], d[3];
        rot(rb, w->b[i], bb);
        rot(rp, w->p[i], r[i]);
        double s = 0.0;
        for (int c = 0; c < 3; c++) {
            bw[i][c] = pb[c] + bb[c];
            d[c] = pp[c] + r[i][c] - bw[i][c];
            s += d[c] * d[c];
        }
        len[i] = sqrt(s);
        for (int c = 0; c < 3; c++) {
            l[i][c] = d[c] / len[i];
        }
    }
}

void sim_wrist_jacobian(const sim_wrist_t *w, double jac[36])
{
    double l[6][3], r[6][3], bw[6][3], len[6];
    legs(w, l, r, bw, len);
    for (int i = 0; i < 6; i++) {
        double rl[3];
        cross3(r[i], l[i], rl);
        for (int c = 0; c < 3; c++) {
            jac[i * 6 + c] = l[i][c];
            jac[i * 6 + 3 + c] = rl[c];
        }
    }
}

/* this step's contact rows on the platform, as ODE's contact joint will build them (sim_wall.c's
 * surface: soft ERP/CFM normal, Approx1 friction along fdir1, no friction row for mu = 0) */
static void wall_contact(const sim_wrist_t *w, sim_wrist_contact_t *c)
{
    memset(c, 0, sizeof *c);
    const sim_wall_t *wl = w->wall;
    if (wl == NULL || wl->contact == 0 || wl->tool != w->plat || dJointGetBody(wl->contact, 0) != w->plat)
        return;
    const dReal *pp = dBodyGetPosition(w->plat);
    c->active = 1;
    for (int i = 0; i < 3; i++) {
        c->normal[i] = wl->normal[i];
        c->fdir[i] = wl->fdir[i];
        c->arm[i] = wl->pos[i] - pp[i];
    }
    c->depth = wl->geom_depth;
    c->layer = dWorldGetContactSurfaceLayer(w->world);
    c->max_vel = dWorldGetContactMaxCorrectingVel(w->world);
    c->erp = wl->erp;
    c->cfm = wl->cfm;
    c->mu = wl->cfg.friction;
    c->cfm_f = dWorldGetCFM(w->world);
}

void sim_wrist_pre_step(sim_wrist_t *w)
{
    double l[6][3], r[6][3], bw[6][3];
    legs(w, l, r, bw, w->len);
    double jac[36], u[6], fstop[6];
    for (int i = 0; i < 6; i++) {
        double rl[3];
        cross3(r[i], l[i], rl);
        for (int c = 0; c < 3; c++) {
            jac[i * 6 + c] = l[i][c];
            jac[i * 6 + 3 + c] = rl[c];
        }
        dVector3 vb;
        dBodyGetPointVel(w->base, bw[i][0], bw[i][1], bw[i][2], vb);
        u[i] = l[i][0] * vb[0] + l[i][1] * vb[1] + l[i][2] * vb[2];
        const double ex = w->len[i] - w->q0[i];
        fstop[i] = -w->k_center * ex;
        if (ex > SIM_WRIST_STROKE) {
            fstop[i] += -SIM_WRIST_K_STOP * (ex - SIM_WRIST_STROKE);
        } else if (ex < -SIM_WRIST_STROKE) {
            fstop[i] += -SIM_WRIST_K_STOP * (ex + SIM_WRIST_STROKE);
        }
        w->force_el[i] = fstop[i];
    }
    int on_stop = 0;
    for (int i = 0; i < 6; i++) {
        on_stop |= fabs(w->len[i] - w->q0[i]) > SIM_WRIST_STROKE;
    }
    w->stops += (uint64_t)on_stop;
    /* platform mass matrix in the world */
    const dReal *rp = dBodyGetRotation(w->plat);
    dMass m;
    dBodyGetMass(w->plat, &m);
    double iw[9];
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            double s = 0.0;
            for (int c = 0; c < 3; c++) {
                for (int e = 0; e < 3; e++) {
                    s += rp[a * 4 + c] * m.I[c * 4 + e] * rp[b * 4 + e];
                }
            }
            iw[a * 3 + b] = s;
        }
    }
    const dReal *vl = dBodyGetLinearVel(w->plat), *va = dBodyGetAngularVel(w->plat);
    const double v[6] = { vl[0], vl[1], vl[2], va[0], va[1], va[2] };
    double mm[36] = { 0 };
    for (int a = 0; a < 3; a++) {
        mm[a * 6 + a] = m.mass;
        for (int b = 0; b < 3; b++) {
            mm[(3 + a) * 6 + 3 + b] = iw[a * 3 + b];
        }
    }
    /* lhs = M + h C, C = J^T D J; rhs = M v + h (w_ext + J^T F_el + J^T D u); the contact rows
     * join in sim_wrist_contact_solve */
    double dj[36], du[6], rhs[6], lhs[36];
    for (int i = 0; i < 6; i++) {
        du[i] = 0.0;
        for (int k = 0; k < 6; k++) {
            double s = 0.0;
            for (int j = 0; j < 6; j++) {
                s += w->dmp[i * 6 + j] * jac[j * 6 + k];
            }
            dj[i * 6 + k] = s;
            du[i] += w->dmp[i * 6 + k] * u[k];
        }
    }
    for (int a = 0; a < 6; a++) {
        double s = 0.0;
        for (int b = 0; b < 6; b++) {
            double cc = 0.0;
            for (int i = 0; i < 6; i++) {
                cc += jac[i * 6 + a] * dj[i * 6 + b];
            }
            lhs[a * 6 + b] = mm[a * 6 + b] + w->h * cc;
            s += mm[a * 6 + b] * v[b];
        }
        double jt = 0.0;
        for (int i = 0; i < 6; i++) {
            jt += jac[i * 6 + a] * (fstop[i] + du[i]);
        }
        rhs[a] = s + w->h * (w->w_ext[a] + jt);
    }
    double vp[6];
    wall_contact(w, &w->contact);
    if (sim_wrist_contact_solve(lhs, rhs, w->h, &w->contact, vp, w->contact_force) != 0) {
        memcpy(vp, v, sizeof vp);   /* cannot happen for M > 0, C >= 0 */
        w->contact_force[0] = w->contact_force[1] = 0.0;
    }
    /* leg forces: damper (implicit) + end stop */
    double f_lin[3] = { 0 }, f_ang[3] = { 0 };
    for (int i = 0; i < 6; i++) {
        double qd = -u[i];
        for (int k = 0; k < 6; k++) {
            qd += jac[i * 6 + k] * vp[k];
        }
        w->rate[i] = qd;
    }
    for (int i = 0; i < 6; i++) {
        double fd = 0.0;
        for (int k = 0; k < 6; k++) {
            fd -= w->dmp[i * 6 + k] * w->rate[k];
        }
        w->force[i] = fd + fstop[i];
        for (int e = 0; e < 3; e++) {
            f_lin[e] += w->force[i] * jac[i * 6 + e];
            f_ang[e] += w->force[i] * jac[i * 6 + 3 + e];
        }
        dBodyAddForceAtPos(w->base, -w->force[i] * l[i][0], -w->force[i] * l[i][1], -w->force[i] * l[i][2],
                           bw[i][0], bw[i][1], bw[i][2]);
    }
    dBodyAddForce(w->plat, f_lin[0] + w->w_ext[0], f_lin[1] + w->w_ext[1], f_lin[2] + w->w_ext[2]);
    dBodyAddTorque(w->plat, f_ang[0] + w->w_ext[3], f_ang[1] + w->w_ext[4], f_ang[2] + w->w_ext[5]);
}

void sim_wrist_relative_twist(const sim_wrist_t *w, double tw[6])
{
    const dReal *pp = dBodyGetPosition(w->plat);
    const dReal *vl = dBodyGetLinearVel(w->plat), *va = dBodyGetAngularVel(w->plat);
    const dReal *wb = dBodyGetAngularVel(w->base);
    dVector3 vb;
    dBodyGetPointVel(w->base, pp[0], pp[1], pp[2], vb);
    for (int c = 0; c < 3; c++) {
        tw[c] = vl[c] - vb[c];
        tw[3 + c] = va[c] - wb[c];
    }
}

void sim_wrist_pose(const sim_wrist_t *w, double pose[6])
{
    const dReal *pb = dBodyGetPosition(w->base), *rb = dBodyGetRotation(w->base);
    const dReal *pp = dBodyGetPosition(w->plat), *rp = dBodyGetRotation(w->plat);
    double dw[3];
    for (int c = 0; c < 3; c++) {
        dw[c] = pp[c] - pb[c];
    }
    /* into the base frame: R_b^T dw - mount */
    for (int i = 0; i < 3; i++) {
        pose[i] = rb[0 * 4 + i] * dw[0] + rb[1 * 4 + i] * dw[1] + rb[2 * 4 + i] * dw[2] - w->mount[i];
    }
    /* R_rel = R_b^T R_p; rotation vector from its skew part (small angles) */
    double rr[9];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            rr[i * 3 + j] = rb[0 * 4 + i] * rp[0 * 4 + j] + rb[1 * 4 + i] * rp[1 * 4 + j] + rb[2 * 4 + i] * rp[2 * 4 + j];
        }
    }
    const double sx = 0.5 * (rr[7] - rr[5]), sy = 0.5 * (rr[2] - rr[6]), sz = 0.5 * (rr[3] - rr[1]);
    const double sn = sqrt(sx * sx + sy * sy + sz * sz);
    const double cs = 0.5 * (rr[0] + rr[4] + rr[8] - 1.0);
    const double ang = atan2(sn, cs);
    const double k = sn > 1e-15 ? ang / sn : 1.0;
    pose[3] = k * sx;
    pose[4] = k * sy;
    pose[5] = k * sz;
}

void sim_wrist_task_offset(const double t[3], double off[36])
{
    memset(off, 0, sizeof(double) * 36);
    for (int i = 0; i < 6; i++) {
        off[i * 6 + i] = 1.0;
    }
    off[0 * 6 + 4] = -t[2];
    off[0 * 6 + 5] = t[1];
    off[1 * 6 + 3] = t[2];
    off[1 * 6 + 5] = -t[0];
    off[2 * 6 + 3] = -t[1];
    off[2 * 6 + 4] = t[0];
}

int sim_wrist_realised_at(const sim_wrist_t *w, const double t[3], double at[36])
{
    double jac[36], off[36], k[36];
    sim_wrist_jacobian(w, jac);
    sim_wrist_task_offset(t, off);
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j < 6; j++) {
            double s = 0.0;
            for (int c = 0; c < 6; c++) {
                s += jac[i * 6 + c] * off[c * 6 + j];
            }
            k[i * 6 + j] = s;
        }
    }
    /* X = K^-1 A_j (solve K X = A_j), then A_t = X K^-T = (K^-1 X^T)^T */
    double kk[36], x[36];
    memcpy(kk, k, sizeof kk);
    memcpy(x, w->aj, sizeof x);
    if (sim_net_solve(kk, x, 6, 6) != 0) {
        return -1;
    }
    double xt[36];
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j < 6; j++) {
            xt[i * 6 + j] = x[j * 6 + i];
        }
    }
    memcpy(kk, k, sizeof kk);
    if (sim_net_solve(kk, xt, 6, 6) != 0) {
        return -1;
    }
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j < 6; j++) {
            at[i * 6 + j] = xt[j * 6 + i];
        }
    }
    return 0;
}
