/*
 * sim_args.c - flag parsing for build/bin/sim. Contract: sim_args.h.
 */
#include "sim_args.h"

#include "sim_cmdq.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char k_usage[] =
    "usage: sim [--lcm-url URL] [--clock realtime|lockstep] [--duration S]\n"
    "           [--physics-hz N] [--control-hz N] [--theta0 a,b] [--tau-max a,b]\n"
    "           [--torque-noise NM] [--command-delay N]\n"
    "           [--plant identified|exact] [--plant-scale m1,m2,lc1,lc2,i1,i2]\n"
    "           [--tool-mass KG] [--joint-damping b|b1,b2] [--coulomb-friction a,b]\n"
    "           [--encoder-bits B] [--velocity-lag-ms MS] [--current-lag-ms MS]\n"
    "           [--wrench-bias fx,fy] [--wrench-noise N]\n"
    "           [--motor-torque-bias a,b] [--motor-torque-noise a,b]\n"
    "           [--wall-x X] [--wall-stiffness K] [--wall-damping C] [--wall-friction MU]\n"
    "           [--wall-max-penetration D]\n"
    "           [--obstacles BOXES] [--hidden-obstacles BOXES] [--link-radius r1,r2]\n"
    "           [--obstacle-stiffness K] [--obstacle-damping C] [--obstacle-friction MU]\n"
    "           [--obstacle-max-penetration D] [--tau-ext-noise NM]\n"
    "           [--fault-silence-at S] [--fault-nan-at S] [--fault-drop-state-at S]\n"
    "           [--faults 'KIND_DIR@START+DURATION[:PARAM]; ...'] (sim_fault.h)\n"
    "           [--drive-timeout-periods N] [--drive-brake b1,b3] [--seed N] [--max-energy J]\n"
    "           [--resend-ms MS] [--give-up-s S]\n"
    "           [--wrist rigid|passive] [--wrist-center tx,ty,tz] [--wrist-identify 0|1]\n"
    "           [--wrist-spring K] [--bus-key PATH]\n"
    "  defaults: udpm://239.255.76.67:7667?ttl=0, realtime, 10 s, 10000 Hz, 1000 Hz,\n"
    "            theta0 0,1.2 rad, tau-max 150,50 N m, torque noise 0, command delay 1\n"
    "            control period (the torque computed from state n acts from period n+N;\n"
    "            realtime needs N >= 1), seed 1, max-energy 1000 J, resend 500 ms, give-up 10 s,\n"
    "            drive watchdog 5 periods (0 = off), drive brake 50,10 N m s/rad\n"
    "  plant presets (--plant, default identified; each plant flag given explicitly wins):\n"
    "                          identified                      exact\n"
    "    --plant-scale         1.04,0.96,0.98,1.05,1.06,0.95   1,1,1,1,1,1  (each [0.5, 2])\n"
    "    --tool-mass           0.25 kg                         0            ([0, 5])\n"
    "    --joint-damping       0.3,0.1 N m s/rad               0,0          ([0, 100])\n"
    "    --coulomb-friction    0.5,0.2 N m                     0,0          ([0, 50])\n"
    "    --encoder-bits        16                              0 = exact    (0 or [8, 24])\n"
    "    --velocity-lag-ms     0.5                             0            ([0, 20])\n"
    "    --current-lag-ms      0.3                             0            ([0, 20])\n"
    "    --wrench-bias         0.1,-0.05 N                     0,0          ([-100, 100])\n"
    "    --wrench-noise        0.05 N                          0            ([0, 1000])\n"
    "    --motor-torque-bias   0.15,-0.05 N m                  0,0          ([-10, 10])\n"
    "    --motor-torque-noise  0.15,0.05 N m                   0,0          ([0, 10])\n"
    "    exact is the firmware's model; identified adds what an identified model misses\n"
    "  wall (only with --wall-x, m, the end point's x at contact; tool radius 0.02 m):\n"
    "    stiffness 2e5 N/m (0, 1e8], damping 50 N s/m [0, 1e5], friction 0.2 [0, 2],\n"
    "    max-penetration 0.01 m (0, 0.1] (deeper: blow-up, exit 3)\n"
    "  obstacles: BOXES = \"x0,y0,x1,y1;...\" (m, x0<x1, y0<y1, |c| <= 5, at most 16 per flag);\n"
    "    --obstacles are in the firmware's map too, --hidden-obstacles only here (identical\n"
    "    physics); link capsule radii 0.03,0.03 m [0.001, 0.2], stiffness 5e4 N/m (0, 1e8],\n"
    "    damping 100 N s/m [0, 1e5], friction 0.2 [0, 2], max-penetration 0.02 m (0, 0.1]\n"
    "    (deeper: blow-up, exit 3); a start (--theta0) inside a box exits 2\n"
    "  --tau-ext-noise: std dev of the noise on ARM_STATE.tau_ext, 0.02 N m [0, 100]\n"
    "  wrist (docs/wrist.md): rigid (default, no wrist body) or passive (the hydraulic Stewart\n"
    "    wrist on the end point, damper values from WRIST_CONFIG); --wrist-center m, each\n"
    "    [-1, 1] (default 0,0,0.001); --wrist-identify 1 pushes the platform and measures A_t;\n"
    "    --wrist-spring N/m per leg centring spring, [0, 1e5] (default 0: pure dampers)\n"
    "  --bus-key: the key file (32 bytes, mode 0600) that verifies SIM_CONTROL and WRIST_CONFIG\n"
    "    (docs/signing.md; default $HC_BUS_KEY, else $XDG_CONFIG_HOME or ~/.config\n"
    "    /harmonic-compliance/bus.key, generated there if missing); a bad key file exits 1\n"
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
    a->fault_silence_at = -1.0;
    a->fault_nan_at = -1.0;
    a->fault_drop_state_at = -1.0;
    a->drive_timeout_periods = SIM_DRIVE_TIMEOUT_PERIODS;
    a->drive_brake[0] = SIM_DRIVE_B1;
    a->drive_brake[1] = SIM_DRIVE_B3;
    a->seed = 1;
    a->max_energy = 1000.0;
    a->tau_max[0] = 150.0;
    a->tau_max[1] = 50.0;
    a->resend_ms = 500.0;
    a->give_up_s = 10.0;
    a->plant_preset = SIM_PLANT_IDENTIFIED;
    sim_plant_preset(a->plant_preset, &a->plant);
    a->plant_set = 0;
    a->command_delay = 1;
    a->wall_enabled = 0;
    sim_wall_config_default(&a->wall);
    sim_obstacles_config_default(&a->obstacles);
    a->tau_ext_noise = 0.02;
    a->wrist_passive = 0;
    a->wrist_center[0] = a->wrist_center[1] = 0.0;
    a->wrist_center[2] = 0.001;
    a->wrist_identify = 0;
}

