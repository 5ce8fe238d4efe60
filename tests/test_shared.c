/* test_shared.c — a daemon a lab can share, tried from outside (black box, loopback only):
 * listening rules, accounts and roles, quotas, strict requests, identical sweeps, bounded
 * listings, trickling connections, TLS, the clean-up command. Usage: test_shared BUILD_DIR. */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "testlib.h"
#include "testlib_http.h"

static rg_test_daemon g_d;
static CURL *g_h;
static char g_build[600];

/* ---- helpers ---- */

static long req(const char *method, const char *path, const char *body, const char *token,
                char **out)
{
    rg_test_req o = {0};
    o.token = token;
    return rg_test_http_ex(g_h, g_d.base, method, path, body, &o, out);
}

static json_t *req_json(const char *method, const char *path, const char *body,
                        const char *token, long *status)
{
    char *text;
    *status = req(method, path, body, token, &text);
    json_t *j = json_loads(text, 0, NULL);
    free(text);
    return j;
}

static const char *err_field(json_t *j)
{
    const char *f = json_string_value(json_object_get(json_object_get(j, "error"), "field"));
    return f ? f : "(none)";
}

/* Runs roughgasd with args (its stdout into out, up to size), returns the exit status. */
static int run_roughgasd(const char *args, char *out, size_t size)
{
    char cmd[1500];
    snprintf(cmd, sizeof cmd, "'%s' %s 2>>'%s/admin.log'", g_d.bin, args, g_d.dir);
    FILE *p = popen(cmd, "r");
    if (p == NULL)
        return -1;
    size_t n = out ? fread(out, 1, size - 1, p) : 0;
    if (out) {
        out[n] = '\0';
        char *nl = strchr(out, '\n');
        if (nl)
            *nl = '\0';
    }
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* A user and their token (printed once by `roughgasd user add`). */
static int add_user(const char *name, const char *role, char token[80])
{
    char args[900];
    snprintf(args, sizeof args, "user add %s --role %s --db '%s'", name, role, g_d.db);
    int rc = run_roughgasd(args, token, 80);
    return rc == 0 && strncmp(token, "rg_", 3) == 0 && strlen(token) == 67;
}

static int start(const char *const *extra)
{
    memset(g_d.extra, 0, sizeof g_d.extra);
    for (int i = 0; extra && extra[i] && i < 20; i++)
        g_d.extra[i] = extra[i];
    for (int attempt = 0; attempt < 3; attempt++)
        if (rg_test_daemon_pick_port(&g_d) && rg_test_daemon_start(&g_d, g_h, 20))
            return 1;
    return 0;
}

static long long count_jobs(const char *token)
{
    long st;
    json_t *j = req_json("GET", "/v1/jobs?limit=1000", NULL, token, &st);
    long long n = st == 200 ? (long long)json_array_size(json_object_get(j, "jobs")) : -1;
    json_decref(j);
    return n;
}

/* VmRSS of pid in MiB (-1 when unknown). */
static double rss_mib(pid_t pid)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    double kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0)
            kb = strtod(line + 6, NULL);
    if (f)
        fclose(f);
    return kb < 0 ? -1 : kb / 1024.0;
}

/* ---- listening ---- */

