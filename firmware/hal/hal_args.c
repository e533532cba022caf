/*
 * hal_args.c - strict flag parsing: every flag once, every value checked
 * against its range, nothing else accepted ("--flag value" or "--flag=value").
 */
#include "hal/hal_args.h"
#include "hal/hal_num.h"

#include "harmonic/harmonic.h"
#include "harmonic/harmonic_nav.h"
#include "loop/loop.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define PI_D 3.14159265358979323846

/* Joint limits of the arm (docs/interfaces.md): waypoints must lie inside. */
#define Q1_LIM PI_D
#define Q3_LIM 2.8
#define WP_T_MAX 600.0

#define XY_LIM 2.0          /* m: path points within +-2 m (reach is 0.95 m) */

static const char *const k_flags =
    "--lcm-url --clock --rate-hz --waypoints --path --elbow --wall-normal --h0 "
    "--h-time-constant --contact-force --kp --kv --tau-max --state-timeout-ms "
    "--track-err-max --status-hz --goal --goal-ws --goal-radius --field-start --obstacles "
    "--link-radius --field-cells --field-k --relax-budget --relax-cost --admittance --speed --field-hz "
    "--contact-sensing --observer-gain --reflex --reflex-gain --reflex-stop-ms --following-force "
    "--wrist-task --wrist-center --bus-key --recover-states --target --m3-image --m3-counts --help";

