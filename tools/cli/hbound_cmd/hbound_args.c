/*
 * hbound_args.c - hbound's command line (hbound_cli.h): every flag once and checked
 * against its range, --path's waypoints, and --scenario through scenario.py --bound-args,
 * whose line goes through the same parser.
 */
#include "hbound_cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hal/hal_num.h"
#include "../lib/cli_util.h"

const char *g_ctx = "";   /* "" or "scenario.py --bound-args NAME printed: " */

int usage(FILE *f)
{
    fprintf(f,
            "usage: hbound --path 'x,y,T; x,y,T; ...' [--kp a,b] [--elbow 1|-1] [--samples N] [--h0 X]\n"
            "              [--json] [--png FILE]\n"
            "       hbound --scenario NAME [key=value ...] [--samples N] [--json] [--png FILE]\n"
            "  --path W      1..%d end-point waypoints x,y,T (m, m, s from the previous; T of the first\n"
            "                ignored, else in (0, %g]), minimum-jerk segments\n"
            "  --kp a,b      joint position gains, N m/rad, each in [%g, %g] (default 400,200)\n"
            "  --elbow 1|-1  sign of theta3 of the inverse kinematics (default 1)\n"
            "  --samples N   instants along the path, integer in [2, %d] (default 201)\n"
            "  --h0 X        the compensator gain H0 of H = H0/(Ts+1), m/N, in [0, %g]: checked against the bound\n"
            "  --json        one JSON object on stdout instead of the text\n"
            "  --png FILE    Fig. 11: sigma_min, sigma_max along the path (tools/plot_bound.py)\n"
            "Exit: 0 ok (whatever the H0 verdict), 2 bad input, 4 the path leaves the reachable workspace.\n",
            TRAJ_MAX_WAYPOINTS, WP_T_MAX, KP_MIN, KP_MAX, SAMPLES_MAX, H0_MAX);
    return EXIT_BADINPUT;
}

static int bad_value(const char *flag, const char *val, const char *allowed)
{
    fprintf(stderr, "hbound: %s%s: '%s' (allowed: %s)\n", g_ctx, flag, val, allowed);
    return EXIT_BADINPUT;
}

/* s without leading/trailing blanks, into buf (for messages). */
static const char *trimmed(const char *s, char *buf, size_t cap)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t')) {
        n--;
    }
    if (n >= cap) {
        n = cap - 4;
        snprintf(buf, cap, "%.*s...", (int)n, s);
    } else {
        snprintf(buf, cap, "%.*s", (int)n, s);
    }
    return buf;
}

static int path_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int path_error(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "hbound: %s--path: ", g_ctx);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return EXIT_BADINPUT;
}

/* "x,y,T; x,y,T; ..." -> o->wp, o->n_wp. 0 or EXIT_BADINPUT (message printed). */
static int parse_path(const char *s, opts_t *o)
{
    static const char *const names[3] = { "x", "y", "T" };
    char buf[4096], shown[64];
    if (strlen(s) >= sizeof buf) {
        return path_error("longer than %zu characters", sizeof buf - 1);
    }
    strcpy(buf, s);
    int k = 0;
    char *item = buf;
    for (;;) {
        char *semi = strchr(item, ';');
        if (semi != NULL) {
            *semi = '\0';
        }
        int blank = strspn(item, " \t") == strlen(item);
        if (blank && semi == NULL && k > 0) {
            break;   /* a trailing ';' is fine */
        }
        if (blank) {
            return path_error("waypoint %d is empty (expected x,y,T: 3 numbers, m, m, s)", k + 1);
        }
        if (k == TRAJ_MAX_WAYPOINTS) {
            return path_error("more than %d waypoints (TRAJ_MAX_WAYPOINTS)", TRAJ_MAX_WAYPOINTS);
        }
        char *f[4];
        int nf = 0;
        char *p = item;
        for (;;) {
            if (nf < 4) {
                f[nf] = p;
            }
            nf++;
            char *c = strchr(p, ',');
            if (c == NULL) {
                break;
            }
            *c = '\0';
            p = c + 1;
        }
        if (nf != 3) {
            return path_error("waypoint %d: %d field%s, expected 3 (x,y,T in m, m, s)", k + 1, nf,
                              nf == 1 ? "" : "s");
        }
        double v[3];
        for (int j = 0; j < 3; j++) {
            if (!hal_parse_double(f[j], &v[j])) {
                return path_error("waypoint %d: %s = '%s' is not a number", k + 1, names[j],
                                  trimmed(f[j], shown, sizeof shown));
            }
        }
        for (int j = 0; j < 2; j++) {
            if (fabs(v[j]) > XY_MAX) {
                return path_error("waypoint %d: %s = %g m outside [-%g, %g]", k + 1, names[j], v[j], XY_MAX, XY_MAX);
            }
        }
        if (k > 0 && (v[2] <= 0.0 || v[2] > WP_T_MAX)) {
            return path_error("waypoint %d: T = %g s outside (0, %g] (time from waypoint %d)", k + 1, v[2], WP_T_MAX, k);
        }
        if (k > 0 && llround(v[2] * 65536.0) < 1) {
            return path_error("waypoint %d: T = %g s is below the 15.3 us resolution of the q16 time", k + 1, v[2]);
        }
        o->wp[k][0] = v[0];
        o->wp[k][1] = v[1];
        o->wp[k][2] = k > 0 ? v[2] : 0.0;
        k++;
        if (semi == NULL) {
            break;
        }
        item = semi + 1;
    }
    o->n_wp = k;
    return 0;
}

