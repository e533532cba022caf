/*
 * hal_pil_qemu.c - the bridge's QEMU process (hal_pil_internal.h): the tick plugin's symbol
 * addresses in the image, QEMU started so that it dies with this process
 * (PR_SET_PDEATHSIG), whether it has exited, the CPU time it has used (the link's waits
 * are counted in it), and stopping it.
 */
#include "hal/hal_pil_internal.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static pid_t g_qemu = -1;

int qemu_running(void)
{
    return g_qemu > 0;
}

int qemu_exited(void)
{
    int st = 0;
    if (g_qemu > 0 && waitpid(g_qemu, &st, WNOHANG) == g_qemu) {
        char why[64];
        if (WIFEXITED(st)) {
            snprintf(why, sizeof why, "exited with status %d", WEXITSTATUS(st));
        } else {
            snprintf(why, sizeof why, "was killed by signal %d", WIFSIGNALED(st) ? WTERMSIG(st) : 0);
        }
        g_qemu = -1;
        bridge_fault("QEMU %s (its messages are above)", why);
        return 1;
    }
    return 0;
}

int64_t qemu_cpu_ms(void)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)g_qemu);
    FILE *f = g_qemu > 0 ? fopen(path, "r") : NULL;
    if (f == NULL) {
        return -1;
    }
    const size_t n = fread(buf, 1, sizeof buf - 1, f);
    (void)fclose(f);
    buf[n] = '\0';
    const char *p = strrchr(buf, ')');    /* the command name may hold spaces */
    if (p == NULL) {
        return -1;
    }
    /* after ")": state (field 3) ... utime (14), stime (15), separated by single spaces */
    unsigned long long v[2] = { 0, 0 };
    for (int field = 3; field <= 15; field++) {
        p = strchr(p, ' ');
        if (p == NULL) {
            return -1;
        }
        p++;
        if (field >= 14) {
            char *end = NULL;
            errno = 0;
            v[field - 14] = strtoull(p, &end, 10);
            if (end == p || errno != 0) {
                return -1;
            }
        }
    }
    const long hz = sysconf(_SC_CLK_TCK);
    return hz > 0 ? (int64_t)((v[0] + v[1]) * 1000ULL / (unsigned long long)hz) : -1;
}

/* Entry address of symbol in the image, 0 if not found: arm-none-eabi-nm's output, run
 * without a shell (fork, exec, a pipe). */
