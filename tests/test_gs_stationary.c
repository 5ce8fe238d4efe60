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

    /* Smooth spheres: no stationary state, a clear error naming beta. */
    {
        rg_gs_state s;
        rg_error err;
        rg_error_clear(&err);
        CHECK(rg_gs_stationary(0.9, -1.0, 0.4, &s, &err) == RG_ENOROOT &&
                  strcmp(err.field, "beta") == 0 && err.message[0],
              "beta = -1 refused with RG_ENOROOT naming beta (%s)", err.message);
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
