/* store_internal.h — what the store's modules share: the statement helpers (store.c). Every SQL
 * statement of the daemon is in server/store*.c. */
#ifndef RG_STORE_INTERNAL_H
#define RG_STORE_INTERNAL_H

#include "engine.h"
#include "job.h"
#include "jobstate.h"
#include "log.h"
#include "quantity.h"
#include "store.h"

/* SQLite's message for a failed step, in the daemon's log. */
void store_log_db(sqlite3 *db, const char *what);
/* Runs SQL without results (BEGIN, COMMIT, …). */
rg_status store_exec(sqlite3 *db, const char *sql);
/* A prepared statement, NULL (logged) on failure. In sql, :queued, :running, … stand for the
 * job states of core/jobstate.h (quoted names, not parameters; any other :name is refused). */
sqlite3_stmt *store_prep(sqlite3 *db, const char *sql);
/* A statement of sql kept by the connection for the next call (no parse then): give it back
 * with store_keep (never finalize it). Only for SQL that is always taken this way. NULL (logged)
 * on failure. */
sqlite3_stmt *store_prep_kept(sqlite3 *db, const char *sql);
void store_keep(sqlite3_stmt *s);
/* Steps s to its end and finalizes it (NULL: an earlier prep failed). */
rg_status store_run(sqlite3 *db, sqlite3_stmt *s);
/* Steps an INSERT once, keeping s for the next row (finalized on failure). */
rg_status store_step_row(sqlite3 *db, sqlite3_stmt *s, const char *what);
void store_bind_real_or_null(sqlite3_stmt *s, int i, const json_t *v);
json_t *store_col_real_or_null(sqlite3_stmt *s, int i);
/* Column text, "" for NULL. */
const char *store_col_text(sqlite3_stmt *s, int i);
/* The cache key of p (canonical parameters, a space, the engine version), malloc'd; with
 * canon_out, the canonical text too. NULL when out of memory. */
char *store_cache_key(const rg_params *p, char **canon_out);
/* Start-up recovery of the running jobs, inside the caller's transaction: a pending cancel
 * ends cancelled, a job past max_attempts fails, the rest go back to the queue (their claim
 * not counted when uncount). keep: a subquery of job ids to leave alone (NULL: none). */
rg_status store_recover_running(sqlite3 *db, int max_attempts, const char *keep, int uncount,
                                int *requeued, int *abandoned);
/* The normalized parameters of a canonical text, the way result documents show them. */
json_t *store_params_json(const char *canon);

/* Packed theory results (store_packed.c): a theory document as the skeleton text and the blob
 * of the results row (RG_OK), or RG_EINVAL when it is not of the packed shape (store it whole).
 * store_theory_unpack gives the document back (NULL when the row is damaged or on OOM). */
typedef struct {
    unsigned char *bytes;
    size_t len;
} rg_packed;
rg_status store_theory_pack(const json_t *doc, char **skeleton, rg_packed *out);
json_t *store_theory_unpack(const char *skeleton, const void *blob, size_t len);
/* A results row's document from a statement's columns `document` and `packed`, as its text
 * (malloc'd), byte for byte the document stored. NULL on OOM or a damaged row. */
char *store_result_text(sqlite3_stmt *s, int doc_col, int packed_col);
/* Adds user_id's interest (0: nobody) in a job or sweep, with label (NULL: none), inside the
 * caller's transaction; for a job, its holder follows. */
rg_status store_interest_add(sqlite3 *db, rg_interest_of what, int64_t id, int64_t user_id,
                             const char *label);
/* A column of the interests of the row outer_id of table's owner, as JSON text
 * [{"user","labels":[…]}…] in the order they were taken; store_col_interests reads it (an empty
 * array when unreadable). */
#define STORE_INTERESTS(table, idcol, outer_id)                                                    \
    "(SELECT json_group_array(json_object('user', name, 'labels', json(labels))) FROM (SELECT "    \
    "u2.name AS name, json_group_array(i.label) FILTER (WHERE i.label IS NOT NULL) AS labels "     \
    "FROM " table " i LEFT JOIN users u2 ON u2.id=i.user_id WHERE i." idcol "=" outer_id          \
    " GROUP BY coalesce(i.user_id, 0) ORDER BY min(i.created_at), min(i.rowid)))"
json_t *store_col_interests(sqlite3_stmt *s, int col);
/* Sets job id's holder_id to its earliest interest still held (NULL: none). */
rg_status store_job_holder(sqlite3 *db, int64_t id);

#endif
