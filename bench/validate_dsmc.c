/* validate_dsmc.c — the paper's DSMC cases beside the GS theory (minutes; not part of make test).
 *
 *   build/validate_dsmc [particles] [replicas] [part]
 *     particles  per replica (default 100000), replicas (default 4),
 *     part       all (default) | evolution | beta | peak | relax | tail
 *
 * Prints, for uniform spheres (κ = 2/5) from the Maxwellian with θ0 = 1:
 *  evolution  θ and the four cumulants vs N at (α, β) = (0.7, −0.575) (paper Fig. 1) and
 *             (0.9, −0.5) (supplement Fig. 1A), DSMC ± se beside GS;
 *  beta       stationary values vs β at α = 0.9 and 0.7 (paper Fig. 3), DSMC ± se beside GS;
 *  peak       a02 around its maximum (paper: ≈ 3 near β ≈ −0.78 at α = 0.9, ≈ 1.5 near
 *             β ≈ −0.58 at α = 0.7);
 *  relax      simulated N_r at β = 0 (paper Fig. 2: N_r ≈ 10), α = 0.9 and 0.7, with GS N_r;
 *  tail       φ_w at α = 0.9, β = −0.75 (paper Fig. 4) on a log scale, with fits of ln φ_w in the
 *             tail to a line (exponential, φ_w ~ exp(−A w)) and to a parabola (Gaussian-like).
 * Every DSMC run is an ordinary job through rg_job_run (window chosen automatically from the GS
 * N_r), so what this prints is what the service returns. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gs.h"
#include "job.h"
#include "quantity.h"
#include "bench_util.h"

static int64_t g_particles = 100000;
static int g_replicas = 4;

/* The state's five, by their names in the quantity table. */
#define Q rg_quantities

static json_t *dsmc(double alpha, double beta, double nmax, int samples, const char *spacing)
{
    return run("{\"kind\":\"dsmc\",\"alpha\":%.17g,\"beta\":%.17g,\"particles\":%lld,"
               "\"replicas\":%d,\"collisions\":%.17g,\"samples\":%d,\"spacing\":\"%s\",\"seed\":1}",
               alpha, beta, (long long)g_particles, g_replicas, nmax, samples, spacing);
}

static json_t *theory(double alpha, double beta, double nmax, int samples, const char *spacing)
{
    return run("{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g,\"collisions\":%.17g,"
               "\"samples\":%d,\"spacing\":\"%s\"}",
               alpha, beta, nmax, samples, spacing);
}

static void evolution(double alpha, double beta, double nmax)
{
    const int S = 31;
    json_t *d = dsmc(alpha, beta, nmax, S, "log"), *t = theory(alpha, beta, nmax, S, "log");
    if (!d || !t)
        return;
    printf("\n== time evolution, alpha = %g, beta = %g (n = %lld, R = %d): DSMC +- se | GS\n",
           alpha, beta, (long long)g_particles, g_replicas);
    printf("%8s", "N");
    for (int q = 0; q < RG_NSTATE; q++)
        printf(" | %-27s", Q[q].name);
    printf("\n");
    const json_t *dc = json_object_get(d, "curves"), *tc = json_object_get(t, "curves");
    for (int i = 0; i < S; i++) {
        if (i > 0 && i % 2 == 1 && i != S - 1)
            continue; /* every other point */
        printf("%8.3g", at(dc, "N", (size_t)i));
        for (int q = 0; q < RG_NSTATE; q++) {
            char k[16];
            snprintf(k, sizeof k, "%s_se", Q[q].name);
            printf(" | %8.4f +- %6.4f %8.4f", at(dc, Q[q].name, (size_t)i), at(dc, k, (size_t)i),
                   at(tc, Q[q].name, (size_t)i));
        }
        printf("\n");
    }
    printf("collisions/s %.3g, wall %.1f s\n", num(d, "collisions_per_second"),
           num(d, "wall_seconds"));
    json_decref(d), json_decref(t);
}

