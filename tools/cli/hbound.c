/*
 * hbound - the stability bound of Kazerooni, Waibel & Kim 1990, eq. (39),
 * along a commanded Cartesian path, computed by the firmware's own module
 * (firmware/arm/arm_bound.c, fixed point). Not part of the core: stdio, malloc
 * and double are fine here (double only for parsing, printing and the
 * workspace check).
 *
 *   hbound --path "x,y,T; x,y,T; ..." [--kp a,b] [--elbow 1|-1] [--samples N]
 *          [--h0 X] [--json] [--png FILE]
 *   hbound --scenario NAME [key=value ...] [--samples N] [--json] [--png FILE]
 *
 * --path: 1..16 end-point waypoints (m, m, s to reach it from the previous; T
 * of the first ignored), joined by minimum-jerk segments (straight lines in
 * x-y), the same text format as the firmware's joint --waypoints. The path is
 * sampled at N instants (default 201) uniformly over its duration, both ends
 * included; at each, arm_ik (elbow sign --elbow, default +1) and
 * sigma_min / sigma_max of J Kp^-1 J^T (--kp, default 400,200 =
 * arm_gains_default). The bound is the infimum of sigma_min over the samples;
 * --h0 X (m/N) is compared with it (H0 < inf sigma_min satisfies eq. (39)).
 *
 * --scenario NAME [key=value ...]: runs
 *   .venv/bin/python tools/hctools/scenario.py --bound-args NAME [key=value ...]
 * which prints one line of flags (--path ... --kp a,b --elbow 1 --h0 X),
 * parsed here by the same parser as the command line; its exit status 2 (bad
 * scenario, message on stderr) is passed through. HC_SCENARIO_SCRIPT replaces
 * the script (tests).
 *
 * Output: text (every 10th sample and the last, then the bound and the H0
 * verdict), or --json (one object); --png FILE draws Fig. 11 through
 * tools/plot_bound.py.
 *
 * Exit status: 0 success (whatever the H0 verdict), 2 bad input (flag, value
 * and what is allowed), 4 the path leaves the reachable workspace (where).
 * See docs/arm.md, "Eq. (39) along a path: hbound".
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "arm/arm_bound.h"
#include "hal/hal_num.h"
#include "lib/cli_util.h"

#define EXIT_BADINPUT 2
#define EXIT_UNREACHABLE 4
#define WP_T_MAX 600.0     /* s, as the firmware's --waypoints */
#define XY_MAX 100.0       /* m: parse range (reach is checked separately, exit 4) */
#define KP_MIN 40.0        /* N m/rad: sigma_max <= (l1+l2)^2+l2^2 / Kp = 0.028 m/N < 0.0327 */
#define KP_MAX 10000.0
#define H0_MAX 0.03        /* m/N: the firmware's --h0 range (within the um/N q16 range) */
#define SAMPLES_MAX 100000
#define PRINT_EVERY 10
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

static const char *g_ctx = "";   /* "" or "scenario.py --bound-args NAME printed: " */

static int usage(FILE *f)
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
static int parse_flags(int argc, char **argv, opts_t *o, int from_scenario)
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
static int load_scenario(opts_t *o, const char *repo)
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

/* --- workspace check (double, on the q16 values the firmware uses) --------- */

static double qd(double v) { return (double)llround(v * 65536.0) / 65536.0; }

static double minjerk_s(double u) { return u * u * u * (10 - 15 * u + 6 * u * u); }

static double minjerk_u(double s)   /* inverse of s(u) on [0, 1], bisection */
{
    double lo = 0, hi = 1;
    for (int i = 0; i < 60; i++) {
        double m = 0.5 * (lo + hi);
        if (minjerk_s(m) < s) {
            lo = m;
        } else {
            hi = m;
        }
    }
    return 0.5 * (lo + hi);
}

/* The first point of the path outside l_in <= |p| <= l_out, in time order
 * (segments are straight lines). Returns 1 and fills t, x, y, which (1 outer,
 * -1 inner), seg (the segment's end waypoint, 0: waypoint 1 itself).
 * report_exit: seg < 0 names sample -seg (found by the module's own test). */
