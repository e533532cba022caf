/*
 * hal_pil.c - the processor-in-the-loop bridge (hal_pil.h, docs/m3_target.md).
 */
#include "hal/hal_pil.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "hal/hal_clock.h"
#include "pil/pil_link.h"
#include "pil/pil_wire.h"

/* Waits, wall time (QEMU is an emulator: generous, but a dead board is still found). */
#define CONNECT_MS 15000      /* QEMU starts and connects to the link socket */
#define HELLO_MS 15000        /* the board's reset handler runs and says PIL_HELLO */
#define INIT_MS 300000        /* loop_init on the board (the field's start relaxation) */
#define REPLY_MS 5000         /* a tick, a status, a field dump: of QEMU's CPU time (below) */
#define REPLY_WALL_MS 600000  /* and at most this much wall time (a stopped QEMU) */
#define RESEND_MS 1000        /* lockstep: a state without an answer after this much QEMU CPU
                               * time is sent again, at most RESENDS times (hal_pil_tick) */
#define RESENDS 4
#define CONFIG_SENDS 4        /* the configuration: sent at most this many times when the board
                               * says it arrived incomplete (PIL_INIT_RESEND) or says nothing
                               * within RESEND_MS of QEMU CPU time (neither PIL_CONFIG_OK nor
                               * PIL_INIT: its end frame was lost) */
#define PIL_STR_(x) #x
#define PIL_STR(x) PIL_STR_(x)
#define SILENT_MS 500         /* real-time clock: no PIL_OUTPUT for this long = board stopped */

typedef struct {
    fw_t *fw;
    pid_t qemu;
    int64_t resends;              /* lockstep states sent again (hal_pil_tick) */
    int lfd, fd;
    char dir[64], sock[108];
    pil_rx_t rx;
    pil_tx_t tx;
    uint8_t frame[PIL_MAX_FRAME];
    uint8_t pay[PIL_MAX_PAYLOAD];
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
    FILE *modes;                  /* --m3-counts: COUNTS.modes, one line per tick (see below) */
} pil_t;

static pil_t g_pil = { .qemu = -1, .lfd = -1, .fd = -1 };

static void fault(const char *fmt, const char *arg)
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

static int qemu_exited(void)
{
    int st = 0;
    if (g_pil.qemu > 0 && waitpid(g_pil.qemu, &st, WNOHANG) == g_pil.qemu) {
        char why[64];
        if (WIFEXITED(st)) {
            snprintf(why, sizeof why, "exited with status %d", WEXITSTATUS(st));
        } else {
            snprintf(why, sizeof why, "was killed by signal %d", WIFSIGNALED(st) ? WTERMSIG(st) : 0);
        }
        g_pil.qemu = -1;
        fault("QEMU %s (its messages are above)", why);
        return 1;
    }
    return 0;
}

static void send_frame(uint8_t type, const uint8_t *payload, size_t len)
{
    if (g_pil.dead) {
        return;
    }
    const size_t n = pil_tx_frame(&g_pil.tx, type, payload, len, g_pil.frame);
    size_t at = 0;
    while (at < n) {
        const ssize_t w = write(g_pil.fd, g_pil.frame + at, n - at);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w <= 0) {
            fault("writing to the board's link failed (%s): QEMU gone?", strerror(errno));
            return;
        }
        at += (size_t)w;
    }
    g_pil.bytes_out += (int64_t)n;
}

/* ---- frames from the board -------------------------------------------------- */

