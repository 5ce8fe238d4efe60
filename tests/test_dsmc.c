/* test_dsmc.c — the DSMC engine (core/physics/dsmc.h) at small sizes: conservation laws over whole runs,
 * bit-identical results for any thread count, exact rescaling, acceptance that does not decay,
 * τ, cancellation from the calling thread, and refusals naming the field. The physics checks
 * against known values are in test_dsmc_hcs.c and test_dsmc_gs.c. */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "dsmc.h"
#include "job.h"
#include "params.h"
#include "testlib.h"

static void grid(double *N, int samples, double nmax, rg_spacing spacing)
{
    rg_params p;
    memset(&p, 0, sizeof p);
    p.collisions = nmax, p.samples = samples, p.spacing = spacing;
    rg_grid_fill(&p, N);
}

static rg_dsmc_config config(double alpha, double beta, int64_t n, int R, const double *N,
                             int samples)
{
    rg_dsmc_config c;
    memset(&c, 0, sizeof c);
    c.alpha = alpha, c.beta = beta, c.kappa = 0.4, c.theta0 = 1.0;
    c.particles = n, c.replicas = R, c.seed = 42, c.threads = 1;
    c.N = N, c.samples = samples, c.hist_from = 0.0;
    return c;
}

/* A system of n particles (κ = 0.4) drawn from seed, on the AVX-512 path when simd and the CPU
 * has it; 0 (and a failed check) when it could not be set up. */
static int new_system(rg_dsmc_system *sys, int64_t n, uint64_t seed, double alpha, double beta,
                      double theta0, int simd)
{
    rg_error err;
    if (!CHECK(rg_dsmc_system_alloc(sys, n, &err) == RG_OK, "alloc: %s", err.message))
        return 0;
    sys->simd = simd && sys->simd;
    rg_rng rng;
    rg_rng_seed(&rng, seed);
    if (!CHECK(rg_dsmc_system_init(sys, alpha, beta, 0.4, theta0, &rng, &err) == RG_OK,
               "init: %s", err.message)) {
        rg_dsmc_system_free(sys);
        return 0;
    }
    return 1;
}

/* Momentum: the bare collision loop, with no maintenance pass, keeps Σv to rounding. */
static void test_momentum(void)
{
    rg_dsmc_system sys;
    if (!new_system(&sys, 500, 9, 0.7, 0.3, 2.0, 1))
        return;
    double P0[3] = {0, 0, 0}, P1[3] = {0, 0, 0}, sabs = 0;
    for (int64_t i = 0; i < sys.n; i++)
        for (int d = 0; d < 3; d++)
            P0[d] += sys.v[RG_DSMC_STRIDE * i + d], sabs += fabs(sys.v[RG_DSMC_STRIDE * i + d]);
    rg_dsmc_collide(&sys, 20000); /* N = 40 */
    double sabs1 = 0;
    for (int64_t i = 0; i < sys.n; i++)
        for (int d = 0; d < 3; d++)
            P1[d] += sys.v[RG_DSMC_STRIDE * i + d], sabs1 += fabs(sys.v[RG_DSMC_STRIDE * i + d]);
    CHECK(sys.collisions == 20000, "collisions counted: %llu", (unsigned long long)sys.collisions);
    for (int d = 0; d < 3; d++)
        CHECK(fabs(P1[d] - P0[d]) < 1e-12 * sabs1, "momentum component %d: %.3g -> %.3g (scale %.3g)",
              d, P0[d], P1[d], sabs1);
    CHECK(sabs1 < 0.5 * sabs, "the gas cooled (sum|v| %.3g -> %.3g)", sabs, sabs1);
    rg_dsmc_system_free(&sys);
}

/* A non-finite velocity (which validated parameters should never produce) stops the loop with
 * the system flagged broken, instead of rejecting every candidate for ever. */
