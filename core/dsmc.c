/* dsmc.c — see dsmc.h. */
#include "dsmc.h"

#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* The memory cap in params.c counts the recorded samples with this size. */
_Static_assert(RG_DSMC_NQ * sizeof(double) == (size_t)RG_DSMC_BYTES_PER_SAMPLE,
               "RG_DSMC_BYTES_PER_SAMPLE must match the quantities recorded per sample");

const char *const rg_dsmc_quantity_names[RG_DSMC_NQ] = {
    "theta", "a20", "a02", "a11", "a00_1", "T_t", "T_r", "c6", "w6", "c8", "w8", "tau"};

/* ---------------------------------------------------------------- one replica */

/* max without a libm call (fmax is an out-of-line call at -O2, and NaN cannot occur here). */
static inline double dmax(double a, double b)
{
    return a > b ? a : b;
}

rg_status rg_dsmc_system_alloc(rg_dsmc_system *sys, int64_t n, rg_error *err)
{
    memset(sys, 0, sizeof *sys);
    if (n < 2)
        return rg_fail(err, RG_EINVAL, "particles", "particles must be at least 2, got %lld",
                       (long long)n);
    size_t bytes = (size_t)n * 4 * sizeof(double);
    bytes = (bytes + 63) / 64 * 64;
    sys->mem = aligned_alloc(64, 2 * bytes);
    if (sys->mem == NULL)
        return rg_fail(err, RG_ENOMEM, "particles", "out of memory for %lld particles",
                       (long long)n);
    sys->n = n;
    sys->v = sys->mem;
    sys->w = (double *)((char *)sys->mem + bytes);
    return RG_OK;
}

