/* bench_dsmc.c — DSMC throughput: accepted collisions per second per core at 10^5 and 10^6
 * particles, memory per particle, and the speed-up from 1 to 2 threads (two replicas).
 * Prints one JSON object. Timings are wall clock on a possibly shared machine: noisy.
 *   build/bench_dsmc [collisions_per_particle]   (default 20) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "dsmc.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Collisions per second of one replica in the bare loop (no measurement). */
static double loop_rate(int64_t n, double Nmax, double *accept)
{
    rg_dsmc_system sys;
    rg_error err;
    if (rg_dsmc_system_alloc(&sys, n, &err) != RG_OK)
        return NAN;
    rg_rng rng;
    rg_rng_seed(&rng, 7);
    rg_dsmc_system_init(&sys, 0.9, 0.0, 0.4, 1.0, &rng, &err);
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
    double acc5, acc6;
    double r5 = loop_rate(100000, Nmax, &acc5);
    double r6 = loop_rate(1000000, Nmax / 2, &acc6);
    double w1, w2;
    double t1 = run_rate(100000, Nmax, 1, &w1);
    double t2 = run_rate(100000, Nmax, 2, &w2);
    printf("{\"collisions_per_particle\":%g,"
           "\"per_core_loop\":{\"1e5\":%.4g,\"1e6\":%.4g},"
           "\"acceptance\":{\"1e5\":%.4f,\"1e6\":%.4f},"
           "\"bytes_per_particle\":%d,"
           "\"run_2_replicas_1e5\":{\"threads_1\":{\"collisions_per_second\":%.4g,\"wall\":%.3f},"
           "\"threads_2\":{\"collisions_per_second\":%.4g,\"wall\":%.3f},\"speedup\":%.3f},"
           "\"note\":\"wall-clock on a shared 2-core machine: noisy\"}\n",
           Nmax, r5, r6, acc5, acc6, (int)(2 * 4 * sizeof(double)), t1, w1, t2, w2, w1 / w2);
    return 0;
}
