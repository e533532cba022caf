/*
 * loop_field.c - the field mode of the tick: harmonic velocity control
 * (Connolly & Grupen 1992, sections 3.4, 5-8) on the feedforward torque
 * controller of eq. (29) (Kazerooni et al. 1990).
 *
 * Every tick that has a valid state (not on wait ticks):
 *  1. The field relaxes for cfg.nav.tick_budget cell visits and at most
 *     cfg.nav.tick_cost M3 instructions of the cost model (anytime: learned
 *     cells propagate while the arm moves; hnav_relax_tick, harmonic_cost.h).
 *  2. The external joint torques tau^ (whole-arm force sensing: contacts on
 *     any link show here): with contact_sensing observer the residual of the
 *     momentum observer (arm_observer.h) on the measured angles, rates and
 *     motor torques, less a friction dead band (c_i + b_i |theta_dot_i|,
 *     loop.h LOOP_FRICTION_*); with ideal the sim's exact tau_ext.
 *     F = low-pass (T = tau_filter_us, exact ZOH) of tau^.
 *  3. Contact: begins when |F| > contact_on; ends when |F| has stayed below
 *     contact_off for release_us (the arm keeps following the equipotential
 *     a little past the point where the force went away). With reflex_on a
 *     contact begins already when the unfiltered |tau^| > contact_on, and the
 *     collision reflex (loop_reflex.c) takes the tick until the arm no longer
 *     moves into the obstacle. (The fast entry without the reflex was tried:
 *     the bouncing link entered and left CONTACT more often and unmodelled
 *     ended in NO_PATH: docs/contact_sensing.md.)
 *  4. v_psi = the streamline velocity of the field at the MEASURED
 *     configuration (hnav_velocity: -grad phi normalised, speed-limited,
 *     slowing near the goal). NO_PATH there -> mode NO_PATH (latched; the
 *     arm is held where it is). IN_OBSTACLE or OUTSIDE (the arm is in an
 *     obstacle cell: a learned one or a coarse map) -> the previous v_psi is
 *     kept (counted in field_lost_ticks).
 *  5. V0 = v_psi, or on contact v_phi of eq. 1 (acc_equipotential; singular
 *     cases resolved by its documented rule, counted). Stuck rule: if the
 *     arm, following the equipotential, moves less than stuck_dist (joint
 *     space, rad) in stuck_us, the equipotential is followed on the other
 *     side (acc_equipotential_side) until the contact ends (counted in
 *     side_flips): a link wrapped on an obstacle corner (the projection
 *     points into a concave corner, or f is along the streamline) never
 *     stalls. Look-ahead rule: v_phi never leads the arm into a blocked cell
 *     (lookahead_check below).
 *  6. V = V0 + A F (the accommodation law, acc_law); in contact with
 *     following_force F_d > 0, V = V0 + A F (1 - F_d/|F|) (acc_force_error):
 *     the reference retreats while |F| > F_d and presses along -F while
 *     |F| < F_d, an integral loop on the contact torque's norm (N m).
 *  7. The commanded velocity moves toward V by at most accel_max * P per tick;
 *     theta_d += v_cmd * P (integrated in Q32 rad, so slow speeds are not
 *     lost to the Q16 LSB); theta_dot_d = v_cmd, theta_ddot_d = its change
 *     per period.
 *  8. Leash: |theta_d - theta| is kept within leash per joint (the reference
 *     never runs away from an arm held by an obstacle; theta_dot_d and
 *     theta_ddot_d of a leashed joint are 0). The push on an obstacle is thus
 *     at most about Kp * leash per joint. theta_d is also kept LOOP_REF_MARGIN
 *     inside [theta_min, theta_max] (held the same way: velocity and
 *     acceleration 0), so the tracking error has room before the state range.
 *  9. Tracking check and eq. (29) as in the other modes; in contact plus the
 *     damping along the contact's normal, -s (m_n / T)(n . theta_dot) n with
 *     n = F/|F|, T = LOOP_FOLLOW_DAMPING_US and s = min(1, |F| / contact_on)
 *     (acc_normal_damping: faded out with the force, not switched off).
 * 10. Learning: contact that lasts learn_us while the arm stays in one cell
 *     marks the neighbouring cell on the -F side as an obstacle (hnav_learn),
 *     then the timer restarts. F is the mean of F over those ticks, not the
 *     last tick's: a bouncing contact's F swings between the impact and the
 *     filter's tail, whose direction is noise; a mean below contact_off (the
 *     arm did not press on average) learns nothing.
 * 11. Modes: CONTACT while in contact; AT_GOAL once the measured
 *     configuration's cell is a goal cell, every |theta_dot| <= goal_rate_tol
 *     and no contact (AT_GOAL then holds the reference still); TRACKING
 *     otherwise. NO_PATH: from the first tick if the start has no path (the
 *     arm never moves), or when learning closes the last passage; on entering
 *     it the reference is set to the measured configuration at rest (it no
 *     longer presses on the obstacle), and it stays there.
 */