/* Strict number: the whole string, decimal (strtod's hexadecimal form is refused), finite. */
static int parse_double(const char *s, double *out)
{
    if (strpbrk(s, "xX") != NULL)
        return -1;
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

/* Exactly n comma-separated numbers, each in [lo, hi]. */
static int parse_list(const char *s, int n, double lo, double hi, double *out)
{
    double v[8];
    const char *p = s;
    for (int i = 0; i < n; i++) {
        const char *comma = strchr(p, ',');
        const int last = i == n - 1;
        if (last != (comma == NULL))
            return -1;
        char buf[64];
        const size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if (len == 0 || len >= sizeof(buf))
            return -1;
        memcpy(buf, p, len);
        buf[len] = '\0';
        if (parse_range(buf, lo, hi, &v[i]) != 0)
            return -1;
        p = comma ? comma + 1 : p + len;
    }
    for (int i = 0; i < n; i++)
        out[i] = v[i];
    return 0;
}

/* A number in (lo, hi]. */
static int parse_open_closed(const char *s, double lo, double hi, double *out)
{
    double v;
    if (parse_double(s, &v) != 0 || !(v > lo) || v > hi)
        return -1;
    *out = v;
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

/* The flags are applied by four functions of one group each (process; plant; wall and
 * obstacles; faults, drive, wrist and the rest): 0 applied, -1 refused (err set),
 * NOT_MINE another group's flag. Split so cppcheck's value flow stays fast (one 47-branch
 * chain took it 2 minutes). */
#define NOT_MINE 1

/* Process flags. */
static int apply_process(sim_args_t *a, const char *flag, const char *val, char *err, size_t errlen)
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
    } else {
        return NOT_MINE;
    }
    return 0;
}

