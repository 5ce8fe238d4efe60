/* sim_run.c — R replicas of one job in parallel threads (rg_dsmc_run, sim.h): each replica's
 * streams from the job's seed, its run over the output grid with the maintenance passes, the
 * recorded quantities at every grid point, progress and cancellation through the hooks. Results
 * do not depend on the thread count: replica r's numbers depend on (seed, r, parameters) only.
 * What a replica is (a DSMC system, an event-driven MD system, …) comes from the engine's
 * rg_replica_ops, so every simulation engine shares this runner and the statistics.
 * Checkpoints pause every worker at a consistent point and hand the run's state
 * (sim_checkpoint.c) to the caller; a precision job's batches run one after the other, each
 * decided from the replicas done (docs/DESIGN.md, "Precision and checkpoints"). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "sim_run_internal.h"

/* The memory cap in params.c counts the recorded samples with this size. */
_Static_assert(RG_DSMC_NQ * sizeof(double) == (size_t)RG_DSMC_BYTES_PER_SAMPLE,
               "RG_DSMC_BYTES_PER_SAMPLE must match the quantities recorded per sample");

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

/* Records the failure of a replica as the run's (the first one wins) and stops the others. */
static void fail_run(run_state *st, rg_status s, const rg_error *e)
{
    pthread_mutex_lock(&st->lock);
    if (st->status == RG_OK) {
        st->status = s;
        st->err = *e;
        __atomic_store_n(&st->cancel, 1, __ATOMIC_RELAXED);
    }
    pthread_mutex_unlock(&st->lock);
}

/* With st->lock held: waits while the controller holds a pause (it reads the paused workers'
 * replicas meanwhile). */
static void pause_here(run_state *st)
{
    st->paused++;
    pthread_cond_signal(&st->cond);
    while (__atomic_load_n(&st->pause, __ATOMIC_RELAXED))
        pthread_cond_wait(&st->go, &st->lock);
    st->paused--;
}

/* The start of replica r: its initial state from its own stream, or the state a resumed run
 * saved. Sets *k and *next_maint; 0 on success, 1 when cancelled or failed. */
static int start_replica(run_state *st, void *sys, int r, int *k, uint64_t *next_maint)
{
    const rg_replica_ops *ops = st->ops;
    rg_error e;
    rg_status s;
    rep_state *rp = &st->rep[r];
    if (rp->state != NULL) { /* (set before the workers start, read-only since) */
        s = ops->restore(sys, st->cfg, rp->state, rp->state_len, &st->cancel, &e);
        *k = rp->k, *next_maint = rp->next_maint;
    } else {
        rg_rng rng = st->base;
        for (int i = 0; i < r; i++)
            rg_rng_long_jump(&rng);
        s = ops->init(sys, st->cfg, &rng, &st->cancel, &e);
        *k = 0, *next_maint = st->maint_step;
        while (s == RG_OK && *k < st->cfg->samples && st->targets[*k] == 0)
            record(st, sys, r, (*k)++);
    }
    /* cancelled, or (MD) a placement that cannot succeed: the first failure is the run's */
    if (s != RG_OK && s != RG_ECANCELLED)
        fail_run(st, s, &e);
    return s != RG_OK;
}

/* Runs replica r to the end of the grid; 0 on success, 1 when cancelled or failed. Between
 * chunks (after the maintenance pass and the records due at this collision count) it stops
 * while the controller holds a pause, its place in rep[r]: the consistent point of checkpoints. */
static int run_replica(run_state *st, void *sys, int r)
{
    const rg_dsmc_config *cfg = st->cfg;
    const rg_replica_ops *ops = st->ops;
    int k;
    uint64_t next_maint;
    if (start_replica(st, sys, r, &k, &next_maint))
        return 1;
    while (k < cfg->samples) {
        if (__atomic_load_n(&st->pause, __ATOMIC_RELAXED)) {
            pthread_mutex_lock(&st->lock);
            st->rep[r].k = k, st->rep[r].next_maint = next_maint, st->rep[r].sys = sys;
            pause_here(st);
            st->rep[r].sys = NULL;
            pthread_mutex_unlock(&st->lock);
        }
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
            rg_error e;
            rg_fail(&e, RG_ENUMERIC, "", "replica %d: %s at N = %.6g", r, ops->why(sys),
                    (double)ops->collisions(sys) / (double)cfg->particles);
            fail_run(st, RG_ENUMERIC, &e);
            return 1;
        }
        while (k < cfg->samples && st->targets[k] == ops->collisions(sys))
            record(st, sys, r, k++);
    }
    return 0;
}

