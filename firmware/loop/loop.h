/*
 * loop.h - one controller tick, as a pure function of its inputs: mode machine,
 * state watchdog, input validation, the control law, output cleaning.
 * The HAL (firmware/hal/) owns the clock and the bus and calls loop_step() once
 * per tick; nothing here touches the OS. Modes and stop reasons use the same
 * numbers as controller_status_t on the wire.
 */
#ifndef HC_LOOP_H
#define HC_LOOP_H

#include "admittance/accommodation.h"
#include "admittance/compliance.h"
#include "arm/arm.h"
#include "arm/arm_bound.h"
#include "arm/arm_observer.h"
#include "arm/traj.h"
#include "harmonic/harmonic_nav.h"

typedef enum {
    LOOP_MODE_IDLE = 0, LOOP_MODE_TRACKING = 1, LOOP_MODE_CONTACT = 2,
    LOOP_MODE_AT_GOAL = 3, LOOP_MODE_NO_PATH = 4, LOOP_MODE_SAFE_STOP = 5
} loop_mode_t;

typedef enum {
    LOOP_STOP_NONE = 0, LOOP_STOP_STATE_TIMEOUT = 1, LOOP_STOP_STATE_INVALID = 2,
    LOOP_STOP_TRACKING_ERROR = 3, LOOP_STOP_SATURATION = 4, LOOP_STOP_OPERATOR = 5
} loop_stop_t;

typedef struct {
    int32_t period_us;              /* control period, microseconds (default 1000) */
    int32_t state_timeout_us;       /* no valid state for longer -> SAFE_STOP */
    q16_t   theta_min[ARM_DOF];     /* rad: accepted state range (joint limits + margin) */
    q16_t   theta_max[ARM_DOF];
    q16_t   theta_dot_max;          /* rad/s: |theta_dot| above this is invalid */
    q16_t   track_err_max;          /* rad: |theta_d - theta| above this -> SAFE_STOP */
    q16_t   goal_tol;               /* rad: |theta_d - theta| at most this (both joints), trajectory
                                       finished ... */
    q16_t   goal_rate_tol;          /* rad/s: ... and |theta_dot| at most this -> AT_GOAL */
    arm_params_t arm;
    arm_gains_t  gains;
    /* Cartesian path mode (the wall experiments of Kazerooni et al. 1990, Fig. 10):
     * the reference is the end-point path r(t) through the compliance compensator,
     * e = r - H(f), mapped to joint space by admittance/cart_ref. */
    int      path_mode;             /* 1: path mode; 0: the joint trajectory of loop_init */
    traj_t   path;                  /* path mode: waypoints' theta[0..1] hold end point x, y (m) */
    int      elbow;                 /* path mode: IK branch, +1 (theta3 > 0) or -1 */
    comp_config_t comp;             /* the compensator (also active for H0 = 0: contact flag) */
    /* Field mode (harmonic velocity control, Connolly & Grupen 1992 sections 5-8; the rules
     * are listed in loop_field.c): the reference integrates V = V0 + A F, V0 the streamline
     * velocity of the harmonic field or, on contact, the equipotential velocity of eq. 1. */
    int      field_mode;            /* 1: field mode (traj not used, may be NULL) */
    harmonic_t *field;              /* field mode: the field's storage (the caller's, static) */
    hnav_config_t nav;              /* the field: grid, known obstacles, goals, k, budgets, speed */
    q16_t    field_start[ARM_DOF];  /* rad: start configuration (the Neumann source) */
    acc_matrix_t accommodation;     /* A, rad/(s N m): symmetric positive semidefinite */
    int      contact_sensing;       /* where F comes from (docs/contact_sensing.md; default
                                       OBSERVER):
                                       LOOP_SENSING_OBSERVER: the momentum observer's residual
                                       on the measured motor torques (arm_observer.h);
                                       LOOP_SENSING_IDEAL: ARM_STATE.tau_ext, the sim's exact
                                       external torques (no real arm has that sensor) */
    int32_t  observer_gain;         /* 1/s: K_O of the observer, K_O period <= 1 */
    int32_t  current_lag_us;        /* us: the drives' current-loop time constant as specified
                                       (the observer's torque mean, arm_observer.h); 0 = none */
    int32_t  tau_filter_us;         /* us: time constant of the external-torque low-pass */
    int      reflex_on;             /* 1: the collision reflex on a contact's first tick
                                       (loop_reflex.c), 0: off; on by default */
    q16_t    reflex_gain;           /* K_R: tau = M^ theta_ddot_s + K_R tau^ during the reflex */
    q16_t    following_force;       /* N m: F_d, the norm of the contact torque the following
                                       holds (loop_field.c step 6); 0 = none (A F alone) */
    int32_t  reflex_stop_us;        /* us: T_R, the reflex's stop theta_ddot_s = -theta_dot / T_R;
                                       at least 2 periods (loop_reflex.c) */
    int32_t  reflex_min_us;         /* us: the reflex lasts at least this long ... */
    int32_t  reflex_max_us;         /* us: ... and at most this long */

    q16_t    contact_on;            /* N m: contact begins when |F| exceeds this ... */
    q16_t    contact_off;           /* N m: ... and ends when |F| stays below this ... */
    int32_t  release_us;            /* us: ... for this long (equipotential following kept) */
    int32_t  learn_us;              /* us: contact this long in one cell -> learn a cell */
    q16_t    leash;                 /* rad: |theta_d - theta| is kept within this per joint */
    q16_t    accel_max;             /* rad/s^2: rate limit of the commanded velocity */
    int32_t  stuck_us;              /* us: equipotential following that moves the arm less than
                                       stuck_dist in this long turns to the other side */
    q16_t    stuck_dist;            /* rad */
    /* Transport faults (docs/faults.md). */
    int32_t  recover_states;        /* states: this many consecutive fresh, valid, in-sequence
                                       states end a SAFE_STOP caused by the transport
                                       (STATE_TIMEOUT, STATE_INVALID); 0 = such stops latch.
                                       Joint and field modes only (path mode latches). */
    int32_t  frozen_states;         /* states: this many consecutive states with theta unchanged
                                       bit for bit while some |theta_dot| >= frozen_rate ->
                                       STATE_INVALID (a frozen sensor); 0 = off */
    q16_t    frozen_rate;           /* rad/s */
} loop_config_t;

