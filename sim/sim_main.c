/*
 * sim_main.c - build/bin/sim: the ODE plant on the LCM bus (docs/interfaces.md, sim_run.h).
 */
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "sim_args.h"
#include "sim_run.h"

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

int main(int argc, char **argv)
{
    sim_args_t args;
    char err[8192];
    sim_args_default(&args);
    const int pr = sim_args_parse(argc, argv, &args, err, sizeof(err));
    if (pr == 1) {
        fputs(err, stdout);
        return SIM_EXIT_OK;
    }
    if (pr != 0) {
        fprintf(stderr, "%s\n", err);
        return SIM_EXIT_USAGE;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    return sim_run(&args, &g_stop);
}
