/* store.h — the SQLite layer of roughgasd: schema, connections, jobs, results, sweeps.
 *
 * One database file in WAL mode. Each thread that touches the store takes a connection from a
 * small pool (workers keep their own). Every function that writes does so in one transaction
 * (BEGIN IMMEDIATE), so a job's result and its final state appear together or not at all, and
 * no job is claimed twice. The store owns every SQL statement of the daemon. Functions return an
 * rg_status: RG_OK, RG_ENOTFOUND (no such id), RG_ECONFLICT (the job's state forbids it) or
 * RG_ESTORE (logged with SQLite's message). */
#ifndef RG_STORE_H
#define RG_STORE_H

#include <jansson.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdint.h>

#include "auth.h"
#include "errors.h"
#include "jobstate.h"
#include "params.h"
#include "rg_error.h"

#define RG_STORE_POOL_MAX 64

typedef struct {
    char *path;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    sqlite3 *idle[RG_STORE_POOL_MAX];
    int n_idle, n_open;
} rg_store;

/* Opens (creating) the database, sets WAL/foreign keys, applies the embedded migrations past
 * PRAGMA user_version, and refuses a database newer than this build. On failure err says why. */
rg_status rg_store_open(rg_store *st, const char *path, rg_error *err);
void rg_store_close(rg_store *st);

/* A connection of the pool (NULL when none can be opened); give it back with rg_store_put. */
sqlite3 *rg_store_get(rg_store *st);
void rg_store_put(rg_store *st, sqlite3 *db);
/* A connection outside the pool, for a thread that keeps it (a worker), and its end. */
sqlite3 *rg_store_connect(rg_store *st);
void rg_store_disconnect(sqlite3 *db);

/* A consistent copy of the database at dest (SQLite's online backup, a few pages at a time, so
 * the daemon's writers are held up only briefly; a new file, refused when dest exists). On
 * failure err says why. */
rg_status rg_store_backup(sqlite3 *db, const char *dest, rg_error *err);

/* Whether the database answers a query (for /healthz). */
rg_status rg_store_ping(sqlite3 *db);

/* The schema version this build writes. */
int rg_store_schema_version(void);

/* Start-up recovery: jobs left `running` by a dead daemon go back to `queued` (attempts kept),
 * or to `failed` once they used max_attempts, or to `cancelled` when a cancel was pending.
 * *requeued and *abandoned count them. */
rg_status rg_store_recover(sqlite3 *db, int max_attempts, int *requeued, int *abandoned);

/* Submission outcome. */
enum { RG_SUBMIT_NEW = 0, RG_SUBMIT_CACHED = 1, RG_SUBMIT_RERUN = 2 };
/* Who submits, and the queue limits that apply to them. Every submission, a cache hit too, adds
 * their interest (with the label) in the job; a re-run starts afresh with theirs alone. */
typedef struct {
    int64_t user_id;       /* 0: nobody (a daemon without accounts) */
    const char *label;     /* the request's "label", NULL when none */
    double user_quota;     /* core-seconds of queued and running work the user may have; 0 = no cap */
    int64_t queue_cap;     /* jobs queued in all; 0 = no cap */
    double user_storage;   /* bytes the user's results may take, stored and expected; 0 = no cap */
} rg_submitter;
/* What a refused submission exceeded (RG_EQUOTA). */
typedef struct {
    int user;              /* 1: the user's quota, 0: the daemon's queue, RG_QUOTA_STORAGE: the
                            * user's storage (used, limit in bytes) */
    double used, limit;    /* core-seconds (user) or queued jobs (queue), after the submission */
} rg_quota_excess;
/* Submits one job: inserts it, or finds the job with the same cache key (a cache hit), or puts a
 * failed/cancelled job with that key back in the queue (a re-run). Inside a transaction the
 * caller opened (in_tx = 1; the caller checks the quota with rg_store_quota_check) or in its
 * own, where the quota is checked before committing: RG_EQUOTA (nothing stored, *ex says what)
 * when over it. */
