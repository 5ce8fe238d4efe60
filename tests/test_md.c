/* test_md.c — event-driven MD (core/physics/md.h) at small sizes: no overlap after any event,
 * energy conserved for α = 1 with β = ±1, momentum conserved, the elastic collision rate equal
 * to the Carnahan–Starling Enskog rate (and to the Boltzmann rate as φ → 0), Haff's cooling for
 * smooth spheres against the GS theory, the stationary state at (0.9, 0.5) against DSMC,
 * bit-identity for any thread count, the critical box side of the shear instability and its
 * warning, and refusals naming the field. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "job.h"
#include "md.h"
#include "params.h"
#include "testlib.h"

static int new_system(rg_md_system *s, int64_t n, double phi, double alpha, double beta,
                      uint64_t seed)
{
    rg_error err;
    if (!CHECK(rg_md_system_alloc(s, n, phi, &err) == RG_OK, "alloc: %s", err.message))
        return 0;
    rg_rng rng;
    rg_rng_seed(&rng, seed);
    if (!CHECK(rg_md_system_init(s, alpha, beta, 0.4, 1.0, &rng, &err) == RG_OK, "init: %s",
               err.message)) {
        rg_md_system_free(s);
        return 0;
    }
    return 1;
}

static double energy(const rg_md_system *s)
{
    double e = 0;
    for (int64_t i = 0; i < s->n; i++)
        for (int d = 0; d < 3; d++)
            e += 0.5 * s->p[i].v[d] * s->p[i].v[d] +
                 s->coeffs.kappa / 8.0 * s->b[i].w[d] * s->b[i].w[d];
    return ldexp(e, -2 * s->scale_exp);
}

/* No two spheres overlap and every sphere is in its cell, after every event of a dense, strongly
 * inelastic run (3·10⁴ events); momentum stays zero to rounding. */
static void test_no_overlap(void)
{
    rg_md_system s;
    if (!new_system(&s, 400, 0.2, 0.5, 0.3, 3))
        return;
    int64_t bad = rg_md_check(&s, 1e-9);
    uint64_t events0 = s.events;
    for (int k = 0; k < 30000 && bad == 0 && !s.broken; k++) {
        uint64_t c = s.collisions;
        while (s.collisions == c && s.events - events0 < 40000 && !s.broken)
            rg_md_collide(&s, 1); /* one collision (several events) at a time */
        bad += rg_md_check(&s, 1e-9);
        if (k % 400 == 399)
            rg_md_maintain(&s);
        if (s.events - events0 >= 40000)
            break;
    }
    CHECK(bad == 0 && !s.broken, "no overlap after any of %llu events (%llu collisions)",
          (unsigned long long)(s.events - events0), (unsigned long long)s.collisions);
    double P[3] = {0, 0, 0}, vabs = 0;
    for (int64_t i = 0; i < s.n; i++)
        for (int d = 0; d < 3; d++)
            P[d] += s.p[i].v[d], vabs += fabs(s.p[i].v[d]);
    CHECK(fabs(P[0]) + fabs(P[1]) + fabs(P[2]) < 1e-12 * vabs, "momentum conserved (%.3g)",
          fabs(P[0]) + fabs(P[1]) + fabs(P[2]));
    rg_md_system_free(&s);
}

/* Energy conservation for the elastic rules, over 20 collisions per particle. */
static void test_energy(void)
{
    const double betas[2] = {-1.0, 1.0};
    for (int b = 0; b < 2; b++) {
        rg_md_system s;
        if (!new_system(&s, 1000, 0.05, 1.0, betas[b], 5))
            return;
        double e0 = energy(&s);
        for (int k = 0; k < 40; k++) {
            rg_md_collide(&s, 500);
            rg_md_maintain(&s);
        }
        double e1 = energy(&s);
        CHECK(fabs(e1 / e0 - 1.0) < 1e-10 && s.tc_collisions == 0,
              "alpha = 1, beta = %g: energy conserved to %.3g over %llu collisions", betas[b],
              fabs(e1 / e0 - 1.0), (unsigned long long)s.collisions);
        rg_md_system_free(&s);
    }
}

/* The elastic collision rate per particle against Boltzmann's, 2n√(πT) (N per unit τ_B): χ_CS at
 * φ = 0.05 (CS is exact to well under 1 % there), and 1 as φ → 0. */
