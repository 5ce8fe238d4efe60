/* gs.c — the Grad–Sonine theory's solutions: the stationary state, the evolution in N, the
 * linear stability (eigenvalues) and the relaxation periods. The equations themselves (the
 * collisional moments and the right-hand sides) are in gs_equations.c. See gs.h; equation
 * numbers are the supplement's of Vega Reyes, Santos, Kremer, PRE 89, 020202(R) (2014). */
#include "gs.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_deriv.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_roots.h>

#include "gs_internal.h"
#include "relax.h"

/* ODE tolerances (relative, absolute on the log variables) for every evolution. */
#define GS_EPS_REL 1e-10
#define GS_EPS_ABS 1e-12
/* Stationary residuals must be below this (max over the five right-hand sides). */
#define GS_RESIDUAL_TOL 1e-10
/* A stationary cumulant smaller than this in magnitude is zero up to rounding (it is exactly
 * zero only at alpha = 1, beta = 1): its relative relaxation criterion is undefined. */
#define GS_ZERO_CUMULANT 1e-13
/* An evolution within this distance (max over the log variables) of the stationary state has
 * settled: it stays there to rounding, since the stationary state is stable. */
#define GS_SETTLED 1e-13
/* Above this slowest relaxation scale (in N) the evolution is integrated with the implicit BDF
 * (stiff: the fast rates are ~1 per collision). Measured crossover of the cost: ~100-200. */
#define GS_STIFF_TAU 150.0
/* ... and when theta0 and the stationary theta differ by more than a factor e^9 ~ 8000
 * (measured: rk8pd 1 ms vs BDF 4 ms at a factor 1000, 300 ms vs 5 ms at 10^6). */
#define GS_STIFF_THETA_LOG 9.0

/* ------------------------------------------------------------------------------------------
 * Stationary state.
 * ------------------------------------------------------------------------------------------ */
typedef struct {
    double alpha, beta, kappa;
} gs_coeffs;

/* At fixed theta the five stationarity conditions F0 + G a = 0 are linear in the four
 * cumulants, so a stationary theta is a zero of det[F0 | G] (5 x 5). This is the supplement's
 * elimination (solve four equations for the cumulants, insert them in the a02 one: the
 * tenth-degree equation in theta) without its poles: where the four-equation system is
 * singular or ill-conditioned (alpha -> 1, beta -> -1, where a02 hardly enters the other four)
 * the determinant stays smooth. Rows are scaled to unit max-norm (the sign is unchanged). */
static void stationary_matrix(const gs_coeffs *c, double theta, double M[25])
{
    double F0[RG_GS_DIM], G[RG_GS_DIM][4];
    gs_rhs_linear(c->alpha, c->beta, c->kappa, theta, F0, G);
    for (int i = 0; i < RG_GS_DIM; i++) {
        double row[5] = {F0[i], G[i][0], G[i][1], G[i][2], G[i][3]}, sc = 0.0;
        for (int k = 0; k < 5; k++)
            sc = fmax(sc, fabs(row[k]));
        if (!(sc > 0.0))
            sc = 1.0;
        for (int k = 0; k < 5; k++)
            M[5 * i + k] = row[k] / sc;
    }
}

static double det_of_lntheta(double lt, void *params)
{
    double M[25];
    stationary_matrix(params, exp(lt), M);
    gsl_matrix_view Mv = gsl_matrix_view_array(M, 5, 5);
    size_t pdata[5];
    gsl_permutation perm = {5, pdata};
    int sign;
    gsl_linalg_LU_decomp(&Mv.matrix, &perm, &sign);
    double d = gsl_linalg_LU_det(&Mv.matrix, sign);
    return isfinite(d) ? d : 1e300; /* GSL refuses non-finite values; never expected */
}

/* The cumulants at a stationary theta: the null vector (1, a) of [F0 | G], from the SVD. */
static int cumulants_at(const gs_coeffs *c, double theta, rg_gs_state *s)
{
    double M[25], V[25], S[5], work[5];
    stationary_matrix(c, theta, M);
    gsl_matrix_view Mv = gsl_matrix_view_array(M, 5, 5), Vv = gsl_matrix_view_array(V, 5, 5);
    gsl_vector_view Sv = gsl_vector_view_array(S, 5), Wv = gsl_vector_view_array(work, 5);
    if (gsl_linalg_SV_decomp(&Mv.matrix, &Vv.matrix, &Sv.vector, &Wv.vector) != GSL_SUCCESS)
        return -1;
    /* Singular values come sorted in decreasing order: the last column of V is the null vector. */
    double v0 = V[5 * 0 + 4];
    if (!(fabs(v0) > 0.0))
        return -1;
    s->theta = theta;
    s->a20 = V[5 * 1 + 4] / v0;
    s->a02 = V[5 * 2 + 4] / v0;
    s->a11 = V[5 * 3 + 4] / v0;
    s->a00_1 = V[5 * 4 + 4] / v0;
    return 0;
}

static double max_residual(const gs_coeffs *c, const rg_gs_state *s)
{
    double f[RG_GS_DIM], r = 0.0;
    rg_gs_rhs(c->alpha, c->beta, c->kappa, s, f);
    for (int i = 0; i < RG_GS_DIM; i++)
        r = fmax(r, fabs(f[i]));
    return isfinite(r) ? r : INFINITY;
}

