/*
 * harmonic_mg_internal.h - what the multigrid's two files share: the cycle index,
 * the axes' wrap and a cell's parent on the next level (harmonic_mg_build.c builds
 * the levels and their operators, harmonic_mg.c runs the cycle on them). Included by
 * those two only. Not part of the module's contract.
 */
#ifndef HC_HARMONIC_MG_INTERNAL_H
#define HC_HARMONIC_MG_INTERNAL_H

#include "harmonic/harmonic_internal.h"

#if HARMONIC_WITH_MULTIGRID

/* Cycle index: each coarse level solves its correction problem with MG_GAMMA
 * recursive cycles (1 = V-cycle, 2 = W-cycle). W: the piecewise-constant
 * aggregates are poor on thin Neumann corridors (an aggregate may join two
 * corridors across a wall), and the second coarse pass at every level makes
 * up much of that (maps/bench, k = 0.98: maze_64 638 -> 204 cycles,
 * clutter_64 78 -> 23) for about twice the work of the coarse levels. */
#ifndef MG_GAMMA
#define MG_GAMMA 2
#endif

static inline int wrap_x(const harmonic_t *h) { return (h->wrap & HARMONIC_WRAP_X) != 0u; }
static inline int wrap_y(const harmonic_t *h) { return (h->wrap & HARMONIC_WRAP_Y) != 0u; }

/* Coarse-array index of the parent of (r, c) of level l. */
static inline int32_t parent(const harmonic_t *h, int l, int32_t r, int32_t c)
{
    const harmonic_level_t *p = &h->mg_level[l + 1];
    return p->off + (r >> 1) * p->cols + (c >> 1);
}

#if !HARMONIC_KERNEL_COMPACT
/* The reciprocals of the host's fast path (harmonic_mg_fast.inc) are formed in 128 bits. */
__extension__ typedef unsigned __int128 mg_u128;
#endif

#endif

#endif
