/* gs_equations.c — the Grad–Sonine equations: the collisional moments (supplement Eqs. 22–30n),
 * the Maxwellian estimate of θ (Eqs. 1.8–1.9), the right-hand sides of the evolution equations
 * in τ, their linear form in the cumulants, the log variables the integrator uses, and the
 * marginal distributions of the truncated expansion (Eq. 20). gs.c solves them. */
#include <math.h>

#include "gs.h"
#include "gs_internal.h"

/* ------------------------------------------------------------------------------------------
 * Collisional moments, supplement Eqs. (22)-(30n).
 * at = alpha~ = (1+alpha)/2, bt = beta~ = kappa/(1+kappa) (1+beta)/2 (Eq. 20a); d = 2 a11 - a00.
 * ------------------------------------------------------------------------------------------ */
void rg_gs_moments_eval(double alpha, double beta, double kappa, const rg_gs_state *s,
                        rg_gs_moments *m)
{
    const double at = 0.5 * (1.0 + alpha);
    const double bt = kappa / (1.0 + kappa) * 0.5 * (1.0 + beta);
    /* Every theta term carries a beta~ factor: for smooth spheres (beta~ = 0) theta enters
     * nothing, and is not read (it may be infinite there: theta grows without bound). */
    const double k = kappa, th = bt == 0.0 ? 1.0 : s->theta;
    const double a20 = s->a20, a02 = s->a02, a11 = s->a11, a00 = s->a00_1;
    const double d = 2.0 * a11 - a00;
    const double bk = bt / k; /* beta~/kappa, everywhere below */
    const double at2 = at * at, bt2 = bt * bt, at3 = at2 * at, bt3 = bt2 * bt;

    /* Eq. (22) */
    m->mu20 = 4.0 * (at * (1.0 - at) + bt * (1.0 - bt)) * (1.0 + 3.0 * a20 / 16.0) -
              4.0 * bt2 * th / k * (1.0 - a20 / 16.0 + d / 8.0);

    /* Eq. (23) */
    m->mu02 = 4.0 * bk *
              ((1.0 - bk) * (1.0 - a20 / 16.0 + d / 8.0) - bt / th * (1.0 + 3.0 * a20 / 16.0));

    /* Eq. (28) */
    m->mu40 =
        16.0 * (at3 * (2.0 - at) + bt3 * (2.0 - bt) - at * bt * (1.0 - at - bt + at * bt)) +
        22.0 * (at + bt) - 38.0 * (at2 + bt2) -
        15.0 *
            (at * bt * (23.0 / 15.0 - at - bt + at * bt) - 269.0 / 120.0 * (at + bt) +
             357.0 / 120.0 * (at2 + bt2) - at3 * (2.0 - at) - bt3 * (2.0 - bt)) *
            a20 -
        22.0 * bt2 * th / k * (1.0 + 41.0 * a20 / 176.0 + 3.0 * d / 8.0) +
        16.0 * bt2 * th / k * (at * (1.0 - at) + 2.0 * bt * (1.0 - bt)) *
            (1.0 + 3.0 * a20 / 16.0 + 3.0 * d / 8.0) -
        16.0 * bt2 * bt2 * th * th / (k * k) * (1.0 - a20 / 16.0 + a02 / 2.0 + d / 4.0);

    /* Eq. (29) */
    m->mu22 =
        6.0 *
            (at * (1.0 - at) + bt * (1.0 - bt) -
             4.0 * at * bt / (3.0 * k) * (1.0 - at) * (1.0 - bk) -
             8.0 * bt2 / (3.0 * k) * (0.75 - bt - bk + 2.0 * bt * bk)) *
            (1.0 + 3.0 * a20 / 16.0 + 3.0 * d / 8.0) +
        7.0 * bk * (1.0 - bk) * (1.0 + 29.0 * a20 / 112.0) - 3.0 * bt2 / (2.0 * k * th) * a20 -
        8.0 * bt2 / (k * th) * (9.0 / 8.0 - at * (1.0 - at) - 2.0 * bt * (1.0 - bt)) *
            (1.0 + 15.0 * a20 / 16.0) -
        bt2 * th / k * (5.0 - 8.0 * bk * (1.0 - bk)) * a02 -
        8.0 * bt2 * th / k * (1.0 - 2.0 * bk * (1.0 - bk)) * (1.0 - a20 / 16.0 + d / 4.0) +
        3.0 *
            (bk * (37.0 / 12.0 - 2.0 * bt - 7.0 * bk / 4.0) + at + bt -
             4.0 * at * bt / (3.0 * k)) *
            d / 2.0 +
        (5.0 * (at + bt) - 3.0 * (at2 + bt2) + 4.0 * bk * (1.0 - bt) -
         bt2 / (k * k) * (2.0 + k * th)) *
            3.0 * a00 / 4.0;

    /* Eq. (30) */
    m->mu04 =
        bk * (4.0 * (1.0 - bk) * (5.0 - 4.0 * bk * (1.0 - bk)) * (1.0 - a20 / 16.0) -
              4.0 * bt / th * (5.0 - 8.0 * bk * (1.0 - bk)) *
                  (1.0 + 3.0 * a20 / 16.0 + 3.0 * d / 8.0) -
              5.0 * (1.0 - 4.0 * bk / 5.0) * d -
              16.0 * bt3 / (k * th * th) * (1.0 + 15.0 * a20 / 16.0) +
              4.0 * (5.0 - 6.5 * bk + 4.0 * bk * bk - 2.0 * bk * bk * bk) * (a02 + d / 2.0) +
              (1.0 - bk - bt / th) * 1.5 * a00);

    /* Eq. (30n) */
    m->mu00_2 =
        2.0 * (at * (1.0 - at) - bt2 * (1.0 + 1.0 / (k * k))) *
            (1.0 + 3.0 * a20 / 16.0 + 3.0 * a11 / 4.0 + 3.0 * a00 / 4.0) +
        at * (a11 + 4.0 * a00) +
        2.0 * bt * (1.0 + (1.0 - bt) / k) *
            (1.0 + 3.0 * a20 / 16.0 + 5.0 * a11 / 4.0 + 13.0 * a00 / 8.0) +
        3.0 * bt * (0.75 - at) * (1.0 + 1.0 / k) * a00 - bt2 / (k * th) * (1.0 + 7.0 * a20 / 16.0) -
        bt2 * th / k * (1.0 - a20 / 16.0 + d / 4.0);
}

