/* queue.c — the local executor (executor.h), the default: a pool of worker threads that claim a
 * queued job, run it through the core and store the result.
 *
 * Jobs run only here, never in an HTTP callback. A worker owns one SQLite connection. Claiming
 * is one write transaction (rg_store_claim_batch: a job, or a batch of queued theory jobs in the
 * queue's order), so two workers never get the same job. While a job
 * runs, its progress hook writes progress and ETA at most every PROGRESS_EVERY seconds and reads
 * back the cancel flag that DELETE /v1/jobs/{id} sets; the engine then stops within its own
 * hook period (≤ 0.25 s), which keeps cancellation well inside a second. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "executor.h"
#include "job.h"

#define PROGRESS_EVERY 0.2 /* seconds between progress writes of one job */
#define WORKER_NICE 10     /* workers (and the engine threads they start) yield to HTTP threads */

typedef struct {
    rg_server *srv;
    rg_slot *slot;
    sqlite3 *db;
    int64_t id;
    double t0, last;
    double t1, f1; /* the first progress report with work done (t1 = 0: none yet) */
    int cancelled; /* a user asked to cancel (as opposed to a shutdown) */
} run_ctx;

/* The ETA (rg_eta_seconds) from the first report with work done. */
static double eta_seconds(run_ctx *r, double t, double fraction)
{
    if (r->t1 == 0.0) {
        if (fraction > 0.0)
            r->t1 = t, r->f1 = fraction;
        return NAN;
    }
    return rg_eta_seconds(r->t1, r->f1, t, fraction);
}

static int on_progress(void *ctx, double fraction)
{
    run_ctx *r = ctx;
    if (atomic_load(&r->srv->stopping))
        return 1;
    if (atomic_load(&r->slot->cancel_id) == (long long)r->id)
        r->cancelled = 1;
    double t = rg_now();
    double eta = eta_seconds(r, t, fraction);
    if (t - r->last >= PROGRESS_EVERY) {
        r->last = t;
        int cancel = 0;
        if (rg_store_progress(r->db, r->id, fraction, eta, &cancel) == RG_OK && cancel)
            r->cancelled = 1;
    }
    return r->cancelled;
}

/* Retries a store write a few times: a result must not be lost to a transient error. */
static int with_retry(int rc_first, int (*again)(void *), void *arg)
{
    int rc = rc_first;
    for (int i = 0; rc == RG_ESTORE && i < 3; i++) {
        struct timespec ts = {0, 200000000};
        nanosleep(&ts, NULL);
        rc = again(arg);
    }
    return rc;
}

typedef struct {
    sqlite3 *db;
    int n;
    const int64_t *ids;
    const json_t *const *docs;
    const double (*ran)[2];
} ok_args;

static int finish_ok_again(void *a)
{
    ok_args *o = a;
    return rg_store_finish_ok_batch(o->db, o->n, o->ids, o->docs, o->ran);
}

/* The end of a job that did not succeed, as a retryable store write. */
typedef struct {
    sqlite3 *db;
    int64_t id;
    const rg_error *err;
    int cancelled; /* out, for stopped_again */
} end_args;

static int stopped_again(void *a)
{
    end_args *o = a;
    return rg_store_stopped(o->db, o->id, o->err, &o->cancelled);
}

static int fail_again(void *a)
{
    end_args *o = a;
    return rg_store_finish_err(o->db, o->id, RG_JOB_FAILED, o->err);
}

/* Stores n succeeded jobs of one kind in one transaction (retried); ran: each one's start and
 * end. A result that cannot be stored fails its job. */