#include "loop/loop_check.h"
#include "loop/loop_modes.h"

fix_err_t field_init(loop_t *l, const loop_config_t *cfg)
{
    fmt_t f;
    fmt_begin(&f, l->detail, sizeof l->detail);
    const acc_check_t ac = acc_check(&cfg->accommodation);
    if (ac != ACC_OK) {
        fmt_str(&f, "accommodation matrix refused: ");
        fmt_str(&f, acc_check_name(ac));
        return FIX_EDOMAIN;
    }
    if (cfg->contact_off < 0 || cfg->contact_on <= cfg->contact_off || cfg->release_us < 0 ||
        cfg->stuck_us <= 0 || cfg->stuck_dist <= 0 ||
        cfg->learn_us <= 0 || cfg->leash <= 0 || cfg->accel_max <= 0 ||
        acc_filter_init(&l->tau_filter, cfg->period_us, cfg->tau_filter_us) != FIX_OK ||
        (cfg->contact_sensing != LOOP_SENSING_OBSERVER && cfg->contact_sensing != LOOP_SENSING_IDEAL) ||
        arm_observer_init(&l->observer, cfg->observer_gain, cfg->period_us) != FIX_OK ||
        arm_observer_set_current_lag(&l->observer, cfg->current_lag_us, cfg->period_us) != FIX_OK) {
        fmt_str(&f, "a field-mode limit is out of range (contact thresholds, times, leash, "
                    "acceleration, torque filter, contact sensing, observer gain)");
        return FIX_EDOMAIN;
    }
    const hnav_err_t e = hnav_build(&l->nav, cfg->field, &cfg->nav, cfg->field_start, &l->sat);
    if (e != HNAV_OK) {
        fmt_str(&f, "harmonic field: ");
        fmt_str(&f, hnav_err_name(e));
        return FIX_EDOMAIN;
    }
    l->eq_side = 1;
    l->contact_cell = -1;
    l->phi = HQ30_ONE;
    l->ref.theta[0] = cfg->field_start[0];
    l->ref.theta[1] = cfg->field_start[1];
    arm_fk(&cfg->arm, l->ref.theta, l->x_cmd, &l->sat);
    l->x_path[0] = l->x_cmd[0];
    l->x_path[1] = l->x_cmd[1];
    l->detail[0] = '\0';
    return FIX_OK;
}

void field_start(loop_t *l)
{
    for (int i = 0; i < ARM_DOF; i++) {
        l->theta_ref_q32[i] = (int64_t)l->theta[i] * 65536;
        l->ref.theta[i] = l->theta[i];
        l->ref.theta_dot[i] = 0;
        l->ref.theta_ddot[i] = 0;
        l->v_cmd[i] = 0;
    }
}

/* Step 2: the external torques of this state. */
static void sense_external(loop_t *l, int64_t utime)
{
    const loop_config_t *c = &l->cfg;
    if (c->contact_sensing == LOOP_SENSING_OBSERVER) {
        if (l->observer.have && utime == l->observer_utime) {
            return;       /* the real-time clock's tick without a new state: the same estimate */
        }
        const q16_t *r = arm_observer_step(&l->observer, &l->arm_model, l->theta, l->theta_dot,
                                           l->tau_motor, utime - l->observer_utime, &l->sat);
        /* the friction dead band: |r_i| less c_i + b_i |theta_dot_i|, sign kept, 0 inside */
        static const q16_t fc[ARM_DOF] = { LOOP_FRICTION_C1, LOOP_FRICTION_C3 };
        static const q16_t fb[ARM_DOF] = { LOOP_FRICTION_B1, LOOP_FRICTION_B3 };
        for (int i = 0; i < ARM_DOF; i++) {
            const q16_t band = q16_sadd(fc[i], q16_smul(fb[i], q16_sabs(l->theta_dot[i], &l->sat),
                                                         &l->sat), &l->sat);
            const q16_t mag = q16_ssub(q16_sabs(r[i], &l->sat), band, &l->sat);
            l->tau_hat[i] = mag <= 0 ? 0 : (r[i] > 0 ? mag : q16_sneg(mag, &l->sat));
        }
    } else {
        l->tau_hat[0] = l->tau_ext[0];
        l->tau_hat[1] = l->tau_ext[1];
    }
    l->observer_utime = utime;
}

