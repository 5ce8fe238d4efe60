/* store_slurm.c — the Slurm executor's rows (schema 005_slurm.sql). See store_slurm.h. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_internal.h"
#include "store_slurm.h"

/* The jobs in flight in Slurm: running, with a row of their current attempt. */
#define INFLIGHT "(SELECT j.id FROM jobs j JOIN slurm_jobs s ON s.job_id=j.id " \
                 "WHERE j.state='running' AND s.attempt=j.attempts)"

rg_status rg_store_slurm_recover(sqlite3 *db, int max_attempts, int *requeued, int *abandoned,
                                 int *attached)
{
    *requeued = *abandoned = *attached = 0;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    /* The jobs in flight stay running (the executor re-attaches); the others recover as
     * locally, except that a claim never handed to Slurm is not counted as an attempt. */
    if (store_recover_running(db, max_attempts, INFLIGHT, 1, requeued, abandoned) != RG_OK)
        goto fail;
    sqlite3_stmt *s = store_prep(db, "SELECT count(*) FROM " INFLIGHT);
    if (s == NULL)
        goto fail;
    if (sqlite3_step(s) == SQLITE_ROW)
        *attached = sqlite3_column_int(s, 0);
    sqlite3_finalize(s);
    return store_exec(db, "COMMIT");
fail:
    store_exec(db, "ROLLBACK");
    return RG_ESTORE;
}

rg_status rg_store_slurm_submission(sqlite3 *db, const int64_t *jobs, const int *attempts,
                                    const int *index, int n, int tasks, int cpus, int mem_mb,
                                    int minutes, int64_t *sub)
{
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    sqlite3_stmt *s = store_prep(db, "INSERT INTO slurm_submissions (tasks, cpus, mem_mb, "
                                     "time_minutes, submitted_at) VALUES (?1,?2,?3,?4,?5)");
    if (s) {
        sqlite3_bind_int(s, 1, tasks);
        sqlite3_bind_int(s, 2, cpus);
        sqlite3_bind_int(s, 3, mem_mb);
        sqlite3_bind_int(s, 4, minutes);
        sqlite3_bind_double(s, 5, rg_now());
    }
    rg_status rc = store_run(db, s);
    if (rc != RG_OK)
        goto fail;
    *sub = sqlite3_last_insert_rowid(db);
    /* A job submitted before (an earlier attempt) has its row replaced. */
    s = store_prep(db, "INSERT OR REPLACE INTO slurm_jobs (job_id, submission, array_index, attempt, "
                       "slurm_state, misses, scancelled, updated_at) "
                       "VALUES (?1,?2,?3,?4,'SUBMITTING',0,0,?5)");
    if (s == NULL)
        goto fail;
    for (int i = 0; i < n; i++) {
        sqlite3_reset(s);
        sqlite3_bind_int64(s, 1, jobs[i]);
        sqlite3_bind_int64(s, 2, *sub);
        sqlite3_bind_int(s, 3, index[i]);
        sqlite3_bind_int(s, 4, attempts[i]);
        sqlite3_bind_double(s, 5, rg_now());
        if (store_step_row(db, s, "slurm_jobs") != RG_OK)
            goto fail;
    }
    sqlite3_finalize(s);
    if (store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
fail:
    store_exec(db, "ROLLBACK");
    return RG_ESTORE;
}

rg_status rg_store_slurm_submitted(sqlite3 *db, int64_t sub, long long slurm_id)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE slurm_submissions SET slurm_job_id=?2 WHERE id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, sub);
    sqlite3_bind_int64(s, 2, slurm_id);
    return store_run(db, s);
}

rg_status rg_store_slurm_inflight(sqlite3 *db, rg_slurm_job **out, int *n)
{
    *out = NULL;
    *n = 0;
    sqlite3_stmt *s = store_prep(db, "SELECT j.id, s.attempt, s.submission, "
                                     "coalesce(b.slurm_job_id, 0), s.array_index, j.cancel_requested, "
                                     "s.scancelled, s.misses, s.slurm_state, j.progress, "
                                     "coalesce(j.started_at, 0) FROM jobs j "
                                     "JOIN slurm_jobs s ON s.job_id=j.id "
                                     "JOIN slurm_submissions b ON b.id=s.submission "
                                     "WHERE j.state='running' AND s.attempt=j.attempts "
                                     "ORDER BY s.submission, s.array_index, j.id");
    if (s == NULL)
        return RG_ESTORE;
    rg_slurm_job *a = NULL;
    int cap = 0, step;
    while ((step = sqlite3_step(s)) == SQLITE_ROW) {
        if (*n == cap) {
            cap = cap ? 2 * cap : 64;
            rg_slurm_job *b = realloc(a, (size_t)cap * sizeof *a);
            if (b == NULL) {
                free(a);
                sqlite3_finalize(s);
                return RG_ENOMEM;
            }
            a = b;
        }
        rg_slurm_job *j = &a[(*n)++];
        j->job = sqlite3_column_int64(s, 0);
        j->attempt = sqlite3_column_int(s, 1);
        j->submission = sqlite3_column_int64(s, 2);
        j->slurm_id = sqlite3_column_int64(s, 3);
        j->index = sqlite3_column_int(s, 4);
        j->cancel = sqlite3_column_int(s, 5) != 0;
        j->scancelled = sqlite3_column_int(s, 6) != 0;
        j->misses = sqlite3_column_int(s, 7);
        snprintf(j->state, sizeof j->state, "%s", store_col_text(s, 8));
        j->progress = sqlite3_column_double(s, 9);
        j->started_at = sqlite3_column_double(s, 10);
    }
    sqlite3_finalize(s);
    if (step != SQLITE_DONE) {
        store_log_db(db, "slurm in flight");
        free(a);
        *n = 0;
        return RG_ESTORE;
    }
    *out = a;
    return RG_OK;
}

