/* store_sweeps.c — sweeps (a grid of ordinary jobs sharing the cache) and the search of stored
 * curves by parameters. See store.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_internal.h"

/* ---- sweeps ---- */

/* The sweep key: the SHA-256 of its points' cache keys, in order, so that two requests that
 * expand to the same jobs (whatever their spelling, label or budget) are one sweep. */
static rg_status sweep_key(const rg_params *pts, int n, char out[RG_HASH_HEX])
{
    rg_hasher h;
    if (rg_hasher_begin(&h) != RG_OK)
        return RG_ENOMEM;
    rg_status rc = RG_OK;
    for (int i = 0; i < n && rc == RG_OK; i++) {
        char *key = store_cache_key(&pts[i], NULL);
        rc = key ? rg_hasher_add(&h, key, strlen(key) + 1) : RG_ENOMEM; /* the NUL separates */
        free(key);
    }
    char hex[RG_HASH_HEX];
    rg_status end = rg_hasher_end(&h, hex);
    if (rc == RG_OK && end == RG_OK)
        memcpy(out, hex, RG_HASH_HEX);
    return rc != RG_OK ? rc : end;
}

rg_status rg_store_sweep_create(sqlite3 *db, const char *body, const rg_params *pts, int n,
                                const rg_submitter *who, int64_t *sweep_id, int *cached,
                                int *existing, rg_quota_excess *ex)
{
    *cached = 0;
    *existing = 0;
    char key[RG_HASH_HEX];
    if (sweep_key(pts, n, key) != RG_OK)
        return RG_ESTORE;
    if (store_exec(db, "BEGIN IMMEDIATE") != RG_OK)
        return RG_ESTORE;
    rg_status rc = RG_ESTORE;
    sqlite3_stmt *s = store_prep(db, "SELECT id FROM sweeps WHERE sweep_key=?1");
    if (s == NULL)
        goto fail;
    sqlite3_bind_text(s, 1, key, -1, SQLITE_STATIC);
    if (sqlite3_step(s) == SQLITE_ROW) {
        *sweep_id = sqlite3_column_int64(s, 0);
        *existing = 1;
    }
    sqlite3_finalize(s);
    /* (the interest in the sweep is added once it exists, below) */
    if (!*existing) {
        s = store_prep(db, "INSERT INTO sweeps (kind, body, points, created_at, user_id, label, "
                           "sweep_key) VALUES (?1,?2,?3,?4,?5,?6,?7)");
        if (s) {
            sqlite3_bind_text(s, 1, rg_kind_name(pts[0].kind), -1, SQLITE_STATIC);
            sqlite3_bind_text(s, 2, body, -1, SQLITE_STATIC);
            sqlite3_bind_int(s, 3, n);
            sqlite3_bind_double(s, 4, rg_now());
            if (who && who->user_id > 0)
                sqlite3_bind_int64(s, 5, who->user_id);
            if (who && who->label)
                sqlite3_bind_text(s, 6, who->label, -1, SQLITE_STATIC);
            sqlite3_bind_text(s, 7, key, -1, SQLITE_STATIC);
        }
        if (store_run(db, s) != RG_OK)
            goto fail;
        *sweep_id = sqlite3_last_insert_rowid(db);
    }
    /* Whoever submits it, first or again, holds an interest in it with their label. */
    if (store_interest_add(db, RG_INTEREST_SWEEP, *sweep_id, who ? who->user_id : 0,
                           who ? who->label : NULL) != RG_OK)
        goto fail;
    /* An existing sweep's points are submitted again too: cache hits cost nothing, and a
     * failed or cancelled point runs again, as it would alone. */
    s = *existing ? NULL
                  : store_prep(db, "INSERT INTO sweep_points (sweep_id, idx, alpha, beta, job_id) "
                                   "VALUES (?1,?2,?3,?4,?5)");
    if (s == NULL && !*existing)
        goto fail;
    for (int i = 0; i < n; i++) {
        int64_t jid;
        int outcome;
        if (rg_store_submit(db, &pts[i], 1, who, &jid, &outcome, NULL) != RG_OK) {
            sqlite3_finalize(s);
            goto fail;
        }
        *cached += outcome == RG_SUBMIT_CACHED;
        if (s == NULL)
            continue;
        sqlite3_reset(s);
        sqlite3_bind_int64(s, 1, *sweep_id);
        sqlite3_bind_int(s, 2, i);
        sqlite3_bind_double(s, 3, pts[i].alpha);
        sqlite3_bind_double(s, 4, pts[i].beta);
        sqlite3_bind_int64(s, 5, jid);
        if (store_step_row(db, s, "sweep point") != RG_OK)
            goto fail;
    }
    sqlite3_finalize(s);
    if (*cached < n && (rc = rg_store_quota_check(db, who, ex)) != RG_OK)
        goto fail;
    if (store_exec(db, "COMMIT") == RG_OK)
        return RG_OK;
    rc = RG_ESTORE;
fail:
    store_exec(db, "ROLLBACK");
    return rc == RG_EQUOTA ? RG_EQUOTA : RG_ESTORE;
}

