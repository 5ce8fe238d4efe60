/* bench_md.c — event-driven MD throughput: binary collisions per second per core of one replica
 * (one thread) in the bare loop, for a rough cooling gas α = 0.9, β = −0.5, κ = 0.4 from the
 * Maxwellian (θ0 = 1), at packing fractions φ = 0.01 and 0.05, with 32 000 and 256 000 particles.
 * Prints one JSON object.
 *
 * The loop is what a replica of an MD job does between its grid points: rg_md_system_alloc and
 * rg_md_system_init (not timed), a warm-up of 1 collision per particle (not timed: the first
 * events after the random placement are not typical), then rg_md_collide in chunks of n/2
 * collisions with rg_md_maintain between them (the job's maintenance period), timed; no
 * measurement. Beside the rate: events per collision (collisions, cell crossings and stale
 * events popped from the heap, per binary collision), the TC model's share, and the memory per
 * particle: RG_MD_BYTES_PER_PARTICLE (md.h's nominal figure) beside what rg_md_system_alloc
 * really allocates, counted from glibc's mallinfo2 before and after it. The allocation is the
 * arrays of md_system.c, a·n bytes for the per-particle records plus b·nc³ for the cell-list heads plus
 * c·nb for the event queue's buckets (a power of two ≥ n); a, b and c are fitted (least squares)
 * over allocations at several n and φ, whose cells and buckets per particle differ, so the count
 * follows the layout of md_system.c whatever it is. Timings are
 * wall clock on a possibly shared machine: every rate is the best of three runs (noise only ever
 * slows a run down).
 *   build/bench_md [collisions_per_particle] [--no-large]
 *     (default 5 collisions per particle timed; --no-large skips the 256 000 particles)
 *   build/bench_md [collisions_per_particle] --profile PHI
 *     one run of 32 000 particles at PHI, nothing else (no best of three, no clock estimate, no
 *     layout fit), for valgrind: its instruction and miss counts over the collisions printed
 *     (warm-up included) are per-collision figures that noise does not touch. */
#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "md.h"
#include "bench_util.h"

/* Bytes in use by malloc (small-block arenas and mmapped blocks). */
static double malloc_in_use(void)
{
    struct mallinfo2 mi = mallinfo2();
    return (double)mi.uordblks + (double)mi.hblkhd;
}

typedef struct {
    double rate;            /* collisions per second over the timed loop */
    double events_per_coll; /* events popped per binary collision, timed loop */
    double tc_fraction;     /* TC-model (elastic) collisions over all, timed loop */
    double init_seconds;    /* placement and first events */
    double bytes_measured;  /* what rg_md_system_alloc took, per particle */
    double cells_per_particle;
    int nc;
    int broken;
} md_figures;

/* One run of the bare loop; NaN rate when the system cannot be built or broke. */
static md_figures loop_rate(int64_t n, double phi, double Nmax)
{
    md_figures f;
    memset(&f, 0, sizeof f);
    f.rate = f.events_per_coll = f.tc_fraction = NAN;
    rg_md_system sys;
    rg_error err;
    double m0 = malloc_in_use();
    if (rg_md_system_alloc(&sys, n, phi, &err) != RG_OK) {
        fprintf(stderr, "bench_md: alloc n = %lld phi = %g: %s\n", (long long)n, phi,
                err.message);
        return f;
    }
    double m1 = malloc_in_use();
    size_t C = (size_t)sys.nc * (size_t)sys.nc * (size_t)sys.nc;
    f.nc = sys.nc;
    f.cells_per_particle = (double)C / (double)n;
    f.bytes_measured = (m1 - m0) / (double)n;
    rg_rng rng;
    rg_rng_seed(&rng, 7);
    double t0 = now();
    if (rg_md_system_init(&sys, 0.9, -0.5, 0.4, 1.0, &rng, &err) != RG_OK) {
        fprintf(stderr, "bench_md: init n = %lld phi = %g: %s\n", (long long)n, phi, err.message);
        rg_md_system_free(&sys);
        return f;
    }
    f.init_seconds = now() - t0;
    uint64_t per = (uint64_t)(0.5 * (double)n);
    if (per < 1)
        per = 1;
    /* Warm-up: 1 collision per particle, the same chunks. */
    for (uint64_t done = 0; done < (uint64_t)n && !sys.broken; done += per) {
        rg_md_collide(&sys, per);
        rg_md_maintain(&sys);
    }
    uint64_t c0 = sys.collisions, e0 = sys.events, tc0 = sys.tc_collisions;
    uint64_t total = (uint64_t)(Nmax * (double)n);
    t0 = now();
    for (uint64_t done = 0; done < total && !sys.broken; done += per) {
        rg_md_collide(&sys, per);
        rg_md_maintain(&sys);
    }
    double dt = now() - t0;
    f.broken = sys.broken;
    uint64_t dc = sys.collisions - c0;
    if (!sys.broken && dc > 0) {
        f.rate = (double)dc / dt;
        f.events_per_coll = (double)(sys.events - e0) / (double)dc;
        f.tc_fraction = (double)(sys.tc_collisions - tc0) / (double)dc;
    }
    rg_md_system_free(&sys);
    return f;
}