/* Step 10's dwell: restarts in cell (-1: none). */
static void learn_restart(loop_t *l, int32_t cell)
{
    l->contact_cell = cell;
    l->contact_us = 0;
    l->learn_f_sum[0] = l->learn_f_sum[1] = 0;
}

/* Steps 2-3: filtered external torques and the contact hysteresis. */
static void contact_update(loop_t *l)
{
    const loop_config_t *c = &l->cfg;
    acc_filter_step(&l->tau_filter, l->tau_hat, l->f_ext);
    const q16_t mag = acc_norm2(l->f_ext);
    /* a contact begins on |F|, or with the reflex on already on the unfiltered estimate (the
     * reflex cannot wait for F's 20 ms); it ends on |F| only */
    const int fast = c->reflex_on && acc_norm2(l->tau_hat) > c->contact_on;
    if (mag > c->contact_on || (!l->contact && fast)) {
        if (!l->contact) {
            if (c->reflex_on) {
                reflex_begin(l);
            }
            l->contact = 1;
            l->contacts = l->contacts == UINT32_MAX ? UINT32_MAX : l->contacts + 1;
            learn_restart(l, hnav_cell_of(&l->nav, l->theta));
            l->stuck_t_us = 0;
            l->stuck_anchor[0] = l->theta[0];
            l->stuck_anchor[1] = l->theta[1];
        }
        l->below_off_us = 0;
    } else if (l->contact && mag < c->contact_off) {
        l->below_off_us += c->period_us;
        if (l->below_off_us >= c->release_us) {
            l->contact = 0;
            l->contact_cell = -1;
            l->eq_forced = 0;
        }
    } else {
        l->below_off_us = 0;
    }
}

/* Step 5's stuck rule: progress along the equipotential, else the other side. */
static void stuck_update(loop_t *l)
{
    const q16_t d[2] = { q16_ssub(l->theta[0], l->stuck_anchor[0], &l->sat),
                         q16_ssub(l->theta[1], l->stuck_anchor[1], &l->sat) };
    if (acc_norm2(d) >= l->cfg.stuck_dist) {
        l->stuck_t_us = 0;
        l->stuck_anchor[0] = l->theta[0];
        l->stuck_anchor[1] = l->theta[1];
        return;
    }
    l->stuck_t_us += l->cfg.period_us;
    if (l->stuck_t_us >= l->cfg.stuck_us) {
        l->eq_side = -l->eq_side;
        l->eq_forced = 1;
        l->side_flips = l->side_flips == UINT32_MAX ? UINT32_MAX : l->side_flips + 1;
        l->stuck_t_us = 0;
    }
}

/* Step 5's look-ahead: the equipotential of the blend can run into an obstacle cell of
 * the map (the Neumann part meets boundaries at right angles), e.g. the virtual obstacle
 * at the elbow singularity, behind which no path exists. If theta + v_phi * LOOKAHEAD_US
 * is blocked, the other side is taken (forced, as the stuck rule); if that is blocked
 * too, v_phi = 0 (only A F acts). Counted in virtual_blocks. */
#define LOOKAHEAD_US 100000
static void lookahead_check(loop_t *l, const q16_t v_psi[2])
{
    for (int attempt = 0; attempt < 2; attempt++) {
        q16_t ahead[2];
        for (int i = 0; i < 2; i++) {
            ahead[i] = q16_sadd(l->theta[i], (q16_t)((int64_t)l->v_phi[i] * LOOKAHEAD_US / 1000000),
                                &l->sat);
        }
        if (!hnav_blocked(&l->nav, ahead)) {
            return;
        }
        l->virtual_blocks++;
        if (attempt == 0) {
            l->eq_side = -l->eq_side;
            l->eq_forced = 1;
            acc_equipotential_side(v_psi, l->cfg.nav.speed, l->eq_side, l->v_phi);
        }
    }
    l->v_phi[0] = l->v_phi[1] = 0;
}

