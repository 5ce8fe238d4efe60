/* test_api_concurrency.c — 64 clients at once against a live roughgasd.
 *
 * The test starts the daemon (argv[1]/roughgasd) on a free loopback port with a fresh database,
 * then 64 threads, each with its own libcurl handle, submit the same 8 small jobs (6 theory,
 * 2 DSMC) in rotated orders (so that nearly every submission is a cache hit racing the first
 * one) and poll their states until each job ends. It asserts: one key → one id for every client; exactly one
 * 201 (new) per key and 200 + "cached":true for all the others; states only move forward and
 * progress never goes back; every job ends succeeded; every client reads the same result text;
 * and no job ran twice (attempts = 1, the job list and /metrics count 8 jobs). */
#include <curl/curl.h>
#include <errno.h>
#include <jansson.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "testlib.h"
#include "testlib_http.h"

enum { CLIENTS = 64, KEYS = 8 };

static rg_test_daemon g_d; /* read only once the clients run */
static pthread_barrier_t start_line;

/* One request on handle h; returns the HTTP status (0 when no answer) and the body (malloc'd,
 * "" when none) in *body. */
static long http(CURL *h, const char *method, const char *path, const char *json, char **body)
{
    return rg_test_http(h, g_d.base, method, path, json, body);
}

static json_t *http_json(CURL *h, const char *method, const char *path, const char *json,
                         long *code)
{
    return rg_test_http_json(h, g_d.base, method, path, json, code);
}

static int state_rank(const char *s)
{
    if (s == NULL)
        return -1;
    if (strcmp(s, "queued") == 0)
        return 0;
    if (strcmp(s, "running") == 0)
        return 1;
    if (strcmp(s, "succeeded") == 0 || strcmp(s, "failed") == 0 || strcmp(s, "cancelled") == 0)
        return 2;
    return -1;
}

static void job_body(int k, char *buf, size_t size)
{
    /* Small jobs, distinct per k: theory ones (milliseconds) and two small DSMC ones (a few
     * tenths of a second), so that clients also see jobs running with progress. */
    if (k < KEYS - 2)
        snprintf(buf, size, "{\"kind\":\"theory\",\"alpha\":%.2f,\"beta\":%.2f,"
                            "\"kappa\":0.4,\"collisions\":20,\"samples\":16}",
                 0.55 + 0.05 * k, -0.7 + 0.2 * k);
    else
        snprintf(buf, size, "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":%.1f,\"particles\":5000,"
                            "\"replicas\":1,\"collisions\":40,\"samples\":11,\"seed\":%d}",
                 k == KEYS - 1 ? 0.5 : 0.0, 100 + k);
}

/* What one client saw. */
typedef struct {
    int index;
    long code[KEYS];        /* submit status per key */
    int cached[KEYS];       /* "cached" of the submit answer (-1 absent) */
    long long id[KEYS];     /* id per key */
    char final[KEYS][16];   /* final state seen */
    int regress;            /* a state or progress went backwards */
    int bad_answers;        /* an answer that was not JSON or lacked a field */
    int polls;
    int seen_running;       /* polls that found a job running */
    char *result0;          /* the result text of key 0 */
} client_log;