rg_status rg_store_submit(sqlite3 *db, const rg_params *p, int in_tx, const rg_submitter *who,
                          int64_t *id, int *outcome, rg_quota_excess *ex);
enum { RG_QUOTA_STORAGE = 2 };
/* Inside a transaction: RG_EQUOTA when the queue or who's queued work is over its cap, or who's
 * storage (the stored_bytes of their finished jobs and the estimated_bytes of their queued and
 * running ones) over --user-storage. */
rg_status rg_store_quota_check(sqlite3 *db, const rg_submitter *who, rg_quota_excess *ex);

/* What a job of p is expected to take in the store (its document and rows), in bytes: a function
 * of the kind and the samples of its curves. */
double rg_store_estimate_bytes(const rg_params *p);

/* The job as the API shows it (a new object), or NULL with *rc = RG_ENOTFOUND/ERROR. */
rg_status rg_store_job_json(sqlite3 *db, int64_t id, json_t **out);

/* The job's state. */
rg_status rg_store_job_state(sqlite3 *db, int64_t id, rg_job_state *state);

/* The filters of GET /v1/jobs and GET /v1/sweeps: NULL / NaN / 0 = any. */
typedef struct {
    const char *state, *kind, *user, *label;
    double alpha, beta;
    double since; /* created at or after this Unix time; 0: any */
    int newest;   /* newest first (id descending): then "after" means ids below it */
} rg_job_filter;
/* GET /v1/jobs: at most limit rows matching f past after (0: from the start), in id order
 * (f->newest: descending). Sets *out to {"jobs":[…],"next":id|null}. */
rg_status rg_store_list_jobs(sqlite3 *db, const rg_job_filter *f, int limit, int64_t after,
                             json_t **out);

/* The stored result document text (malloc'd) of a succeeded job. RG_ECONFLICT when the
 * job exists but has no result (*state says which). */
rg_status rg_store_result_text(sqlite3 *db, int64_t id, char **text, rg_job_state *state);

/* Interests (store_interests.c, schema/012): each user who submits a job or a sweep (or hits the
 * cache for it) holds an interest in it, with their own labels. A job counts against the quotas
 * of its holder: the earliest interest still held (the next one when that is withdrawn); a cache
 * hit by another user costs them nothing while someone earlier holds the job. */
typedef enum { RG_INTEREST_JOB = 0, RG_INTEREST_SWEEP = 1 } rg_interest_of;
typedef enum {
    RG_CANCEL_MINE,         /* a member: withdraws their interest (RG_EFORBIDDEN when none) */
    RG_CANCEL_MINE_OR_STOP, /* an admin, or nobody: theirs, or stops the job when they hold none */
    RG_CANCEL_STOP          /* stops the job outright, whoever holds it */
} rg_cancel_mode;
typedef struct {
    rg_job_state state; /* the job's state after it (queued → cancelled once stopped) */
    int held;           /* the caller held an interest */
    int64_t others;     /* users still holding one */
    int stopped;        /* no one wants it any more: queued → cancelled, running → cancel requested */
} rg_withdrawal;
/* DELETE /v1/jobs/{id} by user_id (0: nobody), in one transaction: withdraws their interest while
 * other users hold one; when no one else does, the job stops (keeping the interests it had, a
 * record of whose it was). A finished job: RG_ECONFLICT (w->state). */
rg_status rg_store_withdraw(sqlite3 *db, int64_t id, int64_t user_id, rg_cancel_mode mode,
                            rg_withdrawal *w);
/* Stops a job outright (RG_CANCEL_STOP): a queued job becomes cancelled at once (*now_state
 * "cancelled"); a running one is flagged (the worker stops it, *now_state "running"). A finished
 * job: RG_ECONFLICT. */
