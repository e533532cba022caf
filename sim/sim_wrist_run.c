/*
 * sim_wrist_run.c - the passive wrist in the simulator process. Contract: sim_wrist_run.h.
 */
#include "sim_wrist_run.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hc_wrist_config_t.h"
#include "hc_wrist_state_t.h"

#define CH_WRIST_CONFIG "WRIST_CONFIG"
#define CH_WRIST_STATE "WRIST_STATE"

static void locked_net(sim_net_t *n)
{
    memset(n, 0, sizeof *n);
    n->n = SIM_WRIST_LEGS;
    for (int i = 0; i < SIM_WRIST_LEGS; i++)
        n->own[i] = SIM_WRIST_RUN_LOCKED;
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* wrist axes (the base body's) <-> world */
static void to_world(const dReal *rb, const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = rb[i * 4 + 0] * v[0] + rb[i * 4 + 1] * v[1] + rb[i * 4 + 2] * v[2];
}

static void to_wrist(const dReal *rb, const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = rb[0 * 4 + i] * v[0] + rb[1 * 4 + i] * v[1] + rb[2 * 4 + i] * v[2];
}

/* A (6 x 6, world) -> wrist axes: R6^T A R6 */
static void mat_to_wrist(const dReal *rb, const double *aw, double *ab)
{
    double r6[36] = { 0 };
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            r6[i * 6 + j] = rb[i * 4 + j];
            r6[(3 + i) * 6 + 3 + j] = rb[i * 4 + j];
        }
    double t[36];
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            double s = 0;
            for (int k = 0; k < 6; k++)
                s += aw[i * 6 + k] * r6[k * 6 + j];
            t[i * 6 + j] = s;
        }
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            double s = 0;
            for (int k = 0; k < 6; k++)
                s += r6[k * 6 + i] * t[k * 6 + j];
            ab[i * 6 + j] = s;
        }
}

/* realised A_t in wrist axes at the task centre */
static int realised(const sim_wrist_run_t *r, double at[36])
{
    const dReal *rb = dBodyGetRotation(r->arm->tool);
    double tw[3], aw[36];
    to_world(rb, r->center, tw);
    if (sim_wrist_realised_at(&r->w, tw, aw) != 0)
        return -1;
    mat_to_wrist(rb, aw, at);
    return 0;
}

static void on_config(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    sim_wrist_run_t *r = user;
    const hal_sign_reason_t why = hal_sign_check(&r->rx, rbuf->data, rbuf->data_size);
    if (why != HAL_SIGN_OK) {       /* before the decoder sees it (docs/signing.md) */
        if (r->rx.rejected[why] == 1)
            fprintf(stderr, "sim: %s: rejected a %u-byte message: %s (reason '%s'; further ones "
                    "are only counted)\n", CH_WRIST_CONFIG, (unsigned)rbuf->data_size,
                    hal_sign_reason_text(why), hal_sign_reason_name(why));
        return;
    }
    hc_wrist_config_t m;
    const int n = hc_wrist_config_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m);
    if (n < 0 || (uint32_t)n != rbuf->data_size) {
        if (n >= 0)
            hc_wrist_config_t_decode_cleanup(&m);
        if (r->configs_rejected++ == 0)
            fprintf(stderr, "sim: %s: dropped a message that is not a valid hc.wrist_config_t\n",
                    CH_WRIST_CONFIG);
        return;
    }
    r->configs_in++;
    if (m.seq != r->config_seq) {
        sim_net_t net;
        memset(&net, 0, sizeof net);
        net.n = m.n;
        for (int i = 0; i < SIM_NET_MAX && i < m.n; i++) {
            net.own[i] = m.own[i];
            for (int k = 0; k < SIM_NET_MAX; k++) {
                net.parallel[i][k] = m.parallel[i][k];
                net.cross[i][k] = m.cross[i][k];
            }
        }
        if (m.seq <= 0 || sim_wrist_set_net(&r->w, &net) != 0) {
            if (r->configs_rejected++ == 0)
                fprintf(stderr, "sim: %s: refused damper values (n %d, seq %lld): allowed n = 6, every "
                        "value finite and >= 0\n", CH_WRIST_CONFIG, (int)m.n, (long long)m.seq);
        } else {
            r->config_seq = m.seq;
        }
    }
    hc_wrist_config_t_decode_cleanup(&m);
}