void hal_args_usage(FILE *f)
{
    fprintf(f,
        "usage: firmware --waypoints 'q1,q3,T;q1,q3,T;...' [options]\n"
        "       firmware --path 'x,y,T;x,y,T;...' [--h0 M_PER_N ...] [options]\n"
        "  --lcm-url URL            LCM URL (default " HAL_DEFAULT_URL ")\n"
        "  --clock realtime|lockstep  tick on own deadlines, or once per ARM_STATE (default realtime)\n"
        "  --rate-hz N              control rate, integer in [1, 10000] dividing 1000000 (default 1000)\n"
        "  --waypoints W            1..%d waypoints q1,q3,T (rad, rad, s); q1 in [-pi, pi], q3 in\n"
        "                           [-2.8, 2.8], T in (0, %g] s to reach it (ignored for the first)\n"
        "  --path P                 instead of --waypoints: 1..%d end-point waypoints x,y,T (m, m, s;\n"
        "                           x, y in [-2, 2]) tracked through the compliance compensator\n"
        "                           e = r - H(f), H = H0/(Ts+1) on the wall-normal force\n"
        "  --elbow 1|-1             path mode: inverse-kinematics branch, theta3 > 0 or < 0 (default 1)\n"
        "  --wall-normal nx,ny      unit wall normal pointing from the wall to the arm (default -1,0)\n"
        "  --h0 X                   compensator DC gain H0, m/N, in [0, 0.03] (default 0)\n"
        "  --h-time-constant S      compensator time constant T, s, in [0.0005, 10] (default 0.05)\n"
        "  --contact-force on,off   CONTACT above on, left below off, N, 0 <= off < on <= 1000 (default 2,0.5)\n"
        "  --kp a,b                 position gains, N*m/rad, in [0, 10000] (default 400,200)\n"
        "  --kv a,b                 velocity gains, N*m*s/rad, in [0, 1000] (default 40,15)\n"
        "  --tau-max a,b            torque limits, N*m, in (0, 1000] (default 150,50)\n"
        "  --state-timeout-ms N     watchdog, integer ms in [1, 10000], >= one period (default 20)\n"
        "  --track-err-max RAD      tracking error limit, rad, in (0, 3.14] (default 0.35)\n"
        "  --status-hz N            CONTROLLER_STATUS rate, integer in [1, 1000] (default 50)\n"
        "  --recover-states N       a STATE_TIMEOUT / STATE_INVALID stop ends after N consecutive\n"
        "                           fresh, valid, in-sequence states, integer in [0, 100000];\n"
        "                           0 = latch (default 50)\n"
        "Field mode (harmonic velocity control; instead of --waypoints / --path):\n"
        "  --goal 'q1,q3;...'       1..4 joint-space goals, rad (q1 in [-pi, pi], q3 in [-2.8, 2.8])\n"
        "  --goal-ws x,y            or one workspace goal, m (both elbow branches reach it)\n"
        "  --goal-radius R          goal region: rad for --goal (default 0.1), m for --goal-ws\n"
        "                           (default 0.05); in (0, 1]\n"
        "  --field-start q1,q3      start configuration, rad: the Neumann source (required)\n"
        "  --obstacles 'x0,y0,x1,y1;...'  0..16 workspace boxes the map knows, m (|x|, |y| <= 5)\n"
        "  --link-radius r1,r2      link half thickness in the map, m, in [0, 0.2] (default 0.03,0.03)\n"
        "  --field-cells N          grid N x N over (theta1, theta3), integer in [8, %d] (default 64)\n"
        "  --field-k K              blend weight of the Dirichlet field, in [0, 1] (default 0.98)\n"
        "  --relax-budget N         relaxation cell visits per tick, integer in [0, 10000000] (default 4096)\n"
        "  --relax-cost N           and at most N Cortex-M3 instructions of the relaxation's cost model\n"
        "                           per tick (harmonic_cost.h), 0 (no limit) or an integer in\n"
        "                           [4610 + 300 x field cells, 10000000] (default 36000)\n"
        "  --admittance a11,a12,a22 accommodation A, rad/(s*N*m), symmetric positive semidefinite,\n"
        "                           entries in [-100, 100] (default 0.05,0,0.05)\n"
        "  --speed V                streamline speed, rad/s, in (0, 5] (default 0.5)\n"
        "  --field-hz N             HARMONIC_FIELD rate, integer in [1, 50] (default 2)\n"
        "  --contact-sensing S      where the external torques come from: observer (the momentum\n"
        "                           observer on the measured motor torques; the default) or ideal\n"
        "                           (ARM_STATE.tau_ext, the sim's exact torques, for comparison:\n"
        "                           docs/contact_sensing.md)\n"
        "  --observer-gain K        the observer's K_O, 1/s, integer in [1, 1e6 / period in us]\n"
        "                           (default 500)\n"
        "  --reflex on|off          the collision reflex on a contact's first tick (default on)\n"
        "  --reflex-gain K          its K_R: tau = M theta_ddot_s + K_R tau_ext^, in [0, 10] (default 0)\n"
        "  --reflex-stop-ms T       its stop: theta_ddot_s = -theta_dot / T, in [2, 1000] ms and at least\n"
        "                           two periods (default 3, or two periods if that is longer)\n"
        "  --following-force F      the contact torque norm the equipotential following holds, N*m,\n"
        "                           in [0, 100] (default 8; 0: none, V = V0 + A F)\n"
        "  --wrist-task d1,...,d6   passive wrist: the diagonal of the task-space accommodation A_t\n"
        "                           (m/(N s) x3, rad/(N m s) x3), each in [0, 1000]; the firmware\n"
        "                           synthesizes the 66 damper values and publishes WRIST_CONFIG, or\n"
        "                           refuses a non-dominant A_j (reason on stderr, nothing published)\n"
        "  --wrist-center tx,ty,tz  task-frame origin in the wrist's platform frame, m, each in\n"
        "                           [-1, 1] (default 0,0,0.001)\n"
        "Signed messages (docs/signing.md):\n"
        "  --bus-key PATH           the bus key file (32 bytes, mode 0600) that signs WRIST_CONFIG\n"
        "                           and verifies OPERATOR_STOP (default $HC_BUS_KEY, else\n"
        "                           $XDG_CONFIG_HOME or ~/.config /harmonic-compliance/bus.key,\n"
        "                           generated there if missing); a bad key file: exit 2\n"
        "Processor in the loop (docs/m3_target.md):\n"
        "  --target host|m3         m3: the loop runs on the Cortex-M3 board in QEMU (netduino2),\n"
        "                           this process bridges its serial link and LCM (default host)\n"
        "  --m3-image PATH          the board's ELF (default build/m3img/pil_main.elf)\n"
        "  --m3-counts PATH         write the instructions of every tick there (QEMU plugin\n"
        "                           build/m3/tickcount.so beside the image; default: no plugin)\n"
        "Runs until SIGINT/SIGTERM, then publishes a final CONTROLLER_STATUS and exits 0.\n"
        "Exit status 2 on a bad command line (nothing is published).\n",
        TRAJ_MAX_WAYPOINTS, WP_T_MAX, TRAJ_MAX_WAYPOINTS, HARMONIC_MAX_DIM);
}

static void seterr(char *err, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
}

/* A value as shown in a message: at most 60 characters. */
static const char *shown(const char *v)
{
    static char buf[72];
    if (strlen(v) <= 60) {
        return v;
    }
    snprintf(buf, sizeof buf, "%.57s...", v);
    return buf;
}

