/* store_users.c — accounts (users, their roles and token hashes) and the clean-up of old failed
 * jobs. See store.h. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_internal.h"

rg_status rg_store_user_by_token(sqlite3 *db, const char *token_hash, rg_user *u)
{
    sqlite3_stmt *s = store_prep_kept(db, "SELECT id, name, role FROM users WHERE token_hash=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_text(s, 1, token_hash, -1, SQLITE_STATIC);
    int step = sqlite3_step(s);
    rg_status rc = step == SQLITE_ROW ? RG_OK : step == SQLITE_DONE ? RG_ENOTFOUND : RG_ESTORE;
    if (step == SQLITE_ROW) {
        u->id = sqlite3_column_int64(s, 0);
        snprintf(u->name, sizeof u->name, "%s", store_col_text(s, 1));
        u->role = rg_role_from_name(store_col_text(s, 2));
    }
    store_keep(s);
    return rc;
}

rg_status rg_store_user_add(sqlite3 *db, const char *name, rg_role role, const char *token_hash)
{
    sqlite3_stmt *s = store_prep(db, "INSERT INTO users (name, role, token_hash, created_at) "
                                     "VALUES (?1,?2,?3,?4) ON CONFLICT (name) DO NOTHING");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_text(s, 1, name, -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 2, rg_role_name(role), -1, SQLITE_STATIC);
    sqlite3_bind_text(s, 3, token_hash, -1, SQLITE_STATIC);
    sqlite3_bind_double(s, 4, rg_now());
    rg_status rc = store_run(db, s);
    if (rc == RG_OK && sqlite3_changes(db) == 0)
        rc = RG_ECONFLICT;
    return rc;
}

/* Runs an UPDATE/DELETE of one user by name: RG_ENOTFOUND when no row changed. */
static rg_status by_name(sqlite3 *db, const char *sql, const char *name, const char *arg)
{
    sqlite3_stmt *s = store_prep(db, sql);
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_text(s, 1, name, -1, SQLITE_STATIC);
    if (arg)
        sqlite3_bind_text(s, 2, arg, -1, SQLITE_STATIC);
    rg_status rc = store_run(db, s);
    if (rc == RG_OK && sqlite3_changes(db) == 0)
        rc = RG_ENOTFOUND;
    return rc;
}

rg_status rg_store_user_set_token(sqlite3 *db, const char *name, const char *token_hash)
{
    return by_name(db, "UPDATE users SET token_hash=?2 WHERE name=?1", name, token_hash);
}

rg_status rg_store_user_remove(sqlite3 *db, const char *name)
{
    /* Their jobs and sweeps stay (results are shared through the cache), owned by nobody. */
    return by_name(db, "DELETE FROM users WHERE name=?1", name, NULL);
}

rg_status rg_store_user_count(sqlite3 *db, int64_t *n)
{
    sqlite3_stmt *s = store_prep_kept(db, "SELECT count(*) FROM users");
    if (s == NULL)
        return RG_ESTORE;
    rg_status rc = RG_ESTORE;
    if (sqlite3_step(s) == SQLITE_ROW) {
        *n = sqlite3_column_int64(s, 0);
        rc = RG_OK;
    }
    store_keep(s);
    return rc;
}

rg_status rg_store_user_list(sqlite3 *db, json_t **out)
{
    *out = NULL;
    sqlite3_stmt *s = store_prep(db, "SELECT u.name, u.role, u.created_at, (SELECT total(cost_seconds) "
                                     "FROM jobs WHERE holder_id=u.id AND state IN (:queued, :running)), "
                                     "(SELECT total(stored_bytes) FROM jobs WHERE holder_id=u.id), "
                                     "(SELECT total(estimated_bytes) FROM jobs WHERE holder_id=u.id "
                                     "AND state IN (:queued, :running)) FROM users u ORDER BY u.name");
    if (s == NULL)
        return RG_ESTORE;
    json_t *list = json_array();
    int bad = list == NULL, step;
    while (!bad && (step = sqlite3_step(s)) == SQLITE_ROW)
        bad |= json_array_append_new(
            list, json_pack("{s:s,s:s,s:f,s:f,s:f,s:f}", "name", store_col_text(s, 0), "role",
                            store_col_text(s, 1), "created_at", sqlite3_column_double(s, 2),
                            "queued_seconds", sqlite3_column_double(s, 3), "stored_bytes",
                            sqlite3_column_double(s, 4), "expected_bytes",
                            sqlite3_column_double(s, 5)));
    sqlite3_finalize(s);
    if (bad || (*out = json_pack("{s:o}", "users", list)) == NULL) {
        if (bad)
            json_decref(list);
        return RG_ESTORE;
    }
    return RG_OK;
}

rg_status rg_store_clean(sqlite3 *db, double before, int64_t *deleted)
{
    *deleted = 0;
    /* The result rows go with ON DELETE CASCADE; a job a sweep holds is part of that sweep. */
    sqlite3_stmt *s = store_prep(db, "DELETE FROM jobs WHERE state IN (:failed, :cancelled) AND "
                                     "finished_at<?1 AND id NOT IN (SELECT job_id FROM sweep_points)");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_double(s, 1, before);
    rg_status rc = store_run(db, s);
    if (rc == RG_OK)
        *deleted = sqlite3_changes64(db);
    return rc;
}

