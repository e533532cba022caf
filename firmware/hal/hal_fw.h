/*
 * hal_fw.h - the host firmware's process state (hal_main.c; its tick loops hal_realtime.c,
 * hal_lockstep.c; its publishers hal_publish.c; its stderr lines hal_report.c), shared with
 * the processor-in-the-loop bridge (hal_pil.c), which runs the same publishing code around a
 * loop that runs on the Cortex-M3 board: there fw_t.loop is the mirror of the board's loop
 * state, filled from its PIL_STATUS and PIL_OUTPUT frames.
 */
#ifndef HC_HAL_FW_H
#define HC_HAL_FW_H

#include <signal.h>

#include "hal/hal_args.h"
#include "hal/hal_lcm.h"
#include "hal/hal_opstop.h"
#include "hal/hal_wrist.h"

/* Tick-duration histogram: 1 us bins, the last one collects everything longer. */
#define HIST_BINS 2001

typedef struct {
    hal_args_t args;
    loop_t loop;
    int rates_on_ticks;             /* target m3, lockstep: status and field rates counted in
                                     * controller time since the first tick (status_if_due) */
    FILE *cost_trace;               /* HC_COST_TRACE=FILE (field mode, host): per tick, the cost
                                     * model's items so far (docs/m3_target.md); NULL: none */
    hal_lcm_t io;
    int64_t period_ns;
    int64_t start_ns;
    int64_t cmd_seq, status_seq;
    hc_arm_command_t answer;      /* lockstep: last command that answered a state */
    int have_answer;
    int64_t answered_seq;         /* lockstep: seq of that state */
    int64_t hal_rejected;         /* lockstep: states older than the last answered one */
    int64_t resends_answered;     /* lockstep: duplicate seqs answered by re-publishing */
    int64_t deadline_misses;
    int64_t releases_skipped;
    int32_t last_tick_us, max_tick_us;
    uint32_t hist[HIST_BINS];     /* timed ticks per duration in us */
    uint32_t hist_relax[HIST_BINS]; /* field mode: the same for the ticks that relaxed the field */
    int64_t relax_ticks;          /* field mode: ticks that spent relaxation work */
    int32_t max_tick_relax_us;
    int64_t timed_ticks;
    int64_t sum_tick_ns;
    uint32_t hist_late[HIST_BINS]; /* realtime: tick start minus its release time, 1 us bins */
    int64_t late_ticks;
    int32_t max_late_us;
    int64_t next_status_ns, status_period_ns;
    loop_mode_t prev_mode;
    int64_t next_field_ns, field_period_ns, field_seq;
    /* --target m3 (hal_pil.c): loop is the mirror of the board's loop state */
    int target_m3;
    int failed;                   /* a fault of the board or its link (printed): stop, exit 1 */
    int32_t start_no_path;        /* the start cell has no path to a goal (board's answer) */
} fw_t;

extern volatile sig_atomic_t g_quit;
extern hal_wrist_t g_wrist;
extern hal_opstop_t g_opstop;
/* HARMONIC_FIELD message buffers (cell types, phi, learned cells) */
extern int8_t g_cells[HARMONIC_MAX_CELLS];
extern float g_phi[HARMONIC_MAX_CELLS];

/* hal_report.c */
void print_mode_change(fw_t *fw, const loop_output_t *out, int64_t t_us);
/* hal_publish.c */
void fill_command(fw_t *fw, const loop_output_t *out, int64_t utime, int64_t state_seq,
                  int32_t tick_us, hc_arm_command_t *c);
void publish_status(fw_t *fw, int is_final);
void publish_field(fw_t *fw, int is_final);
void status_if_due(fw_t *fw, int64_t now);

#endif
