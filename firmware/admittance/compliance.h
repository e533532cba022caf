/*
 * compliance.h - the compliance compensator of Kazerooni, Waibel & Kim (1990),
 * Fig. 3 / Fig. 8 and eq. (40):
 *
 *     e = r - H(f),   H = diag(H0 / (T s + 1), 0)  in the wall's (normal, tangential) axes
 *
 * r is the commanded end-point path, f the contact force; e is what the
 * trajectory controller (eq. 29, through the inverse kinematics) tracks. Only
 * the wall-normal force is fed back ("only the compliancy in the direction
 * normal to the wall was supplemented"); the tangential entry of H is 0.
 *
 * Signs. normal[] is the unit wall normal pointing from the wall into free
 * space (towards the arm). The sensed wrench is the force BY the environment ON
 * the arm (arm_state_t.wrench), so the normal force
 *     f_n = normal . wrench   (N, >= 0 while the arm pushes on the wall)
 * is the force the arm exerts on the wall, measured along the push direction
 * -normal: the paper's f. H(f) = delta >= 0 (m) is a displacement that backs
 * the command off the wall:  e = r + delta * normal.
 *
 * Discretisation: exact zero-order hold of 1/(Ts+1) for the tick period P:
 *     g[k+1] = a g[k] + (1 - a) f_n[k],  a = exp(-P/T)      (g: filtered force, N)
 *     delta[k] = H0 g[k]
 * For a force that is constant over each period (a sampled and held sensor)
 * g[k] equals the continuous filter output at t = kP exactly (up to the
 * fixed-point rounding below); the step response is F (1 - exp(-kP/T)).
 * delta[k] uses the state before this tick's force (one period of transport,
 * as a controller that filters the sample it has just used); its rate is not
 * fed forward (theta_dot_d comes from r alone): the rate would act as a
 * force-rate feedback of gain B_x H0 / T (0.8 to 4 with the wall scenarios' end-point
 * damping B_x = 133 N s/m and H0 = 0.0003 to 0.0015).
 *
 * Contact: a hysteresis on the raw f_n: contact begins when f_n > force_on and
 * ends when f_n < force_off (force_off < force_on). The compensator itself is
 * always active (the paper: "there is no hardware or software switch ... when
 * the robot travels between unconstrained space and constrained space"); the
 * flag only names the mode.
 *
 * Scaling and overflow: g is int64 Q24 N (|g| <= 2^15 N), 1 - a is Q30 (from
 * fix_exp_neg_ratio_q30, <= 2 LSB), the update (1 - a)(f - g) with |f - g| <=
 * 2^40 is formed as two partial products < 2^56 (no int128 on a Cortex-M3).
 * The rounding leaves a dead band of 0.5 / (1 - a) LSB of Q24 around f
 * (1.5e-6 N at P/T = 0.02). delta = H0 g formed as
 * (Q16 um/N) * (Q16 N) < 2^62, divided by 1e6 * 2^16 with rounding, then
 * clamped to +-delta_max (counted in clamps). No floating point, no heap.
 */
#ifndef HC_COMPLIANCE_H
#define HC_COMPLIANCE_H

#include "fixed/fixed.h"

typedef struct {
    q16_t   h0_um_per_n;  /* um/N, Q15.16: DC gain H0 (0.0003 m/N = 300.0); in [0, 32767] */
    int32_t t_us;         /* us: time constant T (default 50000 = the paper's 0.05 s) */
    int32_t period_us;    /* us: tick period P, P/T <= 16 */
    q16_t   normal[2];    /* unit wall normal (Q15.16), wall -> free space; |n| within 1e-3 of 1 */
    q16_t   force_on;     /* N: contact begins above this normal force (> force_off) */
    q16_t   force_off;    /* N: contact ends below this (>= 0) */
    q16_t   delta_max;    /* m: |H(f)| is clamped to this (> 0, default 0.05) */
} comp_config_t;

typedef struct {
    comp_config_t cfg;
    int64_t  one_minus_a; /* 1 - exp(-P/T), Q30 */
    int64_t  g;           /* N, Q24: low-pass filtered normal force (state of 1/(Ts+1)) */
    q16_t    f_n;         /* N: normal force of the last tick */
    q16_t    delta;       /* m: H(f) used in the last tick */
    int      contact;     /* 1 while in contact (hysteresis above) */
    uint32_t entries;     /* contact begins counted (saturating) */
    uint32_t exits;       /* contact ends counted (saturating) */
    uint32_t clamps;      /* ticks where |H(f)| hit delta_max (saturating) */
} comp_t;

/* Defaults: H0 = 0, T = 0.05 s, P = 1 ms, normal (-1, 0), force_on 2 N,
 * force_off 0.5 N, delta_max 0.05 m. */
void comp_config_default(comp_config_t *c);
/* Validates (ranges above) and clears the state. FIX_EDOMAIN (c untouched) on
 * a bad config. */
fix_err_t comp_init(comp_t *c, const comp_config_t *cfg);
/* One tick with the sensed wrench's x, y force (N, by the environment on the
 * arm): writes offset = delta * normal (m) to add to r, then advances the
 * filter with this tick's f_n and updates the contact flag. Cannot fail. */
void comp_step(comp_t *c, const q16_t wrench_xy[2], q16_t offset[2], fix_sat_t *sat);
/* Filtered normal force g in N (Q15.16, rounded). */
q16_t comp_filtered_force(const comp_t *c);

#endif
