/*
 * hal_run.h - the host firmware's tick loops, one per clock, each until SIGINT/SIGTERM
 * (g_quit): hal_realtime.c (absolute deadlines; --target m3 has its own, hal_pil.c) and
 * hal_lockstep.c (one tick per new ARM_STATE, here or on the board). hal_main.c sets up
 * fw (the configuration, LCM, the rates) before and publishes the final status after.
 */
#ifndef HC_HAL_RUN_H
#define HC_HAL_RUN_H

#include "hal/hal_fw.h"
#include "hal/hal_opstop.h"

/* Realtime: ticks on absolute deadlines (CLOCK_MONOTONIC, TIMER_ABSTIME) and uses the
 * newest ARM_STATE that arrived since the previous tick; LCM is serviced with select() on
 * lcm_get_fileno() until shortly before each deadline. A tick misses its deadline if it
 * finishes after the next release time; after an overrun of more than one period the
 * missed releases are skipped (counted) instead of run back to back. */
void run_realtime(fw_t *fw);
/* Lockstep: one tick per new ARM_STATE; a re-sent seq is answered by re-publishing the
 * previous answer without ticking; an older seq is dropped (counted as rejected). After the
 * first state, every period of wall time without one runs a wait tick
 * (loop_input_t.wait_tick) so the watchdog fires; a wait tick publishes nothing unless it
 * stops the loop. For bit-identical logs ARM_COMMAND.tick_us is 0 in lockstep (the timing
 * probe is in CONTROLLER_STATUS). With --target m3 each tick runs on the board. Returns
 * when g_quit or fw->failed is set. */
void run_lockstep(fw_t *fw);

/* A signed operator stop that arrived since the last tick stops the loop (SAFE_STOP,
 * OPERATOR, brake) before the tick runs (the host's loop; the board's: hal_pil_operator_stop). */
static inline void operator_stop(fw_t *fw)
{
    if (hal_opstop_take(&g_opstop)) {
        loop_request_stop(&fw->loop);
    }
}

#endif
