/* dsmc_stats.c — the statistics of a finished run: replica means with their standard errors,
 * and time averages over a window of the grid with errors across replicas or from batch means. */
#include <math.h>

#include "dsmc.h"

void rg_dsmc_curve(const rg_dsmc_result *res, int q, double *mean, double *se)
{
    int R = res->replicas;
    for (int k = 0; k < res->samples; k++) {
        double s = 0;
        for (int r = 0; r < R; r++)
            s += rg_dsmc_q(res, r, k, q);
        double m = s / R, ss = 0;
        for (int r = 0; r < R; r++) {
            double d = rg_dsmc_q(res, r, k, q) - m;
            ss += d * d;
        }
        mean[k] = m;
        if (se)
            se[k] = R > 1 ? sqrt(ss / (R - 1) / R) : NAN;
    }
}

/* Trapezoidal average of quantity q of replica r over grid points lo..hi (inclusive). */
static double trap_average(const rg_dsmc_result *res, const double *N, int r, int q, int lo,
                           int hi)
{
    if (hi <= lo)
        return rg_dsmc_q(res, r, lo, q);
    double s = 0;
    for (int k = lo; k < hi; k++)
        s += 0.5 * (rg_dsmc_q(res, r, k, q) + rg_dsmc_q(res, r, k + 1, q)) * (N[k + 1] - N[k]);
    double span = N[hi] - N[lo];
    if (span > 0)
        return s / span;
    double m = 0; /* all points at one N */
    for (int k = lo; k <= hi; k++)
        m += rg_dsmc_q(res, r, k, q);
    return m / (hi - lo + 1);
}

static void mean_se(const double *x, int n, double *mean, double *se)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += x[i];
    double m = s / n, ss = 0;
    for (int i = 0; i < n; i++)
        ss += (x[i] - m) * (x[i] - m);
    *mean = m;
    *se = n > 1 ? sqrt(ss / (n - 1) / n) : NAN;
}

int rg_dsmc_time_average(const rg_dsmc_result *res, const double *N, int q, double from,
                         double *mean, double *se)
{
    int S = res->samples, R = res->replicas, lo = 0;
    while (lo < S && N[lo] < from)
        lo++;
    *mean = *se = NAN;
    if (lo >= S)
        return 0;
    int hi = S - 1, used = hi - lo + 1;
    if (R >= 2) {
        double x[R];
        for (int r = 0; r < R; r++)
            x[r] = trap_average(res, N, r, q, lo, hi);
        mean_se(x, R, mean, se);
        return used;
    }
    /* One replica: batch means over 5 consecutive stretches of the window (each needing ≥ 2
     * grid points); the whole-window average is the estimate. Fewer than 4 batches give too
     * few degrees of freedom for an honest error: se stays NaN (null). */
    *mean = trap_average(res, N, 0, q, lo, hi);
    int B = used / 2 < 5 ? used / 2 : 5;
    if (B >= 4) {
        double x[5];
        for (int b = 0; b < B; b++) {
            int a = lo + (used * b) / B, e = lo + (used * (b + 1)) / B - 1;
            x[b] = trap_average(res, N, 0, q, a, e);
        }
        double m;
        mean_se(x, B, &m, se);
    }
    return used;
}