rg_status rg_store_cancel(sqlite3 *db, int64_t id, rg_job_state *now_state);
/* Adds and removes labels of user_id's interest in a job or sweep (one transaction); the last
 * label removed leaves the interest without one. RG_ENOTFOUND: no such thing; RG_EFORBIDDEN:
 * the user holds no interest in it. */
rg_status rg_store_labels(sqlite3 *db, rg_interest_of what, int64_t id, int64_t user_id,
                          const char *const *add, int n_add, const char *const *remove,
                          int n_remove);

/* Worker side. Claims the oldest queued job (state → running, attempts + 1, one transaction).
 * Returns RG_OK with *id, *params (malloc'd canonical text) and the job's own wall-time
 * budget *max_seconds (0: none given), RG_ENOTFOUND when the queue is empty. */
rg_status rg_store_claim(sqlite3 *db, int64_t *id, char **params, int *attempts, double *max_seconds);
/* A claimed job of a batch. */
typedef struct {
    int64_t id;
    char *params;        /* malloc'd canonical text */
    int attempts;
    double max_seconds;  /* 0: none given */
} rg_claimed;
/* Claims the oldest queued job and, when it is of `kind`, the queued jobs after it up to max in
 * all, as long as they are of that kind too (the queue's order is kept): one transaction.
 * RG_OK with *n ≥ 1 jobs in id order, RG_ENOTFOUND when the queue is empty. */
rg_status rg_store_claim_batch(sqlite3 *db, const char *kind, int max, rg_claimed *out, int *n);
/* The job's own "threads" as submitted (0: it gave none). */
rg_status rg_store_job_threads(sqlite3 *db, int64_t id, int *threads);
/* Records progress and ETA of a running job; *cancel is set when a cancel was requested. */
rg_status rg_store_progress(sqlite3 *db, int64_t id, double fraction, double eta, int *cancel);
/* A running job saved a checkpoint: it made progress, so the runs that died before are not held
 * against it (attempts back to 1; the cap on attempts stops a job that dies before it saves). */
rg_status rg_store_checkpointed(sqlite3 *db, int64_t id);
/* Stores the result document and every row derived from it, and marks the job succeeded: one
 * transaction. */
rg_status rg_store_finish_ok(sqlite3 *db, int64_t id, const json_t *doc);
/* The same for n jobs at once (a worker's batch, rg_store_claim_batch): one transaction for
 * all. ran (NULL: now) holds each job's start and end (Unix s), its started_at and finished_at. */
rg_status rg_store_finish_ok_batch(sqlite3 *db, int n, const int64_t *ids, const json_t *const *docs,
                                   const double (*ran)[2]);
/* Marks a job failed or cancelled with err. */
rg_status rg_store_finish_err(sqlite3 *db, int64_t id, rg_job_state state, const rg_error *err);
/* Puts a running job back in the queue (drain at shutdown), not counting the attempt. */
rg_status rg_store_requeue(sqlite3 *db, int64_t id);
/* A running job whose engine stopped early (cancel or shutdown), in one transaction: cancelled
 * with err when a cancel is pending (*cancelled = 1), else back in the queue without counting
 * the attempt (*cancelled = 0). */
rg_status rg_store_stopped(sqlite3 *db, int64_t id, const rg_error *err, int *cancelled);

/* Sweeps: creates the sweep and its points (each through rg_store_submit) in one transaction.
 * pts holds n parameter sets. *cached counts the cache hits. A sweep has a key, the SHA-256 of
 * its points' cache keys in order: when a sweep with that key exists, nothing is submitted and
 * *existing is set (1) with *sweep_id its id. RG_EQUOTA (nothing stored) when its new jobs
 * would take the queue or the user over a cap. */
rg_status rg_store_sweep_create(sqlite3 *db, const char *body, const rg_params *pts, int n,
                                const rg_submitter *who, int64_t *sweep_id, int *cached,
                                int *existing, rg_quota_excess *ex);
