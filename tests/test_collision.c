/* test_collision.c — the collision rule (core/physics/collision.h) against the exact identities of
 * docs/DESIGN.md, "Physics conventions", over random pre-collision states, unit vectors and coefficients:
 *   σ̂·g' = −α σ̂·g;  g_ct' = −β g_ct;  v₁'+v₂' = v₁+v₂;  ω₁'−ω₁ = ω₂'−ω₂;
 *   energy ½v² + (κ/8)ω² conserved for α = 1, β = ±1, and in general the loss
 *   ΔE = −¼[(1−α²)(g·σ̂)² + κ/(1+κ)(1−β²)|g_ct|²] (reduced mass ½), never a gain;
 * plus the refusal of out-of-range coefficients, naming the field. */
#include <math.h>
#include <string.h>

#include "collision.h"
#include "rng.h"
#include "testlib.h"

static double dot(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* g_ct = g − (g·σ̂)σ̂ − ½ σ̂ × (ω₁+ω₂) */
static void contact(const double *s, const double *v1, const double *w1, const double *v2,
                    const double *w2, double *ct)
{
    double g[3], W[3], x[3];
    for (int d = 0; d < 3; d++)
        g[d] = v1[d] - v2[d], W[d] = w1[d] + w2[d];
    cross(s, W, x);
    double gn = dot(g, s);
    for (int d = 0; d < 3; d++)
        ct[d] = g[d] - gn * s[d] - 0.5 * x[d];
}

static double energy(double kappa, const double *v1, const double *w1, const double *v2,
                     const double *w2)
{
    return 0.5 * (dot(v1, v1) + dot(v2, v2)) + kappa / 8.0 * (dot(w1, w1) + dot(w2, w2));
}

static void gauss3(rg_rng *r, double *x, double scale)
{
    for (int d = 0; d < 3; d++) {
        /* sum of uniforms is enough for random test inputs */
        double s = 0;
        for (int k = 0; k < 6; k++)
            s += rg_rng_uniform(r) - 0.5;
        x[d] = s * scale;
    }
}

int main(void)
{
    rg_rng rng;
    rg_rng_seed(&rng, 12345);
    int bad_gn = 0, bad_ct = 0, bad_p = 0, bad_w = 0, bad_e = 0, bad_loss = 0, gain = 0;
    double worst = 0;
    const int trials = 200000;
    for (int t = 0; t < trials; t++) {
        /* Coefficients: random, with the corners α ∈ {0, 1}, β ∈ {−1, 1} and κ = 2/3 often. */
        int corner = t % 5;
        double alpha = corner == 0 ? 1.0 : corner == 1 ? 0.0 : rg_rng_uniform(&rng);
        double beta = corner == 0 ? (t % 2 ? 1.0 : -1.0) : 2.0 * rg_rng_uniform(&rng) - 1.0;
        double kappa = corner == 2 ? 2.0 / 3.0 : 0.01 + (2.0 / 3.0 - 0.01) * rg_rng_uniform(&rng);
        rg_collision_coeffs c;
        rg_error err;
        if (!CHECK(rg_collision_init(&c, alpha, beta, kappa, &err) == RG_OK, "init"))
            return rg_test_done();
        double scale = pow(10.0, 6.0 * rg_rng_uniform(&rng) - 3.0); /* any temperature */
        double v1[3], v2[3], w1[3], w2[3], s[3];
        gauss3(&rng, v1, scale), gauss3(&rng, v2, scale);
        gauss3(&rng, w1, 3 * scale), gauss3(&rng, w2, 3 * scale);
        gauss3(&rng, s, 1.0);
        double ns = sqrt(dot(s, s));
        for (int d = 0; d < 3; d++)
            s[d] /= ns;
        double g[3] = {v1[0] - v2[0], v1[1] - v2[1], v1[2] - v2[2]};
        if (dot(g, s) < 0)
            for (int d = 0; d < 3; d++)
                s[d] = -s[d]; /* approaching pair */
        double gn = dot(g, s), ct[3], P[3], E = energy(kappa, v1, w1, v2, w2);
        contact(s, v1, w1, v2, w2, ct);
        for (int d = 0; d < 3; d++)
            P[d] = v1[d] + v2[d];
        double o1[3], o2[3];
        memcpy(o1, w1, sizeof o1), memcpy(o2, w2, sizeof o2);
        double vs = sqrt(dot(v1, v1) + dot(v2, v2) + kappa / 4 * (dot(w1, w1) + dot(w2, w2)));

        if (t % 2)
            rg_collide(&c, s, v1, w1, v2, w2);
        else
            rg_collide_pair(&c, s, v1, w1, v2, w2);

        double g2[3] = {v1[0] - v2[0], v1[1] - v2[1], v1[2] - v2[2]}, ct2[3];
        contact(s, v1, w1, v2, w2, ct2);
        double tol = 1e-13 * vs;
        bad_gn += fabs(dot(g2, s) + alpha * gn) > tol;
        for (int d = 0; d < 3; d++) {
            bad_ct += fabs(ct2[d] + beta * ct[d]) > tol;
            bad_p += fabs(v1[d] + v2[d] - P[d]) > tol;
            bad_w += fabs((w1[d] - o1[d]) - (w2[d] - o2[d])) > 1e-13 * vs / kappa;
        }
        double E2 = energy(kappa, v1, w1, v2, w2);
        double loss = 0.25 * ((1 - alpha * alpha) * gn * gn +
                              kappa / (1 + kappa) * (1 - beta * beta) * dot(ct, ct));
        double etol = 1e-13 * vs * vs;
        bad_loss += fabs((E - E2) - loss) > etol;
        gain += E2 - E > etol;
        if (alpha == 1.0 && fabs(beta) == 1.0) {
            double rel = fabs(E2 - E) / E;
            bad_e += rel > 1e-14;
            if (rel > worst)
                worst = rel;
        }
    }
    CHECK(bad_gn == 0, "sigma.g' = -alpha sigma.g failed in %d of %d", bad_gn, trials);
    CHECK(bad_ct == 0, "g_ct' = -beta g_ct failed in %d components", bad_ct);
    CHECK(bad_p == 0, "momentum not conserved in %d components", bad_p);
    CHECK(bad_w == 0, "omega1'-omega1 != omega2'-omega2 in %d components", bad_w);
    CHECK(bad_e == 0, "energy not conserved for alpha=1, beta=+-1 in %d collisions (worst %.3g)",
          bad_e, worst);
    CHECK(bad_loss == 0, "energy loss differs from the closed form in %d collisions", bad_loss);
    CHECK(gain == 0, "energy gained in %d collisions", gain);

    /* Field-named refusals. */
    static const struct {
        double a, b, k;
        const char *field;
    } badc[] = {{1.1, 0, 0.4, "alpha"}, {-0.1, 0, 0.4, "alpha"}, {NAN, 0, 0.4, "alpha"},
                {0.9, 1.5, 0.4, "beta"}, {0.9, -1.01, 0.4, "beta"}, {0.9, 0, 0, "kappa"},
                {0.9, 0, 0.7, "kappa"}, {0.9, 0, NAN, "kappa"}};
    for (size_t i = 0; i < sizeof badc / sizeof badc[0]; i++) {
        rg_collision_coeffs c;
        rg_error err;
        rg_error_clear(&err);
        rg_status s = rg_collision_init(&c, badc[i].a, badc[i].b, badc[i].k, &err);
        CHECK(s == RG_EINVAL && strcmp(err.field, badc[i].field) == 0,
              "bad coefficient case %zu: status %d field '%s' (want %s)", i, s, err.field,
              badc[i].field);
    }
    return rg_test_done();
}