static void test_non_finite(void)
{
    rg_dsmc_system sys;
    if (!new_system(&sys, 500, 3, 0.9, 0.0, 1.0, 1))
        return;
    CHECK(!sys.broken, "a fresh system is not broken");
    sys.v[0] = NAN;
    rg_dsmc_collide(&sys, 1000000);
    CHECK(sys.broken && sys.collisions < 1000000, "NaN velocity: loop stopped, broken flagged");
    rg_dsmc_system_free(&sys);
}

/* Energy T_t + T_r conserved to 1e-12 relative over a whole run for α = 1, β = ±1. */
static void test_energy(double beta)
{
    double N[30];
    grid(N, 30, 30.0, RG_SPACING_LOG);
    rg_dsmc_config c = config(1.0, beta, 1000, 8, N, 30);
    c.theta0 = 0.5;
    rg_dsmc_result res;
    rg_error err;
    if (!CHECK(rg_dsmc_run(&c, NULL, &res, &err) == RG_OK, "run: %s", err.message))
        return;
    double worst = 0;
    for (int r = 0; r < 8; r++) {
        double E0 = rg_dsmc_q(&res, r, 0, RG_DQ_T_T) + rg_dsmc_q(&res, r, 0, RG_DQ_T_R);
        for (int k = 0; k < 30; k++) {
            double E = rg_dsmc_q(&res, r, k, RG_DQ_T_T) + rg_dsmc_q(&res, r, k, RG_DQ_T_R);
            worst = fmax(worst, fabs(E / E0 - 1.0));
        }
    }
    CHECK(worst < 1e-12, "beta=%g: energy drift %.3g over N=30", beta, worst);
    CHECK(res.max_mean_rel < 1e-12, "momentum drift |u|/sqrt(T_t) = %.3g", res.max_mean_rel);
    /* The rough elastic gas equilibrates θ towards 1 from θ0 = 0.5; the smooth one keeps θ0.
     * At equilibrium T_t and T_r of n particles each fluctuate by sqrt(2/(3n)) relative, so
     * ln θ by sqrt(4/(3n)) = 0.037 at n = 1000: the mean of the 8 replicas is within
     * 4 × 0.037/sqrt(8) = 0.052 of 1 (a seed-independent bound, unlike one replica's value). */
    if (beta > 0) {
        double th = 0;
        for (int r = 0; r < 8; r++)
            th += rg_dsmc_q(&res, r, 29, RG_DQ_THETA) / 8;
        CHECK(fabs(th - 1.0) < 4 * sqrt(4.0 / 3000) / sqrt(8.0),
              "beta=1: theta -> 1 (equipartition), replica mean %.4g", th);
    } else {
        for (int r = 0; r < 8; r++)
            CHECK(fabs(rg_dsmc_q(&res, r, 29, RG_DQ_THETA) - 0.5) < 1e-12,
                  "beta=-1: rotation untouched, theta %.17g", rg_dsmc_q(&res, r, 29, RG_DQ_THETA));
    }
    rg_dsmc_result_free(&res);
}

static int same_result(const rg_dsmc_result *a, const rg_dsmc_result *b)
{
    size_t nq = (size_t)a->replicas * (size_t)a->samples * RG_DSMC_NQ;
    return a->replicas == b->replicas && a->samples == b->samples &&
           memcmp(a->q, b->q, nq * sizeof(double)) == 0 &&
           memcmp(a->hist_c, b->hist_c,
                  (size_t)a->replicas * (size_t)(a->hist_c_bins + 1) * sizeof(uint64_t)) == 0 &&
           memcmp(a->hist_w, b->hist_w,
                  (size_t)a->replicas * (size_t)(a->hist_w_bins + 1) * sizeof(uint64_t)) == 0 &&
           a->collisions == b->collisions && a->candidates == b->candidates;
}

