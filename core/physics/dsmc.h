/* dsmc.h — direct simulation Monte Carlo of the homogeneous Boltzmann–Enskog equation for
 * inelastic rough hard spheres (docs/DESIGN.md, "Physics conventions" and "DSMC").
 *
 * One homogeneous cell of n particles in which every pair can collide at the rate of the kernel
 * Θ(g·σ̂)(g·σ̂), i.e. at a rate ∝ |g| once σ̂ is drawn from the (ĝ·σ̂)-weighted hemisphere.
 * The collisions are the exact thinning of a majorant process: each particle carries a speed
 * bound s_k ≥ |v_k| (a float at most ≈ 2^-22 above, kept current at every collision), so
 * |g_ij| ≤ s_i + s_j.
 * A candidate picks i with probability ∝ s_i and j uniformly among the others, and accepts the
 * pair with probability |g|/(s_i + s_j): per candidate, pair {a, b} then collides with
 * probability ∝ |g_ab|. i ∝ s_i is drawn in two levels split at a speed T₀ (≈ 2.5 √T_t), as
 * s_i = min(s_i, T₀) + max(s_i − T₀, 0): level 0 draws i uniformly among all particles and keeps
 * it with probability min(s_i, T₀)/T₀; level 1 draws a slot of the list of fast particles (every
 * particle whose bound exceeded T₀ since the last maintenance pass, C₁ slots of which the last
 * ones may still be empty) and keeps its particle with probability max(s_i − T₀, 0)/(s_max − T₀).
 * With the weights W₀ = n T₀ and W₁ = C₁ (s_max − T₀) of the two levels (one variate u chooses
 * the level and the slot: y = u (W₀ + W₁)), every particle is kept with probability s_i/W.
 * That is the uniform-pair scheme with g_max = 2W/n, so τ keeps its formula with the weight
 * n/(2W) per candidate. Only ≈ 2.7 candidates are drawn per collision (the single level, i.e.
 * T₀ = s_max, needs ≈ 5), and only ≈ 1.5 pair tests per collision read the particles (the rest
 * read the 4-byte bounds, which stay in cache). s_max = max s_k and the list are exact at every
 * maintenance pass; a collision that exceeds s_max raises it, one that needs the last free slots
 * of the list adds slots (both change W for the candidates after it), so the acceptance follows
 * the cooling and does not decay. Time is N = accepted binary collisions / n.
 *
 * Memory: v and ω as 6 doubles (48 bytes), the 4-byte bound, a 4-byte slot of the fast list and
 * a 1-byte flag: 57 bytes per particle (RG_DSMC_BYTES_PER_PARTICLE). Every ~N/2 a maintenance
 * pass subtracts the mean velocity, recomputes the bounds, s_max, T₀ and the fast list and, when
 * T_t has left [2^-40, 2^40] (in the units of v), multiplies all v and ω by a power of two (exact
 * in floating point, so the reduced quantities are bit-identical with or without it); the
 * accumulated exponent gives absolute T_t, T_r. τ is brought up to date at every maintenance
 * pass and at every output point (from the measured T_t; the output points leave the majorant
 * alone, so a dense grid costs one pass over the particles per point, not two).
 *
 * R replicas run on independent xoshiro256++ streams (replica r: the seed's state long-jumped
 * r times, 2^192 steps each; its generators are that state jumped 0…17 times) in parallel
 * threads; each replica's numbers depend only on (seed, r, parameters), and replicas are
 * combined in index order, so results are bit-identical for any thread count (the runner,
 * shared with MD: sim.h). */
#ifndef RG_DSMC_H
#define RG_DSMC_H

#include <stdint.h>

#include "collision.h"
#include "hooks.h"
#include "moments.h"
#include "rg_error.h"
#include "rng.h"
#include "sim.h"

/* Bytes of particle state per particle (the memory cap of the job layer). */
#define RG_DSMC_BYTES_PER_PARTICLE 57.0

#define RG_DSMC_BATCH 64 /* candidates drawn and tested together (8 groups of 8) */
#define RG_DSMC_AHEAD 4  /* batches drawn ahead of use, their particles prefetched */
#define RG_DSMC_EBUF 64  /* random unit vectors drawn ahead (at least this many per refill) */
#define RG_DSMC_STRIDE 6 /* doubles per particle: v xyz, ω xyz (48 bytes) */

/* A batch of candidates: i uniform in [0, n) (level 0's particle), j uniform in [0, n − 1) (the
 * other particle is j + (j ≥ i) for the i the test settles on), the variate u that chooses the
 * level, the slot and keeps i, and the pair variate r (kept as r²). */
typedef struct {
    uint32_t i[RG_DSMC_BATCH], j[RG_DSMC_BATCH];
    double u[RG_DSMC_BATCH], r2[RG_DSMC_BATCH];
} rg_dsmc_batch;

/* One replica's particles and generators.
 *
 * The candidates are one fixed sequence, drawn from `cand` in batches that do not depend on the
 * state (so they can be drawn ahead and their particles prefetched); candidate k is tested
 * against the state left by candidates 0..k−1, exactly as in a one-at-a-time loop. The SIMD
 * path tests a batch at once, collides the independent accepted ones together, and tests again
 * whatever a collision could have changed, so both paths give the same bits. */
