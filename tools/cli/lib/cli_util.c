/*
 * cli_util.c - helpers shared by the CLIs. Contract: cli_util.h.
 */
#include "cli_util.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

int cli_find_repo(const char *probe, char *out, size_t cap)
{
    char exe[4096];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        exe[n] = '\0';
        for (int up = 0; up < 5; up++) {
            char *s = strrchr(exe, '/');
            if (s == NULL) {
                break;
            }
            *s = '\0';
            char path[8300];
            snprintf(path, sizeof path, "%s/%s", exe, probe);
            if (access(path, R_OK) == 0) {
                snprintf(out, cap, "%s", exe);
                return 1;
            }
        }
    }
    if (access(probe, R_OK) == 0) {
        snprintf(out, cap, ".");
        return 1;
    }
    return 0;
}

int cli_run(const char *prog, char *const argv[], char *out, size_t cap, int *truncated)
{
    int fds[2] = { -1, -1 };
    if (cap > 0 && pipe(fds) != 0) {
        return -1;
    }
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        if (cap > 0) {
            dup2(fds[1], 1);
            close(fds[0]);
            close(fds[1]);
        }
        execv(argv[0], argv);
        fprintf(stderr, "%s: cannot run %s: %s\n", prog, argv[0], strerror(errno));
        _exit(127);
    }
    size_t len = 0;
    if (cap > 0) {
        close(fds[1]);
        if (pid > 0) {
            char tmp[4096];
            for (;;) {
                ssize_t r = read(fds[0], tmp, sizeof tmp);
                if (r < 0 && errno == EINTR) {
                    continue;
                }
                if (r <= 0) {
                    break;
                }
                size_t take = (size_t)r;
                if (len + take > cap - 1) {
                    take = cap - 1 - len;
                    *truncated = 1;
                }
                memcpy(out + len, tmp, take);
                len += take;
            }
        }
        close(fds[0]);
        out[len] = '\0';
    }
    if (pid < 0) {
        return -1;
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) {
            return -1;
        }
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
