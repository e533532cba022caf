/*
 * hal_pil_internal.h - what the bridge's three files share (internal to the bridge, not a
 * HAL API; hal_pil.h is the bridge's API to the rest of the firmware):
 *   hal_pil.c       the bridge: the start sequence (the configuration), the tick, the
 *                   real-time loop, the status and field requests, closing; owns g_pil
 *   hal_pil_link.c  the serial link to the board: its socket, frames out, frames in (the
 *                   board's answers into g_pil and the mirror), waiting for an answer
 *   hal_pil_qemu.c  the QEMU process: started (with the tick plugin), watched, its CPU time,
 *                   stopped; its pid is private to it
 * The link calls back into the bridge once (bridge_rt_output, the real-time clock's
 * publishing of a tick's output as it arrives); no header here includes hal_pil.h.
 */
#ifndef HC_HAL_PIL_INTERNAL_H
#define HC_HAL_PIL_INTERNAL_H

#include <stdint.h>
#include <stdio.h>

#include "hal/hal_fw.h"
#include "pil/pil_link.h"
#include "pil/pil_wire.h"

#define PIL_STR_(x) #x
#define PIL_STR(x) PIL_STR_(x)

/* The bridge's state (defined in hal_pil.c). The link's dispatch writes the answers and the
 * counters of what came in; the bridge clears an answer's flag before it asks. */
typedef struct {
    fw_t *fw;
    int64_t resends;              /* lockstep states sent again (hal_pil_tick) */
    pil_rx_t rx;
    pil_tx_t tx;
    uint8_t pay[PIL_MAX_PAYLOAD]; /* the payload of a frame the bridge sends */
    int dead;                     /* a fault was printed: stop */
    int64_t bytes_in, bytes_out;
    int64_t logs, unknown, bad_payloads;
    /* answers */
    int got_hello, got_config_ok, got_init, got_output, got_status, field_done;
    int config_resends;           /* configuration sent again (hal_pil_start) */
    int32_t init_err;
    char init_detail[LOOP_DETAIL_LEN];
    pil_output_t out;
    int64_t outputs, last_output_ns;
    int32_t board_missed;
    FILE *modes;                  /* --m3-counts: COUNTS.modes, one line per tick (hal_pil_link.c) */
} pil_t;

extern pil_t g_pil;

/* hal_pil.c: a fault: "firmware: m3: " fmt (with arg) on stderr, the first one only; sets
 * g_pil.dead and fw->failed. */
void bridge_fault(const char *fmt, const char *arg);
/* hal_pil.c: real-time clock: the tick's output in g_pil.out published as it arrives. */
void bridge_rt_output(fw_t *fw);

/* ---- hal_pil_link.c -------------------------------------------------------------------- */
/* The link socket: a fresh directory under /tmp with link.sock listening in it; 0, or -1
 * after a fault. link_socket: its path (for QEMU's -chardev). */
int link_open(void);
const char *link_socket(void);
/* QEMU's connection to the socket, within 15 s of wall time (or QEMU exits); 0 or -1. */
int link_accept(void);
/* One frame to the board (nothing after a fault; a failed write is one). */
void link_send(uint8_t type, const uint8_t *payload, size_t len);
/* Reads what the link has within timeout_ms (0: only what is there now) and dispatches
 * the frames; -1 after a fault (EOF: QEMU closed the link). */
int link_pump(int timeout_ms);
/* Wait for *flag: until QEMU has spent timeout_ms of CPU time on it (so that a host so loaded
 * that QEMU runs for a fraction of the wall time does not turn a slow board into a silent one:
 * a tick is at most 60,000 instructions, milliseconds of QEMU's CPU), or REPLY_WALL_MS of wall
 * time at most; where QEMU's CPU time cannot be read, timeout_ms of wall time. 0, or -1 after a
 * fault (a timeout is one, naming what was awaited). */
int link_await(const int *flag, int timeout_ms, const char *what);
/* link_await, but quiet = 1: a timeout returns 1 and is no fault (the caller retries). */
int link_await_or(const int *flag, int timeout_ms, const char *what, int quiet);
/* Waits for a or b (quietly, timeout_ms of QEMU CPU time): 0 when one came, 1 on the
 * timeout, -1 on a fault. */
int link_await_either(const int *a, const int *b, int timeout_ms);
/* Closes the connection and the socket, removes its directory. */
void link_close(void);

/* ---- hal_pil_qemu.c -------------------------------------------------------------------- */
/* Starts qemu-system-arm (HC_QEMU) on fw->args.m3_image, USART1 on the socket sock, with
 * --m3-counts the tick plugin; 0, or -1 after a fault. */
int qemu_spawn(const fw_t *fw, const char *sock);
/* 1 while QEMU runs (was started and has not been reaped). */
int qemu_running(void);
/* 1 if QEMU has exited (a fault, saying how), else 0. */
int qemu_exited(void);
/* CPU time QEMU has used (user + system, ms; /proc/PID/stat fields 14 and 15), -1 if it
 * cannot be read. */
int64_t qemu_cpu_ms(void);
/* SIGTERM, SIGKILL after 1 s, reaped (if running). */
void qemu_stop(void);

#endif
