/*
 * accommodation.c - V = V0 + A F, equation 1 of Connolly & Grupen (1992), and
 * the external-torque low-pass filter. See accommodation.h.
 */
#include "admittance/accommodation.h"

#define G_FRAC 24               /* filter state in Q24 N m */

acc_check_t acc_check(const acc_matrix_t *a)
{
    for (int i = 0; i < 3; i++) {
        if (a->a[i] > ACC_A_MAX || a->a[i] < -ACC_A_MAX) {
            return ACC_TOO_LARGE;
        }
    }
    if (a->a[0] < 0 || a->a[2] < 0) {
        return ACC_NEGATIVE_DIAGONAL;
    }
    /* det in Q32, exact: |entries| <= 100 * 2^16 < 2^23, products < 2^46 */
    const int64_t det = (int64_t)a->a[0] * a->a[2] - (int64_t)a->a[1] * a->a[1];
    return det < 0 ? ACC_NOT_PSD : ACC_OK;
}

const char *acc_check_name(acc_check_t r)
{
    switch (r) {
    case ACC_OK:                return "ok";
    case ACC_NEGATIVE_DIAGONAL: return "a diagonal entry is negative";
    case ACC_TOO_LARGE:         return "an entry is beyond +-100 rad/(s N m)";
    case ACC_NOT_PSD:           return "not positive semidefinite (A11 A22 < A12^2)";
    }
    return "unknown";
}

void acc_law(const acc_matrix_t *a, const q16_t v0[2], const q16_t f[2], q16_t v[2], fix_sat_t *sat)
{
    const q16_t af0 = q16_smac2(a->a[0], f[0], a->a[1], f[1], sat);
    const q16_t af1 = q16_smac2(a->a[1], f[0], a->a[2], f[1], sat);
    v[0] = q16_sadd(v0[0], af0, sat);
    v[1] = q16_sadd(v0[1], af1, sat);
}

q16_t acc_norm2(const q16_t v[2])
{
    /* |v|^2 in Q32 can reach 2^63: halve both components until it fits */
    int64_t x = v[0], y = v[1];
    unsigned shift = 0;
    while ((x > (1 << 30) || x < -(1 << 30) || y > (1 << 30) || y < -(1 << 30)) && shift < 2) {
        x /= 2;
        y /= 2;
        shift++;
    }
    const uint64_t s = (uint64_t)(x * x) + (uint64_t)(y * y);
    const uint64_t r = (uint64_t)fix_isqrt_u64(s) << shift;
    return r > (uint64_t)Q16_MAX ? Q16_MAX : (q16_t)r;
}

void acc_force_error(const q16_t f[2], q16_t f_d, q16_t e[2])
{
    const q16_t m = acc_norm2(f);
    if (m == 0 || f_d <= 0) {
        e[0] = m == 0 ? 0 : f[0];
        e[1] = m == 0 ? 0 : f[1];
        return;
    }
    /* f (m - f_d) / m: |f_i| <= m, so |e_i| <= |m - f_d| < 2^32 (Q16): no overflow in int64 */
    for (int i = 0; i < 2; i++) {
        e[i] = (q16_t)((int64_t)f[i] * ((int64_t)m - f_d) / m);
    }
}

void acc_normal_damping(const q16_t f[2], q16_t f_full, const q16_t m[4], const q16_t theta_dot[2],
                        int32_t t_us, q16_t tau[2], fix_sat_t *sat)
{
    tau[0] = tau[1] = 0;
    const q16_t fm = acc_norm2(f);
    if (fm == 0 || f_full <= 0 || t_us <= 0) {
        return;
    }
    /* n = f / |f|: Q16, |n_i| <= 1 */
    const q16_t n[2] = { (q16_t)((int64_t)f[0] * Q16_ONE / fm), (q16_t)((int64_t)f[1] * Q16_ONE / fm) };
    /* m_n = n^T M n, v_n = n . theta_dot (Q16) */
    const q16_t mn = q16_sadd(q16_sadd(q16_smul(q16_smul(n[0], n[0], sat), m[0], sat),
                                       q16_smul(q16_smul(2 * n[0], n[1], sat), m[1], sat), sat),
                              q16_smul(q16_smul(n[1], n[1], sat), m[3], sat), sat);
    const q16_t vn = q16_sadd(q16_smul(n[0], theta_dot[0], sat), q16_smul(n[1], theta_dot[1], sat), sat);
    /* the normal torque m_n v_n / T (N m): Q16 * Q16 >> 16, times 1e6 / t_us */
    q16_t tn = q16_sat_from_q32_16(-((int64_t)q16_smul(mn, vn, sat) * 1000000) / t_us, sat);
    if (fm < f_full) {
        tn = (q16_t)((int64_t)tn * fm / f_full);   /* s = |F| / f_full < 1 */
    }
    tau[0] = q16_smul(tn, n[0], sat);
    tau[1] = q16_smul(tn, n[1], sat);
}

