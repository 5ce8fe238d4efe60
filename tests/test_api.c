/* test_api.c — the HTTP API against a live roughgasd (the build's own binary, ASan in `make test`).
 *
 * The test starts the daemon on a free loopback port with a fresh database in a temporary
 * directory, talks to it with libcurl, reads the database directly with SQLite to see what was
 * (not) written, and stops it at the end. What it shows:
 *   - a theory job over HTTP gives the same document as `roughgas run --local`;
 *   - the same job twice is one row, the second answer a cache hit; a failed job can be re-run;
 *   - a 2 α × 21 β theory sweep completes with a 42-row table; an overlapping sweep reuses it;
 *   - curves as JSON and CSV, distributions, the stored-curve search;
 *   - cancelling a running DSMC job ends it cancelled within a second;
 *   - kill -9 during a DSMC job, restart on the same database: the job succeeds, earlier results
 *     are intact; SIGTERM puts a running job back in the queue and exits 0;
 *   - every bad input of the table `bad_inputs` answers 4xx naming the field and changes nothing;
 *   - a database newer than the daemon is refused.
 * A local run that fails at start (the engines cannot run) is a failed check, and the parts that
 * need that engine are then left out so that one failure does not cascade. */
#include <curl/curl.h>
#include <jansson.h>
#include <math.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "job.h"
#include "testlib.h"
#include "testlib_http.h"

static char g_build[1024];
static rg_test_daemon g_d; /* the daemon under test, its directory and database */
static CURL *g_curl;

/* ---- HTTP, on the test's one handle ---- */

/* One request; returns the body (malloc'd, "" when none) and sets *status (0 on no answer). */
static char *http(const char *method, const char *path, const char *body, long *status)
{
    char *text;
    *status = rg_test_http(g_curl, g_d.base, method, path, body, &text);
    return text;
}

static json_t *http_json(const char *method, const char *path, const char *body, long *status)
{
    return rg_test_http_json(g_curl, g_d.base, method, path, body, status);
}

static const char *jstr(const json_t *o, const char *key)
{
    const char *s = json_string_value(json_object_get(o, key));
    return s ? s : "";
}

static const char *err_field(const json_t *j)
{
    const json_t *f = json_object_get(json_object_get(j, "error"), "field");
    return json_is_string(f) ? json_string_value(f) : NULL;
}

/* ---- the daemon ---- */

static int daemon_start(void)
{
    return rg_test_daemon_start(&g_d, g_curl, 60);
}

static int daemon_stop(int sig)
{
    return rg_test_daemon_stop(&g_d, sig, 60);
}

/* ---- the database, read directly ---- */

static char *db_text(const char *sql)
{
    sqlite3 *db;
    char *out = NULL;
    if (sqlite3_open_v2(g_d.db, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK) {
        sqlite3_busy_timeout(db, 10000);
        sqlite3_stmt *s;
        if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK) {
            if (sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0))
                out = strdup((const char *)sqlite3_column_text(s, 0));
            sqlite3_finalize(s);
        } else {
            fprintf(stderr, "db_text: %s\n", sqlite3_errmsg(db));
        }
    }
    sqlite3_close(db);
    return out ? out : strdup("");
}

static long long db_int(const char *sql)
{
    char *t = db_text(sql);
    long long v = atoll(t);
    free(t);
    return v;
}

/* Everything a bad request could change: row counts of every table and each job's state. */
static char *db_snapshot(void)
{
    return db_text("SELECT (SELECT count(*) FROM jobs) || ' ' || (SELECT count(*) FROM results) "
                   "|| ' ' || (SELECT count(*) FROM curves) || ' ' || (SELECT count(*) FROM "
                   "stationary) || ' ' || (SELECT count(*) FROM eigenvalues) || ' ' || (SELECT "
                   "count(*) FROM relaxation_periods) || ' ' || (SELECT count(*) FROM "
                   "distributions) || ' ' || (SELECT count(*) FROM sweeps) || ' ' || (SELECT "
                   "count(*) FROM sweep_points) || ' ' || coalesce((SELECT group_concat(id || ':' "
                   "|| state || ':' || attempts || ':' || cancel_requested, ',') FROM jobs), '')");
}

/* ---- jobs ---- */

static long long submit(const char *body, long *status, int *cached)
{
    json_t *j = http_json("POST", "/v1/jobs", body, status);
    long long id = json_integer_value(json_object_get(j, "id"));
    if (cached)
        *cached = json_is_true(json_object_get(j, "cached"));
    json_decref(j);
    return id;
}

static json_t *job(long long id)
{
    char path[64];
    long st;
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    return http_json("GET", path, NULL, &st);
}

static int finished(const char *s)
{
    return !strcmp(s, "succeeded") || !strcmp(s, "failed") || !strcmp(s, "cancelled");
}

/* Polls until the job ends; returns its final state into state[16] ("" on timeout). */
static void wait_job(long long id, double timeout, char state[16])
{
    state[0] = '\0';
    for (double t0 = rg_test_now(); rg_test_now() - t0 < timeout; rg_test_nap(0.05)) {
        json_t *j = job(id);
        const char *s = jstr(j, "state");
        if (finished(s)) {
            snprintf(state, 16, "%s", s);
            json_decref(j);
            return;
        }
        json_decref(j);
    }
}

/* Polls until the job runs with progress > min_progress. */
static int wait_running(long long id, double min_progress, double timeout)
{
    for (double t0 = rg_test_now(); rg_test_now() - t0 < timeout; rg_test_nap(0.02)) {
        json_t *j = job(id);
        int ok = !strcmp(jstr(j, "state"), "running") &&
                 json_number_value(json_object_get(j, "progress")) > min_progress;
        int done = finished(jstr(j, "state"));
        json_decref(j);
        if (ok)
            return 1;
        if (done)
            return 0;
    }
    return 0;
}

/* Runs `roughgas run --local -` on body; returns the document (NULL when it fails). */
static json_t *run_local(const char *body)
{
    char in[300], out[300], cmd[2000];
    snprintf(in, sizeof in, "%s/job.json", g_d.dir);
    snprintf(out, sizeof out, "%s/local.json", g_d.dir);
    FILE *f = fopen(in, "w");
    if (f == NULL)
        return NULL;
    fputs(body, f);
    fclose(f);
    snprintf(cmd, sizeof cmd, "'%s/roughgas' run --local - < '%s' > '%s' 2>/dev/null", g_build, in,
             out);
    if (system(cmd) != 0)
        return NULL;
    return json_load_file(out, 0, NULL);
}

/* ---- the bad-input table ---- */

typedef struct {
    const char *method, *path;
    const char *body;  /* NULL: none; "@big": 2 MiB of a valid-looking prefix and spaces */
    long status;       /* expected status */
    const char *field; /* expected error.field */
} bad_case;

