/* moments.c — see moments.h. */
#include "moments.h"

#include "cpu.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* Both passes add particle i into lane i mod 8 of their sums and total the lanes in a fixed tree
 * order, so that the AVX-512 evaluation (8 particles at a time, where the CPU has it) and the
 * portable one give the same bits. */
enum { LANES = 8 };
enum { S1_V0, S1_V1, S1_V2, S1_V2SUM, S1_W2SUM, S1_N };              /* pass 1 */
enum { S2_C4, S2_W4, S2_C6, S2_W6, S2_C8, S2_W8, S2_C2W2, S2_CW2, S2_N }; /* pass 2 */

/* What pass 2 needs from pass 1. */
typedef struct {
    double u0, u1, u2, fc, fw, ihc, ihw;
} pass2_args;

static double lane_total(const double x[LANES])
{
    return ((x[0] + x[1]) + (x[2] + x[3])) + ((x[4] + x[5]) + (x[6] + x[7]));
}

/* The histogram bin of x ≥ 0 (bins = overflow). */
static inline int bin_of(double x, int bins)
{
    return x < (double)bins ? (int)x : bins;
}

static void pass1_scalar(const double *v, const double *w, size_t stride, size_t n,
                         double s[S1_N][LANES])
{
    for (size_t i = 0; i < n; i++) {
        const double *a = v + i * stride, *b = w + i * stride;
        int l = (int)(i % LANES);
        s[S1_V0][l] += a[0], s[S1_V1][l] += a[1], s[S1_V2][l] += a[2];
        s[S1_V2SUM][l] += a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        s[S1_W2SUM][l] += b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    }
}

static void pass2_scalar(const double *v, const double *w, size_t stride, size_t n,
                         const pass2_args *p, double s[S2_N][LANES], rg_histogram *hc,
                         rg_histogram *hw)
{
    for (size_t i = 0; i < n; i++) {
        const double *a = v + i * stride, *b = w + i * stride;
        int l = (int)(i % LANES);
        double c0 = (a[0] - p->u0) * p->fc, c1 = (a[1] - p->u1) * p->fc,
               cz = (a[2] - p->u2) * p->fc;
        double w0 = b[0] * p->fw, w1 = b[1] * p->fw, wz = b[2] * p->fw;
        double cc = c0 * c0 + c1 * c1 + cz * cz, ww = w0 * w0 + w1 * w1 + wz * wz;
        double cw = c0 * w0 + c1 * w1 + cz * wz;
        double cc2 = cc * cc, ww2 = ww * ww;
        s[S2_C4][l] += cc2, s[S2_W4][l] += ww2;
        s[S2_C6][l] += cc2 * cc, s[S2_W6][l] += ww2 * ww;
        s[S2_C8][l] += cc2 * cc2, s[S2_W8][l] += ww2 * ww2;
        s[S2_C2W2][l] += cc * ww, s[S2_CW2][l] += cw * cw;
        if (hc)
            hc->counts[bin_of(sqrt(cc) * p->ihc, hc->bins)]++;
        if (hw)
            hw->counts[bin_of(sqrt(ww) * p->ihw, hw->bins)]++;
    }
}

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define RG_MOMENTS_AVX512 __attribute__((target("avx512f")))

/* a·b + c·d + e·f in the scalar order. */
RG_MOMENTS_AVX512 static inline __m512d dot3(__m512d a, __m512d b, __m512d c, __m512d d,
                                             __m512d e, __m512d f)
{
    return _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(a, b), _mm512_mul_pd(c, d)),
                         _mm512_mul_pd(e, f));
}

/* The lanes of particles i..i+7 that exist (fewer at the end). */
static inline unsigned block(size_t i, size_t n)
{
    size_t left = n - i;
    return left >= LANES ? 0xffu : (1u << left) - 1u;
}

/* Offsets of 8 consecutive particles, in doubles. */
RG_MOMENTS_AVX512 static inline __m512i offsets(size_t stride)
{
    long long s = (long long)stride;
    return _mm512_set_epi64(7 * s, 6 * s, 5 * s, 4 * s, 3 * s, 2 * s, s, 0);
}

