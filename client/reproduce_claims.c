/* reproduce_claims.c — the paper's 19 checkable statements in this project's words (the
 * paper's order, κ = 2/5, from the two-temperature Maxwellian with θ₀ = 1), and the checks of
 * 1-10. Every tolerance is fixed here, before any run, from what the statement says or what
 * its figure can show; nothing is tuned to match. N_r has no standard error in a job document,
 * so a verdict on a simulated N_r is on its value, and only where it is resolved (not
 * noise-limited, window past twice the GS N_r). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "reproduce.h"

const rp_claim rp_claims[] = {
    {1, "abstract, summary",
     "The relaxation time to the hydrodynamic state hardly depends on the inelasticity alpha but "
     "increases dramatically as the roughness decreases (beta towards -1).",
     rp_check_1, "GS; DSMC stationary runs at beta = 0 and -0.9"},
    {2, "text after Eq. (10)",
     "-1/Re(s) of the slowest eigenvalue of the linearized GS equations (in collisions per "
     "particle) grows strongly from beta ~ 0 to beta -> -1 and hardly depends on alpha; every "
     "eigenvalue has a negative real part.",
     rp_check_2, "GS"},
    {3, "Fig. 1", "At alpha = 0.7, beta = -0.575 MD and DSMC are hardly distinguishable.",
     rp_check_3, "Fig. 1 runs: DSMC, MD at both densities"},
    {4, "Fig. 1",
     "GS agrees with the simulations up to N ~ 10 collisions per particle; beyond, a02 exceeds "
     "~0.3 and GS underestimates the cumulants, but it captures the later evolution and the "
     "duration of the relaxation.",
     rp_check_4, "Fig. 1 runs: DSMC; GS curves on the same grid"},
    {5, "text after Fig. 1",
     "For most (alpha, beta) GS agrees with the simulations at all times, the cumulants staying "
     "below ~0.3.",
     rp_check_5, "DSMC stationary runs of the beta grid; GS curves on their grids"},
    {6, "Fig. 2",
     "N_r (the largest over theta and the four cumulants, 5 % criterion) against beta at alpha = "
     "0.7 and 0.9: theory and DSMC agree well; the curve is not smooth where the quantity that "
     "sets the maximum changes or the relaxation is not monotonic.",
     rp_check_6, "DSMC stationary runs of the beta grid; GS"},
    {7, "Fig. 2 inset", "At beta = 0, N_r ~ 10 for every alpha from 0 to 1.", rp_check_7,
     "DSMC stationary runs at beta = 0 over alpha; GS"},
    {8, "Fig. 2, summary", "As beta -> -1, N_r grows to at least ~10^3.", rp_check_8,
     "DSMC stationary runs at beta = -0.95; GS"},
    {9, "text after Fig. 2",
     "The sixth- and eighth-degree moments relax over essentially the same time as the "
     "fourth-degree ones (DSMC).",
     rp_check_9, "DSMC stationary runs at beta = 0 and -0.5"},
    {10, "Fig. 3",
     "Stationary a20, a00^(1) and theta: the theory-DSMC agreement is excellent for every beta, "
     "especially at alpha = 0.9.",
     rp_check_10, "DSMC stationary runs of the beta grid; GS"},
    {11, "Fig. 3",
     "Stationary a11: very good agreement except where a02 is larger than about 0.3.",
     rp_check_11, "DSMC stationary runs of the beta grid; GS"},
    {12, "Fig. 3(c)", "At alpha = 0.9 the DSMC a02 reaches ~3 at beta_max ~ -0.78.", rp_check_12,
     "DSMC stationary runs around beta_max; MD at both densities at beta_max"},
    {13, "Fig. 3(c)", "At alpha = 0.7 the largest DSMC a02 is ~1.5, at beta_max ~ -0.58.",
     rp_check_13, "DSMC stationary runs around beta_max; MD at both densities at beta_max"},
    {14, "Fig. 3(c) inset", "GS captures the alpha-dependence of beta_max(alpha) qualitatively.",
     rp_check_14, "GS fine beta scan; DSMC stationary runs around beta_max"},
    {15, "text, summary",
     "The largest distortion (a02) is at some beta_max(alpha) < 0, not at beta -> -1: the "
     "duration of the relaxation and the departure from the Maxwellian are not fully correlated.",
     rp_check_15, "DSMC stationary runs of the beta grid; GS"},
    {16, "Fig. 4",
     "At alpha = 0.9, beta = -0.75 the translational marginal phi_c is close to the Maxwellian and "
     "well represented by GS.",
     rp_check_16, "DSMC and MD (both densities) stationary runs at (0.9, -0.75); GS"},
    {17, "Fig. 4",
     "The GS phi_w (even with the simulated a02) is bimodal with an almost zero local minimum; "
     "the DSMC and MD phi_w are not.",
     rp_check_17, "DSMC and MD (both densities) stationary runs at (0.9, -0.75); GS"},
    {18, "Fig. 4",
     "The DSMC and MD phi_w have very large high-energy tails, consistent with phi_w ~ "
     "exp(-A w).",
     rp_check_18, "DSMC and MD (both densities) stationary runs at (0.9, -0.75)"},
    {19, "conclusion",
     "For beta ~ 0.5 (typical materials) the GS theory is highly accurate.", rp_check_19,
     "DSMC stationary runs at beta = 0.5; GS"},
};
const int rp_nclaims = (int)(sizeof rp_claims / sizeof *rp_claims);

/* ---- 1, 2: relaxation against alpha and beta */

