/* test_checkpoint_api.c — long jobs survive any interruption of the daemon (docs/API.md,
 * "Checkpoints").
 *
 * A seeded DSMC and a seeded MD job, run by a daemon with --checkpoint-seconds 0.2 that is
 * killed with kill -9 at five random moments (restarted each time), and by one stopped with
 * SIGTERM at three, end with documents equal to an uninterrupted run's (a daemon with
 * checkpoints off) but for wall_seconds, collisions_per_second and threads_used: both parsed,
 * those keys dropped, dumped and compared. Every restart resumed from the checkpoint, the file is
 * gone after success, /metrics shows the checkpoints' bytes while the job runs. Then a job's
 * checkpoint replaced, before each restart, by a truncated, a corrupt, another engine version's,
 * another parameters' file and one whose payload is no state: each refused with a log line
 * naming why, the job started from zero and still correct. Last, the bound: with
 * --checkpoint-max-bytes 1000 every save is skipped with a log line. And the cache for precision
 * targets: a stored job whose standard errors meet a later request's target_se answers it (200,
 * cached, the stored job), a tighter target is a new job. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "checkpoint.h"
#include "job.h"
#include "params.h"
#include "testlib.h"
#include "testlib_http.h"

static const char *build_dir;

/* Seeded, and long enough (several seconds under ASan on a quiet machine) that a moment 6 % of
 * the run after a restart is still seen running between two 50 ms polls: at 120 and 40
 * collisions a quiet machine finished the DSMC job before its third SIGTERM. */
static const char DSMC_JOB[] = "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.2,\"particles\":20000,"
                               "\"replicas\":2,\"collisions\":500,\"seed\":7}";
static const char MD_JOB[] = "{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0.2,\"particles\":2000,"
                             "\"replicas\":2,\"collisions\":160,\"seed\":7}";

/* ---- the daemon ---- */

static int start(rg_test_daemon *d, CURL *h, const char *tmpl, const char *every)
{
    rg_test_daemon_init(d, build_dir);
    if (!CHECK(rg_test_daemon_mkdir(d, tmpl), "temporary directory"))
        return 0;
    static const char *const base[] = {"--workers", "1", "--checkpoint-seconds"};
    for (int i = 0; i < 3; i++)
        d->extra[i] = base[i];
    d->extra[3] = every;
    return CHECK(rg_test_daemon_pick_port(d) && rg_test_daemon_start(d, h, 60), "daemon starts");
}

static int restart(rg_test_daemon *d, CURL *h)
{
    return CHECK(rg_test_daemon_pick_port(d) && rg_test_daemon_start(d, h, 60),
                 "daemon starts again");
}

static int64_t submit(rg_test_daemon *d, CURL *h, const char *body, long *status)
{
    json_t *j = rg_test_http_json(h, d->base, "POST", "/v1/jobs", body, status);
    int64_t id = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    return id;
}

/* The job's state into buf and its progress; "" when the daemon does not answer. */
static double job_state(rg_test_daemon *d, CURL *h, int64_t id, char *buf, size_t size)
{
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%lld", (long long)id);
    long st;
    json_t *j = rg_test_http_json(h, d->base, "GET", path, NULL, &st);
    const char *s = json_string_value(json_object_get(j, "state"));
    snprintf(buf, size, "%s", s ? s : "");
    double p = json_number_value(json_object_get(j, "progress"));
    json_decref(j);
    return p;
}

/* Waits (up to timeout s) for the job to be running past fraction, or to reach state `until`. */
static double wait_progress(rg_test_daemon *d, CURL *h, int64_t id, double fraction,
                            const char *until, double timeout, char *state, size_t size)
{
    double t0 = rg_test_now(), p = 0.0;
    while (rg_test_now() - t0 < timeout) {
        p = job_state(d, h, id, state, size);
        if (strcmp(state, until) == 0 || (strcmp(state, "running") == 0 && p >= fraction))
            return p;
        if (strcmp(state, "failed") == 0 || strcmp(state, "cancelled") == 0)
            return p;
        rg_test_nap(0.05);
    }
    return p;
}

static int wait_done(rg_test_daemon *d, CURL *h, int64_t id, double timeout)
{
    char state[32];
    wait_progress(d, h, id, 2.0, "succeeded", timeout, state, sizeof state);
    return CHECK(strcmp(state, "succeeded") == 0, "job %lld succeeds (state %s)", (long long)id,
                 state);
}

