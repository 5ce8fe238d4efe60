/* rng.h — xoshiro256++ (Blackman & Vigna 2019), the DSMC engine's generator.
 *
 * One generator per replica: rg_rng_seed fills the state from the job's seed with splitmix64,
 * and replica r starts from that state advanced by r calls of rg_rng_jump (2^128 steps each),
 * so the replicas' streams never overlap and do not depend on the number of threads. Everything
 * is inline: the collision loop calls these tens of millions of times per second. */
#ifndef RG_RNG_H
#define RG_RNG_H

#include <stdint.h>

typedef struct {
    uint64_t s[4];
} rg_rng;

static inline uint64_t rg_rng_rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

/* splitmix64: the seeding generator recommended by the xoshiro authors. */
static inline uint64_t rg_splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

/* Seeds the state from one 64-bit seed (any value, 0 included: splitmix64 never gives an
 * all-zero state from four consecutive outputs). */
static inline void rg_rng_seed(rg_rng *r, uint64_t seed)
{
    uint64_t x = seed;
    for (int i = 0; i < 4; i++)
        r->s[i] = rg_splitmix64(&x);
}

static inline uint64_t rg_rng_next(rg_rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rg_rng_rotl(s[0] + s[3], 23) + s[0];
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rg_rng_rotl(s[3], 45);
    return result;
}

/* Uniform double in [0, 1) with 53 random bits. */
static inline double rg_rng_uniform(rg_rng *r)
{
    return (double)(rg_rng_next(r) >> 11) * 0x1.0p-53;
}

/* Uniform double in (-1, 1) (never exactly -1: used for the Marsaglia disc). */
static inline double rg_rng_sym(rg_rng *r)
{
    return ((double)(rg_rng_next(r) >> 11) + 0.5) * 0x1.0p-52 - 1.0;
}

/* Uniform integer in [0, n) by Lemire's multiply-shift on 64 bits: the bias is below n/2^64,
 * far below any statistical resolution, and there is no division or branch. */
static inline uint64_t rg_rng_below(rg_rng *r, uint64_t n)
{
    __extension__ typedef unsigned __int128 u128;
    return (uint64_t)(((u128)rg_rng_next(r) * (u128)n) >> 64);
}

/* Advances the state by 2^128 steps (the authors' jump polynomial). */
static inline void rg_rng_jump(rg_rng *r)
{
    static const uint64_t JUMP[] = {0x180ec6d33cfd0abaULL, 0xd5a61266f0c9392cULL,
                                    0xa9582618e03fc9aaULL, 0x39abdc4529b1661cULL};
    uint64_t s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    for (int i = 0; i < 4; i++)
        for (int b = 0; b < 64; b++) {
            if (JUMP[i] & (UINT64_C(1) << b)) {
                s0 ^= r->s[0];
                s1 ^= r->s[1];
                s2 ^= r->s[2];
                s3 ^= r->s[3];
            }
            rg_rng_next(r);
        }
    r->s[0] = s0;
    r->s[1] = s1;
    r->s[2] = s2;
    r->s[3] = s3;
}

#endif
