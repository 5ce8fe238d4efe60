/* bench_http.c — HTTP load on a running roughgasd (it starts nothing itself; see bench_http.sh).
 *
 *   bench_http --server http://127.0.0.1:PORT [--token T] [--workers W (default: /healthz)] [--connections C]
 *              [--requests N] [--submits M] [--duration S] [--particles P] [--collisions X]
 *              [--readers R [--theory-jobs T]]
 *
 * 1. Saturates the workers: submits W long DSMC jobs (fresh seeds, so no cache hit) and waits
 *    until they run.
 * 2. Status load: N requests GET /v1/jobs/{id} over C concurrent keep-alive connections
 *    (curl multi), cycling over those jobs; requests per second and p50/p99/max latency.
 * 3. Cached submissions: M POSTs of a job that already exists (the first DSMC job), counting
 *    the 200 cache-hit answers; submissions per second and latency.
 * 4. Cancels the DSMC jobs so that the daemon is left idle.
 * With --readers R (R > 0) it measures instead whether heavy reads starve the light ones: it
 * stores --theory-jobs T theory jobs (a sweep over alpha), then R threads read
 * /v1/curves?kind=theory&limit=1000 back to back while one connection asks /healthz --requests
 * times; it prints the /healthz p50/p99/max and a line "healthz p99 … while R clients read
 * /v1/curves".
 * Prints one JSON object. Loopback servers only; every phase is bounded by count and by
 * --duration seconds. Without --server it prints a note and exits 0 (for `make bench`). */
#include <curl/curl.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "buf.h"

typedef struct {
    const char *server;
    const char *token; /* --token: sent as Authorization: Bearer on every request */
    int workers, connections;
    long requests, submits;
    double duration;
    long particles;
    double collisions;
    int readers, theory_jobs;
} config;

typedef struct {
    long done, errors, http_other; /* answered 2xx / failed / answered non-2xx */
    long code_200, code_201;
    double seconds;
    double *lat; /* milliseconds, one per answered request */
    long nlat;
} stats;

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static size_t discard(char *p, size_t s, size_t n, void *u)
{
    (void)p, (void)u;
    return s * n;
}

/* Appends to an rg_buf (16 MiB at most). */
static size_t keep(char *p, size_t s, size_t n, void *u)
{
    return rg_buf_add(u, p, s * n) == RG_OK ? s * n : 0;
}

/* The headers of every request: JSON, and the token when one is given. */
static struct curl_slist *headers(const config *cf)
{
    struct curl_slist *hd = curl_slist_append(NULL, "Content-Type: application/json");
    if (hd && cf->token) {
        char auth[200];
        snprintf(auth, sizeof auth, "Authorization: Bearer %s", cf->token);
        struct curl_slist *t = curl_slist_append(hd, auth);
        if (t == NULL) {
            curl_slist_free_all(hd);
            return NULL;
        }
        hd = t;
    }
    return hd;
}

/* One blocking request (setup and teardown phases). Returns the HTTP status (0: no answer)
 * and the parsed JSON answer in *out when out is not NULL. */
static long request(const config *cf, const char *method, const char *path, const char *body,
                    json_t **out)
{
    char url[1024];
    snprintf(url, sizeof url, "%s%s", cf->server, path);
    CURL *h = curl_easy_init();
    if (h == NULL)
        return 0;
    rg_buf b;
    rg_buf_init(&b, (size_t)16 << 20);
    struct curl_slist *hd = headers(cf);
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, 3000L);
    curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, 10000L);
    curl_easy_setopt(h, CURLOPT_HTTPHEADER, hd);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, keep);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &b);
    if (strcmp(method, "GET") != 0)
        curl_easy_setopt(h, CURLOPT_CUSTOMREQUEST, method);
    if (body)
        curl_easy_setopt(h, CURLOPT_POSTFIELDS, body);
    long code = 0;
    if (curl_easy_perform(h) == CURLE_OK)
        curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &code);
    if (out)
        *out = b.data && !b.overflow ? json_loads(b.data, 0, NULL) : NULL;
    rg_buf_free(&b);
    curl_slist_free_all(hd);
    curl_easy_cleanup(h);
    return code;
}

/* Runs `total` requests over `conns` concurrent handles with curl multi: request i goes to
 * urls[i % nurls] with `body` (POST) or none (GET). Stops early after max_s seconds. */
