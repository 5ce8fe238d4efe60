/* test_moments_simd.c — the estimators' AVX-512 evaluation (rg_moments_compute, moments.h)
 * against the portable one (rg_moments_compute_portable), bit for bit. Split from
 * test_dsmc_moments.c so that a CPU without AVX-512, where both calls take the portable path and
 * compare nothing, shows this test as Skipped (exit 77) rather than as a pass. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cpu.h"
#include "moments.h"
#include "rng.h"
#include "testlib.h"

int main(void)
{
    if (!rg_cpu_has_avx512()) /* what rg_moments_compute dispatches on */
        return rg_test_skip("this CPU has no AVX-512 (F, DQ, VL, BW, BMI1/2): rg_moments_compute "
                            "takes the portable path here, nothing to compare");
    /* The first 1003 particles of test_dsmc_moments.c's sample (the same seed and draws, so the
     * same bits): a two-temperature Maxwellian, T_t = 2, T_r = 0.5, u = (3, 0, -1). */
    const size_t n = 1003;
    const double kappa = 0.4;
    double *v = malloc(n * 3 * sizeof(double)), *w = malloc(n * 3 * sizeof(double));
    if (!CHECK(v && w, "alloc")) {
        free(v), free(w);
        return rg_test_done();
    }
    rg_test_drifting_sample(v, w, n, kappa);

    /* The AVX-512 evaluation (where this CPU has it) gives the portable one's bits: the first
     * 1003 particles of the sample at strides 3 and 6 (a partial last block of 8), and 1..9. */
    {
        double *v6 = malloc(1003 * 6 * sizeof(double));
        if (CHECK(v6 != NULL, "alloc")) {
            for (size_t i = 0; i < 1003; i++)
                for (int d = 0; d < 3; d++)
                    v6[6 * i + d] = v[3 * i + d], v6[6 * i + 3 + d] = w[3 * i + d];
            const size_t sizes[] = {1, 2, 7, 8, 9, 1003};
            int same = 1;
            for (int q = 0; q < 6; q++)
                for (int st = 0; st < 2; st++) {
                    const double *a = st ? v6 : v, *b = st ? v6 + 3 : w;
                    size_t stride = st ? 6 : 3;
                    uint64_t h1[2][61] = {{0}}, h2[2][61] = {{0}};
                    rg_histogram x1 = {60, 0.1, h1[0]}, y1 = {60, 0.1, h1[1]},
                                 x2 = {60, 0.1, h2[0]}, y2 = {60, 0.1, h2[1]};
                    rg_moments m1, m2;
                    rg_moments_compute(a, b, stride, sizes[q], kappa, &m1, &x1, &y1);
                    rg_moments_compute_portable(a, b, stride, sizes[q], kappa, &m2, &x2, &y2);
                    same &= memcmp(&m1, &m2, sizeof m1) == 0 && memcmp(h1, h2, sizeof h1) == 0;
                }
            CHECK(same, "the AVX-512 and portable moments and histograms are the same bits");
        }
        free(v6);
    }

    free(v), free(w);
    return rg_test_done();
}
