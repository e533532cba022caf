/*
 * hal_pil.c - the processor-in-the-loop bridge (hal_pil.h, docs/m3_target.md): the start
 * sequence (the link, QEMU, the configuration, loop_init's answer), the lockstep tick, the
 * real-time loop and its published outputs, the status and field requests, closing. The
 * link to the board is hal_pil_link.c, the QEMU process hal_pil_qemu.c (what the three
 * share: hal_pil_internal.h).
 */
#include "hal/hal_pil.h"
#include "hal/hal_pil_internal.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hal/hal_clock.h"

/* Waits, wall time (QEMU is an emulator: generous, but a dead board is still found; the link's
 * own: hal_pil_link.c). */
#define HELLO_MS 15000        /* the board's reset handler runs and says PIL_HELLO */
#define INIT_MS 300000        /* loop_init on the board (the field's start relaxation) */
#define REPLY_MS 5000         /* a tick, a status, a field dump: of QEMU's CPU time (link_await),
                               * and at most REPLY_WALL_MS of wall time (a stopped QEMU) */
#define RESEND_MS 1000        /* lockstep: a state without an answer after this much QEMU CPU
                               * time is sent again, at most RESENDS times (hal_pil_tick) */
#define RESENDS 4
#define CONFIG_SENDS 4        /* the configuration: sent at most this many times when the board
                               * says it arrived incomplete (PIL_INIT_RESEND) or says nothing
                               * within RESEND_MS of QEMU CPU time (neither PIL_CONFIG_OK nor
                               * PIL_INIT: its end frame was lost) */
#define SILENT_MS 500         /* real-time clock: no PIL_OUTPUT for this long = board stopped */

pil_t g_pil;

void bridge_fault(const char *fmt, const char *arg)
{
    if (!g_pil.dead) {
        fprintf(stderr, "firmware: m3: ");
        fprintf(stderr, fmt, arg);
        fprintf(stderr, "\n");
    }
    g_pil.dead = 1;
    if (g_pil.fw != NULL) {
        g_pil.fw->failed = 1;
    }
}

/* ---- start: the link, QEMU, the configuration ------------------------------- */

static int send_config(const fw_t *fw, const loop_config_t *cfg, const traj_t *traj)
{
    static pil_setup_t s;
    static uint8_t buf[PIL_CONFIG_MAX];
    memset(&s, 0, sizeof s);
    s.cfg = *cfg;
    s.cfg.field = NULL;
    s.traj = *traj;
    s.realtime = !fw->args.lockstep;
    const size_t n = pil_setup_pack(&s, buf, sizeof buf);
    if (n == 0) {
        bridge_fault("the configuration does not fit the link's %s bytes", "PIL_CONFIG_MAX");
        return -1;
    }
    /* HC_PIL_DROP_CONFIG=N: a test's instrument (test_pil): the first chunk of the first N
     * sends is not sent, as if the link had lost it */
    static int sends;
    const char *drop = getenv("HC_PIL_DROP_CONFIG");
    const int lose_first = drop != NULL && sends < (int)strtol(drop, NULL, 10);
    sends++;
    for (size_t at = 0; at < n;) {
        const size_t chunk = n - at < PIL_MAX_PAYLOAD - 4 ? n - at : PIL_MAX_PAYLOAD - 4;
        pil_wr_t w;
        pil_wr_init(&w, g_pil.pay, sizeof g_pil.pay);
        pil_put_i32(&w, (int32_t)at);
        pil_put_bytes(&w, buf + at, chunk);
        if (!(lose_first && at == 0)) {
            link_send(PIL_CONFIG, g_pil.pay, w.at);
        }
        at += chunk;
    }
    pil_wr_t w;
    pil_wr_init(&w, g_pil.pay, sizeof g_pil.pay);
    pil_put_i32(&w, (int32_t)n);
    pil_put_i32(&w, (int32_t)pil_crc32(0, buf, n));
    link_send(PIL_CONFIG_END, g_pil.pay, w.at);
    fprintf(stderr, "firmware: m3: configuration sent (%zu bytes in %zu frames)\n", n,
            (n + PIL_MAX_PAYLOAD - 5) / (PIL_MAX_PAYLOAD - 4) + 1);
    return g_pil.dead ? -1 : 0;
}