void rp_check_1(rp_ctx *c, rp_claim_out *o)
{
    double g[2][2], d[2][2]; /* [alpha][beta 0, -0.9] */
    static const double B[2] = {0, -0.9};
    char l[96];
    for (int ia = 0; ia < 2; ia++)
        for (int ib = 0; ib < 2; ib++) {
            double a = rp_alphas[ia], b = B[ib];
            rp_job *gj = rp_gs(c, a, b), *dj = rp_sim(c, "dsmc", a, b, 0);
            if (c->run.planning)
                continue;
            g[ia][ib] = rp_val(rp_push(o->gs, rp_num(gj, rp_at(l, sizeof l, "N_r", a, b),
                                                     "relaxation.N_r.max", NULL)));
            rp_push(o->dsmc,
                    rp_num(dj, rp_at(l, sizeof l, "N_r over the resolved quantities", a, b),
                           "relaxation.N_r.max_resolved", NULL));
            d[ia][ib] = rp_sim_nr(dj, "max_resolved");
        }
    if (c->run.planning)
        return;
    rp_say(o, "Rule: 'dramatically' = N_r(beta = -0.9) / N_r(beta = 0) >= 10 at both alphas; "
              "'hardly depends on alpha' = N_r(0.9) / N_r(0.7) within [0.5, 2] at both betas. ");
    for (int k = 0; k < 2; k++) {
        const double(*x)[2] = k ? d : g;
        const char *who = k ? "DSMC" : "GS";
        for (int ia = 0; ia < 2; ia++) {
            double r = x[ia][1] / x[ia][0];
            rp_say(o, "%s ratio at alpha %g: %.3g. ", who, rp_alphas[ia], r);
            rp_fold(o, isfinite(r) ? rp_bool(r >= 10) : rp_within(NAN, 0, 0));
        }
        for (int ib = 0; ib < 2; ib++) {
            double r = x[0][ib] / x[1][ib];
            rp_say(o, "%s N_r(0.9)/N_r(0.7) at beta %g: %.3g. ", who, B[ib], r);
            rp_fold(o, rp_within(r, 0.5, 2));
        }
    }
}

