/*
 * harmonic_cspace.c - workspace boxes and segments -> c-space obstacles,
 * joint limits, the singularity band, goal regions (see harmonic_cspace.h).
 *
 * Scaling and overflow: coordinates are q16 metres with |v| <= 8 m = 2^19;
 * differences <= 2^20, products (dot, cross, squared length) <= 2^41 in int64;
 * the projection d * num / den multiplies <= 2^20 by <= 2^41: 2^61 < 2^63.
 */
#include "harmonic/harmonic_cspace.h"

void hcs_config_default(hcs_config_t *cfg)
{
    arm_params_t p;
    arm_params_default(&p);
    cfg->l1 = p.l1;
    cfg->l2 = p.l2;
    cfg->link_radius[0] = Q16_RATIO(3, 100);
    cfg->link_radius[1] = Q16_RATIO(3, 100);
    for (int a = 0; a < 2; a++) {
        cfg->lo[a] = -Q16_PI;
        cfg->hi[a] = Q16_PI;
        cfg->limit_lo[a] = -Q16_PI;
        cfg->limit_hi[a] = Q16_PI;
    }
    cfg->wrap = HARMONIC_WRAP_X | HARMONIC_WRAP_Y;
    cfg->det_min = 0;
    cfg->n_boxes = 0;
    cfg->n_segs = 0;
}

/* theta of cell index i on axis a with n cells: lo + (2 i + 1)(hi - lo) / (2 n), rounded. */
static q16_t axis_theta(const hcs_config_t *cfg, int a, int32_t n, int32_t i)
{
    int64_t span = (int64_t)cfg->hi[a] - cfg->lo[a];
    int64_t num = (int64_t)(2 * i + 1) * span;
    int64_t den = 2 * (int64_t)n;
    int64_t q = num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
    return (q16_t)(cfg->lo[a] + q);
}

void hcs_cell_theta(const hcs_config_t *cfg, int32_t rows, int32_t cols, int32_t r, int32_t c, q16_t theta[2])
{
    theta[0] = axis_theta(cfg, 0, cols, c);
    theta[1] = axis_theta(cfg, 1, rows, r);
}

fix_err_t hcs_theta_to_cell(const hcs_config_t *cfg, int32_t rows, int32_t cols, const q16_t theta[2],
                            q16_t *y, q16_t *x)
{
    int64_t out[2];
    const int32_t n[2] = { cols, rows };
    const uint8_t wf[2] = { HARMONIC_WRAP_X, HARMONIC_WRAP_Y };
    for (int a = 0; a < 2; a++) {
        int64_t span = (int64_t)cfg->hi[a] - cfg->lo[a];
        int64_t d = (int64_t)theta[a] - cfg->lo[a];
        if ((cfg->wrap & wf[a]) != 0u) {
            d %= span;
            if (d < 0) {
                d += span;
            }
        } else if (d < 0 || d > span) {
            return FIX_EDOMAIN;
        }
        /* coordinate = d * n / span - 1/2, q16 */
        int64_t v = (d * n[a] * 65536 + span / 2) / span - Q16_HALF;
        out[a] = v;
    }
    *x = (q16_t)out[0];
    *y = (q16_t)out[1];
    return FIX_OK;
}

static int64_t dot(int64_t ax, int64_t ay, int64_t bx, int64_t by) { return ax * bx + ay * by; }
static int64_t cross(int64_t ax, int64_t ay, int64_t bx, int64_t by) { return ax * by - ay * bx; }
static int sgn(int64_t v) { return (v > 0) - (v < 0); }

int64_t hcs_dist2_point_segment(q16_t px, q16_t py, q16_t ax, q16_t ay, q16_t bx, q16_t by)
{
    int64_t dx = (int64_t)bx - ax, dy = (int64_t)by - ay;
    int64_t wx = (int64_t)px - ax, wy = (int64_t)py - ay;
    int64_t num = dot(wx, wy, dx, dy), den = dot(dx, dy, dx, dy);
    if (num <= 0 || den == 0) {
        return dot(wx, wy, wx, wy);
    }
    if (num >= den) {
        int64_t ux = (int64_t)px - bx, uy = (int64_t)py - by;
        return dot(ux, uy, ux, uy);
    }
    /* closest point a + d * num / den (rounded), then the squared distance (one loop over
     * the two axes: one copy of the 64-bit rounding division) */
    const int64_t dv[2] = { dx, dy }, wv[2] = { wx, wy };
    int64_t e[2];
    for (int k = 0; k < 2; k++) {
        e[k] = wv[k] - (dv[k] * num + (dv[k] >= 0 ? den / 2 : -den / 2)) / den;
    }
    return dot(e[0], e[1], e[0], e[1]);
}

