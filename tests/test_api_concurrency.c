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
#include <fcntl.h>
#include <jansson.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "testlib.h"

enum { CLIENTS = 64, KEYS = 8 };

static char base_url[64];
static pthread_barrier_t start_line;

typedef struct {
    char *data;
    size_t len;
} membuf;

static size_t keep(char *p, size_t s, size_t n, void *u)
{
    membuf *b = u;
    size_t k = s * n;
    char *d = realloc(b->data, b->len + k + 1);
    if (d == NULL)
        return 0;
    memcpy(d + b->len, p, k);
    b->data = d;
    b->len += k;
    b->data[b->len] = '\0';
    return k;
}

/* One request on handle h; returns the HTTP status (0 when no answer) and the body (malloc'd,
 * NUL-terminated, possibly NULL) in *body. */
static long http(CURL *h, const char *method, const char *path, const char *json, char **body)
{
    char url[512];
    snprintf(url, sizeof url, "%s%s", base_url, path);
    membuf b = {NULL, 0};
    curl_easy_reset(h);
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, 5000L);
    curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, 30000L);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, keep);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &b);
    if (strcmp(method, "GET") != 0)
        curl_easy_setopt(h, CURLOPT_CUSTOMREQUEST, method);
    if (json)
        curl_easy_setopt(h, CURLOPT_POSTFIELDS, json);
    long code = 0;
    if (curl_easy_perform(h) == CURLE_OK)
        curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &code);
    *body = b.data;
    return code;
}

static json_t *http_json(CURL *h, const char *method, const char *path, const char *json,
                         long *code)
{
    char *body = NULL;
    *code = http(h, method, path, json, &body);
    json_t *j = body ? json_loads(body, 0, NULL) : NULL;
    free(body);
    return j;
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
    struct timespec pause = {0, 20 * 1000000L};
    time_t t0 = time(NULL);
    for (int open = KEYS; open > 0 && time(NULL) - t0 < 120;) {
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
            nanosleep(&pause, NULL);
    }
    if (lg->id[0] >= 0) {
        char path[64];
        snprintf(path, sizeof path, "/v1/jobs/%lld/result", lg->id[0]);
        if (http(h, "GET", path, NULL, &lg->result0) != 200) {
            free(lg->result0);
            lg->result0 = NULL;
        }
    }
    curl_easy_cleanup(h);
    return NULL;
}

/* A loopback port that was free a moment ago. */
static int free_port(void)
{
    int s = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    int port = -1;
    if (s >= 0 && bind(s, (struct sockaddr *)&a, sizeof a) == 0 &&
        getsockname(s, (struct sockaddr *)&a, &len) == 0)
        port = ntohs(a.sin_port);
    if (s >= 0)
        close(s);
    return port;
}

/* Starts roughgasd and waits for /healthz; returns its pid, or -1. */
static pid_t start_daemon(const char *bin, const char *dir, int *port_out)
{
    for (int attempt = 0; attempt < 3; attempt++) {
        int port = free_port();
        if (port < 0)
            return -1;
        char listen_at[64], db[512], log[512];
        snprintf(listen_at, sizeof listen_at, "127.0.0.1:%d", port);
        snprintf(db, sizeof db, "%s/rg.db", dir);
        snprintf(log, sizeof log, "%s/daemon.log", dir);
        pid_t pid = fork();
        if (pid < 0)
            return -1;
        if (pid == 0) {
            int fd = open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
            if (fd >= 0) {
                dup2(fd, 1);
                dup2(fd, 2);
            }
            execl(bin, bin, "--db", db, "--listen", listen_at, "--workers", "2", (char *)NULL);
            _exit(127);
        }
        snprintf(base_url, sizeof base_url, "http://127.0.0.1:%d", port);
        CURL *h = curl_easy_init();
        for (int i = 0; i < 200 && h; i++) {
            char *body = NULL;
            long code = http(h, "GET", "/healthz", NULL, &body);
            free(body);
            if (code == 200) {
                curl_easy_cleanup(h);
                *port_out = port;
                return pid;
            }
            int st;
            if (waitpid(pid, &st, WNOHANG) == pid)
                break; /* it died (port taken?): try another port */
            struct timespec ts = {0, 50 * 1000000L};
            nanosleep(&ts, NULL);
        }
        curl_easy_cleanup(h);
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
    }
    return -1;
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
    char bin[512];
    snprintf(bin, sizeof bin, "%s/roughgasd", argv[1]);
    if (!CHECK(access(bin, X_OK) == 0, "the daemon %s is not built (merge the server branch)",
               bin))
        return rg_test_done();
    char dir[] = "/tmp/rg_concurrency_XXXXXX";
    if (!CHECK(mkdtemp(dir) != NULL, "mkdtemp: %s", strerror(errno)))
        return rg_test_done();
    curl_global_init(CURL_GLOBAL_DEFAULT);
    json_object_seed(0);

    int port = 0;
    pid_t pid = start_daemon(bin, dir, &port);
    if (!CHECK(pid > 0, "roughgasd started and answered /healthz")) {
        print_log_tail(dir);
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
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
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
    kill(pid, SIGTERM);
    int st = 0;
    waitpid(pid, &st, 0);
    CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0, "roughgasd exits 0 on SIGTERM (status %d)", st);
    if (rg_test_failed)
        print_log_tail(dir);
    for (int i = 0; i < CLIENTS; i++)
        free(logs[i].result0);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    curl_global_cleanup();
    return rg_test_done();
}
