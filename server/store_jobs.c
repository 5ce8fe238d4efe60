/* store_jobs.c — the life of a job in the store: submission (the cache and re-runs), the job
 * as the API shows it, listings, the result text, cancel, and the worker's side (claim,
 * progress, the end states, requeue). See store.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_internal.h"
#include "store_slurm.h"

/* ---- submission ---- */

/* The job's own wall-time budget, or NULL for the daemon's default. */
static void bind_budget(sqlite3_stmt *s, int col, const rg_params *p)
{
    if (p->max_seconds > 0.0)
        sqlite3_bind_double(s, col, p->max_seconds);
    else
        sqlite3_bind_null(s, col);
}

char *store_cache_key(const rg_params *p, char **canon_out)
{
    char *canon = rg_params_canonical(p);
    if (canon == NULL)
        return NULL;
    const char *ev = rg_engine_version(p->kind);
    size_t klen = strlen(canon) + strlen(ev) + 2;
    char *key = malloc(klen);
    if (key)
        snprintf(key, klen, "%s %s", canon, ev);
    if (key && canon_out)
        *canon_out = canon;
    else
        free(canon);
    return key;
}

double rg_store_estimate_bytes(const rg_params *p)
{
    /* The engine's row knows what its results take (engine.h, stored_bytes_per_*). */
    return rg_engine_stored_bytes(p);
}

/* The submitter's columns: user (NULL for nobody), label, estimated cost, the job's own
 * threads (NULL when it gave none). */
static void bind_who(sqlite3_stmt *s, int col, const rg_params *p, const rg_submitter *who)
{
    if (who && who->user_id > 0)
        sqlite3_bind_int64(s, col, who->user_id);
    else
        sqlite3_bind_null(s, col);
    if (who && who->label)
        sqlite3_bind_text(s, col + 1, who->label, -1, SQLITE_STATIC);
    else
        sqlite3_bind_null(s, col + 1);
    sqlite3_bind_double(s, col + 2, rg_engine_cost_seconds(p));
    if (p->threads > 0)
        sqlite3_bind_int(s, col + 3, p->threads);
    else
        sqlite3_bind_null(s, col + 3);
}

/* ---- the cache for precision targets ---- */

#define PRECISION_CANDIDATES 32 /* stored jobs of one physics looked at, at most */

/* A precision request that no row has the key of: a succeeded job of the same physics key and
 * engine version whose document already meets its targets (rg_precision_met) answers it.
 * RG_OK with *id, RG_ENOTFOUND when none does (or p has no targets), RG_ESTORE. */
static rg_status precision_lookup(sqlite3 *db, const rg_params *p, int64_t *id)
{
    if (!rg_params_precision(p))
        return RG_ENOTFOUND;
    char *pk = rg_params_physics_key(p);
    if (pk == NULL)
        return RG_ESTORE;
    sqlite3_stmt *s = store_prep(db, "SELECT j.id, r.document, r.packed FROM jobs j JOIN results "
                                     "r ON r.job_id=j.id WHERE j.physics_key=?1 AND "
                                     "j.engine_version=?2 AND j.state=:succeeded ORDER BY j.id "
                                     "LIMIT ?3");
    rg_status rc = s ? RG_ENOTFOUND : RG_ESTORE;
    if (s) {
        sqlite3_bind_text(s, 1, pk, -1, SQLITE_STATIC);
        sqlite3_bind_text(s, 2, rg_engine_version(p->kind), -1, SQLITE_STATIC);
        sqlite3_bind_int(s, 3, PRECISION_CANDIDATES);
        int step = SQLITE_DONE;
        while (rc == RG_ENOTFOUND && (step = sqlite3_step(s)) == SQLITE_ROW) {
            char *text = store_result_text(s, 1, 2); /* (only theory is packed: never here) */
            json_t *doc = text ? json_loads(text, 0, NULL) : NULL;
            free(text);
            if (doc && rg_precision_met(p, doc))
                *id = sqlite3_column_int64(s, 0), rc = RG_OK;
            json_decref(doc);
        }
        if (rc == RG_ENOTFOUND && step != SQLITE_DONE) {
            store_log_db(db, "precision lookup");
            rc = RG_ESTORE;
        }
        sqlite3_finalize(s);
    }
    free(pk);
    return rc;
}

