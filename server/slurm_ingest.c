/* slurm_ingest.c — what comes back from the compute nodes. A job's file in out/ is checked
 * against the job before it is trusted: the run's nonce (so that a stale or foreign file is
 * never taken for its result), the kind, this daemon's engine version and the job's canonical
 * parameters. It is then stored with rg_store_finish_ok, the same one transaction a local
 * worker's result goes through, the nonce taken out first, so that a result stored from Slurm
 * is byte for byte the local one. A file that fails a check is never stored: the job fails
 * naming what differed, and the file is kept in rejected/. Also the runs' progress files and
 * the worker's version reports. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "engine.h"
#include "slurm_internal.h"

#define NONCE_KEY "executor_nonce" /* as client/local.c writes it */

static rg_status status_from_name(const char *name)
{
#define RG_STATUS_BY_NAME(id, value, nm) if (strcmp(name, nm) == 0) return RG_##id;
    RG_STATUS_MAP(RG_STATUS_BY_NAME)
#undef RG_STATUS_BY_NAME
    return RG_EINTERNAL;
}

static const char *str_or(const json_t *o, const char *key, const char *dflt)
{
    const char *v = json_string_value(json_object_get(o, key));
    return v ? v : dflt;
}

/* Whether doc is of this run: it carries the run's nonce. */
static int of_this_run(const json_t *doc, const rg_slurm_job *j)
{
    char nonce[RG_SLURM_NONCE_LEN + 1];
    rg_slurm_nonce(j->job, j->attempt, j->started_at, nonce);
    return strcmp(str_or(doc, NONCE_KEY, ""), nonce) == 0;
}

/* The first parameter whose value differs between two canonical texts, into why. */
static void name_difference(const char *mine, const char *theirs, char *why, size_t size)
{
    json_t *a = json_loads(mine, 0, NULL), *b = json_loads(theirs, 0, NULL);
    const char *key;
    json_t *v;
    snprintf(why, size, "parameters differ");
    json_object_foreach(a, key, v) {
        json_t *w = json_object_get(b, key);
        if (w == NULL || !json_equal(v, w)) {
            size_t fl = JSON_ENCODE_ANY | JSON_REAL_PRECISION(15);
            char *x = json_dumps(v, fl), *y = w ? json_dumps(w, fl) : NULL;
            snprintf(why, size, "parameters differ: %s is %s in the node's document, %s in the job",
                     key, y ? y : "missing", x ? x : "?");
            free(x);
            free(y);
            break;
        }
    }
    json_decref(a);
    json_decref(b);
}

/* Checks a result document against the job's canonical parameters: 0, or -1 with why. */
static int check_result(rg_server *srv, const json_t *doc, const char *canon, char *why,
                        size_t size)
{
    rg_params mine, theirs;
    rg_error err;
    rg_error_clear(&err);
    if (rg_params_from_text(canon, strlen(canon), &srv->limits, &mine, &err) != RG_OK) {
        snprintf(why, size, "the job's parameters do not validate (%s: %s)", err.field,
                 err.message);
        return -1;
    }
    const char *kind = rg_kind_name(mine.kind), *engine = rg_engine_version(mine.kind);
    if (strcmp(str_or(doc, "kind", ""), kind) != 0) {
        snprintf(why, size, "the node's document is of kind \"%s\", the job of kind \"%s\"",
                 str_or(doc, "kind", ""), kind);
        return -1;
    }
    if (strcmp(str_or(doc, "engine_version", ""), engine) != 0) {
        snprintf(why, size, "the node's engine is %s, this daemon's is %s",
                 str_or(doc, "engine_version", "not named"), engine);
        return -1;
    }
    if (rg_params_from_json(json_object_get(doc, "params"), &srv->limits, &theirs, &err) != RG_OK) {
        snprintf(why, size, "parameters differ: the node's do not validate here (%s: %s)",
                 err.field, err.message);
        return -1;
    }
    char *a = rg_params_canonical(&mine), *b = rg_params_canonical(&theirs);
    int same = a && b && strcmp(a, b) == 0;
    if (!same)
        name_difference(a ? a : "{}", b ? b : "{}", why, size);
    free(a);
    free(b);
    return same ? 0 : -1;
}

