/* dsmc.c — see dsmc.h. */
#include "dsmc.h"

#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

/* The memory cap in params.c counts the recorded samples with this size. */
_Static_assert(RG_DSMC_NQ * sizeof(double) == (size_t)RG_DSMC_BYTES_PER_SAMPLE,
               "RG_DSMC_BYTES_PER_SAMPLE must match the quantities recorded per sample");
/* ... and the particles with this size: the state, the speed bound, a slot of the fast list and
 * its flag. */
_Static_assert(RG_DSMC_STRIDE * sizeof(double) + sizeof(float) + sizeof(uint32_t) +
                       sizeof(uint8_t) ==
                   (size_t)RG_DSMC_BYTES_PER_PARTICLE,
               "RG_DSMC_BYTES_PER_PARTICLE must match the particle layout");

const char *const rg_dsmc_quantity_names[RG_DSMC_NQ] = {
    "theta", "a20", "a02", "a11", "a00_1", "T_t", "T_r", "c6", "w6", "c8", "w8", "tau",
    "ln_T_t", "ln_T_r", "candidates"};

/* ---------------------------------------------------------------- one replica */

/* Systems from this size on prefetch the particles of the batches drawn ahead (measured with
 * bench_dsmc: a 25 % gain at 10^6 particles, a small loss at 10^5). */
#define RG_DSMC_PREFETCH_FROM ((int64_t)1 << 18)

/* T₀ in units of √T_t, set at every maintenance pass. For a Maxwellian, W/n = T₀ + C₁/n (s_max −
 * T₀) is near its minimum here (≈ 10 % of the particles are above T₀); it only has to be
 * reasonable, the scheme is exact for any T₀. */
#define RG_DSMC_T0_SPEEDS 2.5

/* max without a libm call (fmax is an out-of-line call at -O2, and NaN cannot occur here). */
static inline double dmax(double a, double b)
{
    return a > b ? a : b;
}

#if defined(__x86_64__) && defined(__GNUC__)
#define RG_HAVE_AVX512_PATH 1
#endif

/* The sums of a maintenance pass (Σv_x, Σv_y, Σv_z, Σ|v|², Σ|ω|²), each accumulated in 8 lanes
 * (particle k in lane k mod 8) so that both paths add in the same order. */
enum { SUM_VX, SUM_VY, SUM_VZ, SUM_V2, SUM_W2, SUM_N };

int rg_dsmc_simd_available(void)
{
#ifdef RG_HAVE_AVX512_PATH
    /* (libgcc's constructor has filled in the CPU model before main: no __builtin_cpu_init,
     * which would write it again from every worker thread) */
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
#else
    return 0;
#endif
}

rg_status rg_dsmc_system_alloc(rg_dsmc_system *sys, int64_t n, rg_error *err)
{
    memset(sys, 0, sizeof *sys);
    if (n < 2 || n > (int64_t)UINT32_MAX)
        return rg_fail(err, RG_EINVAL, "particles", "particles must be in [2, 2^32), got %lld",
                       (long long)n);
    /* 2 MiB alignment lets the kernel back large systems with huge pages (fewer TLB misses
     * on the random accesses). The speed bounds follow the particles. */
    size_t pbytes = ((size_t)n * RG_DSMC_STRIDE * sizeof(double) + 63) / 64 * 64;
    size_t sbytes = ((size_t)n * sizeof(float) + 63) / 64 * 64;
    size_t fbytes = ((size_t)n * sizeof(uint32_t) + 63) / 64 * 64;
    size_t bytes = pbytes + sbytes + fbytes + (size_t)n + 3;
    size_t align = bytes >= ((size_t)4 << 20) ? ((size_t)2 << 20) : 64;
    bytes = (bytes + align - 1) / align * align;
    sys->mem = aligned_alloc(align, bytes);
    if (sys->mem == NULL)
        return rg_fail(err, RG_ENOMEM, "particles", "out of memory for %lld particles",
                       (long long)n);
#ifdef MADV_HUGEPAGE
    if (align > 64)
        madvise(sys->mem, bytes, MADV_HUGEPAGE); /* advice only: failure changes nothing */
#endif
    sys->n = n;
    sys->p = sys->mem;
    sys->v = sys->p;
    sys->w = sys->p + 3;
    sys->s = (float *)((char *)sys->mem + pbytes);
    sys->fast = (uint32_t *)((char *)sys->mem + pbytes + sbytes);
    sys->in_fast = (uint8_t *)sys->mem + pbytes + sbytes + fbytes;
    memset(sys->in_fast, 0, (size_t)n + 3);
    sys->simd = rg_dsmc_simd_available();
    return RG_OK;
}

void rg_dsmc_system_free(rg_dsmc_system *sys)
{
    free(sys->mem);
    sys->mem = NULL;
    sys->p = sys->v = sys->w = NULL;
    sys->s = NULL;
    sys->fast = NULL;
    sys->in_fast = NULL;
}

/* A pair of independent standard normal deviates (Marsaglia's polar method; setup only). */
static void gauss2(rg_rng *r, double *a, double *b)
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

/* Eight candidates from three lane draws: a gives i uniform in [0, n) and j uniform in [0, n−1)
 * by Lemire's exact multiply-shift on its two 32-bit halves (a rejected half, probability
 * < n/2^32, is redrawn from sys->fix); u and r, uniform in [0, 1), are the two acceptance
 * variates (r is kept squared). The SIMD draw computes the same values and calls this
 * for a group with a rejected half, so the fix stream is consumed in the same order. */
static void candidates_from_bits(rg_dsmc_system *sys, rg_dsmc_batch *b, int g, const uint64_t *a,
                                 const uint64_t *u, const uint64_t *r)
{
    uint64_t n = (uint64_t)sys->n;
    for (int l = 0; l < RG_RNG_LANES; l++) {
        uint64_t m1 = (a[l] >> 32) * n, m2 = (a[l] & 0xffffffffu) * (n - 1);
        while (__builtin_expect((uint32_t)m1 < sys->lemire_t1, 0))
            m1 = (rg_rng_next(&sys->fix) >> 32) * n;
        while (__builtin_expect((uint32_t)m2 < sys->lemire_t2, 0))
            m2 = (rg_rng_next(&sys->fix) >> 32) * (n - 1);
        b->i[g + l] = (uint32_t)(m1 >> 32), b->j[g + l] = (uint32_t)(m2 >> 32);
        b->u[g + l] = rg_unit52(u[l]);
        double x = rg_unit52(r[l]);
        b->r2[g + l] = x * x;
    }
}

/* Starts loading a particle's row (both lines it may straddle) into L2, not L1: the batches
 * drawn ahead would crowd L1 (bench_dsmc at 10^6: -9 % per collision against a prefetch to L1). */
static inline void prefetch_row(const double *a)
{
    __builtin_prefetch(a, 0, 2), __builtin_prefetch(a + RG_DSMC_STRIDE - 1, 0, 2);
}

/* Starts loading what the batch will need: the speed bounds of all its particles, and the
 * particles of the candidates whose first test passes with today's bounds (most still will). */
static void prefetch_batch(const rg_dsmc_system *sys, const rg_dsmc_batch *b)
{
    if (sys->n < RG_DSMC_PREFETCH_FROM)
        return;
    for (int l = 0; l < RG_DSMC_BATCH; l++) {
        uint32_t i = b->i[l], j = b->j[l] + (b->j[l] >= i);
        __builtin_prefetch(sys->s + j);
        /* Branch-free (the guess is a coin flip for the predictor): a candidate not expected
         * to pass level 0's test prefetches particle 0, which is as good as nothing. */
        size_t keep = b->u[l] * sys->wtot - sys->w1 < (double)sys->n * (double)sys->s[i];
        const double *a = sys->p + keep * RG_DSMC_STRIDE * i,
                     *c = sys->p + keep * RG_DSMC_STRIDE * j;
        prefetch_row(a), prefetch_row(c);
    }
}

/* A batch is RG_DSMC_BATCH / 8 groups of eight candidates, group by group. */
static void draw_batch_scalar(rg_dsmc_system *sys, rg_dsmc_batch *b)
{
    for (int g = 0; g < RG_DSMC_BATCH; g += RG_RNG_LANES) {
        uint64_t a[RG_RNG_LANES], u[RG_RNG_LANES], r[RG_RNG_LANES];
        rg_rng_lanes_next(&sys->cand, a);
        rg_rng_lanes_next(&sys->cand, u);
        rg_rng_lanes_next(&sys->cand, r);
        candidates_from_bits(sys, b, g, a, u, r);
    }
    prefetch_batch(sys, b);
}

/* The unit vectors, uniform on the sphere (Marsaglia 1972), are one sequence consumed in order:
 * each refill step turns two lane draws into 8 trial points of the square and appends, in lane
 * order, those inside the disc. ensure_dirs keeps at least `need` (≤ RG_DSMC_EBUF) unused
 * vectors; when and how often it refills does not change the sequence. */
static void fill_dirs_scalar(rg_dsmc_system *sys)
{
    int k = sys->ebuf_len;
    while (k < RG_DSMC_EBUF) {
        uint64_t X[RG_RNG_LANES], Y[RG_RNG_LANES];
        rg_rng_lanes_next(&sys->dir, X);
        rg_rng_lanes_next(&sys->dir, Y);
        for (int l = 0; l < RG_RNG_LANES; l++) {
            double x = rg_sym52(X[l]), y = rg_sym52(Y[l]);
            double q = x * x + y * y;
            double f = 2.0 * sqrt(fabs(1.0 - q)); /* fabs: a rejected trial must not give a NaN */
            /* Branch-free: every trial is written and kept only when inside (q < 1). */
            sys->ex[k] = x * f, sys->ey[k] = y * f, sys->ez[k] = 1.0 - 2.0 * q;
            k += q < 1.0;
        }
    }
    sys->ebuf_len = k;
}

/* W and what follows from it, for the current s_max, T₀ and C₁. */
static void set_majorant(rg_dsmc_system *sys)
{
    double n = (double)sys->n;
    sys->d1 = sys->smax - (double)sys->t0; /* ≥ 0: T₀ ≤ s_max when set, and s_max only grows */
    sys->inv_d1 = sys->d1 > 0.0 ? 1.0 / sys->d1 : 0.0;
    sys->w1 = (double)sys->fast_cap * sys->d1;
    sys->wtot = n * (double)sys->t0 + sys->w1;
    sys->inv_gmax = sys->wtot > 0.0 ? 0.5 * n / sys->wtot : 0.0;
}

#ifdef RG_HAVE_AVX512_PATH
static void draw_batch_simd(rg_dsmc_system *sys, rg_dsmc_batch *b);
static void fill_dirs_simd(rg_dsmc_system *sys);
#endif

static void draw_batch(rg_dsmc_system *sys, rg_dsmc_batch *b)
{
#ifdef RG_HAVE_AVX512_PATH
    if (sys->simd) {
        draw_batch_simd(sys, b);
        return;
    }
#endif
    draw_batch_scalar(sys, b);
}

static void ensure_dirs(rg_dsmc_system *sys, int need)
{
    int left = sys->ebuf_len - sys->ebuf_pos;
    if (left >= need)
        return;
    memmove(sys->ex, sys->ex + sys->ebuf_pos, (size_t)left * sizeof(double));
    memmove(sys->ey, sys->ey + sys->ebuf_pos, (size_t)left * sizeof(double));
    memmove(sys->ez, sys->ez + sys->ebuf_pos, (size_t)left * sizeof(double));
    sys->ebuf_len = left;
    sys->ebuf_pos = 0;
#ifdef RG_HAVE_AVX512_PATH
    if (sys->simd) {
        fill_dirs_simd(sys);
        return;
    }
#endif
    fill_dirs_scalar(sys);
}

