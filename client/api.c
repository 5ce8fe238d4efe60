/* api.c — the client's side of roughgasd's HTTP API (docs/DESIGN.md, "Jobs, documents and the
 * API contract"): the connection, the exit status of an answer, the job and sweep states, and
 * the polling with its progress bar. The commands are in remote.c, the figures in figure.c.
 *
 * Exit statuses: 0 ok; 2 usage errors and 4xx answers (the server's JSON error goes to
 * stderr); 1 for 5xx answers, an unreachable server, and a job that ended failed/cancelled. */
#include <curl/curl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "job.h"
#include "jobstate.h"

double rg_client_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_seconds(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    nanosleep(&ts, NULL);
}

double rg_client_number(const json_t *v)
{
    return json_is_number(v) ? json_number_value(v) : NAN;
}

void rg_client_print_text(FILE *f, const char *text, size_t len)
{
    fwrite(text, 1, len, f);
    if (len == 0 || text[len - 1] != '\n')
        fputc('\n', f);
}

/* The exit status of the outcome of rg_conn_request (rc, *r), the error printed on stderr: the
 * server's own JSON error for an HTTP error answer, a message naming the URL when there was no
 * answer. */
static int reply_status(int rc, const rg_reply *r)
{
    if (rc != 0 && r->tls_failed) { /* the daemon answered: its certificate is the matter */
        char msg[800];
        snprintf(msg, sizeof msg, "TLS with roughgasd failed: %s (a self-signed or private-CA "
                                  "certificate: --cacert FILE or CURL_CA_BUNDLE=FILE names the CA; "
                                  "--insecure skips the check)", r->error);
        rg_client_print_error("tls_failed", msg, "server");
        return RG_EXIT_FAIL;
    }
    if (rc != 0) {
        char msg[700];
        snprintf(msg, sizeof msg, "cannot reach roughgasd: %s (is the daemon running? "
                                  "set --server URL or ROUGHGAS_SERVER)", r->error);
        rg_client_print_error("connection_failed", msg, "server");
        return RG_EXIT_FAIL;
    }
    if (r->status >= 200 && r->status < 300)
        return RG_EXIT_OK;
    json_t *j = json_loadb(r->body, r->len, 0, NULL);
    if (json_is_object(json_object_get(j, "error"))) {
        rg_client_print_text(stderr, r->body, r->len);
    } else {
        char msg[900];
        snprintf(msg, sizeof msg, "HTTP %ld from %.300s: %.*s", r->status, r->url,
                 (int)(r->len > 300 ? 300 : r->len), r->body);
        rg_client_print_error("http_error", msg, "");
    }
    json_decref(j);
    return r->status >= 400 && r->status < 500 ? RG_EXIT_USAGE : RG_EXIT_FAIL;
}

int rg_client_send(rg_conn *c, const char *method, const char *path, json_t *body,
                   rg_reply *r)
{
    char *text = NULL;
    if (body) {
        text = rg_json_dump(body);
        json_decref(body);
        if (text == NULL) {
            rg_client_print_error("out_of_memory", "could not serialize the request", "");
            return RG_EXIT_FAIL;
        }
    }
    int ex = reply_status(rg_conn_request(c, method, path, text, r), r);
    free(text);
    if (ex != RG_EXIT_OK)
        rg_reply_free(r);
    return ex;
}

int rg_client_request_print(rg_conn *c, const char *method, const char *path)
{
    rg_reply r;
    int ex = rg_client_send(c, method, path, NULL, &r);
    if (ex == RG_EXIT_OK) {
        rg_client_print_text(stdout, r.body, r.len);
        rg_reply_free(&r);
    }
    return ex;
}

int rg_client_id_text(const json_t *id, char *buf, size_t size)
{
    if (json_is_string(id))
        snprintf(buf, size, "%s", json_string_value(id));
    else if (json_is_integer(id))
        snprintf(buf, size, "%lld", (long long)json_integer_value(id));
    else
        return -1;
    return 0;
}

