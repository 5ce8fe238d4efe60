/* validate_fig2.c — the paper's Fig. 2 from DSMC: the relaxation period N_r against β at α = 0.9
 * and 0.7, and (inset) against α at β = 0, beside the GS theory (minutes; not part of make test).
 *
 *   build/validate_fig2 [particles] [replicas] [part] [threads]
 *     particles  per replica (default 20000), replicas (default 16, at least 2: the jackknife),
 *     part       all (default) | alpha09 | alpha07 | inset,
 *     threads    worker threads (default 2).
 *
 * Uniform spheres (κ = 2/5) from the Maxwellian with θ0 = 1. N_r of a quantity is the N after
 * which |(X − X_s)/X_s| < 5 % for ever (core/relax.h); the N_r of the state is the maximum over
 * θ, a20, a02, a11, a00_1. Each point is one run of rg_dsmc_run set up as a DSMC job does it
 * (core/sim_doc.c: the job's own grid, stationary window from 2 × GS N_r when that is ≤ 0.8 N_max,
 * else the last half), so the N_r printed is the document's "relaxation.N_r" (checked against
 * rg_job_run once at start-up). The run is called directly, not through rg_job_run, because the
 * error bar needs the replicas' own curves: se(N_r) is the jackknife over replicas (N_r of the
 * mean curve with replica r left out, against X_s averaged over the window from the same R − 1
 * replicas). Quantities whose curve noise over the window (mean se / |X_s|) is not below a third
 * of the 5 % band are "noise-limited", as in the document; N_r over the others is printed too.
 * N_max per point is max(40, 4 × GS N_r), at most 5000; the grid is the job's log grid of 150
 * samples. Seeds differ per point (1000 × block + index + 1), so the points' errors are
 * independent. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dsmc.h"
#include "gs.h"
#include "job.h"
#include "relax.h"
#include "bench_util.h"

#define KAPPA 0.4
#define THETA0 1.0
#define SAMPLES 150
#define WINDOW_GS_FACTOR 2.0 /* as core/sim_doc.c: at N_r the deviations are still 5 % */
#define NMAX_MIN 40.0
#define NMAX_GS_FACTOR 4.0
#define NMAX_CAP 5000.0

static int64_t g_particles = 20000;
static int g_replicas = 16;
static int g_threads = 2;

static const char *const Q[5] = {"theta", "a20", "a02", "a11", "a00_1"};
static const int QI[5] = {RG_DQ_THETA, RG_DQ_A20, RG_DQ_A02, RG_DQ_A11, RG_DQ_A00_1};

/* One point of the figure. */
typedef struct {
    double alpha, beta;
    int have_gs, ran;
    double gs_nr[5], gs_max, gs_tau;
    int gs_arg;
    double nr[5], nr_se[5], noise[5];
    int limited[5];
    double nr_max, nr_max_se, nr_res, nr_res_se;
    double gs_res; /* GS N_r over the quantities DSMC resolves (the like-for-like comparison) */
    int arg_max, arg_res;
    double nmax, from, wall;
} point;

/* The point's job, validated the way the service validates it (so every run is a legal job). */
static int job_params(double alpha, double beta, double nmax, int64_t particles, int replicas,
                      uint64_t seed, rg_params *p)
{
    char text[512];
    snprintf(text, sizeof text,
             "{\"kind\":\"dsmc\",\"alpha\":%.17g,\"beta\":%.17g,\"kappa\":%.17g,\"theta0\":%.17g,"
             "\"particles\":%lld,\"replicas\":%d,\"collisions\":%.17g,\"samples\":%d,"
             "\"spacing\":\"log\",\"seed\":%llu,\"threads\":%d}",
             alpha, beta, KAPPA, THETA0, (long long)particles, replicas, nmax, SAMPLES,
             (unsigned long long)seed, g_threads);
    rg_error err;
    if (rg_params_from_text(text, strlen(text), NULL, p, &err) != RG_OK) {
        fprintf(stderr, "job %s refused: %s (%s)\n", text, err.message, err.field);
        return -1;
    }
    return 0;
}

/* Index of the largest finite entry of x[0..4] (−1 when none). */
static int argmax5(const double *x)
{
    int a = -1;
    for (int i = 0; i < 5; i++)
        if (isfinite(x[i]) && (a < 0 || x[i] > x[a]))
            a = i;
    return a;
}

