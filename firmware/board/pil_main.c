/*
 * pil_main.c - the firmware on the Cortex-M3 board (an STM32F205 as QEMU's netduino2
 * emulates it; docs/m3_target.md): the same loop_step as the host firmware, fed over the
 * USART link by the host bridge (build/bin/firmware --target m3, hal_pil.c).
 *
 * 1. Boot: say PIL_HELLO (protocol version, sizes) and wait for the configuration.
 * 2. Configuration: PIL_CONFIG chunks, then PIL_CONFIG_END with the total length and its
 *    CRC-32. The board unpacks it (pil_wire.c), points cfg.field at its own static field and
 *    runs loop_init, which checks it as on the host (and, in field mode, builds and relaxes
 *    the field). PIL_INIT answers with loop_init's result and, on a refusal, its reason
 *    (loop_t.detail); the host prints it and fails the run. A length or CRC mismatch is
 *    refused the same way, with its own reason.
 * 3. Ticks. Lockstep: one tick per PIL_STATE (a state, or a wait tick of the host's
 *    watchdog clock), answered by PIL_OUTPUT. Real-time clock: the board ticks on its own
 *    SysTick (1 kHz of QEMU's virtual clock) with the newest PIL_STATE that arrived since
 *    the previous tick (none: present = 0, so the loop's watchdog sees a silent link as a
 *    missing state); a tick that starts late reports the SysTick periods it missed.
 *    pil_tick_begin()/pil_tick_end() bracket each tick (decode of the input, loop_step, the
 *    output's packing and sending): QEMU's tickcount plugin counts the instructions between.
 * 4. On request: PIL_STATUS (the loop state behind CONTROLLER_STATUS) and the field
 *    (PIL_FIELD_HEAD, PIL_FIELD_CELLS ..., PIL_FIELD_LEARNED ..., PIL_FIELD_END), one frame
 *    per pass of the main loop when no tick is due, so a field dump never delays a tick.
 * 5. PIL_STOP: the host verified a signed OPERATOR_STOP; loop_request_stop before the next
 *    tick, as the host firmware does.
 * No floating point, no heap, no formatted I/O: all storage below is static.
 */
#include <stdint.h>
#include <string.h>

#include "board/board.h"
#include "loop/loop.h"
#include "pil/pil_link.h"
#include "pil/pil_wire.h"

/* ms of silence in the middle of a frame after which the partial frame is dropped */
#define RX_IDLE_MS 20u

static loop_t g_loop;
static harmonic_t g_field;
static pil_setup_t g_setup;
static pil_rx_t g_rx;
static pil_tx_t g_tx;
static uint8_t g_cfg[PIL_CONFIG_MAX];
static uint32_t g_cfg_len;
static uint8_t g_frame[PIL_MAX_FRAME];
static uint8_t g_pay[PIL_MAX_PAYLOAD];
static int g_running;                 /* loop_init accepted the configuration */
static loop_input_t g_latest;         /* realtime: newest state since the last tick */
static int g_stop;                    /* an operator stop before the next tick */
static int g_dump;                    /* field dump: 0 none, 1 head, 2 cells, 3 learned, 4 end */
static int32_t g_dump_at;
static uint32_t g_bad_payloads;       /* frames of a known type whose payload did not decode */
/* lockstep: the output of the last state ticked, sent again (not ticked again) when the
 * bridge resends that state because no output reached it (a state frame cut by a silence of
 * the link, which the decoder drops as truncated, or an output lost) */
static int64_t g_last_seq = -1;
static uint8_t g_last_out[256];
static size_t g_last_out_len;

static void send(uint8_t type, const uint8_t *payload, size_t len)
{
    const size_t n = pil_tx_frame(&g_tx, type, payload, len, g_frame);
    if (n > 0) {
        board_uart_write(g_frame, (int)n);
    }
}

static void send_log(const char *text)
{
    send(PIL_LOG, (const uint8_t *)text, strlen(text));
}

static void send_hello(void)
{
    pil_wr_t w;
    pil_wr_init(&w, g_pay, sizeof g_pay);
    pil_put_i32(&w, PIL_PROTOCOL_VERSION);
    pil_put_i32(&w, (int32_t)sizeof(loop_t));
    pil_put_i32(&w, (int32_t)sizeof(harmonic_t));
    pil_put_i32(&w, HARMONIC_MAX_DIM);
    send(PIL_HELLO, g_pay, w.at);
}

