/*
 * test_sim_cmdq.c - the commands in flight of --command-delay: lockstep FIFO order for every
 * delay, the realtime "newest due" rule, ordering with out-of-order and duplicate answers,
 * overflow, reset.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "../../sim/sim_cmdq.h"

/* The torque of the answer to state n in these tests: distinct per n and joint. */
static void tau_of(int64_t n, double tau[2])
{
    tau[0] = 1.0 + (double)n;
    tau[1] = -0.5 * (double)n;
}

/* Lockstep: period n pushes the answer to state n, then takes n - N. For every N in [0, 10]:
 * nothing during periods 0 .. N-1 (zero torque), then exactly the answer to n - N, and the
 * queue never holds more than N entries after the take. */
static void test_lockstep_applies_the_answer_to_state_n_minus_n(void **state)
{
    (void)state;
    for (int N = 0; N <= SIM_CMDQ_MAX_DELAY; N++) {
        sim_cmdq_t q;
        memset(&q, 0x5a, sizeof(q));
        sim_cmdq_reset(&q);
        q.dropped = 0;
        for (int64_t n = 0; n < 200; n++) {
            double tau[2];
            tau_of(n, tau);
            assert_int_equal(sim_cmdq_push(&q, n, tau, 0.0), 0);
            sim_cmdq_entry_t e;
            const int got = sim_cmdq_take(&q, n - N, &e);
            if (n < N) {
                assert_int_equal(got, 0);
            } else {
                assert_int_equal(got, 1);
                double want[2];
                tau_of(n - N, want);
                assert_true(e.state_seq == n - N);
                assert_true(e.tau[0] == want[0] && e.tau[1] == want[1]);
            }
            assert_true(sim_cmdq_count(&q) == (n < N ? (int)n + 1 : N));
        }
        assert_true(q.dropped == 0);
    }
}

/* Realtime: the newest pushed of the due entries wins; entries for later states stay queued,
 * in order; a due entry pushed after a later one is still taken when due. */
static void test_realtime_takes_the_newest_due_and_keeps_later_states(void **state)
{
    (void)state;
    sim_cmdq_t q;
    sim_cmdq_reset(&q);
    q.dropped = 0;
    const double a[2] = {1.0, 1.0}, b[2] = {2.0, 2.0}, c[2] = {3.0, 3.0}, d[2] = {4.0, 4.0};
    sim_cmdq_push(&q, 5, a, 0.10);
    sim_cmdq_push(&q, 6, b, 0.11);
    sim_cmdq_push(&q, 6, c, 0.12); /* a second answer to state 6 (two ticks on one state) */
    sim_cmdq_push(&q, 4, d, 0.13); /* late, older state */
    sim_cmdq_entry_t e;
    memset(&e, 0, sizeof(e));
    assert_int_equal(sim_cmdq_take(&q, 3, &e), 0); /* nothing due yet */
    assert_true(e.tau[0] == 0.0);                 /* untouched */
    assert_int_equal(sim_cmdq_count(&q), 4);
    assert_int_equal(sim_cmdq_take(&q, 5, &e), 1); /* 5 and the late 4 are due: 4 is newer */
    assert_true(e.state_seq == 4 && e.tau[0] == 4.0 && e.t_arrival == 0.13);
    assert_int_equal(sim_cmdq_count(&q), 2);
    assert_int_equal(sim_cmdq_take(&q, 5, &e), 0); /* taken entries are gone */
    assert_int_equal(sim_cmdq_take(&q, 6, &e), 1); /* both answers to 6: the newer */
    assert_true(e.state_seq == 6 && e.tau[0] == 3.0 && e.t_arrival == 0.12);
    assert_int_equal(sim_cmdq_count(&q), 0);
    /* the SAFE_STOP announcement answers no state (seq -1): due at once */
    const double z[2] = {0.0, 0.0};
    sim_cmdq_push(&q, 9, a, 0.2);
    sim_cmdq_push(&q, -1, z, 0.3);
    assert_int_equal(sim_cmdq_take(&q, 0, &e), 1);
    assert_true(e.state_seq == -1 && e.tau[0] == 0.0);
    assert_int_equal(sim_cmdq_count(&q), 1);
}

/* A full queue drops its oldest entry (counted) and keeps order; reset empties it. */
static void test_overflow_drops_the_oldest_and_reset_empties(void **state)
{
    (void)state;
    sim_cmdq_t q;
    sim_cmdq_reset(&q);
    q.dropped = 0;
    for (int64_t n = 0; n < SIM_CMDQ_CAP + 3; n++) {
        double tau[2];
        tau_of(n, tau);
        assert_int_equal(sim_cmdq_push(&q, n, tau, 0.0), n >= SIM_CMDQ_CAP ? 1 : 0);
    }
    assert_true(q.dropped == 3);
    assert_int_equal(sim_cmdq_count(&q), SIM_CMDQ_CAP);
    sim_cmdq_entry_t e;
    assert_int_equal(sim_cmdq_take(&q, 2, &e), 0); /* 0, 1, 2 were dropped */
    assert_int_equal(sim_cmdq_take(&q, 3, &e), 1);
    assert_true(e.state_seq == 3);
    assert_int_equal(sim_cmdq_take(&q, 10, &e), 1);
    assert_true(e.state_seq == 10);
    assert_int_equal(sim_cmdq_count(&q), SIM_CMDQ_CAP + 3 - 11);
    sim_cmdq_reset(&q);
    assert_int_equal(sim_cmdq_count(&q), 0);
    assert_int_equal(sim_cmdq_take(&q, 1000, &e), 0);
    assert_true(q.dropped == 3); /* the counter survives a reset */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lockstep_applies_the_answer_to_state_n_minus_n),
        cmocka_unit_test(test_realtime_takes_the_newest_due_and_keeps_later_states),
        cmocka_unit_test(test_overflow_drops_the_oldest_and_reset_empties),
    };
    return cmocka_run_group_tests_name("sim_cmdq", tests, NULL, NULL);
}