static void store_succeeded(rg_server *srv, sqlite3 *db, rg_kind kind, int n, const int64_t *ids,
                            const json_t *const *docs, const double (*ran)[2])
{
    if (n == 0)
        return;
    ok_args a = {db, n, ids, docs, ran};
    int rc = with_retry(finish_ok_again(&a), finish_ok_again, &a);
    for (int i = 0; i < n; i++) {
        double wall = ran[i][1] - ran[i][0];
        if (rc == RG_OK) {
            rg_log("job %lld running -> succeeded (%.3f s)", (long long)ids[i], wall);
            atomic_fetch_add(&srv->jobs_succeeded, 1);
            const json_t *c = json_object_get(docs[i], "collisions");
            if (kind == RG_KIND_DSMC && json_is_number(c))
                rg_count_dsmc(srv, json_number_value(c), wall);
        } else {
            rg_error err;
            rg_fail(&err, RG_EINTERNAL, "", "the result could not be stored");
            rg_store_finish_err(db, ids[i], RG_JOB_FAILED, &err);
            rg_log("job %lld running -> failed (the result could not be stored)",
                   (long long)ids[i]);
        }
        atomic_fetch_add(&srv->jobs_finished, 1);
    }
}

/* Runs a claimed job. RG_OK: *doc is its document, for the caller to store, and ran its start
 * and end; otherwise (failed, cancelled, stopped) its end is stored here. */
static rg_status run_claimed(rg_slot *slot, sqlite3 *db, const rg_claimed *c, rg_params *p,
                             json_t **doc, double ran[2])
{
    rg_server *srv = slot->srv;
    int64_t id = c->id;
    *doc = NULL;
    if (rg_claimed_params(srv, db, id, c->params, p))
        return RG_EINVAL;
    rg_error err;
    rg_error_clear(&err);
    /* Every simulation kind shares the cores among the workers (MD jobs once took one thread per
     * core in every worker); theory jobs have no threads and ignore it. */
    p->threads = srv->job_threads;
    /* The job's budget, else the daemon's (--max-job-seconds): no job holds a worker for ever. */
    p->max_seconds = c->max_seconds > 0.0 ? c->max_seconds : srv->limits.max_seconds;
    rg_log("job %lld queued -> running (%s, attempt %d)", (long long)id, rg_kind_name(p->kind),
           c->attempts);
    run_ctx r = {.srv = srv, .slot = slot, .db = db, .id = id, .t0 = rg_now(), .last = 0.0, .cancelled = 0};
    r.last = r.t0;
    rg_hooks hooks = {.progress = on_progress, .ctx = &r};
    rg_status s = rg_job_run(p, &hooks, doc, &err);
    ran[0] = r.t0;
    ran[1] = rg_now();
    double wall = ran[1] - r.t0;
    if (s == RG_OK)
        return RG_OK;
    json_decref(*doc);
    *doc = NULL;
    if (s == RG_ECANCELLED) {
        /* Stopped early, by a cancel or by the shutdown. The store decides from the row: a
         * cancel still pending ends it cancelled; otherwise (shutdown, or a cancel withdrawn by
         * a resubmission of the same job) it goes back to the queue. */
        rg_fail(&err, RG_ECANCELLED, "", "cancelled while running");
        end_args a = {db, id, &err, 0};
        with_retry(stopped_again(&a), stopped_again, &a);
        if (a.cancelled) {
            atomic_fetch_add(&srv->jobs_finished, 1);
            rg_log("job %lld running -> cancelled (%.3f s)", (long long)id, wall);
        } else {
            atomic_fetch_add(&srv->jobs_requeued, 1);
            rg_log("job %lld running -> queued (%s, %.3f s)", (long long)id,
                   r.cancelled ? "cancel withdrawn" : "daemon stopping", wall);
        }
    } else {
        end_args a = {db, id, &err, 0};
        with_retry(fail_again(&a), fail_again, &a);
        atomic_fetch_add(&srv->jobs_finished, 1);
        rg_log("job %lld running -> failed (%s %s: %s)", (long long)id, rg_status_name(err.code),
               err.field, err.message);
    }
    return s;
}

/* Theory jobs take about a millisecond: a worker claims up to this many queued ones at once
 * and stores their results in one transaction, two transactions per batch instead of per job.
 * (A batch of the slowest ones, near beta = -1, takes well under a second.) */
#define BATCH_MAX 32

/* Runs a claimed batch in order and stores what succeeded; at a shutdown the jobs not started
 * go back to the queue. */
