/* test_gs_job.c — theory jobs through rg_params_from_text + rg_job_run: the result document
 * (the API contract), bad jobs refused with the field named, engine errors, progress and
 * cancellation. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gs.h"
#include "job.h"
#include "params.h"
#include "testlib.h"

#define LEN(a) (sizeof(a) / sizeof((a)[0]))

typedef struct {
    const char *body;
    rg_status code;    /* expected status of parse + run */
    const char *field; /* field named on failure */
} job_case;

static const job_case cases[] = {
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0.4}", RG_OK, ""},
    {"{\"kind\":\"theory\",\"alpha\":0.7,\"beta\":-0.575,\"samples\":50}", RG_OK, ""},
    {"{\"kind\":\"theory\",\"alpha\":1,\"beta\":1,\"theta0\":3,\"spacing\":\"linear\"}", RG_OK, ""},
    /* theta0 far from theta_s: huge first rates, the stiff integrator */
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"theta0\":1e-6}", RG_OK, ""},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0.9,\"theta0\":1e6}", RG_OK, ""},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-0.99999,\"collisions\":1e8}", RG_OK, ""},
    /* smooth spheres: the cumulants' stationary point, theta null (checked below) */
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-1}", RG_OK, ""},
    {"{\"kind\":\"theory\",\"alpha\":1.2,\"beta\":0}", RG_EINVAL, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-1.5}", RG_EINVAL, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":1}", RG_EINVAL, "kappa"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"theta0\":-1}", RG_EINVAL, "theta0"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"collisions\":0}", RG_EINVAL, "collisions"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"samples\":1000000}", RG_EINVAL, "samples"},
    {"{\"kind\":\"theory\",\"alpha\":0.9}", RG_EINVAL, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"seed\":1}", RG_EINVAL, "seed"},
};

static rg_status run(const char *body, const rg_hooks *hooks, json_t **doc, rg_error *err)
{
    rg_params p;
    *doc = NULL;
    rg_error_clear(err);
    rg_status s = rg_params_from_text(body, strlen(body), NULL, &p, err);
    return s != RG_OK ? s : rg_job_run(&p, hooks, doc, err);
}

