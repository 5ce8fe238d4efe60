/* dsmc_run.c — R replicas of one job in parallel threads (rg_dsmc_run): each replica's streams
 * from the job's seed, its run over the output grid with the maintenance passes, the recorded
 * quantities at every grid point, progress and cancellation through the hooks. Results do not
 * depend on the thread count: replica r's numbers depend on (seed, r, parameters) only. The
 * replicas are DSMC systems or event-driven MD systems (md.h), through one small table of what
 * a replica does (replica_ops), so both engines share this runner and the statistics. */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "dsmc_internal.h"
#include "md.h"

/* What a replica does, for either engine. */
typedef struct {
    rg_status (*alloc)(void *sys, const rg_dsmc_config *cfg, rg_error *err);
    void (*free)(void *sys);
    rg_status (*init)(void *sys, const rg_dsmc_config *cfg, const rg_rng *rng, const int *cancel,
                      rg_error *err);
    void (*collide)(void *sys, uint64_t count);
    void (*maintain)(void *sys);
    /* The quantities of the current state into q[RG_DSMC_NQ], adding to the histograms. */
    void (*record)(void *sys, double *q, rg_histogram *hc, rg_histogram *hw);
    uint64_t (*collisions)(const void *sys);
    uint64_t (*candidates)(const void *sys);
    uint64_t (*tc_collisions)(const void *sys);
    double (*max_mean_rel)(const void *sys);
    int (*broken)(const void *sys);
    const char *(*why)(const void *sys); /* what broke */
} replica_ops;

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
    uint64_t tc_collisions;     /* under lock */
    double max_mean_rel;        /* under lock */
    const replica_ops *ops;     /* DSMC or MD */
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


/* The moments of either engine into their slots; T_t, T_r and their logarithms in absolute
 * units (the velocities were multiplied by 2^se, the spins by 2^sew): as doubles, 0 once they
 * underflow (near N ≈ 700 at α = 0.5), and as logarithms, which hold at any N. */
static void put_moments(double *q, const rg_moments *m, int se, int sew)
{
    q[RG_DQ_THETA] = m->theta, q[RG_DQ_A20] = m->a20, q[RG_DQ_A02] = m->a02;
    q[RG_DQ_A11] = m->a11, q[RG_DQ_A00_1] = m->a00_1;
    q[RG_DQ_T_T] = ldexp(m->T_t, -2 * se), q[RG_DQ_T_R] = ldexp(m->T_r, -2 * sew);
    q[RG_DQ_LN_T_T] = rg_ln_T_unscaled(m->T_t, se);
    q[RG_DQ_LN_T_R] = rg_ln_T_unscaled(m->T_r, sew);
    q[RG_DQ_C6] = m->c6, q[RG_DQ_W6] = m->w6, q[RG_DQ_C8] = m->c8, q[RG_DQ_W8] = m->w8;
}

/* ---- DSMC replicas */

static rg_status dsmc_alloc(void *sys, const rg_dsmc_config *cfg, rg_error *err)
{
    rg_status s = rg_dsmc_system_alloc(sys, cfg->particles, err);
    if (s == RG_OK && cfg->portable)
        ((rg_dsmc_system *)sys)->simd = 0;
    return s;
}

static void dsmc_free(void *sys)
{
    rg_dsmc_system_free(sys);
}

static rg_status dsmc_init(void *p, const rg_dsmc_config *cfg, const rg_rng *rng,
                           const int *cancel, rg_error *err)
{
    rg_dsmc_system *sys = p;
    sys->rescale_below = cfg->rescale_below;
    sys->cancel = cancel;
    return rg_dsmc_system_init(sys, cfg->alpha, cfg->beta, cfg->kappa, cfg->theta0, rng, err);
}

static void dsmc_collide(void *sys, uint64_t count)
{
    rg_dsmc_collide(sys, count);
}

static void dsmc_maintain(void *sys)
{
    rg_dsmc_maintain(sys);
}

/* Brings τ up to date with the measured T_t first (the majorant is left as the last maintenance
 * pass made it: refreshing it at every point of a dense grid would cost a pass over the
 * particles each time). */
