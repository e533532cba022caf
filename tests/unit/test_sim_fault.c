/*
 * test_sim_fault.c - fault windows on a message channel (sim/sim_fault.c): the plan parser
 * (every kind, defaults, the errors naming item, value and range) and what one channel
 * delivers per period for each kind, on a stream of numbered messages. Exact: the module
 * only copies, counts and draws from a seeded generator.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "../../sim/sim_fault.h"

typedef struct {
    int64_t seq;
    double x;
} msg_t;

#define PERIOD_S 1e-3

static sim_fault_chan_t g_ch;
static sim_fault_out_t g_out;

static void chan(const char *plan, sim_fault_dir_t dir)
{
    sim_fault_plan_t p;
    char why[300];
    assert_int_equal(sim_fault_parse(plan, &p, why, sizeof why), 0);
    assert_int_equal(sim_fault_chan_init(&g_ch, &p, dir, sizeof(msg_t), 42), 0);
}

/* Passes message k (seq k) at period k; returns the number delivered, seqs into seq[]. */
static int pass(int64_t k, int64_t *seq, unsigned *mangle)
{
    msg_t m = {k, (double)k};
    sim_fault_pass(&g_ch, k, (double)k * PERIOD_S, &m, &g_out);
    for (int i = 0; i < g_out.n; i++) {
        msg_t d;
        if (g_out.item[i].garbage) {
            seq[i] = -100;
            continue;
        }
        memcpy(&d, g_out.item[i].bytes, sizeof d);
        seq[i] = d.seq;
        if (mangle)
            mangle[i] = g_out.item[i].mangle;
    }
    return g_out.n;
}

static void test_parse_every_kind_with_defaults_and_parameters(void **state)
{
    (void)state;
    sim_fault_plan_t p;
    char why[300];
    assert_int_equal(sim_fault_parse(" drop_state@2+0.5 ; loss_command@0+10:2.5;delay_state@1+1;"
                                     "dup_command@1+1:3; reorder_state@0+1; replay_command@1+2:7; "
                                     "freeze_state@3+1; nan_command@1+1; inf_state@1+1; "
                                     "range_command@1+1; garbage_state@1+1:16;",
                                     &p, why, sizeof why), 0);
    assert_int_equal(p.n, 11);
    assert_int_equal(p.w[0].kind, SIM_FAULT_DROP);
    assert_int_equal(p.w[0].dir, SIM_FAULT_STATE);
    assert_true(p.w[0].t0 == 2.0 && p.w[0].t1 == 2.5);
    assert_int_equal(p.w[1].dir, SIM_FAULT_COMMAND);
    assert_true(p.w[1].param == 2.5);
    assert_true(p.w[2].param == 5.0);            /* delay default */
    assert_true(p.w[3].param == 3.0);
    assert_true(p.w[5].param == 7.0);
    assert_true(p.w[10].param == 16.0);
    assert_int_equal(sim_fault_parse("   ", &p, why, sizeof why), 0);
    assert_int_equal(p.n, 0);
}

static void test_parse_errors_name_the_item_and_what_is_allowed(void **state)
{
    (void)state;
    sim_fault_plan_t p;
    p.n = 7;
    char why[300];
    assert_int_equal(sim_fault_parse("drop_state@1+1; jam_state@1+1", &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "fault 2 'jam_state@1+1': unknown kind 'jam_state'"));
    assert_int_equal(p.n, 7);                     /* unaltered */
    assert_int_equal(sim_fault_parse("drop_state@1", &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "bad START+DURATION"));
    assert_int_equal(sim_fault_parse("drop_state@1+0", &p, why, sizeof why), -1);
    assert_int_equal(sim_fault_parse("drop_state@-1+1", &p, why, sizeof why), -1);
    assert_int_equal(sim_fault_parse("delay_state@1+1:0", &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "allowed for delay an integer in [1, 200]"));
    assert_int_equal(sim_fault_parse("delay_state@1+1:2.5", &p, why, sizeof why), -1);
    assert_int_equal(sim_fault_parse("loss_state@1+1:0", &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "(0, 100]"));
    assert_int_equal(sim_fault_parse("loss_state@1+1:101", &p, why, sizeof why), -1);
    assert_int_equal(sim_fault_parse("drop_state@1+1:3", &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "drop takes no parameter"));
    assert_int_equal(sim_fault_parse("drop_sideways@1+1", &p, why, sizeof why), -1);
    assert_int_equal(sim_fault_parse("dup_state@1+1:nan", &p, why, sizeof why), -1);
    char many[600] = "";
    for (int i = 0; i <= SIM_FAULT_MAX; i++)
        strcat(many, "drop_state@1+1;");
    assert_int_equal(sim_fault_parse(many, &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "more than 16 faults"));
}