static double get(const json_t *o, const char *path)
{
    /* "a.b" → o["a"]["b"] */
    char buf[64];
    snprintf(buf, sizeof buf, "%s", path);
    const json_t *v = o;
    for (char *tok = strtok(buf, "."); tok && v; tok = strtok(NULL, "."))
        v = json_object_get(v, tok);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* Whether a JSON text has a bare nan/inf/Infinity value (not inside a string, where the notes
 * may say "infinite"): a value token starts after ':', ',', '[' or '-'. */
static int bare_nonfinite(const char *t)
{
    int in_str = 0;
    for (const char *p = t; *p; p++) {
        if (*p == '"' && (p == t || p[-1] != '\\'))
            in_str = !in_str;
        else if (!in_str && strchr(":,[-", *p) &&
                 (!strncmp(p + 1, "nan", 3) || !strncmp(p + 1, "inf", 3) ||
                  !strncmp(p + 1, "Inf", 3) || !strncmp(p + 1, "NaN", 3)))
            return 1;
    }
    return 0;
}

typedef struct { int calls, cancel_at; double last; int monotone; } prog;

static int on_progress(void *ctx, double f)
{
    prog *p = ctx;
    if (f < p->last || f < 0.0 || f > 1.0)
        p->monotone = 0;
    p->last = f;
    return ++p->calls >= p->cancel_at;
}

int main(void)
{
    for (size_t i = 0; i < LEN(cases); i++) {
        json_t *doc;
        rg_error err;
        rg_status s = run(cases[i].body, NULL, &doc, &err);
        CHECK(s == cases[i].code, "%s: status %d, expected %d (%s)", cases[i].body, s,
              cases[i].code, err.message);
        if (s == RG_OK && json_is_number(json_object_get(json_object_get(doc, "stationary"),
                                                         "theta"))) {
            /* the evolution reaches the stationary state */
            const json_t *th = json_object_get(json_object_get(doc, "curves"), "theta");
            double end = json_number_value(json_array_get(th, json_array_size(th) - 1));
            double ths = json_number_value(
                json_object_get(json_object_get(doc, "stationary"), "theta"));
            if (json_number_value(json_object_get(json_object_get(doc, "params"), "collisions")) >
                20.0 * json_number_value(json_object_get(json_object_get(doc, "relaxation"),
                                                         "tau_slowest")))
                CHECK(fabs(end / ths - 1.0) < 1e-8, "%s: theta ends at %.12g, stationary %.12g",
                      cases[i].body, end, ths);
        }
        if (cases[i].code != RG_OK)
            CHECK(doc == NULL && strcmp(err.field, cases[i].field) == 0 && err.message[0],
                  "%s: field \"%s\", expected \"%s\"", cases[i].body, err.field, cases[i].field);
        json_decref(doc);
    }

    /* The document of the paper's case alpha = 0.9, beta = 0. */
    json_t *doc;
    rg_error err;
    prog pg = {0, 1 << 30, 0.0, 1};
    rg_hooks hooks = {.progress = on_progress, .ctx = &pg};
    rg_status s = run("{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0.4,\"samples\":64}",
                      &hooks, &doc, &err);
    if (CHECK(s == RG_OK && doc, "job: %s", err.message)) {
        static const char *const keys[] = {"kind", "params", "engine_version", "theta_maxwell",
                                           "stationary", "eigenvalues", "relaxation", "curves",
                                           "distributions"};
        for (size_t k = 0; k < LEN(keys); k++)
            CHECK(json_object_get(doc, keys[k]) != NULL, "document has \"%s\"", keys[k]);
        rg_gs_state st;
        rg_gs_stationary(0.9, 0.0, 0.4, &st, &err);
        CHECK_NEAR(get(doc, "stationary.theta"), st.theta, 1e-14, "stationary.theta");
        CHECK_NEAR(get(doc, "stationary.a02"), st.a02, 1e-14, "stationary.a02");
        CHECK_NEAR(get(doc, "theta_maxwell"), rg_gs_theta_maxwell(0.9, 0.0, 0.4), 1e-14,
                   "theta_maxwell");
        rg_gs_relaxation nr;
        double tau_s;
        rg_gs_relaxation_periods(0.9, 0.0, 0.4, 1.0, &nr, &tau_s, &err);
        CHECK_NEAR(get(doc, "relaxation.tau_slowest"), tau_s, 1e-12, "tau_slowest");
        CHECK_NEAR(get(doc, "relaxation.N_r.max"), nr.max, 1e-9, "N_r.max");
        CHECK_NEAR(get(doc, "relaxation.N_r.a11"), nr.a11, 1e-9, "N_r.a11");
        const json_t *eig = json_object_get(doc, "eigenvalues");
        CHECK(json_array_size(eig) == RG_GS_DIM, "five eigenvalues");
        double prev = 0.0;
        for (size_t k = 0; k < json_array_size(eig); k++) {
            double re = get(json_array_get(eig, k), "re");
            CHECK(re < 0.0 && (k == 0 || re <= prev), "eigenvalue %zu Re %g < 0, sorted", k, re);
            CHECK(isfinite(get(json_array_get(eig, k), "im")), "im present");
            prev = re;
        }
        CHECK_NEAR(-1.0 / get(json_array_get(eig, 0), "re"), tau_s, 1e-12,
                   "tau_slowest = -1/Re(s) of the first");
        const json_t *cv = json_object_get(doc, "curves");
        static const char *const cols[] = {"N", "tau", "theta", "a20", "a02", "a11", "a00_1"};
        for (size_t k = 0; k < LEN(cols); k++)
            CHECK(json_array_size(json_object_get(cv, cols[k])) == 64, "curves.%s has 64 points",
                  cols[k]);
        const json_t *Nc = json_object_get(cv, "N"), *th = json_object_get(cv, "theta");
        CHECK(json_number_value(json_array_get(Nc, 0)) == 0.0 &&
                  json_number_value(json_array_get(Nc, 63)) == 1000.0,
              "grid from 0 to collisions");
        CHECK(json_number_value(json_array_get(th, 0)) == 1.0, "theta starts at theta0");
        CHECK_NEAR(json_number_value(json_array_get(th, 63)), st.theta, 1e-10,
                   "theta ends at the stationary value");
        const json_t *ds = json_object_get(doc, "distributions");
        CHECK(json_array_size(json_object_get(ds, "c")) == 201 &&
                  json_array_size(json_object_get(ds, "phi_w")) == 201,
              "distributions on 201 points");
        CHECK(pg.calls >= 2 && pg.monotone && pg.last == 1.0,
              "progress %d calls, monotone, ends at 1", pg.calls);
        char *text = rg_json_dump(doc);
        CHECK(text && strstr(text, "\"kind\":\"theory\"") && !strstr(text, "nan"), "serializes");
        free(text);
    }
    json_decref(doc);

    /* alpha = beta = 1: the cumulants' N_r is undefined (X_s = 0) and written as null. */
    s = run("{\"kind\":\"theory\",\"alpha\":1,\"beta\":1,\"theta0\":2}", NULL, &doc, &err);
    if (CHECK(s == RG_OK, "%s", err.message)) {
        const json_t *n = json_object_get(json_object_get(doc, "relaxation"), "N_r");
        CHECK(json_is_null(json_object_get(n, "a20")) && json_is_null(json_object_get(n, "a00_1")),
              "N_r of zero cumulants is null");
        CHECK(get(doc, "relaxation.N_r.max") == get(doc, "relaxation.N_r.theta"),
              "max ignores the undefined ones");
    }
    json_decref(doc);

    /* Smooth spheres (beta = -1) for several alpha and kappa: the job succeeds with the
     * cumulants' stationary point (a02 = 0, a11 = a00_1 = 0, a20 that of rg_gs_stationary),
     * "theta": null and a note (theta0 at alpha = 1, where theta stays), the four eigenvalues
     * of the cumulant subsystem (the first 0), tau_slowest null, N_r of theta null and max =
     * N_r of a20, curves ending at the stationary cumulants with ln_theta beside theta (null
     * where exp(ln theta) overflows), and a document that serializes without nan/inf. */
    typedef struct { double alpha, kappa, collisions; } smooth_job;
    static const smooth_job sj[] = {{0.9, 0.4, 1000}, {0.5, 0.1, 1e4}, {0.0, 2.0 / 3, 1e8},
                                    {0.99, 0.05, 1e8}, {1.0, 0.4, 1000}};
    for (size_t i = 0; i < LEN(sj); i++) {
        char body[200];
        snprintf(body, sizeof body,
                 "{\"kind\":\"theory\",\"alpha\":%g,\"beta\":-1,\"kappa\":%.17g,"
                 "\"collisions\":%g,\"theta0\":2,\"samples\":80}",
                 sj[i].alpha, sj[i].kappa, sj[i].collisions);
        s = run(body, NULL, &doc, &err);
        if (!CHECK(s == RG_OK && doc, "%s: %s", body, err.message)) {
            json_decref(doc);
            continue;
        }
        rg_gs_state st;
        rg_gs_stationary(sj[i].alpha, -1.0, sj[i].kappa, &st, &err);
        const json_t *so = json_object_get(doc, "stationary");
        const int elastic = sj[i].alpha == 1.0;
        CHECK(elastic ? get(doc, "stationary.theta") == 2.0
                      : json_is_null(json_object_get(so, "theta")),
              "%s: stationary theta null (theta0 when elastic)", body);
        CHECK(json_is_string(json_object_get(so, "note")) &&
                  json_is_string(json_object_get(json_object_get(doc, "relaxation"), "note")),
              "%s: notes present", body);
        CHECK(get(doc, "stationary.a02") == 0.0 && get(doc, "stationary.a20") == st.a20 &&
                  fabs(get(doc, "stationary.a11")) < 1e-15 &&
                  fabs(get(doc, "stationary.a00_1")) < 1e-15,
              "%s: stationary cumulants", body);
        const json_t *eig = json_object_get(doc, "eigenvalues");
        CHECK(json_array_size(eig) == 4 && get(json_array_get(eig, 0), "re") == 0.0 &&
                  get(json_array_get(eig, 1), "re") < 0.0 &&
                  get(json_array_get(eig, 3), "re") <= get(json_array_get(eig, 1), "re"),
              "%s: four eigenvalues, the first 0", body);
        const json_t *rel = json_object_get(doc, "relaxation"),
                     *nr = json_object_get(rel, "N_r");
        CHECK(json_is_null(json_object_get(rel, "tau_slowest")), "%s: tau_slowest null", body);
        CHECK(elastic ? get(doc, "relaxation.N_r.theta") == 0.0 &&
                            get(doc, "relaxation.N_r.max") == 0.0
                      : json_is_null(json_object_get(nr, "theta")) &&
                            get(doc, "relaxation.N_r.max") == get(doc, "relaxation.N_r.a20") &&
                            get(doc, "relaxation.N_r.a20") > 0.0,
              "%s: N_r theta null, max = N_r a20", body);
        CHECK(json_is_null(json_object_get(nr, "a02")) && json_is_null(json_object_get(nr, "a11")),
              "%s: N_r of zero cumulants null", body);
        const json_t *cv = json_object_get(doc, "curves");
        const json_t *lt = json_object_get(cv, "ln_theta"), *th = json_object_get(cv, "theta");
        size_t n = json_array_size(lt);
        CHECK(n == 80 && json_array_size(th) == 80, "%s: ln_theta curve", body);
        int ok = 1;
        for (size_t k = 0; k < n; k++) {
            double l = json_number_value(json_array_get(lt, k));
            const json_t *t = json_array_get(th, k);
            ok &= json_is_number(json_array_get(lt, k));
            ok &= l > 709.0 ? json_is_null(t) || json_number_value(t) > 1e307
                            : fabs(json_number_value(t) / exp(l) - 1.0) < 1e-14;
        }
        CHECK(ok, "%s: theta = exp(ln_theta), null past overflow", body);
        double a20end = json_number_value(json_array_get(json_object_get(cv, "a20"), n - 1));
        CHECK(fabs(a20end - st.a20) < 1e-10, "%s: a20 ends at %.12g vs %.12g", body, a20end, st.a20);
        char *text = rg_json_dump(doc);
        CHECK(text && !bare_nonfinite(text), "%s: serializes", body);
        free(text);
        json_decref(doc);
    }

    /* Cancellation: the job stops at the first progress call that asks it to, with no doc. */
    for (int at = 1; at <= 3; at++) {
        prog pc = {0, at, 0.0, 1};
        rg_hooks hc = {.progress = on_progress, .ctx = &pc};
        s = run("{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-0.9,\"samples\":400}", &hc, &doc,
                &err);
        CHECK(s == RG_ECANCELLED && doc == NULL && pc.calls == at,
              "cancel at call %d: status %d after %d calls", at, s, pc.calls);
        json_decref(doc);
    }
    return rg_test_done();
}