/* GET /v1/sweeps: {"sweeps":[{"id","kind","points","user","label","created_at"}…],"next"},
 * filtered by f's kind, user, label, since, and alpha, beta (a sweep with a point there);
 * paged and ordered as rg_store_list_jobs. */
rg_status rg_store_list_sweeps(sqlite3 *db, const rg_job_filter *f, int limit, int64_t after,
                               json_t **out);
/* GET /v1/sweeps/{id}: {"id","kind","points_total","done","failed","progress","state",
 * "eta_seconds","points":[…]}; n_workers scales the ETA. */
rg_status rg_store_sweep_json(sqlite3 *db, int64_t id, int n_workers, json_t **out);

/* The web page's list of sweeps: the newest limit, newest first, each with its request (the
 * page shows its α and β). Sets *out to
 * {"sweeps":[{"id","kind","points_total","created_at","request"}…]}. */
rg_status rg_store_recent_sweeps(sqlite3 *db, int limit, json_t **out);

/* The filters of GET /v1/curves (NULL/NaN = any; parameters match to 1e-12). */
typedef struct {
    const char *kind;
    double alpha, beta, kappa;
} rg_result_filter;
/* The ids of the first (at most limit) succeeded jobs matching f with id > after, in id order,
 * into ids[]; *n of them. */
rg_status rg_store_result_ids(sqlite3 *db, const rg_result_filter *f, int64_t after, int limit,
                              int64_t *ids, int *n);
/* Job id's parameters (as the API shows them) and result document text (malloc'd):
 * RG_ENOTFOUND when it has none (any more). */
rg_status rg_store_result_of(sqlite3 *db, int64_t id, json_t **params, char **doc);

/* Accounts (store_users.c). A user by the hash of a token: RG_ENOTFOUND for none. */
rg_status rg_store_user_by_token(sqlite3 *db, const char *token_hash, rg_user *u);
/* RG_ECONFLICT when the name is taken. */
rg_status rg_store_user_add(sqlite3 *db, const char *name, rg_role role, const char *token_hash);
/* A new token hash (RG_ENOTFOUND: no such user). */
rg_status rg_store_user_set_token(sqlite3 *db, const char *name, const char *token_hash);
rg_status rg_store_user_remove(sqlite3 *db, const char *name);
/* The number of users (0: the daemon has no accounts). */
rg_status rg_store_user_count(sqlite3 *db, int64_t *n);
/* {"users":[{"name","role","created_at","queued_seconds","stored_bytes","expected_bytes"}…]}:
 * stored_bytes what their jobs' results take, expected_bytes the estimates of their queued and
 * running jobs. */
rg_status rg_store_user_list(sqlite3 *db, json_t **out);
/* Deletes failed and cancelled jobs that finished before `before` (Unix s) and that no sweep
 * holds, with their rows; *deleted counts them. */
rg_status rg_store_clean(sqlite3 *db, double before, int64_t *deleted);
/* Frees a user's space (one transaction): of what they hold an interest in, deletes their sweeps
 * whose points all finished before `before` and no other user holds, then their jobs finished
 * (succeeded, failed or cancelled) before it that no sweep holds and no other user wants, with
 * their result rows; from such a sweep or job that another user holds too, their interest is
 * withdrawn (it passes to the next holder). *deleted counts the jobs deleted, *freed their
 * stored bytes. RG_ENOTFOUND: no such user. */
rg_status rg_store_clean_user(sqlite3 *db, const char *name, double before, int64_t *deleted,
                              double *freed);
/* The stored bytes of every job's result (for /metrics). */
rg_status rg_store_stored_bytes(sqlite3 *db, double *bytes);

/* For /metrics: job counts per state into counts[5] (queued, running, succeeded, failed,
 * cancelled) and the total of DSMC collisions in stored results. */
rg_status rg_store_counts(sqlite3 *db, int64_t counts[RG_NJOBSTATES], double *collisions);


#endif
