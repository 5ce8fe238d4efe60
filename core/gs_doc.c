/* gs_doc.c — the theory job's result document (docs/DESIGN.md, "Jobs, documents and the API contract", the API contract):
 * theta_maxwell, stationary, eigenvalues, relaxation, curves and distributions, computed by the
 * GS theory of gs.c with one workspace per job.
 *
 * Smooth spheres (beta = -1, see gs.h) succeed with: "stationary" holding the cumulants' fixed
 * point, "theta": null (it grows without bound; theta0 itself at alpha = 1, where it stays) and
 * a "note"; "eigenvalues" the four of the cumulant subsystem (the first exactly 0: a02 is
 * conserved); "relaxation": "tau_slowest" null, N_r of theta null, "max" over the defined ones
 * (a20's), and a "note"; "curves" with "ln_theta" besides "theta" (null where exp overflows). */
#include <math.h>
#include <stdlib.h>

#include "gs.h"
#include "engine.h"
#include "job.h"
#include "quantity.h"

/* The distributions' grid: c (and w) from 0 to DIST_MAX in DIST_POINTS points. */
#define DIST_POINTS 201
#define DIST_MAX 5.0


/* Quantity q (< RG_NSTATE) of a state: the table's state rows are rg_gs_state's fields. */
static double state_value(const rg_gs_state *s, int q)
{
    const double v[RG_NSTATE] = {s->theta, s->a20, s->a02, s->a11, s->a00_1};
    return v[q];
}

/* {"theta": …, …} of the state's five, in the table's order (NULL on OOM). */
static json_t *state_obj(const rg_gs_state *s)
{
    json_t *o = json_object();
    for (int q = 0; o && q < RG_NSTATE; q++)
        if (json_object_set_new(o, rg_quantity_name((rg_quantity)q), rg_json_number(state_value(s, q)))) {
            json_decref(o);
            return NULL;
        }
    return o;
}

/* Builds the curves object from the evolution on the job's grid (with ln theta when ln_theta
 * is given). NULL on OOM. */
