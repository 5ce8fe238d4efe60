/* test_interests.c — shared jobs are shared interests (schema/012, docs/API.md "Shared jobs"), on
 * a fresh store through its own functions: alice and bob submit the same physics with their own
 * labels (one job, a cache hit for bob): each finds it by their user and their label, and its
 * interests name both; alice's cancel withdraws her interest and the job runs on, held by bob
 * (the quota follows the holder, the earliest interest still held); bob's cancel then stops it
 * (it stays among his); his resubmission while it stops makes it wanted again. A member holding
 * no interest cannot cancel; an admin stops it outright though two hold it.
 * Labels are added and removed after the fact (the last removed leaves the interest). A sweep
 * submitted again by bob is his too, under his label.
 * Then over HTTP (a daemon with accounts alice, bob, members, and root, admin): bob's cache hit
 * of alice's running job with his label, found by ?user=bob and ?label=; his labels edited with
 * POST /v1/jobs/ID/labels (400 for a bad list); alice's DELETE says "interest withdrawn", wanted
 * by 1, and the job runs on; a member's ?force=1 is 403; the admin's ?force=1 stops it; a sweep's
 * labels edited by its second submitter. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <curl/curl.h>
#include <signal.h>

#include "errors.h"
#include "job.h"
#include "store.h"
#include "testlib.h"
#include "testlib_http.h"

static long long db_int(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s = NULL;
    long long v = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
        v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
}

/* How many jobs GET /v1/jobs?user=&label= lists, and whether id is among them. */
static int listed(sqlite3 *db, const char *user, const char *label, int64_t id)
{
    rg_job_filter f = {NULL, NULL, user, label, NAN, NAN, 0, 0};
    json_t *o = NULL, *j;
    size_t i;
    int found = 0;
    if (rg_store_list_jobs(db, &f, 100, 0, &o) != RG_OK)
        return -1;
    json_array_foreach(json_object_get(o, "jobs"), i, j)
        found |= json_integer_value(json_object_get(j, "id")) == id;
    json_decref(o);
    return found;
}

/* The labels of user's interest in job id as one string "a,b" ("-" when they hold none). */
static void labels_of(sqlite3 *db, int64_t id, const char *user, char *out, size_t size)
{
    json_t *j = NULL, *in, *l;
    size_t i, k;
    snprintf(out, size, "-");
    if (rg_store_job_json(db, id, &j) != RG_OK)
        return;
    json_array_foreach(json_object_get(j, "interests"), i, in) {
        if (strcmp(json_string_value(json_object_get(in, "user")) ?: "", user) != 0)
            continue;
        out[0] = '\0';
        json_array_foreach(json_object_get(in, "labels"), k, l)
            snprintf(out + strlen(out), size - strlen(out), "%s%s", k ? "," : "",
                     json_string_value(l));
    }
    json_decref(j);
}

static int quota_holds(sqlite3 *db, int64_t user)
{
    rg_submitter w = {user, NULL, 1e-9, 0, 0.0};
    rg_quota_excess ex;
    return rg_store_quota_check(db, &w, &ex) == RG_EQUOTA;
}