/* One stationary point: returns the DSMC document (caller frees) and prints a row. */
static json_t *stationary_row(double alpha, double beta)
{
    rg_gs_relaxation gr;
    double ts;
    rg_error err;
    double nr = rg_gs_relaxation_periods(alpha, beta, 0.4, 1.0, &gr, &ts, &err) == RG_OK &&
                        isfinite(gr.max)
                    ? gr.max
                    : 100;
    double nmax = fmin(800, fmax(60, 3 * nr));
    json_t *d = dsmc(alpha, beta, nmax, 120, "linear");
    json_t *t = theory(alpha, beta, 10, 2, "linear");
    if (!d || !t)
        return d;
    const json_t *st = json_object_get(d, "stationary"), *se = json_object_get(d, "stationary_se");
    const json_t *gs = json_object_get(t, "stationary");
    printf("%6.3f", beta);
    for (int q = 0; q < RG_NSTATE; q++)
        printf(" | %8.4f +- %6.4f %8.4f", num(st, Q[q].name), num(se, Q[q].name), num(gs, Q[q].name));
    const json_t *w = json_object_get(d, "average_window");
    printf(" | %5.0f-%4.0f %s\n", num(w, "from"), num(w, "to"),
           json_string_value(json_object_get(w, "source")));
    json_decref(t);
    return d;
}

static void beta_scan(double alpha, const double *betas, int nb, const char *title)
{
    printf("\n== %s, alpha = %g (n = %lld, R = %d): DSMC +- se | GS\n", title, alpha,
           (long long)g_particles, g_replicas);
    printf("%6s", "beta");
    for (int q = 0; q < RG_NSTATE; q++)
        printf(" | %-27s", Q[q].name);
    printf(" | window\n");
    double best = -INFINITY, bbest = NAN;
    for (int i = 0; i < nb; i++) {
        json_t *d = stationary_row(alpha, betas[i]);
        double a02 = num(json_object_get(d, "stationary"), "a02");
        if (a02 > best)
            best = a02, bbest = betas[i];
        json_decref(d);
    }
    printf("largest DSMC a02 in this scan: %.3f at beta = %.3f\n", best, bbest);
}

static void relax_beta0(double alpha)
{
    json_t *d = dsmc(alpha, 0.0, 60, 200, "linear");
    if (!d)
        return;
    const json_t *r = json_object_get(d, "relaxation");
    const json_t *nr = json_object_get(r, "N_r"), *gs = json_object_get(r, "gs_N_r"),
                 *noise = json_object_get(r, "relative_noise");
    printf("\n== N_r at beta = 0, alpha = %g (n = %lld, R = %d; 5%% rule on replica means)\n",
           alpha, (long long)g_particles, g_replicas);
    for (int q = 0; q < RG_NSTATE; q++)
        printf("  %-6s DSMC N_r %7.2f (curve noise %.3f of X_s)   GS N_r %7.2f\n", Q[q].name,
               num(nr, Q[q].name), num(noise, Q[q].name), num(gs, Q[q].name));
    printf("  max    DSMC %7.2f (resolved quantities only: %.2f)   GS %7.2f\n", num(nr, "max"),
           num(nr, "max_resolved"), num(gs, "max"));
    const json_t *m = json_object_get(r, "N_r_moments");
    printf("  sixth/eighth moments N_r: c6 %.2f w6 %.2f c8 %.2f w8 %.2f\n", num(m, "c6"),
           num(m, "w6"), num(m, "c8"), num(m, "w8"));
    json_decref(d);
}