/* A file that failed the checks: kept in rejected/, the job failed naming why. */
static rg_status reject(rg_server *srv, sqlite3 *db, const rg_slurm_job *j, const char *out,
                        const char *name, const char *why)
{
    char kept[PATH_MAX + 64];
    rg_slurm_spool_path(srv->slurm, "rejected", name, kept, sizeof kept);
    int moved = rename(out, kept) == 0;
    rg_error err;
    rg_fail(&err, RG_EINTERNAL, "", "the result from Slurm (task %lld_%d) was rejected: %s (%s %s)",
            j->slurm_id, j->index, why, moved ? "kept as" : "could not be kept, removed:",
            moved ? kept : out);
    rg_status rc = rg_store_finish_err(db, j->job, RG_JOB_FAILED, &err);
    if (rc != RG_OK) {
        if (moved)
            rename(kept, out); /* the store is busy: looked at again at the next poll */
        return rc;
    }
    if (!moved)
        unlink(out);
    rg_log("job %lld running -> failed (%s)", (long long)j->job, err.message);
    atomic_fetch_add(&srv->jobs_finished, 1);
    return RG_OK;
}

/* The job's own error, as the runner wrote it. */
static rg_status store_error(rg_server *srv, sqlite3 *db, const rg_slurm_job *j, const json_t *e)
{
    rg_error err;
    rg_fail(&err, status_from_name(str_or(e, "code", "")), str_or(e, "field", ""), "%s",
            str_or(e, "message", "the job failed"));
    rg_status rc = rg_store_finish_err(db, j->job, RG_JOB_FAILED, &err);
    if (rc == RG_OK) {
        rg_log("job %lld running -> failed (%s %s: %s)", (long long)j->job,
               rg_status_name(err.code), err.field, err.message);
        atomic_fetch_add(&srv->jobs_finished, 1);
    }
    return rc;
}

static rg_status store_result(rg_server *srv, sqlite3 *db, const rg_slurm_job *j,
                              const json_t *doc)
{
    rg_status rc = rg_store_finish_ok(db, j->job, doc);
    if (rc != RG_OK)
        return rc;
    const json_t *wall = json_object_get(doc, "wall_seconds");
    rg_log("job %lld running -> succeeded (Slurm %lld_%d, %.3f s)", (long long)j->job,
           j->slurm_id, j->index, json_is_number(wall) ? json_number_value(wall) : 0.0);
    atomic_fetch_add(&srv->jobs_succeeded, 1);
    atomic_fetch_add(&srv->jobs_finished, 1);
    const json_t *col = json_object_get(doc, "collisions");
    if (json_is_number(col) && json_is_number(wall) && strcmp(str_or(doc, "kind", ""), "dsmc") == 0)
        rg_count_dsmc(srv, json_number_value(col), json_number_value(wall));
    return RG_OK;
}

int rg_slurm_ingest(rg_server *srv, sqlite3 *db, const rg_slurm_job *j)
{
    struct rg_slurm *sl = srv->slurm;
    char name[48], out[PATH_MAX + 64];
    rg_slurm_job_name(j->job, j->attempt, name, sizeof name);
    rg_slurm_spool_path(sl, "out", name, out, sizeof out);
    if (access(out, F_OK) != 0)
        return 0;
    char *canon = NULL, why[400];
    double started = 0.0;
    if (rg_store_slurm_run(db, j->job, &canon, &started) != RG_OK)
        return 1; /* the store is busy: the file stays, the next poll tries again */
    json_error_t jerr;
    json_t *doc = json_load_file(out, JSON_REJECT_DUPLICATES, &jerr);
    const json_t *e = json_object_get(doc, "error");
    rg_status rc;
    if (doc == NULL) {
        snprintf(why, sizeof why, "the node's file is not complete JSON (truncated?): %s", jerr.text);
        rc = reject(srv, db, j, out, name, why);
    } else if (!of_this_run(doc, j)) {
        snprintf(why, sizeof why, "not this job's result (%s)",
                 json_object_get(doc, NONCE_KEY) ? "it carries another run's nonce"
                                                 : "it carries no nonce");
        rc = reject(srv, db, j, out, name, why);
    } else {
        json_object_del(doc, NONCE_KEY); /* the daemon's, not part of the result */
        if (json_is_object(e))
            rc = store_error(srv, db, j, e);
        else if (check_result(srv, doc, canon, why, sizeof why) != 0)
            rc = reject(srv, db, j, out, name, why);
        else
            rc = store_result(srv, db, j, doc);
    }
    json_decref(doc);
    free(canon);
    if (rc != RG_OK)
        return 1; /* the store is busy: the file stays, the next poll tries again */
    unlink(out);
    rg_slurm_forget(sl, name);
    rg_slurm_ckpt_remove(sl, j->job); /* stored, failed or rejected: the job has ended */
    return 1;
}