RG_MOMENTS_AVX512 static void pass1_simd(const double *v, const double *w, size_t stride, size_t n,
                                         double s[S1_N][LANES])
{
    __m512d acc[S1_N];
    for (int q = 0; q < S1_N; q++)
        acc[q] = _mm512_loadu_pd(s[q]);
    const __m512d z = _mm512_setzero_pd();
    const __m512i idx = offsets(stride);
    for (size_t i = 0; i < n; i += LANES) {
        __mmask8 m = (__mmask8)block(i, n);
        const double *a = v + i * stride, *b = w + i * stride;
        __m512d a0 = _mm512_mask_i64gather_pd(z, m, idx, a, 8),
                a1 = _mm512_mask_i64gather_pd(z, m, idx, a + 1, 8),
                a2 = _mm512_mask_i64gather_pd(z, m, idx, a + 2, 8),
                b0 = _mm512_mask_i64gather_pd(z, m, idx, b, 8),
                b1 = _mm512_mask_i64gather_pd(z, m, idx, b + 1, 8),
                b2 = _mm512_mask_i64gather_pd(z, m, idx, b + 2, 8);
        acc[S1_V0] = _mm512_mask_add_pd(acc[S1_V0], m, acc[S1_V0], a0);
        acc[S1_V1] = _mm512_mask_add_pd(acc[S1_V1], m, acc[S1_V1], a1);
        acc[S1_V2] = _mm512_mask_add_pd(acc[S1_V2], m, acc[S1_V2], a2);
        acc[S1_V2SUM] = _mm512_mask_add_pd(acc[S1_V2SUM], m, acc[S1_V2SUM], dot3(a0, a0, a1, a1, a2, a2));
        acc[S1_W2SUM] = _mm512_mask_add_pd(acc[S1_W2SUM], m, acc[S1_W2SUM], dot3(b0, b0, b1, b1, b2, b2));
    }
    for (int q = 0; q < S1_N; q++)
        _mm512_storeu_pd(s[q], acc[q]);
}

/* The bins of 8 values (lanes of m) added to the counts. */
RG_MOMENTS_AVX512 static inline void add_bins(rg_histogram *h, __m512d x, __mmask8 m)
{
    /* bin_of: min returns its second operand for a NaN x, as x < bins is false there */
    __m256i k = _mm512_cvttpd_epi32(_mm512_min_pd(x, _mm512_set1_pd((double)h->bins)));
    int kk[LANES];
    _mm256_storeu_si256((__m256i *)kk, k);
    for (int l = 0; l < LANES; l++)
        h->counts[kk[l]] += (m >> l) & 1u;
}

RG_MOMENTS_AVX512 static void pass2_simd(const double *v, const double *w, size_t stride, size_t n,
                                         const pass2_args *p, double s[S2_N][LANES],
                                         rg_histogram *hc, rg_histogram *hw)
{
    __m512d acc[S2_N];
    for (int q = 0; q < S2_N; q++)
        acc[q] = _mm512_loadu_pd(s[q]);
    const __m512d z = _mm512_setzero_pd(), u0 = _mm512_set1_pd(p->u0), u1 = _mm512_set1_pd(p->u1),
                  u2 = _mm512_set1_pd(p->u2), fc = _mm512_set1_pd(p->fc),
                  fw = _mm512_set1_pd(p->fw);
    const __m512i idx = offsets(stride);
    for (size_t i = 0; i < n; i += LANES) {
        __mmask8 m = (__mmask8)block(i, n);
        const double *a = v + i * stride, *b = w + i * stride;
        __m512d c0 = _mm512_mul_pd(_mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, idx, a, 8), u0), fc),
                c1 = _mm512_mul_pd(_mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, idx, a + 1, 8), u1), fc),
                cz = _mm512_mul_pd(_mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, idx, a + 2, 8), u2), fc);
        __m512d w0 = _mm512_mul_pd(_mm512_mask_i64gather_pd(z, m, idx, b, 8), fw),
                w1 = _mm512_mul_pd(_mm512_mask_i64gather_pd(z, m, idx, b + 1, 8), fw),
                wz = _mm512_mul_pd(_mm512_mask_i64gather_pd(z, m, idx, b + 2, 8), fw);
        __m512d cc = dot3(c0, c0, c1, c1, cz, cz), ww = dot3(w0, w0, w1, w1, wz, wz),
                cw = dot3(c0, w0, c1, w1, cz, wz);
        __m512d cc2 = _mm512_mul_pd(cc, cc), ww2 = _mm512_mul_pd(ww, ww);
        const __m512d add[S2_N] = {cc2, ww2, _mm512_mul_pd(cc2, cc), _mm512_mul_pd(ww2, ww),
                                   _mm512_mul_pd(cc2, cc2), _mm512_mul_pd(ww2, ww2),
                                   _mm512_mul_pd(cc, ww), _mm512_mul_pd(cw, cw)};
        for (int q = 0; q < S2_N; q++)
            acc[q] = _mm512_mask_add_pd(acc[q], m, acc[q], add[q]);
        if (hc)
            add_bins(hc, _mm512_mul_pd(_mm512_sqrt_pd(cc), _mm512_set1_pd(p->ihc)), m);
        if (hw)
            add_bins(hw, _mm512_mul_pd(_mm512_sqrt_pd(ww), _mm512_set1_pd(p->ihw)), m);
    }
    for (int q = 0; q < S2_N; q++)
        _mm512_storeu_pd(s[q], acc[q]);
}
#endif

