/*
 * test_harmonic_label.c - firmware/harmonic/harmonic_label.c and the cost
 * limit of harmonic_relax_cost (harmonic_cost.h): learned obstacles applied
 * locally or by the resumable labelling, against an independent reference (a
 * breadth-first search from the goals written here), and the tick's cost limit.
 *
 * Checked:
 *  - after every learned obstacle (random clutter, 3000 cells learned over 60
 *    grids, wrapping and bounded axes), once any pending labelling has finished,
 *    the REACHED flags equal the BFS's reachability, both fields hold 1 exactly in
 *    obstacles and unreached cells, and the row kernels' run classes equal a fresh
 *    harmonic_kernel_runs; both ways happen (local updates and labellings);
 *  - a learned cell that cuts the only corridor: the labelling is spread over
 *    calls that each spend at most their cost, the relaxation waits meanwhile
 *    (the field is unchanged but for the new obstacle), and afterwards the far
 *    side is NO_PATH with phi exactly 1;
 *  - harmonic_relax_cost never spends more than its limit, and always progresses
 *    at the least limit; with a limit larger than any call needs it gives the
 *    field of harmonic_relax bit for bit; under a tight limit it converges to
 *    the same field within the tolerance;
 *  - no V-cycle and no multigrid rebuild under a cost limit.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "harmonic/harmonic_cost.h"
#include "harmonic/harmonic_internal.h"
#include "harmonic/harmonic_nav.h"

#define TICK_MIN(cols) HNAV_TICK_COST_MIN(cols)   /* the least limit a tick may have */

static harmonic_t g_h, g_ref;
static uint8_t g_seen[HARMONIC_MAX_CELLS];
static int32_t g_queue[HARMONIC_MAX_CELLS];
static uint8_t g_run[2][HARMONIC_MAX_CELLS];

static uint32_t g_rng = 12345u;
static uint32_t rnd(void)
{
    g_rng = g_rng * 1664525u + 1013904223u;
    return g_rng >> 8;
}

/* Reference: BFS from every goal through FREE cells (4-neighbours, wrap as the grid). */
static void bfs_reach(const harmonic_t *h, uint8_t *seen)
{
    const int32_t n = h->rows * h->cols;
    int32_t head = 0, tail = 0;
    for (int32_t i = 0; i < n; i++) {
        seen[i] = hcell_type(h->cell[i]) == HARMONIC_GOAL;
        if (seen[i]) {
            g_queue[tail++] = i;
        }
    }
    while (head < tail) {
        int32_t i = g_queue[head++];
        int32_t r = i / h->cols, c = i % h->cols;
        const int32_t dr[4] = { -1, 1, 0, 0 }, dc[4] = { 0, 0, -1, 1 };
        for (int k = 0; k < 4; k++) {
            int32_t rr = r + dr[k], cc = c + dc[k];
            if (rr < 0 || rr >= h->rows) {
                if ((h->wrap & HARMONIC_WRAP_Y) == 0u) {
                    continue;
                }
                rr = (rr + h->rows) % h->rows;
            }
            if (cc < 0 || cc >= h->cols) {
                if ((h->wrap & HARMONIC_WRAP_X) == 0u) {
                    continue;
                }
                cc = (cc + h->cols) % h->cols;
            }
            int32_t j = rr * h->cols + cc;
            if (!seen[j] && hcell_type(h->cell[j]) == HARMONIC_FREE) {
                seen[j] = 1;
                g_queue[tail++] = j;
            }
        }
    }
}

static void check_against_reference(harmonic_t *h)
{
    const int32_t n = h->rows * h->cols;
    bfs_reach(h, g_seen);
    for (int32_t i = 0; i < n; i++) {
        unsigned t = hcell_type(h->cell[i]);
        int reached = (h->cell[i] & HCELL_REACHED) != 0u;
        if (t != HARMONIC_OBSTACLE) {
            assert_int_equal(reached, g_seen[i]);
        }
        if (t == HARMONIC_OBSTACLE || (t == HARMONIC_FREE && !g_seen[i])) {
            assert_int_equal(h->phi_d[i], HQ30_ONE);
            assert_int_equal(h->phi_n[i], HQ30_ONE);
        }
        assert_int_equal(h->cell[i] & HCELL_NEWREACH, 0);
        assert_int_equal((h->cell[i] & HCELL_SOURCE) != 0u, i == h->source);
    }
    memcpy(g_run, h->run, sizeof g_run);
    harmonic_kernel_runs(h);
    assert_memory_equal(g_run[0], h->run[0], (size_t)n);
    assert_memory_equal(g_run[1], h->run[1], (size_t)n);
}