void rp_check_2(rp_ctx *c, rp_claim_out *o)
{
    static const double B[] = {1, 0.5, 0, -0.5, -0.75, -0.9, -0.95, -0.98};
    const int nb = (int)(sizeof B / sizeof *B);
    double tau[2][8], max_re = -INFINITY;
    char l[96];
    json_t *inputs = c->run.planning ? NULL : json_array();
    for (int ia = 0; ia < 2; ia++)
        for (int ib = 0; ib < nb; ib++) {
            rp_job *j = rp_gs(c, rp_alphas[ia], B[ib]);
            if (c->run.planning || j == NULL || j->doc == NULL)
                continue;
            tau[ia][ib] = rp_val(rp_push(o->gs, rp_num(j, rp_at(l, sizeof l, "-1/Re(s)",
                                                              rp_alphas[ia], B[ib]),
                                                       "relaxation.tau_slowest", NULL)));
            const json_t *ev = json_object_get(j->doc, "eigenvalues");
            for (size_t k = 0; k < json_array_size(ev); k++)
                max_re = fmax(max_re, rp_doc_num(json_array_get(ev, k), "re"));
            json_array_append_new(inputs, rp_job_ref(j));
        }
    if (c->run.planning)
        return;
    rp_push(o->gs, rp_derived("largest real part of any eigenvalue over the grid", max_re, NAN,
                              "max over the eigenvalues of the listed theory jobs", inputs));
    rp_say(o, "Rule: -1/Re(s) at beta = -0.95 at least 10 x its value at beta = 0 at both alphas; "
              "the two alphas within a factor 2 at every beta; every eigenvalue Re < 0. ");
    for (int ia = 0; ia < 2; ia++) {
        double r = tau[ia][6] / tau[ia][2];
        rp_say(o, "alpha %g: tau(-0.95)/tau(0) = %.3g. ", rp_alphas[ia], r);
        rp_fold(o, rp_bool(r >= 10));
    }
    double worst = 1;
    for (int ib = 0; ib < nb; ib++) {
        double r = tau[0][ib] / tau[1][ib];
        worst = fabs(log(r)) > fabs(log(worst)) ? r : worst;
        rp_fold(o, rp_within(r, 0.5, 2));
    }
    rp_say(o, "Largest alpha ratio tau(0.9)/tau(0.7) = %.3g. Largest Re(s) = %.3g. ", worst,
           max_re);
    rp_fold(o, rp_bool(max_re < 0));
}

/* ---- 3, 4: Fig. 1 */

void rp_check_3(rp_ctx *c, rp_claim_out *o)
{
    rp_job *d = rp_evo(c, "dsmc", 0), *m[2] = {rp_evo(c, "md", c->size->md_phi[0]),
                                               rp_evo(c, "md", c->size->md_phi[1])};
    if (c->run.planning)
        return;
    char l[96], p[64], sp[64];
    double dv[5], ds[5];
    for (int q = 0; q < 5; q++) {
        snprintf(p, sizeof p, "stationary.%s", rp_state(q));
        snprintf(sp, sizeof sp, "stationary_se.%s", rp_state(q));
        snprintf(l, sizeof l, "stationary %s", rp_state(q));
        json_t *n = rp_push(o->dsmc, rp_num(d, l, p, sp));
        dv[q] = rp_val(n), ds[q] = rp_se(n);
    }
    rp_say(o, "Rule: for each of theta and the cumulants, |MD - DSMC| (stationary, over the "
              "window of each run) within 0.03 (cumulants; Fig. 1's scale) or 3 %% of theta, "
              "2 combined se. ");
    for (int k = 0; k < 2; k++)
        for (int q = 0; q < 5; q++) {
            snprintf(p, sizeof p, "stationary.%s", rp_state(q));
            snprintf(sp, sizeof sp, "stationary_se.%s", rp_state(q));
            snprintf(l, sizeof l, "stationary %s, phi = %g", rp_state(q), c->size->md_phi[k]);
            json_t *n = rp_push(o->md, rp_num(m[k], l, p, sp));
            double x = rp_val(n) - dv[q], se = hypot(rp_se(n), ds[q]);
            double tol = q == 0 ? 0.03 * fabs(dv[0]) : 0.03;
            rp_verdict v = rp_on(m[k], rp_on(d, rp_judge(x, se, 0, tol)));
            v.rel = isfinite(dv[q]) && dv[q] != 0 ? x / fabs(dv[q]) : NAN;
            if (v.v != RP_REPRODUCED)
                rp_say(o, "%s at phi %g: MD - DSMC = %.3g +- %.2g (%s). ", rp_state(q),
                       c->size->md_phi[k], x, se, rp_verdict_name(v.v));
            rp_fold(o, v);
        }
}