static void *client(void *arg)
{
    client_log *lg = arg;
    CURL *h = curl_easy_init();
    if (h == NULL) {
        lg->bad_answers++;
        return NULL;
    }
    pthread_barrier_wait(&start_line);
    for (int j = 0; j < KEYS; j++) {
        int k = (lg->index + j) % KEYS;
        char body[256];
        job_body(k, body, sizeof body);
        json_t *r = http_json(h, "POST", "/v1/jobs", body, &lg->code[k]);
        json_t *id = json_object_get(r, "id"), *c = json_object_get(r, "cached");
        lg->id[k] = json_is_integer(id) ? (long long)json_integer_value(id) : -1;
        lg->cached[k] = json_is_boolean(c) ? json_is_true(c) : -1;
        if (lg->id[k] < 0)
            lg->bad_answers++;
        json_decref(r);
    }
    /* Poll every job until it ends; states and progress may only move forward. */
    int rank[KEYS];
    double progress[KEYS];
    for (int k = 0; k < KEYS; k++)
        rank[k] = -1, progress[k] = 0.0;
    double t0 = rg_test_now();
    for (int open = KEYS; open > 0 && rg_test_now() - t0 < 120;) {
        open = 0;
        for (int k = 0; k < KEYS; k++) {
            if (rank[k] == 2 || lg->id[k] < 0)
                continue;
            char path[64];
            snprintf(path, sizeof path, "/v1/jobs/%lld", lg->id[k]);
            long code;
            json_t *r = http_json(h, "GET", path, NULL, &code);
            lg->polls++;
            const char *s = json_string_value(json_object_get(r, "state"));
            int rk = state_rank(s);
            json_t *pj = json_object_get(r, "progress");
            double p = json_is_number(pj) ? json_number_value(pj) : -1.0;
            if (code != 200 || rk < 0) {
                lg->bad_answers++;
            } else {
                if (rk < rank[k] || (rk == rank[k] && p >= 0 && p < progress[k]))
                    lg->regress++;
                rank[k] = rk;
                lg->seen_running += rk == 1;
                if (p >= 0)
                    progress[k] = p;
                if (rk == 2)
                    snprintf(lg->final[k], sizeof lg->final[k], "%s", s);
            }
            json_decref(r);
            open += rank[k] != 2;
        }
        if (open)
            rg_test_nap(0.02);
    }
    if (lg->id[0] >= 0) {
        char path[64];
        snprintf(path, sizeof path, "/v1/jobs/%lld/result", lg->id[0]);
        /* An empty answer counts as none. */
        if (http(h, "GET", path, NULL, &lg->result0) != 200 || lg->result0[0] == '\0') {
            free(lg->result0);
            lg->result0 = NULL;
        }
    }
    curl_easy_cleanup(h);
    return NULL;
}

/* Starts roughgasd and waits for /healthz, on another port when it dies at once (the port was
 * taken meanwhile). Returns 1 when it answers. */
static int start_daemon(void)
{
    CURL *h = curl_easy_init();
    int up = 0;
    for (int attempt = 0; attempt < 3 && h && !up; attempt++) {
        if (!rg_test_daemon_pick_port(&g_d))
            break;
        up = rg_test_daemon_start(&g_d, h, 10);
    }
    curl_easy_cleanup(h);
    return up;
}

static void print_log_tail(const char *dir)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "tail -n 30 '%s/daemon.log' >&2", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "(no daemon log)\n");
}