int rg_client_id_path(char *buf, size_t size, const char *prefix, const char *id,
                      const char *suffix)
{
    char esc[256];
    if (rg_url_escape(id, esc, sizeof esc) != 0)
        return -1;
    int n = snprintf(buf, size, "%s/%s%s", prefix, esc, suffix);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

/* A state a job ends in (the job-state table of core/jobstate.h). */
static int terminal_state(const char *s)
{
    int st = s ? rg_job_state_from_name(s) : -1;
    return st >= 0 && rg_job_state_final((rg_job_state)st);
}

int rg_client_in_state(const json_t *obj, rg_job_state st)
{
    const char *s = rg_client_state(obj);
    return s && strcmp(s, rg_job_state_name(st)) == 0;
}

void rg_client_ending(const json_t *job, char *buf, size_t size, const char **field)
{
    const char *state = rg_client_state(job);
    const json_t *err = json_object_get(job, "error");
    const char *why = json_string_value(err);
    *field = "";
    if (json_is_object(err)) {
        why = json_string_value(json_object_get(err, "message"));
        const char *f = json_string_value(json_object_get(err, "field"));
        *field = f ? f : "";
    }
    snprintf(buf, size, "%s%s%s", state ? state : "?", why ? ": " : "", why ? why : "");
}

const char *rg_client_state(const json_t *obj)
{
    const char *s = json_string_value(json_object_get(obj, "state"));
    return s ? s : json_string_value(json_object_get(obj, "status"));
}

static void format_eta(double eta, char *buf, size_t size)
{
    if (!(eta >= 0) || !isfinite(eta))
        snprintf(buf, size, "--");
    else if (eta < 60)
        snprintf(buf, size, "%.0fs", eta);
    else if (eta < 3600)
        snprintf(buf, size, "%dm%02ds", (int)(eta / 60), (int)fmod(eta, 60));
    else
        snprintf(buf, size, "%dh%02dm", (int)(eta / 3600), (int)fmod(eta / 60, 60));
}

/* The progress bar on stderr (a terminal only): [#########.....]  62.0%  running  eta 14s */
static void draw_bar(const char *what, const char *state, double frac, double eta)
{
    enum { W = 30 };
    if (!(frac >= 0))
        frac = 0;
    if (frac > 1)
        frac = 1;
    char bar[W + 1], e[32];
    int fill = (int)(frac * W + 0.5);
    for (int i = 0; i < W; i++)
        bar[i] = i < fill ? '#' : '.';
    bar[W] = '\0';
    format_eta(eta, e, sizeof e);
    fprintf(stderr, "\r%s [%s] %5.1f%%  %-9s eta %s\033[K", what, bar, 100.0 * frac,
            state ? state : "?", e);
    fflush(stderr);
}

static void clear_bar(void)
{
    fputs("\r\033[K", stderr);
    fflush(stderr);
}

int rg_client_poll(rg_conn *c, const char *path, const char *what, const rg_poll *o,
                   rg_done_fn is_done, json_t **final, rg_reply *text)
{
    int tty = isatty(STDERR_FILENO);
    double t0 = rg_client_now(), pause = 0.05, maxpause = o->interval > 0 ? o->interval : 0.5;
    int drawn = 0;
    double outage = -1; /* when the daemon stopped answering, or -1 */
    for (;;) {
        rg_reply r;
        int rc = rg_conn_request(c, "GET", path, NULL, &r);
        /* No answer or a 5xx: the daemon may be restarting (it requeues the jobs that were
         * running), so keep polling for --retry seconds before giving up. */
        if ((rc != 0 && !r.tls_failed) || (rc == 0 && r.status >= 500)) { /* TLS: no retry */
            double t = rg_client_now();
            if (outage < 0)
                outage = t;
            if (t - outage < o->retry && (o->timeout <= 0 || t - t0 <= o->timeout)) {
                if (tty) {
                    fprintf(stderr, "\r%s: no answer from %s for %.0f s, retrying\033[K", what,
                            c->base, t - outage);
                    drawn = 1;
                }
                rg_reply_free(&r);
                sleep_seconds(0.5);
                continue;
            }
        } else {
            outage = -1;
        }
        int ex = reply_status(rc, &r);
        if (ex != RG_EXIT_OK) {
            if (drawn)
                fputc('\n', stderr);
            rg_reply_free(&r);
            return ex;
        }
        json_error_t jerr;
        json_t *obj = json_loadb(r.body, r.len, 0, &jerr);
        if (!json_is_object(obj)) {
            if (drawn)
                clear_bar();
            char msg[300];
            snprintf(msg, sizeof msg, "the server answered %.150s with something that is not a "
                                      "JSON object: %.80s", r.url, jerr.text);
            rg_client_print_error("bad_response", msg, "");
            json_decref(obj);
            rg_reply_free(&r);
            return RG_EXIT_FAIL;
        }
        double frac = 0, eta = -1;
        const char *state = NULL;
        if (is_done(obj, &frac, &eta, &state)) {
            if (drawn)
                clear_bar();
            *final = obj;
            *text = r;
            return RG_EXIT_OK;
        }
        if (tty) {
            draw_bar(what, state, frac, eta);
            drawn = 1;
        }
        json_decref(obj);
        rg_reply_free(&r);
        if (o->timeout > 0 && rg_client_now() - t0 > o->timeout) {
            if (drawn)
                clear_bar();
            char msg[300];
            snprintf(msg, sizeof msg, "%s has not ended after %g s (--timeout)", what,
                     o->timeout);
            rg_client_print_error("timeout", msg, "timeout");
            return RG_EXIT_FAIL;
        }
        sleep_seconds(pause);
        pause = fmin(pause * 1.5, maxpause);
    }
}

int rg_client_job_done(const json_t *job, double *frac, double *eta, const char **state)
{
    *state = rg_client_state(job);
    json_t *p = json_object_get(job, "progress"), *e = json_object_get(job, "eta_seconds");
    if (json_is_number(p))
        *frac = json_number_value(p);
    if (json_is_number(e))
        *eta = json_number_value(e);
    return terminal_state(*state);
}

int rg_client_sweep_done(const json_t *sw, double *frac, double *eta, const char **state)
{
    const json_t *points = json_object_get(sw, "points");
    size_t n = json_array_size(points), ended = 0;
    for (size_t i = 0; i < n; i++)
        ended += terminal_state(rg_client_state(json_array_get(points, i))) != 0;
    json_t *p = json_object_get(sw, "progress"), *e = json_object_get(sw, "eta_seconds");
    *frac = json_is_number(p) ? json_number_value(p) : n ? (double)ended / (double)n : 0.0;
    if (json_is_number(e))
        *eta = json_number_value(e);
    *state = rg_client_state(sw);
    if (*state == NULL)
        *state = ended == n ? "done" : "running";
    const char *st = rg_client_state(sw);
    if (st && (terminal_state(st) || strcmp(st, "finished_with_errors") == 0))
        return 1;
    return n > 0 && ended == n;
}

int rg_client_connect(rg_conn *c, const char *server, const rg_client_globals *g)
{
    const char *token = g->token;
    if (server == NULL || *server == '\0')
        server = getenv("ROUGHGAS_SERVER");
    if (server == NULL || *server == '\0')
        server = RG_DEFAULT_SERVER;
    if (token == NULL)
        token = getenv("ROUGHGAS_TOKEN");
    if (token && *token == '\0')
        token = NULL;
    if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) {
        rg_client_print_error("internal", "libcurl failed to initialize", "");
        return RG_EXIT_FAIL;
    }
    char err[256];
    if (rg_conn_open(c, server, token, err, sizeof err) != 0) {
        rg_client_print_error("usage", err, strstr(err, "token") ? "token" : "server");
        curl_global_cleanup();
        return RG_EXIT_USAGE;
    }
    c->verbose = g->verbose;
    /* libcurl reads no environment for its CA bundle: the curl tool's and OpenSSL's names. */
    c->cacert = g->cacert;
    if (c->cacert == NULL || *c->cacert == '\0')
        c->cacert = getenv("CURL_CA_BUNDLE");
    if (c->cacert == NULL || *c->cacert == '\0')
        c->cacert = getenv("SSL_CERT_FILE");
    if (c->cacert && *c->cacert == '\0')
        c->cacert = NULL;
    c->insecure = g->insecure;
    if (c->insecure && strncmp(c->base, "https://", 8) == 0)
        fprintf(stderr, "roughgas: warning: --insecure: the certificate of %s is not checked; "
                        "anyone between may read and change the traffic\n", c->base);
    return RG_EXIT_OK;
}

