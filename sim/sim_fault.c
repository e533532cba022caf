/*
 * sim_fault.c - fault injection windows on one message channel. Contract: sim_fault.h.
 */
#include "sim_fault.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const k_kind[SIM_FAULT_KINDS] = {"drop",   "loss",   "delay",  "dup",
                                                    "reorder", "replay", "freeze", "nan",
                                                    "inf",    "range",  "garbage"};
/* default PARAM, and its range (lo > hi: no parameter) */
static const double k_def[SIM_FAULT_KINDS] = {0, 5, 5, 1, 0, 100, 0, 0, 0, 0, 64};
static const double k_lo[SIM_FAULT_KINDS] = {1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1};
static const double k_hi[SIM_FAULT_KINDS] = {0,   100, SIM_FAULT_DELAY_MAX, SIM_FAULT_DUP_MAX,
                                             0,   SIM_FAULT_HIST - 1, 0, 0, 0, 0,
                                             SIM_FAULT_MSG_MAX};
static const int k_int[SIM_FAULT_KINDS] = {0, 0, 1, 1, 0, 1, 0, 0, 0, 0, 1};

#define T_MAX 1e7   /* s: window start and duration */

const char *sim_fault_kind_name(sim_fault_kind_t k)
{
    return (unsigned)k < SIM_FAULT_KINDS ? k_kind[k] : "unknown";
}

void sim_fault_window_name(const sim_fault_window_t *w, char *buf, size_t n)
{
    snprintf(buf, n, "%s_%s", sim_fault_kind_name(w->kind),
             w->dir == SIM_FAULT_STATE ? "state" : "command");
}