static void run_batch(rg_slot *slot, sqlite3 *db, rg_claimed *c, int n)
{
    rg_server *srv = slot->srv;
    int64_t ids[BATCH_MAX];
    json_t *docs[BATCH_MAX];
    double ran[BATCH_MAX][2];
    int ok = 0;
    rg_kind kind = RG_KIND_THEORY;
    for (int i = 0; i < n; i++) {
        if (i > 0 && atomic_load(&srv->stopping)) {
            for (int k = i; k < n; k++)
                if (rg_store_requeue(db, c[k].id) == RG_OK)
                    atomic_fetch_add(&srv->jobs_requeued, 1);
            break;
        }
        atomic_store(&slot->cancel_id, 0);
        atomic_store(&slot->job, (long long)c[i].id);
        rg_params p;
        if (run_claimed(slot, db, &c[i], &p, &docs[ok], ran[ok]) == RG_OK) {
            ids[ok++] = c[i].id;
            kind = p.kind;
        }
        atomic_store(&slot->job, 0);
    }
    store_succeeded(srv, db, kind, ok, ids, (const json_t *const *)docs, (const double (*)[2])ran);
    for (int i = 0; i < ok; i++)
        json_decref(docs[i]);
}

static void *worker_main(void *arg)
{
    rg_slot *slot = arg;
    rg_server *srv = slot->srv;
    /* On Linux nice is per thread and inherited by the threads this one creates: a saturated
     * worker pool then leaves the CPU to the request threads first, which keeps status
     * requests fast while every worker runs a DSMC job. */
    if (setpriority(PRIO_PROCESS, (id_t)syscall(SYS_gettid), WORKER_NICE) != 0)
        rg_log("worker: could not lower its priority (%s)", strerror(errno));
    sqlite3 *db = rg_store_connect(&srv->store);
    if (db == NULL) {
        rg_log("worker: cannot open the database");
        return NULL;
    }
    while (!atomic_load(&srv->stopping)) {
        rg_claimed batch[BATCH_MAX];
        int n = 0;
        if (rg_store_claim_batch(db, rg_kind_name(RG_KIND_THEORY), BATCH_MAX, batch, &n) ==
            RG_OK) {
            atomic_fetch_add(&srv->jobs_claimed, n);
            run_batch(slot, db, batch, n);
            for (int i = 0; i < n; i++)
                free(batch[i].params);
            continue;
        }
        /* Empty queue (or a failed claim): sleep until a submission or the next tick. */
        rg_server_nap(srv);
    }
    rg_store_disconnect(db);
    return NULL;
}

static rg_status local_recover(sqlite3 *db, int max_attempts, int *requeued, int *abandoned,
                               int *attached)
{
    *attached = 0;
    return rg_store_recover(db, max_attempts, requeued, abandoned);
}

static int local_start(rg_server *srv)
{
    srv->workers = calloc((size_t)srv->n_workers, sizeof *srv->workers);
    srv->slots = calloc((size_t)srv->n_workers, sizeof *srv->slots);
    if (srv->workers == NULL || srv->slots == NULL) {
        srv->n_workers = 0;
        return -1;
    }
    for (int i = 0; i < srv->n_workers; i++) {
        srv->slots[i].srv = srv;
        int e = pthread_create(&srv->workers[i], NULL, worker_main, &srv->slots[i]);
        if (e != 0) {
            rg_log("cannot start worker %d: %s", i, strerror(e));
            srv->n_workers = i;
            return -1;
        }
    }
    return 0;
}

static void local_stop(rg_server *srv)
{
    atomic_store(&srv->stopping, 1);
    rg_server_kick(srv);
    for (int i = 0; i < srv->n_workers; i++)
        pthread_join(srv->workers[i], NULL);
    free(srv->workers);
    free(srv->slots);
    srv->workers = NULL;
    srv->slots = NULL;
}

/* The worker running job id, if any, is flagged: its progress hook stops the engine. */
static void local_cancel(rg_server *srv, int64_t id)
{
    for (int i = 0; i < srv->n_workers; i++)
        if (atomic_load(&srv->slots[i].job) == (long long)id)
            atomic_store(&srv->slots[i].cancel_id, (long long)id);
}

const rg_executor rg_executor_local = {"local", local_recover, local_start, local_stop,
                                       local_cancel};
