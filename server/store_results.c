/* store_results.c — a finished job's result: the document and every row derived from it
 * (curves, stationary values, eigenvalues, distributions), written in one transaction with the
 * job's new state. The columns come from the quantity table. See store.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_internal.h"

/* The curves table's value columns, from the quantity table: every RG_QF_COLUMN quantity, and
 * the "_se" twin of the state's five. */
#define CURVE_COLS_MAX 32
static int curve_columns(char names[CURVE_COLS_MAX][24])
{
    int n = 0;
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if (rg_quantities[q].flags & RG_QF_COLUMN)
            snprintf(names[n++], 24, "%s", rg_quantities[q].name);
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if ((rg_quantities[q].flags & RG_QF_COLUMN) && (rg_quantities[q].flags & RG_QF_STATE))
            snprintf(names[n++], 24, "%s_se", rg_quantities[q].name);
    return n;
}

/* A curve column: from doc.curves, else (T_t, T_r) a top-level array of the document. */
static const json_t *curve_array(const json_t *doc, const char *name)
{
    const json_t *a = json_object_get(json_object_get(doc, "curves"), name);
    if (!json_is_array(a))
        a = json_object_get(doc, name);
    return json_is_array(a) ? a : NULL;
}

static rg_status store_curves(sqlite3 *db, int64_t id, const json_t *doc, int64_t *vals)
{
    const json_t *N = curve_array(doc, "N");
    if (N == NULL)
        return RG_OK;
    char names[CURVE_COLS_MAX][24];
    int ncol = curve_columns(names);
    const json_t *cols[CURVE_COLS_MAX];
    char sql[1024] = "INSERT INTO curves (job_id, i, N", values[256] = "?1,?2,?3";
    size_t sl = strlen(sql), vl = strlen(values);
    for (int c = 0; c < ncol; c++) {
        cols[c] = curve_array(doc, names[c]);
        sl += (size_t)snprintf(sql + sl, sizeof sql - sl, ", %s", names[c]);
        vl += (size_t)snprintf(values + vl, sizeof values - vl, ",?%d", 4 + c);
    }
    snprintf(sql + sl, sizeof sql - sl, ") VALUES (%s)", values);
    sqlite3_stmt *s = store_prep(db, sql);
    if (s == NULL)
        return RG_ESTORE;
    size_t n = json_array_size(N);
    for (size_t i = 0; i < n; i++) {
        const json_t *x = json_array_get(N, i);
        if (!json_is_number(x))
            continue;
        sqlite3_reset(s);
        sqlite3_bind_int64(s, 1, id);
        sqlite3_bind_int64(s, 2, (sqlite3_int64)i);
        sqlite3_bind_double(s, 3, json_number_value(x));
        for (int c = 0; c < ncol; c++)
            store_bind_real_or_null(s, 4 + c, cols[c] ? json_array_get(cols[c], i) : NULL);
        if (store_step_row(db, s, "curves") != RG_OK)
            return RG_ESTORE;
        *vals += 3 + ncol;
    }
    sqlite3_finalize(s);
    return RG_OK;
}

/* Every numeric member of obj (with its "_se" twin from se_obj) as a (quantity, value, se) row. */
static rg_status store_named(sqlite3 *db, const char *sql, int64_t id, const json_t *obj,
                             const json_t *se_obj, int64_t *vals)
{
    if (!json_is_object(obj))
        return RG_OK;
    sqlite3_stmt *s = store_prep_kept(db, sql);
    if (s == NULL)
        return RG_ESTORE;
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)obj, key, v) {
        if (!json_is_number(v) && !json_is_null(v))
            continue;
        sqlite3_reset(s);
        sqlite3_bind_int64(s, 1, id);
        sqlite3_bind_text(s, 2, key, -1, SQLITE_STATIC);
        store_bind_real_or_null(s, 3, v);
        if (sqlite3_bind_parameter_count(s) >= 4)
            store_bind_real_or_null(s, 4, json_object_get(se_obj, key));
        if (store_step_row(db, s, sql) != RG_OK)
            return RG_ESTORE;
        *vals += sqlite3_bind_parameter_count(s);
    }
    store_keep(s);
    return RG_OK;
}