/* The physics key of a new simulation job, for later precision lookups. */
static rg_status note_physics_key(sqlite3 *db, int64_t id, const rg_params *p)
{
    if (!rg_engine_simulates(p->kind))
        return RG_OK;
    char *pk = rg_params_physics_key(p);
    sqlite3_stmt *s = pk ? store_prep(db, "UPDATE jobs SET physics_key=?2 WHERE id=?1") : NULL;
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        sqlite3_bind_text(s, 2, pk, -1, free);
        return store_run(db, s);
    }
    free(pk);
    return RG_ESTORE;
}

static rg_status submit_tx(sqlite3 *db, const rg_params *p, const rg_submitter *who, int64_t *id,
                           int *outcome)
{
    char *canon = NULL, *key = store_cache_key(p, &canon);
    if (key == NULL)
        return RG_ESTORE;
    const char *ev = rg_engine_version(p->kind);
    rg_status rc = RG_ESTORE;
    sqlite3_stmt *s = store_prep_kept(db, "SELECT id, state, cancel_requested FROM jobs WHERE cache_key=?1");
    if (s == NULL)
        goto out;
    sqlite3_bind_text(s, 1, key, -1, SQLITE_STATIC);
    int step = sqlite3_step(s);
    if (step == SQLITE_ROW) {
        *id = sqlite3_column_int64(s, 0);
        int state = rg_job_state_from_name(store_col_text(s, 1));
        int rerun = state == RG_JOB_FAILED || state == RG_JOB_CANCELLED;
        int cancelling = state == RG_JOB_RUNNING && sqlite3_column_int(s, 2) != 0;
        store_keep(s);
        if (cancelling) {
            /* Asked for again while its stop is pending: no one wanted it any more (the
             * interests it keeps are of those who withdrew or were stopped), this submission
             * does, so the stop is lifted (the worker, if it already stopped, puts the job back
             * in the queue: rg_store_stopped) and it is held by this submitter alone. The same
             * user asking again simply wants it again. */
            s = store_prep(db, "UPDATE jobs SET cancel_requested=0 WHERE id=?1");
            if (s)
                sqlite3_bind_int64(s, 1, *id);
            rc = store_run(db, s);
            s = rc == RG_OK ? store_prep(db, "DELETE FROM job_interests WHERE job_id=?1 AND "
                                             "coalesce(user_id, 0)<>?2") : NULL;
            if (s) {
                sqlite3_bind_int64(s, 1, *id);
                sqlite3_bind_int64(s, 2, who && who->user_id > 0 ? who->user_id : 0);
            }
            if (rc == RG_OK)
                rc = store_run(db, s);
            *outcome = RG_SUBMIT_CACHED;
            goto interest;
        }
        if (!rerun) {
            *outcome = RG_SUBMIT_CACHED;
            rc = RG_OK;
            goto interest;
        }
        /* A failed or cancelled job does not block a re-run: the same row starts afresh. */
        s = store_prep(db, "UPDATE jobs SET state=:queued, progress=0, eta_seconds=NULL, attempts=0, "
                     "cancel_requested=0, created_at=?2, started_at=NULL, finished_at=NULL, "
                     "error_code=NULL, error_field=NULL, error_message=NULL, max_seconds=?3, "
                     "user_id=?4, label=COALESCE(?5, label), cost_seconds=?6, threads=?7, "
                     "stored_bytes=0, estimated_bytes=?8 WHERE id=?1");
        if (s) {
            sqlite3_bind_int64(s, 1, *id);
            sqlite3_bind_double(s, 2, rg_now());
            bind_budget(s, 3, p);
            bind_who(s, 4, p, who);
            sqlite3_bind_double(s, 8, rg_store_estimate_bytes(p));
        }
        rc = store_run(db, s);
        *outcome = RG_SUBMIT_RERUN;
        /* A re-run starts afresh: its interests are this submitter's alone. */
        s = rc == RG_OK ? store_prep(db, "DELETE FROM job_interests WHERE job_id=?1") : NULL;
        if (s)
            sqlite3_bind_int64(s, 1, *id);
        if (rc == RG_OK)
            rc = store_run(db, s);
        goto interest;
    }
    store_keep(s);
    if (step != SQLITE_DONE) {
        store_log_db(db, "submit lookup");
        goto out;
    }
    if ((rc = precision_lookup(db, p, id)) != RG_ENOTFOUND) { /* met by a stored job */
        *outcome = RG_SUBMIT_CACHED;
        goto interest;
    }
    rc = RG_ESTORE;
    s = store_prep(db, "INSERT INTO jobs (kind, params, engine_version, cache_key, alpha, beta, kappa, "
                 "created_at, max_seconds, user_id, label, cost_seconds, threads, params_doc, "
                 "estimated_bytes) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, "
                 "?14, ?15)");
    if (s == NULL)
        goto out;
    sqlite3_bind_text(s, 1, rg_kind_name(p->kind), -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 2, canon, -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 3, ev, -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 4, key, -1, SQLITE_STATIC);
    sqlite3_bind_double(s, 5, p->alpha);
    sqlite3_bind_double(s, 6, p->beta);
    sqlite3_bind_double(s, 7, p->kappa);
    sqlite3_bind_double(s, 8, rg_now());
    bind_budget(s, 9, p);
    bind_who(s, 10, p, who);
    sqlite3_bind_double(s, 15, rg_store_estimate_bytes(p));
    json_t *doc = rg_params_to_json(p);
    char *doc_text = doc ? rg_json_dump_params(doc) : NULL;
    json_decref(doc);
    if (doc_text) /* else NULL: the job is shown from its canonical text */
        sqlite3_bind_text(s, 14, doc_text, -1, free);
    rc = store_run(db, s);
    if (rc == RG_OK) {
        *id = sqlite3_last_insert_rowid(db);
        *outcome = RG_SUBMIT_NEW;
        rc = note_physics_key(db, *id, p);
    }
interest:
    if (rc == RG_OK)
        rc = store_interest_add(db, RG_INTEREST_JOB, *id, who ? who->user_id : 0,
                                who ? who->label : NULL);
out:
    free(canon);
    free(key);
    return rc;
}