static void pre_step(void *ctx)
{
    sim_wrist_pre_step(&((sim_wrist_run_t *)ctx)->w);
}

int sim_wrist_run_init(sim_wrist_run_t *r, sim_arm_t *arm, lcm_t *lcm, const sim_args_t *a,
                       const hal_sign_key_t *key)
{
    memset(r, 0, sizeof *r);
    hal_sign_rx_init(&r->rx, key, CH_WRIST_CONFIG, __hc_wrist_config_t_get_hash());
    r->arm = arm;
    r->lcm = lcm;
    memcpy(r->center, a->wrist_center, sizeof r->center);
    r->identify = a->wrist_identify;
    r->id_state = r->identify ? HC_WRIST_STATE_T_IDENTIFY_WAITING : HC_WRIST_STATE_T_IDENTIFY_OFF;
    sim_net_t net;
    locked_net(&net);
    const double mount[3] = { 0.0, 0.0, SIM_WRIST_MOUNT_Z };
    if (sim_wrist_init(&r->w, arm->world, arm->tool, mount, &net, arm->h) != 0) {
        fprintf(stderr, "sim: cannot build the passive wrist\n");
        return -1;
    }
    (void)sim_wrist_set_center_spring(&r->w, a->wrist_spring);   /* range checked by sim_args */
    r->sub = lcm_subscribe(lcm, CH_WRIST_CONFIG, on_config, r);
    if (r->sub == NULL) {
        fprintf(stderr, "sim: cannot subscribe %s\n", CH_WRIST_CONFIG);
        return -1;
    }
    lcm_subscription_set_queue_capacity(r->sub, SIM_SIGN_QUEUE_CAPACITY);   /* docs/signing.md */
    if (arm->has_wall) {
        sim_wall_destroy(&arm->wall);
        if (sim_wall_init(&arm->wall, &arm->cfg.wall, arm->world, r->w.plat, arm->h) != 0) {
            fprintf(stderr, "sim: cannot move the wall contact to the wrist platform\n");
            lcm_unsubscribe(lcm, r->sub);
            return -1;
        }
        r->wall_moved = 1;
        sim_wrist_set_wall(&r->w, &arm->wall);   /* its contact solved with the dampers */
    }
    arm->pre_step = pre_step;
    arm->pre_step_ctx = r;
    return 0;
}

void sim_wrist_run_destroy(sim_wrist_run_t *r)
{
    /* the platform body goes with the arm's world (sim_arm_destroy) */
    if (r->sub != NULL)
        lcm_unsubscribe(r->lcm, r->sub);
    r->sub = NULL;
    r->arm->pre_step = NULL;
}

/* the platform twist relative to the base, at the task centre, wrist axes */
static void task_twist(const sim_wrist_run_t *r, double out[6])
{
    const dReal *rb = dBodyGetRotation(r->arm->tool);
    double tw[6], v[3], w[3], txw[3];
    sim_wrist_relative_twist(&r->w, tw);
    to_wrist(rb, tw, v);
    to_wrist(rb, tw + 3, w);
    cross3(r->center, w, txw);
    for (int c = 0; c < 3; c++) {
        out[c] = v[c] - txw[c];   /* v_t = v_p - t x w */
        out[3 + c] = w[c];
    }
}

static void start_segment(sim_wrist_run_t *r, double t)
{
    sim_wrist_reset(&r->w);
    const dReal *rb = dBodyGetRotation(r->arm->tool);
    double wt[6] = { 0 }, f[3], tau[3], txf[3], wp[6];
    wt[r->seg] = r->push[r->seg];
    cross3(r->center, wt, txf);
    for (int c = 0; c < 3; c++)
        tau[c] = wt[3 + c] + txf[c];   /* about {p}: tau_t + t x f */
    to_world(rb, wt, f);
    to_world(rb, tau, wp + 3);
    memcpy(wp, f, sizeof f);
    sim_wrist_set_push(&r->w, wp);
    r->seg_t0 = t;
    r->acc_n = 0;
    memset(r->acc, 0, sizeof r->acc);
}

