/* validate_md.c — event-driven MD beside DSMC and the GS theory (~10 minutes on 2 cores; not part
 * of make test).
 *
 *   build/validate_md [md_particles] [replicas] [part]
 *     md_particles  per MD replica (default 8000), replicas (default 8, for MD and DSMC alike;
 *                   DSMC replicas have 20000 particles), part  all (default) | evolution | tail |
 *                   peak
 *
 * MD checks the molecular chaos that the Boltzmann–Enskog equation assumes: where MD and DSMC
 * agree within their errors, the GS theory is tested against the same physics by both. Uniform
 * spheres (κ = 2/5) from the two-temperature Maxwellian with θ0 = 1:
 *  evolution  θ and the four cumulants vs N at (α, β) = (0.7, −0.575) (paper Fig. 1), MD (φ =
 *             0.01) ± se beside DSMC ± se beside GS on a log grid to N = 60, at a handful of N,
 *             with z = (MD − DSMC) over their combined standard error;
 *  tail       φ_c and φ_w at (0.9, −0.75) (paper Fig. 4), MD (φ = 0.01) and DSMC beside the
 *             Maxwellian 4/√π x² e^{−x²} and the GS marginals, on a log scale: ln φ averaged over
 *             bins 0.5 wide around x = 0.5, 1, 1.5, …, and straight-line fits of ln φ_w in the
 *             tail (an exponential tail, φ_w ~ e^{−A w}, against the Maxwellian's −w²);
 *  peak       the stationary state, a02 above all, at (0.9, −0.78) and (0.7, −0.58), where the
 *             paper finds the maximum of a02 (≈ 3 and ≈ 1.5), by MD at φ = 0.005 and 0.02 beside
 *             DSMC and GS, with errors and what the paper states printed beside what is measured.
 * Every run is an ordinary job through rg_job_run, so what this prints is what the service
 * returns; nothing is tuned to match anything. Each MD run also prints its own checks: the
 * homogeneity verdict of the document (a box that clusters or develops vortices no longer has
 * a homogeneous state, and its cumulants mean nothing), the collision rate N/τ_B against the
 * Enskog value χ_CS (1 − a20/16), the share of collisions the TC model made elastic, the events
 * per collision and the momentum drift. N_max of every stationary run is 3 × the GS relaxation
 * period of the state (rg_gs_relaxation_periods), so the document's window (from 2 × GS N_r) is
 * stationary — except the MD at (0.9, −0.78), which stops earlier (see the comment above
 * peak(): the MD does not remove the mean velocity that rounding leaves), said in the output. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gs.h"
#include "job.h"
#include "quantity.h"
#include "bench_util.h"

static int64_t g_md_particles = 8000;
static int g_replicas = 8;
static const int64_t dsmc_particles = 20000;
static const int threads = 2;
/* A wall-time budget per MD job (max_seconds), so that a box that leaves the homogeneous state
 * for an ordered one (collisions ever rarer among the cell crossings: seen in a 300-particle
 * box) fails with time_limit, said in the output, instead of stalling the program. */
static const double md_budget = 1800;

#define Q rg_quantities

/* The job's "average_from": a number, or the document's own choice ("auto") when from < 0. */
static const char *window_field(double from, char *buf, size_t len)
{
    if (from >= 0)
        snprintf(buf, len, ",\"average_from\":%.17g", from);
    else
        snprintf(buf, len, "%s", "");
    return buf;
}

static json_t *md_from(double alpha, double beta, double phi, double nmax, int samples,
                       const char *spacing, double from)
{
    char w[64];
    return run("{\"kind\":\"md\",\"alpha\":%.17g,\"beta\":%.17g,\"particles\":%lld,"
               "\"replicas\":%d,\"packing_fraction\":%.17g,\"collisions\":%.17g,\"samples\":%d,"
               "\"spacing\":\"%s\",\"seed\":1,\"threads\":%d,\"max_seconds\":%g%s}",
               alpha, beta, (long long)g_md_particles, g_replicas, phi, nmax, samples, spacing,
               threads, md_budget, window_field(from, w, sizeof w));
}

