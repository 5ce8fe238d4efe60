/* store.c — the store's connections: opening the database and applying the schema migrations,
 * the connection pool, start-up recovery, the statement helpers every store module uses, and the
 * small queries for /healthz and /metrics. See store.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "store_internal.h"

struct rg_schema_migration {
    const char *name;
    const char *sql;
};
extern const struct rg_schema_migration rg_schema_migrations[];
extern const size_t rg_schema_migration_count;


void store_log_db(sqlite3 *db, const char *what)
{
    rg_log("sqlite error in %s: %s", what, db ? sqlite3_errmsg(db) : "?");
}

/* A migration's version: the number its file name starts with (NNN_name.sql). Numbers may have
 * gaps (branches take numbers ahead of each other); they only have to increase. */
static int migration_version(size_t i)
{
    return atoi(rg_schema_migrations[i].name);
}

int rg_store_schema_version(void)
{
    return rg_schema_migration_count ? migration_version(rg_schema_migration_count - 1) : 0;
}

static sqlite3 *connect_path(const char *path)
{
    sqlite3 *db = NULL;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                        NULL) != SQLITE_OK) {
        store_log_db(db, "open");
        sqlite3_close(db);
        return NULL;
    }
    /* Writers wait for each other rather than fail; WAL lets readers run beside one writer.
     * synchronous=NORMAL in WAL loses nothing on a process crash (kill -9). */
    sqlite3_busy_timeout(db, 10000);
    if (sqlite3_exec(db, "PRAGMA foreign_keys=ON; PRAGMA synchronous=NORMAL;", NULL, NULL, NULL) !=
        SQLITE_OK) {
        store_log_db(db, "pragmas");
        sqlite3_close(db);
        return NULL;
    }
    return db;
}

sqlite3 *rg_store_connect(rg_store *st)
{
    return connect_path(st->path);
}

rg_status store_exec(sqlite3 *db, const char *sql)
{
    char *e = NULL;
    if (sqlite3_exec(db, sql, NULL, NULL, &e) != SQLITE_OK) {
        fprintf(stderr, "roughgasd: sqlite error in \"%.60s\": %s\n", sql, e ? e : "?");
        sqlite3_free(e);
        return RG_ESTORE;
    }
    return RG_OK;
}

static int user_version(sqlite3 *db)
{
    sqlite3_stmt *s;
    int v = -1;
    if (sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, NULL) == SQLITE_OK) {
        if (sqlite3_step(s) == SQLITE_ROW)
            v = sqlite3_column_int(s, 0);
        sqlite3_finalize(s);
    }
    return v;
}

rg_status rg_store_open(rg_store *st, const char *path, rg_error *err)
{
    memset(st, 0, sizeof *st);
    st->path = strdup(path);
    if (st->path == NULL) {
        rg_fail(err, RG_ENOMEM, "db", "out of memory");
        return RG_ESTORE;
    }
    pthread_mutex_init(&st->mu, NULL);
    pthread_cond_init(&st->cv, NULL);
    sqlite3 *db = connect_path(path);
    if (db == NULL) {
        rg_fail(err, RG_ESTORE, "db", "cannot open the database %s", path);
        return RG_ESTORE;
    }
    char *e = NULL;
    sqlite3_stmt *s;
    if (sqlite3_prepare_v2(db, "PRAGMA journal_mode=WAL", -1, &s, NULL) != SQLITE_OK ||
        sqlite3_step(s) != SQLITE_ROW ||
        strcmp((const char *)sqlite3_column_text(s, 0), "wal") != 0) {
        rg_fail(err, RG_ESTORE, "db", "cannot put %s in WAL mode: %s", path, sqlite3_errmsg(db));
        sqlite3_finalize(s);
        sqlite3_close(db);
        return RG_ESTORE;
    }
    sqlite3_finalize(s);
    /* Migrations: file NNN sets user_version = NNN; apply those past the current version, in
     * one transaction under an exclusive lock so two daemons cannot race. Foreign keys are off
     * meanwhile (a migration may rebuild a referenced table; SQLite ignores the pragma inside a
     * transaction) and checked before the commit. */
    if (store_exec(db, "PRAGMA foreign_keys=OFF") != RG_OK ||
        store_exec(db, "BEGIN EXCLUSIVE") != RG_OK) {
        rg_fail(err, RG_ESTORE, "db", "cannot lock %s: %s", path, sqlite3_errmsg(db));
        sqlite3_close(db);
        return RG_ESTORE;
    }
    int v = user_version(db);
    int latest = rg_store_schema_version();
    if (v < 0 || v > latest) {
        rg_fail(err, RG_ESTORE, "db", "%s has schema version %d, newer than this roughgasd (%d): refusing to touch it",
                 path, v, latest);
        store_exec(db, "ROLLBACK");
        sqlite3_close(db);
        return RG_ESTORE;
    }
    for (size_t i = 0; i < rg_schema_migration_count; i++) {
        if (migration_version(i) <= v)
            continue;
        if (sqlite3_exec(db, rg_schema_migrations[i].sql, NULL, NULL, &e) != SQLITE_OK ||
            user_version(db) != migration_version(i)) {
            rg_fail(err, RG_ESTORE, "db", "migration %s failed: %s", rg_schema_migrations[i].name,
                     e ? e : "it did not set user_version");
            sqlite3_free(e);
            store_exec(db, "ROLLBACK");
            sqlite3_close(db);
            return RG_ESTORE;
        }
        rg_log("applied schema migration %s", rg_schema_migrations[i].name);
    }
    sqlite3_stmt *fk = store_prep(db, "PRAGMA foreign_key_check");
    int dangling = fk && sqlite3_step(fk) == SQLITE_ROW;
    sqlite3_finalize(fk);
    if (fk == NULL || dangling) {
        rg_fail(err, RG_ESTORE, "db", "the schema migrations left rows whose references dangle");
        store_exec(db, "ROLLBACK");
        sqlite3_close(db);
        return RG_ESTORE;
    }
    if (store_exec(db, "COMMIT") != RG_OK || store_exec(db, "PRAGMA foreign_keys=ON") != RG_OK) {
        rg_fail(err, RG_ESTORE, "db", "cannot commit the schema: %s", sqlite3_errmsg(db));
        sqlite3_close(db);
        return RG_ESTORE;
    }
    st->idle[st->n_idle++] = db;
    st->n_open = 1;
    return RG_OK;
}

