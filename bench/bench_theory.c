/* bench_theory.c — theory jobs, in-process or through a daemon.
 *
 *   bench_theory [POINTS]
 * Full theory jobs (rg_job_run: stationary + eigenvalues + N_r + evolution on the default grid +
 * distributions) over a sweep of beta in [-0.98, 1] for alpha = 0.9 and 0.7, in this process.
 * Prints per-alpha median and maximum milliseconds per job and the sweep totals, as JSON.
 * POINTS per sweep, default 400.
 *
 *   bench_theory --daemon [--points N] [--workers W] [--roughgasd PATH]
 * A sweep of about N (default 10^4) theory points over the (alpha, beta) plane through a daemon:
 * starts roughgasd (default: the one beside this program) on a loopback port with a fresh
 * database, POSTs the sweep, watches the database (read-only) until no point is queued or
 * running, stops the daemon and prints, as JSON, the command line, the end-to-end seconds
 * (from the POST to the last point stored), the seconds the POST took, the database bytes per
 * job (the file after a checkpoint, and per table when SQLite has dbstat), and the workers'
 * CPU seconds. */
#include <curl/curl.h>
#include <math.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "job.h"
#include "params.h"

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int in_process(int argc, char **argv)
{
    int n = argc > 1 ? atoi(argv[1]) : 400;
    if (n < 2)
        n = 2;
    static const double alphas[] = {0.9, 0.7};
    double *ms = malloc((size_t)n * sizeof *ms);
    if (ms == NULL)
        return 1;
    printf("{\"bench\":\"theory\",\"points\":%d,\"sweeps\":[", n);
    int failures = 0;
    for (int a = 0; a < 2; a++) {
        double total = 0.0, worst_beta = 0.0;
        for (int i = 0; i < n; i++) {
            double beta = -0.98 + 1.98 * i / (n - 1);
            char body[160];
            snprintf(body, sizeof body, "{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g}",
                     alphas[a], beta);
            rg_params p;
            rg_error err;
            json_t *doc = NULL;
            double t0 = now_ms();
            rg_status s = rg_params_from_text(body, strlen(body), NULL, &p, &err);
            if (s == RG_OK)
                s = rg_job_run(&p, NULL, &doc, &err);
            ms[i] = now_ms() - t0;
            total += ms[i];
            if (s != RG_OK) {
                failures++;
                fprintf(stderr, "alpha %g beta %g: %s\n", alphas[a], beta, err.message);
            }
            json_decref(doc);
        }
        double mx = 0.0;
        for (int i = 0; i < n; i++)
            if (ms[i] > mx) {
                mx = ms[i];
                worst_beta = -0.98 + 1.98 * i / (n - 1);
            }
        qsort(ms, (size_t)n, sizeof *ms, cmp);
        double med = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
        printf("%s{\"alpha\":%g,\"median_ms\":%.4g,\"max_ms\":%.4g,\"max_at_beta\":%.4g,"
               "\"sweep_total_ms\":%.5g}",
               a ? "," : "", alphas[a], med, mx, worst_beta, total);
    }
    printf("],\"failures\":%d}\n", failures);
    free(ms);
    return failures != 0;
}

/* ---- through a daemon ---- */

static size_t discard(char *p, size_t size, size_t n, void *u)
{
    (void)p, (void)u;
    return size * n;
}

/* One request; the HTTP status (0: no answer). */
static long request(const char *url, const char *body)
{
    CURL *h = curl_easy_init();
    if (h == NULL)
        return 0;
    struct curl_slist *hd = curl_slist_append(NULL, "Content-Type: application/json");
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, 120000L);
    curl_easy_setopt(h, CURLOPT_HTTPHEADER, hd);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, discard);
    if (body)
        curl_easy_setopt(h, CURLOPT_POSTFIELDS, body);
    long code = 0;
    if (curl_easy_perform(h) == CURLE_OK)
        curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &code);
    curl_slist_free_all(hd);
    curl_easy_cleanup(h);
    return code;
}

static long long db_int(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s;
    long long v = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) != SQLITE_OK)
        return -1;
    if (sqlite3_step(s) == SQLITE_ROW)
        v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
}