static void t_listen_rules(void)
{
    /* Beyond loopback without accounts: refused, and the database is not even created. */
    char db[700], args[1200];
    snprintf(db, sizeof db, "%s/public.db", g_d.dir);
    snprintf(args, sizeof args, "--db '%s' --listen 0.0.0.0:0", db);
    int rc = run_roughgasd(args, NULL, 0);
    CHECK(rc == 1, "a non-loopback --listen without accounts is refused (exit %d)", rc);
    CHECK(access(db, F_OK) != 0, "... before the database is created");
    char cmd[1500];
    snprintf(cmd, sizeof cmd, "grep -q 'not a loopback address' '%s/admin.log'", g_d.dir);
    CHECK(system(cmd) == 0, "... saying why (not a loopback address, --no-auth)");

    /* A port in use: said in the daemon's words, before the database is touched. */
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    socklen_t len = sizeof a;
    if (fd >= 0 && bind(fd, (struct sockaddr *)&a, sizeof a) == 0 && listen(fd, 1) == 0 &&
        getsockname(fd, (struct sockaddr *)&a, &len) == 0) {
        snprintf(db, sizeof db, "%s/busy.db", g_d.dir);
        snprintf(args, sizeof args, "--db '%s' --listen 127.0.0.1:%d", db, ntohs(a.sin_port));
        rc = run_roughgasd(args, NULL, 0);
        CHECK(rc == 1, "a port in use: exit 1 (%d)", rc);
        CHECK(access(db, F_OK) != 0, "... and no database created");
        snprintf(cmd, sizeof cmd, "grep -q 'cannot listen on 127.0.0.1:%d: Address already in use' "
                                  "'%s/admin.log'", ntohs(a.sin_port), g_d.dir);
        CHECK(system(cmd) == 0, "... 'cannot listen on …: Address already in use'");
    }
    if (fd >= 0)
        close(fd);

    /* IPv6: a bracketed address. */
    int s6 = socket(AF_INET6, SOCK_STREAM, 0);
    struct sockaddr_in6 a6 = {.sin6_family = AF_INET6, .sin6_addr = IN6ADDR_LOOPBACK_INIT};
    socklen_t l6 = sizeof a6;
    int v6 = s6 >= 0 && bind(s6, (struct sockaddr *)&a6, sizeof a6) == 0 &&
             getsockname(s6, (struct sockaddr *)&a6, &l6) == 0;
    int port6 = v6 ? ntohs(a6.sin6_port) : 0;
    if (s6 >= 0)
        close(s6);
    if (!v6) {
        printf("note: no IPv6 loopback on this machine: the [::1] listen check did not run\n");
        return;
    }
    rg_test_daemon d6 = g_d;
    snprintf(d6.listen, sizeof d6.listen, "[::1]:%d", port6);
    snprintf(d6.base, sizeof d6.base, "http://[::1]:%d", port6);
    snprintf(d6.db, sizeof d6.db, "%s/v6.db", g_d.dir);
    memset(d6.extra, 0, sizeof d6.extra);
    int up = rg_test_daemon_start(&d6, g_h, 20);
    CHECK(up, "roughgasd --listen [::1]:%d answers /healthz over IPv6", port6);
    if (up) {
        char *b;
        long st = rg_test_http(g_h, d6.base, "GET", "/v1/jobs", NULL, &b);
        CHECK(st == 200, "... and the API (%ld)", st);
        free(b);
        rg_test_daemon_stop(&d6, SIGTERM, 30);
    }
}

/* ---- strict requests (a daemon without accounts, on loopback) ---- */

