/*
 * harmonic_cspace.h - workspace -> configuration-space mapping for the planar
 * 2R arm of arm/arm.h (joints theta1, theta3; joint 2 locked), onto a
 * harmonic_t grid: columns sample theta1 (x), rows sample theta3 (y).
 *
 * Cell (r, c) stands for the configuration at its centre,
 *   theta1 = lo1 + (c + 1/2) (hi1 - lo1) / cols,  theta3 = lo3 + (r + 1/2) (hi3 - lo3) / rows
 * (rad, computed in int64 with one rounding, so there is no drift across the
 * grid). The cell is an OBSTACLE if, at that configuration,
 *   - a joint is outside its limits [limit_lo, limit_hi] (bounded axes only),
 *   - |det J| = l1 l2 |sin theta3| < det_min (the paper's "virtual obstacle"
 *     band around the singularities theta3 = 0, pi; det_min = 0: off),
 *   - link 1 (base (0,0) to the elbow) or link 2 (elbow to the end point),
 *     each a segment thickened by its radius, touches a workspace box or a
 *     thickened workspace segment.
 * The test is at the cell centre only (the paper's discretisation); add half
 * a cell's swept distance to the link radii (margin) to be conservative.
 *
 * Geometry in q16 metres: squared distances are compared in int64 Q32
 * (|coordinates| <= 8 m keeps every product below 2^40), no square roots.
 * An axis given as periodic must span exactly 2 pi (checked with a tolerance
 * of 4 LSB).
 */
#ifndef HC_HARMONIC_CSPACE_H
#define HC_HARMONIC_CSPACE_H

#include "arm/arm.h"
#include "harmonic/harmonic.h"

typedef struct {
    q16_t x_min, y_min, x_max, y_max;   /* m: axis-aligned workspace box */
} hcs_box_t;

typedef struct {
    q16_t ax, ay, bx, by;               /* m: end points */
    q16_t radius;                       /* m: half thickness (0 = a line) */
} hcs_segment_t;

#define HCS_MAX_BOXES 16
#define HCS_MAX_SEGMENTS 16

typedef struct {
    q16_t l1, l2;                       /* m: link lengths (arm_params_t.l1, l2) */
    q16_t link_radius[2];               /* m: half thickness of link 1 and link 2 (+ margin) */
    q16_t lo[2], hi[2];                 /* rad: grid range of theta1 (cols) and theta3 (rows), lo < hi */
    uint8_t wrap;                       /* HARMONIC_WRAP_X (theta1) | HARMONIC_WRAP_Y (theta3); span 2 pi */
    q16_t limit_lo[2], limit_hi[2];     /* rad: joint limits, cells outside are obstacles (bounded axes) */
    q16_t det_min;                      /* m^2: |det J| below this is an obstacle; 0 = no band */
    hcs_box_t boxes[HCS_MAX_BOXES];
    int32_t n_boxes;
    hcs_segment_t segs[HCS_MAX_SEGMENTS];
    int32_t n_segs;
} hcs_config_t;

/* Defaults: links from arm_params_default() (0.50 m, 0.45 m), radii 0.03 m,
 * theta1 and theta3 in [-pi, pi) both periodic, limits = range, no band,
 * no obstacles. */
void hcs_config_default(hcs_config_t *cfg);

/* Centre configuration of cell (r, c) of a rows x cols grid (rad). */
void hcs_cell_theta(const hcs_config_t *cfg, int32_t rows, int32_t cols, int32_t r, int32_t c, q16_t theta[2]);
/* Continuous grid coordinates (y = row, x = column, q16 cells) of theta;
 * periodic axes wrap theta into the range first. FIX_EDOMAIN if theta is
 * outside a bounded range (y, x unaltered). */
fix_err_t hcs_theta_to_cell(const hcs_config_t *cfg, int32_t rows, int32_t cols, const q16_t theta[2],
                            q16_t *y, q16_t *x);

/* 1 if configuration theta is an obstacle by the rules above. */
int hcs_config_blocked(const hcs_config_t *cfg, const q16_t theta[2], fix_sat_t *sat);

/* Mark the obstacles of cfg on h (h initialised with harmonic_init(rows,
 * cols, cfg->wrap)); returns the number of obstacle cells, or -1 with
 * nothing changed if cfg is invalid (lo >= hi, periodic span != 2 pi, wrap
 * differs from h->wrap, counts out of range). Existing obstacles stay. */
int32_t hcs_build(harmonic_t *h, const hcs_config_t *cfg, fix_sat_t *sat);

/* Goal regions: free cells whose centre lies in the joint box
 * [lo1, hi1] x [lo3, hi3] (rad), or whose end point lies within radius of
 * (x, y) (m). Return the number of goal cells set. */
int32_t hcs_goal_joint(harmonic_t *h, const hcs_config_t *cfg, const q16_t lo[2], const q16_t hi[2]);
int32_t hcs_goal_workspace(harmonic_t *h, const hcs_config_t *cfg, q16_t x, q16_t y, q16_t radius, fix_sat_t *sat);

/* Geometry kernels (exposed for the tests). Squared distances in Q32 m^2. */
int64_t hcs_dist2_point_segment(q16_t px, q16_t py, q16_t ax, q16_t ay, q16_t bx, q16_t by);
int64_t hcs_dist2_segment_segment(q16_t ax, q16_t ay, q16_t bx, q16_t by, q16_t cx, q16_t cy, q16_t dx, q16_t dy);
int64_t hcs_dist2_segment_box(q16_t ax, q16_t ay, q16_t bx, q16_t by, const hcs_box_t *b);

#endif