static void dsmc_record(void *p, double *q, rg_histogram *hc, rg_histogram *hw)
{
    rg_dsmc_system *sys = p;
    rg_moments m;
    dsmc_measure_scaled(sys, &m, hc, hw);
    dsmc_advance_tau(sys, m.T_t);
    put_moments(q, &m, sys->scale_exp, sys->scale_exp_w);
    q[RG_DQ_CANDIDATES] = (double)sys->candidates;
    q[RG_DQ_TAU] = sys->tau;
    q[RG_DQ_FLOW] = q[RG_DQ_DENSVAR] = NAN;
}

static uint64_t dsmc_collisions(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->collisions;
}

static uint64_t dsmc_candidates(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->candidates;
}

static uint64_t zero(const void *sys)
{
    (void)sys;
    return 0;
}

static double dsmc_max_mean_rel(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->max_mean_rel;
}

static int dsmc_broken(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->broken;
}

static const char *dsmc_why(const void *sys)
{
    (void)sys;
    return "the velocities stopped being finite";
}

static const replica_ops dsmc_replicas = {dsmc_alloc,       dsmc_free,       dsmc_init,
                                          dsmc_collide,     dsmc_maintain,   dsmc_record,
                                          dsmc_collisions,  dsmc_candidates, zero,
                                          dsmc_max_mean_rel, dsmc_broken,    dsmc_why};

/* ---- MD replicas */

static rg_status md_alloc(void *sys, const rg_dsmc_config *cfg, rg_error *err)
{
    return rg_md_system_alloc(sys, cfg->particles, cfg->packing_fraction, err);
}

static void md_free(void *sys)
{
    rg_md_system_free(sys);
}

static rg_status md_init(void *p, const rg_dsmc_config *cfg, const rg_rng *rng,
                         const int *cancel, rg_error *err)
{
    rg_md_system *sys = p;
    sys->rescale_below = cfg->rescale_below;
    sys->cancel = cancel;
    return rg_md_system_init(sys, cfg->alpha, cfg->beta, cfg->kappa, cfg->theta0, rng, err);
}

static void md_collide(void *sys, uint64_t count)
{
    rg_md_collide(sys, count);
}

static void md_maintain(void *sys)
{
    rg_md_maintain(sys);
}

/* τ is τ_B χ_CS: the reduced time with the Carnahan–Starling Enskog rate (the document also
 * gives the measured N/τ_B). */
static void md_record(void *p, double *q, rg_histogram *hc, rg_histogram *hw)
{
    rg_md_system *sys = p;
    rg_moments m;
    rg_md_measure_scaled(sys, &m, hc, hw);
    put_moments(q, &m, sys->scale_exp, sys->scale_exp_w);
    q[RG_DQ_CANDIDATES] = (double)sys->events;
    double phi = sys->phi;
    q[RG_DQ_TAU] = sys->tau_b * (1.0 - 0.5 * phi) / ((1.0 - phi) * (1.0 - phi) * (1.0 - phi));
    rg_md_homogeneity(sys, &q[RG_DQ_FLOW], &q[RG_DQ_DENSVAR]);
}

static uint64_t md_collisions(const void *sys)
{
    return ((const rg_md_system *)sys)->collisions;
}

static uint64_t md_events(const void *sys)
{
    return ((const rg_md_system *)sys)->events;
}

static uint64_t md_tc(const void *sys)
{
    return ((const rg_md_system *)sys)->tc_collisions;
}

static double md_max_mean_rel(const void *sys)
{
    return ((const rg_md_system *)sys)->max_mean_rel;
}

static int md_broken(const void *sys)
{
    return ((const rg_md_system *)sys)->broken;
}

static const char *md_why(const void *sys)
{
    return ((const rg_md_system *)sys)->broken == 2
               ? "inelastic collapse: most collisions of a maintenance interval came within t_c "
                 "of a particle's previous one (the TC model had to make them elastic)"
               : "the velocities stopped being finite, or nothing was left to collide";
}

static const replica_ops md_replicas = {md_alloc,      md_free,       md_init,      md_collide,
                                        md_maintain,   md_record,     md_collisions, md_events,
                                        md_tc,         md_max_mean_rel, md_broken,  md_why};

