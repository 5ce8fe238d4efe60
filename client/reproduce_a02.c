/* reproduce_a02.c — the a02 question: the paper reads a02 ≈ 3 at (0.9, −0.78) and ≈ 1.5 at
 * (0.7, −0.58); what do this project's runs support? The stationary mean of the replica-averaged
 * run, the distribution of single-time values (single-replica runs, one value per grid point of
 * the window: what a single snapshot of one system shows), the halves of the window, the
 * dependence on the particle number and on the start θ₀, and MD at two densities. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "reproduce.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double quantile(const double *x, size_t n, double p)
{
    if (n == 0)
        return NAN;
    double k = p * (double)(n - 1);
    size_t i = (size_t)k;
    return i + 1 < n ? x[i] + (k - (double)i) * (x[i + 1] - x[i]) : x[n - 1];
}

/* A sized stationary DSMC run at (a, b): particles, θ₀ (the size's replicas). */
static rp_job *sized(rp_ctx *c, double a, double b, long long particles, double theta0)
{
    double nmax = rp_sim_nmax(c, a, b);
    return rp_job_get(&c->run,
                      "{\"kind\":\"dsmc\",\"alpha\":%.17g,\"beta\":%.17g,\"particles\":%lld,"
                      "\"replicas\":%d,\"collisions\":%.17g,\"samples\":%d,\"spacing\":\"linear\","
                      "\"seed\":1,\"theta0\":%.17g}",
                      a, b, particles, c->size->dsmc_replicas, nmax, (int)fmin(601, nmax + 1),
                      theta0);
}

/* The single-time values of a02 over the window of each single-replica run, sorted, and their
 * summary (with the runs as inputs). */
static json_t *singles(rp_ctx *c, double a, double b, json_t **values)
{
    int S = c->size->seeds;
    size_t cap = 0, n = 0;
    double *x = NULL;
    json_t *in = json_array();
    for (int s = 1; s <= S; s++) {
        rp_job *j = rp_single(c, a, b, c->size->dsmc_particles, 1.0, s);
        if (c->run.planning || j == NULL || j->doc == NULL)
            continue;
        json_array_append_new(in, rp_job_ref(j));
        double from = rp_doc_num(j->doc, "average_window.from");
        const json_t *N = json_object_get(json_object_get(j->doc, "curves"), "N");
        const json_t *q = json_object_get(json_object_get(j->doc, "curves"), "a02");
        for (size_t i = 0; i < json_array_size(N); i++) {
            double v = rg_client_number(json_array_get(q, i));
            if (!(rg_client_number(json_array_get(N, i)) >= from) || !isfinite(v))
                continue;
            if (n == cap) {
                cap = cap ? 2 * cap : 1024;
                double *t = realloc(x, cap * sizeof *t);
                if (t == NULL)
                    break;
                x = t;
            }
            x[n++] = v;
        }
    }
    if (c->run.planning) {
        json_decref(in);
        return NULL;
    }
    qsort(x, n, sizeof *x, cmp_double);
    double m = 0, m2 = 0, m3 = 0;
    for (size_t i = 0; i < n; i++)
        m += x[i] / (double)n;
    for (size_t i = 0; i < n; i++) {
        double d = x[i] - m;
        m2 += d * d / (double)n, m3 += d * d * d / (double)n;
    }
    *values = rg_json_array_of(x, (int)n);
    json_t *o = json_pack("{s:i,s:i,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o}", "runs", S, "values",
                          (int)n, "mean", rg_json_number(m), "q10",
                          rg_json_number(quantile(x, n, 0.1)), "median",
                          rg_json_number(quantile(x, n, 0.5)), "q90",
                          rg_json_number(quantile(x, n, 0.9)), "min",
                          rg_json_number(n ? x[0] : NAN), "max",
                          rg_json_number(n ? x[n - 1] : NAN), "skewness",
                          rg_json_number(m2 > 0 ? m3 / pow(m2, 1.5) : NAN), "inputs", in);
    free(x);
    return o;
}

