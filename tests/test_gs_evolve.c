/* test_gs_evolve.c — the GS evolution in N (supplement Eqs. evotheta-evob with
 * dN/dtau = 1 - a20/16), its end point, the relaxation periods N_r and the paper's statements
 * about them. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "gs.h"
#include "relax.h"
#include "testlib.h"

#define LEN(a) (sizeof(a) / sizeof((a)[0]))

static double q_of(const rg_gs_state *s, int q)
{
    return q == 0 ? s->theta : q == 1 ? s->a20 : q == 2 ? s->a02 : q == 3 ? s->a11 : s->a00_1;
}

/* A log grid from 0 to Nmax (n points, N[0] = 0). */
static void log_grid(double *N, int n, double Nmax)
{
    N[0] = 0.0;
    for (int i = 1; i < n; i++)
        N[i] = 0.01 * pow(Nmax / 0.01, (double)(i - 1) / (n - 2));
    N[n - 1] = Nmax;
}

static int cancel_now(void *ctx, double f)
{
    (void)f;
    ++*(int *)ctx;
    return 1;
}

int main(void)
{
    rg_gs_work *w = rg_gs_work_alloc();
    if (!CHECK(w != NULL, "workspace"))
        return rg_test_done();
    enum { NG = 120 };
    double N[NG], tau[NG];
    rg_gs_state c[NG];
    rg_error err;

    /* alpha = beta = 1 from the equilibrium Maxwellian: nothing moves (integrated all the way,
     * no stationary shortcut), and tau = N. */
    static const double kappas[] = {0.05, 0.4, 0.5, 2.0 / 3};
    log_grid(N, NG, 1000.0);
    for (size_t k = 0; k < LEN(kappas); k++) {
        CHECK(rg_gs_evolve(w, 1.0, 1.0, kappas[k], 1.0, NULL, 0.0, N, NG, c, tau, NULL, 0, 1,
                           &err) == RG_OK,
              "evolve: %s", err.message);
        double dev = 0.0;
        for (int i = 0; i < NG; i++) {
            dev = fmax(dev, fabs(c[i].theta - 1.0));
            dev = fmax(dev, fmax(fabs(c[i].a20), fabs(c[i].a02)));
            dev = fmax(dev, fmax(fabs(c[i].a11), fabs(c[i].a00_1)));
            dev = fmax(dev, fabs(tau[i] - N[i]) / fmax(1.0, N[i]));
        }
        CHECK(dev < 1e-12, "alpha=beta=1, kappa %g: max deviation from equilibrium %g", kappas[k],
              dev);
    }

    /* The evolution (integrated all the way) ends at the stationary state, and the stationary
     * shortcut of rg_gs_evolve gives the same curves. */
    typedef struct { double alpha, beta, kappa, theta0; } evo_case;
    static const evo_case ends[] = {{0.9, 0.0, 0.4, 1.0},   {0.9, -0.5, 0.4, 1.0},
                                    {0.7, -0.575, 0.4, 1.0}, {0.5, 0.5, 2.0 / 3, 1.0},
                                    {0.0, 1.0, 0.1, 1.0},    {1.0, 0.0, 0.4, 1.0},
                                    {0.9, 0.0, 0.4, 5.0},    {0.8, -0.8, 0.4, 0.2},
                                    {0.9, -0.99, 0.4, 1.0}}; /* stiff: msbdf */
    for (size_t i = 0; i < LEN(ends); i++) {
        const evo_case *e = &ends[i];
        rg_gs_state s, c2[NG];
        double re[RG_GS_DIM], im[RG_GS_DIM], tau2[NG];
        if (!CHECK(rg_gs_stationary_work(w, e->alpha, e->beta, e->kappa, &s, &err) == RG_OK &&
                       rg_gs_eigenvalues(w, e->alpha, e->beta, e->kappa, &s, re, im, &err) ==
                           RG_OK,
                   "%s", err.message))
            continue;
        double Nend = fmax(200.0, 40.0 * (-1.0 / re[0]));
        log_grid(N, NG, Nend);
        double ts = -1.0 / re[0];
        CHECK(rg_gs_evolve(w, e->alpha, e->beta, e->kappa, e->theta0, NULL, ts, N, NG, c, tau,
                           NULL, 0, 1, &err) == RG_OK,
              "evolve: %s", err.message);
        CHECK(rg_gs_evolve(w, e->alpha, e->beta, e->kappa, e->theta0, &s, ts, N, NG, c2, tau2,
                           NULL, 0, 1, &err) == RG_OK,
              "evolve (shortcut): %s", err.message);
        const rg_gs_state *f = &c[NG - 1];
        CHECK(fabs(f->theta / s.theta - 1.0) < 1e-8 && fabs(f->a20 - s.a20) < 1e-8 &&
                  fabs(f->a02 - s.a02) < 1e-8 && fabs(f->a11 - s.a11) < 1e-8 &&
                  fabs(f->a00_1 - s.a00_1) < 1e-8,
              "(%g, %g, %g, theta0 %g): end (%.10g %.6g %.6g %.6g %.6g) vs stationary "
              "(%.10g %.6g %.6g %.6g %.6g)",
              e->alpha, e->beta, e->kappa, e->theta0, f->theta, f->a20, f->a02, f->a11, f->a00_1,
              s.theta, s.a20, s.a02, s.a11, s.a00_1);
        double dmax = 0.0;
        for (int j = 0; j < NG; j++)
            for (int q = 0; q < 5; q++)
                dmax = fmax(dmax, fabs(q_of(&c[j], q) - q_of(&c2[j], q)) /
                                      (q == 0 ? s.theta : 1.0));
        CHECK(dmax < 1e-9, "shortcut curves differ by %g", dmax);
        CHECK(fabs(tau2[NG - 1] / tau[NG - 1] - 1.0) < 1e-9, "shortcut tau %.12g vs %.12g",
              tau2[NG - 1], tau[NG - 1]);
        CHECK_NEAR(c[0].theta, e->theta0, 1e-15, "starts at theta0");
        /* tau: the GS time; at late times dtau/dN = 1/(1 - a20/16). */
        double slope = (tau[NG - 1] - tau[NG - 2]) / (N[NG - 1] - N[NG - 2]);
        CHECK_NEAR(slope, 1.0 / (1.0 - s.a20 / 16.0), 1e-9, "dtau/dN at the stationary state");
    }

    /* Stiff case (alpha 0.9, beta -0.98, -1/Re(s) ~ 1300): the implicit BDF and rk8pd give the
     * same curves, and the same N_r. */
    {
        rg_gs_state s, cr[NG], cb[NG];
        double re[RG_GS_DIM], im[RG_GS_DIM];
        rg_gs_stationary_work(w, 0.9, -0.98, 0.4, &s, &err);
        rg_gs_eigenvalues(w, 0.9, -0.98, 0.4, &s, re, im, &err);
        double ts = -1.0 / re[0];
        log_grid(N, NG, 5000.0);
        CHECK(rg_gs_evolve(w, 0.9, -0.98, 0.4, 1.0, NULL, 0.0, N, NG, cr, NULL, NULL, 0, 1,
                           &err) == RG_OK &&
                  rg_gs_evolve(w, 0.9, -0.98, 0.4, 1.0, NULL, ts, N, NG, cb, NULL, NULL, 0, 1,
                               &err) == RG_OK,
              "evolve: %s", err.message);
        double d = 0.0;
        for (int j = 0; j < NG; j++)
            for (int q = 0; q < 5; q++)
                d = fmax(d, fabs(q_of(&cr[j], q) - q_of(&cb[j], q)) / (q == 0 ? cr[j].theta : 1.0));
        CHECK(d < 1e-7, "msbdf vs rk8pd: max difference %g", d);
        rg_gs_relaxation nb, nk;
        CHECK(rg_gs_relax(w, 0.9, -0.98, 0.4, 1.0, &s, ts, &nb, NULL, 0, 1, &err) == RG_OK,
              "relax (msbdf): %s", err.message);
        /* tau_slowest under the stiff threshold (150) selects rk8pd; 4x that for the stop rule. */
        CHECK(rg_gs_relax(w, 0.9, -0.98, 0.4, 1.0, &s, 149.0, &nk, NULL, 0, 1, &err) == RG_OK,
              "relax (rk8pd): %s", err.message);
        CHECK(fabs(nb.max / nk.max - 1.0) < 1e-6 && fabs(nb.a02 / nk.a02 - 1.0) < 1e-6,
              "N_r msbdf %.10g vs rk8pd %.10g", nb.max, nk.max);
    }

    /* The slowest eigenvalue is the late decay rate of the deviations (alpha 0.9, beta 0: all
     * eigenvalues real). */
    {
        rg_gs_state s;
        double re[RG_GS_DIM], im[RG_GS_DIM];
        rg_gs_stationary_work(w, 0.9, 0.0, 0.4, &s, &err);
        rg_gs_eigenvalues(w, 0.9, 0.0, 0.4, &s, re, im, &err);
        double Nq[3] = {0.0, 40.0, 60.0};
        rg_gs_state cq[3];
        rg_gs_evolve(w, 0.9, 0.0, 0.4, 1.0, NULL, 0.0, Nq, 3, cq, NULL, NULL, 0, 1, &err);
        double rate = log(fabs(cq[2].a02 - s.a02) / fabs(cq[1].a02 - s.a02)) / 20.0;
        CHECK(fabs(rate / re[0] - 1.0) < 1e-3, "late decay rate %g vs slowest eigenvalue %g", rate,
              re[0]);
        CHECK(fabs(im[0]) == 0.0, "slowest eigenvalue real at beta 0");
    }

    /* N_r refined inside the last violating step agrees with rg_relaxation_period on a fine
     * uniform grid (spacing 0.005). */
    {
        enum { NF = 12001 };
        double *Nf = malloc(NF * sizeof *Nf), *X = malloc(NF * sizeof *X);
        rg_gs_state *cf = malloc(NF * sizeof *cf);
        if (CHECK(Nf && X && cf, "alloc")) {
            for (int i = 0; i < NF; i++)
                Nf[i] = 0.005 * i;
            static const double bs[] = {0.0, -0.5};
            for (size_t b = 0; b < LEN(bs); b++) {
                rg_gs_state s;
                double re[RG_GS_DIM], im[RG_GS_DIM];
                rg_gs_relaxation nr;
                rg_gs_stationary_work(w, 0.9, bs[b], 0.4, &s, &err);
                rg_gs_eigenvalues(w, 0.9, bs[b], 0.4, &s, re, im, &err);
                CHECK(rg_gs_relax(w, 0.9, bs[b], 0.4, 1.0, &s, -1.0 / re[0], &nr, NULL, 0, 1,
                                  &err) == RG_OK,
                      "relax: %s", err.message);
                rg_gs_evolve(w, 0.9, bs[b], 0.4, 1.0, NULL, 0.0, Nf, NF, cf, NULL, NULL, 0, 1,
                             &err);
                double got[5] = {nr.theta, nr.a20, nr.a02, nr.a11, nr.a00_1};
                for (int q = 0; q < 5; q++) {
                    for (int i = 0; i < NF; i++)
                        X[i] = q_of(&cf[i], q);
                    double fine = rg_relaxation_period(Nf, X, NF, q_of(&s, q), RG_RELAX_TOL);
                    CHECK(fabs(fine - got[q]) < 0.005, "beta %g quantity %d: N_r %.6g vs fine grid "
                          "%.6g", bs[b], q, got[q], fine);
                }
            }
        }
        free(Nf);
        free(X);
        free(cf);
    }

    /* The paper: N_r ~ 10 (between 5 and 15) at beta = 0 whatever alpha (Fig. 2 inset). */
    for (int i = 0; i <= 10; i++) {
        double al = 0.1 * i, tau_s;
        rg_gs_relaxation nr;
        rg_status st = rg_gs_relaxation_periods(al, 0.0, 0.4, 1.0, &nr, &tau_s, &err);
        if (!CHECK(st == RG_OK, "alpha %g: %s", al, err.message))
            continue;
        printf("beta 0, alpha %.1f: N_r %.3f (theta %.3f a20 %.3f a02 %.3f a11 %.3f a00 %.3f), "
               "-1/Re(s) %.3f\n",
               al, nr.max, nr.theta, nr.a20, nr.a02, nr.a11, nr.a00_1, tau_s);
        CHECK(nr.max > 5.0 && nr.max < 15.0, "alpha %g, beta 0: N_r = %g not in (5, 15)", al,
              nr.max);
        double all[5] = {nr.theta, nr.a20, nr.a02, nr.a11, nr.a00_1}, mx = -1.0;
        for (int q = 0; q < 5; q++)
            if (!isnan(all[q]))
                mx = fmax(mx, all[q]);
        CHECK(mx == nr.max, "max is the maximum of the five");
    }

    /* The paper: N_r grows dramatically as beta -> -1, past 10^3 collisions per particle at
     * alpha = 0.9 (Fig. 2); -1/Re(s) grows with it (supplement Fig. 0A a). */
    {
        static const double bs[] = {0.0, -0.5, -0.9, -0.99};
        double prev = 0.0, prev_tau = 0.0;
        for (size_t b = 0; b < LEN(bs); b++) {
            double tau_s;
            rg_gs_relaxation nr;
            if (!CHECK(rg_gs_relaxation_periods(0.9, bs[b], 0.4, 1.0, &nr, &tau_s, &err) == RG_OK,
                       "%s", err.message))
                continue;
            printf("alpha 0.9, beta %g: N_r %.4g, -1/Re(s) %.4g\n", bs[b], nr.max, tau_s);
            CHECK(nr.max > prev && tau_s > prev_tau, "N_r and -1/Re(s) grow as beta decreases");
            prev = nr.max;
            prev_tau = tau_s;
        }
        CHECK(prev > 1e3, "alpha 0.9, beta -0.99: N_r = %g > 10^3", prev);
    }

    /* Smooth spheres (beta = -1): the cumulants relax, theta does not. For each (alpha, kappa):
     * the evolution integrated all the way ends at the stationary cumulants, the stationary
     * shortcut gives the same curves, a02 stays 0, ln theta grows at the constant late rate
     * (2/3) mu20/(1 - a20/16) per collision; N_r is a20's alone, tau_slowest infinite. */
    {
        typedef struct { double alpha, kappa, theta0; } sm_case;
        static const sm_case sm[] = {{0.9, 0.4, 1.0}, {0.7, 0.1, 1.0}, {0.0, 2.0 / 3, 1.0},
                                     {0.5, 0.4, 1e-3}, {0.99, 0.05, 50.0}};
        for (size_t i = 0; i < LEN(sm); i++) {
            const sm_case *e = &sm[i];
            rg_gs_state s, c2[NG];
            double re[RG_GS_DIM], im[RG_GS_DIM], tau2[NG], lt[NG], lt2[NG];
            if (!CHECK(rg_gs_stationary_work(w, e->alpha, -1.0, e->kappa, &s, &err) == RG_OK &&
                           rg_gs_eigenvalues(w, e->alpha, -1.0, e->kappa, &s, re, im, &err) ==
                               RG_OK,
                       "smooth: %s", err.message))
                continue;
            log_grid(N, NG, 200.0);
            CHECK(rg_gs_evolve_ln(w, e->alpha, -1.0, e->kappa, e->theta0, NULL, 0.0, N, NG, c,
                                  tau, lt, NULL, 0, 1, &err) == RG_OK &&
                      rg_gs_evolve_ln(w, e->alpha, -1.0, e->kappa, e->theta0, &s, INFINITY, N, NG,
                                      c2, tau2, lt2, NULL, 0, 1, &err) == RG_OK,
                  "smooth evolve: %s", err.message);
            const rg_gs_state *f = &c[NG - 1];
            CHECK(fabs(f->a20 - s.a20) < 1e-10 && fabs(f->a11) < 1e-12 && fabs(f->a00_1) < 1e-12,
                  "smooth (%g, %g): ends at a20 %.12g a11 %g a00_1 %g vs %.12g", e->alpha,
                  e->kappa, f->a20, f->a11, f->a00_1, s.a20);
            double d = 0.0, a02max = 0.0;
            for (int j = 0; j < NG; j++) {
                a02max = fmax(a02max, fabs(c[j].a02));
                for (int q = 1; q < 5; q++)
                    d = fmax(d, fabs(q_of(&c[j], q) - q_of(&c2[j], q)));
                d = fmax(d, fabs(lt[j] - lt2[j]) / fmax(1.0, fabs(lt[j])));
                CHECK(c[j].theta == exp(lt[j]), "theta = exp(ln theta)");
            }
            CHECK(a02max == 0.0, "smooth: a02 stays 0 (max %g)", a02max);
            CHECK(d < 1e-9, "smooth: shortcut curves differ by %g", d);
            CHECK_NEAR(lt[0], log(e->theta0), 1e-15, "ln theta starts at ln theta0");
            double M = 1.0 - e->alpha * e->alpha;
            double slope = (lt[NG - 1] - lt[NG - 2]) / (N[NG - 1] - N[NG - 2]);
            CHECK_NEAR(slope, 2.0 / 3 * M * (1.0 + 3.0 * s.a20 / 16.0) / (1.0 - s.a20 / 16.0),
                       1e-9, "smooth: d ln theta/dN");
            double tau_s;
            rg_gs_relaxation nr;
            if (CHECK(rg_gs_relaxation_periods(e->alpha, -1.0, e->kappa, e->theta0, &nr, &tau_s,
                                               &err) == RG_OK,
                      "smooth N_r: %s", err.message)) {
                CHECK(isnan(nr.theta) && isnan(nr.a02) && isnan(nr.a11) && isnan(nr.a00_1),
                      "smooth: N_r of theta and the zero cumulants undefined");
                CHECK(nr.a20 > 0.0 && nr.a20 < 10.0 && nr.max == nr.a20,
                      "smooth: N_r max = N_r a20 = %g", nr.a20);
                CHECK(isinf(tau_s) && tau_s > 0, "smooth: tau_slowest infinite");
                /* N_r of a20 against a fine uniform grid. */
                enum { NF = 2001 };
                double Nf[NF], X[NF];
                static rg_gs_state cf[NF];
                for (int j = 0; j < NF; j++)
                    Nf[j] = 0.01 * j;
                rg_gs_evolve(w, e->alpha, -1.0, e->kappa, e->theta0, NULL, 0.0, Nf, NF, cf, NULL,
                             NULL, 0, 1, &err);
                for (int j = 0; j < NF; j++)
                    X[j] = cf[j].a20;
                double fine = rg_relaxation_period(Nf, X, NF, s.a20, RG_RELAX_TOL);
                CHECK(fabs(fine - nr.a20) < 0.01, "smooth N_r a20 %.6g vs fine grid %.6g", nr.a20,
                      fine);
            }
        }
        /* To N = 1e8: nothing overflows but theta itself (exp(ln theta) past ~709.78), which is
         * +inf there while ln theta stays exact; the cumulants stay at their fixed point. */
        double Nl[4] = {0.0, 1e3, 1e6, 1e8}, ltl[4];
        rg_gs_state s, cl[4];
        rg_gs_stationary_work(w, 0.9, -1.0, 0.4, &s, &err);
        CHECK(rg_gs_evolve_ln(w, 0.9, -1.0, 0.4, 1.0, &s, INFINITY, Nl, 4, cl, NULL, ltl, NULL, 0,
                              1, &err) == RG_OK,
              "smooth to 1e8: %s", err.message);
        double rate = 2.0 / 3 * 0.19 * (1.0 + 3.0 * s.a20 / 16.0) / (1.0 - s.a20 / 16.0);
        CHECK(isfinite(cl[1].theta) && isinf(cl[3].theta) && isfinite(ltl[3]),
              "theta finite at 1e3, +inf at 1e8; ln theta finite (%g)", ltl[3]);
        CHECK(fabs((ltl[3] - ltl[2]) / (Nl[3] - Nl[2]) / rate - 1.0) < 1e-12,
              "ln theta grows at the constant rate to 1e8");
        CHECK(cl[3].a20 == cl[2].a20 && cl[3].a02 == 0.0, "cumulants fixed");
    }

    /* beta -> -1+: on a fixed horizon (N <= 30) the evolution tends to the smooth one, linearly
     * in 1 + beta (alpha 0.9, kappa 0.4). It does not do so uniformly in N: the stationary
     * state of beta = -1 + eps is another state (test_gs_stationary), reached after
     * ~1/eps collisions. */
    {
        enum { NC = 61 };
        double Nc[NC], l0[NC], l1[NC];
        rg_gs_state c0[NC], c1[NC];
        for (int j = 0; j < NC; j++)
            Nc[j] = 0.5 * j;
        rg_gs_evolve_ln(w, 0.9, -1.0, 0.4, 1.0, NULL, 0.0, Nc, NC, c0, NULL, l0, NULL, 0, 1,
                        &err);
        static const double eps[] = {1e-4, 1e-6};
        double dev[2];
        for (int k = 0; k < 2; k++) {
            CHECK(rg_gs_evolve_ln(w, 0.9, -1.0 + eps[k], 0.4, 1.0, NULL, 0.0, Nc, NC, c1, NULL,
                                  l1, NULL, 0, 1, &err) == RG_OK,
                  "%s", err.message);
            double d = 0.0;
            for (int j = 0; j < NC; j++) {
                for (int q = 1; q < 5; q++)
                    d = fmax(d, fabs(q_of(&c0[j], q) - q_of(&c1[j], q)));
                d = fmax(d, fabs(l0[j] - l1[j]) / fmax(1.0, fabs(l0[j])));
            }
            dev[k] = d;
        }
        printf("beta = -1 + 1e-4 / 1e-6 vs smooth, N <= 30: max deviation %.3g / %.3g\n", dev[0],
               dev[1]);
        CHECK(dev[0] < 1e-3 && dev[1] < dev[0] / 50.0,
              "continuity at beta -> -1 on a fixed horizon: %g, %g", dev[0], dev[1]);
    }
    /* One long grid interval (N = 0 to 1e8, nearly smooth spheres) is still cancellable. */
    {
        int calls = 0;
        rg_hooks h = {.progress = cancel_now, .ctx = &calls};
        double Nl[2] = {0.0, 1e8};
        rg_gs_state cl[2];
        CHECK(rg_gs_evolve(w, 0.9, -0.9999, 0.4, 1.0, NULL, 0.0, Nl, 2, cl, NULL, &h, 0, 1,
                           &err) == RG_ECANCELLED &&
                  calls == 1,
              "long interval cancelled (%d calls)", calls);
    }
    rg_gs_work_free(w);
    return rg_test_done();
}