/* "a,b" with both in [lo, hi] (lo exclusive if lo_open). */
static int parse_pair(const char *s, double lo, int lo_open, double hi, double out[2])
{
    double v[2];
    if (!hal_parse_n(s, 2, lo, hi, v) || (lo_open && (v[0] <= lo || v[1] <= lo))) {
        return 0;
    }
    out[0] = v[0];
    out[1] = v[1];
    return 1;
}

/* "es" after a name ending in x (box), else "s" */
static const char *plural(const char *name)
{
    const size_t l = strlen(name);
    return l > 0 && name[l - 1] == 'x' ? "es" : "s";
}

/* "a,b,...;a,b,...;..." : 1..max_items (0 allowed if min_items = 0) items of exactly `per`
 * numbers each, every |number| <= lim; a trailing ';' is fine. Messages name the items
 * ("waypoint 2 is not three numbers q1,q3,T"): name = "waypoint", form = "three numbers
 * q1,q3,T". */
static int parse_list(const char *s, int per, int min_items, int max_items, double lim, double *out,
                      int *n_items, const char *name, const char *form, char *why, size_t n)
{
    char buf[2048];
    if (strlen(s) >= sizeof buf) {
        seterr(why, n, "too long");
        return 0;
    }
    strcpy(buf, s);
    int k = 0;
    char *item = buf;
    if (strspn(buf, " \t") == strlen(buf)) {
        *n_items = 0;
        if (min_items > 0) {
            seterr(why, n, "%s 1 is not %s", name, form);
            return 0;
        }
        return 1;
    }
    for (;;) {
        char *semi = strchr(item, ';');
        if (semi != NULL) {
            *semi = '\0';
        }
        if (semi == NULL && k > 0 && strspn(item, " \t") == strlen(item)) {
            break;
        }
        if (k == max_items) {
            seterr(why, n, "more than %d %s%s", max_items, name, plural(name));
            return 0;
        }
        int nf = 0;
        char *p = item;
        for (;;) {
            char *c = strchr(p, ',');
            if (c != NULL) {
                *c = '\0';
            }
            double v;
            if (nf == per || !hal_parse_double(p, &v)) {
                seterr(why, n, "%s %d is not %s", name, k + 1, form);
                return 0;
            }
            if (v < -lim || v > lim) {
                seterr(why, n, "%s %d: %g is beyond +-%g", name, k + 1, v, lim);
                return 0;
            }
            out[k * per + nf++] = v;
            if (c == NULL) {
                break;
            }
            p = c + 1;
        }
        if (nf != per) {
            seterr(why, n, "%s %d is not %s", name, k + 1, form);
            return 0;
        }
        k++;
        if (semi == NULL) {
            break;
        }
        item = semi + 1;
    }
    if (k < min_items) {
        seterr(why, n, "fewer than %d %s%s", min_items, name, plural(name));
        return 0;
    }
    *n_items = k;
    return 1;
}

typedef struct {
    const char *n1, *n2;       /* names of the two coordinates in messages */
    double lim1, lim2;         /* |coordinate| limits */
    const char *lim1_s, *lim2_s;
} wp_kind_t;

static const wp_kind_t k_joint = { "q1", "q3", Q1_LIM, Q3_LIM, "[-pi, pi]", "[-2.8, 2.8]" };
static const wp_kind_t k_cart = { "x", "y", XY_LIM, XY_LIM, "[-2, 2] m", "[-2, 2] m" };

static int parse_waypoints(const char *s, const wp_kind_t *kind, double (*wp)[3], int *n_wp,
                           char *why, size_t n)
{
    char form[48];
    snprintf(form, sizeof form, "three numbers %s,%s,T", kind->n1, kind->n2);
    int k_n = 0;
    if (!parse_list(s, 3, 1, TRAJ_MAX_WAYPOINTS, HUGE_VAL, &wp[0][0], &k_n, "waypoint", form, why, n)) {
        return 0;
    }
    for (int k = 0; k < k_n; k++) {
        const double *v = wp[k];
        if (v[0] < -kind->lim1 || v[0] > kind->lim1) {
            seterr(why, n, "waypoint %d: %s = %g outside %s", k + 1, kind->n1, v[0], kind->lim1_s);
            return 0;
        }
        if (v[1] < -kind->lim2 || v[1] > kind->lim2) {
            seterr(why, n, "waypoint %d: %s = %g outside %s", k + 1, kind->n2, v[1], kind->lim2_s);
            return 0;
        }
        if (k > 0 && (v[2] <= 0.0 || v[2] > WP_T_MAX)) {
            seterr(why, n, "waypoint %d: T = %g s outside (0, %g]", k + 1, v[2], WP_T_MAX);
            return 0;
        }
    }
    wp[0][2] = 0.0;
    *n_wp = k_n;
    return 1;
}