static void close_db(sqlite3 *db);

void rg_store_close(rg_store *st)
{
    for (int i = 0; i < st->n_idle; i++)
        close_db(st->idle[i]);
    st->n_idle = st->n_open = 0;
    pthread_mutex_destroy(&st->mu);
    pthread_cond_destroy(&st->cv);
    free(st->path);
    st->path = NULL;
}

sqlite3 *rg_store_get(rg_store *st)
{
    pthread_mutex_lock(&st->mu);
    while (st->n_idle == 0 && st->n_open >= RG_STORE_POOL_MAX)
        pthread_cond_wait(&st->cv, &st->mu);
    sqlite3 *db = NULL;
    if (st->n_idle > 0) {
        db = st->idle[--st->n_idle];
    } else {
        st->n_open++;
        pthread_mutex_unlock(&st->mu);
        db = connect_path(st->path);
        pthread_mutex_lock(&st->mu);
        if (db == NULL) {
            st->n_open--;
            pthread_cond_signal(&st->cv);
        }
    }
    pthread_mutex_unlock(&st->mu);
    return db;
}

void rg_store_put(rg_store *st, sqlite3 *db)
{
    if (db == NULL)
        return;
    if (!sqlite3_get_autocommit(db)) /* a path that forgot to finish its transaction */
        store_exec(db, "ROLLBACK");
    pthread_mutex_lock(&st->mu);
    st->idle[st->n_idle++] = db;
    pthread_cond_signal(&st->cv);
    pthread_mutex_unlock(&st->mu);
}

/* ---- small statement helpers ---- */

/* Closes a connection with the statements it keeps (store_prep_kept). */
static void close_db(sqlite3 *db)
{
    sqlite3_stmt *s;
    while ((s = sqlite3_next_stmt(db, NULL)) != NULL)
        sqlite3_finalize(s);
    sqlite3_close(db);
}

/* The store's SQL names a job state :queued, :running, …: the text prepared has the state
 * table's names (core/jobstate.h) in their place, quoted, so that no state is spelled twice.
 * (Not bound as parameters: SQLite would number a :name before a later ?1 the same.) malloc'd;
 * NULL (logged) when out of memory or for a :name that is no state. */
static char *expand_states(const char *sql)
{
    size_t n = strlen(sql);
    char *out = malloc(2 * n + 1); /* ":queued" -> "'queued'": one byte more per name */
    if (out == NULL) {
        rg_log("store: out of memory preparing a statement");
        return NULL;
    }
    size_t o = 0;
    for (size_t i = 0; i < n;) {
        size_t l = 0;
        if (sql[i] == ':')
            while ((sql[i + 1 + l] >= 'a' && sql[i + 1 + l] <= 'z') || sql[i + 1 + l] == '_')
                l++;
        char name[16];
        int st = -1;
        if (l > 0 && l < sizeof name) {
            memcpy(name, sql + i + 1, l);
            name[l] = '\0';
            st = rg_job_state_from_name(name);
        }
        if (l > 0 && st < 0) { /* the store binds no :name: this is a misspelt state */
            rg_log("store: \"%.*s\" in a statement is no job state", (int)l + 1, sql + i);
            free(out);
            return NULL;
        }
        if (st >= 0) {
            o += (size_t)sprintf(out + o, "'%s'", rg_job_state_name((rg_job_state)st));
            i += l + 1;
        } else {
            out[o++] = sql[i++];
        }
    }
    out[o] = '\0';
    return out;
}