#define SWEEP_INTERESTS STORE_INTERESTS("sweep_interests", "sweep_id", "s.id")

rg_status rg_store_list_sweeps(sqlite3 *db, const rg_job_filter *f, int limit, int64_t after,
                               json_t **out)
{
    *out = NULL;
#define LIST_SWEEPS_WHERE(cmp)                                                                    \
    "SELECT s.id, s.kind, s.points, u.name, s.label, s.created_at, " SWEEP_INTERESTS " FROM "     \
    "sweeps s LEFT JOIN users u ON u.id=s.user_id WHERE (?1=0 OR s.id" cmp "?1) AND (?2 IS NULL " \
    "OR s.id IN (SELECT i.sweep_id FROM sweep_interests i JOIN users u3 ON u3.id=i.user_id "      \
    "WHERE u3.name=?2)) AND (?3 IS NULL OR s.id IN (SELECT sweep_id FROM sweep_interests WHERE " \
    "label=?3)) AND (?2 IS NULL OR ?3 IS NULL OR s.id IN (SELECT i.sweep_id FROM sweep_interests "  \
    "i JOIN users u4 ON u4.id=i.user_id WHERE u4.name=?2 AND i.label=?3)) AND (?5 IS NULL OR s.kind=?5) AND (?6 IS NULL OR s.created_at>=?6) " \
    "AND (?7 IS NULL OR EXISTS (SELECT 1 FROM sweep_points p WHERE p.sweep_id=s.id AND "         \
    "p.alpha=?7)) AND (?8 IS NULL OR EXISTS (SELECT 1 FROM sweep_points p WHERE "                \
    "p.sweep_id=s.id AND p.beta=?8)) "
    sqlite3_stmt *s = store_prep(db, f->newest
                                         ? LIST_SWEEPS_WHERE("<") "ORDER BY s.id DESC LIMIT ?4"
                                         : LIST_SWEEPS_WHERE(">") "ORDER BY s.id LIMIT ?4");
#undef LIST_SWEEPS_WHERE
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, after);
    if (f->user)
        sqlite3_bind_text(s, 2, f->user, -1, SQLITE_STATIC);
    if (f->label)
        sqlite3_bind_text(s, 3, f->label, -1, SQLITE_STATIC);
    if (f->kind)
        sqlite3_bind_text(s, 5, f->kind, -1, SQLITE_STATIC);
    if (f->since > 0)
        sqlite3_bind_double(s, 6, f->since);
    if (!isnan(f->alpha))
        sqlite3_bind_double(s, 7, f->alpha);
    if (!isnan(f->beta))
        sqlite3_bind_double(s, 8, f->beta);
    sqlite3_bind_int(s, 4, limit + 1);
    json_t *list = json_array();
    int n = 0, bad = list == NULL;
    int64_t last = 0;
    while (!bad && sqlite3_step(s) == SQLITE_ROW) {
        if (n++ == limit)
            break;
        last = sqlite3_column_int64(s, 0);
        json_t *row = json_pack(
            "{s:I,s:s,s:i,s:o,s:o,s:f,s:o}", "id", (json_int_t)last, "kind", store_col_text(s, 1),
            "points", sqlite3_column_int(s, 2), "user",
            sqlite3_column_type(s, 3) == SQLITE_NULL ? json_null() : json_string(store_col_text(s, 3)),
            "label",
            sqlite3_column_type(s, 4) == SQLITE_NULL ? json_null() : json_string(store_col_text(s, 4)),
            "created_at", sqlite3_column_double(s, 5), "interests", store_col_interests(s, 6));
        bad |= row == NULL || json_array_append_new(list, row);
    }
    sqlite3_finalize(s);
    json_t *o = bad ? NULL : json_pack("{s:o,s:o}", "sweeps", list,
                                        "next", n > limit ? json_integer(last) : json_null());
    if (o == NULL) {
        if (bad)
            json_decref(list);
        return RG_ESTORE;
    }
    *out = o;
    return RG_OK;
}