static int first_exit(const opts_t *o, double l_in, double l_out, double *t, double *x, double *y, int *which,
                      int *seg)
{
    const double eps = 1e-12;
    double ax = qd(o->wp[0][0]), ay = qd(o->wp[0][1]);
    double r2 = ax * ax + ay * ay;
    if (r2 > l_out * l_out + eps || r2 < l_in * l_in - eps) {
        *t = 0;
        *x = ax;
        *y = ay;
        *which = r2 > l_out * l_out ? 1 : -1;
        *seg = 0;
        return 1;
    }
    double t0 = 0;
    for (int k = 1; k < o->n_wp; k++) {
        double bx = qd(o->wp[k][0]), by = qd(o->wp[k][1]), T = qd(o->wp[k][2]);
        double dx = bx - ax, dy = by - ay;
        double A = dx * dx + dy * dy, B = 2 * (ax * dx + ay * dy), C = ax * ax + ay * ay;
        double s = -1;
        int w = 0;
        if (A > 0) {
            /* inner: |p(s)|^2 = l_in^2, the smaller root, if the minimum dips below */
            double sm = -B / (2 * A);
            sm = sm < 0 ? 0 : (sm > 1 ? 1 : sm);
            double fmin_ = C + B * sm + A * sm * sm;
            if (fmin_ < l_in * l_in - eps) {
                double disc = B * B - 4 * A * (C - l_in * l_in);
                s = (-B - sqrt(disc > 0 ? disc : 0)) / (2 * A);
                s = s < 0 ? 0 : s;
                w = -1;
            }
            /* outer: convex, so only if the end is beyond; the larger root */
            double f1 = C + B + A;
            if (f1 > l_out * l_out + eps) {
                double disc = B * B - 4 * A * (C - l_out * l_out);
                double so = (-B + sqrt(disc > 0 ? disc : 0)) / (2 * A);
                so = so < 0 ? 0 : (so > 1 ? 1 : so);
                if (s < 0 || so < s) {
                    s = so;
                    w = 1;
                }
            }
        }
        if (s >= 0) {
            *t = t0 + T * minjerk_u(s);
            *x = ax + s * dx;
            *y = ay + s * dy;
            *which = w;
            *seg = k;
            return 1;
        }
        t0 += T;
        ax = bx;
        ay = by;
    }
    return 0;
}

static int report_exit(double t, double x, double y, int which, int seg, double l_in, double l_out)
{
    fprintf(stderr, "hbound: the path leaves the reachable workspace (%.3f <= |p| <= %.3f m) at t = %.3f s, "
            "point (%.3f, %.3f)", l_in, l_out, t, x, y);
    if (seg == 0) {
        fprintf(stderr, ": waypoint 1 itself, |p| = %.3f m", hypot(x, y));
    } else if (seg < 0) {
        fprintf(stderr, ", sample %d (exact q16 reach test of arm_ik)", -seg);
    } else {
        fprintf(stderr, ", on the segment from waypoint %d to %d", seg, seg + 1);
    }
    fprintf(stderr, " (%s)\n", which > 0 ? "beyond l1 + l2" : "inside the hole |p| < |l1 - l2|");
    return EXIT_UNREACHABLE;
}

/* --- output ------------------------------------------------------------------- */

static double qs(q16_t v) { return (double)v / 65536.0; }
static double um_to_si(q16_t um) { return (double)um / 65536.0 * 1e-6; }

