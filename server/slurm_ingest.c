/* slurm_ingest.c — the results that come back from the compute nodes: a job's file in out/,
 * stored with rg_store_finish_ok, the same one transaction a local worker's result goes
 * through, so that a result stored from Slurm is byte for byte the local one. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "slurm_internal.h"

static rg_status status_from_name(const char *name)
{
#define RG_STATUS_BY_NAME(id, value, nm, http) if (strcmp(name, nm) == 0) return RG_##id;
    RG_STATUS_MAP(RG_STATUS_BY_NAME)
#undef RG_STATUS_BY_NAME
    return RG_EINTERNAL;
}

static const char *str_or(const json_t *o, const char *key, const char *dflt)
{
    const char *v = json_string_value(json_object_get(o, key));
    return v ? v : dflt;
}

/* The result (or error) file of job j, if the task left one: stored, and 1 returned. */
int rg_slurm_ingest(rg_server *srv, sqlite3 *db, const rg_slurm_job *j)
{
    struct rg_slurm *sl = srv->slurm;
    char name[48], in[PATH_MAX + 64], out[PATH_MAX + 64];
    rg_slurm_job_name(j->job, j->attempt, name, sizeof name);
    rg_slurm_spool_path(sl, "out", name, out, sizeof out);
    rg_slurm_spool_path(sl, "in", name, in, sizeof in);
    if (access(out, F_OK) != 0)
        return 0;
    json_error_t jerr;
    json_t *doc = json_load_file(out, JSON_REJECT_DUPLICATES, &jerr);
    const json_t *e = json_object_get(doc, "error");
    rg_status rc;
    if (doc == NULL || json_is_object(e)) {
        rg_error err;
        if (doc == NULL)
            rg_fail(&err, RG_EINTERNAL, "", "the result from Slurm is not JSON: %s", jerr.text);
        else
            rg_fail(&err, status_from_name(str_or(e, "code", "")), str_or(e, "field", ""), "%s",
                    str_or(e, "message", "the job failed"));
        rc = rg_store_finish_err(db, j->job, RG_JOB_FAILED, &err);
        if (rc == RG_OK) {
            rg_log("job %lld running -> failed (%s %s: %s)", (long long)j->job,
                   rg_status_name(err.code), err.field, err.message);
            atomic_fetch_add(&srv->jobs_finished, 1);
        }
    } else {
        rc = rg_store_finish_ok(db, j->job, doc);
        if (rc == RG_OK) {
            const json_t *wall = json_object_get(doc, "wall_seconds");
            rg_log("job %lld running -> succeeded (Slurm %lld_%d, %.3f s)", (long long)j->job,
                   j->slurm_id, j->index, json_is_number(wall) ? json_number_value(wall) : 0.0);
            atomic_fetch_add(&srv->jobs_succeeded, 1);
            atomic_fetch_add(&srv->jobs_finished, 1);
            const json_t *col = json_object_get(doc, "collisions");
            if (json_is_number(col) && json_is_number(wall) &&
                strcmp(str_or(doc, "kind", ""), "dsmc") == 0) {
                double cur = atomic_load(&srv->dsmc_collisions);
                while (!atomic_compare_exchange_weak(&srv->dsmc_collisions, &cur,
                                                     cur + json_number_value(col)))
                    ;
                cur = atomic_load(&srv->dsmc_seconds);
                while (!atomic_compare_exchange_weak(&srv->dsmc_seconds, &cur,
                                                     cur + json_number_value(wall)))
                    ;
            }
        }
    }
    json_decref(doc);
    if (rc != RG_OK)
        return 1; /* the store is busy: the file stays, the next poll tries again */
    unlink(out);
    unlink(in);
    return 1;
}