rg_status rg_dsmc_system_init(rg_dsmc_system *sys, double alpha, double beta, double kappa,
                              double theta0, const rg_rng *rng, rg_error *err)
{
    rg_status s = rg_collision_init(&sys->coeffs, alpha, beta, kappa, err);
    if (s != RG_OK)
        return s;
    if (!(theta0 > 0.0 && isfinite(theta0)))
        return rg_fail(err, RG_EINVAL, "theta0", "theta0 must be > 0, got %.17g", theta0);
    sys->rng = *rng;
    int64_t n = sys->n;
    double *p = sys->p;
    /* Two-temperature Maxwellian: v ~ N(0, T_t = 1), ω ~ N(0, T_r/I) with I = κ/4. */
    for (int64_t i = 0; i < n; i++) {
        /* Drawing 10^7 particles takes about a second: let a cancel through. */
        if ((i & 0xffff) == 0 && sys->cancel && __atomic_load_n(sys->cancel, __ATOMIC_RELAXED))
            return rg_fail(err, RG_ECANCELLED, "", "cancelled while drawing the initial state");
        double g[6];
        gauss2(&sys->rng, &g[0], &g[1]);
        gauss2(&sys->rng, &g[2], &g[3]);
        gauss2(&sys->rng, &g[4], &g[5]);
        double *a = p + RG_DSMC_STRIDE * i;
        a[0] = g[0], a[1] = g[1], a[2] = g[2];
        a[3] = g[3], a[4] = g[4], a[5] = g[5];
    }
    /* Remove the sample's mean velocity and scale to T_t = 1, T_r = θ0 exactly, so that the
     * initial state has the job's temperatures without sampling noise. */
    rg_moments m;
    rg_moments_compute(sys->v, sys->w, RG_DSMC_STRIDE, (size_t)n, kappa, &m, NULL, NULL);
    double fv = 1.0 / sqrt(m.T_t), fw = sqrt(theta0 / m.T_r);
    for (int64_t i = 0; i < n; i++) {
        double *a = p + RG_DSMC_STRIDE * i;
        for (int d = 0; d < 3; d++) {
            a[d] = (a[d] - m.u[d]) * fv;
            a[3 + d] *= fw;
        }
    }
    sys->collisions = sys->candidates = 0;
    sys->broken = 0;
    sys->inv_g_sum = 0.0;
    sys->tau = 0.0;
    sys->sqrtT_last = 0.0;
    sys->scale_exp = sys->scale_exp_w = 0;
    if (sys->rescale_below <= 0.0)
        sys->rescale_below = RG_DSMC_RESCALE_BELOW;
    sys->max_mean_rel = 0.0;
    rg_dsmc_maintain(sys);
    sys->max_mean_rel = 0.0; /* the initial subtraction above is not a momentum drift */
    /* The collision streams: the initial state's generator jumped 1…8 times (candidates),
     * 9…16 (unit vectors), 17 (index redraws); the initial draws above use far fewer than
     * 2^128 of its own values. */
    rg_rng_lanes_init(&sys->cand, rng, 1);
    rg_rng_lanes_init(&sys->dir, rng, 1 + RG_RNG_LANES);
    sys->fix = *rng;
    for (int k = 0; k < 1 + 2 * RG_RNG_LANES; k++)
        rg_rng_jump(&sys->fix);
    uint32_t n32 = (uint32_t)n;
    sys->lemire_t1 = (uint32_t)(-n32) % n32;
    sys->lemire_t2 = (uint32_t)(-(n32 - 1)) % (n32 - 1);
    for (int k = 0; k < RG_DSMC_AHEAD; k++)
        draw_batch(sys, &sys->ring[k]);
    sys->ring_cur = 0;
    sys->ring_pos = 0;
    sys->ebuf_len = sys->ebuf_pos = 0;
    ensure_dirs(sys, RG_RNG_LANES);
    return RG_OK;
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

/* The accepted collision of pair (i, j): σ̂ with density ∝ (ĝ·σ̂) on the hemisphere around ĝ is
 * the direction of ĝ + e with e uniform on the unit sphere (a sphere through the origin seen
 * from the origin). Updates the two speed bounds and returns the larger. The reference for the
 * SIMD path's collide8. */
static inline double collide_pair(rg_dsmc_system *sys, const rg_collision_coeffs *co, uint32_t i,
                                  uint32_t j)
{
    double *v1 = sys->p + (size_t)RG_DSMC_STRIDE * i, *v2 = sys->p + (size_t)RG_DSMC_STRIDE * j;
    double g0 = v1[0] - v2[0], g1 = v1[1] - v2[1], g2 = v1[2] - v2[2];
    double gabs = sqrt(g0 * g0 + g1 * g1 + g2 * g2);
    ensure_dirs(sys, 1);
    int k = sys->ebuf_pos++;
    double s[3] = {g0 + gabs * sys->ex[k], g1 + gabs * sys->ey[k], g2 + gabs * sys->ez[k]};
    double ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    double is = 1.0 / sqrt(dmax(ss, 1e-300)); /* ss = 0 only for e = −ĝ exactly */
    s[0] *= is, s[1] *= is, s[2] *= is;
    rg_collide(co, s, v1, v1 + 3, v2, v2 + 3);
    float b1 = speed_bound(v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2]);
    float b2 = speed_bound(v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2]);
    sys->s[i] = b1, sys->s[j] = b2;
    note_fast(sys, i, b1);
    note_fast(sys, j, b2);
    return dmax((double)b1, (double)b2);
}

/* Moves to the next batch when the current one is used up, drawing a new one in its place. */
static inline rg_dsmc_batch *current_batch(rg_dsmc_system *sys)
{
    if (sys->ring_pos == RG_DSMC_BATCH) {
        draw_batch(sys, &sys->ring[sys->ring_cur]);
        sys->ring_cur = (sys->ring_cur + 1) % RG_DSMC_AHEAD;
        sys->ring_pos = 0;
    }
    return &sys->ring[sys->ring_cur];
}

/* Changes W after a collision (rare): raises s_max to the new bound m when above it, and adds
 * slots to a full fast list. *epoch candidates were drawn against the old W: their weight goes
 * into the τ sum now. Returns 0 when the new bound is not finite (the run is broken). */
