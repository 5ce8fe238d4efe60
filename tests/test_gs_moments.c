/* test_gs_moments.c — the transcription of supplement Eqs. (22)-(30n), checked against what
 * must hold whatever the transcription: the supplement's own smooth-sphere consistency check,
 * the van Noije–Ernst smooth-sphere kurtosis, the Maxwellian temperature ratio (Eqs. 1.8-1.9),
 * equilibrium at alpha = beta = 1 and energy conservation there. Cases are rows of tables. */
#include <math.h>

#include "gs.h"
#include "testlib.h"

/* Smooth spheres (beta = -1) with a11 = a00_1 = 0: mu22 = 3 mu00_2 = (3/2) mu20 =
 * (3/2)(1 - alpha^2)(1 + 3 a20/16), whatever theta, kappa and a02 (supplement, after Eq. 30n). */
typedef struct { double alpha, kappa, theta, a20, a02; } smooth_case;
static const smooth_case smooth[] = {
    {0.0, 0.4, 1.0, 0.0, 0.0},   {0.5, 0.4, 1.0, 0.1, 0.0},  {0.9, 0.4, 3.7, -0.05, 0.2},
    {0.7, 2.0 / 3, 0.2, 0.3, -0.1}, {1.0, 0.1, 12.0, 0.02, 0.5}, {0.3, 0.05, 150.0, -0.2, 1.0},
};

/* The van Noije–Ernst first-Sonine kurtosis of smooth inelastic spheres in 3D. */
static double vne(double a)
{
    return 16.0 * (1.0 - a) * (1.0 - 2.0 * a * a) / (81.0 - 17.0 * a + 30.0 * a * a * (1.0 - a));
}