/* p inside the bounding box of the segment a-b (q16 coordinates: compared in 32 bits). */
static int on_bbox(q16_t px, q16_t py, q16_t ax, q16_t ay, q16_t bx, q16_t by)
{
    return px >= (ax < bx ? ax : bx) && px <= (ax > bx ? ax : bx) && py >= (ay < by ? ay : by) &&
           py <= (ay > by ? ay : by);
}

/* The four orientation tests (a b c, a b d, c d a, c d b) as one loop over the points
 * p = (a, b, c, d): one copy of the 64-bit cross product instead of four (flash; the same
 * tests and results). */
static int segments_intersect(q16_t ax, q16_t ay, q16_t bx, q16_t by, q16_t cx, q16_t cy, q16_t dx, q16_t dy)
{
    const q16_t px[4] = { ax, bx, cx, dx }, py[4] = { ay, by, cy, dy };
    int o[4];
    for (int k = 0; k < 4; k++) {
        const int s = k < 2 ? 0 : 2, t = (k < 2 ? 2 : 0) + (k & 1);   /* segment s..s+1, point t */
        o[k] = sgn(cross((int64_t)px[s + 1] - px[s], (int64_t)py[s + 1] - py[s], (int64_t)px[t] - px[s],
                         (int64_t)py[t] - py[s]));
    }
    if (o[0] * o[1] < 0 && o[2] * o[3] < 0) {
        return 1;
    }
    for (int k = 0; k < 4; k++) {
        const int s = k < 2 ? 0 : 2, t = (k < 2 ? 2 : 0) + (k & 1);
        if (o[k] == 0 && on_bbox(px[t], py[t], px[s], py[s], px[s + 1], py[s + 1])) {
            return 1;
        }
    }
    return 0;
}

static int64_t min64(int64_t a, int64_t b) { return a < b ? a : b; }

int64_t hcs_dist2_segment_segment(q16_t ax, q16_t ay, q16_t bx, q16_t by, q16_t cx, q16_t cy, q16_t dx, q16_t dy)
{
    if (segments_intersect(ax, ay, bx, by, cx, cy, dx, dy)) {
        return 0;
    }
    int64_t d = hcs_dist2_point_segment(ax, ay, cx, cy, dx, dy);
    d = min64(d, hcs_dist2_point_segment(bx, by, cx, cy, dx, dy));
    d = min64(d, hcs_dist2_point_segment(cx, cy, ax, ay, bx, by));
    return min64(d, hcs_dist2_point_segment(dx, dy, ax, ay, bx, by));
}

static int64_t dist2_point_box(q16_t px, q16_t py, const hcs_box_t *b)
{
    int64_t ex = 0, ey = 0;
    if (px < b->x_min) {
        ex = (int64_t)b->x_min - px;
    } else if (px > b->x_max) {
        ex = (int64_t)px - b->x_max;
    }
    if (py < b->y_min) {
        ey = (int64_t)b->y_min - py;
    } else if (py > b->y_max) {
        ey = (int64_t)py - b->y_max;
    }
    return ex * ex + ey * ey;
}

int64_t hcs_dist2_segment_box(q16_t ax, q16_t ay, q16_t bx, q16_t by, const hcs_box_t *b)
{
    const int64_t da = dist2_point_box(ax, ay, b), db = dist2_point_box(bx, by, b);
    if (da == 0 || db == 0) {
        return 0;
    }
    const q16_t cx[4] = { b->x_min, b->x_max, b->x_max, b->x_min };
    const q16_t cy[4] = { b->y_min, b->y_min, b->y_max, b->y_max };
    for (int e = 0; e < 4; e++) {
        if (segments_intersect(ax, ay, bx, by, cx[e], cy[e], cx[(e + 1) & 3], cy[(e + 1) & 3])) {
            return 0;
        }
    }
    /* disjoint convex sets: the minimum is at a vertex of one and the other set */
    int64_t d = min64(da, db);
    for (int e = 0; e < 4; e++) {
        d = min64(d, hcs_dist2_point_segment(cx[e], cy[e], ax, ay, bx, by));
    }
    return d;
}

static int64_t sq(q16_t r) { return (int64_t)r * r; }

