/*
 * sim_obstacles.h - workspace obstacles for the whole arm: static axis-aligned boxes in the x-y
 * plane, collision geoms on the links, soft contact joints, the contacts' joint torques
 * (whole-arm force sensing, Connolly & Grupen 1992 §7 after Salisbury) and their ground truth
 * (docs/arm.md, "Obstacles and whole-arm force sensing").
 *
 * Boxes: x0 < x1, y0 < y1 (m), each coordinate finite with |c| <= SIM_OBST_COORD_MAX; static
 * ODE boxes (no body) of height SIM_OBST_HEIGHT centred on z = 0, so they meet the links
 * (which move in z = 0). Two kinds, physically identical: known (--obstacles, also in the
 * firmware's map) and hidden (--hidden-obstacles, in the sim only); at most SIM_OBST_MAX each.
 * A box is named by its kind and its 1-based number in its flag ("hidden box 2").
 *
 * Link geoms (geom i on body i): 0 = link 1, a capsule of radius link_radius[0] whose axis runs
 * from the base (joint 1) to the elbow (joint 3); 1 = link 2, a capsule of radius
 * link_radius[1] from the elbow to the end point (the tool included); 2 = the tool, a sphere of
 * radius SIM_TOOL_RADIUS at the end point on the tool body (it only reaches beyond the link-2
 * capsule's end cap when link_radius[1] < SIM_TOOL_RADIUS). A contact on geom 2 acts on the tool
 * body and so passes through the F/T sensor; contacts on geoms 0 and 1 act on the link bodies
 * (the F/T sensor does not see them; the joint torques do).
 *
 * Contact (before every dWorldStep): for each geom and box whose signed distance (below) is at
 * most SIM_OBST_GATE (m), dCollide is asked for up to SIM_OBST_PAIR_CONTACTS contacts; each one
 * becomes a contact joint between the geom's body and the static world, mode
 * dContactSoftERP | dContactSoftCFM | dContactApprox1 | dContactMu2 | dContactFDir1, soft ERP,
 * CFM from sim_contact_erp_cfm(stiffness, damping, h) (stiffness > 0, so CFM > 0 always), mu =
 * friction, fdir1 = the in-plane tangent (-n_y, n_x, 0)/|..| of the contact normal n, mu2 = 0
 * (the vertical direction is held by the hinges), bounce 0; as the wall (sim_wall.h). At most
 * SIM_OBST_CONTACTS_MAX joints per step; further contacts are counted in dropped_contacts.
 * Each joint has a dJointFeedback: f1 is the force on the arm's body (world frame).
 *
 * Joint torques (after dWorldStep): for each contact force F at its contact point p (as
 * dCollide gave it, at the start of the step) tau1 += (p x F)_z (about the base, (0, 0)); on
 * link 2 or the tool also tau3 += ((p - elbow) x F)_z: tau = J_p^T F summed over the contacts
 * (sim_tau_ext_add).
 *
 * Signed distance (sim_box_segment_distance): between a segment (the capsule's axis, or the
 * sphere's centre) and a box in the x-y plane: the Euclidean distance when apart, minus the
 * depth of the segment's deepest point inside the box otherwise (depth = distance to the
 * nearest side). A geom's clearance = signed distance - its radius (< 0: penetration). It is
 * exact (closed form). After every step it is evaluated for every geom and box unless the gap
 * between their bounding boxes already exceeds both SIM_OBST_GATE and min_clearance (then the
 * pair can neither touch nor lower the minimum, and that gap stands in for it).
 *
 * Ground truth after each step (and at reset): min_clearance (smallest clearance since init, all
 * geoms, all boxes; SIM_OBST_NO_CLEARANCE without boxes), depth/depth_geom/depth_box (deepest
 * current penetration, -clearance, and where), force (largest |F| of the step's contacts),
 * max_force, contact_steps (steps with a contact joint), contacts (episodes: rising edges of
 * "some geom has a contact joint with some box"), link_touched[2] (link 1; link 2 or the tool),
 * hidden_touched.
 * Storage: sim_obstacles_t is caller-owned (inside sim_arm_t); init creates the ODE space,
 * geoms and joint group, destroy frees them. Parsing and distances are pure (no ODE).
 */