void rg_dsmc_system_free(rg_dsmc_system *sys)
{
    free(sys->mem);
    sys->mem = NULL;
    sys->v = sys->w = NULL;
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

/* Two distinct uniform indices in [0, n) from one 64-bit draw when n < 2^32 (Lemire's exact
 * multiply-shift with rejection on each 32-bit half; the rejection has probability < n/2^32),
 * from two draws otherwise. b is uniform over the n−1 indices other than a. */
static inline void pair32(rg_rng *r, uint64_t n, uint64_t *a, uint64_t *b)
{
    if (n > UINT32_MAX) {
        *a = rg_rng_below(r, n);
        *b = rg_rng_below(r, n - 1);
    } else {
        uint64_t x = rg_rng_next(r);
        uint64_t m1 = (x >> 32) * n, m2 = (x & 0xffffffffu) * (n - 1);
        while (__builtin_expect((uint32_t)m1 < n, 0) || __builtin_expect((uint32_t)m2 < n - 1, 0)) {
            uint32_t t1 = (uint32_t)(-(uint32_t)n) % (uint32_t)n;
            uint32_t t2 = (uint32_t)(-(uint32_t)(n - 1)) % (uint32_t)(n - 1);
            if ((uint32_t)m1 >= t1 && (uint32_t)m2 >= t2)
                break;
            x = rg_rng_next(r);
            m1 = (x >> 32) * n, m2 = (x & 0xffffffffu) * (n - 1);
        }
        *a = m1 >> 32;
        *b = m2 >> 32;
    }
    *b += *b >= *a;
}

static inline void draw_pair(rg_dsmc_system *sys, int64_t *i, int64_t *j)
{
    uint64_t a, b;
    pair32(&sys->rng, (uint64_t)sys->n, &a, &b);
    *i = (int64_t)a;
    *j = (int64_t)b;
}

/* Refills the buffer of unit vectors uniform on the sphere (Marsaglia 1972). Branch-free: every
 * trial point is written to the next free slot and the slot is kept only when the point falls in
 * the disc (q < 1), so the rejections (21 % of the trials) cost no mispredicted branch. The kept
 * points, and so the vectors and the random sequence, are those of the plain rejection loop. */
static void fill_ebuf(rg_rng *rng, double *e)
{
    int k = 0;
    while (k < RG_DSMC_EBUF) {
        double x = rg_rng_sym(rng), y = rg_rng_sym(rng);
        double q = x * x + y * y;
        double f = 2.0 * sqrt(fabs(1.0 - q)); /* fabs: a rejected trial must not give a NaN */
        e[3 * k] = x * f, e[3 * k + 1] = y * f, e[3 * k + 2] = 1.0 - 2.0 * q;
        k += q < 1.0;
    }
}

static void set_vmax(rg_dsmc_system *sys, double vmax2)
{
    sys->vmax2 = vmax2;
    sys->gmax2 = 4.0 * vmax2;
    sys->inv_gmax = vmax2 > 0.0 ? 0.5 / sqrt(vmax2) : 0.0;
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
    double *v = sys->v, *w = sys->w;
    /* Two-temperature Maxwellian: v ~ N(0, T_t = 1), ω ~ N(0, T_r/I) with I = κ/4. */
    for (int64_t i = 0; i < n; i++) {
        /* Drawing 10^7 particles takes about a second: let a cancel through. */
        if ((i & 0xffff) == 0 && sys->cancel && __atomic_load_n(sys->cancel, __ATOMIC_RELAXED))
            return rg_fail(err, RG_ECANCELLED, "", "cancelled while drawing the initial state");
        double g[6];
        gauss2(&sys->rng, &g[0], &g[1]);
        gauss2(&sys->rng, &g[2], &g[3]);
        gauss2(&sys->rng, &g[4], &g[5]);
        v[4 * i] = g[0], v[4 * i + 1] = g[1], v[4 * i + 2] = g[2], v[4 * i + 3] = 0.0;
        w[4 * i] = g[3], w[4 * i + 1] = g[4], w[4 * i + 2] = g[5], w[4 * i + 3] = 0.0;
    }
    /* Remove the sample's mean velocity and scale to T_t = 1, T_r = θ0 exactly, so that the
     * initial state has the job's temperatures without sampling noise. */
    rg_moments m;
    rg_moments_compute(v, w, 4, (size_t)n, kappa, &m, NULL, NULL);
    double fv = 1.0 / sqrt(m.T_t), fw = sqrt(theta0 / m.T_r);
    for (int64_t i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            v[4 * i + d] = (v[4 * i + d] - m.u[d]) * fv;
            w[4 * i + d] *= fw;
        }
    sys->collisions = sys->candidates = 0;
    sys->broken = 0;
    sys->inv_g_sum = 0.0;
    sys->tau = 0.0;
    sys->sqrtT_last = 0.0;
    sys->scale_exp = 0;
    if (sys->rescale_below <= 0.0)
        sys->rescale_below = 1e-60;
    sys->max_mean_rel = 0.0;
    rg_dsmc_maintain(sys);
    sys->max_mean_rel = 0.0; /* the initial subtraction above is not a momentum drift */
    for (int k = 0; k < RG_DSMC_RING; k++)
        draw_pair(sys, &sys->ring_i[k], &sys->ring_j[k]);
    sys->ring_pos = 0;
    sys->ebuf_pos = RG_DSMC_EBUF; /* filled at the first accepted collision */
    return RG_OK;
}

void rg_dsmc_collide(rg_dsmc_system *sys, uint64_t count)
{
    double *restrict v = sys->v, *restrict w = sys->w;
    rg_rng rng = sys->rng; /* in registers for the loop */
    const rg_collision_coeffs co = sys->coeffs;
    const uint64_t n = (uint64_t)sys->n;
    double vmax2 = sys->vmax2, gmax2 = sys->gmax2, inv_gmax = sys->inv_gmax;
    double inv_g_sum = sys->inv_g_sum;
    uint64_t cand = 0, done = 0;
    int pos = sys->ring_pos, ebuf_pos = sys->ebuf_pos;
    double *ebuf = sys->ebuf;
    while (done < count) {
        int64_t i = sys->ring_i[pos], j = sys->ring_j[pos];
        /* Draw the pair for RG_DSMC_RING candidates from now and start loading it. */
        {
            uint64_t a, b;
            pair32(&rng, n, &a, &b);
            sys->ring_i[pos] = (int64_t)a;
            sys->ring_j[pos] = (int64_t)b;
            __builtin_prefetch(v + 4 * a);
            __builtin_prefetch(v + 4 * b);
            __builtin_prefetch(w + 4 * a);
            __builtin_prefetch(w + 4 * b);
        }
        pos = (pos + 1) & (RG_DSMC_RING - 1);
        cand++;
        inv_g_sum += inv_gmax;
        double *v1 = v + 4 * i, *v2 = v + 4 * j;
        double g0 = v1[0] - v2[0], g1 = v1[1] - v2[1], g2 = v1[2] - v2[2];
        double gg = g0 * g0 + g1 * g1 + g2 * g2;
        double gabs = sqrt(gg); /* before the branch: its latency overlaps the test */
        double r = rg_rng_uniform(&rng);
        /* Accept with probability |g|/g_max: |g| > r g_max. */
        if (!(gg > r * r * gmax2)) {
            /* A non-finite pair is never accepted: stop rather than spin on it for ever. */
            if (__builtin_expect(!(gg <= DBL_MAX), 0)) {
                sys->broken = 1;
                break;
            }
            continue;
        }
        /* σ̂ with density ∝ (ĝ·σ̂) on the hemisphere around ĝ: the direction of ĝ + e with e
         * uniform on the unit sphere (a sphere through the origin seen from the origin). */
        if (ebuf_pos == RG_DSMC_EBUF) {
            fill_ebuf(&rng, ebuf);
            ebuf_pos = 0;
        }
        const double *e = ebuf + 3 * ebuf_pos++;
        double s[3] = {g0 + gabs * e[0], g1 + gabs * e[1], g2 + gabs * e[2]};
        double ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
        double is = 1.0 / sqrt(dmax(ss, 1e-300)); /* ss = 0 only for e = −ĝ exactly */
        s[0] *= is, s[1] *= is, s[2] *= is;
        rg_collide(&co, s, v1, w + 4 * i, v2, w + 4 * j);
        double n1 = v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2];
        double n2 = v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2];
        double m = dmax(n1, n2);
        if (m > vmax2) { /* rare: keep g_max a strict bound */
            if (__builtin_expect(!(m <= DBL_MAX), 0)) { /* an infinite g_max rejects all */
                sys->broken = 1;
                done++;
                break;
            }
            vmax2 = m;
            gmax2 = 4.0 * m;
            inv_gmax = 0.5 / sqrt(m);
        }
        done++;
    }
    sys->rng = rng;
    sys->ring_pos = pos;
    sys->ebuf_pos = ebuf_pos;
    sys->vmax2 = vmax2, sys->gmax2 = gmax2, sys->inv_gmax = inv_gmax;
    sys->inv_g_sum = inv_g_sum;
    sys->collisions += done;
    sys->candidates += cand;
}

