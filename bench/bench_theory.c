/* bench_theory.c — full theory jobs (rg_job_run: stationary + eigenvalues + N_r + evolution on
 * the default grid + distributions) over a sweep of beta in [-0.98, 1] for alpha = 0.9 and 0.7.
 * Prints per-alpha median and maximum milliseconds per job and the sweep totals, as JSON.
 * Usage: bench_theory [points per sweep, default 400] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "job.h"
#include "params.h"

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    int n = argc > 1 ? atoi(argv[1]) : 400;
    if (n < 2)
        n = 2;
    static const double alphas[] = {0.9, 0.7};
    double *ms = malloc((size_t)n * sizeof *ms);
    if (ms == NULL)
        return 1;
    printf("{\"bench\":\"theory\",\"points\":%d,\"sweeps\":[", n);
    int failures = 0;
    for (int a = 0; a < 2; a++) {
        double total = 0.0, worst_beta = 0.0;
        for (int i = 0; i < n; i++) {
            double beta = -0.98 + 1.98 * i / (n - 1);
            char body[160];
            snprintf(body, sizeof body, "{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g}",
                     alphas[a], beta);
            rg_params p;
            rg_error err;
            json_t *doc = NULL;
            double t0 = now_ms();
            rg_status s = rg_params_from_text(body, strlen(body), NULL, &p, &err);
            if (s == RG_OK)
                s = rg_job_run(&p, NULL, &doc, &err);
            ms[i] = now_ms() - t0;
            total += ms[i];
            if (s != RG_OK) {
                failures++;
                fprintf(stderr, "alpha %g beta %g: %s\n", alphas[a], beta, err.message);
            }
            json_decref(doc);
        }
        double mx = 0.0;
        for (int i = 0; i < n; i++)
            if (ms[i] > mx) {
                mx = ms[i];
                worst_beta = -0.98 + 1.98 * i / (n - 1);
            }
        qsort(ms, (size_t)n, sizeof *ms, cmp);
        double med = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
        printf("%s{\"alpha\":%g,\"median_ms\":%.4g,\"max_ms\":%.4g,\"max_at_beta\":%.4g,"
               "\"sweep_total_ms\":%.5g}",
               a ? "," : "", alphas[a], med, mx, worst_beta, total);
    }
    printf("],\"failures\":%d}\n", failures);
    free(ms);
    return failures != 0;
}
