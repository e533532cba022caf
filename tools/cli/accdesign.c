/*
 * accdesign - accommodation design for the hydraulic Stewart wrist of
 * Goswami & Peshkin 1999, computed by the firmware's own module
 * (firmware/wrist/wrist.c, fixed point). Not part of the core: stdio and
 * double are fine here (double only for parsing and printing).
 *
 *   accdesign --wrist planar3|stewart6 (--task d1,d2,... | --task-matrix FILE)
 *             --center tx,ty[,tz] [--json]
 *   accdesign region --wrist planar3 --task 3,1,G [--gamma-max X] [--grid N]
 *             [--extent X] [--png FILE] [--json]
 *
 * Design: A_t (task frame at the centre t, SI units: m/(N s), rad/(N m s))
 * -> A_j = J A_t J^T (eq. 17) with J = J_leg J_off (eq. 18), the dominance
 * margins, and for a dominant A_j the damper accommodations of eqs. (2)-(3)
 * and the n^2 basis coefficients of eqs. (11)-(13). --task gives the
 * diagonal of A_t (n values, each in [0, 1000]); --task-matrix FILE a full
 * symmetric one (n lines of n numbers, blanks or commas, '#' comments).
 * planar3: the paper's nominal planar wrist (unit plates and legs, eq. 18),
 * --center tx,ty in metres; stewart6: the project's Stewart wrist
 * (wrist_stewart_nominal, docs/wrist.md), --center tx,ty[,tz] (tz default 0).
 *
 * region: Fig. 10. Over a grid of centres (tx, ty) in [-X, X]^2 (default
 * X = 2 m, N = 121 points per axis), the cell is inside when A_j is
 * dominant for every sampled gamma = k gamma_max / 16, k = 1..16, of
 * A_t = diag(d1, d2, gamma) (the entry written G; eq. 19: gamma in
 * (0, 8]). --png draws it with the wrist (tools/plot_region.py).
 *
 * Output: text, or --json (one object; docs/wrist.md lists the fields).
 * Exit status: 0 synthesizable (region: always 0), 3 A_j not dominant
 * (the reason names the row and its deficit), 2 bad input (which argument,
 * what is allowed).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hal/hal_num.h"
#include "lib/cli_util.h"
#include "wrist/wrist.h"

#define EXIT_BADINPUT 2
#define EXIT_NOT_DOMINANT 3
#define ACC_MAX 1000.0      /* m/(N s) or rad/(N m s): largest |A_t| entry accepted */
#define CENTER_MAX 10.0     /* m */
#define GRID_MAX 401
#define GAMMA_STEPS 16

typedef struct {
    int region;
    int wrist;            /* 0 none, 3 planar3, 6 stewart6 */
    double task[WRIST_N_MAX * WRIST_N_MAX];
    int have_task, task_is_matrix, task_n;
    int g_index;          /* region: which diagonal entry is G, -1 none */
    double center[3];
    int have_center, center_n;
    double gamma_max, extent;
    int grid;
    int json;
    const char *png;
    const char *task_file;
} opts_t;

static int usage(FILE *f)
{
    fprintf(f,
            "usage: accdesign --wrist planar3|stewart6 (--task d1,d2,... | --task-matrix FILE)\n"
            "                 --center tx,ty[,tz] [--json]\n"
            "       accdesign region --wrist planar3 --task a,b,G [--gamma-max X] [--grid N] [--extent X]\n"
            "                 [--png FILE] [--json]\n"
            "  --wrist W          planar3 (the planar 3-cylinder wrist of Goswami & Peshkin eq. 18) or\n"
            "                     stewart6 (the project's 6-cylinder Stewart wrist, docs/wrist.md)\n"
            "  --task d1,...      the diagonal of A_t in the task frame, n values (3 or 6), each in [0, %g]\n"
            "                     (m/(N s) for translation, rad/(N m s) for rotation); region: one entry G\n"
            "  --task-matrix F    a full symmetric A_t: n lines of n numbers (blanks or commas, # comments)\n"
            "  --center tx,ty[,tz] origin of the task frame in the platform frame, m, |t| <= %g\n"
            "                     (planar3: tx,ty; stewart6: tx,ty or tx,ty,tz)\n"
            "  --json             one JSON object on stdout instead of the text\n"
            "region (Fig. 10): where the centre of accommodation may be placed\n"
            "  --gamma-max X      G ranges over (0, X], X in (0, %g] (default 8, eq. 19)\n"
            "  --grid N           grid points per axis, integer in [11, %d] (default 121)\n"
            "  --extent X         the grid covers [-X, X]^2 m, X in (0, %g] (default 2)\n"
            "  --png FILE         draw the region with the wrist (tools/plot_region.py)\n"
            "Exit: 0 synthesizable (region: 0), 3 A_j not dominant, 2 bad input.\n",
            ACC_MAX, CENTER_MAX, ACC_MAX, GRID_MAX, CENTER_MAX);
    return EXIT_BADINPUT;
}