static int physical(const rg_gs_state *s)
{
    double y[RG_GS_DIM];
    return gs_y_from_state(s, y) == 0;
}

/* Brent on [lo, hi] (in ln theta), which brackets a sign change. 0 and *out on a valid root. */
static int brent(gsl_root_fsolver *fs, const gs_coeffs *c, double lo, double hi,
                 rg_gs_state *out)
{
    gsl_function F = {det_of_lntheta, (void *)c};
    if (gsl_root_fsolver_set(fs, &F, lo, hi) != GSL_SUCCESS)
        return -1;
    for (int it = 0; it < 200; it++) {
        if (gsl_root_fsolver_iterate(fs) != GSL_SUCCESS)
            return -1;
        double a = gsl_root_fsolver_x_lower(fs), b = gsl_root_fsolver_x_upper(fs);
        if (gsl_root_test_interval(a, b, 1e-15, 0.0) == GSL_SUCCESS)
            break;
    }
    double r = gsl_root_fsolver_root(fs);
    if (cumulants_at(c, exp(r), out) != 0)
        return -1;
    if (!(max_residual(c, out) < GS_RESIDUAL_TOL) || !physical(out))
        return -1;
    return 0;
}

/* Smooth spheres (beta = -1, beta~ = 0): mu02 = mu04 = 0 and no moment depends on theta or a02
 * (each such term carries beta~), so Eq. (evoa02) reads d ln(1+a02)/dtau = 0: a02 keeps its
 * initial value, 0 from the Maxwellian. Eqs. (evoa20), (evoa11), (evob) are then linear in
 * (a20, a11, a00_1) alone and their solution is the stationary point of the cumulants (the
 * formulas give a11 = a00_1 = 0: their equations are homogeneous in (a11, a00_1), and a20 the
 * L-form smooth value). Eq. (evotheta) is d ln theta/dtau = (2/3) mu20 >= 0: theta = INFINITY
 * (alpha < 1), or NAN where mu20 = 0 (alpha = 1: theta stays at theta0). The decoupling is
 * checked, not assumed: a nonzero a02 row or column is an internal error. */
static rg_status smooth_stationary(const gs_coeffs *c, rg_gs_state *out, rg_error *err)
{
    double F0[RG_GS_DIM], G[RG_GS_DIM][4];
    gs_rhs_linear(c->alpha, c->beta, c->kappa, 1.0, F0, G);
    int coupled = F0[2] != 0.0;
    for (int k = 0; k < 4; k++)
        coupled |= G[2][k] != 0.0;
    for (int i = 0; i < RG_GS_DIM; i++)
        coupled |= G[i][1] != 0.0;
    if (coupled)
        return rg_fail(err, RG_EINTERNAL, "beta", "smooth spheres: a02 is not decoupled");
    static const int rows[3] = {1, 3, 4}, cols[3] = {0, 2, 3}; /* a20, a11, a00_1 */
    double A[9], b[3], x[3];
    for (int i = 0; i < 3; i++) {
        b[i] = -F0[rows[i]];
        for (int j = 0; j < 3; j++)
            A[3 * i + j] = G[rows[i]][cols[j]];
    }
    gsl_matrix_view Av = gsl_matrix_view_array(A, 3, 3);
    gsl_vector_view bv = gsl_vector_view_array(b, 3), xv = gsl_vector_view_array(x, 3);
    size_t pdata[3];
    gsl_permutation perm = {3, pdata};
    int sign;
    gsl_linalg_LU_decomp(&Av.matrix, &perm, &sign);
    if (gsl_linalg_LU_det(&Av.matrix, sign) == 0.0 ||
        gsl_linalg_LU_solve(&Av.matrix, &perm, &bv.vector, &xv.vector) != GSL_SUCCESS)
        return rg_fail(err, RG_ENOROOT, "alpha",
                       "smooth spheres: the cumulant equations are singular (alpha = %g)",
                       c->alpha);
    rg_gs_state s = {1.0, x[0] + 0.0, 0.0, x[1] + 0.0, x[2] + 0.0}; /* + 0.0: no -0 */
    double f[RG_GS_DIM], r = 0.0;
    rg_gs_rhs(c->alpha, c->beta, c->kappa, &s, f);
    for (int i = 1; i < RG_GS_DIM; i++)
        r = fmax(r, fabs(f[i]));
    if (!(r < GS_RESIDUAL_TOL) || !physical(&s))
        return rg_fail(err, RG_ENOROOT, "beta",
                       "smooth spheres: no physical stationary cumulants (alpha = %g)", c->alpha);
    s.theta = f[0] > 0.0 ? INFINITY : NAN;
    *out = s;
    return RG_OK;
}

