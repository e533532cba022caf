/*
 * arm.c - kinematics and rigid-body model of the Minnesota direct-drive arm
 * (joints 1 and 3, joint 2 locked) as a planar serial 2R arm in the horizontal
 * plane. Numbers and their rationale: docs/arm.md.
 *
 * Scaling and overflow. All inputs and outputs are q16 (Q15.16). Products go
 * through the fixed library (q16_smul / q16_smac2 / q16_sdot: int64
 * accumulation, one rounding, saturation counted in the caller's fix_sat_t).
 * Inverse kinematics works in int64 on squared lengths in Q32/Q24 (exact reach
 * test, ratios handed to q16_atan2, which only uses y/x); its precondition is
 * 0 < l1, l2 and l1 + l2 <= ARM_IK_MAX_REACH (else FIX_EDOMAIN).
 *
 * Accuracy (LSB = 2^-16, sin/cos/atan2 each <= 0.53 LSB, see fixed_trig.c):
 *   arm_fk, arm_jacobian    : <= 2 LSB for links <= 1 m (tested)
 *   arm_inertia             : <= 4 LSB for the default parameters (tested)
 *   arm_coriolis            : <= 1 + 1.2 |v| LSB, v the velocity product
 *                             (w3 (2 w1 + w3) or w1^2, rad^2/s^2) (tested)
 *   arm_ik                  : FK(IK(p)) within 3 LSB of p away from the
 *                             reach boundary (tested)
 */
#include "arm/arm.h"

void arm_params_default(arm_params_t *p)
{
    p->l1 = Q16_RATIO(50, 100);    /* 0.50 m */
    p->l2 = Q16_RATIO(45, 100);    /* 0.45 m */
    p->m1 = Q16_INT(7);            /* 7.0 kg */
    p->m2 = Q16_RATIO(35, 10);     /* 3.5 kg: link 2 + motor 3 stator share + sensor + wrist */
    p->lc1 = Q16_RATIO(20, 100);   /* 0.20 m */
    p->lc2 = Q16_RATIO(30, 100);   /* 0.30 m */
    p->i1 = Q16_RATIO(37, 100);    /* 0.37 kg m^2 (0.12 link + 0.25 rotor 1) */
    p->i2 = Q16_RATIO(12, 100);    /* 0.12 kg m^2 (0.07 link + 0.05 rotor 3) */
}

void arm_gains_default(arm_gains_t *g)
{
    /* Kp halved from the first draft (800, 400): with 800/400 the eq. (39)
     * bound is <= 2.1e-4 m/N everywhere in the workspace, so H0 = 0.0003 could
     * never satisfy it (docs/arm.md, "Gains"). */
    g->kp[0] = Q16_INT(400);       /* N m/rad */
    g->kp[1] = Q16_INT(200);
    g->kv[0] = Q16_INT(40);        /* N m s/rad */
    g->kv[1] = Q16_INT(15);
    g->tau_max[0] = Q16_INT(150);  /* N m */
    g->tau_max[1] = Q16_INT(50);
}

void arm_fk(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t xy[2], fix_sat_t *sat)
{
    q16_t s1, c1, s13, c13;
    q16_sincos(theta[0], &s1, &c1);
    q16_sincos(q16_sadd(theta[0], theta[1], sat), &s13, &c13);
    xy[0] = q16_smac2(p->l1, c1, p->l2, c13, sat);
    xy[1] = q16_smac2(p->l1, s1, p->l2, s13, sat);
}

void arm_jacobian_sc(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t jac[4], q16_t sc[4],
                     fix_sat_t *sat)
{
    q16_t s1, c1, s13, c13;
    q16_t nl1 = q16_sneg(p->l1, sat), nl2 = q16_sneg(p->l2, sat);
    q16_sincos(theta[0], &s1, &c1);
    q16_sincos(q16_sadd(theta[0], theta[1], sat), &s13, &c13);
    jac[0] = q16_smac2(nl1, s1, nl2, s13, sat);   /* dx/dtheta1 */
    jac[1] = q16_smul(nl2, s13, sat);             /* dx/dtheta3 */
    jac[2] = q16_smac2(p->l1, c1, p->l2, c13, sat); /* dy/dtheta1 */
    jac[3] = q16_smul(p->l2, c13, sat);           /* dy/dtheta3 */
    sc[0] = s1;
    sc[1] = c1;
    sc[2] = s13;
    sc[3] = c13;
}

