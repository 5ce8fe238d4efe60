/* sim_doc.c — the result document of a simulation job, shared by DSMC and MD (docs/DESIGN.md,
 * "The result document", "DSMC" and "Event-driven MD").
 *
 * Runs the engine's replicas (core/physics/sim.h) on the job's grid and adds to the document:
 *   "stationary", "stationary_se"   time averages over the window (θ and the four cumulants);
 *   "average_window"                {"from","to","source","points", …}: where the window starts
 *                                   and why ("job": average_from; "gs_N_r": twice the GS relaxation
 *                                   period of the state; "last_half": the second half of the run,
 *                                   when there is no GS N_r or the run is shorter than 2 N_r/0.8);
 *   "relaxation"                    simulated N_r (paper's 5 % criterion, core/physics/relax.h) of the
 *                                   replica-averaged curves against the stationary values (null:
 *                                   still outside at the end), "max" over the five, the relative
 *                                   noise of each curve (mean se over the window / |X_s|),
 *                                   "noise_limited": the quantities whose noise is not below a
 *                                   third of the 5 % band (their N_r means little; "max_resolved"
 *                                   leaves them out), N_r of the sixth/eighth moments, and the
 *                                   GS N_r beside;
 *   "curves"                        N, tau, θ, a20, a02, a11, a00_1, T_t, T_r, ln_T_t, ln_T_r, each
 *                                   with "<q>_se"; "acceptance" (collisions per candidate since
 *                                   the previous point, all replicas);
 *   "moments"                       ⟨c⁶⟩ ⟨w⁶⟩ ⟨c⁸⟩ ⟨w⁸⟩: stationary (+ se), Maxwellian values, curves;
 *   "histograms"                    φ_c, φ_w at bin centres, averaged over the window (+ se);
 *   "collisions", the engine's own keys (DSMC: "candidates", "acceptance"; MD: "events", "md"),
 *   "wall_seconds", "collisions_per_second", "threads_used", "momentum_drift".
 * Standard errors are across replicas (null with one replica, except the stationary values,
 * which then use batch means). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dsmc.h"
#include "gs.h"
#include "engine.h"
#include "job.h"
#include "quantity.h"
#include "relax.h"

/* The window starts at WINDOW_GS_FACTOR × the GS N_r: at N_r the deviations are still 5 %. */
#define WINDOW_GS_FACTOR 2.0


/* The runner's recorded slot (sim.h) of each quantity of the table, or -1 when it records none
 * (the acceptance is derived from the candidate counts): the table's slot column. */
#define RG_Q_SLOT_R(id) RG_DQ_##id,
#define RG_Q_SLOT_N(id) -1,
#define RG_Q_SLOT(id, name, symbol, meaning, flags, slot) RG_Q_SLOT_##slot(id)
static const int slots[RG_NQUANTITIES] = {RG_QUANTITY_MAP(RG_Q_SLOT)};
#undef RG_Q_SLOT

static int slot(rg_quantity q)
{
    return slots[q];
}

/* The Maxwellian value of a moment quantity: <c^2k> = (2k+1)!!/2^k for k = 3, 4. */
static double maxwellian(rg_quantity q)
{
    return q == RG_Q_C6 || q == RG_Q_W6 ? 105.0 / 8 : 945.0 / 16;
}

/* Adds "<name>" and "<name>_se" curves of quantity q to o. */
static int add_curve(json_t *o, const rg_dsmc_result *res, int q, const char *name, double *m,
                     double *se)
{
    char key[32];
    rg_dsmc_curve(res, q, m, se);
    snprintf(key, sizeof key, "%s_se", name);
    int bad = json_object_set_new(o, name, rg_json_array_of(m, res->samples));
    bad |= json_object_set_new(o, key, rg_json_array_of(se, res->samples));
    return bad;
}

/* Histogram of one variable, averaged over the window: φ from the replicas' summed counts, the
 * se from the spread of the replicas' own φ; trimmed after the last non-empty bin. */