static rg_status stationary_with(gsl_root_fsolver *fs, double alpha, double beta, double kappa,
                                 rg_gs_state *out, rg_error *err)
{
    const gs_coeffs c = {alpha, beta, kappa};
    if (rg_gs_is_smooth(beta))
        return smooth_stationary(&c, out, err);
    const double tm = rg_gs_theta_maxwell(alpha, beta, kappa);
    if (!(tm > 0.0 && isfinite(tm)))
        return rg_fail(err, RG_ENOROOT, "beta", "the Maxwellian estimate of theta is %g", tm);
    /* Walk outwards from the estimate in ln theta, alternately up and down, and take the first
     * sign change that holds a valid root: the one nearest the estimate. */
    const double l0 = log(tm), step = log(1.02);
    double g0 = det_of_lntheta(l0, (void *)&c);
    if (g0 == 0.0 && cumulants_at(&c, tm, out) == 0 && physical(out) &&
        max_residual(&c, out) < GS_RESIDUAL_TOL)
        return RG_OK;
    double lhi = l0, ghi = g0, llo = l0, glo = g0;
    for (int k = 1; k <= 400; k++) { /* up to a factor 1.02^400 ~ 2750 either way */
        double l = l0 + k * step, g = det_of_lntheta(l, (void *)&c);
        if ((g > 0) != (ghi > 0) && brent(fs, &c, lhi, l, out) == 0)
            return RG_OK;
        lhi = l;
        ghi = g;
        l = l0 - k * step;
        g = det_of_lntheta(l, (void *)&c);
        if ((g > 0) != (glo > 0) && brent(fs, &c, l, llo, out) == 0)
            return RG_OK;
        llo = l;
        glo = g;
    }
    return rg_fail(err, RG_ENOROOT, "beta",
                   "no physical stationary root of the GS equations near the Maxwellian estimate "
                   "theta = %.6g (alpha = %g, beta = %g, kappa = %g)",
                   tm, alpha, beta, kappa);
}

rg_status rg_gs_stationary(double alpha, double beta, double kappa, rg_gs_state *out,
                           rg_error *err)
{
    gsl_root_fsolver *fs = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (fs == NULL)
        return rg_fail(err, RG_ENOMEM, "", "out of memory (root solver)");
    rg_status st = stationary_with(fs, alpha, beta, kappa, out, err);
    gsl_root_fsolver_free(fs);
    return st;
}

/* ------------------------------------------------------------------------------------------
 * Workspace and the ODE system in N.
 * y = (ln theta, ln(1+a20), ln(1+a02), ln(1+a11), ln(1+a11+5a00/2), tau);
 * dy/dN = (dy/dtau) / (1 - a20/16) and dtau/dN = 1/(1 - a20/16) (docs/DESIGN.md, "Physics conventions").
 * ------------------------------------------------------------------------------------------ */
#define ODE_DIM (RG_GS_DIM + 1)

struct rg_gs_work {
    gs_coeffs c;
    gsl_odeiv2_system sys;
    gsl_odeiv2_driver *drv;      /* the one in use: rk, or bdf for a stiff evolution */
    gsl_odeiv2_driver *rk, *bdf; /* explicit rk8pd; implicit msbdf (with ode_jac) */
    gsl_root_fsolver *root;
    gsl_eigen_nonsymm_workspace *eig, *eig3; /* 5 x 5; 3 x 3 for smooth spheres */
    gsl_matrix *J, *J3;
    gsl_vector_complex *eval, *eval3;
    /* Accepted steps of the relaxation run: N and y, grown on demand. */
    double *steps;
    size_t nsteps, cap;
    double *series; /* one quantity along the steps, for rg_relaxation_period */
    double *Nser;
};

static void jac_y(const gs_coeffs *c, const rg_gs_state *s, double Fy[RG_GS_DIM][RG_GS_DIM]);

static int ode_rhs(double t, const double y[], double dydt[], void *params)
{
    (void)t;
    const gs_coeffs *c = params;
    rg_gs_state s;
    gs_state_from_y(y, &s);
    double f[RG_GS_DIM];
    rg_gs_rhs(c->alpha, c->beta, c->kappa, &s, f);
    double dNdtau = 1.0 - s.a20 / 16.0;
    /* A trial state out of the domain (a too long trial step when the rates are huge, e.g. at
     * theta0 far from theta_s): GSL_EDOM makes the evolve halve the step and retry (GSL_EBADFUNC
     * would end the integration). */
    if (!(dNdtau > 0.0) || !isfinite(f[0] + f[1] + f[2] + f[3] + f[4]))
        return GSL_EDOM;
    for (int i = 0; i < RG_GS_DIM; i++)
        dydt[i] = f[i] / dNdtau;
    dydt[RG_GS_DIM] = 1.0 / dNdtau;
    return GSL_SUCCESS;
}

/* The Jacobian of ode_rhs, for the implicit (stiff) stepper. With D = 1 - a20/16 and
 * f = F/D: df/dy = (dF/dy)/D + F d(1/D)/dy, d(1/D)/dy1 = (1+a20)/(16 D^2); tau enters nothing. */
