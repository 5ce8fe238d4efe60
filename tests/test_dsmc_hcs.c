/* test_dsmc_hcs.c — smooth inelastic spheres (β = −1) at α = 0.9: the DSMC homogeneous cooling
 * state against the known kurtosis and Haff's law.
 *
 * Known values of a20 at α = 0.9 (d = 3): the first Sonine approximation of van Noije & Ernst
 * (1998), a20 = 16(1−α)(1−2α²)/(81 − 17α + 30α²(1−α)) = −0.01456, which is also what the
 * supplement's μ20, μ40 give at β = −1; its truncation error at this α is about 10 % (second-
 * Sonine and simulation values in the literature lie around −0.0155 … −0.017). So the test asks
 * a20 to lie within 0.003 of the first Sonine value and inside the −0.0175 … −0.0150 band, each
 * widened by 3 standard errors of the DSMC value (se across 8 replicas of each replica's time
 * average over N ∈ [10, 100]; with n = 10⁴ this se is ≈ 4e-4, so the test can fail: a20 = 0, or
 * a wrong sign, misses by > 30 se).
 *
 * With σ̂ exact, τ and N agree through dN/dτ = 1 − a20/16 …, and the cooling in τ is Haff's law
 * with the exact rate d ln T_t/dτ = −(2/3) μ20 = −(2/3)(1−α²)(1 + 3 a20/16) (supplement Eq. 22 at
 * β̃ = 0): the fitted slope must agree to 1 %. Rotation is untouched: T_r constant to rounding,
 * a11 and a00_1 zero within 4 se. */
#include <math.h>
#include <string.h>

#include "dsmc.h"
#include "params.h"
#include "testlib.h"

int main(void)
{
    enum { S = 101 };
    double N[S];
    rg_params p;
    memset(&p, 0, sizeof p);
    p.collisions = 100, p.samples = S, p.spacing = RG_SPACING_LINEAR;
    rg_grid_fill(&p, N);
    rg_dsmc_config c;
    memset(&c, 0, sizeof c);
    c.alpha = 0.9, c.beta = -1.0, c.kappa = 0.4, c.theta0 = 1.0;
    c.particles = 10000, c.replicas = 8, c.seed = 2014, c.threads = 2;
    c.N = N, c.samples = S, c.hist_from = 10;
    rg_dsmc_result res;
    rg_error err;
    if (!CHECK(rg_dsmc_run(&c, NULL, &res, &err) == RG_OK, "run: %s", err.message))
        return rg_test_done();
    const double from = 10.0;
    double a20, se20, a11, se11, b, seb;
    rg_dsmc_time_average(&res, N, RG_DQ_A20, from, &a20, &se20);
    rg_dsmc_time_average(&res, N, RG_DQ_A11, from, &a11, &se11);
    rg_dsmc_time_average(&res, N, RG_DQ_A00_1, from, &b, &seb);
    printf("a20 = %.5f +- %.5f, a11 = %.2g +- %.2g, a00_1 = %.2g +- %.2g\n", a20, se20, a11, se11,
           b, seb);
    const double al = 0.9;
    double vne = 16 * (1 - al) * (1 - 2 * al * al) / (81 - 17 * al + 30 * al * al * (1 - al));
    CHECK(se20 > 0 && se20 < 1e-3, "a20 standard error %.3g is small enough to test", se20);
    CHECK(fabs(a20 - vne) < 0.003 + 3 * se20, "a20 = %.5f vs first Sonine %.5f", a20, vne);
    CHECK(a20 > -0.0175 - 3 * se20 && a20 < -0.0150 + 3 * se20,
          "a20 = %.5f inside the simulation band [-0.0175, -0.0150] +- 3se", a20);
    CHECK(fabs(a11) < 4 * se11, "a11 = %.3g +- %.3g is zero for smooth spheres", a11, se11);
    CHECK(fabs(b) < 4 * seb, "a00_1 = %.3g +- %.3g is zero for smooth spheres", b, seb);

    /* Haff's law in τ over the window: least-squares slope of ln T_t(τ), replica means. */
    double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0, Tr_dev = 0;
    for (int k = 0; k < S; k++) {
        if (N[k] < from)
            continue;
        double tau = 0, lT = 0;
        for (int r = 0; r < 8; r++) {
            tau += rg_dsmc_q(&res, r, k, RG_DQ_TAU) / 8;
            lT += log(rg_dsmc_q(&res, r, k, RG_DQ_T_T)) / 8;
            Tr_dev = fmax(Tr_dev, fabs(rg_dsmc_q(&res, r, k, RG_DQ_T_R) - 1.0));
        }
        sx += tau, sy += lT, sxx += tau * tau, sxy += tau * lT, m++;
    }
    double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    double rate = -2.0 / 3.0 * (1 - al * al) * (1 + 3 * a20 / 16);
    CHECK(fabs(slope / rate - 1) < 0.01, "Haff: d ln T_t/d tau = %.5f vs -(2/3) mu20 = %.5f",
          slope, rate);
    CHECK(Tr_dev < 1e-12, "T_r unchanged for smooth spheres (deviation %.3g)", Tr_dev);
    rg_dsmc_result_free(&res);
    return rg_test_done();
}