static rg_status store_eigen(sqlite3 *db, int64_t id, const json_t *eig, int64_t *vals)
{
    if (!json_is_array(eig))
        return RG_OK;
    sqlite3_stmt *s = store_prep_kept(db, "INSERT INTO eigenvalues (job_id, rank, re, im) VALUES (?1,?2,?3,?4)");
    if (s == NULL)
        return RG_ESTORE;
    size_t i;
    json_t *e;
    json_array_foreach(eig, i, e) {
        const json_t *re = json_object_get(e, "re"), *im = json_object_get(e, "im");
        if (!json_is_number(re))
            continue;
        sqlite3_reset(s);
        sqlite3_bind_int64(s, 1, id);
        sqlite3_bind_int64(s, 2, (sqlite3_int64)i);
        sqlite3_bind_double(s, 3, json_number_value(re));
        sqlite3_bind_double(s, 4, json_is_number(im) ? json_number_value(im) : 0.0);
        if (store_step_row(db, s, "eigenvalues") != RG_OK)
            return RG_ESTORE;
        *vals += 4;
    }
    store_keep(s);
    return RG_OK;
}

/* A distributions-like object {"c":[…],"phi_c":[…],"w":[…],"phi_w":[…]} as rows. */
static rg_status store_dist(sqlite3 *db, int64_t id, const char *source, const json_t *obj,
                            int64_t *vals)
{
    if (!json_is_object(obj))
        return RG_OK;
    sqlite3_stmt *s = store_prep(db, "INSERT INTO distributions (job_id, source, variable, i, x, phi) "
                               "VALUES (?1,?2,?3,?4,?5,?6)");
    if (s == NULL)
        return RG_ESTORE;
    static const char *const vars[] = {"c", "w"};
    for (int k = 0; k < 2; k++) {
        char phiname[8];
        snprintf(phiname, sizeof phiname, "phi_%s", vars[k]);
        const json_t *x = json_object_get(obj, vars[k]), *phi = json_object_get(obj, phiname);
        if (!json_is_array(x) || !json_is_array(phi))
            continue;
        size_t n = json_array_size(x);
        for (size_t i = 0; i < n; i++) {
            const json_t *xi = json_array_get(x, i);
            if (!json_is_number(xi))
                continue;
            sqlite3_reset(s);
            sqlite3_bind_int64(s, 1, id);
            sqlite3_bind_text(s, 2, source, -1, SQLITE_STATIC);
            sqlite3_bind_text(s, 3, vars[k], -1, SQLITE_STATIC);
            sqlite3_bind_int64(s, 4, (sqlite3_int64)i);
            sqlite3_bind_double(s, 5, json_number_value(xi));
            store_bind_real_or_null(s, 6, json_array_get(phi, i));
            if (store_step_row(db, s, "distributions") != RG_OK)
                return RG_ESTORE;
            *vals += 6;
        }
    }
    sqlite3_finalize(s);
    return RG_OK;
}

/* A previous attempt's rows (none in practice: rows are only written with the job's end state,
 * in one transaction) are replaced. */
static rg_status store_clear_rows(sqlite3 *db, int64_t id)
{
    static const char *const clear[] = {
        "DELETE FROM results WHERE job_id=?1",     "DELETE FROM curves WHERE job_id=?1",
        "DELETE FROM stationary WHERE job_id=?1",  "DELETE FROM eigenvalues WHERE job_id=?1",
        "DELETE FROM relaxation_periods WHERE job_id=?1",
        "DELETE FROM distributions WHERE job_id=?1", NULL};
    for (int i = 0; clear[i]; i++) {
        sqlite3_stmt *s = store_prep_kept(db, clear[i]);
        if (s == NULL)
            return RG_ESTORE;
        sqlite3_bind_int64(s, 1, id);
        int rc = sqlite3_step(s);
        store_keep(s);
        if (rc != SQLITE_DONE) {
            store_log_db(db, clear[i]);
            return RG_ESTORE;
        }
    }
    return RG_OK;
}

/* The results row: the document text (a packed theory result's skeleton, with packed its
 * numbers; see store_theory_pack) and the document's scalar figures. */
