/*
 * hal_report.h - the host firmware's lines on stderr (hal_report.c); print_mode_change, shared
 * with hal_pil.c, is declared in hal_fw.h.
 */
#ifndef HC_HAL_REPORT_H
#define HC_HAL_REPORT_H

#include "hal/hal_fw.h"

/* After loop_init (here or on the board): the field mode's grid, relaxation and start, or
 * the path mode's compensator and its eq. (39) bound; nothing in joint mode. */
void hal_report_config(const fw_t *fw, const loop_config_t *cfg);
/* Once LCM is open: clock, rate, URL, waypoints, gains, timeout, status rate. */
void hal_report_clock(const fw_t *fw, const loop_config_t *cfg, const traj_t *traj);
/* After the final status: mode, ticks, states, deadline misses, tick durations (field mode:
 * of the relaxing ticks too; realtime: the start lateness), the signed OPERATOR_STOP counts
 * and the tick histogram. */
void hal_report_exit(const fw_t *fw);

#endif