static int change_majorant(rg_dsmc_system *sys, double m, uint64_t *epoch)
{
    sys->inv_g_sum += (double)*epoch * sys->inv_gmax;
    *epoch = 0;
    if (!(m <= DBL_MAX)) { /* an infinite bound rejects all */
        sys->broken = 1;
        return 0;
    }
    if (m > sys->smax)
        sys->smax = m;
    if (fast_list_full(sys)) {
        uint64_t grow = sys->fast_cap / 2 > 64 ? sys->fast_cap / 2 : 64,
                 cap = (uint64_t)sys->fast_cap + grow;
        sys->fast_cap = (uint32_t)(cap < (uint64_t)sys->n ? cap : (uint64_t)sys->n);
    }
    set_majorant(sys);
    return 1;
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

/* The first test of candidate k (dsmc.h): y = u W chooses level 1 when below W₁, and then the
 * slot ⌊y/d1⌋, whose particle is kept when the rest y − slot d1 is below s_i − T₀ (empty slots
 * keep nothing); level 0 keeps particle b->i[k] when y − W₁ < n s_i. Returns whether i is kept;
 * sets the pair it settled on, and for an empty slot *slot (else UINT32_MAX). The SIMD path's
 * test_batch does the same arithmetic lane by lane. */
static inline int first_test(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int k,
                             uint32_t *ri, uint32_t *rj, uint32_t *slot_out, int *bad)
{
    double y = b->u[k] * sys->wtot, si = 0.0;
    uint32_t i = b->i[k];
    int keep = 0;
    *slot_out = UINT32_MAX;
    if (y < sys->w1) {
        uint32_t slot = (uint32_t)(y * sys->inv_d1);
        if (slot > sys->fast_cap - 1)
            slot = sys->fast_cap - 1; /* y just below W₁, rounded up */
        if (slot < sys->nfast) {
            i = sys->fast[slot];
            si = (double)sys->s[i];
            keep = dmax(y - (double)slot * sys->d1, 0.0) < si - (double)sys->t0;
        } else {
            *slot_out = slot;
        }
    } else {
        si = (double)sys->s[i];
        keep = y - sys->w1 < (double)sys->n * si;
    }
    *bad = !(si <= FLT_MAX);
    uint32_t j = b->j[k];
    *ri = i, *rj = j + (j >= i);
    return keep;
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

/* The scalar path: for each candidate, the first test above, then the pair test |g|² > r²
 * (s_i + s_j)² (the pair is then accepted with probability |g|/(s_i + s_j) ≤ 1), see dsmc.h,
 * each candidate against the state the earlier ones left. The first test of a pass's
 * candidates is done for all of them without branches on its outcome (it reads only the bounds
 * and the list), and redone for the later ones whenever a collision changes what it reads. */
static uint64_t first_tests(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int from, int end,
                            uint32_t *ri, uint32_t *rj, uint32_t *slot, uint64_t *empty,
                            uint64_t *bad)
{
    uint64_t f = 0, bd = 0, em = 0;
    for (int k = from; k < end; k++) {
        int bk;
        f |= (uint64_t)first_test(sys, b, k, ri + k, rj + k, slot + k, &bk) << k;
        bd |= (uint64_t)bk << k;
        em |= (uint64_t)(slot[k] != UINT32_MAX) << k;
    }
    *bad = bd;
    *empty = em;
    return f;
}

/* Whether particle x may be in the signature (no false negatives). */
#define RG_SIG_WORDS 64 /* 4096 bits of a hash of the particle index */

static inline int sig_has(const uint64_t sig[RG_SIG_WORDS], uint32_t x)
{
    return (int)((sig[(x >> 6) & (RG_SIG_WORDS - 1)] >> (x & 63)) & 1u);
}

/* One pass over candidates pos..end−1 of b (pass_end), the same decisions as simd_pass: both
 * tests for all of them without branches, then the accepted ones in order until one (or a
 * candidate before it) touches a particle that an earlier collision of the pass changed. */
static int scalar_pass(rg_dsmc_system *sys, const rg_collision_coeffs *co, const rg_dsmc_batch *b,
                       int pos, uint64_t room, int *pos_out, uint64_t *epoch)
{
    const double *p = sys->p;
    const int end = pass_end(sys, pos);
    uint32_t ri[RG_DSMC_BATCH], rj[RG_DSMC_BATCH], slot[RG_DSMC_BATCH];
    uint64_t bad, empty, acc = 0;
    uint64_t first = first_tests(sys, b, pos, end, ri, rj, slot, &empty, &bad);
    for (uint64_t f = first; f; f &= f - 1) {
        int k = __builtin_ctzll(f);
        uint32_t i = ri[k], j = rj[k];
        double si = sys->s[i], sj = sys->s[j];
        const double *a = p + (size_t)RG_DSMC_STRIDE * i, *c = p + (size_t)RG_DSMC_STRIDE * j;
        double g0 = a[0] - c[0], g1 = a[1] - c[1], g2 = a[2] - c[2];
        double gg = g0 * g0 + g1 * g1 + g2 * g2, lam = si + sj;
        acc |= (uint64_t)(gg > b->r2[k] * (lam * lam)) << k;
        bad |= (uint64_t)!(gg <= DBL_MAX && sj <= FLT_MAX) << k;
    }
    if (__builtin_expect(bad != 0, 0)) {
        sys->broken = 1; /* a non-finite speed or pair: stop rather than spin on it for ever */
        *pos_out = pos;
        return 0;
    }
    if (acc == 0) {
        *epoch += (uint64_t)(end - pos);
        *pos_out = end;
        return 0;
    }
    /* Which particles occur more than once among the pass's candidates (hashed, so a few
     * false alarms): only those can make a later candidate wait. */
    uint64_t once[RG_SIG_WORDS] = {0}, twice[RG_SIG_WORDS] = {0};
    for (int q = pos; q < end; q++) {
        uint32_t x[2] = {ri[q], rj[q]};
        for (int e = 0; e < 2; e++) {
            int w = (int)((x[e] >> 6) & (RG_SIG_WORDS - 1));
            uint64_t bit = UINT64_C(1) << (x[e] & 63);
            twice[w] |= once[w] & bit;
            once[w] |= bit;
        }
    }
    int nc = 0, last = pos;
    uint64_t wait = empty_slot_waits(sys, empty, slot, acc);
    for (uint64_t m = acc; m; m &= m - 1) {
        int k = __builtin_ctzll(m);
        if ((wait & ((UINT64_C(2) << k) - 1)) != 0)
            break; /* k waits, or a candidate before it does */
        uint32_t i = ri[k], j = rj[k];
        double smax_new = collide_pair(sys, co, i, j);
        nc++, last = k;
        if (__builtin_expect(majorant_changes(sys, smax_new), 0)) {
            *epoch += (uint64_t)(k + 1 - pos); /* candidates pos..k saw the old W */
            change_majorant(sys, smax_new, epoch);
            *pos_out = k + 1;
            return nc;
        }
        if ((uint64_t)nc == room)
            break;
        if (sig_has(twice, i) || sig_has(twice, j))
            for (int q = k + 1; q < end; q++)
                wait |= (uint64_t)((ri[q] == i) | (ri[q] == j) | (rj[q] == i) | (rj[q] == j))
                        << q;
    }
    int stop;
    if ((uint64_t)nc == room) {
        stop = last + 1;
    } else {
        uint64_t again = wait | (acc & (~UINT64_C(1) << last));
        stop = again ? __builtin_ctzll(again) : end;
    }
    *epoch += (uint64_t)(stop - pos);
    *pos_out = stop;
    return nc;
}

/* A pass of either path (scalar_pass, simd_pass): same arguments, same decisions. */
typedef int (*pass_fn)(rg_dsmc_system *sys, const rg_collision_coeffs *co, const rg_dsmc_batch *b,
                       int pos, uint64_t room, int *pos_out, uint64_t *epoch);

#ifdef RG_HAVE_AVX512_PATH
static int simd_pass(rg_dsmc_system *sys, const rg_collision_coeffs *co, const rg_dsmc_batch *b,
                     int pos, uint64_t room, int *pos_out, uint64_t *epoch);
#endif

void rg_dsmc_collide(rg_dsmc_system *sys, uint64_t count)
{
    pass_fn pass = scalar_pass;
#ifdef RG_HAVE_AVX512_PATH
    if (sys->simd)
        pass = simd_pass;
#endif
    const rg_collision_coeffs co = sys->coeffs;
    uint64_t done = 0, cand = 0, epoch = 0;
    unsigned passes = 0;
    while (done < count && !sys->broken) {
        const rg_dsmc_batch *b = current_batch(sys);
        int pos = sys->ring_pos, next;
        done += (uint64_t)pass(sys, &co, b, pos, count - done, &next, &epoch);
        cand += (uint64_t)(next - pos);
        sys->ring_pos = next;
        /* A cancel must get through whatever the acceptance is: every 2^10 passes (≤ 65536
         * candidates, well under a millisecond), not every so many collisions. */
        if ((++passes & 1023) == 0 && sys->cancel &&
            __atomic_load_n(sys->cancel, __ATOMIC_RELAXED))
            break;
    }
    sys->inv_g_sum += (double)epoch * sys->inv_gmax;
    sys->collisions += done;
    sys->candidates += cand;
}

/* ---------------------------------------------------------------- the AVX-512 path */
#ifdef RG_HAVE_AVX512_PATH
#include <immintrin.h>

#define RG_AVX512 __attribute__((target("avx512f,avx512dq,avx512vl,avx512bw,bmi,bmi2")))

/* xoshiro256++ on the 8 lanes of a generator, one lane per 64-bit element. */
RG_AVX512 static inline __m512i lanes_next(__m512i *s0, __m512i *s1, __m512i *s2, __m512i *s3)
{
    __m512i r = _mm512_add_epi64(_mm512_rol_epi64(_mm512_add_epi64(*s0, *s3), 23), *s0);
    __m512i t = _mm512_slli_epi64(*s1, 17);
    *s2 = _mm512_xor_si512(*s2, *s0);
    *s3 = _mm512_xor_si512(*s3, *s1);
    *s1 = _mm512_xor_si512(*s1, *s2);
    *s0 = _mm512_xor_si512(*s0, *s3);
    *s2 = _mm512_xor_si512(*s2, t);
    *s3 = _mm512_rol_epi64(*s3, 45);
    return r;
}

/* rg_unit52 (exponent 0x3ff, minus 1) and rg_sym52 (exponent 0x400, minus 3) on 8 lanes. */
RG_AVX512 static inline __m512d unit52(__m512i x, long long exponent_bits, double minus)
{
    __m512i m = _mm512_or_si512(_mm512_srli_epi64(x, 12), _mm512_set1_epi64(exponent_bits));
    return _mm512_sub_pd(_mm512_castsi512_pd(m), _mm512_set1_pd(minus));
}

/* Lane offsets of particles in doubles: RG_DSMC_STRIDE = 6 times the index. */
RG_AVX512 static inline __m512i offsets(__m256i idx)
{
    __m512i x = _mm512_cvtepu32_epi64(idx);
    return _mm512_add_epi64(_mm512_slli_epi64(x, 2), _mm512_slli_epi64(x, 1));
}

RG_AVX512 static void draw_batch_simd(rg_dsmc_system *sys, rg_dsmc_batch *b)
{
    uint64_t n = (uint64_t)sys->n;
    __m512i N = _mm512_set1_epi64((long long)n), N1 = _mm512_set1_epi64((long long)(n - 1));
    __m512i lo = _mm512_set1_epi64(0xffffffffLL);
    __m512i T1 = _mm512_set1_epi64(sys->lemire_t1), T2 = _mm512_set1_epi64(sys->lemire_t2);
    rg_rng_lanes *gen = &sys->cand;
    __m512i s0 = _mm512_loadu_si512(gen->s[0]), s1 = _mm512_loadu_si512(gen->s[1]),
            s2 = _mm512_loadu_si512(gen->s[2]), s3 = _mm512_loadu_si512(gen->s[3]);
    /* compress in registers, then a full store: the memory form of vcompress is slow */
    uint32_t pi[RG_DSMC_BATCH + RG_RNG_LANES], pj[RG_DSMC_BATCH + RG_RNG_LANES];
    int np = 0;
    for (int g = 0; g < RG_DSMC_BATCH; g += RG_RNG_LANES) {
        __m512i a = lanes_next(&s0, &s1, &s2, &s3), u = lanes_next(&s0, &s1, &s2, &s3),
                r = lanes_next(&s0, &s1, &s2, &s3);
        __m512i m1 = _mm512_mul_epu32(_mm512_srli_epi64(a, 32), N), m2 = _mm512_mul_epu32(a, N1);
        __mmask8 rej = _mm512_cmplt_epu64_mask(_mm512_and_si512(m1, lo), T1) |
                       _mm512_cmplt_epu64_mask(_mm512_and_si512(m2, lo), T2);
        if (__builtin_expect(rej != 0, 0)) {
            uint64_t A[RG_RNG_LANES], U[RG_RNG_LANES], R[RG_RNG_LANES];
            _mm512_storeu_si512(A, a), _mm512_storeu_si512(U, u), _mm512_storeu_si512(R, r);
            candidates_from_bits(sys, b, g, A, U, R);
            continue;
        }
        __m512i i = _mm512_srli_epi64(m1, 32), j = _mm512_srli_epi64(m2, 32);
        __m256i i32 = _mm512_cvtepi64_epi32(i), j32 = _mm512_cvtepi64_epi32(j);
        _mm256_storeu_si256((__m256i *)(b->i + g), i32);
        _mm256_storeu_si256((__m256i *)(b->j + g), j32);
        __m512d uu = unit52(u, 0x3ff0000000000000LL, 1.0);
        _mm512_storeu_pd(b->u + g, uu);
        __m512d x = unit52(r, 0x3ff0000000000000LL, 1.0);
        _mm512_storeu_pd(b->r2 + g, _mm512_mul_pd(x, x));
        /* Large systems: prefetch the particles of the candidates whose level-0 test passes
         * with today's bounds (most still will when the batch is used). Below a few MB the
         * particles are near enough that this costs more than it saves. */
        if (sys->n < RG_DSMC_PREFETCH_FROM)
            continue;
        __m512d si = _mm512_cvtps_pd(_mm256_i32gather_ps(sys->s, i32, 4));
        __m512d y0 = _mm512_sub_pd(_mm512_mul_pd(uu, _mm512_set1_pd(sys->wtot)), _mm512_set1_pd(sys->w1));
        __mmask8 guess = _mm512_cmp_pd_mask(y0, _mm512_mul_pd(_mm512_set1_pd((double)n), si), _CMP_LT_OQ);
        __m256i jj = _mm256_mask_add_epi32(j32, _mm256_cmpge_epu32_mask(j32, i32), j32, _mm256_set1_epi32(1));
        _mm256_storeu_si256((__m256i *)(pi + np), _mm256_maskz_compress_epi32(guess, i32));
        _mm256_storeu_si256((__m256i *)(pj + np), _mm256_maskz_compress_epi32(guess, jj));
        np += __builtin_popcount(guess);
    }
    _mm512_storeu_si512(gen->s[0], s0), _mm512_storeu_si512(gen->s[1], s1);
    _mm512_storeu_si512(gen->s[2], s2), _mm512_storeu_si512(gen->s[3], s3);
    for (int l = 0; l < np; l++) {
        const double *a = sys->p + (size_t)RG_DSMC_STRIDE * pi[l], *c = sys->p + (size_t)RG_DSMC_STRIDE * pj[l];
        prefetch_row(a), prefetch_row(c);
    }
}

RG_AVX512 static void fill_dirs_simd(rg_dsmc_system *sys)
{
    int k = sys->ebuf_len;
    __m512d one = _mm512_set1_pd(1.0), two = _mm512_set1_pd(2.0);
    rg_rng_lanes *gen = &sys->dir;
    __m512i s0 = _mm512_loadu_si512(gen->s[0]), s1 = _mm512_loadu_si512(gen->s[1]),
            s2 = _mm512_loadu_si512(gen->s[2]), s3 = _mm512_loadu_si512(gen->s[3]);
    while (k < RG_DSMC_EBUF) {
        __m512i X = lanes_next(&s0, &s1, &s2, &s3), Y = lanes_next(&s0, &s1, &s2, &s3);
        __m512d x = unit52(X, 0x4000000000000000LL, 3.0), y = unit52(Y, 0x4000000000000000LL, 3.0);
        __m512d q = _mm512_add_pd(_mm512_mul_pd(x, x), _mm512_mul_pd(y, y));
        __m512d f = _mm512_mul_pd(two, _mm512_sqrt_pd(_mm512_abs_pd(_mm512_sub_pd(one, q))));
        __mmask8 in = _mm512_cmp_pd_mask(q, one, _CMP_LT_OQ);
        _mm512_storeu_pd(sys->ex + k, _mm512_maskz_compress_pd(in, _mm512_mul_pd(x, f)));
        _mm512_storeu_pd(sys->ey + k, _mm512_maskz_compress_pd(in, _mm512_mul_pd(y, f)));
        _mm512_storeu_pd(sys->ez + k, _mm512_maskz_compress_pd(in, _mm512_sub_pd(one, _mm512_mul_pd(two, q))));
        k += __builtin_popcount(in);
    }
    _mm512_storeu_si512(gen->s[0], s0), _mm512_storeu_si512(gen->s[1], s1);
    _mm512_storeu_si512(gen->s[2], s2), _mm512_storeu_si512(gen->s[3], s3);
    sys->ebuf_len = k;
}

/* a·b + c·d + e·f in the scalar code's order ((a·b + c·d) + e·f), without contraction. */
RG_AVX512 static inline __m512d dot3(__m512d a, __m512d b, __m512d c, __m512d d, __m512d e,
                                     __m512d f)
{
    return _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(a, b), _mm512_mul_pd(c, d)),
                         _mm512_mul_pd(e, f));
}