/* speed * p / |p| per component (|p| > 0), rounded toward zero. */
static void scale_to(const int64_t p[2], int64_t norm, q16_t speed, q16_t out[2])
{
    for (int i = 0; i < 2; i++) {
        out[i] = (q16_t)((int64_t)speed * p[i] / norm);
    }
}

int acc_equipotential(const q16_t v_psi[2], const q16_t f[2], q16_t speed, int *side, q16_t v_phi[2],
                      fix_sat_t *sat)
{
    (void)sat;
    const q16_t nv = acc_norm2(v_psi);
    const q16_t nf = acc_norm2(f);
    if (nv == 0) {
        if (nf == 0) {
            v_phi[0] = v_phi[1] = 0;
            return 1;
        }
        const int64_t p[2] = { f[0], f[1] };
        scale_to(p, nf, speed, v_phi);
        return 0;
    }
    /* u = v_psi / |v_psi| in Q30 (|u_i| <= 2^30) */
    const int64_t u0 = (int64_t)v_psi[0] * (1 << 30) / nv, u1 = (int64_t)v_psi[1] * (1 << 30) / nv;
    /* p = f - u (u . f), Q16 N m: in two dimensions p = (u_perp . f) u_perp, u_perp = (-u1, u0),
     * formed that way (one product per component, no cancellation of two large terms) */
    const int64_t dperp = (-u1 * f[0] + u0 * f[1]) >> 30;          /* u_perp . f, Q16 */
    int64_t p[2] = { (-u1 * dperp) >> 30, (u0 * dperp) >> 30 };
    const int64_t ap = dperp < 0 ? -dperp : dperp;
    /* |p| = |u_perp . f|; singular when it is within ACC_SINGULAR_SIN of |f| (f nearly
     * along the streamline) */
    if (nf == 0 || ap * Q16_ONE <= (int64_t)ACC_SINGULAR_SIN * nf) {
        const int s = (*side < 0) ? -1 : 1;
        p[0] = (-u1 * s) >> 14;                                        /* u_perp, Q16 */
        p[1] = (u0 * s) >> 14;
        scale_to(p, Q16_ONE, speed, v_phi);
        return 1;
    }
    *side = dperp > 0 ? 1 : -1;
    p[0] = -u1 * (*side);
    p[1] = u0 * (*side);
    scale_to(p, (int64_t)1 << 30, speed, v_phi);
    return 0;
}

void acc_equipotential_side(const q16_t v_psi[2], q16_t speed, int side, q16_t v_phi[2])
{
    const q16_t nv = acc_norm2(v_psi);
    if (nv == 0) {
        v_phi[0] = v_phi[1] = 0;
        return;
    }
    const int64_t u0 = (int64_t)v_psi[0] * (1 << 30) / nv, u1 = (int64_t)v_psi[1] * (1 << 30) / nv;
    const int s = side < 0 ? -1 : 1;
    const int64_t p[2] = { -u1 * s, u0 * s };
    scale_to(p, (int64_t)1 << 30, speed, v_phi);
}

fix_err_t acc_filter_init(acc_filter_t *f, int32_t period_us, int32_t t_us)
{
    int64_t a;
    if (f == NULL || period_us <= 0 || t_us <= 0 ||
        fix_exp_neg_ratio_q30(period_us, t_us, &a) != FIX_OK) {
        return FIX_EDOMAIN;
    }
    f->one_minus_a = ((int64_t)1 << 30) - a;
    f->g[0] = f->g[1] = 0;
    return FIX_OK;
}

void acc_filter_step(acc_filter_t *f, const q16_t x[2], q16_t out[2])
{
    for (int i = 0; i < 2; i++) {
        const int64_t xi = (int64_t)x[i] * ((int64_t)1 << (G_FRAC - Q16_FRAC_BITS));
        f->g[i] += fix_mul_q30_s64(f->one_minus_a, xi - f->g[i]);
        out[i] = q16_sat_from_q32_16(fix_rshift_round_s64(f->g[i], G_FRAC - Q16_FRAC_BITS), NULL);
    }
}