static json_t *curves_obj(const double *N, const double *tau, const double *ln_theta,
                          const rg_gs_state *s, int n, double *col)
{
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    int bad = json_object_set_new(o, "N", rg_json_array_of(N, n));
    bad |= json_object_set_new(o, rg_quantity_name(RG_Q_TAU), rg_json_array_of(tau, n));
    for (int q = 0; q < RG_NSTATE && !bad; q++) {
        for (int i = 0; i < n; i++)
            col[i] = state_value(&s[i], q);
        bad |= json_object_set_new(o, rg_quantity_name((rg_quantity)q), rg_json_array_of(col, n));
    }
    if (ln_theta && !bad)
        bad |= json_object_set_new(o, rg_quantity_name(RG_Q_LN_THETA),
                                   rg_json_array_of(ln_theta, n));
    if (bad) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *rg_theory_distributions(double a20, double a02)
{
    double x[DIST_POINTS], phi_c[DIST_POINTS], phi_w[DIST_POINTS];
    for (int i = 0; i < DIST_POINTS; i++)
        x[i] = DIST_MAX * i / (DIST_POINTS - 1);
    const rg_gs_state s = {.a20 = a20, .a02 = a02}; /* the marginals depend on these two only */
    rg_gs_marginals(&s, x, DIST_POINTS, phi_c, phi_w);
    return json_pack("{s:o,s:o,s:o,s:o}", "c", rg_json_array_of(x, DIST_POINTS), "phi_c",
                     rg_json_array_of(phi_c, DIST_POINTS), "w", rg_json_array_of(x, DIST_POINTS),
                     "phi_w", rg_json_array_of(phi_w, DIST_POINTS));
}

rg_status rg_theory_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc, rg_error *err)
{
    const double al = p->alpha, be = p->beta, ka = p->kappa;
    const int n = p->samples;
    rg_status st = RG_OK;
    rg_gs_work *w = rg_gs_work_alloc();
    const int smooth = rg_gs_is_smooth(be);
    double *N = malloc((size_t)n * sizeof *N), *tau = malloc((size_t)n * sizeof *tau);
    double *lnth = malloc((size_t)n * sizeof *lnth);
    double *col = malloc((size_t)(n > DIST_POINTS ? n : DIST_POINTS) * sizeof *col);
    rg_gs_state *curve = malloc((size_t)n * sizeof *curve);
    if (w == NULL || N == NULL || tau == NULL || lnth == NULL || col == NULL || curve == NULL) {
        st = rg_fail(err, RG_ENOMEM, "samples", "out of memory for a theory job of %d samples", n);
        goto done;
    }

    /* Stationary state, its stability and the relaxation periods. */
    rg_gs_state stat;
    double re[RG_GS_DIM], im[RG_GS_DIM];
    rg_gs_relaxation nr;
    if ((st = rg_gs_stationary_work(w, al, be, ka, &stat, err)) != RG_OK)
        goto done;
    if (isnan(stat.theta))
        stat.theta = p->theta0; /* smooth and elastic: theta keeps theta0 */
    if ((st = rg_gs_eigenvalues(w, al, be, ka, &stat, re, im, err)) != RG_OK)
        goto done;
    /* Smooth spheres: re[0] = 0 is the conserved a02 (no relaxation: tau_slowest infinite);
     * the evolution's own scale is the slowest decaying mode, re[1]. */
    double tau_slowest = smooth ? INFINITY : -1.0 / re[0];
    double tau_run = smooth ? -1.0 / re[1] : tau_slowest;
    if (!smooth && !(re[0] < 0.0)) {
        st = rg_fail(err, RG_ENUMERIC, "beta",
                     "the stationary state is not stable (eigenvalue with Re = %g >= 0)", re[0]);
        goto done;
    }
    if (rg_hooks_progress(hooks, 0.05)) {
        st = rg_fail(err, RG_ECANCELLED, "", "cancelled");
        goto done;
    }
    if ((st = rg_gs_relax(w, al, be, ka, p->theta0, &stat, tau_run, &nr, hooks, 0.05, 0.5,
                          err)) != RG_OK)
        goto done;

    /* The evolution on the job's grid, and the GS marginals at the stationary state. */
    rg_grid_fill(p, N);
    st = rg_gs_evolve_ln(w, al, be, ka, p->theta0, &stat, tau_run, N, n, curve, tau, lnth, hooks,
                         0.5, 0.95, err);
    if (st != RG_OK)
        goto done;

    json_t *eig = json_array();
    for (int i = 0; eig && i < RG_GS_DIM && isfinite(re[i]); i++)
        if (json_array_append_new(eig, json_pack("{s:f,s:f}", "re", re[i], "im", im[i]))) {
            json_decref(eig);
            eig = NULL;
        }
    int bad = eig == NULL;
    bad |= json_object_set_new(doc, "theta_maxwell", rg_json_number(rg_gs_theta_maxwell(al, be, ka)));
    json_t *so = state_obj(&stat);
    const rg_gs_state nr_state = {nr.theta, nr.a20, nr.a02, nr.a11, nr.a00_1};
    json_t *nro = state_obj(&nr_state);
    if (nro && json_object_set_new(nro, "max", rg_json_number(nr.max))) {
        json_decref(nro);
        nro = NULL;
    }
    json_t *ro = nro ? json_pack("{s:o,s:o}", "tau_slowest", rg_json_number(tau_slowest), "N_r", nro) : NULL;
    bad |= so == NULL || ro == NULL;
    if (smooth && !bad) {
        bad |= json_object_set_new(
            so, "note",
            json_string(al < 1.0
                            ? "smooth spheres (beta = -1): rotation decouples, T_r stays constant "
                              "while T_t cools, so theta grows without bound (d ln theta/dtau = "
                              "(2/3) mu20 > 0) and has no stationary value; a02 keeps its initial "
                              "value 0; a20, a11, a00_1 are the fixed point of their own equations. "
                              "Not the beta -> -1 limit of the rough-sphere stationary state, "
                              "which has theta_s ~ (1+beta)^-2 and a02 != 0"
                            : "elastic smooth spheres (alpha = 1, beta = -1): no energy exchange, "
                              "theta keeps theta0 and the Maxwellian is stationary"));
        bad |= json_object_set_new(
            ro, "note",
            json_string("smooth spheres: the eigenvalues are the four of the cumulant subsystem "
                        "(theta is left out: no rate depends on it, and d ln theta/dtau = "
                        "(2/3) mu20 is a constant drift, > 0 for alpha < 1); the first, exactly "
                        "0, is a02, which is conserved, so tau_slowest is null (infinite); the "
                        "other three are the decay rates of a20, a11, a00_1. N_r is null where "
                        "the stationary value is undefined (theta for alpha < 1) or zero; max is "
                        "over the defined ones"));
    }
    bad |= json_object_set_new(doc, "stationary", so);
    bad |= json_object_set_new(doc, "eigenvalues", eig);
    bad |= json_object_set_new(doc, "relaxation", ro);
    bad |= json_object_set_new(doc, "curves", curves_obj(N, tau, smooth ? lnth : NULL, curve, n,
                                                         col));
    bad |= json_object_set_new(doc, "distributions", rg_theory_distributions(stat.a20, stat.a02));
    if (bad) {
        st = rg_fail(err, RG_ENOMEM, "", "out of memory building the theory document");
        goto done;
    }
    rg_hooks_progress(hooks, 1.0);

done:
    rg_gs_work_free(w);
    free(N);
    free(tau);
    free(lnth);
    free(col);
    free(curve);
    return st;
}
