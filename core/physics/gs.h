/* gs.h — the Grad–Sonine (GS) theory of the homogeneous cooling state of inelastic rough hard
 * spheres (Vega Reyes, Santos, Kremer, PRE 89, 020202(R) (2014), supplement sections
 * "Collisional moments" and "Evolution equations").
 *
 * The state is the temperature ratio theta = T_r/T_t and the four fourth-degree cumulants
 * a20, a02, a11, a00_1 (paper Eq. 7). Reduced time tau is the GS equations' own time
 * (d tau = nu dt, nu = 2 n sigma^2 chi sqrt(pi T_t/m)); N is collisions per particle
 * (docs/DESIGN.md, "Physics conventions") with dN/dtau = 1 - a20/16. Everything a caller sees is in N unless it says tau.
 *
 * Smooth spheres (beta = -1, beta~ = 0) are a special case with a stationary point of the
 * cumulants but none of theta: every theta- and a02-dependent term of the moments carries a
 * beta~ factor and mu02 = mu04 = 0, so rotation decouples. T_r stays constant while T_t cools:
 * d ln theta/dtau = (2/3) mu20 > 0 and theta grows without bound (alpha < 1; it stays at theta0
 * for alpha = 1); a02 keeps its initial value 0; a20, a11, a00_1 relax to the fixed point of
 * their own linear equations (a11 = a00_1 = 0, a20 the supplement's L-form smooth value). This
 * is not the beta -> -1+ limit of the rough-sphere stationary state: there theta_s grows like
 * (1+beta)^-2 with 4 beta~^2 theta_s/kappa -> ~1 - alpha^2 (mu20 -> 0), a different state with a02 != 0 that
 * takes ~1/(1+beta) collisions to reach; on any fixed horizon in N the evolution at
 * beta -> -1+ does tend to the smooth one.
 *
 * The expensive objects (ODE driver, eigen workspace, step buffer) live in an rg_gs_work that a
 * job allocates once; the convenience entry points without a work allocate their own. */
#ifndef RG_GS_H
#define RG_GS_H

#include "hooks.h"
#include "rg_error.h"

typedef struct { double theta, a20, a02, a11, a00_1; } rg_gs_state;
typedef struct { double mu20, mu02, mu40, mu04, mu22, mu00_2; } rg_gs_moments;
typedef struct { double theta, a20, a02, a11, a00_1, max; } rg_gs_relaxation;

/* The number of GS evolution variables: ln theta, ln(1+a20), ln(1+a02), ln(1+a11),
 * ln(1+a11+5 a00_1/2). */
#define RG_GS_DIM 5

/* The six reduced collisional moments, supplement Eqs. (22)-(30n), transcribed once: linear in
 * the cumulants, nonlinear in theta. For smooth spheres theta is not read (it may be infinite). */
void rg_gs_moments_eval(double alpha, double beta, double kappa, const rg_gs_state *s,
                        rg_gs_moments *m);

/* The Maxwellian estimate of the stationary theta, supplement Eqs. (1.8)-(1.9):
 * theta ~ sqrt(1+C^2) + C. INFINITY for smooth spheres (beta = -1). */
double rg_gs_theta_maxwell(double alpha, double beta, double kappa);

/* The right-hand sides of supplement Eqs. (evotheta)-(evob): d/dtau of ln theta, ln(1+a20),
 * ln(1+a02), ln(1+a11), ln(1+a11+5a00_1/2), each linearized in the cumulants (the supplement's
 * L) but not in theta. */
void rg_gs_rhs(double alpha, double beta, double kappa, const rg_gs_state *s,
               double f[RG_GS_DIM]);

/* Smooth spheres: beta = -1 (nothing below -1 is valid). */
static inline int rg_gs_is_smooth(double beta) { return !(beta > -1.0); }

/* The physical stationary root near the Maxwellian estimate (supplement Eqs. 1.8-1.9).
 * RG_ENOROOT (field "beta") with a clear message when there is none.
 * Smooth spheres (beta = -1): RG_OK with the stationary cumulants (a02 = 0, its conserved
 * initial value; a20, a11, a00_1 from their own equations) and theta = INFINITY (alpha < 1:
 * theta grows without bound), or theta = NAN (alpha = 1: mu20 = 0, every theta is stationary
 * and the evolution keeps theta0). */
rg_status rg_gs_stationary(double alpha, double beta, double kappa, rg_gs_state *out,
                           rg_error *err);

/* Relaxation periods N_r (5 % criterion via core/physics/relax.h rg_relaxation_period) of each quantity
 * from the Maxwellian with theta0, and their maximum; *tau_slowest = -1/Re(s) of the slowest
 * eigenvalue (in units of N). NaN entries where X_s == 0 (max ignores them); a stationary
 * cumulant under 1e-13 in magnitude counts as zero (it is exactly zero only at alpha = beta = 1,
 * where the solver gives ~1e-16). Smooth spheres: N_r of theta is NaN (no stationary theta;
 * 0 at alpha = 1, where theta keeps theta0), a02, a11, a00_1 are zero (NaN), so max = N_r of
 * a20; *tau_slowest = INFINITY (the conserved a02 has eigenvalue 0). */
