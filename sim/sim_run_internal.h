/*
 * sim_run_internal.h - what the parts of the simulator process loop share (not a public API;
 * the contract is sim_run.h): the run state, the channel names, the clocks and the functions
 * each part offers the others.
 *   sim_run.c         the run loops (lockstep, realtime), the physics period, set-up
 *   sim_run_bus.c     message handling: ARM_COMMAND / SIM_CONTROL in, ARM_STATE / SIM_STATUS out
 *   sim_run_report.c  the start banner's plant description and the final report line
 */
#ifndef HC_SIM_RUN_INTERNAL_H
#define HC_SIM_RUN_INTERNAL_H

#include "sim_run.h"

#include <stdint.h>
#include <time.h>

#include <lcm/lcm.h>

#include "hc_arm_command_t.h"
#include "hc_arm_state_t.h"
#include "hc_sim_control_t.h"
#include "hc_sim_status_t.h"
#include "sim_arm.h"
#include "sim_cmdq.h"
#include "sim_drive.h"
#include "sim_fault.h"
#include "sim_plant.h"
#include "sim_rng.h"
#include "sim_wire.h"
#include "sim_wrist_run.h"   /* --- wrist (passive only) --- */
#include "hal/hal_sign.h"    /* --- signed messages (docs/signing.md) --- */

#define CH_STATE "ARM_STATE"
#define CH_COMMAND "ARM_COMMAND"
#define CH_STATUS "SIM_STATUS"
#define CH_CONTROL "SIM_CONTROL"

typedef struct {
    const sim_args_t *a;
    volatile sig_atomic_t *stop;
    lcm_t *lcm;
    sim_arm_t arm;
    sim_sensor_t sensor;        /* encoders, rate sensing, force sensor bias/noise */
    sim_cmdq_t cmdq;            /* commands in flight (--command-delay) */
    sim_rng_t rng;
    sim_rng_t rng_tau_motor;    /* tau_motor noise: its own stream (--seed ^ SIM_RUN_TAU_MOTOR_STREAM) */
    sim_rng_t rng_tau_ext;      /* tau_ext noise: its own stream (from --seed), so the other
                                 * noise sequences are those of a run without it */
    int steps_per_period;       /* physics_hz / control_hz */
    int64_t periods_total;      /* control periods in --duration */
    int64_t seq;                /* seq of the next ARM_STATE = control periods completed */
    int64_t last_pub_seq;       /* highest ARM_STATE seq published, -1 none */
    hc_arm_state_t state_msg;   /* state of the current period (re-sent unchanged) */
    /* lockstep inbox */
    int64_t expect_seq;         /* state seq whose answer is awaited, -1 none */
    /* the servo drive (sim_drive.h) */
    sim_drive_t drive;
    int rx_fresh, rx_brake;     /* realtime: a valid command arrived since the period began, and
                                 * the newest one's brake request */
    double last_tau[2];         /* N m: torque applied in the last period (held by the drive
                                 * while ARM_STATE is dropped and nothing is due) */
    int dropping;               /* --fault-drop-state-at reached */
    double drop_done_wall;      /* s, monotonic: dropping run reached its duration, -1 not yet */
    /* realtime held command (the newest one due, taken from cmdq at a period start) */
    int held;
    double held_tau[2];         /* N m */
    double held_wall;           /* s, monotonic: its arrival + (N - 1) periods */
    /* counters */
    int64_t commands_received, commands_rejected, command_timeouts;
    int64_t commands_malformed;      /* ARM_COMMAND payloads that did not decode (also rejected) */
    int64_t controls_malformed;      /* SIM_CONTROL payloads that did not decode (ignored) */
    int64_t n_state, n_status, overruns;
    /* SIM_CONTROL */
    int paused, quit, reset;
    int64_t step_requests;
    /* health */
    double wall_start, next_status;  /* s, monotonic */
    double ke;                       /* J, after the last period */
    int silenced;
    double silence_wall;             /* s, monotonic: when ARM_STATE stopped */
    int8_t status;
    char detail[300];
    /* --- wrist: --wrist passive only (sim_wrist_run.h) --- */
    int has_wrist;
    sim_wrist_run_t wrist;
    /* --- signed messages: SIM_CONTROL's signature, checked before sim_wire (hal_sign.h) --- */
    hal_sign_key_t key;
    hal_sign_rx_t rx_control;
    /* --- fault injection (--faults, sim_fault.h): ARM_STATE out, ARM_COMMAND in --- */
    sim_fault_chan_t fs, fc;
    sim_fault_out_t fs_out, fc_out;  /* scratch: deliveries of one pass */
    int64_t max_pub_seq;        /* highest ARM_STATE seq published (faults may re-send older) */
    hc_arm_state_t await_msg;   /* lockstep: the message whose answer is awaited (re-sent as is) */
    int exchange_done;          /* lockstep: its answer arrived, whatever the faults did to it */
    int period_fresh, period_brake; /* lockstep: a valid command was taken this period, its brake */
    double last_wall;           /* s, monotonic: end of the previous lockstep period */
    int64_t last_cmd_seq;       /* ARM_COMMAND.seq of the last command taken, -1 none */
    int64_t last_cmd_state_seq; /* its state_seq (the newest answered state applied), -1 none */
    int64_t rej_duplicate, rej_stale, rej_invalid;  /* commands refused, by reason */
} run_t;

static inline double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + (int64_t)ts.tv_nsec;
}

static inline int64_t sim_utime(const run_t *r)
{
    return (int64_t)(r->arm.steps * 1000000ULL / (uint64_t)r->a->physics_hz);
}

static inline double sim_time(const run_t *r)
{
    return (double)r->arm.steps / (double)r->a->physics_hz;
}

/* --- sim_run_bus.c --- */

/* lcm subscription handlers of ARM_COMMAND and SIM_CONTROL (user = the run_t) */
void run_on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
void run_on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
void run_publish_status(run_t *r, int is_final);
void run_status_if_due(run_t *r);
void run_prepare_state(run_t *r);
void run_publish_msg(run_t *r, const hc_arm_state_t *m);
int run_publish_faulted(run_t *r, hc_arm_state_t *awaited);
void run_release_commands(run_t *r);

/* --- sim_run_report.c --- */

/* The plant part of the start banner. */
void run_describe_plant(const sim_args_t *a, const sim_arm_params_t *pp, char *buf, size_t n);
/* The final report: the "sim: DONE (...)" line and the signed-message counters, on stdout. */
void run_report_final(const run_t *r);

#endif
