/*
 * sim_run_report.c - what the simulator prints about a run (sim_run_internal.h): the plant
 * description of the start banner and the final report.
 */
#include "sim_run_internal.h"

#include <stdio.h>
#include <string.h>

/* "x0,y0,x1,y1; ..." of n boxes, appended at buf + *used. */
static void append_boxes(const sim_box_t *b, int n, char *buf, size_t len, size_t *used)
{
    for (int i = 0; i < n && *used < len; i++) {
        const int k = snprintf(buf + *used, len - *used, "%s%g,%g,%g,%g", i ? "; " : "", b[i].x0,
                               b[i].y0, b[i].x1, b[i].y1);
        if (k < 0)
            return;
        *used += (size_t)k;
    }
}

/* The obstacles line of the banner: every box of both kinds, the contact, the tau_ext noise. */
static void describe_obstacles(const sim_args_t *a, char *buf, size_t n)
{
    const sim_obstacles_config_t *c = &a->obstacles;
    size_t used = 0;
    int k;
    if (sim_obstacles_count(c) == 0) {
        k = snprintf(buf, n, "no obstacles");
    } else {
        double erp = 0.0, cfm = 0.0;
        sim_contact_erp_cfm(c->stiffness, c->damping, 1.0 / a->physics_hz, &erp, &cfm);
        k = snprintf(buf, n, "obstacles: %d known [", c->n_known);
        if (k < 0 || (size_t)k >= n)
            return;
        used = (size_t)k;
        append_boxes(c->known, c->n_known, buf, n, &used);
        if (used < n)
            used += (size_t)snprintf(buf + used, n - used, "], %d hidden [", c->n_hidden);
        append_boxes(c->hidden, c->n_hidden, buf, n, &used);
        if (used < n)
            snprintf(buf + used, n - used,
                     "], link radius %g,%g m, stiffness %g N/m, damping %g N s/m (ERP %.4g, CFM "
                     "%.4g m/(N s)), friction %g, max penetration %g m",
                     c->link_radius[0], c->link_radius[1], c->stiffness, c->damping, erp, cfm,
                     c->friction, c->max_penetration);
        k = (int)strlen(buf);
    }
    if (k >= 0 && (size_t)k < n)
        snprintf(buf + k, n - (size_t)k, "; tau_ext noise %g N m", a->tau_ext_noise);
}

/* The resolved plant, every value, for the banner (so every sim.log records it). */
void run_describe_plant(const sim_args_t *a, const sim_arm_params_t *pp, char *buf, size_t n)
{
    const sim_plant_t *p = &a->plant;
    char wall[300];
    if (a->wall_enabled) {
        double erp = 0.0, cfm = 0.0;
        sim_contact_erp_cfm(a->wall.stiffness, a->wall.damping, 1.0 / a->physics_hz, &erp, &cfm);
        snprintf(wall, sizeof(wall),
                 "wall at end-point x %g m (plane x %g m, tool radius %g m), stiffness %g N/m, "
                 "damping %g N s/m (ERP %.4g, CFM %.4g m/(N s)), friction %g, max penetration "
                 "%g m",
                 a->wall.x, a->wall.x + SIM_TOOL_RADIUS, SIM_TOOL_RADIUS, a->wall.stiffness,
                 a->wall.damping, erp, cfm, a->wall.friction, a->wall.max_penetration);
    } else {
        snprintf(wall, sizeof(wall), "no wall");
    }
    char obst[1400];
    describe_obstacles(a, obst, sizeof(obst));
    snprintf(buf, n,
             "plant %s: scale m1,m2,lc1,lc2,i1,i2 %g,%g,%g,%g,%g,%g (m1 %.6g kg, m2 %.6g kg, "
             "lc1 %.6g m, lc2 %.6g m, i1 %.6g kg m^2, i2 %.6g kg m^2, l1 %g m, l2 %g m), tool "
             "mass +%g kg, joint damping %g,%g N m s/rad, coulomb friction %g,%g N m, encoder "
             "%d bit%s, velocity lag %g ms, current lag %g ms, wrench bias %g,%g N, wrench noise "
             "%g N, torque noise %g N m; command delay %d period%s; drive watchdog %d period%s%s, "
             "dynamic brake %g,%g N m s/rad; %s; %s",
             sim_plant_preset_name(a->plant_preset), p->scale[0], p->scale[1], p->scale[2],
             p->scale[3], p->scale[4], p->scale[5], pp->m1, pp->m2, pp->lc1, pp->lc2, pp->i1,
             pp->i2, pp->l1, pp->l2, p->tool_mass, p->joint_damping[0], p->joint_damping[1],
             p->coulomb[0], p->coulomb[1], (int)p->encoder_bits,
             p->encoder_bits ? "s" : "s (exact angles)", p->velocity_lag_ms, p->current_lag_ms,
             p->wrench_bias[0], p->wrench_bias[1], p->wrench_noise, a->torque_noise,
             (int)a->command_delay, a->command_delay == 1 ? "" : "s", (int)a->drive_timeout_periods,
             a->drive_timeout_periods == 1 ? "" : "s", a->drive_timeout_periods == 0 ? " (off)" : "",
             a->drive_brake[0], a->drive_brake[1], wall, obst);
}