/* ---- documents ---- */

/* Drops the keys that may differ between two runs of one seeded job, at any depth. */
static void drop_volatile(json_t *j)
{
    static const char *const keys[] = {"wall_seconds", "collisions_per_second", "threads_used"};
    if (json_is_object(j)) {
        for (int i = 0; i < 3; i++)
            json_object_del(j, keys[i]);
        const char *k;
        json_t *v;
        json_object_foreach(j, k, v)
            drop_volatile(v);
    } else if (json_is_array(j)) {
        for (size_t i = 0; i < json_array_size(j); i++)
            drop_volatile(json_array_get(j, i));
    }
}

/* The job's result, parsed, the volatile keys dropped, dumped (malloc'd); NULL when none. */
static char *result_norm(rg_test_daemon *d, CURL *h, int64_t id)
{
    char path[64], *text = NULL;
    snprintf(path, sizeof path, "/v1/jobs/%lld/result", (long long)id);
    long st = rg_test_http(h, d->base, "GET", path, NULL, &text);
    json_t *j = st == 200 ? json_loads(text, 0, NULL) : NULL;
    free(text);
    if (j == NULL)
        return NULL;
    drop_volatile(j);
    char *out = rg_json_dump(j);
    json_decref(j);
    return out;
}

/* ---- files and logs ---- */

static void ckpt_path(const rg_test_daemon *d, int64_t id, char *buf, size_t size)
{
    snprintf(buf, size, "%s.state/%lld.ckpt", d->db, (long long)id);
}

/* A daemon saving checkpoints every 0.2 s with job submitted to it, its checkpoint's path in
 * path; the job's id, -1 when the daemon did not start. */
static int64_t start_job(rg_test_daemon *d, CURL *h, const char *tmpl, const char *job,
                         char *path, size_t size)
{
    if (!start(d, h, tmpl, "0.2"))
        return -1;
    long st;
    int64_t id = submit(d, h, job, &st);
    ckpt_path(d, id, path, size);
    return id;
}

static int exists(const char *path)
{
    return access(path, F_OK) == 0;
}

/* Occurrences of needle in the daemon's log. */
static int log_count(const rg_test_daemon *d, const char *needle)
{
    char path[600];
    snprintf(path, sizeof path, "%s/daemon.log", d->dir);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return 0;
    char line[4096];
    int n = 0;
    while (fgets(line, sizeof line, f))
        n += strstr(line, needle) != NULL;
    fclose(f);
    return n;
}

/* A value of /metrics (-1 when absent). */
static double metric(rg_test_daemon *d, CURL *h, const char *name)
{
    char *text = NULL;
    rg_test_http(h, d->base, "GET", "/metrics", NULL, &text);
    double v = -1.0;
    size_t n = strlen(name);
    for (char *l = text; l && *l;) {
        if (strncmp(l, name, n) == 0 && l[n] == ' ')
            v = atof(l + n + 1);
        char *e = strchr(l, '\n');
        l = e ? e + 1 : NULL;
    }
    free(text);
    return v;
}

/* ---- the scenarios ---- */