/* One seed: the same bits with 1, 2 and 3 threads; another seed: different numbers. */
static void test_threads(void)
{
    double N[20];
    grid(N, 20, 10.0, RG_SPACING_LOG);
    rg_dsmc_config c = config(0.8, 0.2, 800, 3, N, 20);
    c.hist_from = 2.0;
    rg_dsmc_result r1, r2, r3, r4;
    rg_error err;
    CHECK(rg_dsmc_run(&c, NULL, &r1, &err) == RG_OK, "threads=1");
    c.threads = 2;
    CHECK(rg_dsmc_run(&c, NULL, &r2, &err) == RG_OK, "threads=2");
    c.threads = 3;
    CHECK(rg_dsmc_run(&c, NULL, &r3, &err) == RG_OK, "threads=3");
    CHECK(r2.threads_used == 2 && r3.threads_used == 3, "threads used %d %d", r2.threads_used,
          r3.threads_used);
    CHECK(same_result(&r1, &r2), "1 and 2 threads give bit-identical results");
    CHECK(same_result(&r1, &r3), "1 and 3 threads give bit-identical results");
    /* ... and for either path of the engine: a result does not depend on the CPU it ran on. */
    rg_dsmc_result r5;
    c.portable = 1;
    CHECK(rg_dsmc_run(&c, NULL, &r5, &err) == RG_OK, "portable path");
    CHECK(same_result(&r1, &r5), "the portable (scalar) path gives the same bits%s",
          rg_dsmc_simd_available() ? " as the AVX-512 one" : " (no AVX-512 here: same path)");
    rg_dsmc_result_free(&r5);
    c.portable = 0;
    c.seed = 43;
    CHECK(rg_dsmc_run(&c, NULL, &r4, &err) == RG_OK, "seed 43");
    CHECK(!same_result(&r1, &r4), "another seed gives other numbers");
    /* Replicas are independent streams: replica 0 and 1 differ. */
    CHECK(rg_dsmc_q(&r1, 0, 19, RG_DQ_A20) != rg_dsmc_q(&r1, 1, 19, RG_DQ_A20),
          "replicas differ");
    rg_dsmc_result_free(&r1), rg_dsmc_result_free(&r2), rg_dsmc_result_free(&r3);
    rg_dsmc_result_free(&r4);
}

/* Rescaling by powers of two is exact: forcing it at every pass changes no bit of the reduced
 * quantities nor of the absolute temperatures. A strongly inelastic gas cools by ~1e-13 here. */
static void test_rescale(void)
{
    double N[15];
    grid(N, 15, 40.0, RG_SPACING_LINEAR);
    rg_dsmc_config c = config(0.3, 0.6, 600, 1, N, 15);
    rg_dsmc_result a, b;
    rg_error err;
    CHECK(rg_dsmc_run(&c, NULL, &a, &err) == RG_OK, "default rescale");
    c.rescale_below = 1e300; /* rescale at every maintenance pass */
    CHECK(rg_dsmc_run(&c, NULL, &b, &err) == RG_OK, "forced rescale");
    CHECK(same_result(&a, &b), "forced rescaling leaves every number bit-identical");
    double T0 = rg_dsmc_q(&a, 0, 0, RG_DQ_T_T), T1 = rg_dsmc_q(&a, 0, 14, RG_DQ_T_T);
    CHECK(T1 < 1e-6 * T0, "the gas cooled strongly: T_t %.3g -> %.3g", T0, T1);
    rg_dsmc_result_free(&a), rg_dsmc_result_free(&b);
}

/* The majorant follows the cooling: the acceptance at the end of a run where T falls by many
 * orders of magnitude is that of the start, within noise. */
static void test_acceptance(void)
{
    rg_dsmc_system sys;
    if (!new_system(&sys, 2000, 5, 0.2, 0.0, 1.0, 1))
        return;
    double first = 0, last = 0;
    for (int k = 0; k < 120; k++) { /* N = 60 */
        uint64_t c0 = sys.candidates;
        rg_dsmc_collide(&sys, 1000);
        double acc = 1000.0 / (double)(sys.candidates - c0);
        if (k < 10)
            first += acc / 10;
        if (k >= 110)
            last += acc / 10;
        rg_dsmc_maintain(&sys);
    }
    rg_moments m;
    rg_dsmc_measure(&sys, &m, NULL, NULL);
    CHECK(m.T_t < 1e-10, "the gas cooled: T_t = %.3g", m.T_t);
    CHECK(first > 0.1 && fabs(last / first - 1.0) < 0.25, "acceptance %.3f at start, %.3f at end",
          first, last);
    rg_dsmc_system_free(&sys);
}