static int is_value_flag(const char *a)
{
    static const char *const flags[] = { "--path", "--kp", "--elbow", "--samples", "--h0", "--png", "--scenario" };
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; i++) {
        if (strcmp(a, flags[i]) == 0) {
            return 1;
        }
    }
    return 0;
}

/* One parser for the command line and for the line scenario.py prints
 * (from_scenario: only --path, --kp, --elbow, --h0 are expected there). */
int parse_flags(int argc, char **argv, opts_t *o, int from_scenario)
{
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (from_scenario && strcmp(a, "--path") != 0 && strcmp(a, "--kp") != 0 && strcmp(a, "--elbow") != 0 &&
            strcmp(a, "--h0") != 0) {
            fprintf(stderr, "hbound: %sunexpected '%s' (expected only --path, --kp, --elbow, --h0)\n", g_ctx, a);
            return EXIT_BADINPUT;
        }
        if (strcmp(a, "--json") == 0) {
            o->json = 1;
            continue;
        }
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            return PARSE_HELP;
        }
        if (is_value_flag(a) && i + 1 >= argc) {
            fprintf(stderr, "hbound: %s%s needs a value\n", g_ctx, a);
            return EXIT_BADINPUT;
        }
        if (strcmp(a, "--path") == 0) {
            int rc = parse_path(argv[++i], o);
            if (rc != 0) {
                return rc;
            }
            o->have_path = 1;
        } else if (strcmp(a, "--kp") == 0) {
            const char *v = argv[++i];
            if (!hal_parse_n(v, 2, KP_MIN, KP_MAX, o->kp)) {
                return bad_value(a, v, "two gains a,b in N m/rad, each in [40, 10000]; below 40 sigma_max can "
                                       "exceed the 0.0327 m/N range of the firmware's um/N format");
            }
            o->have_kp = 1;
        } else if (strcmp(a, "--elbow") == 0) {
            const char *v = argv[++i];
            if (strcmp(v, "1") == 0 || strcmp(v, "+1") == 0) {
                o->elbow = 1;
            } else if (strcmp(v, "-1") == 0) {
                o->elbow = -1;
            } else {
                return bad_value(a, v, "1 (theta3 in [0, pi]) or -1 (theta3 in [-pi, 0])");
            }
            o->have_elbow = 1;
        } else if (strcmp(a, "--samples") == 0) {
            const char *v = argv[++i];
            int32_t n;
            if (!hal_parse_int(v, 2, SAMPLES_MAX, &n)) {
                return bad_value(a, v, "an integer in [2, 100000]");
            }
            o->samples = (int)n;
            o->have_samples = 1;
        } else if (strcmp(a, "--h0") == 0) {
            const char *v = argv[++i];
            if (!hal_parse_double(v, &o->h0) || o->h0 < 0 || o->h0 > H0_MAX) {
                return bad_value(a, v, "the compensator gain H0 in m/N, in [0, 0.03]");
            }
            o->have_h0 = 1;
        } else if (strcmp(a, "--png") == 0) {
            o->png = argv[++i];
            if (o->png[0] == '\0') {
                return bad_value(a, o->png, "a file name");
            }
        } else if (strcmp(a, "--scenario") == 0) {
            o->scenario = argv[++i];
            if (o->scenario[0] == '\0' || o->scenario[0] == '-') {
                return bad_value(a, o->scenario, "a scenario name or file");
            }
        } else if (a[0] != '-' && strchr(a, '=') != NULL) {
            o->overrides[o->n_over++] = argv[i];   /* key=value for the scenario (checked below) */
        } else if (a[0] == '-') {
            fprintf(stderr, "hbound: unknown flag '%s'\n", a);
            return usage(stderr);
        } else {
            fprintf(stderr, "hbound: unexpected argument '%s' (key=value overrides go with --scenario)\n", a);
            return EXIT_BADINPUT;
        }
    }
    return 0;
}

