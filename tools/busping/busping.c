/*
 * busping.c - build/bin/busping: round trips on loopback, for make bench (item 7 of the
 * performance issue; docs/performance.md).
 *
 *   busping lcm URL N    ARM_STATE -> ARM_COMMAND through a lockstep firmware on URL
 *   busping udp N        a plain UDP ping-pong on 127.0.0.1 (the reference)
 *   busping sleep S      a bare 1 kHz clock_nanosleep(TIMER_ABSTIME) loop for S seconds:
 *                        how late each wake-up is after its release time (the real-time
 *                        jitter reference; timer slack 1 us, as the firmware sets it)
 *
 * lcm: publishes ARM_STATE seq 0, 1, ... and waits for the ARM_COMMAND whose state_seq
 *   answers it; each round trip is timed from just before lcm_publish to the return of the
 *   handler that saw the answer (CLOCK_MONOTONIC). The state's joints are the previous
 *   command's theta_d and theta_dot_d (perfect tracking), so the firmware stays on its
 *   normal path (TRACKING) instead of stopping on the tracking error. Both ends go through
 *   liblcm as the sim and firmware do (its receive thread, the multicast loopback).
 * udp: a child process echoes datagrams of the encoded ARM_STATE's size on 127.0.0.1; the
 *   parent times N send -> receive round trips with blocking calls.
 * The first WARMUP round trips are not counted (page faults, the first wake-ups). Prints one
 * line "busping: MODE n N median_us M p99_us P max_us X". Exit 0, 1 on a timeout (no answer
 * within 2 s) or a socket error (with the reason), 2 for bad arguments.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "hc_arm_command_t.h"
#include "hc_arm_state_t.h"

#define WARMUP 200
#define MAX_N 10000000L
#define TIMEOUT_NS 2000000000LL

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int cmp_i64(const void *a, const void *b)
{
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void report(const char *mode, int64_t *rt, long n)
{
    qsort(rt, (size_t)n, sizeof rt[0], cmp_i64);
    const long i99 = (n * 99 + 99) / 100 - 1;
    printf("busping: %s n %ld median_us %.2f p99_us %.2f max_us %.2f\n", mode, n,
           (double)rt[n / 2] / 1e3, (double)rt[i99 < 0 ? 0 : i99] / 1e3, (double)rt[n - 1] / 1e3);
}

/* ---- lcm ---------------------------------------------------------------------------------- */

typedef struct {
    int64_t want_seq;
    int answered;
    hc_arm_command_t last;
} ping_t;

static void on_command(const lcm_recv_buf_t *rbuf, const char *channel,
                       const hc_arm_command_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    ping_t *p = user;
    if (msg->state_seq == p->want_seq) {
        p->answered = 1;
        p->last = *msg;
    }
}

static int run_lcm(const char *url, long n)
{
    lcm_t *lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(stderr, "busping: cannot open LCM at %s\n", url);
        return 1;
    }
    ping_t p;
    memset(&p, 0, sizeof p);
    hc_arm_command_t_subscribe(lcm, "ARM_COMMAND", on_command, &p);
    const int fd = lcm_get_fileno(lcm);
    int64_t *rt = calloc((size_t)n, sizeof *rt);
    if (rt == NULL) {
        lcm_destroy(lcm);
        return 1;
    }
    hc_arm_state_t s;
    memset(&s, 0, sizeof s);
    s.theta[1] = 1.2;                  /* free_space's start */
    for (long i = 0; i < n + WARMUP; i++) {
        s.seq = i;
        s.utime = (int64_t)i * 1000;
        p.want_seq = i;
        p.answered = 0;
        const int64_t t0 = now_ns();
        hc_arm_state_t_publish(lcm, "ARM_STATE", &s);
        while (!p.answered) {
            const int64_t left = t0 + TIMEOUT_NS - now_ns();
            if (left <= 0) {
                fprintf(stderr, "busping: no ARM_COMMAND answering state seq %ld within 2 s "
                        "(is a lockstep firmware listening on %s?)\n", i, url);
                free(rt);
                lcm_destroy(lcm);
                return 1;
            }
            fd_set rfds;
            FD_ZERO(&rfds);
            FD_SET(fd, &rfds);
            struct timeval tv = { (time_t)(left / 1000000000LL), (long)(left % 1000000000LL / 1000) };
            const int rc = select(fd + 1, &rfds, NULL, NULL, &tv);
            if (rc > 0) {
                lcm_handle(lcm);
            } else if (rc < 0 && errno != EINTR) {
                perror("busping: select");
                free(rt);
                lcm_destroy(lcm);
                return 1;
            }
        }
        const int64_t t1 = now_ns();
        if (i >= WARMUP) {
            rt[i - WARMUP] = t1 - t0;
        }
        for (int k = 0; k < 2; k++) {
            s.theta[k] = p.last.theta_d[k];
            s.theta_dot[k] = p.last.theta_dot_d[k];
        }
    }
    report("lcm", rt, n);
    free(rt);
    lcm_destroy(lcm);
    return 0;
}