static void rt_output(fw_t *fw);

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
            fault("the board speaks link protocol %s, this bridge " PIL_STR(PIL_PROTOCOL_VERSION)
                  ": rebuild the image (make m3-image)", v);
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
            rt_output(fw);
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
static int pump(int timeout_ms)
{
    if (g_pil.dead) {
        return -1;
    }
    struct pollfd pfd = { .fd = g_pil.fd, .events = POLLIN };
    const int rc = poll(&pfd, 1, timeout_ms);
    if (rc < 0) {
        return errno == EINTR ? 0 : -1;
    }
    if (rc == 0) {
        return 0;
    }
    uint8_t buf[4096];
    const ssize_t n = read(g_pil.fd, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) {
        return 0;
    }
    if (n <= 0) {
        /* the link closes when QEMU dies: give waitpid a moment to say how */
        for (int i = 0; i < 50 && g_pil.qemu > 0 && !qemu_exited(); i++) {
            const struct timespec ts = { 0, 4000000 };
            nanosleep(&ts, NULL);
        }
        if (!g_pil.dead) {
            fault("the board's link closed (%s)", n == 0 ? "QEMU closed the socket" : strerror(errno));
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

/* Pumps until *flag or timeout_ms of wall time (a fault names what was awaited). */
/* CPU time QEMU has used (user + system, ms; /proc/PID/stat fields 14 and 15), -1 if it
 * cannot be read. */
static int64_t qemu_cpu_ms(void)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)g_pil.qemu);
    FILE *f = g_pil.qemu > 0 ? fopen(path, "r") : NULL;
    if (f == NULL) {
        return -1;
    }
    const size_t n = fread(buf, 1, sizeof buf - 1, f);
    (void)fclose(f);
    buf[n] = '\0';
    const char *p = strrchr(buf, ')');    /* the command name may hold spaces */
    if (p == NULL) {
        return -1;
    }
    /* after ")": state (field 3) ... utime (14), stime (15), separated by single spaces */
    unsigned long long v[2] = { 0, 0 };
    for (int field = 3; field <= 15; field++) {
        p = strchr(p, ' ');
        if (p == NULL) {
            return -1;
        }
        p++;
        if (field >= 14) {
            char *end = NULL;
            errno = 0;
            v[field - 14] = strtoull(p, &end, 10);
            if (end == p || errno != 0) {
                return -1;
            }
        }
    }
    const long hz = sysconf(_SC_CLK_TCK);
    return hz > 0 ? (int64_t)((v[0] + v[1]) * 1000ULL / (unsigned long long)hz) : -1;
}

/* Wait for *flag: until QEMU has spent timeout_ms of CPU time on it (so that a host so loaded
 * that QEMU runs for a fraction of the wall time does not turn a slow board into a silent one:
 * a tick is at most 60,000 instructions, milliseconds of QEMU's CPU), or REPLY_WALL_MS of wall
 * time at most; where QEMU's CPU time cannot be read, timeout_ms of wall time. */
static int await_or(const int *flag, int timeout_ms, const char *what, int quiet);

static int await(const int *flag, int timeout_ms, const char *what)
{
    return await_or(flag, timeout_ms, what, 0);
}

/* Waits for a or b (quietly, timeout_ms of QEMU CPU time): 0 when one came, 1 on the
 * timeout, -1 on a fault. */
static int await_either(const int *a, const int *b, int timeout_ms)
{
    static int either;
    either = 0;
    const int64_t t0 = hal_now_ns(), cpu0 = qemu_cpu_ms();
    for (;;) {
        if (*a || *b) {
            return 0;
        }
        const int rc = await_or(&either, 20, "", 1);   /* pumps the link for 20 ms of QEMU CPU */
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

/* await, but quiet = 1: a timeout returns 1 and is no fault (the caller retries). */
static int await_or(const int *flag, int timeout_ms, const char *what, int quiet)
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
            fault("the board did not send %s", why);
            return -1;
        }
        const int64_t wait_ms = left / 1000000 + 1;
        if (pump((int)(wait_ms < 200 ? wait_ms : 200)) < 0) {   /* (QEMU's CPU time: looked at 5x a second) */
            return -1;
        }
    }
    return 0;
}

/* ---- start: QEMU, the link, the configuration -------------------------------- */

/* Entry address of symbol in the image, 0 if not found: arm-none-eabi-nm's output, run
 * without a shell (fork, exec, a pipe). */
