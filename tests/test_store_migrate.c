/* test_store_migrate.c — the schema migrations on a database that already holds data: a version-1
 * database (schema/001_init.sql alone, as the first daemons wrote it) with a job, its result, its
 * curves and a sweep is opened by this build, which applies 002 (max_seconds), 003 (the jobs
 * table rebuilt for kind 'md') and the rest; every row must be there afterwards, the references
 * intact, and an MD job must then be accepted. Then a version-6 database (001–006, the last
 * before 007 rebuilt jobs without a CHECK on kind) with every jobs column filled, an account and
 * a Slurm task: every value must survive 007, and the kind is no longer checked by SQLite (the
 * engine table is: core/engine.c); 012 gives each job its submitter's interest, with the label. */
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "params.h"
#include "store.h"
#include "testlib.h"

#ifndef RG_SOURCE_DIR
#error "RG_SOURCE_DIR must name the source tree"
#endif

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
        free(s);
        s = NULL;
    }
    if (s)
        s[n] = '\0';
    fclose(f);
    return s;
}

/* Applies schema/NNN_*.sql for NNN = 1..upto to db, in order; 0 on success. */
static int apply_schema(sqlite3 *db, int upto)
{
    static const char *const files[] = {"001_init", "002_max_seconds", "003_md", "004_accounts",
                                        "005_slurm", "006_job_columns"};
    for (int i = 0; i < upto && i < (int)(sizeof files / sizeof *files); i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/schema/%s.sql", RG_SOURCE_DIR, files[i]);
        char *sql = read_file(path), *e = NULL;
        int ok = sql && sqlite3_exec(db, sql, NULL, NULL, &e) == SQLITE_OK;
        CHECK(ok, "schema %s applies: %s", files[i], e ? e : "(unreadable)");
        sqlite3_free(e);
        free(sql);
        if (!ok)
            return -1;
    }
    return 0;
}

static long long count(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s;
    long long n = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
        n = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return n;
}

