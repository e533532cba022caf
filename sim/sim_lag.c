/*
 * sim_lag.c - exact zero-order-hold first-order lag. Contract: sim_lag.h.
 */
#include "sim_lag.h"

#include <float.h>
#include <math.h>

int sim_lag_init(sim_lag_t *l, double tau_s, double h_s, double y0)
{
    l->decay = 0.0;
    l->mean_gain = 0.0;
    l->y = 0.0;
    if (!isfinite(tau_s) || tau_s < 0.0 || !isfinite(h_s) || !(h_s > 0.0) || !isfinite(y0))
        return -1;
    if (tau_s > 0.0) {
        const double x = h_s / tau_s;
        l->decay = exp(-x);
        l->mean_gain = -expm1(-x) / x; /* (1 - e^-x) / x without cancellation for small x */
    }
    l->y = y0;
    return 0;
}

void sim_lag_set(sim_lag_t *l, double y)
{
    l->y = y;
}

double sim_lag_step(sim_lag_t *l, double u, double *mean)
{
    if (l->decay == 0.0) { /* pass-through (tau = 0, or h/tau beyond exp's range) */
        l->y = u;
        if (mean)
            *mean = u;
        return u;
    }
    const double e = l->y - u;
    if (mean)
        *mean = u + e * l->mean_gain;
    const double d = e * l->decay;
    /* below DBL_MIN the product would stop shrinking (the smallest subnormal times a decay
     * above 1/2 rounds to itself) and y would never reach u: it has, to double precision */
    l->y = fabs(d) < DBL_MIN ? u : u + d;
    return l->y;
}