static int run_load(const config *cf, char **urls, int nurls, const char *body, long total,
                    stats *st)
{
    int conns = cf->connections;
    memset(st, 0, sizeof *st);
    st->lat = malloc(sizeof(double) * (size_t)total);
    CURLM *m = curl_multi_init();
    CURL **h = calloc((size_t)conns, sizeof *h);
    double *t_start = calloc((size_t)conns, sizeof *t_start);
    struct curl_slist *hd = headers(cf);
    if (st->lat == NULL || m == NULL || h == NULL || t_start == NULL || hd == NULL) {
        free(h), free(t_start), curl_slist_free_all(hd);
        if (m)
            curl_multi_cleanup(m);
        return -1;
    }
    curl_multi_setopt(m, CURLMOPT_MAX_TOTAL_CONNECTIONS, (long)conns);
    long issued = 0;
    double t0 = now_seconds();
    for (int k = 0; k < conns && issued < total; k++) {
        h[k] = curl_easy_init();
        if (h[k] == NULL)
            break;
        curl_easy_setopt(h[k], CURLOPT_NOSIGNAL, 1L);
        curl_easy_setopt(h[k], CURLOPT_CONNECTTIMEOUT_MS, 3000L);
        curl_easy_setopt(h[k], CURLOPT_TIMEOUT_MS, 10000L);
        curl_easy_setopt(h[k], CURLOPT_WRITEFUNCTION, discard);
        curl_easy_setopt(h[k], CURLOPT_HTTPHEADER, hd);
        curl_easy_setopt(h[k], CURLOPT_PRIVATE, (void *)(long)k);
        if (body)
            curl_easy_setopt(h[k], CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(h[k], CURLOPT_URL, urls[issued % nurls]);
        issued++;
        t_start[k] = now_seconds();
        curl_multi_add_handle(m, h[k]);
    }
    int active = (int)issued; /* handles in the multi */
    while (active > 0) {
        int still;
        curl_multi_perform(m, &still);
        CURLMsg *msg;
        int left;
        while ((msg = curl_multi_info_read(m, &left)) != NULL) {
            if (msg->msg != CURLMSG_DONE)
                continue;
            CURL *e = msg->easy_handle;
            void *priv = NULL;
            curl_easy_getinfo(e, CURLINFO_PRIVATE, &priv);
            long k = (long)priv, code = 0;
            double t = now_seconds();
            if (msg->data.result == CURLE_OK) {
                curl_easy_getinfo(e, CURLINFO_RESPONSE_CODE, &code);
                st->lat[st->nlat++] = 1e3 * (t - t_start[k]);
                if (code == 200)
                    st->code_200++;
                else if (code == 201)
                    st->code_201++;
                if (code >= 200 && code < 300)
                    st->done++;
                else
                    st->http_other++;
            } else {
                st->errors++;
            }
            curl_multi_remove_handle(m, e);
            active--;
            if (issued < total && t - t0 < cf->duration) {
                curl_easy_setopt(e, CURLOPT_URL, urls[issued % nurls]);
                issued++;
                t_start[k] = now_seconds();
                curl_multi_add_handle(m, e);
                active++;
            }
        }
        if (active > 0)
            curl_multi_poll(m, NULL, 0, 100, NULL);
    }
    st->seconds = now_seconds() - t0;
    for (int k = 0; k < conns; k++)
        if (h[k])
            curl_easy_cleanup(h[k]);
    curl_multi_cleanup(m);
    curl_slist_free_all(hd);
    free(h);
    free(t_start);
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The q-quantile of sorted x (nearest rank). */
static double quantile(const double *x, long n, double q)
{
    if (n == 0)
        return NAN;
    long i = (long)ceil(q * (double)n) - 1;
    return x[i < 0 ? 0 : i >= n ? n - 1 : i];
}

static json_t *stats_json(stats *st, const char *what)
{
    qsort(st->lat, (size_t)st->nlat, sizeof(double), cmp_double);
    json_t *o = json_object();
    json_object_set_new(o, "requests", json_integer(st->done + st->http_other + st->errors));
    json_object_set_new(o, "ok", json_integer(st->done));
    json_object_set_new(o, "http_errors", json_integer(st->http_other));
    json_object_set_new(o, "transport_errors", json_integer(st->errors));
    json_object_set_new(o, "seconds", json_real(st->seconds));
    json_object_set_new(o, what, json_real((double)st->done / st->seconds));
    json_object_set_new(o, "p50_ms", json_real(quantile(st->lat, st->nlat, 0.50)));
    json_object_set_new(o, "p99_ms", json_real(quantile(st->lat, st->nlat, 0.99)));
    json_object_set_new(o, "max_ms", json_real(st->nlat ? st->lat[st->nlat - 1] : NAN));
    return o;
}

/* Only loopback: this is a load generator, never aimed at someone else's machine. */
static int loopback(const char *url)
{
    const char *h = strstr(url, "://");
    h = h ? h + 3 : url;
    return strncmp(h, "127.", 4) == 0 || strncmp(h, "localhost", 9) == 0 ||
           strncmp(h, "[::1]", 5) == 0;
}

static int count_running(const config *cf, int64_t *ids, int n)
{
    int r = 0;
    for (int i = 0; i < n; i++) {
        char path[64];
        snprintf(path, sizeof path, "/v1/jobs/%lld", (long long)ids[i]);
        json_t *j = NULL;
        request(cf, "GET", path, NULL, &j);
        const char *s = json_string_value(json_object_get(j, "state"));
        r += s && strcmp(s, "running") == 0;
        json_decref(j);
    }
    return r;
}

static int parse_args(int argc, char **argv, config *cf)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (v == NULL) {
            fprintf(stderr, "bench_http: %s needs a value\n", a);
            return -1;
        }
        i++;
        if (strcmp(a, "--token") == 0)
            cf->token = v;
        else if (strcmp(a, "--server") == 0)
            cf->server = v;
        else if (strcmp(a, "--workers") == 0)
            cf->workers = atoi(v);
        else if (strcmp(a, "--connections") == 0)
            cf->connections = atoi(v);
        else if (strcmp(a, "--requests") == 0)
            cf->requests = atol(v);
        else if (strcmp(a, "--submits") == 0)
            cf->submits = atol(v);
        else if (strcmp(a, "--duration") == 0)
            cf->duration = atof(v);
        else if (strcmp(a, "--particles") == 0)
            cf->particles = atol(v);
        else if (strcmp(a, "--collisions") == 0)
            cf->collisions = atof(v);
        else if (strcmp(a, "--readers") == 0)
            cf->readers = atoi(v);
        else if (strcmp(a, "--theory-jobs") == 0)
            cf->theory_jobs = atoi(v);
        else {
            fprintf(stderr, "bench_http: unknown option %s\n", a);
            return -1;
        }
    }
    if (cf->workers < 0 || cf->workers > 64 || cf->connections < 1 || cf->connections > 256 ||
        cf->requests < 1 || cf->requests > 10000000 || cf->submits < 0 ||
        cf->submits > 10000000 || !(cf->duration > 0 && cf->duration <= 600) ||
        cf->readers < 0 || cf->readers > 64 || cf->theory_jobs < 1 || cf->theory_jobs > 10000) {
        fprintf(stderr, "bench_http: option out of range (workers 0-64 (0: ask /healthz), connections 1-256, "
                        "requests 1-1e7, duration (0, 600] s, readers 0-64, theory-jobs 1-1e4)\n");
        return -1;
    }
    return 0;
}