/* The largest |DSMC − GS| − 2 se over the grid points with lo < N <= hi and the cumulants, with
 * the difference and se there. */
static double worst_gap(const json_t *dc, const json_t *gc, double lo, double hi, double *diff,
                        double *se)
{
    double w = -INFINITY;
    *diff = *se = NAN;
    const json_t *N = json_object_get(dc, "N");
    for (int q = 1; q < 5; q++) {
        char k[16];
        snprintf(k, sizeof k, "%s_se", rp_state(q));
        for (size_t i = 0; i < json_array_size(N); i++) {
            double n = rg_client_number(json_array_get(N, i));
            if (!(n > lo && n <= hi))
                continue;
            double x = rg_client_number(json_array_get(json_object_get(dc, rp_state(q)), i));
            double s = rg_client_number(json_array_get(json_object_get(dc, k), i));
            double g = rg_client_number(json_array_get(json_object_get(gc, rp_state(q)), i));
            s = isfinite(s) ? s : 0;
            if (isfinite(x) && isfinite(g) && fabs(x - g) - 2 * s > w)
                w = fabs(x - g) - 2 * s, *diff = x - g, *se = s;
        }
    }
    return w;
}

void rp_check_4(rp_ctx *c, rp_claim_out *o)
{
    rp_job *d = rp_evo(c, "dsmc", 0);
    rp_job *g = rp_gs_curves(c, 0.7, -0.575, c->size->evo_nmax, 61, "log");
    rp_job *gs = rp_gs(c, 0.7, -0.575);
    if (c->run.planning || d == NULL || g == NULL)
        return;
    rp_say(o, "Rule: (a) every cumulant within 0.03 of GS at every N <= 10 (2 se); (b) the "
              "simulated stationary a02 above 0.3; (c) GS's stationary a02 below the simulated "
              "one; (d) the simulated N_r of theta within a factor 2 of GS's. ");
    double diff = NAN, se = NAN;
    if (d->doc && g->doc) {
        worst_gap(json_object_get(d->doc, "curves"), json_object_get(g->doc, "curves"), 0, 10,
                  &diff, &se);
    }
    json_t *in = json_array();
    json_array_append_new(in, rp_job_ref(d));
    json_array_append_new(in, rp_job_ref(g));
    rp_push(o->dsmc, rp_derived("largest |DSMC - GS| of a cumulant at N <= 10", diff, se,
                                "over the curves of the two jobs, at the grid point where "
                                "|DSMC - GS| - 2 se is largest",
                                in));
    rp_verdict va = rp_judge(diff, se, 0, 0.03);
    rp_say(o, "(a) %s; ", rp_verdict_name(va.v));
    rp_fold(o, va);
    json_t *a02 = rp_push(o->dsmc, rp_num(d, "stationary a02", "stationary.a02",
                                          "stationary_se.a02"));
    json_t *ga02 = rp_push(o->gs, rp_num(gs, "stationary a02", "stationary.a02", NULL));
    rp_verdict vb = rp_on(d, rp_positive(rp_val(a02) - 0.3, rp_se(a02)));
    rp_verdict vc = rp_on(d, rp_positive(rp_val(a02) - rp_val(ga02), rp_se(a02)));
    rp_say(o, "(b) %s; (c) %s; ", rp_verdict_name(vb.v), rp_verdict_name(vc.v));
    rp_fold(o, vb), rp_fold(o, vc);
    rp_push(o->dsmc, rp_num(d, "N_r of theta", "relaxation.N_r.theta", NULL));
    rp_push(o->gs, rp_num(gs, "N_r of theta", "relaxation.N_r.theta", NULL));
    double r = rp_sim_nr(d, "theta") / rp_doc_num(gs->doc, "relaxation.N_r.theta");
    rp_verdict vd = rp_within(r, 0.5, 2);
    rp_say(o, "(d) N_r ratio %.3g: %s. ", r, rp_verdict_name(vd.v));
    rp_fold(o, vd);
}