static void t_shared(sqlite3 *db, int64_t alice, int64_t bob)
{
    rg_params p;
    if (!rg_test_parse_job("{\"kind\":\"dsmc\",\"alpha\":0.8,\"beta\":0.1,\"particles\":1000,\"collisions\":3,"
               "\"seed\":5}", &p))
        return;
    rg_submitter a = {alice, "mylab", 0.0, 0, 0.0}, b = {bob, "otherlab", 0.0, 0, 0.0};
    int64_t id = 0, id2 = 0, claimed = 0;
    int outcome = -1, attempts;
    rg_quota_excess ex;
    CHECK(rg_store_submit(db, &p, 0, &a, &id, &outcome, &ex) == RG_OK && outcome == RG_SUBMIT_NEW,
          "alice submits");
    CHECK(rg_store_submit(db, &p, 0, &b, &id2, &outcome, &ex) == RG_OK && id2 == id &&
              outcome == RG_SUBMIT_CACHED, "bob's same physics is a cache hit of her job");
    CHECK(listed(db, "alice", NULL, id) == 1 && listed(db, "bob", NULL, id) == 1,
          "?user=alice and ?user=bob both find it");
    CHECK(listed(db, NULL, "mylab", id) == 1 && listed(db, NULL, "otherlab", id) == 1 &&
              listed(db, NULL, "nolab", id) == 0, "?label=mylab and ?label=otherlab both find it");
    CHECK(listed(db, "bob", "mylab", id) == 0, "... a filter on both is a filter on both");
    json_t *j = NULL;
    if (CHECK(rg_store_job_json(db, id, &j) == RG_OK, "the job reads")) {
        json_t *in = json_object_get(j, "interests");
        CHECK(strcmp(json_string_value(json_object_get(j, "user")) ?: "", "alice") == 0 &&
                  strcmp(json_string_value(json_object_get(j, "label")) ?: "", "mylab") == 0,
              "user and label still name the first submitter");
        CHECK(json_array_size(in) == 2 &&
                  strcmp(json_string_value(json_object_get(json_array_get(in, 1), "user")) ?: "",
                         "bob") == 0, "its interests: alice's, then bob's");
    }
    json_decref(j);
    char got[64];
    labels_of(db, id, "bob", got, sizeof got);
    CHECK(strcmp(got, "otherlab") == 0, "bob's interest has his label (%s)", got);
    CHECK(quota_holds(db, alice) && !quota_holds(db, bob),
          "the quota: the job counts against alice, its first holder, not bob");

    char *params = NULL;
    double budget;
    CHECK(rg_store_claim(db, &claimed, &params, &attempts, &budget) == RG_OK && claimed == id,
          "the job runs");
    free(params);
    rg_withdrawal w;
    CHECK(rg_store_withdraw(db, id, alice, RG_CANCEL_MINE, &w) == RG_OK && w.held && !w.stopped &&
              w.others == 1 && w.state == RG_JOB_RUNNING,
          "alice cancels: her interest withdrawn, still wanted by 1 other");
    char sql[160];
    snprintf(sql, sizeof sql, "SELECT cancel_requested FROM jobs WHERE id=%lld", (long long)id);
    CHECK(db_int(db, sql) == 0, "the job runs on");
    CHECK(listed(db, "alice", NULL, id) == 0 && listed(db, NULL, "mylab", id) == 0 &&
              listed(db, "bob", NULL, id) == 1, "alice no longer finds it among hers; bob does");
    CHECK(!quota_holds(db, alice) && quota_holds(db, bob), "the quota follows: bob holds it now");
    CHECK(rg_store_withdraw(db, id, alice, RG_CANCEL_MINE, &w) == RG_EFORBIDDEN && !w.held,
          "alice's second cancel: she holds no interest (403)");
    CHECK(rg_store_withdraw(db, id, bob, RG_CANCEL_MINE, &w) == RG_OK && w.held && w.stopped &&
              w.others == 0 && w.state == RG_JOB_RUNNING,
          "bob cancels too: no one wants it, the stop is requested");
    CHECK(db_int(db, sql) == 1 && listed(db, "bob", NULL, id) == 1,
          "cancel_requested; it stays among bob's (a record of whose it was)");
    /* The old scenario: bob wants it again before the worker stops: wanted again, his. */
    CHECK(rg_store_submit(db, &p, 0, &b, &id2, &outcome, &ex) == RG_OK && id2 == id &&
              outcome == RG_SUBMIT_CACHED && db_int(db, sql) == 0,
          "bob re-wants it: the stop is lifted");
    CHECK(listed(db, "alice", NULL, id) == 0 && listed(db, "bob", NULL, id) == 1,
          "alice's withdrawal stands; bob holds it");
    /* The admin's outright stop. */
    CHECK(rg_store_submit(db, &p, 0, &a, &id2, &outcome, &ex) == RG_OK && id2 == id,
          "alice wants it again");
    CHECK(rg_store_withdraw(db, id, 0, RG_CANCEL_STOP, &w) == RG_OK && w.stopped &&
              w.others == 2 && db_int(db, sql) == 1, "an admin stops it outright though two hold it");
    CHECK(listed(db, "alice", NULL, id) == 1 && listed(db, "bob", NULL, id) == 1,
          "... and it stays among both users' jobs");
    rg_error err;
    int cancelled = 0;
    rg_fail(&err, RG_ECANCELLED, "", "cancelled while running");
    CHECK(rg_store_stopped(db, id, &err, &cancelled) == RG_OK && cancelled == 1,
          "the worker ends it cancelled");
    CHECK(rg_store_withdraw(db, id, bob, RG_CANCEL_MINE, &w) == RG_ECONFLICT &&
              w.state == RG_JOB_CANCELLED, "a finished job: nothing to withdraw (409)");
}