static unsigned long symbol_address(const char *image, const char *symbol)
{
    int fds[2];
    if (pipe(fds) != 0) {
        return 0;
    }
    const pid_t pid = fork();
    if (pid < 0) {
        close(fds[0]);
        close(fds[1]);
        return 0;
    }
    if (pid == 0) {
        dup2(fds[1], 1);
        close(fds[0]);
        close(fds[1]);
        execlp("arm-none-eabi-nm", "arm-none-eabi-nm", image, (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    FILE *f = fdopen(fds[0], "r");
    unsigned long addr = 0;
    char line[256];
    while (f != NULL && fgets(line, sizeof line, f) != NULL) {
        /* "08006180 T pil_tick_begin" */
        char *end = NULL;
        const unsigned long a = strtoul(line, &end, 16);
        if (end == line || end == NULL || end[0] != ' ' || end[1] == '\0' || end[2] != ' ') {
            continue;
        }
        char *name = end + 3;
        name[strcspn(name, "\r\n")] = '\0';
        if (strcmp(name, symbol) == 0) {
            addr = a;
        }
    }
    if (f != NULL) {
        (void)fclose(f);
    } else {
        close(fds[0]);
    }
    int st;
    (void)waitpid(pid, &st, 0);
    return addr;
}

static int spawn_qemu(const fw_t *fw)
{
    const char *qemu = getenv("HC_QEMU");
    qemu = qemu != NULL && qemu[0] != '\0' ? qemu : "qemu-system-arm";
    const char *image = fw->args.m3_image;
    FILE *img = fopen(image, "rb");
    unsigned char magic[4] = { 0 };
    const size_t got = img != NULL ? fread(magic, 1, sizeof magic, img) : 0;
    if (img != NULL) {
        (void)fclose(img);
    }
    if (img == NULL) {
        fault("--m3-image '%s': not readable; build the board's image with 'make all'", image);
        return -1;
    }
    if (got != sizeof magic || memcmp(magic, "\177ELF", 4) != 0) {
        /* QEMU would load it as a raw image and run whatever it holds */
        fault("--m3-image '%s': not an ELF image (make all builds build/m3img/pil_main.elf)",
              image);
        return -1;
    }
    char chardev[200], plugin[1400] = "";
    snprintf(chardev, sizeof chardev, "socket,id=link,path=%s", g_pil.sock);
    if (fw->args.m3_counts[0] != '\0') {
        char dir[512];
        snprintf(dir, sizeof dir, "%s", image);
        char *slash = strrchr(dir, '/');
        if (slash != NULL) {
            *slash = '\0';
        } else {
            strcpy(dir, ".");
        }
        const unsigned long b = symbol_address(image, "pil_tick_begin");
        const unsigned long e = symbol_address(image, "pil_tick_end");
        if (b == 0 || e == 0) {
            fault("'%s' has no pil_tick_begin/pil_tick_end (arm-none-eabi-nm): not a PIL image?",
                  image);
            return -1;
        }
        snprintf(plugin, sizeof plugin, "%s/tickcount.so,begin=0x%lx,end=0x%lx,out=%s", dir,
                 b & ~1ul, e & ~1ul, fw->args.m3_counts);
        char so[600];
        snprintf(so, sizeof so, "%s/tickcount.so", dir);
        if (access(so, R_OK) != 0) {
            fault("the instruction-counting plugin '%s' is missing; build it with 'make m3-image'",
                  so);
            return -1;
        }
    }
    const char *argv[24];
    int n = 0;
    argv[n++] = qemu;
    argv[n++] = "-M";
    argv[n++] = "netduino2";
    argv[n++] = "-nographic";
    argv[n++] = "-monitor";
    argv[n++] = "none";
    argv[n++] = "-serial";
    argv[n++] = "chardev:link";
    argv[n++] = "-chardev";
    argv[n++] = chardev;
    argv[n++] = "-kernel";
    argv[n++] = image;
    if (plugin[0] != '\0') {
        argv[n++] = "-plugin";
        argv[n++] = plugin;
    }
    argv[n] = NULL;
    fprintf(stderr, "firmware: m3: starting");
    for (int i = 0; i < n; i++) {
        fprintf(stderr, " %s", argv[i]);
    }
    fprintf(stderr, "\n");
    fflush(stderr);
    const pid_t pid = fork();
    if (pid < 0) {
        fault("fork for QEMU failed: %s", strerror(errno));
        return -1;
    }
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);   /* QEMU never outlives the bridge */
        setpgid(0, 0);   /* tools/run's SIGINT to the firmware's group is the bridge's to act
                          * on: it asks the board for the final status, then stops QEMU */
        execvp(qemu, (char *const *)argv);
        fprintf(stderr, "firmware: m3: cannot start QEMU '%s': %s (Debian: qemu-system-arm; "
                "make deps installs it)\n", qemu, strerror(errno));
        _exit(127);
    }
    g_pil.qemu = pid;
    return 0;
}

static int open_link(void)
{
    snprintf(g_pil.dir, sizeof g_pil.dir, "/tmp/hc-pil-XXXXXX");
    if (mkdtemp(g_pil.dir) == NULL) {
        fault("cannot make a directory for the link socket: %s", strerror(errno));
        return -1;
    }
    snprintf(g_pil.sock, sizeof g_pil.sock, "%s/link.sock", g_pil.dir);
    g_pil.lfd = socket(AF_UNIX, SOCK_STREAM, 0);
    struct sockaddr_un sa;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    snprintf(sa.sun_path, sizeof sa.sun_path, "%s", g_pil.sock);
    if (g_pil.lfd < 0 || bind(g_pil.lfd, (struct sockaddr *)&sa, sizeof sa) != 0 ||
        listen(g_pil.lfd, 1) != 0) {
        fault("cannot listen on the link socket: %s", strerror(errno));
        return -1;
    }
    return 0;
}

static int accept_link(void)
{
    const int64_t end = hal_now_ns() + (int64_t)CONNECT_MS * 1000000;
    while (hal_now_ns() < end) {
        if (qemu_exited()) {
            return -1;
        }
        struct pollfd pfd = { .fd = g_pil.lfd, .events = POLLIN };
        if (poll(&pfd, 1, 50) == 1) {
            g_pil.fd = accept(g_pil.lfd, NULL, NULL);
            if (g_pil.fd >= 0) {
                return 0;
            }
        }
    }
    fault("QEMU did not connect to the link socket within %s ms", "15000");
    return -1;
}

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
        fault("the configuration does not fit the link's %s bytes", "PIL_CONFIG_MAX");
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
            send_frame(PIL_CONFIG, g_pil.pay, w.at);
        }
        at += chunk;
    }
    pil_wr_t w;
    pil_wr_init(&w, g_pil.pay, sizeof g_pil.pay);
    pil_put_i32(&w, (int32_t)n);
    pil_put_i32(&w, (int32_t)pil_crc32(0, buf, n));
    send_frame(PIL_CONFIG_END, g_pil.pay, w.at);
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
            fault("cannot write '%s'", path);
            return 1;
        }
        fprintf(g_pil.modes, "# tick mode relax_work state (1: a state, 0: a wait tick or "
                "none); line k <-> the plugin's k-th tick\n");
    }
    if (open_link() != 0 || spawn_qemu(fw) != 0 || accept_link() != 0 ||
        await(&g_pil.got_hello, HELLO_MS, "PIL_HELLO after reset") != 0) {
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
        const int rc = await_either(&g_pil.got_config_ok, &g_pil.got_init, RESEND_MS);
        if (rc < 0) {
            return 1;
        }
        const int lost = rc == 1 || (g_pil.got_init && g_pil.init_err == PIL_INIT_RESEND);
        if (!lost) {
            break;
        }
        if (sends >= CONFIG_SENDS) {
            fault("the configuration did not reach the board intact in %s sends (the link "
                  "loses frames: a loaded host?)", PIL_STR(CONFIG_SENDS));
            return 1;
        }
        g_pil.config_resends++;
        fprintf(stderr, "firmware: m3: configuration sent again: %s\n",
                rc == 1 ? "no answer from the board" : g_pil.init_detail);
    }
    if (await(&g_pil.got_init, INIT_MS, "loop_init's answer (PIL_INIT)") != 0) {
        return 1;
    }
    if (g_pil.init_err != 0) {   /* the reason, as loop_init's on the host, in the mirror */
        fprintf(stderr, "firmware: m3: the board's loop_init refused the configuration: %s\n",
                g_pil.init_detail[0] != '\0' ? g_pil.init_detail : "(no detail)");
        memcpy(fw->loop.detail, g_pil.init_detail, sizeof fw->loop.detail);
        fw->loop.detail[sizeof fw->loop.detail - 1] = '\0';
        return 2;
    }
    if (await(&g_pil.got_status, REPLY_MS, "its state after loop_init (PIL_STATUS)") != 0) {
        return 1;
    }
    fprintf(stderr, "firmware: m3: loop_init on the board took %.3f s of wall time (QEMU)\n",
            (double)(hal_now_ns() - t0) / 1e9);
    return 0;
}

