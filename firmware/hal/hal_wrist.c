/*
 * hal_wrist.c - the passive wrist's WRIST_CONFIG. Contract: hal_wrist.h.
 */
#include "hal/hal_wrist.h"

#include <stdio.h>
#include <string.h>

#include "hal/hal_lcm.h"

int hal_wrist_setup(hal_wrist_t *w, const hal_args_t *a)
{
    memset(w, 0, sizeof *w);
    if (!a->have_wrist) {
        return 0;
    }
    q16_t at[36] = { 0 }, t[3], jleg[36], joff[36];
    for (int i = 0; i < 6; i++) {
        if (hal_q16_from_double(a->wrist_task[i], &at[i * 6 + i]) != FIX_OK) {
            fprintf(stderr, "firmware: --wrist-task: %g is outside the q16 range\n", a->wrist_task[i]);
            return 2;
        }
    }
    for (int i = 0; i < 3; i++) {
        (void)hal_q16_from_double(a->wrist_center[i], &t[i]);   /* [-1, 1]: in range */
    }
    wrist_stewart_geom_t g;
    wrist_stewart_nominal(&g);
    fix_sat_t sat = { 0 };
    (void)wrist_jac_stewart_geom(&g, jleg, &sat);
    (void)wrist_jac_task_offset(6, t, joff, &sat);
    const wrist_reason_t r = wrist_design(jleg, joff, at, 6, &w->design, &sat);
    if (r != WRIST_OK) {
        const wrist_refusal_t *y = &w->design.why;
        if (r == WRIST_NOT_DOMINANT) {
            fprintf(stderr, "firmware: wrist: REFUSED: A_j = J A_t J^T is not dominant: row %d misses by "
                    "%.6g m/(N s) (%d of 6 rows fail); not synthesizable, no WRIST_CONFIG published\n",
                    y->row + 1, hal_q16_to_double(y->deficit), y->rows_failing);
        } else {
            fprintf(stderr, "firmware: wrist: REFUSED: synthesis failed (reason %d); no WRIST_CONFIG "
                    "published\n", (int)r);
        }
        return 1;
    }
    hc_wrist_config_t *m = &w->msg;
    m->seq = 1;
    m->n = 6;
    for (int i = 0; i < 6; i++) {
        m->own[i] = hal_q16_to_double(w->design.dampers.own[i]);
        for (int k = 0; k < 6; k++) {
            m->parallel[i][k] = hal_q16_to_double(w->design.dampers.parallel[i][k]);
            m->cross[i][k] = hal_q16_to_double(w->design.dampers.cross[i][k]);
            m->aj[i][k] = hal_q16_to_double(w->design.aj[i * 6 + k]);
            m->at[i][k] = hal_q16_to_double(at[i * 6 + k]);
        }
    }
    for (int i = 0; i < 3; i++) {
        m->center[i] = hal_q16_to_double(t[i]);
    }
    w->active = 1;
    double min_margin = 1e300;
    for (int i = 0; i < 6; i++) {
        const double v = hal_q16_to_double(w->design.margins[i]);
        min_margin = v < min_margin ? v : min_margin;
    }
    fprintf(stderr, "firmware: wrist: A_t diag %g,%g,%g,%g,%g,%g at (%g, %g, %g) m -> A_j dominant "
            "(smallest margin %.4g m/(N s)); own dampers %.4g %.4g %.4g %.4g %.4g %.4g m/(N s); "
            "WRIST_CONFIG seq 1\n", a->wrist_task[0], a->wrist_task[1], a->wrist_task[2], a->wrist_task[3],
            a->wrist_task[4], a->wrist_task[5], m->center[0], m->center[1], m->center[2], min_margin,
            m->own[0], m->own[1], m->own[2], m->own[3], m->own[4], m->own[5]);
    return 0;
}

void hal_wrist_set_key(hal_wrist_t *w, const hal_sign_key_t *k)
{
    hal_sign_tx_init(&w->tx, k);
}

static void publish(hal_wrist_t *w, lcm_t *lcm, int64_t utime)
{
    static uint8_t buf[4096];
    if (!w->active || w->tx.key == NULL) {
        return;
    }
    w->msg.utime = utime;
    const int n = hc_wrist_config_t_encode(buf, 0, (int)sizeof buf, &w->msg);
    if (n > 0 && hal_sign_seal(&w->tx, HAL_CH_WRIST_CONFIG, buf, (size_t)n) == 0 &&
        lcm_publish(lcm, HAL_CH_WRIST_CONFIG, buf, (unsigned)n) == 0) {
        w->published++;
    }
}

void hal_wrist_publish_first(hal_wrist_t *w, lcm_t *lcm, int64_t utime)
{
    if (w->published == 0) {
        publish(w, lcm, utime);
    }
}

void hal_wrist_publish_repeat(hal_wrist_t *w, lcm_t *lcm, int64_t utime)
{
    if (w->published > 0) {
        publish(w, lcm, utime);
    }
}