/* The storage quota: what who's finished jobs hold and their queued and running ones are
 * expected to (a sweep's new points are in by now, so it is their sum). */
static rg_status storage_check(sqlite3 *db, const rg_submitter *who, rg_quota_excess *ex)
{
    if (who == NULL || who->user_storage <= 0.0 || who->user_id <= 0)
        return RG_OK;
    sqlite3_stmt *s = store_prep(db, "SELECT total(CASE WHEN state IN (:queued, :running) THEN "
                                     "estimated_bytes ELSE stored_bytes END) FROM jobs WHERE holder_id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, who->user_id);
    rg_status rc = RG_ESTORE;
    if (sqlite3_step(s) == SQLITE_ROW) {
        double bytes = sqlite3_column_double(s, 0);
        rc = RG_OK;
        if (bytes > who->user_storage) {
            *ex = (rg_quota_excess){RG_QUOTA_STORAGE, bytes, who->user_storage};
            rc = RG_EQUOTA;
        }
    } else {
        store_log_db(db, "storage quota");
    }
    sqlite3_finalize(s);
    return rc;
}

rg_status rg_store_quota_check(sqlite3 *db, const rg_submitter *who, rg_quota_excess *ex)
{
    rg_status st = storage_check(db, who, ex);
    if (st != RG_OK)
        return st;
    if (who == NULL || (who->queue_cap <= 0 && (who->user_quota <= 0.0 || who->user_id <= 0)))
        return RG_OK;
    sqlite3_stmt *s = store_prep(db, "SELECT (SELECT count(*) FROM jobs WHERE state=:queued), "
                                     "(SELECT total(cost_seconds) FROM jobs WHERE holder_id=?1 AND "
                                     "state IN (:queued, :running))");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, who->user_id);
    rg_status rc = RG_ESTORE;
    if (sqlite3_step(s) == SQLITE_ROW) {
        double queued = (double)sqlite3_column_int64(s, 0), mine = sqlite3_column_double(s, 1);
        rc = RG_OK;
        if (who->queue_cap > 0 && queued > (double)who->queue_cap) {
            *ex = (rg_quota_excess){0, queued, (double)who->queue_cap};
            rc = RG_EQUOTA;
        } else if (who->user_quota > 0.0 && who->user_id > 0 && mine > who->user_quota) {
            *ex = (rg_quota_excess){1, mine, who->user_quota};
            rc = RG_EQUOTA;
        }
    } else {
        store_log_db(db, "quota");
    }
    sqlite3_finalize(s);
    return rc;
}

