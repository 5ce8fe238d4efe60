/* test_http_strict.c — the daemon's strict reading of requests and its CSV of curves:
 * conflicting Content-Length headers, chunked with Content-Length, a NUL or bytes after a JSON
 * body are 400 with a code and field and store nothing; a bad quantity list is 400 naming
 * quantity on every route that takes one, never 5xx; /v1/curves?format=csv parsed back equals
 * its JSON, and a page's end says its "next" in both; listings past --heavy-requests wait their
 * turn and are all answered. */
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testlib.h"
#include "testlib_http.h"

static rg_test_daemon g_d;
static CURL *g_curl;
static int g_port;

static json_t *get_json(const char *path, long *st)
{
    return rg_test_http_json(g_curl, g_d.base, "GET", path, NULL, st);
}

/* The number of jobs in the store, as /v1/jobs counts them. */
static long jobs_stored(void)
{
    long st;
    json_t *j = get_json("/v1/jobs?limit=1000", &st);
    long n = st == 200 ? (long)json_array_size(json_object_get(j, "jobs")) : -1;
    json_decref(j);
    return n;
}

static const char *err_code(const char *answer, char *buf, size_t size)
{
    const char *body = answer ? strstr(answer, "\r\n\r\n") : NULL;
    json_t *j = body ? json_loads(body + 4, 0, NULL) : NULL;
    json_t *e = json_object_get(j, "error");
    snprintf(buf, size, "%s/%s", json_string_value(json_object_get(e, "code")) ?: "?",
             json_string_value(json_object_get(e, "field")) ?: "?");
    json_decref(j);
    return buf;
}

/* A POST with the given extra head lines and body, over a raw socket. */
static int raw_post(const char *head, const char *body, size_t blen, char **out)
{
    char req[2048];
    int n = snprintf(req, sizeof req,
                     "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json"
                     "\r\nConnection: close\r\n%s\r\n", head);
    memcpy(req + n, body, blen);
    return rg_test_raw_http(g_port, req, (size_t)n + blen, 20, out);
}

static void t_framing(void)
{
    static const char body[] = "{\"kind\":\"theory\",\"alpha\":0.31,\"beta\":0}";
    size_t blen = sizeof body - 1;
    long before = jobs_stored();
    char head[256], why[128], *out;
    struct {
        const char *what, *head_fmt, *want;
    } cases[] = {
        {"two Content-Length headers that differ", "Content-Length: %zu\r\nContent-Length: 5\r\n",
         "bad_request/Content-Length"},
        /* libmicrohttpd refuses this one itself (400, its own page) */
        {"a Content-Length list", "Content-Length: %zu, 5\r\n", NULL},
        {"chunked with Content-Length",
         "Transfer-Encoding: chunked\r\nContent-Length: %zu\r\n", "bad_request/Transfer-Encoding"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(head, sizeof head, cases[i].head_fmt, blen);
        int st = raw_post(head, body, blen, &out);
        err_code(out, why, sizeof why);
        CHECK(st == 400 && (cases[i].want == NULL || strcmp(why, cases[i].want) == 0),
              "%s: 400 %s (%d %s)", cases[i].what, cases[i].want ? cases[i].want : "", st, why);
        free(out);
    }
    /* A NUL right after a number, and text after the value. */
    static const char nul[] = "{\"kind\":\"theory\",\"alpha\":0.9\0,\"beta\":0}";
    snprintf(head, sizeof head, "Content-Length: %zu\r\n", sizeof nul - 1);
    int st = raw_post(head, nul, sizeof nul - 1, &out);
    err_code(out, why, sizeof why);
    CHECK(st == 400 && strcmp(why, "malformed_json/body") == 0 && strstr(out, "NUL"),
          "a NUL in the body: 400 malformed_json naming the NUL (%d %s)", st, why);
    free(out);
    static const char after[] = "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0} {}";
    snprintf(head, sizeof head, "Content-Length: %zu\r\n", sizeof after - 1);
    st = raw_post(head, after, sizeof after - 1, &out);
    err_code(out, why, sizeof why);
    CHECK(st == 400 && strcmp(why, "malformed_json/body") == 0,
          "a second value after the body's: 400 (%d %s)", st, why);
    free(out);
    /* The same body well framed is taken: the refusals above were for the framing. */
    snprintf(head, sizeof head, "Content-Length: %zu\r\n", blen);
    st = raw_post(head, body, blen, &out);
    CHECK(st == 201, "the same body with one Content-Length: 201 (%d)", st);
    free(out);
    CHECK(jobs_stored() == before + 1, "only the well-framed request stored a job (%ld, then %ld)",
          before, jobs_stored());
}

static void t_quantity(long long id)
{
    static const char *const bad[] = {"theta,,a02", "theta,", ",theta", "the%20ta", "a;b"};
    for (size_t r = 0; r < 2; r++)
        for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            char path[256];
            if (r == 0)
                snprintf(path, sizeof path, "/v1/jobs/%lld/curves?quantity=%s", id, bad[i]);
            else
                snprintf(path, sizeof path, "/v1/curves?quantity=%s", bad[i]);
            long st;
            json_t *j = get_json(path, &st);
            const char *f = json_string_value(
                json_object_get(json_object_get(j, "error"), "field"));
            CHECK(st == 400 && f && strcmp(f, "quantity") == 0, "%s: 400 naming quantity (%ld %s)",
                  path, st, f ? f : "-");
            json_decref(j);
        }
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%lld/curves?quantity=theta,nosuchcurve", id);
    long st;
    json_t *j = get_json(path, &st);
    const char *f = json_string_value(json_object_get(json_object_get(j, "error"), "field"));
    CHECK(st == 400 && f && strcmp(f, "quantity") == 0, "an unknown name: 400 quantity (%ld)", st);
    json_decref(j);
}

