/* test_storage.c — what a job takes in the store, and the rules that keep the store usable.
 *
 * On a fresh database through the store's own functions: a job's stored_bytes is measured when
 * its result is stored and its estimate (rg_store_estimate_bytes) bounds it (not by more than 4×)
 * for a theory, a DSMC and an MD job; the --user-storage quota refuses a submission (and a sweep
 * of two points) whose estimate takes the user over it, with the storage code, and never a cache
 * hit; `roughgasd user list` shows the bytes; `roughgasd clean --user` deletes the user's
 * finished jobs but not one in another user's sweep; a member's resubmission of a job whose
 * only holder withdrew (a cancel pending) makes it wanted again, held by them alone: the first
 * member's withdrawal stands and the quota follows the holder; `roughgasd backup` makes a copy that opens with every job and result.
 * Then over HTTP, on the backup: the daemon starts on it, and a job's parameters as the job, its
 * result and the listing show them, resubmitted as they are shown, are a cache hit of the same
 * job for awkward values (0.14444444444444443, 1e-3, 0.1 + 0.2). */
#include <curl/curl.h>
#include <signal.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "errors.h"
#include "job.h"
#include "store.h"
#include "testlib.h"
#include "testlib_http.h"

static char g_build[1024];

static long long db_int(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s = NULL;
    long long v = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
        v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
}

/* Submits text for who, claims and runs it, stores its result; the job id (0 on failure). */
static int64_t run_stored(sqlite3 *db, const char *text, const rg_submitter *who)
{
    rg_params p;
    if (!rg_test_parse_job(text, &p))
        return 0;
    int64_t id = 0, claimed = 0;
    int outcome, attempts;
    rg_quota_excess ex;
    char *params = NULL;
    double budget;
    if (!CHECK(rg_store_submit(db, &p, 0, who, &id, &outcome, &ex) == RG_OK, "submit %s", text) ||
        !CHECK(rg_store_claim(db, &claimed, &params, &attempts, &budget) == RG_OK && claimed == id,
               "claim %s", text))
        return free(params), 0;
    free(params);
    json_t *doc = rg_test_run_job(text);
    int ok = doc && CHECK(rg_store_finish_ok(db, id, doc) == RG_OK, "store the result of %s", text);
    json_decref(doc);
    return ok ? id : 0;
}

static void t_measured(sqlite3 *db)
{
    static const char *const jobs[] = {
        "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"samples\":1000}",
        "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1000,\"replicas\":1,"
        "\"collisions\":2,\"samples\":100}",
        "{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"particles\":500,\"collisions\":1,\"samples\":60}"};
    for (size_t i = 0; i < sizeof jobs / sizeof *jobs; i++) {
        int64_t id = run_stored(db, jobs[i], NULL);
        char sql[160];
        snprintf(sql, sizeof sql, "SELECT stored_bytes FROM jobs WHERE id=%lld", (long long)id);
        long long stored = db_int(db, sql);
        snprintf(sql, sizeof sql, "SELECT estimated_bytes FROM jobs WHERE id=%lld", (long long)id);
        long long est = db_int(db, sql);
        snprintf(sql, sizeof sql, "SELECT length(document) FROM results WHERE job_id=%lld",
                 (long long)id);
        long long doc = db_int(db, sql);
        printf("stored %lld bytes (document %lld), estimated %lld: %s\n", stored, doc, est, jobs[i]);
        CHECK(id > 0 && stored > doc && doc > 0, "job %zu: stored_bytes %lld counts the document "
              "(%lld) and the rows", i, stored, doc);
        CHECK(est >= stored && est <= 4 * stored, "job %zu: the estimate %lld bounds the stored "
              "bytes %lld within 4x", i, est, stored);
    }
}

