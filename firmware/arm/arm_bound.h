/*
 * arm_bound.h - the stability bound of Kazerooni, Waibel & Kim 1990, eq. (39),
 * along a commanded Cartesian path: contact with a stiff environment is stable
 * if gamma = H0 < inf over the trajectory of sigma_min(J Kp^-1 J^T), J the 2x2
 * Jacobian of the planar arm, Kp the diagonal joint position gains. Fig. 11 of
 * the paper plots sigma_min and sigma_max of J Kp^-1 J^T along the path.
 *
 * The per-configuration sigma_min functions, arm_eq39_sigma_min_um_per_n() and
 * arm_sigma_min_jkj(), are declared in arm.h and implemented in arm_bound.c
 * (one computation of J Kp^-1 J^T and its eigenvalues for both sigma values).
 *
 * Formats: everything q16 (Q15.16); the sigma values in MICRO-metres per newton
 * (4e-4 m/N = 400.0), because in m/N they are only 6..200 LSB. Compare an H0
 * in the same um/N format.
 */
#ifndef HC_ARM_BOUND_H
#define HC_ARM_BOUND_H

#include "arm/arm.h"
#include "arm/traj.h"

/* sigma_max(J Kp^-1 J^T) in micrometres per newton, q16 (same format, same
 * int64 Q30 formation as arm_eq39_sigma_min_um_per_n(); range up to
 * 0.0327 m/N, FIX_ESAT counted above).
 *
 * Scaling and overflow. A = J Kp^-1 J^T is formed exactly as for sigma_min
 * (int64 Q30 m/N, entries |A_ij| < 2^30 required), lambda_max =
 * (a + c + D) / 2 rounded, D = floor(sqrt((a - c)^2 + 4 b^2)) (< 2^31.2, so
 * lambda_max < 2^31.1 and lambda_max * 10^6 < 2^51: no overflow), then
 * Q30 m/N -> Q16 um/N as x * 10^6 / 2^14 rounded. No cancellation: sigma_max
 * is well conditioned everywhere, also at singular J. Error vs binary64 on the
 * same q16 angles: from the q16 Jacobian (<= 2 LSB per entry), relative
 * <= 2e-4 for the default arm and gains (tested over theta3 in [-pi, pi],
 * singular configurations included; 6.2e-5 measured).
 * Errors: FIX_EDOMAIN (out unaltered) if a Kp entry is <= 0, a Jacobian entry
 * is >= 256 m/rad or an entry of A is >= 1 m/N; FIX_ESAT (counted in *sat,
 * out = Q16_MAX) if sigma_max > 32767.99998 um/N. */
fix_err_t arm_eq39_sigma_max_um_per_n(const arm_params_t *p, const arm_gains_t *g, const q16_t theta[ARM_DOF],
                                      q16_t *out, fix_sat_t *sat);

typedef struct {
    q16_t t;              /* s: time along the path */
    q16_t xy[2];          /* m: commanded end point */
    q16_t theta[ARM_DOF]; /* rad: its inverse kinematics */
    q16_t sigma_min_um;   /* um/N: sigma_min(J Kp^-1 J^T) there */
    q16_t sigma_max_um;   /* um/N */
} arm_bound_sample_t;

typedef struct {
    q16_t inf_sigma_min_um;  /* um/N: infimum over the samples = the eq. (39) bound */
    q16_t sup_sigma_max_um;  /* um/N */
    q16_t t_inf;             /* s: where the infimum is (first sample attaining it) */
    int   n;                 /* samples evaluated */
} arm_bound_path_t;

/* The eq. (39) bound along a Cartesian path: `path` is a traj_t whose waypoint
 * "theta" fields hold end-point x, y in metres (minimum-jerk segments,
 * traj_eval gives the position); it is sampled at n >= 2 instants uniformly
 * over [0, path->total] (both ends included), each point mapped to joint space
 * by arm_ik with elbow_sign, and sigma_min / sigma_max evaluated there. out
 * (length n) may be NULL. FIX_EDOMAIN (res unaltered, out undefined) if n < 2,
 * a point is out of reach, or the sigma functions refuse.
 *
 * Sample instants: on traj's microsecond grid, t_i = round(i T / (n - 1)) us
 * with T = round(10^6 path->total) us the end of the last segment, so the
 * first sample is the first waypoint and the last one is exactly the last
 * waypoint (arm_bound_sample_us() gives t_i). out[i].t is t_i in q16 seconds
 * (rounded).
 *
 * Scaling and overflow. i T is formed as i (T div (n-1)) + round(i (T mod (n-1)) / (n-1))
 * (every product < 2^62 for any int n and any q16 total), so t_i is the
 * exactly rounded value and never overflows; t_i 2^16 < 2^52. Positions come
 * from traj_eval (<= 1 LSB), angles from arm_ik (exact reach test on the q16
 * point), both sigma values from one J Kp^-1 J^T per sample (bit-identical to
 * arm_eq39_sigma_min_um_per_n / arm_eq39_sigma_max_um_per_n at the same
 * angles). The infimum is taken with '<' in sample order (the first sample
 * attaining it gives t_inf), the supremum likewise.
 * Other results: FIX_ESAT if a sigma value exceeded the um/N range at some
 * sample (that value is Q16_MAX, counted in *sat; res and out are written);
 * FIX_EDOMAIN also if p, g, path or res is NULL, path->n is outside
 * 1..TRAJ_MAX_WAYPOINTS or path->total < 0. A path with one waypoint
 * (total 0) gives n samples of the same point at t = 0. */
fix_err_t arm_bound_along_path(const arm_params_t *p, const arm_gains_t *g, const traj_t *path, int elbow_sign,
                               int n, arm_bound_sample_t *out, arm_bound_path_t *res, fix_sat_t *sat);

/* Instant of sample i of n (microseconds since the start of the path) that
 * arm_bound_along_path() evaluates: a caller that got FIX_EDOMAIN can
 * re-evaluate the samples (traj_eval, arm_ik) to find the refused one.
 * -1 if path is NULL, path->total < 0, n < 2 or i is outside [0, n - 1]. */
int64_t arm_bound_sample_us(const traj_t *path, int n, int i);

#endif