static int bad_value(const char *flag, const char *val, const char *allowed)
{
    fprintf(stderr, "accdesign: %s: '%s' (allowed: %s)\n", flag, val, allowed);
    return EXIT_BADINPUT;
}

/* comma-separated numbers into v (cap values); G/g allowed (NAN) if allow_g. Count or -1. */
static int parse_list(const char *s, double *v, int cap, int allow_g)
{
    char buf[1024];
    if (strlen(s) >= sizeof buf) {
        return -1;
    }
    strcpy(buf, s);
    int n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        if (n == cap) {
            return -1;
        }
        while (*tok == ' ') {
            tok++;
        }
        if (allow_g && (strcmp(tok, "G") == 0 || strcmp(tok, "g") == 0)) {
            v[n++] = NAN;
            continue;
        }
        if (!hal_parse_double(tok, &v[n])) {
            return -1;
        }
        n++;
    }
    /* "1,,2" or a trailing comma: strtok skips empties, so count the commas */
    int commas = 0;
    for (const char *p = s; *p; p++) {
        commas += *p == ',';
    }
    return commas + 1 == n ? n : -1;
}

static int read_matrix(const char *path, opts_t *o)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "accdesign: --task-matrix: cannot open '%s': %s\n", path, strerror(errno));
        return EXIT_BADINPUT;
    }
    char line[2048];
    int rows = 0, cols = -1, lineno = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        char *hash = strchr(line, '#');
        if (hash != NULL) {
            *hash = '\0';
        }
        for (char *p = line; *p; p++) {
            if (*p == ',' || *p == '\t' || *p == '\n' || *p == '\r') {
                *p = ' ';
            }
        }
        double v[WRIST_N_MAX + 1];
        int n = 0;
        char *save = NULL;
        for (char *tok = strtok_r(line, " ", &save); tok != NULL; tok = strtok_r(NULL, " ", &save)) {
            if (n > WRIST_N_MAX || !hal_parse_double(tok, &v[n])) {
                fprintf(stderr, "accdesign: --task-matrix %s line %d: '%s' (allowed: up to 6 finite numbers per row)\n",
                        path, lineno, tok);
                (void)fclose(f);   /* read-only stream */
                return EXIT_BADINPUT;
            }
            n++;
        }
        if (n == 0) {
            continue;
        }
        if (cols < 0) {
            cols = n;
        }
        if (n != cols || rows >= WRIST_N_MAX) {
            fprintf(stderr, "accdesign: --task-matrix %s line %d: %d values (allowed: every row as long as the first, %d, "
                    "at most 6 rows)\n", path, lineno, n, cols);
            (void)fclose(f);   /* read-only stream */
            return EXIT_BADINPUT;
        }
        for (int k = 0; k < n; k++) {
            o->task[rows * cols + k] = v[k];
        }
        rows++;
    }
    (void)fclose(f);   /* read-only stream */
    if (rows == 0 || rows != cols) {
        fprintf(stderr, "accdesign: --task-matrix %s: %d rows of %d (allowed: a square n x n matrix)\n", path, rows,
                cols < 0 ? 0 : cols);
        return EXIT_BADINPUT;
    }
    for (int i = 0; i < rows; i++) {
        for (int k = i + 1; k < rows; k++) {
            const double a = o->task[i * rows + k], b = o->task[k * rows + i];
            if (fabs(a - b) > 1e-12 * fmax(1.0, fmax(fabs(a), fabs(b)))) {
                fprintf(stderr, "accdesign: --task-matrix %s: row %d column %d is %g but row %d column %d is %g "
                        "(allowed: a symmetric matrix)\n", path, i + 1, k + 1, a, k + 1, i + 1, b);
                return EXIT_BADINPUT;
            }
        }
    }
    o->task_n = rows;
    o->task_is_matrix = 1;
    o->have_task = 1;
    return 0;
}

