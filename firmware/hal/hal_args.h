/*
 * hal_args.h - strict command-line parsing for build/bin/firmware
 * (docs/interfaces.md, "Process command lines"). Values stay in double here;
 * hal_config.c converts them to the core's q16 through q16_from_f64_bits().
 */
#ifndef HC_HAL_ARGS_H
#define HC_HAL_ARGS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "arm/traj.h"

#define HAL_URL_MAX 256
#define HAL_MAX_GOALS 4
#define HAL_MAX_BOXES 16
#define HAL_DEFAULT_URL "udpm://239.255.76.67:7667?ttl=0"
#define HAL_BUS_KEY_MAX 512           /* bytes of a --bus-key path, NUL included */
#define HAL_PATH_MAX HAL_BUS_KEY_MAX  /* bytes of any path option (--m3-image, --m3-counts) */

typedef struct {
    char    lcm_url[HAL_URL_MAX];
    int     lockstep;                 /* 0 realtime, 1 lockstep */
    int32_t rate_hz;                  /* Hz, divides 1000000 */
    int32_t status_hz;                /* Hz */
    int32_t state_timeout_ms;         /* ms */
    int32_t recover_states;           /* states: loop_config_t.recover_states (0 = latch) */
    int     have_kp, have_kv, have_tau_max, have_track_err_max;
    double  kp[2];                    /* N*m/rad */
    double  kv[2];                    /* N*m*s/rad */
    double  tau_max[2];               /* N*m */
    double  track_err_max;            /* rad */
    int     n_wp;                     /* 1..TRAJ_MAX_WAYPOINTS */
    double  wp[TRAJ_MAX_WAYPOINTS][3];/* q1 (rad), q3 (rad), T (s) */
    /* Cartesian path mode (--path instead of --waypoints) and the compensator */
    int     n_path;                   /* 0 = joint mode, else 1..TRAJ_MAX_WAYPOINTS */
    double  path[TRAJ_MAX_WAYPOINTS][3]; /* x (m), y (m), T (s) */
    int32_t elbow;                    /* IK branch +1 / -1 (default +1) */
    double  wall_normal[2];           /* unit, from the wall towards the arm (default -1,0) */
    double  h0;                       /* m/N: H0 (default 0) */
    double  h_time_constant;          /* s: T (default 0.05) */
    double  contact_force[2];         /* N: on, off thresholds (default 2, 0.5) */
    /* Field mode (harmonic velocity control): --goal or --goal-ws instead of --waypoints */
    int     field_mode;               /* 1 when --goal or --goal-ws is given */
    int     goal_ws;                  /* 1: --goal-ws x,y (m); 0: --goal q1,q3;... (rad) */
    int     n_goals;                  /* 1..HAL_MAX_GOALS */
    double  goal[HAL_MAX_GOALS][2];   /* rad or m */
    double  goal_radius;              /* rad (joint goals) or m (--goal-ws); default 0.1 / 0.05 */
    int     have_goal_radius;
    double  field_start[2];           /* rad: start configuration (the Neumann source) */
    int     n_obstacles;
    double  obstacles[HAL_MAX_BOXES][4]; /* m: x0,y0,x1,y1 workspace boxes of the map */
    double  link_radius[2];           /* m: link half thickness used by the map (default 0.03) */
    int32_t field_cells;              /* grid side (default 64) */
    double  field_k;                  /* blend weight of phi_D (default 0.98) */
    int32_t relax_budget;             /* cell visits per tick (default 4096) */
    int32_t relax_cost;               /* M3 instructions of the cost model per tick, 0: no limit
                                       * (default HNAV_TICK_COST_DEFAULT, harmonic_nav.h) */
    double  admittance[3];            /* A11, A12, A22 in rad/(s N m) (default 0.05, 0, 0.05) */
    double  speed;                    /* rad/s (default 0.5) */
    int32_t field_hz;                 /* HARMONIC_FIELD rate, Hz (default 2) */
    int     contact_sensing_ideal;    /* --contact-sensing ideal (1) or observer (0, the default) */
    int32_t observer_gain;            /* 1/s: --observer-gain (default LOOP_OBSERVER_GAIN_DEFAULT) */
    int     reflex_on;                /* --reflex on|off (default 1: on) */
    double  reflex_gain;              /* --reflex-gain K_R (default 0) */
    double  reflex_stop_ms;           /* --reflex-stop-ms T_R, ms (default 3, or two periods if longer) */
    int     have_reflex_stop;         /* 1 if --reflex-stop-ms was given */
    double  following_force;          /* --following-force F_d, N m (default 8; 0: none) */
    /* the passive wrist (hal_wrist.h) */
    int     have_wrist;               /* --wrist-task given */
    double  wrist_task[6];            /* diagonal of A_t: m/(N s) x3, rad/(N m s) x3 */
    double  wrist_center[3];          /* m: task-frame origin, platform frame (default 0,0,0.001) */
    /* signed messages (hal_sign.h): the key file; empty = $HC_BUS_KEY or the default path */
    char    bus_key[HAL_BUS_KEY_MAX];
    /* processor in the loop (hal_pil.h, docs/m3_target.md): the loop runs on the Cortex-M3
     * board in QEMU, this process is the bridge between its serial link and LCM */
    int     target_m3;                /* --target m3 (default host) */
    char    m3_image[HAL_PATH_MAX];  /* --m3-image: the board's ELF (default build/m3img/pil_main.elf) */
    char    m3_counts[HAL_PATH_MAX]; /* --m3-counts: the plugin's per-tick instruction counts
                                           file ("" = none, no plugin) */
} hal_args_t;

typedef enum { HAL_ARGS_OK = 0, HAL_ARGS_HELP = 1, HAL_ARGS_BAD = 2 } hal_args_rc_t;

/* Parses argv into *a (defaults first). On HAL_ARGS_BAD err holds one line
 * naming the flag, the value and what is allowed. */
hal_args_rc_t hal_args_parse(int argc, char **argv, hal_args_t *a, char *err, size_t errlen);
void hal_args_usage(FILE *f);

#endif
