/*
 * harmonic - the harmonic map solver, built from the firmware's own module
 * (firmware/harmonic/). Not part of the core: stdio and double are fine here.
 *
 *   harmonic solve MAP [--k K] [--solver jacobi|sor|multigrid] [--tol T]
 *                      [--periodic x|y|xy] [--csv FILE] [--png FILE] [--json]
 *                      [--max-sweeps N] [--seeds N] [--omega W]
 *   harmonic bench [--quick] [--full] [--sizes 64,128,256]
 *   harmonic kernel MAP [--solver jacobi|gs|sor] [--k K] [--sweeps N] [--periodic x|y|xy]
 *     times Jacobi, SOR and multigrid to tol 1e-6 on the maps/rooms_N layout
 *     (k = 1 at every size, k = 0.98 at the first size; --full: at all) and
 *     prints the speed-up over Jacobi measured in the same run
 *   harmonic cspace [--rows N] [--cols N] [--box x0,y0,x1,y1]... [--segment ax,ay,bx,by,r]...
 *                   [--goal-ws x,y,r] [--goal-joint a0,a1,b0,b1] [--start t1,t3]
 *                   [--det-min D] [--link-radius R] [--limits lo1,hi1,lo3,hi3] [--out FILE]
 *     writes the arm's c-space (theta1 = columns, theta3 = rows) as a MAP
 *     (metres, radians; without --limits both axes span [-pi, pi) and wrap:
 *     solve it with --periodic xy).
 *
 * MAP: one text row per grid row, '#' obstacle, 'G' goal, 'S' start (free),
 * '.' free; rows of equal length; LF or CRLF line ends. Anything else is an
 * error naming the line and column.
 *
 * Exit status: 0 success, 4 the map has an S and no path exists from it
 * (its free component holds no goal), 2 bad input (flags, map, files).
 * See docs/harmonic_field_solver.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "harmonic/harmonic.h"
#include "harmonic/harmonic_cspace.h"
#include "hal/hal_num.h"
#include "lib/cli_util.h"
#include "lib/map_parse.h"
#include "harmonic_cmd/harmonic_cli.h"

#define STEP_Q16 16384        /* streamline step 0.25 cell */

harmonic_t g_h;               /* ~1 MiB: static storage, not on the stack */

typedef struct {
    const char *map;
    double k;
    harmonic_solver_t solver;
    double tol;
    uint8_t wrap;
    const char *csv, *png;
    int json;
    double max_sweeps;
    int seeds;
    double omega;           /* 0: the module's choice */
} opts_t;

double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

int usage(FILE *f)
{
    fprintf(f,
            "usage: harmonic solve MAP [--k K] [--solver jacobi|sor|multigrid] [--tol T]\n"
            "                          [--periodic x|y|xy] [--csv FILE] [--png FILE] [--json]\n"
            "                          [--max-sweeps N] [--seeds N] [--omega W]\n"
            "       harmonic bench [--quick] [--full] [--sizes N,N,...]\n"
            "       harmonic kernel MAP [--solver jacobi|gs|sor] [--k K] [--sweeps N] [--periodic x|y|xy]\n"
            "       harmonic cspace [--rows N] [--cols N] [--box x0,y0,x1,y1]... [--segment ax,ay,bx,by,r]...\n"
            "                       [--goal-ws x,y,r] [--goal-joint a0,a1,b0,b1] [--start t1,t3] [--det-min D]\n"
            "                       [--link-radius R] [--limits lo1,hi1,lo3,hi3] [--out FILE]\n"
            "MAP rows: '#' obstacle, 'G' goal, 'S' start, '.' free. Exit: 0 ok, 4 no path from S, 2 bad input.\n");
    return EXIT_BADINPUT;
}

int bad_value(const char *flag, const char *val, const char *allowed)
{
    fprintf(stderr, "harmonic: bad value '%s' for %s (allowed: %s)\n", val, flag, allowed);
    return EXIT_BADINPUT;
}

/* A JSON string literal of s (quotes, backslashes and control bytes escaped). */
static void json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s != '\0'; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') {
            fprintf(f, "\\%c", ch);
        } else if (ch < 0x20) {
            fprintf(f, "\\u%04x", ch);
        } else {
            fputc(ch, f);
        }
    }
    fputc('"', f);
}

/* --- map ------------------------------------------------------------------ */