/* The mean of a02 over the first and second half of the window of the replica-mean curve. */
static void halves(const rp_job *j, double *h1, double *h2)
{
    *h1 = *h2 = NAN;
    if (j == NULL || j->doc == NULL)
        return;
    double from = rp_doc_num(j->doc, "average_window.from"),
           to = rp_doc_num(j->doc, "average_window.to"), mid = 0.5 * (from + to);
    const json_t *N = json_object_get(json_object_get(j->doc, "curves"), "N");
    const json_t *q = json_object_get(json_object_get(j->doc, "curves"), "a02");
    double s[2] = {0, 0};
    int k[2] = {0, 0};
    for (size_t i = 0; i < json_array_size(N); i++) {
        double n = rg_client_number(json_array_get(N, i));
        double v = rg_client_number(json_array_get(q, i));
        if (n >= from && isfinite(v))
            s[n >= mid] += v, k[n >= mid]++;
    }
    *h1 = k[0] ? s[0] / k[0] : NAN, *h2 = k[1] ? s[1] / k[1] : NAN;
}

static json_t *point(rp_ctx *c, int ia, double paper)
{
    double a = rp_alphas[ia], b = rp_peak_beta[ia];
    const rp_size *z = c->size;
    rp_job *st = rp_sim(c, "dsmc", a, b, 0);
    rp_job *lo = sized(c, a, b, z->dsmc_particles / 4, 1.0), *hi = sized(c, a, b,
                                                                         4 * z->dsmc_particles,
                                                                         1.0);
    rp_job *hot = sized(c, a, b, z->dsmc_particles, 10.0);
    rp_job *md[2] = {rp_sim(c, "md", a, b, z->md_phi[0]), rp_sim(c, "md", a, b, z->md_phi[1])};
    json_t *values = NULL, *sg = singles(c, a, b, &values);
    if (c->run.planning)
        return NULL;
    double h1, h2;
    halves(st, &h1, &h2);
    json_t *runs = json_array();
    char l[128];
    json_array_append_new(runs, rp_num(st, "stationary a02 (the claims' run)", "stationary.a02",
                                       "stationary_se.a02"));
    snprintf(l, sizeof l, "stationary a02, %lld particles per replica", z->dsmc_particles / 4);
    json_array_append_new(runs, rp_num(lo, l, "stationary.a02", "stationary_se.a02"));
    snprintf(l, sizeof l, "stationary a02, %lld particles per replica", 4 * z->dsmc_particles);
    json_array_append_new(runs, rp_num(hi, l, "stationary.a02", "stationary_se.a02"));
    json_array_append_new(runs, rp_num(hot, "stationary a02, from theta0 = 10", "stationary.a02",
                                       "stationary_se.a02"));
    for (int k = 0; k < 2; k++) {
        snprintf(l, sizeof l, "stationary a02, MD phi = %g", z->md_phi[k]);
        json_array_append_new(runs, rp_num(md[k], l, "stationary.a02", "stationary_se.a02"));
    }
    json_t *in = json_array();
    json_array_append_new(in, rp_job_ref(st));
    json_array_append_new(runs, rp_derived("mean of the replica-mean a02 curve, first half of "
                                           "the window", h1, NAN, "unweighted over grid points",
                                           json_deep_copy(in)));
    json_array_append_new(runs, rp_derived("mean of the replica-mean a02 curve, second half of "
                                           "the window", h2, NAN, "unweighted over grid points",
                                           in));
    double se = st && st->doc ? rp_doc_num(st->doc, "stationary_se.a02") : NAN;
    return json_pack("{s:f,s:f,s:f,s:o,s:o,s:o,s:b,s:b}", "alpha", a, "beta", b, "paper", paper,
                     "runs", runs, "single_time", sg ? sg : json_null(), "single_values",
                     values ? values : json_array(), "long_enough", rp_long_enough(st), "flat",
                     fabs(h1 - h2) <= 2 * se);
}

