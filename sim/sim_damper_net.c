/*
 * sim_damper_net.c - the 66-damper network over the 12 cylinder ports. Contract: sim_damper_net.h.
 */
#include "sim_damper_net.h"

#include <math.h>
#include <string.h>

int sim_net_valid(const sim_net_t *net)
{
    if (net == NULL || net->n < 1 || net->n > SIM_NET_MAX) {
        return 0;
    }
    for (int i = 0; i < net->n; i++) {
        if (!isfinite(net->own[i]) || net->own[i] < 0.0) {
            return 0;
        }
        for (int k = i + 1; k < net->n; k++) {
            const double p = net->parallel[i][k], c = net->cross[i][k];
            if (!isfinite(p) || !isfinite(c) || p < 0.0 || c < 0.0) {
                return 0;
            }
        }
    }
    return 1;
}

static void element(double *g, int nn, int u, int v, double c)
{
    g[u * nn + u] += c;
    g[v * nn + v] += c;
    g[u * nn + v] -= c;
    g[v * nn + u] -= c;
}

void sim_net_laplacian(const sim_net_t *net, double *g)
{
    const int n = net->n, nn = 2 * n;
    memset(g, 0, sizeof(double) * (size_t)(nn * nn));
    for (int i = 0; i < n; i++) {
        element(g, nn, 2 * i, 2 * i + 1, net->own[i]);
        for (int k = i + 1; k < n; k++) {
            element(g, nn, 2 * i, 2 * k, net->parallel[i][k]);          /* i+ - k+ */
            element(g, nn, 2 * i + 1, 2 * k + 1, net->parallel[i][k]);  /* i- - k- */
            element(g, nn, 2 * i, 2 * k + 1, net->cross[i][k]);         /* i+ - k- */
            element(g, nn, 2 * i + 1, 2 * k, net->cross[i][k]);         /* i- - k+ */
        }
    }
}

int sim_net_solve(double *a, double *b, int n, int m)
{
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int r = c + 1; r < n; r++) {
            if (fabs(a[r * n + c]) > fabs(a[p * n + c])) {
                p = r;
            }
        }
        if (fabs(a[p * n + c]) < 1e-300) {
            return -1;
        }
        if (p != c) {
            for (int k = 0; k < n; k++) {
                const double t = a[c * n + k];
                a[c * n + k] = a[p * n + k];
                a[p * n + k] = t;
            }
            for (int k = 0; k < m; k++) {
                const double t = b[c * m + k];
                b[c * m + k] = b[p * m + k];
                b[p * m + k] = t;
            }
        }
        for (int r = c + 1; r < n; r++) {
            const double f = a[r * n + c] / a[c * n + c];
            if (f == 0.0) {
                continue;
            }
            for (int k = c; k < n; k++) {
                a[r * n + k] -= f * a[c * n + k];
            }
            for (int k = 0; k < m; k++) {
                b[r * m + k] -= f * b[c * m + k];
            }
        }
    }
    for (int c = n - 1; c >= 0; c--) {
        for (int k = 0; k < m; k++) {
            double s = b[c * m + k];
            for (int j = c + 1; j < n; j++) {
                s -= a[c * n + j] * b[j * m + k];
            }
            b[c * m + k] = s / a[c * n + c];
        }
    }
    return 0;
}

int sim_net_port_accommodation(const sim_net_t *net, double *a)
{
    if (!sim_net_valid(net) || a == NULL) {
        return -1;
    }
    const int n = net->n, nn = 2 * n;
    double g[4 * SIM_NET_MAX * SIM_NET_MAX];
    sim_net_laplacian(net, g);
    /* Y = T^T G T with columns of T: e_i -> (+1/2 at i+, -1/2 at i-), c_i -> (1 at i+, 1 at i-).
     * Blocks: Yee[i][k] = sum over u in {i+, i-}, v in {k+, k-} of s_u s_v G[u][v] / 4 with s = +-1,
     * Yec[i][k] = sum s_u G[u][v] / 2, Ycc[i][k] = sum G[u][v]. */
    double yee[SIM_NET_MAX * SIM_NET_MAX], yec[SIM_NET_MAX * SIM_NET_MAX], ycc[SIM_NET_MAX * SIM_NET_MAX];
    double gmax = 0.0;
    for (int u = 0; u < nn; u++) {
        gmax = fmax(gmax, g[u * nn + u]);
    }
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < n; k++) {
            const double pp = g[(2 * i) * nn + 2 * k], pm = g[(2 * i) * nn + 2 * k + 1];
            const double mp = g[(2 * i + 1) * nn + 2 * k], mm = g[(2 * i + 1) * nn + 2 * k + 1];
            yee[i * n + k] = (pp - pm - mp + mm) / 4.0;
            yec[i * n + k] = (pp + pm - mp - mm) / 2.0;   /* row: e_i, column: c_k */
            ycc[i * n + k] = pp + pm + mp + mm;
        }
        ycc[i * n + i] += gmax > 0.0 ? SIM_NET_LEAK * gmax : 1.0;   /* no elements at all: A = 0 anyway */
    }
    /* X = Ycc^-1 Yce, Yce = Yec^T */
    double x[SIM_NET_MAX * SIM_NET_MAX];
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < n; k++) {
            x[i * n + k] = yec[k * n + i];
        }
    }
    if (sim_net_solve(ycc, x, n, n) != 0) {
        return -1;
    }
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < n; k++) {
            double s = yee[i * n + k];
            for (int j = 0; j < n; j++) {
                s -= yec[i * n + j] * x[j * n + k];
            }
            a[i * n + k] = s;
        }
    }
    /* symmetric by construction up to rounding: symmetrise */
    for (int i = 0; i < n; i++) {
        for (int k = i + 1; k < n; k++) {
            const double m = 0.5 * (a[i * n + k] + a[k * n + i]);
            a[i * n + k] = m;
            a[k * n + i] = m;
        }
    }
    return 0;
}

int sim_net_port_damping(const sim_net_t *net, double *dmp)
{
    double a[SIM_NET_MAX * SIM_NET_MAX], id[SIM_NET_MAX * SIM_NET_MAX];
    if (dmp == NULL || sim_net_port_accommodation(net, a) != 0) {
        return -1;
    }
    const int n = net->n;
    for (int i = 0; i < n; i++) {
        a[i * n + i] += SIM_NET_A_MIN;
        for (int k = 0; k < n; k++) {
            id[i * n + k] = i == k ? 1.0 : 0.0;
        }
    }
    if (sim_net_solve(a, id, n, n) != 0) {
        return -1;
    }
    for (int i = 0; i < n; i++) {
        for (int k = i; k < n; k++) {
            const double m = 0.5 * (id[i * n + k] + id[k * n + i]);
            dmp[i * n + k] = m;
            dmp[k * n + i] = m;
        }
    }
    return 0;
}
