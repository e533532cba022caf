/*
 * hal_clock.c - CLOCK_MONOTONIC reads and TIMER_ABSTIME sleeps.
 */
/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): glibc feature macro */
#define _GNU_SOURCE   /* sched_setaffinity, CPU_SET (Linux) */
#include "hal/hal_clock.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#ifdef __linux__
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#endif

int64_t hal_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * HAL_NS_PER_S + ts.tv_nsec;
}

int hal_sleep_until_ns(int64_t t_ns)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(t_ns / HAL_NS_PER_S);
    ts.tv_nsec = (long)(t_ns % HAL_NS_PER_S);
    int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
    return rc == 0 ? 0 : -1;
}

/* HC_RT: optional real-time measures, comma separated, each fail-soft (see hal_clock.h). */
static void rt_setup(const char *spec)
{
    char buf[128];
    snprintf(buf, sizeof buf, "%s", spec);
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok != NULL;
         tok = strtok_r(NULL, ",", &save)) {
        int ok = 0;
        const char *what = tok;
#ifdef __linux__
        if (strcmp(tok, "fifo") == 0) {
            struct sched_param sp;
            memset(&sp, 0, sizeof sp);
            sp.sched_priority = 80;
            what = "SCHED_FIFO 80";
            ok = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
        } else if (strcmp(tok, "mlock") == 0) {
            what = "mlockall";
            ok = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
        } else if (strncmp(tok, "cpu=", 4) == 0) {
            char *end = NULL;
            const long cpu = strtol(tok + 4, &end, 10);
            if (end != tok + 4 && *end == '\0' && cpu >= 0 && cpu < CPU_SETSIZE) {
                cpu_set_t set;
                CPU_ZERO(&set);
                CPU_SET((int)cpu, &set);
                ok = sched_setaffinity(0, sizeof set, &set) == 0;
            } else {
                errno = EINVAL;
            }
        } else {
            errno = EINVAL;
        }
#else
        errno = ENOSYS;
#endif
        if (ok) {
            fprintf(stderr, "firmware: HC_RT: %s: applied\n", what);
        } else {
            fprintf(stderr, "firmware: HC_RT: %s: not applied (%s)%s\n", what, strerror(errno),
                    errno == EINVAL ? "; expected fifo, mlock, cpu=N" : "");
        }
    }
}

void hal_clock_setup(void)
{
#if defined(__linux__) && defined(PR_SET_TIMERSLACK)
    (void)prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);   /* 1 us instead of 50 us */
#endif
    const char *rt = getenv("HC_RT");
    if (rt != NULL && rt[0] != '\0') {
        rt_setup(rt);
    }
}
