/*
 * sim_args.h - command line of build/bin/sim (docs/interfaces.md, "Process command lines").
 *
 * Every flag takes a value, as "--flag value" or "--flag=value". Unknown flags, missing or bad
 * values and positional arguments are refused with a message that names the flag, the value
 * and what is allowed (the caller prints it and exits 2, before anything is published).
 *
 * Plant settings (sim_plant.h): --plant identified|exact picks a preset that gives the value
 * of every plant setting (--plant-scale --tool-mass --joint-damping --coulomb-friction
 * --encoder-bits --velocity-lag-ms --current-lag-ms --wrench-bias --wrench-noise --motor-torque-bias --motor-torque-noise) not given
 * explicitly; explicit ones win whatever their order on the line. The result is in a->plant
 * after sim_args_parse. --command-delay and --torque-noise are not part of a preset.
 * Wall settings (sim_wall.h) are accepted without --wall-x (then there is no wall and they
 * are unused), so a caller may always pass them. Obstacle settings (sim_obstacles.h) likewise
 * without any box; --obstacles "" and --hidden-obstacles "" mean no boxes.
 * Cross-checks after all flags: physics rate a multiple of the control rate; realtime refuses
 * --command-delay 0; a --plant-scale whose centre of mass falls outside its link is refused.
 */
#ifndef HC_SIM_ARGS_H
#define HC_SIM_ARGS_H

#include <stddef.h>
#include <stdint.h>

#include "sim_drive.h"
#include "sim_fault.h"
#include "sim_obstacles.h"
#include "sim_plant.h"
#include "sim_wall.h"

#define SIM_ARGS_URL_MAX 256
#define SIM_ARGS_KEY_MAX 512      /* bytes of a --bus-key path, NUL included */

typedef enum { SIM_CLOCK_REALTIME = 0, SIM_CLOCK_LOCKSTEP = 1 } sim_clock_t;

typedef struct {
    char lcm_url[SIM_ARGS_URL_MAX]; /* LCM provider URL */
    sim_clock_t clock;
    double duration;          /* s of simulated time, then DONE */
    int32_t physics_hz;       /* Hz: ODE step rate, a multiple of control_hz */
    int32_t control_hz;       /* Hz: ARM_STATE rate */
    double theta0[2];         /* rad: initial theta1, theta3 */
    double torque_noise;      /* N m: std dev of Gaussian joint torque disturbance, per period */
    double fault_silence_at;  /* s: stop publishing ARM_STATE from this sim time on; < 0 off */
    double fault_nan_at;      /* s: publish NaN in theta[0] from this sim time on; < 0 off */
    double fault_drop_state_at; /* s: from this sim time on ARM_STATE is dropped on its way to
                                 * the firmware while the physics keeps stepping (lockstep: the
                                 * sim stops waiting for answers); < 0 off */
    sim_fault_plan_t faults;  /* --faults: fault windows on ARM_STATE / ARM_COMMAND (sim_fault.h) */
    int32_t drive_timeout_periods; /* --drive-timeout-periods: drive watchdog (sim_drive.h), 0 off */
    double drive_brake[2];    /* N m s/rad: --drive-brake, dynamic-brake coefficients */
    uint64_t seed;            /* noise generator seed */
    double max_energy;        /* J: kinetic energy above this is a blow-up */
    double tau_max[2];        /* N m: motor torque limits (amplifier current limits) */
    double resend_ms;         /* ms: lockstep re-publishes the state after this wait */
    double give_up_s;         /* s: lockstep gives up (ERROR) after this long without answer */
    sim_plant_preset_t plant_preset; /* --plant */
    sim_plant_t plant;        /* resolved plant: preset + explicit settings (incl. joint
                               * damping, wrench noise) */
    uint32_t plant_set;       /* SIM_ARGS_SET_* bits: plant settings given explicitly */
    int32_t command_delay;    /* control periods between a state and its torque, [0, 10] */
    int wall_enabled;         /* --wall-x given */
    sim_wall_config_t wall;   /* x, stiffness, damping, friction, max penetration */
    sim_obstacles_config_t obstacles; /* --obstacles, --hidden-obstacles, --link-radius,
                               * --obstacle-stiffness/-damping/-friction/-max-penetration */
    double tau_ext_noise;     /* N m: std dev of the noise on ARM_STATE.tau_ext */
    /* --- the passive wrist (sim_wrist_run.h); wrist_passive 0 = rigid: today's plant --- */
    int wrist_passive;        /* --wrist rigid|passive */
    double wrist_center[3];   /* m: --wrist-center, task frame of the identification */
    int wrist_identify;       /* --wrist-identify 0|1: push and measure A_t */
    double wrist_spring;      /* N/m: --wrist-spring, centring spring per leg, [0, 1e5] */
    /* --- signed messages (firmware/hal/hal_sign.h): the key file; "" = $HC_BUS_KEY or the
     * default path (docs/signing.md) --- */
    char bus_key[SIM_ARGS_KEY_MAX];
} sim_args_t;

/* Bits of sim_args_t.plant_set. */
#define SIM_ARGS_SET_SCALE (1u << 0)
#define SIM_ARGS_SET_TOOL_MASS (1u << 1)
#define SIM_ARGS_SET_DAMPING (1u << 2)
#define SIM_ARGS_SET_COULOMB (1u << 3)
#define SIM_ARGS_SET_BITS (1u << 4)
#define SIM_ARGS_SET_VEL_LAG (1u << 5)
#define SIM_ARGS_SET_CUR_LAG (1u << 6)
#define SIM_ARGS_SET_BIAS (1u << 7)
#define SIM_ARGS_SET_NOISE (1u << 8)
#define SIM_ARGS_SET_MOTOR_BIAS (1u << 9)
#define SIM_ARGS_SET_MOTOR_NOISE (1u << 10)

/* Defaults of docs/interfaces.md: the identified plant, command delay 1, no wall, no
 * obstacles, tau_ext noise 0.02 N m. */
void sim_args_default(sim_args_t *a);

/* Parse argv[1..argc-1] over the defaults. Returns 0 on success, 1 if --help/-h was given
 * (usage text in err), -1 on error with the message in err (always NUL-terminated). The plant
 * is resolved at the end: every setting whose bit is not in a->plant_set takes the value of
 * the preset a->plant_preset. */
int sim_args_parse(int argc, char *const argv[], sim_args_t *a, char *err, size_t errlen);

/* Usage text (static storage). */
const char *sim_args_usage(void);

#endif
