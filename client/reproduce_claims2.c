/* reproduce_claims2.c — the checks of claims 11-19 (the stationary state of Fig. 3, the
 * marginals of Fig. 4, β ≈ 0.5) and the a02 question. Tolerances are fixed here before any run,
 * as in reproduce_claims.c. */
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gs.h"
#include "job.h"
#include "reproduce.h"

static json_t *refs2(const rp_job *a, const rp_job *b)
{
    json_t *in = json_array();
    if (in && a)
        json_array_append_new(in, rp_job_ref(a));
    if (in && b)
        json_array_append_new(in, rp_job_ref(b));
    return in;
}

void rp_check_11(rp_ctx *c, rp_claim_out *o)
{
    char l[96];
    int big = 0, big_off = 0;
    for (int ia = 0; ia < 2; ia++) {
        const double *B;
        int nb = rp_beta_grid(ia, &B);
        for (int ib = 0; ib < nb; ib++) {
            double a = rp_alphas[ia];
            rp_job *d = rp_sim(c, "dsmc", a, B[ib], 0), *g = rp_gs(c, a, B[ib]);
            if (c->run.planning)
                continue;
            double gv = rp_val(rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "a11", a, B[ib]),
                                                     "stationary.a11", NULL)));
            json_t *n = rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "a11", a, B[ib]),
                                                "stationary.a11", "stationary_se.a11"));
            rp_verdict v = rp_on(d, rp_judge(rp_val(n), rp_se(n), gv, 0.02));
            if (rp_doc_num(d ? d->doc : NULL, "stationary.a02") < 0.3) {
                rp_fold(o, v);
            } else {
                big++;
                big_off += v.v == RP_DIFFERS;
            }
        }
    }
    if (!c->run.planning)
        rp_say(o, "Rule: a11 within 0.02 of GS (2 se) at every grid point where the simulated "
                  "a02 is below 0.3. Where a02 >= 0.3 (%d points) a11 is off by more at %d. ",
               big, big_off);
}

/* ---- 12, 13, 14, 15: the a02 maximum */

/* The grid points within 0.07 of the paper's β_max at alpha index ia, their DSMC a02 pushed;
 * *best the largest (index into B), *bmax its β. Returns the number object of the largest. */
static json_t *peak_scan(rp_ctx *c, rp_claim_out *o, int ia, double *bmax, int *ambiguous,
                         int *in_tol, rp_job **bjob)
{
    const double *B;
    int nb = rp_beta_grid(ia, &B);
    double a = rp_alphas[ia], x[32], s[32];
    int idx[32], n = 0, best = -1;
    json_t *nums[32];
    rp_job *jobs[32];
    *bjob = NULL;
    char l[96];
    for (int ib = 0; ib < nb && n < 32; ib++) {
        if (fabs(B[ib] - rp_peak_beta[ia]) > 0.07 + 1e-9)
            continue;
        rp_job *d = rp_sim(c, "dsmc", a, B[ib], 0);
        if (c->run.planning)
            continue;
        jobs[n] = d;
        nums[n] = rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "a02", a, B[ib]), "stationary.a02",
                                          "stationary_se.a02"));
        x[n] = rp_val(nums[n]), s[n] = rp_se(nums[n]), idx[n] = ib;
        if (isfinite(x[n]) && (best < 0 || x[n] > x[best]))
            best = n;
        n++;
    }
    *bmax = NAN, *ambiguous = 0, *in_tol = 1;
    if (best < 0)
        return NULL;
    *bmax = B[idx[best]];
    *bjob = jobs[best];
    /* Which β could be the maximum within 2 combined se of the largest. */
    for (int k = 0; k < n; k++)
        if (k != best && x[k] >= x[best] - 2 * hypot(s[k], s[best])) {
            (*ambiguous)++;
            *in_tol &= fabs(B[idx[k]] - rp_peak_beta[ia]) <= 0.03 + 1e-9;
        }
    return nums[best];
}