static void t_queued_and_labels(sqlite3 *db, int64_t alice, int64_t bob, int64_t carol)
{
    rg_params p;
    if (!rg_test_parse_job("{\"kind\":\"theory\",\"alpha\":0.55,\"beta\":0}", &p))
        return;
    rg_submitter a = {alice, NULL, 0.0, 0, 0.0}, b = {bob, "x1", 0.0, 0, 0.0};
    int64_t id = 0, id2 = 0;
    int outcome;
    rg_quota_excess ex;
    rg_withdrawal w;
    CHECK(rg_store_submit(db, &p, 0, &a, &id, &outcome, &ex) == RG_OK &&
              rg_store_submit(db, &p, 0, &b, &id2, &outcome, &ex) == RG_OK && id2 == id,
          "a queued job shared by alice (no label) and bob (x1)");
    char got[64];
    const char *add[] = {"fig2", "draft"}, *rm[] = {"draft"}, *rm_all[] = {"fig2", "x1"};
    CHECK(rg_store_labels(db, RG_INTEREST_JOB, id, alice, add, 2, NULL, 0) == RG_OK,
          "alice adds two labels");
    labels_of(db, id, "alice", got, sizeof got);
    CHECK(strcmp(got, "fig2,draft") == 0 || strcmp(got, "draft,fig2") == 0, "alice: %s", got);
    CHECK(rg_store_labels(db, RG_INTEREST_JOB, id, alice, NULL, 0, rm, 1) == RG_OK, "and removes one");
    labels_of(db, id, "alice", got, sizeof got);
    CHECK(strcmp(got, "fig2") == 0 && listed(db, NULL, "fig2", id) == 1 &&
              listed(db, NULL, "draft", id) == 0, "alice: %s; ?label=fig2 finds it", got);
    labels_of(db, id, "bob", got, sizeof got);
    CHECK(strcmp(got, "x1") == 0, "bob's labels are his own (%s)", got);
    CHECK(rg_store_labels(db, RG_INTEREST_JOB, id, alice, NULL, 0, rm_all, 2) == RG_OK,
          "alice removes hers (and bob's x1, which is not hers)");
    labels_of(db, id, "alice", got, sizeof got);
    CHECK(strcmp(got, "") == 0 && listed(db, "alice", NULL, id) == 1,
          "her interest stays, without a label (\"%s\")", got);
    labels_of(db, id, "bob", got, sizeof got);
    CHECK(strcmp(got, "x1") == 0, "bob's x1 is untouched");
    CHECK(rg_store_labels(db, RG_INTEREST_JOB, id, carol, add, 1, NULL, 0) == RG_EFORBIDDEN,
          "carol holds no interest: she cannot label it");
    CHECK(rg_store_labels(db, RG_INTEREST_JOB, 999999, alice, add, 1, NULL, 0) == RG_ENOTFOUND,
          "no such job: not found");
    CHECK(rg_store_withdraw(db, id, carol, RG_CANCEL_MINE, &w) == RG_EFORBIDDEN,
          "carol cannot cancel it");
    CHECK(rg_store_withdraw(db, id, carol, RG_CANCEL_MINE_OR_STOP, &w) == RG_OK && w.stopped &&
              w.state == RG_JOB_CANCELLED, "an admin holding no interest stops it: cancelled");
}