rg_status rg_store_slurm_seen(sqlite3 *db, const rg_slurm_job *j)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE slurm_jobs SET updated_at=CASE WHEN slurm_state=?3 "
                                     "THEN updated_at ELSE ?6 END, slurm_state=?3, misses=?4, "
                                     "scancelled=?5 WHERE job_id=?1 AND attempt=?2");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, j->job);
    sqlite3_bind_int(s, 2, j->attempt);
    sqlite3_bind_text(s, 3, j->state, -1, SQLITE_STATIC);
    sqlite3_bind_int(s, 4, j->misses);
    sqlite3_bind_int(s, 5, j->scancelled);
    sqlite3_bind_double(s, 6, rg_now());
    return store_run(db, s);
}

rg_status rg_store_slurm_retry(sqlite3 *db, int64_t job, int attempt, int max_attempts,
                               const char *why, int *failed)
{
    *failed = 0;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    char msg[256];
    snprintf(msg, sizeof msg, "%s, in each of its %d attempts", why, attempt);
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET state='failed', finished_at=?3, progress=0, "
                                     "eta_seconds=NULL, error_code='internal_error', error_field='', "
                                     "error_message=?4 WHERE id=?1 AND state='running' AND "
                                     "attempts=?2 AND attempts>=?5");
    if (s) {
        sqlite3_bind_int64(s, 1, job);
        sqlite3_bind_int(s, 2, attempt);
        sqlite3_bind_double(s, 3, rg_now());
        sqlite3_bind_text(s, 4, msg, -1, SQLITE_TRANSIENT);
        sqlite3_bind_int(s, 5, max_attempts);
    }
    rg_status rc = store_run(db, s);
    if (rc == RG_OK && sqlite3_changes(db) == 1) {
        *failed = 1;
    } else if (rc == RG_OK) {
        s = store_prep(db, "UPDATE jobs SET state='queued', progress=0, eta_seconds=NULL "
                           "WHERE id=?1 AND state='running' AND attempts=?2");
        if (s) {
            sqlite3_bind_int64(s, 1, job);
            sqlite3_bind_int(s, 2, attempt);
        }
        rc = store_run(db, s);
    }
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    *failed = 0;
    return RG_ESTORE;
}

rg_status rg_store_slurm_annotate(sqlite3 *db, int64_t id, json_t *job)
{
    sqlite3_stmt *s = store_prep_kept(db, "SELECT b.slurm_job_id, s.array_index, s.attempt, "
                                     "s.slurm_state FROM slurm_jobs s JOIN slurm_submissions b "
                                     "ON b.id=s.submission WHERE s.job_id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    rg_status rc = RG_OK;
    if (sqlite3_step(s) == SQLITE_ROW) {
        json_t *o = json_pack("{s:o,s:i,s:i,s:s}", "job_id",
                              sqlite3_column_type(s, 0) == SQLITE_NULL
                                  ? json_null()
                                  : json_integer(sqlite3_column_int64(s, 0)),
                              "array_index", sqlite3_column_int(s, 1), "attempt",
                              sqlite3_column_int(s, 2), "state", store_col_text(s, 3));
        if (o == NULL || json_object_set_new(job, "slurm", o) != 0)
            rc = RG_ENOMEM;
    }
    store_keep(s);
    return rc;
}

rg_status rg_store_slurm_run(sqlite3 *db, int64_t job, char **params, double *started_at)
{
    *params = NULL;
    *started_at = 0.0;
    sqlite3_stmt *s = store_prep(db, "SELECT params, coalesce(started_at, 0) FROM jobs WHERE id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, job);
    rg_status rc = RG_ENOTFOUND;
    int step = sqlite3_step(s);
    if (step == SQLITE_ROW) {
        *params = strdup(store_col_text(s, 0));
        *started_at = sqlite3_column_double(s, 1);
        rc = *params ? RG_OK : RG_ENOMEM;
    } else if (step != SQLITE_DONE) {
        store_log_db(db, "slurm job run");
        rc = RG_ESTORE;
    }
    sqlite3_finalize(s);
    return rc;
}