int hcs_config_blocked(const hcs_config_t *cfg, const q16_t theta[2], fix_sat_t *sat)
{
    const uint8_t wf[2] = { HARMONIC_WRAP_X, HARMONIC_WRAP_Y };
    for (int a = 0; a < 2; a++) {
        if ((cfg->wrap & wf[a]) == 0u && (theta[a] < cfg->limit_lo[a] || theta[a] > cfg->limit_hi[a])) {
            return 1;
        }
    }
    q16_t s1, c1, s13, c13, s3, c3;
    q16_sincos(theta[0], &s1, &c1);
    q16_sincos(q16_sadd(theta[0], theta[1], sat), &s13, &c13);
    if (cfg->det_min > 0) {
        q16_sincos(theta[1], &s3, &c3);
        q16_t det = q16_smul(q16_smul(cfg->l1, cfg->l2, sat), s3, sat);
        if (q16_sabs(det, sat) < cfg->det_min) {
            return 1;
        }
    }
    q16_t ex = q16_smul(cfg->l1, c1, sat), ey = q16_smul(cfg->l1, s1, sat);
    q16_t px = q16_sadd(ex, q16_smul(cfg->l2, c13, sat), sat);
    q16_t py = q16_sadd(ey, q16_smul(cfg->l2, s13, sat), sat);
    const q16_t lx[2][2] = { { 0, ex }, { ex, px } }, ly[2][2] = { { 0, ey }, { ey, py } };
    for (int k = 0; k < 2; k++) {
        for (int32_t b = 0; b < cfg->n_boxes; b++) {
            if (hcs_dist2_segment_box(lx[k][0], ly[k][0], lx[k][1], ly[k][1], &cfg->boxes[b]) <=
                sq(cfg->link_radius[k])) {
                return 1;
            }
        }
        for (int32_t s = 0; s < cfg->n_segs; s++) {
            const hcs_segment_t *g = &cfg->segs[s];
            int64_t rr = (int64_t)cfg->link_radius[k] + g->radius;
            if (hcs_dist2_segment_segment(lx[k][0], ly[k][0], lx[k][1], ly[k][1], g->ax, g->ay, g->bx, g->by) <=
                rr * rr) {
                return 1;
            }
        }
    }
    return 0;
}

static int cfg_valid(const harmonic_t *h, const hcs_config_t *cfg)
{
    const uint8_t wf[2] = { HARMONIC_WRAP_X, HARMONIC_WRAP_Y };
    if (cfg->wrap != h->wrap || cfg->n_boxes < 0 || cfg->n_boxes > HCS_MAX_BOXES || cfg->n_segs < 0 ||
        cfg->n_segs > HCS_MAX_SEGMENTS) {
        return 0;
    }
    for (int a = 0; a < 2; a++) {
        int64_t span = (int64_t)cfg->hi[a] - cfg->lo[a];
        if (span <= 0) {
            return 0;
        }
        if ((cfg->wrap & wf[a]) != 0u && (span < Q16_TWO_PI - 4 || span > Q16_TWO_PI + 4)) {
            return 0;
        }
    }
    return 1;
}

int32_t hcs_build(harmonic_t *h, const hcs_config_t *cfg, fix_sat_t *sat)
{
    if (!cfg_valid(h, cfg)) {
        return -1;
    }
    int32_t n = 0;
    for (int32_t r = 0; r < h->rows; r++) {
        for (int32_t c = 0; c < h->cols; c++) {
            q16_t th[2];
            hcs_cell_theta(cfg, h->rows, h->cols, r, c, th);
            if (hcs_config_blocked(cfg, th, sat)) {
                harmonic_set_cell(h, r, c, HARMONIC_OBSTACLE);
            }
            n += harmonic_get_cell(h, r, c) == HARMONIC_OBSTACLE ? 1 : 0;
        }
    }
    return n;
}

int32_t hcs_goal_joint(harmonic_t *h, const hcs_config_t *cfg, const q16_t lo[2], const q16_t hi[2])
{
    int32_t n = 0;
    for (int32_t r = 0; r < h->rows; r++) {
        for (int32_t c = 0; c < h->cols; c++) {
            q16_t th[2];
            hcs_cell_theta(cfg, h->rows, h->cols, r, c, th);
            if (th[0] >= lo[0] && th[0] <= hi[0] && th[1] >= lo[1] && th[1] <= hi[1] &&
                harmonic_get_cell(h, r, c) == HARMONIC_FREE) {
                harmonic_set_cell(h, r, c, HARMONIC_GOAL);
                n++;
            }
        }
    }
    return n;
}

int32_t hcs_goal_workspace(harmonic_t *h, const hcs_config_t *cfg, q16_t x, q16_t y, q16_t radius, fix_sat_t *sat)
{
    int32_t n = 0;
    for (int32_t r = 0; r < h->rows; r++) {
        for (int32_t c = 0; c < h->cols; c++) {
            q16_t th[2], s1, c1, s13, c13;
            hcs_cell_theta(cfg, h->rows, h->cols, r, c, th);
            q16_sincos(th[0], &s1, &c1);
            q16_sincos(q16_sadd(th[0], th[1], sat), &s13, &c13);
            q16_t px = q16_smac2(cfg->l1, c1, cfg->l2, c13, sat);
            q16_t py = q16_smac2(cfg->l1, s1, cfg->l2, s13, sat);
            int64_t dx = (int64_t)px - x, dy = (int64_t)py - y;
            if (dx * dx + dy * dy <= sq(radius) && harmonic_get_cell(h, r, c) == HARMONIC_FREE) {
                harmonic_set_cell(h, r, c, HARMONIC_GOAL);
                n++;
            }
        }
    }
    return n;
}
