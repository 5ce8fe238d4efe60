/* dsmc_system.c — one replica's system: its memory, the initial state, the majorant's weights,
 * the maintenance pass (mean velocity, speed bounds, fast list, the power-of-two rescaling, τ)
 * and the measurements in absolute units. The collision loop itself is in dsmc_portable.c and
 * dsmc_avx512.c; the replicas in sim_run.c (dsmc_replica.c). See dsmc.h for the method. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "cpu.h"
#include "dsmc_internal.h"

/* The memory cap in params.c counts the particles with this size: the state, the speed bound,
 * a slot of the fast list and its flag. */
_Static_assert(RG_DSMC_STRIDE * sizeof(double) + sizeof(float) + sizeof(uint32_t) +
                       sizeof(uint8_t) ==
                   (size_t)RG_DSMC_BYTES_PER_PARTICLE,
               "RG_DSMC_BYTES_PER_PARTICLE must match the particle layout");

int rg_dsmc_simd_available(void)
{
    return rg_dsmc_path_available(RG_DSMC_AVX512);
}

int rg_dsmc_path_available(rg_dsmc_path path)
{
#ifdef RG_HAVE_AVX512_PATH
    if (path == RG_DSMC_AVX512)
        return rg_cpu_has_avx512();
    if (path == RG_DSMC_AVX2)
        return rg_cpu_has_avx2();
#endif
    return path == RG_DSMC_PORTABLE;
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
    sys->simd = rg_dsmc_path_available(RG_DSMC_AVX512) ? RG_DSMC_AVX512
                : rg_dsmc_path_available(RG_DSMC_AVX2)  ? RG_DSMC_AVX2
                                                        : RG_DSMC_PORTABLE;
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

/* W and what follows from it, for the current s_max, T₀ and C₁. */
void dsmc_set_majorant(rg_dsmc_system *sys)
{
    double n = (double)sys->n;
    sys->d1 = sys->smax - (double)sys->t0; /* ≥ 0: T₀ ≤ s_max when set, and s_max only grows */
    sys->inv_d1 = sys->d1 > 0.0 ? 1.0 / sys->d1 : 0.0;
    sys->w1 = (double)sys->fast_cap * sys->d1;
    sys->wtot = n * (double)sys->t0 + sys->w1;
    sys->inv_gmax = sys->wtot > 0.0 ? 0.5 * n / sys->wtot : 0.0;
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
        rg_rng_gauss2(&sys->rng, &g[0], &g[1]);
        rg_rng_gauss2(&sys->rng, &g[2], &g[3]);
        rg_rng_gauss2(&sys->rng, &g[4], &g[5]);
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
        dsmc_ops_of(sys)->draw_batch(sys, &sys->ring[k]);
    sys->ring_cur = 0;
    sys->ring_pos = 0;
    sys->ebuf_len = sys->ebuf_pos = 0;
    dsmc_ensure_dirs(sys, RG_RNG_LANES);
    return RG_OK;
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
 * rate n²πσ²χ g_max/(2V), against ν = 2nσ²χ√(πT_t), docs/DESIGN.md, "Time: N and τ"); √T_t is taken as the
 * logarithmic mean of its values at the two updates, exact for an exponential decay. */
void dsmc_advance_tau(rg_dsmc_system *sys, double T_t)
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
    double smax = dsmc_ops_of(sys)->maintenance_sums(sys, sums);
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
    dsmc_advance_tau(sys, T_t);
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
        smax = dsmc_ops_of(sys)->maintenance_sums(sys, sums);
    sys->smax = smax;
    /* The fast list from scratch: T₀ ≤ s_max, and free slots for the collisions to come. */
    float t0 = (float)(RG_DSMC_T0_SPEEDS * sys->sqrtT_last);
    sys->t0 = t0 < (float)smax ? t0 : (float)smax; /* (also when √T_t is not finite) */
    uint32_t nf = dsmc_ops_of(sys)->fast_list(sys);
    uint64_t cap = (uint64_t)nf + (nf / 4 > 64 ? nf / 4 : 64);
    sys->nfast = nf;
    sys->fast_cap = (uint32_t)(cap < (uint64_t)n ? cap : (uint64_t)n);
    dsmc_set_majorant(sys);
}

/* The moments with T_t in the units of v (× 4^scale_exp) and T_r in those of ω (× 4^scale_exp_w):
 * O(1), never underflowing; θ is the absolute one (T_r/T_t × 4^(scale_exp − scale_exp_w), which
 * overflows to inf, shown as null, only for smooth spheres after θ has passed 1e308). */
void dsmc_measure_scaled(const rg_dsmc_system *sys, rg_moments *m, rg_histogram *hc,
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
    dsmc_measure_scaled(sys, m, hc, hw);
    m->T_t = ldexp(m->T_t, -2 * sys->scale_exp);
    m->T_r = ldexp(m->T_r, -2 * sys->scale_exp_w);
}