/* speed_bound of two sets of 8 lanes at once: the conversion rounds towards +∞. */
RG_AVX512 static inline void speed_bound16(__m512d va, __m512d vb, __m256 *ba, __m256 *bb)
{
    const __m512d lift = _mm512_set1_pd(1.0 + 0x1p-40);
    __m256 fa = _mm512_cvt_roundpd_ps(_mm512_mul_pd(va, lift), _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC),
           fb = _mm512_cvt_roundpd_ps(_mm512_mul_pd(vb, lift), _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC);
    __m512 r = _mm512_sqrt_ps(_mm512_insertf32x8(_mm512_castps256_ps512(fa), fb, 1));
    r = _mm512_castsi512_ps(_mm512_add_epi32(_mm512_castps_si512(r), _mm512_set1_epi32(1)));
    *ba = _mm512_castps512_ps256(r);
    *bb = _mm512_extractf32x8_ps(r, 1);
}

/* Both tests of candidates pos..end−1 of b, lane by lane first_test's arithmetic and then the
 * pair test: bit k of *acc set when candidate k is accepted, of *bad when it met a non-finite
 * bound or |g|², of *empty when it drew an empty slot (slot[k]); ri, rj get the pairs. The first
 * test reads only the bounds and the list; the ≈ 50 % that pass are packed into lanes for the
 * pair test, so that only they load particles. */
RG_AVX512 static inline void test_batch(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int pos,
                                        int end, uint64_t *acc, uint64_t *bad, uint32_t *ri,
                                        uint32_t *rj, uint32_t *slot, uint64_t *empty)
{
    const double *p = sys->p;
    uint64_t first = 0, bd = 0, em = 0;
    int c = 0;
    uint32_t ci[RG_DSMC_BATCH + RG_RNG_LANES], cj[RG_DSMC_BATCH + RG_RNG_LANES];
    double csi[RG_DSMC_BATCH + RG_RNG_LANES], cr2[RG_DSMC_BATCH + RG_RNG_LANES];
    const __m512d W = _mm512_set1_pd(sys->wtot), W1 = _mm512_set1_pd(sys->w1),
                  ID1 = _mm512_set1_pd(sys->inv_d1), D1 = _mm512_set1_pd(sys->d1),
                  ND = _mm512_set1_pd((double)sys->n), T0 = _mm512_set1_pd((double)sys->t0),
                  big = _mm512_set1_pd(FLT_MAX), zd = _mm512_setzero_pd();
    const __m256i CAP1 = _mm256_set1_epi32((int)(sys->fast_cap - 1)),
                  NF = _mm256_set1_epi32((int)sys->nfast), one = _mm256_set1_epi32(1);
    /* Two loops, so that the gathers of one do not wait for those of the other: the levels, the
     * list's particles and level 0's bounds first, then level 1's bounds and the tests. */
    const int g0 = pos & ~(RG_RNG_LANES - 1);
    float sb[RG_DSMC_BATCH];
    __mmask8 lv1m[RG_DSMC_BATCH / RG_RNG_LANES], usedm[RG_DSMC_BATCH / RG_RNG_LANES];
    for (int g = g0; g < end; g += RG_RNG_LANES) {
        __m256i I = _mm256_loadu_si256((const __m256i *)(b->i + g));
        __m512d y = _mm512_mul_pd(_mm512_loadu_pd(b->u + g), W);
        __mmask8 lv1 = _mm512_cmp_pd_mask(y, W1, _CMP_LT_OQ);
        __m256i sl = _mm256_min_epu32(_mm512_cvttpd_epu32(_mm512_mul_pd(y, ID1)), CAP1);
        __mmask8 used = lv1 & _mm256_cmplt_epu32_mask(sl, NF);
        _mm256_storeu_ps(sb + g, _mm256_mmask_i32gather_ps(_mm256_setzero_ps(), (__mmask8)~lv1, I, sys->s, 4));
        _mm256_storeu_si256((__m256i *)(ri + g), _mm256_mmask_i32gather_epi32(I, used, sl, (const int *)sys->fast, 4));
        _mm256_storeu_si256((__m256i *)(slot + g), sl);
        lv1m[g / RG_RNG_LANES] = lv1, usedm[g / RG_RNG_LANES] = used;
    }
    for (int g = g0; g < end; g += RG_RNG_LANES) {
        __mmask8 lv1 = lv1m[g / RG_RNG_LANES], used = usedm[g / RG_RNG_LANES],
                 e = lv1 & (__mmask8)~used;
        __m256i I = _mm256_loadu_si256((const __m256i *)(ri + g)),
                J = _mm256_loadu_si256((const __m256i *)(b->j + g)),
                sl = _mm256_loadu_si256((const __m256i *)(slot + g));
        __m512d y = _mm512_mul_pd(_mm512_loadu_pd(b->u + g), W);
        __m512d si = _mm512_cvtps_pd(_mm256_mmask_i32gather_ps(_mm256_loadu_ps(sb + g), used, I, sys->s, 4));
        __m512d rest = _mm512_max_pd(_mm512_sub_pd(y, _mm512_mul_pd(_mm512_cvtepu32_pd(sl), D1)), zd);
        __mmask8 k1 = _mm512_cmp_pd_mask(rest, _mm512_sub_pd(si, T0), _CMP_LT_OQ),
                 k0 = _mm512_cmp_pd_mask(_mm512_sub_pd(y, W1), _mm512_mul_pd(ND, si), _CMP_LT_OQ);
        __mmask8 f = (used & k1) | ((__mmask8)~lv1 & k0);
        J = _mm256_mask_add_epi32(J, _mm256_cmpge_epu32_mask(J, I), J, one);
        _mm256_storeu_si256((__m256i *)(rj + g), J);
        bd |= (uint64_t)_mm512_cmp_pd_mask(si, big, _CMP_NLE_UQ) << g;
        __mmask8 live = (__mmask8)(0xffu << (pos > g ? pos - g : 0));
        f &= live;
        em |= (uint64_t)(e & live) << g;
        first |= (uint64_t)f << g;
        _mm256_storeu_si256((__m256i *)(ci + c), _mm256_maskz_compress_epi32(f, I));
        _mm256_storeu_si256((__m256i *)(cj + c), _mm256_maskz_compress_epi32(f, J));
        _mm512_storeu_pd(csi + c, _mm512_maskz_compress_pd(f, si));
        _mm512_storeu_pd(cr2 + c, _mm512_maskz_compress_pd(f, _mm512_loadu_pd(b->r2 + g)));
        c += __builtin_popcount(f);
    }
    uint64_t pass = 0;
    __m512d z = _mm512_setzero_pd();
    for (int h = 0; h < c; h += RG_RNG_LANES) {
        __mmask8 m = c - h >= RG_RNG_LANES ? 0xff : (__mmask8)((1u << (c - h)) - 1u);
        __m256i I = _mm256_maskz_loadu_epi32(m, ci + h), J = _mm256_maskz_loadu_epi32(m, cj + h);
        __m512d sj = _mm512_cvtps_pd(_mm256_mmask_i32gather_ps(_mm256_setzero_ps(), m, J, sys->s, 4));
        __m512i ii = offsets(I), jj = offsets(J);
        __m512d g0 = _mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, ii, p, 8),
                                   _mm512_mask_i64gather_pd(z, m, jj, p, 8));
        __m512d g1 = _mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, ii, p + 1, 8),
                                   _mm512_mask_i64gather_pd(z, m, jj, p + 1, 8));
        __m512d g2 = _mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, ii, p + 2, 8),
                                   _mm512_mask_i64gather_pd(z, m, jj, p + 2, 8));
        __m512d gg = dot3(g0, g0, g1, g1, g2, g2);
        __m512d lam = _mm512_add_pd(_mm512_maskz_loadu_pd(m, csi + h), sj);
        __m512d thr = _mm512_mul_pd(_mm512_maskz_loadu_pd(m, cr2 + h), _mm512_mul_pd(lam, lam));
        uint64_t nb = _mm512_mask_cmp_pd_mask(m, gg, _mm512_set1_pd(DBL_MAX), _CMP_NLE_UQ) |
                      _mm512_mask_cmp_pd_mask(m, sj, big, _CMP_NLE_UQ);
        bd |= _pdep_u64(nb << h, first);
        pass |= (uint64_t)_mm512_mask_cmp_pd_mask(m, gg, thr, _CMP_GT_OQ) << h;
    }
    *acc = _pdep_u64(pass, first);
    *bad = bd;
    *empty = em;
}

/* The collisions of the 8 pairs li[l], lj[l] of the lanes in pm (distinct particles), lane by
 * lane the arithmetic of collide_pair with the unit vectors ex..ez[ep + l]: the new v, ω of both
 * particles in r[0..5] and r[6..11], their speed bounds in *bi, *bj. Nothing is stored. */