void run_report_final(const run_t *r)
{
    static const char *const k_names[] = {"RUNNING", "DONE", "BLOWUP", "ERROR"};
    const double wall = now_s() - r->wall_start;
    const sim_wall_t *w = sim_arm_wall(&r->arm);
    char contact[1000] = "";
    int used = 0;
    if (w)
        used = snprintf(contact, sizeof(contact),
                        ", wall: max penetration %.4g m, %llu contact steps, last normal force "
                        "%.4g N",
                        w->max_depth, (unsigned long long)w->contact_steps, w->normal_force);
    const sim_obstacles_t *ob = sim_arm_obstacles(&r->arm);
    if (ob && used >= 0 && (size_t)used < sizeof(contact)) {
        const int k = snprintf(contact + used, sizeof(contact) - (size_t)used,
                               ", obstacles: min clearance %.4g m, %d contact%s (%llu steps), "
                               "max force %.4g N, last force %.4g N, links touched %d,%d, hidden "
                               "touched %d%s",
                               ob->min_clearance, (int)ob->contacts, ob->contacts == 1 ? "" : "s",
                               (unsigned long long)ob->contact_steps, ob->max_force, ob->force,
                               ob->link_touched[0], ob->link_touched[1], ob->hidden_touched,
                               ob->dropped_contacts ? " (contacts dropped: too many)" : "");
        used = k < 0 ? -1 : used + k;
    }
    if (r->cmdq.dropped > 0 && used >= 0 && (size_t)used < sizeof(contact)) {
        const int k = snprintf(contact + used, sizeof(contact) - (size_t)used,
                               ", %llu commands dropped from a full delay queue",
                               (unsigned long long)r->cmdq.dropped);
        used = k < 0 ? -1 : used + k;
    }
    if (r->drive.episodes > 0 && used >= 0 && (size_t)used < sizeof(contact)) {
        static const char *const causes[] = {"none", "watchdog", "request"};
        snprintf(contact + used, sizeof(contact) - (size_t)used,
                 ", drive: %d braking episode%s, latest by %s at t=%.4f s from %.4g,%.4g rad/s, "
                 "%s%.4f s, stopping angle %.4g,%.4g rad",
                 (int)r->drive.episodes, r->drive.episodes == 1 ? "" : "s",
                 causes[r->drive.cause % 3], r->drive.brake_t, r->drive.rate0[0], r->drive.rate0[1],
                 r->drive.rest_t >= 0.0      ? "at rest at t="
                 : r->drive.release_t >= 0.0 ? "released by fresh commands before rest at t="
                                            : "not at rest yet, t=",
                 r->drive.rest_t >= 0.0      ? r->drive.rest_t
                 : r->drive.release_t >= 0.0 ? r->drive.release_t
                                            : sim_time(r),
                 r->drive.stop_angle[0],
                 r->drive.stop_angle[1]);
    }
    printf("sim: %s (%s): t %.3f s, %llu physics steps, real-time factor %.3g, states %lld, "
           "commands %lld ok / %lld rejected (%lld malformed), %lld timeouts, %lld overruns%s\n",
           k_names[r->status & 3], r->detail, sim_time(r), (unsigned long long)r->arm.steps,
           wall > 0.0 ? sim_time(r) / wall : 0.0, (long long)r->n_state,
           (long long)r->commands_received, (long long)r->commands_rejected,
           (long long)r->commands_malformed,
           (long long)r->command_timeouts, (long long)r->overruns, contact);
    {   /* --- signed messages --- */
        const hal_sign_rx_t *x[2] = {&r->rx_control, r->has_wrist ? &r->wrist.rx : NULL};
        for (int i = 0; i < 2; i++)
            if (x[i] != NULL)
                printf("sim: signed %s: %lld accepted, %lld rejected: unsigned %lld, key_id %lld, "
                       "mac %lld, replay %lld, stale %lld\n", x[i]->channel,
                       (long long)x[i]->accepted, (long long)hal_sign_rejected_total(x[i]),
                       (long long)x[i]->rejected[HAL_SIGN_UNSIGNED],
                       (long long)x[i]->rejected[HAL_SIGN_KEY_ID],
                       (long long)x[i]->rejected[HAL_SIGN_MAC],
                       (long long)x[i]->rejected[HAL_SIGN_REPLAY],
                       (long long)x[i]->rejected[HAL_SIGN_STALE]);
    }
    fflush(stdout);
}
