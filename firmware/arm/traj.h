/*
 * traj.h - smooth joint-space reference: minimum-jerk (quintic) segments
 * through a list of waypoints, each reached at zero velocity and acceleration.
 *   s(u) = 10u^3 - 15u^4 + 6u^5, u = t/T in [0,1]
 * Storage is static: up to TRAJ_MAX_WAYPOINTS waypoints in the caller's struct.
 */
#ifndef HC_TRAJ_H
#define HC_TRAJ_H

#include "arm/arm.h"

#define TRAJ_MAX_WAYPOINTS 16

typedef struct {
    q16_t theta[ARM_DOF];  /* rad: waypoint */
    q16_t duration;        /* s: time to move from the previous waypoint to this one (>0; ignored for the first) */
} traj_waypoint_t;

typedef struct {
    traj_waypoint_t wp[TRAJ_MAX_WAYPOINTS];
    int n;                  /* number of waypoints, 1..TRAJ_MAX_WAYPOINTS */
    q16_t total;            /* s: total duration */
    /* Per segment k (from waypoint k - 1 to k, k >= 1), computed once by traj_init instead of
     * in every traj_eval (docs/performance.md): */
    int64_t end_us[TRAJ_MAX_WAYPOINTS];          /* us: end of segment k on the us grid */
    int64_t r1[TRAJ_MAX_WAYPOINTS][ARM_DOF];     /* q16 rad/s: delta / T, rounded */
    int64_t r2[TRAJ_MAX_WAYPOINTS][ARM_DOF];     /* q16 rad/s^2: delta / T^2, rounded */
} traj_t;

/* Copies and validates waypoints: FIX_EDOMAIN if n out of range or a duration <= 0
 * (traj unaltered then). traj_eval takes only a traj_t made by traj_init (its per-segment
 * rates). */
fix_err_t traj_init(traj_t *t, const traj_waypoint_t *wp, int n);
/* Reference at time t_us (microseconds since start); holds the last waypoint after the end.
 * Returns 1 while moving, 0 once finished. */
int traj_eval(const traj_t *t, int64_t t_us, arm_ref_t *ref, fix_sat_t *sat);

#endif
