/* test_dsmc_gs.c — a whole DSMC job through rg_job_run at α = 0.9, β = 0.5 (rough spheres, where
 * the paper finds the GS theory accurate): the document's contract, and the stationary θ and
 * cumulants against the GS theory (core/physics/gs.h).
 *
 * Tolerance, per quantity X: 3 se_X (se across the 8 replicas of each replica's time average)
 * plus the theory's own truncation error. GS keeps only the fourth-degree cumulants and drops
 * terms quadratic in them; with the largest cumulant |a02| ≈ 0.08 here, the dropped terms are
 * O(a02²) ≈ 0.006 absolute in the cumulant equations and shift each cumulant by a relative
 * O(|a|) ≈ 10 %; the sixth-degree cumulants this run measures (a03 = 1 + 3a02 − (8/105)⟨w⁶⟩ is
 * ≈ −0.05) are of the same size. So the truncation allowance is 0.15 |X_GS| + a02_GS² for the
 * cumulants, and 1 % for θ (which GS gets to a few 1e-4 in the paper's Fig. 3d at α = 0.9).
 * A wrong κ, β̃ or time unit moves θ by far more than that (θ ∝ roughly 1/κ here).
 *
 * Second part: at the Maxwellian (N = 0) the GS collisional moments have no truncation error
 * (all cumulants vanish), so the initial rates d ln θ/dτ, d ln(1+a_jk)/dτ of the DSMC must equal
 * GS's right-hand sides (rg_gs_rhs) within the statistics: 16 replicas of 2·10⁵ particles, each
 * rate from one replica's own difference between N = 0 and N = 0.05 (so the initial sampling
 * noise cancels), compared within 4 se. */
#include <math.h>
#include <string.h>

#include "dsmc.h"
#include "gs.h"
#include "job.h"
#include "testlib.h"