/* Read MAP and parse it into g_h (lib/map_parse.h). Returns 0 or prints an error
 * "MAP:LINE:COL: ..." and returns EXIT_BADINPUT. */
static int load_map(const char *path, uint8_t wrap, mapinfo_t *mi)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "harmonic: cannot open map '%s': %s\n", path, strerror(errno));
        return EXIT_BADINPUT;
    }
    static char buf[MAP_TEXT_MAX + 1];
    size_t n = fread(buf, 1, MAP_TEXT_MAX, f);
    int more = !feof(f);
    (void)fclose(f);   /* read-only stream: nothing to lose */
    char err[512];
    if (map_parse(path, buf, n, more, wrap, &g_h, mi, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return EXIT_BADINPUT;
    }
    return 0;
}

/* --- geometry helpers (CLI side, double) ------------------------------------ */

/* Distance from point (y, x) (cells) to the nearest obstacle cell square or
 * bounded grid edge, wrapping periodic axes. */
static double clearance_at(const harmonic_t *h, double y, double x)
{
    int wy = (h->wrap & HARMONIC_WRAP_Y) != 0u, wx = (h->wrap & HARMONIC_WRAP_X) != 0u;
    double best = 1e30;
    if (!wy) {
        best = fmin(best, fmin(y + 0.5, (double)h->rows - 0.5 - y));
    }
    if (!wx) {
        best = fmin(best, fmin(x + 0.5, (double)h->cols - 0.5 - x));
    }
    int cy = (int)floor(y + 0.5), cx = (int)floor(x + 0.5);
    int maxr = h->rows > h->cols ? h->rows : h->cols;
    for (int rad = 0; rad <= maxr; rad++) {
        if ((double)rad - 1.0 > best) {
            break;
        }
        for (int dy = -rad; dy <= rad; dy++) {
            for (int dx = -rad; dx <= rad; dx++) {
                if (abs(dy) != rad && abs(dx) != rad) {
                    continue;
                }
                int r = cy + dy, c = cx + dx;
                if (wy) {
                    r = ((r % h->rows) + h->rows) % h->rows;
                } else if (r < 0 || r >= h->rows) {
                    continue;
                }
                if (wx) {
                    c = ((c % h->cols) + h->cols) % h->cols;
                } else if (c < 0 || c >= h->cols) {
                    continue;
                }
                if (harmonic_get_cell(h, r, c) != HARMONIC_OBSTACLE) {
                    continue;
                }
                double oy = (double)(cy + dy), ox = (double)(cx + dx);
                double ddy = fabs(y - oy) - 0.5, ddx = fabs(x - ox) - 0.5;
                ddy = ddy < 0 ? 0 : ddy;
                ddx = ddx < 0 ? 0 : ddx;
                double d = sqrt(ddy * ddy + ddx * ddx);
                if (d < best) {
                    best = d;
                }
            }
        }
    }
    return best;
}

/* --- solve ------------------------------------------------------------------ */

static uint32_t g_cells[4 * HARMONIC_MAX_CELLS];
static q16_t g_pts[2 * 4 * HARMONIC_MAX_CELLS];

static int write_csv(const char *path, const harmonic_t *h)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "harmonic: cannot write '%s': %s\n", path, strerror(errno));
        return EXIT_BADINPUT;
    }
    for (int r = 0; r < h->rows; r++) {
        for (int c = 0; c < h->cols; c++) {
            fprintf(f, "%s%.10f", c ? "," : "", harmonic_cell_phi(h, r * h->cols + c) / Q30);
        }
        fputc('\n', f);
    }
    if (fclose(f) != 0) {
        fprintf(stderr, "harmonic: cannot write '%s'\n", path);
        return EXIT_BADINPUT;
    }
    return 0;
}

static void json_path_pts(FILE *f, const harmonic_path_t *p)
{
    int n = p->n_pts < p->pts_cap ? p->n_pts : p->pts_cap;
    fputc('[', f);
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s[%.4f,%.4f]", i ? "," : "", p->pts[2 * i] / 65536.0, p->pts[2 * i + 1] / 65536.0);
    }
    fputc(']', f);
}

