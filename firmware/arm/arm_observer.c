/*
 * arm_observer.c - the generalised-momentum observer. Contract and equations: arm_observer.h.
 *
 * Precision: the momentum p = M(theta) theta_dot is formed in Q32 N m s from the Q1.30 cosine
 * (q30_sincos) and the q16 model constants: with q16 trigonometry M would step by an LSB every
 * few micro-radians of theta3, and r = K_O (p - p^) multiplies every such step of p by K_O
 * (0.15 N m of noise at K_O = 800 in free motion, test_arm_observer). p^ is kept in Q32 N m s
 * too; r is rounded once to q16.
 */
#include "arm/arm_observer.h"

#include <string.h>

#define US_PER_S 1000000

fix_err_t arm_observer_init(arm_observer_t *o, int32_t gain_per_s, int32_t period_us)
{
    if (gain_per_s < ARM_OBSERVER_GAIN_MIN || gain_per_s > ARM_OBSERVER_GAIN_MAX ||
        period_us <= 0 || (int64_t)gain_per_s * period_us > US_PER_S) {
        return FIX_EDOMAIN;
    }
    memset(o, 0, sizeof *o);
    o->gain = gain_per_s;
    return FIX_OK;
}

fix_err_t arm_observer_set_current_lag(arm_observer_t *o, int32_t lag_us, int32_t period_us)
{
    if (lag_us < 0 || period_us <= 0) {
        return FIX_EDOMAIN;
    }
    if (lag_us == 0) {
        o->lag_e = 0;
        o->lag_gamma = 0;
        return FIX_OK;
    }
    int64_t e;
    if (fix_exp_neg_ratio_q30(period_us, lag_us, &e) != FIX_OK) {
        return FIX_EDOMAIN;
    }
    o->lag_e = e;
    o->lag_gamma = (((int64_t)1 << 30) - e) * lag_us / period_us;
    return FIX_OK;
}

/* The mean motor torque over the period that ends with this state (q16 N m, int64). */
static int64_t period_mean_torque(const arm_observer_t *o, int i, q16_t y)
{
    if (o->lag_e == 0) {
        return y;
    }
    const int64_t one = (int64_t)1 << 30, y0 = o->tau_prev[i];
    const int64_t u = ((int64_t)y * ((int64_t)1 << 30) - o->lag_e * y0) / (one - o->lag_e);
    return u - ((o->lag_gamma * (u - y0)) >> 30);
}

void arm_observer_restart(arm_observer_t *o)
{
    o->have = 0;
    o->r[0] = o->r[1] = 0;
}

/* x * 2^16 / 1e6 for |x| < 2^62, truncated toward zero, without overflow: the quotient and
 * the remainder by 1e6 scaled apart (|x / 1e6| * 2^16 < 2^59, remainder * 2^16 < 2^36). */
static int64_t us_to_q32_s(int64_t x)
{
    const int64_t q = x / US_PER_S, rem = x % US_PER_S;
    return q * 65536 + rem * 65536 / US_PER_S;
}

const q16_t *arm_observer_step(arm_observer_t *o, const arm_model_t *mdl, const q16_t theta[ARM_DOF],
                               const q16_t theta_dot[ARM_DOF], const q16_t tau_m[ARM_DOF],
                               int64_t dt_us, fix_sat_t *sat)
{
    if (sat != NULL) {
        sat->count += mdl->sat_count;
    }
    int32_t s30, c30;
    q30_sincos(theta[1], &s30, &c30);
    /* M in Q32 kg m^2: the q16 constants << 16, h cos theta3 = (Q16 x Q30) >> 14; |M| < 2^35 */
    const int64_t hc = ((int64_t)mdl->h * c30) >> 14;
    const int64_t m22 = (int64_t)mdl->m22 * 65536;
    const int64_t m11 = ((int64_t)mdl->m11c * 65536) + 2 * hc, m12 = m22 + hc;
    /* p in Q32 N m s: (Q32 x Q16) >> 16; |theta_dot| <= 2^31 LSB is bounded by the loop's
     * accepted range (theta_dot_max), here by the q16 range: |M w| < 2^35 x 2^31 needs care */
    const int64_t w1 = theta_dot[0], w3 = theta_dot[1];
    int64_t p[ARM_DOF];
    p[0] = (m11 >> 8) * w1 / 256 + (m12 >> 8) * w3 / 256;   /* (Q24 x Q16) / 2^8: < 2^58 */
    p[1] = (m12 >> 8) * w1 / 256 + (m22 >> 8) * w3 / 256;
    if (o->have && (dt_us <= 0 || dt_us > US_PER_S / o->gain)) {   /* K_O dt > 1, without the product (any dt) */
        o->restarts++;
        arm_observer_restart(o);
    }
    /* n = M_dot theta_dot - c = [0, -h s3 w1 (w1 + w3)], q16 N m */
    const q16_t hs3 = (q16_t)fix_rshift_round_s64((int64_t)mdl->h * s30, 30u);
    const q16_t w13 = q16_sadd(theta_dot[0], theta_dot[1], sat);
    const q16_t n1 = q16_sneg(q16_smul(q16_smul(hs3, theta_dot[0], sat), w13, sat), sat);
    if (!o->have) {
        for (int i = 0; i < ARM_DOF; i++) {
            o->p_hat[i] = p[i];
            o->r[i] = 0;
        }
        o->n1 = n1;
        o->tau_prev[0] = tau_m[0];
        o->tau_prev[1] = tau_m[1];
        o->have = 1;
        return o->r;
    }
    /* the trapezoid on n (continuous in the state: its period mean to O(dt^2)); tau_m is the
     * torque held over the period (zero-order hold): exact */
    const int64_t n_mean2[ARM_DOF] = { 0, (int64_t)n1 + o->n1 };   /* 2 x mean, q16 N m */
    o->n1 = n1;
    for (int i = 0; i < ARM_DOF; i++) {
        const int64_t tau_mean = period_mean_torque(o, i, tau_m[i]);
        o->tau_prev[i] = tau_m[i];
        const int64_t rate2 = 2 * (tau_mean + o->r[i]) + n_mean2[i];   /* < 2^36 */
        o->p_hat[i] += us_to_q32_s(rate2 * dt_us) / 2;     /* dt <= 1e6 us: product < 2^55 */
        int64_t e = p[i] - o->p_hat[i];                    /* Q32 N m s */
        const int64_t lim = (int64_t)1 << 45;              /* K_O e < 2^62 */
        e = e > lim ? lim : (e < -lim ? -lim : e);
        o->r[i] = q16_sat_from_q32_16(fix_rshift_round_s64(e * o->gain, 16u), sat);
        /* keep p^ consistent with a saturated r (the integral does not wind up) */
        if (o->r[i] == Q16_MAX || o->r[i] == Q16_MIN) {
            o->p_hat[i] = p[i] - ((int64_t)o->r[i] * 65536) / o->gain;
        }
    }
    return o->r;
}