/* ---- udp ---------------------------------------------------------------------------------- */

static int run_udp(long n)
{
    hc_arm_state_t s;
    memset(&s, 0, sizeof s);
    const int size = hc_arm_state_t_encoded_size(&s);
    char buf[4096];
    if (size <= 0 || size > (int)sizeof buf) {
        return 1;
    }
    memset(buf, 0x5a, sizeof buf);
    int srv = socket(AF_INET, SOCK_DGRAM, 0), cli = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t alen = sizeof a;
    if (srv < 0 || cli < 0 || bind(srv, (struct sockaddr *)&a, sizeof a) != 0 ||
        getsockname(srv, (struct sockaddr *)&a, &alen) != 0) {
        perror("busping: udp socket");
        return 1;
    }
    const pid_t child = fork();
    if (child < 0) {
        perror("busping: fork");
        return 1;
    }
    if (child == 0) {                  /* echo until killed */
        close(cli);
        for (;;) {
            struct sockaddr_in from;
            socklen_t flen = sizeof from;
            const ssize_t k = recvfrom(srv, buf, sizeof buf, 0, (struct sockaddr *)&from, &flen);
            if (k > 0) {
                (void)sendto(srv, buf, (size_t)k, 0, (struct sockaddr *)&from, flen);
            }
        }
    }
    close(srv);
    struct timeval tv = { 2, 0 };
    setsockopt(cli, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    int64_t *rt = calloc((size_t)n, sizeof *rt);
    int rc = rt == NULL;
    for (long i = 0; rc == 0 && i < n + WARMUP; i++) {
        const int64_t t0 = now_ns();
        if (sendto(cli, buf, (size_t)size, 0, (struct sockaddr *)&a, sizeof a) != size ||
            recv(cli, buf, sizeof buf, 0) != size) {
            fprintf(stderr, "busping: udp round trip %ld: %s\n", i, strerror(errno));
            rc = 1;
            break;
        }
        if (i >= WARMUP) {
            rt[i - WARMUP] = now_ns() - t0;
        }
    }
    kill(child, SIGKILL);
    waitpid(child, NULL, 0);
    if (rc == 0) {
        report("udp", rt, n);
    }
    free(rt);
    close(cli);
    return rc;
}

/* ---- sleep ------------------------------------------------------------------------------- */

static int run_sleep(long seconds)
{
    const long n = seconds * 1000;
    int64_t *late = calloc((size_t)n, sizeof *late);
    if (late == NULL) {
        return 1;
    }
#ifdef PR_SET_TIMERSLACK
    (void)prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);
#endif
    int64_t release = now_ns();
    for (long i = 0; i < n; i++) {
        release += 1000000;
        struct timespec ts = { (time_t)(release / 1000000000LL), (long)(release % 1000000000LL) };
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
        const int64_t d = now_ns() - release;
        late[i] = d < 0 ? 0 : d;
    }
    report("sleep", late, n);
    free(late);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
        printf("usage: busping lcm URL N | busping udp N | busping sleep SECONDS\n"
               "  lcm URL N      N ARM_STATE -> ARM_COMMAND round trips through a lockstep firmware on URL\n"
               "  udp N          N plain UDP ping-pongs on 127.0.0.1 (the reference)\n"
               "  sleep SECONDS  a bare 1 kHz clock_nanosleep(TIMER_ABSTIME) loop: wake-up lateness\n"
               "prints 'busping: MODE n N median_us M p99_us P max_us X' (make bench)\n");
        return 0;
    }
    const int lcm_mode = argc == 4 && strcmp(argv[1], "lcm") == 0;
    const int udp_mode = argc == 3 && strcmp(argv[1], "udp") == 0;
    const int sleep_mode = argc == 3 && strcmp(argv[1], "sleep") == 0;
    if (!lcm_mode && !udp_mode && !sleep_mode) {
        fprintf(stderr, "usage: busping lcm URL N | busping udp N | busping sleep SECONDS\n");
        return 2;
    }
    char *end = NULL;
    const char *ns = argv[argc - 1];
    const long n = strtol(ns, &end, 10);
    if (end == ns || *end != '\0' || n < 1 || n > MAX_N) {
        fprintf(stderr, "busping: N: bad value '%s'; expected an integer in [1, %ld]\n", ns, MAX_N);
        return 2;
    }
    if (sleep_mode) {
        return n > 3600 ? (fprintf(stderr, "busping: sleep: at most 3600 s\n"), 2) : run_sleep(n);
    }
    return lcm_mode ? run_lcm(argv[2], n) : run_udp(n);
}
