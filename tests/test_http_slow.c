/* test_http_slow.c — slow readers cannot take the daemon's memory. 200 clients ask for the
 * largest listing (/v1/curves?kind=theory&limit=1000, ~9 MB of JSON) and read it a byte a
 * second through a small receive buffer: the daemon streams it a job at a time, so they hold a
 * cursor and a piece each, not the page (its RSS grows by less than 100 MB), and --send-timeout
 * closes every one of them. */
#define _GNU_SOURCE /* POLLRDHUP */
#include <errno.h>
#include <poll.h>
#include <sqlite3.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "testlib.h"
#include "testlib_http.h"

#define N_JOBS 1000
#define N_READERS 200
#define SEND_TIMEOUT 10
#define RSS_BOUND_KIB (100L * 1024)

static rg_test_daemon g_d;

/* N_JOBS - 1 copies of job 1 and its result (a theory job's document, ~9 kB each), written into
 * the daemon's database beside it (WAL: the daemon keeps running). */
static int clone_jobs(void)
{
    sqlite3 *db;
    if (sqlite3_open(g_d.db, &db) != SQLITE_OK)
        return 0;
    sqlite3_busy_timeout(db, 10000);
    char sql[1024];
    snprintf(sql, sizeof sql,
             "BEGIN; WITH RECURSIVE n(k) AS (SELECT 2 UNION ALL SELECT k+1 FROM n WHERE k<%d) "
             "INSERT INTO jobs (id, kind, params, engine_version, cache_key, alpha, beta, kappa, "
             "state, progress, created_at, params_doc) SELECT k, kind, params, engine_version, "
             "cache_key || ' copy ' || k, alpha, beta, kappa, state, progress, created_at, "
             "params_doc FROM jobs, n WHERE id=1; INSERT INTO results (job_id, document, "
             "stored_at) SELECT j.id, r.document, r.stored_at FROM jobs j, results r WHERE "
             "r.job_id=1 AND j.id>1; COMMIT;", N_JOBS);
    char *e = NULL;
    int ok = sqlite3_exec(db, sql, NULL, NULL, &e) == SQLITE_OK;
    if (!ok)
        fprintf(stderr, "clone: %s\n", e ? e : "?");
    sqlite3_free(e);
    sqlite3_close(db);
    return ok;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_http_slow BUILD_DIR\n");
        return 2;
    }
    if (rg_test_raise_nofile() < N_READERS + 64)
        return rg_test_skip("the open-files limit is under 264");
    /* Under ASan the daemon's RSS includes the quarantine of freed memory (256 MiB by default),
     * which streaming a page a job at a time churns through: kept small, the RSS measures what
     * the daemon holds. */
    const char *asan = getenv("ASAN_OPTIONS");
    char asan_opts[512];
    snprintf(asan_opts, sizeof asan_opts, "%s%squarantine_size_mb=4", asan ? asan : "",
             asan && *asan ? ":" : "");
    setenv("ASAN_OPTIONS", asan_opts, 1);
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_slow.XXXXXX") || !rg_test_daemon_pick_port(&g_d))
        return rg_test_skip("no temporary directory or free port");
    int port = atoi(strrchr(g_d.listen, ':') + 1);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    CURL *h = curl_easy_init();
    char send_timeout[16];
    snprintf(send_timeout, sizeof send_timeout, "%d", SEND_TIMEOUT);
    g_d.extra[0] = "--send-timeout";
    g_d.extra[1] = send_timeout;
    if (!CHECK(rg_test_daemon_start(&g_d, h, 60), "the daemon starts (log in %s)", g_d.dir))
        return rg_test_done();
    long st;
    json_t *j = rg_test_http_json(h, g_d.base, "POST", "/v1/jobs",
                                  "{\"kind\":\"theory\",\"alpha\":0.8,\"beta\":0}", &st);
    json_decref(j);
    int done = 0;
    for (double t0 = rg_test_now(); !done && rg_test_now() - t0 < 120; rg_test_nap(0.1)) {
        j = rg_test_http_json(h, g_d.base, "GET", "/v1/jobs/1", NULL, &st);
        done = strcmp(json_string_value(json_object_get(j, "state")) ?: "", "succeeded") == 0;
        json_decref(j);
    }
    if (!CHECK(done && clone_jobs(), "a theory job, and %d copies of it in the store", N_JOBS - 1))
        return rg_test_done();
    static const char path[] = "/v1/curves?kind=theory&limit=1000";
    char *page;
    st = rg_test_http(h, g_d.base, "GET", path, NULL, &page);
    size_t page_len = page ? strlen(page) : 0;
    j = page ? json_loads(page, 0, NULL) : NULL;
    size_t got = json_array_size(json_object_get(j, "curves"));
    CHECK(st == 200 && got > 100, "a fast reader gets the page (%ld: %zu jobs, %zu bytes; it "
          "ends at 8 MiB of documents read)", st, got, page_len);
    json_decref(j);
    free(page);
    long rss0 = rg_test_rss_kib(g_d.pid);

    int fds[N_READERS];
    double closed_at[N_READERS];
    char req[256];
    int rl_len = snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", path);
    int opened = 0;
    for (int i = 0; i < N_READERS; i++) {
        char src[16]; /* 20 from each address: under --max-connections-per-ip */
        snprintf(src, sizeof src, "127.0.0.%d", 2 + i % 10);
        fds[i] = rg_test_tcp(port, src, 4096, 0);
        closed_at[i] = 0;
        if (fds[i] >= 0 && send(fds[i], req, (size_t)rl_len, MSG_NOSIGNAL) == rl_len)
            opened++;
    }
    double t0 = rg_test_now();
    CHECK(opened == N_READERS, "%d slow readers ask for the page (%d)", N_READERS, opened);
    long peak = rss0;
    int left = opened;
    /* A byte a second from each, until the daemon closes them (or twice the deadline). */
    while (left > 0 && rg_test_now() - t0 < 3 * SEND_TIMEOUT + 20) {
        for (int i = 0; i < N_READERS; i++) {
            if (fds[i] < 0 || closed_at[i] > 0)
                continue;
            /* Closed: reset (the daemon drops what it had queued) or ended. */
            struct pollfd p = {fds[i], POLLIN | POLLRDHUP, 0};
            poll(&p, 1, 0);
            char c;
            ssize_t n = p.revents & (POLLHUP | POLLERR | POLLRDHUP) ? 0 : recv(fds[i], &c, 1, MSG_DONTWAIT);
            if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
                closed_at[i] = rg_test_now() - t0;
                left--;
            }
        }
        long rss = rg_test_rss_kib(g_d.pid);
        peak = rss > peak ? rss : peak;
        rg_test_nap(1.0);
    }
    double last = 0;
    for (int i = 0; i < N_READERS; i++) {
        if (closed_at[i] > last)
            last = closed_at[i];
        if (fds[i] >= 0)
            close(fds[i]);
    }
    rg_test_nap(1.0);
    long rss1 = rg_test_rss_kib(g_d.pid);
    printf("slow readers: RSS %ld MiB before, %ld MiB at most while %d read a byte a second "
           "(+%ld MiB), %ld MiB after; %d of %d closed by the daemon, the last %.1f s after "
           "asking (--send-timeout %d)\n", rss0 / 1024, peak / 1024, opened, (peak - rss0) / 1024,
           rss1 / 1024, opened - left, opened, last, SEND_TIMEOUT);
    CHECK(rss0 > 0 && peak - rss0 < RSS_BOUND_KIB, "the daemon's RSS grows by less than 100 MB "
          "(%ld KiB)", peak - rss0);
    CHECK(left == 0, "every slow reader is closed by the send deadline (%d left open)", left);
    CHECK(rss1 - rss0 < RSS_BOUND_KIB, "and the memory is not held after (%ld KiB)", rss1 - rss0);
    st = rg_test_http(h, g_d.base, "GET", "/healthz", NULL, &page);
    CHECK(st == 200, "the daemon answers after (%ld)", st);
    free(page);
    return rg_test_daemon_finish(&g_d, h);
}
