/* relax.h — the paper's relaxation period N_r (5 % criterion), shared by theory and DSMC.
 *
 * N_r of a quantity X is the N after which |(X - X_s)/X_s| < tol for ever (paper, text before
 * Fig. 2; supplement "Evolution equations"), with tol = RG_RELAX_TOL = 0.05. */
#ifndef RG_RELAX_H
#define RG_RELAX_H

#define RG_RELAX_TOL 0.05

/* X[0..n-1] sampled at increasing N[0..n-1]. Returns the crossing after the last sample that
 * violates the criterion, linearly interpolated between that sample and the next; N[0] when no
 * sample violates it. Returns INFINITY when the last sample still violates it (the series is
 * too short to say), and NAN when X_s == 0 (the relative criterion is undefined). */
double rg_relaxation_period(const double *N, const double *X, int n, double Xs, double tol);

#endif