RG_AVX512 static inline __attribute__((always_inline)) void
collide8(const rg_dsmc_system *sys, const rg_collision_coeffs *co, const uint32_t *li,
         const uint32_t *lj, __mmask8 pm, int ep, __m512d r[12], __m256 *bi, __m256 *bj)
{
    const double *p = sys->p;
    __m512i ii = offsets(_mm256_maskz_loadu_epi32(pm, li)), jj = offsets(_mm256_maskz_loadu_epi32(pm, lj));
    __m512d z = _mm512_setzero_pd();
#define RG_G(base, idx) _mm512_mask_i64gather_pd(z, pm, idx, base, 8)
    __m512d vi0 = RG_G(p, ii), vi1 = RG_G(p + 1, ii), vi2 = RG_G(p + 2, ii);
    __m512d vj0 = RG_G(p, jj), vj1 = RG_G(p + 1, jj), vj2 = RG_G(p + 2, jj);
    __m512d wi0 = RG_G(p + 3, ii), wi1 = RG_G(p + 4, ii), wi2 = RG_G(p + 5, ii);
    __m512d wj0 = RG_G(p + 3, jj), wj1 = RG_G(p + 4, jj), wj2 = RG_G(p + 5, jj);
#undef RG_G
    __m512d g0 = _mm512_sub_pd(vi0, vj0), g1 = _mm512_sub_pd(vi1, vj1), g2 = _mm512_sub_pd(vi2, vj2);
    __m512d gabs = _mm512_sqrt_pd(dot3(g0, g0, g1, g1, g2, g2));
    __m512d ex = _mm512_loadu_pd(sys->ex + ep), ey = _mm512_loadu_pd(sys->ey + ep),
            ez = _mm512_loadu_pd(sys->ez + ep);
    __m512d s0 = _mm512_add_pd(g0, _mm512_mul_pd(gabs, ex)),
            s1 = _mm512_add_pd(g1, _mm512_mul_pd(gabs, ey)),
            s2 = _mm512_add_pd(g2, _mm512_mul_pd(gabs, ez));
    __m512d ss = _mm512_max_pd(dot3(s0, s0, s1, s1, s2, s2), _mm512_set1_pd(1e-300));
    __m512d is = _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_sqrt_pd(ss));
    s0 = _mm512_mul_pd(s0, is), s1 = _mm512_mul_pd(s1, is), s2 = _mm512_mul_pd(s2, is);
    /* rg_collide, lane-wise in its order of operations. */
    __m512d W0 = _mm512_add_pd(wi0, wj0), W1 = _mm512_add_pd(wi1, wj1), W2 = _mm512_add_pd(wi2, wj2);
    __m512d gn = dot3(g0, s0, g1, s1, g2, s2);
    __m512d half = _mm512_set1_pd(0.5);
    __m512d ct0 = _mm512_sub_pd(_mm512_sub_pd(g0, _mm512_mul_pd(gn, s0)),
                                _mm512_mul_pd(half, _mm512_sub_pd(_mm512_mul_pd(s1, W2), _mm512_mul_pd(s2, W1))));
    __m512d ct1 = _mm512_sub_pd(_mm512_sub_pd(g1, _mm512_mul_pd(gn, s1)),
                                _mm512_mul_pd(half, _mm512_sub_pd(_mm512_mul_pd(s2, W0), _mm512_mul_pd(s0, W2))));
    __m512d ct2 = _mm512_sub_pd(_mm512_sub_pd(g2, _mm512_mul_pd(gn, s2)),
                                _mm512_mul_pd(half, _mm512_sub_pd(_mm512_mul_pd(s0, W1), _mm512_mul_pd(s1, W0))));
    __m512d an = _mm512_mul_pd(_mm512_set1_pd(co->alpha_t), gn), bt = _mm512_set1_pd(co->beta_t);
    __m512d d0 = _mm512_add_pd(_mm512_mul_pd(an, s0), _mm512_mul_pd(bt, ct0));
    __m512d d1 = _mm512_add_pd(_mm512_mul_pd(an, s1), _mm512_mul_pd(bt, ct1));
    __m512d d2 = _mm512_add_pd(_mm512_mul_pd(an, s2), _mm512_mul_pd(bt, ct2));
    __m512d k = _mm512_set1_pd(co->spin_factor);
    __m512d x0 = _mm512_mul_pd(k, _mm512_sub_pd(_mm512_mul_pd(s1, ct2), _mm512_mul_pd(s2, ct1)));
    __m512d x1 = _mm512_mul_pd(k, _mm512_sub_pd(_mm512_mul_pd(s2, ct0), _mm512_mul_pd(s0, ct2)));
    __m512d x2 = _mm512_mul_pd(k, _mm512_sub_pd(_mm512_mul_pd(s0, ct1), _mm512_mul_pd(s1, ct0)));
    r[0] = _mm512_sub_pd(vi0, d0), r[1] = _mm512_sub_pd(vi1, d1), r[2] = _mm512_sub_pd(vi2, d2);
    r[3] = _mm512_sub_pd(wi0, x0), r[4] = _mm512_sub_pd(wi1, x1), r[5] = _mm512_sub_pd(wi2, x2);
    r[6] = _mm512_add_pd(vj0, d0), r[7] = _mm512_add_pd(vj1, d1), r[8] = _mm512_add_pd(vj2, d2);
    r[9] = _mm512_sub_pd(wj0, x0), r[10] = _mm512_sub_pd(wj1, x1), r[11] = _mm512_sub_pd(wj2, x2);
    speed_bound16(dot3(r[0], r[0], r[1], r[1], r[2], r[2]), dot3(r[6], r[6], r[7], r[7], r[8], r[8]),
                  bi, bj);
}

/* Stores lane l of the six vectors a[0..5] (one component each) as the 48-byte row of particle
 * x[l], for the lanes of cm: three 16-byte pieces per row, after one unpack per pair of
 * components (far fewer stores than six scatters of 8 doubles). */
RG_AVX512 static inline __attribute__((always_inline)) void
store_rows8(double *p, const uint32_t *x, __mmask8 cm, const __m512d a[6])
{
    /* e[c]: components 2c, 2c+1 of the even lanes, in lane order; o[c]: of the odd lanes */
    const __m512d e[3] = {_mm512_unpacklo_pd(a[0], a[1]), _mm512_unpacklo_pd(a[2], a[3]),
                          _mm512_unpacklo_pd(a[4], a[5])},
                  o[3] = {_mm512_unpackhi_pd(a[0], a[1]), _mm512_unpackhi_pd(a[2], a[3]),
                          _mm512_unpackhi_pd(a[4], a[5])};
#define RG_ROW(l, src, q)                                                                          \
    if (cm & (1u << (l))) {                                                                        \
        double *row = p + (size_t)RG_DSMC_STRIDE * x[l];                                           \
        for (int c = 0; c < 3; c++)                                                                \
            _mm_storeu_pd(row + 2 * c, _mm512_extractf64x2_pd(src[c], q));                         \
    }
    RG_ROW(0, e, 0) RG_ROW(1, o, 0) RG_ROW(2, e, 1) RG_ROW(3, o, 1)
    RG_ROW(4, e, 2) RG_ROW(5, o, 2) RG_ROW(6, e, 3) RG_ROW(7, o, 3)
#undef RG_ROW
}

/* Stores the lanes of cm of one collide8 result. */
RG_AVX512 static inline __attribute__((always_inline)) void
commit8(rg_dsmc_system *sys, const uint32_t *li, const uint32_t *lj, __mmask8 cm, const __m512d r[12],
        __m256 bi, __m256 bj)
{
    store_rows8(sys->p, li, cm, r);
    store_rows8(sys->p, lj, cm, r + 6);
    _mm256_mask_i32scatter_ps(sys->s, cm, _mm256_maskz_loadu_epi32(cm, li), bi, 4);
    _mm256_mask_i32scatter_ps(sys->s, cm, _mm256_maskz_loadu_epi32(cm, lj), bj, 4);
}

/* The lanes of cm whose particle x gets a bound b above T₀ and is not in the fast list yet:
 * they will add it (the flags are bytes, read 4 at a time). */
RG_AVX512 static inline unsigned fast_adds8(const rg_dsmc_system *sys, const uint32_t *x,
                                            __mmask8 cm, __m256 b)
{
    __m256i f = _mm256_mmask_i32gather_epi32(_mm256_setzero_si256(), cm,
                                             _mm256_maskz_loadu_epi32(cm, x),
                                             (const int *)sys->in_fast, 1);
    __mmask8 out = _mm256_testn_epi32_mask(f, _mm256_set1_epi32(0xff));
    return (unsigned)(cm & out & _mm256_cmp_ps_mask(b, _mm256_set1_ps(sys->t0), _CMP_GT_OQ));
}

/* The lanes of chain c (lanes 8c..8c+7) among the first np. */
static inline __mmask8 chain_mask(int np, int c)
{
    int left = np - RG_RNG_LANES * c;
    return left >= RG_RNG_LANES ? 0xff : left > 0 ? (__mmask8)((1u << left) - 1u) : 0;
}

/* The collisions of up to RG_DSMC_LANES pairs (lanes 0..np−1, distinct particles): independent
 * 8-lane chains, so that the processor overlaps their latency. Commits the lanes up to the first
 * after which W must change (its new speed bound exceeds s_max, or the fast list has fewer than
 * two free slots: collide_pair and majorant_changes, lane by lane), and adds the particles to
 * the fast list in the scalar order. Returns the lanes committed; when W must change,
 * *changed = 1 and *raise_m gets the last lane's larger bound. */
RG_AVX512 static int collide_lanes(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                                   const uint32_t *li, const uint32_t *lj, int np, double *raise_m,
                                   int *changed)
{
    enum { NCH = RG_DSMC_LANES / RG_RNG_LANES };
    ensure_dirs(sys, RG_DSMC_LANES);
    const int ep = sys->ebuf_pos;
    __mmask8 m[NCH];
    __m512d r[NCH][12];
    __m256 bi[NCH], bj[NCH];
    for (int c = 0; c < NCH; c++) {
        m[c] = chain_mask(np, c);
        if (m[c]) /* (the processor runs the chains alongside each other: independent data) */
            collide8(sys, co, li + RG_RNG_LANES * c, lj + RG_RNG_LANES * c, m[c],
                     ep + RG_RNG_LANES * c, r[c], &bi[c], &bj[c]);
        else
            bi[c] = bj[c] = _mm256_setzero_ps();
    }
    const __m512d smax = _mm512_set1_pd(sys->smax);
    __m512d mx[NCH];
    uint64_t raise = 0, ai = 0, aj = 0;
    for (int c = 0; c < NCH; c++) {
        mx[c] = _mm512_max_pd(_mm512_cvtps_pd(bi[c]), _mm512_cvtps_pd(bj[c]));
        int sh = RG_RNG_LANES * c;
        raise |= (uint64_t)_mm512_mask_cmp_pd_mask(m[c], mx[c], smax, _CMP_GT_OQ) << sh;
        ai |= (uint64_t)fast_adds8(sys, li + sh, m[c], bi[c]) << sh;
        aj |= (uint64_t)fast_adds8(sys, lj + sh, m[c], bj[c]) << sh;
    }
    /* The lane after which the list would be full (rare: it has ≥ 64 free slots after a
     * maintenance pass or a growth, and about one collision in five adds a particle). */
    uint64_t full = 0;
    if ((int64_t)sys->fast_cap < sys->n && sys->nfast + 2 * (uint32_t)np + 2 > sys->fast_cap) {
        uint32_t nf = sys->nfast;
        for (int l = 0; l < np; l++) {
            nf += (uint32_t)((ai >> l & 1u) + (aj >> l & 1u));
            if (nf + 2 > sys->fast_cap) {
                full = UINT64_C(1) << l;
                break;
            }
        }
    }
    /* The usual case commits all lanes, decided by a branch rather than by data, so that the
     * next pass need not wait for these chains of square roots (a change is rare). */
    int nc = np;
    if (__builtin_expect((raise | full) != 0, 0)) {
        nc = __builtin_ctzll(raise | full) + 1;
        double mv[RG_DSMC_LANES];
        for (int c = 0; c < NCH; c++) {
            _mm512_storeu_pd(mv + RG_RNG_LANES * c, mx[c]);
            m[c] = chain_mask(nc, c);
        }
        *raise_m = mv[nc - 1];
        *changed = 1;
        ai &= below(nc), aj &= below(nc);
        __asm__ volatile("" ::: "memory"); /* keep this a branch */
    }
    for (int c = 0; c < NCH; c++)
        if (m[c])
            commit8(sys, li + RG_RNG_LANES * c, lj + RG_RNG_LANES * c, m[c], r[c], bi[c], bj[c]);
    for (uint64_t a = ai | aj; a; a &= a - 1) { /* in lane order, i before j, as collide_pair */
        int l = __builtin_ctzll(a);
        if (ai >> l & 1u)
            sys->in_fast[li[l]] = 1, sys->fast[sys->nfast++] = li[l];
        if (aj >> l & 1u)
            sys->in_fast[lj[l]] = 1, sys->fast[sys->nfast++] = lj[l];
    }
    sys->ebuf_pos += nc;
    return nc;
}

