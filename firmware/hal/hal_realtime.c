/*
 * hal_realtime.c - the host firmware's tick loop on the real-time clock (hal_run.h): a tick
 * per period on absolute deadlines, LCM serviced in between.
 */
#include <errno.h>
#include <string.h>

#include "hal/hal_fw.h"
#include "hal/hal_clock.h"
#include "hal/hal_lcm.h"
#include "hal/hal_run.h"
#include "hal/hal_tick_stats.h"
#include "hal/hal_wrist.h"

/* Margin before a deadline where select() hands over to clock_nanosleep(). */
#define WAKE_MARGIN_NS 200000

void run_realtime(fw_t *fw)
{
    int64_t release = hal_now_ns();
    while (!g_quit) {
        hal_lcm_drain(&fw->io);
        loop_input_t in;
        hc_arm_state_t s;
        int64_t state_seq = -1;
        if (hal_lcm_take_state(&fw->io, &s)) {
            hal_state_to_input(&s, &in);
            state_seq = s.seq;
        } else {
            memset(&in, 0, sizeof in);
        }
        const int64_t utime = fw->loop.t_us;
        loop_output_t out;
        hc_arm_command_t c;
        operator_stop(fw);
        const int64_t t0 = hal_now_ns();
        note_start_late(fw, t0 - release);        /* release = this tick's release time */
        loop_step(&fw->loop, &in, &out);
        fill_command(fw, &out, utime, state_seq, fw->last_tick_us, &c);
        hal_wrist_publish_first(&g_wrist, fw->io.lcm, utime);   /* --- wrist: before it --- */
        hal_lcm_publish_command(&fw->io, &c);
        const int64_t t1 = hal_now_ns();
        note_tick_time(fw, t1 - t0);

        release += fw->period_ns;                 /* = this tick's deadline */
        if (t1 > release) {
            fw->deadline_misses++;
        }
        if (t1 > release + fw->period_ns) {       /* more than a period behind: skip */
            int64_t k = (t1 - release) / fw->period_ns;
            release += k * fw->period_ns;
            fw->releases_skipped += k;
        }
        print_mode_change(fw, &out, utime);
        status_if_due(fw, t1);

        for (;;) {
            int64_t rem = release - WAKE_MARGIN_NS - hal_now_ns();
            if (g_quit || rem <= 0) {
                break;
            }
            if (hal_lcm_wait(&fw->io, rem) < 0 && errno == EINTR) {
                continue;
            }
        }
        if (!g_quit) {
            hal_sleep_until_ns(release);
        }
    }
}
