/*
 * hal_wrist.h - the passive wrist's side of the firmware process: at start-up the requested
 * task-space accommodation (--wrist-task, --wrist-center) goes through the core's synthesis
 * (firmware/wrist: eq. (17), the dominance test, eqs. (2)-(3)); a dominant design becomes a
 * WRIST_CONFIG message, published once just before the first ARM_COMMAND that answers a state
 * (a lockstep wait tick's mode-change command, state_seq -1, which the sim does not step on,
 * may precede it) and then with every
 * CONTROLLER_STATUS (the same seq: the sim acknowledges it in WRIST_STATE.config_seq). The
 * first copy travels on the same socket ahead of the command the sim steps on, so in lockstep
 * the dampers are set before the first physics step in every run (bit-reproducible runs); the
 * status copies (only after that first one, so none can overtake it) are for receivers that
 * join late. A refused one is reported on stderr with the
 * failing row and its deficit, and nothing is ever published.
 */
#ifndef HC_HAL_WRIST_H
#define HC_HAL_WRIST_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "hal/hal_args.h"
#include "hal/hal_sign.h"
#include "hc_wrist_config_t.h"
#include "wrist/wrist.h"

#define HAL_CH_WRIST_CONFIG "WRIST_CONFIG"

typedef struct {
    int active;                /* 1: a synthesizable design, published */
    wrist_design_t design;
    hc_wrist_config_t msg;
    int64_t published;
    hal_sign_tx_t tx;          /* WRIST_CONFIG is signed (docs/signing.md) */
} hal_wrist_t;

/* 0: no --wrist-task, or a dominant design (printed on stderr); 1: refused (reason printed,
 * active = 0); 2: a value outside the q16 range (printed). */
int hal_wrist_setup(hal_wrist_t *w, const hal_args_t *a);
/* Signs WRIST_CONFIG with key k (not owned; outlives w). */
void hal_wrist_set_key(hal_wrist_t *w, const hal_sign_key_t *k);
/* Publish WRIST_CONFIG, signed, if active and nothing was published yet: call it just before
 * publishing ARM_COMMAND. */
void hal_wrist_publish_first(hal_wrist_t *w, lcm_t *lcm, int64_t utime);
/* Publish it again (with CONTROLLER_STATUS), if active and the first copy went out. */
void hal_wrist_publish_repeat(hal_wrist_t *w, lcm_t *lcm, int64_t utime);

#endif