/* The number of a CSV field ("nan" as NaN). */
static double csv_num(const char *s)
{
    return strncmp(s, "nan", 3) == 0 ? NAN : strtod(s, NULL);
}

static int same(double a, double b)
{
    return (isnan(a) && isnan(b)) || a == b;
}

/* Compares one CSV block (its comment, header and rows) with the JSON item of its job. */
static int block_matches(char *block, const json_t *item)
{
    char *save, *line = strtok_r(block, "\n", &save);
    long long job;
    int off = 0;
    if (line == NULL || sscanf(line, "# job %lld %n", &job, &off) != 1 || off == 0 ||
        job != (long long)json_integer_value(json_object_get(item, "job")))
        return 0;
    json_t *params = json_loads(line + off, 0, NULL);
    int ok = params && json_equal(params, json_object_get(item, "params"));
    json_decref(params);
    char *header = strtok_r(NULL, "\n", &save);
    const json_t *curves = json_object_get(item, "curves");
    const json_t *cols[32];
    int nc = 0;
    char *hs, *name = header ? strtok_r(header, ",", &hs) : NULL;
    for (; ok && name && nc < 32; name = strtok_r(NULL, ",", &hs))
        ok = (cols[nc++] = json_object_get(curves, name)) != NULL;
    ok = ok && nc == (int)json_object_size(curves);
    size_t rows = 0;
    for (char *row; ok && (row = strtok_r(NULL, "\n", &save)) != NULL; rows++) {
        char *rs, *cell = strtok_r(row, ",", &rs);
        for (int c = 0; ok && c < nc; c++, cell = strtok_r(NULL, ",", &rs)) {
            const json_t *v = json_array_get(cols[c], rows);
            ok = cell && same(csv_num(cell), json_is_number(v) ? json_number_value(v) : NAN);
        }
    }
    return ok && nc > 0 && rows == json_array_size(cols[0]);
}

static void t_csv(void)
{
    static const char *const q[] = {"/v1/curves?kind=theory&quantity=theta,a02&limit=2",
                                    "/v1/curves?kind=theory"};
    for (int k = 0; k < 2; k++) {
        long st, cst;
        json_t *j = get_json(q[k], &st);
        char path[256], *csv;
        snprintf(path, sizeof path, "%s&format=csv", q[k]);
        cst = rg_test_http(g_curl, g_d.base, "GET", path, NULL, &csv);
        const json_t *items = json_object_get(j, "curves");
        CHECK(st == 200 && cst == 200 && json_array_size(items) >= 2, "%s: JSON and CSV (%ld %ld)",
              q[k], st, cst);
        /* Blocks are separated by two blank lines; a page with more ends "# next ID". */
        size_t nb = 0;
        int ok = 1;
        long long next = -1;
        for (char *b = csv; ok && b && *b; nb++) {
            char *e = strstr(b, "\n\n\n");
            if (e)
                *e = '\0';
            char *tail = strstr(b, "\n# next ");
            if (tail) {
                next = atoll(tail + 8);
                tail[1] = '\0';
            }
            ok = block_matches(b, json_array_get(items, nb));
            b = e ? e + 3 : NULL;
        }
        const json_t *jn = json_object_get(j, "next");
        CHECK(ok && nb == json_array_size(items), "%s: the CSV parsed back equals the JSON (%zu "
              "blocks, %zu jobs)", q[k], nb, json_array_size(items));
        CHECK(json_is_null(jn) ? next == -1 : next == (long long)json_integer_value(jn),
              "%s: the CSV's next (%lld) is the JSON's", q[k], next);
        free(csv);
        json_decref(j);
    }
}

