/* store_interests.c — shared jobs are shared interests (schema/012): who holds an interest in a
 * job or a sweep, with which labels; the withdrawal of one (a member's cancel) and the stop of a
 * job no one wants any more; the holder whose quotas a job counts against. See store.h. */
/* (rg_store_cancel is here too: an outright stop is the withdrawal of every interest.) */
#include <stdio.h>
#include <string.h>

#include "store_internal.h"

/* The interests table of each kind of thing, and its id column. */
static const char *const TABLE[] = {"job_interests", "sweep_interests"};
static const char *const IDCOL[] = {"job_id", "sweep_id"};

/* A statement of fmt with the table and id column of what (each %s in turn: table, column). */
static sqlite3_stmt *prep_for(sqlite3 *db, rg_interest_of what, const char *fmt)
{
    char sql[512];
    snprintf(sql, sizeof sql, fmt, TABLE[what], IDCOL[what], TABLE[what], IDCOL[what]);
    return store_prep(db, sql);
}

static void bind_user(sqlite3_stmt *s, int i, int64_t user_id)
{
    sqlite3_bind_int64(s, i, user_id > 0 ? user_id : 0);
}

/* Runs one statement of fmt for (id, user_id[, label]). */
static rg_status run_for(sqlite3 *db, rg_interest_of what, const char *fmt, int64_t id,
                         int64_t user_id, const char *label)
{
    sqlite3_stmt *s = prep_for(db, what, fmt);
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        bind_user(s, 2, user_id);
        if (label)
            sqlite3_bind_text(s, 3, label, -1, SQLITE_STATIC);
        sqlite3_bind_double(s, 4, rg_now());
    }
    return store_run(db, s);
}

rg_status store_interest_add(sqlite3 *db, rg_interest_of what, int64_t id, int64_t user_id,
                             const char *label)
{
    /* One row per label; the NULL-label row stands for an interest without any, so a label
     * replaces it and an interest without one is added only when the user holds none. */
    rg_status rc;
    if (label) {
        rc = run_for(db, what, "INSERT OR IGNORE INTO %s (%s, user_id, label, created_at) "
                               "VALUES (?1, nullif(?2, 0), ?3, ?4)", id, user_id, label);
        if (rc == RG_OK)
            rc = run_for(db, what, "DELETE FROM %s WHERE %s=?1 AND coalesce(user_id, 0)=?2 AND "
                                   "label IS NULL", id, user_id, NULL);
    } else {
        rc = run_for(db, what, "INSERT INTO %s (%s, user_id, label, created_at) SELECT ?1, "
                               "nullif(?2, 0), NULL, ?4 WHERE NOT EXISTS (SELECT 1 FROM %s "
                               "WHERE %s=?1 AND coalesce(user_id, 0)=?2)", id, user_id, NULL);
    }
    if (rc == RG_OK && what == RG_INTEREST_JOB)
        rc = store_job_holder(db, id);
    return rc;
}

json_t *store_col_interests(sqlite3_stmt *s, int col)
{
    json_t *v = json_loads(store_col_text(s, col), 0, NULL);
    return v ? v : json_array();
}

rg_status store_job_holder(sqlite3 *db, int64_t id)
{
    sqlite3_stmt *s = store_prep(db, "UPDATE jobs SET holder_id=(SELECT user_id FROM job_interests "
                                     "WHERE job_id=?1 ORDER BY created_at, rowid LIMIT 1) WHERE id=?1");
    if (s)
        sqlite3_bind_int64(s, 1, id);
    return store_run(db, s);
}

/* The count of the rows of fmt for (id, user_id): 0 on failure. */
static int64_t count_for(sqlite3 *db, rg_interest_of what, const char *fmt, int64_t id,
                         int64_t user_id, rg_status *rc)
{
    sqlite3_stmt *s = prep_for(db, what, fmt);
    int64_t n = 0;
    *rc = RG_ESTORE;
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        bind_user(s, 2, user_id);
        if (sqlite3_step(s) == SQLITE_ROW) {
            n = sqlite3_column_int64(s, 0);
            *rc = RG_OK;
        }
        sqlite3_finalize(s);
    }
    return n;
}

/* Whether the thing exists: RG_OK, RG_ENOTFOUND. */
static rg_status exists(sqlite3 *db, rg_interest_of what, int64_t id)
{
    sqlite3_stmt *s = store_prep(db, what == RG_INTEREST_JOB ? "SELECT 1 FROM jobs WHERE id=?1"
                                                             : "SELECT 1 FROM sweeps WHERE id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    int step = sqlite3_step(s);
    sqlite3_finalize(s);
    return step == SQLITE_ROW ? RG_OK : step == SQLITE_DONE ? RG_ENOTFOUND : RG_ESTORE;
}

/* Inside a transaction: stops a queued (→ cancelled) or running (→ cancel requested) job. */
static rg_status stop_job(sqlite3 *db, int64_t id, rg_job_state state)
{
    sqlite3_stmt *s = store_prep(db, state == RG_JOB_QUEUED
                                         ? "UPDATE jobs SET state=:cancelled, finished_at=?2, "
                                           "error_code='cancelled', error_field='', error_message="
                                           "'cancelled before it ran' WHERE id=?1"
                                         : "UPDATE jobs SET cancel_requested=1 WHERE id=?1");
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        if (state == RG_JOB_QUEUED)
            sqlite3_bind_double(s, 2, rg_now());
    }
    return store_run(db, s);
}