/* With st->lock held: the next replica to run (resumed ones first), -1 when none is left. */
static int claim_replica(run_state *st)
{
    for (int r = 0; r < st->next_replica; r++)
        if (st->rep[r].phase == REP_RESUMABLE) {
            st->rep[r].phase = REP_RUNNING;
            return r;
        }
    if (st->next_replica >= st->replicas)
        return -1;
    st->rep[st->next_replica].phase = REP_RUNNING;
    return st->next_replica++;
}

static void *worker(void *arg)
{
    run_state *st = arg;
    rg_error e;
    void *sys = calloc(1, st->ops->system_size);
    rg_status s = sys ? st->ops->alloc(sys, st->cfg, &e)
                      : rg_fail(&e, RG_ENOMEM, "particles", "out of memory for a replica");
    if (s != RG_OK)
        fail_run(st, s, &e);
    for (int r = -1; s == RG_OK;) {
        pthread_mutex_lock(&st->lock);
        if (r >= 0) {
            /* the counters of a replica done join the run's as it ends, so a checkpoint sees
             * them with its recorded rows */
            st->rep[r].phase = REP_DONE;
            st->candidates += st->ops->candidates(sys);
            st->tc_collisions += st->ops->tc_collisions ? st->ops->tc_collisions(sys) : 0;
            if (st->ops->max_mean_rel(sys) > st->max_mean_rel)
                st->max_mean_rel = st->ops->max_mean_rel(sys);
        }
        if (__atomic_load_n(&st->pause, __ATOMIC_RELAXED))
            pause_here(st);
        r = cancelled(st) ? -1 : claim_replica(st);
        pthread_mutex_unlock(&st->lock);
        if (r < 0 || run_replica(st, sys, r))
            break;
    }
    if (s == RG_OK)
        st->ops->free(sys);
    free(sys);
    pthread_mutex_lock(&st->lock);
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
    if (cfg->more && cfg->max_replicas < cfg->replicas)
        return rg_fail(err, RG_EINVAL, "max_replicas",
                       "max_replicas (%d) must be at least the first batch, replicas = %d",
                       cfg->max_replicas, cfg->replicas);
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

/* The progress fraction at `done` collisions (non-decreasing while the estimate holds). */
static double fraction(const run_state *st, double done)
{
    if (!(st->total > st->d0))
        return 1.0;
    double f = st->f0 + (1.0 - st->f0) * (done - st->d0) / (st->total - st->d0);
    return fmin(1.0, fmax(st->f0, f));
}

/* A new estimate of the total work: the fraction goes on from where it is. */
static void set_estimate(run_state *st, double total)
{
    double done = (double)st->progress;
    st->f0 = fraction(st, done), st->d0 = done, st->total = total;
}

/* Pauses every worker at a consistent point, saves the run and hands it to the caller. */
static void take_checkpoint(run_state *st, const rg_hooks *hooks)
{
    unsigned char *buf = NULL;
    size_t len = 0;
    rg_error e;
    pthread_mutex_lock(&st->lock);
    __atomic_store_n(&st->pause, 1, __ATOMIC_RELAXED);
    while (st->paused < st->running && !cancelled(st))
        pthread_cond_wait(&st->cond, &st->lock);
    if (!cancelled(st))
        buf = rg_run_state_save(st, &len, &e); /* (NULL: no checkpoint this time) */
    __atomic_store_n(&st->pause, 0, __ATOMIC_RELAXED);
    pthread_cond_broadcast(&st->go);
    pthread_mutex_unlock(&st->lock);
    if (buf != NULL)
        (void)hooks->checkpoint(hooks->ctx, buf, len); /* a failure is the caller's to log */
    free(buf);
}

/* Runs the replicas of the current batch not done yet; the calling thread reports progress,
 * relays cancellation and takes the checkpoints. */
static rg_status run_batch(run_state *st, const rg_hooks *hooks, int *threads_used,
                           rg_error *err)
{
    int left = st->replicas - st->next_replica;
    for (int r = 0; r < st->next_replica; r++)
        left += st->rep[r].phase == REP_RESUMABLE;
    if (left == 0)
        return RG_OK;
    int T = st->cfg->threads;
    if (T == 0) {
        long c = sysconf(_SC_NPROCESSORS_ONLN);
        T = c > 0 ? (int)c : 1;
    }
    if (T > left)
        T = left;
    pthread_t *tid = malloc((size_t)T * sizeof *tid);
    int started = 0;
    if (tid != NULL) {
        pthread_mutex_lock(&st->lock);
        for (; started < T; started++) {
            if (pthread_create(&tid[started], NULL, worker, st) != 0)
                break;
            st->running++;
        }
        pthread_mutex_unlock(&st->lock);
    }
    if (started == 0) {
        free(tid);
        return rg_fail(err, RG_ENOMEM, "threads", "could not start a worker thread");
    }
    if (started > *threads_used)
        *threads_used = started;
    int can_save = st->ops->save != NULL;
    pthread_mutex_lock(&st->lock);
    while (st->running > 0) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += 100000000L;
        if (ts.tv_nsec >= 1000000000L)
            ts.tv_sec++, ts.tv_nsec -= 1000000000L;
        pthread_cond_timedwait(&st->cond, &st->lock, &ts);
        if (st->running == 0)
            break;
        pthread_mutex_unlock(&st->lock);
        if (can_save && !cancelled(st) && rg_hooks_checkpoint_due(hooks))
            take_checkpoint(st, hooks);
        double done = (double)__atomic_load_n(&st->progress, __ATOMIC_RELAXED);
        if (!cancelled(st) && rg_hooks_progress(hooks, fraction(st, done)))
            __atomic_store_n(&st->cancel, 1, __ATOMIC_RELAXED);
        pthread_mutex_lock(&st->lock);
    }
    pthread_mutex_unlock(&st->lock);
    for (int t = 0; t < started; t++)
        pthread_join(tid[t], NULL);
    free(tid);
    if (st->status != RG_OK) {
        if (err)
            *err = st->err;
        return st->status;
    }
    if (cancelled(st))
        return rg_fail(err, RG_ECANCELLED, "", "the simulation was cancelled");
    return RG_OK;
}

