/*
 * sim_drive.h - the servo drives of the two joints: their own command watchdog and dynamic
 * braking (issue 9 section 1). Pure logic, no ODE, no I/O; sim_run calls it once per control
 * period and applies the result with sim_arm_set_brake.
 *
 * Rules, per control period (the caller says whether a fresh valid command arrived in it and
 * whether that command asked for the brake, ARM_COMMAND.brake):
 *  1. Watchdog: the timeout_periods-th consecutive period without a fresh valid command, and
 *     every one after it, is braked (cause WATCHDOG); the periods before it hold what the
 *     caller holds (the last torque). timeout_periods = 0 switches the watchdog off (the old
 *     behaviour: the held or zero torque, and the arm coasts). Periods before the first command
 *     count too: a drive that never hears from a controller brakes (at rest: 0 torque).
 *  2. Request: a fresh valid command with brake = 1 brakes from this period on (cause REQUEST);
 *     its torque is ignored.
 *  3. Braking is dynamic braking with shorted motor windings: tau_i = -b_i theta_dot_i, with
 *     b_i = K_i^2 / R_i (back-EMF constant squared over the winding resistance; defaults
 *     SIM_DRIVE_B1, SIM_DRIVE_B3, docs/arm.md section 13). It needs no sensor and no controller.
 *  4. Resume: braking ends in the first period with a fresh valid command without the brake
 *     request. The drive is not the safety latch: the firmware's SAFE_STOP latches and keeps
 *     requesting the brake in every command, so a stopped controller never releases it; a
 *     drive that latched on a command gap would stop an arm whose controller is still tracking
 *     (a gap shorter than the firmware's own state watchdog), and would need an enable input
 *     the bus does not have.
 * Record of the latest braking episode (ground truth, for SIM_STATUS and summary.json): its
 * start time and cause, the joint rates and angles then, the first time after it with every
 * |theta_dot_i| < SIM_DRIVE_REST_RATE (rest), and the angle travelled from its start to rest
 * (or to now while still moving). Rest is judged on the plant's true joint rates after each
 * braked period.
 */
#ifndef HC_SIM_DRIVE_H
#define HC_SIM_DRIVE_H

#include <stdint.h>

#define SIM_DRIVE_TIMEOUT_PERIODS 5   /* default watchdog: 5 control periods (5 ms at 1 kHz) */
#define SIM_DRIVE_TIMEOUT_MAX 1000    /* largest accepted timeout, periods */
#define SIM_DRIVE_B1 50.0             /* N m s/rad, joint 1: K = 10 N m/A, R = 2 ohm */
#define SIM_DRIVE_B3 10.0             /* N m s/rad, joint 3: K = 4 N m/A, R = 1.6 ohm */
#define SIM_DRIVE_REST_RATE 1e-3      /* rad/s: every |theta_dot| below this = at rest */

typedef enum {
    SIM_DRIVE_NONE = 0, SIM_DRIVE_WATCHDOG = 1, SIM_DRIVE_REQUEST = 2
} sim_drive_cause_t;

typedef struct {
    int32_t timeout_periods;   /* periods without a fresh valid command -> brake; 0 = off */
    double b[2];               /* N m s/rad: brake coefficient per joint, > 0 */
} sim_drive_config_t;

typedef struct {
    sim_drive_config_t cfg;
    int32_t missed;            /* consecutive periods without a fresh valid command */
    int braking;               /* 1: braking in the current period */
    sim_drive_cause_t cause;   /* of the latest episode */
    int32_t episodes;          /* braking episodes so far */
    double brake_t;            /* s: sim time the latest episode began, -1 none */
    double rest_t;             /* s: first rest after it, -1 not yet */
    double release_t;          /* s: fresh commands ended it before any rest, -1 not */
    double rate0[2];           /* rad/s: joint rates when it began */
    double theta0[2];          /* rad: joint angles when it began */
    double stop_angle[2];      /* rad: |theta - theta0| at rest, at release, or now while braking */
} sim_drive_t;

/* Defaults: SIM_DRIVE_TIMEOUT_PERIODS, (SIM_DRIVE_B1, SIM_DRIVE_B3). */
void sim_drive_config_default(sim_drive_config_t *c);
/* Stores cfg, no episode yet. Returns 0, or -1 (d untouched) if timeout_periods is outside
 * [0, SIM_DRIVE_TIMEOUT_MAX] or a b is not finite and > 0. */
int sim_drive_init(sim_drive_t *d, const sim_drive_config_t *cfg);
/* The start of a control period at sim time t with the plant's joint angles and rates: fresh =
 * a valid command arrived for this period, brake_req = it asked for the brake. Returns 1 if the
 * drive brakes during this period (rules 1-4). */
int sim_drive_period(sim_drive_t *d, int fresh, int brake_req, double t, const double theta[2],
                     const double rate[2]);
/* The end of the period at sim time t: rest detection and the stopping angle, while the
 * drive brakes (after a release the record stays as it was at the release). */
void sim_drive_observe(sim_drive_t *d, double t, const double theta[2], const double rate[2]);

#endif
