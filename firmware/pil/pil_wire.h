/*
 * pil_wire.h - what crosses the processor-in-the-loop link (pil_link.h) and how: the
 * configuration the host built from the scenario (host -> board, once), one tick's input
 * (host -> board), one tick's output, the loop state behind CONTROLLER_STATUS and the
 * field behind HARMONIC_FIELD (board -> host).
 *
 * Every value is carried as the integer the core holds (q16_t, hq30_t, counters), so the
 * board computes on exactly the bits the host firmware would: no conversion happens on the
 * link. Every leaf (int64_t, int32_t, int, enums, uint8_t) travels as a zigzag varint of its
 * value (pil_put_var), in the order of the lists in pil_wire.c; the two
 * ends share those lists (one function per struct serves packing and unpacking), so the
 * layout cannot differ between them. tests/unit/test_pil_wire.c checks that every byte of
 * loop_config_t outside padding and the field pointer crosses the link.
 */
#ifndef HC_PIL_WIRE_H
#define HC_PIL_WIRE_H

#include <stddef.h>
#include <stdint.h>

#include "loop/loop.h"
#include "pil/pil_link.h"

/* The configuration: loop_config_t (every value; cfg.field is the board's own storage) and
 * the joint trajectory of loop_init, plus the clock. */
typedef struct {
    loop_config_t cfg;
    traj_t traj;
    int32_t realtime;      /* 1: the board ticks on its SysTick; 0: one tick per PIL_STATE */
} pil_setup_t;

#define PIL_CONFIG_MAX 4096    /* bytes of a packed pil_setup_t (checked by the unit test) */

/* One tick's output as the host needs it to publish ARM_COMMAND and say what happened. */
typedef struct {
    int64_t utime;         /* us: controller time at the start of the tick (l->t_us before) */
    int64_t state_seq;     /* seq of the state the tick used, -1 none (realtime) */
    int64_t tick;          /* l->tick after the tick */
    loop_output_t out;     /* out.stop_detail points at detail */
    q16_t x_path[2], x_cmd[2];  /* m */
    q16_t tau_hat[2];      /* N m: the loop's tau_hat after the tick (field mode) */
    int64_t relax_work;    /* cell visits spent in the tick */
    int32_t missed;        /* board: SysTick periods missed before this tick (realtime) */
    char detail[LOOP_DETAIL_LEN];
} pil_output_t;

/* The field's header (the cells follow in PIL_FIELD_CELLS frames). */
typedef struct {
    int64_t t_us;
    int32_t rows, cols;
    hq30_t k, residual;
    int32_t converged;
    int64_t sweeps, vcycles, work;
    int32_t n_learned;
    q16_t theta[2];
} pil_field_head_t;

/* Cells per PIL_FIELD_CELLS frame: first index (4 B), then per cell type (1 B: 0 FREE,
 * 1 OBSTACLE, 2 GOAL, 4 free without a path to a goal) and phi (4 B, Q1.30). */
#define PIL_FIELD_CELLS_PER_FRAME 200
/* Learned cell indices per PIL_FIELD_LEARNED frame (first position, then the indices). */
#define PIL_FIELD_LEARNED_PER_FRAME 200

size_t pil_setup_pack(const pil_setup_t *s, uint8_t *buf, size_t n);
/* 1 if buf holds exactly one packed pil_setup_t; cfg.field is left NULL. */
int pil_setup_unpack(const uint8_t *buf, size_t n, pil_setup_t *s);

size_t pil_input_pack(const loop_input_t *in, uint8_t *buf, size_t n);
int pil_input_unpack(const uint8_t *buf, size_t n, loop_input_t *in);

size_t pil_output_pack(const pil_output_t *o, uint8_t *buf, size_t n);
int pil_output_unpack(const uint8_t *buf, size_t n, pil_output_t *o);

/* The loop state behind the host's status lines and CONTROLLER_STATUS: packs from the
 * board's loop_t (and its field), unpacks into the host's mirror loop_t, whose nav.h must
 * point at a harmonic_t that receives the field's statistics. start_no_path: whether the
 * start cell has no path to a goal (board side: computed; host side: received). */
size_t pil_status_pack(const loop_t *l, uint8_t *buf, size_t n);
int pil_status_unpack(const uint8_t *buf, size_t n, loop_t *mirror, int32_t *start_no_path);

size_t pil_field_head_pack(const pil_field_head_t *f, uint8_t *buf, size_t n);
int pil_field_head_unpack(const uint8_t *buf, size_t n, pil_field_head_t *f);

#endif