static json_t *md(double alpha, double beta, double phi, double nmax, int samples,
                  const char *spacing)
{
    return md_from(alpha, beta, phi, nmax, samples, spacing, -1);
}

static json_t *dsmc_from(double alpha, double beta, double nmax, int samples, const char *spacing,
                         double from)
{
    char w[64];
    return run("{\"kind\":\"dsmc\",\"alpha\":%.17g,\"beta\":%.17g,\"particles\":%lld,"
               "\"replicas\":%d,\"collisions\":%.17g,\"samples\":%d,\"spacing\":\"%s\","
               "\"seed\":1,\"threads\":%d%s}",
               alpha, beta, (long long)dsmc_particles, g_replicas, nmax, samples, spacing,
               threads, window_field(from, w, sizeof w));
}

static json_t *dsmc(double alpha, double beta, double nmax, int samples, const char *spacing)
{
    return dsmc_from(alpha, beta, nmax, samples, spacing, -1);
}

static json_t *theory(double alpha, double beta, double nmax, int samples, const char *spacing)
{
    return run("{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g,\"collisions\":%.17g,"
               "\"samples\":%d,\"spacing\":\"%s\"}",
               alpha, beta, nmax, samples, spacing);
}

/* (a − b)/√(sa² + sb²), NaN when undefined. */
static double zscore(double a, double sa, double b, double sb)
{
    double s = sqrt(sa * sa + sb * sb);
    return s > 0 ? (a - b) / s : NAN;
}

/* The MD run's own checks, from its document's "md" object. */
static void md_report(const json_t *d, const char *label)
{
    const json_t *m = json_object_get(d, "md"), *h = json_object_get(m, "homogeneity");
    const json_t *w = json_object_get(d, "average_window");
    double rate = num(m, "collision_rate_over_boltzmann"),
           expect = num(m, "expected_rate_over_boltzmann");
    int homog = json_is_true(json_object_get(h, "homogeneous"));
    /* The diagnostics need a coarse grid of >= 2 cells per side (~64 particles each): with
     * fewer particles the curves are null and the verdict says nothing. */
    const json_t *fc = json_object_get(json_object_get(d, "curves"), "flow_energy_excess");
    int measured = 0;
    for (size_t i = 0; i < json_array_size(fc); i++)
        measured |= json_is_number(json_array_get(fc, i));
    double f_end = json_number_value(json_array_get(fc, json_array_size(fc) - 1));
    printf("  MD %s: box L = %.1f (%.1f mean free paths), chi_CS = %.4f | homogeneity: %s (max "
           "flow-energy excess %.2f, at N_max %.2f; max density variance %.2f; threshold %.0f)\n",
           label, num(m, "box_side"),
           num(m, "box_side") * M_SQRT2 * 6 * num(m, "packing_fraction") * num(m, "chi_cs"),
           num(m, "chi_cs"),
           !measured ? "NOT MEASURED (too few particles for the coarse grid)"
           : homog   ? "homogeneous throughout"
                     : "LOST",
           num(h, "max_flow_energy_excess"), f_end, num(h, "max_density_variance"),
           num(h, "threshold"));
    if (measured && !homog)
        printf("  !! homogeneity lost at N = %.4g: this run's values past it are not those of "
               "a homogeneous state\n",
               num(h, "lost_at_N"));
    printf("     collision rate N/tau_B over the window [%.0f, %.0f] = %.4f, Enskog "
           "chi_CS(1 - a20/16) = %.4f (measured/expected - 1 = %+.2f%%)\n",
           num(w, "from"), num(w, "to"), rate, expect, 100 * (rate / expect - 1));
    printf("     TC collisions %.0f (fraction %.3g), events/collision %.2f, momentum drift "
           "|u|/sqrt(T_t) max %.2g, %.3g collisions/s (%d threads), wall %.1f s\n",
           num(m, "tc_collisions"), num(m, "tc_fraction"), num(m, "events_per_collision"),
           num(d, "momentum_drift"), num(d, "collisions_per_second"), (int)num(d, "threads_used"),
           num(d, "wall_seconds"));
}

