/* test_precision.c — jobs at a chosen precision (target_se, resolve, max_replicas): they stop
 * when their targets are met (and the se they report meets them), give the same bits with 1
 * and 2 threads and the same replicas as a plain job of that many, stop at max_replicas saying
 * so, resolve N_r until nothing is noise-limited, resume exactly from a checkpoint in a later
 * batch; bad fields are refused naming the field; the cache keys of plain jobs are unchanged;
 * rg_params_physics_key and rg_precision_met. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "params.h"
#include "testlib.h"

typedef struct {
    double fraction;
    int due_after; /* a checkpoint is due once the progress passes this (> 1: never) */
    unsigned char *state;
    size_t len;
    int refused;
} watch;

static int on_progress(void *ctx, double f)
{
    watch *w = ctx;
    CHECK(f >= w->fraction && f <= 1.0, "progress %g after %g", f, w->fraction);
    w->fraction = f;
    return 0;
}

static int on_due(void *ctx)
{
    watch *w = ctx;
    return w->state == NULL && w->fraction * 100 >= w->due_after;
}

static int on_checkpoint(void *ctx, const void *state, size_t len)
{
    watch *w = ctx;
    w->state = malloc(len);
    if (w->state)
        memcpy(w->state, state, len), w->len = len;
    return 0;
}

static void on_refused(void *ctx, const char *why)
{
    ((watch *)ctx)->refused++;
    printf("refused: %s\n", why);
}

static int parse(const char *job, rg_params *p)
{
    rg_error err;
    return CHECK(rg_params_from_text(job, strlen(job), NULL, p, &err) == RG_OK, "%s: %s", job,
                 err.message);
}

/* Runs `job` with `threads`; the document, less what may differ between runs, in *text. */
static json_t *run(const char *job, int threads, watch *w, char **text)
{
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    if (!parse(job, &p))
        return NULL;
    p.threads = threads;
    rg_hooks hooks = {.progress = on_progress, .ctx = w, .checkpoint_due = on_due,
                      .checkpoint = on_checkpoint, .resume_refused = on_refused};
    if (w && w->state)
        hooks.resume = w->state, hooks.resume_len = w->len, hooks.checkpoint = NULL;
    if (!CHECK(rg_job_run(&p, w ? &hooks : NULL, &doc, &err) == RG_OK, "run: %s", err.message))
        return NULL;
    json_object_del(doc, "wall_seconds");
    json_object_del(doc, "collisions_per_second");
    json_object_del(doc, "threads_used");
    json_object_del(json_object_get(doc, "params"), "threads");
    if (text)
        *text = rg_json_dump(doc);
    return doc;
}

static const json_t *get(const json_t *doc, const char *a, const char *b)
{
    return json_object_get(json_object_get(doc, a), b);
}

#define TARGET_JOB                                                                                 \
    "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":2000,\"replicas\":2,"              \
    "\"collisions\":20,\"samples\":12,\"seed\":3,\"target_se\":{\"a20\":0.004,\"a02\":0.01}}"