static rg_status withdraw_tx(sqlite3 *db, int64_t id, int64_t user_id, rg_cancel_mode mode,
                             rg_withdrawal *w)
{
    rg_status rc = rg_store_job_state(db, id, &w->state);
    if (rc != RG_OK)
        return rc;
    if (w->state != RG_JOB_QUEUED && w->state != RG_JOB_RUNNING)
        return RG_ECONFLICT;
    w->held = count_for(db, RG_INTEREST_JOB, "SELECT count(*) FROM %s WHERE %s=?1 AND "
                                             "coalesce(user_id, 0)=?2", id, user_id, &rc) > 0;
    if (rc != RG_OK)
        return rc;
    int stop = mode == RG_CANCEL_STOP || (!w->held && mode == RG_CANCEL_MINE_OR_STOP);
    if (!w->held && !stop)
        return RG_EFORBIDDEN;
    w->others = count_for(db, RG_INTEREST_JOB, "SELECT count(DISTINCT coalesce(user_id, 0)) FROM "
                                               "%s WHERE %s=?1 AND coalesce(user_id, 0)<>?2",
                          id, user_id, &rc);
    if (rc != RG_OK)
        return rc;
    if (!stop && w->others > 0) { /* wanted by others: the caller's interest goes, the job runs on */
        rc = run_for(db, RG_INTEREST_JOB, "DELETE FROM %s WHERE %s=?1 AND coalesce(user_id, 0)=?2",
                     id, user_id, NULL);
        return rc == RG_OK ? store_job_holder(db, id) : rc;
    }
    /* No one else wants it (or an outright stop): it stops, and keeps the interests it had, a
     * record of whose it was (?user= still lists it for them; a new submission while the stop
     * is pending replaces them: submit_tx). */
    rc = stop_job(db, id, w->state);
    w->stopped = 1;
    if (w->state == RG_JOB_QUEUED)
        w->state = RG_JOB_CANCELLED;
    return rc;
}

rg_status rg_store_withdraw(sqlite3 *db, int64_t id, int64_t user_id, rg_cancel_mode mode,
                            rg_withdrawal *w)
{
    *w = (rg_withdrawal){RG_JOB_QUEUED, 0, 0, 0};
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    rg_status rc = withdraw_tx(db, id, user_id, mode, w);
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    return rc == RG_OK ? RG_ESTORE : rc;
}

rg_status rg_store_cancel(sqlite3 *db, int64_t id, rg_job_state *now_state)
{
    rg_withdrawal w;
    rg_status rc = rg_store_withdraw(db, id, 0, RG_CANCEL_STOP, &w);
    *now_state = w.state;
    return rc;
}

static rg_status labels_tx(sqlite3 *db, rg_interest_of what, int64_t id, int64_t user_id,
                           const char *const *add, int n_add, const char *const *remove,
                           int n_remove)
{
    rg_status rc = exists(db, what, id);
    if (rc != RG_OK)
        return rc;
    int64_t held = count_for(db, what, "SELECT count(*) FROM %s WHERE %s=?1 AND "
                                       "coalesce(user_id, 0)=?2", id, user_id, &rc);
    if (rc != RG_OK)
        return rc;
    if (held == 0)
        return RG_EFORBIDDEN;
    for (int i = 0; i < n_remove && rc == RG_OK; i++)
        rc = run_for(db, what, "DELETE FROM %s WHERE %s=?1 AND coalesce(user_id, 0)=?2 AND "
                               "label=?3", id, user_id, remove[i]);
    for (int i = 0; i < n_add && rc == RG_OK; i++)
        rc = store_interest_add(db, what, id, user_id, add[i]);
    /* The last label removed: the interest stays, without a label. */
    if (rc == RG_OK)
        rc = store_interest_add(db, what, id, user_id, NULL);
    return rc;
}

rg_status rg_store_labels(sqlite3 *db, rg_interest_of what, int64_t id, int64_t user_id,
                          const char *const *add, int n_add, const char *const *remove,
                          int n_remove)
{
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    rg_status rc = labels_tx(db, what, id, user_id, add, n_add, remove, n_remove);
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    return rc == RG_OK ? RG_ESTORE : rc;
}