static json_t *histogram(const uint64_t *counts, int R, int bins, double width, const char *xname,
                         const char *phiname, const char *widthname, const char *beyondname)
{
    uint64_t *sum = calloc((size_t)bins + 1, sizeof *sum);
    double *x = malloc((size_t)bins * sizeof *x), *phi = malloc((size_t)bins * sizeof *phi);
    double *pr = malloc((size_t)bins * (size_t)R * sizeof *pr), *se = malloc((size_t)bins * sizeof *se);
    json_t *o = NULL;
    if (sum && x && phi && pr && se) {
        for (int r = 0; r < R; r++) {
            const uint64_t *c = counts + (size_t)r * (size_t)(bins + 1);
            for (int i = 0; i <= bins; i++)
                sum[i] += c[i];
            rg_histogram_density(c, bins, width, x, pr + (size_t)r * (size_t)bins);
        }
        rg_histogram_density(sum, bins, width, x, phi);
        int last = 0;
        for (int i = 0; i < bins; i++)
            if (sum[i])
                last = i + 1;
        for (int i = 0; i < bins; i++) {
            double ss = 0;
            for (int r = 0; r < R; r++) {
                double d = pr[(size_t)r * (size_t)bins + i] - phi[i];
                ss += d * d;
            }
            se[i] = R > 1 ? sqrt(ss / (R - 1) / R) : NAN;
        }
        char sekey[32];
        snprintf(sekey, sizeof sekey, "%s_se", phiname);
        o = json_object();
        if (o && (json_object_set_new(o, xname, rg_json_array_of(x, last)) ||
                  json_object_set_new(o, phiname, rg_json_array_of(phi, last)) ||
                  json_object_set_new(o, sekey, rg_json_array_of(se, last)) ||
                  json_object_set_new(o, widthname, json_real(width)) ||
                  json_object_set_new(o, beyondname, json_integer((json_int_t)sum[bins])))) {
            json_decref(o);
            o = NULL;
        }
    }
    free(sum), free(x), free(phi), free(pr), free(se);
    return o;
}

/* The acceptance per candidate between consecutive grid points, over all replicas: the engine's
 * own counters (collisions / candidates), so a majorant that stops fitting the cooling gas shows
 * here whatever the machine's speed. NaN at N = 0 and between two points at the same N. */
static void acceptance_curve(const rg_dsmc_result *res, const double *N, int64_t particles,
                             double *acc)
{
    acc[0] = NAN;
    for (int k = 1; k < res->samples; k++) {
        double cand = 0;
        for (int r = 0; r < res->replicas; r++)
            cand += rg_dsmc_q(res, r, k, RG_DQ_CANDIDATES) - rg_dsmc_q(res, r, k - 1, RG_DQ_CANDIDATES);
        double coll = ((double)llround(N[k] * (double)particles) -
                       (double)llround(N[k - 1] * (double)particles)) * res->replicas;
        acc[k] = cand > 0 ? coll / cand : NAN;
    }
}

/* Merges the members of src into dst (src is consumed). */
static int merge(json_t *dst, json_t *src)
{
    if (src == NULL)
        return -1;
    int bad = json_object_update(dst, src);
    json_decref(src);
    return bad;
}

/* What the parts of a simulation's document share: the job, its grid and run, the averaging
 * window and the GS relaxation periods it was chosen from, the quantities with a stationary
 * value (the state's five, then the engine's moments) and two scratch arrays of S doubles. */
typedef struct {
    const rg_params *p;
    const rg_engine *e;
    const double *N;
    int S, R;
    double Nmax, from;
    const char *source;
    char note[320];
    rg_gs_relaxation gsr;
    double tau_slow;
    int have_gs;
    rg_dsmc_result res;
    rg_quantity quantity_of[RG_NQUANTITIES];
    int nq;
    double *m, *se;
    const char *stopped; /* a precision job's stop reason (precision_more) */
} sim_doc;

/* The averaging window, fixed before the run so the histograms can be summed on the fly. */
static void choose_window(sim_doc *d)
{
    const rg_params *p = d->p;
    rg_error gerr;
    rg_error_clear(&gerr);
    d->tau_slow = NAN;
    d->note[0] = '\0';
    d->have_gs = rg_gs_relaxation_periods(p->alpha, p->beta, p->kappa, p->theta0, &d->gsr,
                                          &d->tau_slow, &gerr) == RG_OK &&
                 isfinite(d->gsr.max);
    if (p->average_from >= 0.0) {
        d->from = p->average_from;
        d->source = "job";
    } else if (d->have_gs && WINDOW_GS_FACTOR * d->gsr.max <= 0.8 * d->Nmax) {
        d->from = WINDOW_GS_FACTOR * d->gsr.max;
        d->source = "gs_N_r";
    } else {
        d->from = 0.5 * d->Nmax;
        d->source = "last_half";
        if (d->have_gs)
            snprintf(d->note, sizeof d->note,
                     "the run (N = %g) is shorter than %g x the GS relaxation period N_r = %.3g: "
                     "the averages may not be stationary",
                     d->Nmax, WINDOW_GS_FACTOR / 0.8, d->gsr.max);
        else
            snprintf(d->note, sizeof d->note, "no GS relaxation period: %.250s", gerr.message);
    }
}