#define LOOP_SENSING_OBSERVER 0
#define LOOP_SENSING_IDEAL 1
#define LOOP_OBSERVER_GAIN_DEFAULT 500   /* 1/s: a 2 ms time constant (docs/contact_sensing.md);
                                          * the firmware lowers it to --rate-hz below 500 Hz */
#define LOOP_CURRENT_LAG_US 300          /* us: the drives' current loop, ~530 Hz (docs/arm.md) */
/* Field mode keeps its reference this far inside [theta_min, theta_max] (rad, Q16): room for
 * the tracking error before the state range refuses the arm (loop_field.c step 8). */
#define LOOP_REF_MARGIN Q16_RATIO(1, 10)
/* In contact the torque adds a damping along the contact's normal, -(m_n / T)(n . theta_dot) n
 * (acc_normal_damping; loop_field.c step 9): the arm on a 5e4 N/m face rings at ~15 Hz,
 * lightly damped by Kv, and the link separates from the face again and again while it follows.
 * T = 20 ms (us): measured over 3 placements x 10 seeds (docs/contact_sensing.md section 3b). */
#define LOOP_FOLLOW_DAMPING_US 20000
/* The observer's residual holds the joints' friction, which the model lacks: a dead band of
 * c_i + b_i |theta_dot_i| per joint is taken off it (loop_field.c step 2; docs/contact_sensing.md):
 * bounds above the identified plant's friction (0.5, 0.2 N m; 0.3, 0.1 N m s/rad) that also
 * cover the inertia error times the field mode's accelerations and the sensors' offsets. */
#define LOOP_FRICTION_C1 Q16_RATIO(6, 10)    /* N m */
#define LOOP_FRICTION_C3 Q16_RATIO(25, 100)  /* N m */
#define LOOP_FRICTION_B1 Q16_INT(1)          /* N m s/rad */
#define LOOP_FRICTION_B3 Q16_RATIO(3, 10)    /* N m s/rad */

/* Samples of the planned path for the eq. (39) infimum at loop_init. */
#define LOOP_BOUND_SAMPLES 201

/* The plant state as the HAL hands it over, already converted from the wire.
 * conv_err != FIX_OK means the HAL's q16_from_f64_bits() refused a field
 * (NaN, Inf, out of range): the loop rejects the state with that reason. */