/* One pass over the unused candidates pos..end−1 of the current batch (pass_end), all tested
 * against the current state. The accepted ones before the first candidate that shares a particle
 * with an earlier accepted one (it must see that collision first) are independent: up to
 * RG_DSMC_LANES of them collide together (collide_lanes). Returns the collisions done; *pos_out
 * is where the next pass starts, and *epoch counts the candidates consumed against the current
 * W. */
RG_AVX512 static int simd_pass(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                               const rg_dsmc_batch *b, int pos, uint64_t room, int *pos_out,
                               uint64_t *epoch)
{
    const int end = pass_end(sys, pos);
    const uint64_t live = (~UINT64_C(0) << pos) & below(end);
    uint64_t acc = 0, bad = 0, empty = 0;
    uint32_t ri[RG_DSMC_BATCH] = {0}, rj[RG_DSMC_BATCH] = {0}, slot[RG_DSMC_BATCH];
    test_batch(sys, b, pos, end, &acc, &bad, ri, rj, slot, &empty);
    acc &= live;
    if (__builtin_expect((bad & live) != 0, 0)) {
        sys->broken = 1; /* a non-finite pair: stop rather than reject it for ever */
        *pos_out = pos;
        return 0;
    }
    if (acc == 0) {
        *epoch += (uint64_t)(end - pos);
        *pos_out = end;
        return 0;
    }
    /* Walk the accepted candidates in order; each one's particles make the later candidates
     * that touch them wait. Stop at the first waiting one, at RG_DSMC_LANES lanes, or at `room`. */
    /* The low 16 bits of the pass's particles, 32 candidates per vector: a later candidate that
     * shares a particle with an accepted one matches there (compared 32 at a time), and the rare
     * matches are checked on the full indices. */
    enum { NV = RG_DSMC_BATCH / 32 };
    __m512i I[NV], J[NV];
    for (int v = 0; v < NV; v++) {
        const uint32_t *a = ri + 32 * v, *c = rj + 32 * v;
        I[v] = _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi32_epi16(_mm512_loadu_si512(a))),
                                  _mm512_cvtepi32_epi16(_mm512_loadu_si512(a + 16)), 1);
        J[v] = _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi32_epi16(_mm512_loadu_si512(c))),
                                  _mm512_cvtepi32_epi16(_mm512_loadu_si512(c + 16)), 1);
    }
    uint32_t li[RG_DSMC_LANES], lj[RG_DSMC_LANES];
    int lk[RG_DSMC_LANES], np = 0;
    uint64_t wait = empty_slot_waits(sys, empty & live, slot, acc);
    uint64_t cap = RG_DSMC_LANES;
    if (__builtin_expect(room < cap, 0)) { /* a branch: the usual cap is a constant */
        cap = room;
        __asm__ volatile("" ::: "memory");
    }
    for (uint64_t a = acc; a; a &= a - 1) {
        int k = __builtin_ctzll(a);
        /* k waits, or a candidate before it does (it must be tested again first) */
        if ((uint64_t)np == cap || (wait & ((UINT64_C(2) << k) - 1)) != 0)
            break;
        uint32_t x = ri[k], y = rj[k];
        li[np] = x, lj[np] = y, lk[np] = k, np++;
        __m512i X = _mm512_set1_epi16((short)x), Y = _mm512_set1_epi16((short)y);
        __mmask32 t[NV];
        for (int v = 0; v < NV; v++)
            t[v] = _kor_mask32(_kor_mask32(_mm512_cmpeq_epi16_mask(I[v], X),
                                           _mm512_cmpeq_epi16_mask(I[v], Y)),
                               _kor_mask32(_mm512_cmpeq_epi16_mask(J[v], X),
                                           _mm512_cmpeq_epi16_mask(J[v], Y)));
        uint64_t hit = _cvtmask64_u64(_mm512_kunpackd((__mmask64)t[1], (__mmask64)t[0])) &
                       (~UINT64_C(1) << k);
        for (; hit; hit &= hit - 1) { /* rare: a shared particle, or equal low bits */
            int q = __builtin_ctzll(hit);
            wait |= (uint64_t)((ri[q] == x) | (ri[q] == y) | (rj[q] == x) | (rj[q] == y)) << q;
        }
    }
    for (int l = np; l < RG_DSMC_LANES; l++)
        li[l] = lj[l] = 0; /* masked off, but loaded */
    double m = 0.0;
    int changed = 0;
    int nc = collide_lanes(sys, co, li, lj, np, &m, &changed);
    int last = lk[nc - 1], stop;
    if (changed) { /* after lane nc−1, W changes: candidates pos..last saw the old one */
        *epoch += (uint64_t)(last + 1 - pos);
        change_majorant(sys, m, epoch);
        *pos_out = last + 1;
        return nc;
    }
    if ((uint64_t)nc == room) {
        stop = last + 1; /* the call is complete: what follows is tested in the next one */
    } else {
        /* the first candidate to test again: a waiting one, or an accepted one left out */
        uint64_t again = (wait | (acc & (~UINT64_C(1) << last))) & live;
        stop = again ? __builtin_ctzll(again) : end;
    }
    *epoch += (uint64_t)(stop - pos);
    *pos_out = stop;
    return nc;
}

RG_AVX512 static double pass_simd(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
    const double *p = sys->p;
    __m512d acc[SUM_N], smax = _mm512_setzero_pd();
    for (int q = 0; q < SUM_N; q++)
        acc[q] = _mm512_setzero_pd();
    __m512i off = _mm512_set_epi64(42, 36, 30, 24, 18, 12, 6, 0);
    __m512d z = _mm512_setzero_pd();
    for (int64_t i = 0; i < sys->n; i += RG_RNG_LANES) {
        int64_t left = sys->n - i;
        __mmask8 m = left >= RG_RNG_LANES ? 0xff : (__mmask8)((1u << left) - 1u);
        const double *a = p + RG_DSMC_STRIDE * i;
        __m512d v0 = _mm512_mask_i64gather_pd(z, m, off, a, 8),
                v1 = _mm512_mask_i64gather_pd(z, m, off, a + 1, 8),
                v2 = _mm512_mask_i64gather_pd(z, m, off, a + 2, 8),
                w0 = _mm512_mask_i64gather_pd(z, m, off, a + 3, 8),
                w1 = _mm512_mask_i64gather_pd(z, m, off, a + 4, 8),
                w2 = _mm512_mask_i64gather_pd(z, m, off, a + 5, 8);
        __m512d x = dot3(v0, v0, v1, v1, v2, v2);
        acc[SUM_VX] = _mm512_add_pd(acc[SUM_VX], v0);
        acc[SUM_VY] = _mm512_add_pd(acc[SUM_VY], v1);
        acc[SUM_VZ] = _mm512_add_pd(acc[SUM_VZ], v2);
        acc[SUM_V2] = _mm512_add_pd(acc[SUM_V2], x);
        acc[SUM_W2] = _mm512_add_pd(acc[SUM_W2], dot3(w0, w0, w1, w1, w2, w2));
        __m256 b, unused;
        speed_bound16(x, x, &b, &unused);
        _mm256_mask_storeu_ps(sys->s + i, m, b);
        smax = _mm512_max_pd(smax, _mm512_maskz_mov_pd(m, _mm512_cvtps_pd(b)));
    }
    for (int q = 0; q < SUM_N; q++)
        _mm512_storeu_pd(sums[q], acc[q]);
    return _mm512_reduce_max_pd(smax);
}

#endif

/* The sums of a maintenance pass in 8 lanes, with the speed bounds and their maximum. */
static double pass_scalar(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
    const double *p = sys->p;
    double smax = 0.0;
    memset(sums, 0, SUM_N * RG_RNG_LANES * sizeof(double));
    for (int64_t i = 0; i < sys->n; i++) {
        const double *a = p + RG_DSMC_STRIDE * i, *b = a + 3;
        int l = (int)(i & (RG_RNG_LANES - 1));
        double x = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        sums[SUM_VX][l] += a[0], sums[SUM_VY][l] += a[1], sums[SUM_VZ][l] += a[2];
        sums[SUM_V2][l] += x;
        sums[SUM_W2][l] += b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        float sb = speed_bound(x);
        sys->s[i] = sb;
        smax = dmax(smax, (double)sb);
    }
    return smax;
}

#ifdef RG_HAVE_AVX512_PATH
static double pass_simd(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES]);
#endif

/* The maintenance sums and the speed bounds on either path; returns max s_k. */
static double sums_and_bounds(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
#ifdef RG_HAVE_AVX512_PATH
    if (sys->simd)
        return pass_simd(sys, sums);
#endif
    return pass_scalar(sys, sums);
}

/* The fast list of the current bounds: the particles with s_k > T₀ in index order, and their
 * flags. Returns how many. */
static uint32_t fast_list_scalar(rg_dsmc_system *sys)
{
    uint32_t c = 0;
    const float t0 = sys->t0;
    for (int64_t k = 0; k < sys->n; k++) {
        uint8_t in = sys->s[k] > t0;
        sys->fast[c] = (uint32_t)k; /* branch-free: kept when in */
        c += in;
        sys->in_fast[k] = in;
    }
    return c;
}

#ifdef RG_HAVE_AVX512_PATH
/* The same, 16 particles at a time. */
RG_AVX512 static uint32_t fast_list_simd(rg_dsmc_system *sys)
{
    uint32_t c = 0;
    const __m512 t0 = _mm512_set1_ps(sys->t0);
    __m512i k = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
    const __m512i step = _mm512_set1_epi32(16);
    for (int64_t i = 0; i < sys->n; i += 16, k = _mm512_add_epi32(k, step)) {
        int64_t left = sys->n - i;
        __mmask16 m = left >= 16 ? 0xffff : (__mmask16)((1u << left) - 1u);
        __mmask16 in = _mm512_mask_cmp_ps_mask(m, _mm512_maskz_loadu_ps(m, sys->s + i), t0, _CMP_GT_OQ);
        _mm512_mask_storeu_epi32(sys->fast + c, (__mmask16)((1u << __builtin_popcount(in)) - 1u),
                                 _mm512_maskz_compress_epi32(in, k));
        c += (uint32_t)__builtin_popcount(in);
        uint64_t lo = _pdep_u64(in & 0xffu, UINT64_C(0x0101010101010101)),
                 hi = _pdep_u64(in >> 8, UINT64_C(0x0101010101010101));
        uint8_t bytes[16];
        memcpy(bytes, &lo, 8), memcpy(bytes + 8, &hi, 8);
        memcpy(sys->in_fast + i, bytes, (size_t)(left >= 16 ? 16 : left));
    }
    return c;
}
#endif

static uint32_t fast_list(rg_dsmc_system *sys)
{
#ifdef RG_HAVE_AVX512_PATH
    if (sys->simd)
        return fast_list_simd(sys);
#endif
    return fast_list_scalar(sys);
}

/* Σ over the 8 lanes in a fixed tree order. */
static double lane_total(const double x[RG_RNG_LANES])
{
    return ((x[0] + x[1]) + (x[2] + x[3])) + ((x[4] + x[5]) + (x[6] + x[7]));
}