void rg_dsmc_maintain(rg_dsmc_system *sys)
{
    int64_t n = sys->n;
    double *v = sys->v, *w = sys->w;
    double s0 = 0, s1 = 0, s2 = 0;
    for (int64_t i = 0; i < n; i++)
        s0 += v[4 * i], s1 += v[4 * i + 1], s2 += v[4 * i + 2];
    double u0 = s0 / (double)n, u1 = s1 / (double)n, u2 = s2 / (double)n;
    double sv2 = 0, sw2 = 0, vmax2 = 0;
    for (int64_t i = 0; i < n; i++) {
        double *a = v + 4 * i, *b = w + 4 * i;
        a[0] -= u0, a[1] -= u1, a[2] -= u2;
        double x = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        sv2 += x;
        vmax2 = dmax(vmax2, x);
        sw2 += b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    }
    double T_t = sv2 / (3.0 * (double)n), T_r = sys->coeffs.kappa / 4.0 * sw2 / (3.0 * (double)n);
    if (!isfinite(T_t) || !isfinite(T_r))
        sys->broken = 1;
    double um = sqrt(u0 * u0 + u1 * u1 + u2 * u2) / sqrt(T_t);
    if (um > sys->max_mean_rel)
        sys->max_mean_rel = um;
    /* τ over the stretch since the last pass: dτ per candidate = (4/√π) √T_t / (n g_max)
     * (the candidates form a Poisson process of rate n²πσ²χ g_max/(2V), against
     * ν = 2nσ²χ√(πT_t), DESIGN.md §2 "Time"); √T_t is taken as the logarithmic mean of its
     * values at the two passes, exact for an exponential decay. */
    double sT = sqrt(T_t), a = sys->sqrtT_last;
    if (a > 0.0) {
        double lm = fabs(a - sT) < 1e-9 * a ? 0.5 * (a + sT) : (a - sT) / log(a / sT);
        sys->tau += 4.0 / sqrt(M_PI) * lm * sys->inv_g_sum / (double)n;
    }
    sys->inv_g_sum = 0.0;
    sys->sqrtT_last = sT;
    double T = 0.5 * (T_t + T_r);
    if (T < sys->rescale_below && T > 0.0) {
        /* Multiply by 2^k with 4^k T ≈ 1: exact, so nothing but the exponent changes. */
        int k = (int)floor(-0.5 * log2(T));
        double f = ldexp(1.0, k), f2 = ldexp(1.0, 2 * k);
        for (int64_t i = 0; i < 4 * n; i++) {
            v[i] *= f;
            w[i] *= f;
        }
        sv2 *= f2;
        vmax2 *= f2;
        sys->sqrtT_last *= f;
        sys->scale_exp += k;
    }
    set_vmax(sys, vmax2);
}