static double get(const json_t *o, const char *k)
{
    const json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* Initial rates at (α, β) against GS at the Maxwellian. */
static void initial_rates(double alpha, double beta)
{
    double N[2] = {0, 0.05};
    rg_dsmc_config c;
    memset(&c, 0, sizeof c);
    c.alpha = alpha, c.beta = beta, c.kappa = 0.4, c.theta0 = 1;
    c.particles = 200000, c.replicas = 16, c.seed = 11, c.threads = 2;
    c.N = N, c.samples = 2, c.hist_from = 1e9;
    rg_dsmc_result res;
    rg_error err;
    if (!CHECK(rg_dsmc_run(&c, NULL, &res, &err) == RG_OK, "run: %s", err.message))
        return;
    rg_gs_state z = {1, 0, 0, 0, 0};
    double f[5];
    rg_gs_rhs(alpha, beta, 0.4, &z, f);
    static const char *const name[5] = {"ln theta", "ln(1+a20)", "ln(1+a02)", "ln(1+a11)",
                                        "ln(1+a11+5a00_1/2)"};
    for (int q = 0; q < 5; q++) {
        double s = 0, ss = 0;
        for (int r = 0; r < 16; r++) {
            double x[2];
            for (int k = 0; k < 2; k++) {
                double a11 = rg_dsmc_q(&res, r, k, RG_DQ_A11), b = rg_dsmc_q(&res, r, k, RG_DQ_A00_1);
                x[k] = q == 0   ? log(rg_dsmc_q(&res, r, k, RG_DQ_THETA))
                       : q == 1 ? log1p(rg_dsmc_q(&res, r, k, RG_DQ_A20))
                       : q == 2 ? log1p(rg_dsmc_q(&res, r, k, RG_DQ_A02))
                       : q == 3 ? log1p(a11)
                                : log1p(a11 + 2.5 * b);
            }
            double d = (x[1] - x[0]) / rg_dsmc_q(&res, r, 1, RG_DQ_TAU);
            s += d, ss += d * d;
        }
        double m = s / 16, se = sqrt((ss / 16 - m * m) / 15);
        printf("alpha %.2f beta %+.3f  d %-20s/dtau: DSMC %+.5f +- %.5f   GS %+.5f\n", alpha, beta,
               name[q], m, se, f[q]);
        CHECK(fabs(m - f[q]) <= 4 * se + 1e-4, "initial rate of %s at (%g, %g): %.5f +- %.5f vs %.5f",
              name[q], alpha, beta, m, se, f[q]);
    }
    rg_dsmc_result_free(&res);
}

int main(void)
{
    initial_rates(0.9, -0.5);
    initial_rates(0.7, 0.5);
    const char *body = "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.5,\"particles\":10000,"
                       "\"replicas\":8,\"collisions\":40,\"samples\":41,\"spacing\":\"linear\","
                       "\"seed\":7,\"threads\":2}";
    rg_params p;
    rg_error err;
    if (!CHECK(rg_params_from_text(body, strlen(body), NULL, &p, &err) == RG_OK, "params: %s",
               err.message))
        return rg_test_done();
    json_t *doc = NULL;
    if (!CHECK(rg_job_run(&p, NULL, &doc, &err) == RG_OK, "job: %s", err.message))
        return rg_test_done();

    /* The contract the store and the API read. */
    const json_t *curves = json_object_get(doc, "curves");
    static const char *const arrays[] = {"N", "tau", "theta", "theta_se", "a20", "a20_se", "a02",
                                         "a02_se", "a11", "a11_se", "a00_1", "a00_1_se", "T_t",
                                         "T_r"};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++)
        CHECK(json_array_size(json_object_get(curves, arrays[i])) == 41, "curves.%s has 41 points",
              arrays[i]);
    static const char *const top[] = {"stationary", "stationary_se", "relaxation", "moments",
                                      "histograms", "average_window", "collisions",
                                      "wall_seconds", "collisions_per_second"};
    for (size_t i = 0; i < sizeof top / sizeof top[0]; i++)
        CHECK(json_object_get(doc, top[i]) != NULL, "document has %s", top[i]);
    CHECK(get(doc, "collisions") == 10000.0 * 8 * 40, "collisions = n R N_max (%.17g)",
          get(doc, "collisions"));
    const json_t *win = json_object_get(doc, "average_window");
    CHECK(strcmp(json_string_value(json_object_get(win, "source")), "gs_N_r") == 0,
          "window chosen from the GS N_r");
    const json_t *h = json_object_get(doc, "histograms");
    const json_t *phw = json_object_get(h, "phi_w");
    double tot = 0;
    for (size_t i = 0; i < json_array_size(phw); i++)
        tot += json_number_value(json_array_get(phw, i)) * get(h, "width_w");
    CHECK(fabs(tot - 1) < 1e-9 && get(h, "beyond_w") == 0, "phi_w normalized (%.12f)", tot);

    /* DSMC against GS. */
    rg_gs_state gs;
    if (!CHECK(rg_gs_stationary(0.9, 0.5, 0.4, &gs, &err) == RG_OK, "GS: %s", err.message))
        return rg_test_done();
    const json_t *st = json_object_get(doc, "stationary"), *se = json_object_get(doc, "stationary_se");
    const double g[5] = {gs.theta, gs.a20, gs.a02, gs.a11, gs.a00_1};
    static const char *const q[5] = {"theta", "a20", "a02", "a11", "a00_1"};
    for (int i = 0; i < 5; i++) {
        double x = get(st, q[i]), s = get(se, q[i]);
        double trunc = i == 0 ? 0.01 * gs.theta : 0.15 * fabs(g[i]) + gs.a02 * gs.a02;
        printf("%-6s DSMC %.5f +- %.5f   GS %.5f   allowed %.5f\n", q[i], x, s, g[i],
               3 * s + trunc);
        CHECK(s > 0 && s < 0.2 * (i == 0 ? 0.01 : trunc + 0.001), "%s: se %.3g is small", q[i], s);
        CHECK(fabs(x - g[i]) <= 3 * s + trunc, "%s: DSMC %.5f +- %.5f vs GS %.5f", q[i], x, s, g[i]);
    }
    /* The cumulants are resolved (|X| > 5 se) and have the theory's signs, so the comparison is
     * not vacuous even where the truncation allowance is comparable to |X|. */
    for (int i = 1; i < 5; i++)
        CHECK(fabs(get(st, q[i])) > 5 * get(se, q[i]) && get(st, q[i]) * g[i] > 0,
              "%s resolved with the GS sign", q[i]);
    json_decref(doc);
    return rg_test_done();
}