static rg_status store_result_row(sqlite3 *db, int64_t id, const json_t *doc, const char *text,
                                  const rg_packed *packed, double t)
{
    sqlite3_stmt *s = store_prep_kept(db, "INSERT INTO results (job_id, document, packed, "
                                      "theta_maxwell, tau_slowest, collisions, wall_seconds, "
                                      "collisions_per_second, stored_at) VALUES "
                                      "(?1,?2,?9,?3,?4,?5,?6,?7,?8)");
    if (s == NULL)
        return RG_ESTORE;
    const json_t *relax = json_object_get(doc, "relaxation");
    sqlite3_bind_int64(s, 1, id);
    sqlite3_bind_text(s, 2, text, -1, SQLITE_STATIC);
    store_bind_real_or_null(s, 3, json_object_get(doc, "theta_maxwell"));
    store_bind_real_or_null(s, 4, json_object_get(relax, "tau_slowest"));
    store_bind_real_or_null(s, 5, json_object_get(doc, "collisions"));
    store_bind_real_or_null(s, 6, json_object_get(doc, "wall_seconds"));
    store_bind_real_or_null(s, 7, json_object_get(doc, "collisions_per_second"));
    sqlite3_bind_double(s, 8, t);
    if (packed)
        sqlite3_bind_blob(s, 9, packed->bytes, (int)packed->len, SQLITE_STATIC);
    int rc = sqlite3_step(s);
    store_keep(s);
    if (rc != SQLITE_DONE) {
        store_log_db(db, "results");
        return RG_ESTORE;
    }
    return RG_OK;
}

/* started: when the job's run began, for a job of a batch (it was claimed earlier); NaN leaves
 * started_at as the claim set it. */