static void send_init(int32_t err, const char *detail)
{
    pil_wr_t w;
    char d[LOOP_DETAIL_LEN];
    memset(d, 0, sizeof d);
    strncpy(d, detail, sizeof d - 1);
    pil_wr_init(&w, g_pay, sizeof g_pay);
    pil_put_i32(&w, err);
    pil_put_bytes(&w, d, sizeof d);
    send(PIL_INIT, g_pay, w.at);
}

static void send_status(void)
{
    const size_t n = pil_status_pack(&g_loop, g_pay, sizeof g_pay);
    if (n > 0) {
        send(PIL_STATUS, g_pay, n);
    }
}

/* PIL_CONFIG: offset (4) + bytes; PIL_CONFIG_END: total (4) + CRC-32 (4). */
static void on_config(const uint8_t *p, uint16_t len)
{
    pil_rd_t r;
    pil_rd_init(&r, p, len);
    const int32_t off = pil_get_i32(&r);
    const size_t n = len - r.at;
    if (!r.ok || off != (int32_t)g_cfg_len || n > sizeof g_cfg - g_cfg_len) {
        g_cfg_len = UINT32_MAX;      /* poisoned until the next chunk at offset 0 */
        if (r.ok && off == 0 && n <= sizeof g_cfg) {
            g_cfg_len = 0;
        } else {
            return;
        }
    }
    memcpy(g_cfg + g_cfg_len, p + r.at, n);
    g_cfg_len += (uint32_t)n;
}

static void on_config_end(const uint8_t *p, uint16_t len)
{
    pil_rd_t r;
    pil_rd_init(&r, p, len);
    const uint32_t total = (uint32_t)pil_get_i32(&r);
    const uint32_t crc = (uint32_t)pil_get_i32(&r);
    if (g_running) {
        send_init(FIX_EDOMAIN, "configuration after the start: refused (the loop keeps running)");
        return;
    }
    if (!r.ok || g_cfg_len == UINT32_MAX || total != g_cfg_len) {
        send_init(PIL_INIT_RESEND, "configuration incomplete: chunks missing or out of order");
        g_cfg_len = 0;
        return;
    }
    if (pil_crc32(0, g_cfg, g_cfg_len) != crc) {
        send_init(PIL_INIT_RESEND, "configuration corrupt: CRC-32 mismatch");
        g_cfg_len = 0;
        return;
    }
    if (!pil_setup_unpack(g_cfg, g_cfg_len, &g_setup)) {
        send_init(FIX_EDOMAIN, "configuration of the wrong length for this firmware's protocol");
        g_cfg_len = 0;
        return;
    }
    g_cfg_len = 0;
    send(PIL_CONFIG_OK, NULL, 0);     /* the host stops waiting to resend; loop_init may take seconds */
    g_setup.cfg.field = &g_field;
    const fix_err_t e = loop_init(&g_loop, &g_setup.cfg, &g_setup.traj);
    if (e != FIX_OK) {
        send_init((int32_t)e, g_loop.detail[0] != '\0' ? g_loop.detail : "refused by loop_init");
        return;
    }
    g_running = 1;
    send_init(0, "");
    send_status();
}

static void tick(const loop_input_t *in, int32_t missed)
{
    static pil_output_t o;
    pil_tick_begin();
    if (g_stop) {
        loop_request_stop(&g_loop);
        g_stop = 0;
    }
    o.utime = g_loop.t_us;
    o.state_seq = in->present ? in->seq : -1;
    loop_step(&g_loop, in, &o.out);
    o.tick = g_loop.tick;
    for (int i = 0; i < 2; i++) {
        o.x_path[i] = g_loop.x_path[i];
        o.x_cmd[i] = g_loop.x_cmd[i];
        o.tau_hat[i] = g_loop.tau_hat[i];
    }
    o.relax_work = g_loop.relax_work;
    o.missed = missed;
    strncpy(o.detail, o.out.stop_detail != NULL ? o.out.stop_detail : "", sizeof o.detail - 1);
    o.detail[sizeof o.detail - 1] = '\0';
    const size_t n = pil_output_pack(&o, g_pay, sizeof g_pay);
    if (n > 0) {
        send(PIL_OUTPUT, g_pay, n);
    }
    g_last_out_len = 0;
    if (in->present && n > 0 && n <= sizeof g_last_out) {
        memcpy(g_last_out, g_pay, n);
        g_last_out_len = n;
        g_last_seq = in->seq;
    }
    pil_tick_end();
}

