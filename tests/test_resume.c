/* test_resume.c — checkpoints and resume through rg_job_run (core/physics/hooks.h): a DSMC and
 * an MD job take checkpoints at chosen progress values; each state resumed in a fresh run gives
 * the document of the uninterrupted run byte for byte (rg_json_dump, less wall_seconds,
 * collisions_per_second, threads_used and the job's own "threads"), with 1 or 2 threads
 * whatever the saving run had. Damaged, truncated and foreign states are refused
 * (resume_refused) and the run still gives the right document. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "params.h"
#include "testlib.h"

#define MAX_STATES 8

typedef struct {
    const double *at;  /* progress values at which a checkpoint is due, increasing */
    int nat, next;
    double fraction;   /* the last progress reported */
    unsigned char *state[MAX_STATES];
    size_t len[MAX_STATES];
    double taken_at[MAX_STATES];
    int nstates;
    int refused;
    char why[256];
} watch;

static int on_progress(void *ctx, double f)
{
    watch *w = ctx;
    CHECK(f >= w->fraction, "progress went back from %g to %g", w->fraction, f);
    w->fraction = f;
    return 0;
}

static int on_due(void *ctx)
{
    watch *w = ctx;
    if (w->next >= w->nat || w->fraction < w->at[w->next])
        return 0;
    while (w->next < w->nat && w->fraction >= w->at[w->next])
        w->next++;
    return 1;
}

static int on_checkpoint(void *ctx, const void *state, size_t len)
{
    watch *w = ctx;
    if (w->nstates == MAX_STATES)
        return 1;
    w->state[w->nstates] = malloc(len);
    if (!CHECK(w->state[w->nstates] != NULL, "out of memory"))
        return 1;
    memcpy(w->state[w->nstates], state, len);
    w->len[w->nstates] = len;
    w->taken_at[w->nstates++] = w->fraction;
    return 0;
}

static void on_refused(void *ctx, const char *why)
{
    watch *w = ctx;
    w->refused++;
    snprintf(w->why, sizeof w->why, "%s", why);
}

/* The document of `job` with `threads` as rg_json_dump gives it, less what may differ. */
static char *run(const char *job, int threads, watch *w, const void *resume, size_t resume_len)
{
    rg_params p;
    rg_error err;
    if (!CHECK(rg_params_from_text(job, strlen(job), NULL, &p, &err) == RG_OK, "job: %s",
               err.message))
        return NULL;
    p.threads = threads;
    rg_hooks hooks = {.progress = on_progress, .ctx = w, .checkpoint_due = on_due,
                      .checkpoint = on_checkpoint, .resume = resume, .resume_len = resume_len,
                      .resume_refused = on_refused};
    json_t *doc = NULL;
    rg_status s = rg_job_run(&p, w ? &hooks : NULL, &doc, &err);
    if (!CHECK(s == RG_OK, "run: %s", err.message))
        return NULL;
    json_object_del(doc, "wall_seconds");
    json_object_del(doc, "collisions_per_second");
    json_object_del(doc, "threads_used");
    json_object_del(json_object_get(doc, "params"), "threads");
    char *text = rg_json_dump(doc);
    json_decref(doc);
    return text;
}

static void free_states(watch *w)
{
    for (int i = 0; i < w->nstates; i++)
        free(w->state[i]);
}

/* Runs `job` uninterrupted, then with checkpoints at `at`, then resumes every state. */
/* Runs the job of `fmt` (its collisions, then its seed) uninterrupted, then with checkpoints
 * at `at`, then resumes every state. A machine fast enough to finish before two checkpoints
 * (the runner polls every 0.1 s) gets the job 4 times longer, up to 64 times. */
