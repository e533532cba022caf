/*
 * sim_wrist_contact.c - implicit damper step with the wall contact rows. Contract and equations:
 * sim_wrist_contact.h.
 */
#include "sim_wrist_contact.h"

#include <math.h>
#include <string.h>

#include "sim_damper_net.h"

static double dot6(const double a[6], const double b[6])
{
    double s = 0.0;
    for (int i = 0; i < 6; i++)
        s += a[i] * b[i];
    return s;
}

/* row J = [d; arm x d] (N per unit lambda on the platform: force d at the contact point) */
static void row(const double d[3], const double arm[3], double j[6])
{
    j[0] = d[0];
    j[1] = d[1];
    j[2] = d[2];
    j[3] = arm[1] * d[2] - arm[2] * d[1];
    j[4] = arm[2] * d[0] - arm[0] * d[2];
    j[5] = arm[0] * d[1] - arm[1] * d[0];
}

/* the box LCP w = G lambda + r (rows: normal, friction), its cases in turn; nf = 0: normal only */
static void box_lcp(const double g[4], const double r[2], double mu, int nf, double lambda[2])
{
    lambda[0] = 0.0;
    lambda[1] = 0.0;
    if (r[0] >= 0.0)                      /* separating (or resting without load): no force */
        return;
    if (!nf) {                            /* normal row alone: w_n = 0 */
        lambda[0] = -r[0] / g[0];
        return;
    }
    /* sticking: G lambda = -r, lambda_n >= 0, |lambda_f| <= mu lambda_n */
    const double det = g[0] * g[3] - g[1] * g[2];
    if (det > 0.0) {
        const double ln = (-r[0] * g[3] + r[1] * g[1]) / det;
        const double lf = (-r[1] * g[0] + r[0] * g[2]) / det;
        if (ln >= 0.0 && fabs(lf) <= mu * ln) {
            lambda[0] = ln;
            lambda[1] = lf;
            return;
        }
    }
    /* sliding: lambda_f = s mu lambda_n, w_n = 0, and w_f of the sign that keeps it on its bound */
    for (int k = 0; k < 2; k++) {
        const double s = k == 0 ? 1.0 : -1.0;
        const double den = g[0] + s * mu * g[1];
        if (!(den > 0.0))
            continue;
        const double ln = -r[0] / den;
        const double wf = g[2] * ln + g[3] * s * mu * ln + r[1];
        if (ln >= 0.0 && s * wf <= 0.0) {
            lambda[0] = ln;
            lambda[1] = s * mu * ln;
            return;
        }
    }
    lambda[0] = -r[0] / g[0];             /* not reached for G > 0 (kept: never worse than no row) */
}

int sim_wrist_contact_solve(const double lhs[36], const double b[6], double h, const sim_wrist_contact_t *c,
                            double v[6], double lambda[2])
{
    lambda[0] = 0.0;
    lambda[1] = 0.0;
    double a[36];
    memcpy(a, lhs, sizeof a);
    if (c == NULL || !c->active) {
        memcpy(v, b, sizeof(double) * 6);
        return sim_net_solve(a, v, 6, 1);
    }
    double jn[6], jf[6];
    row(c->normal, c->arm, jn);
    row(c->fdir, c->arm, jf);
    /* y = (M + hC)^-1 [b, J_n^T, J_f^T]: three right-hand sides, one factorisation */
    double y[18];
    for (int i = 0; i < 6; i++) {
        y[i * 3 + 0] = b[i];
        y[i * 3 + 1] = jn[i];
        y[i * 3 + 2] = jf[i];
    }
    if (sim_net_solve(a, y, 6, 3) != 0)
        return -1;
    double v0[6], yn[6], yf[6];
    for (int i = 0; i < 6; i++) {
        v0[i] = y[i * 3 + 0];
        yn[i] = y[i * 3 + 1];
        yf[i] = y[i * 3 + 2];
    }
    const int nf = c->mu > 0.0;
    /* the normal row's target velocity: ODE's k depth, k = erp / h, capped */
    double depth = c->depth - c->layer;
    if (depth < 0.0)
        depth = 0.0;
    double cn = c->erp / h * depth;
    if (cn > c->max_vel)
        cn = c->max_vel;
    /* G = h J_c Y + diag(cfm), r = J_c v0 - [c_n; 0] */
    const double g[4] = { h * dot6(jn, yn) + c->cfm, h * dot6(jn, yf), h * dot6(jf, yn), h * dot6(jf, yf) + c->cfm_f };
    const double r[2] = { dot6(jn, v0) - cn, dot6(jf, v0) };
    box_lcp(g, r, c->mu, nf, lambda);
    for (int i = 0; i < 6; i++)
        v[i] = v0[i] + h * (yn[i] * lambda[0] + yf[i] * lambda[1]);
    return 0;
}