/* Reorders the object member key of o: the quantity table's rows first, in its order. */
static int in_table_order(json_t *o, const char *key)
{
    json_t *from = json_object_get(o, key);
    if (!json_is_object(from))
        return 0;
    json_t *to = json_object();
    int bad = to == NULL;
    for (int q = 0; q < RG_NQUANTITIES && !bad; q++) {
        json_t *v = json_object_get(from, rg_quantities[q].name);
        if (v)
            bad |= json_object_set(to, rg_quantities[q].name, v);
    }
    const char *k;
    json_t *v;
    json_object_foreach(from, k, v)
        if (!bad && rg_quantity_from_name(k) < 0)
            bad |= json_object_set(to, k, v);
    if (bad) {
        json_decref(to);
        return 1;
    }
    return json_object_set_new(o, key, to);
}

rg_status rg_store_sweep_json(sqlite3 *db, int64_t id, int n_workers, json_t **out)
{
    *out = NULL;
    sqlite3_stmt *s = store_prep(db, "SELECT s.kind, s.points, s.created_at, s.body, u.name, s.label, "
                                     SWEEP_INTERESTS " FROM sweeps s LEFT JOIN users u ON "
                                     "u.id=s.user_id WHERE s.id=?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int64(s, 1, id);
    int step = sqlite3_step(s);
    if (step != SQLITE_ROW) {
        sqlite3_finalize(s);
        return step == SQLITE_DONE ? RG_ENOTFOUND : RG_ESTORE;
    }
    json_t *o = json_object();
    json_t *req = json_loads(store_col_text(s, 3), 0, NULL);
    if (o == NULL || json_object_set_new(o, "id", json_integer(id)) ||
        json_object_set_new(o, "kind", json_string(store_col_text(s, 0))) ||
        json_object_set_new(o, "points_total", json_integer(sqlite3_column_int(s, 1))) ||
        json_object_set_new(o, "created_at", json_real(sqlite3_column_double(s, 2))) ||
        json_object_set_new(o, "request", req ? req : json_null()) ||
        json_object_set_new(o, "user", sqlite3_column_type(s, 4) == SQLITE_NULL
                                           ? json_null() : json_string(store_col_text(s, 4))) ||
        json_object_set_new(o, "label", sqlite3_column_type(s, 5) == SQLITE_NULL
                                            ? json_null() : json_string(store_col_text(s, 5))) ||
        json_object_set_new(o, "interests", store_col_interests(s, 6))) {
        sqlite3_finalize(s);
        json_decref(o);
        return RG_ESTORE;
    }
    sqlite3_finalize(s);
    /* One row per (point, stationary quantity); points without a result give one row. */
    s = store_prep(db, "SELECT p.idx, p.alpha, p.beta, p.job_id, j.state, j.progress, st.quantity, "
                 "st.value, st.se, j.finished_at-j.started_at, j.eta_seconds FROM sweep_points p "
                 "JOIN jobs j ON j.id=p.job_id LEFT JOIN "
                 "stationary st ON st.job_id=p.job_id AND j.state=:succeeded WHERE p.sweep_id=?1 "
                 "ORDER BY p.idx, st.quantity");
    if (s == NULL) {
        json_decref(o);
        return RG_ESTORE;
    }
    sqlite3_bind_int64(s, 1, id);
    json_t *points = json_array(), *pt = NULL;
    int last_idx = -1, done = 0, failed = 0, bad = points == NULL;
    double progress = 0.0, took = 0.0, eta_running = 0.0;
    int n_took = 0, n_queued = 0;
    while (!bad && (step = sqlite3_step(s)) == SQLITE_ROW) {
        int idx = sqlite3_column_int(s, 0);
        if (idx != last_idx) {
            last_idx = idx;
            const char *state = store_col_text(s, 4);
            int js = rg_job_state_from_name(state);
            int fin = js >= 0 && rg_job_state_final((rg_job_state)js);
            done += fin;
            failed += fin && js != RG_JOB_SUCCEEDED;
            progress += fin ? 1.0 : sqlite3_column_double(s, 5);
            if (js == RG_JOB_SUCCEEDED && sqlite3_column_type(s, 9) != SQLITE_NULL) {
                took += sqlite3_column_double(s, 9);
                n_took++;
            } else if (js == RG_JOB_RUNNING) {
                eta_running += sqlite3_column_double(s, 10);
            } else if (js == RG_JOB_QUEUED) {
                n_queued++;
            }
            pt = json_pack("{s:f,s:f,s:I,s:s,s:n}", "alpha", sqlite3_column_double(s, 1), "beta",
                           sqlite3_column_double(s, 2), "job", (json_int_t)sqlite3_column_int64(s, 3),
                           "state", state, "stationary");
            bad |= pt == NULL || json_array_append_new(points, pt);
            if (!bad && js == RG_JOB_SUCCEEDED) {
                bad |= json_object_set_new(pt, "stationary", json_object()) ||
                       json_object_set_new(pt, "stationary_se", json_object());
            }
        }
        if (!bad && sqlite3_column_type(s, 6) != SQLITE_NULL) {
            const char *q = store_col_text(s, 6);
            bad |= json_object_set_new(json_object_get(pt, "stationary"), q,
                                       store_col_real_or_null(s, 7));
            if (sqlite3_column_type(s, 8) != SQLITE_NULL)
                bad |= json_object_set_new(json_object_get(pt, "stationary_se"), q,
                                           store_col_real_or_null(s, 8));
        }
    }
    sqlite3_finalize(s);
    /* The state's quantities in the table's order, then any others by name (as fetched); theory
     * points have no errors: drop their empty stationary_se objects. */
    size_t i;
    json_t *p;
    json_array_foreach(points, i, p) {
        bad |= in_table_order(p, "stationary") || in_table_order(p, "stationary_se");
        json_t *se = json_object_get(p, "stationary_se");
        if (se && json_object_size(se) == 0)
            json_object_del(p, "stationary_se");
    }
    size_t total = json_array_size(points);
    /* ETA: what the running points say, plus the queued ones at the mean time of the finished
     * ones, shared by the workers (unknown until one point has finished). */
    json_t *eta = n_queued == 0 ? json_real(eta_running / (n_workers > 0 ? n_workers : 1))
                  : n_took > 0  ? json_real((eta_running + n_queued * took / n_took) /
                                            (n_workers > 0 ? n_workers : 1))
                                : json_null();
    const char *state = done < (int)total ? "running" : failed ? "finished_with_errors" : "succeeded";
    if (bad) { /* the _new setters below take their values even on failure; these not yet */
        json_decref(points);
        json_decref(eta);
        json_decref(o);
        return RG_ESTORE;
    }
    if (json_object_set_new(o, "done", json_integer(done)) ||
        json_object_set_new(o, "failed", json_integer(failed)) ||
        json_object_set_new(o, "progress", json_real(total ? progress / (double)total : 1.0)) ||
        json_object_set_new(o, "state", json_string(state)) ||
        json_object_set_new(o, "eta_seconds", eta) ||
        json_object_set_new(o, "points", points)) {
        json_decref(o);
        return RG_ESTORE;
    }
    *out = o;
    return RG_OK;
}

rg_status rg_store_recent_sweeps(sqlite3 *db, int limit, json_t **out)
{
    *out = NULL;
    sqlite3_stmt *s = store_prep(db, "SELECT id, kind, points, created_at, body FROM sweeps "
                                     "ORDER BY id DESC LIMIT ?1");
    if (s == NULL)
        return RG_ESTORE;
    sqlite3_bind_int(s, 1, limit);
    json_t *list = json_array();
    int step, bad = list == NULL;
    while (!bad && (step = sqlite3_step(s)) == SQLITE_ROW) {
        json_t *req = json_loads(store_col_text(s, 4), 0, NULL);
        json_t *o = json_pack("{s:I,s:s,s:i,s:f,s:o}", "id", (json_int_t)sqlite3_column_int64(s, 0),
                              "kind", store_col_text(s, 1), "points_total",
                              sqlite3_column_int(s, 2), "created_at", sqlite3_column_double(s, 3),
                              "request", req ? req : json_null());
        bad |= o == NULL || json_array_append_new(list, o);
    }
    sqlite3_finalize(s);
    json_t *o = bad ? NULL : json_pack("{s:o}", "sweeps", list);
    if (o == NULL) {
        if (bad)
            json_decref(list);
        return RG_ESTORE;
    }
    *out = o;
    return RG_OK;
}