rg_status rg_store_clean_user(sqlite3 *db, const char *name, double before, int64_t *deleted,
                              double *freed)
{
    *deleted = 0;
    *freed = 0.0;
    int64_t uid = 0;
    sqlite3_stmt *s = store_prep(db, "SELECT id FROM users WHERE name=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_text(s, 1, name, -1, SQLITE_STATIC);
    int step = sqlite3_step(s);
    if (step == SQLITE_ROW)
        uid = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    if (step != SQLITE_ROW)
        return step == SQLITE_DONE ? RG_ENOTFOUND : RG_ESTORE;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    /* Theirs: what they hold an interest in (schema/012). Their sweeps whose every point is
     * finished before `before` go first (a sweep is a view of its points) when no other user
     * holds one, else their interest is withdrawn; then their finished jobs that no sweep holds
     * and no other user wants; from a finished job another user holds too, their interest is
     * withdrawn (the job, and its bytes, pass to the next holder). A point of a sweep still
     * running is depended on and stays. */
#define CLEAN_FINISHED "state IN (:succeeded, :failed, :cancelled) AND finished_at<?2"
#define CLEAN_SWEEP_DONE(sw)                                                                       \
    "NOT EXISTS (SELECT 1 FROM sweep_points p JOIN jobs j ON j.id=p.job_id WHERE p.sweep_id=" sw   \
    " AND NOT (j.state IN (:succeeded, :failed, :cancelled) AND j.finished_at<?2))"
#define CLEAN_OTHERS(tbl, col, outer)                                                              \
    "EXISTS (SELECT 1 FROM " tbl " o WHERE o." col "=" outer " AND coalesce(o.user_id, 0)<>?1)"
    static const char *const sql[] = {
        "CREATE TEMP TABLE IF NOT EXISTS clean_ids (id INTEGER PRIMARY KEY)",
        "CREATE TEMP TABLE IF NOT EXISTS clean_shared (id INTEGER PRIMARY KEY)",
        "DELETE FROM temp.clean_ids",
        "DELETE FROM temp.clean_shared",
        "DELETE FROM sweeps WHERE id IN (SELECT sweep_id FROM sweep_interests WHERE user_id=?1) "
        "AND NOT " CLEAN_OTHERS("sweep_interests", "sweep_id", "sweeps.id") " AND "
        CLEAN_SWEEP_DONE("sweeps.id"),
        "DELETE FROM sweep_interests WHERE user_id=?1 AND " CLEAN_SWEEP_DONE("sweep_interests.sweep_id"),
        "INSERT INTO temp.clean_ids SELECT id FROM jobs WHERE id IN (SELECT job_id FROM "
        "job_interests WHERE user_id=?1) AND " CLEAN_FINISHED " AND id NOT IN (SELECT job_id FROM "
        "sweep_points) AND NOT " CLEAN_OTHERS("job_interests", "job_id", "jobs.id"),
        "INSERT INTO temp.clean_shared SELECT id FROM jobs WHERE id IN (SELECT job_id FROM "
        "job_interests WHERE user_id=?1) AND " CLEAN_FINISHED " AND "
        CLEAN_OTHERS("job_interests", "job_id", "jobs.id"),
        "DELETE FROM job_interests WHERE user_id=?1 AND job_id IN (SELECT id FROM temp.clean_shared)",
        "UPDATE jobs SET holder_id=(SELECT user_id FROM job_interests WHERE job_id=jobs.id ORDER BY "
        "created_at, rowid LIMIT 1) WHERE id IN (SELECT id FROM temp.clean_shared)",
        NULL};
#undef CLEAN_FINISHED
#undef CLEAN_SWEEP_DONE
#undef CLEAN_OTHERS
    rg_status rc = RG_OK;
    for (int i = 0; sql[i] && rc == RG_OK; i++) {
        s = store_prep(db, sql[i]);
        if (s && sqlite3_bind_parameter_count(s) >= 1)
            sqlite3_bind_int64(s, 1, uid);
        if (s && sqlite3_bind_parameter_count(s) >= 2)
            sqlite3_bind_double(s, 2, before);
        rc = store_run(db, s);
    }
    if (rc == RG_OK && (s = store_prep(db, "SELECT count(*), total(stored_bytes) FROM jobs WHERE id IN "
                                           "(SELECT id FROM temp.clean_ids)")) != NULL) {
        if (sqlite3_step(s) == SQLITE_ROW) {
            *deleted = sqlite3_column_int64(s, 0);
            *freed = sqlite3_column_double(s, 1);
        }
        sqlite3_finalize(s);
    }
    /* The result rows go with ON DELETE CASCADE. */
    if (rc == RG_OK)
        rc = store_exec(db, "DELETE FROM jobs WHERE id IN (SELECT id FROM temp.clean_ids)");
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    *deleted = 0;
    *freed = 0.0;
    return RG_ESTORE;
}

rg_status rg_store_stored_bytes(sqlite3 *db, double *bytes)
{
    sqlite3_stmt *s = store_prep(db, "SELECT total(stored_bytes) FROM jobs");
    if (s == NULL)
        return RG_ESTORE;
    rg_status rc = RG_ESTORE;
    if (sqlite3_step(s) == SQLITE_ROW) {
        *bytes = sqlite3_column_double(s, 0);
        rc = RG_OK;
    }
    sqlite3_finalize(s);
    return rc;
}