static int parse_flags(int argc, char **argv, opts_t *o)
{
    int i = 1;
    if (argc > 1 && strcmp(argv[1], "region") == 0) {
        o->region = 1;
        i = 2;
    }
    for (; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            return -1;
        }
        if (strcmp(a, "--json") == 0) {
            o->json = 1;
            continue;
        }
        static const char *const vf[] = { "--wrist", "--task", "--task-matrix", "--center", "--gamma-max",
                                          "--grid", "--extent", "--png" };
        int is_vf = 0;
        for (size_t k = 0; k < sizeof vf / sizeof vf[0]; k++) {
            is_vf |= strcmp(a, vf[k]) == 0;
        }
        if (!is_vf) {
            fprintf(stderr, "accdesign: unknown %s '%s'\n", a[0] == '-' ? "flag" : "argument", a);
            return usage(stderr);
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "accdesign: %s needs a value\n", a);
            return EXIT_BADINPUT;
        }
        const char *v = argv[++i];
        if (strcmp(a, "--wrist") == 0) {
            if (strcmp(v, "planar3") == 0) {
                o->wrist = 3;
            } else if (strcmp(v, "stewart6") == 0) {
                o->wrist = 6;
            } else {
                return bad_value(a, v, "planar3 or stewart6");
            }
        } else if (strcmp(a, "--task") == 0) {
            double t[WRIST_N_MAX];
            const int n = parse_list(v, t, WRIST_N_MAX, o->region);
            if (n != 3 && n != 6) {
                return bad_value(a, v, o->region ? "3 comma-separated values, one of them G (e.g. 3,1,G)"
                                                 : "3 (planar3) or 6 (stewart6) comma-separated numbers");
            }
            o->g_index = -1;
            for (int k = 0; k < n; k++) {
                if (isnan(t[k])) {
                    if (o->g_index >= 0) {
                        return bad_value(a, v, "exactly one entry G");
                    }
                    o->g_index = k;
                } else if (t[k] < 0 || t[k] > ACC_MAX) {
                    return bad_value(a, v, "each diagonal entry in [0, 1000] (an accommodation is >= 0)");
                }
            }
            for (int k = 0; k < n * n; k++) {
                o->task[k] = 0;
            }
            for (int k = 0; k < n; k++) {
                o->task[k * n + k] = t[k];
            }
            o->task_n = n;
            o->have_task = 1;
        } else if (strcmp(a, "--task-matrix") == 0) {
            o->task_file = v;
        } else if (strcmp(a, "--center") == 0) {
            const int n = parse_list(v, o->center, 3, 0);
            if (n < 2) {
                return bad_value(a, v, "tx,ty or tx,ty,tz in metres");
            }
            for (int k = 0; k < n; k++) {
                if (fabs(o->center[k]) > CENTER_MAX) {
                    return bad_value(a, v, "each coordinate in [-10, 10] m");
                }
            }
            o->center_n = n;
            o->have_center = 1;
        } else if (strcmp(a, "--gamma-max") == 0) {
            if (!hal_parse_double(v, &o->gamma_max) || o->gamma_max <= 0 || o->gamma_max > ACC_MAX) {
                return bad_value(a, v, "a number in (0, 1000]");
            }
        } else if (strcmp(a, "--extent") == 0) {
            if (!hal_parse_double(v, &o->extent) || o->extent <= 0 || o->extent > CENTER_MAX) {
                return bad_value(a, v, "a number in (0, 10] m");
            }
        } else if (strcmp(a, "--grid") == 0) {
            char *end;
            errno = 0;
            long n = strtol(v, &end, 10);
            if (end == v || *end != '\0' || errno != 0 || n < 11 || n > GRID_MAX) {
                return bad_value(a, v, "an integer in [11, 401]");
            }
            o->grid = (int)n;
        } else if (strcmp(a, "--png") == 0) {
            if (v[0] == '\0') {
                return bad_value(a, v, "a file name");
            }
            o->png = v;
        }
    }
    return 0;
}