/* Eqs. (1.8)-(1.9). */
double rg_gs_theta_maxwell(double alpha, double beta, double kappa)
{
    if (!(beta > -1.0))
        return INFINITY;
    double C = (1.0 + kappa) / (2.0 * kappa * (1.0 + beta)) *
               ((1.0 + kappa) * (1.0 - alpha * alpha) / (1.0 + beta) -
                (1.0 - kappa) * (1.0 - beta));
    /* sqrt(1+C^2)+C loses every digit for large negative C: use 1/(sqrt(1+C^2)-C). */
    return C >= 0.0 ? hypot(1.0, C) + C : 1.0 / (hypot(1.0, C) - C);
}

/* Supplement Eqs. (evotheta)-(evob). L(mu/(1+b)) = mu - mu^(0) b, where mu^(0) is the moment at
 * zero cumulants (same theta): the quotient linearized in the cumulants. */
void rg_gs_rhs(double alpha, double beta, double kappa, const rg_gs_state *s,
               double f[RG_GS_DIM])
{
    rg_gs_moments m, m0;
    rg_gs_state z = {s->theta, 0.0, 0.0, 0.0, 0.0};
    rg_gs_moments_eval(alpha, beta, kappa, s, &m);
    rg_gs_moments_eval(alpha, beta, kappa, &z, &m0);
    f[0] = 2.0 / 3.0 * (m.mu20 - m.mu02);
    f[1] = 4.0 / 15.0 * (5.0 * m.mu20 - (m.mu40 - m0.mu40 * s->a20));
    f[2] = 4.0 / 15.0 * (5.0 * m.mu02 - (m.mu04 - m0.mu04 * s->a02));
    f[3] = 4.0 / 9.0 * (1.5 * m.mu20 + 1.5 * m.mu02 - (m.mu22 - m0.mu22 * s->a11));
    f[4] = 4.0 / 3.0 *
           (0.5 * m.mu20 + 0.5 * m.mu02 - (m.mu00_2 - m0.mu00_2 * (s->a11 + 2.5 * s->a00_1)));
}

/* The right-hand sides at fixed theta as F0 + G a, a = (a20, a02, a11, a00_1): exact, since
 * they are linear in the cumulants. G[i][k] is row-major 5 x 4. */
void gs_rhs_linear(double alpha, double beta, double kappa, double theta,
                       double F0[RG_GS_DIM], double G[RG_GS_DIM][4])
{
    rg_gs_state s = {theta, 0.0, 0.0, 0.0, 0.0};
    rg_gs_rhs(alpha, beta, kappa, &s, F0);
    for (int k = 0; k < 4; k++) {
        rg_gs_state e = s;
        double f[RG_GS_DIM];
        if (k == 0) e.a20 = 1.0;
        if (k == 1) e.a02 = 1.0;
        if (k == 2) e.a11 = 1.0;
        if (k == 3) e.a00_1 = 1.0;
        rg_gs_rhs(alpha, beta, kappa, &e, f);
        for (int i = 0; i < RG_GS_DIM; i++)
            G[i][k] = f[i] - F0[i];
    }
}

/* Log variables y <-> state. */
void gs_state_from_y(const double *y, rg_gs_state *s)
{
    s->theta = exp(y[0]);
    s->a20 = expm1(y[1]);
    s->a02 = expm1(y[2]);
    s->a11 = expm1(y[3]);
    s->a00_1 = (expm1(y[4]) - expm1(y[3])) / 2.5;
}

int gs_y_from_state(const rg_gs_state *s, double *y)
{
    double b = s->a11 + 2.5 * s->a00_1;
    if (!(s->theta > 0.0 && s->a20 > -1.0 && s->a02 > -1.0 && s->a11 > -1.0 && b > -1.0))
        return -1;
    y[0] = log(s->theta);
    y[1] = log1p(s->a20);
    y[2] = log1p(s->a02);
    y[3] = log1p(s->a11);
    y[4] = log1p(b);
    return 0;
}


/* ------------------------------------------------------------------------------------------
 * Marginal distributions of the truncated expansion, supplement Eq. (20).
 * ------------------------------------------------------------------------------------------ */
void rg_gs_marginals(const rg_gs_state *s, const double *x, int n, double *phi_c, double *phi_w)
{
    const double norm = 4.0 / sqrt(M_PI); /* 4 pi pi^{-3/2} */
    for (int i = 0; i < n; i++) {
        double x2 = x[i] * x[i], m = norm * x2 * exp(-x2);
        double s2 = (15.0 - 20.0 * x2 + 4.0 * x2 * x2) / 8.0; /* L_2^{(1/2)}(x^2) */
        if (phi_c) phi_c[i] = m * (1.0 + s->a20 * s2);
        if (phi_w) phi_w[i] = m * (1.0 + s->a02 * s2);
    }
}
