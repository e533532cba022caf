/*
 * hbound_cli.h - what the parts of the hbound CLI share: the limits of its flags, the parsed
 * options, and the command line (hbound_cmd/hbound_args.c: flags, --path, --scenario through
 * scenario.py) that tools/cli/hbound.c (the workspace check, eq. (39), the output) calls.
 * Host side, not part of the firmware core.
 */
#ifndef HC_HBOUND_CLI_H
#define HC_HBOUND_CLI_H

#include <stdio.h>

#include "arm/traj.h"

#define EXIT_BADINPUT 2
#define EXIT_UNREACHABLE 4
#define WP_T_MAX 600.0     /* s, as the firmware's --waypoints */
#define XY_MAX 100.0       /* m: parse range (reach is checked separately, exit 4) */
#define KP_MIN 40.0        /* N m/rad: sigma_max <= (l1+l2)^2+l2^2 / Kp = 0.028 m/N < 0.0327 */
#define KP_MAX 10000.0
#define H0_MAX 0.03        /* m/N: the firmware's --h0 range (within the um/N q16 range) */
#define SAMPLES_MAX 100000
#define PARSE_HELP (-1)

typedef struct {
    double wp[TRAJ_MAX_WAYPOINTS][3];
    int n_wp;
    double kp[2];
    int elbow;
    int samples;
    double h0;
    int have_path, have_kp, have_elbow, have_h0, have_samples;
    int json;
    const char *png;
    const char *scenario;
    char **overrides;
    int n_over;
} opts_t;

/* "" or "scenario.py --bound-args NAME printed: " (names the source in messages) */
extern const char *g_ctx;

/* Prints the usage to f; returns EXIT_BADINPUT. */
int usage(FILE *f);
/* argv[0..argc-1] into *o (from_scenario: the line scenario.py printed); 0, PARSE_HELP, or
 * EXIT_BADINPUT after the message. */
int parse_flags(int argc, char **argv, opts_t *o, int from_scenario);
/* --scenario: runs scenario.py --bound-args (repo: the repository) and parses its line into
 * *o; 0 or an exit status after the message. */
int load_scenario(opts_t *o, const char *repo);

#endif
