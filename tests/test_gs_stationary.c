/* test_gs_stationary.c — the stationary state (roots of supplement Eqs. evotheta-evob), its
 * linear stability, the paper's statement on the maximum of a02, and the GS marginals. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_integration.h>

#include "gs.h"
#include "testlib.h"

static const double alphas[] = {0.0, 0.3, 0.5, 0.7, 0.9, 1.0};
static const double betas[] = {-0.99, -0.9, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0};
static const double kappas[] = {0.1, 0.4, 2.0 / 3};
#define LEN(a) (sizeof(a) / sizeof((a)[0]))

typedef struct { const rg_gs_state *s; int power, which; } mom_ctx;

static double marginal_moment(double x, void *p)
{
    const mom_ctx *m = p;
    double phi_c, phi_w;
    rg_gs_marginals(m->s, &x, 1, &phi_c, &phi_w);
    return pow(x, m->power) * (m->which ? phi_w : phi_c);
}

int main(void)
{
    rg_gs_work *w = rg_gs_work_alloc();
    if (!CHECK(w != NULL, "workspace"))
        return rg_test_done();

    /* Every (alpha, beta, kappa) of the grid: a physical root near the Maxwellian estimate with
     * all five residuals < 1e-10, and every eigenvalue with Re < 0. */
    int worst_printed = 0;
    for (size_t i = 0; i < LEN(alphas); i++)
        for (size_t j = 0; j < LEN(betas); j++)
            for (size_t k = 0; k < LEN(kappas); k++) {
                double al = alphas[i], be = betas[j], ka = kappas[k];
                rg_gs_state s;
                rg_error err;
                rg_status st = rg_gs_stationary_work(w, al, be, ka, &s, &err);
                if (!CHECK(st == RG_OK, "stationary(%g, %g, %g): %s", al, be, ka, err.message))
                    continue;
                double f[RG_GS_DIM], r = 0.0;
                rg_gs_rhs(al, be, ka, &s, f);
                for (int q = 0; q < RG_GS_DIM; q++)
                    r = fmax(r, fabs(f[q]));
                CHECK(r < 1e-10, "residual %g at (%g, %g, %g)", r, al, be, ka);
                double tm = rg_gs_theta_maxwell(al, be, ka);
                CHECK(s.theta > tm / 1.5 && s.theta < tm * 1.5,
                      "theta %g near the Maxwellian %g at (%g, %g, %g)", s.theta, tm, al, be, ka);
                double re[RG_GS_DIM], im[RG_GS_DIM];
                st = rg_gs_eigenvalues(w, al, be, ka, &s, re, im, &err);
                if (!CHECK(st == RG_OK, "eigenvalues: %s", err.message))
                    continue;
                for (int q = 0; q < RG_GS_DIM; q++)
                    CHECK(re[q] < 0.0, "eigenvalue %d Re = %g >= 0 at (%g, %g, %g)", q, re[q], al,
                          be, ka);
                for (int q = 1; q < RG_GS_DIM; q++)
                    CHECK(re[q] <= re[q - 1], "eigenvalues sorted slowest first");
                if (!worst_printed && al == 0.9 && be == 0.0 && ka == 0.4) {
                    printf("alpha 0.9 beta 0: theta %.10g a20 %.6g a02 %.6g a11 %.6g a00_1 %.6g,"
                           " slowest eigenvalue %.6g (N units)\n",
                           s.theta, s.a20, s.a02, s.a11, s.a00_1, re[0]);
                    worst_printed = 1;
                }
            }

    /* alpha = beta = 1: equilibrium, theta = 1 and zero cumulants. */
    for (size_t k = 0; k < LEN(kappas); k++) {
        rg_gs_state s;
        rg_error err;
        CHECK(rg_gs_stationary(1.0, 1.0, kappas[k], &s, &err) == RG_OK, "equilibrium root");
        CHECK_NEAR(s.theta, 1.0, 1e-12, "equilibrium theta");
        CHECK(fabs(s.a20) < 1e-12 && fabs(s.a02) < 1e-12 && fabs(s.a11) < 1e-12 &&
                  fabs(s.a00_1) < 1e-12,
              "equilibrium cumulants zero (kappa %g): %g %g %g %g", kappas[k], s.a20, s.a02,
              s.a11, s.a00_1);
    }

    /* Smooth spheres (beta = -1): the cumulants' stationary point, by hand from the formulas.
     * With beta~ = 0, mu20 = M (1 + 3a20/16), M = 1 - alpha^2, and mu40 = P + Q a20 (Eq. 28 with
     * beta~ = 0); Eq. (evoa20) with L(mu40/(1+a20)) = mu40 - P a20 is 0 at
     * a20 = (P - 5M)/(15M/16 - Q + P). Eqs. (evoa11), (evob) reduce to
     * (4/9)(3M/8 - 3at) a11 = 0 and (4/3)[(M/8 - at) a11 + (7M/8 - 4at) a00_1] = 0 (at = alpha~):
     * a11 = a00_1 = 0. Eq. (evoa02) is 0 = 0: a02 keeps its initial 0. The eigenvalues (in 1/N,
     * D = 1 - a20/16) are 0 (a02), (4/15)(15M/16 - Q + P)(1 + a20)/D, (M/6 - 4at/3)/D and
     * (7M/15 - 32at/15)/D. None of it depends on kappa. */
    {
        static const double sa[] = {0.0, 0.3, 0.5, 0.7, 0.9, 0.99, 1.0};
        static const double sk[] = {0.05, 0.4, 0.5, 2.0 / 3};
        for (size_t i = 0; i < LEN(sa); i++)
            for (size_t k = 0; k < LEN(sk); k++) {
                double al = sa[i], ka = sk[k], at = 0.5 * (1.0 + al), M = 1.0 - al * al;
                double c3 = at * at * at * (2.0 - at);
                double P = 16.0 * c3 + 22.0 * at - 38.0 * at * at;
                double Q = -15.0 * (-269.0 / 120 * at + 357.0 / 120 * at * at - c3);
                double a20 = (P - 5.0 * M) / (15.0 * M / 16.0 - Q + P);
                rg_gs_state s;
                rg_error err;
                rg_status st = rg_gs_stationary_work(w, al, -1.0, ka, &s, &err);
                if (!CHECK(st == RG_OK, "smooth (%g, %g): %s", al, ka, err.message))
                    continue;
                CHECK(fabs(s.a20 - a20) < 1e-13, "smooth a20 %.15g is the L-form value %.15g "
                      "(alpha %g kappa %g)", s.a20, a20, al, ka);
                CHECK(s.a02 == 0.0, "smooth a02 = 0 exactly (%g)", s.a02);
                CHECK(fabs(s.a11) < 1e-15 && fabs(s.a00_1) < 1e-15, "smooth a11 %g a00_1 %g = 0",
                      s.a11, s.a00_1);
                CHECK(al < 1.0 ? isinf(s.theta) && s.theta > 0 : isnan(s.theta),
                      "smooth theta %g: +inf (alpha < 1), NaN at alpha = 1", s.theta);
                /* Stationary for any theta (nothing depends on it): rows 1-4 vanish. */
                static const double ths[] = {1e-3, 1.0, 1e300, INFINITY};
                for (size_t t = 0; t < LEN(ths); t++) {
                    rg_gs_state u = s;
                    u.theta = ths[t];
                    double f[RG_GS_DIM];
                    rg_gs_rhs(al, -1.0, ka, &u, f);
                    CHECK(fabs(f[1]) < 1e-14 && fabs(f[2]) < 1e-15 && fabs(f[3]) < 1e-15 &&
                              fabs(f[4]) < 1e-15,
                          "smooth residuals at theta %g: %g %g %g %g", ths[t], f[1], f[2], f[3],
                          f[4]);
                    CHECK_NEAR(f[0], 2.0 / 3 * M * (1.0 + 3.0 * a20 / 16.0), 1e-14,
                               "d ln theta/dtau = (2/3) mu20");
                }
                double re[RG_GS_DIM], im[RG_GS_DIM], D = 1.0 - a20 / 16.0;
                if (!CHECK(rg_gs_eigenvalues(w, al, -1.0, ka, &s, re, im, &err) == RG_OK, "%s",
                           err.message))
                    continue;
                double want[3] = {4.0 / 15 * (15.0 * M / 16.0 - Q + P) * (1.0 + a20) / D,
                                  (M / 6.0 - 4.0 * at / 3.0) / D,
                                  (7.0 * M / 15.0 - 32.0 * at / 15.0) / D};
                for (int a = 0; a < 3; a++) /* sort, largest first */
                    for (int b = a + 1; b < 3; b++)
                        if (want[b] > want[a]) {
                            double t = want[a]; want[a] = want[b]; want[b] = t;
                        }
                CHECK(re[0] == 0.0 && im[0] == 0.0, "smooth: first eigenvalue 0 (a02 conserved)");
                for (int q = 0; q < 3; q++) {
                    CHECK(fabs(re[q + 1] - want[q]) < 1e-9, "smooth eigenvalue %d: %.12g vs "
                          "%.12g (alpha %g)", q + 1, re[q + 1], want[q], al);
                    CHECK(re[q + 1] < 0.0 && im[q + 1] == 0.0, "decaying and real");
                }
                CHECK(isnan(re[4]) && isnan(im[4]), "no theta eigenvalue");
                if (al == 0.9 && ka == 0.4)
                    printf("smooth alpha 0.9 kappa 0.4: a20 %.12g a02 %g a11 %g a00_1 %g, "
                           "eigenvalues %g %.10g %.10g %.10g\n",
                           s.a20, s.a02, s.a11, s.a00_1, re[0], re[1], re[2], re[3]);
            }
    }

    /* The beta -> -1+ limit of the rough-sphere stationary state is NOT the smooth one (the
     * limits N -> infinity and beta -> -1 do not commute): theta_s ~ (1+beta)^-2 with
     * 4 beta~^2 theta_s/kappa -> ~1 - alpha^2 (mu20 -> 0), and a kappa-independent state with a02 ~ -0.43 at
     * alpha 0.9 (the smooth a02 is 0, a20 -0.0148). */
    {
        rg_gs_state lim[3], sm;
        rg_error err;
        static const double lk[] = {0.1, 0.4, 2.0 / 3};
        rg_gs_stationary_work(w, 0.9, -1.0, 0.4, &sm, &err);
        for (size_t k = 0; k < LEN(lk); k++) {
            double be = -1.0 + 1e-6, bt = lk[k] / (1.0 + lk[k]) * 0.5 * 1e-6;
            if (!CHECK(rg_gs_stationary_work(w, 0.9, be, lk[k], &lim[k], &err) == RG_OK, "%s",
                       err.message))
                continue;
            /* mu20 = mu02 -> 0: g = 4 beta~^2 theta_s/kappa balances the cooling,
             * g (1 - a20/16 + (2a11 - a00_1)/8) = (1 - alpha^2)(1 + 3a20/16) (Eq. 22). */
            const rg_gs_state *l = &lim[k];
            double g = 4.0 * bt * bt * l->theta / lk[k];
            double gl = 0.19 * (1.0 + 3.0 * l->a20 / 16.0) /
                        (1.0 - l->a20 / 16.0 + (2.0 * l->a11 - l->a00_1) / 8.0);
            CHECK(fabs(g - gl) < 1e-5 && fabs(g - 0.19) < 1e-3,
                  "4 beta~^2 theta_s/kappa = %.8g -> %.8g ~ 1 - alpha^2 (kappa %g)", g, gl, lk[k]);
            CHECK(lim[k].a02 < -0.4 && fabs(lim[k].a20 - sm.a20) > 0.01,
                  "the limit state (a02 %g, a20 %g) is not the smooth one (a02 0, a20 %g)",
                  lim[k].a02, lim[k].a20, sm.a20);
            if (k > 0)
                CHECK(fabs(lim[k].a02 - lim[0].a02) < 1e-5, "the limit is kappa-independent");
        }
    }

    /* The paper: at fixed alpha the maximum of the stationary a02 over beta lies at a negative
     * beta (beta_max, Fig. 3c; simulation -0.78 at alpha 0.9, -0.58 at alpha 0.7). */
    static const double amax[] = {0.9, 0.7};
    for (size_t i = 0; i < LEN(amax); i++) {
        double best = -1e300, bmax = 2.0;
        for (int j = 0; j <= 199; j++) {
            double be = -0.995 + 1.995 * j / 199.0;
            rg_gs_state s;
            rg_error err;
            if (!CHECK(rg_gs_stationary_work(w, amax[i], be, 0.4, &s, &err) == RG_OK, "%s",
                       err.message))
                continue;
            if (s.a02 > best) {
                best = s.a02;
                bmax = be;
            }
        }
        printf("alpha %g: GS maximum of a02 = %.4g at beta = %.3f\n", amax[i], best, bmax);
        CHECK(bmax < 0.0 && bmax > -0.995, "alpha %g: beta_max = %g is negative and interior",
              amax[i], bmax);
        CHECK(best > 0.3, "alpha %g: a02 maximum %g is large", amax[i], best);
    }

    /* The GS marginals (supplement Eq. 20 integrated over the other velocity) are normalized,
     * have <c^2> = <w^2> = 3/2, <c^4> = (15/4)(1 + a20), <w^4> = (15/4)(1 + a02). */
    {
        rg_gs_state s = {0.5, -0.03, 0.4, 0.05, -0.02};
        gsl_integration_workspace *iw = gsl_integration_workspace_alloc(200);
        static const struct { int power, which; double want; } mm[] = {
            {0, 0, 1.0}, {2, 0, 1.5}, {4, 0, 3.75 * 0.97},
            {0, 1, 1.0}, {2, 1, 1.5}, {4, 1, 3.75 * 1.4}};
        for (size_t i = 0; iw && i < LEN(mm); i++) {
            mom_ctx c = {&s, mm[i].power, mm[i].which};
            gsl_function F = {marginal_moment, &c};
            double v, e;
            gsl_integration_qagiu(&F, 0.0, 1e-12, 1e-11, 200, iw, &v, &e);
            CHECK_NEAR(v, mm[i].want, 1e-10, "marginal moment");
        }
        gsl_integration_workspace_free(iw);
    }
    rg_gs_work_free(w);
    return rg_test_done();
}
