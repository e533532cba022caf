/*
 * sim_wrist_run.h - the passive wrist in the simulator process: the platform on the arm's end
 * point, WRIST_CONFIG in, WRIST_STATE out, and the identification run (docs/wrist.md).
 *
 * Only with --wrist passive; --wrist rigid (the default) builds nothing and the sim is the same,
 * bit for bit, as without this module.
 * Mounting: the wrist's base is the sensor's tool body (sim_arm: the F/T sensor sits between
 * link 2 and it), its axis vertical: the platform origin {p} SIM_WRIST_MOUNT_Z above the end
 * point, wrist axes = the tool body's axes (world axes rotated by theta1 + theta3 about z).
 * With a wall, the wall's contact sphere moves from the tool body to the platform (the tool
 * on the platform touches the wall), same radius and x: the contact geometry is unchanged.
 * Damper values: until the first WRIST_CONFIG arrives the network is SIM_WRIST_RUN_LOCKED
 * (every own element 1e-4 m/(N s), no coupling: 1e4 N s/m per leg, practically locked);
 * each WRIST_CONFIG with a new seq replaces it (invalid values are refused and counted).
 * WRIST_STATE: every SIM_WRIST_RUN_PUB_EVERY control periods and once at the end.
 * Identification (--wrist-identify 1): from the first period at or after
 * SIM_WRIST_RUN_SETTLE_S of sim time with a config in force, six segments of
 * SIM_WRIST_RUN_SEG_S, one per task axis k: the platform is put back to nominal (relative to
 * the base, which the arm holds still), a constant push of magnitude m_k along task axis k
 * (force through, or torque about, the task-frame origin at --wrist-center, wrist axes) acts
 * for the segment, and the platform twist relative to the base at the task-frame origin is
 * averaged over the segment's last SIM_WRIST_RUN_AVG_S: column k of A_t measured = that twist
 * / m_k. m_k is chosen so the platform moves slowly (1 mm/s, 0.01 rad/s at the realised A_t's
 * diagonal), so the Jacobian stays the nominal one to ~1e-3.
 */
#ifndef HC_SIM_WRIST_RUN_H
#define HC_SIM_WRIST_RUN_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "hal/hal_sign.h"
#include "sim_arm.h"
#include "sim_args.h"
#include "sim_wrist.h"

#define SIM_WRIST_MOUNT_Z 0.06        /* m: {p} above the end point */
/* WRIST_CONFIG's liblcm queue (default 30, the rest dropped uncounted): forgeries are counted */
#define SIM_SIGN_QUEUE_CAPACITY 20000
#define SIM_WRIST_RUN_LOCKED 1e-4     /* m/(N s): own elements before any WRIST_CONFIG */
#define SIM_WRIST_RUN_PUB_EVERY 10    /* control periods between WRIST_STATE messages */
#define SIM_WRIST_RUN_SETTLE_S 0.2    /* s: identification starts no earlier */
#define SIM_WRIST_RUN_SEG_S 0.08      /* s: one push */
#define SIM_WRIST_RUN_AVG_S 0.02      /* s: averaged at its end */
#define SIM_WRIST_RUN_V_LIN 1e-3      /* m/s: target platform speed of a force push */
#define SIM_WRIST_RUN_V_ANG 1e-2      /* rad/s: of a torque push */

typedef struct {
    sim_wrist_t w;
    sim_arm_t *arm;
    lcm_t *lcm;
    lcm_subscription_t *sub;
    double center[3];            /* m: task frame of the identification (wrist axes) */
    int identify;                /* --wrist-identify */
    int64_t config_seq;          /* seq of the WRIST_CONFIG in force, 0 none */
    int64_t configs_in, configs_rejected;
    hal_sign_rx_t rx;            /* WRIST_CONFIG's signature (docs/signing.md), checked first */
    int64_t seq, published;      /* WRIST_STATE */
    int8_t id_state;             /* hc_wrist_state_t IDENTIFY_* */
    int seg;                     /* current push 0..5 */
    double seg_t0;               /* s: its start (sim time) */
    double push[6];              /* N, N m: magnitudes */
    double acc[6];               /* twist sum over the averaging window (task frame) */
    int acc_n;
    double at_meas[36];
    int wall_moved;
} sim_wrist_run_t;

/* Build the platform on arm's tool body, subscribe WRIST_CONFIG (verified with key, not owned),
 * install the pre-step hook, move the wall contact to the platform (if arm has a wall).
 * Returns 0 or -1 (message on stderr; nothing left installed). */
int sim_wrist_run_init(sim_wrist_run_t *r, sim_arm_t *arm, lcm_t *lcm, const sim_args_t *a,
                       const hal_sign_key_t *key);
void sim_wrist_run_destroy(sim_wrist_run_t *r);

/* After each control period (sim time t, utime, periods completed n): identification steps and
 * WRIST_STATE when due. Returns 0, or -1 if the platform state is not finite (blow-up). */
int sim_wrist_run_period(sim_wrist_run_t *r, double t, int64_t utime, int64_t n);
/* The final WRIST_STATE. */
void sim_wrist_run_final(sim_wrist_run_t *r, int64_t utime);
/* SIM_CONTROL RESET: platform back to nominal, identification restarts. */
void sim_wrist_run_reset(sim_wrist_run_t *r);

#endif