static void peak_claim(rp_ctx *c, rp_claim_out *o, int ia, double paper)
{
    double a = rp_alphas[ia], pb = rp_peak_beta[ia];
    char l[96];
    o->paper = paper;
    o->paper_text = ia == 0 ? "a02 ~ 3 at beta_max ~ -0.78" : "a02 ~ 1.5 at beta_max ~ -0.58";
    double bmax;
    int amb, in_tol;
    rp_job *bj;
    json_t *best = peak_scan(c, o, ia, &bmax, &amb, &in_tol, &bj);
    rp_job *g = rp_gs(c, a, pb);
    rp_job *m[2] = {rp_sim(c, "md", a, pb, c->size->md_phi[0]),
                    rp_sim(c, "md", a, pb, c->size->md_phi[1])};
    if (c->run.planning)
        return;
    rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "a02", a, pb), "stationary.a02", NULL));
    double tol = 0.1 * paper;
    rp_verdict v = rp_on(bj, rp_judge(rp_val(best), rp_se(best), paper, tol));
    rp_say(o, "Rule: the largest DSMC a02 of the grid around beta_max within 10 %% of the "
              "paper's value (2 se); its beta within 0.03 of the paper's; MD at the paper's "
              "beta_max judged the same way. DSMC maximum %.4g +- %.2g at beta %g (%s)",
           rp_val(best), rp_se(best), bmax, rp_verdict_name(v.v));
    rp_fold(o, v);
    rp_verdict vb = rp_on(bj, rp_judge(bmax, 0, pb, 0.03 + 1e-9));
    if (amb && vb.v == RP_REPRODUCED && !in_tol)
        vb.v = RP_NOT_RESOLVED, vb.grow = 4;
    rp_say(o, "; beta_max %s (%d other grid points within 2 se of the maximum). ",
           rp_verdict_name(vb.v), amb);
    rp_fold(o, vb);
    for (int k = 0; k < 2; k++) {
        snprintf(l, sizeof l, "a02 at (%g, %g), phi = %g", a, pb, c->size->md_phi[k]);
        json_t *n = rp_push(o->md, rp_num(m[k], l, "stationary.a02", "stationary_se.a02"));
        rp_verdict vm = rp_on(m[k], rp_judge(rp_val(n), rp_se(n), paper, tol));
        rp_say(o, "MD phi %g: %.4g +- %.2g (%s). ", c->size->md_phi[k], rp_val(n), rp_se(n),
               rp_verdict_name(vm.v));
        rp_fold(o, vm);
    }
}

void rp_check_12(rp_ctx *c, rp_claim_out *o)
{
    peak_claim(c, o, 0, 3.0);
}

void rp_check_13(rp_ctx *c, rp_claim_out *o)
{
    peak_claim(c, o, 1, 1.5);
}

/* GS β_max(α) by a scan of step 0.02 over [−0.95, −0.41] (theory jobs). */
static double gs_beta_max(rp_ctx *c, double alpha, json_t **inputs)
{
    double best = -INFINITY, bmax = NAN;
    for (int k = 0; k <= 27; k++) {
        double b = (-95 + 2 * k) / 100.0; /* (exact decimals: the grid's -0.9 is the same job) */
        rp_job *g = rp_gs(c, alpha, b);
        double x = g && g->doc ? rp_doc_num(g->doc, "stationary.a02") : NAN;
        if (x > best)
            best = x, bmax = b;
        if (*inputs && g)
            json_array_append_new(*inputs, rp_job_ref(g));
    }
    return bmax;
}

