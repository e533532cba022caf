/*
 * loop_modes.h - each mode's reference law, called by the tick's mode machine
 * in loop.c (internal to firmware/loop/, not a public API):
 * joint mode (loop_joint.c), path mode (loop_path.c), field mode
 * (loop_field.c) and the recovery of rule 9 (loop_recovery.c).
 * None of them calls back into loop.c (shared pieces: loop_check.h, loop_fmt.h).
 */
#ifndef HC_LOOP_MODES_H
#define HC_LOOP_MODES_H

#include "loop/loop.h"

/* Joint mode: reference = traj_eval(trajectory clock), tracking check, eq. (29). */
void joint_track(loop_t *l, q16_t tau[ARM_DOF]);
/* Joint mode, rule 9: the rest of the trajectory from the measured theta. 1 on success. */
int joint_replan(loop_t *l);

/* Path mode: r(t) through the compensator, cart_ref, tracking check, eq. (29). */
void path_track(loop_t *l, q16_t tau[ARM_DOF]);

/* Field mode (loop_field.c). */
fix_err_t field_init(loop_t *l, const loop_config_t *cfg);
void field_start(loop_t *l);
void field_tick(loop_t *l, q16_t tau[ARM_DOF]);
/* The collision reflex (loop_reflex.c): begin on the first tick of a contact; one tick of it
 * (tau and the reference), 0 once it has ended (then the tick follows as usual). */
void reflex_begin(loop_t *l);
int reflex_tick(loop_t *l, q16_t tau[ARM_DOF]);

/* Rule 9 after an accepted state (l->theta is its theta; in_sequence: its seq was the
 * previous accepted seq + 1). */
void recovery_update(loop_t *l, int in_sequence);

#endif