/* τ: for elastic smooth spheres (a Maxwellian for ever) dN/dτ = 1, so τ(N) = N. */
static void test_tau(void)
{
    double N[5] = {0, 1, 5, 10, 20};
    rg_dsmc_config c = config(1.0, -1.0, 2000, 2, N, 5);
    rg_dsmc_result res;
    rg_error err;
    if (!CHECK(rg_dsmc_run(&c, NULL, &res, &err) == RG_OK, "run"))
        return;
    for (int r = 0; r < 2; r++)
        CHECK_NEAR(rg_dsmc_q(&res, r, 4, RG_DQ_TAU) / 20.0, 1.0, 0.01, "tau/N at N=20");
    CHECK(rg_dsmc_q(&res, 0, 0, RG_DQ_TAU) == 0.0, "tau(0) = 0");
    rg_dsmc_result_free(&res);
}

/* The output grid only reads the state: a grid with extra points in between gives the same
 * trajectory, so the same bits at the common points (τ aside: its integration follows the
 * points). */
static void test_grid_reads_only(void)
{
    double coarse[3] = {1, 2, 4}, fine[7] = {0.25, 1, 1.5, 2, 2.1, 3, 4};
    rg_dsmc_config c1 = config(0.8, 0.2, 3000, 2, coarse, 3), c2 = config(0.8, 0.2, 3000, 2, fine, 7);
    rg_dsmc_result r1, r2;
    rg_error err;
    if (!CHECK(rg_dsmc_run(&c1, NULL, &r1, &err) == RG_OK, "coarse run"))
        return;
    if (!CHECK(rg_dsmc_run(&c2, NULL, &r2, &err) == RG_OK, "fine run")) {
        rg_dsmc_result_free(&r1);
        return;
    }
    static const int at[3] = {1, 3, 6}; /* coarse point k is fine point at[k] */
    int same = 1;
    for (int r = 0; r < 2; r++)
        for (int k = 0; k < 3; k++)
            for (int q = 0; q < RG_DSMC_NQ; q++)
                if (q != RG_DQ_TAU && rg_dsmc_q(&r1, r, k, q) != rg_dsmc_q(&r2, r, at[k], q) &&
                    !(isnan(rg_dsmc_q(&r1, r, k, q)) && isnan(rg_dsmc_q(&r2, r, at[k], q))))
                    same = 0; /* (the MD-only slots are NaN here) */
    CHECK(same, "extra grid points leave the moments at the common points bit-identical");
    CHECK_NEAR(rg_dsmc_q(&r2, 0, 6, RG_DQ_TAU) / rg_dsmc_q(&r1, 0, 2, RG_DQ_TAU), 1.0, 1e-3,
               "tau at N = 4 from either grid");
    rg_dsmc_result_free(&r1);
    rg_dsmc_result_free(&r2);
}

typedef struct {
    pthread_t caller;
    int calls, other_thread, cancel_after;
    double last;
} hook_state;

static int hook(void *ctx, double f)
{
    hook_state *h = ctx;
    h->calls++;
    if (!pthread_equal(h->caller, pthread_self()))
        h->other_thread++;
    h->last = f;
    return h->calls > h->cancel_after;
}