static void test_outside_the_windows_each_message_passes_once_unchanged(void **state)
{
    (void)state;
    chan("drop_state@0.1+0.01; drop_command@0+1", SIM_FAULT_STATE);
    int64_t s[SIM_FAULT_OUT_MAX];
    for (int64_t k = 0; k < 100; k++) {
        assert_int_equal(pass(k, s, NULL), 1);
        assert_int_equal(s[0], k);
    }
    assert_int_equal(g_ch.injected[SIM_FAULT_DROP], 0);  /* the command window is not ours */
}

static void test_drop_window_loses_exactly_its_messages(void **state)
{
    (void)state;
    chan("drop_state@0.010+0.005", SIM_FAULT_STATE);
    int64_t s[SIM_FAULT_OUT_MAX];
    int got = 0;
    for (int64_t k = 0; k < 30; k++)
        got += pass(k, s, NULL);
    /* t = k ms in [10, 15): 10..14, within rounding of k * 1e-3 */
    assert_int_equal(got, 30 - (int)g_ch.injected[SIM_FAULT_DROP]);
    assert_true(g_ch.injected[SIM_FAULT_DROP] >= 4 && g_ch.injected[SIM_FAULT_DROP] <= 6);
}

static void test_delay_holds_back_and_releases_in_order_then_overlaps(void **state)
{
    (void)state;
    chan("delay_state@0.0095+0.005:3", SIM_FAULT_STATE);   /* messages 10..14 */
    int64_t s[SIM_FAULT_OUT_MAX];
    int64_t order[64];
    int n = 0;
    for (int64_t k = 0; k < 25; k++) {
        const int c = pass(k, s, NULL);
        if (k >= 10 && k <= 12)
            assert_int_equal(c, 0);                         /* the gap at the window's start */
        for (int i = 0; i < c; i++)
            order[n++] = s[i];
    }
    assert_int_equal(n, 25);
    assert_int_equal(g_ch.injected[SIM_FAULT_DELAY], 5);
    /* ... 9, 10 (at 13), 11 (14), 12 (15) before 15, 13 (16) before 16, 14 (17) before 17 */
    const int64_t want[] = {9, 10, 11, 12, 15, 13, 16, 14, 17};
    for (int i = 0; i < 9; i++)
        assert_int_equal(order[9 + i], want[i]);
}

static void test_dup_reorder_replay_patterns(void **state)
{
    (void)state;
    int64_t s[SIM_FAULT_OUT_MAX];
    chan("dup_state@0.0095+0.002:2", SIM_FAULT_STATE);      /* 10, 11 */
    for (int64_t k = 0; k < 10; k++)
        (void)pass(k, s, NULL);
    assert_int_equal(pass(10, s, NULL), 3);
    assert_true(s[0] == 10 && s[1] == 10 && s[2] == 10);
    assert_int_equal(pass(11, s, NULL), 3);
    assert_int_equal(pass(12, s, NULL), 1);
    assert_int_equal(g_ch.injected[SIM_FAULT_DUP], 4);

    chan("reorder_state@0.0095+0.003", SIM_FAULT_STATE);    /* 10, 11, 12 */
    for (int64_t k = 0; k < 10; k++)
        (void)pass(k, s, NULL);
    assert_int_equal(pass(10, s, NULL), 0);                  /* held */
    assert_int_equal(pass(11, s, NULL), 2);
    assert_true(s[0] == 11 && s[1] == 10);                   /* swapped */
    assert_int_equal(pass(12, s, NULL), 0);                  /* held at the window's end */
    assert_int_equal(pass(13, s, NULL), 2);
    assert_true(s[0] == 12 && s[1] == 13);                   /* released first, in order */
    assert_int_equal(g_ch.injected[SIM_FAULT_REORDER], 2);

    chan("replay_state@0.0095+0.002:4", SIM_FAULT_STATE);
    for (int64_t k = 0; k < 10; k++)
        (void)pass(k, s, NULL);
    assert_int_equal(pass(10, s, NULL), 2);
    assert_true(s[0] == 10 && s[1] == 6);                    /* the original 4 periods back */
    assert_int_equal(pass(11, s, NULL), 2);
    assert_true(s[0] == 11 && s[1] == 7);
}

