/*
 * tickbench.c - build/bin/tickbench: the firmware's control path, tick by tick, on the
 * ARM_STATE sequence of a recorded run, for callgrind (make bench, docs/performance.md).
 *
 *   tickbench [--max-ticks N] LOG -- FIRMWARE-ARGUMENTS...
 *
 * The firmware's own hal_main.c is compiled into this program (its main() renamed), so the
 * configuration is built by exactly the code the firmware runs (hal_args_parse,
 * hal_build_config, loop_init) from the firmware's command line of that run (the first line of
 * its firmware.log). Every ARM_STATE of LOG with a seq above the last one ticked goes through
 * hal_state_to_input and loop_step, as in a lockstep run; duplicates (resends) and older
 * seqs are skipped as the lockstep HAL skips them; no wait ticks, no LCM, no clock. Under
 *   valgrind --tool=callgrind --collect-atstart=no --toggle-collect=loop_step
 * the collected instructions are those of loop_step alone (inclusive), so dividing by the
 * ticks printed here gives instructions per tick; hnav_relax_tick's inclusive share is the
 * relaxation budget. The result does not depend on timing: the same log and command line
 * give the same count.
 *
 * Prints one line: "tickbench: ticks N relax_work W final_mode M" (W: cell visits spent
 * by the relaxation inside the ticks). Exit 0, 1 if the log cannot be read or holds no
 * state, 2 for bad arguments (with the reason).
 */
#define main firmware_main
#include "hal/hal_main.c"
#undef main

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>
#include <valgrind/callgrind.h>

static int usage(const char *why)
{
    fprintf(stderr, "tickbench: %s\nusage: tickbench [--max-ticks N] LOG -- FIRMWARE-ARGUMENTS...\n",
            why);
    return 2;
}

int main(int argc, char **argv)
{
    if (argc == 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
        printf("usage: tickbench [--max-ticks N] LOG -- FIRMWARE-ARGUMENTS...\n"
               "  every ARM_STATE of the lockstep log LOG through the firmware's loop_step, built\n"
               "  from the firmware's command line of that run (first line of its firmware.log);\n"
               "  for valgrind --tool=callgrind --collect-atstart=no (make bench)\n"
               "prints 'tickbench: ticks N relax_work W final_mode M'\n");
        return 0;
    }
    long long max_ticks = -1;
    int k = 1;
    if (k + 1 < argc && strcmp(argv[k], "--max-ticks") == 0) {
        char *end = NULL;
        max_ticks = strtoll(argv[k + 1], &end, 10);
        if (end == argv[k + 1] || *end != '\0' || max_ticks < 1) {
            fprintf(stderr, "tickbench: --max-ticks: bad value '%s'; expected an integer >= 1\n",
                    argv[k + 1]);
            return 2;
        }
        k += 2;
    }
    if (k + 1 >= argc || strcmp(argv[k + 1], "--") != 0) {
        return usage("expected LOG -- FIRMWARE-ARGUMENTS");
    }
    const char *log_path = argv[k];
    char **fargv = &argv[k + 1];          /* "--" stands in for the program name */
    const int fargc = argc - (k + 1);

    fw_t *fw = &g_fw;
    char err[512];
    if (hal_args_parse(fargc, fargv, &fw->args, err, sizeof err) != HAL_ARGS_OK) {
        fprintf(stderr, "tickbench: firmware arguments: %s\n", err);
        return 2;
    }
    loop_config_t cfg;
    traj_t traj;
    if (!hal_build_config(&fw->args, &cfg, &traj, &g_field)) {
        return 2;
    }
    if (loop_init(&fw->loop, &cfg, &traj) != FIX_OK) {
        fprintf(stderr, "tickbench: the configuration was refused by loop_init\n");
        return 2;
    }
    lcm_eventlog_t *log = lcm_eventlog_create(log_path, "r");
    if (log == NULL) {
        fprintf(stderr, "tickbench: %s: cannot open the log: %s\n", log_path, strerror(errno));
        return 1;
    }
    long long ticks = 0, relax_work = 0, last_seq = -1;
    loop_output_t out;
    memset(&out, 0, sizeof out);
    lcm_eventlog_event_t *ev;
    while ((max_ticks < 0 || ticks < max_ticks) && (ev = lcm_eventlog_read_next_event(log)) != NULL) {
        hc_arm_state_t s;
        if (strcmp(ev->channel, HAL_CH_STATE) == 0 &&
            hc_arm_state_t_decode(ev->data, 0, (int)ev->datalen, &s) == (int)ev->datalen &&
            s.seq > last_seq) {
            loop_input_t in;
            hal_state_to_input(&s, &in);
            last_seq = s.seq;
            CALLGRIND_TOGGLE_COLLECT;
            loop_step(&fw->loop, &in, &out);
            CALLGRIND_TOGGLE_COLLECT;
            relax_work += fw->loop.relax_work;
            ticks++;
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    if (ticks == 0) {
        fprintf(stderr, "tickbench: %s: no decodable %s message\n", log_path, HAL_CH_STATE);
        return 1;
    }
    printf("tickbench: ticks %lld relax_work %lld final_mode %s\n", ticks, relax_work,
           loop_mode_name(out.mode));
    return 0;
}
