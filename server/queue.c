/* queue.c — the local executor (executor.h), the default: a pool of worker threads that claim a
 * queued job, run it through the core and store the result.
 *
 * Jobs run only here, never in an HTTP callback. A worker owns one SQLite connection. Claiming
 * is one write transaction (rg_store_claim_batch: a job, or a batch of queued theory jobs in the
 * queue's order), so two workers never get the same job. While a job
 * runs, its progress hook writes progress and ETA at most every PROGRESS_EVERY seconds and reads
 * back the cancel flag that DELETE /v1/jobs/{id} sets; the engine then stops within its own
 * hook period (≤ 0.25 s), which keeps cancellation well inside a second. A DSMC or MD job saves
 * its whole state into the state directory every --checkpoint-seconds and when the daemon stops,
 * and a job claimed again resumes from it (docs/API.md, "Checkpoints"). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "checkpoint.h"
#include "engine.h"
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
    int ck_on;      /* the job checkpoints (a simulation kind, and checkpoints enabled) */
    int stop_saved; /* the save asked by the daemon's stop was made (or skipped) */
    rg_ckpt_job ck;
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

/* ---- checkpoints: the engine asks whether one is due, then hands its state over ---- */

static int on_checkpoint_due(void *ctx)
{
    run_ctx *r = ctx;
    if (!r->ck_on || r->cancelled)
        return 0;
    if (atomic_load(&r->srv->stopping)) /* once, before the engine stops for the shutdown */
        return !r->stop_saved;
    return rg_ckpt_due(&r->ck);
}

static int on_checkpoint(void *ctx, const void *state, size_t len)
{
    run_ctx *r = ctx;
    rg_server *srv = r->srv;
    if (atomic_load(&srv->stopping))
        r->stop_saved = 1;
    /* The bound counts the directory as it is, less this job's file that the save replaces. */
    double bytes, own = 0.0;
    long files;
    rg_checkpoint_usage(srv->state_dir, &bytes, &files);
    struct stat st;
    if (stat(r->ck.path, &st) == 0)
        own = (double)st.st_size;
    if (bytes - own + (double)len > srv->checkpoint_max_bytes) {
        r->ck.last += r->ck.every; /* (asked again an interval later) */
        rg_log("job %lld checkpoint skipped: %zu bytes would take %s past "
               "--checkpoint-max-bytes %.0f (%.0f bytes in %ld files)", (long long)r->id, len,
               srv->state_dir, srv->checkpoint_max_bytes, bytes, files);
        return 1;
    }
    rg_error err;
    rg_error_clear(&err);
    if (rg_ckpt_save(&r->ck, state, len, &err) != RG_OK) {
        rg_log("job %lld checkpoint not saved: %s", (long long)r->id, err.message);
        return 1;
    }
    rg_store_checkpointed(r->db, r->id);
    rg_log("job %lld checkpoint saved (%zu bytes%s)", (long long)r->id, len,
           r->stop_saved ? ", daemon stopping" : "");
    return 0;
}

static void on_resume_refused(void *ctx, const char *why)
{
    run_ctx *r = ctx;
    rg_log("job %lld checkpoint %s refused by the engine (%s): starting from zero",
           (long long)r->id, r->ck.path, why);
    rg_checkpoint_remove(r->ck.path, NULL);
}

/* Before the run: the job's checkpoint read (resumed, refused or none) and the hooks set. */
static void checkpoint_start(run_ctx *r, const rg_params *p, rg_hooks *hooks)
{
    rg_server *srv = r->srv;
    r->ck_on = srv->state_dir[0] && srv->checkpoint_seconds > 0.0 && rg_engine_simulates(p->kind);
    if (!r->ck_on)
        return;
    char path[sizeof srv->state_dir + 32];
    rg_checkpoint_path(srv->state_dir, r->id, path, sizeof path);
    rg_error err;
    rg_error_clear(&err);
    if (rg_ckpt_begin(&r->ck, path, p, srv->checkpoint_seconds, &err) != RG_OK)
        rg_log("job %lld %s: starting from zero", (long long)r->id, err.message);
    else if (r->ck.resume)
        rg_log("job %lld resuming from its checkpoint (%zu bytes)", (long long)r->id,
               r->ck.resume_len);
    hooks->checkpoint_due = on_checkpoint_due;
    hooks->checkpoint = on_checkpoint;
    hooks->resume = r->ck.resume;
    hooks->resume_len = r->ck.resume_len;
    hooks->resume_refused = on_resume_refused;
}

