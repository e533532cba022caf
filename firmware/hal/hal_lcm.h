/*
 * hal_lcm.h - the firmware's bus: subscribe ARM_STATE, publish ARM_COMMAND and
 * CONTROLLER_STATUS, count publishes per channel, wait for traffic with a
 * deadline. Also the wire <-> q16 conversion (through the core's bit-pattern
 * functions, so the conversion itself is the tested fixed-point code).
 */
#ifndef HC_HAL_LCM_H
#define HC_HAL_LCM_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "hc_arm_command_t.h"
#include "hc_arm_state_t.h"
#include "hc_controller_status_t.h"
#include "hc_harmonic_field_t.h"
#include "loop/loop.h"

#define HAL_CH_STATE   "ARM_STATE"
#define HAL_CH_COMMAND "ARM_COMMAND"
#define HAL_CH_STATUS  "CONTROLLER_STATUS"
#define HAL_CH_FIELD   "HARMONIC_FIELD"

enum { HAL_PUB_COMMAND = 0, HAL_PUB_STATUS = 1, HAL_PUB_FIELD = 2, HAL_PUB_N = 3 };

typedef struct {
    lcm_t *lcm;
    lcm_subscription_t *sub;     /* ARM_STATE, decoded here (see on_state_raw in hal_lcm.c) */
    hc_arm_state_t state;        /* newest ARM_STATE received */
    int     state_new;           /* messages received since hal_lcm_take_state() */
    int64_t states_in;           /* ARM_STATE messages received */
    int64_t states_superseded;   /* received but replaced by a newer one before a tick took it */
    int64_t states_malformed;    /* ARM_STATE payloads that do not decode as hc.arm_state_t
                                    (wrong fingerprint, truncated): dropped, never reach the loop */
    int64_t published[HAL_PUB_N];
    int64_t publish_errors;
} hal_lcm_t;

/* Connects and subscribes; returns 0, or -1 (message printed) on failure. */
int hal_lcm_open(hal_lcm_t *h, const char *url);
void hal_lcm_close(hal_lcm_t *h);
/* Waits up to timeout_ns for one message and dispatches it.
 * Returns 1 if a message was handled, 0 on timeout, -1 if interrupted/error. */
int hal_lcm_wait(hal_lcm_t *h, int64_t timeout_ns);
/* Dispatches everything already queued, without blocking. */
void hal_lcm_drain(hal_lcm_t *h);
/* If a new state arrived: copies the newest into *s, clears the flag, returns 1. */
int hal_lcm_take_state(hal_lcm_t *h, hc_arm_state_t *s);

int hal_lcm_publish_command(hal_lcm_t *h, const hc_arm_command_t *c);
/* Fills the publish-counter arrays of *st (counting this message itself) and publishes. */
int hal_lcm_publish_status(hal_lcm_t *h, hc_controller_status_t *st);
int hal_lcm_publish_field(hal_lcm_t *h, const hc_harmonic_field_t *m);

/* Wire -> loop input: q16_from_f64_bits on every field; the first failure sets
 * conv_err and conv_field. present = 1, wait_tick = 0. */
void hal_state_to_input(const hc_arm_state_t *s, loop_input_t *in);
/* double -> q16 through the core (FIX_ENAN / FIX_ERANGE as there). */
fix_err_t hal_q16_from_double(double x, q16_t *out);
double hal_q16_to_double(q16_t x);

#endif