/* ---------------------------------------------------------------- (a) evolution */

static void evolution(void)
{
    const double alpha = 0.7, beta = -0.575, phi = 0.01, nmax = 60;
    const int S = 31;
    printf("\n== (a) time evolution, paper Fig. 1: alpha = %g, beta = %g, kappa = 0.4, theta0 = 1, "
           "log grid to N = %g\n"
           "   MD %lld particles x %d replicas at phi = %g | DSMC %lld x %d | GS; "
           "z = (MD - DSMC)/sqrt(se_MD^2 + se_DSMC^2)\n",
           alpha, beta, nmax, (long long)g_md_particles, g_replicas, phi,
           (long long)dsmc_particles, g_replicas);
    fflush(stdout);
    json_t *m = md(alpha, beta, phi, nmax, S, "log"), *d = dsmc(alpha, beta, nmax, S, "log"),
           *t = theory(alpha, beta, nmax, S, "log");
    if (!m || !d || !t) {
        json_decref(m), json_decref(d), json_decref(t);
        return;
    }
    const json_t *mc = json_object_get(m, "curves"), *dc = json_object_get(d, "curves"),
                 *tc = json_object_get(t, "curves");
    int n2 = 0, n3 = 0, npts = 0;
    double zmax = 0;
    const char *zq = "";
    double zN = NAN;
    for (int q = 0; q < RG_NSTATE; q++) {
        const char *name = Q[q].name;
        char k[16];
        snprintf(k, sizeof k, "%s_se", name);
        printf("-- %s\n%9s | %21s | %21s | %9s | %6s | %6s\n", name, "N", "MD +- se",
               "DSMC +- se", "GS", "z", "MD-GS");
        double zsum = 0;
        int zc = 0;
        for (int i = 0; i < S; i++) {
            double x = at(mc, name, (size_t)i), xs = at(mc, k, (size_t)i);
            double y = at(dc, name, (size_t)i), ys = at(dc, k, (size_t)i);
            double g = at(tc, name, (size_t)i), z = zscore(x, xs, y, ys);
            if (isfinite(z) && at(mc, "N", (size_t)i) > 0) {
                npts++;
                n2 += fabs(z) > 2, n3 += fabs(z) > 3;
                zsum += z, zc++;
                if (fabs(z) > fabs(zmax))
                    zmax = z, zq = name, zN = at(mc, "N", (size_t)i);
            }
            if (i % 3 != 0)
                continue; /* a handful of N: every third point of the grid */
            printf("%9.4g | %9.4f +- %8.4f | %9.4f +- %8.4f | %9.4f | %6.2f | %+6.3f\n",
                   at(mc, "N", (size_t)i), x, xs, y, ys, g, z, x - g);
        }
        printf("   mean z over the %d grid points with N > 0: %+.2f\n", zc, zc ? zsum / zc : NAN);
    }
    printf("all %d (N > 0, quantity) points of the grid: |z| > 2 at %d, |z| > 3 at %d; largest "
           "|z| = %.2f (%s at N = %.3g). (Neighbouring points are correlated.)\n",
           npts, n2, n3, fabs(zmax), zq, zN);
    printf("stationary (last half, N >= 30: shorter than 2 GS N_r, see the window note):\n");
    const json_t *ms = json_object_get(m, "stationary"), *mse = json_object_get(m, "stationary_se"),
                 *ds = json_object_get(d, "stationary"), *dse = json_object_get(d, "stationary_se");
    for (int q = 0; q < RG_NSTATE; q++)
        printf("   %-6s MD %8.4f +- %6.4f  DSMC %8.4f +- %6.4f  z = %+5.2f\n", Q[q].name,
               num(ms, Q[q].name), num(mse, Q[q].name), num(ds, Q[q].name), num(dse, Q[q].name),
               zscore(num(ms, Q[q].name), num(mse, Q[q].name), num(ds, Q[q].name),
                      num(dse, Q[q].name)));
    md_report(m, "phi = 0.01");
    printf("  DSMC: %.3g collisions/s, wall %.1f s\n", num(d, "collisions_per_second"),
           num(d, "wall_seconds"));
    json_decref(m), json_decref(d), json_decref(t);
}