rg_status rg_store_submit(sqlite3 *db, const rg_params *p, int in_tx, const rg_submitter *who,
                          int64_t *id, int *outcome, rg_quota_excess *ex)
{
    if (in_tx)
        return submit_tx(db, p, who, id, outcome);
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    int rc = submit_tx(db, p, who, id, outcome);
    /* A cache hit adds nothing to the queue: only new work is held against the caps. */
    if (rc == RG_OK && *outcome != RG_SUBMIT_CACHED)
        rc = rg_store_quota_check(db, who, ex);
    if (rc == RG_OK)
        rc = store_exec(db, "COMMIT");
    if (rc != RG_OK)
        store_exec(db, "ROLLBACK");
    return rc;
}

/* ---- reading jobs ---- */

#define JOB_COLS                                                                                   \
    "j.id, j.kind, j.params, j.engine_version, j.state, j.progress, j.eta_seconds, j.attempts, "    \
    "j.cancel_requested, j.created_at, j.started_at, j.finished_at, j.error_code, j.error_field, "  \
    "j.error_message, j.max_seconds, u.name, j.label, j.params_doc, "                         \
    STORE_INTERESTS("job_interests", "job_id", "j.id")
#define JOB_FROM " FROM jobs j LEFT JOIN users u ON u.id=j.user_id "
/* ?user= and ?label=: a job is found for every user and label holding it (both: that user's
 * interest under that label). */
#define INTEREST_BY_USER                                                                           \
    " AND j.id IN (SELECT i.job_id FROM job_interests i JOIN users u3 ON u3.id=i.user_id WHERE "  \
    "u3.name=?5)"
#define INTEREST_BY_LABEL " AND j.id IN (SELECT job_id FROM job_interests WHERE label=?6)"
#define INTEREST_BY_BOTH                                                                           \
    " AND j.id IN (SELECT i.job_id FROM job_interests i JOIN users u3 ON u3.id=i.user_id WHERE "  \
    "u3.name=?5 AND i.label=?6)"

static json_t *job_row_json(sqlite3_stmt *s)
{
    json_t *j = json_object();
    if (j == NULL)
        return NULL;
    /* The document form stored at submission; older rows from the canonical text. */
    json_t *params = sqlite3_column_type(s, 18) != SQLITE_NULL
                         ? json_loads(store_col_text(s, 18), 0, NULL)
                         : store_params_json(store_col_text(s, 2));
    json_t *error = json_null();
    if (sqlite3_column_type(s, 12) != SQLITE_NULL)
        error = json_pack("{s:s,s:s,s:s}", "code", store_col_text(s, 12), "message", store_col_text(s, 14),
                          "field", store_col_text(s, 13));
    int bad = 0;
    bad |= json_object_set_new(j, "id", json_integer(sqlite3_column_int64(s, 0)));
    bad |= json_object_set_new(j, "kind", json_string(store_col_text(s, 1)));
    bad |= json_object_set_new(j, "state", json_string(store_col_text(s, 4)));
    bad |= json_object_set_new(j, "progress", json_real(sqlite3_column_double(s, 5)));
    bad |= json_object_set_new(j, "eta_seconds", store_col_real_or_null(s, 6));
    bad |= json_object_set_new(j, "params", params ? params : json_null());
    bad |= json_object_set_new(j, "engine_version", json_string(store_col_text(s, 3)));
    bad |= json_object_set_new(j, "attempts", json_integer(sqlite3_column_int(s, 7)));
    bad |= json_object_set_new(j, "cancel_requested",
                               json_boolean(sqlite3_column_int(s, 8) != 0));
    bad |= json_object_set_new(j, "created_at", store_col_real_or_null(s, 9));
    bad |= json_object_set_new(j, "started_at", store_col_real_or_null(s, 10));
    bad |= json_object_set_new(j, "finished_at", store_col_real_or_null(s, 11));
    bad |= json_object_set_new(j, "max_seconds", store_col_real_or_null(s, 15));
    bad |= json_object_set_new(j, "user", sqlite3_column_type(s, 16) == SQLITE_NULL
                                              ? json_null()
                                              : json_string(store_col_text(s, 16)));
    bad |= json_object_set_new(j, "label", sqlite3_column_type(s, 17) == SQLITE_NULL
                                               ? json_null()
                                               : json_string(store_col_text(s, 17)));
    bad |= json_object_set_new(j, "error", error ? error : json_null());
    bad |= json_object_set_new(j, "interests", store_col_interests(s, 19));
    if (bad) {
        json_decref(j);
        return NULL;
    }
    return j;
}

