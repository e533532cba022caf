/*
 * sim_cmdq.c - commands in flight (--command-delay). Contract: sim_cmdq.h.
 */
#include "sim_cmdq.h"

#include <string.h>

void sim_cmdq_init(sim_cmdq_t *q)
{
    memset(q, 0, sizeof(*q));
}

void sim_cmdq_reset(sim_cmdq_t *q)
{
    q->head = 0;
    q->count = 0;
}

int sim_cmdq_push(sim_cmdq_t *q, int64_t state_seq, const double tau[2], double t_arrival)
{
    int dropped = 0;
    if (q->count == SIM_CMDQ_CAP) {
        q->head = (q->head + 1) % SIM_CMDQ_CAP;
        q->count--;
        q->dropped++;
        dropped = 1;
    }
    sim_cmdq_entry_t *e = &q->e[(q->head + q->count) % SIM_CMDQ_CAP];
    e->state_seq = state_seq;
    e->tau[0] = tau[0];
    e->tau[1] = tau[1];
    e->t_arrival = t_arrival;
    q->count++;
    return dropped;
}

int sim_cmdq_take(sim_cmdq_t *q, int64_t max_seq, sim_cmdq_entry_t *out)
{
    sim_cmdq_entry_t keep[SIM_CMDQ_CAP];
    int nkeep = 0, found = 0;
    for (int i = 0; i < q->count; i++) {
        const sim_cmdq_entry_t *e = &q->e[(q->head + i) % SIM_CMDQ_CAP];
        if (e->state_seq <= max_seq) {
            *out = *e; /* later entries overwrite: the most recently pushed due one wins */
            found = 1;
        } else {
            keep[nkeep++] = *e;
        }
    }
    if (found) {
        memcpy(q->e, keep, (size_t)nkeep * sizeof(keep[0]));
        q->head = 0;
        q->count = nkeep;
    }
    return found;
}

int sim_cmdq_count(const sim_cmdq_t *q)
{
    return q->count;
}