static void t_quota(sqlite3 *db, int64_t bob)
{
    rg_submitter who = {bob, NULL, 0.0, 0, 0.0};
    rg_params p;
    const char *big = "{\"kind\":\"theory\",\"alpha\":0.8,\"beta\":0,\"samples\":1000}";
    if (!rg_test_parse_job(big, &p))
        return;
    who.user_storage = rg_store_estimate_bytes(&p) + 1000.0;
    int64_t id = run_stored(db, big, &who);
    CHECK(id > 0, "a job within the storage quota is taken and stored");
    /* Cache hit: nothing new, never refused. */
    int64_t id2 = 0;
    int outcome = -1;
    rg_quota_excess ex = {0, 0, 0};
    CHECK(rg_store_submit(db, &p, 0, &who, &id2, &outcome, &ex) == RG_OK && id2 == id &&
              outcome == RG_SUBMIT_CACHED, "a cache hit over the storage quota is not refused");
    const char *other = "{\"kind\":\"theory\",\"alpha\":0.7,\"beta\":0,\"samples\":1000}";
    if (!rg_test_parse_job(other, &p))
        return;
    long long before = db_int(db, "SELECT count(*) FROM jobs");
    rg_status st = rg_store_submit(db, &p, 0, &who, &id2, &outcome, &ex);
    CHECK(st == RG_EQUOTA && ex.user == RG_QUOTA_STORAGE && ex.used > ex.limit &&
              ex.limit == who.user_storage, "a new job over the storage quota: RG_EQUOTA naming "
          "the storage (%d, user %d, %g > %g)", st, ex.user, ex.used, ex.limit);
    CHECK(db_int(db, "SELECT count(*) FROM jobs") == before, "nothing stored for it");
    CHECK(strcmp(rg_code_name(RG_ESTORAGEQUOTA), "storage_quota_exceeded") == 0 &&
              rg_code_http(RG_ESTORAGEQUOTA) == 429, "the storage quota's code: 429 "
          "storage_quota_exceeded");
    /* A sweep: the sum of its points. Each alone fits when the first job's bytes are freed. */
    rg_params pts[2];
    int cached = 0, existing = 0;
    int64_t sid = 0;
    if (!rg_test_parse_job("{\"kind\":\"theory\",\"alpha\":0.6,\"beta\":0,\"samples\":400}", &pts[0]) ||
        !rg_test_parse_job("{\"kind\":\"theory\",\"alpha\":0.5,\"beta\":0,\"samples\":400}", &pts[1]))
        return;
    char sql[128];
    snprintf(sql, sizeof sql, "SELECT stored_bytes FROM jobs WHERE id=%lld", (long long)id);
    who.user_storage = (double)db_int(db, sql) + rg_store_estimate_bytes(&pts[0]) * 1.5;
    st = rg_store_sweep_create(db, "{}", pts, 2, &who, &sid, &cached, &existing, &ex);
    CHECK(st == RG_EQUOTA && ex.user == RG_QUOTA_STORAGE, "a sweep whose points' estimates sum "
          "over the storage quota is refused (%d)", st);
    CHECK(db_int(db, "SELECT count(*) FROM sweeps") == 0, "no sweep stored");
}

/* roughgasd ARGS on the test's database; its stdout into out (may be NULL). */
static int roughgasd(const char *dbpath, const char *args, char *out, size_t size)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "%s/roughgasd %s --db %s 2>/dev/null", g_build, args, dbpath);
    FILE *f = popen(cmd, "r");
    if (f == NULL)
        return -1;
    size_t n = out ? fread(out, 1, size - 1, f) : 0;
    if (out)
        out[n] = '\0';
    else
        while (fgetc(f) != EOF) {
        }
    return pclose(f);
}