/* ---------------------------------------------------------------- (b) tail */

/* One histogram of a document, with the sample size behind it. */
typedef struct {
    const json_t *x, *phi, *se;
    double width, samples; /* bin width; particle snapshots summed (n × R × points) */
} hist;

static hist hist_of(const json_t *doc, const char *xk, const char *pk, const char *wk,
                    int64_t particles)
{
    const json_t *h = json_object_get(doc, "histograms");
    char sek[16];
    snprintf(sek, sizeof sek, "%s_se", pk);
    hist r = {json_object_get(h, xk), json_object_get(h, pk), json_object_get(h, sek),
              num(h, wk), (double)particles * g_replicas * num(h, "points")};
    return r;
}

/* φ averaged over the bins whose centres lie in [x0 − 0.25, x0 + 0.25) (0 past the last
 * non-empty bin), its se (bins' se combined as independent), and the counts behind it. */
static double rebin(const hist *h, double x0, double *se, double *counts)
{
    size_t n = json_array_size(h->x);
    int lo = (int)ceil((x0 - 0.25) / h->width - 0.5), hi = (int)ceil((x0 + 0.25) / h->width - 0.5);
    double s = 0, v = 0;
    for (int i = lo; i < hi; i++) {
        if (i >= 0 && (size_t)i < n) {
            double e = json_number_value(json_array_get(h->se, (size_t)i));
            s += json_number_value(json_array_get(h->phi, (size_t)i));
            v += isfinite(e) ? e * e : 0;
        }
    }
    int k = hi - lo;
    *se = sqrt(v) / k;
    *counts = s / k * 0.5 * h->samples;
    return s / k;
}

/* The Maxwellian 4/√π x² e^{−x²} averaged over [a, b], from its tail integral
 * G(x) = ∫_x^∞ = erfc x + 2x e^{−x²}/√π (two positive terms: no cancellation far out). */
static double maxwell_avg(double a, double b)
{
    double Ga = erfc(a) + 2 / sqrt(M_PI) * a * exp(-a * a);
    double Gb = erfc(b) + 2 / sqrt(M_PI) * b * exp(-b * b);
    return (Ga - Gb) / (b - a);
}

/* A GS marginal (which: 0 φ_c, 1 φ_w) averaged over [a, b] (midpoint rule, 50 points). */
static double gs_avg(const rg_gs_state *s, int which, double a, double b)
{
    double sum = 0;
    for (int i = 0; i < 50; i++) {
        double x = a + (b - a) * (i + 0.5) / 50, pc, pw;
        rg_gs_marginals(s, &x, 1, &pc, &pw);
        sum += which ? pw : pc;
    }
    return sum / 50;
}

static void log_table(const char *var, const hist *hm, const hist *hd, const rg_gs_state *gs,
                      int which, double xmax)
{
    printf("%5s | %20s %9s | %20s %9s | %9s | %9s | %7s %7s\n", var, "ln phi MD +- se", "counts",
           "ln phi DSMC +- se", "counts", "ln Maxw", "ln GS", "MD-Mxw", "DS-Mxw");
    for (double x0 = 0.5; x0 <= xmax + 1e-9; x0 += 0.5) {
        double sm, cm, sd, cd;
        double pm = rebin(hm, x0, &sm, &cm), pd = rebin(hd, x0, &sd, &cd);
        double mx = maxwell_avg(x0 - 0.25, x0 + 0.25), g = gs_avg(gs, which, x0 - 0.25, x0 + 0.25);
        if (pm <= 0 && pd <= 0)
            break;
        char a[40], b[40], c[16];
        if (pm > 0)
            snprintf(a, sizeof a, "%9.3f +- %7.3f", log(pm), sm / pm);
        else
            snprintf(a, sizeof a, "%20s", "(empty)");
        if (pd > 0)
            snprintf(b, sizeof b, "%9.3f +- %7.3f", log(pd), sd / pd);
        else
            snprintf(b, sizeof b, "%20s", "(empty)");
        if (g > 0)
            snprintf(c, sizeof c, "%9.3f", log(g));
        else
            snprintf(c, sizeof c, "%9s", "(<= 0)");
        printf("%5.1f | %20s %9.0f | %20s %9.0f | %9.3f | %9s | %7.2f %7.2f\n", x0, a, cm, b, cd,
               log(mx), c, pm > 0 ? log(pm / mx) : NAN, pd > 0 ? log(pd / mx) : NAN);
    }
}

