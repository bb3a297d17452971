/* rng.h — a small seeded random generator for reproducible noise.
 *
 * xoshiro256** (Blackman and Vigna) seeded through splitmix64, so any 64-bit seed,
 * including 0, gives a good, distinct stream; the same seed always gives the same
 * numbers on every machine. Gaussians by Marsaglia's polar method. Not for secrets. */
#ifndef HILBENCH_RNG_H
#define HILBENCH_RNG_H

#include <stdint.h>

typedef struct rng {
    uint64_t s[4];
    double spare;      /* the polar method yields two normals; the second waits here */
    int have_spare;
} rng_t;

void rng_seed(rng_t *r, uint64_t seed);
uint64_t rng_next(rng_t *r);
/* Uniform on [0, 1), 53 random bits. */
double rng_uniform(rng_t *r);
/* Standard normal (mean 0, variance 1). */
double rng_normal(rng_t *r);

#endif