static void t_cancel_withdrawn(sqlite3 *db, int64_t alice, int64_t bob)
{
    /* Pinned: alice's job runs, alice cancels it (her interest withdrawn, no one else holds
     * one: a stop is pending), bob submits the same job before the worker stops: a cache hit
     * that adds his interest, so the job is wanted again (the stop is lifted) and held by bob
     * alone; alice's withdrawal stands (her quota no longer holds it), though the job's first
     * submitter is still alice. */
    rg_params p;
    if (!rg_test_parse_job("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1000,\"collisions\":3,"
               "\"seed\":99}", &p))
        return;
    rg_submitter a = {alice, NULL, 1e9, 0, 0.0}, b = {bob, NULL, 1e9, 0, 0.0};
    int64_t id = 0, id2 = 0, claimed = 0;
    int outcome = -1, attempts = 0, cancelled = -1;
    rg_quota_excess ex;
    char *params = NULL;
    double budget;
    rg_job_state now = RG_JOB_QUEUED;
    rg_withdrawal w;
    CHECK(rg_store_submit(db, &p, 0, &a, &id, &outcome, &ex) == RG_OK &&
              rg_store_claim(db, &claimed, &params, &attempts, &budget) == RG_OK && claimed == id,
          "alice's job runs");
    free(params);
    CHECK(rg_store_withdraw(db, id, alice, RG_CANCEL_MINE, &w) == RG_OK && w.held && w.stopped &&
              w.state == RG_JOB_RUNNING, "alice's cancel is pending while it runs");
    CHECK(rg_store_submit(db, &p, 0, &b, &id2, &outcome, &ex) == RG_OK && id2 == id &&
              outcome == RG_SUBMIT_CACHED, "bob's resubmission is a cache hit of the same job");
    char sql[200];
    snprintf(sql, sizeof sql, "SELECT cancel_requested FROM jobs WHERE id=%lld", (long long)id);
    CHECK(db_int(db, sql) == 0, "the job is wanted again: the stop is lifted");
    snprintf(sql, sizeof sql, "SELECT holder_id FROM jobs WHERE id=%lld", (long long)id);
    CHECK(db_int(db, sql) == bob, "the job is held by bob now (%lld)", db_int(db, sql));
    snprintf(sql, sizeof sql, "SELECT count(*) FROM job_interests WHERE job_id=%lld AND user_id=%lld",
             (long long)id, (long long)alice);
    CHECK(db_int(db, sql) == 0, "alice's withdrawal stands");
    snprintf(sql, sizeof sql, "SELECT user_id FROM jobs WHERE id=%lld", (long long)id);
    CHECK(db_int(db, sql) == alice, "its first submitter is still alice");
    rg_quota_excess over;
    b.user_quota = 1e-9;
    CHECK(rg_store_quota_check(db, &b, &over) == RG_EQUOTA, "bob's queue quota holds it");
    a.user_quota = 1e-9;
    CHECK(rg_store_quota_check(db, &a, &over) == RG_OK, "alice's no longer does");
    rg_error err;
    rg_fail(&err, RG_ECANCELLED, "", "cancelled while running");
    CHECK(rg_store_stopped(db, id, &err, &cancelled) == RG_OK && cancelled == 0, "the stopped "
          "worker puts it back in the queue, not cancelled");
    rg_job_state st;
    CHECK(rg_store_job_state(db, id, &st) == RG_OK && st == RG_JOB_QUEUED, "it is queued");
    /* Leave the queue empty for what follows. */
    CHECK(rg_store_cancel(db, id, &now) == RG_OK && now == RG_JOB_CANCELLED, "cancelled again");
}

