/*
 * sim_rng.c - splitmix64 (Steele, Lea & Flood 2014) and Box-Muller. Contract: sim_rng.h.
 */
#include "sim_rng.h"

#include <math.h>

#define SIM_RNG_TWO_PI 6.283185307179586476925

void sim_rng_seed(sim_rng_t *r, uint64_t seed)
{
    r->s = seed;
}

uint64_t sim_rng_u64(sim_rng_t *r)
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

double sim_rng_uniform(sim_rng_t *r)
{
    /* 53 random bits, offset by half an LSB: (0, 1) */
    return ((double)(sim_rng_u64(r) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

double sim_rng_gauss(sim_rng_t *r)
{
    const double u1 = sim_rng_uniform(r);
    const double u2 = sim_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(SIM_RNG_TWO_PI * u2);
}
