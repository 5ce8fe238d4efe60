/* test_dsmc_longrun.c — DSMC runs long enough that the gas cools through the range of a double,
 * as result documents (rg_job_run): the engine's own acceptance counter does not decay, every
 * curve stays finite, the absolute temperature survives as ln T where T itself underflows, and
 * the stationary state is that of a short run within errors. Also smooth spheres, whose θ grows
 * without bound, run to any N. (Numbers that hold at N = 100 may not at N = 3000.) */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "job.h"
#include "params.h"
#include "testlib.h"

static double at(const json_t *o, const char *key, size_t i)
{
    const json_t *v = json_array_get(json_object_get(o, key), i);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static double num(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static const char *const five[] = {"theta", "a20", "a02", "a11", "a00_1"};

/* α = 0.3: T_t falls by ~e^-0.6 per collision per particle, through 1e-300 near N = 1150 and
 * to ~1e-780 at N = 3000. The grid is linear with 21 points: the first and last tenths of the
 * run are intervals 1–2 and 19–20 (equal numbers of collisions each). */
static void test_cooling_through_doubles(void)
{
    json_t *doc = rg_test_run_job("{\"kind\":\"dsmc\",\"alpha\":0.3,\"beta\":0,\"particles\":2000,"
                      "\"replicas\":6,\"collisions\":3000,\"samples\":21,\"spacing\":\"linear\","
                      "\"seed\":11,\"threads\":2}");
    if (doc == NULL)
        return;
    const json_t *c = json_object_get(doc, "curves");
    size_t S = json_array_size(json_object_get(c, "N"));
    CHECK(S == 21, "21 grid points (%zu)", S);

    /* The acceptance per candidate, from the engine's counters (not a wall time). */
    double first = 0.5 * (at(c, "acceptance", 1) + at(c, "acceptance", 2));
    double last = 0.5 * (at(c, "acceptance", 19) + at(c, "acceptance", 20));
    printf("acceptance per candidate: first tenth %.4f, last tenth %.4f (T_t: %.3g -> ln %.1f)\n",
           first, last, at(c, "T_t", 1), at(c, "ln_T_t", 20));
    CHECK(first > 0.2 && fabs(last / first - 1.0) < 0.10,
          "acceptance over the last tenth %.4f within 10 %% of the first tenth %.4f", last, first);
    for (size_t k = 1; k < S; k++)
        CHECK(fabs(at(c, "acceptance", k) / first - 1.0) < 0.10, "acceptance %.4f at N = %g",
              at(c, "acceptance", k), at(c, "N", k));

    /* Finite reduced curves and standard errors at every point. */
    int finite = 1;
    for (size_t k = 0; k < S; k++)
        for (int q = 0; q < 5; q++) {
            char se[16];
            snprintf(se, sizeof se, "%s_se", five[q]);
            finite &= isfinite(at(c, five[q], k)) && isfinite(at(c, se, k));
        }
    CHECK(finite, "every reduced curve and its se is finite up to N = 3000");

    /* The absolute temperature: T_t as a double until it underflows, ln T_t always; they
     * agree where both exist, and ln T_t keeps falling at the cooling rate. */
    double lnT_end = at(c, "ln_T_t", S - 1);
    CHECK(lnT_end < log(1e-300) * 2, "cooled far past 1e-300: ln T_t = %.1f at N = 3000", lnT_end);
    CHECK(isfinite(at(c, "ln_T_r", S - 1)) && isfinite(at(c, "ln_T_t_se", S - 1)),
          "ln T_r and the se of ln T_t are finite at the end");
    CHECK(at(c, "T_t", S - 1) == 0.0, "T_t itself has underflowed to 0 at the end (%g)",
          at(c, "T_t", S - 1));
    int agree = 1, falls = 1, seen_normal = 0;
    for (size_t k = 1; k < S; k++) {
        double T = at(c, "T_t", k), lnT = at(c, "ln_T_t", k);
        /* the replica mean of ln T is below ln of the mean T (Jensen), by ~ the variance */
        if (T >= DBL_MIN * 1e10) {
            seen_normal++;
            agree &= fabs(log(T) - lnT) < 1e-3 * fabs(lnT) + 1e-3;
        }
        falls &= lnT < at(c, "ln_T_t", k - 1);
    }
    CHECK(seen_normal >= 3 && agree, "ln T_t = ln(T_t) where T_t is a normal double (%d points)",
          seen_normal);
    CHECK(falls, "ln T_t decreases at every grid point");
    /* Haff's law in N: d ln T_t / dN constant in the stationary state. */
    double r1 = (at(c, "ln_T_t", 10) - at(c, "ln_T_t", 5)) / (at(c, "N", 10) - at(c, "N", 5));
    double r2 = (at(c, "ln_T_t", 20) - at(c, "ln_T_t", 15)) / (at(c, "N", 20) - at(c, "N", 15));
    CHECK(fabs(r2 / r1 - 1.0) < 0.02, "cooling rate per collision constant: %.5f vs %.5f", r1, r2);

    /* The stationary state equals a short run's (another seed) within errors: se across 6 and
     * 8 replicas, so 4.5 se leaves a chance well under 1 % per quantity of a false alarm. */
    json_t *shortrun = rg_test_run_job("{\"kind\":\"dsmc\",\"alpha\":0.3,\"beta\":0,\"particles\":2000,"
                           "\"replicas\":8,\"collisions\":150,\"samples\":80,\"seed\":5,"
                           "\"threads\":2}");
    if (shortrun) {
        const json_t *a = json_object_get(doc, "stationary"),
                     *ae = json_object_get(doc, "stationary_se"),
                     *b = json_object_get(shortrun, "stationary"),
                     *be = json_object_get(shortrun, "stationary_se");
        for (int q = 0; q < 5; q++) {
            double d = num(a, five[q]) - num(b, five[q]);
            double se = sqrt(pow(num(ae, five[q]), 2) + pow(num(be, five[q]), 2));
            printf("stationary %-6s N=3000: %.5f +- %.5f   N=150: %.5f +- %.5f\n", five[q],
                   num(a, five[q]), num(ae, five[q]), num(b, five[q]), num(be, five[q]));
            CHECK(isfinite(d) && fabs(d) < 4.5 * se + 1e-3 * fabs(num(b, five[q])),
                  "%s: long and short runs agree (%.5f vs %.5f, %.1f se)", five[q],
                  num(a, five[q]), num(b, five[q]), fabs(d) / se);
        }
        json_decref(shortrun);
    }
    json_decref(doc);
}

/* Smooth spheres: ω never changes, T_r stays exactly put while T_t cools, θ passes the range of
 * a double (null in the document from there on), and the run goes on at its acceptance. */
static void test_smooth_any_N(void)
{
    json_t *doc = rg_test_run_job("{\"kind\":\"dsmc\",\"alpha\":0.5,\"beta\":-1,\"particles\":1000,"
                      "\"replicas\":2,\"collisions\":3000,\"samples\":11,\"spacing\":\"linear\"}");
    if (doc == NULL)
        return;
    const json_t *c = json_object_get(doc, "curves");
    size_t S = json_array_size(json_object_get(c, "N"));
    CHECK(fabs(at(c, "ln_T_r", S - 1)) < 1e-12, "T_r conserved: ln T_r = %g at N = 3000",
          at(c, "ln_T_r", S - 1));
    CHECK(at(c, "ln_T_t", S - 1) < -1000, "T_t cooled through e^-1000 (ln %.1f)",
          at(c, "ln_T_t", S - 1));
    CHECK(json_is_null(json_array_get(json_object_get(c, "theta"), S - 1)) &&
              at(c, "theta", 1) > 1e10,
          "theta grows, and is null once past a double");
    double a1 = at(c, "acceptance", 1), a2 = at(c, "acceptance", S - 1);
    CHECK(fabs(a2 / a1 - 1.0) < 0.10, "acceptance %.4f at the start, %.4f at the end", a1, a2);
    CHECK(isfinite(at(c, "a20", S - 1)) && isfinite(at(c, "a02", S - 1)),
          "the cumulants stay finite");
    json_decref(doc);
}

int main(void)
{
    test_cooling_through_doubles();
    test_smooth_any_N();
    return rg_test_done();
}