static void setup_grid(harmonic_t *h, int32_t rows, int32_t cols, uint8_t wrap, int clutter_pct)
{
    assert_int_equal(harmonic_init(h, rows, cols, wrap), FIX_OK);
    for (int32_t r = 0; r < rows; r++) {
        for (int32_t c = 0; c < cols; c++) {
            if ((int)(rnd() % 100) < clutter_pct) {
                (void)harmonic_set_cell(h, r, c, HARMONIC_OBSTACLE);
            }
        }
    }
    (void)harmonic_set_cell(h, rows / 2, cols - 2, HARMONIC_GOAL);
    (void)harmonic_set_cell(h, 1, 1, HARMONIC_FREE);
    (void)harmonic_set_source(h, 1, 1);
    harmonic_report_t rep;
    (void)harmonic_relax(h, 2000, &rep);        /* labels (setup), a little relaxation */
}

static void test_learned_cells_keep_the_reachability_exact(void **state)
{
    (void)state;
    int64_t local = 0, labellings = 0;
    for (int g = 0; g < 60; g++) {
        const int32_t rows = 12 + (int32_t)(rnd() % 40), cols = 12 + (int32_t)(rnd() % 40);
        setup_grid(&g_h, rows, cols, (uint8_t)(g % 4), 10 + g % 25);
        const int64_t relabels0 = g_h.relabels;
        for (int k = 0; k < 50; k++) {
            int32_t r = (int32_t)(rnd() % (uint32_t)rows), c = (int32_t)(rnd() % (uint32_t)cols);
            if (harmonic_get_cell(&g_h, r, c) != HARMONIC_FREE) {
                assert_int_equal(harmonic_add_obstacle(&g_h, r, c), FIX_EDOMAIN);
                continue;
            }
            assert_int_equal(harmonic_add_obstacle(&g_h, r, c), FIX_OK);
            harmonic_report_t rep;
            /* tick-sized calls until any labelling has finished */
            for (int t = 0; t < 10000 && (t == 0 || harmonic_label_pending(&g_h) || g_h.topo_dirty); t++) {
                (void)harmonic_relax_cost(&g_h, 4096, TICK_MIN(cols), &rep);
                assert_true(rep.cost <= TICK_MIN(cols));
            }
            assert_false(harmonic_label_pending(&g_h));
            check_against_reference(&g_h);
        }
        local += g_h.local_learns;
        labellings += g_h.relabels - relabels0;
    }
    print_message("learned: %lld local updates, %lld resumable labellings\n", (long long)local,
                  (long long)labellings);
    assert_true(local > 1000);       /* both paths were taken */
    assert_true(labellings > 20);
}

/* A corridor of one cell: learning its cell cuts the far side off. */
static void test_cut_corridor_spreads_the_labelling_then_no_path(void **state)
{
    (void)state;
    const int32_t R = 16, C = 32;
    assert_int_equal(harmonic_init(&g_h, R, C, 0), FIX_OK);
    for (int32_t r = 0; r < R; r++) {
        if (r != 8) {
            (void)harmonic_set_cell(&g_h, r, 16, HARMONIC_OBSTACLE);   /* a wall at column 16 */
        }
    }
    (void)harmonic_set_cell(&g_h, 8, 30, HARMONIC_GOAL);
    (void)harmonic_set_source(&g_h, 8, 2);
    (void)harmonic_set_solver(&g_h, HARMONIC_SOR);
    harmonic_report_t rep;
    (void)harmonic_relax(&g_h, 400000, &rep);
    assert_false(harmonic_cell_no_path(&g_h, 8 * C + 2));
    memcpy(&g_ref, &g_h, sizeof g_h);
    const int64_t work0 = g_h.work;

    assert_int_equal(harmonic_add_obstacle(&g_h, 8, 16), FIX_OK);   /* the door */
    assert_true(harmonic_label_pending(&g_h));
    assert_int_equal(g_h.phi_d[8 * C + 16], HQ30_ONE);
    const int64_t limit = TICK_MIN(C);
    int calls = 0;
    while (harmonic_label_pending(&g_h)) {
        (void)harmonic_relax_cost(&g_h, 4096, limit, &rep);
        assert_true(rep.cost <= limit);
        calls++;
        if (harmonic_label_pending(&g_h)) {
            /* waiting: no relaxation; a value differs from before only where the labelling's
             * last phase has already put the far side (unreached now) at exactly 1 */
            assert_int_equal(g_h.work, work0);
            bfs_reach(&g_h, g_seen);
            for (int32_t i = 0; i < R * C; i++) {
                if (g_h.phi_d[i] != g_ref.phi_d[i] || g_h.phi_n[i] != g_ref.phi_n[i]) {
                    assert_true(i == 8 * C + 16 || !g_seen[i]);
                    assert_int_equal(g_h.phi_d[i], HQ30_ONE);
                    assert_int_equal(g_h.phi_n[i], HQ30_ONE);
                }
            }
        }
        assert_true(calls < 1000);
    }
    print_message("labelling spread over %d calls of at most %lld\n", calls, (long long)limit);
    assert_true(calls > 3);
    check_against_reference(&g_h);
    assert_true(harmonic_cell_no_path(&g_h, 8 * C + 2));
    for (int32_t r = 0; r < R; r++) {
        for (int32_t c = 0; c < 16; c++) {
            assert_int_equal(g_h.phi_d[r * C + c], HQ30_ONE);
        }
    }
}