void rp_check_14(rp_ctx *c, rp_claim_out *o)
{
    double gb[2], db[2];
    rp_claim_out scratch;
    rp_claim_init(&scratch);
    for (int ia = 0; ia < 2; ia++) {
        json_t *in = c->run.planning ? NULL : json_array();
        gb[ia] = gs_beta_max(c, rp_alphas[ia], &in);
        int amb, in_tol;
        rp_job *bj;
        peak_scan(c, &scratch, ia, &db[ia], &amb, &in_tol, &bj);
        if (!c->run.planning && !rp_long_enough(bj))
            db[ia] = NAN; /* (a run too short has no stationary maximum) */
        if (c->run.planning)
            continue;
        char l[96];
        snprintf(l, sizeof l, "GS beta_max at alpha %g", rp_alphas[ia]);
        rp_push(o->gs, rp_derived(l, gb[ia], NAN, "argmax of the stationary a02 over beta in "
                                                  "[-0.95, -0.41], step 0.02",
                                  in));
        snprintf(l, sizeof l, "DSMC beta_max at alpha %g", rp_alphas[ia]);
        rp_push(o->dsmc, rp_derived(l, db[ia], NAN, "argmax of the stationary a02 over the "
                                                    "grid around the paper's beta_max (claims "
                                                    "12, 13 list the numbers)",
                                    NULL));
    }
    json_decref(scratch.gs), json_decref(scratch.dsmc), json_decref(scratch.md);
    if (c->run.planning)
        return;
    o->paper = rp_peak_beta[1] - rp_peak_beta[0];
    o->paper_text = "beta_max moves from -0.78 (alpha 0.9) to -0.58 (alpha 0.7): +0.20";
    double gs_shift = gb[1] - gb[0], sim_shift = db[1] - db[0];
    rp_say(o, "Rule: qualitatively = beta_max increases from alpha 0.9 to 0.7 in GS as in the "
              "simulation. GS shift %+.2f, DSMC shift %+.2f, paper %+.2f. ",
           gs_shift, sim_shift, o->paper);
    rp_fold(o, rp_bool(gs_shift > 0));
    rp_fold(o, isfinite(sim_shift) ? rp_bool(sim_shift > 0) : rp_within(NAN, 0, 0));
}

void rp_check_15(rp_ctx *c, rp_claim_out *o)
{
    char l[96];
    rp_claim_out scratch;
    rp_claim_init(&scratch);
    rp_say(o, "Rule: at each alpha the a02 at beta_max exceeds the a02 at beta = -0.9 (2 se; GS "
              "and DSMC), while the relaxation at -0.9 lasts longer (GS N_r). ");
    for (int ia = 0; ia < 2; ia++) {
        double a = rp_alphas[ia], bmax;
        int amb, in_tol;
        rp_job *bj;
        json_t *best = peak_scan(c, &scratch, ia, &bmax, &amb, &in_tol, &bj);
        rp_job *d9 = rp_sim(c, "dsmc", a, -0.9, 0), *g9 = rp_gs(c, a, -0.9);
        rp_job *gp = rp_gs(c, a, rp_peak_beta[ia]);
        if (c->run.planning)
            continue;
        json_t *bn = json_deep_copy(best);
        rp_push(o->dsmc, bn);
        json_t *n9 = rp_push(o->dsmc, rp_num(d9, rp_at(l, sizeof l, "a02", a, -0.9),
                                             "stationary.a02", "stationary_se.a02"));
        rp_fold(o, rp_on(d9, rp_on(bj, rp_positive(rp_val(best) - rp_val(n9),
                                                   hypot(rp_se(best), rp_se(n9))))));
        double g9a = rp_val(rp_push(o->gs, rp_num(g9, rp_at(l, sizeof l, "a02", a, -0.9),
                                                  "stationary.a02", NULL)));
        double gpa = rp_val(rp_push(o->gs, rp_num(gp, rp_at(l, sizeof l, "a02", a,
                                                            rp_peak_beta[ia]),
                                                  "stationary.a02", NULL)));
        double nr9 = rp_val(rp_push(o->gs, rp_num(g9, rp_at(l, sizeof l, "N_r", a, -0.9),
                                                  "relaxation.N_r.max", NULL)));
        double np = rp_val(rp_push(o->gs, rp_num(gp, rp_at(l, sizeof l, "N_r", a, rp_peak_beta[ia]),
                                                 "relaxation.N_r.max", NULL)));
        rp_fold(o, rp_bool(gpa > g9a));
        rp_fold(o, rp_bool(nr9 > np));
    }
    json_decref(scratch.gs), json_decref(scratch.dsmc), json_decref(scratch.md);
}