/* Brings τ up to date with the transport temperature T_t (in the current units of v) of the
 * present state: over the stretch since the last update each candidate adds 1/g_max with
 * g_max = 2W/n, the majorant of the uniform-pair scheme with the same acceptance per candidate
 * (dsmc.h); dτ per unit of that sum is (4/√π) √T_t / n (the candidates form a Poisson process of
 * rate n²πσ²χ g_max/(2V), against ν = 2nσ²χ√(πT_t), DESIGN.md §2 "Time"); √T_t is taken as the
 * logarithmic mean of its values at the two updates, exact for an exponential decay. */
static void advance_tau(rg_dsmc_system *sys, double T_t)
{
    double sT = sqrt(T_t), a = sys->sqrtT_last;
    if (a > 0.0) {
        double lm = fabs(a - sT) < 1e-9 * a ? 0.5 * (a + sT) : (a - sT) / log(a / sT);
        sys->tau += 4.0 / sqrt(M_PI) * lm * sys->inv_g_sum / (double)sys->n;
    }
    sys->inv_g_sum = 0.0;
    sys->sqrtT_last = sT;
}

void rg_dsmc_maintain(rg_dsmc_system *sys)
{
    int64_t n = sys->n;
    double *p = sys->p;
    /* One pass: the sums for u, T_t, T_r and the speed bounds. */
    double sums[SUM_N][RG_RNG_LANES];
    double smax = sums_and_bounds(sys, sums);
    double s0 = lane_total(sums[SUM_VX]), s1 = lane_total(sums[SUM_VY]),
           s2 = lane_total(sums[SUM_VZ]), sv2 = lane_total(sums[SUM_V2]),
           sw2 = lane_total(sums[SUM_W2]);
    double u0 = s0 / (double)n, u1 = s1 / (double)n, u2 = s2 / (double)n;
    double uu = u0 * u0 + u1 * u1 + u2 * u2;
    double T_t = (sv2 / (double)n - uu) / 3.0;
    double T_r = sys->coeffs.kappa / 4.0 * sw2 / (3.0 * (double)n);
    if (!isfinite(T_t) || !isfinite(T_r))
        sys->broken = 1;
    double um = sqrt(uu) / sqrt(T_t);
    if (um > sys->max_mean_rel)
        sys->max_mean_rel = um;
    /* Collisions conserve momentum to rounding, so the mean velocity stays negligible; it is
     * removed (which needs the bounds again) only if it ever becomes noticeable. The majorant
     * does not need it: |g| ≤ s_i + s_j in any frame. */
    int rebound = 0;
    if (um > 1e-9) {
        for (int64_t i = 0; i < n; i++) {
            double *a = p + RG_DSMC_STRIDE * i;
            a[0] -= u0, a[1] -= u1, a[2] -= u2;
        }
        rebound = 1;
    }
    advance_tau(sys, T_t);
    /* The float speed bounds leave the normal range (FLT_MIN ≈ 1e-38) when |v|² does, and a
     * bound of a subnormal is still a bound but far above |v|: the majorant then accepts almost
     * nothing. So T_t (in the units of v) is kept within a factor rescale_below of 1 — at 2^-40
     * a particle would need |v|² < 1e-26 T_t, probability ~1e-39, to reach a subnormal bound —
     * by a multiplication by 2^k with 4^k T_t ≈ 1. A power of two is exact, so nothing but the
     * exponent changes: every reduced quantity keeps its bits. */
    if (T_t > 0.0 && isfinite(T_t) &&
        (T_t < sys->rescale_below || T_t * sys->rescale_below > 1.0)) {
        int k = (int)floor(-0.5 * log2(T_t));
        if (k != 0) {
            double f = ldexp(1.0, k);
            /* Smooth spheres (β̃ = 0 exactly): ω enters no collision and T_r stays put, so only
             * v is scaled; scaling ω with it would overflow ω once θ = T_r/T_t passes ~1e300
             * (N ≈ 1400 at α = 0.5). */
            int smooth = sys->coeffs.beta_t == 0.0;
            for (int64_t i = 0; i < n; i++) {
                double *a = p + RG_DSMC_STRIDE * i;
                a[0] *= f, a[1] *= f, a[2] *= f;
                if (!smooth)
                    a[3] *= f, a[4] *= f, a[5] *= f;
            }
            sys->sqrtT_last *= f;
            sys->scale_exp += k;
            sys->scale_exp_w += smooth ? 0 : k;
            rebound = 1;
        }
    }
    if (rebound) /* the velocities changed: their bounds again (the sums are not needed) */
        smax = sums_and_bounds(sys, sums);
    sys->smax = smax;
    /* The fast list from scratch: T₀ ≤ s_max, and free slots for the collisions to come. */
    float t0 = (float)(RG_DSMC_T0_SPEEDS * sys->sqrtT_last);
    sys->t0 = t0 < (float)smax ? t0 : (float)smax; /* (also when √T_t is not finite) */
    uint32_t nf = fast_list(sys);
    uint64_t cap = (uint64_t)nf + (nf / 4 > 64 ? nf / 4 : 64);
    sys->nfast = nf;
    sys->fast_cap = (uint32_t)(cap < (uint64_t)n ? cap : (uint64_t)n);
    set_majorant(sys);
}

/* The moments with T_t in the units of v (× 4^scale_exp) and T_r in those of ω (× 4^scale_exp_w):
 * O(1), never underflowing; θ is the absolute one (T_r/T_t × 4^(scale_exp − scale_exp_w), which
 * overflows to inf, shown as null, only for smooth spheres after θ has passed 1e308). */
static void measure_scaled(const rg_dsmc_system *sys, rg_moments *m, rg_histogram *hc,
                           rg_histogram *hw)
{
    rg_moments_compute(sys->v, sys->w, RG_DSMC_STRIDE, (size_t)sys->n, sys->coeffs.kappa, m, hc,
                       hw);
    if (sys->scale_exp != sys->scale_exp_w)
        m->theta = ldexp(m->theta, 2 * (sys->scale_exp - sys->scale_exp_w));
}

void rg_dsmc_measure(const rg_dsmc_system *sys, rg_moments *m, rg_histogram *hc,
                     rg_histogram *hw)
{
    measure_scaled(sys, m, hc, hw);
    m->T_t = ldexp(m->T_t, -2 * sys->scale_exp);
    m->T_r = ldexp(m->T_r, -2 * sys->scale_exp_w);
}

/* ln of 4^-e T_scaled: from the absolute value while it is a normal double, so that when and by
 * how much the velocities were rescaled changes no bit; past that from the scaled value and the
 * exponent. */
static double ln_absolute(double T_scaled, int e)
{
    double T = ldexp(T_scaled, -2 * e);
    if (T >= DBL_MIN)
        return log(T);
    return log(T_scaled) - 2.0 * M_LN2 * (double)e;
}

double rg_dsmc_ln_T_t(const rg_dsmc_system *sys, double T_scaled)
{
    return ln_absolute(T_scaled, sys->scale_exp);
}

double rg_dsmc_ln_T_r(const rg_dsmc_system *sys, double T_scaled)
{
    return ln_absolute(T_scaled, sys->scale_exp_w);
}

/* ---------------------------------------------------------------- the replicas */

typedef struct {
    const rg_dsmc_config *cfg;
    rg_dsmc_result *res;
    rg_rng base;
    uint64_t *targets;          /* collisions at each grid point */
    uint64_t maint_step, chunk;
    pthread_mutex_t lock;
    pthread_cond_t cond;
    int next_replica;           /* under lock */
    int running;                /* workers not finished, under lock */
    rg_status status;           /* first failure, under lock */
    rg_error err;
    int cancel;                 /* atomic */
    uint64_t progress;          /* atomic: collisions done by all replicas */
    uint64_t candidates;        /* under lock */
    double max_mean_rel;        /* under lock */
} run_state;

