/* relax.c — see relax.h. */
#include "relax.h"

#include <math.h>

double rg_relaxation_period(const double *N, const double *X, int n, double Xs, double tol)
{
    if (Xs == 0.0 || !isfinite(Xs))
        return NAN;
    double scale = fabs(Xs);
    int last = -1;
    for (int i = 0; i < n; i++)
        if (!(fabs(X[i] - Xs) < tol * scale))
            last = i;
    if (last < 0)
        return N[0];
    if (last == n - 1)
        return INFINITY;
    /* The relative deviation goes from >= tol at N[last] to < tol at N[last+1]. */
    double d0 = fabs(X[last] - Xs) / scale, d1 = fabs(X[last + 1] - Xs) / scale;
    double f = d0 > d1 ? (d0 - tol) / (d0 - d1) : 0.0;
    if (f < 0.0 || !isfinite(f))
        f = 0.0;
    if (f > 1.0)
        f = 1.0;
    return N[last] + f * (N[last + 1] - N[last]);
}