/* ---- 16, 17, 18: the marginals at (0.9, −0.75) */

/* The histogram x, φ, se arrays of a document ("c" or "w"). */
typedef struct {
    const json_t *x, *phi, *se;
    double width, samples;
    size_t n;
} hist;

static hist hist_of(const rp_job *j, const char *v)
{
    hist h = {0};
    const json_t *hs = j && j->doc ? json_object_get(j->doc, "histograms") : NULL;
    char k[16];
    snprintf(k, sizeof k, "phi_%s", v);
    h.x = json_object_get(hs, v), h.phi = json_object_get(hs, k);
    snprintf(k, sizeof k, "phi_%s_se", v);
    h.se = json_object_get(hs, k);
    snprintf(k, sizeof k, "width_%s", v);
    h.width = rp_doc_num(hs, k);
    h.samples = j && j->doc ? rp_doc_num(j->doc, "params.particles") *
                                  rp_doc_num(j->doc, "params.replicas") * rp_doc_num(hs, "points")
                            : NAN;
    h.n = json_array_size(h.x);
    return h;
}

static double hv(const json_t *a, size_t i)
{
    return rg_client_number(json_array_get(a, i));
}

void rp_check_16(rp_ctx *c, rp_claim_out *o)
{
    rp_job *s[3];
    rp_fig4_runs(c, s);
    rp_job *g = rp_gs(c, 0.9, -0.75);
    if (c->run.planning)
        return;
    rp_say(o, "Rule: the largest |phi_c - Maxwellian| over the bins below 5 %% of the "
              "Maxwellian's peak (0.83), 2 se; the same for the GS phi_c. ");
    rp_push(o->gs, rp_num(g, "stationary a20", "stationary.a20", NULL));
    /* GS φ_c against the Maxwellian on the theory's grid */
    const json_t *dist = g->doc ? json_object_get(g->doc, "distributions") : NULL;
    double gdev = 0;
    for (size_t i = 0; i < json_array_size(json_object_get(dist, "c")); i++)
        gdev = fmax(gdev, fabs(hv(json_object_get(dist, "phi_c"), i) -
                               rp_maxwell(hv(json_object_get(dist, "c"), i))));
    rp_push(o->gs, rp_derived("largest |phi_c - Maxwellian|, GS", gdev, NAN,
                              "over the theory's c grid", refs2(g, NULL)));
    double peak = rp_maxwell(1.0);
    rp_fold(o, rp_judge(gdev, 0, 0, 0.05 * peak));
    for (int k = 0; k < 3; k++) {
        hist h = hist_of(s[k], "c");
        double dev = NAN, se = NAN, w = -INFINITY;
        for (size_t i = 0; i < h.n; i++) {
            double d = fabs(hv(h.phi, i) - rp_maxwell(hv(h.x, i))), e = hv(h.se, i);
            e = isfinite(e) ? e : 0;
            if (d - 2 * e > w)
                w = d - 2 * e, dev = d, se = e;
        }
        char l[96];
        snprintf(l, sizeof l, "largest |phi_c - Maxwellian|%s%g", k ? ", MD phi = " : ", DSMC",
                 k ? c->size->md_phi[k - 1] : 0.0);
        if (!k)
            l[strlen(l) - 1] = '\0'; /* (no density for DSMC) */
        rp_push(k ? o->md : o->dsmc, rp_derived(l, dev, se, "over the stored histogram's bins",
                                                 refs2(s[k], NULL)));
        rp_fold(o, rp_on(s[k], rp_judge(dev, se, 0, 0.05 * peak)));
    }
}