/* Straight-line (and parabola) fits of ln φ over bins of x ≥ x_from with ≥ 25 counts. */
static void tail_fit(const char *label, const hist *h, double x_from)
{
    size_t n = json_array_size(h->x);
    double *xs = malloc(n * sizeof *xs), *ys = malloc(n * sizeof *ys);
    int m = 0;
    for (size_t i = 0; xs && ys && i < n; i++) {
        double x = json_number_value(json_array_get(h->x, i));
        double y = json_number_value(json_array_get(h->phi, i));
        if (x >= x_from && y * h->width * h->samples >= 25)
            xs[m] = x, ys[m] = log(y), m++;
    }
    if (m >= 5) {
        double cl[3], cq[3];
        double rl = fit(xs, ys, m, 0, cl), rq = fit(xs, ys, m, 1, cq);
        printf("  %-5s w in [%.2f, %.2f] (%d bins of >= 25 counts): ln phi_w = %.3f %+.4f w "
               "(A = %.3f, rms %.3f); parabola %.3f %+.4f w %+.4f w^2 (rms %.3f)\n",
               label, xs[0], xs[m - 1], m, cl[0], cl[1], -cl[1], rl, cq[0], cq[1], cq[2], rq);
    } else {
        printf("  %-5s fewer than 5 tail bins with >= 25 counts\n", label);
    }
    free(xs), free(ys);
}

/* The GS relaxation period of the state (the max over the five; 100 when there is none), the
 * five in *gr and the slowest characteristic time −1/Re(s) in *tau_slow. */
static double gs_nr(double alpha, double beta, rg_gs_relaxation *gr, double *tau_slow)
{
    gr->theta = gr->a20 = gr->a02 = gr->a11 = gr->a00_1 = gr->max = NAN;
    double ts = NAN;
    rg_error err;
    int ok = rg_gs_relaxation_periods(alpha, beta, 0.4, 1.0, gr, &ts, &err) == RG_OK &&
             isfinite(gr->max);
    if (tau_slow)
        *tau_slow = ts;
    return ok ? gr->max : 100;
}

