/* moments.h — the estimators of a particle sample (docs/DESIGN.md, "Physics conventions"; paper Eq. 7).
 *
 * From velocities v and angular velocities ω (units m = 1, σ = 1, I = κ/4):
 *   T_t = ⅓⟨(v−u)²⟩, T_r = (I/3)⟨ω²⟩, θ = T_r/T_t, c = (v−u)/√(2T_t), w = ω/√(2T_r/I),
 *   a20 = (4/15)⟨c⁴⟩ − 1, a02 = (4/15)⟨w⁴⟩ − 1, a11 = (4/9)⟨c²w²⟩ − 1,
 *   a00_1 = (8/15)[⟨(c·w)²⟩ − ⅓⟨c²w²⟩],
 * and the sixth- and eighth-degree moments ⟨c⁶⟩, ⟨w⁶⟩, ⟨c⁸⟩, ⟨w⁸⟩ (Maxwellian values 105/8 and
 * 945/16). The marginal histograms of |c| and |w| are accumulated as integer counts, so that sums
 * over replicas do not depend on the order of the additions. */
#ifndef RG_MOMENTS_H
#define RG_MOMENTS_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    double u[3];               /* mean velocity */
    double T_t, T_r, theta;
    double a20, a02, a11, a00_1;
    double c2w2, cw2;          /* ⟨c²w²⟩, ⟨(c·w)²⟩ */
    double c4, w4, c6, w6, c8, w8;
} rg_moments;

/* Histogram of a speed-like variable x ≥ 0 on [0, bins·width): counts[bins+1], where
 * counts[bins] holds everything beyond the last bin (so no sample is lost from the total). */
typedef struct {
    int bins;
    double width;
    uint64_t *counts;
} rg_histogram;

/* Computes the moments of n particles. v and w point at the first particle's three components;
 * consecutive particles are `stride` doubles apart (3 for packed xyz, 4 for padded). When hc
 * and/or hw are not NULL, |c| and |w| of every particle are added to their counts. n ≥ 1;
 * with T_r = 0 (no rotation at all) the w-quantities are NaN. */
void rg_moments_compute(const double *v, const double *w, size_t stride, size_t n, double kappa,
                        rg_moments *m, rg_histogram *hc, rg_histogram *hw);

/* The same without the AVX-512 evaluation that rg_moments_compute uses where the CPU has it:
 * the same bits (the tests compare them). */
void rg_moments_compute_portable(const double *v, const double *w, size_t stride, size_t n,
                                 double kappa, rg_moments *m, rg_histogram *hc, rg_histogram *hw);

/* ln of the absolute temperature 4^-e T_scaled of an engine that multiplied its velocities by
 * 2^e: from the absolute value while it is a normal double (so that when and by how much the
 * velocities were rescaled changes no bit), past that from T_scaled and e; finite at any N. */
double rg_ln_T_unscaled(double T_scaled, int e);

/* φ(x) from counts: counts[i] / (total · width) at bin centres x_i = (i + ½) width, so that
 * Σ φ_i width = 1 over all samples (the overflow counts in the total). x and phi have `bins`
 * entries. */
void rg_histogram_density(const uint64_t *counts, int bins, double width, double *x, double *phi);

#endif