static unsigned long symbol_address(const char *image, const char *symbol)
{
    int fds[2];
    if (pipe(fds) != 0) {
        return 0;
    }
    const pid_t pid = fork();
    if (pid < 0) {
        close(fds[0]);
        close(fds[1]);
        return 0;
    }
    if (pid == 0) {
        dup2(fds[1], 1);
        close(fds[0]);
        close(fds[1]);
        execlp("arm-none-eabi-nm", "arm-none-eabi-nm", image, (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    FILE *f = fdopen(fds[0], "r");
    unsigned long addr = 0;
    char line[256];
    while (f != NULL && fgets(line, sizeof line, f) != NULL) {
        /* "08006180 T pil_tick_begin" */
        char *end = NULL;
        const unsigned long a = strtoul(line, &end, 16);
        if (end == line || end == NULL || end[0] != ' ' || end[1] == '\0' || end[2] != ' ') {
            continue;
        }
        char *name = end + 3;
        name[strcspn(name, "\r\n")] = '\0';
        if (strcmp(name, symbol) == 0) {
            addr = a;
        }
    }
    if (f != NULL) {
        (void)fclose(f);
    } else {
        close(fds[0]);
    }
    int st;
    (void)waitpid(pid, &st, 0);
    return addr;
}

int qemu_spawn(const fw_t *fw, const char *sock)
{
    const char *qemu = getenv("HC_QEMU");
    qemu = qemu != NULL && qemu[0] != '\0' ? qemu : "qemu-system-arm";
    const char *image = fw->args.m3_image;
    FILE *img = fopen(image, "rb");
    unsigned char magic[4] = { 0 };
    const size_t got = img != NULL ? fread(magic, 1, sizeof magic, img) : 0;
    if (img != NULL) {
        (void)fclose(img);
    }
    if (img == NULL) {
        bridge_fault("--m3-image '%s': not readable; build the board's image with 'make all'",
                     image);
        return -1;
    }
    if (got != sizeof magic || memcmp(magic, "\177ELF", 4) != 0) {
        /* QEMU would load it as a raw image and run whatever it holds */
        bridge_fault("--m3-image '%s': not an ELF image (make all builds "
                     "build/m3img/pil_main.elf)", image);
        return -1;
    }
    char chardev[200], plugin[1400] = "";
    snprintf(chardev, sizeof chardev, "socket,id=link,path=%s", sock);
    if (fw->args.m3_counts[0] != '\0') {
        char dir[512];
        snprintf(dir, sizeof dir, "%s", image);
        char *slash = strrchr(dir, '/');
        if (slash != NULL) {
            *slash = '\0';
        } else {
            strcpy(dir, ".");
        }
        const unsigned long b = symbol_address(image, "pil_tick_begin");
        const unsigned long e = symbol_address(image, "pil_tick_end");
        if (b == 0 || e == 0) {
            bridge_fault("'%s' has no pil_tick_begin/pil_tick_end (arm-none-eabi-nm): not a PIL "
                         "image?", image);
            return -1;
        }
        snprintf(plugin, sizeof plugin, "%s/tickcount.so,begin=0x%lx,end=0x%lx,out=%s", dir,
                 b & ~1ul, e & ~1ul, fw->args.m3_counts);
        char so[600];
        snprintf(so, sizeof so, "%s/tickcount.so", dir);
        if (access(so, R_OK) != 0) {
            bridge_fault("the instruction-counting plugin '%s' is missing; build it with "
                         "'make m3-image'", so);
            return -1;
        }
    }
    const char *argv[24];
    int n = 0;
    argv[n++] = qemu;
    argv[n++] = "-M";
    argv[n++] = "netduino2";
    argv[n++] = "-nographic";
    argv[n++] = "-monitor";
    argv[n++] = "none";
    argv[n++] = "-serial";
    argv[n++] = "chardev:link";
    argv[n++] = "-chardev";
    argv[n++] = chardev;
    argv[n++] = "-kernel";
    argv[n++] = image;
    if (plugin[0] != '\0') {
        argv[n++] = "-plugin";
        argv[n++] = plugin;
    }
    argv[n] = NULL;
    fprintf(stderr, "firmware: m3: starting");
    for (int i = 0; i < n; i++) {
        fprintf(stderr, " %s", argv[i]);
    }
    fprintf(stderr, "\n");
    fflush(stderr);
    const pid_t pid = fork();
    if (pid < 0) {
        bridge_fault("fork for QEMU failed: %s", strerror(errno));
        return -1;
    }
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);   /* QEMU never outlives the bridge */
        setpgid(0, 0);   /* tools/run's SIGINT to the firmware's group is the bridge's to act
                          * on: it asks the board for the final status, then stops QEMU */
        execvp(qemu, (char *const *)argv);
        fprintf(stderr, "firmware: m3: cannot start QEMU '%s': %s (Debian: qemu-system-arm; "
                "make deps installs it)\n", qemu, strerror(errno));
        _exit(127);
    }
    g_qemu = pid;
    return 0;
}

void qemu_stop(void)
{
    if (g_qemu > 0) {
        kill(g_qemu, SIGTERM);
        int st;
        for (int i = 0; i < 100 && waitpid(g_qemu, &st, WNOHANG) == 0; i++) {
            const struct timespec ts = { 0, 10000000 };
            nanosleep(&ts, NULL);
        }
        if (waitpid(g_qemu, &st, WNOHANG) == 0) {
            kill(g_qemu, SIGKILL);
            waitpid(g_qemu, &st, 0);
        }
        g_qemu = -1;
    }
}
