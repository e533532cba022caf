/*
 * hal_pil_link.c - the bridge's serial link to the board (hal_pil_internal.h): the Unix
 * socket QEMU connects the board's USART1 to, frames out, frames in (the board's answers
 * into g_pil and the mirror fw->loop, the field dump reassembled into fw->loop.nav.h,
 * g_cells, g_phi and fw->loop.nav.learned), and waiting for an answer by QEMU's CPU time.
 */
#include "hal/hal_pil_internal.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "hal/hal_clock.h"

/* Waits, wall time (the others: hal_pil.c) */
#define CONNECT_MS 15000      /* QEMU starts and connects to the link socket */
#define REPLY_WALL_MS 600000  /* an answer: at most this much wall time (a stopped QEMU) */

/* The socket and the connection (this file's own). */
static struct {
    int lfd, fd;
    char dir[64], sock[108];
    uint8_t frame[PIL_MAX_FRAME];
} g_link = { .lfd = -1, .fd = -1 };

void link_send(uint8_t type, const uint8_t *payload, size_t len)
{
    if (g_pil.dead) {
        return;
    }
    const size_t n = pil_tx_frame(&g_pil.tx, type, payload, len, g_link.frame);
    size_t at = 0;
    while (at < n) {
        const ssize_t w = write(g_link.fd, g_link.frame + at, n - at);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w <= 0) {
            bridge_fault("writing to the board's link failed (%s): QEMU gone?", strerror(errno));
            return;
        }
        at += (size_t)w;
    }
    g_pil.bytes_out += (int64_t)n;
}

/* ---- frames from the board -------------------------------------------------- */

static void on_field_cells(const uint8_t *p, uint16_t len)
{
    const harmonic_t *h = g_pil.fw->loop.nav.h;
    pil_rd_t r;
    pil_rd_init(&r, p, len);
    int32_t i = pil_get_i32(&r);
    const int32_t cells = h != NULL ? h->rows * h->cols : 0;
    while (r.ok && r.at < r.n) {
        const uint8_t t = pil_get_u8(&r);
        const int32_t phi = pil_get_i32(&r);
        if (!r.ok || i < 0 || i >= cells || i >= HARMONIC_MAX_CELLS) {
            g_pil.bad_payloads++;
            return;
        }
        g_cells[i] = (int8_t)t;
        g_phi[i] = (float)((double)phi / (double)HQ30_ONE);
        i++;
    }
}

static void on_field_learned(const uint8_t *p, uint16_t len)
{
    loop_t *l = &g_pil.fw->loop;
    pil_rd_t r;
    pil_rd_init(&r, p, len);
    int32_t k = pil_get_i32(&r);
    while (r.ok && r.at < r.n) {
        const int32_t c = pil_get_i32(&r);
        if (!r.ok || k < 0 || k >= HNAV_MAX_LEARNED) {
            g_pil.bad_payloads++;
            return;
        }
        l->nav.learned[k++] = (uint32_t)c;
    }
}