/* A version-6 database with every jobs column filled keeps every value through 007. */
static void from_version_6(const char *dir)
{
    char path[128];
    snprintf(path, sizeof path, "%s/v6.db", dir);
    sqlite3 *db;
    if (!CHECK(sqlite3_open(path, &db) == SQLITE_OK, "create the version-6 database"))
        return;
    const char *data =
        "PRAGMA foreign_keys=ON;"
        "INSERT INTO users (id, name, role, token_hash, created_at) VALUES (7, 'ada', 'member',"
        " 'h', 1);"
        "INSERT INTO jobs (id, kind, params, engine_version, cache_key, alpha, beta, kappa, state,"
        " progress, eta_seconds, attempts, cancel_requested, created_at, started_at, finished_at,"
        " error_code, error_field, error_message, max_seconds, user_id, label, cost_seconds,"
        " threads, params_doc) VALUES (5, 'md', '{\"alpha\":0.7}', 'md-1', 'k5', 0.7, 0.2, 0.3,"
        " 'failed', 0.25, 9.5, 2, 1, 10, 11, 12, 'numeric', 'alpha', 'it broke', 60, 7, 'run a',"
        " 3.5, 2, '{\"kind\":\"md\"}');"
        "INSERT INTO jobs (id, kind, params, engine_version, cache_key, alpha, beta, kappa,"
        " created_at) VALUES (6, 'dsmc', '{}', 'dsmc-5', 'k6', 0.8, 0.1, 0.4, 13);"
        "INSERT INTO results (job_id, document, stored_at) VALUES (5, '{\"kind\":\"md\"}', 12);"
        "INSERT INTO slurm_submissions (id, tasks, cpus, mem_mb, time_minutes, submitted_at)"
        " VALUES (1, 1, 1, 100, 10, 13);"
        "INSERT INTO slurm_jobs (job_id, submission, array_index, attempt) VALUES (6, 1, 0, 1);";
    char *e = NULL;
    int ok = apply_schema(db, 6) == 0 && sqlite3_exec(db, data, NULL, NULL, &e) == SQLITE_OK;
    CHECK(ok, "version-6 rows inserted: %s", e ? e : "");
    sqlite3_free(e);
    CHECK(count(db, "PRAGMA user_version") == 6, "the database is version 6");
    CHECK(sqlite3_exec(db, "INSERT INTO jobs (kind, params, engine_version, cache_key, alpha,"
                           " beta, kappa, created_at) VALUES ('toy', '{}', 'toy-1', 'k9', 1, 1,"
                           " 0.4, 5)",
                       NULL, NULL, NULL) != SQLITE_OK,
          "version 6 refuses an unknown kind (its CHECK)");
    sqlite3_close(db);

    rg_store st;
    rg_error err;
    if (!CHECK(rg_store_open(&st, path, &err) == RG_OK, "the store opens version 6: %s",
               err.message))
        return;
    sqlite3 *c = rg_store_get(&st);
    CHECK(count(c, "PRAGMA user_version") == rg_store_schema_version() &&
              rg_store_schema_version() >= 7,
          "version 6 migrated to %lld", count(c, "PRAGMA user_version"));
    CHECK(count(c, "SELECT count(*) FROM jobs WHERE id=5 AND kind='md' AND params='{\"alpha\":0.7}'"
                   " AND engine_version='md-1' AND cache_key='k5' AND alpha=0.7 AND beta=0.2 AND"
                   " kappa=0.3 AND state='failed' AND progress=0.25 AND eta_seconds=9.5 AND"
                   " attempts=2 AND cancel_requested=1 AND created_at=10 AND started_at=11 AND"
                   " finished_at=12 AND error_code='numeric' AND error_field='alpha' AND"
                   " error_message='it broke' AND max_seconds=60 AND user_id=7 AND label='run a'"
                   " AND cost_seconds=3.5 AND threads=2 AND params_doc='{\"kind\":\"md\"}'") == 1,
          "every column of the version-6 job kept");
    CHECK(count(c, "SELECT count(*) FROM jobs") == 2 &&
              count(c, "SELECT count(*) FROM results WHERE job_id=5") == 1 &&
              count(c, "SELECT count(*) FROM slurm_jobs WHERE job_id=6") == 1,
          "both jobs, the result and the Slurm task kept");
    CHECK(count(c, "SELECT count(*) FROM pragma_foreign_key_check") == 0, "no reference dangles");
    CHECK(count(c, "SELECT count(*) FROM sqlite_master WHERE type='index' AND name IN"
                   " ('jobs_by_state', 'jobs_by_point', 'jobs_by_user')") == 3,
          "the jobs indexes rebuilt");
    CHECK(count(c, "SELECT count(*) FROM jobs WHERE physics_key IS NULL") == 2 &&
              count(c, "SELECT count(*) FROM sqlite_master WHERE type='index' AND"
                       " name='jobs_physics_key'") == 1,
          "008: physics_key added, NULL for the older jobs, and its index");
    CHECK(count(c, "SELECT count(*) FROM sqlite_master WHERE name='jobs' AND sql LIKE"
                   " '%CHECK (kind%'") == 0,
          "no CHECK on kind is left (the engine table validates kinds)");
    CHECK(count(c, "SELECT count(*) FROM job_interests WHERE job_id=5 AND user_id=7 AND"
                   " label='run a' AND created_at=10") == 1 &&
              count(c, "SELECT count(*) FROM job_interests WHERE job_id=6 AND user_id IS NULL AND"
                       " label IS NULL") == 1 &&
              count(c, "SELECT count(*) FROM job_interests") == 2 &&
              count(c, "SELECT count(*) FROM jobs WHERE id=5 AND holder_id=7") == 1,
          "012: each job's submitter holds an interest with their label, and is its holder");
    CHECK(sqlite3_exec(c, "DELETE FROM users WHERE id=7", NULL, NULL, NULL) == SQLITE_OK &&
              count(c, "SELECT count(*) FROM jobs WHERE id=5 AND user_id IS NULL") == 1,
          "ON DELETE SET NULL of the owner still works");
    CHECK(count(c, "SELECT count(*) FROM job_interests WHERE user_id=7") == 0 &&
              count(c, "SELECT count(*) FROM jobs WHERE holder_id=7") == 0,
          "a removed user's interests go with them, and the job is held by no one");
    CHECK(sqlite3_exec(c, "DELETE FROM jobs WHERE id=6", NULL, NULL, NULL) == SQLITE_OK &&
              count(c, "SELECT count(*) FROM slurm_jobs") == 0,
          "ON DELETE CASCADE to the Slurm tasks still works");
    rg_store_put(&st, c);
    rg_store_close(&st);
}

