/*
 * harmonic_bench.c - `harmonic bench`: Jacobi, SOR and multigrid timed on the maps/rooms_N
 * layout (harmonic_cli.h; the usage is in tools/cli/harmonic.c).
 */
#include "harmonic_cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* --- bench ------------------------------------------------------------------ */

/* Fixed benchmark map: the "rooms" layout of maps/rooms_N.map (four rooms
 * joined by doors, four boxes, a goal in the top-right room, the start in the
 * bottom-left one), scaled to n x n; generated here so the bench needs no
 * files (identical to the committed maps for n = 64, 128, 256). */
static int rf(double x, int n) { return (int)lround(x * n); }

static void rooms_box(int n, double r0, double r1, double c0, double c1, harmonic_cell_t t)
{
    for (int r = rf(r0, n); r < rf(r1, n); r++) {
        for (int c = rf(c0, n); c < rf(c1, n); c++) {
            harmonic_set_cell(&g_h, r, c, t);
        }
    }
}

static void bench_map(int n, double k)
{
    harmonic_init(&g_h, n, n, 0);
    int w = n / 32 > 1 ? n / 32 : 1;
    for (int q = 0; q < n; q++) {
        for (int d = rf(0.5, n) - w / 2; d < rf(0.5, n) - w / 2 + w; d++) {
            harmonic_set_cell(&g_h, q, d, HARMONIC_OBSTACLE);
            harmonic_set_cell(&g_h, d, q, HARMONIC_OBSTACLE);
        }
    }
    rooms_box(n, 0.20, 0.28, 0.45, 0.55, HARMONIC_FREE);
    rooms_box(n, 0.70, 0.78, 0.45, 0.55, HARMONIC_FREE);
    rooms_box(n, 0.45, 0.55, 0.15, 0.23, HARMONIC_FREE);
    rooms_box(n, 0.45, 0.55, 0.80, 0.88, HARMONIC_FREE);
    rooms_box(n, 0.10, 0.30, 0.12, 0.22, HARMONIC_OBSTACLE);
    rooms_box(n, 0.62, 0.70, 0.60, 0.90, HARMONIC_OBSTACLE);
    rooms_box(n, 0.65, 0.90, 0.20, 0.26, HARMONIC_OBSTACLE);
    rooms_box(n, 0.15, 0.25, 0.70, 0.80, HARMONIC_OBSTACLE);
    rooms_box(n, 0.08, 0.14, 0.86, 0.92, HARMONIC_GOAL);
    harmonic_set_cell(&g_h, rf(0.85, n), rf(0.10, n), HARMONIC_FREE);
    harmonic_set_source(&g_h, rf(0.85, n), rf(0.10, n));
    harmonic_set_k(&g_h, (hq30_t)llround(k * Q30));
}

int cmd_bench(int argc, char **argv)
{
    int sizes[8] = { 64, 128, 256 }, ns = 3, quick = 0, dump = 0, full = 0;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0) {
            quick = 1;
        } else if (strcmp(argv[i], "--full") == 0) {
            full = 1;   /* k = 0.98 at every size (Jacobi needs ~5 min at 256) */
        } else if (strcmp(argv[i], "--dump-map") == 0) {
            dump = 1;   /* print the first size's map and stop (checks the generator) */
        } else if (strcmp(argv[i], "--sizes") == 0 && i + 1 < argc) {
            ns = 0;
            char *s = argv[++i];
            while (*s && ns < 8) {
                char *end;
                long v = strtol(s, &end, 10);
                if (end == s || v < 8 || v > HARMONIC_MAX_DIM) {
                    return bad_value("--sizes", argv[i], "comma-separated sizes in [8, 256]");
                }
                sizes[ns++] = (int)v;
                s = *end == ',' ? end + 1 : end;
            }
        } else {
            fprintf(stderr, "harmonic: unknown bench flag '%s'\n", argv[i]);
            return usage(stderr);
        }
    }
    if (quick) {
        sizes[0] = 64;
        sizes[1] = 128;
        ns = 2;
    }
    if (dump) {
        bench_map(sizes[0], 1.0);
        for (int r = 0; r < sizes[0]; r++) {
            for (int c = 0; c < sizes[0]; c++) {
                int i = r * sizes[0] + c;
                harmonic_cell_t t = harmonic_get_cell(&g_h, r, c);
                putchar(i == g_h.source ? 'S' : t == HARMONIC_OBSTACLE ? '#' : t == HARMONIC_GOAL ? 'G' : '.');
            }
            putchar('\n');
        }
        return 0;
    }
    printf("harmonic bench: maps/rooms_N layout, tol 1e-6 (residual), one run per line;\n"
           "speedup = Jacobi seconds / solver seconds on the same map and k, measured in this run\n");
    printf("%-5s %-5s %-10s %9s %8s %12s %10s %9s\n", "size", "k", "solver", "sweeps", "vcycles", "sweep_equiv",
           "seconds", "speedup");
    const double ks[2] = { 1.0, 0.98 };
    for (int s = 0; s < ns; s++) {
        for (int q = 0; q < 2; q++) {
            if (q == 1 && !full && s > 0) {
                continue;   /* k = 0.98 only at the first size unless --full */
            }
            double tj = 0;
            for (int sv = 0; sv < 3; sv++) {
                bench_map(sizes[s], ks[q]);
                harmonic_set_solver(&g_h, (harmonic_solver_t)sv);
                harmonic_report_t rep;
                double t0 = now_s();
                harmonic_relax(&g_h, INT64_MAX / 4, &rep);
                double t = now_s() - t0;
                if (sv == 0) {
                    tj = t;
                }
                int nf = ks[q] < 1.0 ? 2 : 1;
                double cells = (double)sizes[s] * sizes[s] * nf;
                printf("%-5d %-5g %-10s %9d %8d %12.1f %10.4f %9.1f%s\n", sizes[s], ks[q],
                       harmonic_solver_name((harmonic_solver_t)sv), rep.sweeps, rep.vcycles, (double)rep.work / cells,
                       t, t > 0 ? tj / t : 0.0, rep.converged ? "" : "  (not converged)");
                fflush(stdout);
            }
        }
    }
    return 0;
}