/* Plant and sensing flags. */
static int apply_plant(sim_args_t *a, const char *flag, const char *val, char *err, size_t errlen)
{
    long long iv;
    if (strcmp(flag, "--joint-damping") == 0) {
        if (parse_pair(val, 0.0, 100.0, 1, a->plant.joint_damping) != 0)
            BAD("b or b1,b2 in N m s/rad, each in [0, 100]");
        a->plant_set |= SIM_ARGS_SET_DAMPING;
    } else if (strcmp(flag, "--torque-noise") == 0) {
        if (parse_range(val, 0.0, 100.0, &a->torque_noise) != 0)
            BAD("a standard deviation in N m in [0, 100]");
    } else if (strcmp(flag, "--wrench-noise") == 0) {
        if (parse_range(val, 0.0, 1000.0, &a->plant.wrench_noise) != 0)
            BAD("a standard deviation in N (and N m) in [0, 1000]");
        a->plant_set |= SIM_ARGS_SET_NOISE;
    } else if (strcmp(flag, "--plant") == 0) {
        if (strcmp(val, "identified") == 0)
            a->plant_preset = SIM_PLANT_IDENTIFIED;
        else if (strcmp(val, "exact") == 0)
            a->plant_preset = SIM_PLANT_EXACT;
        else
            BAD("identified or exact");
    } else if (strcmp(flag, "--plant-scale") == 0) {
        if (parse_list(val, SIM_PLANT_SCALE_N, SIM_PLANT_SCALE_MIN, SIM_PLANT_SCALE_MAX,
                       a->plant.scale) != 0)
            BAD("six factors m1,m2,lc1,lc2,i1,i2, each in [0.5, 2]");
        a->plant_set |= SIM_ARGS_SET_SCALE;
    } else if (strcmp(flag, "--tool-mass") == 0) {
        if (parse_range(val, 0.0, SIM_ARM_TOOL_MASS_MAX, &a->plant.tool_mass) != 0)
            BAD("a mass in kg in [0, 5]");
        a->plant_set |= SIM_ARGS_SET_TOOL_MASS;
    } else if (strcmp(flag, "--coulomb-friction") == 0) {
        if (parse_pair(val, 0.0, SIM_ARM_COULOMB_MAX, 0, a->plant.coulomb) != 0)
            BAD("two friction torques a,b in N m, each in [0, 50]");
        a->plant_set |= SIM_ARGS_SET_COULOMB;
    } else if (strcmp(flag, "--encoder-bits") == 0) {
        if (parse_int(val, 0, SIM_PLANT_BITS_MAX, &iv) != 0 || (iv != 0 && iv < SIM_PLANT_BITS_MIN))
            BAD("0 (exact angles) or an integer in [8, 24]");
        a->plant.encoder_bits = (int32_t)iv;
        a->plant_set |= SIM_ARGS_SET_BITS;
    } else if (strcmp(flag, "--velocity-lag-ms") == 0) {
        if (parse_range(val, 0.0, SIM_PLANT_LAG_MS_MAX, &a->plant.velocity_lag_ms) != 0)
            BAD("a time constant in ms in [0, 20]");
        a->plant_set |= SIM_ARGS_SET_VEL_LAG;
    } else if (strcmp(flag, "--current-lag-ms") == 0) {
        if (parse_range(val, 0.0, SIM_PLANT_LAG_MS_MAX, &a->plant.current_lag_ms) != 0)
            BAD("a time constant in ms in [0, 20]");
        a->plant_set |= SIM_ARGS_SET_CUR_LAG;
    } else if (strcmp(flag, "--wrench-bias") == 0) {
        if (parse_pair(val, -SIM_PLANT_BIAS_MAX, SIM_PLANT_BIAS_MAX, 0, a->plant.wrench_bias) != 0)
            BAD("two forces fx,fy in N, each in [-100, 100]");
        a->plant_set |= SIM_ARGS_SET_BIAS;
    } else if (strcmp(flag, "--motor-torque-bias") == 0) {
        if (parse_pair(val, -10.0, 10.0, 0, a->plant.motor_torque_bias) != 0)
            BAD("two torques a,b in N m, each in [-10, 10]");
        a->plant_set |= SIM_ARGS_SET_MOTOR_BIAS;
    } else if (strcmp(flag, "--motor-torque-noise") == 0) {
        if (parse_pair(val, 0.0, 10.0, 0, a->plant.motor_torque_noise) != 0)
            BAD("two standard deviations a,b in N m, each in [0, 10]");
        a->plant_set |= SIM_ARGS_SET_MOTOR_NOISE;
    } else if (strcmp(flag, "--command-delay") == 0) {
        if (parse_int(val, 0, SIM_CMDQ_MAX_DELAY, &iv) != 0)
            BAD("an integer number of control periods in [0, 10]");
        a->command_delay = (int32_t)iv;
    } else {
        return NOT_MINE;
    }
    return 0;
}

