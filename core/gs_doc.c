/* gs_doc.c — the theory job's result document (DESIGN.md §3, the API contract):
 * theta_maxwell, stationary, eigenvalues, relaxation, curves and distributions, computed by the
 * GS theory of gs.c with one workspace per job. */
#include <math.h>
#include <stdlib.h>

#include "gs.h"
#include "job.h"

/* The distributions' grid: c (and w) from 0 to DIST_MAX in DIST_POINTS points. */
#define DIST_POINTS 201
#define DIST_MAX 5.0

/* A number, or null where it is undefined (NaN, or infinite). */
static json_t *num(double x)
{
    return isfinite(x) ? json_real(x) : json_null();
}

static json_t *state_obj(const rg_gs_state *s)
{
    return json_pack("{s:o,s:o,s:o,s:o,s:o}", "theta", num(s->theta), "a20", num(s->a20), "a02",
                     num(s->a02), "a11", num(s->a11), "a00_1", num(s->a00_1));
}

/* Builds the curves object from the evolution on the job's grid. NULL on OOM. */
static json_t *curves_obj(const double *N, const double *tau, const rg_gs_state *s, int n,
                          double *col)
{
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    int bad = json_object_set_new(o, "N", rg_json_array_of(N, n));
    bad |= json_object_set_new(o, "tau", rg_json_array_of(tau, n));
    static const char *const names[] = {"theta", "a20", "a02", "a11", "a00_1"};
    for (int q = 0; q < 5 && !bad; q++) {
        for (int i = 0; i < n; i++)
            col[i] = q == 0 ? s[i].theta : q == 1 ? s[i].a20 : q == 2 ? s[i].a02
                   : q == 3 ? s[i].a11 : s[i].a00_1;
        bad |= json_object_set_new(o, names[q], rg_json_array_of(col, n));
    }
    if (bad) {
        json_decref(o);
        return NULL;
    }
    return o;
}

rg_status rg_theory_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc, rg_error *err)
{
    const double al = p->alpha, be = p->beta, ka = p->kappa;
    const int n = p->samples;
    rg_status st = RG_OK;
    rg_gs_work *w = rg_gs_work_alloc();
    double *N = malloc((size_t)n * sizeof *N), *tau = malloc((size_t)n * sizeof *tau);
    double *col = malloc((size_t)(n > DIST_POINTS ? n : DIST_POINTS) * sizeof *col);
    rg_gs_state *curve = malloc((size_t)n * sizeof *curve);
    double x[DIST_POINTS], phi_c[DIST_POINTS], phi_w[DIST_POINTS];
    if (w == NULL || N == NULL || tau == NULL || col == NULL || curve == NULL) {
        st = rg_fail(err, RG_ENOMEM, "samples", "out of memory for a theory job of %d samples", n);
        goto done;
    }

    /* Stationary state, its stability and the relaxation periods. */
    rg_gs_state stat;
    double re[RG_GS_DIM], im[RG_GS_DIM];
    rg_gs_relaxation nr;
    if ((st = rg_gs_stationary_work(w, al, be, ka, &stat, err)) != RG_OK)
        goto done;
    if ((st = rg_gs_eigenvalues(w, al, be, ka, &stat, re, im, err)) != RG_OK)
        goto done;
    double tau_slowest = -1.0 / re[0];
    if (!(re[0] < 0.0)) {
        st = rg_fail(err, RG_ENUMERIC, "beta",
                     "the stationary state is not stable (eigenvalue with Re = %g >= 0)", re[0]);
        goto done;
    }
    if (rg_hooks_progress(hooks, 0.05)) {
        st = rg_fail(err, RG_ECANCELLED, "", "cancelled");
        goto done;
    }
    if ((st = rg_gs_relax(w, al, be, ka, p->theta0, &stat, tau_slowest, &nr, hooks, 0.05, 0.5,
                          err)) != RG_OK)
        goto done;

    /* The evolution on the job's grid, and the GS marginals at the stationary state. */
    rg_grid_fill(p, N);
    st = rg_gs_evolve(w, al, be, ka, p->theta0, &stat, tau_slowest, N, n, curve, tau, hooks, 0.5,
                      0.95, err);
    if (st != RG_OK)
        goto done;
    for (int i = 0; i < DIST_POINTS; i++)
        x[i] = DIST_MAX * i / (DIST_POINTS - 1);
    rg_gs_marginals(&stat, x, DIST_POINTS, phi_c, phi_w);

    json_t *eig = json_array();
    for (int i = 0; eig && i < RG_GS_DIM; i++)
        if (json_array_append_new(eig, json_pack("{s:f,s:f}", "re", re[i], "im", im[i]))) {
            json_decref(eig);
            eig = NULL;
        }
    int bad = eig == NULL;
    bad |= json_object_set_new(doc, "theta_maxwell", num(rg_gs_theta_maxwell(al, be, ka)));
    bad |= json_object_set_new(doc, "stationary", state_obj(&stat));
    bad |= json_object_set_new(doc, "eigenvalues", eig);
    bad |= json_object_set_new(
        doc, "relaxation",
        json_pack("{s:o,s:{s:o,s:o,s:o,s:o,s:o,s:o}}", "tau_slowest", num(tau_slowest), "N_r",
                  "theta", num(nr.theta), "a20", num(nr.a20), "a02", num(nr.a02), "a11",
                  num(nr.a11), "a00_1", num(nr.a00_1), "max", num(nr.max)));
    bad |= json_object_set_new(doc, "curves", curves_obj(N, tau, curve, n, col));
    bad |= json_object_set_new(doc, "distributions",
                               json_pack("{s:o,s:o,s:o,s:o}", "c", rg_json_array_of(x, DIST_POINTS),
                                         "phi_c", rg_json_array_of(phi_c, DIST_POINTS), "w",
                                         rg_json_array_of(x, DIST_POINTS), "phi_w",
                                         rg_json_array_of(phi_w, DIST_POINTS)));
    if (bad) {
        st = rg_fail(err, RG_ENOMEM, "", "out of memory building the theory document");
        goto done;
    }
    rg_hooks_progress(hooks, 1.0);

done:
    rg_gs_work_free(w);
    free(N);
    free(tau);
    free(col);
    free(curve);
    return st;
}