static void test_cancel(void)
{
    double N[10];
    grid(N, 10, 1e4, RG_SPACING_LOG);
    rg_dsmc_config c = config(0.9, 0.0, 20000, 2, N, 10); /* ~4e8 collisions: never finishes */
    c.threads = 2;
    hook_state h = {pthread_self(), 0, 0, 2, 0};
    rg_hooks hooks = {.progress = hook, .ctx = &h};
    rg_dsmc_result res;
    rg_error err;
    rg_error_clear(&err);
    rg_status s = rg_dsmc_run(&c, &hooks, &res, &err);
    CHECK(s == RG_ECANCELLED, "cancelled run returns RG_ECANCELLED (got %d)", s);
    CHECK(h.calls == 3 && h.other_thread == 0, "hook called %d times, %d from another thread",
          h.calls, h.other_thread);
    CHECK(h.last >= 0 && h.last < 0.5, "progress fraction %.3g", h.last);
    CHECK(res.q == NULL, "no result arrays after a cancel");
}

static void test_refusals(void)
{
    double N[3] = {0, 1, 2}, Nbad[3] = {0, 2, 1};
    static const struct {
        int which;
        const char *field;
    } cases[] = {{0, "alpha"}, {1, "beta"}, {2, "kappa"}, {3, "particles"}, {4, "replicas"},
                 {5, "theta0"}, {6, "threads"}, {7, "collisions"}, {8, "samples"}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        rg_dsmc_config c = config(0.9, 0.0, 100, 1, N, 3);
        switch (cases[i].which) {
        case 0: c.alpha = 1.2; break;
        case 1: c.beta = NAN; break;
        case 2: c.kappa = 0.9; break;
        case 3: c.particles = 1; break;
        case 4: c.replicas = 0; break;
        case 5: c.theta0 = -1; break;
        case 6: c.threads = -2; break;
        case 7: c.N = Nbad; break;
        case 8: c.samples = 0; break;
        }
        rg_dsmc_result res;
        rg_error err;
        rg_error_clear(&err);
        rg_status s = rg_dsmc_run(&c, NULL, &res, &err);
        CHECK(s == RG_EINVAL && strcmp(err.field, cases[i].field) == 0,
              "bad %s: status %d field '%s'", cases[i].field, s, err.field);
    }
    /* Through the job layer: DSMC bodies refused with the field named. */
    static const struct {
        const char *body, *field;
        rg_status code;
    } jobs[] = {
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1}", "particles", RG_EINVAL},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":\"many\"}", "particles", RG_EINVAL},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":-1}", "replicas", RG_EINVAL},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"seed\":1.5}", "seed", RG_EINVAL},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"average_from\":-2}", "average_from", RG_EINVAL},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"theta0\":0}", "theta0", RG_EINVAL},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":2e7,\"replicas\":200}", "particles", RG_ETOOBIG},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1e6,\"replicas\":100,\"collisions\":1e5}", "collisions", RG_ETOOBIG},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"partcles\":1000}", "partcles", RG_EINVAL},
    };
    for (size_t i = 0; i < sizeof jobs / sizeof jobs[0]; i++) {
        rg_params p;
        rg_error err;
        rg_error_clear(&err);
        rg_status s = rg_params_from_text(jobs[i].body, strlen(jobs[i].body), NULL, &p, &err);
        CHECK(s == jobs[i].code && strcmp(err.field, jobs[i].field) == 0,
              "job %zu: status %d field '%s' (want %d '%s')", i, s, err.field, jobs[i].code,
              jobs[i].field);
    }
}

/* The averaging window's source through the job layer: the job's average_from, the GS N_r (for
 * smooth spheres that of a20, the one quantity with a defined GS N_r there), or the second half
 * with a note when the run is shorter than the GS N_r allows. */