static const bad_case bad_inputs[] = {
    /* malformed JSON and wrong shapes */
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",", 400, "body"},
    {"POST", "/v1/jobs", "", 400, "body"},
    {"POST", "/v1/jobs", "[1,2]", 400, "body"},
    {"POST", "/v1/jobs", "\"theory\"", 400, "body"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"alpha\":0.8,\"beta\":0}", 400, "body"},
    /* the wall-time budget: positive, at most the daemon's --max-job-seconds (a day here) */
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"max_seconds\":0}", 400, "max_seconds"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"max_seconds\":-1}", 400, "max_seconds"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"max_seconds\":\"1h\"}", 400, "max_seconds"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"max_seconds\":1e7}", 400, "max_seconds"},
    /* wrong types */
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":\"0.9\",\"beta\":0}", 400, "alpha"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":true}", 400, "beta"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":null}", 400, "beta"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":[0.4]}", 400, "kappa"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":\"many\"}", 400, "particles"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"seed\":1.5}", 400, "seed"},
    /* NaN/Inf: not JSON, so jansson refuses the body */
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":NaN,\"beta\":0}", 400, "body"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-Infinity}", 400, "body"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":1e999,\"beta\":0}", 400, "alpha"},
    /* out of range */
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":1.5,\"beta\":0}", 400, "alpha"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":-0.01,\"beta\":0}", 400, "alpha"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-1.01}", 400, "beta"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0}", 400, "kappa"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0.7}", 400, "kappa"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"theta0\":-1}", 400, "theta0"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"collisions\":0}", 400, "collisions"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"spacing\":\"cubic\"}", 400, "spacing"},
    /* absurd sizes */
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1e12}", 400, "particles"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":100000}", 400, "replicas"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"collisions\":1e9}", 400, "collisions"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"samples\":1e9}", 400, "samples"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":10000000,\"replicas\":200}", 400, "particles"},
    /* unknown kind, missing kind, unknown field */
    {"POST", "/v1/jobs", "{\"kind\":\"lbm\",\"alpha\":0.9,\"beta\":0}", 400, "kind"},
    {"POST", "/v1/jobs", "{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0.4}", 400, "packing_fraction"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0.1}", 400, "packing_fraction"},
    {"POST", "/v1/jobs", "{\"alpha\":0.9,\"beta\":0}", 400, "kind"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"aplha\":0.9,\"beta\":0}", 400, "aplha"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"particles\":100}", 400, "particles"},
    /* oversized body */
    {"POST", "/v1/jobs", "@big", 413, "body"},
    {"POST", "/v1/sweeps", "@big", 413, "body"},
    /* unknown ids and paths */
    {"GET", "/v1/jobs/999999", NULL, 404, "id"},
    {"GET", "/v1/jobs/abc", NULL, 404, "id"},
    {"GET", "/v1/jobs/0", NULL, 404, "id"},
    {"GET", "/v1/jobs/999999/result", NULL, 404, "id"},
    {"GET", "/v1/jobs/999999/curves", NULL, 404, "id"},
    {"GET", "/v1/jobs/999999/distributions", NULL, 404, "id"},
    {"DELETE", "/v1/jobs/999999", NULL, 404, "id"},
    {"GET", "/v1/sweeps/999999", NULL, 404, "id"},
    {"GET", "/v1/nothing", NULL, 404, "path"},
    {"GET", "/v1/jobs/1/nothing", NULL, 404, "path"},
    /* method not allowed */
    {"PUT", "/v1/jobs", "{}", 405, "method"},
    {"DELETE", "/v1/jobs", NULL, 405, "method"},
    {"POST", "/v1/jobs/1", "{}", 405, "method"},
    {"PATCH", "/v1/jobs/1", "{}", 405, "method"},
    {"DELETE", "/v1/jobs/1/result", NULL, 405, "method"},
    {"DELETE", "/v1/sweeps", NULL, 405, "method"},
    {"DELETE", "/v1/sweeps/1", NULL, 405, "method"},
    {"POST", "/v1/curves", "{}", 405, "method"},
    {"POST", "/healthz", "{}", 405, "method"},
    {"DELETE", "/metrics", NULL, 405, "method"},
    /* bad query arguments */
    {"GET", "/v1/jobs?status=bogus", NULL, 400, "status"},
    {"GET", "/v1/jobs?kind=lbm", NULL, 400, "kind"},
    {"GET", "/v1/jobs?limit=0", NULL, 400, "limit"},
    {"GET", "/v1/jobs?limit=abc", NULL, 400, "limit"},
    {"GET", "/v1/jobs?after=-3", NULL, 400, "after"},
    {"GET", "/v1/jobs/1/curves?quantity=zeta", NULL, 400, "quantity"},
    {"GET", "/v1/jobs/1/curves?quantity=a02,zeta", NULL, 400, "quantity"},
    {"GET", "/v1/jobs/1/curves?format=xml", NULL, 400, "format"},
    {"GET", "/v1/curves?alpha=abc", NULL, 400, "alpha"},
    {"GET", "/v1/curves?beta=nan", NULL, 400, "beta"},
    {"GET", "/v1/curves?kappa=inf", NULL, 400, "kappa"},
    {"GET", "/v1/curves?kind=lbm", NULL, 400, "kind"},
    {"GET", "/v1/curves?quantity=ze-ta", NULL, 400, "quantity"},
    /* bytes that are not UTF-8, echoed in the message: still a valid JSON 4xx */
    {"GET", "/v1/%ff%fe", NULL, 404, "path"},
    {"GET", "/v1/jobs/%ff%fe", NULL, 404, "id"},
    {"GET", "/v1/curves?quantity=%ff%fe", NULL, 400, "quantity"},
    {"POST", "/v1/jobs", "{\"kind\":\"\xff\xfe\",\"alpha\":0.9,\"beta\":0}", 400, "body"},
    {"POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"kappa\":1e-308}", 400, "kappa"},
    {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"collisions\":5e-324}", 400, "collisions"},
    /* bad sweeps: nothing of the sweep is written when one point is bad */
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":[0.9,\"x\"],\"beta\":0}", 400, "alpha"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":[],\"beta\":0}", 400, "alpha"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":[0.9,0.8,1.2],\"beta\":0}", 400, "alpha"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":-1,\"to\":1,\"step\":0}}", 400, "beta"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":1,\"to\":-1,\"step\":0.1}}", 400, "beta"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":-1,\"to\":1}}", 400, "beta"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":-1,\"to\":1,\"step\":1e-9}}", 400, "beta"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":-1,\"to\":1.5,\"step\":0.5}}", 400, "beta"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":\"all\"}", 400, "beta"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":[0,0.5],\"kappa\":2}", 400, "kappa"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"beta\":[0,0.5]}", 400, "alpha"},
    {"POST", "/v1/sweeps", "{\"kind\":\"lattice\",\"alpha\":0.9,\"beta\":[0,0.5]}", 400, "kind"},
    {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,", 400, "body"},
};

