/*
 * hal_publish.h - the publishers' part that is not shared with hal_pil.c (that part,
 * fill_command, publish_status, publish_field, status_if_due, is declared in hal_fw.h).
 */
#ifndef HC_HAL_PUBLISH_H
#define HC_HAL_PUBLISH_H

#include "hal/hal_fw.h"

/* CONTROLLER_STATUS.states_rejected, also on the exit line (hal_report.c): rejected by the
 * loop (invalid, stale), by the lockstep HAL (older than the last answer) and by the
 * decoder (malformed payloads). */
int64_t states_rejected_total(const fw_t *fw);

#endif