static void t_strict(void)
{
    static const struct {
        const char *method, *path, *body;
        long status;
        const char *field;
    } cases[] = {
        {"GET", "/v1/jobs/1/result/x/y/z", NULL, 404, "path"},
        {"GET", "/v1/jobs/1/curves/x", NULL, 404, "path"},
        {"GET", "/v1/jobs%2f1", NULL, 400, "path"},
        {"GET", "/v1/jobs%2F1/result", NULL, 400, "path"},
        {"GET", "/v1/jobs/1%00", NULL, 400, "path"},
        {"GET", "/v1/jobs?kind=dsmc%00x", NULL, 400, "path"},
        {"GET", "/v1/jobs?alpha=0.9&bogus=1", NULL, 400, "bogus"},
        {"GET", "/v1/jobs/1?format=csv", NULL, 400, "format"},
        {"GET", "/healthz?x=1", NULL, 400, "x"},
        {"GET", "/v1/curves?quantity=a02&limit=5&after=0&colour=red", NULL, 400, "colour"},
        {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":1e-400,\"beta\":0}", 400, "alpha"},
        {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-1e400}", 400, "beta"},
        {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":4e-320}", 400,
         "kappa"},
        {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":[0,1e-999]}", 400,
         "beta"},
        {"POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"label\":7}", 400,
         "label"},
        {"POST", "/v1/sweeps", "{\"kind\":\"theory\",\"alpha\":{\"from\":0.1,\"to\":1,\"step\":0.001},"
                               "\"beta\":0,\"samples\":5000}", 400, "samples"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        long st;
        json_t *j = req_json(cases[i].method, cases[i].path, cases[i].body, NULL, &st);
        CHECK(st == cases[i].status && strcmp(err_field(j), cases[i].field) == 0,
              "%s %s: %ld naming \"%s\" (expected %ld, \"%s\")", cases[i].method, cases[i].path,
              st, err_field(j), cases[i].status, cases[i].field);
        json_decref(j);
    }
    /* 0 written as 0e-999 is a zero, not an underflow. */
    long st;
    json_t *j = req_json("POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0e-999}",
                         NULL, &st);
    CHECK(st == 201 || st == 200, "beta 0e-999 is 0: accepted (%ld)", st);
    json_decref(j);

    /* 415: a body that is not application/json (a browser form, or curl -d without -H). */
    rg_test_req o = {0};
    o.no_content_type = 1;
    o.headers[0] = "Content-Type: application/x-www-form-urlencoded";
    char *b;
    st = rg_test_http_ex(g_h, g_d.base, "POST", "/v1/jobs",
                         "{\"kind\":\"theory\",\"alpha\":0.8,\"beta\":0}", &o, &b);
    j = json_loads(b, 0, NULL);
    free(b);
    CHECK(st == 415 && strcmp(err_field(j), "Content-Type") == 0, "form-encoded body: 415 (%ld)",
          st);
    json_decref(j);
    o.headers[0] = "Content-Type: application/json; charset=utf-8";
    st = rg_test_http_ex(g_h, g_d.base, "POST", "/v1/jobs",
                         "{\"kind\":\"theory\",\"alpha\":0.8,\"beta\":0}", &o, &b);
    free(b);
    CHECK(st == 201 || st == 200, "application/json; charset=utf-8 is JSON (%ld)", st);

    /* DNS rebinding and cross-site requests: a foreign Host, a foreign Origin. */
    memset(&o, 0, sizeof o);
    o.headers[0] = "Host: attacker.example:8080";
    st = rg_test_http_ex(g_h, g_d.base, "GET", "/v1/jobs", NULL, &o, &b);
    free(b);
    CHECK(st == 403, "Host attacker.example: 403 (%ld)", st);
    o.headers[0] = "Origin: http://attacker.example";
    st = rg_test_http_ex(g_h, g_d.base, "POST", "/v1/jobs",
                         "{\"kind\":\"theory\",\"alpha\":0.7,\"beta\":0}", &o, &b);
    free(b);
    CHECK(st == 403, "a cross-site POST (Origin attacker.example): 403 (%ld)", st);
    char origin[128];
    snprintf(origin, sizeof origin, "Origin: %s", g_d.base);
    o.headers[0] = origin;
    st = rg_test_http_ex(g_h, g_d.base, "GET", "/v1/jobs", NULL, &o, &b);
    free(b);
    CHECK(st == 200, "the daemon's own page (Origin %s): 200 (%ld)", g_d.base, st);

    /* A body declared over 64 MiB: 413 at once, without reading it. */
    memset(&o, 0, sizeof o);
    o.headers[0] = "Content-Length: 70000000";
    o.timeout = 10;
    st = rg_test_http_ex(g_h, g_d.base, "POST", "/v1/jobs", "{}", &o, &b);
    free(b);
    CHECK(st == 413, "Content-Length 70 MB: 413 (%ld)", st);
}

/* ---- sweeps: identical ones, listing, labels; bounded curve listings ---- */

static void t_sweeps_and_listings(void)
{
    const char *sw = "{\"kind\":\"theory\",\"alpha\":[0.7,0.9],\"beta\":{\"from\":-0.5,\"to\":0.5,"
                     "\"step\":0.5},\"samples\":3000,\"label\":\"fig3\"}";
    const char *same = "{\"beta\":[-0.5,0.0,0.5],\"alpha\":[0.70,0.90],\"kind\":\"theory\","
                       "\"samples\":3000}";
    long st1, st2;
    json_t *a = req_json("POST", "/v1/sweeps", sw, NULL, &st1);
    long long id1 = json_integer_value(json_object_get(a, "id"));
    long long before = count_jobs(NULL);
    json_t *b = req_json("POST", "/v1/sweeps", same, NULL, &st2);
    long long id2 = json_integer_value(json_object_get(b, "id"));
    CHECK(st1 == 201 && id1 > 0, "a sweep: 201 (%ld)", st1);
    CHECK(st2 == 200 && id2 == id1 && json_is_true(json_object_get(b, "existing")),
          "the identical sweep (spelt differently) is the same sweep: 200, id %lld = %lld", id2,
          id1);
    CHECK(count_jobs(NULL) == before, "... and submits nothing new");
    CHECK(strcmp(json_string_value(json_object_get(a, "label")) ?: "", "fig3") == 0,
          "the sweep keeps its label");
    json_decref(a);
    json_decref(b);
    long st;
    json_t *l = req_json("GET", "/v1/sweeps?label=fig3", NULL, NULL, &st);
    json_t *arr = json_object_get(l, "sweeps");
    CHECK(st == 200 && json_array_size(arr) == 1 &&
              json_integer_value(json_object_get(json_array_get(arr, 0), "id")) == id1,
          "GET /v1/sweeps?label=fig3 finds it (%ld, %zu)", st, json_array_size(arr));
    json_decref(l);
    l = req_json("GET", "/v1/sweeps?label=other", NULL, NULL, &st);
    CHECK(st == 200 && json_array_size(json_object_get(l, "sweeps")) == 0, "... and not for another label");
    json_decref(l);

    /* A bigger store: 60 theory jobs of 3000 samples (about 0.35 MB of document each). */
    const char *big = "{\"kind\":\"theory\",\"alpha\":{\"from\":0.5,\"to\":0.99,\"step\":0.05},"
                      "\"beta\":{\"from\":-0.6,\"to\":0.9,\"step\":0.3},\"samples\":3000}";
    json_t *s = req_json("POST", "/v1/sweeps", big, NULL, &st);
    long long sid = json_integer_value(json_object_get(s, "id"));
    int n_big = (int)json_integer_value(json_object_get(s, "points_total"));
    json_decref(s);
    CHECK(st == 201 && n_big == 60, "a 60-point sweep (%ld, %d points)", st, n_big);
    char path[128];
    snprintf(path, sizeof path, "/v1/sweeps/%lld", sid);
    const char *state = "";
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 240;) {
        s = req_json("GET", path, NULL, NULL, &st);
        state = json_string_value(json_object_get(s, "state"));
        int done = state && strcmp(state, "running") != 0;
        json_decref(s);
        if (done)
            break;
        rg_test_nap(0.5);
    }
    /* Every page of /v1/curves stops at the byte cap, whatever limit asks; following "next"
     * visits every job once; the daemon's memory does not grow with the store. */
    double rss0 = rss_mib(g_d.pid);
    int pages = 0, jobs = 0, ordered = 1;
    long long after = 0, last = 0;
    for (;;) {
        snprintf(path, sizeof path, "/v1/curves?kind=theory&limit=1000&after=%lld", after);
        char *text;
        st = req("GET", path, NULL, NULL, &text);
        size_t bytes = strlen(text);
        json_t *p = json_loads(text, 0, NULL);
        free(text);
        if (!CHECK(st == 200 && p, "curves page %d: 200 (%ld)", pages, st)) {
            json_decref(p);
            break;
        }
        CHECK(bytes < 16u << 20, "page %d is %zu bytes (< 16 MiB)", pages, bytes);
        size_t i;
        json_t *c;
        json_array_foreach(json_object_get(p, "curves"), i, c) {
            long long id = json_integer_value(json_object_get(c, "job"));
            ordered &= id > last;
            last = id;
            jobs++;
        }
        pages++;
        json_t *next = json_object_get(p, "next");
        after = json_is_integer(next) ? json_integer_value(next) : 0;
        json_decref(p);
        if (after == 0 || pages > 100)
            break;
    }
    double rss1 = rss_mib(g_d.pid);
    long long total = 0;
    l = req_json("GET", "/v1/jobs?kind=theory&status=succeeded&limit=1000", NULL, NULL, &st);
    total = (long long)json_array_size(json_object_get(l, "jobs"));
    json_decref(l);
    CHECK(pages >= 2, "limit=1000 over %lld jobs came in %d pages (byte cap)", total, pages);
    CHECK(jobs == total && ordered, "following next visits all %lld jobs once, in order (%d)",
          total, jobs);
    printf("daemon resident memory: %.0f MiB before the listing, %.0f MiB after\n", rss0, rss1);
    /* The bound: what a few pages of at most 8 MiB of documents take, not the store's size. */
    CHECK(rss0 > 0 && rss1 - rss0 < 150, "listing a %d-job store grew the daemon by %.0f MiB "
          "(< 150; ASan build)", jobs, rss1 - rss0);
}