static void t_bad_inputs(void)
{
    /* 2 MiB: a job that would be valid if it were not padded past the cap. */
    size_t big_len = 2u * 1024 * 1024;
    char *big = malloc(big_len + 1);
    const char *head = "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0.123}";
    memset(big, ' ', big_len);
    memcpy(big, head, strlen(head));
    big[big_len] = '\0';

    char *before = db_snapshot();
    size_t n = sizeof bad_inputs / sizeof bad_inputs[0];
    for (size_t i = 0; i < n; i++) {
        const bad_case *c = &bad_inputs[i];
        long st;
        const char *body = c->body && strcmp(c->body, "@big") == 0 ? big : c->body;
        char *text = http(c->method, c->path, body, &st);
        json_t *j = json_loads(text, 0, NULL);
        const char *field = err_field(j);
        CHECK(st == c->status, "bad input %zu: %s %s %.60s: status %ld, expected %ld (%s)", i,
              c->method, c->path, c->body ? c->body : "", st, c->status, text);
        CHECK(field && strcmp(field, c->field) == 0,
              "bad input %zu: %s %s %.60s: field \"%s\", expected \"%s\"", i, c->method, c->path,
              c->body ? c->body : "", field ? field : "(none)", c->field);
        CHECK(json_is_string(json_object_get(json_object_get(j, "error"), "code")) &&
                  json_is_string(json_object_get(json_object_get(j, "error"), "message")),
              "bad input %zu: error has code and message", i);
        json_decref(j);
        free(text);
        char *after = db_snapshot();
        CHECK(strcmp(before, after) == 0, "bad input %zu (%s %s) changed the database:\n %s\n %s",
              i, c->method, c->path, before, after);
        free(after);
    }
    free(before);
    free(big);
    /* The daemon is still fine. */
    long st;
    free(http("GET", "/healthz", NULL, &st));
    CHECK(st == 200, "healthz after the bad inputs: %ld", st);
}

/* ---- the tests ---- */

#define THEORY_JOB "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0.4}"

static long long t_submit_cache(int theory_ok)
{
    long st;
    int cached = -1;
    long long id = submit(THEORY_JOB, &st, &cached);
    CHECK(st == 201 && id > 0 && cached == 0, "first submission: 201 new (got %ld, id %lld)", st, id);
    char state[16];
    wait_job(id, 120, state);
    if (!theory_ok) {
        /* The stub engine fails the job; a failed job must not block a re-run. */
        CHECK(strcmp(state, "failed") == 0, "stub theory job ends failed (%s)", state);
        json_t *j = job(id);
        json_t *e = json_object_get(j, "error");
        CHECK(json_is_object(e) && json_is_string(json_object_get(e, "code")) &&
                  json_is_string(json_object_get(e, "message")),
              "a failed job shows its error");
        json_decref(j);
        long long id2 = submit(THEORY_JOB, &st, &cached);
        CHECK(st == 201 && id2 == id && cached == 0, "resubmitting a failed job re-runs it (%ld)", st);
        wait_job(id, 120, state);
        return id;
    }
    CHECK(strcmp(state, "succeeded") == 0, "theory job succeeded (%s)", state);
    json_t *j = job(id);
    CHECK(json_number_value(json_object_get(j, "progress")) == 1.0, "progress 1 when done");
    CHECK(json_integer_value(json_object_get(j, "attempts")) == 1, "one attempt");
    CHECK(json_is_number(json_object_get(j, "started_at")) &&
              json_is_number(json_object_get(j, "finished_at")),
          "timings present");
    json_decref(j);

    long long rows = db_int("SELECT count(*) FROM jobs");
    long long id2 = submit(THEORY_JOB, &st, &cached);
    CHECK(st == 200 && cached == 1 && id2 == id, "second submission: 200 cache hit of the same job "
          "(status %ld, cached %d, id %lld vs %lld)", st, cached, id2, id);
    /* The same job written differently (defaults spelled out, keys reordered) is the same key. */
    long long id3 = submit("{\"kappa\":0.4,\"beta\":0,\"alpha\":0.90,\"kind\":\"theory\","
                           "\"theta0\":1,\"spacing\":\"log\"}", &st, &cached);
    CHECK(st == 200 && cached == 1 && id3 == id, "equivalent body is a cache hit (%ld, %lld)", st, id3);
    CHECK(db_int("SELECT count(*) FROM jobs") == rows, "no new row for the cache hits");
    CHECK(db_int("SELECT count(*) FROM jobs WHERE kind='theory' AND abs(alpha-0.9)<1e-15 AND "
                 "beta=0 AND abs(kappa-0.4)<1e-15") == 1, "one row for the job");

    /* HTTP result == roughgas run --local. */
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld/result", id);
    char *text = http("GET", path, NULL, &st);
    json_t *remote = json_loads(text, 0, NULL);
    json_t *local = run_local(THEORY_JOB);
    CHECK(st == 200 && remote && local, "result over HTTP and locally (status %ld)", st);
    CHECK(local && remote && json_equal(local, remote), "HTTP result equals run --local");
    char *ltext = local ? rg_json_dump(local) : NULL;
    CHECK(ltext && strcmp(ltext, text) == 0, "HTTP result text equals run --local text");
    free(ltext);
    /* The rows agree with the document. */
    json_t *stn = json_object_get(remote, "stationary");
    char sql[512];
    snprintf(sql, sizeof sql, "SELECT value FROM stationary WHERE job_id=%lld AND quantity='theta'", id);
    char *v = db_text(sql);
    CHECK_NEAR(atof(v), json_number_value(json_object_get(stn, "theta")), 1e-12, "stationary theta row");
    free(v);
    /* A theory result is stored packed: its curves and distributions are in the results row
     * only (the text above is rebuilt from it), not a second time as rows. */
    snprintf(sql, sizeof sql, "SELECT (SELECT count(*) FROM results WHERE job_id=%lld AND packed "
             "IS NOT NULL AND length(packed) = 20 + 8 * %zu) || ' ' || (SELECT count(*) FROM "
             "curves WHERE job_id=%lld) || ' ' || (SELECT count(*) FROM distributions WHERE "
             "job_id=%lld)", id,
             7 * json_array_size(json_object_get(json_object_get(remote, "curves"), "N")), id, id);
    v = db_text(sql);
    CHECK(strcmp(v, "1 0 0") == 0, "a packed results row with the 7 curves, no curve or "
          "distribution rows (%s)", v);
    free(v);
    snprintf(sql, sizeof sql, "SELECT count(*) FROM eigenvalues WHERE job_id=%lld", id);
    CHECK(db_int(sql) == (long long)json_array_size(json_object_get(remote, "eigenvalues")),
          "one eigenvalue row per eigenvalue");
    json_decref(remote);
    json_decref(local);
    free(text);

    /* Listing, filters and pagination. */
    json_t *l = http_json("GET", "/v1/jobs?kind=theory&status=succeeded&limit=1", NULL, &st);
    CHECK(st == 200 && json_array_size(json_object_get(l, "jobs")) == 1, "list with filters");
    json_decref(l);
    return id;
}