static void t_sweep(sqlite3 *db, int64_t alice, int64_t bob)
{
    rg_params pts[2];
    if (!rg_test_parse_job("{\"kind\":\"theory\",\"alpha\":0.31,\"beta\":0}", &pts[0]) ||
        !rg_test_parse_job("{\"kind\":\"theory\",\"alpha\":0.32,\"beta\":0}", &pts[1]))
        return;
    rg_submitter a = {alice, "sa", 0.0, 0, 0.0}, b = {bob, "sb", 0.0, 0, 0.0};
    int64_t sid = 0, sid2 = 0;
    int cached, existing;
    rg_quota_excess ex;
    CHECK(rg_store_sweep_create(db, "{}", pts, 2, &a, &sid, &cached, &existing, &ex) == RG_OK &&
              rg_store_sweep_create(db, "{}", pts, 2, &b, &sid2, &cached, &existing, &ex) ==
                  RG_OK && sid2 == sid && existing, "bob submits alice's sweep again: the same");
    static const char *const filters[][2] = {{"alice", NULL}, {"bob", NULL}, {NULL, "sa"},
                                             {NULL, "sb"}};
    for (int k = 0; k < 4; k++) {
        rg_job_filter f = {NULL, NULL, filters[k][0], filters[k][1], NAN, NAN, 0, 0};
        json_t *o = NULL;
        CHECK(rg_store_list_sweeps(db, &f, 10, 0, &o) == RG_OK &&
                  json_array_size(json_object_get(o, "sweeps")) == 1,
              "GET /v1/sweeps?%s=%s finds it", filters[k][0] ? "user" : "label",
              filters[k][0] ? filters[k][0] : filters[k][1]);
        json_decref(o);
    }
    const char *add[] = {"sc"}, *rm[] = {"sb"};
    CHECK(rg_store_labels(db, RG_INTEREST_SWEEP, sid, bob, add, 1, rm, 1) == RG_OK,
          "bob relabels his interest in the sweep");
    json_t *o = NULL;
    CHECK(rg_store_sweep_json(db, sid, 1, &o) == RG_OK &&
              json_array_size(json_object_get(o, "interests")) == 2, "the sweep shows 2 interests");
    json_t *bi = json_array_get(json_object_get(o, "interests"), 1);
    CHECK(strcmp(json_string_value(json_array_get(json_object_get(bi, "labels"), 0)) ?: "", "sc") == 0,
          "bob's label is sc now");
    json_decref(o);
    /* Its points are bob's interests too: he finds them under his label. */
    CHECK(listed(db, "bob", "sb", db_int(db, "SELECT job_id FROM sweep_points ORDER BY idx LIMIT 1")) == 1,
          "the sweep's points are found by bob's user and label");
}

/* ---- over HTTP ---- */

static CURL *g_curl;
static rg_test_daemon g_d;
static char g_tok[3][RG_TOKEN_LEN + 1]; /* alice, bob, root */

static json_t *call(int who, const char *method, const char *path, const char *body, long *st)
{
    rg_test_req opt = {.token = g_tok[who]};
    char *out = NULL;
    *st = rg_test_http_ex(g_curl, g_d.base, method, path, body, &opt, &out);
    json_t *j = out ? json_loads(out, 0, NULL) : NULL;
    free(out);
    return j;
}

static const char *jstr(const json_t *j, const char *key)
{
    return json_string_value(json_object_get(j, key)) ?: "";
}

/* Whether GET /v1/jobs?QUERY lists job id (-1: the listing failed). */
static int n_listed(const char *query, long long id)
{
    char path[200];
    long st;
    size_t i;
    json_t *row;
    int found = 0;
    snprintf(path, sizeof path, "/v1/jobs?%s", query);
    json_t *j = call(0, "GET", path, NULL, &st);
    json_array_foreach(json_object_get(j, "jobs"), i, row)
        found |= json_integer_value(json_object_get(row, "id")) == id;
    json_decref(j);
    return st == 200 ? found : -1;
}