static void test_window_source(void)
{
    static const struct {
        const char *body, *source;
        double from;
    } cases[] = {
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":500,\"replicas\":2,"
         "\"collisions\":20,\"samples\":11,\"spacing\":\"linear\",\"average_from\":6}",
         "job", 6},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":-1,\"particles\":500,\"replicas\":2,"
         "\"collisions\":20,\"samples\":11,\"spacing\":\"linear\"}",
         "gs_N_r", NAN},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":-0.9,\"particles\":500,\"replicas\":2,"
         "\"collisions\":20,\"samples\":11,\"spacing\":\"linear\"}",
         "last_half", 10},
        {"{\"kind\":\"dsmc\",\"alpha\":0.7,\"beta\":0,\"particles\":500,\"replicas\":2,"
         "\"collisions\":40,\"samples\":11,\"spacing\":\"linear\"}",
         "gs_N_r", NAN},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        rg_params p;
        rg_error err;
        json_t *doc = NULL;
        if (!CHECK(rg_params_from_text(cases[i].body, strlen(cases[i].body), NULL, &p, &err) ==
                           RG_OK &&
                       rg_job_run(&p, NULL, &doc, &err) == RG_OK,
                   "window case %zu: %s", i, err.message))
            continue;
        const json_t *w = json_object_get(doc, "average_window");
        const char *src = json_string_value(json_object_get(w, "source"));
        double from = json_number_value(json_object_get(w, "from"));
        CHECK(src && strcmp(src, cases[i].source) == 0, "window case %zu: source %s (want %s)", i,
              src ? src : "(none)", cases[i].source);
        if (!isnan(cases[i].from))
            CHECK_NEAR(from, cases[i].from, 1e-12, "window start");
        else
            CHECK(from > 0 && from < 0.8 * 40, "window from the GS N_r: %g", from);
        if (strcmp(cases[i].source, "last_half") == 0)
            CHECK(json_is_string(json_object_get(w, "note")), "last_half comes with a note");
        const json_t *h = json_object_get(doc, "histograms");
        CHECK(json_number_value(json_object_get(h, "from")) == from, "histograms over the window");
        /* Smooth spheres: θ grows without bound, so it has no stationary value (null + note),
         * while the cumulants do. Elsewhere θ is a number. */
        const json_t *st = json_object_get(doc, "stationary");
        if (p.beta == -1.0)
            CHECK(json_is_null(json_object_get(st, "theta")) &&
                      json_is_string(json_object_get(st, "note")) &&
                      json_is_number(json_object_get(st, "a20")),
                  "window case %zu: smooth spheres have no stationary theta", i);
        else
            CHECK(json_is_number(json_object_get(st, "theta")), "window case %zu: theta", i);
        json_decref(doc);
    }
}

/* The fast list is what the majorant needs: every particle with s_k > T₀ is in it, each at most
 * once and flagged, T₀ ≤ s_max, and nfast ≤ C₁ ≤ n. */
static int fast_list_holds(const rg_dsmc_system *sys)
{
    int ok = sys->nfast <= sys->fast_cap && (int64_t)sys->fast_cap <= sys->n &&
             (double)sys->t0 <= sys->smax;
    int64_t flagged = 0;
    unsigned char *seen = calloc((size_t)sys->n, 1);
    if (seen == NULL)
        return 0;
    for (uint32_t q = 0; q < sys->nfast && ok; q++) {
        uint32_t k = sys->fast[q];
        ok &= (int64_t)k < sys->n && !seen[k] && sys->in_fast[k] == 1;
        if ((int64_t)k < sys->n)
            seen[k] = 1;
    }
    for (int64_t k = 0; k < sys->n && ok; k++) {
        ok &= sys->in_fast[k] == seen[k] && (sys->s[k] <= sys->t0 || seen[k]);
        flagged += seen[k];
    }
    free(seen);
    return ok && flagged == (int64_t)sys->nfast;
}

/* The speed bounds hold: s_k ≥ |v_k| for every particle and s_max ≥ every s_k, after many
 * collisions (which raise the bounds one by one) and after maintenance; and they are tight (a
 * float square root raised by one ulp: at most ≈ 2^-22 relative above the speed, so the
 * acceptance is not wasted). */
