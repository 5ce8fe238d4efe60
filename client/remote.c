/* remote.c — the commands over roughgasd's HTTP API (their rows, flags and help are in main.c's
 * command table; the connection, the answers and the polling in api.c):
 *
 *   submit  (--name value … | -) [--wait] [--label L]   POST /v1/jobs
 *   status, wait, cancel, result, curves, distributions ID   GET|DELETE /v1/jobs/ID[/…]
 *           (a wait survives a restart of the daemon: it retries for --retry seconds)
 *   sweep   (--name value … | -) [--wait] [--format csv|json]   POST /v1/sweeps; sweep ID: GET
 *   (list, sweeps and find, the listings, are in listing.c)
 *   health, metrics                                       GET /healthz, /metrics */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "job.h"

static int usage_error(const rg_cli_args *a, const char *msg, const char *field)
{
    return rg_cli_usage_error(a->cmd->name, msg, field);
}

/* A job body from the rest of the arguments, with --label as a string (NULL: usage error
 * printed). */
static json_t *body_of(const rg_cli_args *a)
{
    json_t *body = rg_client_job_body(a->nrest, a->rest, NULL);
    const char *label = rg_cli_value(a, "label");
    if (body && label && json_object_set_new(body, "label", json_string(label)) != 0) {
        json_decref(body);
        rg_client_print_error("invalid_parameter", "the label must be UTF-8 text", "label");
        return NULL;
    }
    return body;
}

/* After a job ended: 0 when it succeeded, else its error on stderr and 1. */
static int job_outcome(const json_t *job, const char *id)
{
    if (rg_client_in_state(job, RG_JOB_SUCCEEDED))
        return RG_EXIT_OK;
    char ending[300], msg[400];
    const char *field;
    rg_client_ending(job, ending, sizeof ending, &field);
    snprintf(msg, sizeof msg, "job %s ended %s", id, ending);
    rg_client_print_error(rg_client_in_state(job, RG_JOB_CANCELLED) ? "job_cancelled"
                                                                     : "job_failed",
                          msg, field);
    return RG_EXIT_FAIL;
}

static int wait_job(rg_conn *c, const char *id, const rg_cli_args *a)
{
    char path[512], what[64];
    if (rg_client_id_path(path, sizeof path, "/v1/jobs", id, "") != 0)
        return usage_error(a, "job id too long", "id");
    snprintf(what, sizeof what, "job %.40s", id);
    json_t *job = NULL;
    rg_reply r;
    rg_poll pace = rg_cli_poll(a);
    int ex = rg_client_poll(c, path, what, &pace, rg_client_job_done, &job, &r);
    if (ex != RG_EXIT_OK)
        return ex;
    rg_client_print_text(stdout, r.body, r.len);
    ex = job_outcome(job, id);
    json_decref(job);
    rg_reply_free(&r);
    return ex;
}

/* ---- sweeps ---- */

/* A flag value like "0.7,0.9" becomes [0.7,0.9] and "-1:1:0.05" becomes
 * {"from":-1,"to":1,"step":0.05}; anything else is left for the server to judge. */
static void sweep_axis(json_t *body, const char *key)
{
    const char *s = json_string_value(json_object_get(body, key));
    if (s == NULL)
        return;
    char *end;
    if (strchr(s, ':')) {
        double v[3];
        const char *p = s;
        for (int k = 0; k < 3; k++) {
            v[k] = strtod(p, &end);
            if (end == p || !isfinite(v[k]) || (k < 2 ? *end != ':' : *end != '\0'))
                return;
            p = end + 1;
        }
        json_object_set_new(body, key, json_pack("{s:f,s:f,s:f}", "from", v[0], "to", v[1],
                                                 "step", v[2]));
        return;
    }
    json_t *list = json_array();
    const char *p = s;
    for (;;) {
        double x = strtod(p, &end);
        if (end == p || !isfinite(x) || (*end != ',' && *end != '\0')) {
            json_decref(list);
            return;
        }
        json_array_append_new(list, json_real(x));
        if (*end == '\0')
            break;
        p = end + 1;
    }
    json_object_set_new(body, key, list);
}