/* ---- trickling connections ---- */

typedef struct {
    int n;
    int *fd;
    atomic_int stop;
} trickle;

static void *trickler(void *arg)
{
    trickle *t = arg;
    while (!atomic_load(&t->stop)) {
        for (int i = 0; i < t->n; i++)
            if (t->fd[i] >= 0 && send(t->fd[i], "X", 1, MSG_NOSIGNAL | MSG_DONTWAIT) < 0 &&
                errno != EAGAIN) {
                close(t->fd[i]);
                t->fd[i] = -1;
            }
        for (int k = 0; k < 10 && !atomic_load(&t->stop); k++)
            rg_test_nap(0.1);
    }
    return NULL;
}

static void t_slow_sockets(void)
{
    enum { WANT = 1000, ADDRS = 8 };
    struct rlimit rl;
    getrlimit(RLIMIT_NOFILE, &rl);
    if (rl.rlim_cur < WANT + 200 && rl.rlim_max >= WANT + 200) {
        rl.rlim_cur = WANT + 200;
        setrlimit(RLIMIT_NOFILE, &rl);
        getrlimit(RLIMIT_NOFILE, &rl);
    }
    int n = rl.rlim_cur >= WANT + 200 ? WANT : (int)rl.rlim_cur - 200;
    if (n < 100) {
        printf("note: open files limit %llu: the slow-socket check did not run\n",
               (unsigned long long)rl.rlim_cur);
        return;
    }
    int port = atoi(strrchr(g_d.listen, ':') + 1);
    trickle t = {n, calloc((size_t)n, sizeof(int)), 0};
    int connected = 0;
    for (int i = 0; i < n; i++) {
        /* from 127.0.0.2 … 127.0.0.9: several addresses, none of them the checks' 127.0.0.1 */
        int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
        struct sockaddr_in src = {.sin_family = AF_INET,
                                  .sin_addr.s_addr = htonl(0x7f000002u + (unsigned)(i % ADDRS))};
        struct sockaddr_in dst = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port),
                                  .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
        struct pollfd pf = {fd, POLLOUT, 0};
        int err = 0;
        socklen_t el = sizeof err;
        if (fd < 0 || bind(fd, (struct sockaddr *)&src, sizeof src) != 0 ||
            (connect(fd, (struct sockaddr *)&dst, sizeof dst) != 0 &&
             (errno != EINPROGRESS || poll(&pf, 1, 1000) != 1 ||
              getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &el) != 0 || err != 0))) {
            if (fd >= 0)
                close(fd);
            t.fd[i] = -1;
            continue;
        }
        send(fd, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n", 40, MSG_NOSIGNAL);
        t.fd[i] = fd;
        connected++;
    }
    pthread_t th;
    pthread_create(&th, NULL, trickler, &t);
    /* While they trickle (one byte a second each), the others are served. */
    int health_ok = 0, status_ok = 0, tries = 0;
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 8; tries++) {
        rg_test_req o = {0};
        o.timeout = 5;
        char *b;
        health_ok += rg_test_http_ex(g_h, g_d.base, "GET", "/healthz", NULL, &o, &b) == 200;
        free(b);
        status_ok += rg_test_http_ex(g_h, g_d.base, "GET", "/v1/jobs/1", NULL, &o, &b) == 200;
        free(b);
        rg_test_nap(0.5);
    }
    atomic_store(&t.stop, 1);
    pthread_join(th, NULL);
    /* Past --request-timeout (3 s), every connection still trickling was shut down. */
    int open_left = 0;
    for (int i = 0; i < n; i++)
        if (t.fd[i] >= 0) {
            char c;
            ssize_t r = recv(t.fd[i], &c, 1, MSG_DONTWAIT);
            open_left += r < 0 && errno == EAGAIN; /* nothing read and not closed */
            close(t.fd[i]);
        }
    free(t.fd);
    printf("%d slow sockets from %d addresses (%d connected); /healthz %d/%d and a job's status "
           "%d/%d answered meanwhile; %d still open after 8 s\n",
           n, ADDRS, connected, health_ok, tries, status_ok, tries, open_left);
    CHECK(health_ok == tries, "/healthz answered every time (%d/%d) while %d sockets trickled",
          health_ok, tries, n);
    CHECK(status_ok == tries, "a job's status answered every time (%d/%d)", status_ok, tries);
    CHECK(open_left == 0, "every trickling connection was closed at its deadline (%d open)",
          open_left);
    char *m;
    req("GET", "/metrics", NULL, NULL, &m);
    const char *r = strstr(m, "\nroughgas_http_connections_reaped_total ");
    long long reaped = r ? atoll(r + 40) : -1;
    CHECK(reaped > 0, "/metrics counts the reaped connections (%lld)", reaped);
    free(m);
}