/* rg_gs_is_smooth: β = −1, where θ grows without bound unless α = 1 (no stationary θ). */
static int theta_unbounded(const rg_params *p)
{
    return rg_gs_is_smooth(p->beta) && p->alpha < 1.0;
}

/* How noisy the replica-mean curve of slot q is against the 5 % band: the mean se over the
 * window / |X_s| (the curve is left in d->m, d->se). */
static double relative_noise(sim_doc *d, const rg_dsmc_result *res, int q, double xs)
{
    rg_dsmc_curve(res, q, d->m, d->se);
    double ns = 0;
    int cnt = 0;
    for (int k = 0; k < d->S; k++)
        if (d->N[k] >= d->from && isfinite(d->se[k]))
            ns += d->se[k], cnt++;
    return cnt ? ns / cnt / fabs(xs) : NAN;
}

/* A curve whose noise is not well inside the 5 % band cannot give its N_r: noise-limited. */
static int too_noisy(double rel)
{
    return !(rel < RG_RELAX_TOL / 3);
}

/* "stationary", "stationary_se", "average_window" and "relaxation"; the moments' stationary
 * values, errors and N_r into mom_st, mom_se, mom_nr. Returns nonzero when out of memory. */
static int add_stationary(sim_doc *d, json_t *doc, json_t *mom_st, json_t *mom_se,
                          json_t *mom_nr)
{
    const double *N = d->N;
    int S = d->S, bad = 0;
    json_t *stat = json_object(), *stat_se = json_object(), *nr = json_object(),
           *noise = json_object(), *gsnr = json_object();
    bad |= !stat || !stat_se || !nr || !noise || !gsnr;
    double nr_max = -INFINITY, nr_rel = -INFINITY;
    int points = 0, nr_unbounded = 0, rel_unbounded = 0;
    int theta_grows = theta_unbounded(d->p);
    json_t *limited = json_array();
    bad |= limited == NULL;
    for (int i = 0; i < d->nq && !bad; i++) {
        int q = slot(d->quantity_of[i]);
        const char *name = rg_quantity_name(d->quantity_of[i]);
        double xs, xse;
        points = rg_dsmc_time_average(&d->res, N, q, d->from, &xs, &xse);
        double rel = relative_noise(d, &d->res, q, xs);
        double t = rg_relaxation_period(N, d->m, S, xs, RG_RELAX_TOL);
        if (d->quantity_of[i] == RG_Q_THETA && theta_grows) {
            /* Smooth spheres: T_r stays while T_t cools, so θ has no stationary value and its
             * window average would mean nothing. */
            bad |= json_object_set_new(stat, name, json_null());
            bad |= json_object_set_new(stat_se, name, json_null());
            bad |= json_object_set_new(nr, name, json_null());
            bad |= json_object_set_new(noise, name, json_null());
        } else if (i < RG_NSTATE) {
            bad |= json_object_set_new(stat, name, rg_json_number(xs));
            bad |= json_object_set_new(stat_se, name, rg_json_number(xse));
            bad |= json_object_set_new(nr, name, rg_json_number(t));
            bad |= json_object_set_new(noise, name, rg_json_number(rel));
            if (isinf(t))
                nr_unbounded = 1;
            else if (isfinite(t) && t > nr_max)
                nr_max = t;
            if (too_noisy(rel))
                bad |= json_array_append_new(limited, json_string(name));
            else if (isinf(t))
                rel_unbounded = 1;
            else if (isfinite(t) && t > nr_rel)
                nr_rel = t;
        } else {
            bad |= json_object_set_new(mom_st, name, rg_json_number(xs));
            bad |= json_object_set_new(mom_se, name, rg_json_number(xse));
            bad |= json_object_set_new(mom_nr, name, rg_json_number(t));
        }
    }
    if (!bad) {
        bad |= json_object_set_new(nr, "max", nr_unbounded ? json_null() : rg_json_number(nr_max));
        bad |= json_object_set_new(nr, "max_resolved", rel_unbounded ? json_null() : rg_json_number(nr_rel));
        const rg_gs_relaxation *g = &d->gsr;
        const double gv[5] = {g->theta, g->a20, g->a02, g->a11, g->a00_1};
        for (int i = 0; i < RG_NSTATE; i++)
            bad |= json_object_set_new(gsnr, rg_quantity_name((rg_quantity)i),
                                       d->have_gs ? rg_json_number(gv[i]) : json_null());
        bad |= json_object_set_new(gsnr, "max", d->have_gs ? rg_json_number(g->max) : json_null());
    }
    json_t *window = json_pack("{s:f,s:f,s:s,s:i,s:b}", "from", d->from, "to", d->Nmax, "source",
                               d->source, "points", points, "after_simulated_N_r",
                               !nr_unbounded && isfinite(nr_max) && d->from >= nr_max);
    if (window && d->note[0])
        bad |= json_object_set_new(window, "note", json_string(d->note));
    bad |= window == NULL;
    if (theta_grows && stat)
        bad |= json_object_set_new(stat, "note",
                                   json_string("smooth spheres: theta = T_r/T_t grows without "
                                               "bound (T_r is conserved); see curves.theta"));
    bad |= json_object_set_new(doc, "stationary", stat);
    bad |= json_object_set_new(doc, "stationary_se", stat_se);
    bad |= json_object_set_new(doc, "average_window", window);
    json_incref(mom_nr); /* (the caller keeps its reference) */
    json_t *relax = json_pack("{s:o,s:f,s:o,s:o,s:o,s:o,s:o}", "N_r", nr, "tol", RG_RELAX_TOL,
                              "relative_noise", noise, "noise_limited", limited, "N_r_moments",
                              mom_nr, "gs_N_r", gsnr, "gs_tau_slowest",
                              rg_json_number(d->have_gs ? d->tau_slow : NAN));
    bad |= relax == NULL || json_object_set_new(doc, "relaxation", relax);
    return bad;
}