/* The state's N_r over the quantities with use[i]: the document's rule (NaN ignored, one that
 * never settles makes it infinite). */
static double state_nr(const double *nr, const int *use, int *arg)
{
    double m = -INFINITY;
    int a = -1;
    for (int i = 0; i < 5; i++) {
        if (!use[i] || isnan(nr[i]))
            continue;
        if (isinf(nr[i])) {
            *arg = i;
            return INFINITY;
        }
        if (nr[i] > m)
            m = nr[i], a = i;
    }
    *arg = a;
    return a < 0 ? NAN : m;
}

/* Jackknife standard error of the leave-one-out values t[0..R-1]; infinite when any of them is
 * not finite (some R − 1 replicas never settle within the run). */
static double jackknife_se(const double *t, int R)
{
    double s = 0;
    for (int r = 0; r < R; r++) {
        if (!isfinite(t[r]))
            return INFINITY;
        s += t[r];
    }
    double m = s / R, ss = 0;
    for (int r = 0; r < R; r++)
        ss += (t[r] - m) * (t[r] - m);
    return sqrt((double)(R - 1) / R * ss);
}

/* Trapezoidal average in N of replica r's quantity q over grid points lo..S−1 (the same sum as
 * rg_dsmc_time_average makes per replica). */
static double trap(const rg_dsmc_result *res, const double *N, int r, int q, int lo)
{
    int hi = res->samples - 1;
    if (hi <= lo)
        return rg_dsmc_q(res, r, lo, q);
    double s = 0;
    for (int k = lo; k < hi; k++)
        s += 0.5 * (rg_dsmc_q(res, r, k, q) + rg_dsmc_q(res, r, k + 1, q)) * (N[k + 1] - N[k]);
    return s / (N[hi] - N[lo]);
}

/* GS N_r of the point (pt->have_gs = 0 when GS has no stationary state there). */
static void gs_point(point *pt)
{
    rg_gs_relaxation g;
    rg_error err;
    double ts = NAN;
    pt->have_gs = rg_gs_relaxation_periods(pt->alpha, pt->beta, KAPPA, THETA0, &g, &ts, &err) ==
                      RG_OK &&
                  isfinite(g.max);
    const double v[5] = {g.theta, g.a20, g.a02, g.a11, g.a00_1};
    for (int i = 0; i < 5; i++)
        pt->gs_nr[i] = pt->have_gs ? v[i] : NAN;
    pt->gs_max = pt->have_gs ? g.max : NAN;
    pt->gs_tau = pt->have_gs ? ts : NAN;
    pt->gs_arg = argmax5(pt->gs_nr);
}