/* ---- --readers: light requests beside heavy reads ---- */

typedef struct {
    const config *cf;
    atomic_int *stop;
    long reads, busy, other; /* 200 / 503 / anything else */
} reader;

static void *read_curves(void *arg)
{
    reader *r = arg;
    while (!atomic_load(r->stop)) {
        long code = request(r->cf, "GET", "/v1/curves?kind=theory&limit=1000", NULL, NULL);
        r->reads += code == 200;
        r->busy += code == 503;
        r->other += code != 200 && code != 503;
        if (code == 503)
            sleep_ms(100); /* a busy daemon asked for a pause (Retry-After) */
    }
    return NULL;
}

static int readers_mode(config *cf)
{
    /* The store: a sweep of theory jobs over alpha (cache hits on a second run). */
    json_t *b = json_pack("{s:s,s:{s:f,s:f,s:f},s:f}", "kind", "theory", "alpha", "from", 0.0,
                          "to", 0.99, "step", 0.99 / (cf->theory_jobs > 1 ? cf->theory_jobs - 1 : 1),
                          "beta", 0.0);
    char *text = json_dumps(b, JSON_COMPACT);
    json_decref(b);
    json_t *j = NULL;
    long code = request(cf, "POST", "/v1/sweeps", text, &j);
    free(text);
    long long sid = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    if ((code != 200 && code != 201) || sid <= 0) {
        fprintf(stderr, "bench_http: the sweep of theory jobs answered %ld\n", code);
        return 1;
    }
    char path[64];
    snprintf(path, sizeof path, "/v1/sweeps/%lld", sid);
    const char *state = "";
    for (double t0 = now_seconds(); now_seconds() - t0 < 300; sleep_ms(500)) {
        j = NULL;
        request(cf, "GET", path, NULL, &j);
        state = json_string_value(json_object_get(j, "state"));
        int done = state && strcmp(state, "running") != 0;
        json_decref(j);
        if (done)
            break;
    }
    atomic_int stop = 0;
    reader *rd = calloc((size_t)cf->readers, sizeof *rd);
    pthread_t *th = calloc((size_t)cf->readers, sizeof *th);
    if (rd == NULL || th == NULL) {
        free(rd), free(th);
        return 1;
    }
    int started = 0;
    for (int i = 0; i < cf->readers; i++) {
        rd[i] = (reader){cf, &stop, 0, 0, 0};
        started += pthread_create(&th[i], NULL, read_curves, &rd[i]) == 0;
    }
    sleep_ms(500);
    char url[512];
    snprintf(url, sizeof url, "%s/healthz", cf->server);
    char *urls[1] = {url};
    config one = *cf;
    one.connections = 1;
    stats st = {0};
    int rc = run_load(&one, urls, 1, NULL, cf->requests, &st);
    atomic_store(&stop, 1);
    long reads = 0, busy = 0, other = 0;
    for (int i = 0; i < started; i++) {
        pthread_join(th[i], NULL);
        reads += rd[i].reads, busy += rd[i].busy, other += rd[i].other;
    }
    free(rd);
    free(th);
    if (rc != 0)
        return 1;
    json_t *out = json_object();
    json_t *h = stats_json(&st, "per_second");
    json_object_set_new(out, "bench", json_string("http_readers"));
    json_object_set_new(out, "readers", json_integer(cf->readers));
    json_object_set_new(out, "curve_reads_200", json_integer(reads));
    json_object_set_new(out, "curve_reads_503", json_integer(busy));
    json_object_set_new(out, "curve_reads_other", json_integer(other));
    json_object_set_new(out, "healthz", h);
    char *o = json_dumps(out, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
    if (o)
        puts(o);
    free(o);
    printf("healthz p99 %.2f ms (p50 %.2f, max %.2f; %ld answered) while %d clients read "
           "/v1/curves?kind=theory&limit=1000 (%ld pages, %ld busy 503s)\n",
           quantile(st.lat, st.nlat, 0.99), quantile(st.lat, st.nlat, 0.5),
           st.nlat ? st.lat[st.nlat - 1] : NAN, st.done, cf->readers, reads, busy);
    json_decref(out);
    free(st.lat);
    return st.done > 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    config cf = {NULL, NULL, 0, 16, 50000, 5000, 30.0, 200000, 2000.0, 0, 300};
    if (parse_args(argc, argv, &cf) != 0)
        return 2;
    if (cf.server == NULL) {
        puts("{\"bench\":\"http\",\"skipped\":\"needs --server URL of a running roughgasd; "
             "bench/bench_http.sh starts one\"}");
        return 0;
    }
    if (!loopback(cf.server)) {
        fprintf(stderr, "bench_http: only loopback servers (127.x, localhost, [::1])\n");
        return 2;
    }
    if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK)
        return 1;
    json_object_seed(0);
    if (cf.readers > 0) {
        int rc = readers_mode(&cf);
        curl_global_cleanup();
        return rc;
    }
    int ex = 1;
    int64_t *ids = calloc(64, sizeof *ids);
    char **urls = calloc(64, sizeof *urls);
    char *first_body = NULL;
    stats st_status = {0}, st_submit = {0};
    json_t *out = json_object();
    if (ids == NULL || urls == NULL || out == NULL)
        goto done;
    json_t *health = NULL;
    long hc = request(&cf, "GET", "/healthz", NULL, &health);
    json_t *hw = json_object_get(health, "workers");
    if (cf.workers == 0 && json_is_integer(hw))
        cf.workers = (int)json_integer_value(hw);
    json_decref(health);
    if (hc != 200) {
        fprintf(stderr, "bench_http: no healthy roughgasd at %s\n", cf.server);
        goto done;
    }
    if (cf.workers < 1 || cf.workers > 64) {
        fprintf(stderr, "bench_http: /healthz gave no worker count; pass --workers\n");
        goto done;
    }

    /* 1. One long DSMC job per worker, with a seed of this run so none is a cache hit. */
    unsigned long long seed = (unsigned long long)time(NULL) * 1000003ULL;
    int submitted = 0;
    for (int i = 0; i < cf.workers; i++) {
        json_t *b = json_pack("{s:s,s:f,s:f,s:I,s:i,s:f,s:I,s:i}", "kind", "dsmc", "alpha", 0.9,
                              "beta", 0.0, "particles", (json_int_t)cf.particles, "replicas", 1,
                              "collisions", cf.collisions, "seed",
                              (json_int_t)((seed + (unsigned long long)i) & 0x7fffffffffffLL),
                              "threads", 1);
        char *text = json_dumps(b, JSON_COMPACT);
        json_decref(b);
        json_t *j = NULL;
        long code = request(&cf, "POST", "/v1/jobs", text, &j);
        json_t *id = json_object_get(j, "id");
        if ((code == 200 || code == 201) && json_is_integer(id)) {
            ids[submitted] = json_integer_value(id);
            char url[512];
            snprintf(url, sizeof url, "%s/v1/jobs/%lld", cf.server, (long long)ids[submitted]);
            urls[submitted] = strdup(url);
            if (submitted == 0)
                first_body = text, text = NULL;
            submitted++;
        } else {
            fprintf(stderr, "bench_http: DSMC submit answered %ld\n", code);
        }
        free(text);
        json_decref(j);
    }
    if (submitted == 0)
        goto done;
    int busy = 0;
    for (double t0 = now_seconds(); now_seconds() - t0 < 15.0; sleep_ms(100))
        if ((busy = count_running(&cf, ids, submitted)) == submitted)
            break;

    /* 2. Status requests while the workers compute. */
    if (run_load(&cf, urls, submitted, NULL, cf.requests, &st_status) != 0)
        goto done;
    int busy_after = count_running(&cf, ids, submitted);

    /* 3. Submissions of a job that exists: every answer should be a 200 cache hit. */
    if (cf.submits > 0) {
        char *su[1];
        char url[512];
        snprintf(url, sizeof url, "%s/v1/jobs", cf.server);
        su[0] = url;
        if (run_load(&cf, su, 1, first_body, cf.submits, &st_submit) != 0)
            goto done;
    }
    int busy_end = count_running(&cf, ids, submitted);

    json_object_set_new(out, "bench", json_string("http"));
    json_object_set_new(out, "server", json_string(cf.server));
    json_object_set_new(out, "connections", json_integer(cf.connections));
    json_object_set_new(out, "dsmc_jobs", json_integer(submitted));
    json_object_set_new(out, "dsmc_running_before", json_integer(busy));
    json_object_set_new(out, "dsmc_running_after_status", json_integer(busy_after));
    json_object_set_new(out, "dsmc_running_after_submits", json_integer(busy_end));
    json_object_set_new(out, "status", stats_json(&st_status, "per_second"));
    if (cf.submits > 0) {
        json_t *s = stats_json(&st_submit, "per_second");
        json_object_set_new(s, "cache_hits_200", json_integer(st_submit.code_200));
        json_object_set_new(s, "new_201", json_integer(st_submit.code_201));
        json_object_set_new(out, "cached_submit", s);
    }
    json_object_set_new(out, "note", json_string("loopback; client and daemon share the "
                                                 "machine's cores with the DSMC workers"));
    char *text = json_dumps(out, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
    if (text)
        puts(text);
    free(text);
    ex = busy == submitted && st_status.done > 0 ? 0 : 1;

done:
    /* 4. Leave the daemon idle. */
    for (int i = 0; ids && urls && i < cf.workers && urls[i]; i++) {
        char path[64];
        snprintf(path, sizeof path, "/v1/jobs/%lld", (long long)ids[i]);
        request(&cf, "DELETE", path, NULL, NULL);
        free(urls[i]);
    }
    free(urls);
    free(ids);
    free(first_body);
    free(st_status.lat);
    free(st_submit.lat);
    json_decref(out);
    curl_global_cleanup();
    return ex;
}