/* Wall and obstacle flags. */
static int apply_world(sim_args_t *a, const char *flag, const char *val, char *err, size_t errlen)
{
    if (strcmp(flag, "--wall-x") == 0) {
        if (parse_range(val, -2.0, 2.0, &a->wall.x) != 0)
            BAD("the end point's x at contact in m, in [-2, 2]");
        a->wall_enabled = 1;
    } else if (strcmp(flag, "--wall-stiffness") == 0) {
        if (parse_open_closed(val, 0.0, 1e8, &a->wall.stiffness) != 0)
            BAD("a stiffness in N/m in (0, 1e8]");
    } else if (strcmp(flag, "--wall-damping") == 0) {
        if (parse_range(val, 0.0, 1e5, &a->wall.damping) != 0)
            BAD("a damping in N s/m in [0, 1e5]");
    } else if (strcmp(flag, "--wall-friction") == 0) {
        if (parse_range(val, 0.0, 2.0, &a->wall.friction) != 0)
            BAD("a Coulomb friction coefficient in [0, 2]");
    } else if (strcmp(flag, "--wall-max-penetration") == 0) {
        if (parse_open_closed(val, 0.0, 0.1, &a->wall.max_penetration) != 0)
            BAD("a depth in m in (0, 0.1]");
    } else if (strcmp(flag, "--obstacles") == 0) {
        if (sim_obstacles_parse(flag, val, a->obstacles.known, &a->obstacles.n_known, err,
                                errlen) != 0)
            return -1;
    } else if (strcmp(flag, "--hidden-obstacles") == 0) {
        if (sim_obstacles_parse(flag, val, a->obstacles.hidden, &a->obstacles.n_hidden, err,
                                errlen) != 0)
            return -1;
    } else if (strcmp(flag, "--link-radius") == 0) {
        if (parse_pair(val, SIM_LINK_RADIUS_MIN, SIM_LINK_RADIUS_MAX, 0,
                       a->obstacles.link_radius) != 0)
            BAD("two capsule radii r1,r2 in m, each in [0.001, 0.2]");
    } else if (strcmp(flag, "--obstacle-stiffness") == 0) {
        if (parse_open_closed(val, 0.0, 1e8, &a->obstacles.stiffness) != 0)
            BAD("a stiffness in N/m in (0, 1e8]");
    } else if (strcmp(flag, "--obstacle-damping") == 0) {
        if (parse_range(val, 0.0, 1e5, &a->obstacles.damping) != 0)
            BAD("a damping in N s/m in [0, 1e5]");
    } else if (strcmp(flag, "--obstacle-friction") == 0) {
        if (parse_range(val, 0.0, 2.0, &a->obstacles.friction) != 0)
            BAD("a Coulomb friction coefficient in [0, 2]");
    } else if (strcmp(flag, "--obstacle-max-penetration") == 0) {
        if (parse_open_closed(val, 0.0, 0.1, &a->obstacles.max_penetration) != 0)
            BAD("a depth in m in (0, 0.1]");
    } else {
        return NOT_MINE;
    }
    return 0;
}