/* ---- q16 <-> binary64 at the edge (host only) ------------------------------ */

static q16_t toq(double x)
{
    return (q16_t)llround(x * 65536.0);
}

static double tod(q16_t x)
{
    return (double)x / 65536.0;
}

static const char *reason_name(wrist_reason_t r)
{
    switch (r) {
    case WRIST_OK: return "ok";
    case WRIST_NOT_DOMINANT: return "not dominant";
    case WRIST_ASYMMETRIC: return "asymmetric";
    case WRIST_BAD_DIM: return "bad dimension";
    case WRIST_SINGULAR: return "singular Jacobian";
    case WRIST_RANGE: return "out of the q16 range";
    }
    return "?";
}

static void reason_text(const wrist_design_t *d, char *buf, size_t cap)
{
    const wrist_refusal_t *w = &d->why;
    if (w->reason == WRIST_NOT_DOMINANT) {
        snprintf(buf, cap,
                 "A_j is not dominant: row %d misses by %.6g m/(N s) (diagonal %.6g < sum of |off-diagonals| "
                 "%.6g); %d of %d rows fail; not synthesizable, no damper values",
                 w->row + 1, tod(w->deficit), tod(d->aj[w->row * d->n + w->row]),
                 tod(d->aj[w->row * d->n + w->row]) + tod(w->deficit), w->rows_failing, d->n);
    } else {
        snprintf(buf, cap, "%s", reason_name(w->reason));
    }
}

static void jac_for(const opts_t *o, const double *center, q16_t *jleg, q16_t *joff)
{
    q16_t t[3] = { toq(center[0]), toq(center[1]), toq(o->center_n > 2 ? center[2] : 0.0) };
    if (o->wrist == 3) {
        wrist_planar_geom_t g;
        const q16_t pose[3] = { 0, 0, 0 };
        wrist_planar_nominal(&g);
        (void)wrist_jac_planar(&g, pose, jleg, NULL);
    } else {
        wrist_stewart_geom_t g;
        wrist_stewart_nominal(&g);
        (void)wrist_jac_stewart_geom(&g, jleg, NULL);
    }
    wrist_jac_task_offset(o->wrist, t, joff, NULL);
}

/* the shortest %g text that reads back as exactly x (q16 values are exact in binary64) */
static const char *num(double x, char *buf)
{
    for (int prec = 6; prec <= 17; prec++) {
        snprintf(buf, 32, "%.*g", prec, x);
        if (strtod(buf, NULL) == x) {
            break;
        }
    }
    return buf;
}

static void json_mat(FILE *f, const q16_t *a, int n)
{
    char nb[32];
    fputc('[', f);
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s[", i ? ", " : "");
        for (int k = 0; k < n; k++) {
            fprintf(f, "%s%s", k ? ", " : "", num(tod(a[i * n + k]), nb));
        }
        fputc(']', f);
    }
    fputc(']', f);
}

static void json_vec(FILE *f, const q16_t *a, int n)
{
    char nb[32];
    fputc('[', f);
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s%s", i ? ", " : "", num(tod(a[i]), nb));
    }
    fputc(']', f);
}

static void json_dm(FILE *f, const q16_t m[WRIST_N_MAX][WRIST_N_MAX], int n)
{
    char nb[32];
    fputc('[', f);
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s[", i ? ", " : "");
        for (int k = 0; k < n; k++) {
            fprintf(f, "%s%s", k ? ", " : "", num(tod(m[i][k]), nb));
        }
        fputc(']', f);
    }
    fputc(']', f);
}

static void print_mat(const char *name, const q16_t *a, int n)
{
    for (int i = 0; i < n; i++) {
        printf("%-10s", i == 0 ? name : "");
        for (int k = 0; k < n; k++) {
            printf(" %10.4f", tod(a[i * n + k]));
        }
        printf("\n");
    }
}

