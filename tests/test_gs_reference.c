/* test_gs_reference.c — the stationary GS state against an independent transcription.
 *
 * tests/reference/gs_sympy.py transcribes the supplement's moments (Eqs. 22-30n) and evolution
 * equations (with the linearization L done symbolically) apart from core/physics/gs.c, and solves the
 * five stationary equations with mpmath at 30 digits. Two transcriptions that agree to 1e-9 on
 * a dozen (alpha, beta, kappa) points, covering all terms of every moment, rule out a typo in
 * either one. */
#include <math.h>

#include "gs.h"
#include "testlib.h"

typedef struct {
    double alpha, beta, kappa, theta, a20, a02, a11, a00_1;
} reference_row;

/* Printed by `python3 tests/reference/gs_sympy.py`. */
static const reference_row rows[] = {
    {0.9, 0.0, 0.40000000000000002, 5.484264713133977e-01, -3.176900364341058e-03, 1.591915258744534e-01, 6.612909399621661e-02, -2.921677244186377e-02},
    {0.9, -0.5, 0.40000000000000002, 3.260901407489230e-01, -1.794363689223085e-02, 2.139817817298164e-01, 3.035313567184227e-02, -1.434284896594155e-02},
    {0.7, -0.575, 0.40000000000000002, 5.615519166582920e+00, 2.028258060785180e-02, 9.567856284995109e-01, 1.207533845419346e-01, -5.141713125461830e-02},
    {0.9, 0.5, 0.40000000000000002, 8.530400520863142e-01, -6.465450035549017e-03, 7.652600370127108e-02, 3.085905407546429e-02, -1.271206044534658e-02},
    {0.9, -0.78, 0.40000000000000002, 2.432038798113155e+00, -1.931365094752267e-02, 1.096389300857544e+00, 7.526338819762731e-03, -2.497676751407948e-03},
    {0.7, 0.0, 0.40000000000000002, 1.127300700864444e+00, 3.159340186267432e-02, 3.984646960206293e-01, 1.216135834428741e-01, -4.701642116717480e-02},
    {0.5, 0.3, 0.40000000000000002, 1.564387528195521e+00, 7.607897405057755e-02, 3.455904810546893e-01, 1.495151268853712e-01, -6.948080116284724e-02},
    {0.3, 0.8, 0.40000000000000002, 1.727059725133983e+00, 7.338236586512320e-02, 1.160813899297969e-01, 4.914570230726384e-02, -3.509585961776134e-02},
    {0.9, 0.0, 0.66666666666666663, 9.367394238434984e-01, 5.964867969040093e-03, 2.354486642246854e-01, 7.302285950854800e-02, -2.677032063855206e-02},
    {0.8, -0.3, 0.10000000000000001, 9.811104724155793e-02, -1.300975066127382e-02, 1.170778601336417e-01, 7.285578328100456e-02, -5.014901349085888e-02},
    {0.0, 0.0, 0.40000000000000002, 2.802671290795836e+00, 1.776432950923997e-01, 5.987074080041823e-01, 2.936603317467694e-01, -1.688346973001048e-01},
    {1.0, 0.0, 0.40000000000000002, 3.872613958351387e-01, -5.763904443887378e-03, 7.456113259847308e-02, 5.563760163823014e-02, -3.249237279255596e-02},
};

int main(void)
{
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        const reference_row *r = &rows[i];
        rg_gs_state s;
        rg_error err;
        rg_status st = rg_gs_stationary(r->alpha, r->beta, r->kappa, &s, &err);
        if (!CHECK(st == RG_OK, "alpha=%g beta=%g kappa=%g: %s", r->alpha, r->beta, r->kappa,
                   err.message))
            continue;
        /* Relative 1e-9 on theta, absolute 1e-9 on the cumulants (all of order 1e-3..1). */
        CHECK_NEAR(s.theta / r->theta, 1.0, 1e-9, "theta");
        CHECK_NEAR(s.a20, r->a20, 1e-9, "a20");
        CHECK_NEAR(s.a02, r->a02, 1e-9, "a02");
        CHECK_NEAR(s.a11, r->a11, 1e-9, "a11");
        CHECK_NEAR(s.a00_1, r->a00_1, 1e-9, "a00_1");
    }
    return rg_test_done();
}