/* "curves": N, τ first (the CSV's first columns), then the engine's quantities in the table's
 * order (the moments are in "moments"). */
static int add_curves(sim_doc *d, json_t *doc)
{
    json_t *curves = json_object();
    int bad = curves == NULL, S = d->S;
    if (!bad) {
        bad |= json_object_set_new(curves, "N", rg_json_array_of(d->N, S));
        rg_dsmc_curve(&d->res, RG_DQ_TAU, d->m, d->se);
        bad |= json_object_set_new(curves, rg_quantity_name(RG_Q_TAU), rg_json_array_of(d->m, S));
        for (int q = 0; q < RG_NQUANTITIES && !bad; q++) {
            unsigned f = rg_quantities[q].flags;
            if (!rg_engine_gives(d->e, (rg_quantity)q) || q == RG_Q_TAU || (f & RG_QF_MOMENT))
                continue;
            if (q == RG_Q_ACCEPTANCE) {
                acceptance_curve(&d->res, d->N, d->p->particles, d->m);
                bad |= json_object_set_new(curves, rg_quantity_name(RG_Q_ACCEPTANCE),
                                           rg_json_array_of(d->m, S));
            } else {
                bad |= add_curve(curves, &d->res, slot((rg_quantity)q),
                                 rg_quantity_name((rg_quantity)q), d->m, d->se);
            }
        }
    }
    return bad | json_object_set_new(doc, "curves", curves);
}

/* "moments": the sixth and eighth moments' stationary values (+ se), Maxwellian values and
 * curves (mom_st and mom_se are consumed). */
static int add_moments(sim_doc *d, json_t *doc, json_t *mom_st, json_t *mom_se)
{
    json_t *mcurves = json_object(), *maxw = json_object();
    int bad = mcurves == NULL || maxw == NULL;
    for (int i = RG_NSTATE; i < d->nq && !bad; i++) {
        rg_quantity q = d->quantity_of[i];
        bad |= add_curve(mcurves, &d->res, slot(q), rg_quantity_name(q), d->m, d->se);
        bad |= json_object_set_new(maxw, rg_quantity_name(q), json_real(maxwellian(q)));
    }
    json_t *moments = json_pack("{s:o,s:o,s:o,s:o}", "stationary", mom_st, "stationary_se", mom_se,
                                "maxwellian", maxw, "curves", mcurves);
    return bad | (moments == NULL || json_object_set_new(doc, "moments", moments));
}

/* "histograms" over the window: snapshots at the grid points of the window, each counted once
 * (unlike the stationary values, which are trapezoid averages in N): said in the document. */
