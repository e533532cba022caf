/*
 * loop_fmt.h - the tick's tiny integer formatter: appends text, integers, Q16.16
 * values and microsecond durations into a fixed buffer that is always
 * NUL-terminated (the stop details in loop_t.detail). No libc I/O, no floating
 * point. Internal to firmware/loop/ (not a public API).
 */
#ifndef HC_LOOP_FMT_H
#define HC_LOOP_FMT_H

#include <stddef.h>
#include <stdint.h>

#include "fixed/fixed.h"

typedef struct {
    char  *buf;
    size_t len, cap;   /* cap includes the terminating NUL */
} fmt_t;

void fmt_begin(fmt_t *f, char *buf, size_t cap);
void fmt_str(fmt_t *f, const char *s);
void fmt_u64(fmt_t *f, uint64_t v);
void fmt_i64(fmt_t *f, int64_t v);
void fmt_q16(fmt_t *f, q16_t x);      /* 3 decimals */
void fmt_ms(fmt_t *f, int64_t us);    /* "12.5 ms" */

#endif