/* The most significant dip of a curve: a point below both a higher point on its left and one on
 * its right; returns its depth over its error (se NULL: depth over the peak, for GS). x0 the w of
 * the dip. Histograms are first summed over `merge` bins. */
static double dip(const json_t *phi, const json_t *se, size_t n, int merge, double *depth,
                  double *minratio, size_t *where)
{
    double y[512], e[512], best = 0;
    size_t m = 0;
    for (size_t i = 0; i + (size_t)merge <= n && m < 512; i += (size_t)merge, m++) {
        y[m] = e[m] = 0;
        for (int k = 0; k < merge; k++) {
            double s = se ? hv(se, i + (size_t)k) : 0;
            y[m] += hv(phi, i + (size_t)k) / merge;
            e[m] += (isfinite(s) ? s * s : 0) / ((double)merge * merge);
        }
        e[m] = sqrt(e[m]);
    }
    *depth = 0, *where = 0, *minratio = 1;
    double peak = 0;
    for (size_t j = 0; j < m; j++)
        peak = fmax(peak, y[j]);
    for (size_t j = 1; j + 1 < m; j++) {
        double L = -INFINITY, R = -INFINITY, eL = 0, eR = 0;
        for (size_t i = 0; i < j; i++)
            if (y[i] > L)
                L = y[i], eL = e[i];
        for (size_t i = j + 1; i < m; i++)
            if (y[i] > R)
                R = y[i], eR = e[i];
        double d = fmin(L, R) - y[j], err = hypot(e[j], L < R ? eL : eR);
        double sig = se ? (err > 0 ? d / err : (d > 0 ? INFINITY : 0)) : d / peak;
        if (sig > best)
            best = sig, *depth = d, *minratio = y[j] / peak,
            *where = j * (size_t)merge + (size_t)merge / 2;
    }
    return best;
}

