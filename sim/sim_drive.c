/*
 * sim_drive.c - servo drive watchdog and dynamic braking. Contract: sim_drive.h.
 */
#include "sim_drive.h"

#include <math.h>

void sim_drive_config_default(sim_drive_config_t *c)
{
    c->timeout_periods = SIM_DRIVE_TIMEOUT_PERIODS;
    c->b[0] = SIM_DRIVE_B1;
    c->b[1] = SIM_DRIVE_B3;
}

int sim_drive_init(sim_drive_t *d, const sim_drive_config_t *cfg)
{
    if (cfg->timeout_periods < 0 || cfg->timeout_periods > SIM_DRIVE_TIMEOUT_MAX)
        return -1;
    for (int i = 0; i < 2; i++)
        if (!isfinite(cfg->b[i]) || cfg->b[i] <= 0.0)
            return -1;
    d->cfg = *cfg;
    d->missed = 0;
    d->braking = 0;
    d->cause = SIM_DRIVE_NONE;
    d->episodes = 0;
    d->brake_t = -1.0;
    d->rest_t = -1.0;
    d->release_t = -1.0;
    for (int i = 0; i < 2; i++)
        d->rate0[i] = d->theta0[i] = d->stop_angle[i] = 0.0;
    return 0;
}

static void begin(sim_drive_t *d, sim_drive_cause_t cause, double t, const double theta[2],
                  const double rate[2])
{
    d->braking = 1;
    d->cause = cause;
    if (d->episodes < INT32_MAX)
        d->episodes++;
    d->brake_t = t;
    d->rest_t = -1.0;
    d->release_t = -1.0;
    for (int i = 0; i < 2; i++) {
        d->rate0[i] = rate[i];
        d->theta0[i] = theta[i];
        d->stop_angle[i] = 0.0;
    }
}

int sim_drive_period(sim_drive_t *d, int fresh, int brake_req, double t, const double theta[2],
                     const double rate[2])
{
    if (fresh) {
        d->missed = 0;
        if (brake_req) {
            if (!d->braking)   /* an episode that began on the watchdog keeps that cause */
                begin(d, SIM_DRIVE_REQUEST, t, theta, rate);
        } else {
            if (d->braking && d->rest_t < 0.0)
                d->release_t = t;   /* released before it came to rest */
            d->braking = 0;   /* rule 4: fresh commands resume */
        }
        return d->braking;
    }
    if (d->missed < INT32_MAX)
        d->missed++;
    if (!d->braking && d->cfg.timeout_periods > 0 && d->missed >= d->cfg.timeout_periods)
        begin(d, SIM_DRIVE_WATCHDOG, t, theta, rate);
    return d->braking;
}

void sim_drive_observe(sim_drive_t *d, double t, const double theta[2], const double rate[2])
{
    if (d->episodes == 0 || d->rest_t >= 0.0 || !d->braking)
        return;
    for (int i = 0; i < 2; i++)
        d->stop_angle[i] = fabs(theta[i] - d->theta0[i]);
    if (d->braking && fabs(rate[0]) < SIM_DRIVE_REST_RATE && fabs(rate[1]) < SIM_DRIVE_REST_RATE)
        d->rest_t = t;
}