/* The reference: both jobs run without interruption, checkpoints off. */
static int reference(CURL *h, char **dsmc, char **md)
{
    rg_test_daemon d;
    *dsmc = *md = NULL;
    if (!start(&d, h, "/tmp/rg_ckapi_ref.XXXXXX", "0"))
        return 0;
    long st;
    int64_t a = submit(&d, h, DSMC_JOB, &st), b = submit(&d, h, MD_JOB, &st);
    if (wait_done(&d, h, a, 600) && wait_done(&d, h, b, 600)) {
        *dsmc = result_norm(&d, h, a);
        *md = result_norm(&d, h, b);
    }
    char p[700];
    ckpt_path(&d, a, p, sizeof p);
    CHECK(!exists(p) && log_count(&d, "checkpoint saved") == 0,
          "--checkpoint-seconds 0: no checkpoint written");
    rg_test_daemon_stop(&d, SIGTERM, 30);
    rg_test_daemon_rmdir(&d);
    return CHECK(*dsmc && *md, "the uninterrupted results");
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* n random moments (fractions of the run), sorted and at least 0.06 apart. */
static void moments(double *f, int n)
{
    for (int tries = 0; tries < 1000; tries++) {
        for (int i = 0; i < n; i++)
            f[i] = 0.08 + 0.8 * (double)rand() / RAND_MAX;
        qsort(f, (size_t)n, sizeof *f, cmp_double);
        int ok = 1;
        for (int i = 1; i < n; i++)
            ok &= f[i] - f[i - 1] >= 0.06;
        if (ok)
            return;
    }
    for (int i = 0; i < n; i++)
        f[i] = 0.1 + 0.7 * i / (n > 1 ? n - 1 : 1);
}

/* The job interrupted by sig at n random moments, the daemon started again after each. */
static void interrupted(CURL *h, const char *what, const char *job, const char *ref, int sig,
                        int n)
{
    rg_test_daemon d;
    char path[700], state[32];
    int64_t id = start_job(&d, h, "/tmp/rg_ckapi.XXXXXX", job, path, sizeof path);
    if (id < 0)
        return;
    double f[8];
    moments(f, n);
    int kills = 0, metrics_seen = 0;
    for (int k = 0; k < n; k++) {
        double p = wait_progress(&d, h, id, f[k], "succeeded", 300, state, sizeof state);
        if (!CHECK(strcmp(state, "running") == 0, "%s: running at moment %d (state %s, %.3f)",
                   what, k + 1, state, p))
            break;
        if (!metrics_seen && exists(path))
            metrics_seen = metric(&d, h, "roughgas_checkpoint_bytes") > 0.0 &&
                           metric(&d, h, "roughgas_checkpoint_files") == 1.0;
        rg_test_daemon_stop(&d, sig, 60);
        kills++;
        printf("%s: %s %d at progress %.4f (moment %.3f)%s\n", what,
               sig == SIGKILL ? "kill -9" : "SIGTERM", k + 1, p, f[k],
               exists(path) ? ", checkpoint kept" : ", NO checkpoint");
        CHECK(exists(path), "%s: the checkpoint is there after stop %d", what, k + 1);
        if (!restart(&d, h))
            break;
    }
    if (wait_done(&d, h, id, 600)) {
        char *got = result_norm(&d, h, id);
        CHECK(got && ref && strcmp(got, ref) == 0,
              "%s: interrupted %d times, the document equals the uninterrupted one", what, kills);
        free(got);
    }
    CHECK(kills == n, "%s: %d interruptions of %d", what, kills, n);
    int resumed = log_count(&d, "resuming from its checkpoint");
    CHECK(resumed == kills, "%s: every restart resumed from the checkpoint (%d of %d)", what,
          resumed, kills);
    if (sig == SIGTERM)
        CHECK(log_count(&d, "daemon stopping)") == kills,
              "%s: each SIGTERM saved before stopping", what);
    CHECK(metrics_seen, "%s: /metrics showed the checkpoint's bytes and file while it ran", what);
    /* The worker removes the file right after it stores the result, a moment after the state
     * the test polled reads succeeded: give it a few seconds on a loaded machine. */
    for (int i = 0; i < 100 && exists(path); i++) {
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
    CHECK(!exists(path), "%s: the checkpoint is removed after success", what);
    CHECK(metric(&d, h, "roughgas_checkpoint_files") == 0.0 &&
              metric(&d, h, "roughgas_checkpoint_bytes") == 0.0,
          "%s: /metrics shows no checkpoint left", what);
    rg_test_daemon_stop(&d, SIGTERM, 30);
    rg_test_daemon_rmdir(&d);
}

static int spit(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    int ok = f && fwrite(data, 1, len, f) == len;
    if (f)
        ok &= fclose(f) == 0;
    return ok;
}

/* The bad files, each in place of a good checkpoint before a restart, and the log line's
 * mark of its refusal. */
enum { BAD_TRUNCATED, BAD_CORRUPT, BAD_VERSION, BAD_PARAMS, BAD_PAYLOAD, NBAD };
static const char *const bad_name[NBAD] = {"truncated", "corrupt", "another engine version",
                                           "other parameters", "a payload that is no state"};
static const char *const bad_log[NBAD] = {"refused (truncated)", "refused (corrupt)",
                                          "refused (version)", "refused (params)",
                                          "refused by the engine"};

static int write_bad(int kind, const char *path, const char *job)
{
    rg_params p, q;
    rg_limits lim;
    rg_error err;
    rg_limits_default(&lim);
    if (rg_params_from_text(job, strlen(job), &lim, &p, &err) != RG_OK)
        return 0;
    char *canon = rg_params_canonical(&p);
    q = p;
    q.seed++;
    char *other = rg_params_canonical(&q);
    const char *ver = rg_engine_version(p.kind);
    void *pl = NULL;
    size_t pll = 0, len = 0;
    int ok = canon && other &&
             rg_checkpoint_read(path, ver, canon, &pl, &pll, NULL, &err) == RG_OK && pl;
    unsigned char *raw = ok ? rg_test_slurp(path, &len) : NULL;
    ok = ok && raw && len > 200;
    if (ok) {
        rg_ckpt_piece whole = {pl, pll}, junk = {"not a state", 11};
        switch (kind) {
        case BAD_TRUNCATED: ok = spit(path, raw, len / 2); break;
        case BAD_CORRUPT:
            raw[len / 2] ^= 0x40;
            ok = spit(path, raw, len);
            break;
        case BAD_VERSION:
            ok = rg_checkpoint_write(path, "0.0-other", canon, &whole, 1, &err) == RG_OK;
            break;
        case BAD_PARAMS: ok = rg_checkpoint_write(path, ver, other, &whole, 1, &err) == RG_OK; break;
        default: ok = rg_checkpoint_write(path, ver, canon, &junk, 1, &err) == RG_OK; break;
        }
    }
    free(raw);
    free(pl);
    free(canon);
    free(other);
    return ok;
}

/* Each bad file refused with its log line, the job started from zero, its result still the
 * uninterrupted one's. */
static void refused(CURL *h, const char *job, const char *ref)
{
    rg_test_daemon d;
    char path[700], state[32];
    int64_t id = start_job(&d, h, "/tmp/rg_ckapi_bad.XXXXXX", job, path, sizeof path);
    if (id < 0)
        return;
    for (int k = 0; k < NBAD; k++) {
        /* running past 4 % with a checkpoint saved (after a refusal: from zero again) */
        int saved = log_count(&d, "checkpoint saved");
        double p = wait_progress(&d, h, id, 0.04, "succeeded", 300, state, sizeof state);
        for (double t0 = rg_test_now(); log_count(&d, "checkpoint saved") == saved &&
                                        rg_test_now() - t0 < 60;)
            rg_test_nap(0.05);
        if (!CHECK(strcmp(state, "running") == 0 && exists(path),
                   "running with a checkpoint before the %s file (state %s, %.3f)", bad_name[k],
                   state, p))
            break;
        rg_test_daemon_stop(&d, SIGKILL, 60);
        if (!CHECK(write_bad(k, path, job), "a %s checkpoint written", bad_name[k]))
            break;
        int before = log_count(&d, bad_log[k]);
        if (!restart(&d, h))
            break;
        double t0 = rg_test_now();
        while (log_count(&d, bad_log[k]) == before && rg_test_now() - t0 < 60)
            rg_test_nap(0.05);
        CHECK(log_count(&d, bad_log[k]) == before + 1, "a %s checkpoint is refused, logged (%s)",
              bad_name[k], bad_log[k]);
        p = job_state(&d, h, id, state, sizeof state);
        printf("refused: %s file at restart %d; the job restarts from zero (%s, %.4f)\n",
               bad_name[k], k + 1, state, p);
    }
    CHECK(log_count(&d, "resuming from its checkpoint") == 1,
          "only the one good file that the engine then refused was resumed from");
    if (wait_done(&d, h, id, 600)) {
        char *got = result_norm(&d, h, id);
        CHECK(got && ref && strcmp(got, ref) == 0,
              "after 5 refused checkpoints the document equals the uninterrupted one");
        free(got);
    }
    CHECK(!exists(path), "the checkpoint is removed after success");
    rg_test_daemon_stop(&d, SIGTERM, 30);
    rg_test_daemon_rmdir(&d);
}

/* --checkpoint-max-bytes below one state: every save skipped, logged; the job still right. */
static void bounded(CURL *h, const char *job, const char *ref)
{
    rg_test_daemon d;
    rg_test_daemon_init(&d, build_dir);
    if (!CHECK(rg_test_daemon_mkdir(&d, "/tmp/rg_ckapi_max.XXXXXX"), "temporary directory"))
        return;
    static const char *const args[] = {"--workers", "1", "--checkpoint-seconds", "0.2",
                                       "--checkpoint-max-bytes", "1000", NULL};
    for (int i = 0; args[i]; i++)
        d.extra[i] = args[i];
    if (!CHECK(rg_test_daemon_pick_port(&d) && rg_test_daemon_start(&d, h, 60), "daemon starts"))
        return;
    long st;
    int64_t id = submit(&d, h, job, &st);
    if (wait_done(&d, h, id, 600)) {
        char *got = result_norm(&d, h, id);
        CHECK(got && ref && strcmp(got, ref) == 0, "bounded: the document is right");
        free(got);
    }
    CHECK(log_count(&d, "checkpoint skipped") > 0 && log_count(&d, "checkpoint saved") == 0,
          "past --checkpoint-max-bytes every save is skipped with a log line (%d skipped)",
          log_count(&d, "checkpoint skipped"));
    rg_test_daemon_stop(&d, SIGTERM, 30);
    rg_test_daemon_rmdir(&d);
}

/* The precision cache: a plain stored job answers a request of its physics whose targets its
 * standard errors already meet. */
static void precision_cache(CURL *h)
{
    rg_test_daemon d;
    if (!start(&d, h, "/tmp/rg_ckapi_prec.XXXXXX", "0"))
        return;
    static const char base[] = "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.2,\"particles\":2000,"
                               "\"collisions\":20,\"seed\":3,";
    char body[512], path[64], *text = NULL;
    long st;
    snprintf(body, sizeof body, "%s\"replicas\":4}", base);
    int64_t stored = submit(&d, h, body, &st);
    double se = 0.0;
    if (wait_done(&d, h, stored, 300)) {
        snprintf(path, sizeof path, "/v1/jobs/%lld/result", (long long)stored);
        rg_test_http(h, d.base, "GET", path, NULL, &text);
        json_t *doc = json_loads(text ? text : "", 0, NULL);
        se = json_number_value(json_object_get(json_object_get(doc, "stationary_se"), "theta"));
        json_decref(doc);
        free(text);
    }
    if (CHECK(se > 0.0, "the stored job has a standard error of theta (%g)", se)) {
        snprintf(body, sizeof body,
                 "%s\"replicas\":2,\"target_se\":{\"theta\":%.17g},\"max_replicas\":8}", base,
                 2.0 * se);
        json_t *j = rg_test_http_json(h, d.base, "POST", "/v1/jobs", body, &st);
        CHECK(st == 200 && json_integer_value(json_object_get(j, "id")) == stored &&
                  json_is_true(json_object_get(j, "cached")),
              "a target the stored job meets (theta se %g <= %g) is answered by it: 200, cached, "
              "job %lld (got %ld, job %lld)", se, 2.0 * se, (long long)stored, st,
              (long long)json_integer_value(json_object_get(j, "id")));
        json_decref(j);
        snprintf(body, sizeof body,
                 "%s\"replicas\":2,\"target_se\":{\"theta\":%.17g},\"max_replicas\":8}", base,
                 se / 3.0);
        j = rg_test_http_json(h, d.base, "POST", "/v1/jobs", body, &st);
        int64_t fresh = json_integer_value(json_object_get(j, "id"));
        CHECK(st == 201 && fresh != stored, "a target it does not meet is a new job (got %ld)", st);
        json_decref(j);
        snprintf(path, sizeof path, "/v1/jobs/%lld", (long long)fresh);
        rg_test_http(h, d.base, "DELETE", path, NULL, &text);
        free(text);
    }
    rg_test_daemon_stop(&d, SIGTERM, 30);
    rg_test_daemon_rmdir(&d);
}

int main(int argc, char **argv)
{
    build_dir = argc > 1 ? argv[1] : "build";
    setvbuf(stdout, NULL, _IOLBF, 0);
    unsigned seed = (unsigned)time(NULL);
    srand(seed);
    printf("test_checkpoint_api: moments from seed %u\n", seed);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    CURL *h = curl_easy_init();
    char *dsmc = NULL, *md = NULL;
    if (h)
        precision_cache(h);
    if (h && reference(h, &dsmc, &md)) {
        interrupted(h, "dsmc", DSMC_JOB, dsmc, SIGKILL, 5);
        interrupted(h, "md", MD_JOB, md, SIGKILL, 5);
        interrupted(h, "dsmc", DSMC_JOB, dsmc, SIGTERM, 3);
        interrupted(h, "md", MD_JOB, md, SIGTERM, 3);
        refused(h, DSMC_JOB, dsmc);
        bounded(h, DSMC_JOB, dsmc);
    }
    free(dsmc);
    free(md);
    if (h)
        curl_easy_cleanup(h);
    curl_global_cleanup();
    return rg_test_done();
}