static int write_png(const opts_t *o, const harmonic_t *h, const mapinfo_t *mi, const harmonic_path_t *path,
                     harmonic_status_t pst, double clearance)
{
    char repo[4096];
    if (!cli_find_repo("tools/plot_field.py", repo, sizeof repo)) {
        fprintf(stderr, "harmonic: --png needs tools/plot_field.py (not found next to the binary)\n");
        return EXIT_BADINPUT;
    }
    char tmpl[] = "/tmp/harmonic_plot_XXXXXX";
    int fd = mkstemp(tmpl);
    if (fd < 0) {
        fprintf(stderr, "harmonic: cannot create a temporary file: %s\n", strerror(errno));
        return EXIT_BADINPUT;
    }
    FILE *f = fdopen(fd, "w");
    if (f == NULL) {
        fprintf(stderr, "harmonic: cannot open the temporary file %s: %s\n", tmpl, strerror(errno));
        close(fd);
        unlink(tmpl);
        return EXIT_BADINPUT;
    }
    fprintf(f, "{\"rows\":%d,\"cols\":%d,\"k\":%.6g,\"solver\":\"%s\",\"wrap\":%u,\"map\":", h->rows, h->cols, o->k,
            harmonic_solver_name(o->solver), (unsigned)h->wrap);
    json_str(f, o->map);
    fputc(',', f);
    fprintf(f, "\"cells\":[");
    for (int i = 0; i < h->rows * h->cols; i++) {
        int t = (int)harmonic_get_cell(h, i / h->cols, i % h->cols);
        if (harmonic_cell_no_path(h, i)) {
            t = 3;
        }
        fprintf(f, "%s%d", i ? "," : "", t);
    }
    fprintf(f, "],\"phi\":[");
    for (int i = 0; i < h->rows * h->cols; i++) {
        fprintf(f, "%s%.10g", i ? "," : "", harmonic_cell_phi(h, i) / Q30);
    }
    fprintf(f, "],\"streamlines\":[");
    /* seeds on a lattice of free reached cells */
    int nseed = o->seeds;
    int first = 1;
    static q16_t spts[2 * 4 * HARMONIC_MAX_CELLS];
    if (nseed > 0) {
        int step = (h->rows > h->cols ? h->rows : h->cols) / nseed;
        step = step < 2 ? 2 : step;
        for (int r = step / 2; r < h->rows; r += step) {
            for (int c = step / 2; c < h->cols; c += step) {
                int i = r * h->cols + c;
                if (harmonic_get_cell(h, r, c) != HARMONIC_FREE || harmonic_cell_no_path(h, i)) {
                    continue;
                }
                harmonic_path_t sp = { NULL, 0, 0, spts, 4 * HARMONIC_MAX_CELLS, 0, 0, 0 };
                harmonic_streamline(h, (q16_t)(r * 65536), (q16_t)(c * 65536), STEP_Q16,
                                    4 * h->rows * h->cols + 100, &sp);
                fprintf(f, "%s", first ? "" : ",");
                first = 0;
                json_path_pts(f, &sp);
            }
        }
    }
    fprintf(f, "]");
    if (mi->sr >= 0) {
        fprintf(f, ",\"start\":[%d,%d],\"path_status\":\"%s\",\"clearance\":%.4f,\"path\":", mi->sr, mi->sc,
                harmonic_status_name(pst), clearance);
        json_path_pts(f, path);
    }
    fprintf(f, "}\n");
    if (fclose(f) != 0) {   /* a short write would hand the plotter a truncated file */
        fprintf(stderr, "harmonic: cannot write the temporary file %s: %s\n", tmpl, strerror(errno));
        unlink(tmpl);
        return EXIT_BADINPUT;
    }
    /* exec, not system(): no shell, so any file name is passed as it is */
    char py[4200], script[4200];
    snprintf(py, sizeof py, "%s/.venv/bin/python", repo);
    snprintf(script, sizeof script, "%s/tools/plot_field.py", repo);
    char *const args[] = { py, script, tmpl, (char *)o->png, NULL };
    int rc = cli_run("harmonic", args, NULL, 0, NULL);
    unlink(tmpl);
    if (rc != 0) {
        fprintf(stderr, "harmonic: plotting failed (%s %s %s %s)\n", py, script, tmpl, o->png);
        return EXIT_BADINPUT;
    }
    return 0;
}