static void dispatch(uint8_t type, const uint8_t *p, uint16_t len)
{
    fw_t *fw = g_pil.fw;
    pil_rd_t r;
    pil_rd_init(&r, p, len);
    switch (type) {
    case PIL_HELLO: {
        const int32_t version = pil_get_i32(&r);
        if (version != PIL_PROTOCOL_VERSION) {
            char v[16];
            snprintf(v, sizeof v, "%d", (int)version);
            bridge_fault("the board speaks link protocol %s, this bridge "
                         PIL_STR(PIL_PROTOCOL_VERSION) ": rebuild the image (make m3-image)", v);
        }
        g_pil.got_hello = 1;
        break;
    }
    case PIL_INIT:
        g_pil.init_err = pil_get_i32(&r);
        pil_get_bytes(&r, g_pil.init_detail, sizeof g_pil.init_detail);
        g_pil.init_detail[sizeof g_pil.init_detail - 1] = '\0';
        g_pil.got_init = r.ok;
        if (!r.ok) {
            g_pil.bad_payloads++;
        }
        break;
    case PIL_OUTPUT:
        if (!pil_output_unpack(p, len, &g_pil.out)) {
            g_pil.bad_payloads++;
            break;
        }
        g_pil.got_output = 1;
        g_pil.outputs++;
        g_pil.last_output_ns = hal_now_ns();
        {   /* the mirror's per-tick values */
            loop_t *l = &fw->loop;
            l->tick = g_pil.out.tick;
            l->mode = g_pil.out.out.mode;
            l->stop_reason = g_pil.out.out.stop_reason;
            l->relax_work = g_pil.out.relax_work;
            for (int i = 0; i < 2; i++) {
                l->x_path[i] = g_pil.out.x_path[i];
                l->x_cmd[i] = g_pil.out.x_cmd[i];
                l->tau_hat[i] = g_pil.out.tau_hat[i];
            }
            g_pil.board_missed = g_pil.out.missed;
        }
        if (g_pil.modes != NULL) {   /* the k-th line goes with the plugin's k-th count */
            fprintf(g_pil.modes, "%lld %d %lld %d\n", (long long)g_pil.out.tick,
                    (int)g_pil.out.out.mode, (long long)g_pil.out.relax_work,
                    g_pil.out.state_seq >= 0 ? 1 : 0);
        }
        if (!fw->args.lockstep) {
            bridge_rt_output(fw);
        }
        break;
    case PIL_STATUS: {
        int32_t no_path = 0;
        if (!pil_status_unpack(p, len, &fw->loop, &no_path)) {
            g_pil.bad_payloads++;
            break;
        }
        fw->start_no_path = no_path;
        g_pil.got_status = 1;
        break;
    }
    case PIL_FIELD_HEAD: {
        pil_field_head_t f;
        harmonic_t *h = fw->loop.nav.h;
        if (h == NULL || !pil_field_head_unpack(p, len, &f) || f.rows < 1 || f.cols < 1 ||
            f.rows > HARMONIC_MAX_DIM || f.cols > HARMONIC_MAX_DIM || f.n_learned < 0 ||
            f.n_learned > HNAV_MAX_LEARNED) {
            g_pil.bad_payloads++;
            break;
        }
        h->rows = f.rows;
        h->cols = f.cols;
        h->k = f.k;
        h->residual = f.residual;
        h->converged = f.converged;
        h->sweeps = f.sweeps;
        h->vcycles = f.vcycles;
        h->work = f.work;
        fw->loop.nav.n_learned = f.n_learned;
        fw->loop.theta[0] = f.theta[0];
        fw->loop.theta[1] = f.theta[1];
        fw->loop.t_us = f.t_us;
        break;
    }
    case PIL_FIELD_CELLS:
        on_field_cells(p, len);
        break;
    case PIL_FIELD_LEARNED:
        on_field_learned(p, len);
        break;
    case PIL_FIELD_END:
        g_pil.field_done = 1;
        break;
    case PIL_CONFIG_OK:
        g_pil.got_config_ok = 1;
        break;
    case PIL_LOG: {
        char text[PIL_MAX_PAYLOAD + 1];
        memcpy(text, p, len);
        text[len] = '\0';
        fprintf(stderr, "firmware: board: %s\n", text);
        g_pil.logs++;
        break;
    }
    default:
        g_pil.unknown++;
        break;
    }
}

/* Reads what the link has within timeout_ms (0: only what is there now) and dispatches
 * the frames; -1 after a fault (EOF: QEMU closed the link). */
int link_pump(int timeout_ms)
{
    if (g_pil.dead) {
        return -1;
    }
    struct pollfd pfd = { .fd = g_link.fd, .events = POLLIN };
    const int rc = poll(&pfd, 1, timeout_ms);
    if (rc < 0) {
        return errno == EINTR ? 0 : -1;
    }
    if (rc == 0) {
        return 0;
    }
    uint8_t buf[4096];
    const ssize_t n = read(g_link.fd, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) {
        return 0;
    }
    if (n <= 0) {
        /* the link closes when QEMU dies: give waitpid a moment to say how */
        for (int i = 0; i < 50 && qemu_running() && !qemu_exited(); i++) {
            const struct timespec ts = { 0, 4000000 };
            nanosleep(&ts, NULL);
        }
        if (!g_pil.dead) {
            bridge_fault("the board's link closed (%s)",
                         n == 0 ? "QEMU closed the socket" : strerror(errno));
        }
        return -1;
    }
    g_pil.bytes_in += n;
    for (ssize_t i = 0; i < n; i++) {
        if (pil_rx_byte(&g_pil.rx, buf[i])) {
            dispatch(g_pil.rx.type, g_pil.rx.payload, g_pil.rx.len);
        }
    }
    return 1;
}