void rg_slurm_progress(rg_server *srv, sqlite3 *db, const rg_slurm_job *j)
{
    char name[48], path[PATH_MAX + 64];
    rg_slurm_job_name(j->job, j->attempt, name, sizeof name);
    rg_slurm_spool_path(srv->slurm, "progress", name, path, sizeof path);
    json_t *p = json_load_file(path, 0, NULL);
    if (p == NULL)
        return; /* none yet */
    const json_t *f = json_object_get(p, "progress"), *t = json_object_get(p, "seconds"),
                 *first = json_object_get(p, "first");
    double fraction = json_number_value(f);
    if (of_this_run(p, j) && json_is_number(f) && json_is_number(t) && fraction >= 0.0 &&
        fraction <= 1.0 && fraction != j->progress) {
        /* The runner's own clock and its first report with work done: the same estimate as a
         * local worker's. */
        double eta = json_array_size(first) == 2
                         ? rg_eta_seconds(json_number_value(json_array_get(first, 0)),
                                          json_number_value(json_array_get(first, 1)),
                                          json_number_value(t), fraction)
                         : NAN;
        int cancel = 0;
        rg_store_progress(db, j->job, fraction, eta, &cancel);
    }
    json_decref(p);
}

/* This daemon's versions, as `roughgas version` writes them. */
static json_t *own_versions(void)
{
    json_t *engines = json_object();
    for (int k = 0; k < RG_NKINDS; k++)
        json_object_set_new(engines, rg_kind_name((rg_kind)k), json_string(rg_engine_version((rg_kind)k)));
    return json_pack("{s:s,s:o}", "roughgas", RG_VERSION, "engines", engines);
}

int rg_slurm_check_version(const char *where, const char *answer)
{
    json_t *mine = own_versions(), *theirs = json_loads(answer ? answer : "", 0, NULL);
    char *a = json_dumps(json_object_get(mine, "engines"), JSON_COMPACT | JSON_SORT_KEYS);
    char *b = json_dumps(json_object_get(theirs, "engines"), JSON_COMPACT | JSON_SORT_KEYS);
    const char *v = str_or(theirs, "roughgas", "?");
    int rc = 0;
    if (theirs == NULL || b == NULL) {
        char line[160];
        rg_log("slurm: WARNING: VERSION UNKNOWN: the worker on %s does not answer `roughgas "
               "version` (%s): an older or broken roughgas? Its results are rejected unless "
               "their engines are this daemon's %s", where,
               rg_slurm_first_line(answer, line, sizeof line), a ? a : "?");
        rc = -1;
    } else if (a == NULL || strcmp(a, b) != 0) {
        rg_log("slurm: WARNING: VERSION MISMATCH: the worker on %s is roughgas %s with engines "
               "%s; this daemon is roughgas %s with engines %s: the results of the engines that "
               "differ will be rejected", where, v, b, RG_VERSION, a ? a : "?");
        rc = -1;
    } else if (strcmp(v, RG_VERSION) != 0) {
        rg_log("slurm: warning: the worker on %s is roughgas %s, this daemon %s (same engines %s)",
               where, v, RG_VERSION, a);
    } else {
        rg_log("slurm: the worker on %s is this daemon's version (roughgas %s, engines %s)",
               where, v, a);
    }
    free(a);
    free(b);
    json_decref(mine);
    json_decref(theirs);
    return rc;
}
