/* test_dsmc_moments.c — the estimators (core/physics/moments.h) and the generator (core/physics/rng.h):
 * exact identities on constructed samples, Maxwellian values within their statistical errors,
 * normalized histograms, and independent jump()ed streams. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "moments.h"
#include "rng.h"
#include "testlib.h"

int main(void)
{
    const size_t n = 200000;
    const double kappa = 0.4, I = kappa / 4;
    double *v = malloc(n * 3 * sizeof(double)), *w = malloc(n * 3 * sizeof(double));
    if (!CHECK(v && w, "alloc"))
        return rg_test_done();
    /* Two-temperature Maxwellian with a drift: T_t = 2, T_r = 0.5 (θ = 1/4), u = (3, 0, -1). */
    rg_test_drifting_sample(v, w, n, kappa);
    uint64_t cc[61] = {0}, cw[61] = {0};
    rg_histogram hc = {60, 0.1, cc}, hw = {60, 0.1, cw};
    rg_moments m;
    rg_moments_compute(v, w, 3, n, kappa, &m, &hc, &hw);
    /* Standard errors of the estimators for a Maxwellian, by the delta method with the sample's
     * own T_t, T_r in c and w (which removes most of the variance): a20 = (3/5)⟨v⁴⟩/⟨v²⟩²·(…) − 1
     * has sd 0.73/√n (likewise a02), a11 0.67/√n, a00_1 0.60/√n; 5σ bounds. */
    double sn = 1.0 / sqrt((double)n);
    CHECK_NEAR(m.T_t, 2.0, 5 * 2.0 * sqrt(2.0 / 3.0) * sn, "T_t");
    CHECK_NEAR(m.T_r, 0.5, 5 * 0.5 * sqrt(2.0 / 3.0) * sn, "T_r");
    CHECK_NEAR(m.u[0], 3.0, 5 * sqrt(2.0) * sn, "u_x");
    CHECK_NEAR(m.a20, 0.0, 5 * 0.73 * sn, "a20 of a Maxwellian");
    CHECK_NEAR(m.a02, 0.0, 5 * 0.73 * sn, "a02 of a Maxwellian");
    CHECK_NEAR(m.a11, 0.0, 5 * 0.67 * sn, "a11 of a Maxwellian");
    CHECK_NEAR(m.a00_1, 0.0, 5 * 0.60 * sn, "a00_1 of a Maxwellian");
    /* ⟨c⁶⟩ = 105/8, ⟨c⁸⟩ = 945/16 (sd ≈ 47 and 450 per particle). */
    CHECK_NEAR(m.c6, 105.0 / 8, 5 * 47 * sn, "<c^6>");
    CHECK_NEAR(m.w6, 105.0 / 8, 5 * 47 * sn, "<w^6>");
    CHECK_NEAR(m.c8, 945.0 / 16, 5 * 450 * sn, "<c^8>");
    CHECK_NEAR(m.w8, 945.0 / 16, 5 * 450 * sn, "<w^8>");
    CHECK(fabs(m.theta - m.T_r / m.T_t) < 1e-15, "theta = T_r/T_t");

    /* Histograms: normalized, and the Maxwell marginal φ(x) = (4/√π) x² exp(−x²) bin by bin. */
    double x[60], phi[60], total = 0, worst = 0;
    rg_histogram_density(cc, 60, 0.1, x, phi);
    for (int i = 0; i < 60; i++) {
        total += phi[i] * 0.1;
        double a = x[i] - 0.05, b = x[i] + 0.05; /* exact bin mass from the Maxwell CDF */
        double F = erf(b) - 2 / sqrt(M_PI) * b * exp(-b * b) - erf(a) +
                   2 / sqrt(M_PI) * a * exp(-a * a);
        double sd = sqrt(F / (double)n) / 0.1;
        if (F > 1e-4)
            worst = fmax(worst, fabs(phi[i] - F / 0.1) / sd);
    }
    CHECK(fabs(total - 1.0) < 1e-6, "phi_c integrates to 1 (got %.9f; overflow %llu)", total,
          (unsigned long long)cc[60]);
    CHECK(worst < 5, "phi_c follows the Maxwellian bin by bin (worst %.2f sd)", worst);
    uint64_t tot = 0;
    for (int i = 0; i <= 60; i++)
        tot += cw[i];
    CHECK(tot == n, "every particle counted in phi_w (%llu)", (unsigned long long)tot);

    /* Constructed sample with w ∥ c exactly: c = w, so a02 = a20, a11 = (4/9)⟨c⁴⟩ − 1 and
     * ⟨(c·w)²⟩ = ⟨c⁴⟩, a00_1 = (8/15)(2/3)⟨c⁴⟩. Stride 4 (the engine's layout). */
    double *v4 = calloc(4 * 1000, sizeof(double)), *w4 = calloc(4 * 1000, sizeof(double));
    if (CHECK(v4 && w4, "alloc")) {
        rg_rng rng;
        rg_rng_seed(&rng, 2025);
        for (int i = 0; i < 1000; i++)
            for (int d = 0; d < 3; d++) {
                v4[4 * i + d] = rg_test_gauss(&rng);
                w4[4 * i + d] = 7.0 * v4[4 * i + d];
            }
        /* make the mean exactly zero so that c and w are exactly parallel */
        double u[3] = {0, 0, 0};
        for (int i = 0; i < 1000; i++)
            for (int d = 0; d < 3; d++)
                u[d] += v4[4 * i + d] / 1000;
        for (int i = 0; i < 1000; i++)
            for (int d = 0; d < 3; d++)
                v4[4 * i + d] -= u[d], w4[4 * i + d] = 7.0 * v4[4 * i + d];
        rg_moments_compute(v4, w4, 4, 1000, kappa, &m, NULL, NULL);
        CHECK_NEAR(m.a02, m.a20, 1e-12, "w || c: a02 = a20");
        CHECK_NEAR(m.a11, 4.0 / 9 * m.c4 - 1, 1e-12, "w || c: a11");
        CHECK_NEAR(m.a00_1, 8.0 / 15 * 2.0 / 3 * m.c4, 1e-12, "w || c: a00_1");
        CHECK_NEAR(m.theta, 49.0 * I, 1e-12, "w || c: theta = 49 I");
        /* Two particles, hand computed: v = ±(1,0,0): T_t = 1/3, c² = 3/2 each, <c^4> = 9/4. */
        double v2[8] = {1, 0, 0, 0, -1, 0, 0, 0}, w2[8] = {0, 1, 0, 0, 0, 1, 0, 0};
        rg_moments_compute(v2, w2, 4, 2, kappa, &m, NULL, NULL);
        CHECK_NEAR(m.T_t, 1.0 / 3, 1e-15, "two particles: T_t");
        CHECK_NEAR(m.a20, 4.0 / 15 * 9.0 / 4 - 1, 1e-15, "two particles: a20");
        CHECK_NEAR(m.a00_1, 8.0 / 15 * (0 - 9.0 / 4 / 3), 1e-15, "two particles: c ⊥ w");
    }

    /* Generator: reproducible, jump() gives a different stream, uniform in [0,1), below(n) in
     * range and unbiased over a small n. */
    rg_rng a, b;
    rg_rng_seed(&a, 77);
    rg_rng_seed(&b, 77);
    CHECK(rg_rng_next(&a) == rg_rng_next(&b), "same seed, same stream");
    rg_rng_jump(&b);
    int equal = 0;
    for (int i = 0; i < 1000; i++)
        equal += rg_rng_next(&a) == rg_rng_next(&b);
    CHECK(equal == 0, "a jumped stream differs (%d equal outputs)", equal);
    long counts[7] = {0};
    double mean = 0, lo = 1, hi = 0;
    for (int i = 0; i < 700000; i++) {
        counts[rg_rng_below(&a, 7)]++;
        double u = rg_rng_uniform(&a);
        mean += u / 700000, lo = fmin(lo, u), hi = fmax(hi, u);
    }
    double chi2 = 0;
    for (int i = 0; i < 7; i++)
        chi2 += (counts[i] - 1e5) * (counts[i] - 1e5) / 1e5;
    CHECK(chi2 < 22.5, "below(7) uniform: chi2 %.2f (6 dof, p = 0.001 at 22.5)", chi2);
    CHECK_NEAR(mean, 0.5, 5 * sqrt(1.0 / 12 / 700000), "uniform mean");
    CHECK(lo >= 0 && hi < 1, "uniform in [0,1)");

    free(v), free(w), free(v4), free(w4);
    return rg_test_done();
}