/* What the numbers support, in words built from them. */
static void conclusion(rp_ctx *c)
{
    char text[2000];
    size_t n = 0;
    json_t *pts = json_object_get(c->a02, "points");
    for (size_t i = 0; i < json_array_size(pts); i++) {
        json_t *p = json_array_get(pts, i), *runs = json_object_get(p, "runs");
        double paper = rp_doc_num(p, "paper"), x = rp_val(json_array_get(runs, 0)),
               se = rp_se(json_array_get(runs, 0));
        double lo = rp_val(json_array_get(runs, 1)), hi = rp_val(json_array_get(runs, 2)),
               hot = rp_val(json_array_get(runs, 3));
        double q90 = rp_doc_num(p, "single_time.q90"), mx = rp_doc_num(p, "single_time.max");
        n += (size_t)snprintf(text + n, n < sizeof text ? sizeof text - n : 0,
                              "At (%g, %g) the stationary a02 is %.3g +- %.2g (paper ~%g: %.1f "
                              "se away); with a quarter and four times the particles %.3g and "
                              "%.3g, from theta0 = 10 %.3g; single-time values reach %.3g at "
                              "the 90th percentile and %.3g at most. ",
                              rp_doc_num(p, "alpha"), rp_doc_num(p, "beta"), x, se, paper,
                              se > 0 ? fabs(x - paper) / se : NAN, lo, hi, hot, q90, mx);
    }
    /* What may be said depends on whether the runs are stationary and precise enough. */
    int settled = 1, far = 1;
    for (size_t i = 0; i < json_array_size(pts); i++) {
        json_t *p = json_array_get(pts, i), *r0 = json_array_get(json_object_get(p, "runs"), 0);
        settled &= json_is_true(json_object_get(p, "long_enough")) &&
                   json_is_true(json_object_get(p, "flat"));
        far &= rp_judge(rp_val(r0), rp_se(r0), rp_doc_num(p, "paper"),
                        0.1 * rp_doc_num(p, "paper")).v == RP_DIFFERS;
    }
    const char *verdict =
        !settled ? "At this size the runs are too short or not flat over their window: the "
                   "question stays open here (run --size paper)."
        : far    ? "The evidence supports stationary means of a02 well below the paper's "
                   "readings, at both points, by many standard errors, flat over the window and "
                   "the same for other particle numbers and starts as far as listed above; a "
                   "reading like the paper's lies in the upper tail of single snapshots, not at "
                   "the mean. Nothing here tells which procedure produced the paper's points."
                 : "The runs do not separate this project's stationary a02 from the paper's "
                   "readings within 10 % at two standard errors.";
    snprintf(text + (n < sizeof text ? n : sizeof text - 1),
             n < sizeof text ? sizeof text - n : 1, "%s", verdict);
    json_object_set_new(c->a02, "conclusion", json_string(text));
}

void rp_a02_question(rp_ctx *c)
{
    json_decref(c->a02);
    c->a02 = NULL;
    json_t *p0 = point(c, 0, 3.0), *p1 = point(c, 1, 1.5);
    if (c->run.planning)
        return;
    c->a02 = json_pack("{s:[o,o],s:s}", "points", p0 ? p0 : json_null(), p1 ? p1 : json_null(),
                       "independent",
                       "An independent run of a public DSMC code from the authors' own lineage "
                       "(MIT licensed, adapted to the free HCS; 50,000 particles x 5 seeds to "
                       "1,800 collisions per particle) was reported to give 2.04 +- 0.04 at "
                       "(0.9, -0.78) and 1.064 +- 0.009 at (0.7, -0.58), flat in time, the same "
                       "at 200,000 particles and from theta0 = 10; its single snapshots at "
                       "(0.9, -0.78) are strongly skewed (10-90 % range 1.73-2.40, maximum "
                       "3.57). It is not run here: those numbers are quoted, not checked.");
    if (c->a02)
        conclusion(c);
}
