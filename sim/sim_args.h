/*
 * sim_args.h - command line of build/bin/sim (docs/interfaces.md, "Process command lines").
 *
 * Every flag takes a value, as "--flag value" or "--flag=value". Unknown flags, missing or bad
 * values and positional arguments are refused with a message that names the flag, the value
 * and what is allowed (the caller prints it and exits 2, before anything is published).
 */
#ifndef HC_SIM_ARGS_H
#define HC_SIM_ARGS_H

#include <stddef.h>
#include <stdint.h>

#define SIM_ARGS_URL_MAX 256

typedef enum { SIM_CLOCK_REALTIME = 0, SIM_CLOCK_LOCKSTEP = 1 } sim_clock_t;

typedef struct {
    char lcm_url[SIM_ARGS_URL_MAX]; /* LCM provider URL */
    sim_clock_t clock;
    double duration;          /* s of simulated time, then DONE */
    int32_t physics_hz;       /* Hz: ODE step rate, a multiple of control_hz */
    int32_t control_hz;       /* Hz: ARM_STATE rate */
    double theta0[2];         /* rad: initial theta1, theta3 */
    double torque_noise;      /* N m: std dev of Gaussian joint torque disturbance, per period */
    double wrench_noise;      /* N and N m: std dev of Gaussian noise on each wrench component */
    double fault_silence_at;  /* s: stop publishing ARM_STATE from this sim time on; < 0 off */
    double fault_nan_at;      /* s: publish NaN in theta[0] from this sim time on; < 0 off */
    uint64_t seed;            /* noise generator seed */
    double max_energy;        /* J: kinetic energy above this is a blow-up */
    double joint_damping[2];  /* N m s/rad: viscous joint friction */
    double tau_max[2];        /* N m: motor torque limits (amplifier current limits) */
    double resend_ms;         /* ms: lockstep re-publishes the state after this wait */
    double give_up_s;         /* s: lockstep gives up (ERROR) after this long without answer */
} sim_args_t;

void sim_args_default(sim_args_t *a);

/* Parse argv[1..argc-1] over the defaults. Returns 0 on success, 1 if --help/-h was given
 * (usage text in err), -1 on error with the message in err (always NUL-terminated). */
int sim_args_parse(int argc, char *const argv[], sim_args_t *a, char *err, size_t errlen);

/* Usage text (static storage). */
const char *sim_args_usage(void);

#endif
