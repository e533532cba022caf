/*
 * hal_opstop.h - the operator stop on the bus (channel OPERATOR_STOP, hc.operator_stop_t;
 * docs/signing.md). Every payload goes through hal_sign_check first; only a validly signed,
 * fresh one that decodes exactly sets the pending flag, which the tick loops (hal_run.h
 * operator_stop) turn into loop_request_stop() before the next tick (SAFE_STOP, reason OPERATOR, the drive brake).
 * Rejections are counted by reason (CONTROLLER_STATUS.signed_rejected), the first of each
 * reason described on stderr.
 */
#ifndef HC_HAL_OPSTOP_H
#define HC_HAL_OPSTOP_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "hal/hal_sign.h"

#define HAL_CH_OPERATOR_STOP "OPERATOR_STOP"
/* liblcm queues at most 30 messages per subscription and drops the rest uncounted: a burst of
 * forgeries must be counted, so this subscription queues up to this many (docs/signing.md). */
#define HAL_SIGN_QUEUE_CAPACITY 20000

typedef struct {
    lcm_t *lcm;
    lcm_subscription_t *sub;
    hal_sign_rx_t rx;
    int pending;            /* a stop arrived since hal_opstop_take */
    int64_t stops;          /* accepted stops */
    int64_t malformed;      /* signed, but not exactly one hc.operator_stop_t (counted, ignored) */
} hal_opstop_t;

/* Subscribes OPERATOR_STOP on lcm, verifying with key k (not owned, outlives o).
 * 0, or -1 (message printed). */
int hal_opstop_open(hal_opstop_t *o, lcm_t *lcm, const hal_sign_key_t *k);
void hal_opstop_close(hal_opstop_t *o);
/* 1 if a stop arrived since the last call (and clears it), else 0. */
int hal_opstop_take(hal_opstop_t *o);

#endif