static void t_clean_user(sqlite3 *db, const char *dbpath, int64_t alice, int64_t bob)
{
    /* A job of bob's that alice's sweep holds stays (his interest in it withdrawn, alice holds
     * it); bob's other finished jobs go. */
    rg_params pt;
    if (!rg_test_parse_job("{\"kind\":\"theory\",\"alpha\":0.4,\"beta\":0,\"samples\":50}", &pt))
        return;
    rg_submitter b = {bob, NULL, 0.0, 0, 0.0}, a = {alice, NULL, 0.0, 0, 0.0};
    int64_t held = run_stored(db, "{\"kind\":\"theory\",\"alpha\":0.4,\"beta\":0,\"samples\":50}", &b);
    int64_t sid = 0;
    int cached = 0, existing = 0;
    rg_quota_excess ex;
    CHECK(held > 0 && rg_store_sweep_create(db, "{}", &pt, 1, &a, &sid, &cached, &existing, &ex) ==
                          RG_OK && cached == 1, "alice's sweep holds bob's job");
    long long bobs = db_int(db, "SELECT count(*) FROM jobs WHERE user_id=(SELECT id FROM users "
                                "WHERE name='bob')");
    char out[4096];
    CHECK(roughgasd(dbpath, "user list", out, sizeof out) == 0 && strstr(out, "stored_bytes"),
          "user list shows stored bytes:\n%s", out);
    CHECK(roughgasd(dbpath, "clean --user bob", out, sizeof out) == 0, "clean --user bob: %s", out);
    printf("%s", out);
    char sql[128];
    snprintf(sql, sizeof sql, "SELECT count(*) FROM jobs WHERE id=%lld", (long long)held);
    CHECK(db_int(db, sql) == 1, "the job alice's sweep holds stays");
    snprintf(sql, sizeof sql, "SELECT holder_id FROM jobs WHERE id=%lld", (long long)held);
    CHECK(db_int(db, sql) == alice, "... held by alice now: bob's interest in it is withdrawn");
    CHECK(db_int(db, "SELECT count(*) FROM jobs WHERE user_id=(SELECT id FROM users WHERE "
                     "name='bob')") == 1 && bobs > 1, "bob's other finished jobs are deleted "
          "(%lld had)", bobs);
    CHECK(db_int(db, "SELECT count(*) FROM results WHERE job_id NOT IN (SELECT id FROM jobs)") == 0,
          "with their results");
    CHECK(roughgasd(dbpath, "clean --user nobody", NULL, 0) != 0, "clean --user of no user fails");
}

/* ---- over HTTP, on the backup ---- */

static CURL *g_curl;
static rg_test_daemon g_d;
static char g_token[RG_TOKEN_LEN + 1]; /* alice's */

static long req(const char *method, const char *path, const char *body, char **out)
{
    rg_test_req opt = {.token = g_token};
    return rg_test_http_ex(g_curl, g_d.base, method, path, body, &opt, out);
}

/* The "params" object of a JSON text as it is written there (a flat object). */
static char *params_text(const char *text, const char *after)
{
    const char *p = strstr(after ? strstr(text, after) : text, "\"params\":{");
    if (p == NULL)
        return NULL;
    p += strlen("\"params\":");
    const char *e = strchr(p, '}');
    return e ? strndup(p, (size_t)(e - p + 1)) : NULL;
}

static long long post(const char *body, int *cached)
{
    char *out = NULL;
    long st = req("POST", "/v1/jobs", body, &out);
    json_t *j = json_loads(out ? out : "", 0, NULL);
    long long id = (st == 200 || st == 201) ? json_integer_value(json_object_get(j, "id")) : -1;
    *cached = json_is_true(json_object_get(j, "cached"));
    json_decref(j);
    free(out);
    return id;
}

static void t_round_trip(void)
{
    const char *body = "{\"kind\":\"theory\",\"alpha\":0.30000000000000004,"
                       "\"beta\":0.14444444444444443,\"kappa\":1e-3,\"samples\":20}";
    int cached = -1;
    long long id = post(body, &cached);
    CHECK(id > 0 && !cached, "a new job (%lld)", id);
    char path[96], *text = NULL;
    snprintf(path, sizeof path, "/v1/jobs/%lld", id);
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 60; rg_test_nap(0.05)) {
        free(text);
        text = NULL;
        req("GET", path, NULL, &text);
        if (text && strstr(text, "\"state\":\"succeeded\""))
            break;
    }
    const char *where[3] = {path, NULL, "/v1/jobs?limit=1000"};
    char rpath[112];
    snprintf(rpath, sizeof rpath, "/v1/jobs/%lld/result", id);
    where[1] = rpath;
    free(text);
    for (int w = 0; w < 3; w++) {
        text = NULL;
        req("GET", where[w], NULL, &text);
        char idkey[48];
        snprintf(idkey, sizeof idkey, "\"id\":%lld,", id);
        char *shown = params_text(text ? text : "", w == 2 ? idkey : NULL);
        CHECK(shown && strstr(shown, "0.14444444444444443") && strstr(shown, "0.30000000000000004"),
              "%s shows the parameters exactly: %s", where[w], shown ? shown : "(none)");
        long long again = shown ? post(shown, &cached) : -1;
        CHECK(again == id && cached, "%s: its params resubmitted as shown are a cache hit of the "
              "same job (%lld)", where[w], again);
        free(shown);
        free(text);
    }
}

