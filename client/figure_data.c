/* figure_data.c — the data files of `roughgas figure`: the theory's numbers run here, and the
 * stored simulation results as the daemon gives them, with their job ids and parameters. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "figure.h"
#include "job.h"

json_t *fig_theory(double alpha, double beta, double collisions, int samples)
{
    char body[256];
    snprintf(body, sizeof body,
             "{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g,\"collisions\":%.17g,"
             "\"samples\":%d}",
             alpha, beta, collisions, samples);
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    if (rg_params_from_text(body, strlen(body), NULL, &p, &err) != RG_OK ||
        rg_job_run(&p, NULL, &doc, &err) != RG_OK) {
        rg_client_print_error(rg_status_name(err.code), err.message, err.field);
        return NULL;
    }
    return doc;
}

double fig_get(const json_t *o, const char *a, const char *b)
{
    return rg_client_number(json_object_get(json_object_get(o, a), b));
}

FILE *fig_open_in(const char *dir, const char *name)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        char msg[1400];
        snprintf(msg, sizeof msg, "cannot write %s: %s", path, strerror(errno));
        rg_client_print_error("io_error", msg, "out");
    }
    return f;
}

FILE *fig_open(const fig_opts *o, const char *name)
{
    return fig_open_in(o->dir, name);
}

void fig_num(FILE *f, const json_t *v)
{
    if (!json_is_number(v)) {
        fputs(" NaN", f);
        return;
    }
    double x = json_number_value(v);
    char t[40];
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(t, sizeof t, "%.*g", prec, x);
        if (strtod(t, NULL) == x)
            break;
    }
    fprintf(f, " %s", t);
}

void fig_sim_file(char *buf, size_t size, const char *prefix, const sim_kind *k)
{
    snprintf(buf, size, "%s_%s.dat", prefix, k->kind);
}

void fig_params_comment(FILE *d, const json_t *params)
{
    char *t = rg_json_dump(params);
    fprintf(d, "# parameters: %s\n", t ? t : "?");
    free(t);
}

int fig_job_data(fig_opts *o, const sim_kind *k, long long id, const char *path,
                 const char *fig, json_t **job, json_t **data, FILE **d)
{
    *job = *data = NULL;
    *d = NULL;
    int ex = fig_await(o, "jobs", id, job);
    if (ex == RG_EXIT_OK && !rg_client_in_state(*job, RG_JOB_SUCCEEDED)) {
        fig_job_missing(o, k, id, *job);
        json_decref(*job);
        *job = NULL;
        return RG_EXIT_OK;
    }
    if (ex == RG_EXIT_OK)
        ex = fig_fetch(o, data, path, id);
    char name[64];
    fig_sim_file(name, sizeof name, fig, k);
    *d = ex == RG_EXIT_OK ? fig_open(o, name) : NULL;
    if (*d == NULL) {
        json_decref(*job);
        json_decref(*data);
        *job = *data = NULL;
        return RG_EXIT_FAIL;
    }
    return RG_EXIT_OK;
}

int fig_sweep_data(fig_opts *o, const sim_kind *k, long long sid, const char *name,
                   const char *title, const char *columns, int blocks, fig_row_fn row)
{
    json_t *sw = NULL;
    int ex = fig_await(o, "sweeps", sid, &sw);
    FILE *d = ex == RG_EXIT_OK ? fig_open(o, name) : NULL;
    if (d == NULL) {
        json_decref(sw);
        return RG_EXIT_FAIL;
    }
    fprintf(d, "# %s: %s sweep %lld (the stored results%s)\n", title, k->label, sid,
            blocks ? "; one block per alpha" : "");
    /* The parameters the points share: the first point's job's, without alpha and beta. */
    json_t *job = NULL;
    const json_t *p0 = json_array_get(json_object_get(sw, "points"), 0);
    if (p0 && fig_fetch(o, &job, "/v1/jobs/%lld", json_integer_value(json_object_get(p0, "job"))) ==
                  RG_EXIT_OK) {
        json_t *params = json_object_get(job, "params");
        json_object_del(params, "alpha");
        json_object_del(params, "beta");
        fig_params_comment(d, params);
    }
    json_decref(job);
    fprintf(d, "# %s\n", columns);
    const json_t *points = json_object_get(sw, "points");
    double last = NAN;
    size_t i;
    json_t *pt;
    json_array_foreach(points, i, pt) {
        double a = json_number_value(json_object_get(pt, "alpha"));
        if (blocks && (i == 0 || a != last))
            fprintf(d, "%s# alpha = %g\n", i ? "\n\n" : "", a);
        last = a;
        if (!rg_client_in_state(pt, RG_JOB_SUCCEEDED)) {
            long long j = json_integer_value(json_object_get(pt, "job"));
            fprintf(d, "# beta = %g: job %lld did not succeed\n",
                    json_number_value(json_object_get(pt, "beta")), j);
            fig_job_missing(o, k, j, pt);
            continue;
        }
        if (row(o, d, pt) != RG_EXIT_OK) {
            ex = RG_EXIT_FAIL;
            break;
        }
    }
    fclose(d);
    json_decref(sw);
    return ex;
}

/* Fig. 3: beta, then each stationary quantity and its se, then the job. */
