/*
 * hal_cost_trace.h - HC_COST_TRACE=FILE: the field relaxation's cost-model items per tick, a
 * developer's instrument of the host firmware in field mode (tools/m3cost replays a
 * target=m3 run's states into the host firmware with it; docs/m3_target.md). Not on the
 * board: --target m3 never opens it. No environment variable (or an empty one), no file:
 * every call below is then a no-op.
 */
#ifndef HC_HAL_COST_TRACE_H
#define HC_HAL_COST_TRACE_H

#include "hal/hal_fw.h"

/* After a host loop_init that succeeded: opens HC_COST_TRACE's file into fw->cost_trace
 * (field mode only) and writes its header line. 0, or 1 if the file cannot be opened
 * (printed). */
int hal_cost_trace_open(fw_t *fw, const loop_config_t *cfg);
/* After a host lockstep tick (in: that tick's input, a state or a wait tick): one line, the
 * tick, state or wait, and the cost counters so far. */
void hal_cost_trace_tick(fw_t *fw, const loop_input_t *in);
/* Closes the file at exit: 0, or -1 if writing it failed (printed). */
int hal_cost_trace_close(fw_t *fw);

#endif