/* ---- accounts, roles, quotas ---- */

static void t_accounts(void)
{
    char reader[80], alice[80], bob[80], admin[80];
    int ok = add_user("rob", "reader", reader) && add_user("alice", "member", alice) &&
             add_user("bob", "member", bob) && add_user("root", "admin", admin);
    if (!CHECK(ok, "roughgasd user add prints a token for each role"))
        return;
    char args[900], dup[80];
    snprintf(args, sizeof args, "user add alice --role admin --db '%s'", g_d.db);
    CHECK(run_roughgasd(args, dup, sizeof dup) == 2, "a second alice is refused");
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "sqlite3 '%s' \"SELECT count(*) FROM users WHERE token_hash LIKE "
                              "'%%%s%%'\" | grep -qx 0", g_d.db, alice + 3);
    CHECK(system(cmd) == 0, "the store holds no token, only its hash");

    /* The daemon picks the accounts up at once: tokens are now required. */
    long st;
    char *b, *hdrs = NULL;
    rg_test_req o = {0};
    o.headers_out = &hdrs;
    st = rg_test_http_ex(g_h, g_d.base, "GET", "/v1/jobs", NULL, &o, &b);
    free(b);
    CHECK(st == 401 && hdrs && strstr(hdrs, "WWW-Authenticate: Bearer"),
          "no token: 401 with WWW-Authenticate (%ld)", st);
    free(hdrs);
    json_t *j = req_json("GET", "/v1/jobs", NULL,
                         "rg_0000000000000000000000000000000000000000000000000000000000000000", &st);
    CHECK(st == 401, "an unknown token: 401 (%ld)", st);
    json_decref(j);
    CHECK(req("GET", "/healthz", NULL, NULL, &b) == 200, "/healthz needs no token");
    free(b);
    /* No spelling of an API path passes for a public one. */
    static const char *const spellings[] = {"//v1/jobs", "/v1/jobs/", "///v1/sweeps", "//metrics",
                                            "//v1/jobs/1/result"};
    for (size_t k = 0; k < sizeof spellings / sizeof spellings[0]; k++) {
        st = req("GET", spellings[k], NULL, NULL, &b);
        CHECK(st == 401, "GET %s without a token: 401 (%ld)", spellings[k], st);
        free(b);
    }
    st = req("GET", "/v1//jobs", NULL, NULL, &b); /* an empty segment is no route */
    CHECK(st == 404, "GET /v1//jobs: 404 (%ld)", st);
    free(b);
    st = req("POST", "//v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.61,\"beta\":0}", NULL, &b);
    CHECK(st == 401, "POST //v1/jobs without a token: 401 (%ld)", st);
    free(b);

    /* reader: reads, cannot submit. */
    CHECK(req("GET", "/v1/jobs", NULL, reader, &b) == 200, "reader: GET /v1/jobs 200");
    free(b);
    j = req_json("POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.6,\"beta\":0}", reader, &st);
    CHECK(st == 403, "reader cannot submit: 403 (%ld)", st);
    json_decref(j);

    /* alice submits a long DSMC job and a theory job, with labels. */
    const char *slow = "{\"kind\":\"dsmc\",\"alpha\":0.8,\"beta\":0.2,\"particles\":20000,"
                       "\"replicas\":2,\"collisions\":3000,\"label\":\"long run\"}";
    j = req_json("POST", "/v1/jobs", slow, alice, &st);
    long long slow_id = json_integer_value(json_object_get(j, "id"));
    CHECK(st == 201 && strcmp(json_string_value(json_object_get(j, "user")) ?: "", "alice") == 0 &&
              strcmp(json_string_value(json_object_get(j, "label")) ?: "", "long run") == 0,
          "alice submits: 201, user alice, label kept (%ld)", st);
    json_decref(j);
    j = req_json("POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.65,\"beta\":0.1}", alice, &st);
    long long th_id = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    /* bob asks for the same theory job: a cache hit, shared, still alice's. */
    j = req_json("POST", "/v1/jobs", "{\"kind\":\"theory\",\"alpha\":0.65,\"beta\":0.1}", bob, &st);
    CHECK((st == 200 || st == 201) && json_integer_value(json_object_get(j, "id")) == th_id &&
              strcmp(json_string_value(json_object_get(j, "user")) ?: "", "alice") == 0,
          "bob's identical job is alice's (the cache shares it)");
    json_decref(j);
    /* bob cannot cancel alice's job; an admin can. */
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld", slow_id);
    j = req_json("DELETE", path, NULL, bob, &st);
    CHECK(st == 403 && strcmp(err_field(j), "id") == 0, "bob cannot cancel alice's job: 403 (%ld)",
          st);
    json_decref(j);
    j = req_json("GET", path, NULL, reader, &st);
    CHECK(!json_is_true(json_object_get(j, "cancel_requested")) &&
              strcmp(json_string_value(json_object_get(j, "state")) ?: "", "cancelled") != 0,
          "... and it was not cancelled");
    json_decref(j);
    j = req_json("DELETE", path, NULL, reader, &st);
    CHECK(st == 403, "a reader cannot cancel: 403 (%ld)", st);
    json_decref(j);
    j = req_json("DELETE", path, NULL, admin, &st);
    CHECK(st == 200 || st == 202, "an admin cancels it (%ld)", st);
    json_decref(j);
    /* alice cancels her own. */
    j = req_json("POST", "/v1/jobs", "{\"kind\":\"dsmc\",\"alpha\":0.8,\"beta\":0.3,"
                                     "\"particles\":20000,\"replicas\":2,\"collisions\":3000}",
                 alice, &st);
    long long own = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    snprintf(path, sizeof path, "/v1/jobs/%lld", own);
    j = req_json("DELETE", path, NULL, alice, &st);
    CHECK(st == 200 || st == 202, "alice cancels her own job (%ld)", st);
    json_decref(j);
    /* ?user= */
    j = req_json("GET", "/v1/jobs?user=alice&limit=1000", NULL, reader, &st);
    size_t i, mine = 0, others = 0;
    json_t *job;
    json_array_foreach(json_object_get(j, "jobs"), i, job) {
        const char *u = json_string_value(json_object_get(job, "user"));
        mine += u && strcmp(u, "alice") == 0;
        others += !u || strcmp(u, "alice") != 0;
    }
    CHECK(st == 200 && mine == 3 && others == 0, "GET /v1/jobs?user=alice: her 3 jobs only (%zu, %zu)",
          mine, others);
    json_decref(j);
    j = req_json("GET", "/v1/jobs?label=long%20run", NULL, reader, &st);
    CHECK(st == 200 && json_array_size(json_object_get(j, "jobs")) == 1, "?label= finds one job");
    json_decref(j);

    /* Quota (--user-quota 600 core-seconds): a job estimated past it is refused with 429 and
     * Retry-After, nothing stored; an admin is not capped by it. */
    long long n0 = count_jobs(reader);
    const char *huge = "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1000000,"
                       "\"replicas\":8,\"collisions\":1000}";
    hdrs = NULL;
    memset(&o, 0, sizeof o);
    o.token = bob;
    o.headers_out = &hdrs;
    st = rg_test_http_ex(g_h, g_d.base, "POST", "/v1/jobs", huge, &o, &b);
    j = json_loads(b, 0, NULL);
    free(b);
    CHECK(st == 429 && strcmp(err_field(j), "user") == 0 && hdrs && strstr(hdrs, "Retry-After: "),
          "bob's job over his quota: 429 naming user, with Retry-After (%ld)", st);
    json_decref(j);
    free(hdrs);
    CHECK(count_jobs(reader) == n0, "... and nothing stored");
    /* The queue cap (--max-queued 100): a sweep that would queue more is refused whole. */
    const char *wide = "{\"kind\":\"theory\",\"alpha\":{\"from\":0.1,\"to\":0.99,\"step\":0.005},"
                       "\"beta\":0.25}";
    j = req_json("POST", "/v1/sweeps", wide, admin, &st);
    CHECK(st == 429 && strcmp(err_field(j), "queue") == 0,
          "a sweep of 179 new jobs over the queue cap of 100: 429 naming queue (%ld)", st);
    json_decref(j);
    CHECK(count_jobs(reader) == n0, "... and nothing stored");
    j = req_json("GET", "/v1/sweeps", NULL, reader, &st);
    CHECK(st == 200, "GET /v1/sweeps with a reader token (%ld)", st);
    json_decref(j);

    /* The clean-up: cancelled jobs older than 0 days go; the others stay. The running job that
     * the admin cancelled ends within a second or so. */
    snprintf(path, sizeof path, "/v1/jobs/%lld", slow_id);
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 60; rg_test_nap(0.2)) {
        j = req_json("GET", path, NULL, reader, &st);
        int ended = strcmp(json_string_value(json_object_get(j, "state")) ?: "", "cancelled") == 0;
        json_decref(j);
        if (ended)
            break;
    }
    snprintf(args, sizeof args, "clean --older-than 0 --db '%s'", g_d.db);
    char out[200];
    CHECK(run_roughgasd(args, out, sizeof out) == 0 && strncmp(out, "2 ", 2) == 0,
          "roughgasd clean --older-than 0 deletes the 2 cancelled jobs (\"%s\")", out);
    snprintf(path, sizeof path, "/v1/jobs/%lld", own);
    CHECK(req("GET", path, NULL, reader, &b) == 404, "the cancelled job is gone");
    free(b);
    snprintf(path, sizeof path, "/v1/jobs/%lld", th_id);
    CHECK(req("GET", path, NULL, reader, &b) == 200, "a succeeded one stays");
    free(b);
}