int hal_pil_start(fw_t *fw, const loop_config_t *cfg, const traj_t *traj)
{
    g_pil.fw = fw;
    pil_rx_init(&g_pil.rx);
    pil_tx_init(&g_pil.tx);
    /* the mirror: the host's configuration; the state comes from the board */
    memset(&fw->loop, 0, sizeof fw->loop);
    fw->loop.cfg = *cfg;
    fw->loop.comp.cfg = cfg->comp;
    fw->loop.nav.cfg = cfg->nav;
    fw->loop.nav.h = cfg->field_mode ? cfg->field : NULL;
    if (fw->args.m3_counts[0] != '\0') {
        char path[HAL_BUS_KEY_MAX + 8];
        snprintf(path, sizeof path, "%s.modes", fw->args.m3_counts);
        g_pil.modes = fopen(path, "w");
        if (g_pil.modes == NULL) {
            bridge_fault("cannot write '%s'", path);
            return 1;
        }
        fprintf(g_pil.modes, "# tick mode relax_work state (1: a state, 0: a wait tick or "
                "none); line k <-> the plugin's k-th tick\n");
    }
    if (link_open() != 0 || qemu_spawn(fw, link_socket()) != 0 || link_accept() != 0 ||
        link_await(&g_pil.got_hello, HELLO_MS, "PIL_HELLO after reset") != 0) {
        return 1;
    }
    /* The configuration, again while the link lost part of it: a frame cut by a silence of
     * the link (QEMU descheduled on a loaded host) is dropped by the board's decoder. */
    int64_t t0 = 0;
    for (int sends = 1;; sends++) {
        g_pil.got_config_ok = 0;
        g_pil.got_init = 0;
        if (send_config(fw, cfg, traj) != 0) {
            return 1;
        }
        t0 = hal_now_ns();
        const int rc = link_await_either(&g_pil.got_config_ok, &g_pil.got_init, RESEND_MS);
        if (rc < 0) {
            return 1;
        }
        const int lost = rc == 1 || (g_pil.got_init && g_pil.init_err == PIL_INIT_RESEND);
        if (!lost) {
            break;
        }
        if (sends >= CONFIG_SENDS) {
            bridge_fault("the configuration did not reach the board intact in %s sends (the "
                         "link loses frames: a loaded host?)", PIL_STR(CONFIG_SENDS));
            return 1;
        }
        g_pil.config_resends++;
        fprintf(stderr, "firmware: m3: configuration sent again: %s\n",
                rc == 1 ? "no answer from the board" : g_pil.init_detail);
    }
    if (link_await(&g_pil.got_init, INIT_MS, "loop_init's answer (PIL_INIT)") != 0) {
        return 1;
    }
    if (g_pil.init_err != 0) {   /* the reason, as loop_init's on the host, in the mirror */
        fprintf(stderr, "firmware: m3: the board's loop_init refused the configuration: %s\n",
                g_pil.init_detail[0] != '\0' ? g_pil.init_detail : "(no detail)");
        memcpy(fw->loop.detail, g_pil.init_detail, sizeof fw->loop.detail);
        fw->loop.detail[sizeof fw->loop.detail - 1] = '\0';
        return 2;
    }
    if (link_await(&g_pil.got_status, REPLY_MS, "its state after loop_init (PIL_STATUS)") != 0) {
        return 1;
    }
    fprintf(stderr, "firmware: m3: loop_init on the board took %.3f s of wall time (QEMU)\n",
            (double)(hal_now_ns() - t0) / 1e9);
    return 0;
}

/* ---- the loop ------------------------------------------------------------------ */

void hal_pil_operator_stop(fw_t *fw)
{
    (void)fw;
    if (hal_opstop_take(&g_opstop)) {           /* verified here, acted on by the board */
        link_send(PIL_STOP, NULL, 0);
    }
}