/* ---- 5, 6, 10: over the β grid */

void rp_check_5(rp_ctx *c, rp_claim_out *o)
{
    int small = 0, agree = 0, open = 0, large = 0, large_agree = 0;
    char l[96];
    for (int ia = 0; ia < 2; ia++) {
        const double *B;
        int nb = rp_beta_grid(ia, &B);
        for (int ib = 0; ib < nb; ib++) {
            double a = rp_alphas[ia], nmax = rp_sim_nmax(c, a, B[ib]);
            rp_job *d = rp_sim(c, "dsmc", a, B[ib], 0);
            rp_job *g = rp_gs_curves(c, a, B[ib], nmax, (int)fmin(601, nmax + 1), "linear");
            if (c->run.planning || !d || !g || !d->doc || !g->doc)
                continue;
            double diff, se;
            worst_gap(json_object_get(d->doc, "curves"), json_object_get(g->doc, "curves"), 0,
                      INFINITY, &diff, &se);
            double peak = 0; /* the largest |cumulant| of the simulated curves */
            const json_t *dc = json_object_get(d->doc, "curves");
            for (int q = 1; q < 5; q++)
                for (size_t i = 0; i < json_array_size(json_object_get(dc, rp_state(q))); i++)
                    peak = fmax(peak, fabs(rg_client_number(
                                          json_array_get(json_object_get(dc, rp_state(q)), i))));
            json_t *in = json_array();
            json_array_append_new(in, rp_job_ref(d));
            json_array_append_new(in, rp_job_ref(g));
            rp_push(o->dsmc, rp_derived(rp_at(l, sizeof l, "largest |DSMC - GS| over N", a, B[ib]),
                                        diff, se, "max over N and the cumulants", in));
            rp_verdict v = rp_on(d, rp_judge(diff, se, 0, 0.03));
            if (peak < 0.3) {
                small++;
                agree += v.v == RP_REPRODUCED;
                open += v.v == RP_NOT_RESOLVED;
            } else {
                large++;
                large_agree += v.v == RP_REPRODUCED;
            }
        }
    }
    if (c->run.planning)
        return;
    rp_say(o, "Rule: at the grid points whose simulated cumulants stay below 0.3 in magnitude, "
              "the curves agree with GS within 0.03 at every N (2 se) at 75 %% of them or more. "
              "Grid points with cumulants below 0.3: %d of %d; agreeing there: %d, undecided %d; "
              "with larger cumulants agreeing: %d of %d. ",
           small, small + large, agree, open, large_agree, large);
    if (small == 0 || open > small / 4)
        rp_fold(o, rp_within(NAN, 0, 0));
    else
        rp_fold(o, rp_bool(agree >= 0.75 * small && small >= large));
}

