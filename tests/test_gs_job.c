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
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-1}", RG_ENOROOT, "beta"},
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
        if (s == RG_OK) { /* the evolution reaches the stationary state */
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
    rg_hooks hooks = {on_progress, &pg};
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

    /* Cancellation: the job stops at the first progress call that asks it to, with no doc. */
    for (int at = 1; at <= 3; at++) {
        prog pc = {0, at, 0.0, 1};
        rg_hooks hc = {on_progress, &pc};
        s = run("{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-0.9,\"samples\":400}", &hc, &doc,
                &err);
        CHECK(s == RG_ECANCELLED && doc == NULL && pc.calls == at,
              "cancel at call %d: status %d after %d calls", at, s, pc.calls);
        json_decref(doc);
    }
    return rg_test_done();
}