static void resume_job(const char *name, const char *fmt, int collisions, int seed,
                       const double *at, int nat)
{
    char job[512], foreign_job[512];
    char *want = NULL, *with = NULL;
    watch w;
    for (int c = collisions;; c *= 4) {
        snprintf(job, sizeof job, fmt, c, seed);
        snprintf(foreign_job, sizeof foreign_job, fmt, c, seed + 1);
        want = run(job, 2, NULL, NULL, 0);
        w = (watch){.at = at, .nat = nat};
        with = run(job, 2, &w, NULL, 0);
        if (!want || !with || w.nstates >= 2 || c >= 64 * collisions)
            break;
        free(want), free(with);
        free_states(&w);
    }
    if (!want || !with)
        goto out;
    CHECK(strcmp(want, with) == 0, "%s: taking checkpoints changed the document", name);
    CHECK(w.nstates >= 2, "%s: %d checkpoints taken (the job is too short to test)", name,
          w.nstates);
    for (int i = 0; i < w.nstates; i++) {
        watch r = {.at = NULL};
        char *got = run(job, 1 + i % 2, &r, w.state[i], w.len[i]);
        CHECK(r.refused == 0, "%s: state %d refused: %s", name, i, r.why);
        CHECK(got && strcmp(got, want) == 0,
              "%s: resumed at progress %.3f with %d thread(s): the document differs", name,
              w.taken_at[i], 1 + i % 2);
        free(got);
        printf("%s: state %d (progress %.3f, %zu bytes) resumed with %d thread(s): same bytes\n",
               name, i, w.taken_at[i], w.len[i], 1 + i % 2);
    }
    /* The states that must be refused, each still giving the right document. */
    const unsigned char *s0 = w.state[w.nstates - 1];
    size_t n0 = w.len[w.nstates - 1];
    unsigned char *bad = malloc(n0);
    if (!CHECK(bad != NULL, "out of memory"))
        goto out;
    const char *what[5] = {"a flipped byte", "a truncated state", "random bytes", "another job",
                           "a state whose collisions do not add up (checksum recomputed)"};
    for (int c = 0; c < 5; c++) {
        size_t n = n0;
        memcpy(bad, s0, n0);
        if (c == 0)
            bad[n0 / 2] ^= 0x10;
        else if (c == 1)
            n = n0 - 9;
        else if (c == 2)
            for (size_t i = 0; i < n; i++)
                bad[i] = (unsigned char)(i * 2654435761u >> 13);
        else if (c == 4) {
            /* the collisions done (core/physics/sim_checkpoint.c's format: after the tag, the
             * format, 20 job words and three u32) one more, and a checksum that fits */
            bad[4 + 4 + 20 * 8 + 3 * 4] += 1;
            uint64_t h = 1469598103934665603ULL;
            for (size_t i = 0; i < n - 8; i++)
                h = (h ^ bad[i]) * 1099511628211ULL;
            for (int i = 0; i < 8; i++)
                bad[n - 8 + i] = (unsigned char)(h >> (8 * i));
        }
        watch f = {.at = NULL}, r = {.at = NULL};
        const void *state = bad;
        if (c == 3) { /* a state of the same shape from another seed */
            static const double first[] = {0.0};
            f.at = first, f.nat = 1;
            char *other = run(foreign_job, 2, &f, NULL, 0);
            free(other);
            if (!CHECK(f.nstates == 1, "%s: the foreign job took no checkpoint", name))
                continue;
            state = f.state[0], n = f.len[0];
        }
        char *got = run(job, 2, &r, state, n);
        CHECK(r.refused == 1, "%s: %s was not refused", name, what[c]);
        CHECK(got && strcmp(got, want) == 0, "%s: after refusing %s the document differs", name,
              what[c]);
        printf("%s: %s refused: %s\n", name, what[c], r.why);
        free(got);
        free_states(&f);
    }
    free(bad);
out:
    free(want), free(with);
    free_states(&w);
}

int main(void)
{
    static const double at[] = {0.0, 0.2, 0.45, 0.7, 0.9};
    resume_job("dsmc",
               "{\"kind\":\"dsmc\",\"alpha\":0.8,\"beta\":-0.5,\"particles\":4000,\"replicas\":3,"
               "\"collisions\":%d,\"samples\":14,\"seed\":%d}",
               150, 21, at, 5);
    resume_job("md",
               "{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"particles\":400,\"replicas\":3,"
               "\"collisions\":%d,\"samples\":10,\"packing_fraction\":0.02,\"seed\":%d}",
               40, 5, at, 5);
    /* A theory job keeps no state: a resume is refused and the job runs afresh. */
    watch th = {.at = NULL};
    char *got = run("{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"samples\":10}", 1, &th,
                    "RGRN", 4);
    CHECK(got && th.refused == 1, "a theory job refuses a resume state (%d)", th.refused);
    free(got);
    return rg_test_done();
}
