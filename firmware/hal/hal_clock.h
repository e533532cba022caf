/*
 * hal_clock.h - the host clock: CLOCK_MONOTONIC in nanoseconds and an
 * absolute-deadline sleep. Host HAL only.
 */
#ifndef HC_HAL_CLOCK_H
#define HC_HAL_CLOCK_H

#include <stdint.h>

#define HAL_NS_PER_US 1000
#define HAL_NS_PER_S  1000000000LL

/* Monotonic time, ns (arbitrary origin). */
int64_t hal_now_ns(void);
/* Sleeps until the monotonic time t_ns (returns at once if it has passed).
 * Returns 0, or -1 if a signal interrupted the sleep. */
int hal_sleep_until_ns(int64_t t_ns);
/* Lowers the timer slack of this thread so sleeps wake close to their deadline
 * (Linux; no-op elsewhere). With the environment variable HC_RT set to a comma-separated
 * list it also applies, each one fail-soft (a line on stderr says applied or why not):
 * fifo (SCHED_FIFO priority 80; root or CAP_SYS_NICE), mlock (mlockall current and future
 * pages), cpu=N (pin this thread and the threads it starts later to CPU N). Call it
 * before opening LCM so liblcm's receive thread inherits them. */
void hal_clock_setup(void);

#endif