static int add_histograms(sim_doc *d, json_t *doc)
{
    const rg_dsmc_result *res = &d->res;
    json_t *hist = json_pack("{s:f,s:i,s:s}", "from", d->from, "points", res->hist_points,
                             "weighting", "each grid point of the window counted once");
    int bad = hist == NULL;
    if (!bad) {
        json_t *hc = histogram(res->hist_c, d->R, res->hist_c_bins, res->hist_c_width, "c",
                               "phi_c", "width_c", "beyond_c");
        json_t *hw = histogram(res->hist_w, d->R, res->hist_w_bins, res->hist_w_width, "w",
                               "phi_w", "width_w", "beyond_w");
        bad |= merge(hist, hc);
        bad |= merge(hist, hw);
    }
    return bad | json_object_set_new(doc, "histograms", hist);
}

/* The quantities with a stationary value: the state's five (stationary, N_r), then the
 * engine's moments (moments.stationary, curves). */
static void list_quantities(sim_doc *d)
{
    d->nq = 0;
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if (rg_quantities[q].flags & RG_QF_STATE)
            d->quantity_of[d->nq++] = (rg_quantity)q;
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if ((rg_quantities[q].flags & RG_QF_MOMENT) && rg_engine_gives(d->e, (rg_quantity)q))
            d->quantity_of[d->nq++] = (rg_quantity)q;
}

/* A precision job's decision after a batch (sim.h's `more`): the replicas needed for every
 * target and, with resolve, for the relative noise of every state quantity to drop below a
 * third of the band, from se ∝ 1/√R; rounded up to a multiple of the first batch, at least one
 * batch more, at most max_replicas. The current count (stop) when met, at the cap, or when the
 * next batch would overrun max_seconds at this run's pace (the one decision that depends on
 * timing). */
static int precision_more(void *ctx, const rg_dsmc_result *res, const rg_batch_info *info)
{
    sim_doc *d = ctx;
    const rg_params *p = d->p;
    int R = res->replicas, R0 = p->replicas, met = 1;
    double need = R;
    for (int i = 0; i < d->nq; i++) {
        rg_quantity qu = d->quantity_of[i];
        double xs, xse, t = p->target_se[qu];
        rg_dsmc_time_average(res, d->N, slot(qu), d->from, &xs, &xse);
        if (t > 0 && !(xse <= t)) {
            met = 0;
            need = fmax(need, isfinite(xse) ? R * (xse / t) * (xse / t) : R + R0);
        }
        if ((p->resolve & RG_RESOLVE_N_R) && i < RG_NSTATE &&
            !(qu == RG_Q_THETA && theta_unbounded(p))) {
            double rel = relative_noise(d, res, slot(qu), xs), lim = RG_RELAX_TOL / 3;
            if (too_noisy(rel)) {
                met = 0;
                need = fmax(need, isfinite(rel) ? R * (rel / lim) * (rel / lim) : R + R0);
            }
        }
    }
    d->stopped = met ? "target_met" : R >= p->max_replicas ? "max_replicas" : NULL;
    if (d->stopped)
        return R;
    need = fmin(need, p->max_replicas);
    int want = (int)ceil(need / R0) * R0;
    want = want < R + R0 ? R + R0 : want;
    want = want > p->max_replicas ? p->max_replicas : want;
    /* the next batch at this run's pace (with a margin: overrunning fails the whole job) */
    double work = (double)llround(d->Nmax * (double)p->particles) * (want - R);
    if (p->max_seconds > 0 && info->rate > 0 &&
        info->seconds + 1.25 * work / info->rate > p->max_seconds) {
        d->stopped = "max_seconds";
        return R;
    }
    return want;
}

/* "precision": what was asked, what was reached, the replicas and batches it took, and why it
 * stopped (after the document's other parts, whose values it repeats). */
static int add_precision(sim_doc *d, json_t *doc)
{
    const rg_params *p = d->p;
    json_t *asked = json_object(), *reached = json_object();
    int bad = !asked || !reached;
    const json_t *se = json_object_get(doc, "stationary_se");
    const json_t *mse = json_object_get(json_object_get(doc, "moments"), "stationary_se");
    for (int i = 0; i < d->nq && !bad; i++) {
        rg_quantity q = d->quantity_of[i];
        const char *name = rg_quantity_name(q);
        if (!(p->target_se[q] > 0))
            continue;
        const json_t *x = json_object_get(i < RG_NSTATE ? se : mse, name);
        bad |= json_object_set_new(asked, name, json_real(p->target_se[q]));
        bad |= json_object_set_new(reached, name, x ? json_deep_copy(x) : json_null());
    }
    json_t *lim = json_deep_copy(json_object_get(json_object_get(doc, "relaxation"),
                                                 "noise_limited"));
    json_t *resolve = p->resolve & RG_RESOLVE_N_R ? json_pack("[s]", "N_r") : json_array();
    json_t *o = json_pack("{s:o,s:o,s:o,s:o,s:i,s:i,s:s}", "target_se", asked, "resolve",
                          resolve, "reached_se", reached, "noise_limited",
                          lim ? lim : json_array(), "replicas", d->res.replicas, "batches",
                          d->res.batches, "stopped", d->stopped ? d->stopped : "max_replicas");
    return bad | (o == NULL) | json_object_set_new(doc, "precision", o);
}