/* Step 10. */
static void learn_update(loop_t *l)
{
    if (!l->contact || l->mode == LOOP_MODE_NO_PATH) {
        return;
    }
    const int32_t cell = hnav_cell_of(&l->nav, l->theta);
    if (cell != l->contact_cell) {
        learn_restart(l, cell);
        return;
    }
    l->contact_us += l->cfg.period_us;
    l->learn_f_sum[0] += l->f_ext[0];
    l->learn_f_sum[1] += l->f_ext[1];
    if (l->contact_us >= l->cfg.learn_us) {
        const int64_t ticks = l->contact_us / l->cfg.period_us;
        const q16_t mean[2] = { (q16_t)(l->learn_f_sum[0] / ticks),
                                (q16_t)(l->learn_f_sum[1] / ticks) };
        if (acc_norm2(mean) >= l->cfg.contact_off) {
            (void)hnav_learn(&l->nav, l->theta, mean, &l->sat);
        }
        learn_restart(l, cell);
    }
}

/* Steps 7-8: one joint's reference. */
static void integrate(loop_t *l, int i, q16_t v)
{
    const loop_config_t *c = &l->cfg;
    /* rate limit: |dv| <= accel_max P (Q16 rad/s) */
    const q16_t dv_max = (q16_t)(((int64_t)c->accel_max * c->period_us + 500000) / 1000000);
    q16_t dv = q16_ssub(v, l->v_cmd[i], &l->sat);
    dv = dv > dv_max ? dv_max : (dv < -dv_max ? -dv_max : dv);
    const q16_t vc = q16_sadd(l->v_cmd[i], dv, &l->sat);
    /* theta_d += v P, Q32 rad: v (Q16 rad/s) * P (us) * 2^16 / 1e6 */
    l->theta_ref_q32[i] += ((int64_t)vc * c->period_us * 65536) / 1000000;
    /* leash around the measured angle */
    const int64_t th = (int64_t)l->theta[i] * 65536, lim = (int64_t)c->leash * 65536;
    int leashed = 0;
    if (l->theta_ref_q32[i] > th + lim) {
        l->theta_ref_q32[i] = th + lim;
        leashed = 1;
    } else if (l->theta_ref_q32[i] < th - lim) {
        l->theta_ref_q32[i] = th - lim;
        leashed = 1;
    }
    /* and LOOP_REF_MARGIN inside the accepted state range: an arm measured at its edge would
     * otherwise drag the reference up to leash beyond it, and a reference at the edge itself
     * leaves the tracking error no room (an arm pushed along a box to the elbow's limit
     * overshot 2.9 rad and the state was refused: SAFE_STOP) */
    int64_t lo = ((int64_t)c->theta_min[i] + LOOP_REF_MARGIN) * 65536;
    int64_t hi = ((int64_t)c->theta_max[i] - LOOP_REF_MARGIN) * 65536;
    if (lo > hi) {
        lo = hi = ((int64_t)c->theta_min[i] + c->theta_max[i]) * 32768;
    }
    if (l->theta_ref_q32[i] > hi) {
        l->theta_ref_q32[i] = hi;
        leashed = 1;
    } else if (l->theta_ref_q32[i] < lo) {
        l->theta_ref_q32[i] = lo;
        leashed = 1;
    }
    l->ref.theta[i] = (q16_t)fix_rshift_round_s64(l->theta_ref_q32[i], 16);
    if (leashed) {
        l->ref.theta_dot[i] = 0;
        l->ref.theta_ddot[i] = 0;
        l->leash_ticks++;
    } else {
        l->ref.theta_dot[i] = vc;
        /* (dv / P): Q16 rad/s per us * 1e6 */
        l->ref.theta_ddot[i] = (q16_t)((int64_t)dv * 1000000 / c->period_us);
    }
    l->v_cmd[i] = vc;
}