static int ode_jac(double t, const double y[], double *dfdy, double dfdt[], void *params)
{
    (void)t;
    const gs_coeffs *c = params;
    rg_gs_state s;
    gs_state_from_y(y, &s);
    double f[RG_GS_DIM], Fy[RG_GS_DIM][RG_GS_DIM];
    rg_gs_rhs(c->alpha, c->beta, c->kappa, &s, f);
    jac_y(c, &s, Fy);
    double D = 1.0 - s.a20 / 16.0;
    if (!(D > 0.0))
        return GSL_EDOM;
    double dinv1 = (1.0 + s.a20) / (16.0 * D * D);
    for (int i = 0; i < ODE_DIM; i++) {
        for (int j = 0; j < ODE_DIM; j++) {
            double v = 0.0;
            if (i < RG_GS_DIM && j < RG_GS_DIM)
                v = Fy[i][j] / D + (j == 1 ? f[i] * dinv1 : 0.0);
            else if (i == RG_GS_DIM && j == 1)
                v = dinv1;
            dfdy[i * ODE_DIM + j] = v;
        }
        dfdt[i] = 0.0;
    }
    return GSL_SUCCESS;
}

rg_gs_work *rg_gs_work_alloc(void)
{
    rg_gs_work *w = calloc(1, sizeof *w);
    if (w == NULL)
        return NULL;
    w->sys.function = ode_rhs;
    w->sys.jacobian = ode_jac;
    w->sys.dimension = ODE_DIM;
    w->sys.params = &w->c;
    w->rk = gsl_odeiv2_driver_alloc_standard_new(&w->sys, gsl_odeiv2_step_rk8pd, 1e-3,
                                                 GS_EPS_ABS, GS_EPS_REL, 1.0, 0.0);
    w->bdf = gsl_odeiv2_driver_alloc_standard_new(&w->sys, gsl_odeiv2_step_msbdf, 1e-3,
                                                  GS_EPS_ABS, GS_EPS_REL, 1.0, 0.0);
    w->drv = w->rk;
    w->root = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    w->eig = gsl_eigen_nonsymm_alloc(RG_GS_DIM);
    w->J = gsl_matrix_alloc(RG_GS_DIM, RG_GS_DIM);
    w->eval = gsl_vector_complex_alloc(RG_GS_DIM);
    w->eig3 = gsl_eigen_nonsymm_alloc(3);
    w->J3 = gsl_matrix_alloc(3, 3);
    w->eval3 = gsl_vector_complex_alloc(3);
    w->cap = 1024;
    w->steps = malloc(w->cap * (ODE_DIM + 1) * sizeof(double));
    w->series = malloc(w->cap * sizeof(double));
    w->Nser = malloc(w->cap * sizeof(double));
    if (!w->rk || !w->bdf || !w->root || !w->eig || !w->J || !w->eval || !w->eig3 || !w->J3 ||
        !w->eval3 || !w->steps || !w->series || !w->Nser) {
        rg_gs_work_free(w);
        return NULL;
    }
    return w;
}

void rg_gs_work_free(rg_gs_work *w)
{
    if (w == NULL)
        return;
    if (w->rk) gsl_odeiv2_driver_free(w->rk);
    if (w->bdf) gsl_odeiv2_driver_free(w->bdf);
    if (w->root) gsl_root_fsolver_free(w->root);
    if (w->eig) gsl_eigen_nonsymm_free(w->eig);
    if (w->J) gsl_matrix_free(w->J);
    if (w->eval) gsl_vector_complex_free(w->eval);
    if (w->eig3) gsl_eigen_nonsymm_free(w->eig3);
    if (w->J3) gsl_matrix_free(w->J3);
    if (w->eval3) gsl_vector_complex_free(w->eval3);
    free(w->steps);
    free(w->series);
    free(w->Nser);
    free(w);
}

/* Whether an evolution from theta0 is stiff. It is once the slowest relaxation scale is long
 * (nearly smooth spheres: fast modes decay in ~1 collision, the slow one in tau_slowest, and
 * rk8pd's steps are held at ~1 collision by stability), and when theta0 is orders of magnitude
 * away from the stationary theta (the 1/theta and theta^2 terms of the moments make the first
 * rates huge). Then the implicit BDF, whose steps grow with the solution's own scale, is the
 * right integrator. tau_slowest <= 0 and stat == NULL: not known. */
static int is_stiff(double beta, double tau_slowest, double theta0, const rg_gs_state *stat)
{
    /* Smooth spheres: theta enters no rate, and the cumulants relax in ~1 collision. */
    if (rg_gs_is_smooth(beta))
        return 0;
    return tau_slowest > GS_STIFF_TAU ||
           (stat != NULL && isfinite(stat->theta) &&
            fabs(log(theta0 / stat->theta)) > GS_STIFF_THETA_LOG);
}

/* Sets the coefficients and picks the integrator (rk8pd, or msbdf when stiff). */
static void work_set(rg_gs_work *w, double alpha, double beta, double kappa, int stiff)
{
    w->drv = stiff ? w->bdf : w->rk;
    w->c.alpha = alpha;
    w->c.beta = beta;
    w->c.kappa = kappa;
    gsl_odeiv2_driver_reset(w->drv);
    gsl_odeiv2_driver_reset_hstart(w->drv, 1e-3);
}

static rg_status ode_failed(int status, double N, rg_error *err)
{
    return rg_fail(err, RG_ENUMERIC, "",
                   "the GS evolution failed at N = %.6g (GSL status %d: %s)", N, status,
                   gsl_strerror(status));
}

/* ------------------------------------------------------------------------------------------
 * Linear stability.
 * ------------------------------------------------------------------------------------------ */