rg_status rg_gs_relaxation_periods(double alpha, double beta, double kappa, double theta0,
                                   rg_gs_relaxation *out, double *tau_slowest, rg_error *err);

/* ---- The same pieces with a reusable workspace (one per job or per thread). ---- */

typedef struct rg_gs_work rg_gs_work;

/* NULL when out of memory. */
rg_gs_work *rg_gs_work_alloc(void);
void rg_gs_work_free(rg_gs_work *w);

/* rg_gs_stationary with the workspace's root solver. */
rg_status rg_gs_stationary_work(rg_gs_work *w, double alpha, double beta, double kappa,
                                rg_gs_state *out, rg_error *err);

/* Eigenvalues of the linearized evolution (Jacobian of the five equations in N, i.e. the
 * tau-Jacobian divided by 1 - a20/16) at the stationary state s, sorted slowest first (largest
 * real part first). re[], im[] have RG_GS_DIM entries, in units of 1/N.
 * Smooth spheres: the four of the cumulant subsystem (theta has no fixed point), slowest first:
 * re[0] = im[0] = 0 exactly (a02 is conserved), then the three decaying modes of
 * (a20, a11, a00_1); re[4] = im[4] = NAN. s->theta is not read. */
rg_status rg_gs_eigenvalues(rg_gs_work *w, double alpha, double beta, double kappa,
                            const rg_gs_state *s, double re[RG_GS_DIM], double im[RG_GS_DIM],
                            rg_error *err);

/* Evolution from the two-temperature Maxwellian with theta0 (zero cumulants at N = 0),
 * sampled at the increasing N[0..n-1] (N[0] = 0): fills out[i] and tau[i] (tau may be NULL).
 * When stat (the stationary state, or NULL) is given, the integration stops once the state is
 * within 1e-13 of it (in the log variables), and the rest of the grid holds that state, with
 * tau advancing at the constant rate dtau/dN = 1/(1 - a20/16). tau_slowest (-1/Re(s) of the
 * slowest eigenvalue, or 0 when unknown) and stat choose the integrator: explicit rk8pd, or
 * the implicit msbdf when the evolution is stiff (tau_slowest > 150, nearly smooth spheres; or
 * theta0 more than ~8000 times away from the stationary theta).
 * Progress goes to hooks as fractions in [p0, p1]; RG_ECANCELLED when it asks to stop.
 * Smooth spheres: stat's cumulants decide the settling (its theta is not read), after which
 * ln theta keeps growing at its constant rate; theta = exp(ln theta) is written as is, so it is
 * +INFINITY once ln theta > ~709.78 (e.g. N > ~5600 at alpha = 0.9): use rg_gs_evolve_ln for
 * ln theta itself. tau_slowest is not used (never stiff). */
rg_status rg_gs_evolve(rg_gs_work *w, double alpha, double beta, double kappa, double theta0,
                       const rg_gs_state *stat, double tau_slowest, const double *N, int n,
                       rg_gs_state *out, double *tau, const rg_hooks *hooks, double p0, double p1,
                       rg_error *err);

/* rg_gs_evolve that also writes ln theta at each N into ln_theta[0..n-1] (may be NULL): finite
 * where theta itself overflows (smooth spheres at large N). */
rg_status rg_gs_evolve_ln(rg_gs_work *w, double alpha, double beta, double kappa, double theta0,
                          const rg_gs_state *stat, double tau_slowest, const double *N, int n,
                          rg_gs_state *out, double *tau, double *ln_theta, const rg_hooks *hooks,
                          double p0, double p1, rg_error *err);

/* Relaxation periods from theta0 towards the given stationary state (with its slowest
 * relaxation scale tau_slowest in N, used to decide how long to evolve and which integrator to
 * use, as in rg_gs_evolve). The evolution runs until every deviation is under 1/20 of the 5 %
 * and N > max(10, 4 tau_slowest); the last crossing of each quantity is then placed by Brent on
 * the re-integrated trajectory inside the adaptive step that holds it. A stat->theta that is not
 * finite (smooth spheres) gives N_r theta = NaN; a tau_slowest that is not finite counts as 0. */
rg_status rg_gs_relax(rg_gs_work *w, double alpha, double beta, double kappa, double theta0,
                      const rg_gs_state *stat, double tau_slowest, rg_gs_relaxation *out,
                      const rg_hooks *hooks, double p0, double p1, rg_error *err);

/* GS marginal distributions of the truncated expansion (supplement Eq. 20):
 * phi_c(c) = 4 pi c^2 pi^{-3/2} e^{-c^2} [1 + a20 (15 - 20c^2 + 4c^4)/8], and phi_w(w) likewise
 * with a02 (the other terms integrate to zero). x[0..n-1] is the grid of c (or w). */
void rg_gs_marginals(const rg_gs_state *s, const double *x, int n, double *phi_c, double *phi_w);

#endif
