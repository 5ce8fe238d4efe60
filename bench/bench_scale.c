/* bench_scale.c — how the cost per collision grows with the system's size, in one run: MD
 * collisions per second (one replica, one thread, α 0.9, β −0.5, κ 0.4) at 32 000, 256 000 and
 * 10^6 particles, φ 0.01 and 0.05, and DSMC (α 0.9, β 0) at 10^5, 10^6 and 10^7 particles on
 * each SIMD path this CPU runs, with the bytes per particle. Beside the rates, the ratios the
 * engines are held to: MD's cost at 256 000 over that at 32 000, DSMC's rate at 10^7 over 10^5,
 * AVX2's over AVX-512's.
 *
 * Both loops are what a replica does between grid points: collide in chunks of n/2 collisions,
 * maintain between them, no measurement; alloc, init and (MD) one warm-up collision per
 * particle are not timed. The time is the process's CPU time (on a quiet machine, the wall
 * time): every rate is the best of `reps` runs (noise only ever slows a run down), the sizes
 * interleaved within each round.
 *   build/bench_scale [collisions_per_particle] [reps] [--md-only|--dsmc-only]
 *     (defaults 2 and 3; the largest systems run a quarter of the collisions per particle) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dsmc.h"
#include "md.h"
#include "bench_util.h"

/* This process's CPU seconds: on a loaded machine a run's wall time counts the time others ran,
 * its CPU time not (it still counts their share of the caches). */
static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double md_rate(int64_t n, double phi, double Nmax)
{
    rg_md_system sys;
    rg_error err;
    if (rg_md_system_alloc(&sys, n, phi, &err) != RG_OK)
        return NAN;
    rg_rng rng;
    rg_rng_seed(&rng, 7);
    double rate = NAN;
    if (rg_md_system_init(&sys, 0.9, -0.5, 0.4, 1.0, &rng, &err) == RG_OK) {
        uint64_t per = (uint64_t)(0.5 * (double)n);
        for (uint64_t done = 0; done < (uint64_t)n && !sys.broken; done += per)
            rg_md_collide(&sys, per), rg_md_maintain(&sys);
        uint64_t c0 = sys.collisions, total = (uint64_t)(Nmax * (double)n);
        double t0 = cpu_now();
        for (uint64_t done = 0; done < total && !sys.broken; done += per)
            rg_md_collide(&sys, per), rg_md_maintain(&sys);
        double dt = cpu_now() - t0;
        if (!sys.broken)
            rate = (double)(sys.collisions - c0) / dt;
    }
    rg_md_system_free(&sys);
    return rate;
}

static double dsmc_rate(int64_t n, int path, double Nmax)
{
    rg_dsmc_system sys;
    rg_error err;
    if (rg_dsmc_system_alloc(&sys, n, &err) != RG_OK)
        return NAN;
    sys.simd = path;
    rg_rng rng;
    rg_rng_seed(&rng, 7);
    double rate = NAN;
    if (rg_dsmc_system_init(&sys, 0.9, 0.0, 0.4, 1.0, &rng, &err) == RG_OK) {
        uint64_t per = (uint64_t)(0.5 * (double)n), total = (uint64_t)(Nmax * (double)n);
        double t0 = cpu_now();
        for (uint64_t done = 0; done < total; done += per)
            rg_dsmc_collide(&sys, per), rg_dsmc_maintain(&sys);
        rate = (double)sys.collisions / (cpu_now() - t0);
    }
    rg_dsmc_system_free(&sys);
    return rate;
}

int main(int argc, char **argv)
{
    double Nmax = 2.0;
    int reps = 3, do_md = 1, do_dsmc = 1, npos = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--md-only") == 0)
            do_dsmc = 0;
        else if (strcmp(argv[i], "--dsmc-only") == 0)
            do_md = 0;
        else if (npos++ == 0)
            Nmax = atof(argv[i]);
        else
            reps = atoi(argv[i]);
    }
    if (!(Nmax > 0) || reps < 1) {
        fprintf(stderr, "usage: bench_scale [collisions_per_particle] [reps] "
                        "[--md-only|--dsmc-only]\n");
        return 2;
    }
    const int64_t mdn[3] = {32000, 256000, 1000000};
    const double phis[2] = {0.01, 0.05};
    const int64_t dn[3] = {100000, 1000000, 10000000};
    const char *pname[3] = {"portable", "avx512", "avx2"};
    int have[3] = {1, rg_dsmc_path_available(RG_DSMC_AVX512), rg_dsmc_path_available(RG_DSMC_AVX2)};
    double md[2][3] = {{0}}, ds[3][3] = {{0}};
    for (int rep = 0; rep < reps; rep++) {
        for (int f = 0; f < 2 && do_md; f++)
            for (int k = 0; k < 3; k++)
                md[f][k] = fmax(md[f][k], md_rate(mdn[k], phis[f], k == 2 ? Nmax / 4 : Nmax));
        for (int k = 0; k < 3 && do_dsmc; k++)
            for (int q = 0; q < 3; q++)
                if (have[q])
                    ds[q][k] = fmax(ds[q][k], dsmc_rate(dn[k], q, k == 2 ? Nmax / 4 : Nmax));
    }
    printf("{\"collisions_per_particle\":%g,\"best_of\":%d", Nmax, reps);
    if (do_md) {
        printf(",\"md\":{\"bytes_per_particle\":%g", RG_MD_BYTES_PER_PARTICLE);
        for (int f = 0; f < 2; f++)
            printf(",\"phi_%g\":{\"32000\":%.4g,\"256000\":%.4g,\"1000000\":%.4g,"
                   "\"cost_256k_over_32k\":%.3f}",
                   phis[f], md[f][0], md[f][1], md[f][2], md[f][0] / md[f][1]);
        printf("}");
    }
    if (do_dsmc) {
        printf(",\"dsmc\":{\"bytes_per_particle\":%g", RG_DSMC_BYTES_PER_PARTICLE);
        for (int q = 0; q < 3; q++)
            if (have[q])
                printf(",\"%s\":{\"1e5\":%.4g,\"1e6\":%.4g,\"1e7\":%.4g,\"rate_1e7_over_1e5\":%.3f}",
                       pname[q], ds[q][0], ds[q][1], ds[q][2], ds[q][2] / ds[q][0]);
        if (have[1] && have[2])
            printf(",\"avx2_over_avx512\":{\"1e5\":%.3f,\"1e6\":%.3f,\"1e7\":%.3f}",
                   ds[2][0] / ds[1][0], ds[2][1] / ds[1][1], ds[2][2] / ds[1][2]);
        printf("}");
    }
    printf(",\"note\":\"collisions per second, one thread; best of %d, per CPU second (the "
           "process's CPU time)\"}\n", reps);
    return 0;
}