/* Fault, drive, run-control, wrist and key flags; an unknown flag is refused here. */
static int apply_other(sim_args_t *a, const char *flag, const char *val, char *err, size_t errlen)
{
    long long iv;
    if (strcmp(flag, "--tau-ext-noise") == 0) {
        if (parse_range(val, 0.0, 100.0, &a->tau_ext_noise) != 0)
            BAD("a standard deviation in N m in [0, 100]");
    } else if (strcmp(flag, "--fault-silence-at") == 0) {
        if (parse_range(val, 0.0, 1e7, &a->fault_silence_at) != 0)
            BAD("a sim time in seconds in [0, 1e7]");
    } else if (strcmp(flag, "--fault-nan-at") == 0) {
        if (parse_range(val, 0.0, 1e7, &a->fault_nan_at) != 0)
            BAD("a sim time in seconds in [0, 1e7]");
    } else if (strcmp(flag, "--fault-drop-state-at") == 0) {
        if (parse_range(val, 0.0, 1e7, &a->fault_drop_state_at) != 0)
            BAD("a sim time in seconds in [0, 1e7]");
    } else if (strcmp(flag, "--faults") == 0) {
        char why[300];
        if (sim_fault_parse(val, &a->faults, why, sizeof(why)) != 0) {
            snprintf(err, errlen, "sim: bad value '%s' for --faults: %s", val, why);
            return -1;
        }
    } else if (strcmp(flag, "--drive-timeout-periods") == 0) {
        if (parse_int(val, 0, SIM_DRIVE_TIMEOUT_MAX, &iv) != 0)
            BAD("an integer number of control periods in [0, 1000] (0: no drive watchdog)");
        a->drive_timeout_periods = (int32_t)iv;
    } else if (strcmp(flag, "--drive-brake") == 0) {
        if (parse_pair(val, 1e-3, 400.0, 0, a->drive_brake) != 0)
            BAD("two brake coefficients b1,b3 in N m s/rad, each in [0.001, 400]");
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
    } else if (strcmp(flag, "--wrist") == 0) {
        if (strcmp(val, "rigid") == 0)
            a->wrist_passive = 0;
        else if (strcmp(val, "passive") == 0)
            a->wrist_passive = 1;
        else
            BAD("rigid or passive");
    } else if (strcmp(flag, "--wrist-center") == 0) {
        if (parse_list(val, 3, -1.0, 1.0, a->wrist_center) != 0)
            BAD("three coordinates tx,ty,tz in m, each in [-1, 1]");
    } else if (strcmp(flag, "--wrist-spring") == 0) {
        if (parse_range(val, 0.0, 1e5, &a->wrist_spring) != 0)
            BAD("a stiffness in N/m in [0, 1e5]");
    } else if (strcmp(flag, "--bus-key") == 0) {
        if (val[0] == '\0' || strlen(val) >= sizeof(a->bus_key))
            BAD("a path to the bus key file, shorter than 512 characters");
        snprintf(a->bus_key, sizeof(a->bus_key), "%s", val);
    } else if (strcmp(flag, "--wrist-identify") == 0) {
        if (parse_int(val, 0, 1, &iv) != 0)
            BAD("0 or 1");
        a->wrist_identify = (int)iv;
    } else {
        snprintf(err, errlen,
                 "sim: unknown flag '%s': allowed --lcm-url --clock --duration --physics-hz "
                 "--control-hz --theta0 --tau-max --torque-noise --command-delay --plant "
                 "--plant-scale --tool-mass --joint-damping --coulomb-friction --encoder-bits "
                 "--velocity-lag-ms --current-lag-ms --wrench-bias --wrench-noise --motor-torque-bias "
                 "--motor-torque-noise --wall-x "
                 "--wall-stiffness --wall-damping --wall-friction --wall-max-penetration "
                 "--obstacles --hidden-obstacles --link-radius --obstacle-stiffness "
                 "--obstacle-damping --obstacle-friction --obstacle-max-penetration "
                 "--tau-ext-noise --fault-silence-at --fault-nan-at --fault-drop-state-at --faults "
                 "--drive-timeout-periods --drive-brake --seed --max-energy --resend-ms --give-up-s "
                 "--wrist --wrist-center --wrist-identify --wrist-spring --bus-key --help",
                 flag);
        return -1;
    }
    return 0;
}