static int design(const opts_t *o)
{
    const int n = o->wrist;
    if (n != 3 && n != 6) {   /* the parser allows only these: a local guard for at[36] */
        fprintf(stderr, "accdesign: --wrist: %d legs (allowed: planar3, stewart6)\n", n);
        return EXIT_BADINPUT;
    }
    q16_t jleg[36], joff[36], at[36];
    jac_for(o, o->center, jleg, joff);
    for (int i = 0; i < n * n; i++) {
        at[i] = toq(o->task[i]);
    }
    /* the q16 rounding keeps a symmetric input symmetric (same value -> same q16) */
    wrist_design_t d;
    fix_sat_t sat = { 0 };
    const wrist_reason_t r = wrist_design(jleg, joff, at, n, &d, &sat);
    char why[512] = "";
    if (r != WRIST_OK) {
        reason_text(&d, why, sizeof why);
    }
    const int have_aj = r == WRIST_OK || r == WRIST_NOT_DOMINANT;
    if (o->json) {
        printf("{\"wrist\": \"%s\", \"n\": %d, \"center\": [%.10g, %.10g%s", n == 3 ? "planar3" : "stewart6", n,
               o->center[0], o->center[1], n == 6 ? ", " : "");
        if (n == 6) {
            printf("%.10g", o->center_n > 2 ? o->center[2] : 0.0);
        }
        printf("], \"At\": ");
        json_mat(stdout, at, n);
        printf(", \"Aj\": ");
        if (have_aj) {
            json_mat(stdout, d.aj, n);
        } else {
            printf("null");
        }
        printf(", \"dominant\": %s, \"margins\": ", d.dominant ? "true" : "false");
        if (have_aj) {
            json_vec(stdout, d.margins, n);
        } else {
            printf("null");
        }
        if (d.dominant) {
            printf(", \"dampers\": {\"own\": ");
            json_vec(stdout, d.dampers.own, n);
            printf(", \"parallel\": ");
            json_dm(stdout, d.dampers.parallel, n);
            printf(", \"cross\": ");
            json_dm(stdout, d.dampers.cross, n);
            printf("}, \"basis_coeffs\": ");
            json_vec(stdout, d.alpha, n * n);
        } else {
            printf(", \"dampers\": null, \"basis_coeffs\": null, \"reason\": \"%s\"", why);
            if (r == WRIST_NOT_DOMINANT) {
                char nb[32];
                printf(", \"failing_row\": %d, \"deficit\": %s", d.why.row + 1, num(tod(d.why.deficit), nb));
            }
        }
        printf(", \"saturations\": %u}\n", (unsigned)sat.count);
    } else {
        if (n == 3) {
            printf("wrist planar3, task frame at (%g, %g) m\n", o->center[0], o->center[1]);
        } else {
            printf("wrist stewart6, task frame at (%g, %g, %g) m\n", o->center[0], o->center[1],
                   o->center_n > 2 ? o->center[2] : 0.0);
        }
        print_mat("A_t", at, n);
        if (have_aj) {
            print_mat("A_j", d.aj, n);
            printf("margins   ");
            for (int i = 0; i < n; i++) {
                printf(" %10.4f", tod(d.margins[i]));
            }
            printf("\n");
        }
        if (d.dominant) {
            printf("dominant: synthesizable. Damper accommodations, m/(N s) (eqs. 2-3):\n");
            for (int i = 0; i < n; i++) {
                printf("  a_%d = %.4f\n", i + 1, tod(d.dampers.own[i]));
            }
            for (int i = 0; i < n; i++) {
                for (int k = i + 1; k < n; k++) {
                    printf("  a_%d%d parallel = %.4f, cross = %.4f\n", i + 1, k + 1, tod(d.dampers.parallel[i][k]),
                           tod(d.dampers.cross[i][k]));
                }
            }
        } else {
            printf("refused: %s\n", why);
        }
    }
    if (r == WRIST_OK) {
        return 0;
    }
    if (r == WRIST_NOT_DOMINANT) {
        return EXIT_NOT_DOMINANT;
    }
    if (!o->json) {
        fprintf(stderr, "accdesign: %s\n", why);
    }
    return EXIT_BADINPUT;
}

/* ---- region (Fig. 10) ---------------------------------------------------------- */

static int region_cell(const opts_t *o, const q16_t *jleg, double tx, double ty)
{
    q16_t joff[9], at[9];
    const q16_t t[2] = { toq(tx), toq(ty) };
    wrist_jac_task_offset(3, t, joff, NULL);
    for (int k = 1; k <= GAMMA_STEPS; k++) {
        for (int i = 0; i < 9; i++) {
            at[i] = toq(o->task[i]);
        }
        at[o->g_index * 4] = toq(o->gamma_max * k / GAMMA_STEPS);
        wrist_design_t d;
        if (wrist_design(jleg, joff, at, 3, &d, NULL) != WRIST_OK) {
            return 0;
        }
    }
    return 1;
}