static void targets(void)
{
    char *t2 = NULL, *t1 = NULL;
    watch w = {.due_after = 200};
    json_t *doc = run(TARGET_JOB, 2, &w, &t2);
    json_t *doc1 = run(TARGET_JOB, 1, NULL, &t1);
    if (!doc || !doc1)
        return;
    CHECK(strcmp(t1, t2) == 0, "a precision job gives the same bytes with 1 and 2 threads");
    const json_t *pr = json_object_get(doc, "precision");
    CHECK(strcmp(json_string_value(json_object_get(pr, "stopped")), "target_met") == 0,
          "the targets were met (stopped: %s)", json_string_value(json_object_get(pr, "stopped")));
    int R = (int)json_integer_value(json_object_get(pr, "replicas"));
    int B = (int)json_integer_value(json_object_get(pr, "batches"));
    CHECK(R > 2 && R % 2 == 0 && B >= 2, "more than one batch, in multiples of 2 (R %d, B %d)",
          R, B);
    double a20 = json_number_value(get(pr, "reached_se", "a20"));
    double a02 = json_number_value(get(pr, "reached_se", "a02"));
    CHECK(a20 <= 0.004 && a02 <= 0.01, "the se reached meet the targets (%g, %g)", a20, a02);
    CHECK(a20 == json_number_value(get(doc, "stationary_se", "a20")),
          "reached_se is the document's stationary_se");
    CHECK(json_equal(json_object_get(pr, "noise_limited"), get(doc, "relaxation", "noise_limited")),
          "precision.noise_limited is relaxation.noise_limited");
    /* A plain job of R replicas has the same replicas: the same numbers. */
    char plain[256];
    snprintf(plain, sizeof plain,
             "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":2000,\"replicas\":%d,"
             "\"collisions\":20,\"samples\":12,\"seed\":3}", R);
    json_t *pd = run(plain, 2, NULL, NULL);
    char *a = pd ? rg_json_dump(json_object_get(pd, "curves")) : NULL;
    char *b = rg_json_dump(json_object_get(doc, "curves"));
    CHECK(a && b && strcmp(a, b) == 0, "a plain job of %d replicas gives the same curves", R);
    CHECK(pd && json_equal(json_object_get(pd, "stationary_se"),
                           json_object_get(doc, "stationary_se")),
          "… and the same stationary se");
    /* rg_precision_met against this document. */
    rg_params q;
    if (parse(TARGET_JOB, &q))
        CHECK(rg_precision_met(&q, doc) == 1, "the job's own document meets it");
    q.target_se[2] = a02 / 2; /* (a02) */
    CHECK(rg_precision_met(&q, doc) == 0, "a smaller target is not met");
    if (parse("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":2,"
              "\"resolve\":[\"N_r\"]}", &q))
        CHECK(rg_precision_met(&q, doc) == 0,
              "resolve is not met while something is noise-limited");
    if (parse("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":2}", &q))
        CHECK(rg_precision_met(&q, doc) == 1, "a plain request of fewer replicas is met");
    q.replicas = R + 1;
    CHECK(rg_precision_met(&q, doc) == 0, "a plain request of more replicas is not");
    CHECK(rg_precision_met(&q, NULL) == 0, "no document meets nothing");
    free(a), free(b), free(t1), free(t2);
    json_decref(pd), json_decref(doc), json_decref(doc1);
}

/* A checkpoint taken in a later batch resumes to the same bytes (a machine that finishes the
 * job before the runner's 0.1 s poll sees it past 60 % gets it with 4 times the particles, up
 * to 64 times). */
static void resume_in_batch(void)
{
    char job[512], *want = NULL, *got = NULL;
    watch w = {.state = NULL};
    for (int n = 2000; n <= 128000 && w.state == NULL; n *= 4) {
        snprintf(job, sizeof job, "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":%d,"
                 "\"replicas\":2,\"collisions\":20,\"samples\":12,\"seed\":3,"
                 "\"target_se\":{\"a20\":%g,\"a02\":%g}}", n, 0.004 * sqrt(2000.0 / n),
                 0.01 * sqrt(2000.0 / n));
        w = (watch){.due_after = 60};
        json_decref(run(job, 2, &w, NULL));
    }
    if (!CHECK(w.state != NULL, "a checkpoint was taken in the precision job"))
        return;
    json_t *d0 = run(job, 2, NULL, &want);
    watch r = {.state = w.state, .len = w.len, .due_after = 200};
    json_t *d1 = run(job, 1, &r, &got);
    CHECK(r.refused == 0 && want && got && strcmp(want, got) == 0,
          "a precision job resumed at progress >= 0.6 with 1 thread gives the same bytes");
    json_decref(d0), json_decref(d1);
    free(want), free(got), free(w.state);
}

static void cap(void)
{
    json_t *doc = run("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1000,"
                      "\"replicas\":2,\"collisions\":5,\"samples\":8,\"target_se\":{\"a02\":1e-9},"
                      "\"max_replicas\":5}", 2, NULL, NULL);
    const json_t *pr = json_object_get(doc, "precision");
    CHECK(pr && strcmp(json_string_value(json_object_get(pr, "stopped")), "max_replicas") == 0 &&
              json_integer_value(json_object_get(pr, "replicas")) == 5,
          "an unreachable target stops at max_replicas = 5, naming it");
    CHECK(json_integer_value(get(doc, "params", "max_replicas")) == 5 &&
              json_number_value(get(json_object_get(doc, "params"), "target_se", "a02")) == 1e-9,
          "the precision fields are in the document's params");
    json_decref(doc);
}

/* N_r of every quantity, resolved. */
static void resolve(void)
{
    json_t *doc = run("{\"kind\":\"dsmc\",\"alpha\":0.3,\"beta\":-0.5,\"particles\":10000,"
                      "\"replicas\":8,\"collisions\":20,\"samples\":30,\"seed\":3,"
                      "\"resolve\":[\"N_r\"],\"max_replicas\":128}", 2, NULL, NULL);
    const json_t *pr = json_object_get(doc, "precision");
    CHECK(pr && json_array_size(json_object_get(pr, "noise_limited")) == 0 &&
              json_array_size(get(doc, "relaxation", "noise_limited")) == 0 &&
              strcmp(json_string_value(json_object_get(pr, "stopped")), "target_met") == 0,
          "resolve N_r ends with nothing noise-limited");
    printf("resolve: %lld replicas in %lld batches\n",
           (long long)json_integer_value(json_object_get(pr, "replicas")),
           (long long)json_integer_value(json_object_get(pr, "batches")));
    rg_params q;
    if (parse("{\"kind\":\"dsmc\",\"alpha\":0.3,\"beta\":-0.5,\"resolve\":[\"N_r\"]}", &q))
        CHECK(rg_precision_met(&q, doc) == 1, "the resolved document meets a resolve request");
    json_decref(doc);
}

static void refused(void)
{
    static const struct { const char *job, *field; } bad[] = {
        {"\"target_se\":0.01", "target_se"},
        {"\"target_se\":{}", "target_se"},
        {"\"target_se\":{\"a03\":0.01}", "target_se.a03"},
        {"\"target_se\":{\"T_t\":0.01}", "target_se.T_t"},
        {"\"target_se\":{\"a02\":0}", "target_se.a02"},
        {"\"target_se\":{\"a02\":-1}", "target_se.a02"},
        {"\"target_se\":{\"a20\":\"small\"}", "target_se.a20"},
        {"\"resolve\":\"N_r\"", "resolve"},
        {"\"resolve\":[\"tau\"]", "resolve"},
        {"\"resolve\":[]", "resolve"},
        {"\"max_replicas\":8", "max_replicas"},
        {"\"resolve\":[\"N_r\"],\"replicas\":8,\"max_replicas\":4", "max_replicas"},
        {"\"resolve\":[\"N_r\"],\"max_replicas\":100000", "max_replicas"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        char job[256];
        snprintf(job, sizeof job, "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,%s}", bad[i].job);
        rg_params p;
        rg_error err;
        rg_status s = rg_params_from_text(job, strlen(job), NULL, &p, &err);
        CHECK(s != RG_OK && strcmp(err.field, bad[i].field) == 0,
              "%s refused naming %s (got %s: %s)",
              bad[i].job, bad[i].field, s == RG_OK ? "accepted" : err.field, err.message);
    }
    rg_params p;
    rg_error err;
    const char *th = "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"target_se\":{\"a02\":0.1}}";
    CHECK(rg_params_from_text(th, strlen(th), NULL, &p, &err) != RG_OK &&
              strcmp(err.field, "target_se") == 0, "a theory job takes no target_se");
}

/* Plain jobs keep their keys; the precision fields are in the key when given; the physics key
 * leaves the sizes out. */
static void keys(void)
{
    rg_params a, b, c;
    if (!parse("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":4}", &a) ||
        !parse("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":2,"
               "\"target_se\":{\"a02\":0.01,\"a20\":0.5}}", &b) ||
        !parse("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":2,\"resolve\":[\"N_r\"],"
               "\"max_replicas\":32}", &c))
        return;
    char *ka = rg_params_canonical(&a), *kb = rg_params_canonical(&b);
    char *kc = rg_params_canonical(&c);
    char *pa = rg_params_physics_key(&a), *pb = rg_params_physics_key(&b);
    char *pc = rg_params_physics_key(&c);
    CHECK(ka && strcmp(ka, "{\"alpha\":0.9,\"average_from\":\"auto\",\"beta\":0,"
                           "\"collisions\":1e+02,"
                           "\"kappa\":0.4,\"kind\":\"dsmc\",\"particles\":100000,\"replicas\":4,"
                           "\"samples\":100,\"seed\":1,\"spacing\":\"log\",\"theta0\":1}") == 0,
          "a plain job's key is as before: %s", ka);
    CHECK(kb && strstr(kb, "\"max_replicas\":256,") &&
              strstr(kb, "\"target_se\":{\"a02\":0.01,\"a20\":0.5}"),
          "target_se and the default max_replicas are in the key: %s", kb);
    CHECK(kc && strstr(kc, "\"resolve\":[\"N_r\"]") && strstr(kc, "\"max_replicas\":32"),
          "resolve is in the key: %s", kc);
    CHECK(pa && pb && pc && strcmp(pa, pb) == 0 && strcmp(pa, pc) == 0 && !strstr(pa, "replicas"),
          "the physics key leaves out replicas and the precision fields: %s", pa);
    rg_params back;
    rg_error err;
    CHECK(kb && rg_params_from_text(kb, strlen(kb), NULL, &back, &err) == RG_OK &&
              memcmp(back.target_se, b.target_se, sizeof b.target_se) == 0 &&
              back.max_replicas == 256, "the canonical form reads back");
    free(ka), free(kb), free(kc), free(pa), free(pb), free(pc);
}

int main(void)
{
    refused();
    keys();
    cap();
    targets();
    resume_in_batch();
    resolve();
    return rg_test_done();
}
