/*
 * sim_plant.c - plant presets, plant parameters, sensing models. Contract: sim_plant.h.
 */
#include "sim_plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SIM_PLANT_TWO_PI 6.283185307179586476925

void sim_plant_preset(sim_plant_preset_t which, sim_plant_t *out)
{
    memset(out, 0, sizeof(*out));
    if (which == SIM_PLANT_EXACT) {
        for (int i = 0; i < SIM_PLANT_SCALE_N; i++)
            out->scale[i] = 1.0;
        return; /* everything else 0 */
    }
    static const double k_scale[SIM_PLANT_SCALE_N] = {1.04, 0.96, 0.98, 1.05, 1.06, 0.95};
    for (int i = 0; i < SIM_PLANT_SCALE_N; i++)
        out->scale[i] = k_scale[i];
    out->tool_mass = 0.25;
    out->joint_damping[0] = 0.3;
    out->joint_damping[1] = 0.1;
    out->coulomb[0] = 0.5;
    out->coulomb[1] = 0.2;
    out->encoder_bits = 16;
    out->velocity_lag_ms = 0.5;
    out->current_lag_ms = 0.3;
    out->wrench_bias[0] = 0.1;
    out->wrench_bias[1] = -0.05;
    out->wrench_noise = 0.05;
    out->motor_torque_bias[0] = 0.15;
    out->motor_torque_bias[1] = -0.05;
    out->motor_torque_noise[0] = 0.15;
    out->motor_torque_noise[1] = 0.05;
}

const char *sim_plant_preset_name(sim_plant_preset_t which)
{
    switch (which) {
    case SIM_PLANT_IDENTIFIED: return "identified";
    case SIM_PLANT_EXACT:      return "exact";
    }
    return "?";
}

int sim_plant_params(const sim_plant_t *p, sim_arm_params_t *out, char *err, size_t errlen)
{
    static const char *const k_names[SIM_PLANT_SCALE_N] = {"m1", "m2", "lc1", "lc2", "i1", "i2"};
    if (errlen > 0)
        err[0] = '\0';
    for (int i = 0; i < SIM_PLANT_SCALE_N; i++) {
        const double s = p->scale[i];
        if (!isfinite(s) || s < SIM_PLANT_SCALE_MIN || s > SIM_PLANT_SCALE_MAX) {
            if (errlen > 0)
                snprintf(err, errlen, "the %s factor %g is outside [%g, %g]", k_names[i], s,
                         SIM_PLANT_SCALE_MIN, SIM_PLANT_SCALE_MAX);
            return -1;
        }
    }
    sim_arm_params_t m;
    sim_arm_params_default(&m);
    *out = m;
    out->m1 = m.m1 * p->scale[SIM_PLANT_M1];
    out->m2 = m.m2 * p->scale[SIM_PLANT_M2];
    out->lc1 = m.lc1 * p->scale[SIM_PLANT_LC1];
    out->lc2 = m.lc2 * p->scale[SIM_PLANT_LC2];
    out->i1 = m.i1 * p->scale[SIM_PLANT_I1];
    out->i2 = m.i2 * p->scale[SIM_PLANT_I2];
    if (out->lc1 > out->l1 || out->lc2 > out->l2) {
        const int two = out->lc2 > out->l2;
        if (errlen > 0)
            snprintf(err, errlen,
                     "the lc%d factor %g puts the centre of mass of link %d at %g m, beyond its "
                     "length %g m",
                     two ? 2 : 1, p->scale[two ? SIM_PLANT_LC2 : SIM_PLANT_LC1], two ? 2 : 1,
                     two ? out->lc2 : out->lc1, two ? out->l2 : out->l1);
        return -1;
    }
    return 0;
}

int sim_plant_arm_config(const sim_plant_t *p, sim_arm_config_t *cfg, char *err, size_t errlen)
{
    if (sim_plant_params(p, &cfg->p, err, errlen) != 0)
        return -1;
    for (int i = 0; i < 2; i++) {
        cfg->damping[i] = p->joint_damping[i];
        cfg->coulomb[i] = p->coulomb[i];
    }
    cfg->tool_mass = p->tool_mass;
    cfg->current_lag_s = 1e-3 * p->current_lag_ms;
    return 0;
}

double sim_plant_quantise(double theta, int bits)
{
    if (bits <= 0)
        return theta;
    const double q = ldexp(SIM_PLANT_TWO_PI, -bits); /* rad per count */
    return round(theta / q) * q;
}

int sim_sensor_init(sim_sensor_t *s, const sim_plant_t *p, double h)
{
    memset(s, 0, sizeof(*s));
    s->bits = p->encoder_bits;
    s->bias[0] = p->wrench_bias[0];
    s->bias[1] = p->wrench_bias[1];
    s->noise = p->wrench_noise;
    int rc = 0;
    for (int i = 0; i < 2; i++)
        rc |= sim_lag_init(&s->rate[i], 1e-3 * p->velocity_lag_ms, h, 0.0);
    return rc != 0 ? -1 : 0;
}

void sim_sensor_reset(sim_sensor_t *s, const double rate[2])
{
    for (int i = 0; i < 2; i++)
        sim_lag_set(&s->rate[i], rate[i]);
}

void sim_sensor_step(sim_sensor_t *s, const double rate[2])
{
    for (int i = 0; i < 2; i++)
        sim_lag_step(&s->rate[i], rate[i], NULL);
}

void sim_sensor_read(const sim_sensor_t *s, const sim_arm_reading_t *truth, sim_rng_t *rng,
                     sim_arm_reading_t *out)
{
    sim_arm_reading_t r = *truth;
    for (int i = 0; i < 2; i++) {
        r.theta[i] = sim_plant_quantise(truth->theta[i], s->bits);
        r.theta_dot[i] = s->rate[i].decay == 0.0 ? truth->theta_dot[i] : s->rate[i].y;
        r.wrench[i] += s->bias[i];
    }
    /* without noise + 0.0 still: a -0 reading becomes +0 as it always was on the bus */
    for (int i = 0; i < 6; i++)
        r.wrench[i] += s->noise > 0.0 ? s->noise * sim_rng_gauss(rng) : 0.0;
    *out = r;
}