static int bounds_hold(const rg_dsmc_system *sys, double *loosest)
{
    int ok = fast_list_holds(sys);
    for (int64_t k = 0; k < sys->n; k++) {
        const double *v = sys->v + RG_DSMC_STRIDE * k;
        double speed = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        double b = (double)sys->s[k];
        ok &= b >= speed && b <= sys->smax;
        if (speed > 1e-30)
            *loosest = fmax(*loosest, b / speed - 1.0);
    }
    return ok;
}

static void test_bounds(int simd)
{
    rg_dsmc_system sys;
    if (!new_system(&sys, 3000, 21, 0.8, -0.4, 0.5, simd))
        return;
    int ok = 1;
    double loosest = 0.0;
    for (int k = 0; k < 20; k++) {
        rg_dsmc_collide(&sys, 777); /* not a multiple of the batch: calls end mid-batch */
        ok &= bounds_hold(&sys, &loosest);
        if (k % 4 == 3) {
            rg_dsmc_maintain(&sys);
            ok &= bounds_hold(&sys, &loosest);
        }
    }
    CHECK(ok, "%s path: s_k >= |v_k|, s_max >= s_k for all particles, and the fast list holds "
          "every s_k > T0 once", sys.simd ? "SIMD" : "scalar");
    CHECK(loosest > 0 && loosest < 0x1p-21, "%s path: bounds at most %.3g above the speeds",
          sys.simd ? "SIMD" : "scalar", loosest);
    rg_dsmc_system_free(&sys);
}

/* A gas heated by its rotation (θ0 = 50, α = β = 1: energy flows from ω to v) puts ever more
 * particles above the T₀ of the last maintenance pass: the list must grow between passes (W
 * changes after the collision that needs it), and stay complete. */
static void test_fast_list_grows(int simd)
{
    rg_dsmc_system sys;
    if (!new_system(&sys, 3000, 5, 1.0, 1.0, 50.0, simd))
        return;
    uint32_t cap0 = sys.fast_cap;
    int ok = 1;
    double loosest = 0.0;
    for (int k = 0; k < 10; k++) {
        rg_dsmc_collide(&sys, 150);
        ok &= bounds_hold(&sys, &loosest);
    }
    CHECK(ok && sys.fast_cap > 2 * cap0 && !sys.broken,
          "%s path: the fast list grew from %u to %u slots (%u used) and holds every fast particle",
          sys.simd ? "SIMD" : "scalar", cap0, sys.fast_cap, sys.nfast);
    rg_dsmc_system_free(&sys);
}

/* The thinning is exact: from a fixed state, the first collision picks pair (a, b) with
 * probability |g_ab| / Σ|g| whatever the speed bounds are. Five particles with very different
 * speeds (one 30 times faster than another), 20000 first collisions, a chi-square test on the
 * 10 pairs (9 degrees of freedom; 30 is exceeded with probability 4e-4). So few particles make
 * every batch full of shared particles, which also exercises the waiting of later candidates.
 * The fast particle is in the fast list (level 1). With `stale`, the particles are relabelled
 * k → k+1 mod 5 after the maintenance pass, as collisions would leave them: the list then holds
 * a particle that is no longer fast (it must be kept with probability 0 at level 1) and, after
 * it, the new fast one, and empty slots (C₁ = n here). */