static int is_value_flag(const char *a)
{
    static const char *const flags[] = { "--k", "--solver", "--tol", "--periodic", "--csv", "--png",
                                         "--max-sweeps", "--seeds", "--omega" };
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; i++) {
        if (strcmp(a, flags[i]) == 0) {
            return 1;
        }
    }
    return 0;
}

static int cmd_solve(int argc, char **argv)
{
    opts_t o = { NULL, 0.98, HARMONIC_MULTIGRID, 1e-6, 0, NULL, NULL, 0, 1e6, 16, 0 };
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        (void)has;
        if (a[0] != '-' || a[1] == '\0') {
            if (o.map != NULL) {
                fprintf(stderr, "harmonic: unexpected argument '%s' (one MAP only)\n", a);
                return EXIT_BADINPUT;
            }
            o.map = a;
        } else if (strcmp(a, "--json") == 0) {
            o.json = 1;
        } else if (!has && is_value_flag(a)) {
            fprintf(stderr, "harmonic: %s needs a value\n", a);
            return EXIT_BADINPUT;
        } else if (strcmp(a, "--k") == 0) {
            const char *v = argv[++i];
            if (!hal_parse_double(v, &o.k) || o.k < 0 || o.k > 1) {
                return bad_value(a, v, "a number in [0, 1]");
            }
        } else if (strcmp(a, "--solver") == 0) {
            const char *v = argv[++i];
            if (strcmp(v, "jacobi") == 0) {
                o.solver = HARMONIC_JACOBI;
            } else if (strcmp(v, "sor") == 0) {
                o.solver = HARMONIC_SOR;
            } else if (strcmp(v, "multigrid") == 0) {
                o.solver = HARMONIC_MULTIGRID;
            } else {
                return bad_value(a, v, "jacobi, sor, multigrid");
            }
        } else if (strcmp(a, "--tol") == 0) {
            const char *v = argv[++i];
            if (!hal_parse_double(v, &o.tol) || o.tol < 1.0 / Q30 || o.tol > 1) {
                return bad_value(a, v, "a number in [9.4e-10, 1] (>= one Q1.30 LSB)");
            }
        } else if (strcmp(a, "--periodic") == 0) {
            const char *v = argv[++i];
            if (strcmp(v, "x") == 0) {
                o.wrap = HARMONIC_WRAP_X;
            } else if (strcmp(v, "y") == 0) {
                o.wrap = HARMONIC_WRAP_Y;
            } else if (strcmp(v, "xy") == 0 || strcmp(v, "yx") == 0) {
                o.wrap = HARMONIC_WRAP_X | HARMONIC_WRAP_Y;
            } else {
                return bad_value(a, v, "x (columns wrap), y (rows wrap), xy");
            }
        } else if (strcmp(a, "--csv") == 0) {
            o.csv = argv[++i];
        } else if (strcmp(a, "--png") == 0) {
            o.png = argv[++i];
        } else if (strcmp(a, "--max-sweeps") == 0) {
            const char *v = argv[++i];
            if (!hal_parse_double(v, &o.max_sweeps) || o.max_sweeps < 1 || o.max_sweeps > 1e12) {
                return bad_value(a, v, "a number of sweep equivalents in [1, 1e12]");
            }
        } else if (strcmp(a, "--omega") == 0) {
            const char *v = argv[++i];
            if (!hal_parse_double(v, &o.omega) || o.omega < 1 || o.omega >= 2) {
                return bad_value(a, v, "an SOR relaxation factor in [1, 2)");
            }
        } else if (strcmp(a, "--seeds") == 0) {
            const char *v = argv[++i];
            double s;
            if (!hal_parse_double(v, &s) || s < 0 || s > 64 || s != floor(s)) {
                return bad_value(a, v, "an integer in [0, 64] (streamline seeds per side in the PNG)");
            }
            o.seeds = (int)s;
        } else {
            fprintf(stderr, "harmonic: unknown flag '%s'\n", a);
            return usage(stderr);
        }
    }
    if (o.map == NULL) {
        fprintf(stderr, "harmonic: solve needs a MAP file\n");
        return usage(stderr);
    }
    mapinfo_t mi;
    int rc = load_map(o.map, o.wrap, &mi);
    if (rc != 0) {
        return rc;
    }
    harmonic_t *h = &g_h;
    hq30_t kq = (hq30_t)llround(o.k * Q30);
    hq30_t tq = (hq30_t)llround(o.tol * Q30);
    harmonic_set_k(h, kq);
    harmonic_set_tol(h, tq < 1 ? 1 : tq);
    harmonic_set_solver(h, o.solver);
    if (o.omega > 0) {
        harmonic_set_omega(h, (int32_t)llround(o.omega * 16777216.0));
    }
    int nf = (kq > 0) + (kq < HQ30_ONE);
    double cells = (double)mi.rows * mi.cols;
    double cap = o.max_sweeps * cells * nf;
    int64_t budget = cap > 9e18 ? INT64_MAX : (int64_t)cap;
    harmonic_report_t rep;
    double t0 = now_s();
    int conv = harmonic_relax(h, budget, &rep);
    double secs = now_s() - t0;
    double sweq = (double)rep.work / (cells * nf);
    /* the exact residual now (rep.residual is that of the last check pass,
     * which a run stopped by --max-sweeps may never have reached) */
    double resid = harmonic_residual(h) / Q30;
    if (!conv) {
        fprintf(stderr, "harmonic: not converged after %.0f sweep equivalents (residual %.3g > tol %.3g); "
                "raise --max-sweeps or use --solver multigrid\n", sweq, resid, o.tol);
    }
    if (mi.sr < 0 && kq < HQ30_ONE && mi.ngoals > 0) {
        fprintf(stderr, "harmonic: note: the map has no S, so the Neumann field has no source and is 0 "
                "wherever a goal is reachable: phi = k phi_D%s\n", kq == 0 ? " = 0 (no gradient at k = 0)" : "");
    }

    /* start: lookup and streamline */
    hq30_t sphi = HQ30_ONE, sg[2] = { 0, 0 };
    harmonic_status_t sst = HARMONIC_OK, pst = HARMONIC_OK;
    harmonic_path_t path = { g_cells, 4 * HARMONIC_MAX_CELLS, 0, g_pts, 4 * HARMONIC_MAX_CELLS, 0, 0, 0 };
    int no_path = 0;
    double clearance = -1;
    if (mi.sr >= 0) {
        q16_t y = (q16_t)(mi.sr * 65536), x = (q16_t)(mi.sc * 65536);
        sst = harmonic_sample(h, y, x, &sphi, sg);
        no_path = sst == HARMONIC_NO_PATH;
        pst = harmonic_streamline(h, y, x, STEP_Q16, 4 * mi.rows * mi.cols + 100, &path);
        int np = path.n_pts < path.pts_cap ? path.n_pts : path.pts_cap;
        clearance = 1e30;
        for (int i = 0; i < np; i++) {
            double c = clearance_at(h, path.pts[2 * i] / 65536.0, path.pts[2 * i + 1] / 65536.0);
            clearance = c < clearance ? c : clearance;
        }
    }
    int path_found = mi.sr >= 0 && pst == HARMONIC_AT_GOAL;

    if (o.csv != NULL && (rc = write_csv(o.csv, h)) != 0) {
        return rc;
    }
    if (o.png != NULL && (rc = write_png(&o, h, &mi, &path, pst, clearance)) != 0) {
        return rc;
    }

    const char *wrapname = o.wrap == 0 ? "" : o.wrap == HARMONIC_WRAP_X ? "x" : o.wrap == HARMONIC_WRAP_Y ? "y" : "xy";
    if (o.json) {
        printf("{\"map\":");
        json_str(stdout, o.map);
        printf(",\"rows\":%d,\"cols\":%d,\"periodic\":\"%s\",\"solver\":\"%s\",\"k\":%.6g,\"tol\":%.6g,", mi.rows,
               mi.cols, wrapname, harmonic_solver_name(o.solver), kq / Q30, o.tol);
        if (o.solver == HARMONIC_MULTIGRID) {
            printf("\"sweeps\":%.2f,\"vcycles\":%d,", sweq, rep.vcycles);
        } else {
            printf("\"sweeps\":%d,\"vcycles\":0,", rep.sweeps);
        }
        printf("\"sweep_equivalent\":%.2f,\"work\":%lld,\"residual\":%.6g,\"converged\":%s,\"seconds\":%.6f,"
               "\"saturations\":%u,\"clamps\":%lld,\"goals\":%d",
               sweq, (long long)rep.work, resid, conv ? "true" : "false", secs, h->sat.count,
               (long long)h->clamps, mi.ngoals);
        if (mi.sr >= 0) {
            printf(",\"start\":[%d,%d],\"start_phi\":%.12g,\"start_grad\":[%.6e,%.6e],\"no_path\":%s,"
                   "\"path_found\":%s,\"path_status\":\"%s\",\"path_length\":%.4f,\"min_clearance\":%.4f,"
                   "\"path_cells\":[",
                   mi.sr, mi.sc, sphi / Q30, sg[0] / Q30, sg[1] / Q30, no_path ? "true" : "false",
                   path_found ? "true" : "false", harmonic_status_name(pst), path.length / 65536.0, clearance);
            int nc = path.n_cells < path.cap ? path.n_cells : path.cap;
            for (int i = 0; i < nc; i++) {
                printf("%s[%u,%u]", i ? "," : "", path.cells[i] / (uint32_t)mi.cols, path.cells[i] % (uint32_t)mi.cols);
            }
            printf("]");
        }
        printf("}\n");
    } else {
        printf("%s: %d x %d%s%s, solver %s, k %.4g: %s after ", o.map, mi.rows, mi.cols, *wrapname ? " periodic " : "",
               wrapname, harmonic_solver_name(o.solver), kq / Q30, conv ? "converged" : "NOT converged");
        if (o.solver == HARMONIC_MULTIGRID) {
            printf("%d V-cycles (%.1f sweep equivalents)", rep.vcycles, sweq);
        } else {
            printf("%d sweeps", rep.sweeps);
        }
        printf(", residual %.3g, %.4f s\n", resid, secs);
        if (mi.sr >= 0) {
            if (no_path) {
                printf("start (%d, %d): NO_PATH (its component holds no goal: phi = 1, grad = 0)\n", mi.sr, mi.sc);
            } else {
                printf("start (%d, %d): phi %.9f, grad (%.3e, %.3e); streamline %s, %d cells, length %.2f, "
                       "min clearance %.3f cells\n",
                       mi.sr, mi.sc, sphi / Q30, sg[0] / Q30, sg[1] / Q30, harmonic_status_name(pst), path.n_cells,
                       path.length / 65536.0, clearance);
            }
        }
    }
    return no_path ? EXIT_NOPATH : 0;
}