/* Records grid point k of replica r. */
static void record(run_state *st, void *sys, int r, int k)
{
    rg_dsmc_result *res = st->res;
    rg_histogram hc, hw, *phc = NULL, *phw = NULL;
    if (st->cfg->N[k] >= st->cfg->hist_from) {
        hc.bins = res->hist_c_bins, hc.width = res->hist_c_width;
        hc.counts = res->hist_c + (size_t)r * (size_t)(res->hist_c_bins + 1);
        hw.bins = res->hist_w_bins, hw.width = res->hist_w_width;
        hw.counts = res->hist_w + (size_t)r * (size_t)(res->hist_w_bins + 1);
        phc = &hc, phw = &hw;
    }
    st->ops->record(sys, res->q + ((size_t)r * (size_t)res->samples + (size_t)k) * RG_DSMC_NQ,
                    phc, phw);
}

/* Runs replica r to the end of the grid; 0 on success, 1 when cancelled or failed. */
static int run_replica(run_state *st, void *sys, int r)
{
    const rg_dsmc_config *cfg = st->cfg;
    const replica_ops *ops = st->ops;
    rg_rng rng = st->base;
    for (int i = 0; i < r; i++)
        rg_rng_long_jump(&rng);
    rg_error e;
    rg_status s = ops->init(sys, cfg, &rng, &st->cancel, &e);
    if (s != RG_OK) {
        /* cancelled, or (MD) a placement that cannot succeed: the first failure is the run's */
        if (s != RG_ECANCELLED) {
            pthread_mutex_lock(&st->lock);
            if (st->status == RG_OK) {
                st->status = s;
                st->err = e;
                __atomic_store_n(&st->cancel, 1, __ATOMIC_RELAXED);
            }
            pthread_mutex_unlock(&st->lock);
        }
        return 1;
    }
    uint64_t next_maint = st->maint_step;
    int k = 0;
    while (k < cfg->samples && st->targets[k] == 0)
        record(st, sys, r, k++);
    while (k < cfg->samples) {
        uint64_t cur = ops->collisions(sys), next = st->targets[k];
        if (next_maint < next)
            next = next_maint;
        if (cur + st->chunk < next)
            next = cur + st->chunk;
        ops->collide(sys, next - cur);
        __atomic_fetch_add(&st->progress, ops->collisions(sys) - cur, __ATOMIC_RELAXED);
        if (cancelled(st))
            return 1;
        if (ops->collisions(sys) == next_maint) {
            ops->maintain(sys);
            next_maint += st->maint_step;
        }
        if (ops->broken(sys)) {
            pthread_mutex_lock(&st->lock);
            if (st->status == RG_OK) {
                st->status = rg_fail(&st->err, RG_ENUMERIC, "", "replica %d: %s at N = %.6g", r,
                                     ops->why(sys),
                                     (double)ops->collisions(sys) / (double)cfg->particles);
                __atomic_store_n(&st->cancel, 1, __ATOMIC_RELAXED);
            }
            pthread_mutex_unlock(&st->lock);
            return 1;
        }
        while (k < cfg->samples && st->targets[k] == ops->collisions(sys))
            record(st, sys, r, k++);
    }
    return 0;
}

static void *worker(void *arg)
{
    run_state *st = arg;
    union {
        rg_dsmc_system dsmc;
        rg_md_system md;
    } sys;
    rg_error e;
    rg_status s = st->ops->alloc(&sys, st->cfg, &e);
    uint64_t cand = 0, tc = 0;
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
        cand += st->ops->candidates(&sys);
        tc += st->ops->tc_collisions(&sys);
        if (st->ops->max_mean_rel(&sys) > mm)
            mm = st->ops->max_mean_rel(&sys);
    }
    if (s == RG_OK)
        st->ops->free(&sys);
    pthread_mutex_lock(&st->lock);
    st->candidates += cand;
    st->tc_collisions += tc;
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
    st.ops = cfg->md ? &md_replicas : &dsmc_replicas;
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
    res->tc_collisions = st.tc_collisions;
    if (cfg->md) {
        double phi = cfg->packing_fraction;
        res->box_side = cbrt((double)cfg->particles * M_PI / (6.0 * phi));
        res->chi_cs = (1.0 - 0.5 * phi) / ((1.0 - phi) * (1.0 - phi) * (1.0 - phi));
    }
    res->max_mean_rel = st.max_mean_rel;
    res->threads_used = started;
    res->wall_seconds = now_seconds() - t_start;
    return RG_OK;
}