static void tail(void)
{
    const double alpha = 0.9, beta = -0.75;
    json_t *d = dsmc(alpha, beta, 400, 200, "linear");
    if (!d)
        return;
    const json_t *h = json_object_get(d, "histograms");
    const json_t *w = json_object_get(h, "w"), *pw = json_object_get(h, "phi_w"),
                 *pws = json_object_get(h, "phi_w_se");
    const json_t *pc = json_object_get(h, "phi_c");
    double a02 = num(json_object_get(d, "stationary"), "a02");
    rg_gs_state gs;
    rg_error err;
    rg_gs_stationary(alpha, beta, 0.4, &gs, &err);
    rg_gs_state emp = gs;
    emp.a02 = a02;
    size_t n = json_array_size(w);
    printf("\n== phi_w at alpha = 0.9, beta = -0.75 (n = %lld, R = %d; window from N = %.0f, %d "
           "output points); DSMC a02 = %.3f, GS a02 = %.3f\n",
           (long long)g_particles, g_replicas, num(h, "from"), (int)num(h, "points"), a02,
           gs.a02);
    printf("%6s %12s %10s %12s %12s %12s %12s\n", "w", "phi_w", "se", "Maxwell", "GS(a02_GS)",
           "GS(a02_DSMC)", "phi_c");
    double xs[400], ys[400];
    int m = 0;
    for (size_t i = 0; i < n; i++) {
        double x = json_number_value(json_array_get(w, i));
        double y = json_number_value(json_array_get(pw, i));
        double s = json_number_value(json_array_get(pws, i));
        double pm = 4 / sqrt(M_PI) * x * x * exp(-x * x), g1, g2, c1, c2;
        rg_gs_marginals(&gs, &x, 1, &c1, &g1);
        rg_gs_marginals(&emp, &x, 1, &c2, &g2);
        double yc = i < json_array_size(pc) ? json_number_value(json_array_get(pc, i)) : 0;
        if (i % 5 == 2)
            printf("%6.3f %12.4e %10.2e %12.4e %12.4e %12.4e %12.4e\n", x, y, s, pm, g1, g2, yc);
        /* the tail: beyond the maximum region, where the bin holds >= ~25 counts */
        double counts = y * num(h, "width_w") * (double)g_particles * g_replicas * num(h, "points");
        if (x >= 2.5 && counts >= 25 && m < 400)
            xs[m] = x, ys[m] = log(y), m++;
    }
    if (m >= 5) {
        double cl[3], cq[3];
        double rl = fit(xs, ys, m, 0, cl), rq = fit(xs, ys, m, 1, cq);
        printf("tail fit over w in [%.2f, %.2f] (%d bins, each >= 25 counts):\n", xs[0],
               xs[m - 1], m);
        printf("  ln phi_w = %.3f %+.4f w            (exponential: A = %.3f), rms residual %.3f\n",
               cl[0], cl[1], -cl[1], rl);
        printf("  ln phi_w = %.3f %+.4f w %+.4f w^2  rms residual %.3f\n", cq[0], cq[1], cq[2],
               rq);
        printf("  (a Maxwellian tail: ln phi = const + 2 ln w - w^2, curvature -1)\n");
        static const double edges[] = {2.5, 4, 6, 9, 12};
        printf("  local exponential rate A = -d ln phi_w/dw:");
        for (int e = 0; e < 4; e++) {
            int lo = 0, hi = 0;
            while (lo < m && xs[lo] < edges[e])
                lo++;
            hi = lo;
            while (hi < m && xs[hi] < edges[e + 1])
                hi++;
            if (hi - lo >= 3) {
                double c[3];
                fit(xs + lo, ys + lo, hi - lo, 0, c);
                printf("  [%g,%g): %.3f", edges[e], edges[e + 1], -c[1]);
            }
        }
        printf("\n");
    }
    json_decref(d);
}

int main(int argc, char **argv)
{
    if (argc > 1)
        g_particles = atoll(argv[1]);
    if (argc > 2)
        g_replicas = atoi(argv[2]);
    if (g_particles < 2 || g_replicas < 1) {
        fprintf(stderr, "usage: validate_dsmc [PARTICLES [REPLICAS [all|evolution|beta|peak|"
                        "relax|tail]]]\n");
        return 2;
    }
    const char *part = argc > 3 ? argv[3] : "all";
    int all = strcmp(part, "all") == 0;
    if (all || strcmp(part, "evolution") == 0) {
        evolution(0.7, -0.575, 200);
        evolution(0.9, -0.5, 200);
    }
    if (all || strcmp(part, "beta") == 0) {
        static const double betas[] = {-0.9, -0.75, -0.5, -0.25, 0, 0.25, 0.5, 0.75, 1};
        beta_scan(0.9, betas, 9, "stationary values vs beta");
        beta_scan(0.7, betas, 9, "stationary values vs beta");
    }
    if (all || strcmp(part, "peak") == 0) {
        static const double b9[] = {-0.84, -0.81, -0.78, -0.75, -0.72};
        static const double b7[] = {-0.64, -0.61, -0.58, -0.55, -0.52};
        beta_scan(0.9, b9, 5, "a02 maximum (paper: ~3 near beta = -0.78)");
        beta_scan(0.7, b7, 5, "a02 maximum (paper: ~1.5 near beta = -0.58)");
    }
    if (all || strcmp(part, "relax") == 0) {
        relax_beta0(0.9);
        relax_beta0(0.7);
    }
    if (all || strcmp(part, "tail") == 0)
        tail();
    return 0;
}