/* --- repository, child processes ------------------------------------------- */

/* Split a line into words like a POSIX shell (blanks separate; '...' literal;
 * "..." with \" \\ \$ \` escapes; \x outside quotes), in place into buf.
 * Returns the word count or -1 (unterminated quote). */
static int split_words(char *buf, char **words, int cap)
{
    char *r = buf, *w = buf;
    int n = 0;
    for (;;) {
        while (*r == ' ' || *r == '\t') {
            r++;
        }
        if (*r == '\0') {
            return n;
        }
        if (n == cap) {
            return -1;
        }
        words[n++] = w;
        while (*r != '\0' && *r != ' ' && *r != '\t') {
            if (*r == '\'') {
                r++;
                while (*r != '\'') {
                    if (*r == '\0') {
                        return -1;
                    }
                    *w++ = *r++;
                }
                r++;
            } else if (*r == '"') {
                r++;
                while (*r != '"') {
                    if (*r == '\0') {
                        return -1;
                    }
                    if (*r == '\\' && (r[1] == '"' || r[1] == '\\' || r[1] == '$' || r[1] == '`')) {
                        r++;
                    }
                    *w++ = *r++;
                }
                r++;
            } else if (*r == '\\' && r[1] != '\0') {
                r++;
                *w++ = *r++;
            } else {
                *w++ = *r++;
            }
        }
        int end = *r == '\0';
        *w++ = '\0';
        if (end) {
            return n;
        }
        r++;
    }
}

/* --scenario: run scenario.py --bound-args, parse its line into o. */
int load_scenario(opts_t *o, const char *repo)
{
    char py[4200], script[4200];
    snprintf(py, sizeof py, "%s/.venv/bin/python", repo);
    const char *env = getenv("HC_SCENARIO_SCRIPT");
    if (env != NULL && env[0] != '\0') {
        snprintf(script, sizeof script, "%s", env);
    } else {
        snprintf(script, sizeof script, "%s/tools/hctools/scenario.py", repo);
    }
    char **argv = calloc((size_t)o->n_over + 5, sizeof *argv);
    if (argv == NULL) {
        fprintf(stderr, "hbound: out of memory\n");
        return EXIT_BADINPUT;
    }
    int k = 0;
    argv[k++] = py;
    argv[k++] = script;
    argv[k++] = (char *)"--bound-args";
    argv[k++] = (char *)o->scenario;
    for (int i = 0; i < o->n_over; i++) {
        argv[k++] = o->overrides[i];
    }
    argv[k] = NULL;
    static char line[16384];
    int trunc = 0;
    int rc = cli_run("hbound", argv, line, sizeof line, &trunc);
    free(argv);
    if (rc == 2) {
        return EXIT_BADINPUT;   /* scenario.py said why on stderr */
    }
    if (rc != 0) {
        fprintf(stderr, "hbound: %s %s --bound-args %s failed (%s %d)\n", py, script, o->scenario,
                rc < 0 ? "killed or not started," : "exit status", rc);
        return EXIT_BADINPUT;
    }
    size_t n = strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) {
        line[--n] = '\0';
    }
    if (trunc || strchr(line, '\n') != NULL || n == 0) {
        fprintf(stderr, "hbound: scenario.py --bound-args %s printed %s, expected one line of flags "
                "(--path ... --kp a,b --elbow 1 --h0 X)\n", o->scenario,
                n == 0 ? "nothing" : trunc ? "more than 16 KiB" : "several lines");
        return EXIT_BADINPUT;
    }
    static char *words[64];
    int nw = split_words(line, words, 64);
    static char ctx[512];
    snprintf(ctx, sizeof ctx, "scenario.py --bound-args %s printed: ", o->scenario);
    g_ctx = ctx;
    if (nw < 0) {
        fprintf(stderr, "hbound: %san unterminated quote or more than 64 words\n", g_ctx);
        return EXIT_BADINPUT;
    }
    int rc2 = parse_flags(nw, words, o, 1);
    if (rc2 != 0) {
        return rc2;
    }
    if (!o->have_path) {
        fprintf(stderr, "hbound: %sno --path\n", g_ctx);
        return EXIT_BADINPUT;
    }
    g_ctx = "";
    return 0;
}