rg_status rg_store_job_json(sqlite3 *db, int64_t id, json_t **out)
{
    *out = NULL;
    sqlite3_stmt *s = store_prep_kept(db, "SELECT " JOB_COLS JOB_FROM "WHERE j.id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    rg_status rc = RG_ESTORE;
    int step = sqlite3_step(s);
    if (step == SQLITE_ROW) {
        *out = job_row_json(s);
        rc = *out ? RG_OK : RG_ENOMEM;
    } else if (step == SQLITE_DONE) {
        rc = RG_ENOTFOUND;
    } else {
        store_log_db(db, "job");
    }
    store_keep(s);
    if (rc == RG_OK && (rc = rg_store_slurm_annotate(db, id, *out)) != RG_OK) {
        json_decref(*out); /* (where it ran, for a job that ran in Slurm) */
        *out = NULL;
    }
    return rc;
}

/* The state in column col; 0 (and *state failed) for a name that is no state. */
static int state_at(sqlite3_stmt *s, int col, rg_job_state *state)
{
    int st = rg_job_state_from_name(store_col_text(s, col));
    *state = st >= 0 ? (rg_job_state)st : RG_JOB_FAILED;
    return st >= 0;
}

rg_status rg_store_job_state(sqlite3 *db, int64_t id, rg_job_state *state)
{
    sqlite3_stmt *s = store_prep(db, "SELECT state FROM jobs WHERE id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    int step = sqlite3_step(s), rc = RG_ESTORE;
    if (step == SQLITE_ROW) {
        rc = state_at(s, 0, state) ? RG_OK : RG_EINTERNAL;
    } else if (step == SQLITE_DONE) {
        rc = RG_ENOTFOUND;
    }
    sqlite3_finalize(s);
    return rc;
}

/* One integer column of job id's row (sql: "SELECT col FROM jobs WHERE id=?1"), 0 when NULL or
 * when there is no such job (RG_ENOTFOUND). */
static rg_status job_integer(sqlite3 *db, const char *sql, int64_t id, int64_t *v)
{
    *v = 0;
    sqlite3_stmt *s = store_prep(db, sql);
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    int step = sqlite3_step(s);
    if (step == SQLITE_ROW)
        *v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return step == SQLITE_ROW ? RG_OK : step == SQLITE_DONE ? RG_ENOTFOUND : RG_ESTORE;
}

static void bind_text_or_null(sqlite3_stmt *s, int i, const char *v)
{
    if (v)
        sqlite3_bind_text(s, i, v, -1, SQLITE_STATIC);
    else
        sqlite3_bind_null(s, i);
}

static void bind_real_or_null(sqlite3_stmt *s, int i, double v)
{
    if (isnan(v))
        sqlite3_bind_null(s, i);
    else
        sqlite3_bind_double(s, i, v);
}

rg_status rg_store_list_jobs(sqlite3 *db, const rg_job_filter *f, int limit, int64_t after,
                             json_t **out)
{
    *out = NULL;
    /* Only the filters given are in the SQL, so that SQLite can take their indexes (009): an
     * absent one written "?2 IS NULL OR …" would keep it from any. Newest first (f->newest):
     * descending ids, "after" then bounds them from above (0: from the newest). */
    char sql[2048];
    int at = snprintf(sql, sizeof sql, "SELECT " JOB_COLS JOB_FROM "WHERE %s",
                      !f->newest ? "j.id>?1" : after > 0 ? "j.id<?1" : "?1=?1");
    static const char *const cond[] = {NULL, " AND j.state=?2", " AND j.kind=?3", NULL,
                                       INTEREST_BY_USER, INTEREST_BY_LABEL, " AND j.alpha=?7",
                                       " AND j.beta=?8", " AND j.created_at>=?9"};
    const int given[] = {0, f->state != NULL, f->kind != NULL, 0, f->user != NULL,
                         f->label != NULL, !isnan(f->alpha), !isnan(f->beta), f->since > 0};
    for (int i = 1; i < 9; i++)
        if (cond[i] && given[i] && !(given[4] && given[5] && (i == 4 || i == 5)))
            at += snprintf(sql + at, sizeof sql - (size_t)at, "%s", cond[i]);
    if (given[4] && given[5])
        at += snprintf(sql + at, sizeof sql - (size_t)at, "%s", INTEREST_BY_BOTH);
    snprintf(sql + at, sizeof sql - (size_t)at, " ORDER BY j.id%s LIMIT ?4",
             f->newest ? " DESC" : "");
    sqlite3_stmt *s = store_prep(db, sql);
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, after);
    if (f->state)
        bind_text_or_null(s, 2, f->state);
    if (f->kind)
        bind_text_or_null(s, 3, f->kind);
    if (f->user)
        bind_text_or_null(s, 5, f->user);
    if (f->label)
        bind_text_or_null(s, 6, f->label);
    if (!isnan(f->alpha))
        bind_real_or_null(s, 7, f->alpha);
    if (!isnan(f->beta))
        bind_real_or_null(s, 8, f->beta);
    if (f->since > 0)
        bind_real_or_null(s, 9, f->since);
    sqlite3_bind_int(s, 4, limit + 1); /* one more tells whether there is a next page */
    json_t *jobs = json_array();
    int n = 0, step, bad = jobs == NULL;
    int64_t last = 0;
    while (!bad && (step = sqlite3_step(s)) == SQLITE_ROW) {
        if (n == limit) {
            n++;
            break;
        }
        last = sqlite3_column_int64(s, 0);
        bad |= json_array_append_new(jobs, job_row_json(s));
        n++;
    }
    sqlite3_finalize(s);
    json_t *o = json_object();
    if (bad || o == NULL || json_object_set_new(o, "jobs", jobs) ||
        json_object_set_new(o, "next", n > limit ? json_integer(last) : json_null())) {
        if (bad || o == NULL) /* jobs was not handed to o */
            json_decref(jobs);
        json_decref(o);
        return RG_ESTORE;
    }
    *out = o;
    return RG_OK;
}

rg_status rg_store_result_text(sqlite3 *db, int64_t id, char **text, rg_job_state *state)
{
    *text = NULL;
    sqlite3_stmt *s = store_prep_kept(db, "SELECT j.state, r.document, r.packed FROM jobs j LEFT JOIN "
                               "results r ON r.job_id=j.id WHERE j.id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    int step = sqlite3_step(s), rc = RG_ESTORE;
    if (step == SQLITE_ROW) {
        state_at(s, 0, state);
        if (sqlite3_column_type(s, 1) == SQLITE_NULL) {
            rc = RG_ECONFLICT;
        } else {
            *text = store_result_text(s, 1, 2);
            rc = *text ? RG_OK : RG_ESTORE;
        }
    } else if (step == SQLITE_DONE) {
        rc = RG_ENOTFOUND;
    }
    store_keep(s);
    return rc;
}

/* ---- worker side ---- */

rg_status rg_store_job_threads(sqlite3 *db, int64_t id, int *threads)
{
    int64_t v;
    rg_status rc = job_integer(db, "SELECT threads FROM jobs WHERE id=?1", id, &v);
    *threads = (int)v; /* (a job's threads are validated small; NULL reads as 0) */
    return rc;
}

rg_status rg_store_claim(sqlite3 *db, int64_t *id, char **params, int *attempts, double *max_seconds)
{
    *params = NULL;
    *max_seconds = 0.0;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    rg_status rc = RG_ESTORE;
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET state=:running, attempts=attempts+1, "
                               "started_at=?1, progress=0, eta_seconds=NULL WHERE id=(SELECT id "
                               "FROM jobs WHERE state=:queued ORDER BY id LIMIT 1) "
                               "RETURNING id, params, attempts, max_seconds");
    if (s == NULL)
        goto fail;
    sqlite3_bind_double(s, 1, rg_now());
    int step = sqlite3_step(s);
    if (step == SQLITE_ROW) {
        *id = sqlite3_column_int64(s, 0);
        *params = strdup(store_col_text(s, 1));
        *attempts = sqlite3_column_int(s, 2);
        if (sqlite3_column_type(s, 3) != SQLITE_NULL)
            *max_seconds = sqlite3_column_double(s, 3);
        rc = *params ? RG_OK : RG_ESTORE;
        step = sqlite3_step(s);
    } else if (step == SQLITE_DONE) {
        rc = RG_ENOTFOUND;
    } else {
        store_log_db(db, "claim");
    }
    sqlite3_finalize(s);
    if (rc == RG_ESTORE)
        goto fail;
    if (store_exec(db, "COMMIT") != RG_OK)
        goto fail;
    return rc;
fail:
    store_exec(db, "ROLLBACK");
    free(*params);
    *params = NULL;
    return RG_ESTORE;
}

/* The ids of the batch: the oldest queued job, then the queued ones after it while they are of
 * kind (at most max). Inside the claim's transaction. */
static rg_status batch_range(sqlite3 *db, const char *kind, int max, int64_t *first, int64_t *last,
                             int *n)
{
    sqlite3_stmt *s = store_prep_kept(db, "SELECT id, kind FROM jobs WHERE state=:queued "
                                      "ORDER BY id LIMIT ?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int(s, 1, max);
    *n = 0;
    int step;
    while ((step = sqlite3_step(s)) == SQLITE_ROW) {
        int same = strcmp(store_col_text(s, 1), kind) == 0;
        if (*n > 0 && !same)
            break;
        *last = sqlite3_column_int64(s, 0);
        if ((*n)++ == 0)
            *first = *last;
        if (!same)
            break;
    }
    store_keep(s);
    if (step != SQLITE_ROW && step != SQLITE_DONE) {
        store_log_db(db, "claim batch");
        return RG_ESTORE;
    }
    return *n ? RG_OK : RG_ENOTFOUND;
}

rg_status rg_store_claim_batch(sqlite3 *db, const char *kind, int max, rg_claimed *out, int *n)
{
    *n = 0;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    int64_t first = 0, last = 0;
    int want = 0;
    rg_status rc = batch_range(db, kind, max, &first, &last, &want);
    sqlite3_stmt *s = NULL;
    if (rc == RG_OK) {
        /* The queued jobs between first and last are exactly the batch (same transaction). */
        s = store_prep_kept(db, "UPDATE jobs SET state=:running, attempts=attempts+1, "
                            "started_at=?1, progress=0, eta_seconds=NULL WHERE id BETWEEN ?2 AND "
                            "?3 AND state=:queued RETURNING id, params, attempts, max_seconds");
        rc = s ? RG_OK : RG_ESTORE;
    }
    if (rc == RG_OK) {
        sqlite3_bind_double(s, 1, rg_now());
        sqlite3_bind_int64(s, 2, first);
        sqlite3_bind_int64(s, 3, last);
        int step = SQLITE_DONE;
        while (rc == RG_OK && (step = sqlite3_step(s)) == SQLITE_ROW && *n < want) {
            rg_claimed *c = &out[(*n)++];
            c->id = sqlite3_column_int64(s, 0);
            c->params = strdup(store_col_text(s, 1));
            c->attempts = sqlite3_column_int(s, 2);
            c->max_seconds = sqlite3_column_type(s, 3) == SQLITE_NULL ? 0.0
                                                                       : sqlite3_column_double(s, 3);
            rc = c->params ? RG_OK : RG_ESTORE;
        }
        if (rc == RG_OK && (step != SQLITE_DONE || *n != want)) {
            store_log_db(db, "claim batch");
            rc = RG_ESTORE;
        }
        store_keep(s);
    }
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK) {
        /* RETURNING gives no order: the batch runs in the queue's. */
        for (int i = 1; i < *n; i++)
            for (int j = i; j > 0 && out[j].id < out[j - 1].id; j--) {
                rg_claimed t = out[j];
                out[j] = out[j - 1];
                out[j - 1] = t;
            }
        return RG_OK;
    }
    store_exec(db, "ROLLBACK");
    for (int i = 0; i < *n; i++)
        free(out[i].params);
    *n = 0;
    return rc == RG_ENOTFOUND ? RG_ENOTFOUND : RG_ESTORE;
}

rg_status rg_store_progress(sqlite3 *db, int64_t id, double fraction, double eta, int *cancel)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET progress=?2, eta_seconds=?3 WHERE id=?1 "
                               "RETURNING cancel_requested");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    sqlite3_bind_double(s, 2, fraction);
    if (isfinite(eta))
        sqlite3_bind_double(s, 3, eta);
    else
        sqlite3_bind_null(s, 3);
    rg_status rc = RG_ESTORE;
    if (sqlite3_step(s) == SQLITE_ROW) {
        *cancel = sqlite3_column_int(s, 0) != 0;
        rc = RG_OK;
        sqlite3_step(s);
    } else {
        store_log_db(db, "progress");
    }
    sqlite3_finalize(s);
    return rc;
}