static void t_http(void)
{
    const char *slow = "{\"kind\":\"dsmc\",\"alpha\":0.7,\"beta\":0.3,\"particles\":200000,"
                       "\"collisions\":3000,\"seed\":8,\"label\":\"%s\"}";
    char body[300], path[100];
    long st;
    snprintf(body, sizeof body, slow, "mylab");
    json_t *j = call(0, "POST", "/v1/jobs", body, &st);
    long long id = json_integer_value(json_object_get(j, "id"));
    CHECK(st == 201, "alice submits a long job (%ld)", st);
    json_decref(j);
    snprintf(body, sizeof body, slow, "otherlab");
    j = call(1, "POST", "/v1/jobs", body, &st);
    CHECK(st == 200 && json_integer_value(json_object_get(j, "id")) == id &&
              json_array_size(json_object_get(j, "interests")) == 2 &&
              strcmp(jstr(j, "user"), "alice") == 0 && strcmp(jstr(j, "label"), "mylab") == 0,
          "bob's same physics: a cache hit, two interests, user and label still alice's (%ld)", st);
    json_decref(j);
    CHECK(n_listed("label=otherlab", id) == 1 && n_listed("user=bob", id) == 1 &&
              n_listed("user=alice&label=mylab", id) == 1 &&
              n_listed("user=alice&label=otherlab", id) == 0,
          "?label=otherlab and ?user=bob find it; user and label together are one interest");
    snprintf(path, sizeof path, "/v1/jobs/%lld/labels", id);
    j = call(1, "POST", path, "{\"add\":[\"x\"],\"remove\":[\"otherlab\"]}", &st);
    json_t *bi = json_array_get(json_object_get(j, "interests"), 1);
    CHECK(st == 200 && strcmp(jstr(bi, "user"), "bob") == 0 &&
              json_array_size(json_object_get(bi, "labels")) == 1 &&
              strcmp(json_string_value(json_array_get(json_object_get(bi, "labels"), 0)) ?: "",
                     "x") == 0, "bob relabels his interest: [x] (%ld)", st);
    json_decref(j);
    CHECK(n_listed("label=otherlab", id) == 0 && n_listed("label=x", id) == 1, "?label= follows");
    j = call(1, "POST", path, "{\"add\":\"x\"}", &st);
    CHECK(st == 400 && strcmp(jstr(json_object_get(j, "error"), "field"), "add") == 0,
          "add must be a list: 400 naming add (%ld)", st);
    json_decref(j);
    j = call(1, "POST", path, "{\"add\":[\"x\"],\"colour\":1}", &st);
    CHECK(st == 400, "an unknown field: 400 (%ld)", st);
    json_decref(j);
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    j = call(0, "DELETE", path, NULL, &st);
    CHECK(st == 200 && strcmp(jstr(j, "cancel"), "interest withdrawn") == 0 &&
              json_integer_value(json_object_get(j, "wanted_by")) == 1 &&
              !json_is_true(json_object_get(j, "cancel_requested")),
          "alice's DELETE: 200, interest withdrawn, wanted by 1, runs on (%ld)", st);
    json_decref(j);
    CHECK(n_listed("user=alice", id) == 0 && n_listed("user=bob", id) == 1,
          "no longer among alice's");
    snprintf(path, sizeof path, "/v1/jobs/%lld?force=1", id);
    j = call(1, "DELETE", path, NULL, &st);
    CHECK(st == 403 && strcmp(jstr(json_object_get(j, "error"), "field"), "force") == 0,
          "a member's ?force=1: 403 naming force (%ld)", st);
    json_decref(j);
    j = call(2, "DELETE", path, NULL, &st);
    CHECK((st == 200 || st == 202) && strcmp(jstr(j, "cancel"), "job stopped") == 0,
          "the admin's ?force=1 stops it though bob wants it (%ld)", st);
    json_decref(j);
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    const char *state = "";
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 60; rg_test_nap(0.2)) {
        j = call(0, "GET", path, NULL, &st);
        int done = strcmp(jstr(j, "state"), "cancelled") == 0;
        json_decref(j);
        if (done) {
            state = "cancelled";
            break;
        }
    }
    CHECK(strcmp(state, "cancelled") == 0, "it ends cancelled");

    const char *sw = "{\"kind\":\"theory\",\"alpha\":{\"from\":0.2,\"to\":0.3,\"step\":0.1},"
                     "\"beta\":0,\"label\":\"%s\"}";
    snprintf(body, sizeof body, sw, "sa");
    j = call(0, "POST", "/v1/sweeps", body, &st);
    long long sid = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    snprintf(body, sizeof body, sw, "sb");
    j = call(1, "POST", "/v1/sweeps", body, &st);
    CHECK(st == 200 && json_integer_value(json_object_get(j, "id")) == sid &&
              json_array_size(json_object_get(j, "interests")) == 2,
          "bob's same sweep: existing, two interests (%ld)", st);
    json_decref(j);
    snprintf(path, sizeof path, "/v1/sweeps/%lld/labels", sid);
    j = call(1, "POST", path, "{\"add\":[\"hsc\"]}", &st);
    CHECK(st == 200, "bob labels the sweep (%ld)", st);
    json_decref(j);
    j = call(0, "GET", "/v1/sweeps?label=hsc", NULL, &st);
    CHECK(st == 200 && json_array_size(json_object_get(j, "sweeps")) == 1 &&
              json_integer_value(json_object_get(json_array_get(json_object_get(j, "sweeps"), 0),
                                                 "id")) == sid, "?label=hsc finds it");
    json_decref(j);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_interests BUILD_DIR\n");
        return 2;
    }
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_interests.XXXXXX")) {
        perror("mkdtemp");
        return 1;
    }
    rg_store st;
    rg_error err;
    if (!CHECK(rg_store_open(&st, g_d.db, &err) == RG_OK, "open %s: %s", g_d.db, err.message))
        return rg_test_done();
    sqlite3 *db = rg_store_get(&st);
    CHECK(rg_store_user_add(db, "alice", RG_ROLE_MEMBER, "ha") == RG_OK &&
              rg_store_user_add(db, "bob", RG_ROLE_MEMBER, "hb") == RG_OK &&
              rg_store_user_add(db, "carol", RG_ROLE_MEMBER, "hc") == RG_OK, "three accounts");
    int64_t alice = db_int(db, "SELECT id FROM users WHERE name='alice'");
    int64_t bob = db_int(db, "SELECT id FROM users WHERE name='bob'");
    int64_t carol = db_int(db, "SELECT id FROM users WHERE name='carol'");
    t_shared(db, alice, bob);
    t_queued_and_labels(db, alice, bob, carol);
    t_sweep(db, alice, bob);
    static const char *const names[3] = {"alice", "bob", "root"};
    for (int u = 0; u < 3; u++) {
        char hash[RG_HASH_HEX];
        CHECK(rg_token_new(g_tok[u]) == RG_OK &&
                  rg_sha256_hex(g_tok[u], RG_TOKEN_LEN, hash) == RG_OK &&
                  (u == 2 ? rg_store_user_add(db, names[u], RG_ROLE_ADMIN, hash)
                          : rg_store_user_set_token(db, names[u], hash)) == RG_OK,
              "%s's token", names[u]);
    }
    rg_store_put(&st, db);
    rg_store_close(&st);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    g_curl = curl_easy_init();
    g_d.extra[0] = "--workers";
    g_d.extra[1] = "1";
    if (CHECK(rg_test_daemon_pick_port(&g_d) && rg_test_daemon_start(&g_d, g_curl, 60),
              "the daemon starts")) {
        t_http();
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
