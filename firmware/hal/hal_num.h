/*
 * hal_num.h - whole-string number parsing shared by the firmware's flags (hal_args.c)
 * and the command-line tools (tools/cli/: harmonic, hbound): one parser, so a value
 * means the same on every command line. Host side only (libc strtod/strtol); not part
 * of the firmware core.
 */
#ifndef HC_HAL_NUM_H
#define HC_HAL_NUM_H

#include <stdint.h>

/* Whole-string decimal double, finite (strtod's hexadecimal and inf/nan forms are
 * refused); leading and trailing blanks allowed. 1 and *out set, or 0 (out unaltered). */
int hal_parse_double(const char *s, double *out);

/* Whole-string decimal integer in [lo, hi] (leading blanks allowed, nothing after it).
 * 1 and *out set, or 0 (out unaltered). */
int hal_parse_int(const char *s, long lo, long hi, int32_t *out);

/* Exactly n comma-separated numbers (hal_parse_double each), each in [lo, hi]. 1 and
 * out[0..n-1] set, or 0 (out may be partly written). */
int hal_parse_n(const char *s, int n, double lo, double hi, double *out);

#endif