static void defaults(hal_args_t *a)
{
    memset(a, 0, sizeof *a);
    strcpy(a->lcm_url, HAL_DEFAULT_URL);
    strcpy(a->m3_image, "build/m3img/pil_main.elf");
    a->lockstep = 0;
    a->rate_hz = 1000;
    a->status_hz = 50;
    a->state_timeout_ms = 20;
    a->recover_states = 50;
    a->elbow = 1;
    a->wall_normal[0] = -1.0;
    a->wall_normal[1] = 0.0;
    a->h0 = 0.0;
    a->h_time_constant = 0.05;
    a->contact_force[0] = 2.0;
    a->contact_force[1] = 0.5;
    a->goal_radius = 0.1;
    a->link_radius[0] = a->link_radius[1] = 0.03;
    a->field_cells = 64;
    a->field_k = 0.98;
    a->relax_budget = 4096;
    a->relax_cost = HNAV_TICK_COST_DEFAULT;
    a->admittance[0] = 0.05;
    a->admittance[1] = 0.0;
    a->admittance[2] = 0.05;
    a->speed = 0.5;
    a->field_hz = 2;
    a->contact_sensing_ideal = 0;   /* the observer: what a real arm has (docs/contact_sensing.md) */
    a->observer_gain = LOOP_OBSERVER_GAIN_DEFAULT;
    a->reflex_on = 1;
    a->reflex_gain = 0.0;
    a->reflex_stop_ms = 3.0;
    a->following_force = 8.0;
    a->wrist_center[2] = 0.001;
}

enum { F_URL, F_CLOCK, F_RATE, F_WP, F_KP, F_KV, F_TAU, F_TIMEOUT, F_TRACK, F_STATUS,
       F_PATH, F_ELBOW, F_NORMAL, F_H0, F_HT, F_CONTACT, F_GOAL, F_GOAL_WS, F_GOAL_R, F_START,
       F_OBST, F_LINK_R, F_CELLS, F_K, F_BUDGET, F_COST, F_ADM, F_SPEED, F_FIELD_HZ, F_SENSING, F_OBS_GAIN, F_REFLEX, F_REFLEX_GAIN, F_REFLEX_STOP, F_FOLLOW, F_WTASK, F_WCENTER,
    F_BUS_KEY, F_RECOVER, F_TARGET, F_M3_IMAGE, F_M3_COUNTS, F_N };