/* The document's parts after the run, in the document's order. */
static int add_results(sim_doc *d, json_t *doc)
{
    const rg_dsmc_result *res = &d->res;
    json_t *mom_st = json_object(), *mom_se = json_object(), *mom_nr = json_object();
    int bad = !mom_st || !mom_se || !mom_nr;
    bad = bad || add_stationary(d, doc, mom_st, mom_se, mom_nr);
    json_decref(mom_nr);
    if (bad) {
        json_decref(mom_st), json_decref(mom_se);
        return 1;
    }
    bad |= add_curves(d, doc);
    bad |= add_moments(d, doc, mom_st, mom_se);
    bad |= add_histograms(d, doc);
    double cps = res->wall_seconds > 0 ? (double)res->collisions / res->wall_seconds : NAN;
    bad |= json_object_set_new(doc, "collisions", json_integer((json_int_t)res->collisions));
    if (!bad)
        bad |= d->e->keys(d->p, res, d->N, d->from, doc, d->m, d->se);
    bad |= json_object_set_new(doc, "wall_seconds", json_real(res->wall_seconds));
    bad |= json_object_set_new(doc, "collisions_per_second", rg_json_number(cps));
    bad |= json_object_set_new(doc, "threads_used", json_integer(res->threads_used));
    bad |= json_object_set_new(doc, "momentum_drift", rg_json_number(res->max_mean_rel));
    if (!bad && rg_params_precision(d->p))
        bad |= add_precision(d, doc);
    return bad;
}

/* The document of a simulation (DSMC, event-driven MD, …): the same run machinery, statistics
 * and keys for every engine whose row has replicas, plus the engine's own keys (its row's
 * `keys`: core/dsmc_doc.c, core/md_doc.c). */
rg_status rg_simulation_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc,
                             rg_error *err)
{
    const rg_engine *e = rg_engine_of(p->kind);
    if (e == NULL || e->replicas == NULL || e->keys == NULL)
        return rg_fail(err, RG_EINVAL, "kind", "%s is no simulation", rg_kind_name(p->kind));
    sim_doc d;
    memset(&d, 0, sizeof d);
    d.p = p, d.e = e, d.S = p->samples, d.R = p->replicas;
    double *N = malloc((size_t)d.S * sizeof *N);
    d.m = malloc((size_t)d.S * sizeof *d.m);
    d.se = malloc((size_t)d.S * sizeof *d.se);
    if (!N || !d.m || !d.se) {
        free(N), free(d.m), free(d.se);
        return rg_fail(err, RG_ENOMEM, "samples", "out of memory for %d samples", d.S);
    }
    rg_grid_fill(p, N);
    d.N = N, d.Nmax = N[d.S - 1];
    choose_window(&d);
    list_quantities(&d);

    rg_dsmc_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.alpha = p->alpha, cfg.beta = p->beta, cfg.kappa = p->kappa, cfg.theta0 = p->theta0;
    cfg.particles = p->particles, cfg.replicas = d.R, cfg.seed = p->seed, cfg.threads = p->threads;
    cfg.N = N, cfg.samples = d.S, cfg.hist_from = d.from;
    cfg.ops = e->replicas, cfg.packing_fraction = p->packing_fraction;
    if (rg_params_precision(p))
        cfg.more = precision_more, cfg.more_ctx = &d, cfg.max_replicas = p->max_replicas;
    rg_status s = rg_dsmc_run(&cfg, hooks, &d.res, err);
    if (s == RG_OK) {
        d.R = d.res.replicas;
        if (add_results(&d, doc))
            s = rg_fail(err, RG_ENOMEM, "", "out of memory building the %s document",
                        rg_kind_name(p->kind));
        rg_dsmc_result_free(&d.res);
    }
    free(N), free(d.m), free(d.se);
    return s;
}