/* Prints a sweep answer: the JSON as it came, or the server's CSV table (GET
 * /v1/sweeps/{id}?format=csv: alpha,beta,job,state, then the stationary values and their
 * errors). When it was waited for, says whether every point succeeded. */
static int print_sweep(rg_conn *c, const char *id, const rg_reply *r, const json_t *sw,
                       const rg_cli_args *a, int waited)
{
    int ex = RG_EXIT_OK;
    if (strcmp(rg_cli_value(a, "format"), "csv") == 0) {
        char path[512];
        if (rg_client_id_path(path, sizeof path, "/v1/sweeps", id, "?format=csv") != 0)
            return usage_error(a, "sweep id too long", "id");
        ex = rg_client_request_print(c, "GET", path);
    } else {
        rg_client_print_text(stdout, r->body, r->len);
    }
    if (waited && ex == RG_EXIT_OK) {
        const json_t *points = json_object_get(sw, "points");
        size_t i, bad = 0;
        json_t *pt;
        json_array_foreach(points, i, pt) bad += !rg_client_in_state(pt, RG_JOB_SUCCEEDED);
        if (bad) {
            char msg[160];
            snprintf(msg, sizeof msg, "%zu of %zu sweep points did not succeed", bad,
                     json_array_size(points));
            rg_client_print_error("sweep_incomplete", msg, "");
            ex = RG_EXIT_FAIL;
        }
    }
    return ex;
}

int rg_cmd_sweep(rg_conn *c, const rg_cli_args *a)
{
    char id[256], path[512], what[64];
    int wait = rg_cli_given(a, "wait");
    if (a->nrest == 1 && a->rest[0][0] != '-') {
        snprintf(id, sizeof id, "%s", a->rest[0]);
    } else {
        json_t *body = body_of(a);
        if (body == NULL)
            return RG_EXIT_USAGE;
        if (!(a->nrest == 1 && strcmp(a->rest[0], "-") == 0)) {
            sweep_axis(body, "alpha");
            sweep_axis(body, "beta");
        }
        rg_reply r;
        int ex = rg_client_send(c, "POST", "/v1/sweeps", body, &r);
        if (ex != RG_EXIT_OK)
            return ex;
        json_t *sw = json_loadb(r.body, r.len, 0, NULL);
        if (rg_client_id_text(json_object_get(sw, "id"), id, sizeof id) != 0) {
            rg_client_print_error("bad_response", "the sweep answer has no id", "id");
            json_decref(sw);
            rg_reply_free(&r);
            return RG_EXIT_FAIL;
        }
        if (!wait) {
            ex = print_sweep(c, id, &r, sw, a, 0);
            json_decref(sw);
            rg_reply_free(&r);
            return ex;
        }
        json_decref(sw);
        rg_reply_free(&r);
    }
    if (rg_client_id_path(path, sizeof path, "/v1/sweeps", id, "") != 0)
        return usage_error(a, "sweep id too long", "id");
    snprintf(what, sizeof what, "sweep %.40s", id);
    json_t *sw = NULL;
    rg_reply r;
    int ex;
    if (wait) {
        rg_poll pace = rg_cli_poll(a);
        ex = rg_client_poll(c, path, what, &pace, rg_client_sweep_done, &sw, &r);
    } else {
        ex = rg_client_send(c, "GET", path, NULL, &r);
        if (ex == RG_EXIT_OK)
            sw = json_loadb(r.body, r.len, 0, NULL);
    }
    if (ex != RG_EXIT_OK)
        return ex;
    ex = print_sweep(c, id, &r, sw, a, wait);
    json_decref(sw);
    rg_reply_free(&r);
    return ex;
}

/* ---- jobs ---- */

