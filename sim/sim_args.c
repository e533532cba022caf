/*
 * sim_args.c - flag parsing for build/bin/sim. Contract: sim_args.h.
 */
#include "sim_args.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char k_usage[] =
    "usage: sim [--lcm-url URL] [--clock realtime|lockstep] [--duration S]\n"
    "           [--physics-hz N] [--control-hz N] [--theta0 a,b] [--tau-max a,b]\n"
    "           [--joint-damping b|b1,b2] [--torque-noise NM] [--wrench-noise N]\n"
    "           [--fault-silence-at S] [--fault-nan-at S] [--seed N] [--max-energy J]\n"
    "           [--resend-ms MS] [--give-up-s S]\n"
    "  defaults: udpm://239.255.76.67:7667?ttl=0, realtime, 10 s, 10000 Hz, 1000 Hz,\n"
    "            theta0 0,1.2 rad, tau-max 150,50 N m, damping 0, noise 0, seed 1,\n"
    "            max-energy 1000 J, resend 500 ms, give-up 10 s\n"
    "  exit: 0 done, 1 startup failure, 2 bad command line, 3 blow-up, 4 lockstep give-up\n";

const char *sim_args_usage(void)
{
    return k_usage;
}

void sim_args_default(sim_args_t *a)
{
    memset(a, 0, sizeof(*a));
    snprintf(a->lcm_url, sizeof(a->lcm_url), "%s", "udpm://239.255.76.67:7667?ttl=0");
    a->clock = SIM_CLOCK_REALTIME;
    a->duration = 10.0;
    a->physics_hz = 10000;
    a->control_hz = 1000;
    a->theta0[0] = 0.0;
    a->theta0[1] = 1.2;
    a->torque_noise = 0.0;
    a->wrench_noise = 0.0;
    a->fault_silence_at = -1.0;
    a->fault_nan_at = -1.0;
    a->seed = 1;
    a->max_energy = 1000.0;
    a->tau_max[0] = 150.0;
    a->tau_max[1] = 50.0;
    a->resend_ms = 500.0;
    a->give_up_s = 10.0;
}