static const char *const k_names[F_N] = {
    "--lcm-url", "--clock", "--rate-hz", "--waypoints", "--kp", "--kv", "--tau-max",
    "--state-timeout-ms", "--track-err-max", "--status-hz", "--path", "--elbow", "--wall-normal",
    "--h0", "--h-time-constant", "--contact-force", "--goal", "--goal-ws", "--goal-radius",
    "--field-start", "--obstacles", "--link-radius", "--field-cells", "--field-k", "--relax-budget",
    "--relax-cost", "--admittance", "--speed", "--field-hz", "--contact-sensing", "--observer-gain",
    "--reflex", "--reflex-gain", "--reflex-stop-ms", "--following-force",
    "--wrist-task", "--wrist-center", "--bus-key",
    "--recover-states", "--target", "--m3-image", "--m3-counts"
};
static const char *const k_allowed[F_N] = {
    "an LCM URL provider://address, shorter than 256 characters",
    "realtime or lockstep",
    "an integer in [1, 10000] that divides 1000000 (whole-microsecond period)",
    "1..16 waypoints q1,q3,T separated by ';' (rad, rad, s; q1 in [-pi, pi], q3 in [-2.8, 2.8], T in (0, 600])",
    "two numbers a,b in [0, 10000] N*m/rad",
    "two numbers a,b in [0, 1000] N*m*s/rad",
    "two numbers a,b in (0, 1000] N*m",
    "an integer number of milliseconds in [1, 10000]",
    "a number of radians in (0, 3.14]",
    "an integer in [1, 1000] Hz",
    "1..16 waypoints x,y,T separated by ';' (m, m, s; x, y in [-2, 2], T in (0, 600])",
    "1 or -1",
    "two numbers nx,ny forming a unit vector (|n| within 1e-3 of 1)",
    "a number of m/N in [0, 0.03]",
    "a number of seconds in [0.0005, 10]",
    "two numbers on,off in N with 0 <= off < on <= 1000",
    "1..4 joint goals q1,q3 separated by ';' (rad; q1 in [-pi, pi], q3 in [-2.8, 2.8])",
    "one workspace point x,y in m, |x|, |y| <= 2",
    "a number in (0, 1] (rad for --goal, m for --goal-ws)",
    "two numbers q1,q3 in rad, q1 in [-pi, pi], q3 in [-2.8, 2.8]",
    "0..16 boxes x0,y0,x1,y1 separated by ';' (m, |coordinate| <= 5, x0 < x1, y0 < y1)",
    "two numbers r1,r2 in [0, 0.2] m",
    "an integer grid side in [8, HARMONIC_MAX_DIM of this build]",
    "a number in [0, 1]",
    "an integer number of cell visits per tick in [0, 10000000]",
    "0 (no limit) or an integer number of M3 instructions per tick in [4610 + 300 x --field-cells, 10000000]",
    ("three numbers a11,a12,a22 in [-100, 100] rad/(s*N*m) forming a symmetric positive "
     "semidefinite matrix (a11, a22 >= 0, a11*a22 >= a12^2)"),   /* one entry (F_ADM) */
    "a number of rad/s in (0, 5]",
    "an integer in [1, 50] Hz",
    "observer or ideal",
    "an integer in [1, 100000] 1/s with gain x period <= 1 (--rate-hz 1000: at most 1000)",
    "on or off",
    "a number in [0, 10]",
    "a number of milliseconds in [2, 1000], at least two periods of --rate-hz",
    "a number of N*m in [0, 100]",
    "six numbers d1,...,d6 (the diagonal of A_t: m/(N s) x3, rad/(N m s) x3), each in [0, 1000]",
    "three numbers tx,ty,tz in m, each in [-1, 1]",
    "a path to the bus key file (32 bytes, mode 0600), shorter than 512 characters",
    "an integer number of states in [0, 100000] (0 = transport stops latch)",
    "host or m3",
    "a path to the board's ELF image, shorter than 512 characters",
    "a path for the per-tick instruction counts, shorter than 512 characters"
};

/* A flag's value of two words: *out = 0 for `no`, 1 for `yes`; 0 (and *out unchanged) for
 * anything else. */
static int one_of_two(const char *val, const char *no, const char *yes, int *out)
{
    if (strcmp(val, no) != 0 && strcmp(val, yes) != 0) {
        return 0;
    }
    *out = strcmp(val, yes) == 0;
    return 1;
}

/* A non-empty path shorter than HAL_PATH_MAX into dst (its size); 0 if not allowed. */
static int copy_path(char *dst, const char *val)
{
    if (val[0] == '\0' || strlen(val) >= HAL_PATH_MAX) {
        return 0;
    }
    memcpy(dst, val, strlen(val) + 1);
    return 1;
}

