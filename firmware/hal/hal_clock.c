/*
 * hal_clock.c - CLOCK_MONOTONIC reads and TIMER_ABSTIME sleeps.
 */
#include "hal/hal_clock.h"

#include <errno.h>
#include <time.h>
#ifdef __linux__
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

void hal_clock_setup(void)
{
#if defined(__linux__) && defined(PR_SET_TIMERSLACK)
    (void)prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);   /* 1 us instead of 50 us */
#endif
}