/* Strict number: the whole string, finite. */
static int parse_double(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_range(const char *s, double lo, double hi, double *out)
{
    double v;
    if (parse_double(s, &v) != 0 || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_int(const char *s, long long lo, long long hi, long long *out)
{
    char *end = NULL;
    errno = 0;
    const long long v = strtoll(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

/* "a,b" (or "a" when allow_one, giving a,a), each in [lo, hi]. */
static int parse_pair(const char *s, double lo, double hi, int allow_one, double out[2])
{
    const char *comma = strchr(s, ',');
    char buf[64];
    if (!comma) {
        if (!allow_one || parse_range(s, lo, hi, &out[0]) != 0)
            return -1;
        out[1] = out[0];
        return 0;
    }
    const size_t n = (size_t)(comma - s);
    if (n == 0 || n >= sizeof(buf) || strchr(comma + 1, ','))
        return -1;
    memcpy(buf, s, n);
    buf[n] = '\0';
    double v0, v1;
    if (parse_range(buf, lo, hi, &v0) != 0 || parse_range(comma + 1, lo, hi, &v1) != 0)
        return -1;
    out[0] = v0;
    out[1] = v1;
    return 0;
}

static int url_ok(const char *s)
{
    static const char *const k_prefix[] = {"udpm://", "memq://", "file://", "tcpq://"};
    if (strlen(s) >= SIM_ARGS_URL_MAX)
        return 0;
    for (size_t i = 0; i < sizeof(k_prefix) / sizeof(k_prefix[0]); i++)
        if (strncmp(s, k_prefix[i], strlen(k_prefix[i])) == 0)
            return 1;
    return 0;
}

#define BAD(allowed)                                                                       \
    do {                                                                                   \
        snprintf(err, errlen, "sim: bad value '%s' for %s: allowed %s", val, flag, allowed); \
        return -1;                                                                         \
    } while (0)

/* One flag with its value. */
static int apply(sim_args_t *a, const char *flag, const char *val, char *err, size_t errlen)
{
    long long iv;
    if (strcmp(flag, "--lcm-url") == 0) {
        if (!url_ok(val))
            BAD("an LCM URL udpm://, memq://, file:// or tcpq://..., under 256 characters");
        snprintf(a->lcm_url, sizeof(a->lcm_url), "%s", val);
    } else if (strcmp(flag, "--clock") == 0) {
        if (strcmp(val, "realtime") == 0)
            a->clock = SIM_CLOCK_REALTIME;
        else if (strcmp(val, "lockstep") == 0)
            a->clock = SIM_CLOCK_LOCKSTEP;
        else
            BAD("realtime or lockstep");
    } else if (strcmp(flag, "--duration") == 0) {
        if (parse_range(val, 1e-6, 1e7, &a->duration) != 0)
            BAD("seconds in [1e-6, 1e7]");
    } else if (strcmp(flag, "--physics-hz") == 0) {
        if (parse_int(val, 100, 1000000, &iv) != 0)
            BAD("an integer in [100, 1000000]");
        a->physics_hz = (int32_t)iv;
    } else if (strcmp(flag, "--control-hz") == 0) {
        if (parse_int(val, 1, 100000, &iv) != 0)
            BAD("an integer in [1, 100000]");
        a->control_hz = (int32_t)iv;
    } else if (strcmp(flag, "--theta0") == 0) {
        if (parse_pair(val, -100.0, 100.0, 0, a->theta0) != 0)
            BAD("two angles a,b in rad, each in [-100, 100]");
    } else if (strcmp(flag, "--tau-max") == 0) {
        if (parse_pair(val, 1e-3, 1000.0, 0, a->tau_max) != 0)
            BAD("two limits a,b in N m, each in [0.001, 1000]");
    } else if (strcmp(flag, "--joint-damping") == 0) {
        if (parse_pair(val, 0.0, 100.0, 1, a->joint_damping) != 0)
            BAD("b or b1,b2 in N m s/rad, each in [0, 100]");
    } else if (strcmp(flag, "--torque-noise") == 0) {
        if (parse_range(val, 0.0, 100.0, &a->torque_noise) != 0)
            BAD("a standard deviation in N m in [0, 100]");
    } else if (strcmp(flag, "--wrench-noise") == 0) {
        if (parse_range(val, 0.0, 1000.0, &a->wrench_noise) != 0)
            BAD("a standard deviation in N (and N m) in [0, 1000]");
    } else if (strcmp(flag, "--fault-silence-at") == 0) {
        if (parse_range(val, 0.0, 1e7, &a->fault_silence_at) != 0)
            BAD("a sim time in seconds in [0, 1e7]");
    } else if (strcmp(flag, "--fault-nan-at") == 0) {
        if (parse_range(val, 0.0, 1e7, &a->fault_nan_at) != 0)
            BAD("a sim time in seconds in [0, 1e7]");
    } else if (strcmp(flag, "--seed") == 0) {
        if (parse_int(val, 0, 0x7fffffffffffffffLL, &iv) != 0)
            BAD("an integer in [0, 2^63-1]");
        a->seed = (uint64_t)iv;
    } else if (strcmp(flag, "--max-energy") == 0) {
        if (parse_range(val, 1e-9, 1e9, &a->max_energy) != 0)
            BAD("joules in [1e-9, 1e9]");
    } else if (strcmp(flag, "--resend-ms") == 0) {
        if (parse_range(val, 1.0, 60000.0, &a->resend_ms) != 0)
            BAD("milliseconds in [1, 60000]");
    } else if (strcmp(flag, "--give-up-s") == 0) {
        if (parse_range(val, 0.01, 3600.0, &a->give_up_s) != 0)
            BAD("seconds in [0.01, 3600]");
    } else {
        snprintf(err, errlen,
                 "sim: unknown flag '%s': allowed --lcm-url --clock --duration --physics-hz "
                 "--control-hz --theta0 --tau-max --joint-damping --torque-noise --wrench-noise "
                 "--fault-silence-at --fault-nan-at --seed --max-energy --resend-ms --give-up-s "
                 "--help",
                 flag);
        return -1;
    }
    return 0;
}

int sim_args_parse(int argc, char *const argv[], sim_args_t *a, char *err, size_t errlen)
{
    if (errlen > 0)
        err[0] = '\0';
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            snprintf(err, errlen, "%s", k_usage);
            return 1;
        }
        if (strncmp(arg, "--", 2) != 0) {
            snprintf(err, errlen, "sim: unexpected argument '%s': allowed only --flag value pairs",
                     arg);
            return -1;
        }
        char flag[64];
        const char *val;
        const char *eq = strchr(arg, '=');
        if (eq) {
            const size_t n = (size_t)(eq - arg);
            if (n >= sizeof(flag)) {
                snprintf(err, errlen, "sim: unknown flag '%.60s...'", arg);
                return -1;
            }
            memcpy(flag, arg, n);
            flag[n] = '\0';
            val = eq + 1;
        } else {
            snprintf(flag, sizeof(flag), "%s", arg);
            if (i + 1 >= argc) {
                /* unknown flags are reported as unknown, known ones as missing a value */
                sim_args_t scratch = *a;
                if (apply(&scratch, flag, "", err, errlen) != 0 && strstr(err, "unknown flag"))
                    return -1;
                snprintf(err, errlen, "sim: missing value for %s", flag);
                return -1;
            }
            val = argv[++i];
        }
        if (apply(a, flag, val, err, errlen) != 0)
            return -1;
    }
    if (a->physics_hz % a->control_hz != 0 || a->physics_hz < a->control_hz) {
        snprintf(err, errlen,
                 "sim: bad value '%d' for --physics-hz with --control-hz %d: allowed a multiple of "
                 "the control rate",
                 (int)a->physics_hz, (int)a->control_hz);
        return -1;
    }
    return 0;
}