static void write_json(FILE *f, const opts_t *o, const arm_params_t *p, const arm_bound_sample_t *s,
                       const arm_bound_path_t *r, int inf_i, int satisfies)
{
    fprintf(f, "{\"links\":[%.9g,%.9g],\"path\":[", qs(p->l1), qs(p->l2));
    for (int k = 0; k < o->n_wp; k++) {
        fprintf(f, "%s[%.9g,%.9g,%.9g]", k ? "," : "", o->wp[k][0], o->wp[k][1], o->wp[k][2]);
    }
    fprintf(f, "],\"n\":%d,\"samples\":[", r->n);
    for (int i = 0; i < r->n; i++) {
        fprintf(f, "%s{\"t\":%.9g,\"x\":%.9g,\"y\":%.9g,\"theta1\":%.9g,\"theta3\":%.9g,\"sigma_min\":%.9e,"
                "\"sigma_max\":%.9e}", i ? "," : "", qs(s[i].t), qs(s[i].xy[0]), qs(s[i].xy[1]), qs(s[i].theta[0]),
                qs(s[i].theta[1]), um_to_si(s[i].sigma_min_um), um_to_si(s[i].sigma_max_um));
    }
    fprintf(f, "],\"inf_sigma_min\":%.9e,\"t_inf\":%.9g,\"xy_inf\":[%.9g,%.9g],\"sup_sigma_max\":%.9e,",
            um_to_si(r->inf_sigma_min_um), qs(r->t_inf), qs(s[inf_i].xy[0]), qs(s[inf_i].xy[1]),
            um_to_si(r->sup_sigma_max_um));
    fprintf(f, "\"kp\":[%.9g,%.9g],\"elbow\":%d,", o->kp[0], o->kp[1], o->elbow);
    if (o->have_h0) {
        fprintf(f, "\"h0\":%.9g,\"h0_satisfies_bound\":%s,", o->h0, satisfies ? "true" : "false");
    } else {
        fprintf(f, "\"h0\":null,\"h0_satisfies_bound\":null,");
    }
    fprintf(f, "\"scenario\":");
    if (o->scenario != NULL) {
        fputc('"', f);
        for (const char *c = o->scenario; *c; c++) {
            if (*c == '"' || *c == '\\') {
                fprintf(f, "\\%c", *c);
            } else if ((unsigned char)*c < 0x20) {
                fprintf(f, "\\u%04x", (unsigned char)*c);
            } else {
                fputc(*c, f);
            }
        }
        fputc('"', f);
    } else {
        fprintf(f, "null");
    }
    fprintf(f, "}\n");
}

static int write_png(const opts_t *o, const char *repo, const arm_params_t *p, const arm_bound_sample_t *s,
                     const arm_bound_path_t *r, int inf_i, int satisfies)
{
    char tmpl[] = "/tmp/hbound_plot_XXXXXX";
    int fd = mkstemp(tmpl);
    if (fd < 0) {
        fprintf(stderr, "hbound: cannot create a temporary file: %s\n", strerror(errno));
        return EXIT_BADINPUT;
    }
    FILE *f = fdopen(fd, "w");
    if (f == NULL) {
        close(fd);
        unlink(tmpl);
        fprintf(stderr, "hbound: cannot write a temporary file\n");
        return EXIT_BADINPUT;
    }
    write_json(f, o, p, s, r, inf_i, satisfies);
    if (fclose(f) != 0) {
        unlink(tmpl);
        fprintf(stderr, "hbound: cannot write the temporary file %s\n", tmpl);
        return EXIT_BADINPUT;
    }
    char py[4200], script[4200];
    snprintf(py, sizeof py, "%s/.venv/bin/python", repo);
    snprintf(script, sizeof script, "%s/tools/plot_bound.py", repo);
    char *const argv[] = { py, script, tmpl, (char *)o->png, NULL };
    int rc = cli_run("hbound", argv, NULL, 0, NULL);
    unlink(tmpl);
    if (rc != 0) {
        fprintf(stderr, "hbound: plotting failed (%s %s JSON %s: %s %d)\n", py, script, o->png,
                rc < 0 ? "not started or killed," : "exit status", rc);
        return EXIT_BADINPUT;
    }
    return 0;
}