/* Heavy reads past --heavy-requests (1 here) wait their turn: 16 at once are all answered. */
static void *heavy_reader(void *arg)
{
    long *st = arg;
    CURL *h = curl_easy_init();
    char *out = NULL;
    *st = rg_test_http(h, g_d.base, "GET", "/v1/jobs?limit=1000", NULL, &out);
    free(out);
    curl_easy_cleanup(h);
    return NULL;
}

static void t_heavy_queue(void)
{
    enum { N = 16 };
    pthread_t th[N];
    long st[N];
    int ok = 0, started = 0;
    for (int i = 0; i < N; i++)
        started += pthread_create(&th[i], NULL, heavy_reader, &st[i]) == 0;
    for (int i = 0; i < started; i++) {
        pthread_join(th[i], NULL);
        ok += st[i] == 200;
    }
    long hs;
    json_t *j = get_json("/healthz", &hs);
    json_decref(j);
    CHECK(started == N && ok == N && hs == 200, "%d listings at once past --heavy-requests 1: "
          "all answered 200 (%d), /healthz too (%ld)", N, ok, hs);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_http_strict BUILD_DIR\n");
        return 2;
    }
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_strict.XXXXXX") ||
        !rg_test_daemon_pick_port(&g_d))
        return rg_test_skip("no temporary directory or free port");
    g_port = atoi(strrchr(g_d.listen, ':') + 1);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    g_curl = curl_easy_init();
    g_d.extra[0] = "--heavy-requests";
    g_d.extra[1] = "1";
    if (!CHECK(rg_test_daemon_start(&g_d, g_curl, 60), "the daemon starts (log in %s)", g_d.dir))
        return rg_test_done();
    long long ids[3];
    static const double alphas[] = {0.5, 0.6, 0.7};
    for (int i = 0; i < 3; i++) {
        char body[128];
        snprintf(body, sizeof body, "{\"kind\":\"theory\",\"alpha\":%g,\"beta\":0,\"samples\":20}",
                 alphas[i]);
        long st;
        json_t *j = rg_test_http_json(g_curl, g_d.base, "POST", "/v1/jobs", body, &st);
        ids[i] = (long long)json_integer_value(json_object_get(j, "id"));
        json_decref(j);
    }
    int done = 0;
    for (double t0 = rg_test_now(); !done && rg_test_now() - t0 < 120; rg_test_nap(0.1)) {
        done = 1;
        for (int i = 0; i < 3; i++) {
            char path[64];
            long st;
            snprintf(path, sizeof path, "/v1/jobs/%lld", ids[i]);
            json_t *j = get_json(path, &st);
            done &= strcmp(json_string_value(json_object_get(j, "state")) ?: "", "succeeded") == 0;
            json_decref(j);
        }
    }
    CHECK(done, "three theory jobs succeed");
    t_framing();
    t_quantity(ids[0]);
    t_heavy_queue();
    /* t_framing's accepted POSTs queue theory jobs of their own: the CSV and JSON listings are
     * compared only once none is left to finish between the two requests. */
    int idle = 0;
    for (double t0 = rg_test_now(); done && !idle && rg_test_now() - t0 < 120; rg_test_nap(0.1)) {
        idle = 1;
        static const char *const busy[] = {"/v1/jobs?status=queued", "/v1/jobs?status=running"};
        for (int i = 0; i < 2; i++) {
            long st;
            json_t *j = get_json(busy[i], &st);
            idle &= st == 200 && json_array_size(json_object_get(j, "jobs")) == 0;
            json_decref(j);
        }
    }
    CHECK(idle, "no job left queued or running before the listings are compared");
    if (done && idle)
        t_csv();
    return rg_test_daemon_finish(&g_d, g_curl);
}