typedef struct {
    const gs_coeffs *c;
    rg_gs_state s;
    int row;
} dtheta_ctx;

static double f_of_lntheta(double lt, void *params)
{
    dtheta_ctx *d = params;
    rg_gs_state s = d->s;
    s.theta = exp(lt);
    double f[RG_GS_DIM];
    rg_gs_rhs(d->c->alpha, d->c->beta, d->c->kappa, &s, f);
    return f[d->row];
}

/* dF/dx with x = (ln theta, a20, a02, a11, a00_1), F the five tau-derivatives: exact in the
 * cumulants (F is linear in them), central differences with Richardson extrapolation
 * (gsl_deriv_central) in ln theta. */
static void jac_x(const gs_coeffs *c, const rg_gs_state *s, double Fx[RG_GS_DIM][RG_GS_DIM])
{
    double F0[RG_GS_DIM], G[RG_GS_DIM][4];
    gs_rhs_linear(c->alpha, c->beta, c->kappa, s->theta, F0, G);
    dtheta_ctx d = {c, *s, 0};
    gsl_function F = {f_of_lntheta, &d};
    for (int i = 0; i < RG_GS_DIM; i++) {
        double v, e;
        d.row = i;
        gsl_deriv_central(&F, log(s->theta), 1e-3, &v, &e);
        Fx[i][0] = v;
        for (int k = 0; k < 4; k++)
            Fx[i][k + 1] = G[i][k];
    }
}

/* dF/dy = dF/dx dx/dy for the log variables y = (ln theta, ln(1+a20), ln(1+a02), ln(1+a11),
 * ln(1+b)), b = a11 + 5a00_1/2. */
static void jac_y(const gs_coeffs *c, const rg_gs_state *s, double Fy[RG_GS_DIM][RG_GS_DIM])
{
    double Fx[RG_GS_DIM][RG_GS_DIM], X[RG_GS_DIM][RG_GS_DIM] = {{0}};
    jac_x(c, s, Fx);
    X[0][0] = 1.0;
    X[1][1] = 1.0 + s->a20;
    X[2][2] = 1.0 + s->a02;
    X[3][3] = 1.0 + s->a11;
    X[4][3] = -(1.0 + s->a11) / 2.5;
    X[4][4] = (1.0 + s->a11 + 2.5 * s->a00_1) / 2.5;
    for (int i = 0; i < RG_GS_DIM; i++)
        for (int j = 0; j < RG_GS_DIM; j++) {
            double v = 0.0;
            for (int k = 0; k < RG_GS_DIM; k++)
                v += Fx[i][k] * X[k][j];
            Fy[i][j] = v;
        }
}

/* Slowest first: largest real part first (insertion sort); conjugate pairs keep the positive
 * imaginary part first. */
static void sort_slowest_first(double *re, double *im, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && (re[j] > re[j - 1] || (re[j] == re[j - 1] && im[j] > im[j - 1]));
             j--) {
            double t = re[j]; re[j] = re[j - 1]; re[j - 1] = t;
            t = im[j]; im[j] = im[j - 1]; im[j - 1] = t;
        }
}

/* Smooth spheres: the cumulant subsystem's four eigenvalues. The a02 row and column of the
 * Jacobian vanish identically (smooth_stationary checks it), so one eigenvalue is exactly 0 (a02
 * is conserved) and the other three are those of the (a20, a11, a00_1) block. theta has no
 * fixed point (ln theta grows at the constant rate (2/3) mu20): re[4] = im[4] = NAN. */
static rg_status smooth_eigenvalues(rg_gs_work *w, const rg_gs_state *s, double re[RG_GS_DIM],
                                    double im[RG_GS_DIM], rg_error *err)
{
    rg_gs_state t = *s;
    t.theta = 1.0; /* not read: nothing depends on theta when beta~ = 0 */
    double Fy[RG_GS_DIM][RG_GS_DIM];
    jac_y(&w->c, &t, Fy);
    for (int k = 0; k < RG_GS_DIM; k++)
        if (Fy[2][k] != 0.0 || (k != 2 && Fy[k][2] != 0.0))
            return rg_fail(err, RG_EINTERNAL, "beta", "smooth spheres: a02 is not decoupled");
    static const int idx[3] = {1, 3, 4};
    double dNdtau = 1.0 - s->a20 / 16.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            gsl_matrix_set(w->J3, i, j, Fy[idx[i]][idx[j]] / dNdtau);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (!isfinite(gsl_matrix_get(w->J3, i, j)))
                return rg_fail(err, RG_ENUMERIC, "", "the GS Jacobian is not finite");
    if (gsl_eigen_nonsymm(w->J3, w->eval3, w->eig3) != GSL_SUCCESS)
        return rg_fail(err, RG_ENUMERIC, "", "the eigenvalue iteration did not converge");
    re[0] = im[0] = 0.0;
    for (int i = 0; i < 3; i++) {
        gsl_complex z = gsl_vector_complex_get(w->eval3, i);
        re[i + 1] = GSL_REAL(z);
        im[i + 1] = GSL_IMAG(z);
    }
    sort_slowest_first(re, im, 4);
    re[4] = im[4] = NAN;
    return RG_OK;
}

