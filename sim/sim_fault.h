/*
 * sim_fault.h - fault injection between the sim and the firmware (docs/faults.md), both
 * directions: what the sim publishes on ARM_STATE and what it receives on ARM_COMMAND pass
 * through one channel each. A plan is a list of windows "KIND_DIR@START+DURATION[:PARAM]"
 * (sim time, s) separated by ';', e.g. "drop_state@2+0.5; dup_command@1+0.2:2; loss_state@0+4:5".
 *
 * Kinds (PARAM, its default and range):
 *   drop     every message in the window is lost
 *   loss     each message is lost with probability PARAM % (default 5, (0, 100])
 *   delay    each message is delivered PARAM periods late (default 5, [1, SIM_FAULT_DELAY_MAX]);
 *            at the window's end the late ones still arrive, after newer ones (reordering)
 *   dup      each message is delivered 1 + PARAM times (default 1, [1, SIM_FAULT_DUP_MAX]);
 *            not a message that a delay or reorder window holds back at the same time
 *   reorder  messages are swapped in pairs: the first is held and delivered after the second
 *   replay   after each message, the one of PARAM periods earlier is delivered again, unchanged
 *            (default 100, [1, SIM_FAULT_HIST - 1])
 *   freeze   values stuck at the window's first message (seq and utime still advance)
 *   nan      a field NaN, inf a field +Inf, range a field out of range (which field: the
 *            caller's, SIM_FAULT_MANGLE_*)
 *   garbage  after each message, PARAM random bytes (default 64, [1, SIM_FAULT_MSG_MAX]) on the
 *            channel
 * Deterministic: the same plan, seed and message sequence give the same deliveries (its own
 * xoshiro stream, used only by loss and garbage).
 * The module is type-agnostic: a message is a plain struct of at most SIM_FAULT_MSG_MAX bytes
 * (copied by value; hc_arm_state_t, hc_arm_command_t have no pointers); the caller applies
 * the value faults (freeze, nan, inf, range) its type needs, flagged per delivery.
 * No allocation, no I/O, no clock: the caller passes the period number and the sim time.
 */
#ifndef HC_SIM_FAULT_H
#define HC_SIM_FAULT_H

#include <stddef.h>
#include <stdint.h>

#include "sim_rng.h"

#define SIM_FAULT_MAX 16          /* windows in a plan */
#define SIM_FAULT_TEXT_MAX 1024   /* characters of a plan */
#define SIM_FAULT_MSG_MAX 256     /* bytes of one message */
#define SIM_FAULT_DELAY_MAX 200   /* periods */
#define SIM_FAULT_DUP_MAX 4       /* extra copies */
#define SIM_FAULT_HIST 1024       /* messages kept for replay */
#define SIM_FAULT_QUEUE (SIM_FAULT_DELAY_MAX + 8)   /* delayed messages in flight */
#define SIM_FAULT_OUT_MAX (SIM_FAULT_QUEUE + SIM_FAULT_DUP_MAX + 4)  /* deliveries per pass */

typedef enum {
    SIM_FAULT_DROP, SIM_FAULT_LOSS, SIM_FAULT_DELAY, SIM_FAULT_DUP, SIM_FAULT_REORDER,
    SIM_FAULT_REPLAY, SIM_FAULT_FREEZE, SIM_FAULT_NAN, SIM_FAULT_INF, SIM_FAULT_RANGE,
    SIM_FAULT_GARBAGE, SIM_FAULT_KINDS
} sim_fault_kind_t;

typedef enum { SIM_FAULT_STATE = 0, SIM_FAULT_COMMAND = 1 } sim_fault_dir_t;

typedef struct {
    sim_fault_kind_t kind;
    sim_fault_dir_t dir;
    double t0, t1;                /* s: active for t0 <= t < t1 (sim time of the message) */
    double param;                 /* see above; the default when not given */
} sim_fault_window_t;

typedef struct {
    int n;
    sim_fault_window_t w[SIM_FAULT_MAX];
} sim_fault_plan_t;

/* Value faults a delivery carries (bit set), applied by the caller. */
#define SIM_FAULT_MANGLE_FREEZE 1u   /* values from sim_fault_chan_t.frozen, seq/utime kept */
#define SIM_FAULT_MANGLE_NAN 2u
#define SIM_FAULT_MANGLE_INF 4u
#define SIM_FAULT_MANGLE_RANGE 8u

typedef struct {
    int garbage;                  /* 1: bytes[0..len) are random, not a message */
    size_t len;                   /* bytes */
    unsigned mangle;              /* SIM_FAULT_MANGLE_* bits */
    unsigned char bytes[SIM_FAULT_MSG_MAX];
} sim_fault_item_t;

typedef struct {
    int n;
    sim_fault_item_t item[SIM_FAULT_OUT_MAX];
} sim_fault_out_t;

typedef struct {
    int64_t due;                  /* period it is delivered in */
    sim_fault_item_t item;
} sim_fault_late_t;

typedef struct {
    sim_fault_dir_t dir;
    size_t size;                  /* bytes of one message */
    sim_fault_window_t w[SIM_FAULT_MAX];   /* the plan's windows of this direction */
    int n;
    sim_rng_t rng;
    unsigned char hist[SIM_FAULT_HIST][SIM_FAULT_MSG_MAX];   /* originals, ring by count */
    int64_t hist_n;
    sim_fault_late_t late[SIM_FAULT_QUEUE];  /* delayed, in order of due */
    int n_late;
    sim_fault_item_t held;        /* reorder: the first of a pair */
    int have_held;
    unsigned char frozen[SIM_FAULT_MSG_MAX]; /* freeze: the window's first message */
    int frozen_window;            /* index + 1 of the freeze window it belongs to, 0 none */
    int64_t injected[SIM_FAULT_KINDS];       /* messages affected, by kind (garbage: items sent) */
    int64_t overflow;             /* delayed messages lost to a full queue */
} sim_fault_chan_t;

/* Parses a plan. Returns 0, or -1 with why (the item, its value, what is allowed) and *p
 * unaltered. Empty text (or only spaces) is an empty plan. */
int sim_fault_parse(const char *text, sim_fault_plan_t *p, char *why, size_t why_len);
/* A channel for one direction of plan p, messages of size bytes (<= SIM_FAULT_MSG_MAX). Returns
 * 0, -1 on a bad size. */
int sim_fault_chan_init(sim_fault_chan_t *c, const sim_fault_plan_t *p, sim_fault_dir_t dir,
                        size_t size, uint64_t seed);
/* 1 if any window of the channel is active at t (or delayed / held messages are pending). */
int sim_fault_busy(const sim_fault_chan_t *c, double t);
/* Passes the message of period `period` at sim time t (msg may be NULL: no message this period,
 * only the due late ones are released). out: what to deliver now, in order. */
void sim_fault_pass(sim_fault_chan_t *c, int64_t period, double t, const void *msg,
                    sim_fault_out_t *out);
const char *sim_fault_kind_name(sim_fault_kind_t k);
/* "drop_state" etc. into buf. */
void sim_fault_window_name(const sim_fault_window_t *w, char *buf, size_t n);

#endif