static void test_reorder_pair_survives_passes_without_a_message(void **state)
{
    (void)state;
    int64_t s[SIM_FAULT_OUT_MAX];
    chan("reorder_command@0.0095+0.003", SIM_FAULT_COMMAND);
    for (int64_t k = 0; k < 10; k++)
        (void)pass(k, s, NULL);
    assert_int_equal(pass(10, s, NULL), 0);
    sim_fault_pass(&g_ch, 11, 0.011, NULL, &g_out);          /* a period start: nothing due */
    assert_int_equal(g_out.n, 0);
    assert_int_equal(pass(11, s, NULL), 2);
    assert_true(s[0] == 11 && s[1] == 10);
}

static void test_value_faults_are_flagged_and_freeze_keeps_the_first_message(void **state)
{
    (void)state;
    int64_t s[SIM_FAULT_OUT_MAX];
    unsigned mg[SIM_FAULT_OUT_MAX];
    chan("freeze_state@0.0095+0.003; nan_state@0.0105+0.001; inf_state@0.0105+0.001; "
         "range_state@0.0115+0.001", SIM_FAULT_STATE);
    for (int64_t k = 0; k < 10; k++) {
        (void)pass(k, s, mg);
        assert_int_equal(mg[0], 0u);
    }
    (void)pass(10, s, mg);
    assert_int_equal(mg[0], SIM_FAULT_MANGLE_FREEZE);
    (void)pass(11, s, mg);
    assert_int_equal(mg[0], SIM_FAULT_MANGLE_FREEZE | SIM_FAULT_MANGLE_NAN | SIM_FAULT_MANGLE_INF);
    (void)pass(12, s, mg);
    assert_int_equal(mg[0], SIM_FAULT_MANGLE_FREEZE | SIM_FAULT_MANGLE_RANGE);
    msg_t f;
    memcpy(&f, g_ch.frozen, sizeof f);
    assert_int_equal(f.seq, 10);
    (void)pass(13, s, mg);
    assert_int_equal(mg[0], 0u);
}

static void test_loss_and_garbage_are_seeded_and_repeat(void **state)
{
    (void)state;
    int64_t s[SIM_FAULT_OUT_MAX];
    int64_t lost[2];
    unsigned char g0[64];
    for (int run = 0; run < 2; run++) {
        chan("loss_state@0+10:10; garbage_state@0.0005+0.001:64", SIM_FAULT_STATE);
        int got = 0;
        for (int64_t k = 0; k < 10000; k++) {
            const int c = pass(k, s, NULL);
            for (int i = 0; i < c; i++) {
                if (s[i] == -100) {
                    assert_int_equal(g_out.item[i].len, 64);
                    if (run == 0)
                        memcpy(g0, g_out.item[i].bytes, 64);
                    else
                        assert_memory_equal(g0, g_out.item[i].bytes, 64);
                } else {
                    got++;
                }
            }
        }
        lost[run] = g_ch.injected[SIM_FAULT_LOSS];
        assert_int_equal(got + lost[run], 10000);
        assert_int_equal(g_ch.injected[SIM_FAULT_GARBAGE], 1);
    }
    assert_int_equal(lost[0], lost[1]);
    /* 10 % of 10000: binomial sd 30, so within 5 sd */
    assert_true(lost[0] > 850 && lost[0] < 1150);
}

static void test_init_rejects_oversized_messages(void **state)
{
    (void)state;
    sim_fault_plan_t p = {0};
    assert_int_equal(sim_fault_chan_init(&g_ch, &p, SIM_FAULT_STATE, SIM_FAULT_MSG_MAX + 1, 1), -1);
    assert_int_equal(sim_fault_chan_init(&g_ch, &p, SIM_FAULT_STATE, 0, 1), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_every_kind_with_defaults_and_parameters),
        cmocka_unit_test(test_parse_errors_name_the_item_and_what_is_allowed),
        cmocka_unit_test(test_outside_the_windows_each_message_passes_once_unchanged),
        cmocka_unit_test(test_drop_window_loses_exactly_its_messages),
        cmocka_unit_test(test_delay_holds_back_and_releases_in_order_then_overlaps),
        cmocka_unit_test(test_dup_reorder_replay_patterns),
        cmocka_unit_test(test_reorder_pair_survives_passes_without_a_message),
        cmocka_unit_test(test_value_faults_are_flagged_and_freeze_keeps_the_first_message),
        cmocka_unit_test(test_loss_and_garbage_are_seeded_and_repeat),
        cmocka_unit_test(test_init_rejects_oversized_messages),
    };
    return cmocka_run_group_tests_name("sim_fault", tests, NULL, NULL);
}