rg_status rg_gs_eigenvalues(rg_gs_work *w, double alpha, double beta, double kappa,
                            const rg_gs_state *s, double re[RG_GS_DIM], double im[RG_GS_DIM],
                            rg_error *err)
{
    work_set(w, alpha, beta, kappa, 0);
    if (rg_gs_is_smooth(beta))
        return smooth_eigenvalues(w, s, re, im, err);
    /* At a fixed point the Jacobian in y is similar to the one in x (same eigenvalues), and
     * the one in N is the one in tau divided by dN/dtau = 1 - a20/16. */
    double Fy[RG_GS_DIM][RG_GS_DIM];
    jac_y(&w->c, s, Fy);
    double dNdtau = 1.0 - s->a20 / 16.0;
    for (int i = 0; i < RG_GS_DIM; i++)
        for (int j = 0; j < RG_GS_DIM; j++)
            gsl_matrix_set(w->J, i, j, Fy[i][j] / dNdtau);
    for (int i = 0; i < RG_GS_DIM; i++)
        for (int j = 0; j < RG_GS_DIM; j++)
            if (!isfinite(gsl_matrix_get(w->J, i, j)))
                return rg_fail(err, RG_ENUMERIC, "", "the GS Jacobian is not finite");
    if (gsl_eigen_nonsymm(w->J, w->eval, w->eig) != GSL_SUCCESS)
        return rg_fail(err, RG_ENUMERIC, "", "the eigenvalue iteration did not converge");
    for (int i = 0; i < RG_GS_DIM; i++) {
        gsl_complex z = gsl_vector_complex_get(w->eval, i);
        re[i] = GSL_REAL(z);
        im[i] = GSL_IMAG(z);
    }
    sort_slowest_first(re, im, RG_GS_DIM);
    return RG_OK;
}

/* ------------------------------------------------------------------------------------------
 * Evolution on a given grid.
 * ------------------------------------------------------------------------------------------ */
/* Integrates y from *t to t1 with the workspace's adaptive stepper (what
 * gsl_odeiv2_driver_apply does), asking hooks whether to stop every 4096 steps so that a long
 * interval can be cancelled. */
static rg_status advance(rg_gs_work *w, double *t, double t1, double *y, const rg_hooks *hooks,
                         double fraction, rg_error *err)
{
    gsl_odeiv2_driver *d = w->drv;
    unsigned long steps = 0;
    while (*t < t1) {
        int st = gsl_odeiv2_evolve_apply(d->e, d->c, d->s, &w->sys, t, t1, &d->h, y);
        if (st != GSL_SUCCESS)
            return ode_failed(st, *t, err);
        if ((++steps & 4095) == 0 && rg_hooks_progress(hooks, fraction))
            return rg_fail(err, RG_ECANCELLED, "", "cancelled");
    }
    return RG_OK;
}

rg_status rg_gs_evolve(rg_gs_work *w, double alpha, double beta, double kappa, double theta0,
                       const rg_gs_state *stat, double tau_slowest, const double *N, int n,
                       rg_gs_state *out, double *tau, const rg_hooks *hooks, double p0, double p1,
                       rg_error *err)
{
    return rg_gs_evolve_ln(w, alpha, beta, kappa, theta0, stat, tau_slowest, N, n, out, tau, NULL,
                           hooks, p0, p1, err);
}

rg_status rg_gs_evolve_ln(rg_gs_work *w, double alpha, double beta, double kappa, double theta0,
                          const rg_gs_state *stat, double tau_slowest, const double *N, int n,
                          rg_gs_state *out, double *tau, double *ln_theta, const rg_hooks *hooks,
                          double p0, double p1, rg_error *err)
{
    work_set(w, alpha, beta, kappa, is_stiff(beta, tau_slowest, theta0, stat));
    double y[ODE_DIM] = {log(theta0), 0.0, 0.0, 0.0, 0.0, 0.0};
    double ys[RG_GS_DIM];
    /* Smooth spheres: the cumulants settle, theta does not (stat->theta is infinite, or NAN at
     * alpha = 1): only the four cumulants are compared, and ln theta then keeps growing at its
     * constant rate. */
    const int smooth = rg_gs_is_smooth(beta), k0 = smooth ? 1 : 0;
    int settled = 0, have_ys = 0;
    if (stat != NULL) {
        rg_gs_state st = *stat;
        if (smooth)
            st.theta = 1.0; /* not compared */
        have_ys = gs_y_from_state(&st, ys) == 0;
    }
    double t = N[0], lnrate = 0.0; /* d ln theta/dN once settled */
    for (int i = 0; i < n; i++) {
        double fraction = p0 + (p1 - p0) * i / n;
        if (settled) {
            /* At the fixed point (to rounding) the cumulants no longer change, and
             * dtau/dN = 1/(1 - a20/16) and d ln theta/dN are constant. */
            y[0] += lnrate * (N[i] - t);
            y[RG_GS_DIM] += (N[i] - t) / (1.0 - out[i - 1].a20 / 16.0);
            t = N[i];
        } else if (N[i] > t) {
            rg_status st = advance(w, &t, N[i], y, hooks, fraction, err);
            if (st != RG_OK)
                return st;
        }
        gs_state_from_y(y, &out[i]);
        if (tau)
            tau[i] = y[RG_GS_DIM];
        if (ln_theta)
            ln_theta[i] = y[0];
        if (have_ys && !settled) {
            double dev = 0.0;
            for (int k = k0; k < RG_GS_DIM; k++)
                dev = fmax(dev, fabs(y[k] - ys[k]));
            settled = dev < GS_SETTLED;
            if (settled && smooth) {
                double dy[ODE_DIM];
                if (ode_rhs(t, y, dy, &w->c) != GSL_SUCCESS)
                    return ode_failed(GSL_EDOM, t, err);
                lnrate = dy[0];
            }
        }
        if ((i & 31) == 31 && rg_hooks_progress(hooks, fraction))
            return rg_fail(err, RG_ECANCELLED, "", "cancelled");
    }
    return RG_OK;
}