void rp_check_6(rp_ctx *c, rp_claim_out *o)
{
    int compared = 0, agree = 0, changes = 0;
    char l[96];
    for (int ia = 0; ia < 2; ia++) {
        const double *B;
        int nb = rp_beta_grid(ia, &B);
        int last_arg = -1;
        for (int ib = 0; ib < nb; ib++) {
            double a = rp_alphas[ia];
            rp_job *d = rp_sim(c, "dsmc", a, B[ib], 0), *g = rp_gs(c, a, B[ib]);
            if (c->run.planning || !d || !g || !g->doc)
                continue;
            rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "N_r", a, B[ib]), "relaxation.N_r.max",
                                  NULL));
            rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "N_r over the resolved quantities", a,
                                          B[ib]),
                                    "relaxation.N_r.max_resolved", NULL));
            /* GS over the quantities the run resolves: the like-for-like comparison */
            double gmax = -INFINITY, smax = -INFINITY;
            int arg = 0;
            for (int q = 0; q < 5; q++) {
                char p[48];
                snprintf(p, sizeof p, "relaxation.N_r.%s", rp_state(q));
                double gq = rp_doc_num(g->doc, p), sq = rp_sim_nr(d, rp_state(q));
                if (isfinite(gq) && gq > rp_doc_num(g->doc, "relaxation.N_r.max") - 1e-12)
                    arg = q;
                if (isfinite(sq))
                    smax = fmax(smax, sq), gmax = isfinite(gq) ? fmax(gmax, gq) : gmax;
            }
            changes += last_arg >= 0 && arg != last_arg;
            last_arg = arg;
            if (isfinite(smax) && isfinite(gmax)) {
                compared++;
                agree += fabs(smax / gmax - 1) <= 0.3;
            }
        }
    }
    if (c->run.planning)
        return;
    rp_say(o, "Rule: where the run resolves some quantities, its N_r over them within 30 %% of "
              "GS's N_r over the same quantities, at 75 %% of the points or more (at least 3). "
              "Compared %d points, agreeing %d. The quantity that sets GS's N_r changes %d times "
              "along the two beta grids (the kinks). ",
           compared, agree, changes);
    if (compared < 3)
        rp_fold(o, rp_within(NAN, 0, 0));
    else
        rp_fold(o, rp_bool(agree >= 0.75 * compared));
}

/* ---- 7, 8, 9: N_r at β = 0, near −1, and of the higher moments */

void rp_check_7(rp_ctx *c, rp_claim_out *o)
{
    char l[96];
    o->paper = 10, o->paper_text = "N_r ~ 10 at beta = 0 for all alpha";
    for (int i = 0; i < rp_ninset; i++) {
        double a = rp_inset_alphas[i];
        rp_job *g = rp_gs(c, a, 0), *d = rp_sim(c, "dsmc", a, 0, 0);
        if (c->run.planning)
            continue;
        double gv = rp_val(rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "N_r", a, 0.0),
                                                 "relaxation.N_r.max", NULL)));
        rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "N_r over the resolved quantities", a, 0.0),
                                "relaxation.N_r.max_resolved", NULL));
        rp_fold(o, rp_judge(gv, 0, 10, 4));
        rp_fold(o, rp_judge(rp_sim_nr(d, "max_resolved"), 0, 10, 4));
    }
    if (!c->run.planning)
        rp_say(o, "Rule: '~ 10' read as 6 to 14, for GS and for the simulated N_r over the "
                  "resolved quantities at every alpha of the inset. ");
}

void rp_check_8(rp_ctx *c, rp_claim_out *o)
{
    char l[96];
    o->paper = 1000, o->paper_text = "at least ~10^3 as beta -> -1";
    static const double B[2] = {-0.95, -0.99};
    for (int ia = 0; ia < 2; ia++) {
        double a = rp_alphas[ia];
        for (int ib = 0; ib < 2; ib++) {
            rp_job *g = rp_gs(c, a, B[ib]);
            if (!c->run.planning && ib == 1)
                rp_fold(o, rp_bool(rp_val(rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "N_r", a,
                                                                        B[ib]),
                                                                 "relaxation.N_r.max", NULL))) >=
                                   1000));
            else if (!c->run.planning)
                rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, "N_r", a, B[ib]), "relaxation.N_r.max",
                                      NULL));
        }
        rp_job *d = rp_sim(c, "dsmc", a, -0.95, 0);
        if (c->run.planning)
            continue;
        rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "N_r over the resolved quantities", a, -0.95),
                                "relaxation.N_r.max_resolved", NULL));
        double x = rp_sim_nr(d, "max_resolved");
        rp_fold(o, ia == 0 ? (isfinite(x) ? rp_bool(x >= 500) : rp_within(NAN, 0, 0))
                           : rp_within(x / rp_doc_num(rp_gs(c, a, -0.95)->doc,
                                                      "relaxation.N_r.max"),
                                       0.5, 2));
    }
    if (!c->run.planning)
        rp_say(o, "Rule: GS N_r at beta = -0.99 at least 10^3 at both alphas; the simulated N_r "
                  "at (0.9, -0.95) at least 500 ('~10^3'), and at (0.7, -0.95) within a factor "
                  "2 of GS's. ");
}