/* ---- the loop ------------------------------------------------------------------ */

/* One lockstep tick on the board (hal_pil.h). */
void hal_pil_operator_stop(fw_t *fw)
{
    (void)fw;
    if (hal_opstop_take(&g_opstop)) {           /* verified here, acted on by the board */
        send_frame(PIL_STOP, NULL, 0);
    }
}

int hal_pil_tick(fw_t *fw, const loop_input_t *in, loop_output_t *out)
{
    const size_t n = pil_input_pack(in, g_pil.pay, sizeof g_pil.pay);
    g_pil.got_output = 0;
    send_frame(PIL_STATE, g_pil.pay, n);
    /* A state frame the board dropped (its decoder drops a frame cut by 20 ms of silence, which
     * a loaded host can make) would stall the lockstep: a state without an answer after
     * RESEND_MS of QEMU's CPU time is sent again, and the board answers a state it has ticked
     * with that tick's output, not a second tick (pil_main.c). Wait ticks are not resent. */
    int rc = 1;
    for (int attempt = 0; rc == 1 && in->present && attempt < RESENDS; attempt++) {
        rc = await_or(&g_pil.got_output, RESEND_MS, "a tick's output (PIL_OUTPUT)", 1);
        if (rc == 1) {
            const size_t m = pil_input_pack(in, g_pil.pay, sizeof g_pil.pay);
            send_frame(PIL_STATE, g_pil.pay, m);
            g_pil.resends++;
        }
    }
    if (rc != 0 && await(&g_pil.got_output, REPLY_MS, "a tick's output (PIL_OUTPUT)") != 0) {
        fw->failed = 1;
        return -1;
    }
    *out = g_pil.out.out;                       /* stop_detail points into g_pil.out */
    return 0;
}

