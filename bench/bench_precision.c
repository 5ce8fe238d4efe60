/* bench_precision.c — what precision jobs and checkpoints cost (prints; never a test).
 *
 * 1. For the paper's Fig. 2 rows (α = 0.9 and 0.7 at β = 0, −0.5, −0.8), a DSMC job with
 *    `resolve: ["N_r"]`: the replicas and batches it needed, why it stopped, its wall time and
 *    what stayed noise-limited (a cumulant near zero, as a20 at β = 0, needs many replicas for
 *    a 5 % band of its own size: such rows stop at max_replicas).
 * 2. The checkpoint overhead: one DSMC job without checkpoints and with a checkpoint_due that
 *    fires every K seconds (the state is only copied, as a caller that writes it elsewhere
 *    would), both wall times, the checkpoints taken and the bytes of one per particle.
 *
 *   build/bench_precision [PARTICLES [N_MAX [FIRST_BATCH [MAX_REPLICAS [K_SECONDS]]]]]
 *   defaults 2000 30 4 64 1; run it from a Release build on a quiet machine. */
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"

typedef struct {
    double every, last;
    int taken;
    size_t bytes;
} ticker;

static int due(void *ctx)
{
    ticker *t = ctx;
    return now() - t->last >= t->every;
}

static int keep(void *ctx, const void *state, size_t len)
{
    ticker *t = ctx;
    void *copy = malloc(len); /* (what a caller does with it, at least) */
    if (copy)
        memcpy(copy, state, len);
    free(copy);
    t->taken++, t->bytes = len, t->last = now();
    return 0;
}

/* The wall time of the job, with checkpoints every t->every seconds when t is not NULL. */
static double timed(const char *job, ticker *t)
{
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    rg_hooks hooks = {.ctx = t, .checkpoint_due = due, .checkpoint = keep};
    if (t)
        t->last = now();
    double t0 = now();
    if (rg_params_from_text(job, strlen(job), NULL, &p, &err) != RG_OK ||
        rg_job_run(&p, t ? &hooks : NULL, &doc, &err) != RG_OK) {
        printf("!! %s: %s\n", job, err.message);
        return NAN;
    }
    json_decref(doc);
    return now() - t0;
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 2000;
    double nmax = argc > 2 ? atof(argv[2]) : 30;
    int first = argc > 3 ? atoi(argv[3]) : 4, cap = argc > 4 ? atoi(argv[4]) : 64;
    double every = argc > 5 ? atof(argv[5]) : 1.0;
    printf("# %s %ld %g %d %d %g\n", argv[0], n, nmax, first, cap, every);
    printf("# resolve N_r: particles %ld, N_max %g, first batch %d, max_replicas %d\n", n, nmax,
           first, cap);
    printf("%-5s %-5s %8s %7s %-12s %9s  %s\n", "alpha", "beta", "replicas", "batches",
           "stopped", "seconds", "noise_limited");
    const double alphas[] = {0.9, 0.7}, betas[] = {0.0, -0.5, -0.8};
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 3; b++) {
            double t0 = now();
            json_t *doc = run("{\"kind\":\"dsmc\",\"alpha\":%g,\"beta\":%g,\"particles\":%ld,"
                              "\"replicas\":%d,\"collisions\":%g,\"samples\":40,\"seed\":1,"
                              "\"resolve\":[\"N_r\"],\"max_replicas\":%d}",
                              alphas[a], betas[b], n, first, nmax, cap);
            double secs = now() - t0;
            const json_t *pr = json_object_get(doc, "precision");
            char *lim = json_dumps(json_object_get(pr, "noise_limited"), JSON_COMPACT);
            printf("%-5g %-5g %8.0f %7.0f %-12s %9.2f  %s\n", alphas[a], betas[b],
                   num(pr, "replicas"), num(pr, "batches"),
                   json_string_value(json_object_get(pr, "stopped")), secs, lim ? lim : "?");
            fflush(stdout);
            free(lim);
            json_decref(doc);
        }
    char job[512];
    snprintf(job, sizeof job,
             "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":-0.5,\"particles\":%ld,\"replicas\":%d,"
             "\"collisions\":%g,\"samples\":40,\"seed\":1,\"threads\":0}", n * 100, first, nmax);
    ticker t = {.every = every};
    double plain = timed(job, NULL), with = timed(job, &t);
    printf("# checkpoints: %s\n", job);
    printf("without: %.3f s; every %g s: %.3f s (%+.1f %%), %d taken, %zu bytes each = %.1f "
           "bytes per particle of one replica (%.1f per particle of the %d replicas; the "
           "replicas in flight carry their state, those done their records)\n",
           plain, every, with, 100 * (with / plain - 1), t.taken, t.bytes,
           (double)t.bytes / ((double)n * 100), (double)t.bytes / ((double)n * 100 * first),
           first);
    return 0;
}