void arm_jacobian(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t jac[4], fix_sat_t *sat)
{
    q16_t sc[4];
    arm_jacobian_sc(p, theta, jac, sc, sat);
}

q16_t arm_jacobian_det(const arm_params_t *p, const q16_t theta[ARM_DOF], fix_sat_t *sat)
{
    return q16_smul(q16_smul(p->l1, p->l2, sat), q16_sin(theta[1]), sat);
}

static int64_t abs64(int64_t v)
{
    return v < 0 ? -v : v;
}

/* Shift a pair right (rounding) until both fit in +-2^30, for q16_atan2,
 * which depends only on their ratio. */
static void atan2_args(int64_t y, int64_t x, q16_t *yo, q16_t *xo)
{
    unsigned sh = 0;
    int64_t m = abs64(y) > abs64(x) ? abs64(y) : abs64(x);
    /* the least sh with m >> sh < 2^30: bit length of m minus 30 (was a loop of sh++) */
    if (m >= ((int64_t)1 << 30)) {
        sh = fix_bitlen_u64((uint64_t)m) - 30u;
    }
    if (sh > 0) {
        y = fix_rshift_round_s64(y, sh);
        x = fix_rshift_round_s64(x, sh);
    }
    *yo = (q16_t)y;
    *xo = (q16_t)x;
}

fix_err_t arm_ik(const arm_params_t *p, const q16_t xy[2], int elbow_sign, q16_t theta[ARM_DOF], fix_sat_t *sat)
{
    int64_t l1 = p->l1, l2 = p->l2, x = xy[0], y = xy[1];
    int64_t reach = l1 + l2;
    int64_t num32, den32, n24, d24, s24, k1, k2, a, b;
    q16_t ya, xa, t1, t3;
    (void)sat;  /* exact integer arithmetic below: nothing can saturate */
    if ((elbow_sign != 1 && elbow_sign != -1) || l1 <= 0 || l2 <= 0 ||
        reach > ARM_IK_MAX_REACH) {
        return FIX_EDOMAIN;
    }
    if (abs64(x) > reach || abs64(y) > reach) {
        return FIX_EDOMAIN;
    }
    /* cos(theta3) = num / den, exact in Q32 (|x|, |y|, l <= 8 m = 2^19 LSB). */
    num32 = x * x + y * y - l1 * l1 - l2 * l2;
    den32 = 2 * l1 * l2;
    if (abs64(num32) > den32) {
        return FIX_EDOMAIN;
    }
    /* Q24 so that den^2 fits int64 (den <= 32 m^2 = 2^29 in Q24). Rounding is
     * monotone, so |n24| <= d24 still holds. */
    n24 = fix_rshift_round_s64(num32, 8);
    d24 = fix_rshift_round_s64(den32, 8);
    s24 = (int64_t)fix_isqrt_u64((uint64_t)(d24 * d24 - n24 * n24)) * elbow_sign; /* den * sin(theta3) */
    atan2_args(s24, n24, &ya, &xa);
    t3 = q16_atan2(ya, xa);
    /* theta1 = atan2(y, x) - atan2(l2 s3, l1 + l2 c3), as one atan2 of
     * (y k1 - x k2, x k1 + y k2) with k1 = den (l1 + l2 c3), k2 = den l2 s3. */
    k1 = fix_rshift_round_s64(l1 * d24 + l2 * n24, 16);  /* Q24, m^3 */
    k2 = fix_rshift_round_s64(l2 * s24, 16);             /* Q24, m^3 */
    a = y * k1 - x * k2;                                 /* Q40, m^4 */
    b = x * k1 + y * k2;
    atan2_args(a, b, &ya, &xa);
    t1 = q16_atan2(ya, xa);
    theta[0] = t1;
    theta[1] = t3;
    return FIX_OK;
}