int main(void)
{
    for (size_t i = 0; i < sizeof smooth / sizeof smooth[0]; i++) {
        const smooth_case *c = &smooth[i];
        rg_gs_state s = {c->theta, c->a20, c->a02, 0.0, 0.0};
        rg_gs_moments m;
        rg_gs_moments_eval(c->alpha, -1.0, c->kappa, &s, &m);
        double want = 1.5 * (1.0 - c->alpha * c->alpha) * (1.0 + 3.0 * c->a20 / 16.0);
        CHECK_NEAR(m.mu22, want, 1e-13, "smooth: mu22 = (3/2)(1-alpha^2)(1+3a20/16)");
        CHECK_NEAR(3.0 * m.mu00_2, want, 1e-13, "smooth: 3 mu00_2");
        CHECK_NEAR(1.5 * m.mu20, want, 1e-13, "smooth: (3/2) mu20");
        CHECK_NEAR(m.mu02, 0.0, 1e-15, "smooth: no rotational cooling");
        CHECK_NEAR(m.mu04, 0.0, 1e-15, "smooth: mu04 = 0");
    }

    /* Smooth spheres: mu40 = 5 (1 + a20) mu20 solved linearly in a20 (mu40 = A + B a20,
     * mu20 = M (1 + 3a20/16)) is van Noije–Ernst's a2. */
    static const double alphas[] = {0.0, 0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99, 1.0};
    for (size_t i = 0; i < sizeof alphas / sizeof alphas[0]; i++) {
        double al = alphas[i];
        rg_gs_state z = {1.0, 0, 0, 0, 0}, e = {1.0, 1.0, 0, 0, 0};
        rg_gs_moments m0, m1;
        rg_gs_moments_eval(al, -1.0, 0.4, &z, &m0);
        rg_gs_moments_eval(al, -1.0, 0.4, &e, &m1);
        double A = m0.mu40, B = m1.mu40 - m0.mu40, M = m0.mu20;
        double a2 = (A - 5.0 * M) / (5.0 * M * 19.0 / 16.0 - B);
        CHECK_NEAR(a2, vne(al), 1e-10, "smooth a20 vs van Noije-Ernst");
        CHECK_NEAR(M, 1.0 - al * al, 1e-15, "smooth mu20 at a20 = 0 is 1 - alpha^2");
    }

    /* Zero cumulants: the theta equation (mu20 = mu02) holds at the Maxwellian estimate
     * Eqs. (1.8)-(1.9); beta = 1, alpha = 1 gives equipartition theta = 1. */
    typedef struct { double alpha, beta, kappa; } abk;
    static const abk mx[] = {{0.9, 0.0, 0.4},  {0.7, -0.575, 0.4}, {0.9, -0.5, 0.4},
                             {0.5, 0.5, 2.0 / 3}, {0.0, 1.0, 0.1},  {1.0, 1.0, 0.4},
                             {0.9, -0.98, 0.4}, {0.99, 0.9, 0.05}, {0.3, -0.9, 0.25}};
    for (size_t i = 0; i < sizeof mx / sizeof mx[0]; i++) {
        double tm = rg_gs_theta_maxwell(mx[i].alpha, mx[i].beta, mx[i].kappa);
        rg_gs_state s = {tm, 0, 0, 0, 0};
        rg_gs_moments m;
        rg_gs_moments_eval(mx[i].alpha, mx[i].beta, mx[i].kappa, &s, &m);
        CHECK(tm > 0.0 && isfinite(tm), "theta_maxwell(%g, %g, %g) = %g", mx[i].alpha,
              mx[i].beta, mx[i].kappa, tm);
        CHECK_NEAR(m.mu20 - m.mu02, 0.0, 1e-13 * (1.0 + fabs(m.mu20)),
                   "Maxwellian theta solves mu20 = mu02");
    }
    CHECK_NEAR(rg_gs_theta_maxwell(1.0, 1.0, 0.4), 1.0, 1e-15, "equipartition at alpha=beta=1");
    CHECK(isinf(rg_gs_theta_maxwell(0.9, -1.0, 0.4)), "smooth spheres: no finite theta");

    /* alpha = beta = 1: the equilibrium Maxwellian (theta = 1) is a fixed point, so every
     * collisional moment vanishes; and energy is conserved for any state:
     * T_t mu20 + T_r mu02 = 0, i.e. mu20 + theta mu02 = 0. */
    static const double kappas[] = {0.05, 0.2, 0.4, 0.5, 2.0 / 3};
    for (size_t i = 0; i < sizeof kappas / sizeof kappas[0]; i++) {
        rg_gs_state s = {1.0, 0, 0, 0, 0};
        rg_gs_moments m;
        rg_gs_moments_eval(1.0, 1.0, kappas[i], &s, &m);
        double mus[6] = {m.mu20, m.mu02, m.mu40, m.mu04, m.mu22, m.mu00_2};
        for (int k = 0; k < 6; k++)
            CHECK(fabs(mus[k]) < 1e-14, "equilibrium, kappa %g: moment %d = %g", kappas[i], k,
                  mus[k]);
        rg_gs_state t = {2.5, 0.1, -0.2, 0.05, 0.03};
        rg_gs_moments_eval(1.0, 1.0, kappas[i], &t, &m);
        CHECK_NEAR(m.mu20 + t.theta * m.mu02, 0.0, 1e-14, "energy conservation at alpha=beta=1");
    }

    /* Linearity in the cumulants (the GS truncation): mu(a + b) = mu(a) + mu(b) - mu(0). */
    rg_gs_state a = {0.8, 0.1, 0.2, -0.1, 0.05}, b = {0.8, -0.03, 0.4, 0.2, -0.07},
                ab = {0.8, 0.07, 0.6, 0.1, -0.02}, z = {0.8, 0, 0, 0, 0};
    rg_gs_moments ma, mb, mab, mz;
    rg_gs_moments_eval(0.7, 0.3, 0.4, &a, &ma);
    rg_gs_moments_eval(0.7, 0.3, 0.4, &b, &mb);
    rg_gs_moments_eval(0.7, 0.3, 0.4, &ab, &mab);
    rg_gs_moments_eval(0.7, 0.3, 0.4, &z, &mz);
    CHECK_NEAR(mab.mu40, ma.mu40 + mb.mu40 - mz.mu40, 1e-13, "mu40 linear in the cumulants");
    CHECK_NEAR(mab.mu04, ma.mu04 + mb.mu04 - mz.mu04, 1e-13, "mu04 linear");
    CHECK_NEAR(mab.mu22, ma.mu22 + mb.mu22 - mz.mu22, 1e-13, "mu22 linear");
    CHECK_NEAR(mab.mu00_2, ma.mu00_2 + mb.mu00_2 - mz.mu00_2, 1e-13, "mu00_2 linear");

    return rg_test_done();
}