/* Real-time clock: a tick's output from the board, published as it arrives. */
static void rt_output(fw_t *fw)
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
            send_frame(PIL_STATE, g_pil.pay, n);
        }
        hal_pil_operator_stop(fw);
        while (pump(0) > 0) {
        }
        const int64_t now = hal_now_ns();
        if (now - g_pil.last_output_ns > (int64_t)SILENT_MS * 1000000) {
            fault("the board sent no tick for %s ms: stopped (QEMU hung?)", "500");
        }
        status_if_due(fw, now);
    }
    fw->failed = fw->failed || g_pil.dead;
}

int hal_pil_status(fw_t *fw)
{
    (void)fw;
    g_pil.got_status = 0;
    send_frame(PIL_REQ_STATUS, NULL, 0);
    return await(&g_pil.got_status, REPLY_MS, "its state (PIL_STATUS)");
}

int hal_pil_field(fw_t *fw)
{
    (void)fw;
    g_pil.field_done = 0;
    send_frame(PIL_REQ_FIELD, NULL, 0);
    return await(&g_pil.field_done, REPLY_MS, "the field (PIL_FIELD_END)");
}

void hal_pil_close(fw_t *fw)
{
    (void)fw;
    if (g_pil.qemu > 0) {
        kill(g_pil.qemu, SIGTERM);
        int st;
        for (int i = 0; i < 100 && waitpid(g_pil.qemu, &st, WNOHANG) == 0; i++) {
            const struct timespec ts = { 0, 10000000 };
            nanosleep(&ts, NULL);
        }
        if (waitpid(g_pil.qemu, &st, WNOHANG) == 0) {
            kill(g_pil.qemu, SIGKILL);
            waitpid(g_pil.qemu, &st, 0);
        }
        g_pil.qemu = -1;
    }
    if (g_pil.fd >= 0) {
        close(g_pil.fd);
        g_pil.fd = -1;
    }
    if (g_pil.lfd >= 0) {
        close(g_pil.lfd);
        g_pil.lfd = -1;
        unlink(g_pil.sock);
    }
    if (g_pil.dir[0] != '\0') {
        rmdir(g_pil.dir);
        g_pil.dir[0] = '\0';
    }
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