/* Runs the DSMC of job p and fills pt's simulated N_r with their jackknife errors. */
static int simulate(const rg_params *p, point *pt)
{
    int S = p->samples, R = p->replicas;
    double *N = malloc((size_t)S * sizeof *N), *m = malloc((size_t)S * sizeof *m);
    double *se = malloc((size_t)S * sizeof *se), *sum = malloc((size_t)S * sizeof *sum);
    double *x = malloc((size_t)R * sizeof *x), *jk = malloc((size_t)R * 5 * sizeof *jk);
    double *t = malloc((size_t)R * sizeof *t);
    int rc = -1;
    if (!N || !m || !se || !sum || !x || !jk || !t) {
        fprintf(stderr, "out of memory for %d samples x %d replicas\n", S, R);
        goto out;
    }
    rg_grid_fill(p, N);
    pt->nmax = N[S - 1];
    /* The window as the document chooses it. */
    pt->from = pt->have_gs && WINDOW_GS_FACTOR * pt->gs_max <= 0.8 * pt->nmax
                   ? WINDOW_GS_FACTOR * pt->gs_max
                   : 0.5 * pt->nmax;

    rg_dsmc_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.alpha = p->alpha, cfg.beta = p->beta, cfg.kappa = p->kappa, cfg.theta0 = p->theta0;
    cfg.particles = p->particles, cfg.replicas = R, cfg.seed = p->seed, cfg.threads = p->threads;
    cfg.N = N, cfg.samples = S, cfg.hist_from = INFINITY; /* no histograms needed here */
    rg_dsmc_result res;
    rg_error err;
    if (rg_dsmc_run(&cfg, NULL, &res, &err) != RG_OK) {
        fprintf(stderr, "dsmc alpha %g beta %g failed: %s (%s)\n", p->alpha, p->beta,
                err.message, err.field);
        goto out;
    }
    int lo = 0;
    while (lo < S && N[lo] < pt->from)
        lo++;
    for (int i = 0; i < 5; i++) {
        int q = QI[i];
        double xs, xse;
        rg_dsmc_time_average(&res, N, q, pt->from, &xs, &xse);
        rg_dsmc_curve(&res, q, m, se);
        pt->nr[i] = rg_relaxation_period(N, m, S, xs, RG_RELAX_TOL);
        double ns = 0;
        int cnt = 0;
        for (int k = lo; k < S; k++)
            if (isfinite(se[k]))
                ns += se[k], cnt++;
        pt->noise[i] = cnt ? ns / cnt / fabs(xs) : NAN;
        pt->limited[i] = !(pt->noise[i] < RG_RELAX_TOL / 3);

        /* Leave-one-out: the mean curve and X_s of the other R − 1 replicas. */
        double xsum = 0;
        for (int r = 0; r < R; r++)
            x[r] = trap(&res, N, r, q, lo), xsum += x[r];
        for (int k = 0; k < S; k++) {
            sum[k] = 0;
            for (int r = 0; r < R; r++)
                sum[k] += rg_dsmc_q(&res, r, k, q);
        }
        for (int r = 0; r < R; r++) {
            for (int k = 0; k < S; k++)
                m[k] = (sum[k] - rg_dsmc_q(&res, r, k, q)) / (R - 1);
            jk[r * 5 + i] = rg_relaxation_period(N, m, S, (xsum - x[r]) / (R - 1), RG_RELAX_TOL);
        }
        for (int r = 0; r < R; r++)
            t[r] = jk[r * 5 + i];
        pt->nr_se[i] = isfinite(pt->nr[i]) ? jackknife_se(t, R) : NAN;
    }
    rg_dsmc_result_free(&res);

    /* The state's N_r (all five, and the resolved ones: that set fixed by the full sample). */
    static const int all5[5] = {1, 1, 1, 1, 1};
    int resolved[5], a;
    for (int i = 0; i < 5; i++)
        resolved[i] = !pt->limited[i];
    pt->nr_max = state_nr(pt->nr, all5, &pt->arg_max);
    pt->nr_res = state_nr(pt->nr, resolved, &pt->arg_res);
    pt->gs_res = state_nr(pt->gs_nr, resolved, &a);
    for (int r = 0; r < R; r++)
        t[r] = state_nr(jk + r * 5, all5, &a);
    pt->nr_max_se = isfinite(pt->nr_max) ? jackknife_se(t, R) : NAN;
    for (int r = 0; r < R; r++)
        t[r] = state_nr(jk + r * 5, resolved, &a);
    pt->nr_res_se = isfinite(pt->nr_res) ? jackknife_se(t, R) : NAN;
    pt->ran = 1;
    rc = 0;
out:
    free(N), free(m), free(se), free(sum), free(x), free(jk), free(t);
    return rc;
}

/* Document value d (NaN for null) against ours x: null stands for infinite (never settles) or
 * NaN (X_s = 0); a finite x must match (a NaN d then fails the comparison, as it should). */
static int same(double d, double x)
{
    return isfinite(x) ? fabs(d - x) <= 1e-9 * fabs(x) : isnan(d);
}

/* The simulated N_r above must be the document's: one small job through rg_job_run and the
 * same job through simulate() must give the same numbers. */