/* ---- TLS ---- */

static void t_tls(void)
{
    char cmd[1500];
    snprintf(cmd, sizeof cmd, "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=localhost "
                              "-keyout '%s/key.pem' -out '%s/cert.pem' >/dev/null 2>&1",
             g_d.dir, g_d.dir);
    if (system(cmd) != 0) {
        printf("note: openssl cannot make a certificate here: the TLS check did not run\n");
        return;
    }
    char cert[600], key[600];
    snprintf(cert, sizeof cert, "%s/cert.pem", g_d.dir);
    snprintf(key, sizeof key, "%s/key.pem", g_d.dir);
    rg_test_daemon dt = g_d;
    snprintf(dt.db, sizeof dt.db, "%s/tls.db", g_d.dir);
    memset(dt.extra, 0, sizeof dt.extra);
    const char *extra[] = {"--tls-cert", cert, "--tls-key", key, NULL};
    for (int i = 0; extra[i]; i++)
        dt.extra[i] = extra[i];
    rg_test_daemon_pick_port(&dt);
    snprintf(dt.base, sizeof dt.base, "https://127.0.0.1:%s", strrchr(dt.listen, ':') + 1);
    dt.pid = rg_test_daemon_spawn(&dt, dt.db);
    long st = 0;
    rg_test_req o = {0};
    o.insecure_tls = 1;
    o.timeout = 5;
    for (double t0 = rg_test_now(); rg_test_now() - t0 < 20 && st != 200;) {
        char *b;
        st = rg_test_http_ex(g_h, dt.base, "GET", "/healthz", NULL, &o, &b);
        free(b);
        if (st != 200)
            rg_test_nap(0.1);
    }
    CHECK(st == 200, "roughgasd --tls-cert/--tls-key answers over HTTPS (%ld)", st);
    char *b;
    char http_base[80];
    snprintf(http_base, sizeof http_base, "http://127.0.0.1:%s", strrchr(dt.listen, ':') + 1);
    long plain = rg_test_http_ex(g_h, http_base, "GET", "/healthz", NULL, &o, &b);
    free(b);
    CHECK(plain != 200, "... and not over plain HTTP (%ld)", plain);
    rg_test_daemon_stop(&dt, SIGTERM, 30);
}

