/*
 * loop_check.h - what every mode's reference law shares (internal to
 * firmware/loop/): the SAFE_STOP entry and the tracking check of rule
 * TRACKING / AT_GOAL (loop.c's tick rules).
 */
#ifndef HC_LOOP_CHECK_H
#define HC_LOOP_CHECK_H

#include "loop/loop.h"
#include "loop/loop_fmt.h"

/* Enters SAFE_STOP; 1 if this call made the transition (write the detail to f). */
int stop_begin(loop_t *l, loop_stop_t reason, fmt_t *f);
/* Tracking check of l->ref against the newest state (near = the goal test);
 * 0 after entering SAFE_STOP (TRACKING_ERROR). */
int check_tracking(loop_t *l, int *near);

#endif