/* The allocation of rg_md_system_alloc at (n, φ), bytes, its cells nc³ and its event queue's
 * buckets (alloc only). */
static double alloc_bytes(int64_t n, double phi, double *cells, double *buckets)
{
    rg_md_system sys;
    rg_error err;
    double m0 = malloc_in_use();
    if (rg_md_system_alloc(&sys, n, phi, &err) != RG_OK)
        return NAN;
    double b = malloc_in_use() - m0;
    *cells = (double)sys.nc * (double)sys.nc * (double)sys.nc;
    *buckets = (double)(sys.q_mask + 1);
    rg_md_system_free(&sys);
    return b;
}

/* bytes = a·n + b·nc³ + c·nb fitted (GSL least squares, no intercept) over allocations of several
 * sizes and packing fractions (the cells and buckets per particle vary with both); the rms
 * residual in bytes shows how well it fits. */
static void fit_layout(double *a, double *b, double *c, double *rms)
{
    static const int64_t ns[] = {20000, 32000, 50000, 256000};
    static const double ps[] = {0.005, 0.01, 0.05, 0.2, RG_MD_PHI_MAX};
    *a = *b = *c = *rms = NAN;
    gsl_matrix *X = gsl_matrix_alloc(20, 3);
    gsl_vector *Y = gsl_vector_alloc(20), *C = gsl_vector_alloc(3);
    gsl_matrix *cov = gsl_matrix_alloc(3, 3);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(20, 3);
    int m = 0;
    if (X && Y && C && cov && w)
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 5; j++) {
                double cells, buckets, y = alloc_bytes(ns[i], ps[j], &cells, &buckets);
                if (!isfinite(y))
                    continue;
                gsl_matrix_set(X, (size_t)m, 0, (double)ns[i]);
                gsl_matrix_set(X, (size_t)m, 1, cells);
                gsl_matrix_set(X, (size_t)m, 2, buckets);
                gsl_vector_set(Y, (size_t)m, y);
                m++;
            }
    double chisq;
    if (m == 20 && gsl_multifit_linear(X, Y, C, cov, &chisq, w) == 0) {
        *a = gsl_vector_get(C, 0), *b = gsl_vector_get(C, 1), *c = gsl_vector_get(C, 2);
        *rms = sqrt(chisq / m);
    }
    gsl_multifit_linear_free(w);
    gsl_matrix_free(X), gsl_matrix_free(cov);
    gsl_vector_free(Y), gsl_vector_free(C);
}

/* Best of three: the highest rate; the other figures from that run. */
static md_figures best_of_3(int64_t n, double phi, double Nmax)
{
    md_figures best;
    memset(&best, 0, sizeof best);
    best.rate = NAN;
    for (int rep = 0; rep < 3; rep++) {
        md_figures f = loop_rate(n, phi, Nmax);
        if (rep == 0 || (isfinite(f.rate) && !(f.rate <= best.rate)))
            best = f;
    }
    return best;
}

static void print_num(const char *fmt, double x)
{
    if (isfinite(x))
        printf(fmt, x);
    else
        printf("null");
}

