/* rng.h — xoshiro256++ (Blackman & Vigna 2019), the DSMC engine's generator.
 *
 * rg_rng_seed fills the state from the job's seed with splitmix64; replica r starts from that
 * state advanced by r calls of rg_rng_long_jump (2^192 steps each), and its own generators (the
 * lanes of rg_rng_lanes and the rest, dsmc.h) are that state advanced by rg_rng_jump (2^128
 * steps each), so no two streams overlap and none depends on the number of threads. Everything
 * is inline: the collision loop draws tens of millions of values per second. */
#ifndef RG_RNG_H
#define RG_RNG_H

#include <math.h>
#include <stdint.h>
#include <string.h>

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
/* A pair of independent standard normal deviates (Marsaglia's polar method; set-up only). */
static inline void rg_rng_gauss2(rg_rng *r, double *a, double *b)
{
    double x, y, s;
    do {
        x = rg_rng_sym(r);
        y = rg_rng_sym(r);
        s = x * x + y * y;
    } while (s >= 1.0 || s == 0.0);
    double f = sqrt(-2.0 * log(s) / s);
    *a = x * f;
    *b = y * f;
}

static inline uint64_t rg_rng_below(rg_rng *r, uint64_t n)
{
    __extension__ typedef unsigned __int128 u128;
    return (uint64_t)(((u128)rg_rng_next(r) * (u128)n) >> 64);
}

/* Advances the state by the jump polynomial poly (the authors' jump functions). */
static inline void rg_rng_jump_by(rg_rng *r, const uint64_t poly[4])
{
    uint64_t s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    for (int i = 0; i < 4; i++)
        for (int b = 0; b < 64; b++) {
            if (poly[i] & (UINT64_C(1) << b)) {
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

/* Advances the state by 2^128 steps. */
static inline void rg_rng_jump(rg_rng *r)
{
    static const uint64_t JUMP[] = {0x180ec6d33cfd0abaULL, 0xd5a61266f0c9392cULL,
                                    0xa9582618e03fc9aaULL, 0x39abdc4529b1661cULL};
    rg_rng_jump_by(r, JUMP);
}

/* Advances the state by 2^192 steps: 2^64 starting points, each with room for 2^64 jumps. */
static inline void rg_rng_long_jump(rg_rng *r)
{
    static const uint64_t LONG_JUMP[] = {0x76e15d3efefdcbbfULL, 0xc5004e441c522fb3ULL,
                                         0x77710069854ee241ULL, 0x39109bb02acbe635ULL};
    rg_rng_jump_by(r, LONG_JUMP);
}

/* Doubles from the top 52 bits of a 64-bit draw, by placing them in the mantissa: exact, with
 * no integer-to-float conversion, so a SIMD lane computes the same value as scalar code. */
static inline double rg_bits_to_double(uint64_t bits)
{
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

/* Uniform in [0, 1) on the grid of 2^-52. */
static inline double rg_unit52(uint64_t x)
{
    return rg_bits_to_double((x >> 12) | UINT64_C(0x3ff0000000000000)) - 1.0;
}

/* Uniform in [-1, 1) on the grid of 2^-51. */
static inline double rg_sym52(uint64_t x)
{
    return rg_bits_to_double((x >> 12) | UINT64_C(0x4000000000000000)) - 3.0;
}

/* RG_RNG_LANES xoshiro256++ generators advanced together (lane l: a generator's state jumped l
 * times), so that one call yields RG_RNG_LANES outputs and vector code can run the lanes in
 * one register each. Output k of a call is lane k's next value. */
#define RG_RNG_LANES 8

typedef struct {
    uint64_t s[4][RG_RNG_LANES];
} rg_rng_lanes;

/* Lane l starts at *r jumped `first + l` times; *r is not changed. */
static inline void rg_rng_lanes_init(rg_rng_lanes *g, const rg_rng *r, int first)
{
    rg_rng t = *r;
    for (int k = 0; k < first; k++)
        rg_rng_jump(&t);
    for (int l = 0; l < RG_RNG_LANES; l++) {
        for (int q = 0; q < 4; q++)
            g->s[q][l] = t.s[q];
        rg_rng_jump(&t);
    }
}

#if defined(__GNUC__)
/* All lanes at once with the compiler's vector extensions (SSE2 or wider, whatever the target
 * has); the same integer operations as rg_rng_next, so the same values. */
typedef uint64_t rg_u64_lanes __attribute__((vector_size(8 * RG_RNG_LANES)));

static inline void rg_rng_lanes_next(rg_rng_lanes *g, uint64_t out[RG_RNG_LANES])
{
    rg_u64_lanes s0, s1, s2, s3;
    memcpy(&s0, g->s[0], sizeof s0), memcpy(&s1, g->s[1], sizeof s1);
    memcpy(&s2, g->s[2], sizeof s2), memcpy(&s3, g->s[3], sizeof s3);
    rg_u64_lanes a = s0 + s3;
    rg_u64_lanes r = ((a << 23) | (a >> 41)) + s0;
    rg_u64_lanes t = s1 << 17;
    s2 ^= s0, s3 ^= s1, s1 ^= s2, s0 ^= s3, s2 ^= t;
    s3 = (s3 << 45) | (s3 >> 19);
    memcpy(out, &r, sizeof r);
    memcpy(g->s[0], &s0, sizeof s0), memcpy(g->s[1], &s1, sizeof s1);
    memcpy(g->s[2], &s2, sizeof s2), memcpy(g->s[3], &s3, sizeof s3);
}
#else
static inline void rg_rng_lanes_next(rg_rng_lanes *g, uint64_t out[RG_RNG_LANES])
{
    for (int l = 0; l < RG_RNG_LANES; l++) {
        rg_rng r = {{g->s[0][l], g->s[1][l], g->s[2][l], g->s[3][l]}};
        out[l] = rg_rng_next(&r);
        for (int q = 0; q < 4; q++)
            g->s[q][l] = r.s[q];
    }
}
#endif

#endif
