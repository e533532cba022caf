/*
 * sim_fixture.h - the ODE arm set-up the sim unit tests share (tests only): a
 * configuration to edit, the arm built from it, and its teardown. Static inline, so
 * every test binary that includes it has its own copy (the Makefile links one .c per
 * test). Include after <cmocka.h> and "../../sim/sim_arm.h".
 *
 *   setup:     sim_fixture_reset(&f) (sim_arm_config_default), then the test's own edits
 *   start:     sim_fixture_start(f) builds the arm from f->cfg (destroying one built before)
 *   teardown:  sim_fixture_teardown, as a cmocka teardown
 */
#ifndef HC_SIM_FIXTURE_H
#define HC_SIM_FIXTURE_H

#include <string.h>

typedef struct {
    sim_arm_config_t cfg;
    sim_arm_t arm;
    int live;
} sim_fixture_t;

static inline void sim_fixture_reset(sim_fixture_t *f)
{
    memset(f, 0, sizeof(*f));
    sim_arm_config_default(&f->cfg);
}

static inline int sim_fixture_teardown(void **state)
{
    sim_fixture_t *f = *state;
    if (f->live)
        sim_arm_destroy(&f->arm);
    f->live = 0;
    return 0;
}

static inline void sim_fixture_start(sim_fixture_t *f)
{
    if (f->live)
        sim_arm_destroy(&f->arm);
    assert_int_equal(sim_arm_init(&f->arm, &f->cfg), 0);
    f->live = 1;
}

/* n physics steps */
static inline void sim_fixture_steps(sim_arm_t *a, int n)
{
    for (int i = 0; i < n; i++)
        sim_arm_step(a);
}

#endif