static rg_status store_mark_succeeded(sqlite3 *db, int64_t id, double started, double t,
                                      int64_t stored_bytes)
{
    sqlite3_stmt *s = store_prep_kept(db, "UPDATE jobs SET state=:succeeded, progress=1, "
                                      "eta_seconds=0, finished_at=?2, error_code=NULL, "
                                      "error_field=NULL, error_message=NULL, stored_bytes=?4, "
                                      "started_at=coalesce(?3, started_at) WHERE id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    sqlite3_bind_double(s, 2, t);
    if (isfinite(started))
        sqlite3_bind_double(s, 3, started);
    sqlite3_bind_int64(s, 4, (sqlite3_int64)stored_bytes);
    int rc = sqlite3_step(s);
    store_keep(s);
    if (rc != SQLITE_DONE) {
        store_log_db(db, "succeeded");
        return RG_ESTORE;
    }
    return RG_OK;
}

/* Inside the caller's transaction: a job's result and every row derived from it, and its end
 * state. A theory document is stored packed when it can be (store_theory_pack): no curves or
 * distributions rows then, the document rebuilt from the packed row when read. */
static rg_status store_result_rows(sqlite3 *db, int64_t id, const json_t *doc, double started,
                                   double finished)
{
    rg_packed packed;
    char *text = NULL;
    int is_packed = store_theory_pack(doc, &text, &packed) == RG_OK;
    if (!is_packed)
        text = rg_json_dump(doc);
    if (text == NULL)
        return RG_ESTORE;
    double t = isfinite(finished) ? finished : rg_now();
    const json_t *relax = json_object_get(doc, "relaxation");
    rg_status rc = store_clear_rows(db, id);
    if (rc == RG_OK)
        rc = store_result_row(db, id, doc, text, is_packed ? &packed : NULL, t);
    /* What the job takes in the store (its stored_bytes, the --user-storage quota's measure):
     * the document (a packed one's skeleton and blob), and 9 bytes (SQLite's largest numeric
     * cell) per value of the rows. */
    int64_t vals = 0;
    if (rc == RG_OK && !is_packed)
        rc = store_curves(db, id, doc, &vals);
    if (rc == RG_OK)
        rc = store_named(db, "INSERT INTO stationary (job_id, quantity, value, se) VALUES "
                             "(?1,?2,?3,?4)", id, json_object_get(doc, "stationary"),
                         json_object_get(doc, "stationary_se"), &vals);
    if (rc == RG_OK)
        rc = store_eigen(db, id, json_object_get(doc, "eigenvalues"), &vals);
    if (rc == RG_OK)
        rc = store_named(db, "INSERT INTO relaxation_periods (job_id, quantity, N_r) VALUES "
                             "(?1,?2,?3)", id, json_object_get(relax, "N_r"), NULL, &vals);
    if (rc == RG_OK && !is_packed)
        rc = store_dist(db, id, "gs", json_object_get(doc, "distributions"), &vals);
    if (rc == RG_OK)
        rc = store_dist(db, id, "histogram", json_object_get(doc, "histograms"), &vals);
    int64_t bytes = (int64_t)strlen(text) + (is_packed ? (int64_t)packed.len : 0) + 9 * vals;
    if (rc == RG_OK)
        rc = store_mark_succeeded(db, id, started, t, bytes);
    free(text);
    if (is_packed)
        free(packed.bytes);
    return rc;
}

rg_status rg_store_finish_ok(sqlite3 *db, int64_t id, const json_t *doc)
{
    return rg_store_finish_ok_batch(db, 1, &id, &doc, NULL);
}

rg_status rg_store_finish_ok_batch(sqlite3 *db, int n, const int64_t *ids, const json_t *const *docs,
                                   const double (*ran)[2])
{
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    rg_status rc = RG_OK;
    for (int i = 0; i < n && rc == RG_OK; i++)
        rc = store_result_rows(db, ids[i], docs[i], ran ? ran[i][0] : NAN, ran ? ran[i][1] : NAN);
    if (rc == RG_OK && store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    store_exec(db, "ROLLBACK");
    return RG_ESTORE;
}

/* ---- reading results one at a time (the streamed answers of /v1/curves) ---- */

rg_status rg_store_result_ids(sqlite3 *db, const rg_result_filter *f, int64_t after, int limit,
                              int64_t *ids, int *n)
{
    *n = 0;
    /* Only the filters given are in the SQL, each a range on an indexed column (a job written as
     * 0.9 matches a query written 0.9 to 1e-12): an absent filter written "?2 IS NULL OR …"
     * would keep SQLite from any index. With a parameter filter the state is left out of the
     * index choice (+j.state): the parameter's index is the selective one. Ids only: the
     * documents are read one at a time while the answer is sent. */
    int params = isfinite(f->alpha) || isfinite(f->beta) || isfinite(f->kappa);
    char sql[512];
    int at = snprintf(sql, sizeof sql, "SELECT j.id FROM jobs j WHERE %sj.state=:succeeded AND "
                                       "j.id>?1", params ? "+" : "");
    if (f->kind)
        at += snprintf(sql + at, sizeof sql - (size_t)at, " AND j.kind=?2");
    static const char *const col[3] = {"alpha", "beta", "kappa"};
    const double v[3] = {f->alpha, f->beta, f->kappa};
    for (int i = 0; i < 3; i++)
        if (isfinite(v[i]))
            at += snprintf(sql + at, sizeof sql - (size_t)at,
                           " AND j.%s BETWEEN ?%d-1e-12 AND ?%d+1e-12", col[i], 3 + i, 3 + i);
    snprintf(sql + at, sizeof sql - (size_t)at, " ORDER BY j.id LIMIT ?6");
    sqlite3_stmt *s = store_prep_kept(db, sql);
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, after);
    if (f->kind)
        sqlite3_bind_text(s, 2, f->kind, -1, SQLITE_STATIC);
    for (int i = 0; i < 3; i++)
        if (isfinite(v[i]))
            sqlite3_bind_double(s, 3 + i, v[i]);
    sqlite3_bind_int(s, 6, limit);
    int step;
    while ((step = sqlite3_step(s)) == SQLITE_ROW && *n < limit)
        ids[(*n)++] = sqlite3_column_int64(s, 0);
    store_keep(s);
    if (step != SQLITE_DONE && step != SQLITE_ROW) {
        store_log_db(db, "the ids of results");
        return RG_ESTORE;
    }
    return RG_OK;
}

rg_status rg_store_result_of(sqlite3 *db, int64_t id, json_t **params, char **doc)
{
    *params = NULL;
    *doc = NULL;
    sqlite3_stmt *s = store_prep_kept(db, "SELECT j.params, r.document, r.packed FROM jobs j "
                                          "JOIN results r ON r.job_id=j.id WHERE j.id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    int step = sqlite3_step(s);
    rg_status rc = step == SQLITE_DONE ? RG_ENOTFOUND : step == SQLITE_ROW ? RG_OK : RG_ESTORE;
    if (rc == RG_OK) {
        *params = store_params_json(store_col_text(s, 0));
        *doc = store_result_text(s, 1, 2); /* a packed theory result as its full text */
        if (*params == NULL || *doc == NULL) {
            json_decref(*params);
            free(*doc);
            *params = NULL;
            *doc = NULL;
            rc = RG_ENOMEM;
        }
    } else if (rc == RG_ESTORE) {
        store_log_db(db, "a result");
    }
    store_keep(s);
    return rc;
}