static int cancelled(run_state *st)
{
    return __atomic_load_n(&st->cancel, __ATOMIC_RELAXED);
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Records grid point k of replica r; brings τ up to date with the measured T_t first (the
 * majorant is left as the last maintenance pass made it: refreshing it at every point of a
 * dense grid would cost a pass over the particles each time). */
static void record(run_state *st, rg_dsmc_system *sys, int r, int k)
{
    rg_dsmc_result *res = st->res;
    rg_moments m;
    rg_histogram hc, hw, *phc = NULL, *phw = NULL;
    if (st->cfg->N[k] >= st->cfg->hist_from) {
        hc.bins = res->hist_c_bins, hc.width = res->hist_c_width;
        hc.counts = res->hist_c + (size_t)r * (size_t)(res->hist_c_bins + 1);
        hw.bins = res->hist_w_bins, hw.width = res->hist_w_width;
        hw.counts = res->hist_w + (size_t)r * (size_t)(res->hist_w_bins + 1);
        phc = &hc, phw = &hw;
    }
    measure_scaled(sys, &m, phc, phw);
    advance_tau(sys, m.T_t);
    double *q = res->q + ((size_t)r * (size_t)res->samples + (size_t)k) * RG_DSMC_NQ;
    q[RG_DQ_THETA] = m.theta, q[RG_DQ_A20] = m.a20, q[RG_DQ_A02] = m.a02;
    q[RG_DQ_A11] = m.a11, q[RG_DQ_A00_1] = m.a00_1;
    /* Absolute temperatures: as doubles (0 once they underflow, near N ≈ 700 at α = 0.5) and
     * as logarithms, which hold at any N. */
    q[RG_DQ_T_T] = ldexp(m.T_t, -2 * sys->scale_exp);
    q[RG_DQ_T_R] = ldexp(m.T_r, -2 * sys->scale_exp_w);
    q[RG_DQ_LN_T_T] = rg_dsmc_ln_T_t(sys, m.T_t), q[RG_DQ_LN_T_R] = rg_dsmc_ln_T_r(sys, m.T_r);
    q[RG_DQ_CANDIDATES] = (double)sys->candidates;
    q[RG_DQ_C6] = m.c6, q[RG_DQ_W6] = m.w6, q[RG_DQ_C8] = m.c8, q[RG_DQ_W8] = m.w8;
    q[RG_DQ_TAU] = sys->tau;
}

/* Runs replica r to the end of the grid; 0 on success, 1 when cancelled. */
static int run_replica(run_state *st, rg_dsmc_system *sys, int r)
{
    const rg_dsmc_config *cfg = st->cfg;
    rg_rng rng = st->base;
    for (int i = 0; i < r; i++)
        rg_rng_long_jump(&rng);
    sys->rescale_below = cfg->rescale_below;
    sys->cancel = &st->cancel;
    rg_error e;
    if (rg_dsmc_system_init(sys, cfg->alpha, cfg->beta, cfg->kappa, cfg->theta0, &rng, &e) !=
        RG_OK)
        return 1; /* cancelled (the parameters were validated before) */
    uint64_t next_maint = st->maint_step;
    int k = 0;
    while (k < cfg->samples && st->targets[k] == 0)
        record(st, sys, r, k++);
    while (k < cfg->samples) {
        uint64_t cur = sys->collisions, next = st->targets[k];
        if (next_maint < next)
            next = next_maint;
        if (cur + st->chunk < next)
            next = cur + st->chunk;
        rg_dsmc_collide(sys, next - cur);
        __atomic_fetch_add(&st->progress, next - cur, __ATOMIC_RELAXED);
        if (cancelled(st))
            return 1;
        if (sys->collisions == next_maint) {
            rg_dsmc_maintain(sys);
            next_maint += st->maint_step;
        }
        if (sys->broken) {
            pthread_mutex_lock(&st->lock);
            if (st->status == RG_OK) {
                st->status = rg_fail(&st->err, RG_ENUMERIC, "",
                                     "replica %d: the velocities stopped being finite at N = %.6g",
                                     r, (double)sys->collisions / (double)sys->n);
                __atomic_store_n(&st->cancel, 1, __ATOMIC_RELAXED);
            }
            pthread_mutex_unlock(&st->lock);
            return 1;
        }
        while (k < cfg->samples && st->targets[k] == sys->collisions)
            record(st, sys, r, k++);
    }
    return 0;
}

static void *worker(void *arg)
{
    run_state *st = arg;
    rg_dsmc_system sys;
    rg_error e;
    rg_status s = rg_dsmc_system_alloc(&sys, st->cfg->particles, &e);
    if (st->cfg->portable)
        sys.simd = 0;
    uint64_t cand = 0;
    double mm = 0.0;
    for (;;) {
        pthread_mutex_lock(&st->lock);
        int r = st->next_replica++;
        if (s != RG_OK && st->status == RG_OK) {
            st->status = s;
            st->err = e;
            __atomic_store_n(&st->cancel, 1, __ATOMIC_RELAXED);
        }
        pthread_mutex_unlock(&st->lock);
        if (s != RG_OK || r >= st->cfg->replicas || cancelled(st))
            break;
        if (run_replica(st, &sys, r))
            break;
        cand += sys.candidates;
        if (sys.max_mean_rel > mm)
            mm = sys.max_mean_rel;
    }
    if (s == RG_OK)
        rg_dsmc_system_free(&sys);
    pthread_mutex_lock(&st->lock);
    st->candidates += cand;
    if (mm > st->max_mean_rel)
        st->max_mean_rel = mm;
    st->running--;
    pthread_cond_signal(&st->cond);
    pthread_mutex_unlock(&st->lock);
    return NULL;
}

void rg_dsmc_result_free(rg_dsmc_result *res)
{
    free(res->q);
    free(res->hist_c);
    free(res->hist_w);
    memset(res, 0, sizeof *res);
}

static rg_status check_config(const rg_dsmc_config *cfg, rg_error *err)
{
    rg_collision_coeffs c;
    rg_status s = rg_collision_init(&c, cfg->alpha, cfg->beta, cfg->kappa, err);
    if (s != RG_OK)
        return s;
    if (!(cfg->theta0 > 0.0 && isfinite(cfg->theta0)))
        return rg_fail(err, RG_EINVAL, "theta0", "theta0 must be > 0, got %.17g", cfg->theta0);
    if (cfg->particles < 2 || cfg->particles > (int64_t)UINT32_MAX)
        return rg_fail(err, RG_EINVAL, "particles", "particles must be in [2, 2^32), got %lld",
                       (long long)cfg->particles);
    if (cfg->replicas < 1)
        return rg_fail(err, RG_EINVAL, "replicas", "replicas must be at least 1, got %d",
                       cfg->replicas);
    if (cfg->threads < 0)
        return rg_fail(err, RG_EINVAL, "threads", "threads must be >= 0, got %d", cfg->threads);
    if (cfg->samples < 1 || cfg->N == NULL)
        return rg_fail(err, RG_EINVAL, "samples", "the output grid needs at least one point");
    if (!(cfg->N[0] >= 0.0))
        return rg_fail(err, RG_EINVAL, "collisions", "the grid must start at N >= 0");
    for (int k = 1; k < cfg->samples; k++)
        if (!(cfg->N[k] >= cfg->N[k - 1]) || !isfinite(cfg->N[k]))
            return rg_fail(err, RG_EINVAL, "collisions", "the grid in N must be non-decreasing");
    if (cfg->hist_c_bins < 0 || cfg->hist_w_bins < 0 || cfg->hist_c_width < 0 ||
        cfg->hist_w_width < 0 || cfg->maintain_every < 0 || cfg->rescale_below < 0)
        return rg_fail(err, RG_EINVAL, "", "negative histogram or maintenance setting");
    return RG_OK;
}

rg_status rg_dsmc_run(const rg_dsmc_config *cfg, const rg_hooks *hooks, rg_dsmc_result *res,
                      rg_error *err)
{
    memset(res, 0, sizeof *res);
    rg_status s = check_config(cfg, err);
    if (s != RG_OK)
        return s;
    double t_start = now_seconds();
    int R = cfg->replicas, S = cfg->samples;
    res->samples = S, res->replicas = R;
    res->hist_c_bins = cfg->hist_c_bins ? cfg->hist_c_bins : 120;
    res->hist_c_width = cfg->hist_c_width > 0 ? cfg->hist_c_width : 0.05;
    res->hist_w_bins = cfg->hist_w_bins ? cfg->hist_w_bins : 400;
    res->hist_w_width = cfg->hist_w_width > 0 ? cfg->hist_w_width : 0.05;
    for (int k = 0; k < S; k++)
        res->hist_points += cfg->N[k] >= cfg->hist_from;
    res->q = calloc((size_t)R * (size_t)S * RG_DSMC_NQ, sizeof(double));
    res->hist_c = calloc((size_t)R * (size_t)(res->hist_c_bins + 1), sizeof(uint64_t));
    res->hist_w = calloc((size_t)R * (size_t)(res->hist_w_bins + 1), sizeof(uint64_t));
    run_state st;
    memset(&st, 0, sizeof st);
    st.targets = malloc((size_t)S * sizeof(uint64_t));
    if (!res->q || !res->hist_c || !res->hist_w || !st.targets) {
        free(st.targets);
        rg_dsmc_result_free(res);
        return rg_fail(err, RG_ENOMEM, "samples", "out of memory for the result arrays");
    }
    double n = (double)cfg->particles;
    for (int k = 0; k < S; k++)
        st.targets[k] = (uint64_t)llround(cfg->N[k] * n);
    double me = cfg->maintain_every > 0 ? cfg->maintain_every : 0.5;
    st.maint_step = (uint64_t)fmax(1.0, round(me * n));
    st.chunk = 1 << 16;
    st.cfg = cfg;
    st.res = res;
    rg_rng_seed(&st.base, cfg->seed);
    st.status = RG_OK;
    pthread_mutex_init(&st.lock, NULL);
    pthread_cond_init(&st.cond, NULL);

    int T = cfg->threads;
    if (T == 0) {
        long c = sysconf(_SC_NPROCESSORS_ONLN);
        T = c > 0 ? (int)c : 1;
    }
    if (T > R)
        T = R;
    pthread_t *tid = malloc((size_t)T * sizeof *tid);
    int started = 0;
    if (tid != NULL) {
        pthread_mutex_lock(&st.lock);
        for (; started < T; started++) {
            if (pthread_create(&tid[started], NULL, worker, &st) != 0)
                break;
            st.running++;
        }
        pthread_mutex_unlock(&st.lock);
    }
    if (started == 0) {
        free(tid);
        free(st.targets);
        rg_dsmc_result_free(res);
        pthread_mutex_destroy(&st.lock);
        pthread_cond_destroy(&st.cond);
        return rg_fail(err, RG_ENOMEM, "threads", "could not start a worker thread");
    }
    /* The calling thread reports progress and relays cancellation. */
    double total = (double)st.targets[S - 1] * (double)R;
    pthread_mutex_lock(&st.lock);
    while (st.running > 0) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += 100000000L;
        if (ts.tv_nsec >= 1000000000L)
            ts.tv_sec++, ts.tv_nsec -= 1000000000L;
        pthread_cond_timedwait(&st.cond, &st.lock, &ts);
        if (st.running == 0)
            break;
        pthread_mutex_unlock(&st.lock);
        double done = (double)__atomic_load_n(&st.progress, __ATOMIC_RELAXED);
        if (!cancelled(&st) && rg_hooks_progress(hooks, total > 0 ? fmin(1.0, done / total) : 0.0))
            __atomic_store_n(&st.cancel, 1, __ATOMIC_RELAXED);
        pthread_mutex_lock(&st.lock);
    }
    pthread_mutex_unlock(&st.lock);
    for (int t = 0; t < started; t++)
        pthread_join(tid[t], NULL);
    free(tid);
    free(st.targets);
    pthread_mutex_destroy(&st.lock);
    pthread_cond_destroy(&st.cond);
    if (st.status != RG_OK) {
        if (err)
            *err = st.err;
        rg_dsmc_result_free(res);
        return st.status;
    }
    if (cancelled(&st)) {
        rg_dsmc_result_free(res);
        return rg_fail(err, RG_ECANCELLED, "", "the DSMC run was cancelled");
    }
    res->collisions = st.progress;
    res->candidates = st.candidates;
    res->max_mean_rel = st.max_mean_rel;
    res->threads_used = started;
    res->wall_seconds = now_seconds() - t_start;
    return RG_OK;
}

/* ---------------------------------------------------------------- statistics */

void rg_dsmc_curve(const rg_dsmc_result *res, int q, double *mean, double *se)
{
    int R = res->replicas;
    for (int k = 0; k < res->samples; k++) {
        double s = 0;
        for (int r = 0; r < R; r++)
            s += rg_dsmc_q(res, r, k, q);
        double m = s / R, ss = 0;
        for (int r = 0; r < R; r++) {
            double d = rg_dsmc_q(res, r, k, q) - m;
            ss += d * d;
        }
        mean[k] = m;
        if (se)
            se[k] = R > 1 ? sqrt(ss / (R - 1) / R) : NAN;
    }
}

/* Trapezoidal average of quantity q of replica r over grid points lo..hi (inclusive). */
static double trap_average(const rg_dsmc_result *res, const double *N, int r, int q, int lo,
                           int hi)
{
    if (hi <= lo)
        return rg_dsmc_q(res, r, lo, q);
    double s = 0;
    for (int k = lo; k < hi; k++)
        s += 0.5 * (rg_dsmc_q(res, r, k, q) + rg_dsmc_q(res, r, k + 1, q)) * (N[k + 1] - N[k]);
    double span = N[hi] - N[lo];
    if (span > 0)
        return s / span;
    double m = 0; /* all points at one N */
    for (int k = lo; k <= hi; k++)
        m += rg_dsmc_q(res, r, k, q);
    return m / (hi - lo + 1);
}

static void mean_se(const double *x, int n, double *mean, double *se)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += x[i];
    double m = s / n, ss = 0;
    for (int i = 0; i < n; i++)
        ss += (x[i] - m) * (x[i] - m);
    *mean = m;
    *se = n > 1 ? sqrt(ss / (n - 1) / n) : NAN;
}

int rg_dsmc_time_average(const rg_dsmc_result *res, const double *N, int q, double from,
                         double *mean, double *se)
{
    int S = res->samples, R = res->replicas, lo = 0;
    while (lo < S && N[lo] < from)
        lo++;
    *mean = *se = NAN;
    if (lo >= S)
        return 0;
    int hi = S - 1, used = hi - lo + 1;
    if (R >= 2) {
        double x[R];
        for (int r = 0; r < R; r++)
            x[r] = trap_average(res, N, r, q, lo, hi);
        mean_se(x, R, mean, se);
        return used;
    }
    /* One replica: batch means over 5 consecutive stretches of the window (each needing ≥ 2
     * grid points); the whole-window average is the estimate. Fewer than 4 batches give too
     * few degrees of freedom for an honest error: se stays NaN (null). */
    *mean = trap_average(res, N, 0, q, lo, hi);
    int B = used / 2 < 5 ? used / 2 : 5;
    if (B >= 4) {
        double x[5];
        for (int b = 0; b < B; b++) {
            int a = lo + (used * b) / B, e = lo + (used * (b + 1)) / B - 1;
            x[b] = trap_average(res, N, 0, q, a, e);
        }
        double m;
        mean_se(x, B, &m, se);
    }
    return used;
}