int main(void)
{
    char dir[] = "/tmp/rg_test_migrate.XXXXXX";
    if (!CHECK(mkdtemp(dir) != NULL, "temporary directory"))
        return rg_test_done();
    char path[128];
    snprintf(path, sizeof path, "%s/v1.db", dir);
    char *v1 = read_file(RG_SOURCE_DIR "/schema/001_init.sql");
    if (!CHECK(v1 != NULL, "read schema/001_init.sql"))
        return rg_test_done();

    /* A version-1 database with one finished job (result, curves, stationary), a queued one, and
     * a sweep over both. */
    sqlite3 *db;
    CHECK(sqlite3_open(path, &db) == SQLITE_OK, "create the version-1 database");
    char *e = NULL;
    const char *data =
        "PRAGMA foreign_keys=ON;"
        "INSERT INTO jobs (id, kind, params, engine_version, cache_key, alpha, beta, kappa, state,"
        " created_at, finished_at) VALUES (1, 'theory', '{\"alpha\":0.9}', 'theory-1', 'k1', 0.9,"
        " 0, 0.4, 'succeeded', 1, 2);"
        "INSERT INTO jobs (id, kind, params, engine_version, cache_key, alpha, beta, kappa,"
        " created_at) VALUES (2, 'dsmc', '{\"alpha\":0.8}', 'dsmc-4', 'k2', 0.8, 0.1, 0.4, 3);"
        "INSERT INTO results (job_id, document, stored_at) VALUES (1, '{\"kind\":\"theory\"}', 2);"
        "INSERT INTO curves (job_id, i, N, theta) VALUES (1, 0, 0, 1), (1, 1, 0.5, 0.9);"
        "INSERT INTO stationary (job_id, quantity, value) VALUES (1, 'theta', 0.55);"
        "INSERT INTO sweeps (id, kind, body, points, created_at) VALUES (1, 'theory', '{}', 2, 4);"
        "INSERT INTO sweep_points (sweep_id, idx, alpha, beta, job_id) VALUES (1, 0, 0.9, 0, 1),"
        " (1, 1, 0.8, 0.1, 2);";
    int ok = sqlite3_exec(db, v1, NULL, NULL, &e) == SQLITE_OK;
    CHECK(ok, "schema 001 applies: %s", e ? e : "");
    sqlite3_free(e), e = NULL;
    ok = sqlite3_exec(db, data, NULL, NULL, &e) == SQLITE_OK;
    CHECK(ok, "version-1 rows inserted: %s", e ? e : "");
    sqlite3_free(e), e = NULL;
    CHECK(count(db, "PRAGMA user_version") == 1, "the database is version 1");
    CHECK(sqlite3_exec(db, "INSERT INTO jobs (kind, params, engine_version, cache_key, alpha,"
                           " beta, kappa, created_at) VALUES ('md', '{}', 'md-1', 'k3', 1, 1,"
                           " 0.4, 5)",
                       NULL, NULL, NULL) != SQLITE_OK,
          "version 1 refuses an MD job (its CHECK)");
    sqlite3_close(db);
    free(v1);

    /* This build opens it: the migrations run, the rows stay. */
    rg_store st;
    rg_error err;
    if (!CHECK(rg_store_open(&st, path, &err) == RG_OK, "the store opens it: %s", err.message))
        return rg_test_done();
    sqlite3 *c = rg_store_get(&st);
    CHECK(count(c, "PRAGMA user_version") == rg_store_schema_version() &&
              rg_store_schema_version() >= 3,
          "migrated to version %lld", count(c, "PRAGMA user_version"));
    CHECK(count(c, "SELECT count(*) FROM jobs") == 2, "both jobs kept");
    CHECK(count(c, "SELECT count(*) FROM jobs WHERE id=1 AND state='succeeded' AND "
                   "finished_at=2 AND cache_key='k1'") == 1,
          "the finished job keeps its columns");
    CHECK(count(c, "SELECT count(*) FROM jobs WHERE max_seconds IS NULL") == 2,
          "the budget column is there, NULL for the old jobs");
    CHECK(count(c, "SELECT count(*) FROM results WHERE job_id=1 AND "
                   "document='{\"kind\":\"theory\"}'") == 1,
          "the result document kept");
    CHECK(count(c, "SELECT count(*) FROM curves WHERE job_id=1") == 2 &&
              count(c, "SELECT count(*) FROM stationary WHERE job_id=1") == 1,
          "curves and stationary rows kept");
    CHECK(count(c, "SELECT count(*) FROM sweep_points p JOIN jobs j ON j.id=p.job_id") == 2,
          "the sweep points still reach their jobs");
    CHECK(count(c, "SELECT count(*) FROM pragma_foreign_key_check") == 0,
          "no reference dangles");
    CHECK(count(c, "PRAGMA foreign_keys") == 1, "foreign keys are on again");
    /* Deleting a job still cascades (the rebuilt table is the one referenced). */
    CHECK(sqlite3_exec(c, "DELETE FROM sweep_points; DELETE FROM jobs WHERE id=1", NULL, NULL,
                       NULL) == SQLITE_OK &&
              count(c, "SELECT count(*) FROM results") == 0 &&
              count(c, "SELECT count(*) FROM curves") == 0,
          "ON DELETE CASCADE still works after the rebuild");

    /* An MD job is accepted now. */
    rg_params p;
    const char *md = "{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0.5,\"particles\":2000}";
    CHECK(rg_params_from_text(md, strlen(md), NULL, &p, &err) == RG_OK, "md params: %s",
          err.message);
    int64_t id = 0;
    int outcome = -1;
    CHECK(rg_store_submit(c, &p, 0, NULL, &id, &outcome, NULL) == RG_OK && outcome == RG_SUBMIT_NEW,
          "an MD job is stored");
    CHECK(count(c, "SELECT count(*) FROM jobs WHERE kind='md' AND state='queued'") == 1,
          "and queued");
    rg_store_put(&st, c);
    rg_store_close(&st);

    /* Opening again changes nothing (every migration applied once). */
    CHECK(rg_store_open(&st, path, &err) == RG_OK, "reopened: %s", err.message);
    c = rg_store_get(&st);
    CHECK(count(c, "SELECT count(*) FROM jobs") == 2, "still two jobs");
    rg_store_put(&st, c);
    rg_store_close(&st);

    from_version_6(dir);

    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (rg_test_failed == 0 && system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return rg_test_done();
}