#ifndef HC_SIM_OBSTACLES_H
#define HC_SIM_OBSTACLES_H

#include <stddef.h>
#include <stdint.h>

#include <ode/ode.h>

#define SIM_OBST_MAX 16                   /* boxes per flag (known, hidden) */
#define SIM_OBST_COORD_MAX 5.0            /* m: |x0|, |y0|, |x1|, |y1| at most this */
#define SIM_OBST_HEIGHT 1.0               /* m: box extent in z, centred on z = 0 */
#define SIM_OBST_STIFFNESS_DEFAULT 5.0e4  /* N/m */
#define SIM_OBST_DAMPING_DEFAULT 100.0    /* N s/m */
#define SIM_OBST_FRICTION_DEFAULT 0.2     /* Coulomb coefficient */
#define SIM_OBST_MAX_PEN_DEFAULT 0.02     /* m */
#define SIM_LINK_RADIUS_DEFAULT 0.03      /* m, both links */
#define SIM_LINK_RADIUS_MIN 0.001         /* m */
#define SIM_LINK_RADIUS_MAX 0.2           /* m */
#define SIM_OBST_GEOMS 3                  /* link 1, link 2, tool */
#define SIM_OBST_PAIR_CONTACTS 4          /* dCollide contacts per geom and box */
#define SIM_OBST_CONTACTS_MAX 32          /* contact joints per step */
#define SIM_OBST_GATE 1.0e-6              /* m: dCollide only at a signed clearance below this */
#define SIM_OBST_NO_CLEARANCE 1.0e9       /* m: min_clearance without boxes */

typedef struct {
    double x0, y0, x1, y1; /* m: x0 < x1, y0 < y1 */
} sim_box_t;

typedef struct {
    sim_box_t known[SIM_OBST_MAX];  /* --obstacles */
    int n_known;
    sim_box_t hidden[SIM_OBST_MAX]; /* --hidden-obstacles */
    int n_hidden;
    double link_radius[2];          /* m: capsule radii, each in [0.001, 0.2] */
    double stiffness;               /* N/m: K, in (0, 1e8] */
    double damping;                 /* N s/m: C, in [0, 1e5] */
    double friction;                /* Coulomb coefficient, in [0, 2] */
    double max_penetration;         /* m: deeper is a blow-up (checked by the caller), (0, 0.1] */
} sim_obstacles_config_t;

typedef struct {
    sim_box_t b;
    dGeomID geom;
    int hidden;  /* 1: from --hidden-obstacles */
    int number;  /* 1-based number in its flag */
} sim_obst_box_t;

typedef struct {
    dJointID joint;
    dJointFeedback fb;  /* filled by ODE: f1 = force on the arm's body, world frame */
    double pos[3];      /* m: contact point (start of the step), world */
    double normal[3];   /* unit, from the box into the arm */
    int geom;           /* 0 link 1, 1 link 2, 2 tool */
    int box;            /* index into sim_obstacles_t.box */
} sim_obst_contact_t;

typedef struct {
    sim_obstacles_config_t cfg;
    dWorldID world;
    dSpaceID space;
    dGeomID geom[SIM_OBST_GEOMS];     /* capsule link 1, capsule link 2, tool sphere */
    double radius[SIM_OBST_GEOMS];    /* m */
    double half_len[SIM_OBST_GEOMS];  /* m: half the capsule axis (0 for the sphere) */
    sim_obst_box_t box[2 * SIM_OBST_MAX];
    int nbox;                         /* known first, then hidden */
    dJointGroupID group;
    double erp, cfm;                  /* of every contact */
    sim_obst_contact_t contact[SIM_OBST_CONTACTS_MAX];
    int ncontact;                     /* contact joints of the current step */
    double clearance[SIM_OBST_GEOMS][2 * SIM_OBST_MAX]; /* m: per geom and box, current; exact
                                      * when <= SIM_OBST_GATE or <= min_clearance, else a lower
                                      * bound (bounding-box gap - radius: no contact possible) */
    /* ground truth */
    double min_clearance;             /* m: smallest clearance since init */
    double depth;                     /* m: deepest current penetration (>= 0) */
    int depth_geom, depth_box;        /* where (valid if depth > 0) */
    double force;                     /* N: largest contact force magnitude, last step */
    double max_force;                 /* N: since init */
    uint64_t contact_steps;           /* steps with a contact joint */
    int32_t contacts;                 /* contact episodes (rising edges) */
    int in_contact;                   /* the last step had a contact joint */
    int8_t link_touched[2];           /* 1 once link 1 / link 2 or the tool had a contact */
    int8_t hidden_touched;            /* 1 once a hidden box had a contact */
    uint64_t dropped_contacts;        /* beyond SIM_OBST_CONTACTS_MAX in a step */
} sim_obstacles_t;