rg_status rg_store_checkpointed(sqlite3 *db, int64_t id)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET attempts=1 WHERE id=?1 AND state=:running");
    if (s)
        sqlite3_bind_int64(s, 1, id);
    return store_run(db, s);
}

rg_status rg_store_finish_err(sqlite3 *db, int64_t id, rg_job_state state, const rg_error *err)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET state=?2, finished_at=?3, eta_seconds=NULL, "
                               "error_code=?4, error_field=?5, error_message=?6 WHERE id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    sqlite3_bind_text(s, 2, rg_job_state_name(state), -1, SQLITE_STATIC);
    sqlite3_bind_double(s, 3, rg_now());
    sqlite3_bind_text(s, 4, rg_code_name(err->code), -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 5, err->field, -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 6, err->message, -1, SQLITE_STATIC);
    return store_run(db, s);
}

rg_status rg_store_requeue(sqlite3 *db, int64_t id)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET state=:queued, progress=0, eta_seconds=NULL, "
                               "attempts=max(attempts-1,0) WHERE id=?1 AND state=:running");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    return store_run(db, s);
}

rg_status rg_store_stopped(sqlite3 *db, int64_t id, const rg_error *err, int *cancelled)
{
    *cancelled = 0;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET state=:cancelled, finished_at=?2, "
                               "eta_seconds=NULL, error_code=?3, error_field=?4, "
                               "error_message=?5 WHERE id=?1 AND state=:running AND "
                               "cancel_requested=1");
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        sqlite3_bind_double(s, 2, rg_now());
        sqlite3_bind_text(s, 3, rg_code_name(err->code), -1, SQLITE_STATIC);
        sqlite3_bind_text(s, 4, err->field, -1, SQLITE_STATIC);
        sqlite3_bind_text(s, 5, err->message, -1, SQLITE_STATIC);
    }
    int rc = store_run(db, s);
    if (rc == RG_OK && sqlite3_changes(db) == 1)
        *cancelled = 1;
    else if (rc == RG_OK)
        rc = rg_store_requeue(db, id);
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    *cancelled = 0;
    return RG_ESTORE;
}