static void on_state(const uint8_t *p, uint16_t len)
{
    static loop_input_t in;
    if (!pil_input_unpack(p, len, &in)) {
        g_bad_payloads++;
        return;
    }
    if (!g_running) {
        return;                      /* no configuration yet: nothing to tick */
    }
    if (g_setup.realtime) {
        if (in.present) {
            g_latest = in;           /* the tick takes the newest */
        }
    } else if (in.present && in.seq == g_last_seq && g_last_out_len > 0) {
        send(PIL_OUTPUT, g_last_out, g_last_out_len);   /* a resent state: its output again */
    } else {
        tick(&in, 0);
    }
}

/* One frame of the field dump. */
static void dump_step(void)
{
    const harmonic_t *h = &g_field;
    pil_wr_t w;
    pil_wr_init(&w, g_pay, sizeof g_pay);
    if (g_dump == 1) {
        pil_field_head_t f;
        memset(&f, 0, sizeof f);
        f.t_us = g_loop.t_us;
        f.rows = h->rows;
        f.cols = h->cols;
        f.k = h->k;
        f.residual = h->residual;
        f.converged = h->converged;
        f.sweeps = h->sweeps;
        f.vcycles = h->vcycles;
        f.work = h->work;
        f.n_learned = g_loop.nav.n_learned;
        f.theta[0] = g_loop.theta[0];
        f.theta[1] = g_loop.theta[1];
        const size_t n = pil_field_head_pack(&f, g_pay, sizeof g_pay);
        send(PIL_FIELD_HEAD, g_pay, n);
        g_dump = 2;
        g_dump_at = 0;
    } else if (g_dump == 2) {
        const int32_t cells = h->rows * h->cols;
        pil_put_i32(&w, g_dump_at);
        for (int k = 0; k < PIL_FIELD_CELLS_PER_FRAME && g_dump_at < cells; k++, g_dump_at++) {
            const int t = h->cell[g_dump_at] & 3;
            pil_put_u8(&w, (uint8_t)(t == HARMONIC_FREE && harmonic_cell_no_path(h, g_dump_at)
                                         ? 4 : t));
            pil_put_i32(&w, harmonic_cell_phi(h, g_dump_at));
        }
        send(PIL_FIELD_CELLS, g_pay, w.at);
        if (g_dump_at >= cells) {
            g_dump = 3;
            g_dump_at = 0;
        }
    } else if (g_dump == 3) {
        pil_put_i32(&w, g_dump_at);
        for (int k = 0; k < PIL_FIELD_LEARNED_PER_FRAME && g_dump_at < g_loop.nav.n_learned;
             k++, g_dump_at++) {
            pil_put_i32(&w, (int32_t)g_loop.nav.learned[g_dump_at]);
        }
        send(PIL_FIELD_LEARNED, g_pay, w.at);
        if (g_dump_at >= g_loop.nav.n_learned) {
            g_dump = 4;
        }
    } else {
        send(PIL_FIELD_END, g_pay, 0);
        g_dump = 0;
    }
}

static void on_frame(uint8_t type, const uint8_t *p, uint16_t len)
{
    switch (type) {
    case PIL_CONFIG:
        on_config(p, len);
        break;
    case PIL_CONFIG_END:
        on_config_end(p, len);
        break;
    case PIL_STATE:
        on_state(p, len);
        break;
    case PIL_STOP:
        g_stop = 1;
        break;
    case PIL_REQ_STATUS:
        if (g_running) {
            send_status();
        }
        break;
    case PIL_REQ_FIELD:
        if (g_running && g_loop.cfg.field_mode && g_dump == 0) {
            g_dump = 1;
        }
        break;
    default:
        send_log("unknown frame type: dropped");
        break;
    }
}

int main(void)
{
    static uint8_t rx[64];
    board_init();
    pil_rx_init(&g_rx);
    pil_tx_init(&g_tx);
    send_hello();
    uint32_t last_rx_ms = board_ms();
    for (;;) {
        const int n = board_uart_read(rx, (int)sizeof rx);
        for (int i = 0; i < n; i++) {
            if (pil_rx_byte(&g_rx, rx[i])) {
                on_frame(g_rx.type, g_rx.payload, g_rx.len);
            }
        }
        const uint32_t now = board_ms();
        if (n > 0) {
            last_rx_ms = now;
        } else if (g_rx.phase >= 2 && now - last_rx_ms > RX_IDLE_MS) {
            pil_rx_idle(&g_rx);
        }
        if (g_running && g_setup.realtime && board_tick_due()) {
            static loop_input_t none;
            const int32_t missed = (int32_t)board_missed_ticks();
            if (g_latest.present) {
                tick(&g_latest, missed);
                g_latest.present = 0;
            } else {
                tick(&none, missed);
            }
        } else if (g_dump != 0 && n == 0) {
            dump_step();
        }
    }
}