/* Everything but the allocations (main owns and frees them). */
static int run(int argc, char **argv, opts_t *op, arm_bound_sample_t **samples)
{
    opts_t o = *op;
    if (argc < 2) {
        return usage(stderr);
    }
    int rc = parse_flags(argc - 1, argv + 1, &o, 0);
    if (rc == PARSE_HELP) {
        usage(stdout);
        return 0;
    }
    if (rc != 0) {
        return rc;
    }
    if (o.n_over > 0 && o.scenario == NULL) {
        fprintf(stderr, "hbound: unexpected argument '%s' (key=value overrides go with --scenario)\n", o.overrides[0]);
        return EXIT_BADINPUT;
    }
    char repo[4096];
    int have_repo = cli_find_repo("tools/plot_bound.py", repo, sizeof repo);
    if (o.scenario != NULL) {
        if (o.have_path || o.have_kp || o.have_elbow || o.have_h0) {
            fprintf(stderr, "hbound: --scenario: %s cannot be combined with it (the scenario gives --path, --kp, "
                    "--elbow and --h0; change them with key=value overrides)\n",
                    o.have_path ? "--path" : o.have_kp ? "--kp" : o.have_elbow ? "--elbow" : "--h0");
            return EXIT_BADINPUT;
        }
        if (!have_repo) {
            fprintf(stderr, "hbound: --scenario needs the repository (tools/plot_bound.py, tools/hctools/scenario.py "
                    "not found next to the binary or in the working directory)\n");
            return EXIT_BADINPUT;
        }
        rc = load_scenario(&o, repo);
        if (rc != 0) {
            return rc;
        }
    } else if (!o.have_path) {
        fprintf(stderr, "hbound: needs --path 'x,y,T; ...' or --scenario NAME\n");
        return usage(stderr);
    }
    if (o.png != NULL && !have_repo) {
        fprintf(stderr, "hbound: --png needs tools/plot_bound.py (not found next to the binary)\n");
        return EXIT_BADINPUT;
    }

    /* the firmware's path: traj_t with x, y in the theta fields */
    arm_params_t p;
    arm_gains_t g;
    arm_params_default(&p);
    arm_gains_default(&g);
    g.kp[0] = (q16_t)llround(o.kp[0] * 65536.0);
    g.kp[1] = (q16_t)llround(o.kp[1] * 65536.0);
    traj_waypoint_t wp[TRAJ_MAX_WAYPOINTS];
    for (int k = 0; k < o.n_wp; k++) {
        wp[k].theta[0] = (q16_t)llround(o.wp[k][0] * 65536.0);
        wp[k].theta[1] = (q16_t)llround(o.wp[k][1] * 65536.0);
        wp[k].duration = k > 0 ? (q16_t)llround(o.wp[k][2] * 65536.0) : 0;
    }
    traj_t path;
    if (traj_init(&path, wp, o.n_wp) != FIX_OK) {
        for (int k = 1; k < o.n_wp; k++) {   /* which segment */
            traj_t one;
            if (traj_init(&one, &wp[k - 1], 2) != FIX_OK) {
                fprintf(stderr, "hbound: %s--path: waypoint %d: the segment from waypoint %d (%.3g m in %g s) is too "
                        "fast for the q16 trajectory (peak speed 1.875 d/T and acceleration 5.77 d/T^2 must stay "
                        "below 32768 m/s, m/s^2)\n", g_ctx, k + 1, k,
                        hypot(o.wp[k][0] - o.wp[k - 1][0], o.wp[k][1] - o.wp[k - 1][1]), o.wp[k][2]);
                return EXIT_BADINPUT;
            }
        }
        fprintf(stderr, "hbound: %s--path: total duration above 32767 s\n", g_ctx);
        return EXIT_BADINPUT;
    }

    double l1 = qs(p.l1), l2 = qs(p.l2), l_in = fabs(l1 - l2), l_out = l1 + l2;
    double et, ex, ey;
    int which, seg;
    if (first_exit(&o, l_in, l_out, &et, &ex, &ey, &which, &seg)) {
        return report_exit(et, ex, ey, which, seg, l_in, l_out);
    }

    arm_bound_sample_t *s = calloc((size_t)o.samples, sizeof *s);
    *samples = s;
    if (s == NULL) {
        fprintf(stderr, "hbound: out of memory for %d samples\n", o.samples);
        return EXIT_BADINPUT;
    }
    arm_bound_path_t r;
    fix_sat_t sat = { 0 };
    fix_err_t e = arm_bound_along_path(&p, &g, &path, o.elbow, o.samples, s, &r, &sat);
    if (e == FIX_EDOMAIN) {
        /* which sample: the same instants, traj_eval and arm_ik as the module */
        for (int i = 0; i < o.samples; i++) {
            arm_ref_t ref;
            q16_t th[2];
            traj_eval(&path, arm_bound_sample_us(&path, o.samples, i), &ref, &sat);
            if (arm_ik(&p, ref.theta, o.elbow, th, &sat) != FIX_OK) {
                double x = qs(ref.theta[0]), y = qs(ref.theta[1]);
                return report_exit((double)arm_bound_sample_us(&path, o.samples, i) * 1e-6, x, y,
                                   hypot(x, y) > 0.5 * (l_in + l_out) ? 1 : -1, -(i + 1), l_in, l_out);
            }
        }
        fprintf(stderr, "hbound: the eq. (39) functions refused the gains (--kp %g,%g)\n", o.kp[0], o.kp[1]);
        return EXIT_BADINPUT;
    }
    if (e == FIX_ESAT) {
        fprintf(stderr, "hbound: warning: a sigma value exceeded the 0.0327 m/N range and was clipped\n");
    }
    int inf_i = 0;   /* the first sample attaining the infimum (the one t_inf names) */
    while (inf_i < r.n - 1 && s[inf_i].sigma_min_um != r.inf_sigma_min_um) {
        inf_i++;
    }
    /* eq. (39): H0 < inf sigma_min, compared in the firmware's um/N q16 format */
    q16_t h0_um = (q16_t)llround(o.h0 * 1e6 * 65536.0);
    int satisfies = o.have_h0 && h0_um < r.inf_sigma_min_um;

    if (o.png != NULL && (rc = write_png(&o, repo, &p, s, &r, inf_i, satisfies)) != 0) {
        return rc;
    }
    if (o.json) {
        write_json(stdout, &o, &p, s, &r, inf_i, satisfies);
    } else {
        printf("hbound: %d waypoint%s, %.3f s; %d samples; Kp = %g, %g N m/rad; elbow %+d%s%s\n", o.n_wp,
               o.n_wp == 1 ? "" : "s", qs(path.total), r.n, o.kp[0], o.kp[1], o.elbow,
               o.scenario ? "; scenario " : "", o.scenario ? o.scenario : "");
        printf("%8s %8s %8s %13s %13s %16s %16s\n", "t (s)", "x (m)", "y (m)", "theta1 (rad)", "theta3 (rad)",
               "sigma_min (m/N)", "sigma_max (m/N)");
        for (int i = 0; i < r.n; i++) {
            if (i % PRINT_EVERY != 0 && i != r.n - 1) {
                continue;
            }
            printf("%8.3f %8.3f %8.3f %13.4f %13.4f %16.2e %16.2e\n", qs(s[i].t), qs(s[i].xy[0]), qs(s[i].xy[1]),
                   qs(s[i].theta[0]), qs(s[i].theta[1]), um_to_si(s[i].sigma_min_um), um_to_si(s[i].sigma_max_um));
        }
        printf("bound: inf sigma_min = %.2e m/N at t = %.3f s (%.3f, %.3f); sup sigma_max = %.2e m/N\n",
               um_to_si(r.inf_sigma_min_um), qs(r.t_inf), qs(s[inf_i].xy[0]), qs(s[inf_i].xy[1]),
               um_to_si(r.sup_sigma_max_um));
        if (o.have_h0) {
            if (satisfies) {
                printf("H0 = %g m/N satisfies the bound\n", o.h0);
            } else {
                printf("H0 = %g m/N violates the bound (H0 >= inf sigma_min)\n", o.h0);
            }
        }
    }
    if (sat.count > 0) {
        fprintf(stderr, "hbound: warning: %u fixed-point saturation event(s)\n", (unsigned)sat.count);
    }
    return 0;
}

int main(int argc, char **argv)
{
    opts_t o;
    arm_bound_sample_t *samples = NULL;
    memset(&o, 0, sizeof o);
    o.kp[0] = 400;
    o.kp[1] = 200;
    o.elbow = 1;
    o.samples = 201;
    o.overrides = calloc((size_t)argc + 1, sizeof *o.overrides);
    if (o.overrides == NULL) {
        fprintf(stderr, "hbound: out of memory\n");
        return EXIT_BADINPUT;
    }
    int rc = run(argc, argv, &o, &samples);
    free(samples);
    free(o.overrides);
    return rc;
}
