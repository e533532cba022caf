/*
 * sim_rng.h - deterministic noise source for the simulator (splitmix64 + Box-Muller).
 * Same seed, same sequence on every machine: lockstep runs with noise stay bit-identical.
 */
#ifndef HC_SIM_RNG_H
#define HC_SIM_RNG_H

#include <stdint.h>

typedef struct {
    uint64_t s; /* generator state */
} sim_rng_t;

void sim_rng_seed(sim_rng_t *r, uint64_t seed);
uint64_t sim_rng_u64(sim_rng_t *r);
/* Uniform in (0, 1): never 0, so log() is safe. */
double sim_rng_uniform(sim_rng_t *r);
/* Standard normal deviate (mean 0, variance 1). */
double sim_rng_gauss(sim_rng_t *r);

#endif