static int self_check(void)
{
    point pt = {.alpha = 0.9, .beta = 0.0};
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    gs_point(&pt);
    if (job_params(pt.alpha, pt.beta, 40, 4000, 4, 7, &p) != 0 || simulate(&p, &pt) != 0)
        return -1;
    if (rg_job_run(&p, NULL, &doc, &err) != RG_OK) {
        fprintf(stderr, "self-check job failed: %s (%s)\n", err.message, err.field);
        return -1;
    }
    const json_t *rel = json_object_get(doc, "relaxation"), *nr = json_object_get(rel, "N_r");
    const json_t *lim = json_object_get(rel, "noise_limited");
    int bad = num(json_object_get(doc, "average_window"), "from") != pt.from;
    for (int i = 0; i < 5; i++) {
        double d = num(nr, Q[i]);
        int in = 0;
        for (size_t j = 0; j < json_array_size(lim); j++)
            in |= strcmp(json_string_value(json_array_get(lim, j)), Q[i]) == 0;
        bad |= !same(d, pt.nr[i]);
        bad |= in != pt.limited[i];
    }
    double dmax = num(nr, "max"), dres = num(nr, "max_resolved");
    bad |= !same(dmax, pt.nr_max) || !same(dres, pt.nr_res);
    printf("# self-check (alpha 0.9, beta 0, 4000 particles x 4, N_max 40) against the rg_job_run "
           "document: N_r of theta %.6g here, %.6g there; max_resolved %.6g, %.6g: %s\n",
           pt.nr[0], num(nr, Q[0]), pt.nr_res, dres, bad ? "MISMATCH" : "identical");
    json_decref(doc);
    return bad ? -1 : 0;
}

/* "12.3" or "inf"/"-" for the table. */
static const char *fmt(char *buf, size_t size, double x, const char *spec)
{
    if (isinf(x))
        snprintf(buf, size, "inf");
    else if (isnan(x))
        snprintf(buf, size, "-");
    else
        snprintf(buf, size, spec, x);
    return buf;
}

static void header(void)
{
    printf("# %5s %6s %8s %7s %-5s | %-23s | %-32s | %-22s | %5s %6s\n", "alpha", "beta",
           "GS_N_r", "GS_tau", "by", "DSMC_N_r +- se   by", "resolved +- se   by   [GS same]",
           "noise_limited", "N_max", "wall_s");
}

static void print_point(const point *pt)
{
    char a[6][32];
    if (!pt->have_gs) {
        printf("  %5.2f %6.2f  no GS stationary state: DSMC skipped\n", pt->alpha, pt->beta);
        return;
    }
    const char *gby = pt->gs_arg >= 0 ? Q[pt->gs_arg] : "-";
    if (!pt->ran) {
        printf("  %5.2f %6.2f %8.2f %7.2f %-5s | DSMC failed (see stderr)\n", pt->alpha,
               pt->beta, pt->gs_max, pt->gs_tau, gby);
        return;
    }
    char lim[64] = "";
    for (int i = 0; i < 5; i++)
        if (pt->limited[i]) {
            size_t l = strlen(lim);
            snprintf(lim + l, sizeof lim - l, "%s%s", l ? "," : "", Q[i]);
        }
    /* '!' marks a window that starts before the N_r of the resolved quantities: X_s then holds
     * some relaxation (the noise-limited ones' N_r says nothing about the window) */
    printf("  %5.2f %6.2f %8.2f %7.2f %-5s | %7s +- %-6s %-5s | %7s +- %-6s %-5s [%7s] | %-22s | "
           "%5.0f %6.1f%s\n",
           pt->alpha, pt->beta, pt->gs_max, pt->gs_tau, gby, fmt(a[0], 32, pt->nr_max, "%.2f"),
           fmt(a[1], 32, pt->nr_max_se, "%.2f"), pt->arg_max >= 0 ? Q[pt->arg_max] : "-",
           fmt(a[2], 32, pt->nr_res, "%.2f"), fmt(a[3], 32, pt->nr_res_se, "%.2f"),
           pt->arg_res >= 0 ? Q[pt->arg_res] : "-", fmt(a[4], 32, pt->gs_res, "%.2f"),
           lim[0] ? lim : "-", pt->nmax, pt->wall,
           isfinite(pt->nr_res) && pt->from >= pt->nr_res ? "" : " !");
    /* Per quantity: DSMC ± se / GS, and the curve noise against X_s. */
    printf("#   ");
    for (int i = 0; i < 5; i++)
        printf(" %s %s+-%s/%s (n%.3f)", Q[i], fmt(a[0], 32, pt->nr[i], "%.1f"),
               fmt(a[1], 32, pt->nr_se[i], "%.1f"), fmt(a[2], 32, pt->gs_nr[i], "%.1f"),
               pt->noise[i]);
    printf("  window from %.4g\n", pt->from);
}