static void region_json(FILE *out, const opts_t *o, const q16_t *jleg, const wrist_planar_geom_t *g,
                        const char *inside, int count, double cell)
{
    const int N = o->grid;
    fprintf(out, "{\"wrist\": \"planar3\", \"task\": [");
    for (int k = 0; k < 3; k++) {
        if (k == o->g_index) {
            fprintf(out, "%s\"G\"", k ? ", " : "");
        } else {
            fprintf(out, "%s%.10g", k ? ", " : "", o->task[k * 4]);
        }
    }
    fprintf(out, "], \"gamma_max\": %.10g, \"gamma_samples\": %d, \"extent\": %.10g, \"grid\": %d, ",
            o->gamma_max, GAMMA_STEPS, o->extent, N);
    fprintf(out, "\"cells_inside\": %d, \"area\": %.6g, \"Jleg\": ", count, count * cell * cell);
    json_mat(out, jleg, 3);
    fprintf(out, ", \"base\": [");
    for (int i = 0; i < 3; i++) {
        fprintf(out, "%s[%.10g, %.10g]", i ? ", " : "", tod(g->b[i][0]), tod(g->b[i][1]));
    }
    fprintf(out, "], \"platform\": [");
    for (int i = 0; i < 3; i++) {
        fprintf(out, "%s[%.10g, %.10g]", i ? ", " : "", tod(g->p[i][0]), tod(g->p[i][1]));
    }
    fprintf(out, "], \"inside\": [");
    for (int iy = 0; iy < N; iy++) {
        fprintf(out, "%s\"", iy ? ", " : "");
        for (int ix = 0; ix < N; ix++) {
            fputc(inside[iy * N + ix] ? '1' : '0', out);
        }
        fputc('"', out);
    }
    fprintf(out, "]}\n");
}

static int region_png(const opts_t *o, const q16_t *jleg, const wrist_planar_geom_t *g, const char *inside,
                      int count, double cell)
{
    char repo[4096];
    if (!cli_find_repo("tools/plot_region.py", repo, sizeof repo)) {
        fprintf(stderr, "accdesign: --png needs tools/plot_region.py (not found next to the binary)\n");
        return EXIT_BADINPUT;
    }
    char tmpl[] = "/tmp/accdesign_region_XXXXXX";
    const int fd = mkstemp(tmpl);
    FILE *f = fd >= 0 ? fdopen(fd, "w") : NULL;
    if (f == NULL) {
        fprintf(stderr, "accdesign: cannot create a temporary file: %s\n", strerror(errno));
        if (fd >= 0) {
            close(fd);
            unlink(tmpl);
        }
        return EXIT_BADINPUT;
    }
    region_json(f, o, jleg, g, inside, count, cell);
    if (fclose(f) != 0) {
        unlink(tmpl);
        fprintf(stderr, "accdesign: cannot write the temporary file %s\n", tmpl);
        return EXIT_BADINPUT;
    }
    char py[4200], script[4200];
    snprintf(py, sizeof py, "%s/.venv/bin/python", repo);
    snprintf(script, sizeof script, "%s/tools/plot_region.py", repo);
    char *const argv[] = { py, script, tmpl, (char *)o->png, NULL };
    const int rc = cli_run("accdesign", argv, NULL, 0, NULL);
    unlink(tmpl);
    if (rc != 0) {
        fprintf(stderr, "accdesign: plotting failed (%s %s JSON %s: %s %d)\n", py, script, o->png,
                rc < 0 ? "not started or killed," : "exit status", rc);
        return EXIT_BADINPUT;
    }
    return 0;
}