int main(int argc, char **argv)
{
    if (!CHECK(argc > 1, "usage: test_shared BUILD_DIR"))
        return rg_test_done();
    snprintf(g_build, sizeof g_build, "%s", argv[1]);
    /* The daemons' memory is measured (a bounded curves listing): in an ASan build, freed
     * memory waits in a quarantine of 256 MiB before reuse, so the growth seen depended on how
     * fast the pages were asked for. A 16 MiB quarantine leaves the daemon's own use. */
    const char *asan = getenv("ASAN_OPTIONS");
    char asan_opts[512];
    snprintf(asan_opts, sizeof asan_opts, "%s%squarantine_size_mb=16", asan ? asan : "",
             asan && *asan ? ":" : "");
    setenv("ASAN_OPTIONS", asan_opts, 1);
    rg_test_daemon_init(&g_d, argv[1]);
    if (!CHECK(access(g_d.bin, X_OK) == 0, "the daemon %s is built", g_d.bin) ||
        !CHECK(rg_test_daemon_mkdir(&g_d, "/tmp/rg_shared_XXXXXX"), "mkdtemp"))
        return rg_test_done();
    curl_global_init(CURL_GLOBAL_DEFAULT);
    g_h = curl_easy_init();
    signal(SIGPIPE, SIG_IGN);

    t_listen_rules();
    t_tls();
    const char *extra[] = {"--request-timeout", "3",      "--max-connections-per-ip", "32",
                           "--user-quota",      "600",    "--max-queued",             "100",
                           NULL};
    if (CHECK(start(extra), "roughgasd started (no accounts yet, loopback)")) {
        t_strict();
        t_slow_sockets();
        t_sweeps_and_listings();
        t_accounts();
        rg_test_daemon_stop(&g_d, SIGTERM, 60);
    }
    if (rg_test_failed == 0)
        rg_test_daemon_rmdir(&g_d);
    else
        fprintf(stderr, "kept %s (daemon.log, admin.log)\n", g_d.dir);
    curl_easy_cleanup(g_h);
    curl_global_cleanup();
    return rg_test_done();
}