static int number(const char *s, const char *end, double *out)
{
    char tmp[64];
    const size_t len = (size_t)(end - s);
    if (len == 0 || len >= sizeof(tmp))
        return -1;
    memcpy(tmp, s, len);
    tmp[len] = '\0';
    char *e = NULL;
    errno = 0;
    const double v = strtod(tmp, &e);
    if (e == tmp || *e != '\0' || errno != 0 || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

/* One item [s, end) without surrounding spaces; index k for messages. */
static int parse_item(const char *s, const char *end, int k, sim_fault_window_t *w, char *why,
                      size_t why_len)
{
    const int len = (int)(end - s);
    const char *at = memchr(s, '@', (size_t)(end - s));
    const char *us = NULL;
    for (const char *p = s; p < (at ? at : end); p++)
        if (*p == '_')
            us = p;
    if (!at || !us) {
        snprintf(why, why_len, "fault %d '%.*s': expected KIND_DIRECTION@START+DURATION[:PARAM], "
                 "e.g. drop_state@2+0.5", k, len, s);
        return -1;
    }
    int kind = -1;
    for (int i = 0; i < SIM_FAULT_KINDS; i++)
        if ((size_t)(us - s) == strlen(k_kind[i]) && strncmp(s, k_kind[i], (size_t)(us - s)) == 0)
            kind = i;
    const size_t dl = (size_t)(at - us - 1);
    int dir = -1;
    if (dl == 5 && strncmp(us + 1, "state", 5) == 0)
        dir = SIM_FAULT_STATE;
    else if (dl == 7 && strncmp(us + 1, "command", 7) == 0)
        dir = SIM_FAULT_COMMAND;
    if (kind < 0 || dir < 0) {
        snprintf(why, why_len, "fault %d '%.*s': unknown kind '%.*s'; allowed KIND drop, loss, "
                 "delay, dup, reorder, replay, freeze, nan, inf, range, garbage with _state or "
                 "_command", k, len, s, (int)(at - s), s);
        return -1;
    }
    const char *plus = memchr(at, '+', (size_t)(end - at));
    const char *colon = memchr(at, ':', (size_t)(end - at));
    if (colon && plus && colon < plus)
        plus = NULL;
    double t0 = 0.0, dur = 0.0, param = k_def[kind];
    if (!plus || number(at + 1, plus, &t0) != 0 || number(plus + 1, colon ? colon : end, &dur) != 0 ||
        t0 < 0.0 || t0 > T_MAX || dur <= 0.0 || dur > T_MAX) {
        snprintf(why, why_len, "fault %d '%.*s': bad START+DURATION; allowed START in [0, %g] s "
                 "and DURATION in (0, %g] s", k, len, s, T_MAX, T_MAX);
        return -1;
    }
    if (colon) {
        const double lo = k_lo[kind], hi = k_hi[kind];
        if (lo > hi) {
            snprintf(why, why_len, "fault %d '%.*s': %s takes no parameter", k, len, s,
                     k_kind[kind]);
            return -1;
        }
        const int ok = number(colon + 1, end, &param) == 0 &&
                       (kind == SIM_FAULT_LOSS ? param > lo : param >= lo) && param <= hi &&
                       (!k_int[kind] || param == floor(param));
        if (!ok) {
            snprintf(why, why_len, "fault %d '%.*s': bad parameter '%.*s'; allowed for %s %s in "
                     "%s%g, %g]", k, len, s, (int)(end - colon - 1), colon + 1, k_kind[kind],
                     k_int[kind] ? "an integer" : "a number", kind == SIM_FAULT_LOSS ? "(" : "[",
                     lo, hi);
            return -1;
        }
    }
    w->kind = (sim_fault_kind_t)kind;
    w->dir = (sim_fault_dir_t)dir;
    w->t0 = t0;
    w->t1 = t0 + dur;
    w->param = param;
    return 0;
}

int sim_fault_parse(const char *text, sim_fault_plan_t *p, char *why, size_t why_len)
{
    sim_fault_plan_t q;
    memset(&q, 0, sizeof(q));
    if (strlen(text) > SIM_FAULT_TEXT_MAX) {
        snprintf(why, why_len, "fault plan of %zu characters; allowed at most %d",
                 strlen(text), SIM_FAULT_TEXT_MAX);
        return -1;
    }
    const char *s = text;
    int k = 0;
    while (*s != '\0') {
        const char *e = strchr(s, ';');
        if (!e)
            e = s + strlen(s);
        const char *a = s, *b = e;
        while (a < b && isspace((unsigned char)*a))
            a++;
        while (b > a && isspace((unsigned char)b[-1]))
            b--;
        if (a < b) {
            k++;
            if (q.n == SIM_FAULT_MAX) {
                snprintf(why, why_len, "more than %d faults; allowed at most %d", SIM_FAULT_MAX,
                         SIM_FAULT_MAX);
                return -1;
            }
            if (parse_item(a, b, k, &q.w[q.n], why, why_len) != 0)
                return -1;
            q.n++;
        }
        s = *e ? e + 1 : e;
    }
    *p = q;
    return 0;
}

int sim_fault_chan_init(sim_fault_chan_t *c, const sim_fault_plan_t *p, sim_fault_dir_t dir,
                        size_t size, uint64_t seed)
{
    if (size == 0 || size > SIM_FAULT_MSG_MAX)
        return -1;
    memset(c, 0, sizeof(*c));
    c->dir = dir;
    c->size = size;
    for (int i = 0; i < p->n; i++)
        if (p->w[i].dir == dir)
            c->w[c->n++] = p->w[i];
    sim_rng_seed(&c->rng, seed ^ (dir == SIM_FAULT_STATE ? 0x5f3759dfULL : 0x9e3779b9ULL));
    return 0;
}

static int active(const sim_fault_window_t *w, double t)
{
    return t >= w->t0 && t < w->t1;
}

int sim_fault_busy(const sim_fault_chan_t *c, double t)
{
    if (c->n_late > 0 || c->have_held)
        return 1;
    for (int i = 0; i < c->n; i++)
        if (active(&c->w[i], t))
            return 1;
    return 0;
}

static void put(sim_fault_out_t *out, const sim_fault_item_t *it)
{
    if (out->n < SIM_FAULT_OUT_MAX)
        out->item[out->n++] = *it;
}

static void release_due(sim_fault_chan_t *c, int64_t period, sim_fault_out_t *out)
{
    int k = 0;
    while (k < c->n_late && c->late[k].due <= period)
        put(out, &c->late[k++].item);
    if (k > 0) {
        memmove(c->late, c->late + k, (size_t)(c->n_late - k) * sizeof(c->late[0]));
        c->n_late -= k;
    }
}

void sim_fault_pass(sim_fault_chan_t *c, int64_t period, double t, const void *msg,
                    sim_fault_out_t *out)
{
    out->n = 0;
    release_due(c, period, out);
    /* a reorder pair whose window ended with the first one held: it goes now (a pass without
     * a message inside the window keeps it: the pair is completed by the next message) */
    int reorder = 0;
    for (int i = 0; i < c->n; i++)
        if (c->w[i].kind == SIM_FAULT_REORDER && active(&c->w[i], t))
            reorder = 1;
    if (c->have_held && !reorder) {
        put(out, &c->held);
        c->have_held = 0;
    }
    if (msg == NULL)
        return;
    memcpy(c->hist[c->hist_n % SIM_FAULT_HIST], msg, c->size);
    c->hist_n++;
    sim_fault_item_t it;
    memset(&it, 0, sizeof(it));
    it.len = c->size;
    memcpy(it.bytes, msg, c->size);
    int lost = 0, delay = 0, dups = 0, replay = 0, garbage = 0;
    for (int i = 0; i < c->n; i++) {
        const sim_fault_window_t *w = &c->w[i];
        if (!active(w, t))
            continue;
        switch (w->kind) {
        case SIM_FAULT_DROP:
            lost = 1;
            c->injected[SIM_FAULT_DROP]++;
            break;
        case SIM_FAULT_LOSS:
            if (100.0 * sim_rng_uniform(&c->rng) < w->param) {
                lost = 1;
                c->injected[SIM_FAULT_LOSS]++;
            }
            break;
        case SIM_FAULT_DELAY:
            delay = (int)w->param;
            break;
        case SIM_FAULT_DUP:
            dups = (int)w->param;
            break;
        case SIM_FAULT_REPLAY:
            replay = (int)w->param;
            break;
        case SIM_FAULT_GARBAGE:
            garbage = (int)w->param;
            break;
        case SIM_FAULT_FREEZE:
            if (c->frozen_window != i + 1) {
                memcpy(c->frozen, msg, c->size);
                c->frozen_window = i + 1;
            }
            it.mangle |= SIM_FAULT_MANGLE_FREEZE;
            c->injected[SIM_FAULT_FREEZE]++;
            break;
        case SIM_FAULT_NAN:
            it.mangle |= SIM_FAULT_MANGLE_NAN;
            c->injected[SIM_FAULT_NAN]++;
            break;
        case SIM_FAULT_INF:
            it.mangle |= SIM_FAULT_MANGLE_INF;
            c->injected[SIM_FAULT_INF]++;
            break;
        case SIM_FAULT_RANGE:
            it.mangle |= SIM_FAULT_MANGLE_RANGE;
            c->injected[SIM_FAULT_RANGE]++;
            break;
        case SIM_FAULT_REORDER:
        case SIM_FAULT_KINDS:
            break;
        }
    }
    if (!lost) {
        if (delay > 0) {
            c->injected[SIM_FAULT_DELAY]++;
            if (c->n_late < SIM_FAULT_QUEUE) {
                c->late[c->n_late].due = period + delay;
                c->late[c->n_late].item = it;
                c->n_late++;
            } else {
                c->overflow++;
            }
        } else if (reorder && !c->have_held) {
            c->held = it;              /* the first of a pair waits for the second */
            c->have_held = 1;
            c->injected[SIM_FAULT_REORDER]++;
        } else {
            put(out, &it);
            for (int k = 0; k < dups; k++) {   /* copies go with a message delivered now */
                put(out, &it);
                c->injected[SIM_FAULT_DUP]++;
            }
            if (c->have_held) {        /* the second of a pair, then the first */
                put(out, &c->held);
                c->have_held = 0;
            }
        }
    }
    if (replay > 0 && c->hist_n > replay) {
        sim_fault_item_t old;
        memset(&old, 0, sizeof(old));
        old.len = c->size;
        memcpy(old.bytes, c->hist[(c->hist_n - 1 - replay) % SIM_FAULT_HIST], c->size);
        put(out, &old);
        c->injected[SIM_FAULT_REPLAY]++;
    }
    if (garbage > 0) {
        sim_fault_item_t g;
        g.garbage = 1;
        g.mangle = 0;
        g.len = (size_t)garbage;
        for (size_t k = 0; k < g.len; k++)
            g.bytes[k] = (unsigned char)(sim_rng_u64(&c->rng) >> 56);
        put(out, &g);
        c->injected[SIM_FAULT_GARBAGE]++;
    }
}
