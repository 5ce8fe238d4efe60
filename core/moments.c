/* moments.c — see moments.h. */
#include "moments.h"

#include <math.h>

void rg_moments_compute(const double *v, const double *w, size_t stride, size_t n, double kappa,
                        rg_moments *m, rg_histogram *hc, rg_histogram *hw)
{
    /* Pass 1: mean velocity and the two temperatures. */
    double s0 = 0, s1 = 0, s2 = 0, sv2 = 0, sw2 = 0;
    for (size_t i = 0; i < n; i++) {
        const double *a = v + i * stride, *b = w + i * stride;
        s0 += a[0], s1 += a[1], s2 += a[2];
        sv2 += a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        sw2 += b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    }
    double inv_n = 1.0 / (double)n;
    double u0 = s0 * inv_n, u1 = s1 * inv_n, u2 = s2 * inv_n;
    double I = kappa / 4.0;
    m->u[0] = u0, m->u[1] = u1, m->u[2] = u2;
    m->T_t = (sv2 * inv_n - (u0 * u0 + u1 * u1 + u2 * u2)) / 3.0;
    m->T_r = I * sw2 * inv_n / 3.0;
    m->theta = m->T_r / m->T_t;

    /* Pass 2: reduced velocities. */
    double fc = 1.0 / sqrt(2.0 * m->T_t), fw = 1.0 / sqrt(2.0 * m->T_r / I);
    double c4 = 0, w4 = 0, c6 = 0, w6 = 0, c8 = 0, w8 = 0, c2w2 = 0, cw2 = 0;
    double ihc = hc ? 1.0 / hc->width : 0.0, ihw = hw ? 1.0 / hw->width : 0.0;
    for (size_t i = 0; i < n; i++) {
        const double *a = v + i * stride, *b = w + i * stride;
        double c0 = (a[0] - u0) * fc, c1 = (a[1] - u1) * fc, cz = (a[2] - u2) * fc;
        double w0 = b[0] * fw, w1 = b[1] * fw, wz = b[2] * fw;
        double cc = c0 * c0 + c1 * c1 + cz * cz, ww = w0 * w0 + w1 * w1 + wz * wz;
        double cw = c0 * w0 + c1 * w1 + cz * wz;
        double cc2 = cc * cc, ww2 = ww * ww;
        c4 += cc2, w4 += ww2;
        c6 += cc2 * cc, w6 += ww2 * ww;
        c8 += cc2 * cc2, w8 += ww2 * ww2;
        c2w2 += cc * ww, cw2 += cw * cw;
        if (hc) {
            double x = sqrt(cc) * ihc;
            int k = x < (double)hc->bins ? (int)x : hc->bins;
            hc->counts[k]++;
        }
        if (hw) {
            double x = sqrt(ww) * ihw;
            int k = x < (double)hw->bins ? (int)x : hw->bins;
            hw->counts[k]++;
        }
    }
    m->c4 = c4 * inv_n, m->w4 = w4 * inv_n;
    m->c6 = c6 * inv_n, m->w6 = w6 * inv_n;
    m->c8 = c8 * inv_n, m->w8 = w8 * inv_n;
    m->c2w2 = c2w2 * inv_n, m->cw2 = cw2 * inv_n;
    /* Paper Eq. 7. */
    m->a20 = 4.0 / 15.0 * m->c4 - 1.0;
    m->a02 = 4.0 / 15.0 * m->w4 - 1.0;
    m->a11 = 4.0 / 9.0 * m->c2w2 - 1.0;
    m->a00_1 = 8.0 / 15.0 * (m->cw2 - m->c2w2 / 3.0);
}

void rg_histogram_density(const uint64_t *counts, int bins, double width, double *x, double *phi)
{
    uint64_t total = 0;
    for (int i = 0; i <= bins; i++)
        total += counts[i];
    double f = total ? 1.0 / ((double)total * width) : 0.0;
    for (int i = 0; i < bins; i++) {
        x[i] = ((double)i + 0.5) * width;
        phi[i] = (double)counts[i] * f;
    }
}