void rp_check_9(rp_ctx *c, rp_claim_out *o)
{
    static const double P[3][2] = {{0.9, 0}, {0.7, 0}, {0.9, -0.5}};
    static const char *const M[4] = {"c6", "w6", "c8", "w8"};
    char l[96], p[64];
    for (int k = 0; k < 3; k++) {
        rp_job *d = rp_sim(c, "dsmc", P[k][0], P[k][1], 0);
        if (c->run.planning || d == NULL)
            continue;
        double four = fmax(rp_sim_nr(d, "a20"), rp_sim_nr(d, "a02")), higher = -INFINITY;
        rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "N_r of a20", P[k][0], P[k][1]),
                                "relaxation.N_r.a20", NULL));
        rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, "N_r of a02", P[k][0], P[k][1]),
                                "relaxation.N_r.a02", NULL));
        for (int m = 0; m < 4; m++) {
            snprintf(p, sizeof p, "relaxation.N_r_moments.%s", M[m]);
            char what[32];
            snprintf(what, sizeof what, "N_r of <%c^%c>", M[m][0], M[m][1]);
            rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, what, P[k][0], P[k][1]), p, NULL));
            higher = fmax(higher, rp_long_enough(d) ? rp_doc_num(d->doc, p) : NAN);
        }
        rp_verdict v = rp_within(higher / four, 0.5, 2);
        rp_say(o, "(%g, %g): higher/fourth = %.3g (%s). ", P[k][0], P[k][1], higher / four,
               rp_verdict_name(v.v));
        rp_fold(o, v);
    }
    if (!c->run.planning)
        rp_say(o, "Rule: the largest N_r of <c^6>, <w^6>, <c^8>, <w^8> within a factor 2 of the "
                  "larger resolved N_r of a20, a02 (the document does not rate the moments' "
                  "noise: at small sizes their N_r can be noise). ");
}

void rp_check_10(rp_ctx *c, rp_claim_out *o)
{
    static const int QS[3] = {0, 1, 4}; /* theta, a20, a00_1 */
    char l[96], p[64], sp[64];
    int bad[2] = {0, 0};
    for (int ia = 0; ia < 2; ia++) {
        const double *B;
        int nb = rp_beta_grid(ia, &B);
        for (int ib = 0; ib < nb; ib++) {
            double a = rp_alphas[ia];
            rp_job *d = rp_sim(c, "dsmc", a, B[ib], 0), *g = rp_gs(c, a, B[ib]);
            if (c->run.planning)
                continue;
            for (int k = 0; k < 3; k++) {
                const char *q = rp_state(QS[k]);
                snprintf(p, sizeof p, "stationary.%s", q);
                snprintf(sp, sizeof sp, "stationary_se.%s", q);
                double gv = rp_val(rp_push(o->gs, rp_num(g, rp_at(l, sizeof l, q, a, B[ib]), p,
                                                         NULL)));
                json_t *n = rp_push(o->dsmc, rp_num(d, rp_at(l, sizeof l, q, a, B[ib]), p, sp));
                double tol = k == 0 ? 0.03 * fabs(gv) : 0.015;
                rp_verdict v = rp_on(d, rp_judge(rp_val(n), rp_se(n), gv, tol));
                if (v.v == RP_DIFFERS) {
                    bad[ia]++;
                    rp_say(o, "%s at (%g, %g) differs: %.4g vs GS %.4g. ", q, a, B[ib],
                           rp_val(n), gv);
                }
                rp_fold(o, v);
            }
        }
    }
    if (!c->run.planning)
        rp_say(o, "Rule: at every grid point theta within 3 %% of GS, a20 and a00^(1) within "
                  "0.015 (Fig. 3's scale), 2 se. Points that differ: %d at alpha 0.9, %d at "
                  "0.7. ",
               bad[0], bad[1]);
}