/* After the run: the checkpoint goes once the job has ended (a requeued job keeps it). */
static void checkpoint_finish(run_ctx *r, sqlite3 *db)
{
    if (!r->ck_on)
        return;
    rg_job_state st = RG_JOB_RUNNING;
    int ended = rg_store_job_state(db, r->id, &st) == RG_OK && st != RG_JOB_QUEUED &&
                st != RG_JOB_RUNNING;
    rg_ckpt_end(&r->ck, ended);
}

/* How long a worker keeps a finished job's result in memory while the store refuses it (a full
 * disk, an I/O error) before it records the job failed instead; and the longest pause between
 * two tries. */
#define STORE_PATIENCE 600.0
#define STORE_BACKOFF_MAX 5.0

/* Retries an outcome write with backoff (0.2 s doubling to STORE_BACKOFF_MAX) for up to
 * patience seconds (INFINITY: until it succeeds), and while the daemon is not stopping: the
 * outcome stays in memory, the row `running` with the worker holding it, so cancel and the
 * cache see a job that is still being finished. srv->store_failing counts the workers doing
 * so, for /healthz and /metrics. At shutdown the row stays `running` and start-up recovery
 * puts it back in the queue: a job ends requeued or finished, never stuck. */
static int with_retry(rg_server *srv, int rc_first, double patience, int (*again)(void *),
                      void *arg)
{
    int rc = rc_first;
    double t0 = rg_now(), pause = 0.2;
    for (int i = 0; rc == RG_ESTORE; i++) {
        atomic_fetch_add(&srv->store_failures, 1);
        if (i == 0) {
            atomic_fetch_add(&srv->store_failing, 1);
            rg_log("the store refuses a job's outcome: the worker keeps it and retries");
        }
        if ((atomic_load(&srv->stopping) && i >= 3) || rg_now() - t0 > patience)
            break;
        struct timespec ts = {(time_t)pause, (long)((pause - floor(pause)) * 1e9)};
        nanosleep(&ts, NULL);
        pause = fmin(2.0 * pause, STORE_BACKOFF_MAX);
        rc = again(arg);
    }
    if (rc_first == RG_ESTORE) /* (counted at its first failure) */
        atomic_fetch_sub(&srv->store_failing, 1);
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

/* A job that ends failed with err, logged only once the store has it. */
static void end_failed(rg_server *srv, sqlite3 *db, int64_t id, const rg_error *err, double wall)
{
    end_args a = {db, id, err, 0};
    if (with_retry(srv, fail_again(&a), INFINITY, fail_again, &a) != RG_OK) {
        rg_log("job %lld left running (the store refuses writes; recovered at start-up)",
               (long long)id);
        return;
    }
    atomic_fetch_add(&srv->jobs_finished, 1);
    rg_log("job %lld running -> failed (%s %s: %s, %.3f s)", (long long)id,
           rg_status_name(err->code), err->field, err->message, wall);
}

/* Stores n succeeded jobs of one kind in one transaction, retried as a whole (with_retry);
 * ran: each one's start and end. When the store still refuses it after STORE_PATIENCE, each
 * job ends failed; at a shutdown they stay running, for start-up recovery to queue again. */
static void store_succeeded(rg_server *srv, sqlite3 *db, rg_kind kind, int n, const int64_t *ids,
                            const json_t *const *docs, const double (*ran)[2])
{
    if (n == 0)
        return;
    ok_args a = {db, n, ids, docs, ran};
    int rc = with_retry(srv, finish_ok_again(&a), STORE_PATIENCE, finish_ok_again, &a);
    for (int i = 0; i < n; i++) {
        double wall = ran[i][1] - ran[i][0];
        if (rc == RG_OK) {
            rg_log("job %lld running -> succeeded (%.3f s)", (long long)ids[i], wall);
            atomic_fetch_add(&srv->jobs_succeeded, 1);
            const json_t *c = json_object_get(docs[i], "collisions");
            if (kind == RG_KIND_DSMC && json_is_number(c))
                rg_count_dsmc(srv, json_number_value(c), wall);
            atomic_fetch_add(&srv->jobs_finished, 1);
        } else if (atomic_load(&srv->stopping)) { /* not one retried end per job of a batch */
            rg_log("job %lld left running (the store refuses writes; recovered at start-up)",
                   (long long)ids[i]);
        } else {
            rg_error err;
            rg_fail(&err, RG_EINTERNAL, "", "the result could not be stored");
            end_failed(srv, db, ids[i], &err, wall);
        }
    }
}

/* Runs a claimed job, its checkpoint read first (r: the caller's, for checkpoint_finish once
 * the job's end is stored). RG_OK: *doc is its document, for the caller to store, and ran its
 * start and end; otherwise (failed, cancelled, stopped) its end is stored here. */
static rg_status run_claimed(rg_slot *slot, sqlite3 *db, const rg_claimed *c, run_ctx *r,
                             rg_kind *kind, json_t **doc, double ran[2])
{
    rg_server *srv = slot->srv;
    int64_t id = c->id;
    *doc = NULL;
    *r = (run_ctx){.srv = srv, .slot = slot, .db = db, .id = id, .cancelled = 0, .ck_on = 0};
    rg_params p;
    if (rg_claimed_params(srv, db, id, c->params, &p))
        return RG_EINVAL;
    *kind = p.kind;
    rg_error err;
    rg_error_clear(&err);
    /* Every simulation kind shares the cores among the workers (MD jobs once took one thread per
     * core in every worker); theory jobs have no threads and ignore it. */
    p.threads = srv->job_threads;
    /* The job's budget, else the daemon's (--max-job-seconds): no job holds a worker for ever. */
    p.max_seconds = c->max_seconds > 0.0 ? c->max_seconds : srv->limits.max_seconds;
    rg_log("job %lld queued -> running (%s, attempt %d)", (long long)id, rg_kind_name(p.kind),
           c->attempts);
    r->t0 = rg_now();
    r->last = r->t0;
    rg_hooks hooks = {.progress = on_progress, .ctx = r};
    checkpoint_start(r, &p, &hooks);
    rg_status s = rg_job_run(&p, &hooks, doc, &err);
    ran[0] = r->t0;
    ran[1] = rg_now();
    double wall = ran[1] - r->t0;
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
        if (with_retry(srv, stopped_again(&a), INFINITY, stopped_again, &a) != RG_OK)
            rg_log("job %lld left running (the store refuses writes; recovered at start-up)",
                   (long long)id);
        else if (a.cancelled) {
            atomic_fetch_add(&srv->jobs_finished, 1);
            rg_log("job %lld running -> cancelled (%.3f s)", (long long)id, wall);
        } else {
            atomic_fetch_add(&srv->jobs_requeued, 1);
            rg_log("job %lld running -> queued (%s, %.3f s)", (long long)id,
                   r->cancelled ? "cancel withdrawn" : "daemon stopping", wall);
        }
    } else {
        end_failed(srv, db, id, &err, wall);
    }
    return s;
}

