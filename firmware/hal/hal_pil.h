/*
 * hal_pil.h - processor in the loop: build/bin/firmware --target m3 is the bridge between
 * the Cortex-M3 board in QEMU (firmware/board/pil_main.c) and LCM (docs/m3_target.md).
 *
 * The bridge runs everything of the host firmware that is not the tick: the command line
 * and the configuration (hal_args, build_config: the same code, so the board gets the same
 * bits), LCM in and out, the signed messages and the wrist's WRIST_CONFIG. The tick itself
 * (loop_init, loop_step) runs on the board; its outputs and state come back over the
 * serial link (pil_link.h, pil_wire.h) and are published exactly as the host firmware
 * publishes its own: ARM_COMMAND per tick, CONTROLLER_STATUS and HARMONIC_FIELD from the
 * board's answers to a request at --status-hz / --field-hz.
 *
 * QEMU: qemu-system-arm -M netduino2 (environment HC_QEMU for another binary), the board's
 * USART1 on a Unix socket this process listens on; with --m3-counts the project's TCG
 * plugin (build/m3/tickcount.so beside the image) counts the instructions of every tick.
 * QEMU dies with this process (PR_SET_PDEATHSIG) and is killed by hal_pil_close.
 * Files: hal_pil.c (this API), hal_pil_link.c (the serial link), hal_pil_qemu.c (the QEMU
 * process); what they share: hal_pil_internal.h.
 * Faults (QEMU missing or dead, the board silent, a corrupt link): the reason on stderr,
 * nothing more published (the sim's drive brakes when the commands stop), exit status 1.
 */
#ifndef HC_HAL_PIL_H
#define HC_HAL_PIL_H

#include "hal/hal_fw.h"

/* Starts QEMU, waits for the board, sends the configuration and waits for loop_init's
 * answer, which fills fw->loop (the mirror). 0; 2 if the board refused the configuration
 * (its reason in fw->loop.detail, for hal_main.c to print as the host's); 1 on a fault
 * (printed). */
int hal_pil_start(fw_t *fw, const loop_config_t *cfg, const traj_t *traj);
/* A signed OPERATOR_STOP the host verified since the last tick goes to the board as
 * PIL_STOP (it stops before its next tick, as the host firmware's loop would). */
void hal_pil_operator_stop(fw_t *fw);
/* Lockstep: one tick on the board (hal_lockstep.c's loop calls it instead of
 * loop_step); out is the board's output (out->stop_detail valid until the next tick). 0, or -1 after a fault
 * (printed, fw->failed set). */
int hal_pil_tick(fw_t *fw, const loop_input_t *in, loop_output_t *out);
/* Real-time clock: the bridge's loop (states to the board as they arrive, its outputs
 * published as they come) until SIGINT/SIGTERM or a fault (fw->failed). */
void hal_pil_run_realtime(fw_t *fw);
/* The board's current state into fw->loop (PIL_STATUS), and the field into fw->loop.nav.h,
 * g_cells, g_phi and fw->loop.nav.learned; 0, or -1 if the board does not answer. */
int hal_pil_status(fw_t *fw);
int hal_pil_field(fw_t *fw);
/* Stops QEMU (if running), prints the link's counters. */
void hal_pil_close(fw_t *fw);

#endif