/* h = m2 l1 lc2 (kg m^2), the coupling coefficient of M and C. */
static q16_t coupling(const arm_params_t *p, fix_sat_t *sat)
{
    return q16_smul(q16_smul(p->m2, p->l1, sat), p->lc2, sat);
}

/* m22 (q16 kg m^2) of M, and m11 without its 2 h cos(theta3) term. */
static void inertia_const(const arm_params_t *p, q16_t *m22, q16_t *m11c, fix_sat_t *sat)
{
    *m22 = q16_sadd(p->i2, q16_smul(q16_smul(p->m2, p->lc2, sat), p->lc2, sat), sat);
    q16_t m11 = q16_sadd(p->i1, *m22, sat);
    m11 = q16_sadd(m11, q16_smul(q16_smul(p->m1, p->lc1, sat), p->lc1, sat), sat);
    *m11c = q16_sadd(m11, q16_smul(q16_smul(p->m2, p->l1, sat), p->l1, sat), sat);
}

/* M from its constant terms and h cos(theta3) (q16 kg m^2). */
static void inertia_of(q16_t m22, q16_t m11c, q16_t hc3, q16_t m[4], fix_sat_t *sat)
{
    m[0] = q16_sadd(m11c, q16_sadd(hc3, hc3, sat), sat);
    m[1] = q16_sadd(m22, hc3, sat);
    m[2] = m[1];
    m[3] = m22;
}

/* C from h sin(theta3) (q16 kg m^2). */
static void coriolis_of(q16_t hs3, const q16_t theta_dot[ARM_DOF], q16_t c[ARM_DOF], fix_sat_t *sat)
{
    q16_t w1 = theta_dot[0], w3 = theta_dot[1];
    /* 2 w1 w3 + w3^2 = w3 (2 w1 + w3): one product. */
    q16_t v1 = q16_smul(w3, q16_sadd(q16_sadd(w1, w1, sat), w3, sat), sat);
    q16_t v2 = q16_smul(w1, w1, sat);
    c[0] = q16_sneg(q16_smul(hs3, v1, sat), sat);
    c[1] = q16_smul(hs3, v2, sat);
}

void arm_inertia(const arm_params_t *p, const q16_t theta[ARM_DOF], q16_t m[4], fix_sat_t *sat)
{
    q16_t hc3 = q16_smul(coupling(p, sat), q16_cos(theta[1]), sat);
    q16_t m22, m11c;
    inertia_const(p, &m22, &m11c, sat);
    inertia_of(m22, m11c, hc3, m, sat);
}

void arm_coriolis(const arm_params_t *p, const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                  q16_t c[ARM_DOF], fix_sat_t *sat)
{
    coriolis_of(q16_smul(coupling(p, sat), q16_sin(theta[1]), sat), theta_dot, c, sat);
}

/* The terms arm_inertia and arm_coriolis form from p alone: coupling() in each, and
 * M's constant terms; their clips counted once here, added per call below. */
void arm_model_init(const arm_params_t *p, arm_model_t *mdl)
{
    fix_sat_t sat = { 0 };
    mdl->h = coupling(p, &sat);
    (void)coupling(p, &sat);   /* arm_coriolis's own product */
    inertia_const(p, &mdl->m22, &mdl->m11c, &sat);
    mdl->sat_count = sat.count;
}

/* q16_sincos's cosine is q16_cos's value (both take the same table cell and offset; the
 * cosine is the sine a quarter turn on; identical on all 2^32 inputs), and the saturation
 * count is a sum: the same results and counts as arm_inertia then arm_coriolis. */
void arm_inertia_coriolis(const arm_model_t *mdl, const q16_t theta[ARM_DOF], const q16_t theta_dot[ARM_DOF],
                          q16_t m[4], q16_t c[ARM_DOF], fix_sat_t *sat)
{
    q16_t s3, c3;
    if (sat != NULL) {
        sat->count += mdl->sat_count;
    }
    q16_sincos(theta[1], &s3, &c3);
    inertia_of(mdl->m22, mdl->m11c, q16_smul(mdl->h, c3, sat), m, sat);
    coriolis_of(q16_smul(mdl->h, s3, sat), theta_dot, c, sat);
}
