/*
 * compliance.c - H = H0/(Ts+1) on the wall-normal force, e = r - H(f)
 * (Kazerooni et al. 1990, Fig. 8, eq. 40). Contract, signs and scaling:
 * compliance.h.
 */
#include "admittance/compliance.h"

#define G_FRAC 24               /* g in Q24 N */
#define B_FRAC 30               /* 1 - a in Q30 */
#define UM_PER_M 1000000

static void sat_inc(uint32_t *n)
{
    if (*n != UINT32_MAX) {
        (*n)++;
    }
}

void comp_config_default(comp_config_t *c)
{
    c->h0_um_per_n = 0;
    c->t_us = 50000;
    c->period_us = 1000;
    c->normal[0] = -Q16_ONE;
    c->normal[1] = 0;
    c->force_on = Q16_INT(2);
    c->force_off = Q16_HALF;
    c->delta_max = Q16_RATIO(5, 100);
}

fix_err_t comp_init(comp_t *c, const comp_config_t *cfg)
{
    if (c == NULL || cfg == NULL || cfg->h0_um_per_n < 0 || cfg->t_us <= 0 ||
        cfg->period_us <= 0 || cfg->force_off < 0 || cfg->force_on <= cfg->force_off ||
        cfg->delta_max <= 0) {
        return FIX_EDOMAIN;
    }
    /* |n|^2 in Q32 within [0.998, 1.002] (|n| within 1e-3 of 1) */
    const int64_t n2 = (int64_t)cfg->normal[0] * cfg->normal[0] +
                       (int64_t)cfg->normal[1] * cfg->normal[1];
    const int64_t one = (int64_t)1 << 32;
    if (n2 < one - one / 500 || n2 > one + one / 500) {
        return FIX_EDOMAIN;
    }
    int64_t a;
    if (fix_exp_neg_ratio_q30(cfg->period_us, cfg->t_us, &a) != FIX_OK) {
        return FIX_EDOMAIN;
    }
    unsigned char *b = (unsigned char *)c;
    for (size_t k = 0; k < sizeof *c; k++) {
        b[k] = 0;
    }
    c->cfg = *cfg;
    c->one_minus_a = ((int64_t)1 << B_FRAC) - a;
    return FIX_OK;
}

q16_t comp_filtered_force(const comp_t *c)
{
    return q16_sat_from_q32_16(fix_rshift_round_s64(c->g, G_FRAC - Q16_FRAC_BITS), NULL);
}

void comp_step(comp_t *c, const q16_t wrench_xy[2], q16_t offset[2], fix_sat_t *sat)
{
    const comp_config_t *k = &c->cfg;
    /* delta = H0 g (state before this tick's force): um/N * N / 1e6 -> m */
    const int64_t g16 = fix_rshift_round_s64(c->g, G_FRAC - Q16_FRAC_BITS);
    const int64_t p = (int64_t)k->h0_um_per_n * g16;            /* Q32 um */
    const int64_t den = (int64_t)UM_PER_M << Q16_FRAC_BITS;
    int64_t d = (p >= 0 ? p + den / 2 : p - den / 2) / den;     /* Q16 m, rounded */
    if (d > k->delta_max || d < -(int64_t)k->delta_max) {
        d = d > 0 ? k->delta_max : -k->delta_max;
        sat_inc(&c->clamps);
    }
    c->delta = (q16_t)d;
    offset[0] = q16_smul(c->delta, k->normal[0], sat);
    offset[1] = q16_smul(c->delta, k->normal[1], sat);

    /* this tick's normal force, then the ZOH-exact filter update */
    c->f_n = q16_smac2(k->normal[0], wrench_xy[0], k->normal[1], wrench_xy[1], sat);
    const int64_t f = (int64_t)c->f_n * ((int64_t)1 << (G_FRAC - Q16_FRAC_BITS));
    c->g += fix_mul_q30_s64(c->one_minus_a, f - c->g);

    if (!c->contact && c->f_n > k->force_on) {
        c->contact = 1;
        sat_inc(&c->entries);
    } else if (c->contact && c->f_n < k->force_off) {
        c->contact = 0;
        sat_inc(&c->exits);
    }
}