static void tail(void)
{
    const double alpha = 0.9, beta = -0.75, phi = 0.01;
    rg_gs_relaxation gr;
    double nr = gs_nr(alpha, beta, &gr, NULL), nmax = ceil(fmin(800, fmax(60, 3 * nr)));
    int S = (int)nmax + 1; /* a snapshot per collision per particle */
    printf("\n== (b) tail, paper Fig. 4: phi_c and phi_w at alpha = %g, beta = %g, kappa = 0.4\n"
           "   GS N_r = %.1f (theta %.1f, a02 %.1f) -> N_max = %.0f (linear, %d points); MD %lld x "
           "%d at phi = %g | DSMC %lld x %d\n",
           alpha, beta, nr, gr.theta, gr.a02, nmax, S, (long long)g_md_particles, g_replicas, phi,
           (long long)dsmc_particles, g_replicas);
    fflush(stdout);
    json_t *m = md(alpha, beta, phi, nmax, S, "linear"), *d = dsmc(alpha, beta, nmax, S, "linear");
    if (!m || !d) {
        json_decref(m), json_decref(d);
        return;
    }
    rg_gs_state gs;
    rg_error err;
    rg_gs_stationary(alpha, beta, 0.4, &gs, &err);
    const json_t *ms = json_object_get(m, "stationary"), *mse = json_object_get(m, "stationary_se"),
                 *ds = json_object_get(d, "stationary"), *dse = json_object_get(d, "stationary_se");
    const json_t *hm_ = json_object_get(m, "histograms");
    printf("window from N = %.0f (%s), %d snapshots; stationary a02: MD %.4f +- %.4f, DSMC %.4f "
           "+- %.4f (z = %+.2f), GS %.4f; a20: MD %.4f +- %.4f, DSMC %.4f +- %.4f, GS %.4f\n",
           num(hm_, "from"), json_string_value(json_object_get(json_object_get(m, "average_window"),
                                                               "source")),
           (int)num(hm_, "points"), num(ms, "a02"), num(mse, "a02"), num(ds, "a02"),
           num(dse, "a02"),
           zscore(num(ms, "a02"), num(mse, "a02"), num(ds, "a02"), num(dse, "a02")),
           gs.a02, num(ms, "a20"), num(mse, "a20"), num(ds, "a20"), num(dse, "a20"), gs.a20);
    printf("ln phi averaged over bins 0.5 wide around each x (the Maxwellian and GS averaged over "
           "the same interval); counts = particle snapshots in the interval; last two columns "
           "ln(phi/Maxwellian)\n");
    hist wm = hist_of(m, "w", "phi_w", "width_w", g_md_particles),
         wd = hist_of(d, "w", "phi_w", "width_w", dsmc_particles);
    hist cm = hist_of(m, "c", "phi_c", "width_c", g_md_particles),
         cd = hist_of(d, "c", "phi_c", "width_c", dsmc_particles);
    printf("-- phi_w (GS: a02 = %.3f)\n", gs.a02);
    log_table("w", &wm, &wd, &gs, 1, 20);
    printf("-- phi_c (GS: a20 = %.4f)\n", gs.a20);
    log_table("c", &cm, &cd, &gs, 0, 6);
    printf("tail of phi_w, fits of ln phi_w (a Maxwellian tail is 2 ln w - w^2: curvature -1; an "
           "exponential tail is a straight line):\n");
    tail_fit("MD", &wm, 2.5);
    tail_fit("DSMC", &wd, 2.5);
    md_report(m, "phi = 0.01");
    printf("  DSMC: %.3g collisions/s, wall %.1f s\n", num(d, "collisions_per_second"),
           num(d, "wall_seconds"));
    json_decref(m), json_decref(d);
}

/* ---------------------------------------------------------------- (c) peak */

/* The mean of a curve over the grid points in [a, b] (unweighted). */
static double curve_mean(const json_t *doc, const char *k, double a, double b)
{
    const json_t *c = json_object_get(doc, "curves");
    double s = 0;
    int n = 0;
    for (size_t i = 0; i < json_array_size(json_object_get(c, "N")); i++) {
        double N = at(c, "N", i);
        if (N >= a && N <= b)
            s += at(c, k, i), n++;
    }
    return n ? s / n : NAN;
}

static void state_row(const char *label, const json_t *doc)
{
    const json_t *st = json_object_get(doc, "stationary"),
                 *se = json_object_get(doc, "stationary_se");
    printf("%-15s", label);
    for (int q = 0; q < RG_NSTATE; q++)
        printf(" | %8.4f +- %6.4f", num(st, Q[q].name), num(se, Q[q].name));
    const json_t *w = json_object_get(doc, "average_window");
    double from = num(w, "from"), to = num(w, "to"), mid = 0.5 * (from + to);
    printf(" | %4.0f-%4.0f %-6s | a02 halves %.3f %.3f | sim. N_r %s\n", from, to,
           json_string_value(json_object_get(w, "source")), curve_mean(doc, "a02", from, mid),
           curve_mean(doc, "a02", mid, to),
           json_is_true(json_object_get(w, "after_simulated_N_r")) ? "< window" : "NOT < window");
}