typedef struct {
    rg_collision_coeffs coeffs;
    int64_t n;
    double *p;                /* RG_DSMC_STRIDE doubles per particle */
    double *v, *w;            /* p and p + 3: particle k's v at v + RG_DSMC_STRIDE k */
    float *s;                 /* s[k] ≥ |v_k|: the speed bounds of the majorant */
    void *mem;
    rg_rng rng;               /* the initial state */
    rg_rng_lanes cand, dir;   /* candidate pairs and variates; unit vectors */
    rg_rng fix;               /* redraws of the rare rejected index draws (exact Lemire) */
    uint32_t lemire_t1, lemire_t2; /* 2^32 mod n and 2^32 mod (n−1) */
    rg_dsmc_batch ring[RG_DSMC_AHEAD];
    int ring_cur, ring_pos;   /* the batch in use and its next candidate */
    double ex[RG_DSMC_EBUF + 2 * RG_RNG_LANES], ey[RG_DSMC_EBUF + 2 * RG_RNG_LANES],
        ez[RG_DSMC_EBUF + 2 * RG_RNG_LANES];
    int ebuf_len, ebuf_pos;
    int simd;                 /* the path (rg_dsmc_path): alloc sets the fastest the CPU runs */
    double smax;              /* ≥ max s_k (exact at maintenance, raised by collisions) */
    uint32_t *fast;           /* level 1: the particles whose bound exceeded t0 since the last
                               * maintenance pass, in the order they did (no repeats) */
    uint8_t *in_fast;         /* 1 for the particles in `fast` (n + 3 bytes: read 4 at a time) */
    uint32_t nfast, fast_cap; /* used slots, and C₁ (slots nfast..C₁−1 are empty) */
    float t0;                 /* T₀: level 0 keeps i with probability min(s_i, T₀)/T₀ */
    double d1, inv_d1;        /* a slot's width s_max − T₀ and its inverse (0 when no width) */
    double w1, wtot;          /* W₁ = C₁ d1 and W = n T₀ + W₁ */
    double inv_gmax;          /* n/(2W): the τ weight of one candidate (1/g_max) */
    uint64_t collisions;      /* accepted binary collisions */
    uint64_t candidates;
    double inv_g_sum;         /* Σ of the candidates' τ weights since the last maintenance */
    double tau;               /* τ at the last maintenance pass */
    double sqrtT_last;        /* √T_t at the last maintenance pass */
    int scale_exp;            /* v has been multiplied by 2^scale_exp since the start */
    int scale_exp_w;          /* ω by 2^scale_exp_w: the same, but 0 for smooth spheres */
    double rescale_below;     /* maintenance rescales when T_t (in the units of v) leaves
                               * [rescale_below, 1/rescale_below] */
    double max_mean_rel;      /* largest |u|/√T_t removed by a maintenance pass */
    int broken;               /* set when a speed, T_t or T_r stopped being finite: the run
                               * must fail, not loop */
    const int *cancel;        /* when not NULL and nonzero, rg_dsmc_system_init and
                               * rg_dsmc_collide stop early */
} rg_dsmc_system;

/* The implementations of the passes, all giving the same bits: sys->simd is one of these. */
typedef enum { RG_DSMC_PORTABLE = 0, RG_DSMC_AVX512 = 1, RG_DSMC_AVX2 = 2 } rg_dsmc_path;

/* 1 when this CPU can run the AVX-512 path. */
int rg_dsmc_simd_available(void);

/* 1 when this CPU (and this build) can run the given path (the portable one always). */
int rg_dsmc_path_available(rg_dsmc_path path);

/* Allocates the particles of 2 ≤ n < 2^32 (the only allocation; reuse the system for many
 * replicas). */
rg_status rg_dsmc_system_alloc(rg_dsmc_system *sys, int64_t n, rg_error *err);
void rg_dsmc_system_free(rg_dsmc_system *sys);

/* Draws the initial two-temperature Maxwellian (T_t = 1, T_r = θ0 exactly after removing the
 * sample's mean velocity and rescaling) from the generator state *rng, and resets the counters.
 * RG_ECANCELLED when *sys->cancel becomes nonzero meanwhile. */
rg_status rg_dsmc_system_init(rg_dsmc_system *sys, double alpha, double beta, double kappa,
                              double theta0, const rg_rng *rng, rg_error *err);

/* T_t (in the units of v) is kept in [RG_DSMC_RESCALE_BELOW, 1/RG_DSMC_RESCALE_BELOW] (2^-40). */
#define RG_DSMC_RESCALE_BELOW 0x1p-40

/* Performs exactly `count` accepted collisions (no maintenance; the hot loop), or fewer when
 * *sys->cancel becomes nonzero (checked every ≤ 1024 candidates, whatever the acceptance). */
void rg_dsmc_collide(rg_dsmc_system *sys, uint64_t count);

/* The maintenance pass described above. */
void rg_dsmc_maintain(rg_dsmc_system *sys);

/* Moments of the current state (T_t, T_r absolute, 0 where they underflow a double), optionally
 * adding to histograms of |c|, |w|. */
void rg_dsmc_measure(const rg_dsmc_system *sys, rg_moments *m, rg_histogram *hc,
                     rg_histogram *hw);

/* (ln T_t, ln T_r at any N: rg_ln_T_unscaled of moments.h with scale_exp, scale_exp_w.) */

/* DSMC's replicas for the shared runner (sim.h; dsmc_replica.c). */
extern const rg_replica_ops rg_dsmc_replicas;

#endif
