/* collision.c — see collision.h. */
#include "collision.h"

rg_status rg_collision_init(rg_collision_coeffs *c, double alpha, double beta, double kappa,
                            rg_error *err)
{
    if (!(alpha >= 0.0 && alpha <= 1.0))
        return rg_fail(err, RG_EINVAL, "alpha", "alpha must be in [0, 1], got %.17g", alpha);
    if (!(beta >= -1.0 && beta <= 1.0))
        return rg_fail(err, RG_EINVAL, "beta", "beta must be in [-1, 1], got %.17g", beta);
    if (!(kappa > 0.0 && kappa <= 2.0 / 3.0))
        return rg_fail(err, RG_EINVAL, "kappa", "kappa must be in (0, 2/3], got %.17g", kappa);
    c->alpha = alpha;
    c->beta = beta;
    c->kappa = kappa;
    c->alpha_t = 0.5 * (1.0 + alpha);
    c->beta_t = kappa / (1.0 + kappa) * 0.5 * (1.0 + beta);
    c->spin_factor = (1.0 + beta) / (1.0 + kappa);
    return RG_OK;
}

void rg_collide_pair(const rg_collision_coeffs *c, const double s[3], double v1[3],
                     double w1[3], double v2[3], double w2[3])
{
    rg_collide(c, s, v1, w1, v2, w2);
}
