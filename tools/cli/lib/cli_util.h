/*
 * cli_util.h - host-side helpers shared by the command-line tools in tools/cli/
 * (harmonic, hbound): finding the repository the binary was built in, and running a
 * helper program (the Python plotters, the scenario loader) without a shell. Numbers
 * are parsed by the HAL's parser (firmware/hal/hal_num.h), shared with the firmware's
 * flags. Not part of the firmware core.
 */
#ifndef HC_CLI_UTIL_H
#define HC_CLI_UTIL_H

#include <stddef.h>

/* The repository that holds the file `probe` (a path relative to the repository root,
 * e.g. "tools/plot_bound.py"): searched upwards from the executable (build/bin/X or
 * build/san/bin/X), else the working directory ("."). 1 and out set, or 0. */
int cli_find_repo(const char *probe, char *out, size_t cap);

/* Run argv[0] with argv (execv, no shell, so any file name passes as it is). With
 * cap > 0 its stdout is captured into out (NUL-terminated; *truncated set to 1 if it
 * was longer); stderr is inherited. prog names the caller in the one message printed
 * when argv[0] cannot be executed. Returns the exit status, or -1 if the child could
 * not be started or was killed by a signal. */
int cli_run(const char *prog, char *const argv[], char *out, size_t cap, int *truncated);

#endif
