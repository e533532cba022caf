/*
 * loop_internal.h - what loop.c shares with loop_field.c (not a public API):
 * the stop-detail formatter, the SAFE_STOP entry and the tracking check.
 */
#ifndef HC_LOOP_INTERNAL_H
#define HC_LOOP_INTERNAL_H

#include "loop/loop.h"

typedef struct {
    char  *buf;
    size_t len, cap;   /* cap includes the terminating NUL */
} fmt_t;

void fmt_begin(fmt_t *f, char *buf, size_t cap);
void fmt_str(fmt_t *f, const char *s);
void fmt_u64(fmt_t *f, uint64_t v);
void fmt_i64(fmt_t *f, int64_t v);
void fmt_q16(fmt_t *f, q16_t x);      /* 3 decimals */
void fmt_ms(fmt_t *f, int64_t us);
/* Enters SAFE_STOP; 1 if this call made the transition (write the detail to f). */
int stop_begin(loop_t *l, loop_stop_t reason, fmt_t *f);
/* Tracking check of l->ref against the newest state (near = the goal test);
 * 0 after entering SAFE_STOP (TRACKING_ERROR). */
int check_tracking(loop_t *l, int *near);

/* Field mode (loop_field.c). */
fix_err_t field_init(loop_t *l, const loop_config_t *cfg);
void field_start(loop_t *l);
void field_tick(loop_t *l, q16_t tau[ARM_DOF]);

#endif
