/* test_storage_api.c — the storage quota over HTTP: a daemon with accounts and --user-storage of
 * 2.5 theory jobs' estimates. A member submits new jobs until one is refused: 429 with the code
 * storage_quota_exceeded, field user, a message naming the storage quota and its limit, and
 * nothing stored for it; a resubmission of a job already stored is still a 200 cache hit.
 * Another member's sweep of three points (each alone within the quota, together past it) is
 * refused whole: no sweep and none of its jobs stored; two points are taken. */
#include <curl/curl.h>
#include <jansson.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store.h"
#include "testlib.h"
#include "testlib_http.h"

#define SAMPLES 20

static CURL *g_curl;
static rg_test_daemon g_d;
static char g_alice[RG_TOKEN_LEN + 1], g_bob[RG_TOKEN_LEN + 1];

static json_t *req(const char *token, const char *method, const char *path, const char *body,
                   long *st)
{
    rg_test_req opt = {.token = token};
    char *out = NULL;
    *st = rg_test_http_ex(g_curl, g_d.base, method, path, body, &opt, &out);
    json_t *j = json_loads(out ? out : "", 0, NULL);
    free(out);
    return j;
}

/* How many entries the listing at path has (-1 when it does not answer). */
static long long listed(const char *path, const char *key)
{
    long st;
    json_t *j = req(g_alice, "GET", path, NULL, &st);
    long long n = st == 200 ? (long long)json_array_size(json_object_get(j, key)) : -1;
    json_decref(j);
    return n;
}

static void job_body(char *out, size_t size, double alpha)
{
    snprintf(out, size, "{\"kind\":\"theory\",\"alpha\":%.2f,\"beta\":0,\"samples\":%d}", alpha,
             SAMPLES);
}

static int wait_succeeded(long long id)
{
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 60; rg_test_nap(0.05)) {
        long st;
        json_t *j = req(g_alice, "GET", path, NULL, &st);
        const char *state = json_string_value(json_object_get(j, "state"));
        int done = state && strcmp(state, "succeeded") == 0;
        json_decref(j);
        if (done)
            return 1;
    }
    return 0;
}

/* Whether st and j are the storage quota's refusal, limit named (each part a check). */
static int is_storage_refusal(long st, json_t *j, double limit, const char *what)
{
    json_t *e = json_object_get(j, "error");
    const char *code = json_string_value(json_object_get(e, "code"));
    const char *field = json_string_value(json_object_get(e, "field"));
    const char *msg = json_string_value(json_object_get(e, "message"));
    char lim[32];
    snprintf(lim, sizeof lim, "%.0f", limit);
    CHECK(st == 429 && code && strcmp(code, "storage_quota_exceeded") == 0, "%s: 429 "
          "storage_quota_exceeded (%ld %s)", what, st, code ? code : "no code");
    CHECK(field && strcmp(field, "user") == 0, "%s: the field is user (%s)", what,
          field ? field : "none");
    return CHECK(msg && strstr(msg, "storage quota") && strstr(msg, lim), "%s: the message names "
                 "the storage quota and its limit %s: %s", what, lim, msg ? msg : "none");
}

static void t_jobs(double limit)
{
    char body[160], first[160];
    job_body(first, sizeof first, 0.9);
    long st;
    json_t *j = req(g_alice, "POST", "/v1/jobs", first, &st);
    long long id1 = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    if (!CHECK(st == 201 && id1 > 0, "alice's first job is taken (%ld)", st) ||
        !CHECK(wait_succeeded(id1), "and stored"))
        return;
    /* New jobs until the quota refuses one: at most 2.5 estimates, and stored bytes are under
     * the estimate, so a refusal comes within a few. */
    int taken = 1;
    for (int i = 1; i < 12; i++) {
        job_body(body, sizeof body, 0.9 - 0.05 * i);
        long long before = listed("/v1/jobs?limit=1000", "jobs");
        j = req(g_alice, "POST", "/v1/jobs", body, &st);
        if (st == 201) {
            json_decref(j);
            taken++;
            continue;
        }
        is_storage_refusal(st, j, limit, "the job past the quota");
        json_decref(j);
        char path[96];
        snprintf(path, sizeof path, "/v1/jobs?alpha=%.2f&limit=1000", 0.9 - 0.05 * i);
        CHECK(listed("/v1/jobs?limit=1000", "jobs") == before && before == taken &&
                  listed(path, "jobs") == 0, "nothing stored for it (%lld jobs, %d taken)",
              before, taken);
        break;
    }
    printf("alice: %d jobs taken before the refusal\n", taken);
    CHECK(taken >= 2 && taken < 12, "the quota refuses a job after some are taken (%d)", taken);
    j = req(g_alice, "POST", "/v1/jobs", first, &st);
    CHECK(st == 200 && json_is_true(json_object_get(j, "cached")) &&
              json_integer_value(json_object_get(j, "id")) == id1,
          "a job already stored, resubmitted over the quota: 200, a cache hit (%ld)", st);
    json_decref(j);
}