void rp_check_17(rp_ctx *c, rp_claim_out *o)
{
    rp_job *s[3];
    rp_fig4_runs(c, s);
    rp_job *g = rp_gs(c, 0.9, -0.75);
    if (c->run.planning || g->doc == NULL)
        return;
    const json_t *dist = json_object_get(g->doc, "distributions");
    const json_t *w = json_object_get(dist, "w"), *pw = json_object_get(dist, "phi_w");
    double depth, mn;
    size_t where;
    /* the local minimum over the peak (an "almost zero" minimum: below 0.1) */
    dip(pw, NULL, json_array_size(w), 1, &depth, &mn, &where);
    double dip_w = hv(w, where);
    rp_push(o->gs, rp_derived("GS phi_w: local minimum over the maximum", mn, NAN,
                              "from the theory's phi_w", refs2(g, NULL)));
    rp_fold(o, rp_bool(mn < 0.1));
    /* GS with the simulated a02 */
    double a02 = s[0] && s[0]->doc ? rp_doc_num(s[0]->doc, "stationary.a02") : NAN;
    rg_gs_state st = {rp_doc_num(g->doc, "stationary.theta"), rp_doc_num(g->doc, "stationary.a20"),
                      a02, rp_doc_num(g->doc, "stationary.a11"),
                      rp_doc_num(g->doc, "stationary.a00_1")};
    double xs[201], pc[201], pe[201];
    for (int i = 0; i <= 200; i++)
        xs[i] = 5.0 * i / 200;
    rg_gs_marginals(&st, xs, 201, pc, pe);
    json_t *ja = rg_json_array_of(pe, 201);
    double edepth, emin;
    size_t ewhere;
    dip(ja, NULL, 201, 1, &edepth, &emin, &ewhere);
    json_decref(ja);
    rp_push(o->gs, rp_derived("GS phi_w with the DSMC a02: local minimum over the maximum",
                              emin, NAN, "the GS marginal with a02 from the DSMC run",
                              refs2(g, s[0])));
    rp_fold(o, rp_on(s[0], isfinite(a02) ? rp_bool(emin < 0.1) : rp_within(NAN, 0, 0)));
    rp_say(o, "Rule: bimodal = a local minimum below 10 %% of the maximum (GS, GS with the "
              "simulated a02, dip at w = %.2f); not bimodal = no dip of the simulated phi_w "
              "(bins merged by 4) deeper than 3 se, where the GS dip would be at least 4 se "
              "deep. ",
           dip_w);
    for (int k = 0; k < 3; k++) {
        hist h = hist_of(s[k], "w");
        double sd, smin;
        size_t wk;
        double sig = h.n ? dip(h.phi, h.se, h.n, 4, &sd, &smin, &wk) : NAN;
        char l[96];
        snprintf(l, sizeof l, "significance of the deepest dip of phi_w (depth / se), %s%.3g",
                 k ? "MD phi = " : "DSMC", k ? c->size->md_phi[k - 1] : 0.0);
        if (!k)
            snprintf(l, sizeof l, "significance of the deepest dip of phi_w (depth / se), DSMC");
        rp_push(k ? o->md : o->dsmc, rp_derived(l, sig, NAN, "over the stored histogram",
                                                 refs2(s[k], NULL)));
        /* how deep GS's dip would be at this run's noise */
        size_t bin = h.width > 0 ? (size_t)(dip_w / h.width) : 0;
        double se_there = bin < h.n ? hv(h.se, bin) / 2 : NAN; /* (4 bins merged: se / 2) */
        double gdepth = edepth;
        if (!isfinite(sig) || !rp_long_enough(s[k]))
            rp_fold(o, rp_within(NAN, 0, 0));
        else if (sig > 3)
            rp_fold(o, rp_bool(0));
        else if (isfinite(se_there) && gdepth >= 4 * se_there)
            rp_fold(o, rp_bool(1));
        else {
            rp_verdict v = {RP_NOT_RESOLVED, NAN, NAN,
                            se_there > 0 ? pow(4 * se_there / gdepth, 2) : NAN};
            rp_fold(o, v);
        }
    }
}

/* Fits ln φ_w over the tail bins (w ≥ 2.5, ≥ 25 counts) with a line plus a parabola term:
 * returns the bins used; *c2, *c2se the w² coefficient and its se, *A the line's slope −A. */
static int tail_fit(const hist *h, double *c2, double *c2se, double *A, double *excess)
{
    double xs[2048], ys[2048];
    int m = 0;
    for (size_t i = 0; i < h->n && m < 2048; i++) {
        double x = hv(h->x, i), y = hv(h->phi, i);
        if (x >= 2.5 && y > 0 && y * h->width * h->samples >= 25)
            xs[m] = x, ys[m] = log(y), m++;
    }
    *c2 = *c2se = *A = *excess = NAN;
    if (m < 6)
        return m;
    gsl_matrix *X = gsl_matrix_alloc((size_t)m, 3), *cov = gsl_matrix_alloc(3, 3);
    gsl_vector *y = gsl_vector_alloc((size_t)m), *cf = gsl_vector_alloc(3);
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc((size_t)m, 3);
    if (X && cov && y && cf && ws) {
        for (int i = 0; i < m; i++) {
            gsl_matrix_set(X, (size_t)i, 0, 1), gsl_matrix_set(X, (size_t)i, 1, xs[i]);
            gsl_matrix_set(X, (size_t)i, 2, xs[i] * xs[i]), gsl_vector_set(y, (size_t)i, ys[i]);
        }
        double chi2;
        if (gsl_multifit_linear(X, y, cf, cov, &chi2, ws) == 0) {
            *c2 = gsl_vector_get(cf, 2);
            *c2se = sqrt(gsl_matrix_get(cov, 2, 2) * chi2 / (m - 3));
        }
        /* the straight line alone, for A */
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (int i = 0; i < m; i++)
            sx += xs[i], sy += ys[i], sxx += xs[i] * xs[i], sxy += xs[i] * ys[i];
        *A = -(m * sxy - sx * sy) / (m * sxx - sx * sx);
        *excess = ys[m - 1] - log(rp_maxwell(xs[m - 1]));
    }
    gsl_matrix_free(X), gsl_matrix_free(cov), gsl_vector_free(y), gsl_vector_free(cf);
    if (ws)
        gsl_multifit_linear_free(ws);
    return m;
}