sqlite3_stmt *store_prep_kept(sqlite3 *db, const char *sql_in)
{
    char *sql = expand_states(sql_in);
    if (sql == NULL)
        return NULL;
    /* The connection's own list of statements is the cache: one that is idle (reset, not
     * stepping) with this text is taken again, so that a hot query costs no parse. */
    for (sqlite3_stmt *s = sqlite3_next_stmt(db, NULL); s; s = sqlite3_next_stmt(db, s))
        if (!sqlite3_stmt_busy(s) && strcmp(sqlite3_sql(s), sql) == 0) {
            sqlite3_clear_bindings(s);
            free(sql);
            return s;
        }
    sqlite3_stmt *s = NULL;
    if (sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &s, NULL) != SQLITE_OK)
        store_log_db(db, sql);
    free(sql);
    return s;
}

void store_keep(sqlite3_stmt *s)
{
    sqlite3_reset(s);
}

sqlite3_stmt *store_prep(sqlite3 *db, const char *sql_in)
{
    char *sql = expand_states(sql_in);
    if (sql == NULL)
        return NULL;
    sqlite3_stmt *s = NULL;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) != SQLITE_OK)
        store_log_db(db, sql);
    free(sql);
    return s;
}

/* Runs a statement that returns no rows; finalizes it. */
rg_status store_run(sqlite3 *db, sqlite3_stmt *s)
{
    if (s == NULL)
        return RG_ESTORE;
    int rc = sqlite3_step(s);
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) {
        store_log_db(db, "step");
        return RG_ESTORE;
    }
    return RG_OK;
}

/* Steps a reused INSERT once (the caller resets and binds it before); on failure logs `what`,
 * finalizes the statement and returns RG_ESTORE, so a row loop can simply return. */
rg_status store_step_row(sqlite3 *db, sqlite3_stmt *s, const char *what)
{
    if (sqlite3_step(s) == SQLITE_DONE)
        return RG_OK;
    store_log_db(db, what);
    sqlite3_finalize(s);
    return RG_ESTORE;
}

void store_bind_real_or_null(sqlite3_stmt *s, int i, const json_t *v)
{
    if (json_is_number(v))
        sqlite3_bind_double(s, i, json_number_value(v));
    else
        sqlite3_bind_null(s, i);
}

json_t *store_col_real_or_null(sqlite3_stmt *s, int i)
{
    return sqlite3_column_type(s, i) == SQLITE_NULL ? json_null()
                                                     : json_real(sqlite3_column_double(s, i));
}

const char *store_col_text(sqlite3_stmt *s, int i)
{
    const unsigned char *t = sqlite3_column_text(s, i);
    return t ? (const char *)t : "";
}

/* The normalized parameters of a canonical text, the way result documents show them. */
json_t *store_params_json(const char *canon)
{
    rg_params p;
    rg_error err;
    if (rg_params_from_text(canon, strlen(canon), NULL, &p, &err) != RG_OK)
        return json_loads(canon, 0, NULL);
    return rg_params_to_json(&p);
}


/* ---- recovery ---- */

rg_status store_recover_running(sqlite3 *db, int max_attempts, const char *keep, int uncount,
                                int *requeued, int *abandoned)
{
    /* Each step leaves alone the running jobs the caller keeps ("AND id NOT IN (…)"). */
    char where[512], sql[1024];
    snprintf(where, sizeof where, "state=:running%s%s", keep ? " AND id NOT IN " : "",
             keep ? keep : "");
    double t = rg_now();
    snprintf(sql, sizeof sql,
             "UPDATE jobs SET state=:cancelled, finished_at=?1, progress=0, eta_seconds=NULL, "
             "error_code='cancelled', error_field='', error_message='cancelled (the daemon "
             "stopped while it ran)' WHERE %s AND cancel_requested=1", where);
    sqlite3_stmt *s = store_prep(db, sql);
    if (s)
        sqlite3_bind_double(s, 1, t);
    if (store_run(db, s) != RG_OK)
        return RG_ESTORE;
    snprintf(sql, sizeof sql,
             "UPDATE jobs SET state=:failed, finished_at=?1, progress=0, eta_seconds=NULL, "
             "error_code='internal_error', error_field='', error_message='abandoned: the daemon "
             "died during each of its ' || attempts || ' attempts' WHERE %s AND attempts>=?2",
             where);
    s = store_prep(db, sql);
    if (s) {
        sqlite3_bind_double(s, 1, t);
        sqlite3_bind_int(s, 2, max_attempts);
    }
    if (store_run(db, s) != RG_OK)
        return RG_ESTORE;
    *abandoned = sqlite3_changes(db);
    snprintf(sql, sizeof sql, "UPDATE jobs SET state=:queued, progress=0, eta_seconds=NULL%s "
                              "WHERE %s", uncount ? ", attempts=max(attempts-1,0)" : "", where);
    if (store_run(db, store_prep(db, sql)) != RG_OK)
        return RG_ESTORE;
    *requeued = sqlite3_changes(db);
    return RG_OK;
}