void field_tick(loop_t *l, q16_t tau[ARM_DOF])
{
    const loop_config_t *c = &l->cfg;
    l->relax_work = hnav_relax_tick(&l->nav);
    sense_external(l, l->last_utime);
    contact_update(l);
    if (l->reflex && l->mode != LOOP_MODE_NO_PATH && reflex_tick(l, tau)) {
        arm_fk(&c->arm, l->ref.theta, l->x_cmd, &l->sat);
        l->x_path[0] = l->x_cmd[0];
        l->x_path[1] = l->x_cmd[1];
        learn_update(l);
        l->mode = LOOP_MODE_CONTACT;
        return;
    }

    q16_t v_psi[2];
    l->field_status = hnav_velocity(&l->nav, l->theta, &l->phi, v_psi, &l->sat);
    switch (l->field_status) {
    case HARMONIC_NO_PATH:
        if (l->mode != LOOP_MODE_NO_PATH) {
            field_start(l);   /* held where it is: a reference leashed into the obstacle that
                                 closed the passage would go on pressing on it */
        }
        l->mode = LOOP_MODE_NO_PATH;
        break;
    case HARMONIC_IN_OBSTACLE:
    case HARMONIC_OUTSIDE:
        v_psi[0] = l->v_psi[0];
        v_psi[1] = l->v_psi[1];
        l->field_lost_ticks++;
        break;
    default:
        break;
    }
    l->v_psi[0] = v_psi[0];
    l->v_psi[1] = v_psi[1];

    q16_t v0[2] = { v_psi[0], v_psi[1] };
    l->v_phi[0] = l->v_phi[1] = 0;
    if (l->contact && l->mode != LOOP_MODE_NO_PATH) {
        stuck_update(l);
        if (l->eq_forced) {
            acc_equipotential_side(v_psi, c->nav.speed, l->eq_side, l->v_phi);
        } else if (acc_equipotential(v_psi, l->f_ext, c->nav.speed, &l->eq_side, l->v_phi, &l->sat)) {
            l->singular_ticks++;
        }
        lookahead_check(l, v_psi);
        v0[0] = l->v_phi[0];
        v0[1] = l->v_phi[1];
        l->equipotential_ticks++;
    }
    q16_t v[2], f_acc[2] = { l->f_ext[0], l->f_ext[1] };
    if (l->contact && l->mode != LOOP_MODE_NO_PATH) {
        acc_force_error(l->f_ext, c->following_force, f_acc);   /* F_d = 0: f_acc = F */
    }
    acc_law(&c->accommodation, v0, f_acc, v, &l->sat);
    if (l->mode == LOOP_MODE_NO_PATH || l->mode == LOOP_MODE_AT_GOAL) {
        v[0] = v[1] = 0;              /* hold: the reference decelerates and stays */
    }
    integrate(l, 0, v[0]);
    integrate(l, 1, v[1]);
    l->traj_t_us += c->period_us;
    arm_fk(&c->arm, l->ref.theta, l->x_cmd, &l->sat);
    l->x_path[0] = l->x_cmd[0];
    l->x_path[1] = l->x_cmd[1];

    int near;
    if (!check_tracking(l, &near)) {
        return;
    }
    arm_torque_eq29_m(&l->arm_model, &c->gains, &l->ref, l->theta, l->theta_dot, tau, &l->torque_clamps,
                    &l->sat);
    if (l->contact && l->mode != LOOP_MODE_NO_PATH && l->mode != LOOP_MODE_AT_GOAL) {
        q16_t m[4], cor[ARM_DOF], damp[2];   /* M from the model's precomputed terms (C unused) */
        arm_inertia_coriolis(&l->arm_model, l->theta, l->theta_dot, m, cor, &l->sat);
        acc_normal_damping(l->f_ext, c->contact_on, m, l->theta_dot, LOOP_FOLLOW_DAMPING_US, damp, &l->sat);
        tau[0] = q16_sadd(tau[0], damp[0], &l->sat);   /* clamped to tau_max in loop_step */
        tau[1] = q16_sadd(tau[1], damp[1], &l->sat);
    }
    learn_update(l);

    if (l->mode == LOOP_MODE_NO_PATH || l->mode == LOOP_MODE_AT_GOAL) {
        return;
    }
    const int slow = q16_sabs(l->theta_dot[0], &l->sat) <= c->goal_rate_tol &&
                     q16_sabs(l->theta_dot[1], &l->sat) <= c->goal_rate_tol;
    if (l->field_status == HARMONIC_AT_GOAL && slow && !l->contact) {
        l->mode = LOOP_MODE_AT_GOAL;
    } else {
        l->mode = l->contact ? LOOP_MODE_CONTACT : LOOP_MODE_TRACKING;
    }
}
