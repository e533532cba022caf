/*
 * hal_tick_stats.h - the host firmware's measurements of its own ticks: durations (all
 * ticks, and in field mode those that relaxed the field) and, on the real-time clock, how
 * late each tick started after its release time; 1 us histograms of HIST_BINS bins in fw_t
 * (hal_fw.h), read by CONTROLLER_STATUS (hal_publish.c) and the exit lines (hal_report.c).
 */
#ifndef HC_HAL_TICK_STATS_H
#define HC_HAL_TICK_STATS_H

#include "hal/hal_fw.h"

/* One timed tick of dt_ns: last, max, histogram, mean; in field mode, a tick that spent
 * relaxation work (loop.relax_work > 0) also into the relaxing ticks' figures. */
void note_tick_time(fw_t *fw, int64_t dt_ns);
/* Realtime: how late a tick started after its release time (jitter, make bench). */
void note_start_late(fw_t *fw, int64_t late_ns);
/* Smallest duration (us) that at least frac_permille/1000 of the n ticks counted in hist
 * do not exceed. */
int hist_percentile(const uint32_t *hist, int64_t n, int frac_permille);

#endif