/* Runs one point (seed distinct per point) and prints it. */
static void run_point(point *pt, uint64_t seed)
{
    double t0 = now();
    gs_point(pt);
    if (pt->have_gs) {
        double nmax = fmin(NMAX_CAP, fmax(NMAX_MIN, NMAX_GS_FACTOR * pt->gs_max));
        rg_params p;
        if (job_params(pt->alpha, pt->beta, nmax, g_particles, g_replicas, seed, &p) == 0)
            simulate(&p, pt);
    }
    pt->wall = now() - t0;
    print_point(pt);
    fflush(stdout);
}

/* One comparison of the summary: DSMC d ± s against GS g at a point; accumulates the mean
 * relative difference and prints the point when the two differ by more than 2 se. */
typedef struct {
    double sr, sa;
    int cnt, over;
} tally;

static void compare(tally *t, const char *label, double d, double s, double g)
{
    if (!isfinite(d) || !isfinite(g) || g == 0)
        return;
    double rel = (d - g) / g;
    t->sr += rel, t->sa += fabs(rel), t->cnt++;
    if (fabs(d - g) > 2 * s) { /* an infinite se never counts */
        printf(" %s %+.0f%%", label, 100 * rel);
        t->over++;
    }
}

static void tally_end(const tally *t)
{
    printf("%s\n", t->over ? "" : " none");
    if (t->cnt)
        printf("#   mean relative difference (DSMC - GS)/GS over %d: %+.1f%% (mean |.| %.1f%%)\n",
               t->cnt, 100 * t->sr / t->cnt, 100 * t->sa / t->cnt);
}

/* Where DSMC and GS differ by more than 2 se, and the mean relative difference: the state's N_r
 * over all five (noise-limited quantities included: their N_r is mostly noise), over the
 * resolved ones (GS over the same set), and quantity by quantity where resolved. */
static void summary(const point *pts, int n, const char *what)
{
    char label[48];
    for (int pass = 0; pass < 3; pass++) {
        tally t = {0};
        static const char *const names[3] = {"N_r of the state (all five) vs GS max",
                                             "N_r over the resolved quantities vs GS same set",
                                             "N_r per resolved quantity vs GS"};
        printf("# summary %s, %s; beyond 2 se:", what, names[pass]);
        for (int i = 0; i < n; i++) {
            const point *pt = &pts[i];
            if (!pt->ran)
                continue;
            snprintf(label, sizeof label, "(%g,%g)", pt->alpha, pt->beta);
            if (pass == 0)
                compare(&t, label, pt->nr_max, pt->nr_max_se, pt->gs_max);
            else if (pass == 1)
                compare(&t, label, pt->nr_res, pt->nr_res_se, pt->gs_res);
            else
                for (int q = 0; q < 5; q++)
                    if (!pt->limited[q]) {
                        snprintf(label, sizeof label, "(%g,%g)%s", pt->alpha, pt->beta, Q[q]);
                        compare(&t, label, pt->nr[q], pt->nr_se[q], pt->gs_nr[q]);
                    }
        }
        tally_end(&t);
    }
}

static const double BETAS[] = {-0.95, -0.9, -0.8, -0.7, -0.6, -0.5, -0.4, -0.2,
                               0,     0.2,  0.4,  0.6,  0.8,  0.9,  1};
#define NB ((int)(sizeof BETAS / sizeof BETAS[0]))
static const double ALPHAS[] = {0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 1.0};
#define NA ((int)(sizeof ALPHAS / sizeof ALPHAS[0]))

static void beta_block(double alpha, int block, point *pts)
{
    printf("\n== Fig. 2: N_r vs beta at alpha = %g (kappa = 2/5, theta0 = 1; %lld particles x %d "
           "replicas, %d threads)\n",
           alpha, (long long)g_particles, g_replicas, g_threads);
    printf("# paper: N_r ~ 10 at beta = 0 (both alphas); N_r grows as beta -> -1 (at least 10^3 "
           "collisions per particle needed there); smaller alpha relaxes faster\n");
    header();
    for (int i = 0; i < NB; i++) {
        pts[i] = (point){.alpha = alpha, .beta = BETAS[i]};
        run_point(&pts[i], (uint64_t)(1000 * block + i + 1));
    }
    summary(pts, NB, alpha > 0.8 ? "alpha 0.9" : "alpha 0.7");
    for (int i = 0; i < NB; i++)
        if (BETAS[i] == 0 && pts[i].ran)
            printf("#   at beta = 0: DSMC N_r %.2f +- %.2f (resolved %.2f +- %.2f), GS %.2f; "
                   "paper ~10\n",
                   pts[i].nr_max, pts[i].nr_max_se, pts[i].nr_res, pts[i].nr_res_se,
                   pts[i].gs_max);
    if (pts[0].ran)
        printf("#   at beta = %g: DSMC N_r %.0f, GS %.0f, GS -1/Re(s) %.0f; paper: >= 10^3 "
               "collisions per particle needed as beta -> -1\n",
               BETAS[0], pts[0].nr_max, pts[0].gs_max, pts[0].gs_tau);
}