static void test_cost_limit_bounds_each_call_and_converges(void **state)
{
    (void)state;
    g_rng = 777u;
    setup_grid(&g_h, 64, 64, HARMONIC_WRAP_Y, 15);
    (void)harmonic_set_solver(&g_h, HARMONIC_SOR);
    (void)harmonic_set_tol(&g_h, 1 << 8);
    memcpy(&g_ref, &g_h, sizeof g_h);
    /* a limit that no call reaches: bit for bit harmonic_relax */
    harmonic_report_t rep, rref;
    for (int t = 0; t < 40; t++) {
        (void)harmonic_relax(&g_ref, 4096, &rref);
        (void)harmonic_relax_cost(&g_h, 4096, 100000000, &rep);
        assert_int_equal(rep.work, rref.work);
        assert_memory_equal(g_h.phi_d, g_ref.phi_d, sizeof(hq30_t) * 64 * 64);
        assert_memory_equal(g_h.phi_n, g_ref.phi_n, sizeof(hq30_t) * 64 * 64);
    }
    /* the least limit and a tick-sized one: never above, always some progress, converges */
    const int64_t limits[2] = { TICK_MIN(64), 36000 };
    for (int l = 0; l < 2; l++) {
        g_rng = 777u;
        setup_grid(&g_h, 64, 64, HARMONIC_WRAP_Y, 15);
        (void)harmonic_set_solver(&g_h, HARMONIC_SOR);
        (void)harmonic_set_tol(&g_h, 1 << 8);
        int converged = 0;
        int64_t calls = 0;
        while (!converged && calls < 2000000) {
            int64_t w0 = g_h.work;
            converged = harmonic_relax_cost(&g_h, 1 << 30, limits[l], &rep);
            assert_true(rep.cost <= limits[l]);
            assert_true(rep.cost > 0 || converged);
            assert_true(g_h.work > w0 || converged);
            calls++;
        }
        assert_true(converged);
        assert_int_equal(g_h.vcycles, 0);
        print_message("limit %lld: converged in %lld calls\n", (long long)limits[l], (long long)calls);
        /* the same field as the unlimited solve, within the stopping tolerance's reach: both
         * have residual <= tol; the difference of two such fields on this grid is bounded by
         * (measured) well under 2^18 LSB, a few parts in 10^4 */
        harmonic_t *ref = &g_ref;
        g_rng = 777u;
        setup_grid(ref, 64, 64, HARMONIC_WRAP_Y, 15);
        (void)harmonic_set_solver(ref, HARMONIC_SOR);
        (void)harmonic_set_tol(ref, 1 << 8);
        assert_true(harmonic_relax(ref, 1000000000, &rref));
        int64_t worst = 0;
        for (int32_t i = 0; i < 64 * 64; i++) {
            int64_t dd = (int64_t)g_h.phi_d[i] - ref->phi_d[i];
            dd = dd < 0 ? -dd : dd;
            worst = dd > worst ? dd : worst;
        }
        print_message("  worst |phi_D - phi_D(unlimited)| = %lld LSB\n", (long long)worst);
        assert_true(worst < (1 << 18));
    }
}

static void test_no_multigrid_under_a_cost_limit(void **state)
{
    (void)state;
    g_rng = 99u;
    setup_grid(&g_h, 64, 64, HARMONIC_WRAP_Y, 10);
    assert_int_equal(harmonic_set_solver(&g_h, HARMONIC_MULTIGRID), FIX_OK);
    harmonic_report_t rep;
    (void)harmonic_relax(&g_h, 100000000, &rep);       /* the start: V-cycles */
    assert_true(g_h.vcycles > 0);
    const int64_t vc = g_h.vcycles;
    assert_int_equal(harmonic_add_obstacle(&g_h, 20, 20), FIX_OK);
    assert_int_equal(g_h.mg_dirty, 1);
    for (int t = 0; t < 200; t++) {
        (void)harmonic_relax_cost(&g_h, 100000000, 36000, &rep);
        assert_true(rep.cost <= 36000);
    }
    assert_int_equal(g_h.vcycles, vc);
    assert_int_equal(g_h.mg_dirty, 1);                   /* not rebuilt inside the limit */
    check_against_reference(&g_h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_learned_cells_keep_the_reachability_exact),
        cmocka_unit_test(test_cut_corridor_spreads_the_labelling_then_no_path),
        cmocka_unit_test(test_cost_limit_bounds_each_call_and_converges),
        cmocka_unit_test(test_no_multigrid_under_a_cost_limit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
