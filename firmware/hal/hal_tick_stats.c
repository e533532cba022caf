/*
 * hal_tick_stats.c - tick durations and start lateness into fw_t's histograms
 * (hal_tick_stats.h).
 */
#include "hal/hal_tick_stats.h"

static int32_t ns_to_us32(int64_t ns)
{
    int64_t us = (ns + 500) / 1000;
    return us > INT32_MAX ? INT32_MAX : (int32_t)us;
}

void note_tick_time(fw_t *fw, int64_t dt_ns)
{
    fw->last_tick_us = ns_to_us32(dt_ns);
    if (fw->last_tick_us > fw->max_tick_us) {
        fw->max_tick_us = fw->last_tick_us;
    }
    fw->hist[fw->last_tick_us < HIST_BINS - 1 ? fw->last_tick_us : HIST_BINS - 1]++;
    fw->timed_ticks++;
    fw->sum_tick_ns += dt_ns;
    if (fw->loop.cfg.field_mode && fw->loop.relax_work > 0) {
        fw->hist_relax[fw->last_tick_us < HIST_BINS - 1 ? fw->last_tick_us : HIST_BINS - 1]++;
        fw->relax_ticks++;
        if (fw->last_tick_us > fw->max_tick_relax_us) {
            fw->max_tick_relax_us = fw->last_tick_us;
        }
    }
}

void note_start_late(fw_t *fw, int64_t late_ns)
{
    const int32_t us = ns_to_us32(late_ns < 0 ? 0 : late_ns);
    fw->hist_late[us < HIST_BINS - 1 ? us : HIST_BINS - 1]++;
    fw->late_ticks++;
    if (us > fw->max_late_us) {
        fw->max_late_us = us;
    }
}

int hist_percentile(const uint32_t *hist, int64_t n, int frac_permille)
{
    int64_t need = (n * frac_permille + 999) / 1000, acc = 0;
    for (int k = 0; k < HIST_BINS; k++) {
        acc += hist[k];
        if (acc >= need && acc > 0) {
            return k;
        }
    }
    return 0;
}