static int region(const opts_t *o)
{
    q16_t jleg[9], joff[9];
    const double zero[3] = { 0, 0, 0 };
    jac_for(o, zero, jleg, joff);
    wrist_planar_geom_t g;
    wrist_planar_nominal(&g);
    const int N = o->grid;
    char *inside = calloc((size_t)N * (size_t)N, 1);
    if (inside == NULL) {
        fprintf(stderr, "accdesign: out of memory\n");
        return EXIT_BADINPUT;
    }
    int count = 0, rc = 0;
    for (int iy = 0; iy < N; iy++) {
        for (int ix = 0; ix < N; ix++) {
            const double tx = -o->extent + 2.0 * o->extent * ix / (N - 1);
            const double ty = -o->extent + 2.0 * o->extent * iy / (N - 1);
            inside[iy * N + ix] = (char)region_cell(o, jleg, tx, ty);
            count += inside[iy * N + ix];
        }
    }
    const double cell = 2.0 * o->extent / (N - 1);
    if (o->json) {
        region_json(stdout, o, jleg, &g, inside, count, cell);
    }
    if (o->png != NULL) {
        rc = region_png(o, jleg, &g, inside, count, cell);
    }
    free(inside);
    if (rc == 0 && !o->json) {
        printf("region: A_t = diag(");
        for (int k = 0; k < 3; k++) {
            if (k == o->g_index) {
                printf("%sG", k ? ", " : "");
            } else {
                printf("%s%g", k ? ", " : "", o->task[k * 4]);
            }
        }
        printf("), G in (0, %g]: %d of %d centres in [-%g, %g]^2 m inside (area %.4g m^2)%s%s\n", o->gamma_max,
               count, N * N, o->extent, o->extent, count * cell * cell, o->png ? ", drawn to " : "",
               o->png ? o->png : "");
    }
    return rc;
}

int main(int argc, char **argv)
{
    opts_t o;
    memset(&o, 0, sizeof o);
    o.g_index = -1;
    o.gamma_max = 8.0;
    o.extent = 2.0;
    o.grid = 121;
    if (argc < 2) {
        return usage(stderr);
    }
    int rc = parse_flags(argc, argv, &o);
    if (rc == -1) {
        usage(stdout);
        return 0;
    }
    if (rc != 0) {
        return rc;
    }
    if (o.task_file != NULL) {
        if (o.have_task) {
            fprintf(stderr, "accdesign: --task and --task-matrix: give one of them\n");
            return EXIT_BADINPUT;
        }
        if ((rc = read_matrix(o.task_file, &o)) != 0) {
            return rc;
        }
    }
    if (o.wrist == 0) {
        fprintf(stderr, "accdesign: --wrist is required (allowed: planar3 or stewart6)\n");
        return EXIT_BADINPUT;
    }
    if (!o.have_task) {
        fprintf(stderr, "accdesign: --task d1,... or --task-matrix FILE is required\n");
        return EXIT_BADINPUT;
    }
    if (o.task_n != o.wrist) {
        fprintf(stderr, "accdesign: --task%s: %d x %d, but --wrist %s needs %d (allowed: %d values)\n",
                o.task_is_matrix ? "-matrix" : "", o.task_n, o.task_n, o.wrist == 3 ? "planar3" : "stewart6",
                o.wrist, o.wrist);
        return EXIT_BADINPUT;
    }
    if (o.region) {
        if (o.wrist != 3) {
            fprintf(stderr, "accdesign: region: --wrist stewart6 (allowed: planar3; the spatial region is a volume)\n");
            return EXIT_BADINPUT;
        }
        if (o.task_is_matrix || o.g_index < 0) {
            fprintf(stderr, "accdesign: region: --task needs one entry G, e.g. 3,1,G (eq. 19)\n");
            return EXIT_BADINPUT;
        }
        if (o.have_center) {
            fprintf(stderr, "accdesign: region: --center is what the region maps; leave it out\n");
            return EXIT_BADINPUT;
        }
        return region(&o);
    }
    if (o.g_index >= 0 || o.png != NULL) {
        fprintf(stderr, "accdesign: G and --png belong to 'accdesign region'\n");
        return EXIT_BADINPUT;
    }
    if (!o.have_center) {
        fprintf(stderr, "accdesign: --center tx,ty[,tz] is required (the task-frame origin, m)\n");
        return EXIT_BADINPUT;
    }
    if (o.wrist == 3 && o.center_n != 2) {
        fprintf(stderr, "accdesign: --center: planar3 takes tx,ty (2 values), got %d\n", o.center_n);
        return EXIT_BADINPUT;
    }
    return design(&o);
}