static void t_sweep(double limit)
{
    long st;
    long long jobs = listed("/v1/jobs?limit=1000", "jobs");
    char body[200];
    snprintf(body, sizeof body, "{\"kind\":\"theory\",\"alpha\":[0.11,0.12,0.13],\"beta\":0,"
             "\"samples\":%d}", SAMPLES);
    json_t *j = req(g_bob, "POST", "/v1/sweeps", body, &st);
    is_storage_refusal(st, j, limit, "bob's sweep of three points");
    json_decref(j);
    CHECK(listed("/v1/sweeps", "sweeps") == 0 && listed("/v1/jobs?limit=1000", "jobs") == jobs &&
              listed("/v1/jobs?user=bob", "jobs") == 0, "refused whole: no sweep, no job of it");
    snprintf(body, sizeof body, "{\"kind\":\"theory\",\"alpha\":[0.11,0.12],\"beta\":0,"
             "\"samples\":%d}", SAMPLES);
    j = req(g_bob, "POST", "/v1/sweeps", body, &st);
    json_decref(j);
    CHECK(st == 201 && listed("/v1/jobs?user=bob", "jobs") == 2, "two of its points are taken "
          "(%ld)", st);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_storage_api BUILD_DIR\n");
        return 2;
    }
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_storage_api.XXXXXX")) {
        perror("mkdtemp");
        return 1;
    }
    rg_store store;
    rg_error err;
    if (!CHECK(rg_store_open(&store, g_d.db, &err) == RG_OK, "open %s: %s", g_d.db, err.message))
        return rg_test_done();
    sqlite3 *db = rg_store_get(&store);
    char ha[RG_HASH_HEX], hb[RG_HASH_HEX];
    CHECK(rg_token_new(g_alice) == RG_OK && rg_sha256_hex(g_alice, RG_TOKEN_LEN, ha) == RG_OK &&
              rg_store_user_add(db, "alice", RG_ROLE_MEMBER, ha) == RG_OK &&
              rg_token_new(g_bob) == RG_OK && rg_sha256_hex(g_bob, RG_TOKEN_LEN, hb) == RG_OK &&
              rg_store_user_add(db, "bob", RG_ROLE_MEMBER, hb) == RG_OK,
          "two members, alice and bob");
    rg_store_put(&store, db);
    rg_store_close(&store);

    char body[160];
    job_body(body, sizeof body, 0.9);
    rg_params p;
    if (!CHECK(rg_params_from_text(body, strlen(body), NULL, &p, &err) == RG_OK, "parse %s", body))
        return rg_test_done();
    double limit = (double)(long long)(2.5 * rg_store_estimate_bytes(&p));
    char quota[32];
    snprintf(quota, sizeof quota, "%.0f", limit);
    g_d.extra[0] = "--user-storage";
    g_d.extra[1] = quota;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    g_curl = curl_easy_init();
    if (CHECK(rg_test_daemon_pick_port(&g_d) && rg_test_daemon_start(&g_d, g_curl, 60),
              "the daemon starts with --user-storage %s", quota)) {
        t_jobs(limit);
        t_sweep(limit);
        CHECK(rg_test_daemon_stop(&g_d, SIGINT, 60) == 0, "it stops cleanly");
    }
    curl_easy_cleanup(g_curl);
    curl_global_cleanup();
    if (rg_test_failed == 0)
        rg_test_daemon_rmdir(&g_d);
    else
        fprintf(stderr, "files kept in %s\n", g_d.dir);
    return rg_test_done();
}