static void t_restore(const char *backup, long long results)
{
    snprintf(g_d.db, sizeof g_d.db, "%s", backup);
    if (!CHECK(rg_test_daemon_pick_port(&g_d) && rg_test_daemon_start(&g_d, g_curl, 60),
               "the daemon starts on the backup"))
        return;
    char *out = NULL;
    long st = req("GET", "/metrics", NULL, &out);
    char want[64];
    snprintf(want, sizeof want, "roughgas_jobs{state=\"succeeded\"} %lld\n", results);
    CHECK(st == 200 && out && strstr(out, want), "its /metrics count the backup's %lld results",
          results);
    CHECK(out && strstr(out, "roughgas_user_stored_bytes{user=\"alice\"}"), "and a user's bytes");
    free(out);
    t_round_trip();
    CHECK(rg_test_daemon_stop(&g_d, SIGINT, 60) == 0, "it stops cleanly");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_storage BUILD_DIR\n");
        return 2;
    }
    snprintf(g_build, sizeof g_build, "%s", argv[1]);
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_storage.XXXXXX")) {
        perror("mkdtemp");
        return 1;
    }
    rg_store st;
    rg_error err;
    if (!CHECK(rg_store_open(&st, g_d.db, &err) == RG_OK, "open %s: %s", g_d.db, err.message))
        return rg_test_done();
    sqlite3 *db = rg_store_get(&st);
    char hash[RG_HASH_HEX];
    CHECK(rg_token_new(g_token) == RG_OK && rg_sha256_hex(g_token, RG_TOKEN_LEN, hash) == RG_OK &&
              rg_store_user_add(db, "alice", RG_ROLE_MEMBER, hash) == RG_OK, "alice's account");
    rg_store_user_add(db, "bob", RG_ROLE_MEMBER, "b2");
    int64_t alice = db_int(db, "SELECT id FROM users WHERE name='alice'");
    int64_t bob = db_int(db, "SELECT id FROM users WHERE name='bob'");
    t_measured(db);
    t_quota(db, bob);
    t_cancel_withdrawn(db, alice, bob);
    t_clean_user(db, g_d.db, alice, bob);
    rg_submitter a = {alice, NULL, 0.0, 0, 0.0};
    run_stored(db, "{\"kind\":\"theory\",\"alpha\":0.3,\"beta\":0,\"samples\":30}", &a);

    /* A backup while the store is open, then what it holds. */
    char backup[600], args[700];
    snprintf(backup, sizeof backup, "%s/backup.db", g_d.dir);
    snprintf(args, sizeof args, "backup %s", backup);
    CHECK(roughgasd(g_d.db, args, NULL, 0) == 0, "roughgasd backup %s", backup);
    CHECK(roughgasd(g_d.db, args, NULL, 0) != 0, "a second backup to the same file is refused");
    long long jobs = db_int(db, "SELECT count(*) FROM jobs");
    long long results = db_int(db, "SELECT count(*) FROM results");
    long long rows = db_int(db, "SELECT count(*) FROM curves");
    rg_store_put(&st, db);
    rg_store_close(&st);
    sqlite3 *b = NULL;
    if (CHECK(sqlite3_open_v2(backup, &b, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK,
              "the backup opens as a database")) {
        CHECK(db_int(b, "SELECT count(*) FROM jobs") == jobs && jobs > 0, "every job (%lld)", jobs);
        CHECK(db_int(b, "SELECT count(*) FROM results") == results && results > 0 &&
                  db_int(b, "SELECT count(*) FROM curves") == rows,
              "every result (%lld) and curve row (%lld)", results, rows);
    }
    sqlite3_close(b);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    g_curl = curl_easy_init();
    t_restore(backup, results);
    curl_easy_cleanup(g_curl);
    curl_global_cleanup();
    if (rg_test_failed == 0)
        rg_test_daemon_rmdir(&g_d);
    else
        fprintf(stderr, "files kept in %s\n", g_d.dir);
    return rg_test_done();
}
