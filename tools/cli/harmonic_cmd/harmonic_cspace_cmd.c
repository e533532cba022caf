/*
 * harmonic_cspace_cmd.c - `harmonic cspace`: the arm's c-space from workspace primitives,
 * written as a MAP (harmonic_cli.h; the usage is in tools/cli/harmonic.c).
 */
#include "harmonic_cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hal/hal_num.h"
#include "harmonic/harmonic_cspace.h"

/* --- cspace ---------------------------------------------------------------- */

static q16_t q16d(double v) { return (q16_t)llround(v * 65536.0); }

int cmd_cspace(int argc, char **argv)
{
    static hcs_config_t cfg;
    hcs_config_default(&cfg);
    int rows = 64, cols = 64, have_start = 0, have_limits = 0;
    double start[2] = { 0, 0 }, lim[4] = { 0, 0, 0, 0 };
    double goal_ws[3] = { 0, 0, 0 }, goal_j[4] = { 0, 0, 0, 0 };
    int have_gws = 0, have_gj = 0;
    const char *out = NULL;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (i + 1 >= argc) {
            fprintf(stderr, "harmonic cspace: %s needs a value (or is unknown)\n", a);
            return EXIT_BADINPUT;
        }
        const char *v = argv[++i];
        double x[5];
        if (strcmp(a, "--rows") == 0 || strcmp(a, "--cols") == 0) {
            int32_t n;
            if (!hal_parse_int(v, 4, HARMONIC_MAX_DIM, &n)) {
                return bad_value(a, v, "an integer in [4, 256]");
            }
            *(strcmp(a, "--rows") == 0 ? &rows : &cols) = (int)n;
        } else if (strcmp(a, "--box") == 0) {
            if (!hal_parse_n(v, 4, -8.0, 8.0, x) || x[0] >= x[2] || x[1] >= x[3] || cfg.n_boxes >= HCS_MAX_BOXES) {
                return bad_value(a, v, "x0,y0,x1,y1 in metres with x0 < x1, y0 < y1 (at most 16 boxes)");
            }
            hcs_box_t b = { q16d(x[0]), q16d(x[1]), q16d(x[2]), q16d(x[3]) };
            cfg.boxes[cfg.n_boxes++] = b;
        } else if (strcmp(a, "--segment") == 0) {
            if (!hal_parse_n(v, 5, -8.0, 8.0, x) || x[4] < 0 || cfg.n_segs >= HCS_MAX_SEGMENTS) {
                return bad_value(a, v, "ax,ay,bx,by,radius in metres, radius >= 0 (at most 16)");
            }
            hcs_segment_t g = { q16d(x[0]), q16d(x[1]), q16d(x[2]), q16d(x[3]), q16d(x[4]) };
            cfg.segs[cfg.n_segs++] = g;
        } else if (strcmp(a, "--goal-ws") == 0) {
            if (!hal_parse_n(v, 3, -8.0, 8.0, goal_ws) || goal_ws[2] <= 0) {
                return bad_value(a, v, "x,y,radius in metres, radius > 0");
            }
            have_gws = 1;
        } else if (strcmp(a, "--goal-joint") == 0) {
            if (!hal_parse_n(v, 4, -8.0, 8.0, goal_j) || goal_j[0] > goal_j[1] || goal_j[2] > goal_j[3]) {
                return bad_value(a, v, "t1lo,t1hi,t3lo,t3hi in radians, lo <= hi");
            }
            have_gj = 1;
        } else if (strcmp(a, "--start") == 0) {
            if (!hal_parse_n(v, 2, -8.0, 8.0, start)) {
                return bad_value(a, v, "theta1,theta3 in radians");
            }
            have_start = 1;
        } else if (strcmp(a, "--det-min") == 0) {
            if (!hal_parse_n(v, 1, -8.0, 8.0, x) || x[0] < 0) {
                return bad_value(a, v, "a |det J| threshold in m^2, >= 0");
            }
            cfg.det_min = q16d(x[0]);
        } else if (strcmp(a, "--link-radius") == 0) {
            if (!hal_parse_n(v, 1, -8.0, 8.0, x) || x[0] < 0 || x[0] > 0.5) {
                return bad_value(a, v, "a radius in metres in [0, 0.5]");
            }
            cfg.link_radius[0] = cfg.link_radius[1] = q16d(x[0]);
        } else if (strcmp(a, "--limits") == 0) {
            if (!hal_parse_n(v, 4, -8.0, 8.0, lim) || lim[0] >= lim[1] || lim[2] >= lim[3]) {
                return bad_value(a, v, "lo1,hi1,lo3,hi3 in radians, lo < hi");
            }
            have_limits = 1;
        } else if (strcmp(a, "--out") == 0) {
            out = v;
        } else {
            fprintf(stderr, "harmonic cspace: unknown flag '%s'\n", a);
            return usage(stderr);
        }
    }
    if (have_limits) {
        cfg.wrap = 0;
        cfg.lo[0] = cfg.limit_lo[0] = q16d(lim[0]);
        cfg.hi[0] = cfg.limit_hi[0] = q16d(lim[1]);
        cfg.lo[1] = cfg.limit_lo[1] = q16d(lim[2]);
        cfg.hi[1] = cfg.limit_hi[1] = q16d(lim[3]);
    }
    harmonic_t *h = &g_h;
    harmonic_init(h, rows, cols, cfg.wrap);
    fix_sat_t sat = { 0 };
    int32_t nobs = hcs_build(h, &cfg, &sat);
    int32_t ngoal = 0;
    if (have_gj) {
        q16_t lo[2] = { q16d(goal_j[0]), q16d(goal_j[2]) }, hi[2] = { q16d(goal_j[1]), q16d(goal_j[3]) };
        ngoal += hcs_goal_joint(h, &cfg, lo, hi);
    }
    if (have_gws) {
        ngoal += hcs_goal_workspace(h, &cfg, q16d(goal_ws[0]), q16d(goal_ws[1]), q16d(goal_ws[2]), &sat);
    }
    int sr = -1, sc = -1;
    if (have_start) {
        q16_t th[2] = { q16d(start[0]), q16d(start[1]) }, y, x;
        if (hcs_theta_to_cell(&cfg, rows, cols, th, &y, &x) != FIX_OK) {
            fprintf(stderr, "harmonic cspace: --start outside the grid range\n");
            return EXIT_BADINPUT;
        }
        sr = (int)floor(y / 65536.0 + 0.5) % rows;
        sc = (int)floor(x / 65536.0 + 0.5) % cols;
        if (harmonic_get_cell(h, sr, sc) != HARMONIC_FREE) {
            fprintf(stderr, "harmonic cspace: the start configuration is in cell (%d, %d), which is %s\n", sr, sc,
                    harmonic_get_cell(h, sr, sc) == HARMONIC_GOAL ? "a goal" : "an obstacle");
            return EXIT_BADINPUT;
        }
    }
    FILE *f = out != NULL ? fopen(out, "w") : stdout;
    if (f == NULL) {
        fprintf(stderr, "harmonic: cannot write '%s': %s\n", out, strerror(errno));
        return EXIT_BADINPUT;
    }
    for (int r = 0; r < rows; r++) {
        for (int c = 0; c < cols; c++) {
            harmonic_cell_t t = harmonic_get_cell(h, r, c);
            fputc(r == sr && c == sc ? 'S' : t == HARMONIC_OBSTACLE ? '#' : t == HARMONIC_GOAL ? 'G' : '.', f);
        }
        fputc('\n', f);
    }
    if (out != NULL && fclose(f) != 0) {
        fprintf(stderr, "harmonic: cannot write '%s'\n", out);
        return EXIT_BADINPUT;
    }
    fprintf(stderr, "harmonic cspace: %d x %d (theta1 = columns over [%.4f, %.4f), theta3 = rows over [%.4f, %.4f)%s), "
            "%d obstacle cells, %d goal cells%s\n", rows, cols, cfg.lo[0] / 65536.0, cfg.hi[0] / 65536.0,
            cfg.lo[1] / 65536.0, cfg.hi[1] / 65536.0, cfg.wrap ? ", periodic: solve with --periodic xy" : "",
            nobs, ngoal, sat.count ? " (saturation events!)" : "");
    return 0;
}