/* One flag with its value. */
static int apply(sim_args_t *a, const char *flag, const char *val, char *err, size_t errlen)
{
    int rc = apply_process(a, flag, val, err, errlen);
    if (rc == NOT_MINE)
        rc = apply_plant(a, flag, val, err, errlen);
    if (rc == NOT_MINE)
        rc = apply_world(a, flag, val, err, errlen);
    if (rc == NOT_MINE)
        rc = apply_other(a, flag, val, err, errlen);
    return rc;
}

/* Settings not given explicitly take the preset's values. */
static void resolve_plant(sim_args_t *a)
{
    sim_plant_t pre;
    sim_plant_preset(a->plant_preset, &pre);
    sim_plant_t *p = &a->plant;
    const uint32_t set = a->plant_set;
    if (!(set & SIM_ARGS_SET_SCALE))
        memcpy(p->scale, pre.scale, sizeof(p->scale));
    if (!(set & SIM_ARGS_SET_TOOL_MASS))
        p->tool_mass = pre.tool_mass;
    if (!(set & SIM_ARGS_SET_DAMPING))
        memcpy(p->joint_damping, pre.joint_damping, sizeof(p->joint_damping));
    if (!(set & SIM_ARGS_SET_COULOMB))
        memcpy(p->coulomb, pre.coulomb, sizeof(p->coulomb));
    if (!(set & SIM_ARGS_SET_BITS))
        p->encoder_bits = pre.encoder_bits;
    if (!(set & SIM_ARGS_SET_VEL_LAG))
        p->velocity_lag_ms = pre.velocity_lag_ms;
    if (!(set & SIM_ARGS_SET_CUR_LAG))
        p->current_lag_ms = pre.current_lag_ms;
    if (!(set & SIM_ARGS_SET_BIAS))
        memcpy(p->wrench_bias, pre.wrench_bias, sizeof(p->wrench_bias));
    if (!(set & SIM_ARGS_SET_NOISE))
        p->wrench_noise = pre.wrench_noise;
    if (!(set & SIM_ARGS_SET_MOTOR_BIAS))
        memcpy(p->motor_torque_bias, pre.motor_torque_bias, sizeof(p->motor_torque_bias));
    if (!(set & SIM_ARGS_SET_MOTOR_NOISE))
        memcpy(p->motor_torque_noise, pre.motor_torque_noise, sizeof(p->motor_torque_noise));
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
    if (a->clock == SIM_CLOCK_REALTIME && a->command_delay == 0) {
        snprintf(err, errlen,
                 "sim: bad value '0' for --command-delay with --clock realtime: allowed an "
                 "integer in [1, 10] (a command cannot act before it is computed; 0 only in "
                 "lockstep)");
        return -1;
    }
    resolve_plant(a);
    sim_arm_params_t pp;
    char why[160];
    if (sim_plant_params(&a->plant, &pp, why, sizeof(why)) != 0) {
        const double *k = a->plant.scale;
        snprintf(err, errlen, "sim: bad value '%g,%g,%g,%g,%g,%g' for --plant-scale: %s", k[0],
                 k[1], k[2], k[3], k[4], k[5], why);
        return -1;
    }
    return 0;
}
