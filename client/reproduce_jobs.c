/* reproduce_jobs.c — the jobs of `roughgas reproduce`: recorded once by their canonical
 * parameters (the cache key), then run in this process through rg_job_run (as `run --local`
 * does) or submitted to the daemon, all before any is waited for, and fetched as stored. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "params.h"
#include "reproduce.h"

static rp_job *find(rp_runner *r, const char *canon)
{
    for (int i = 0; i < r->n; i++)
        if (strcmp(r->jobs[i]->canon, canon) == 0)
            return r->jobs[i];
    return NULL;
}

rp_job *rp_job_get(rp_runner *r, const char *fmt, ...)
{
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    rg_params p;
    rg_error err;
    if (rg_params_from_text(text, strlen(text), NULL, &p, &err) != RG_OK) {
        char msg[1400];
        snprintf(msg, sizeof msg, "a job of the reproduction is refused: %s (%s)", err.message,
                 text);
        rg_client_print_error(rg_status_name(err.code), msg, err.field);
        return NULL;
    }
    char *canon = rg_params_canonical(&p);
    if (canon == NULL)
        return NULL;
    rp_job *j = find(r, canon);
    if (j) {
        free(canon);
        return j;
    }
    if (!r->planning) {
        /* (a job first asked for after the plan ran: the checks ask for the same jobs twice) */
        rg_client_print_error("internal", "a job was asked for that the plan did not record", "");
        free(canon);
        return NULL;
    }
    if (r->n == r->cap) {
        int cap = r->cap ? 2 * r->cap : 64;
        rp_job **t = realloc(r->jobs, sizeof *t * (size_t)cap);
        if (t == NULL) {
            free(canon);
            return NULL;
        }
        r->jobs = t, r->cap = cap;
    }
    j = calloc(1, sizeof *j);
    json_t *params = j ? json_loads(canon, 0, NULL) : NULL;
    if (params == NULL) {
        free(j), free(canon);
        return NULL;
    }
    j->canon = canon, j->params = params;
    r->jobs[r->n++] = j;
    return j;
}

static void fail(rp_runner *r, rp_job *j, const char *why)
{
    snprintf(j->error, sizeof j->error, "%.200s", why);
    char msg[600];
    snprintf(msg, sizeof msg, "job %s failed: %s (its numbers are left out)", j->canon, why);
    rg_client_print_error("job_failed", msg, "");
    r->failed++;
}

static void run_here(rp_runner *r, rp_job *j)
{
    rg_params p;
    rg_error err;
    if (rg_params_from_text(j->canon, strlen(j->canon), NULL, &p, &err) != RG_OK ||
        rg_job_run(&p, NULL, &j->doc, &err) != RG_OK) {
        j->doc = NULL;
        fail(r, j, err.message);
    }
}

static int submit(rp_runner *r, rp_job *j)
{
    json_t *ans = NULL;
    int ex = rg_client_call(r->conn, "POST", "/v1/jobs", json_incref(j->params), &ans);
    if (ex == RG_EXIT_OK)
        j->id = json_integer_value(json_object_get(ans, "id"));
    json_decref(ans);
    if (ex == RG_EXIT_OK && j->id <= 0) {
        rg_client_print_error("bad_response", "the daemon's answer has no id", "id");
        ex = RG_EXIT_FAIL;
    }
    return ex;
}

static int fetch(rp_runner *r, rp_job *j)
{
    char path[96];
    snprintf(path, sizeof path, "/v1/jobs/%lld", j->id);
    json_t *st = NULL;
    int ex = rg_client_await(r->conn, path, &st);
    if (ex == RG_EXIT_OK && !rg_client_in_state(st, RG_JOB_SUCCEEDED)) {
        char ending[300];
        const char *field;
        rg_client_ending(st, ending, sizeof ending, &field);
        fail(r, j, ending);
    } else if (ex == RG_EXIT_OK) {
        snprintf(path, sizeof path, "/v1/jobs/%lld/result", j->id);
        ex = rg_client_call(r->conn, "GET", path, NULL, &j->doc);
    }
    json_decref(st);
    return ex;
}

int rp_runner_execute(rp_runner *r)
{
    int todo = 0;
    for (int i = 0; i < r->n; i++)
        todo += r->jobs[i]->doc == NULL && r->jobs[i]->error[0] == '\0';
    fprintf(stderr, "reproduce: %d jobs %s\n", todo,
            r->conn ? "through the daemon's cache" : "in this process");
    for (int i = 0; r->conn && i < r->n; i++)
        if (r->jobs[i]->doc == NULL && r->jobs[i]->id == 0) {
            int ex = submit(r, r->jobs[i]);
            if (ex != RG_EXIT_OK)
                return ex;
        }
    int k = 0;
    for (int i = 0; i < r->n; i++) {
        rp_job *j = r->jobs[i];
        if (j->doc || j->error[0])
            continue;
        double t0 = rg_client_now();
        if (r->conn) {
            int ex = fetch(r, j);
            if (ex != RG_EXIT_OK)
                return ex;
        } else {
            run_here(r, j);
        }
        k++;
        double dt = rg_client_now() - t0;
        if (dt > 1.0)
            fprintf(stderr, "reproduce: [%d/%d] %.1f s %s\n", k, todo, dt, j->canon);
    }
    return RG_EXIT_OK;
}

void rp_runner_free(rp_runner *r)
{
    for (int i = 0; i < r->n; i++) {
        free(r->jobs[i]->canon);
        json_decref(r->jobs[i]->params);
        json_decref(r->jobs[i]->doc);
        free(r->jobs[i]);
    }
    free(r->jobs);
    memset(r, 0, sizeof *r);
}

json_t *rp_job_ref(const rp_job *j)
{
    json_t *ref = json_object();
    if (ref == NULL)
        return NULL;
    if (j->id > 0)
        json_object_set_new(ref, "job", json_integer((json_int_t)j->id));
    json_object_set_new(ref, "params", json_string(j->canon));
    static const char *const sizes[] = {"kind",   "alpha",      "beta", "particles",
                                        "replicas", "collisions", "seed", "packing_fraction",
                                        "theta0"};
    json_t *s = json_object();
    for (size_t i = 0; s && i < sizeof sizes / sizeof *sizes; i++) {
        json_t *v = json_object_get(j->params, sizes[i]);
        if (v)
            json_object_set(s, sizes[i], v);
    }
    /* a precision job: the replicas it took (its "replicas" is the first batch) */
    const json_t *pr = j->doc ? json_object_get(j->doc, "precision") : NULL;
    if (s && pr) {
        json_object_set(s, "replicas_run", json_object_get(pr, "replicas"));
        json_object_set(s, "batches", json_object_get(pr, "batches"));
        json_object_set(s, "precision_stopped", json_object_get(pr, "stopped"));
    }
    json_object_set_new(ref, "sizes", s);
    return ref;
}