void rg_client_disconnect(rg_conn *c)
{
    rg_conn_close(c);
    curl_global_cleanup();
}

int rg_client_call(rg_conn *c, const char *method, const char *path, json_t *body,
                   json_t **out)
{
    *out = NULL;
    rg_reply r;
    int ex = rg_client_send(c, method, path, body, &r);
    if (ex != RG_EXIT_OK)
        return ex;
    json_error_t jerr;
    *out = json_loadb(r.body, r.len, 0, &jerr);
    if (*out == NULL) {
        char msg[400];
        snprintf(msg, sizeof msg, "the answer to %s %.200s is not JSON: %.80s", method, r.url,
                 jerr.text);
        rg_client_print_error("bad_response", msg, "");
        ex = RG_EXIT_FAIL;
    }
    rg_reply_free(&r);
    return ex;
}

int rg_client_await(rg_conn *c, const char *path, json_t **out)
{
    rg_poll pace = rg_cli_poll(NULL);
    const char *slash = strrchr(path, '/');
    char what[64];
    snprintf(what, sizeof what, "%s %.40s", strstr(path, "sweeps") ? "sweep" : "job",
             slash ? slash + 1 : path);
    rg_reply r;
    int ex = rg_client_poll(c, path, what, &pace,
                            strstr(path, "sweeps") ? rg_client_sweep_done : rg_client_job_done,
                            out, &r);
    if (ex == RG_EXIT_OK)
        rg_reply_free(&r);
    return ex;
}

