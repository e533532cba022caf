/*
 * traj.c - minimum-jerk quintic segments through joint-space waypoints.
 *
 * Segment k (1 <= k < n) goes from wp[k-1] to wp[k], delta = theta_k - theta_{k-1}:
 *   theta(t) = theta_{k-1} + delta s(u),  s(u)   = u^3 (10 - 15 u + 6 u^2)
 *   theta'   = delta / T   s'(u),         s'(u)  = 30 u^2 (1 - u)^2      (max 15/8)
 *   theta''  = delta / T^2 s''(u),        s''(u) = 60 u (1 - u)(1 - 2u)  (max 10/sqrt 3)
 * with u = (t - t_{k-1}) / T in [0, 1]. Velocity and acceleration are zero at
 * both ends of every segment, so the reference is C2 across waypoints.
 *
 * Time base. The waypoint durations are q16 seconds; the segment ends are
 * fixed on the microsecond grid as end_k = round(10^6 * sum_{j<=k} T_j)
 * (cumulative, so the rounding does not drift) and T = end_k - end_{k-1} us.
 * At t = end_k, u = 1 exactly and the reference is exactly theta_k with zero
 * velocity and acceleration; after the last end it holds the last waypoint.
 *
 * Scaling and overflow. u, s, s', s'' in Q28 (int64; every product of two of
 * them is < 2^60). delta is the exact int64 difference of two q16 values.
 * delta/T and delta/T^2 are q16 rad/s, rad/s^2 in int64, formed by rounded
 * integer division (delta/T^2 through the remainder, so it carries < 1 LSB).
 * traj_init rejects segments whose peak speed or acceleration would not fit
 * q16, so the narrowing in traj_eval never clips for an accepted trajectory
 * (it still goes through q16_sat_from_q32_16 and would be counted).
 * Error vs exact arithmetic: position <= 1 LSB, velocity <= 2 LSB,
 * acceleration <= 4 LSB + 2^-27 relative (tested against a binary64 reference).
 */
#include "arm/traj.h"

#define TRAJ_Q 28
#define TRAJ_ONE ((int64_t)1 << TRAJ_Q)
#define US_PER_S 1000000

static int64_t div_round(int64_t n, int64_t d)   /* d > 0, ties away from zero */
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

static int64_t mul_q(int64_t a, int64_t b)
{
    return fix_rshift_round_s64(a * b, TRAJ_Q);
}

/* End of segment ending at waypoint k (cumulative q16 seconds -> us). */
static int64_t end_us(int64_t cum_q16)
{
    return fix_rshift_round_s64(cum_q16 * US_PER_S, Q16_FRAC_BITS);
}

/* delta / T (q16 rad/s) and delta / T^2 (q16 rad/s^2). */
static void rates(int64_t delta, int64_t t_us, int64_t *r1, int64_t *r2)
{
    int64_t n = delta * US_PER_S;
    int64_t q = n / t_us, rem = n % t_us;   /* n = q T + rem, |rem| < T */
    *r1 = div_round(n, t_us);
    *r2 = div_round(q * US_PER_S + div_round(rem * US_PER_S, t_us), t_us);
}

