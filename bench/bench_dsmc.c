/* bench_dsmc.c — DSMC throughput: accepted collisions per second per core at 10^5 and 10^6
 * particles, memory per particle, and the speed-up from 1 to 2 threads (two replicas).
 * Prints one JSON object (and the scalar path's loop rate when the AVX-512 path is in use).
 * Timings are wall clock on a possibly shared machine, so every figure is the best of three runs
 * (noise only ever slows a run down). To compare machines, it also prints the loop at 3·10^4
 * particles (1.7 MB: within a 2 MB L2, so the loop nearly without its memory misses) and the
 * core clock measured with a chain of dependent adds, hence cycles per collision. The long-run
 * line compares the rate over N = 0…3000 at α = 0.5 (cooling through 1e-300) with N = 0…150.
 *   build/bench_dsmc [collisions_per_particle]   (default 20; the 10^6 loop runs half of it) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "dsmc.h"
#include "params.h"
#include "bench_util.h"

/* Collisions per second of one replica in the bare loop (collisions and the maintenance passes,
 * no measurement), on the AVX-512 path when simd and the CPU has it, else the scalar one. */
static double loop_rate_at(int64_t n, double alpha, double Nmax, int simd, double *accept)
{
    rg_dsmc_system sys;
    rg_error err;
    if (rg_dsmc_system_alloc(&sys, n, &err) != RG_OK)
        return NAN;
    if (!simd)
        sys.simd = RG_DSMC_PORTABLE;
    rg_rng rng;
    rg_rng_seed(&rng, 7);
    rg_dsmc_system_init(&sys, alpha, 0.0, 0.4, 1.0, &rng, &err);
    uint64_t per = (uint64_t)(0.5 * (double)n), total = (uint64_t)(Nmax * (double)n);
    double t0 = now();
    for (uint64_t done = 0; done < total; done += per) {
        rg_dsmc_collide(&sys, per);
        rg_dsmc_maintain(&sys);
    }
    double dt = now() - t0;
    *accept = (double)sys.collisions / (double)sys.candidates;
    double rate = (double)sys.collisions / dt;
    rg_dsmc_system_free(&sys);
    return rate;
}

static double loop_rate(int64_t n, double Nmax, int simd, double *accept)
{
    return loop_rate_at(n, 0.9, Nmax, simd, accept);
}

/* Wall rate of a full rg_dsmc_run (grid of 50 log points, two replicas). */
static double run_rate(int64_t n, double Nmax, int threads, double *wall)
{
    rg_dsmc_config cfg = {0};
    double N[50];
    rg_params p = {0};
    p.collisions = Nmax, p.samples = 50, p.spacing = RG_SPACING_LOG;
    rg_grid_fill(&p, N);
    cfg.alpha = 0.9, cfg.beta = 0.0, cfg.kappa = 0.4, cfg.theta0 = 1.0;
    cfg.particles = n, cfg.replicas = 2, cfg.seed = 3, cfg.threads = threads;
    cfg.N = N, cfg.samples = 50, cfg.hist_from = Nmax / 2;
    rg_dsmc_result res;
    rg_error err;
    double t0 = now();
    if (rg_dsmc_run(&cfg, NULL, &res, &err) != RG_OK)
        return NAN;
    *wall = now() - t0;
    double rate = (double)res.collisions / *wall;
    rg_dsmc_result_free(&res);
    return rate;
}

int main(int argc, char **argv)
{
    double Nmax = argc > 1 ? atof(argv[1]) : 20.0;
    int simd = rg_dsmc_simd_available();
    double acc5 = NAN, acc6 = NAN, acc3 = NAN, r5 = 0, r6 = 0, r3 = 0, s5 = 0, t1 = 0, t2 = 0,
           w1 = INFINITY, w2 = INFINITY;
    for (int rep = 0; rep < 3; rep++) {
        double a, b, w;
        r5 = fmax(r5, loop_rate(100000, Nmax, 1, &acc5));
        r6 = fmax(r6, loop_rate(1000000, Nmax / 2, 1, &acc6));
        r3 = fmax(r3, loop_rate(30000, Nmax, 1, &acc3));
        if (simd)
            s5 = fmax(s5, loop_rate(100000, Nmax / 4, 0, &a));
        a = run_rate(100000, Nmax, 1, &w);
        if (w < w1)
            w1 = w, t1 = a;
        b = run_rate(100000, Nmax, 2, &w);
        if (w < w2)
            w2 = w, t2 = b;
    }
    /* The long run: at α = 0.5 the gas cools through 1e-300 by N ≈ 900 and to ~1e-1100 at
     * N = 3000; the rate over the whole run against the first 150 collisions per particle
     * (same size, 2·10^4 particles) shows whether anything slows down as it cools. Best of 2. */
    double rs = 0, rl = 0, accs = NAN, accl = NAN;
    for (int rep = 0; rep < 2; rep++) {
        rs = fmax(rs, loop_rate_at(20000, 0.5, 150, 1, &accs));
        rl = fmax(rl, loop_rate_at(20000, 0.5, 3000, 1, &accl));
    }
    double ghz = clock_ghz();
    printf("{\"collisions_per_particle\":%g,\"simd\":%s,"
           "\"per_core_loop\":{\"1e5\":%.4g,\"1e6\":%.4g,\"3e4\":%.4g},",
           Nmax, simd ? "\"avx512\"" : "null", r5, r6, r3);
    if (isfinite(ghz))
        printf("\"clock_ghz\":%.3g,"
               "\"cycles_per_collision\":{\"1e5\":%.0f,\"1e6\":%.0f,\"3e4\":%.0f},",
               ghz, ghz * 1e9 / r5, ghz * 1e9 / r6, ghz * 1e9 / r3);
    if (simd)
        printf("\"per_core_loop_scalar_path\":{\"1e5\":%.4g},", s5);
    printf("\"acceptance_per_candidate\":{\"1e5\":%.4f,\"1e6\":%.4f,\"3e4\":%.4f},"
           "\"bytes_per_particle\":%g,"
           "\"run_2_replicas_1e5\":{\"threads_1\":{\"collisions_per_second\":%.4g,\"wall\":%.3f},"
           "\"threads_2\":{\"collisions_per_second\":%.4g,\"wall\":%.3f},\"speedup\":%.3f},"
           "\"long_run_alpha_0.5_2e4\":{\"N_0_150\":%.4g,\"N_0_3000\":%.4g,\"ratio\":%.3f,"
           "\"acceptance\":{\"N_0_150\":%.4f,\"N_0_3000\":%.4f}},"
           "\"note\":\"best of 3 (long run: of 2), wall clock on a shared 2-core machine: noisy\"}\n",
           acc5, acc6, acc3, RG_DSMC_BYTES_PER_PARTICLE, t1, w1, t2, w2, w1 / w2, rs, rl, rl / rs,
           accs, accl);
    return 0;
}