int main(int argc, char **argv)
{
    if (!CHECK(argc > 1, "usage: test_api_concurrency BUILD_DIR"))
        return rg_test_done();
    rg_test_daemon_init(&g_d, argv[1]);
    if (!CHECK(access(g_d.bin, X_OK) == 0, "the daemon %s is not built (merge the server branch)",
               g_d.bin))
        return rg_test_done();
    if (!CHECK(rg_test_daemon_mkdir(&g_d, "/tmp/rg_concurrency_XXXXXX"), "mkdtemp: %s",
               strerror(errno)))
        return rg_test_done();
    curl_global_init(CURL_GLOBAL_DEFAULT);
    json_object_seed(0);

    if (!CHECK(start_daemon(), "roughgasd started and answered /healthz")) {
        print_log_tail(g_d.dir);
        curl_global_cleanup();
        return rg_test_done();
    }

    static client_log logs[CLIENTS];
    pthread_t th[CLIENTS];
    pthread_barrier_init(&start_line, NULL, CLIENTS);
    int started = 0;
    for (int i = 0; i < CLIENTS; i++) {
        logs[i].index = i;
        if (pthread_create(&th[i], NULL, client, &logs[i]) != 0)
            break;
        started++;
    }
    CHECK(started == CLIENTS, "started %d of %d client threads", started, CLIENTS);
    if (started < CLIENTS) {
        /* The barrier would never open; give up rather than hang. */
        rg_test_daemon_stop(&g_d, SIGKILL, 60);
        return rg_test_done();
    }
    for (int i = 0; i < CLIENTS; i++)
        pthread_join(th[i], NULL);
    pthread_barrier_destroy(&start_line);

    int polls = 0, running_seen = 0;
    for (int i = 0; i < CLIENTS; i++) {
        running_seen += logs[i].seen_running;
        CHECK(logs[i].bad_answers == 0, "client %d: %d malformed answers", i, logs[i].bad_answers);
        CHECK(logs[i].regress == 0, "client %d: a state or progress went backwards %d times", i,
              logs[i].regress);
        polls += logs[i].polls;
    }
    for (int k = 0; k < KEYS; k++) {
        int created = 0, hits = 0, same = 0, ok = 0;
        for (int i = 0; i < CLIENTS; i++) {
            created += logs[i].code[k] == 201;
            hits += logs[i].code[k] == 200 && logs[i].cached[k] == 1;
            same += logs[i].id[k] == logs[0].id[k];
            ok += strcmp(logs[i].final[k], "succeeded") == 0;
        }
        CHECK(same == CLIENTS, "key %d: %d of %d clients got id %lld", k, same, CLIENTS,
              logs[0].id[k]);
        CHECK(created == 1, "key %d: %d answers 201 (new), want exactly 1", k, created);
        CHECK(hits == CLIENTS - 1, "key %d: %d cache hits (200, cached:true), want %d", k, hits,
              CLIENTS - 1);
        CHECK(ok == CLIENTS, "key %d: %d of %d clients saw the job end succeeded", k, ok,
              CLIENTS);
    }
    int same_result = 0;
    for (int i = 0; i < CLIENTS; i++)
        same_result += logs[0].result0 && logs[i].result0 &&
                       strcmp(logs[0].result0, logs[i].result0) == 0;
    CHECK(same_result == CLIENTS, "%d of %d clients read the same result text", same_result,
          CLIENTS);

    /* No job ran twice: each was claimed once, and the store holds exactly KEYS jobs. */
    CURL *h = curl_easy_init();
    for (int k = 0; k < KEYS && h; k++) {
        char path[64];
        snprintf(path, sizeof path, "/v1/jobs/%lld", logs[0].id[k]);
        long code;
        json_t *j = http_json(h, "GET", path, NULL, &code);
        json_t *att = json_object_get(j, "attempts");
        CHECK(json_is_integer(att) && json_integer_value(att) == 1,
              "job %lld: attempts = %lld, want 1", logs[0].id[k],
              json_is_integer(att) ? (long long)json_integer_value(att) : -1LL);
        json_decref(j);
    }
    long code;
    json_t *list = http_json(h, "GET", "/v1/jobs?limit=1000", NULL, &code);
    CHECK(code == 200 && json_array_size(json_object_get(list, "jobs")) == KEYS,
          "the job list holds %zu jobs, want %d", json_array_size(json_object_get(list, "jobs")),
          KEYS);
    json_decref(list);
    char *metrics = NULL;
    code = http(h, "GET", "/metrics", NULL, &metrics);
    char want[128];
    snprintf(want, sizeof want, "state=\"succeeded\"} %d", KEYS);
    CHECK(code == 200 && metrics && strstr(metrics, want),
          "/metrics reports %d succeeded jobs (looked for `%s`)", KEYS, want);
    snprintf(want, sizeof want, "\nroughgas_jobs_finished_total %d\n", KEYS);
    CHECK(code == 200 && metrics && strstr(metrics, want),
          "/metrics counts %d jobs finished in all: none ran twice", KEYS);
    free(metrics);
    curl_easy_cleanup(h);
    printf("%d clients, %d keys, %d status polls (%d saw a job running)\n", CLIENTS, KEYS, polls,
           running_seen);

    /* A graceful stop. */
    int rc = rg_test_daemon_stop(&g_d, SIGTERM, 60);
    CHECK(rc == 0, "roughgasd exits 0 on SIGTERM (status %d)", rc);
    if (rg_test_failed)
        print_log_tail(g_d.dir);
    for (int i = 0; i < CLIENTS; i++)
        free(logs[i].result0);
    rg_test_daemon_rmdir(&g_d);
    curl_global_cleanup();
    return rg_test_done();
}