static void compute(const double *v, const double *w, size_t stride, size_t n, double kappa,
                    rg_moments *m, rg_histogram *hc, rg_histogram *hw, int simd)
{
    (void)simd; /* (only x86-64 has the AVX-512 evaluation) */
    /* Pass 1: mean velocity and the two temperatures. */
    double s1[S1_N][LANES], s2[S2_N][LANES];
    memset(s1, 0, sizeof s1);
    memset(s2, 0, sizeof s2);
#if defined(__x86_64__) && defined(__GNUC__)
    if (simd)
        pass1_simd(v, w, stride, n, s1);
    else
#endif
        pass1_scalar(v, w, stride, n, s1);
    double inv_n = 1.0 / (double)n;
    double u0 = lane_total(s1[S1_V0]) * inv_n, u1 = lane_total(s1[S1_V1]) * inv_n,
           u2 = lane_total(s1[S1_V2]) * inv_n;
    double I = kappa / 4.0;
    m->u[0] = u0, m->u[1] = u1, m->u[2] = u2;
    m->T_t = (lane_total(s1[S1_V2SUM]) * inv_n - (u0 * u0 + u1 * u1 + u2 * u2)) / 3.0;
    m->T_r = I * lane_total(s1[S1_W2SUM]) * inv_n / 3.0;
    m->theta = m->T_r / m->T_t;

    /* Pass 2: reduced velocities. */
    pass2_args p = {u0, u1, u2, 1.0 / sqrt(2.0 * m->T_t), 1.0 / sqrt(2.0 * m->T_r / I),
                    hc ? 1.0 / hc->width : 0.0, hw ? 1.0 / hw->width : 0.0};
#if defined(__x86_64__) && defined(__GNUC__)
    if (simd)
        pass2_simd(v, w, stride, n, &p, s2, hc, hw);
    else
#endif
        pass2_scalar(v, w, stride, n, &p, s2, hc, hw);
    m->c4 = lane_total(s2[S2_C4]) * inv_n, m->w4 = lane_total(s2[S2_W4]) * inv_n;
    m->c6 = lane_total(s2[S2_C6]) * inv_n, m->w6 = lane_total(s2[S2_W6]) * inv_n;
    m->c8 = lane_total(s2[S2_C8]) * inv_n, m->w8 = lane_total(s2[S2_W8]) * inv_n;
    m->c2w2 = lane_total(s2[S2_C2W2]) * inv_n, m->cw2 = lane_total(s2[S2_CW2]) * inv_n;
    /* Paper Eq. 7. */
    m->a20 = 4.0 / 15.0 * m->c4 - 1.0;
    m->a02 = 4.0 / 15.0 * m->w4 - 1.0;
    m->a11 = 4.0 / 9.0 * m->c2w2 - 1.0;
    m->a00_1 = 8.0 / 15.0 * (m->cw2 - m->c2w2 / 3.0);
}

void rg_moments_compute(const double *v, const double *w, size_t stride, size_t n, double kappa,
                        rg_moments *m, rg_histogram *hc, rg_histogram *hw)
{
    /* The check the DSMC engine makes (a superset of the AVX-512F this evaluation needs): one
     * answer for the whole program. */
    compute(v, w, stride, n, kappa, m, hc, hw, rg_cpu_has_avx512());
}

void rg_moments_compute_portable(const double *v, const double *w, size_t stride, size_t n,
                                 double kappa, rg_moments *m, rg_histogram *hc, rg_histogram *hw)
{
    compute(v, w, stride, n, kappa, m, hc, hw, 0);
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

double rg_ln_T_unscaled(double T_scaled, int e)
{
    double T = ldexp(T_scaled, -2 * e);
    if (T >= DBL_MIN)
        return log(T);
    return log(T_scaled) - 2.0 * M_LN2 * (double)e;
}