int rg_cmd_submit(rg_conn *c, const rg_cli_args *a)
{
    json_t *body = body_of(a);
    if (body == NULL)
        return RG_EXIT_USAGE;
    rg_reply r;
    int ex = rg_client_send(c, "POST", "/v1/jobs", body, &r);
    if (ex != RG_EXIT_OK)
        return ex;
    if (!rg_cli_given(a, "wait")) {
        rg_client_print_text(stdout, r.body, r.len);
        rg_reply_free(&r);
        return RG_EXIT_OK;
    }
    json_t *job = json_loadb(r.body, r.len, 0, NULL);
    char id[256];
    int ok = rg_client_id_text(json_object_get(job, "id"), id, sizeof id) == 0;
    json_decref(job);
    rg_reply_free(&r);
    if (!ok) {
        rg_client_print_error("bad_response", "the submit answer has no id", "id");
        return RG_EXIT_FAIL;
    }
    return wait_job(c, id, a);
}

int rg_cmd_curves(rg_conn *c, const rg_cli_args *a)
{
    const char *id = a->rest[0], *fmt = rg_cli_value(a, "format");
    const char *quantity = rg_cli_value(a, "quantity");
    char path[1024], q[256];
    if (rg_client_id_path(path, sizeof path, "/v1/jobs", id, "/curves") != 0)
        return usage_error(a, "job id too long", "id");
    size_t n = strlen(path);
    if (rg_url_escape(fmt, q, sizeof q) != 0)
        return usage_error(a, "--format too long", "format");
    n += (size_t)snprintf(path + n, sizeof path - n, "?format=%s", q);
    if (quantity) {
        if (rg_url_escape(quantity, q, sizeof q) != 0 || n >= sizeof path)
            return usage_error(a, "--quantity too long", "quantity");
        snprintf(path + n, sizeof path - n, "&quantity=%s", q);
    }
    rg_reply r;
    int ex = rg_client_send(c, "GET", path, NULL, &r);
    if (ex != RG_EXIT_OK)
        return ex;
    /* An answer in JSON when CSV was asked for (an older daemon) is converted here. */
    json_t *j = NULL;
    if (strcmp(fmt, "csv") == 0 && strstr(r.content_type, "json") &&
        (j = json_loadb(r.body, r.len, 0, NULL)) != NULL) {
        json_t *curves = json_object_get(j, "curves");
        char *csv = rg_curves_csv(curves ? curves : j, quantity);
        if (csv) {
            fputs(csv, stdout);
            free(csv);
        } else {
            rg_client_print_text(stdout, r.body, r.len);
        }
        json_decref(j);
    } else {
        rg_client_print_text(stdout, r.body, r.len);
    }
    rg_reply_free(&r);
    return RG_EXIT_OK;
}

/* A command on one job: METHOD /v1/jobs/ID<suffix>, its answer printed. */
static int one_job(rg_conn *c, const rg_cli_args *a, const char *method, const char *suffix)
{
    char path[512];
    if (rg_client_id_path(path, sizeof path, "/v1/jobs", a->rest[0], suffix) != 0)
        return usage_error(a, "job id too long", "id");
    return rg_client_request_print(c, method, path);
}

int rg_cmd_status(rg_conn *c, const rg_cli_args *a)
{
    return one_job(c, a, "GET", "");
}

int rg_cmd_cancel(rg_conn *c, const rg_cli_args *a)
{
    return one_job(c, a, "DELETE", "");
}

int rg_cmd_result(rg_conn *c, const rg_cli_args *a)
{
    return one_job(c, a, "GET", "/result");
}

int rg_cmd_distributions(rg_conn *c, const rg_cli_args *a)
{
    return one_job(c, a, "GET", "/distributions");
}

int rg_cmd_wait(rg_conn *c, const rg_cli_args *a)
{
    return wait_job(c, a->rest[0], a);
}

int rg_cmd_health(rg_conn *c, const rg_cli_args *a)
{
    (void)a;
    return rg_client_request_print(c, "GET", "/healthz");
}

int rg_cmd_metrics(rg_conn *c, const rg_cli_args *a)
{
    (void)a;
    return rg_client_request_print(c, "GET", "/metrics");
}
