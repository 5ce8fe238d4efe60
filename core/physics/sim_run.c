/* sim_run.c — R replicas of one job in parallel threads (rg_dsmc_run, sim.h): each replica's
 * streams from the job's seed, its run over the output grid with the maintenance passes, the
 * recorded quantities at every grid point, progress and cancellation through the hooks. Results
 * do not depend on the thread count: replica r's numbers depend on (seed, r, parameters) only.
 * What a replica is (a DSMC system, an event-driven MD system, …) comes from the engine's
 * rg_replica_ops, so every simulation engine shares this runner and the statistics. */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "dsmc.h"

/* The memory cap in params.c counts the recorded samples with this size. */
_Static_assert(RG_DSMC_NQ * sizeof(double) == (size_t)RG_DSMC_BYTES_PER_SAMPLE,
               "RG_DSMC_BYTES_PER_SAMPLE must match the quantities recorded per sample");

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
    const rg_replica_ops *ops;  /* what a replica is */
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


void rg_replica_put_moments(double *q, const rg_moments *m, int se, int sew)
{
    q[RG_DQ_THETA] = m->theta, q[RG_DQ_A20] = m->a20, q[RG_DQ_A02] = m->a02;
    q[RG_DQ_A11] = m->a11, q[RG_DQ_A00_1] = m->a00_1;
    q[RG_DQ_T_T] = ldexp(m->T_t, -2 * se), q[RG_DQ_T_R] = ldexp(m->T_r, -2 * sew);
    q[RG_DQ_LN_T_T] = rg_ln_T_unscaled(m->T_t, se);
    q[RG_DQ_LN_T_R] = rg_ln_T_unscaled(m->T_r, sew);
    q[RG_DQ_C6] = m->c6, q[RG_DQ_W6] = m->w6, q[RG_DQ_C8] = m->c8, q[RG_DQ_W8] = m->w8;
}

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
    st->ops->measure(sys, res->q + ((size_t)r * (size_t)res->samples + (size_t)k) * RG_DSMC_NQ,
                    phc, phw);
}

/* Runs replica r to the end of the grid; 0 on success, 1 when cancelled or failed. */
static int run_replica(run_state *st, void *sys, int r)
{
    const rg_dsmc_config *cfg = st->cfg;
    const rg_replica_ops *ops = st->ops;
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
        ops->advance(sys, next - cur);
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
    rg_error e;
    void *sys = calloc(1, st->ops->system_size);
    rg_status s = sys ? st->ops->alloc(sys, st->cfg, &e)
                      : rg_fail(&e, RG_ENOMEM, "particles", "out of memory for a replica");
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
        if (run_replica(st, sys, r))
            break;
        cand += st->ops->candidates(sys);
        tc += st->ops->tc_collisions ? st->ops->tc_collisions(sys) : 0;
        if (st->ops->max_mean_rel(sys) > mm)
            mm = st->ops->max_mean_rel(sys);
    }
    if (s == RG_OK)
        st->ops->free(sys);
    free(sys);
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
    st.ops = cfg->ops ? cfg->ops : &rg_dsmc_replicas;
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
        return rg_fail(err, RG_ECANCELLED, "", "the simulation was cancelled");
    }
    res->collisions = st.progress;
    res->candidates = st.candidates;
    res->tc_collisions = st.tc_collisions;
    res->max_mean_rel = st.max_mean_rel;
    res->threads_used = started;
    res->wall_seconds = now_seconds() - t_start;
    return RG_OK;
}