rg_status rg_run_grow(run_state *st, int R, rg_error *err)
{
    rg_dsmc_result *res = st->res;
    size_t S = (size_t)res->samples, old = (size_t)res->replicas, n = (size_t)R;
    size_t bc = (size_t)res->hist_c_bins + 1, bw = (size_t)res->hist_w_bins + 1;
    double *q = realloc(res->q, n * S * RG_DSMC_NQ * sizeof *q);
    if (q != NULL)
        res->q = q;
    uint64_t *hc = q ? realloc(res->hist_c, n * bc * sizeof *hc) : NULL;
    if (hc != NULL)
        res->hist_c = hc;
    uint64_t *hw = hc ? realloc(res->hist_w, n * bw * sizeof *hw) : NULL;
    if (hw != NULL)
        res->hist_w = hw;
    rep_state *rep = hw ? realloc(st->rep, n * sizeof *rep) : NULL;
    if (rep == NULL)
        return rg_fail(err, RG_ENOMEM, "replicas", "out of memory for %d replicas", R);
    st->rep = rep;
    memset(res->q + old * S * RG_DSMC_NQ, 0, (n - old) * S * RG_DSMC_NQ * sizeof *q);
    memset(res->hist_c + old * bc, 0, (n - old) * bc * sizeof *hc);
    memset(res->hist_w + old * bw, 0, (n - old) * bw * sizeof *hw);
    memset(rep + old, 0, (n - old) * sizeof *rep);
    res->replicas = st->replicas = R;
    return RG_OK;
}