/* Defaults: no boxes, radii 0.03, 0.03 m, K 5e4 N/m, C 100 N s/m, mu 0.2, 0.02 m. */
void sim_obstacles_config_default(sim_obstacles_config_t *c);
/* 1 if every box is valid (sim_box_valid), the counts in [0, 16] and the values in range. */
int sim_obstacles_config_valid(const sim_obstacles_config_t *c);
/* Boxes of both kinds. */
int sim_obstacles_count(const sim_obstacles_config_t *c);

/* 1 if x0 < x1, y0 < y1, all finite with |c| <= SIM_OBST_COORD_MAX. */
int sim_box_valid(const sim_box_t *b);

/* Parse "x0,y0,x1,y1;x0,y0,x1,y1;..." (spaces around numbers allowed, a trailing ';' allowed,
 * "" = no boxes) into out[0..*n-1]. Returns 0, or -1 with a message in err naming flag (e.g.
 * "--obstacles"), the box number, its text and what is allowed; out and *n are then unchanged. */
int sim_obstacles_parse(const char *flag, const char *text, sim_box_t out[SIM_OBST_MAX], int *n,
                        char *err, size_t errlen);

/* Signed distance (m) in the x-y plane between the segment a-c (a == c: a point) and the box
 * (header comment). */
double sim_box_segment_distance(const sim_box_t *b, const double a[2], const double c[2]);

/* Add J_p^T F for the force f (N, world x, y) at the point p (m, world): tau[0] += (p x f)_z;
 * if on_link2 also tau[1] += ((p - elbow) x f)_z (N m). */
void sim_tau_ext_add(const double p[2], const double f[2], const double elbow[2], int on_link2,
                     double tau[2]);

/* The first geom and box that overlap (clearance < 0) for the planar 2R arm with link lengths
 * l1, l2 at theta (rad: theta1 absolute, theta3 relative). Returns 1 and sets *geom, *box (the
 * flat index: known first, then hidden) and *clearance (m), or 0 if none overlaps. */
int sim_obstacles_overlap(const sim_obstacles_config_t *c, double l1, double l2,
                          const double theta[2], int *geom, int *box, double *clearance);

/* Description of the flat box index i ("hidden box 2 (0.6,0.1,0.8,0.3)") into buf. */
void sim_obstacles_box_name(const sim_obstacles_config_t *c, int i, char *buf, size_t n);
/* "link 1", "link 2", "the tool" (static storage). */
const char *sim_obstacles_geom_name(int geom);

/* Attach the obstacles to world: the link geoms on link1 (COM at lc1 from the base, length l1),
 * link2 (COM at lcb2 from the elbow, axis to the end point at l2) and the tool body; physics
 * step h. Returns 0, or -1 on an invalid config or h (nothing created). Call
 * sim_obstacles_reset once the bodies are where they start. */
int sim_obstacles_init(sim_obstacles_t *o, const sim_obstacles_config_t *cfg, dWorldID world,
                       dBodyID link1, double l1, double lc1, dBodyID link2, double l2,
                       double lcb2, dBodyID tool, double h);
void sim_obstacles_destroy(sim_obstacles_t *o);
/* Before dWorldStep: replace the previous step's contact joints by this step's. */
void sim_obstacles_before_step(sim_obstacles_t *o);
/* After dWorldStep: the contacts' J_p^T F added to tau (elbow: m, at the start of the step),
 * then the ground truth from the new positions. */
void sim_obstacles_after_step(sim_obstacles_t *o, const double elbow[2], double tau[2]);
/* Drop the contact joints and the last-step force (arm reset); clearances from the current
 * positions; the maxima, counters and flags keep counting. */
void sim_obstacles_reset(sim_obstacles_t *o);

#endif