/* link_await, but quiet = 1: a timeout returns 1 and is no fault (the caller retries). */
int link_await_or(const int *flag, int timeout_ms, const char *what, int quiet)
{
    const int64_t t0 = hal_now_ns(), cpu0 = qemu_cpu_ms();
    int64_t end = t0 + (int64_t)(cpu0 >= 0 && timeout_ms < REPLY_WALL_MS ? REPLY_WALL_MS : timeout_ms) * 1000000;
    int quitting = 0;
    while (!*flag) {
        if (g_pil.dead || qemu_exited()) {
            return -1;
        }
        if (g_quit && !quitting) {        /* SIGINT/SIGTERM: an answer gets 1 s at most */
            quitting = 1;
            const int64_t soon = hal_now_ns() + 1000000000;
            end = soon < end ? soon : end;
        }
        const int64_t left = end - hal_now_ns();
        const int64_t cpu = cpu0 >= 0 && !quitting ? qemu_cpu_ms() : -1;
        if (left <= 0 || (cpu >= 0 && cpu - cpu0 > timeout_ms)) {
            if (quiet && !quitting) {
                return 1;
            }
            char why[200];
            snprintf(why, sizeof why, "%s in time: silent link (QEMU ran %lld ms of CPU and %lld ms of "
                     "wall time meanwhile)", what, (long long)(cpu >= 0 ? cpu - cpu0 : -1),
                     (long long)((hal_now_ns() - t0) / 1000000));
            bridge_fault("the board did not send %s", why);
            return -1;
        }
        const int64_t wait_ms = left / 1000000 + 1;
        if (link_pump((int)(wait_ms < 200 ? wait_ms : 200)) < 0) {   /* (QEMU's CPU time: looked at 5x a second) */
            return -1;
        }
    }
    return 0;
}

int link_await(const int *flag, int timeout_ms, const char *what)
{
    return link_await_or(flag, timeout_ms, what, 0);
}

/* Waits for a or b (quietly, timeout_ms of QEMU CPU time): 0 when one came, 1 on the
 * timeout, -1 on a fault. */
int link_await_either(const int *a, const int *b, int timeout_ms)
{
    static int either;
    either = 0;
    const int64_t t0 = hal_now_ns(), cpu0 = qemu_cpu_ms();
    for (;;) {
        if (*a || *b) {
            return 0;
        }
        const int rc = link_await_or(&either, 20, "", 1);   /* pumps the link for 20 ms of QEMU CPU */
        if (rc < 0) {
            return -1;
        }
        const int64_t cpu = qemu_cpu_ms();
        const int64_t spent = cpu0 >= 0 && cpu >= 0 ? cpu - cpu0 : (hal_now_ns() - t0) / 1000000;
        if (!*a && !*b && (spent > timeout_ms || (hal_now_ns() - t0) / 1000000 > REPLY_WALL_MS)) {
            return 1;
        }
    }
}

/* ---- the socket ----------------------------------------------------------------- */

int link_open(void)
{
    snprintf(g_link.dir, sizeof g_link.dir, "/tmp/hc-pil-XXXXXX");
    if (mkdtemp(g_link.dir) == NULL) {
        bridge_fault("cannot make a directory for the link socket: %s", strerror(errno));
        return -1;
    }
    snprintf(g_link.sock, sizeof g_link.sock, "%s/link.sock", g_link.dir);
    g_link.lfd = socket(AF_UNIX, SOCK_STREAM, 0);
    struct sockaddr_un sa;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    snprintf(sa.sun_path, sizeof sa.sun_path, "%s", g_link.sock);
    if (g_link.lfd < 0 || bind(g_link.lfd, (struct sockaddr *)&sa, sizeof sa) != 0 ||
        listen(g_link.lfd, 1) != 0) {
        bridge_fault("cannot listen on the link socket: %s", strerror(errno));
        return -1;
    }
    return 0;
}

int link_accept(void)
{
    const int64_t end = hal_now_ns() + (int64_t)CONNECT_MS * 1000000;
    while (hal_now_ns() < end) {
        if (qemu_exited()) {
            return -1;
        }
        struct pollfd pfd = { .fd = g_link.lfd, .events = POLLIN };
        if (poll(&pfd, 1, 50) == 1) {
            g_link.fd = accept(g_link.lfd, NULL, NULL);
            if (g_link.fd >= 0) {
                return 0;
            }
        }
    }
    bridge_fault("QEMU did not connect to the link socket within %s ms", "15000");
    return -1;
}

const char *link_socket(void)
{
    return g_link.sock;
}

void link_close(void)
{
    if (g_link.fd >= 0) {
        close(g_link.fd);
        g_link.fd = -1;
    }
    if (g_link.lfd >= 0) {
        close(g_link.lfd);
        g_link.lfd = -1;
        unlink(g_link.sock);
    }
    if (g_link.dir[0] != '\0') {
        rmdir(g_link.dir);
        g_link.dir[0] = '\0';
    }
}
