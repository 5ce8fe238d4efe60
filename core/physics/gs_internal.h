/* gs_internal.h — what gs_equations.c gives gs.c beyond gs.h. */
#ifndef RG_GS_INTERNAL_H
#define RG_GS_INTERNAL_H

#include "gs.h"

/* The right-hand sides at fixed theta as F0 + G a, a = (a20, a02, a11, a00_1): exact, since
 * they are linear in the cumulants. G[i][k] is row-major 5 x 4. */
void gs_rhs_linear(double alpha, double beta, double kappa, double theta, double F0[RG_GS_DIM],
                   double G[RG_GS_DIM][4]);

/* The integrator's log variables y = (ln θ, ln(1+a20), ln(1+a02), ln(1+a11),
 * ln(1+a11+5/2 a00_1)) <-> the state; y_from_state returns -1 where a log is undefined. */
void gs_state_from_y(const double *y, rg_gs_state *s);
int gs_y_from_state(const rg_gs_state *s, double *y);

#endif
