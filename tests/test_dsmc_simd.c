/* test_dsmc_simd.c — the DSMC engine's AVX-512 and AVX2 paths (dsmc.h) against its scalar
 * path, bit for bit. Split from test_dsmc.c so that a CPU with neither, where there is only one
 * path and nothing to compare, shows this test as Skipped (exit 77) rather than as a pass; a
 * path the CPU lacks is named as not compared. */
#include <stdio.h>
#include <string.h>

#include "dsmc.h"
#include "testlib.h"

/* A SIMD path is a faster evaluation of the same sequence of candidates: it must give the
 * scalar path's bits (particles, bounds, counters, τ) after collide calls that end anywhere in a
 * batch, maintenance passes and power-of-two rescaling, for systems small enough that batches
 * are full of shared particles (n = 2, 3, 17) and for larger ones. */
static void test_simd_matches_scalar(rg_dsmc_path path)
{
    /* (300000: large enough for the prefetching of the batches drawn ahead; one N only) */
    const int64_t sizes[] = {2, 3, 17, 400, 20000, 3000, 300000};
    const double params[][3] = {{0.9, 0.0, 1.0}, {0.5, 0.5, 0.3}, {1.0, 1.0, 2.0},
                                {0.9, -1.0, 1.0}, {0.2, -0.8, 1.0}, {1.0, 1.0, 50.0},
                                {0.9, 0.5, 1.0}};
    for (int q = 0; q < 7; q++) {
        rg_dsmc_system s[2];
        rg_error err;
        int ok = 1;
        for (int k = 0; k < 2; k++) {
            ok &= rg_dsmc_system_alloc(&s[k], sizes[q], &err) == RG_OK;
            s[k].simd = k ? (int)path : RG_DSMC_PORTABLE;
            s[k].rescale_below = 1e-2; /* rescale often */
            rg_rng rng;
            rg_rng_seed(&rng, 100 + (uint64_t)q);
            ok &= rg_dsmc_system_init(&s[k], params[q][0], params[q][1], 0.4, params[q][2], &rng,
                                      &err) == RG_OK;
        }
        if (!CHECK(ok, "n=%lld: alloc/init", (long long)sizes[q]))
            continue;
        uint64_t x = 12345 + (uint64_t)q;
        int same = 1, cycle = 0;
        uint64_t total = sizes[q] > 100000 ? (uint64_t)sizes[q]
                                           : (uint64_t)(40.0 * (double)sizes[q]) + 200;
        while (s[0].collisions < total && same) {
            x = x * 6364136223846793005ULL + 1442695040888963407ULL;
            uint64_t m = (x >> 33) % (uint64_t)(sizes[q] + 40) + 1;
            for (int k = 0; k < 2; k++) {
                rg_dsmc_collide(&s[k], m);
                if (cycle % 3 == 2)
                    rg_dsmc_maintain(&s[k]);
            }
            size_t n = (size_t)sizes[q];
            same = memcmp(s[0].p, s[1].p, n * RG_DSMC_STRIDE * sizeof(double)) == 0 &&
                   memcmp(s[0].s, s[1].s, n * sizeof(float)) == 0 &&
                   s[0].collisions == s[1].collisions && s[0].candidates == s[1].candidates &&
                   s[0].inv_g_sum == s[1].inv_g_sum && s[0].tau == s[1].tau &&
                   s[0].smax == s[1].smax && s[0].scale_exp == s[1].scale_exp &&
                   s[0].broken == s[1].broken && s[0].t0 == s[1].t0 &&
                   s[0].nfast == s[1].nfast && s[0].fast_cap == s[1].fast_cap &&
                   memcmp(s[0].fast, s[1].fast, s[0].nfast * sizeof(uint32_t)) == 0 &&
                   memcmp(s[0].in_fast, s[1].in_fast, n) == 0;
            cycle++;
        }
        CHECK(same && !s[0].broken, "n=%lld alpha=%g beta=%g: %s and scalar paths identical "
              "(%d calls, %llu collisions, %d rescales)", (long long)sizes[q], params[q][0],
              params[q][1], path == RG_DSMC_AVX2 ? "AVX2" : "AVX-512", cycle, (unsigned long long)s[0].collisions, s[0].scale_exp);
        rg_dsmc_system_free(&s[0]);
        rg_dsmc_system_free(&s[1]);
    }
}

int main(void)
{
    int avx512 = rg_dsmc_path_available(RG_DSMC_AVX512), avx2 = rg_dsmc_path_available(RG_DSMC_AVX2);
    if (!avx512 && !avx2)
        return rg_test_skip("this CPU has neither AVX-512 (avx512f, dq, vl, bw, bmi, bmi2) nor AVX2 "
                            "(avx2, bmi, bmi2): only the scalar path exists here, nothing to compare");
    if (avx512)
        test_simd_matches_scalar(RG_DSMC_AVX512);
    else
        printf("# no AVX-512 on this CPU: that path not compared\n");
    if (avx2)
        test_simd_matches_scalar(RG_DSMC_AVX2);
    else
        printf("# no AVX2 on this CPU: that path not compared\n");
    return rg_test_done();
}
