/*
 * sim_cmdq.h - the torque commands in flight between the controller and the motors: a small
 * queue that implements --command-delay N (sample, compute, hold: the torque computed from
 * state n acts from the start of control period n + N).
 *
 * Entries are (state_seq, tau, arrival time) in arrival order. sim_cmdq_take(q, n - N, ...) at
 * the start of period n removes every entry that answers a state <= n - N and hands back the
 * most recently pushed of them (the newest command that is due); entries for later states stay.
 *  - lockstep: one push per period (the answer to state n, zero torque if it was rejected),
 *    then take(n - N): exactly the answer to state n - N, nothing during the first N periods.
 *  - realtime: a push per valid command as it arrives; take(n - N) at each period start.
 * Capacity SIM_CMDQ_CAP: pushing into a full queue drops the oldest entry (counted). A realtime
 * controller answers at most about one command per period, so with N <= SIM_CMDQ_MAX_DELAY
 * the queue holds at most ~N + 1 entries; the margin covers bursts after a descheduling.
 * Pure: no allocation, no I/O, no clock (the arrival time is the caller's number).
 */
#ifndef HC_SIM_CMDQ_H
#define HC_SIM_CMDQ_H

#include <stdint.h>

#define SIM_CMDQ_MAX_DELAY 10   /* control periods: the largest --command-delay */
#define SIM_CMDQ_CAP 64         /* entries */

typedef struct {
    int64_t state_seq;  /* seq of the ARM_STATE the command answers */
    double tau[2];      /* N m */
    double t_arrival;   /* s (caller's clock): when it arrived */
} sim_cmdq_entry_t;

typedef struct {
    sim_cmdq_entry_t e[SIM_CMDQ_CAP]; /* ring, oldest at head */
    int head, count;
    uint64_t dropped;                 /* entries lost to a full queue */
} sim_cmdq_t;

/* Empty queue, dropped counter 0 (call once before first use). */
void sim_cmdq_init(sim_cmdq_t *q);
void sim_cmdq_reset(sim_cmdq_t *q);  /* empty; the drop counter is kept */
/* Append a command. Returns 0, or 1 if the queue was full and its oldest entry was dropped. */
int sim_cmdq_push(sim_cmdq_t *q, int64_t state_seq, const double tau[2], double t_arrival);
/* Remove every entry with state_seq <= max_seq. If there was one, *out is the most recently
 * pushed of them and 1 is returned; otherwise *out is untouched and 0 is returned. */
int sim_cmdq_take(sim_cmdq_t *q, int64_t max_seq, sim_cmdq_entry_t *out);
int sim_cmdq_count(const sim_cmdq_t *q);

#endif
