/*
 * hal_cost_trace.c - HC_COST_TRACE=FILE: per host lockstep tick in field mode, the cost
 * model's items counted so far (harmonic_count_t), for tools/m3cost (hal_cost_trace.h).
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hal/hal_cost_trace.h"

int hal_cost_trace_open(fw_t *fw, const loop_config_t *cfg)
{
    const char *trace = getenv("HC_COST_TRACE");
    if (trace != NULL && trace[0] != '\0' && cfg->field_mode) {
        fw->cost_trace = fopen(trace, "w");   /* a developer's instrument: docs/m3_target.md */
        if (fw->cost_trace == NULL) {
            fprintf(stderr, "firmware: HC_COST_TRACE=%s: cannot open for writing: %s\n", trace,
                    strerror(errno));
            return 1;
        }
        fprintf(fw->cost_trace, "# tick state rows runs simple simple_check other label learn (state 1: a state, 0: a wait tick; then the totals so far)\n");
    }
    return 0;
}

void hal_cost_trace_tick(fw_t *fw, const loop_input_t *in)
{
    if (fw->cost_trace != NULL && fw->loop.cfg.field != NULL) {
        const harmonic_count_t *k = &fw->loop.cfg.field->cnt;
        fprintf(fw->cost_trace, "%lld %d %lld %lld %lld %lld %lld %lld %lld\n", (long long)fw->loop.tick,
                in->wait_tick ? 0 : 1,
                (long long)k->rows, (long long)k->runs, (long long)k->simple, (long long)k->simple_check,
                (long long)k->other, (long long)k->label, (long long)k->learn);
    }
}

int hal_cost_trace_close(fw_t *fw)
{
    if (fw->cost_trace != NULL && fclose(fw->cost_trace) != 0) {
        fprintf(stderr, "firmware: HC_COST_TRACE: writing failed: %s\n", strerror(errno));
        return -1;
    }
    return 0;
}
