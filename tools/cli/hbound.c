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
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "arm/arm_bound.h"
#include "lib/cli_util.h"
#include "hbound_cmd/hbound_cli.h"

#define PRINT_EVERY 10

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
