/* dsmc_internal.h — what the DSMC modules share and nobody else sees: the tuning constants, the
 * small inline helpers both implementations of the passes use, the table of those
 * implementations (dsmc_ops: portable and AVX-512, one chosen per system), and the functions one
 * module calls in another. See dsmc.h for the method.
 *
 *   dsmc_system.c    memory, initial state, majorant weights, maintenance, measurements
 *   dsmc_portable.c  the collision loop, and the portable passes
 *   dsmc_avx512.c    the AVX-512 passes (same bits)
 *   dsmc_replica.c   a system as a replica of the shared runner (sim.h, sim_run.c)
 *   dsmc_stats.c     means, errors, time averages */
#ifndef RG_DSMC_INTERNAL_H
#define RG_DSMC_INTERNAL_H

#include <float.h>
#include <math.h>
#include <string.h>

#include "dsmc.h"

/* The candidate masks are 64-bit words, one bit per candidate of a batch; a batch is whole
 * groups of the generators' 8 lanes; the AVX-512 path's collision chains fit in a batch. */
_Static_assert(RG_DSMC_BATCH == 64, "the per-batch candidate masks are uint64_t");
_Static_assert(RG_DSMC_BATCH % RG_RNG_LANES == 0, "a batch is whole groups of 8 lanes");
_Static_assert(RG_RNG_LANES == 8, "the lane arithmetic (AVX-512 vectors of 8 doubles)");
_Static_assert(RG_DSMC_EBUF >= 32, "a direction refill covers a collision pass of 32 pairs");

/* Systems from this size on prefetch the particles of the batches drawn ahead (measured with
 * bench_dsmc: a 25 % gain at 10^6 particles, a small loss at 10^5). */
#define RG_DSMC_PREFETCH_FROM ((int64_t)1 << 18)

/* From this size on (the speed bounds alone 16 MB, beyond what the caches keep) the prefetch
 * is in two stages, bounds first and particles RG_DSMC_AHEAD / 2 batches later (dsmc_portable.c,
 * current_batch), instead of the particles at the draw from bounds that may not be in cache
 * (bench_scale, interleaved A/B: +8 % at 10^7; at 10^6 the one stage at the draw is 14 % faster). */
#define RG_DSMC_TWO_STAGE_FROM ((int64_t)1 << 22)

/* T₀ in units of √T_t, set at every maintenance pass. For a Maxwellian, W/n = T₀ + C₁/n (s_max −
 * T₀) is near its minimum here (≈ 10 % of the particles are above T₀); it only has to be
 * reasonable, the scheme is exact for any T₀. */
#define RG_DSMC_T0_SPEEDS 2.5

/* max without a libm call (fmax is an out-of-line call at -O2, and NaN cannot occur here). */
static inline double dmax(double a, double b)
{
    return a > b ? a : b;
}

/* (x86-64: the AVX-512 and AVX2 paths, each where the CPU has it) */
#if defined(__x86_64__) && defined(__GNUC__)
#define RG_HAVE_AVX512_PATH 1
/* No FMA among the AVX2 path's extensions: it keeps the scalar code's separate roundings. */
#define RG_AVX2 __attribute__((target("avx2,bmi,bmi2")))
#endif

/* The sums of a maintenance pass (Σv_x, Σv_y, Σv_z, Σ|v|², Σ|ω|²), each accumulated in 8 lanes
 * (particle k in lane k mod 8) so that both paths add in the same order. */
enum { SUM_VX, SUM_VY, SUM_VZ, SUM_V2, SUM_W2, SUM_N };

/* The speed bound of a particle with |v|² = v2: a float ≥ |v| for certain. v2 is within 2^-51
 * of |v|², the factor 1 + 2^-40 lifts it above, the conversion to float rounds up, and the
 * float square root (correctly rounded, so at most half an ulp below) is raised by one ulp: at
 * most ≈ 2^-22 above |v|. Single precision, because its square root is cheaper; the SIMD path
 * computes the same float 16 at a time. */
static inline float speed_bound(double v2)
{
    double x = v2 * (1.0 + 0x1p-40);
    float f = (float)x;
    uint32_t b; /* to the next float up when below: x ≥ 0, so its bit pattern plus one */
    memcpy(&b, &f, sizeof b);
    b += (uint32_t)((double)f < x);
    memcpy(&f, &b, sizeof f);
    f = sqrtf(f);
    memcpy(&b, &f, sizeof b);
    b += 1;
    memcpy(&f, &b, sizeof f);
    return f;
}

/* Starts loading a particle's row (both lines it may straddle) into L2, not L1: the batches
 * drawn ahead would crowd L1 (bench_dsmc at 10^6: -9 % per collision against a prefetch to L1). */
static inline void prefetch_row(const double *a)
{
    __builtin_prefetch(a, 0, 2), __builtin_prefetch(a + RG_DSMC_STRIDE - 1, 0, 2);
}

/* A particle whose new bound b exceeds T₀ must be in the fast list (level 1 covers its rate above
 * T₀); one that slows down stays in it until the next maintenance pass, kept with probability 0. */
static inline void note_fast(rg_dsmc_system *sys, uint32_t k, float b)
{
    if (b > sys->t0 && !sys->in_fast[k]) {
        sys->in_fast[k] = 1;
        sys->fast[sys->nfast++] = k;
    }
}