void rp_check_18(rp_ctx *c, rp_claim_out *o)
{
    rp_job *s[3];
    rp_fig4_runs(c, s);
    if (c->run.planning)
        return;
    rp_say(o, "Rule: over the tail bins (w >= 2.5, >= 25 counts, at least 6) ln phi_w = a - A w "
              "+ c2 w^2 has |c2| within 0.1 (a Maxwellian has -1), 2 se, and the last bin lies "
              "at least a factor 10 above the Maxwellian ('very large'). ");
    for (int k = 0; k < 3; k++) {
        hist h = hist_of(s[k], "w");
        double c2, c2se, A, ex;
        int m = tail_fit(&h, &c2, &c2se, &A, &ex);
        char who[48], l[128];
        if (k)
            snprintf(who, sizeof who, "MD phi = %g", c->size->md_phi[k - 1]);
        else
            snprintf(who, sizeof who, "DSMC");
        json_t *arr = k ? o->md : o->dsmc;
        snprintf(l, sizeof l, "tail curvature c2 of ln phi_w, %s (%d bins)", who, m);
        rp_push(arr, rp_derived(l, c2, c2se, "least squares over the stored histogram's tail",
                                refs2(s[k], NULL)));
        snprintf(l, sizeof l, "A of the exponential tail, %s", who);
        rp_push(arr, rp_derived(l, A, NAN, "straight line through ln phi_w over the same bins",
                                refs2(s[k], NULL)));
        snprintf(l, sizeof l, "ln(phi_w / Maxwellian) at the last tail bin, %s", who);
        rp_push(arr, rp_derived(l, ex, NAN, "the stored histogram", refs2(s[k], NULL)));
        rp_fold(o, rp_on(s[k], rp_judge(c2, c2se, 0, 0.1)));
        rp_fold(o, rp_on(s[k], isfinite(ex) ? rp_bool(ex >= log(10.0)) : rp_within(NAN, 0, 0)));
    }
}

void rp_check_19(rp_ctx *c, rp_claim_out *o)
{
    char l[96], p[64], sp[64];
    for (int ia = 0; ia < 2; ia++) {
        double a = rp_alphas[ia];
        rp_job *d = rp_sim(c, "dsmc", a, 0.5, 0), *g = rp_gs(c, a, 0.5);
        if (c->run.planning)
            continue;
        for (int q = 0; q < 5; q++) {
            snprintf(p, sizeof p, "stationary.%s", rp_state(q));
            snprintf(sp, sizeof sp, "stationary_se.%s", rp_state(q));
            double gv = rp_val(rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, rp_state(q), a, 0.5), p,
                                                     NULL)));
            json_t *n = rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, rp_state(q), a, 0.5), p, sp));
            double tol = q == 0 ? 0.02 * fabs(gv) : 0.01;
            rp_fold(o, rp_on(d, rp_judge(rp_val(n), rp_se(n), gv, tol)));
        }
        rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "N_r", a, 0.5), "relaxation.N_r.max", NULL));
        rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "N_r over the resolved quantities", a, 0.5),
                                "relaxation.N_r.max_resolved", NULL));
    }
    if (!c->run.planning)
        rp_say(o, "Rule: 'highly accurate' = theta within 2 %% and every cumulant within 0.01 "
                  "of GS (2 se) at beta = 0.5, both alphas. ");
}
