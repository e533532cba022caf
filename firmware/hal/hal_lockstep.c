/*
 * hal_lockstep.c - the host firmware's tick loop on the lockstep clock (hal_run.h): a tick
 * per new ARM_STATE, a resend answered again, wait ticks for the watchdog; the tick runs
 * here or, with --target m3, on the board (hal_pil_tick).
 */
#include <string.h>

#include "hal/hal_fw.h"
#include "hal/hal_pil.h"
#include "hal/hal_clock.h"
#include "hal/hal_cost_trace.h"
#include "hal/hal_lcm.h"
#include "hal/hal_run.h"
#include "hal/hal_tick_stats.h"
#include "hal/hal_wrist.h"

/* One lockstep tick, here or (--target m3) on the board, after the signed operator stop
 * that arrived since the last tick (operator_stop, or PIL_STOP to the board). 0, or -1 when
 * the board did not answer (the bridge printed why; fw->failed is set). */
static int lockstep_tick(fw_t *fw, const loop_input_t *in, loop_output_t *out)
{
    if (fw->target_m3) {
        return hal_pil_tick(fw, in, out);
    }
    loop_step(&fw->loop, in, out);
    hal_cost_trace_tick(fw, in);                  /* HC_COST_TRACE (hal_cost_trace.h) */
    return 0;
}

static void lockstep_stop(fw_t *fw)
{
    if (fw->target_m3) {
        hal_pil_operator_stop(fw);
    } else {
        operator_stop(fw);
    }
}

static void lockstep_state(fw_t *fw, const hc_arm_state_t *s, int64_t *last_tick_ns)
{
    if (fw->have_answer && s->seq == fw->answered_seq) {
        hal_lcm_publish_command(&fw->io, &fw->answer);
        fw->resends_answered++;
        return;
    }
    if (fw->have_answer && s->seq < fw->answered_seq) {
        fw->hal_rejected++;
        return;
    }
    loop_input_t in;
    hal_state_to_input(s, &in);
    loop_output_t out;
    lockstep_stop(fw);
    const int64_t t0 = hal_now_ns();
    if (lockstep_tick(fw, &in, &out) != 0) {
        return;
    }
    fill_command(fw, &out, s->utime, s->seq, 0, &fw->answer);
    hal_wrist_publish_first(&g_wrist, fw->io.lcm, s->utime);   /* --- wrist: before it --- */
    hal_lcm_publish_command(&fw->io, &fw->answer);
    const int64_t t1 = hal_now_ns();
    if (!fw->target_m3) {          /* on the M3 the plugin counts the tick (hal_pil.h) */
        note_tick_time(fw, t1 - t0);
    }
    fw->have_answer = 1;
    fw->answered_seq = s->seq;
    *last_tick_ns = t1;
    print_mode_change(fw, &out, s->utime);
}

static void lockstep_wait_tick(fw_t *fw, int64_t *last_tick_ns)
{
    loop_input_t in;
    memset(&in, 0, sizeof in);
    in.wait_tick = 1;
    loop_output_t out;
    lockstep_stop(fw);
    if (lockstep_tick(fw, &in, &out) != 0) {   /* not timed: no state, nothing published */
        return;
    }
    if (out.mode != fw->prev_mode) {
        hc_arm_command_t c;
        fill_command(fw, &out, fw->answer.utime, -1, 0, &c);
        hal_lcm_publish_command(&fw->io, &c);
    }
    const int64_t t1 = hal_now_ns();
    *last_tick_ns += fw->period_ns;
    if (*last_tick_ns + fw->period_ns <= t1) {
        *last_tick_ns = t1;                       /* descheduled: no burst of wait ticks */
    }
    print_mode_change(fw, &out, fw->answer.utime);
}

void run_lockstep(fw_t *fw)
{
    int64_t last_tick_ns = 0;
    while (!g_quit && !fw->failed) {
        int64_t now = hal_now_ns();
        int64_t wait = fw->next_status_ns - now;
        if (fw->have_answer) {
            int64_t w = last_tick_ns + fw->period_ns - now;
            if (w < wait) {
                wait = w;
            }
        }
        int rc = hal_lcm_wait(&fw->io, wait);
        hc_arm_state_t s;
        if (rc == 1 && hal_lcm_take_state(&fw->io, &s)) {
            lockstep_state(fw, &s, &last_tick_ns);
        }
        now = hal_now_ns();
        if (fw->have_answer && now >= last_tick_ns + fw->period_ns && !fw->failed) {
            lockstep_wait_tick(fw, &last_tick_ns);
        }
        status_if_due(fw, hal_now_ns());
    }
}