/* ------------------------------------------------------------------------------------------
 * Relaxation periods.
 * ------------------------------------------------------------------------------------------ */
static double quantity(const rg_gs_state *s, int q)
{
    switch (q) {
    case 0: return s->theta;
    case 1: return s->a20;
    case 2: return s->a02;
    case 3: return s->a11;
    default: return s->a00_1;
    }
}

static int push_step(rg_gs_work *w, double t, const double *y)
{
    if (w->nsteps == w->cap) {
        size_t cap = 2 * w->cap;
        double *a = realloc(w->steps, cap * (ODE_DIM + 1) * sizeof(double));
        if (a == NULL)
            return -1;
        w->steps = a;
        double *b = realloc(w->series, cap * sizeof(double));
        if (b == NULL)
            return -1;
        w->series = b;
        double *c = realloc(w->Nser, cap * sizeof(double));
        if (c == NULL)
            return -1;
        w->Nser = c;
        w->cap = cap;
    }
    double *p = w->steps + w->nsteps * (ODE_DIM + 1);
    p[0] = t;
    memcpy(p + 1, y, ODE_DIM * sizeof(double));
    w->nsteps++;
    return 0;
}

typedef struct {
    rg_gs_work *w;
    const double *y0; /* state at N0 */
    double N0, Xs;
    int q;
    int status;
} crossing_ctx;

/* |X(N) - Xs|/|Xs| - tol, X(N) re-integrated from the stored step at N0 (inside one step). */
static double crossing_fn(double Nq, void *params)
{
    crossing_ctx *c = params;
    double y[ODE_DIM], t = c->N0;
    memcpy(y, c->y0, sizeof y);
    gsl_odeiv2_driver_reset(c->w->drv);
    if (Nq > t) {
        int st = gsl_odeiv2_driver_apply(c->w->drv, &t, Nq, y);
        if (st != GSL_SUCCESS) {
            c->status = st;
            return 0.0;
        }
    }
    rg_gs_state s;
    gs_state_from_y(y, &s);
    return fabs(quantity(&s, c->q) - c->Xs) / fabs(c->Xs) - RG_RELAX_TOL;
}