/* --- kernel ----------------------------------------------------------------- */

/* harmonic kernel MAP [--solver jacobi|gs|sor] [--k K] [--sweeps N] [--periodic x|y|xy]
 * N full sweeps of one kernel on MAP (after the labelling, tol 1 LSB so that no
 * residual check runs), timed, beside N memcpy's of the same field(s); one JSON
 * line. The sweeps run inside kernel_sweeps() so that callgrind can count
 * exactly them: valgrind --tool=callgrind --toggle-collect=kernel_sweeps
 * (tools/hctools/bench_harmonic.py). */
static hq30_t g_copy[2][HARMONIC_MAX_CELLS];

__attribute__((noinline)) static void kernel_sweeps(harmonic_t *h, int64_t budget, harmonic_report_t *rep)
{
    harmonic_relax(h, budget, rep);
}

__attribute__((noinline)) static void kernel_memcpy(harmonic_t *h, int n, int nf)
{
    size_t bytes = (size_t)h->rows * h->cols * sizeof(hq30_t);
    for (int s = 0; s < n; s++) {
        for (int f = 0; f < nf; f++) {
            memcpy(g_copy[(s + f) & 1], f == 0 ? h->phi_d : h->phi_n, bytes);
            __asm__ volatile("" : : "r"(g_copy) : "memory");
        }
    }
}