typedef struct {
    int      present;               /* 1 if a new state message arrived for this tick */
    int64_t  seq;                   /* its sequence number */
    int64_t  utime;                 /* its time stamp, microseconds */
    fix_err_t conv_err;             /* wire conversion result */
    int      conv_field;            /* with conv_err: which field failed, 1..12 =
                                       theta[0..1], theta_dot[0..1], wrench[0..5],
                                       11..12 = tau_ext[0..1], 13..14 = tau_motor[0..1];
                                       0 = not said */
    int      wait_tick;             /* lockstep only: 1 = watchdog tick while the HAL waits for the
                                       plant (present must be 0): the watchdog runs and controller
                                       time advances, the trajectory clock does not, the previous
                                       torque is repeated unless the loop stops */
    q16_t    theta[ARM_DOF];        /* rad */
    q16_t    theta_dot[ARM_DOF];    /* rad/s */
    q16_t    wrench[6];             /* N, N*m: by the environment on the arm, world frame */
    q16_t    tau_ext[ARM_DOF];      /* N*m: sensed external joint torques (ideal sensing) */
    q16_t    tau_motor[ARM_DOF];    /* N*m: motor torques from the drives' current sensors */
} loop_input_t;

typedef struct {
    q16_t   tau[ARM_DOF];           /* N*m: always finite, |tau| <= tau_max; 0 when not controlling */
    arm_ref_t ref;                  /* reference of this tick */
    loop_mode_t mode;
    loop_stop_t stop_reason;
    int     brake;                  /* 1 in SAFE_STOP: the drive is asked to brake dynamically
                                       (ARM_COMMAND.brake); needs no state, so it holds when the
                                       damping brake cannot run (stale or invalid state) */
    const char *stop_detail;        /* "" when running; points into the loop_t (valid while it
                                       lives, fixed after the stop since SAFE_STOP latches) */
} loop_output_t;

#define LOOP_DETAIL_LEN 80