rg_status rg_gs_relax(rg_gs_work *w, double alpha, double beta, double kappa, double theta0,
                      const rg_gs_state *stat, double tau_slowest, rg_gs_relaxation *out,
                      const rg_hooks *hooks, double p0, double p1, rg_error *err)
{
    work_set(w, alpha, beta, kappa, is_stiff(beta, tau_slowest, theta0, stat));
    double Xs[RG_GS_DIM];
    for (int q = 0; q < RG_GS_DIM; q++) {
        Xs[q] = quantity(stat, q);
        if (q > 0 && fabs(Xs[q]) < GS_ZERO_CUMULANT)
            Xs[q] = 0.0; /* zero up to rounding: N_r undefined */
    }
    if (!isfinite(Xs[0]))
        Xs[0] = 0.0; /* smooth spheres: no stationary theta, N_r undefined */
    if (!isfinite(tau_slowest))
        tau_slowest = 0.0; /* only the cumulants' decaying modes matter then */
    /* Evolve step by step until every defined deviation is far under the tolerance (20x) and
     * N is past several slowest relaxation scales, so that no later excursion can cross it. */
    const double far = RG_RELAX_TOL / 20.0;
    const double Nmin = fmax(10.0, 4.0 * tau_slowest);
    const double Ncap = fmax(1e4, 400.0 * tau_slowest);
    double y[ODE_DIM] = {log(theta0), 0.0, 0.0, 0.0, 0.0, 0.0};
    double t = 0.0, h = 1e-3;
    gsl_odeiv2_driver *d = w->drv;
    w->nsteps = 0;
    if (push_step(w, t, y))
        return rg_fail(err, RG_ENOMEM, "", "out of memory (relaxation steps)");
    for (;;) {
        int st = gsl_odeiv2_evolve_apply(d->e, d->c, d->s, &w->sys, &t, Ncap, &h, y);
        if (st != GSL_SUCCESS)
            return ode_failed(st, t, err);
        if (push_step(w, t, y))
            return rg_fail(err, RG_ENOMEM, "", "out of memory (relaxation steps)");
        rg_gs_state s;
        gs_state_from_y(y, &s);
        int done = t >= Nmin;
        for (int q = 0; q < RG_GS_DIM && done; q++)
            if (Xs[q] != 0.0 && !(fabs(quantity(&s, q) - Xs[q]) < far * fabs(Xs[q])))
                done = 0;
        if (done)
            break;
        if (t >= Ncap)
            return rg_fail(err, RG_ENUMERIC, "beta",
                           "the GS evolution has not relaxed after N = %.6g collisions per "
                           "particle",
                           t);
        if ((w->nsteps & 1023) == 0 &&
            rg_hooks_progress(hooks, p0 + (p1 - p0) * fmin(1.0, t / (2.0 * Nmin))))
            return rg_fail(err, RG_ECANCELLED, "", "cancelled");
    }
    /* For each quantity, rg_relaxation_period on the accepted steps says in which step the last
     * crossing lies; Brent on the re-integrated trajectory inside that step places it. */
    double Nr[RG_GS_DIM];
    const size_t ns = w->nsteps, stride = ODE_DIM + 1;
    for (size_t i = 0; i < ns; i++)
        w->Nser[i] = w->steps[i * stride];
    for (int q = 0; q < RG_GS_DIM; q++) {
        if (Xs[q] == 0.0) {
            Nr[q] = NAN;
            continue;
        }
        for (size_t i = 0; i < ns; i++) {
            rg_gs_state s;
            gs_state_from_y(w->steps + i * stride + 1, &s);
            w->series[i] = quantity(&s, q);
        }
        double nr = rg_relaxation_period(w->Nser, w->series, (int)ns, Xs[q], RG_RELAX_TOL);
        Nr[q] = nr;
        if (!isfinite(nr) || nr <= w->Nser[0])
            continue;
        size_t k = 0; /* the step [Nser[k], Nser[k+1]] holding nr */
        while (k + 2 < ns && w->Nser[k + 1] < nr)
            k++;
        if (w->Nser[k + 1] < nr)
            continue;
        crossing_ctx cc = {w, w->steps + k * stride + 1, w->Nser[k], Xs[q], q, GSL_SUCCESS};
        gsl_function F = {crossing_fn, &cc};
        double lo = w->Nser[k], hi = w->Nser[k + 1];
        double flo = crossing_fn(lo, &cc), fhi = crossing_fn(hi, &cc);
        if (cc.status != GSL_SUCCESS)
            return ode_failed(cc.status, lo, err);
        if (!((flo >= 0.0) && (fhi < 0.0)))
            continue; /* keep the interpolated value */
        if (flo == 0.0) {
            Nr[q] = lo;
            continue;
        }
        if (gsl_root_fsolver_set(w->root, &F, lo, hi) != GSL_SUCCESS)
            continue;
        for (int it = 0; it < 100; it++) {
            if (gsl_root_fsolver_iterate(w->root) != GSL_SUCCESS || cc.status != GSL_SUCCESS)
                break;
            if (gsl_root_test_interval(gsl_root_fsolver_x_lower(w->root),
                                       gsl_root_fsolver_x_upper(w->root), 1e-9, 1e-10) ==
                GSL_SUCCESS)
                break;
        }
        if (cc.status != GSL_SUCCESS)
            return ode_failed(cc.status, lo, err);
        Nr[q] = gsl_root_fsolver_root(w->root);
    }
    out->theta = Nr[0];
    out->a20 = Nr[1];
    out->a02 = Nr[2];
    out->a11 = Nr[3];
    out->a00_1 = Nr[4];
    double mx = NAN;
    for (int q = 0; q < RG_GS_DIM; q++)
        if (!isnan(Nr[q]))
            mx = isnan(mx) ? Nr[q] : fmax(mx, Nr[q]);
    out->max = mx;
    return RG_OK;
}

rg_status rg_gs_relaxation_periods(double alpha, double beta, double kappa, double theta0,
                                   rg_gs_relaxation *out, double *tau_slowest, rg_error *err)
{
    rg_gs_work *w = rg_gs_work_alloc();
    if (w == NULL)
        return rg_fail(err, RG_ENOMEM, "", "out of memory (GS workspace)");
    rg_gs_state s;
    double re[RG_GS_DIM], im[RG_GS_DIM];
    const int smooth = rg_gs_is_smooth(beta);
    rg_status st = stationary_with(w->root, alpha, beta, kappa, &s, err);
    if (st == RG_OK && isnan(s.theta))
        s.theta = theta0; /* smooth and elastic: theta keeps theta0 */
    if (st == RG_OK)
        st = rg_gs_eigenvalues(w, alpha, beta, kappa, &s, re, im, err);
    if (st == RG_OK) {
        /* Smooth spheres: re[0] = 0 (a02 conserved), the run's scale is the slowest decay. */
        *tau_slowest = smooth ? INFINITY : -1.0 / re[0];
        st = rg_gs_relax(w, alpha, beta, kappa, theta0, &s, smooth ? -1.0 / re[1] : *tau_slowest,
                         out, NULL, 0.0, 1.0, err);
    }
    rg_gs_work_free(w);
    return st;
}

rg_status rg_gs_stationary_work(rg_gs_work *w, double alpha, double beta, double kappa,
                                rg_gs_state *out, rg_error *err)
{
    return stationary_with(w->root, alpha, beta, kappa, out, err);
}
