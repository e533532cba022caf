/*
 * hal_config.h - build_config: the command line's values -> loop_config_t + traj_t
 * (hal_config.c).
 */
#ifndef HC_HAL_CONFIG_H
#define HC_HAL_CONFIG_H

#include "hal/hal_args.h"
#include "loop/loop.h"

/* Fills cfg (loop_config_default first) and traj from a; field mode points cfg->field at
 * field. 1, or 0 after printing the reason (a value not representable in Q15.16, a
 * trajectory traj_init refuses). */
int hal_build_config(const hal_args_t *a, loop_config_t *cfg, traj_t *traj, harmonic_t *field);

#endif