hal_args_rc_t hal_args_parse(int argc, char **argv, hal_args_t *a, char *err, size_t errlen)
{
    defaults(a);
    int seen[F_N] = { 0 };
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
            return HAL_ARGS_HELP;
        }
        const char *eq = strchr(arg, '=');
        size_t nlen = eq != NULL ? (size_t)(eq - arg) : strlen(arg);
        int fl = -1;
        for (int k = 0; k < F_N; k++) {
            if (strlen(k_names[k]) == nlen && strncmp(arg, k_names[k], nlen) == 0) {
                fl = k;
            }
        }
        if (fl < 0) {
            if (arg[0] == '-') {
                seterr(err, errlen, "unknown flag '%.*s' (allowed: %s)", (int)(nlen > 60 ? 60 : nlen), arg,
                       k_flags);
            } else {
                seterr(err, errlen, "unexpected argument '%s' (allowed flags: %s)", shown(arg), k_flags);
            }
            return HAL_ARGS_BAD;
        }
        const char *val;
        if (eq != NULL) {
            val = eq + 1;
        } else if (i + 1 < argc) {
            val = argv[++i];
        } else {
            seterr(err, errlen, "%s needs a value: %s", k_names[fl], k_allowed[fl]);
            return HAL_ARGS_BAD;
        }
        if (seen[fl]) {
            seterr(err, errlen, "%s given twice (second value '%s'); give it once", k_names[fl],
                   shown(val));
            return HAL_ARGS_BAD;
        }
        seen[fl] = 1;
        int ok = 1;
        char why[160] = "";
        switch (fl) {
        case F_BUS_KEY:
            ok = copy_path(a->bus_key, val);
            break;
        case F_TARGET:
            ok = one_of_two(val, "host", "m3", &a->target_m3);
            break;
        case F_M3_IMAGE:
            ok = copy_path(a->m3_image, val);
            break;
        case F_M3_COUNTS:
            ok = copy_path(a->m3_counts, val);
            break;
        case F_URL:
            ok = strlen(val) < HAL_URL_MAX && strstr(val, "://") != NULL && val[0] != ':';
            if (ok) {
                strcpy(a->lcm_url, val);
            }
            break;
        case F_CLOCK:
            ok = one_of_two(val, "realtime", "lockstep", &a->lockstep);
            break;
        case F_RATE:
            ok = hal_parse_int(val, 1, 10000, &a->rate_hz) && 1000000 % a->rate_hz == 0;
            break;
        case F_WP:
            ok = parse_waypoints(val, &k_joint, a->wp, &a->n_wp, why, sizeof why);
            break;
        case F_PATH:
            ok = parse_waypoints(val, &k_cart, a->path, &a->n_path, why, sizeof why);
            break;
        case F_ELBOW:
            ok = strcmp(val, "1") == 0 || strcmp(val, "+1") == 0 || strcmp(val, "-1") == 0;
            a->elbow = val[0] == '-' ? -1 : 1;
            break;
        case F_NORMAL: {
            ok = parse_pair(val, -1.001, 0, 1.001, a->wall_normal);
            const double n2 = a->wall_normal[0] * a->wall_normal[0] +
                              a->wall_normal[1] * a->wall_normal[1];
            ok = ok && fabs(sqrt(n2) - 1.0) <= 1e-3;
            break;
        }
        case F_H0:
            ok = hal_parse_double(val, &a->h0) && a->h0 >= 0.0 && a->h0 <= 0.03;
            break;
        case F_HT:
            ok = hal_parse_double(val, &a->h_time_constant) && a->h_time_constant >= 0.0005 &&
                 a->h_time_constant <= 10.0;
            break;
        case F_CONTACT:
            ok = parse_pair(val, 0.0, 0, 1000.0, a->contact_force) &&
                 a->contact_force[1] < a->contact_force[0];
            break;
        case F_KP:
            ok = parse_pair(val, 0.0, 0, 10000.0, a->kp);
            a->have_kp = 1;
            break;
        case F_KV:
            ok = parse_pair(val, 0.0, 0, 1000.0, a->kv);
            a->have_kv = 1;
            break;
        case F_TAU:
            ok = parse_pair(val, 0.0, 1, 1000.0, a->tau_max);
            a->have_tau_max = 1;
            break;
        case F_TIMEOUT:
            ok = hal_parse_int(val, 1, 10000, &a->state_timeout_ms);
            break;
        case F_TRACK:
            ok = hal_parse_double(val, &a->track_err_max) && a->track_err_max > 0.0 &&
                 a->track_err_max <= 3.14;
            a->have_track_err_max = 1;
            break;
        case F_STATUS:
            ok = hal_parse_int(val, 1, 1000, &a->status_hz);
            break;
        case F_RECOVER:
            ok = hal_parse_int(val, 0, 100000, &a->recover_states);
            break;
        case F_GOAL:
            ok = parse_list(val, 2, 1, HAL_MAX_GOALS, 2.8, &a->goal[0][0], &a->n_goals, "goal",
                            "two numbers q1,q3", why, sizeof why);
            for (int g = 0; ok && g < a->n_goals; g++) {
                if (fabs(a->goal[g][0]) > Q1_LIM) {
                    seterr(why, sizeof why, "goal %d: q1 = %g outside [-pi, pi]", g + 1, a->goal[g][0]);
                    ok = 0;
                }
            }
            a->field_mode = 1;
            break;
        case F_GOAL_WS:
            ok = parse_pair(val, -2.0, 0, 2.0, a->goal[0]);
            a->n_goals = 1;
            a->goal_ws = 1;
            a->field_mode = 1;
            break;
        case F_GOAL_R:
            ok = hal_parse_double(val, &a->goal_radius) && a->goal_radius > 0.0 && a->goal_radius <= 1.0;
            a->have_goal_radius = 1;
            break;
        case F_START:
            ok = parse_pair(val, -Q1_LIM, 0, Q1_LIM, a->field_start) && fabs(a->field_start[1]) <= Q3_LIM;
            break;
        case F_OBST:
            ok = parse_list(val, 4, 0, HAL_MAX_BOXES, 5.0, &a->obstacles[0][0], &a->n_obstacles,
                            "box", "four numbers x0,y0,x1,y1", why, sizeof why);
            for (int b = 0; ok && b < a->n_obstacles; b++) {
                if (!(a->obstacles[b][0] < a->obstacles[b][2] && a->obstacles[b][1] < a->obstacles[b][3])) {
                    seterr(why, sizeof why, "box %d: needs x0 < x1 and y0 < y1", b + 1);
                    ok = 0;
                }
            }
            break;
        case F_LINK_R:
            ok = parse_pair(val, 0.0, 0, 0.2, a->link_radius);
            break;
        case F_CELLS:
            ok = hal_parse_int(val, 8, HARMONIC_MAX_DIM, &a->field_cells);
            if (!ok) {
                seterr(why, sizeof why, "this build holds at most %d x %d cells", HARMONIC_MAX_DIM,
                       HARMONIC_MAX_DIM);
            }
            break;
        case F_K:
            ok = hal_parse_double(val, &a->field_k) && a->field_k >= 0.0 && a->field_k <= 1.0;
            break;
        case F_BUDGET:
            ok = hal_parse_int(val, 0, 10000000, &a->relax_budget);
            break;
        case F_COST:
            ok = hal_parse_int(val, 0, 10000000, &a->relax_cost);
            break;
        case F_ADM: {
            int n3 = 0;
            ok = parse_list(val, 3, 1, 1, 100.0, a->admittance, &n3, "matrix", "three numbers a11,a12,a22",
                            why, sizeof why);
            if (ok && (a->admittance[0] < 0.0 || a->admittance[2] < 0.0 ||
                       a->admittance[0] * a->admittance[2] < a->admittance[1] * a->admittance[1])) {
                seterr(why, sizeof why, "not positive semidefinite");
                ok = 0;
            }
            break;
        }
        case F_SPEED:
            ok = hal_parse_double(val, &a->speed) && a->speed > 0.0 && a->speed <= 5.0;
            break;
        case F_FIELD_HZ:
            ok = hal_parse_int(val, 1, 50, &a->field_hz);
            break;
        case F_SENSING:
            ok = one_of_two(val, "observer", "ideal", &a->contact_sensing_ideal);
            break;
        case F_OBS_GAIN:
            ok = hal_parse_int(val, ARM_OBSERVER_GAIN_MIN, ARM_OBSERVER_GAIN_MAX, &a->observer_gain);
            break;
        case F_REFLEX:
            ok = one_of_two(val, "off", "on", &a->reflex_on);
            break;
        case F_REFLEX_GAIN:
            ok = hal_parse_double(val, &a->reflex_gain) && a->reflex_gain >= 0.0 && a->reflex_gain <= 10.0;
            break;
        case F_FOLLOW:
            ok = hal_parse_double(val, &a->following_force) && a->following_force >= 0.0 &&
                 a->following_force <= 100.0;
            break;
        case F_REFLEX_STOP:
            ok = hal_parse_double(val, &a->reflex_stop_ms) && a->reflex_stop_ms >= 2.0 &&
                 a->reflex_stop_ms <= 1000.0;
            a->have_reflex_stop = 1;
            break;

        case F_WTASK:
            ok = hal_parse_n(val, 6, 0.0, 1000.0, a->wrist_task);
            a->have_wrist = 1;
            break;
        case F_WCENTER:
            ok = hal_parse_n(val, 3, -1.0, 1.0, a->wrist_center);
            break;
        default:
            ok = 0;
            break;
        }
        if (!ok) {
            if (why[0] != '\0') {
                seterr(err, errlen, "%s: bad value '%s' (%s); expected %s", k_names[fl], shown(val),
                       why, k_allowed[fl]);
            } else {
                seterr(err, errlen, "%s: bad value '%s'; expected %s", k_names[fl], shown(val),
                       k_allowed[fl]);
            }
            return HAL_ARGS_BAD;
        }
    }
    if (seen[F_GOAL] && seen[F_GOAL_WS]) {
        seterr(err, errlen, "--goal and --goal-ws both given; give one (joint goals or a workspace goal)");
        return HAL_ARGS_BAD;
    }
    if (a->field_mode && (seen[F_WP] || seen[F_PATH])) {
        seterr(err, errlen, "%s and %s both given; give one (field mode, or a trajectory)",
               seen[F_GOAL] ? "--goal" : "--goal-ws", seen[F_WP] ? "--waypoints" : "--path");
        return HAL_ARGS_BAD;
    }
    if (a->field_mode && !seen[F_START]) {
        seterr(err, errlen, "field mode needs --field-start: %s", k_allowed[F_START]);
        return HAL_ARGS_BAD;
    }
    if (!a->field_mode) {
        static const int field_only[] = { F_GOAL_R, F_START, F_OBST, F_LINK_R, F_CELLS, F_K, F_BUDGET, F_COST,
                                          F_ADM, F_SPEED, F_FIELD_HZ, F_SENSING, F_OBS_GAIN, F_REFLEX,
                                          F_REFLEX_GAIN, F_REFLEX_STOP, F_FOLLOW };
        for (size_t k = 0; k < sizeof field_only / sizeof field_only[0]; k++) {
            if (seen[field_only[k]]) {
                seterr(err, errlen, "%s applies to the field mode only: give --goal or --goal-ws, or "
                       "drop it", k_names[field_only[k]]);
                return HAL_ARGS_BAD;
            }
        }
    }
    if (a->field_mode && a->relax_cost != 0 && a->relax_cost < HNAV_TICK_COST_MIN(a->field_cells)) {
        seterr(err, errlen, "--relax-cost: bad value '%d'; expected 0 (no limit) or at least %lld at "
               "--field-cells %d (a learned obstacle, a row step and one generic cell: harmonic_cost.h)",
               (int)a->relax_cost, (long long)HNAV_TICK_COST_MIN(a->field_cells), (int)a->field_cells);
        return HAL_ARGS_BAD;
    }
    if (!seen[F_OBS_GAIN] && a->observer_gain > a->rate_hz) {
        a->observer_gain = a->rate_hz;   /* the default at a slow rate: K_O period = 1 */
    }
    if ((int64_t)a->observer_gain * (1000000 / a->rate_hz) > 1000000) {
        seterr(err, errlen, "--observer-gain: bad value '%d'; expected %s", (int)a->observer_gain,
               k_allowed[F_OBS_GAIN]);
        return HAL_ARGS_BAD;
    }
    if (a->goal_ws && !a->have_goal_radius) {
        a->goal_radius = 0.05;
    }
    if (seen[F_WP] && seen[F_PATH]) {
        seterr(err, errlen, "--waypoints and --path both given; give one (joint waypoints or an "
               "end-point path)");
        return HAL_ARGS_BAD;
    }
    if (seen[F_WP]) {
        static const int path_only[] = { F_ELBOW, F_NORMAL, F_H0, F_HT, F_CONTACT };
        for (size_t k = 0; k < sizeof path_only / sizeof path_only[0]; k++) {
            if (seen[path_only[k]]) {
                seterr(err, errlen, "%s applies to the end-point path only: give --path instead of "
                       "--waypoints, or drop it", k_names[path_only[k]]);
                return HAL_ARGS_BAD;
            }
        }
    }
    if (!seen[F_WP] && !seen[F_PATH] && !a->field_mode) {
        seterr(err, errlen, "--waypoints, --path or --goal is required: %s; or %s; or %s", k_allowed[F_WP],
               k_allowed[F_PATH], k_allowed[F_GOAL]);
        return HAL_ARGS_BAD;
    }
    if ((int64_t)a->state_timeout_ms * 1000 < 1000000 / a->rate_hz) {
        seterr(err, errlen, "--state-timeout-ms: bad value '%d'; expected at least one control period "
               "(%d us at --rate-hz %d)", (int)a->state_timeout_ms, (int)(1000000 / a->rate_hz),
               (int)a->rate_hz);
        return HAL_ARGS_BAD;
    }
    if (seen[F_WCENTER] && !seen[F_WTASK]) {
        seterr(err, errlen, "--wrist-center needs --wrist-task (the accommodation to place there)");
        return HAL_ARGS_BAD;
    }
    if (a->status_hz > a->rate_hz) {
        seterr(err, errlen, "--status-hz: bad value '%d'; expected at most --rate-hz (%d)",
               (int)a->status_hz, (int)a->rate_hz);
        return HAL_ARGS_BAD;
    }
    return HAL_ARGS_OK;
}