static int cmd_kernel(int argc, char **argv)
{
    const char *map = NULL, *solver = "gs";
    double k = 1.0, sweeps = 20;
    uint8_t wrap = 0;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (a[0] != '-') {
            map = a;
        } else if (strcmp(a, "--solver") == 0 && v != NULL) {
            solver = argv[++i];
            if (strcmp(solver, "jacobi") != 0 && strcmp(solver, "gs") != 0 && strcmp(solver, "sor") != 0) {
                return bad_value(a, solver, "jacobi, gs (red-black Gauss-Seidel) or sor");
            }
        } else if (strcmp(a, "--k") == 0 && v != NULL) {
            if (!hal_parse_double(argv[++i], &k) || k < 0 || k > 1) {
                return bad_value(a, v, "a number in [0, 1]");
            }
        } else if (strcmp(a, "--sweeps") == 0 && v != NULL) {
            if (!hal_parse_double(argv[++i], &sweeps) || sweeps < 1 || sweeps > 1e6 || sweeps != floor(sweeps)) {
                return bad_value(a, v, "an integer in [1, 1000000]");
            }
        } else if (strcmp(a, "--periodic") == 0 && v != NULL) {
            i++;
            wrap = (uint8_t)((strchr(v, 'x') ? HARMONIC_WRAP_X : 0u) | (strchr(v, 'y') ? HARMONIC_WRAP_Y : 0u));
            if (wrap == 0u || strspn(v, "xy") != strlen(v)) {
                return bad_value(a, v, "x, y or xy");
            }
        } else {
            fprintf(stderr, "harmonic: unknown or incomplete kernel flag '%s'\n", a);
            return usage(stderr);
        }
    }
    if (map == NULL) {
        fprintf(stderr, "harmonic: kernel needs a MAP file\n");
        return usage(stderr);
    }
    mapinfo_t mi;
    int rc = load_map(map, wrap, &mi);
    if (rc != 0) {
        return rc;
    }
    harmonic_t *h = &g_h;
    hq30_t kq = (hq30_t)llround(k * Q30);
    harmonic_set_k(h, kq);
    harmonic_set_tol(h, 1);
    harmonic_set_solver(h, strcmp(solver, "jacobi") == 0 ? HARMONIC_JACOBI : HARMONIC_SOR);
    if (strcmp(solver, "gs") == 0) {
        harmonic_set_omega(h, 1 << 24);
    }
    harmonic_report_t rep;
    harmonic_relax(h, 1, &rep);   /* labels; one visit */
    harmonic_reset_field(h);
    int nf = (kq > 0) + (kq < HQ30_ONE);
    int64_t cells = (int64_t)mi.rows * mi.cols;
    int64_t relaxed = 0;
    for (int64_t i = 0; i < cells; i++) {
        int fr = harmonic_get_cell(h, (int32_t)(i / mi.cols), (int32_t)(i % mi.cols)) == HARMONIC_FREE &&
                 !harmonic_cell_no_path(h, (int32_t)i);
        relaxed += (kq > 0 && fr) + (kq < HQ30_ONE && fr && i != h->source);
    }
    int n = (int)sweeps;
    double t0 = now_s();
    kernel_sweeps(h, (int64_t)n * cells * nf, &rep);
    double ts = now_s() - t0;
    t0 = now_s();
    kernel_memcpy(h, n, nf);
    double tm = now_s() - t0;
    double upd = (double)relaxed * n;
    printf("{\"map\":");
    json_str(stdout, map);
    printf(",\"rows\":%d,\"cols\":%d,\"solver\":\"%s\",\"k\":%.6g,\"fields\":%d,\"sweeps\":%d,"
           "\"completed_sweeps\":%d,\"relaxed_cells\":%lld,\"updates\":%.0f,\"seconds\":%.6f,"
           "\"updates_per_s\":%.6g,\"memcpy_seconds\":%.6f,\"memcpy_cells_per_s\":%.6g,\"clamps\":%lld}\n",
           mi.rows, mi.cols, solver, k, nf, n, rep.sweeps, (long long)relaxed, upd, ts, ts > 0 ? upd / ts : 0.0, tm,
           tm > 0 ? (double)cells * n * nf / tm : 0.0, (long long)h->clamps);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        return usage(stderr);
    }
    for (int i = 1; i < argc; i++) {           /* --help anywhere: `harmonic solve --help` */
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage(stdout);
            return 0;
        }
    }
    if (strcmp(argv[1], "solve") == 0) {
        return cmd_solve(argc - 2, argv + 2);
    }
    if (strcmp(argv[1], "bench") == 0) {
        return cmd_bench(argc - 2, argv + 2);
    }
    if (strcmp(argv[1], "cspace") == 0) {
        return cmd_cspace(argc - 2, argv + 2);
    }
    if (strcmp(argv[1], "kernel") == 0) {
        return cmd_kernel(argc - 2, argv + 2);
    }
    fprintf(stderr, "harmonic: unknown command '%s' (solve, bench, cspace, kernel)\n", argv[1]);
    return usage(stderr);
}
