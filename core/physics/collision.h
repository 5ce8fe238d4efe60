/* collision.h — the binary collision rule of inelastic rough hard spheres (docs/DESIGN.md, "Physics conventions";
 * supplement Eqs. 25b–27b in unreduced form), the one place it is written down. DSMC uses it
 * now and event-driven MD will use it later.
 *
 * Units m = 1, σ = 1, κ = 4I/(mσ²). For a pair (1, 2) with σ̂ the unit vector from centre 1 to
 * centre 2 and g = v₁ − v₂ (a collision needs g·σ̂ > 0):
 *   α̃ = (1+α)/2,   β̃ = κ/(1+κ) · (1+β)/2,
 *   Δ  = α̃ (g·σ̂) σ̂ + β̃ [g − (g·σ̂) σ̂ − ½ σ̂ × (ω₁ + ω₂)],
 *   v₁' = v₁ − Δ,  v₂' = v₂ + Δ,  ω₁' = ω₁ − (2/κ) σ̂ × Δ,  ω₂' = ω₂ − (2/κ) σ̂ × Δ.
 * It follows that σ̂·g' = −α σ̂·g, that the tangential contact velocity
 * g_ct = g − (g·σ̂)σ̂ − ½ σ̂ × (ω₁+ω₂) becomes −β g_ct, that momentum is conserved, that
 * ω₁' − ω₁ = ω₂' − ω₂, and that the energy ½v² + (κ/8)ω² is conserved for α = 1, β = ±1. */
#ifndef RG_COLLISION_H
#define RG_COLLISION_H

#include "rg_error.h"

typedef struct {
    double alpha, beta, kappa;
    double alpha_t;        /* α̃ = (1+α)/2 */
    double beta_t;         /* β̃ = κ/(1+κ) (1+β)/2 */
    double spin_factor;    /* (2/κ) β̃ = (1+β)/(1+κ): the spin change per unit σ̂ × g_ct */
} rg_collision_coeffs;

/* Fills the coefficients; α ∈ [0,1], β ∈ [−1,1], κ ∈ (0, 2/3] or RG_EINVAL naming the field. */
rg_status rg_collision_init(rg_collision_coeffs *c, double alpha, double beta, double kappa,
                            rg_error *err);

/* The collision rule: updates v1, w1, v2, w2 (three components each) in place for the unit
 * vector s = σ̂. The caller guarantees g·σ̂ > 0; the rule itself has no branch. Inline because
 * the DSMC loop calls it tens of millions of times per second. */
static inline void rg_collide(const rg_collision_coeffs *c, const double *s, double *v1,
                              double *w1, double *v2, double *w2)
{
    double g0 = v1[0] - v2[0], g1 = v1[1] - v2[1], g2 = v1[2] - v2[2];
    double W0 = w1[0] + w2[0], W1 = w1[1] + w2[1], W2 = w1[2] + w2[2];
    double gn = g0 * s[0] + g1 * s[1] + g2 * s[2];
    /* g_ct = g − (g·σ̂)σ̂ − ½ σ̂ × (ω₁+ω₂) */
    double ct0 = g0 - gn * s[0] - 0.5 * (s[1] * W2 - s[2] * W1);
    double ct1 = g1 - gn * s[1] - 0.5 * (s[2] * W0 - s[0] * W2);
    double ct2 = g2 - gn * s[2] - 0.5 * (s[0] * W1 - s[1] * W0);
    double an = c->alpha_t * gn, bt = c->beta_t;
    double d0 = an * s[0] + bt * ct0, d1 = an * s[1] + bt * ct1, d2 = an * s[2] + bt * ct2;
    v1[0] -= d0, v1[1] -= d1, v1[2] -= d2;
    v2[0] += d0, v2[1] += d1, v2[2] += d2;
    /* (2/κ) σ̂ × Δ = (2/κ) β̃ σ̂ × g_ct = ((1+β)/(1+κ)) σ̂ × g_ct: σ̂ × σ̂ = 0 exactly here,
     * whereas σ̂ × Δ would leave the normal part's rounding, amplified by 2/κ. */
    double k = c->spin_factor;
    double x0 = k * (s[1] * ct2 - s[2] * ct1), x1 = k * (s[2] * ct0 - s[0] * ct2),
           x2 = k * (s[0] * ct1 - s[1] * ct0);
    w1[0] -= x0, w1[1] -= x1, w1[2] -= x2;
    w2[0] -= x0, w2[1] -= x1, w2[2] -= x2;
}

/* The same rule as an ordinary function (for callers that want an address). */
void rg_collide_pair(const rg_collision_coeffs *c, const double s[3], double v1[3],
                     double w1[3], double v2[3], double w2[3]);

#endif