static void identify_step(sim_wrist_run_t *r, double t)
{
    if (r->id_state == HC_WRIST_STATE_T_IDENTIFY_WAITING) {
        if (r->config_seq > 0 && t >= SIM_WRIST_RUN_SETTLE_S) {
            double at[36];
            if (realised(r, at) != 0)
                return;
            for (int k = 0; k < 6; k++) {
                const double a = at[k * 6 + k];
                r->push[k] = a > 1e-9 ? (k < 3 ? SIM_WRIST_RUN_V_LIN : SIM_WRIST_RUN_V_ANG) / a : 1.0;
            }
            r->id_state = HC_WRIST_STATE_T_IDENTIFY_RUNNING;
            r->seg = 0;
            start_segment(r, t);
        }
        return;
    }
    if (r->id_state != HC_WRIST_STATE_T_IDENTIFY_RUNNING)
        return;
    const double el = t - r->seg_t0;
    if (el > SIM_WRIST_RUN_SEG_S - SIM_WRIST_RUN_AVG_S + 1e-9) {
        double tw[6];
        task_twist(r, tw);
        for (int i = 0; i < 6; i++)
            r->acc[i] += tw[i];
        r->acc_n++;
    }
    if (el >= SIM_WRIST_RUN_SEG_S - 1e-9) {
        for (int i = 0; i < 6; i++)
            r->at_meas[i * 6 + r->seg] = r->acc_n > 0 ? r->acc[i] / r->acc_n / r->push[r->seg] : 0.0;
        if (++r->seg == 6) {
            const double zero[6] = { 0 };
            sim_wrist_set_push(&r->w, zero);
            sim_wrist_reset(&r->w);
            r->id_state = HC_WRIST_STATE_T_IDENTIFY_DONE;
        } else {
            start_segment(r, t);
        }
    }
}

static void publish(sim_wrist_run_t *r, int64_t utime)
{
    hc_wrist_state_t m;
    memset(&m, 0, sizeof m);
    m.utime = utime;
    m.seq = r->seq++;
    m.config_seq = r->config_seq;
    const dReal *rb = dBodyGetRotation(r->arm->tool);
    for (int i = 0; i < 6; i++) {
        m.leg_length[i] = r->w.len[i];
        m.leg_velocity[i] = r->w.rate[i];
        m.leg_force[i] = r->w.force[i];
        m.own[i] = r->w.net.own[i];
        for (int k = 0; k < 6; k++) {
            m.parallel[i][k] = r->w.net.parallel[i][k];
            m.cross[i][k] = r->w.net.cross[i][k];
            m.aj[i][k] = r->w.aj[i * 6 + k];
            m.at_measured[i][k] = r->at_meas[i * 6 + k];
        }
        m.push[i] = r->push[i];
    }
    sim_wrist_pose(&r->w, m.pose);
    double tw[6];
    sim_wrist_relative_twist(&r->w, tw);
    to_wrist(rb, tw, m.twist);
    to_wrist(rb, tw + 3, m.twist + 3);
    double at[36];
    if (realised(r, at) == 0)
        for (int i = 0; i < 6; i++)
            for (int k = 0; k < 6; k++)
                m.at_realised[i][k] = at[i * 6 + k];
    memcpy(m.center, r->center, sizeof m.center);
    m.end_stop_steps = (int64_t)r->w.stops;
    m.identify = r->id_state;
    hc_wrist_state_t_publish(r->lcm, CH_WRIST_STATE, &m);
    r->published++;
}

int sim_wrist_run_period(sim_wrist_run_t *r, double t, int64_t utime, int64_t n)
{
    const dReal *p = dBodyGetPosition(r->w.plat), *v = dBodyGetLinearVel(r->w.plat);
    const dReal *w = dBodyGetAngularVel(r->w.plat);
    for (int i = 0; i < 3; i++)
        if (!isfinite(p[i]) || !isfinite(v[i]) || !isfinite(w[i]))
            return -1;
    if (r->identify)
        identify_step(r, t);
    if (n % SIM_WRIST_RUN_PUB_EVERY == 0)
        publish(r, utime);
    return 0;
}

void sim_wrist_run_final(sim_wrist_run_t *r, int64_t utime)
{
    publish(r, utime);
}

void sim_wrist_run_reset(sim_wrist_run_t *r)
{
    const double zero[6] = { 0 };
    sim_wrist_set_push(&r->w, zero);
    sim_wrist_reset(&r->w);
    if (r->identify)
        r->id_state = HC_WRIST_STATE_T_IDENTIFY_WAITING;
}