static void test_enskog_rate(void)
{
    const double phis[2] = {0.05, 0.002};
    for (int k = 0; k < 2; k++) {
        double phi = phis[k];
        rg_md_system s;
        if (!new_system(&s, 3000, phi, 1.0, -1.0, 7 + (uint64_t)k))
            return;
        rg_md_collide(&s, 3000); /* (forget the placement) */
        double tb = s.tau_b;
        uint64_t c = s.collisions;
        for (int j = 0; j < 30; j++) {
            rg_md_collide(&s, 1500);
            rg_md_maintain(&s);
        }
        double rate = (double)(s.collisions - c) / (double)s.n / (s.tau_b - tb);
        double chi = (1.0 - 0.5 * phi) / pow(1.0 - phi, 3);
        printf("phi = %g: collision rate / Boltzmann %.4f, chi_CS %.4f\n", phi, rate, chi);
        CHECK(fabs(rate / chi - 1.0) < 0.02, "phi = %g: rate/Boltzmann %.4f within 2 %% of chi_CS "
              "%.4f", phi, rate, chi);
        if (k == 1)
            CHECK(fabs(rate - 1.0) < 0.02, "phi -> 0: the Boltzmann rate (%.4f)", rate);
        rg_md_system_free(&s);
    }
}

static double at(const json_t *doc, const char *obj, const char *key, size_t i)
{
    const json_t *v = json_array_get(json_object_get(json_object_get(doc, obj), key), i);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static double num2(const json_t *doc, const char *obj, const char *key)
{
    const json_t *v = json_object_get(json_object_get(doc, obj), key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* Haff's law for smooth spheres in collisions: ln T_t falls linearly in N at the rate the GS
 * theory gives (its ln θ grows at that rate, T_r being conserved). */
static void test_haff(void)
{
    json_t *md = rg_test_run_job("{\"kind\":\"md\",\"alpha\":0.8,\"beta\":-1,\"particles\":3000,"
                     "\"replicas\":2,\"collisions\":30,\"samples\":7,\"spacing\":\"linear\","
                     "\"packing_fraction\":0.005,\"threads\":2}");
    json_t *gs = rg_test_run_job("{\"kind\":\"theory\",\"alpha\":0.8,\"beta\":-1,\"collisions\":30,"
                     "\"samples\":7,\"spacing\":\"linear\"}");
    if (md && gs) {
        double s_md = (at(md, "curves", "ln_T_t", 6) - at(md, "curves", "ln_T_t", 2)) / 20.0;
        double s_gs = -(at(gs, "curves", "ln_theta", 6) - at(gs, "curves", "ln_theta", 2)) / 20.0;
        printf("Haff (alpha 0.8, smooth): d ln T_t/dN MD %.5f, GS %.5f\n", s_md, s_gs);
        CHECK(fabs(s_md / s_gs - 1.0) < 0.03, "cooling rate per collision: MD %.5f, GS %.5f",
              s_md, s_gs);
        CHECK(fabs(at(md, "curves", "ln_T_r", 6)) < 1e-12, "smooth: T_r conserved");
    }
    json_decref(md);
    json_decref(gs);
}

/* The stationary state of a dilute MD gas is the DSMC's (molecular chaos), within 3 combined
 * standard errors, at (α, β) = (0.9, 0.5). */
static void test_vs_dsmc(void)
{
    json_t *md = rg_test_run_job("{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0.5,\"particles\":2000,"
                     "\"replicas\":4,\"collisions\":40,\"samples\":60,"
                     "\"packing_fraction\":0.005,\"seed\":3,\"threads\":2}");
    json_t *ds = rg_test_run_job("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.5,\"particles\":20000,"
                     "\"replicas\":4,\"collisions\":40,\"samples\":60,\"seed\":3,\"threads\":2}");
    static const char *const q[] = {"theta", "a20", "a02"};
    if (md && ds)
        for (int i = 0; i < 3; i++) {
            double a = num2(md, "stationary", q[i]), ae = num2(md, "stationary_se", q[i]);
            double b = num2(ds, "stationary", q[i]), be = num2(ds, "stationary_se", q[i]);
            double se = sqrt(ae * ae + be * be);
            printf("stationary %-5s MD %.5f +- %.5f  DSMC %.5f +- %.5f\n", q[i], a, ae, b, be);
            CHECK(isfinite(a) && fabs(a - b) < 3.0 * se, "%s: MD %.5f vs DSMC %.5f (%.1f se)",
                  q[i], a, b, fabs(a - b) / se);
        }
    if (md)
        CHECK(json_is_true(json_object_get(json_object_get(json_object_get(md, "md"),
                                                           "homogeneity"),
                                           "homogeneous")),
              "a small dilute box stays homogeneous");
    json_decref(md);
    json_decref(ds);
}

/* The same numbers for any thread count. */
static void test_threads(void)
{
    json_t *a = rg_test_run_job("{\"kind\":\"md\",\"alpha\":0.7,\"beta\":-0.5,\"particles\":1000,"
                    "\"replicas\":3,\"collisions\":5,\"samples\":6,\"threads\":1}");
    json_t *b = rg_test_run_job("{\"kind\":\"md\",\"alpha\":0.7,\"beta\":-0.5,\"particles\":1000,"
                    "\"replicas\":3,\"collisions\":5,\"samples\":6,\"threads\":3}");
    if (a && b) {
        char *ca = rg_json_dump(json_object_get(a, "curves")),
             *cb = rg_json_dump(json_object_get(b, "curves"));
        CHECK(ca && cb && strcmp(ca, cb) == 0, "1 and 3 threads give the same curves");
        free(ca), free(cb);
    }
    json_decref(a);
    json_decref(b);
}

/* The estimated critical box side of the shear instability (md.h): none for an elastic gas; for
 * smooth spheres the first-Sonine value (π/2)√(15π/(1 − α²)) mean free paths up to the a20
 * correction of μ20 (25 at α = 0.9, within 1 %); shorter at medium roughness and longer for very
 * rough spheres than for smooth ones at α = 0.5 (the dual role of roughness); the same in mean free
 * paths at any φ. Then the document: at (0.7, −0.5) and φ = 0.05 (L_c ≈ 29σ) a box of 4000
 * particles (side 35σ) warns, one of 1000 (side 22σ) does not. */
static void test_critical_length(void)
{
    double ls = NAN, lm = NAN, mfp = NAN;
    rg_error err;
    CHECK(rg_md_critical_length(1.0, -1.0, 0.4, 0.01, 1.0, &ls, &lm, &mfp, &err) == RG_OK &&
              isinf(lm) && isinf(ls),
          "elastic: no critical length (%g)", lm);
    double want = 0.5 * M_PI * sqrt(15.0 * M_PI / (1.0 - 0.81));
    CHECK(rg_md_critical_length(0.9, -1.0, 0.4, 0.01, 1.0, &ls, &lm, &mfp, &err) == RG_OK &&
              fabs(lm / want - 1.0) < 0.01 && fabs(mfp * 6.0 * M_SQRT2 * 0.01 - 1.0) < 1e-12 &&
              fabs(ls - lm * mfp) < 1e-9 * ls,
          "smooth alpha 0.9: L_c = %.3f mean free paths (first Sonine %.3f), %.4g sigma", lm, want,
          ls);
    double smooth = NAN, medium = NAN, rough = NAN, dense = NAN;
    rg_md_critical_length(0.5, -1.0, 0.4, 0.01, 1.0, &ls, &smooth, &mfp, &err);
    rg_md_critical_length(0.5, 0.0, 0.4, 0.01, 1.0, &ls, &medium, &mfp, &err);
    rg_md_critical_length(0.5, 1.0, 0.4, 0.01, 1.0, &ls, &rough, &mfp, &err);
    rg_md_critical_length(0.5, 0.0, 0.4, 0.2, 1.76, &ls, &dense, &mfp, &err);
    printf("L_c at alpha 0.5 (mean free paths): smooth %.3f, beta 0 %.3f, beta 1 %.3f\n", smooth,
           medium, rough);
    CHECK(medium < smooth && rough > smooth && dense == medium,
          "alpha 0.5: medium roughness %.3f < smooth %.3f < very rough %.3f; any phi %.3f",
          medium, smooth, rough, dense);
    const char *big = "{\"kind\":\"md\",\"alpha\":0.7,\"beta\":-0.5,\"particles\":4000,"
                      "\"replicas\":1,\"collisions\":0.5,\"samples\":3,"
                      "\"packing_fraction\":0.05,\"threads\":1}";
    const char *small = "{\"kind\":\"md\",\"alpha\":0.7,\"beta\":-0.5,\"particles\":1000,"
                        "\"replicas\":1,\"collisions\":0.5,\"samples\":3,"
                        "\"packing_fraction\":0.05,\"threads\":1}";
    /* 1000 particles at φ = 0.005: a box of 2 mean free paths. */
    const char *narrow = "{\"kind\":\"md\",\"alpha\":0.7,\"beta\":-0.5,\"particles\":1000,"
                         "\"replicas\":1,\"collisions\":0.5,\"samples\":3,"
                         "\"packing_fraction\":0.005,\"threads\":1}";
    json_t *nd = rg_test_run_job(narrow);
    const json_t *nw = json_object_get(json_object_get(nd, "md"), "warnings");
    double across = num2(json_object_get(nd, "md"), "L_c", "box_side_mean_free_paths");
    CHECK(json_array_size(nw) == 1 &&
              strstr(json_string_value(json_array_get(nw, 0)), "mean free paths across") &&
              across < RG_MD_MIN_BOX_MFP,
          "a box of %.3g mean free paths warns that it is narrow (%zu warning)", across,
          json_array_size(nw));
    json_decref(nd);
    for (int k = 0; k < 2; k++) {
        json_t *doc = rg_test_run_job(k ? small : big);
        const json_t *md = json_object_get(doc, "md");
        double L = num2(md, "L_c", "sigma");
        double side = json_number_value(json_object_get(md, "box_side"));
        const json_t *w = json_object_get(md, "warnings");
        printf("%s box: side %.3g, L_c %.3g sigma (%.3g mean free paths), %zu warning(s)%s%s\n",
               k ? "small" : "large", side, L, num2(md, "L_c", "mean_free_paths"),
               json_array_size(w), json_array_size(w) ? ": " : "",
               json_array_size(w) ? json_string_value(json_array_get(w, 0)) : "");
        CHECK(json_is_array(w) && fabs(L / 29.1 - 1.0) < 0.02 &&
                  (k ? side < L && json_array_size(w) == 0
                     : side > L && json_array_size(w) == 1 &&
                           strstr(json_string_value(json_array_get(w, 0)), "critical size")),
              "the %s box (side %.3g, L_c %.3g) %s", k ? "small" : "large", side, L,
              k ? "does not warn" : "warns");
        json_decref(doc);
    }
}

static void test_refusals(void)
{
    static const struct {
        const char *body;
        const char *field;
    } bad[] = {
        {"{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0.5}", "packing_fraction"},
        {"{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0}", "packing_fraction"},
        {"{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":\"dense\"}",
         "packing_fraction"},
        {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0.1}", "packing_fraction"},
        {"{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"particles\":4,\"packing_fraction\":0.001}",
         "particles"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        rg_params p;
        rg_error err;
        rg_status s = rg_params_from_text(bad[i].body, strlen(bad[i].body), NULL, &p, &err);
        json_t *doc = NULL;
        if (s == RG_OK)
            s = rg_job_run(&p, NULL, &doc, &err);
        json_decref(doc);
        CHECK(s == RG_EINVAL && strcmp(err.field, bad[i].field) == 0,
              "%s refused naming %s (%d, %s: %s)", bad[i].body, bad[i].field, s, err.field,
              err.message);
    }
}

/* A gas that collapses (α = 0, smooth, dense) fails with its own message instead of spinning;
 * a strongly inelastic dense one that does not collapse says where it stopped being homogeneous. */
static void test_collapse(void)
{
    const char *body = "{\"kind\":\"md\",\"alpha\":0,\"beta\":-1,\"particles\":2000,"
                       "\"replicas\":1,\"collisions\":50,\"samples\":10,"
                       "\"packing_fraction\":0.2}";
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    rg_status s = rg_params_from_text(body, strlen(body), NULL, &p, &err);
    if (s == RG_OK)
        s = rg_job_run(&p, NULL, &doc, &err);
    CHECK(s == RG_ENUMERIC && strstr(err.message, "inelastic collapse") != NULL,
          "alpha = 0: inelastic collapse reported (%d: %s)", s, err.message);
    json_decref(doc);
    doc = rg_test_run_job("{\"kind\":\"md\",\"alpha\":0.1,\"beta\":-1,\"particles\":2000,"
              "\"replicas\":1,\"collisions\":50,\"samples\":10,\"packing_fraction\":0.2}");
    if (doc) {
        const json_t *h = json_object_get(json_object_get(doc, "md"), "homogeneity");
        CHECK(json_is_false(json_object_get(h, "homogeneous")) &&
                  json_is_number(json_object_get(h, "lost_at_N")),
              "alpha = 0.1 at phi = 0.2 clusters, and the document says when");
        CHECK(json_integer_value(json_object_get(json_object_get(doc, "md"), "tc_collisions")) > 0,
              "the TC model was needed and counted");
    }
    json_decref(doc);
}

int main(void)
{
    test_collapse();
    test_no_overlap();
    test_energy();
    test_enskog_rate();
    test_haff();
    test_vs_dsmc();
    test_threads();
    test_critical_length();
    test_refusals();
    return rg_test_done();
}