static void t_curves(long long id)
{
    char path[128];
    long st;
    snprintf(path, sizeof path, "/v1/jobs/%lld/result", id);
    json_t *doc = http_json("GET", path, NULL, &st);
    json_t *dc = json_object_get(doc, "curves");
    size_t n = json_array_size(json_object_get(dc, "N"));
    CHECK(n >= 2, "document has curves (%zu points)", n);

    snprintf(path, sizeof path, "/v1/jobs/%lld/curves?quantity=a02", id);
    json_t *c = http_json("GET", path, NULL, &st);
    CHECK(st == 200 && json_object_size(c) == 2 && json_array_size(json_object_get(c, "a02")) == n,
          "curves JSON: N and a02, %zu points (status %ld)", n, st);
    CHECK(json_equal(json_object_get(c, "a02"), json_object_get(dc, "a02")), "a02 as in the document");

    snprintf(path, sizeof path, "/v1/jobs/%lld/curves?quantity=a02&format=csv", id);
    char *csv = http("GET", path, NULL, &st);
    CHECK(st == 200 && strncmp(csv, "N,a02\n", 6) == 0, "CSV header N,a02 (%ld: %.20s)", st, csv);
    size_t lines = 0;
    int same = 1;
    char *save = NULL;
    for (char *line = strtok_r(csv, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        if (lines > 0 && lines <= n) {
            double x, y;
            same &= sscanf(line, "%lf,%lf", &x, &y) == 2 &&
                    fabs(x - json_number_value(json_array_get(json_object_get(c, "N"), lines - 1))) <= 1e-13 * fmax(1, fabs(x)) &&
                    fabs(y - json_number_value(json_array_get(json_object_get(c, "a02"), lines - 1))) <= 1e-13 * fmax(1e-300, fabs(y)) + 1e-300;
        }
        lines++;
    }
    CHECK(lines == n + 1, "CSV has a header and %zu rows (%zu lines)", n, lines);
    CHECK(same, "CSV numbers equal the JSON ones");
    free(csv);
    json_decref(c);

    snprintf(path, sizeof path, "/v1/jobs/%lld/curves", id);
    c = http_json("GET", path, NULL, &st);
    CHECK(st == 200 && json_equal(c, dc), "all curves equal the document's");
    json_decref(c);

    snprintf(path, sizeof path, "/v1/jobs/%lld/distributions", id);
    json_t *d = http_json("GET", path, NULL, &st);
    CHECK(st == 200 && json_equal(json_object_get(d, "distributions"), json_object_get(doc, "distributions")),
          "distributions as in the document (%ld)", st);
    json_decref(d);

    json_t *f = http_json("GET", "/v1/curves?kind=theory&alpha=0.9&beta=0&kappa=0.4&quantity=a02", NULL, &st);
    json_t *list = json_object_get(f, "curves");
    int found = 0;
    size_t i;
    json_t *it;
    json_array_foreach(list, i, it)
        found |= json_integer_value(json_object_get(it, "job")) == id &&
                 json_equal(json_object_get(json_object_get(it, "curves"), "a02"), json_object_get(dc, "a02"));
    CHECK(st == 200 && found, "stored curves found by parameters (%ld)", st);
    json_decref(f);
    f = http_json("GET", "/v1/curves?kind=theory&alpha=0.123", NULL, &st);
    CHECK(st == 200 && json_array_size(json_object_get(f, "curves")) == 0, "no curves for other parameters");
    json_decref(f);
    json_decref(doc);
}

static json_t *wait_sweep(long long sid, double timeout)
{
    char path[64];
    snprintf(path, sizeof path, "/v1/sweeps/%lld", sid);
    for (double t0 = rg_test_now(); rg_test_now() - t0 < timeout; rg_test_nap(0.1)) {
        long st;
        json_t *s = http_json("GET", path, NULL, &st);
        if (strcmp(jstr(s, "state"), "running") != 0)
            return s;
        json_decref(s);
    }
    return NULL;
}

static void t_sweeps(void)
{
    long st;
    json_t *s = http_json("POST", "/v1/sweeps", "{\"kind\":\"theory\",\"kappa\":0.4,\"alpha\":[0.7,0.9],"
                          "\"beta\":{\"from\":0,\"to\":1,\"step\":0.05}}", &st);
    long long sid = json_integer_value(json_object_get(s, "id"));
    CHECK(st == 201 && json_integer_value(json_object_get(s, "points_total")) == 42,
          "sweep of 2 x 21 points created (%ld)", st);
    json_decref(s);
    s = wait_sweep(sid, 300);
    CHECK(s && strcmp(jstr(s, "state"), "succeeded") == 0, "the sweep completes (%s)", s ? jstr(s, "state") : "timeout");
    json_t *pts = json_object_get(s, "points");
    CHECK(json_array_size(pts) == 42, "42 points in the table");
    size_t i;
    json_t *p;
    int all = 1;
    json_array_foreach(pts, i, p)
        all &= !strcmp(jstr(p, "state"), "succeeded") &&
               json_is_number(json_object_get(json_object_get(p, "stationary"), "theta")) &&
               json_is_number(json_object_get(json_object_get(p, "stationary"), "a02"));
    CHECK(all, "every point succeeded with stationary values");
    CHECK(json_number_value(json_array_get(pts, 0) ? json_object_get(json_array_get(pts, 0), "beta") : NULL) == 0.0 &&
              json_number_value(json_object_get(json_array_get(pts, 41), "beta")) == 1.0 &&
              json_number_value(json_object_get(json_array_get(pts, 41), "alpha")) == 0.9,
          "the grid runs alpha-major from beta = 0 to 1");
    json_decref(s);
    char path[64];
    snprintf(path, sizeof path, "/v1/sweeps/%lld?format=csv", sid);
    char *csv = http("GET", path, NULL, &st);
    int lines = 0;
    for (char *q = csv; *q; q++)
        lines += *q == '\n';
    /* two comment lines, the header, 2 blocks of 21 rows with two blank lines between them */
    CHECK(st == 200 && lines == 47 && strncmp(csv, "# sweep ", 8) == 0 &&
              strstr(csv, "\nalpha,beta,job,state,theta,a20,a02,a11,a00_1\n0.7,0,") != NULL &&
              strstr(csv, ",succeeded,") != NULL && strstr(csv, "\n\n\n0.9,0,") != NULL &&
              strstr(csv, " kind=theory kappa=0.4 theta0=1 collisions=1000 samples=200 spacing=log\n") != NULL,
          "sweep CSV: comments with the parameters, header, 2 blocks of 21 rows (%d lines: %.200s)", lines, csv);
    free(csv);
    CHECK(db_int("SELECT count(DISTINCT job_id) FROM sweep_points WHERE sweep_id=1") == 42, "42 distinct jobs");

    /* Overlap: alpha = 0.9, beta in [0.5, 1] is 11 points of the first sweep (0.5 = 0 + 10 x
     * 0.05 and 0.5 + 0 x 0.05 must be the same double). */
    long long rows = db_int("SELECT count(*) FROM jobs");
    s = http_json("POST", "/v1/sweeps", "{\"kind\":\"theory\",\"kappa\":0.4,\"alpha\":0.9,"
                  "\"beta\":{\"from\":0.5,\"to\":1,\"step\":0.05}}", &st);
    CHECK(st == 201 && json_integer_value(json_object_get(s, "cached")) == 11,
          "an overlapping sweep reuses its 11 cached points (%ld, cached %lld)", st,
          (long long)json_integer_value(json_object_get(s, "cached")));
    CHECK(strcmp(jstr(s, "state"), "succeeded") == 0, "and is complete at once (%s)", jstr(s, "state"));
    CHECK(db_int("SELECT count(*) FROM jobs") == rows, "no new job rows");
    json_decref(s);
    /* Partial overlap: 2 of 4 points are new. */
    s = http_json("POST", "/v1/sweeps", "{\"kind\":\"theory\",\"kappa\":0.4,\"alpha\":[0.9,0.8],"
                  "\"beta\":[0.5,0.525]}", &st);
    sid = json_integer_value(json_object_get(s, "id"));
    CHECK(st == 201 && json_integer_value(json_object_get(s, "cached")) == 1,
          "partial overlap: 1 of 4 cached (%lld)", (long long)json_integer_value(json_object_get(s, "cached")));
    json_decref(s);
    s = wait_sweep(sid, 120);
    CHECK(s && strcmp(jstr(s, "state"), "succeeded") == 0, "partial sweep completes");
    json_decref(s);
    CHECK(db_int("SELECT count(*) FROM jobs") == rows + 3, "3 new job rows");
    /* Smooth spheres (beta = -1) succeed: the cumulants' stationary point, theta null (it grows
     * without bound). */
    s = http_json("POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":[-1,0]}", &st);
    sid = json_integer_value(json_object_get(s, "id"));
    json_decref(s);
    s = wait_sweep(sid, 120);
    pts = json_object_get(s, "points");
    const json_t *p0 = json_object_get(json_array_get(pts, 0), "stationary");
    CHECK(s && !strcmp(jstr(s, "state"), "succeeded") &&
              !strcmp(jstr(json_array_get(pts, 0), "state"), "succeeded") &&
              json_is_null(json_object_get(p0, "theta")) &&
              json_is_number(json_object_get(p0, "a20")) &&
              json_number_value(json_object_get(p0, "a02")) == 0.0,
          "a beta = -1 point succeeds with theta null and a02 = 0");
    json_decref(s);
    /* A point that fails fails alone. A genuinely failing theory job: theta0 = 1e-300 (valid,
     * in (0, 1e6]) makes the first GS rates overflow at beta = 0 (the evolution fails at N = 0,
     * RG_ENUMERIC), while at beta = -1 no rate depends on theta, so that point succeeds. If the
     * evolution learns to start from such a theta0, this needs another failing job. */
    s = http_json("POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"theta0\":1e-300,"
                  "\"beta\":[-1,0]}", &st);
    sid = json_integer_value(json_object_get(s, "id"));
    json_decref(s);
    s = wait_sweep(sid, 120);
    pts = json_object_get(s, "points");
    CHECK(s && !strcmp(jstr(s, "state"), "finished_with_errors") &&
              json_integer_value(json_object_get(s, "failed")) == 1 &&
              !strcmp(jstr(json_array_get(pts, 1), "state"), "failed") &&
              json_is_null(json_object_get(json_array_get(pts, 1), "stationary")) &&
              !strcmp(jstr(json_array_get(pts, 0), "state"), "succeeded"),
          "a failed point (theta0 = 1e-300 at beta = 0) is reported as such, the other succeeds");
    json_decref(s);
}

#define LONG_DSMC "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":200000,\"collisions\":2000,\"seed\":11}"

static void t_cancel(void)
{
    long st;
    long long id = submit(LONG_DSMC, &st, NULL);
    CHECK(st == 201, "long DSMC job submitted (%ld)", st);
    CHECK(wait_running(id, 0.0, 120), "it runs and reports progress");
    /* The ETA comes from the rate measured once work is under way (a second of it): from
     * progress and elapsed time alone it also counted the set-up and started 100× too long. */
    json_t *j = NULL;
    double eta = NAN, prog = 0.0, t_eta = rg_test_now();
    for (; rg_test_now() - t_eta < 10; rg_test_nap(0.1)) {
        json_decref(j);
        j = job(id);
        eta = json_number_value(json_object_get(j, "eta_seconds"));
        prog = json_number_value(json_object_get(j, "progress"));
        if (json_is_number(json_object_get(j, "eta_seconds")))
            break;
    }
    CHECK(json_is_number(json_object_get(j, "eta_seconds")), "a running job has an ETA");
    /* At a steady rate, ETA / (elapsed since start) ≈ (1 − p)/p: allow a factor 3 for the set-up
     * the rate leaves out and the noise of a loaded machine. */
    double el = rg_test_now() - json_number_value(json_object_get(j, "started_at"));
    double naive = el * (1.0 - prog) / prog;
    printf("ETA %.1f s at progress %.4f after %.1f s (elapsed x (1-p)/p = %.1f s)\n", eta, prog, el,
           naive);
    CHECK(eta > 0 && eta < 3.0 * naive, "the ETA (%.1f s) is not above 3x elapsed x (1-p)/p (%.1f s)",
          eta, naive);
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    double t0 = rg_test_now();
    j = http_json("DELETE", path, NULL, &st);
    CHECK(st == 202, "DELETE of a running job: 202 (%ld)", st);
    json_decref(j);
    char state[16];
    wait_job(id, 30, state);
    double t1 = rg_test_now();
    CHECK(strcmp(state, "cancelled") == 0, "the job ends cancelled (%s)", state);
    j = job(id);
    double fin = json_number_value(json_object_get(j, "finished_at"));
    json_decref(j);
    /* The requirement is a second; measured on the daemon's own clock (finished_at). */
    printf("cancel: finished_at - DELETE = %.3f s, seen by polling after %.3f s\n", fin - t0, t1 - t0);
    CHECK(fin - t0 < 1.0, "cancelled within a second (%.3f s by finished_at, %.3f s seen)", fin - t0, t1 - t0);
    snprintf(path, sizeof path, "/v1/jobs/%lld/result", id);
    j = http_json("GET", path, NULL, &st);
    CHECK(st == 409 && err_field(j), "a cancelled job has no result: 409 (%ld)", st);
    json_decref(j);
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    j = http_json("DELETE", path, NULL, &st);
    CHECK(st == 200, "cancelling again is harmless: 200 (%ld)", st);
    json_decref(j);
    /* Re-submission re-runs it; a queued or running re-run can be cancelled as well. */
    int cached = -1;
    long long id2 = submit(LONG_DSMC, &st, &cached);
    CHECK(st == 201 && cached == 0 && id2 == id, "a cancelled job is re-run on resubmission (%ld)", st);
    j = http_json("DELETE", path, NULL, &st);
    CHECK(st == 200 || st == 202, "cancel the re-run (%ld)", st);
    json_decref(j);
    wait_job(id, 30, state);
    CHECK(strcmp(state, "cancelled") == 0, "re-run cancelled (%s)", state);

    /* Asked for again right after its DELETE, before the worker stopped: the resubmission
     * withdraws the cancel, so the job is not lost (it runs on, or goes back to the queue). */
    submit(LONG_DSMC, &st, NULL);
    CHECK(wait_running(id, 0.0, 120), "the third run is running");
    j = http_json("DELETE", path, NULL, &st);
    CHECK(st == 202, "DELETE of the running job: 202 (%ld)", st);
    json_decref(j);
    long long id3 = submit(LONG_DSMC, &st, &cached);
    CHECK(id3 == id && st == 200 && cached == 1, "resubmitted while cancelling: a cache hit (%ld)",
          st);
    rg_test_nap(1.5);
    j = job(id);
    const char *s3 = jstr(j, "state");
    CHECK(s3 && (strcmp(s3, "running") == 0 || strcmp(s3, "queued") == 0) &&
              !json_is_true(json_object_get(j, "cancel_requested")),
          "the withdrawn cancel does not end the job (%s)", s3 ? s3 : "(null)");
    json_decref(j);
    j = http_json("DELETE", path, NULL, &st);
    json_decref(j);
    wait_job(id, 30, state);
    CHECK(strcmp(state, "cancelled") == 0, "and a later DELETE still cancels it (%s)", state);
}

/* The wall-time budget: two long jobs with "max_seconds": 1 fill both workers and fail with
 * their own error code after about a second, storing nothing; the job queued behind them then
 * runs. Submitting one again with a larger budget re-runs it with that budget. */
static void t_budget(void)
{
    long st;
    const char *body[2] = {
        "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":200000,\"collisions\":2000,"
        "\"seed\":21,\"max_seconds\":1}",
        "{\"kind\":\"dsmc\",\"alpha\":0.8,\"beta\":0,\"particles\":200000,\"collisions\":2000,"
        "\"seed\":22,\"max_seconds\":1}"};
    long long id[2];
    for (int k = 0; k < 2; k++) {
        id[k] = submit(body[k], &st, NULL);
        CHECK(st == 201, "budgeted job %d submitted (%ld)", k, st);
    }
    long long next = submit("{\"kind\":\"theory\",\"alpha\":0.61,\"beta\":0.17}", &st, NULL);
    CHECK(st == 201, "a job queued behind them (%ld)", st);
    for (int k = 0; k < 2; k++) {
        char state[16];
        wait_job(id[k], 60, state);
        json_t *j = job(id[k]);
        json_t *e = json_object_get(j, "error");
        double ran = json_number_value(json_object_get(j, "finished_at")) -
                     json_number_value(json_object_get(j, "started_at"));
        CHECK(strcmp(state, "failed") == 0 && !strcmp(jstr(e, "code"), "time_limit") &&
                  !strcmp(jstr(e, "field"), "max_seconds"),
              "job %lld fails with time_limit naming max_seconds (%s, %s)", id[k], state,
              e ? jstr(e, "code") : "no error");
        /* (the budget counts from the engine's start, a little after started_at; the stop
         * itself takes well under a second, more under ASan on a loaded machine) */
        CHECK(ran >= 1.0 && ran < 4.0, "it was stopped a little after its 1 s (%.3f s)", ran);
        CHECK(json_number_value(json_object_get(j, "max_seconds")) == 1.0,
              "the job shows its budget");
        json_decref(j);
        char path[96], sql[128];
        snprintf(path, sizeof path, "/v1/jobs/%lld/result", id[k]);
        json_t *r = http_json("GET", path, NULL, &st);
        CHECK(st == 409, "no result for a job over its budget (%ld)", st);
        json_decref(r);
        snprintf(sql, sizeof sql, "SELECT (SELECT count(*) FROM results WHERE job_id=%lld) + "
                 "(SELECT count(*) FROM curves WHERE job_id=%lld)", id[k], id[k]);
        CHECK(db_int(sql) == 0, "nothing of it stored (%lld rows)", db_int(sql));
    }
    char state[16];
    wait_job(next, 60, state);
    CHECK(strcmp(state, "succeeded") == 0, "the job behind them ran (%s)", state);
    /* Again with a larger budget: the same row (the budget is not in the cache key), re-run. */
    int cached = -1;
    long long again = submit("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":200000,"
                             "\"collisions\":2000,\"seed\":21,\"max_seconds\":3600}", &st, &cached);
    CHECK(again == id[0] && st == 201 && cached == 0, "resubmitted with a larger budget: re-run (%ld)",
          st);
    json_t *j = job(id[0]);
    CHECK(json_number_value(json_object_get(j, "max_seconds")) == 3600.0 &&
              json_is_null(json_object_get(j, "error")),
          "the re-run has the new budget and no error");
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld", id[0]);
    json_decref(http_json("DELETE", path, NULL, &st));
    wait_job(id[0], 30, state);
    CHECK(strcmp(state, "cancelled") == 0, "and cancelled (%s)", state);
}

static void t_kill9(void)
{
    char *earlier = db_text("SELECT group_concat(r.job_id || ':' || r.document || ':' || (SELECT "
                            "count(*) FROM curves c WHERE c.job_id=r.job_id) || ':' || (SELECT "
                            "count(*) FROM stationary s WHERE s.job_id=r.job_id), '|') FROM "
                            "(SELECT * FROM results ORDER BY job_id) r");
    long long nres = db_int("SELECT count(*) FROM results");
    long st;
    long long id = submit("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.5,\"particles\":50000,"
                          "\"replicas\":2,\"collisions\":200,\"seed\":5,\"samples\":30}", &st, NULL);
    CHECK(st == 201, "DSMC job submitted (%ld)", st);
    CHECK(wait_running(id, 0.01, 120), "it is running");
    rg_test_daemon_stop(&g_d, SIGKILL, 30);
    char sql[128];
    snprintf(sql, sizeof sql, "SELECT state || ':' || attempts FROM jobs WHERE id=%lld", id);
    char *s = db_text(sql);
    CHECK(strcmp(s, "running:1") == 0, "after kill -9 the job is left running, attempt 1 (%s)", s);
    free(s);
    CHECK(daemon_start(), "the daemon restarts on the same database");
    char state[16];
    wait_job(id, 600, state);
    CHECK(strcmp(state, "succeeded") == 0, "the interrupted job succeeds after the restart (%s)", state);
    json_t *j = job(id);
    CHECK(json_integer_value(json_object_get(j, "attempts")) == 2, "on its second attempt");
    json_decref(j);
    char *later = db_text("SELECT group_concat(r.job_id || ':' || r.document || ':' || (SELECT "
                          "count(*) FROM curves c WHERE c.job_id=r.job_id) || ':' || (SELECT "
                          "count(*) FROM stationary s WHERE s.job_id=r.job_id), '|') FROM "
                          "(SELECT * FROM results ORDER BY job_id) r WHERE r.job_id<>"
                          "(SELECT max(job_id) FROM results)");
    CHECK(strcmp(earlier, later) == 0, "every earlier result is intact (%zu vs %zu bytes)",
          strlen(earlier), strlen(later));
    CHECK(db_int("SELECT count(*) FROM results") == nres + 1, "one more result");
    char *ic = db_text("PRAGMA integrity_check");
    CHECK(strcmp(ic, "ok") == 0, "integrity_check ok (%s)", ic);
    free(ic);
    free(earlier);
    free(later);
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld/result", id);
    j = http_json("GET", path, NULL, &st);
    CHECK(st == 200 && strcmp(jstr(j, "kind"), "dsmc") == 0, "its result is served (%ld)", st);
    json_decref(j);
}

/* DSMC results through the API: errors come with every curve and stationary value, histograms
 * with the distributions, and a DSMC sweep table has the _se columns. */
static void t_dsmc_results(void)
{
    long st;
    json_t *s = http_json("POST", "/v1/sweeps", "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":[0,0.5],"
                          "\"particles\":2000,\"replicas\":2,\"collisions\":5,\"samples\":6,\"seed\":3}", &st);
    long long sid = json_integer_value(json_object_get(s, "id"));
    CHECK(st == 201 && json_integer_value(json_object_get(s, "points_total")) == 2, "DSMC sweep (%ld)", st);
    json_decref(s);
    s = wait_sweep(sid, 300);
    CHECK(s && !strcmp(jstr(s, "state"), "succeeded"), "DSMC sweep completes (%s)", s ? jstr(s, "state") : "timeout");
    json_t *p0 = json_array_get(json_object_get(s, "points"), 0);
    CHECK(json_is_number(json_object_get(json_object_get(p0, "stationary_se"), "a02")),
          "DSMC sweep points carry stationary_se");
    long long job = json_integer_value(json_object_get(p0, "job"));
    json_decref(s);
    char path[128];
    snprintf(path, sizeof path, "/v1/sweeps/%lld?format=csv", sid);
    char *csv = http("GET", path, NULL, &st);
    CHECK(st == 200 && strstr(csv, "a00_1,theta_se,a20_se,a02_se,a11_se,a00_1_se\n") != NULL,
          "DSMC sweep CSV has the _se columns (%.80s)", csv);
    free(csv);
    snprintf(path, sizeof path, "/v1/jobs/%lld/curves?quantity=a02,T_t&format=csv", job);
    csv = http("GET", path, NULL, &st);
    CHECK(st == 200 && strncmp(csv, "N,a02,a02_se,T_t,T_t_se\n", 24) == 0, "DSMC curves CSV with errors (%.40s)", csv);
    free(csv);
    snprintf(path, sizeof path, "/v1/jobs/%lld/distributions", job);
    json_t *d = http_json("GET", path, NULL, &st);
    json_t *h = json_object_get(d, "histograms");
    CHECK(st == 200 && json_array_size(json_object_get(h, "phi_c")) > 0 &&
              json_array_size(json_object_get(h, "phi_w")) > 0,
          "DSMC histograms served (%ld)", st);
    json_decref(d);
    char sql[160];
    snprintf(sql, sizeof sql, "SELECT count(*) FROM curves WHERE job_id=%lld AND a02_se IS NOT NULL "
             "AND T_t IS NOT NULL", job);
    CHECK(db_int(sql) == 6, "curve rows hold the errors and T_t (%lld)", db_int(sql));
    snprintf(sql, sizeof sql, "SELECT count(*) FROM distributions WHERE job_id=%lld AND source='histogram'", job);
    CHECK(db_int(sql) > 0, "histogram rows stored");
}

/* An MD job through the daemon like any other kind: stored, its curves (with the homogeneity
 * diagnostics) served, its "md" object in the result, a cache hit on resubmission. */
static void t_md_results(void)
{
    long st;
    const char *body = "{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0.5,\"particles\":1000,"
                       "\"replicas\":2,\"collisions\":3,\"samples\":5,\"seed\":4}";
    long long id = submit(body, &st, NULL);
    CHECK(st == 201, "MD job submitted (%ld)", st);
    char state[16];
    wait_job(id, 300, state);
    CHECK(strcmp(state, "succeeded") == 0, "MD job succeeds (%s)", state);
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%lld/result", id);
    json_t *doc = http_json("GET", path, NULL, &st);
    const json_t *md = json_object_get(doc, "md");
    CHECK(st == 200 && !strcmp(jstr(doc, "engine_version"), "md-1") &&
              json_is_number(json_object_get(md, "chi_cs")) &&
              json_is_object(json_object_get(md, "homogeneity")),
          "the MD document has its md object (%ld)", st);
    /* The daemon runs 2 workers: each job gets cores / 2 engine threads as roughgasd computes
     * them (at least 1), and MD starts no more than its 2 replicas (MD jobs once took one
     * thread per core in every worker). */
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    long share = cores > 2 ? cores / 2 : 1, want = share < 2 ? share : 2;
    json_int_t used = json_integer_value(json_object_get(doc, "threads_used"));
    CHECK(used == want, "an MD job in a 2-worker daemon on %ld cores uses %ld thread(s) (%lld)",
          cores, want, (long long)used);
    json_decref(doc);
    snprintf(path, sizeof path, "/v1/jobs/%lld/curves?quantity=theta,flow_energy_excess&format=csv",
             id);
    char *csv = http("GET", path, NULL, &st);
    CHECK(st == 200 && strncmp(csv, "N,theta,theta_se,flow_energy_excess,flow_energy_excess_se\n",
                               57) == 0,
          "MD curves with the homogeneity diagnostic (%.60s)", csv);
    free(csv);
    int cached = 0;
    long long again = submit(body, &st, &cached);
    CHECK(again == id && st == 200 && cached, "the same MD job again: a cache hit (%ld)", st);
    char sql[96];
    snprintf(sql, sizeof sql, "SELECT count(*) FROM curves WHERE job_id=%lld AND theta IS NOT NULL",
             id);
    CHECK(db_int(sql) == 5, "its curve rows are stored (%lld)", db_int(sql));
}

static void t_sigterm(void)
{
    long st;
    long long id = submit("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":200000,"
                          "\"collisions\":2000,\"seed\":12}", &st, NULL);
    CHECK(wait_running(id, 0.0, 120), "long job running before SIGTERM");
    int rc = daemon_stop(SIGTERM);
    CHECK(rc == 0, "SIGTERM: exit status 0 (%d)", rc);
    char sql[128];
    snprintf(sql, sizeof sql, "SELECT state || ':' || attempts FROM jobs WHERE id=%lld", id);
    char *s = db_text(sql);
    CHECK(strcmp(s, "queued:0") == 0, "the running job went back to the queue (%s)", s);
    free(s);
    CHECK(daemon_start(), "restart after SIGTERM");
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    json_t *j = http_json("DELETE", path, NULL, &st);
    json_decref(j);
    char state[16];
    wait_job(id, 30, state);
    CHECK(strcmp(state, "cancelled") == 0, "and can be cancelled after the restart (%s)", state);
}

static void db_exec(const char *sql)
{
    sqlite3 *db;
    char *e = NULL;
    if (sqlite3_open(g_d.db, &db) != SQLITE_OK || sqlite3_exec(db, sql, NULL, NULL, &e) != SQLITE_OK)
        fprintf(stderr, "db_exec: %s\n", e ? e : sqlite3_errmsg(db));
    sqlite3_free(e);
    sqlite3_close(db);
}

/* Start-up recovery of jobs a dead daemon left running: requeued with their attempt count,
 * failed past the limit of 3 attempts, cancelled when a cancel was pending. The rows are
 * written as a crash would leave them, with the daemon stopped. */
static void t_recovery(int theory_ok)
{
    CHECK(daemon_stop(SIGTERM) == 0, "daemon stopped for the recovery test");
    static const char *const row =
        "INSERT INTO jobs (kind, params, engine_version, cache_key, alpha, beta, kappa, state, "
        "attempts, cancel_requested, created_at, started_at) VALUES ('theory', '%s', 'theory-1', "
        "'%s theory-1', %s, %s, 0.4, 'running', %d, %d, 1, 2);";
    const char *canon[3] = {
        "{\"alpha\":0.5,\"beta\":0.25,\"collisions\":1000,\"kappa\":0.4,\"kind\":\"theory\",\"samples\":200,\"spacing\":\"log\",\"theta0\":1}",
        "{\"alpha\":0.5,\"beta\":0.35,\"collisions\":1000,\"kappa\":0.4,\"kind\":\"theory\",\"samples\":200,\"spacing\":\"log\",\"theta0\":1}",
        "{\"alpha\":0.5,\"beta\":0.45,\"collisions\":1000,\"kappa\":0.4,\"kind\":\"theory\",\"samples\":200,\"spacing\":\"log\",\"theta0\":1}"};
    const char *betas[3] = {"0.25", "0.35", "0.45"};
    int attempts[3] = {3, 1, 1}, cancel[3] = {0, 1, 0};
    char sql[4096];
    size_t n = 0;
    n += (size_t)snprintf(sql + n, sizeof sql - n, "BEGIN;");
    for (int i = 0; i < 3; i++)
        n += (size_t)snprintf(sql + n, sizeof sql - n, row, canon[i], canon[i], "0.5", betas[i],
                              attempts[i], cancel[i]);
    snprintf(sql + n, sizeof sql - n, "COMMIT;");
    db_exec(sql);
    long long first = db_int("SELECT id FROM jobs WHERE abs(alpha-0.5)<1e-12 AND abs(beta-0.25)<1e-12");
    CHECK(first > 0 && db_int("SELECT count(*) FROM jobs WHERE state='running'") == 3,
          "three jobs left running by a crash");
    CHECK(daemon_start(), "restart");
    char state[16];
    wait_job(first + 2, 120, state);
    json_t *a = job(first), *b = job(first + 1), *c = job(first + 2);
    CHECK(!strcmp(jstr(a, "state"), "failed") &&
              !strcmp(jstr(json_object_get(a, "error"), "code"), "internal_error"),
          "a job that used its 3 attempts is failed (%s)", jstr(a, "state"));
    CHECK(!strcmp(jstr(b, "state"), "cancelled"), "a job with a pending cancel is cancelled (%s)",
          jstr(b, "state"));
    CHECK(!strcmp(state, theory_ok ? "succeeded" : "failed") &&
              json_integer_value(json_object_get(c, "attempts")) == 2,
          "an interrupted job is requeued and run again, attempt 2 (%s, %lld)", state,
          (long long)json_integer_value(json_object_get(c, "attempts")));
    json_decref(a);
    json_decref(b);
    json_decref(c);
}

static void t_pages(void)
{
    /* Walk the whole job list two at a time with the cursor: every job once, in id order. */
    long long total = db_int("SELECT count(*) FROM jobs"), seen = 0, last = 0;
    long long after = 0;
    int ordered = 1;
    for (int guard = 0; guard < 1000; guard++) {
        char path[96];
        long st;
        snprintf(path, sizeof path, "/v1/jobs?limit=2&after=%lld", after);
        json_t *l = http_json("GET", path, NULL, &st);
        size_t i;
        json_t *j;
        json_array_foreach(json_object_get(l, "jobs"), i, j) {
            long long id = json_integer_value(json_object_get(j, "id"));
            ordered &= id > last;
            last = id;
            seen++;
        }
        json_t *next = json_object_get(l, "next");
        int more = json_is_integer(next);
        after = more ? json_integer_value(next) : 0;
        json_decref(l);
        if (!more)
            break;
    }
    CHECK(seen == total && ordered, "pagination visits all %lld jobs once in order (%lld)", total, seen);
}

static void t_second_daemon(void)
{
    /* A second daemon on a database in use is refused (its recovery would steal running jobs). */
    pid_t pid = rg_test_daemon_spawn(&g_d, g_d.db);
    int rc = rg_test_exit_status(pid, 60);
    CHECK(rc == 1, "a second daemon on the same database is refused (exit %d)", rc);
    char log[300], cmd[400];
    snprintf(log, sizeof log, "%s/daemon.log", g_d.dir);
    snprintf(cmd, sizeof cmd, "grep -q 'another roughgasd is using this database' '%s'", log);
    CHECK(system(cmd) == 0, "refused for the lock, before touching the database or the port");
    long st;
    free(http("GET", "/healthz", NULL, &st));
    CHECK(st == 200, "the first one still answers (%ld)", st);
}

static void t_newer_schema(void)
{
    char path[600];
    snprintf(path, sizeof path, "%s/newer.db", g_d.dir);
    sqlite3 *db;
    sqlite3_open(path, &db);
    sqlite3_exec(db, "CREATE TABLE future (x); PRAGMA user_version = 99;", NULL, NULL, NULL);
    sqlite3_close(db);
    pid_t pid = rg_test_daemon_spawn(&g_d, path);
    int rc = rg_test_exit_status(pid, 60);
    CHECK(rc == 1, "a database newer than the daemon is refused (exit %d)", rc);
}

static void t_metrics(void)
{
    long st;
    char *m = http("GET", "/metrics", NULL, &st);
    CHECK(st == 200 && strstr(m, "roughgas_queue_depth ") && strstr(m, "roughgas_jobs{state=\"succeeded\"}") &&
              strstr(m, "roughgas_jobs_finished_total ") && strstr(m, "roughgas_dsmc_collisions_total "),
          "metrics in Prometheus text (%ld)", st);
    free(m);
    json_t *h = http_json("GET", "/healthz", NULL, &st);
    CHECK(st == 200 && strcmp(jstr(h, "status"), "ok") == 0, "healthz ok");
    json_decref(h);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_api BUILD_DIR\n");
        return 2;
    }
    snprintf(g_build, sizeof g_build, "%s", argv[1]);
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_api.XXXXXX")) {
        perror("mkdtemp");
        return 1;
    }
    if (!rg_test_daemon_pick_port(&g_d)) {
        perror("free port");
        exit(1);
    }
    curl_global_init(CURL_GLOBAL_DEFAULT);
    g_curl = curl_easy_init();

    if (!CHECK(daemon_start(), "the daemon starts (log in %s/daemon.log)", g_d.dir))
        return rg_test_done();
    json_t *probe = run_local(THEORY_JOB);
    int theory_ok = probe != NULL;
    json_decref(probe);
    probe = run_local("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1000,"
                      "\"replicas\":1,\"collisions\":1,\"samples\":5}");
    int dsmc_ok = probe != NULL;
    json_decref(probe);
    /* Both engines exist: a probe that fails is a bug, and the groups that need that engine
     * cannot run (they are left out, so that one failure is reported once, not as a cascade). */
    CHECK(theory_ok, "roughgas run --local runs a theory job (the probe failed: result/cache/"
          "sweep/curve checks not run)");
    CHECK(dsmc_ok, "roughgas run --local runs a DSMC job (the probe failed: cancel/budget/"
          "kill -9/DSMC results/SIGTERM checks not run)");

    long long id = t_submit_cache(theory_ok);
    t_bad_inputs();
    if (theory_ok) {
        t_curves(id);
        t_sweeps();
    }
    if (dsmc_ok) {
        t_cancel();
        t_budget();
        t_kill9();
        t_dsmc_results();
        t_md_results();
        t_sigterm();
    }
    t_pages();
    t_metrics();
    t_recovery(theory_ok);
    t_second_daemon();
    t_newer_schema();
    int rc = daemon_stop(SIGINT);
    CHECK(rc == 0, "SIGINT at the end: exit status 0 (%d)", rc);

    curl_easy_cleanup(g_curl);
    curl_global_cleanup();
    if (rg_test_failed == 0) {
        rg_test_daemon_rmdir(&g_d);
    } else {
        fprintf(stderr, "daemon log and database kept in %s\n", g_d.dir);
    }
    return rg_test_done();
}