/* The run's fixed parts: the result's histogram layout, the targets, the steps, the streams. */
static rg_status setup(run_state *st, const rg_dsmc_config *cfg, rg_dsmc_result *res,
                       rg_error *err)
{
    int S = cfg->samples;
    res->samples = S;
    res->hist_c_bins = cfg->hist_c_bins ? cfg->hist_c_bins : 120;
    res->hist_c_width = cfg->hist_c_width > 0 ? cfg->hist_c_width : 0.05;
    res->hist_w_bins = cfg->hist_w_bins ? cfg->hist_w_bins : 400;
    res->hist_w_width = cfg->hist_w_width > 0 ? cfg->hist_w_width : 0.05;
    for (int k = 0; k < S; k++)
        res->hist_points += cfg->N[k] >= cfg->hist_from;
    memset(st, 0, sizeof *st);
    st->cfg = cfg;
    st->res = res;
    st->ops = cfg->ops ? cfg->ops : &rg_dsmc_replicas;
    st->targets = malloc((size_t)S * sizeof(uint64_t));
    if (st->targets == NULL)
        return rg_fail(err, RG_ENOMEM, "samples", "out of memory for the result arrays");
    double n = (double)cfg->particles;
    for (int k = 0; k < S; k++)
        st->targets[k] = (uint64_t)llround(cfg->N[k] * n);
    double me = cfg->maintain_every > 0 ? cfg->maintain_every : 0.5;
    st->maint_step = (uint64_t)fmax(1.0, round(me * n));
    st->chunk = 1 << 16;
    rg_rng_seed(&st->base, cfg->seed);
    st->status = RG_OK;
    if (rg_run_grow(st, cfg->replicas, err) != RG_OK)
        return rg_fail(err, RG_ENOMEM, "samples", "out of memory for the result arrays");
    /* A precision run guesses one more batch until its first decision. */
    int guess = cfg->more ? 2 * cfg->replicas : cfg->replicas;
    if (cfg->more && guess > cfg->max_replicas)
        guess = cfg->max_replicas;
    st->total = (double)st->targets[S - 1] * guess;
    return RG_OK;
}

/* Starts from the caller's saved state when it is usable, else says why and starts afresh. */
static void resume(run_state *st, const rg_hooks *hooks)
{
    if (hooks == NULL || hooks->resume == NULL)
        return;
    rg_error e;
    rg_status s = st->ops->save == NULL
                      ? rg_fail(&e, RG_EINVAL, "resume", "this engine saves no state")
                      : rg_run_state_load(st, hooks->resume, hooks->resume_len, &e);
    if (s != RG_OK)
        rg_hooks_resume_refused(hooks, e.message);
}

rg_status rg_dsmc_run(const rg_dsmc_config *cfg, const rg_hooks *hooks, rg_dsmc_result *res,
                      rg_error *err)
{
    memset(res, 0, sizeof *res);
    rg_status s = check_config(cfg, err);
    if (s != RG_OK)
        return s;
    double t_start = now_seconds();
    run_state st;
    if ((s = setup(&st, cfg, res, err)) != RG_OK) {
        free(st.targets), free(st.rep);
        rg_dsmc_result_free(res);
        return s;
    }
    pthread_mutex_init(&st.lock, NULL);
    pthread_cond_init(&st.cond, NULL);
    pthread_cond_init(&st.go, NULL);
    resume(&st, hooks);
    uint64_t progress0 = st.progress; /* (done before this call: not in its rate) */
    int threads_used = 0;
    for (;;) {
        if ((s = run_batch(&st, hooks, &threads_used, err)) != RG_OK)
            break;
        res->batches++;
        if (cfg->more == NULL)
            break;
        double t = now_seconds() - t_start;
        rg_batch_info info = {res->batches, t,
                              t > 0 ? (double)(st.progress - progress0) / t : 0.0};
        int want = cfg->more(cfg->more_ctx, res, &info);
        if (want > cfg->max_replicas)
            want = cfg->max_replicas;
        if (want <= st.replicas)
            break;
        set_estimate(&st, (double)st.targets[cfg->samples - 1] * want);
        if ((s = rg_run_grow(&st, want, err)) != RG_OK)
            break;
    }
    free(st.targets);
    free(st.rep);
    pthread_mutex_destroy(&st.lock);
    pthread_cond_destroy(&st.cond);
    pthread_cond_destroy(&st.go);
    if (s != RG_OK) {
        rg_dsmc_result_free(res);
        return s;
    }
    res->collisions = st.progress;
    res->candidates = st.candidates;
    res->tc_collisions = st.tc_collisions;
    res->max_mean_rel = st.max_mean_rel;
    res->threads_used = threads_used;
    res->wall_seconds = now_seconds() - t_start;
    return RG_OK;
}
