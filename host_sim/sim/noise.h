/* The plant's sensor noise: a seeded generator of Gaussian samples that gives the same sequence
 * on every machine (xorshift64* and Box-Muller). One state per noise source, so that adding a
 * source leaves the others' sequences as they were. */
#ifndef NOISE_H
#define NOISE_H

#include <math.h>
#include <stdint.h>

typedef struct {
    uint64_t state;   /* never 0 */
    int have;         /* Box-Muller makes two samples: the second is kept for the next call */
    double next;
} noise_t;

static inline void noise_seed(noise_t *n, uint64_t seed)
{
    n->state = seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull;
    n->have = 0;
    n->next = 0.0;
}

static inline double noise_uniform01(noise_t *n)
{
    uint64_t x = n->state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    n->state = x;
    return (double)((x * 0x2545F4914F6CDD1Dull) >> 11) * (1.0 / 9007199254740992.0);
}

/* One standard normal sample. */
static inline double noise_gauss(noise_t *n)
{
    const double two_pi = 2.0 * 3.14159265358979323846;   /* as 2 pi was before: the same double */
    double u, v, r;
    if (n->have) {
        n->have = 0;
        return n->next;
    }
    u = 1.0 - noise_uniform01(n);   /* (0, 1] */
    v = noise_uniform01(n);
    r = sqrt(-2.0 * log(u));
    n->next = r * sin(two_pi * v);
    n->have = 1;
    return r * cos(two_pi * v);
}

#endif