typedef struct {
    loop_config_t cfg;
    traj_t        traj;
    loop_mode_t   mode;
    loop_stop_t   stop_reason;
    const char   *stop_detail;
    int64_t  tick;                  /* ticks executed */
    int64_t  t_us;                  /* controller time, microseconds (tick * period) */
    int64_t  last_state_t_us;       /* controller time of the last valid state */
    int64_t  last_seq;              /* last accepted state seq, -1 before the first */
    int      have_state;
    q16_t    theta[ARM_DOF], theta_dot[ARM_DOF];  /* last valid state */
    q16_t    track_err[ARM_DOF];    /* rad: theta_d - theta at the last tick */
    int32_t  safe_stops;
    int64_t  states_received, states_rejected;
    uint32_t torque_clamps;
    fix_sat_t sat;
    arm_model_t arm_model;          /* cfg.arm's configuration-only M and C terms (loop_init) */
    /* added by loop.c */
    int64_t  traj_t_us;             /* us: trajectory clock, time since TRACKING began (not
                                       advanced by wait ticks) */
    int64_t  wait_ticks;            /* wait ticks executed (included in tick) */
    int      last_input_bad;        /* 1 if the newest state message was rejected as invalid */
    arm_ref_t ref;                  /* reference of the last tick */
    q16_t    tau[ARM_DOF];          /* N*m: torque of the last tick */
    char     detail[LOOP_DETAIL_LEN]; /* stop detail text, NUL-terminated */
    /* compliance and eq. (39) */
    comp_t   comp;
    q16_t    wrench[2];             /* N: x, y force of the last valid state */
    q16_t    x_path[2];             /* m: r of the last tick (path mode), else FK(theta_d) */
    q16_t    x_cmd[2];              /* m: e = r - H(f) of the last tick, else FK(theta_d) */
    arm_bound_path_t bound;         /* path mode: eq. (39) along the planned path (at init) */
    int      h0_ok;                 /* path mode: H0 < bound.inf_sigma_min_um */
    q16_t    sigma_now_um;          /* um/N: sigma_min(J Kp^-1 J^T) at the measured theta, last tick */
    q16_t    sigma_inf_um;          /* um/N: its infimum over the ticks so far (Q16_MAX before any) */
    /* field mode (loop_field.c) */
    hnav_t   nav;                   /* the field and what was built and learned */
    acc_filter_t tau_filter;        /* external-torque low-pass */
    q16_t    tau_ext[ARM_DOF];      /* N m: external torques of the last valid state (ideal) */
    q16_t    tau_motor[ARM_DOF];    /* N m: measured motor torques of the last valid state */
    arm_observer_t observer;        /* the momentum observer (contact_sensing observer) */
    int64_t  observer_utime;        /* us: utime of the state the observer took last */
    q16_t    tau_hat[ARM_DOF];      /* N m: the external torques of the last tick: the
                                       observer's residual, or tau_ext (ideal); unfiltered */
    q16_t    f_ext[ARM_DOF];        /* N m: F, filtered, last tick */
    int64_t  theta_ref_q32[ARM_DOF];/* rad, Q32: the integrated reference (sub-LSB increments) */
    q16_t    v_cmd[ARM_DOF];        /* rad/s: commanded velocity after the rate limit */
    q16_t    v_psi[ARM_DOF];        /* rad/s: streamline velocity of the last tick */
    q16_t    v_phi[ARM_DOF];        /* rad/s: equipotential velocity (0 out of contact) */
    hq30_t   phi;                   /* Q1.30: potential at the measured configuration */
    harmonic_status_t field_status; /* lookup status at the measured configuration */
    int      contact;               /* 1 while following the equipotential */
    int      eq_side;               /* the side of the last regular projection (+1/-1) */
    int64_t  below_off_us;          /* us: how long |F| has been below contact_off */
    int      reflex;                /* 1 while the collision reflex acts */
    int64_t  reflex_us;             /* us: since it began */
    int64_t  reflex_tau_sum[ARM_DOF]; /* N m, Q16: tau^ summed over the reflex's ticks */
    uint32_t reflexes;              /* reflexes begun (saturating) */
    int64_t  contact_us;            /* us: contact time in the current cell */
    int32_t  contact_cell;          /* cell of the arm while in contact (-1 none) */
    int64_t  learn_f_sum[ARM_DOF];  /* N m, Q16: F summed over the ticks of contact_us */
    uint32_t contacts;              /* contact episodes (saturating) */
    int64_t  equipotential_ticks;   /* ticks following the equipotential */
    int64_t  singular_ticks;        /* of those, singular (the documented rule applied) */
    int64_t  leash_ticks;           /* ticks where the leash held the reference back */
    int      eq_forced;             /* 1: the side was turned by the stuck rule (until contact ends) */
    int64_t  stuck_t_us;            /* us: time since the arm last moved stuck_dist in contact */
    q16_t    stuck_anchor[ARM_DOF]; /* rad: where it was then */
    uint32_t side_flips;            /* stuck rule applications (saturating) */
    int64_t  virtual_blocks;        /* ticks where the look-ahead found v_phi's way blocked */
    int64_t  field_lost_ticks;      /* ticks without a field lookup (arm in an obstacle cell) */
    int64_t  relax_work;            /* cell visits spent in the last tick */
    /* transport faults (loop.c rules 1-3, 9) */
    int64_t  rej_stale;             /* states with seq < last accepted seq (late, replayed) */
    int64_t  rej_duplicate;         /* states with seq == last accepted seq */
    int64_t  rej_time;              /* fresh seq but utime < last accepted utime */
    int64_t  rej_invalid;           /* failed conversion or out of range */
    int64_t  rej_frozen;            /* rejected by the frozen-sensor rule */
    int64_t  last_utime;            /* us: utime of the last accepted state */
    q16_t    frozen_theta[ARM_DOF]; /* rad: theta of the previous in-order state */
    int32_t  frozen_run;            /* consecutive in-order states with that theta while moving */
    int32_t  good_run;              /* in a transport stop: consecutive fresh, valid, in-sequence
                                       states */
    int32_t  recoveries;            /* transport stops ended by rule 9 (saturating) */
    int32_t  stop_latency_ticks;    /* worst over STATE_TIMEOUT stops: ticks from
                                       last valid state + timeout to the stop (rounded up) */
    q16_t    ref_jump_avoided;      /* rad: at the latest recovery, max |old reference - theta|
                                       (the jump a resume without re-initialising would make) */
} loop_t;

/* Validates cfg and traj (FIX_EDOMAIN on nonsense: period <= 0, min >= max, ...;
 * traj is re-checked by traj_init, so a hand-built traj_t gets traj_init's limits),
 * stores them and clears state; mode IDLE until the first valid state.
 * With cfg->path_mode traj is not used (may be NULL); cfg->path is re-checked by
 * traj_init, the compensator by comp_init, and the path must be reachable, away
 * from singular J, inside [theta_min, theta_max] and without a jump of theta1 across
 * +-pi at every one of LOOP_BOUND_SAMPLES samples (its eq. (39) bound is computed
 * here), else FIX_EDOMAIN. */
fix_err_t loop_init(loop_t *l, const loop_config_t *cfg, const traj_t *traj);
void loop_config_default(loop_config_t *cfg);
/* One tick at controller time l->t_us; advances t_us by period_us. The tick
 * rules (stale/duplicate seq, validation, watchdog in ticks, modes, brake) are
 * listed at the top of loop.c. Cannot fail: out is always filled, tau finite
 * and within +-tau_max. */
void loop_step(loop_t *l, const loop_input_t *in, loop_output_t *out);
/* Latching operator stop. */
void loop_request_stop(loop_t *l);
const char *loop_mode_name(loop_mode_t m);
const char *loop_stop_name(loop_stop_t r);

#endif
