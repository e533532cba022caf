/*
 * tickcount.c - QEMU TCG plugin (API version 1, QEMU 7.2): exact guest instruction counts
 * of the intervals between two marker functions of the board image.
 *
 *   qemu-system-arm ... -plugin build/m3img/tickcount.so,begin=0x...,end=0x...,out=FILE[,flush=N]
 *
 * begin / end: the entry addresses of pil_tick_begin / pil_tick_end (arm-none-eabi-nm; the
 * Thumb bit, bit 0, is ignored). out: one line `index count` per begin -> end interval, index
 * from 0. flush (default 100): the file is flushed every N lines and at exit, so a run that is
 * killed keeps what it had up to the last flush.
 *
 * Counting: every translated guest instruction gets an inline "counter += 1" (no helper call,
 * exact: one add per executed instruction, whatever the translation block boundaries); the
 * first instruction of each marker gets an execution callback that reads the counter. Both
 * callbacks sit at the same place relative to the inline add of their instruction, so a
 * line's count is the number of instructions executed from the first instruction of
 * pil_tick_begin (included) to the first instruction of pil_tick_end (excluded): the
 * marker pil_tick_begin itself (its `bx lr`), the tick, and the `bl pil_tick_end`.
 * Everything the CPU executed in between counts, exception handlers included.
 * A begin while an interval is open restarts it (counted as "unmatched" in the exit line);
 * an end without an open interval is counted and ignored.
 *
 * SPDX-License-Identifier: GPL-2.0-or-later (it includes QEMU's qemu-plugin.h)
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qemu-plugin.h"

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

static uint64_t insn_count;      /* every executed guest instruction (one vCPU) */
static uint64_t begin_pc, end_pc;
static uint64_t open_at;         /* insn_count at the open interval's begin */
static int is_open;
static uint64_t n_intervals, n_unmatched_begin, n_unmatched_end;
static uint64_t min_count = UINT64_MAX, max_count;
static FILE *out;
static char *out_path;
static uint64_t flush_every = 100;

static void on_begin(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    (void)udata;
    if (is_open) {
        n_unmatched_begin++;
    }
    open_at = insn_count;
    is_open = 1;
}

static void on_end(unsigned int vcpu, void *udata)
{
    uint64_t n;
    (void)vcpu;
    (void)udata;
    if (!is_open) {
        n_unmatched_end++;
        return;
    }
    is_open = 0;
    n = insn_count - open_at;
    if (n < min_count) {
        min_count = n;
    }
    if (n > max_count) {
        max_count = n;
    }
    fprintf(out, "%" PRIu64 " %" PRIu64 "\n", n_intervals, n);
    n_intervals++;
    if (flush_every > 0 && n_intervals % flush_every == 0) {
        fflush(out);
    }
}

static void on_tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    size_t i, n = qemu_plugin_tb_n_insns(tb);
    (void)id;
    for (i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t pc = qemu_plugin_insn_vaddr(insn) & ~(uint64_t)1;
        /* the marker callbacks first, then the add: the same order for both markers */
        if (pc == begin_pc) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_begin, QEMU_PLUGIN_CB_NO_REGS, NULL);
        } else if (pc == end_pc) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_end, QEMU_PLUGIN_CB_NO_REGS, NULL);
        }
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64,
                                                   &insn_count, 1);
    }
}

static void on_exit(qemu_plugin_id_t id, void *p)
{
    char line[320];
    (void)id;
    (void)p;
    fflush(out);
    fclose(out);
    snprintf(line, sizeof line,
             "tickcount: %" PRIu64 " intervals, min %" PRIu64 " max %" PRIu64
             " instructions, %" PRIu64 " begin(s) without end, %" PRIu64
             " end(s) without begin, %" PRIu64 " instructions in all -> %s\n",
             n_intervals, n_intervals ? min_count : 0, max_count, n_unmatched_begin,
             n_unmatched_end, insn_count, out_path);
    qemu_plugin_outs(line);
}

static int parse_u64(const char *s, uint64_t *v)
{
    char *e;
    unsigned long long x = strtoull(s, &e, 0);
    if (*s == '\0' || *e != '\0') {
        return -1;
    }
    *v = x;
    return 0;
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    int i, have_begin = 0, have_end = 0;
    if (info->system_emulation && info->system.smp_vcpus != 1) {
        fprintf(stderr, "tickcount: one vCPU only (got %d)\n", info->system.smp_vcpus);
        return -1;
    }
    for (i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "begin=", 6) == 0 && parse_u64(a + 6, &begin_pc) == 0) {
            have_begin = 1;
        } else if (strncmp(a, "end=", 4) == 0 && parse_u64(a + 4, &end_pc) == 0) {
            have_end = 1;
        } else if (strncmp(a, "out=", 4) == 0 && a[4] != '\0') {
            free(out_path);
            out_path = strdup(a + 4);
        } else if (strncmp(a, "flush=", 6) == 0 && parse_u64(a + 6, &flush_every) == 0) {
        } else {
            fprintf(stderr, "tickcount: bad argument '%s' (begin=ADDR,end=ADDR,out=FILE[,flush=N])\n", a);
            return -1;
        }
    }
    if (!have_begin || !have_end || out_path == NULL) {
        fprintf(stderr, "tickcount: begin=ADDR, end=ADDR and out=FILE are required\n");
        return -1;
    }
    begin_pc &= ~(uint64_t)1;
    end_pc &= ~(uint64_t)1;
    if (begin_pc == end_pc) {
        fprintf(stderr, "tickcount: begin and end are the same address\n");
        return -1;
    }
    out = fopen(out_path, "w");
    if (out == NULL) {
        fprintf(stderr, "tickcount: cannot write %s\n", out_path);
        return -1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb_trans);
    qemu_plugin_register_atexit_cb(id, on_exit, NULL);
    return 0;
}