int main(int argc, char **argv)
{
    double Nmax = 5.0, profile = 0.0;
    int large = 1;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--no-large") == 0)
            large = 0;
        else if (strcmp(argv[i], "--profile") == 0 && i + 1 < argc && atof(argv[i + 1]) > 0)
            profile = atof(argv[++i]);
        else if (atof(argv[i]) > 0)
            Nmax = atof(argv[i]);
        else {
            fprintf(stderr,
                    "usage: bench_md [collisions_per_particle] [--no-large | --profile PHI]\n");
            return 2;
        }
    }
    if (profile > 0.0) {
        md_figures f = loop_rate(32000, profile, Nmax);
        printf("{\"profile\":{\"particles\":32000,\"phi\":%g,\"collisions\":%.0f,"
               "\"events_per_collision\":%.4f,\"rate\":%.4g}}\n",
               profile, (1.0 + Nmax) * 32000.0, f.events_per_coll, f.rate);
        return isfinite(f.rate) ? 0 : 1;
    }
    static const double phis[] = {0.01, 0.05};
    static const int64_t sizes[] = {32000, 256000};
    const char *size_names[] = {"32000", "256000"};
    int nsizes = large ? 2 : 1;
    md_figures fig[2][2];
    double wall[2][2];
    for (int s = 0; s < nsizes; s++)
        for (int p = 0; p < 2; p++) {
            double t0 = now();
            fig[p][s] = best_of_3(sizes[s], phis[p], Nmax);
            wall[p][s] = now() - t0;
        }
    double ghz = clock_ghz();
    printf("{\"collisions_per_particle\":%g,\"warm_up_collisions_per_particle\":1,"
           "\"alpha\":0.9,\"beta\":-0.5,\"kappa\":0.4,\"theta0\":1,\"large\":%s",
           Nmax, large ? "true" : "false");
    static const char *keys[] = {"per_core_loop", "events_per_collision", "tc_fraction",
                                 "cells_per_side", "init_seconds", "bench_wall_seconds_3_runs"};
    for (int k = 0; k < 6; k++) {
        printf(",\"%s\":{", keys[k]);
        for (int p = 0; p < 2; p++) {
            printf("%s\"phi_%g\":{", p ? "," : "", phis[p]);
            for (int s = 0; s < nsizes; s++) {
                const md_figures *f = &fig[p][s];
                printf("%s\"%s\":", s ? "," : "", size_names[s]);
                switch (k) {
                case 0: print_num("%.4g", f->rate); break;
                case 1: print_num("%.4f", f->events_per_coll); break;
                case 2: print_num("%.3g", f->tc_fraction); break;
                case 3: printf("%d", f->nc); break;
                case 4: print_num("%.3f", f->init_seconds); break;
                default: print_num("%.1f", wall[p][s]); break;
                }
            }
            printf("}");
        }
        printf("}");
    }
    if (isfinite(ghz)) {
        printf(",\"clock_ghz\":%.3g,\"cycles_per_collision\":{", ghz);
        for (int p = 0; p < 2; p++) {
            printf("%s\"phi_%g\":{", p ? "," : "", phis[p]);
            for (int s = 0; s < nsizes; s++) {
                printf("%s\"%s\":", s ? "," : "", size_names[s]);
                print_num("%.0f", ghz * 1e9 / fig[p][s].rate);
            }
            printf("}");
        }
        printf("}");
    }
    double fa, fb, fc, frms;
    fit_layout(&fa, &fb, &fc, &frms);
    printf(",\"bytes_per_particle\":{\"nominal_RG_MD_BYTES_PER_PARTICLE\":%g,"
           "\"allocated\":{",
           RG_MD_BYTES_PER_PARTICLE);
    for (int p = 0; p < 2; p++)
        for (int s = 0; s < nsizes; s++) {
            printf("%s\"phi_%g_%s\":{\"bytes\":", p || s ? "," : "", phis[p], size_names[s]);
            print_num("%.1f", fig[p][s].bytes_measured);
            printf(",\"cells_per_particle\":%.3f}", fig[p][s].cells_per_particle);
        }
    printf("},\"layout_fit\":{\"per_particle_arrays\":");
    print_num("%.2f", fa);
    printf(",\"per_cell_head\":");
    print_num("%.2f", fb);
    printf(",\"per_queue_bucket\":");
    print_num("%.2f", fc);
    printf(",\"rms_residual_bytes\":");
    print_num("%.0f", frms);
    printf("}},\"broken\":%s", fig[0][0].broken || fig[1][0].broken ||
                                      (large && (fig[0][1].broken || fig[1][1].broken))
                                  ? "true"
                                  : "false");
    printf(",\"note\":\"one replica, one thread, bare loop (collide in chunks of n/2, maintain "
           "between); best of 3, wall clock on a shared 2-core machine: noisy\"}\n");
    return 0;
}