/* (A − B)/se of the five stationary values of two documents. */
static void z_row(const char *label, const json_t *A, const json_t *B)
{
    const json_t *a = json_object_get(A, "stationary"), *as = json_object_get(A, "stationary_se"),
                 *b = json_object_get(B, "stationary"), *bs = json_object_get(B, "stationary_se");
    printf("     %s, z per quantity:", label);
    for (int q = 0; q < RG_NSTATE; q++)
        printf(" %s %+.2f", Q[q].name,
               zscore(num(a, Q[q].name), num(as, Q[q].name), num(b, Q[q].name),
                      num(bs, Q[q].name)));
    printf("\n");
}

/* md_nmax caps the MD runs (INFINITY: none). It was needed while the MD kept the centre-of-mass
 * velocity that rounding leaves: it grew as 1/√T_t against the thermal speed and overtook it near
 * N ≈ 400 at (0.9, −0.78). The maintenance now removes it (as the DSMC's does), so no run is
 * capped; with a cap the MD runs average from ln(100) τ_slowest (the slowest GS mode decayed to
 * 1 %) and the DSMC runs both so (like for like) and to 3 GS N_r. */
static void peak(double alpha, double beta, double paper, double dsmc_before,
                 double dsmc_before_se, double md_nmax)
{
    rg_gs_relaxation gr;
    double tau_slow;
    double nr = gs_nr(alpha, beta, &gr, &tau_slow), nmax = ceil(fmin(800, fmax(60, 3 * nr)));
    double mdmax = fmin(nmax, md_nmax), from = -1; /* auto: 2 GS N_r */
    if (mdmax < nmax)
        from = ceil(log(100.0) * tau_slow);
    const int S = 121;
    static const double phis[] = {0.005, 0.02};
    printf("\n== (c) a02 peak at alpha = %g, beta = %g, kappa = 0.4: GS N_r = %.1f (theta %.1f, "
           "a20 %.1f, a02 %.1f, a11 %.1f, a00_1 %.1f), tau_slowest %.1f -> N_max = %.0f\n"
           "   MD %lld x %d at phi = 0.005 and 0.02 | DSMC %lld x %d | GS; linear grids of %d "
           "points\n",
           alpha, beta, nr, gr.theta, gr.a20, gr.a02, gr.a11, gr.a00_1, tau_slow, nmax,
           (long long)g_md_particles, g_replicas, (long long)dsmc_particles, g_replicas, S);
    if (mdmax < nmax)
        printf("   !! MD stops at N = %.0f, not %.0f: MD and the like-for-like DSMC average over "
               "[%.0f, %.0f] (ln(100) tau_slowest), the full DSMC over its own window\n",
               mdmax, nmax, from, mdmax);
    fflush(stdout);
    json_t *m[2];
    for (int i = 0; i < 2; i++)
        m[i] = md_from(alpha, beta, phis[i], mdmax, S, "linear", from);
    json_t *d = dsmc(alpha, beta, nmax, S, "linear");
    json_t *dl = mdmax < nmax ? dsmc_from(alpha, beta, mdmax, S, "linear", from) : NULL;
    json_t *dm = dl ? dl : d; /* the DSMC to compare the MD with */
    rg_gs_state gs;
    rg_error err;
    int have_gs = rg_gs_stationary(alpha, beta, 0.4, &gs, &err) == RG_OK;
    printf("%-15s", "run");
    for (int q = 0; q < RG_NSTATE; q++)
        printf(" | %-18s", Q[q].name);
    printf(" | window      | a02 mean, 1st/2nd half of window\n");
    for (int i = 0; i < 2; i++)
        if (m[i]) {
            char l[32];
            snprintf(l, sizeof l, "MD phi=%g", phis[i]);
            state_row(l, m[i]);
        }
    if (dl)
        state_row("DSMC same win.", dl);
    if (d)
        state_row("DSMC 3 GS N_r", d);
    if (have_gs)
        printf("%-15s | %8.4f %9s | %8.4f %9s | %8.4f %9s | %8.4f %9s | %8.4f\n", "GS", gs.theta,
               "", gs.a20, "", gs.a02, "", gs.a11, "", gs.a00_1);
    double ds = dm ? num(json_object_get(dm, "stationary"), "a02") : NAN,
           dse = dm ? num(json_object_get(dm, "stationary_se"), "a02") : NAN;
    printf("a02: the paper states ~ %.1f (its maximum near this beta) | this project's DSMC before "
           "(brief): %.2f +- %.2f | measured now: DSMC %.4f +- %.4f",
           paper, dsmc_before, dsmc_before_se, num(json_object_get(d, "stationary"), "a02"),
           num(json_object_get(d, "stationary_se"), "a02"));
    if (dl)
        printf(" (same window as MD: %.4f +- %.4f)", ds, dse);
    printf(" | GS %.4f\n", have_gs ? gs.a02 : NAN);
    for (int i = 0; i < 2; i++) {
        if (!m[i])
            continue;
        double x = num(json_object_get(m[i], "stationary"), "a02"),
               xs = num(json_object_get(m[i], "stationary_se"), "a02");
        printf("     MD phi=%-5g a02 = %.4f +- %.4f: MD - DSMC = %+.4f (z = %+.2f), MD - GS = "
               "%+.4f, MD - paper = %+.2f (%.0f se)\n",
               phis[i], x, xs, x - ds, zscore(x, xs, ds, dse), x - gs.a02, x - paper,
               (x - paper) / xs);
    }
    if (m[0] && m[1])
        z_row("MD phi=0.005 - MD phi=0.02", m[0], m[1]);
    for (int i = 0; i < 2 && dm; i++)
        if (m[i]) {
            char l[48];
            snprintf(l, sizeof l, "MD phi=%g - DSMC%s", phis[i], dl ? " (same window)" : "");
            z_row(l, m[i], dm);
        }
    if (dl && d)
        z_row("DSMC same window - DSMC 3 GS N_r", dl, d);
    for (int i = 0; i < 2; i++)
        if (m[i]) {
            char l[32];
            snprintf(l, sizeof l, "phi = %g", phis[i]);
            md_report(m[i], l);
        }
    if (d)
        printf("  DSMC: %.3g collisions/s, wall %.1f s (3 GS N_r)\n",
               num(d, "collisions_per_second"), num(d, "wall_seconds"));
    json_decref(m[0]), json_decref(m[1]), json_decref(d), json_decref(dl);
}