fix_err_t traj_init(traj_t *t, const traj_waypoint_t *wp, int n)
{
    int64_t cum = 0, prev_end = 0;
    int k, i;
    if (t == NULL || wp == NULL || n < 1 || n > TRAJ_MAX_WAYPOINTS) {
        return FIX_EDOMAIN;
    }
    for (k = 1; k < n; k++) {
        int64_t e, seg;
        if (wp[k].duration <= 0) {
            return FIX_EDOMAIN;
        }
        cum += wp[k].duration;
        if (cum > Q16_MAX) {
            return FIX_EDOMAIN;
        }
        e = end_us(cum);
        seg = e - prev_end;   /* >= 15 us: one q16 LSB of duration is 15.26 us */
        prev_end = e;
        for (i = 0; i < ARM_DOF; i++) {
            int64_t delta = (int64_t)wp[k].theta[i] - wp[k - 1].theta[i];
            int64_t mag = delta < 0 ? -delta : delta;
            int64_t r1 = div_round(mag * US_PER_S, seg), r2;
            /* peak speed 15/8 |delta|/T, peak acceleration 5.7735 |delta|/T^2 */
            if (r1 * 15 > (int64_t)Q16_MAX * 8) {
                return FIX_EDOMAIN;
            }
            rates(mag, seg, &r1, &r2);
            if (r2 * 57736 > (int64_t)Q16_MAX * 10000) {
                return FIX_EDOMAIN;
            }
        }
    }
    for (k = 0; k < n; k++) {
        t->wp[k] = wp[k];
    }
    for (; k < TRAJ_MAX_WAYPOINTS; k++) {
        t->wp[k].theta[0] = t->wp[k].theta[1] = 0;
        t->wp[k].duration = 0;
    }
    t->n = n;
    t->total = (q16_t)cum;
    /* the per-segment values traj_eval used to compute in every call, the same way */
    cum = 0;
    prev_end = 0;
    for (k = 0; k < TRAJ_MAX_WAYPOINTS; k++) {
        t->end_us[k] = 0;
        for (i = 0; i < ARM_DOF; i++) {
            t->r1[k][i] = 0;
            t->r2[k][i] = 0;
        }
        if (k == 0 || k >= n) {
            continue;
        }
        cum += wp[k].duration;
        t->end_us[k] = end_us(cum);
        for (i = 0; i < ARM_DOF; i++) {
            rates((int64_t)wp[k].theta[i] - wp[k - 1].theta[i], t->end_us[k] - prev_end, &t->r1[k][i],
                  &t->r2[k][i]);
        }
        prev_end = t->end_us[k];
    }
    return FIX_OK;
}

static void hold(const traj_waypoint_t *w, arm_ref_t *ref)
{
    int i;
    for (i = 0; i < ARM_DOF; i++) {
        ref->theta[i] = w->theta[i];
        ref->theta_dot[i] = 0;
        ref->theta_ddot[i] = 0;
    }
}

int traj_eval(const traj_t *t, int64_t t_us, arm_ref_t *ref, fix_sat_t *sat)
{
    int64_t start = 0, end = 0;
    int k, i;
    if (t_us < 0) {
        hold(&t->wp[0], ref);
        return t->n > 1;
    }
    for (k = 1; k < t->n; k++) {
        start = end;
        end = t->end_us[k];
        if (t_us < end) {
            break;
        }
    }
    if (k >= t->n) {
        hold(&t->wp[t->n - 1], ref);
        return 0;
    }
    {
        const traj_waypoint_t *a = &t->wp[k - 1], *b = &t->wp[k];
        int64_t seg = end - start;
        int64_t u = div_round((t_us - start) * TRAJ_ONE, seg);  /* (t - start) < seg < 2^35: < 2^63 */
        int64_t p, s, w, s1, s2;
        if (u > TRAJ_ONE) {
            u = TRAJ_ONE;
        }
        p = mul_q(6 * u - 15 * TRAJ_ONE, u) + 10 * TRAJ_ONE;   /* 10 - 15u + 6u^2 in [1, 10] */
        s = mul_q(p, mul_q(mul_q(u, u), u));
        if (s > TRAJ_ONE) {
            s = TRAJ_ONE;
        }
        w = mul_q(u, TRAJ_ONE - u);                            /* u (1 - u) in [0, 1/4] */
        s1 = 30 * mul_q(w, w);
        s2 = 60 * mul_q(w, TRAJ_ONE - 2 * u);
        for (i = 0; i < ARM_DOF; i++) {
            int64_t delta = (int64_t)b->theta[i] - a->theta[i];
            ref->theta[i] = q16_sat_from_q32_16((int64_t)a->theta[i] + mul_q(delta, s), sat);
            ref->theta_dot[i] = q16_sat_from_q32_16(mul_q(t->r1[k][i], s1), sat);
            ref->theta_ddot[i] = q16_sat_from_q32_16(mul_q(t->r2[k][i], s2), sat);
        }
    }
    return 1;
}