/* Starts roughgasd on a free loopback port; its pid, or -1. */
static pid_t start_daemon(const char *exe, const char *db, const char *log, int workers,
                          char *url, size_t urlsize)
{
    for (int attempt = 0; attempt < 5; attempt++) {
        int port = 20000 + (int)((unsigned)getpid() * 7919u + (unsigned)attempt * 104729u) % 40000;
        char listen[32], nw[16];
        snprintf(listen, sizeof listen, "127.0.0.1:%d", port);
        snprintf(nw, sizeof nw, "%d", workers);
        snprintf(url, urlsize, "http://%s", listen);
        pid_t pid = fork();
        if (pid < 0)
            return -1;
        if (pid == 0) {
            if (freopen(log, "w", stderr) == NULL || freopen("/dev/null", "w", stdout) == NULL)
                _exit(127);
            execl(exe, exe, "--db", db, "--listen", listen, "--workers", nw, (char *)NULL);
            _exit(127);
        }
        char health[96];
        snprintf(health, sizeof health, "%s/healthz", url);
        for (int i = 0; i < 200; i++) {
            if (waitpid(pid, NULL, WNOHANG) == pid)
                break;
            if (request(health, NULL) == 200)
                return pid;
            struct timespec ts = {0, 50000000};
            nanosleep(&ts, NULL);
        }
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
    }
    return -1;
}

/* The database's bytes per job, in all and per table (dbstat), after a checkpoint. */
static void print_bytes(const char *path)
{
    sqlite3 *db;
    if (sqlite3_open(path, &db) != SQLITE_OK) {
        printf(",\"bytes_per_job\":null");
        sqlite3_close(db);
        return;
    }
    sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE)", NULL, NULL, NULL);
    long long jobs = db_int(db, "SELECT count(*) FROM jobs");
    long long bytes = db_int(db, "SELECT page_count * page_size FROM pragma_page_count(), "
                                 "pragma_page_size()");
    printf(",\"jobs\":%lld,\"file_bytes\":%lld,\"bytes_per_job\":%.0f", jobs, bytes,
           jobs > 0 ? (double)bytes / (double)jobs : 0.0);
    sqlite3_stmt *s;
    if (jobs > 0 && sqlite3_prepare_v2(db, "SELECT name, sum(pgsize) FROM dbstat GROUP BY name "
                                           "HAVING sum(pgsize) > 0 ORDER BY 2 DESC",
                                       -1, &s, NULL) == SQLITE_OK) {
        printf(",\"bytes_per_job_by_table\":{");
        for (int i = 0; sqlite3_step(s) == SQLITE_ROW; i++)
            printf("%s\"%s\":%.0f", i ? "," : "", sqlite3_column_text(s, 0),
                   (double)sqlite3_column_int64(s, 1) / (double)jobs);
        printf("}");
        sqlite3_finalize(s);
    }
    sqlite3_close(db);
}