int main(int argc, char **argv)
{
    if (argc > 1)
        g_md_particles = atoll(argv[1]);
    if (argc > 2)
        g_replicas = atoi(argv[2]);
    const char *part = argc > 3 ? argv[3] : "all";
    int all = strcmp(part, "all") == 0;
    if (g_md_particles < 2 || g_replicas < 1 ||
        !(all || strcmp(part, "evolution") == 0 || strcmp(part, "tail") == 0 ||
          strcmp(part, "peak") == 0)) {
        fprintf(stderr, "usage: validate_md [MD_PARTICLES [REPLICAS [all|evolution|tail|peak]]]\n");
        return 2;
    }
    printf("validate_md: MD %lld particles x %d replicas, DSMC %lld x %d, threads %d, part %s\n",
           (long long)g_md_particles, g_replicas, (long long)dsmc_particles, g_replicas, threads,
           part);
    fflush(stdout);
    double t0 = now();
    if (all || strcmp(part, "evolution") == 0) {
        evolution();
        printf("[part evolution done at %.0f s]\n", now() - t0);
        fflush(stdout);
    }
    if (all || strcmp(part, "tail") == 0) {
        tail();
        printf("[part tail done at %.0f s]\n", now() - t0);
        fflush(stdout);
    }
    if (all || strcmp(part, "peak") == 0) {
        peak(0.9, -0.78, 3.0, 1.97, 0.04, INFINITY);
        printf("[peak 0.9 done at %.0f s]\n", now() - t0);
        fflush(stdout);
        peak(0.7, -0.58, 1.5, 1.13, 0.02, INFINITY);
        printf("[part peak done at %.0f s]\n", now() - t0);
    }
    printf("\nvalidate_md: total wall %.0f s\n", now() - t0);
    return 0;
}