/* Theory jobs take about a millisecond: a worker claims up to this many queued ones at once
 * and stores their results in one transaction, two transactions per batch instead of per job.
 * (A batch of the slowest ones, near beta = -1, takes well under a second.) */
#define BATCH_MAX 32

typedef struct {
    int n;
    rg_kind kind;
    int64_t ids[BATCH_MAX];
    json_t *docs[BATCH_MAX];
    double ran[BATCH_MAX][2];
} pending;

static void store_pending(rg_server *srv, sqlite3 *db, pending *q)
{
    store_succeeded(srv, db, q->kind, q->n, q->ids, (const json_t *const *)q->docs,
                    (const double (*)[2])q->ran);
    for (int i = 0; i < q->n; i++)
        json_decref(q->docs[i]);
    q->n = 0;
}

/* Runs a claimed batch in order and stores what succeeded; at a shutdown the jobs not started
 * go back to the queue. A job that checkpoints (never a theory job, so alone in its batch) has
 * its result stored before its checkpoint goes (checkpoint_finish reads the job's state). */
static void run_batch(rg_slot *slot, sqlite3 *db, rg_claimed *c, int n)
{
    rg_server *srv = slot->srv;
    pending q = {.n = 0, .kind = RG_KIND_THEORY};
    for (int i = 0; i < n; i++) {
        if (i > 0 && atomic_load(&srv->stopping)) {
            for (int k = i; k < n; k++)
                if (rg_store_requeue(db, c[k].id) == RG_OK)
                    atomic_fetch_add(&srv->jobs_requeued, 1);
            break;
        }
        atomic_store(&slot->cancel_id, 0);
        atomic_store(&slot->job, (long long)c[i].id);
        run_ctx r;
        if (run_claimed(slot, db, &c[i], &r, &q.kind, &q.docs[q.n], q.ran[q.n]) == RG_OK)
            q.ids[q.n++] = c[i].id;
        if (r.ck_on)
            store_pending(srv, db, &q);
        checkpoint_finish(&r, db);
        atomic_store(&slot->job, 0);
    }
    store_pending(srv, db, &q);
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