static void test_pair_rates(int simd, int stale)
{
    enum { NP = 5, PAIRS = NP * (NP - 1) / 2, TRIALS = 20000 };
    const double v0[NP][3] = {
        {3.0, 0.0, 0.0}, {-0.5, 0.2, 0.0}, {0.0, 0.1, 0.0}, {0.2, -1.0, 0.3}, {0.0, 0.0, 0.1}};
    rg_dsmc_system sys;
    if (!new_system(&sys, NP, 77, 0.7, 0.3, 1.0, simd))
        return;
    double g[PAIRS], gsum = 0.0;
    int count[PAIRS] = {0}, unclear = 0, levels = 1;
    int from[NP]; /* particle k of the tested state is v0[from[k]] */
    for (int k = 0; k < NP; k++)
        from[k] = stale ? (k + NP - 1) % NP : k;
    for (int a = 0, q = 0; a < NP; a++)
        for (int b = a + 1; b < NP; b++, q++) {
            const double *x = v0[from[a]], *y = v0[from[b]];
            double d0 = x[0] - y[0], d1 = x[1] - y[1], d2 = x[2] - y[2];
            g[q] = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
            gsum += g[q];
        }
    for (int t = 0; t < TRIALS; t++) {
        for (int k = 0; k < NP; k++)
            for (int d = 0; d < 3; d++)
                sys.v[RG_DSMC_STRIDE * k + d] = v0[k][d], sys.w[RG_DSMC_STRIDE * k + d] = 0.0;
        rg_dsmc_maintain(&sys); /* the bounds of this state (it also removes the mean velocity,
                                 * which changes no relative velocity) */
        levels &= sys.nfast >= 1 && sys.fast_cap == NP;
        if (stale) {
            double p[NP * RG_DSMC_STRIDE];
            float b[NP];
            memcpy(p, sys.p, sizeof p);
            memcpy(b, sys.s, sizeof b);
            for (int k = 0; k < NP; k++) {
                memcpy(sys.p + RG_DSMC_STRIDE * k, p + RG_DSMC_STRIDE * from[k],
                       RG_DSMC_STRIDE * sizeof(double));
                sys.s[k] = b[from[k]];
            }
            int stale_seen = 0;
            for (int k = 0; k < NP; k++) {
                stale_seen |= sys.in_fast[k] && sys.s[k] <= sys.t0;
                if (sys.s[k] > sys.t0 && !sys.in_fast[k])
                    sys.in_fast[k] = 1, sys.fast[sys.nfast++] = (uint32_t)k;
            }
            levels &= stale_seen && sys.nfast < sys.fast_cap;
        }
        double before[NP][3];
        for (int k = 0; k < NP; k++)
            for (int d = 0; d < 3; d++)
                before[k][d] = sys.v[RG_DSMC_STRIDE * k + d];
        rg_dsmc_collide(&sys, 1);
        int moved[NP], nm = 0;
        for (int k = 0; k < NP; k++) {
            int m = 0;
            for (int d = 0; d < 3; d++)
                m |= sys.v[RG_DSMC_STRIDE * k + d] != before[k][d];
            if (m)
                moved[nm++] = k;
        }
        if (nm != 2) {
            unclear++;
            continue;
        }
        for (int a = 0, q = 0; a < NP; a++)
            for (int b = a + 1; b < NP; b++, q++)
                count[q] += moved[0] == a && moved[1] == b;
    }
    double chi2 = 0.0;
    for (int q = 0; q < PAIRS; q++) {
        double e = TRIALS * g[q] / gsum;
        chi2 += (count[q] - e) * (count[q] - e) / e;
    }
    CHECK(unclear == 0, "every first collision moved exactly two particles (%d did not)", unclear);
    CHECK(levels, "the fast list is in use%s", stale ? ", with a stale entry and empty slots" : "");
    CHECK(chi2 < 30.0, "%s path%s: pair frequencies match |g_ab|/sum|g| (chi2 = %.2f, 9 dof)",
          sys.simd ? "SIMD" : "scalar", stale ? ", stale list" : "", chi2);
    rg_dsmc_system_free(&sys);
}

int main(void)
{
    test_momentum();
    test_non_finite();
    test_bounds(0);
    test_bounds(1);
    test_pair_rates(0, 0);
    test_pair_rates(1, 0);
    test_pair_rates(0, 1);
    test_pair_rates(1, 1);
    test_fast_list_grows(0);
    test_fast_list_grows(1);
    test_energy(-1.0);
    test_energy(1.0);
    test_threads();
    test_rescale();
    test_acceptance();
    test_tau();
    test_grid_reads_only();
    test_cancel();
    test_refusals();
    test_window_source();
    return rg_test_done();
}
