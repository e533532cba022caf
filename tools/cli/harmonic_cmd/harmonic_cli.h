/*
 * harmonic_cli.h - what the parts of the harmonic CLI share (tools/cli/harmonic.c: main,
 * solve, kernel; harmonic_cmd/harmonic_bench.c: bench; harmonic_cmd/harmonic_cspace_cmd.c: cspace).
 * Host side, not part of the firmware core.
 */
#ifndef HC_HARMONIC_CLI_H
#define HC_HARMONIC_CLI_H

#include <stdio.h>

#include "harmonic/harmonic.h"

#define EXIT_NOPATH 4
#define EXIT_BADINPUT 2
#define Q30 1073741824.0      /* hq30_t one, as a double */

extern harmonic_t g_h;        /* ~1 MiB, the one field of the process */

double now_s(void);           /* s, monotonic */
int usage(FILE *f);           /* prints the usage, returns EXIT_BADINPUT */
/* "harmonic: bad value 'VAL' for FLAG (allowed: ALLOWED)"; returns EXIT_BADINPUT */
int bad_value(const char *flag, const char *val, const char *allowed);

int cmd_bench(int argc, char **argv);
int cmd_cspace(int argc, char **argv);

#endif