static void inset(point *pts)
{
    printf("\n== Fig. 2 inset: N_r vs alpha at beta = 0 (kappa = 2/5, theta0 = 1; %lld particles "
           "x %d replicas, %d threads)\n",
           (long long)g_particles, g_replicas, g_threads);
    printf("# paper: N_r ~ 10 at beta = 0; smaller alpha relaxes faster\n");
    header();
    for (int i = 0; i < NA; i++) {
        pts[i] = (point){.alpha = ALPHAS[i], .beta = 0.0};
        run_point(&pts[i], (uint64_t)(3000 + i + 1));
    }
    summary(pts, NA, "inset beta 0");
}

int main(int argc, char **argv)
{
    if (argc > 1)
        g_particles = atoll(argv[1]);
    if (argc > 2)
        g_replicas = atoi(argv[2]);
    if (argc > 4)
        g_threads = atoi(argv[4]);
    const char *part = argc > 3 ? argv[3] : "all";
    int all = strcmp(part, "all") == 0, a9 = strcmp(part, "alpha09") == 0,
        a7 = strcmp(part, "alpha07") == 0, in = strcmp(part, "inset") == 0;
    if (g_particles < 2 || g_replicas < 2 || g_threads < 1 || !(all || a9 || a7 || in)) {
        fprintf(stderr, "usage: validate_fig2 [PARTICLES [REPLICAS (>= 2) [all|alpha09|alpha07|"
                        "inset [THREADS]]]]\n");
        return 2;
    }
    double t0 = now();
    printf("# validate_fig2: N_r (5%% rule) of theta, a20, a02, a11, a00_1 and their max; DSMC "
           "+- jackknife se over replicas; GS_tau = -1/Re(s) of the slowest linearized mode\n");
    printf("# '!' after a row: the averaging window starts before the DSMC N_r of the resolved "
           "quantities\n");
    int rc = self_check() == 0 ? 0 : 1;
    point p9[NB], p7[NB], pin[NA];
    if (all || a9)
        beta_block(0.9, 1, p9);
    if (all || a7)
        beta_block(0.7, 2, p7);
    if (all) {
        /* The paper: smaller alpha relaxes faster (same beta). Counted on the state's N_r, on
         * the resolved quantities' (the sets may differ between the alphas) and on theta's. */
        printf("\n# paper: smaller alpha relaxes faster. N_r(alpha 0.7) < N_r(alpha 0.9) at the "
               "same beta:\n");
        for (int pass = 0; pass < 4; pass++) {
            static const char *const what[4] = {"GS, state", "DSMC, state (all five)",
                                                "DSMC, resolved quantities",
                                                "DSMC theta vs GS theta"};
            int faster = 0, gfaster = 0, cnt = 0;
            for (int i = 0; i < NB; i++) {
                const point *a = &p9[i], *b = &p7[i];
                double x9 = pass == 0 ? a->gs_max : pass == 1 ? a->nr_max
                                                  : pass == 2 ? a->nr_res : a->nr[0];
                double x7 = pass == 0 ? b->gs_max : pass == 1 ? b->nr_max
                                                  : pass == 2 ? b->nr_res : b->nr[0];
                if ((pass > 0 && !(a->ran && b->ran)) || !isfinite(x9) || !isfinite(x7))
                    continue;
                cnt++, faster += x7 < x9, gfaster += b->gs_nr[0] < a->gs_nr[0];
            }
            printf("#   %-26s at %2d of %2d betas", what[pass], faster, cnt);
            if (pass == 3)
                printf(" (GS theta: %d of %d)", gfaster, cnt);
            printf("\n");
        }
    }
    if (all || in)
        inset(pin);
    printf("\n# total wall %.0f s\n", now() - t0);
    return rc;
}