/* After a collision: 1 when the list has fewer than 2 free slots (the next collision could need
 * them) and may still grow. */
static inline int fast_list_full(const rg_dsmc_system *sys)
{
    return sys->nfast + 2 > sys->fast_cap && (int64_t)sys->fast_cap < sys->n;
}

/* Whether a collision ended with W to change. */
static inline int majorant_changes(const rg_dsmc_system *sys, double m)
{
    return m > sys->smax || fast_list_full(sys);
}

/* Bits 0..k−1. */
static inline uint64_t below(int k)
{
    return k >= 64 ? ~UINT64_C(0) : (UINT64_C(1) << k) - 1;
}

/* Where a pass starting at candidate pos ends: the whole batch, except in small systems, where
 * most passes end early at a shared particle and testing far ahead would be wasted. */
#define RG_DSMC_SMALL 8192

/* The SIMD path collides up to this many independent pairs at once (chains of 8). */
#define RG_DSMC_LANES 32
static inline int pass_end(const rg_dsmc_system *sys, int pos)
{
    int end = RG_DSMC_BATCH;
    if (sys->n < RG_DSMC_SMALL && (pos & ~(RG_RNG_LANES - 1)) + 32 < end)
        end = (pos & ~(RG_RNG_LANES - 1)) + 32;
    return end;
}

/* A candidate that drew an empty slot is tested again after any collision that could have
 * filled its slot: each collision adds at most two particles to the list, so slot σ at position
 * q is safe when σ ≥ nfast + 2 × (accepted candidates before q). Returns those to wait. */
static inline uint64_t empty_slot_waits(const rg_dsmc_system *sys, uint64_t empty,
                                        const uint32_t *slot, uint64_t acc)
{
    uint64_t wait = 0;
    for (; empty; empty &= empty - 1) {
        int q = __builtin_ctzll(empty);
        uint64_t before = (uint64_t)__builtin_popcountll(acc & ((UINT64_C(1) << q) - 1));
        wait |= (uint64_t)((uint64_t)slot[q] < (uint64_t)sys->nfast + 2 * before) << q;
    }
    return wait;
}

/* The implementations of the passes (dsmc_portable.c, dsmc_avx512.c): same arguments, same
 * decisions, same bits. */
typedef int (*dsmc_pass_fn)(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                            const rg_dsmc_batch *b, int pos, uint64_t room, int *pos_out,
                            uint64_t *epoch);
typedef struct {
    void (*draw_batch)(rg_dsmc_system *sys, rg_dsmc_batch *b);
    void (*fill_dirs)(rg_dsmc_system *sys);
    dsmc_pass_fn collision_pass; /* one pass of candidates over a batch */
    double (*maintenance_sums)(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES]);
    uint32_t (*fast_list)(rg_dsmc_system *sys);
} dsmc_ops;

/* An implementation's table from its functions' suffix (draw_batch_portable, …). */
#define DSMC_OPS(suffix)                                                                           \
    {                                                                                              \
        .draw_batch = draw_batch_##suffix, .fill_dirs = fill_dirs_##suffix,                        \
        .collision_pass = collision_pass_##suffix,                                                 \
        .maintenance_sums = maintenance_sums_##suffix, .fast_list = fast_list_##suffix,            \
    }

extern const dsmc_ops dsmc_portable;
#ifdef RG_HAVE_AVX512_PATH
extern const dsmc_ops dsmc_avx512;
extern const dsmc_ops dsmc_avx2;
#endif

/* The one place a system's path is chosen: sys->simd is set by rg_dsmc_system_alloc from the
 * CPU (and may be cleared by a caller that wants the portable path). */
static inline const dsmc_ops *dsmc_ops_of(const rg_dsmc_system *sys)
{
#ifdef RG_HAVE_AVX512_PATH
    if (sys->simd == RG_DSMC_AVX512)
        return &dsmc_avx512;
    if (sys->simd == RG_DSMC_AVX2)
        return &dsmc_avx2;
#endif
    (void)sys;
    return &dsmc_portable;
}

/* Across modules (see where each is defined). */
void dsmc_candidates_from_bits(rg_dsmc_system *sys, rg_dsmc_batch *b, int g, const uint64_t *a,
                               const uint64_t *u, const uint64_t *r);
void dsmc_ensure_dirs(rg_dsmc_system *sys, int need);
void dsmc_prefetch_batch(const rg_dsmc_system *sys, const rg_dsmc_batch *b);
int dsmc_change_majorant(rg_dsmc_system *sys, double m, uint64_t *epoch);
void dsmc_set_majorant(rg_dsmc_system *sys);
void dsmc_advance_tau(rg_dsmc_system *sys, double T_t);
#ifdef RG_HAVE_AVX512_PATH
/* The AVX2 path's passes that are dsmc_portable.c's code compiled for AVX2. */
int dsmc_collision_pass_avx2(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                             const rg_dsmc_batch *b, int pos, uint64_t room, int *pos_out,
                             uint64_t *epoch);
uint32_t dsmc_fast_list_avx2(rg_dsmc_system *sys);
double dsmc_maintenance_sums_avx2(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES]);
#endif
void dsmc_measure_scaled(const rg_dsmc_system *sys, rg_moments *m, rg_histogram *hc,
                         rg_histogram *hw);

#endif