/* One lockstep tick on the board (hal_pil.h). */
int hal_pil_tick(fw_t *fw, const loop_input_t *in, loop_output_t *out)
{
    const size_t n = pil_input_pack(in, g_pil.pay, sizeof g_pil.pay);
    g_pil.got_output = 0;
    link_send(PIL_STATE, g_pil.pay, n);
    /* A state frame the board dropped (its decoder drops a frame cut by 20 ms of silence, which
     * a loaded host can make) would stall the lockstep: a state without an answer after
     * RESEND_MS of QEMU's CPU time is sent again, and the board answers a state it has ticked
     * with that tick's output, not a second tick (pil_main.c). Wait ticks are not resent. */
    int rc = 1;
    for (int attempt = 0; rc == 1 && in->present && attempt < RESENDS; attempt++) {
        rc = link_await_or(&g_pil.got_output, RESEND_MS, "a tick's output (PIL_OUTPUT)", 1);
        if (rc == 1) {
            const size_t m = pil_input_pack(in, g_pil.pay, sizeof g_pil.pay);
            link_send(PIL_STATE, g_pil.pay, m);
            g_pil.resends++;
        }
    }
    if (rc != 0 && link_await(&g_pil.got_output, REPLY_MS, "a tick's output (PIL_OUTPUT)") != 0) {
        fw->failed = 1;
        return -1;
    }
    *out = g_pil.out.out;                       /* stop_detail points into g_pil.out */
    return 0;
}

/* Real-time clock: a tick's output from the board, published as it arrives. */
void bridge_rt_output(fw_t *fw)
{
    hc_arm_command_t c;
    fill_command(fw, &g_pil.out.out, g_pil.out.utime, g_pil.out.state_seq, 0, &c);
    hal_wrist_publish_first(&g_wrist, fw->io.lcm, g_pil.out.utime);
    hal_lcm_publish_command(&fw->io, &c);
    fw->deadline_misses = g_pil.out.missed;
    if (g_pil.out.out.mode != fw->prev_mode) {
        print_mode_change(fw, &g_pil.out.out, g_pil.out.utime);
    }
}

void hal_pil_run_realtime(fw_t *fw)
{
    g_pil.last_output_ns = hal_now_ns();
    while (!g_quit && !g_pil.dead) {
        hal_lcm_wait(&fw->io, 200000);   /* 0.2 ms on the bus, then the link */
        hc_arm_state_t s;
        if (hal_lcm_take_state(&fw->io, &s)) {
            loop_input_t in;
            hal_state_to_input(&s, &in);
            const size_t n = pil_input_pack(&in, g_pil.pay, sizeof g_pil.pay);
            link_send(PIL_STATE, g_pil.pay, n);
        }
        hal_pil_operator_stop(fw);
        while (link_pump(0) > 0) {
        }
        const int64_t now = hal_now_ns();
        if (now - g_pil.last_output_ns > (int64_t)SILENT_MS * 1000000) {
            bridge_fault("the board sent no tick for %s ms: stopped (QEMU hung?)", "500");
        }
        status_if_due(fw, now);
    }
    fw->failed = fw->failed || g_pil.dead;
}

int hal_pil_status(fw_t *fw)
{
    (void)fw;
    g_pil.got_status = 0;
    link_send(PIL_REQ_STATUS, NULL, 0);
    return link_await(&g_pil.got_status, REPLY_MS, "its state (PIL_STATUS)");
}

int hal_pil_field(fw_t *fw)
{
    (void)fw;
    g_pil.field_done = 0;
    link_send(PIL_REQ_FIELD, NULL, 0);
    return link_await(&g_pil.field_done, REPLY_MS, "the field (PIL_FIELD_END)");
}

void hal_pil_close(fw_t *fw)
{
    (void)fw;
    qemu_stop();
    link_close();
    if (g_pil.modes != NULL) {
        if (fclose(g_pil.modes) != 0) {
            fprintf(stderr, "firmware: m3: writing the tick modes file failed: %s\n",
                    strerror(errno));
        }
        g_pil.modes = NULL;
    }
    const pil_rx_t *r = &g_pil.rx;
    fprintf(stderr, "firmware: m3 link: in %lu frames (%lld bytes), %lu corrupt, %lu oversized, "
            "%lu truncated, %lu lost, %lu junk bytes, %lld undecodable, %lld unknown; out %lu "
            "frames (%lld bytes); %lld tick outputs, %lld states resent, configuration resent %d "
            "times, board log lines %lld, board deadline misses %d\n", (unsigned long)r->frames, (long long)g_pil.bytes_in,
            (unsigned long)r->crc_errors, (unsigned long)r->oversized, (unsigned long)r->truncated,
            (unsigned long)r->lost, (unsigned long)r->junk_bytes, (long long)g_pil.bad_payloads,
            (long long)g_pil.unknown, (unsigned long)g_pil.tx.frames, (long long)g_pil.bytes_out,
            (long long)g_pil.outputs, (long long)g_pil.resends, g_pil.config_resends,
            (long long)g_pil.logs, (int)g_pil.board_missed);
}