static int through_daemon(int argc, char **argv)
{
    int points = 10000, workers = (int)sysconf(_SC_NPROCESSORS_ONLN);
    char exe[4096];
    snprintf(exe, sizeof exe, "%s", argv[0]);
    char *slash = strrchr(exe, '/');
    snprintf(slash ? slash + 1 : exe, sizeof exe - (size_t)(slash ? slash + 1 - exe : 0),
             "roughgasd");
    for (int i = 2; i < argc; i++) {
        if (!strcmp(argv[i], "--points") && i + 1 < argc)
            points = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--workers") && i + 1 < argc)
            workers = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--roughgasd") && i + 1 < argc)
            snprintf(exe, sizeof exe, "%s", argv[++i]);
        else {
            fprintf(stderr, "usage: bench_theory --daemon [--points N] [--workers W] "
                            "[--roughgasd PATH]\n");
            return 2;
        }
    }
    if (workers < 1)
        workers = 1;
    /* An na x nb grid: alpha in (0, 1], beta in [-0.98, 1]. */
    int na = (int)floor(sqrt((double)(points > 4 ? points : 4)) + 0.5), nb = na;
    char body[8192];
    size_t bl = (size_t)snprintf(body, sizeof body, "{\"kind\":\"theory\",\"alpha\":[");
    for (int i = 0; i < na; i++)
        bl += (size_t)snprintf(body + bl, sizeof body - bl, "%s%.6g", i ? "," : "",
                               (double)(i + 1) / na);
    bl += (size_t)snprintf(body + bl, sizeof body - bl, "],\"beta\":[");
    for (int j = 0; j < nb; j++)
        bl += (size_t)snprintf(body + bl, sizeof body - bl, "%s%.6g", j ? "," : "",
                               -0.98 + 1.98 * j / (nb - 1));
    snprintf(body + bl, sizeof body - bl, "]}");
    char dir[] = "/tmp/rg_bench_theory_XXXXXX";
    if (mkdtemp(dir) == NULL) {
        perror("bench_theory: mkdtemp");
        return 1;
    }
    char db[128], log[128], url[64], sweeps[96];
    snprintf(db, sizeof db, "%s/rg.db", dir);
    snprintf(log, sizeof log, "%s/daemon.log", dir);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    pid_t pid = start_daemon(exe, db, log, workers, url, sizeof url);
    if (pid < 0) {
        fprintf(stderr, "bench_theory: %s did not start (its log: %s)\n", exe, log);
        return 1;
    }
    printf("{\"bench\":\"theory_daemon\",\"command\":\"");
    for (int i = 0; i < argc; i++)
        printf("%s%s", i ? " " : "", argv[i]);
    printf("\",\"roughgasd\":\"%s\",\"workers\":%d,\"points\":%d,\"grid\":\"alpha (0,1] x "
           "beta [-0.98,1], %d x %d\"", exe, workers, na * nb, na, nb);
    fflush(stdout);
    struct rusage ru0, ru1;
    getrusage(RUSAGE_CHILDREN, &ru0);
    snprintf(sweeps, sizeof sweeps, "%s/v1/sweeps", url);
    double t0 = now_ms();
    long code = request(sweeps, body);
    double t_post = now_ms();
    sqlite3 *rd = NULL;
    long long left = -1, failed = -1;
    if (code == 201 && sqlite3_open_v2(db, &rd, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK) {
        sqlite3_busy_timeout(rd, 1000);
        /* Polled every 10 ms: the end is known to that. */
        while ((left = db_int(rd, "SELECT count(*) FROM jobs WHERE state IN "
                                  "('queued','running')")) != 0 && now_ms() - t0 < 600e3) {
            struct timespec ts = {0, 10000000};
            nanosleep(&ts, NULL);
        }
    }
    double t1 = now_ms();
    if (rd) {
        failed = db_int(rd, "SELECT count(*) FROM jobs WHERE state<>'succeeded'");
        sqlite3_stmt *s;
        if (failed > 0 && sqlite3_prepare_v2(rd, "SELECT alpha, beta, state, error_code, "
                                                 "error_message FROM jobs WHERE state<>"
                                                 "'succeeded' LIMIT 5", -1, &s, NULL) == SQLITE_OK) {
            while (sqlite3_step(s) == SQLITE_ROW)
                fprintf(stderr, "bench_theory: alpha %g beta %g: %s %s: %s\n",
                        sqlite3_column_double(s, 0), sqlite3_column_double(s, 1),
                        sqlite3_column_text(s, 2), sqlite3_column_text(s, 3),
                        sqlite3_column_text(s, 4));
            sqlite3_finalize(s);
        }
    }
    sqlite3_close(rd);
    kill(pid, SIGTERM);
    waitpid(pid, NULL, 0);
    getrusage(RUSAGE_CHILDREN, &ru1);
    double cpu = (double)(ru1.ru_utime.tv_sec - ru0.ru_utime.tv_sec) +
                 1e-6 * (double)(ru1.ru_utime.tv_usec - ru0.ru_utime.tv_usec) +
                 (double)(ru1.ru_stime.tv_sec - ru0.ru_stime.tv_sec) +
                 1e-6 * (double)(ru1.ru_stime.tv_usec - ru0.ru_stime.tv_usec);
    printf(",\"post_status\":%ld,\"post_seconds\":%.3f,\"end_to_end_seconds\":%.3f,"
           "\"not_succeeded\":%lld,\"daemon_cpu_seconds\":%.3f",
           code, (t_post - t0) * 1e-3, (t1 - t0) * 1e-3, failed, cpu);
    print_bytes(db);
    printf("}\n");
    char rm[160];
    snprintf(rm, sizeof rm, "%s-wal", db);
    unlink(rm);
    snprintf(rm, sizeof rm, "%s-shm", db);
    unlink(rm);
    snprintf(rm, sizeof rm, "%s.lock", db);
    unlink(rm);
    unlink(db);
    unlink(log);
    rmdir(dir);
    curl_global_cleanup();
    return code == 201 && left == 0 && failed == 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--daemon") == 0)
        return through_daemon(argc, argv);
    return in_process(argc, argv);
}