void rg_dsmc_measure(const rg_dsmc_system *sys, rg_moments *m, rg_histogram *hc,
                     rg_histogram *hw)
{
    rg_moments_compute(sys->v, sys->w, 4, (size_t)sys->n, sys->coeffs.kappa, m, hc, hw);
    m->T_t = ldexp(m->T_t, -2 * sys->scale_exp);
    m->T_r = ldexp(m->T_r, -2 * sys->scale_exp);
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

/* Records grid point k of replica r (right after a maintenance pass, so τ is current). */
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
    rg_dsmc_measure(sys, &m, phc, phw);
    double *q = res->q + ((size_t)r * (size_t)res->samples + (size_t)k) * RG_DSMC_NQ;
    q[RG_DQ_THETA] = m.theta, q[RG_DQ_A20] = m.a20, q[RG_DQ_A02] = m.a02;
    q[RG_DQ_A11] = m.a11, q[RG_DQ_A00_1] = m.a00_1;
    q[RG_DQ_T_T] = m.T_t, q[RG_DQ_T_R] = m.T_r;
    q[RG_DQ_C6] = m.c6, q[RG_DQ_W6] = m.w6, q[RG_DQ_C8] = m.c8, q[RG_DQ_W8] = m.w8;
    q[RG_DQ_TAU] = sys->tau;
}

/* Runs replica r to the end of the grid; 0 on success, 1 when cancelled. */
static int run_replica(run_state *st, rg_dsmc_system *sys, int r)
{
    const rg_dsmc_config *cfg = st->cfg;
    rg_rng rng = st->base;
    for (int i = 0; i < r; i++)
        rg_rng_jump(&rng);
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
        int maintained = 0;
        if (sys->collisions == next_maint) {
            rg_dsmc_maintain(sys);
            next_maint += st->maint_step;
            maintained = 1;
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
        while (k < cfg->samples && st->targets[k] == sys->collisions) {
            if (!maintained) { /* keep g_max tight at every output point too */
                rg_dsmc_maintain(sys);
                maintained = 1;
            }
            record(st, sys, r, k++);
        }
    }
    return 0;
}

static void *worker(void *arg)
{
    run_state *st = arg;
    rg_dsmc_system sys;
    rg_error e;
    rg_status s = rg_dsmc_system_alloc(&sys, st->cfg->particles, &e);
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
    if (cfg->particles < 2 || cfg->particles > ((int64_t)1 << 40))
        return rg_fail(err, RG_EINVAL, "particles", "particles must be in [2, 2^40], got %lld",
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