rg_status rg_store_recover(sqlite3 *db, int max_attempts, int *requeued, int *abandoned)
{
    *requeued = *abandoned = 0;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    if (store_recover_running(db, max_attempts, NULL, 0, requeued, abandoned) == RG_OK &&
        store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    return RG_ESTORE;
}

rg_status rg_store_counts(sqlite3 *db, int64_t counts[RG_NJOBSTATES], double *collisions)
{
    for (int i = 0; i < RG_NJOBSTATES; i++)
        counts[i] = 0;
    *collisions = 0.0;
    sqlite3_stmt *s = store_prep(db, "SELECT state, count(*) FROM jobs GROUP BY state");
    if (s == NULL)
        return RG_ESTORE;
    while (sqlite3_step(s) == SQLITE_ROW) {
        int st = rg_job_state_from_name(store_col_text(s, 0));
        if (st >= 0)
            counts[st] = sqlite3_column_int64(s, 1);
    }
    sqlite3_finalize(s);
    s = store_prep(db, "SELECT total(collisions) FROM results");
    if (s == NULL)
        return RG_ESTORE;
    if (sqlite3_step(s) == SQLITE_ROW)
        *collisions = sqlite3_column_double(s, 0);
    sqlite3_finalize(s);
    return RG_OK;
}

void rg_store_disconnect(sqlite3 *db)
{
    close_db(db);
}

rg_status rg_store_ping(sqlite3 *db)
{
    sqlite3_stmt *s = store_prep(db, "SELECT count(*) FROM jobs");
    if (s == NULL)
        return RG_ESTORE;
    int ok = sqlite3_step(s) == SQLITE_ROW;
    sqlite3_finalize(s);
    return ok ? RG_OK : RG_ESTORE;
}


rg_status rg_store_backup(sqlite3 *db, const char *dest, rg_error *err)
{
    if (access(dest, F_OK) == 0)
        return rg_fail(err, RG_EINVAL, "dest", "%s exists already (a backup never overwrites)", dest);
    sqlite3 *out = NULL;
    if (sqlite3_open_v2(dest, &out, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL) != SQLITE_OK) {
        rg_fail(err, RG_EINVAL, "dest", "cannot create %s: %s", dest, out ? sqlite3_errmsg(out) : "");
        sqlite3_close(out);
        return RG_ESTORE;
    }
    sqlite3_backup *b = sqlite3_backup_init(out, "main", db, "main");
    int rc = b ? SQLITE_OK : sqlite3_errcode(out);
    /* 64 pages a step; a busy or locked source (a writer in the daemon) is waited for. */
    while (b && (rc = sqlite3_backup_step(b, 64)) != SQLITE_DONE) {
        if (rc != SQLITE_OK && rc != SQLITE_BUSY && rc != SQLITE_LOCKED)
            break;
        sqlite3_sleep(rc == SQLITE_OK ? 0 : 20);
    }
    if (b)
        sqlite3_backup_finish(b);
    rg_status st = RG_OK;
    if (rc != SQLITE_DONE) {
        rg_fail(err, RG_EINTERNAL, "dest", "the backup to %s failed: %s", dest, sqlite3_errstr(rc));
        st = RG_ESTORE;
    } else if (sqlite3_exec(out, "PRAGMA journal_mode=DELETE", NULL, NULL, NULL) != SQLITE_OK) {
        /* (a single file, whatever the source's WAL mode: the daemon sets WAL again on open) */
        rg_fail(err, RG_EINTERNAL, "dest", "the backup %s: %s", dest, sqlite3_errmsg(out));
        st = RG_ESTORE;
    }
    sqlite3_close(out);
    if (st != RG_OK)
        unlink(dest);
    return st;
}
