/*
 * hal_main.c - build/bin/firmware: the process around loop_step(). main() reads the command
 * line, builds the configuration (hal_config.c) and initialises the loop here or on the board
 * (--target m3, hal_pil.c), loads the bus key, opens LCM and the signal handlers, runs the
 * tick loop of its clock (hal_run.h: hal_realtime.c, hal_lockstep.c; the board's real-time
 * loop is hal_pil.c's) until SIGINT/SIGTERM (exit 0) or a fault of the board (exit 1),
 * then publishes a final HARMONIC_FIELD and CONTROLLER_STATUS with is_final = 1
 * (hal_publish.c), prints the exit lines (hal_report.c) and closes. The process state is
 * one static fw_t (hal_fw.h). tools/tickbench compiles this file into itself, main()
 * renamed, to build the configuration as the firmware does.
 */
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "hal/hal_fw.h"
#include "hal/hal_pil.h"
#include "hal/hal_args.h"
#include "hal/hal_clock.h"
#include "hal/hal_config.h"
#include "hal/hal_cost_trace.h"
#include "hal/hal_lcm.h"
#include "hal/hal_opstop.h"
#include "hal/hal_report.h"
#include "hal/hal_run.h"
#include "hal/hal_sign.h"
#include "hal/hal_wrist.h"

volatile sig_atomic_t g_quit;

static void on_signal(int sig)
{
    (void)sig;
    g_quit = 1;
}

static fw_t g_fw;   /* one instance, static storage */
static harmonic_t g_field;   /* field mode: the harmonic field (1.3 MB at 256 x 256) */
hal_wrist_t g_wrist;   /* --- wrist: WRIST_CONFIG (hal_wrist.h) --- */
static hal_sign_key_t g_key;  /* --- signed messages: the bus key (hal_sign.h) --- */
hal_opstop_t g_opstop; /* --- OPERATOR_STOP (hal_opstop.h) --- */

int main(int argc, char **argv)
{
    fw_t *fw = &g_fw;
    char err[512];
    hal_args_rc_t rc = hal_args_parse(argc, argv, &fw->args, err, sizeof err);
    if (rc == HAL_ARGS_HELP) {
        hal_args_usage(stdout);
        return 0;
    }
    if (rc != HAL_ARGS_OK) {
        fprintf(stderr, "firmware: %s\n", err);
        if (argc < 2) {
            hal_args_usage(stderr);
        } else {
            fprintf(stderr, "firmware: see 'firmware --help'\n");
        }
        return 2;
    }
    loop_config_t cfg;
    traj_t traj;
    if (!hal_build_config(&fw->args, &cfg, &traj, &g_field)) {
        return 2;
    }
    if (cfg.path_mode && (int64_t)cfg.period_us > 16 * (int64_t)cfg.comp.t_us) {
        fprintf(stderr, "firmware: --h-time-constant: bad value '%g'; expected at least 1/16 of the "
                "control period (%d us at --rate-hz %d)\n", fw->args.h_time_constant,
                (int)cfg.period_us, (int)fw->args.rate_hz);
        return 2;
    }
    fw->target_m3 = fw->args.target_m3;
    fix_err_t init_rc;
    if (fw->target_m3) {   /* loop_init runs on the board (hal_pil.c); its refusal is told
                            * below as the host's is, after the link's counters */
        const int prc = hal_pil_start(fw, &cfg, &traj);
        if (prc != 0) {
            hal_pil_close(fw);
        }
        if (prc == 1) {
            return 1;
        }
        init_rc = prc == 0 ? FIX_OK : FIX_EDOMAIN;
    } else {
        init_rc = loop_init(&fw->loop, &cfg, &traj);
        if (init_rc == FIX_OK && hal_cost_trace_open(fw, &cfg) != 0) {
            return 1;
        }
    }
    if (init_rc != FIX_OK) {
        if (cfg.path_mode) {
            fprintf(stderr, "firmware: the configuration was refused by loop_init: the --path must "
                    "stay reachable, away from singular J (|det J| >= 0.01 m^2), inside the joint "
                    "ranges and without crossing theta1 = +-pi, with --elbow %d, at every one of "
                    "%d samples (build/bin/hbound --path ... shows where it leaves the workspace); "
                    "or check gains and timeout\n", (int)cfg.elbow, LOOP_BOUND_SAMPLES);
        } else if (cfg.field_mode) {
            fprintf(stderr, "firmware: the field-mode configuration was refused: %s\n",
                    fw->loop.detail[0] != '\0' ? fw->loop.detail : "check gains and timeout");
        } else {
            fprintf(stderr, "firmware: the configuration was refused by loop_init (check waypoints "
                    "against the joint ranges, gains and timeout)\n");
        }
        return 2;
    }
    hal_report_config(fw, &cfg);

    if (hal_wrist_setup(&g_wrist, &fw->args) == 2) {   /* --- wrist (a refusal is not fatal) --- */
        return 2;
    }
    {   /* --- signed messages: the bus key (docs/signing.md); a bad key file is fatal --- */
        char path[HAL_SIGN_PATH_MAX];
        if (hal_sign_key_path(fw->args.bus_key, path, sizeof path, err, sizeof err) != 0 ||
            hal_sign_key_load(path, 1, &g_key, err, sizeof err) != 0) {
            fprintf(stderr, "firmware: --bus-key: %s\n", err);
            return 2;
        }
        fprintf(stderr, "firmware: bus key %s (key id %d%s): WRIST_CONFIG signed, OPERATOR_STOP "
                "verified\n", g_key.path, (int)g_key.id, g_key.created ? ", generated now" : "");
        hal_wrist_set_key(&g_wrist, &g_key);
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;                              /* no SA_RESTART: waits return EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    hal_clock_setup();
    if (hal_lcm_open(&fw->io, fw->args.lcm_url) != 0) {   /* its receive thread blocks signals */
        return 2;
    }
    if (hal_opstop_open(&g_opstop, fw->io.lcm, &g_key) != 0) {
        hal_lcm_close(&fw->io);
        return 2;
    }
    fw->period_ns = (int64_t)cfg.period_us * HAL_NS_PER_US;
    fw->status_period_ns = HAL_NS_PER_S / fw->args.status_hz;
    fw->start_ns = hal_now_ns();
    fw->next_status_ns = fw->start_ns + fw->status_period_ns;
    fw->field_period_ns = HAL_NS_PER_S / fw->args.field_hz;
    fw->next_field_ns = fw->start_ns;
    fw->prev_mode = LOOP_MODE_IDLE;
    fw->answered_seq = -1;

    hal_report_clock(fw, &cfg, &traj);

    int exit_rc = 0;
    if (fw->args.lockstep) {
        run_lockstep(fw);                         /* here or, one tick each, on the board */
    } else if (fw->target_m3) {
        hal_pil_run_realtime(fw);                 /* the board ticks on its own SysTick */
    } else {
        run_realtime(fw);
    }
    exit_rc = fw->failed ? 1 : 0;

    hal_lcm_drain(&fw->io);
    publish_field(fw, 1);
    publish_status(fw, 1);
    hal_report_exit(fw);
    if (fw->target_m3) {
        hal_pil_close(fw);
    }
    if (hal_cost_trace_close(fw) != 0) {
        exit_rc = exit_rc != 0 ? exit_rc : 1;
    }
    hal_opstop_close(&g_opstop);
    hal_lcm_close(&fw->io);
    return exit_rc;
}
