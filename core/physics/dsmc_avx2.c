/* dsmc_avx2.c — the AVX2 implementation of the passes of dsmc_portable.c, for the x86-64 CPUs
 * without AVX-512: the same arithmetic in the same order, 4 doubles or 8 floats at a time, so
 * that all three paths give the same bits (tests/test_dsmc_simd.c compares them). Drawing the
 * candidates and the unit vectors are vector code here; the collision pass, the maintenance
 * sums and the fast list are dsmc_portable.c's code compiled for AVX2. No FMA: every product
 * is rounded before it is added, as in the scalar code. Used only where rg_cpu_has_avx2(). */
#include "dsmc_internal.h"

#ifdef RG_HAVE_AVX512_PATH
#include <immintrin.h>

/* The 8 lanes of a generator as two registers of 4 (lanes 0–3, 4–7). */
typedef struct {
    __m256i s[4][2];
} lanes4x2;

RG_AVX2 static inline void lanes_load(lanes4x2 *x, const rg_rng_lanes *g)
{
    for (int q = 0; q < 4; q++)
        for (int h = 0; h < 2; h++)
            x->s[q][h] = _mm256_loadu_si256((const __m256i *)(g->s[q] + 4 * h));
}

RG_AVX2 static inline void lanes_store(const lanes4x2 *x, rg_rng_lanes *g)
{
    for (int q = 0; q < 4; q++)
        for (int h = 0; h < 2; h++)
            _mm256_storeu_si256((__m256i *)(g->s[q] + 4 * h), x->s[q][h]);
}

RG_AVX2 static inline __m256i rotl(__m256i x, int k)
{
    return _mm256_or_si256(_mm256_slli_epi64(x, k), _mm256_srli_epi64(x, 64 - k));
}

/* xoshiro256++, half h of the lanes. */
RG_AVX2 static inline __m256i lanes_next(lanes4x2 *x, int h)
{
    __m256i *s0 = &x->s[0][h], *s1 = &x->s[1][h], *s2 = &x->s[2][h], *s3 = &x->s[3][h];
    __m256i r = _mm256_add_epi64(rotl(_mm256_add_epi64(*s0, *s3), 23), *s0);
    __m256i t = _mm256_slli_epi64(*s1, 17);
    *s2 = _mm256_xor_si256(*s2, *s0);
    *s3 = _mm256_xor_si256(*s3, *s1);
    *s1 = _mm256_xor_si256(*s1, *s2);
    *s0 = _mm256_xor_si256(*s0, *s3);
    *s2 = _mm256_xor_si256(*s2, t);
    *s3 = rotl(*s3, 45);
    return r;
}

/* One call of rg_rng_lanes_next: out[0] lanes 0–3, out[1] lanes 4–7. */
RG_AVX2 static inline void lanes_next8(lanes4x2 *x, __m256i out[2])
{
    out[0] = lanes_next(x, 0), out[1] = lanes_next(x, 1);
}

/* rg_unit52 (exponent 0x3ff, minus 1) and rg_sym52 (exponent 0x400, minus 3) on 4 lanes. */
RG_AVX2 static inline __m256d unit52(__m256i x, long long exponent_bits, double minus)
{
    __m256i m = _mm256_or_si256(_mm256_srli_epi64(x, 12), _mm256_set1_epi64x(exponent_bits));
    return _mm256_sub_pd(_mm256_castsi256_pd(m), _mm256_set1_pd(minus));
}

/* The low 32 bits of the 4 lanes of x, packed. */
RG_AVX2 static inline __m128i low32(__m256i x)
{
    return _mm256_castsi256_si128(
        _mm256_permutevar8x32_epi32(x, _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7)));
}

RG_AVX2 static void draw_batch_avx2(rg_dsmc_system *sys, rg_dsmc_batch *b)
{
    uint64_t n = (uint64_t)sys->n;
    const __m256i N = _mm256_set1_epi64x((long long)n), N1 = _mm256_set1_epi64x((long long)(n - 1)),
                  lo = _mm256_set1_epi64x(0xffffffffLL), T1 = _mm256_set1_epi64x(sys->lemire_t1),
                  T2 = _mm256_set1_epi64x(sys->lemire_t2);
    lanes4x2 x;
    lanes_load(&x, &sys->cand);
    for (int g = 0; g < RG_DSMC_BATCH; g += RG_RNG_LANES) {
        __m256i a[2], u[2], r[2], m1[2], m2[2];
        lanes_next8(&x, a), lanes_next8(&x, u), lanes_next8(&x, r);
        int rej = 0;
        for (int h = 0; h < 2; h++) {
            m1[h] = _mm256_mul_epu32(_mm256_srli_epi64(a[h], 32), N);
            m2[h] = _mm256_mul_epu32(a[h], N1);
            /* (both sides below 2^32: the signed compare is the unsigned one) */
            rej |= _mm256_movemask_pd(_mm256_castsi256_pd(
                _mm256_or_si256(_mm256_cmpgt_epi64(T1, _mm256_and_si256(m1[h], lo)),
                                _mm256_cmpgt_epi64(T2, _mm256_and_si256(m2[h], lo)))));
        }
        if (__builtin_expect(rej != 0, 0)) {
            uint64_t A[RG_RNG_LANES], U[RG_RNG_LANES], R[RG_RNG_LANES];
            for (int h = 0; h < 2; h++) {
                _mm256_storeu_si256((__m256i *)(A + 4 * h), a[h]);
                _mm256_storeu_si256((__m256i *)(U + 4 * h), u[h]);
                _mm256_storeu_si256((__m256i *)(R + 4 * h), r[h]);
            }
            dsmc_candidates_from_bits(sys, b, g, A, U, R);
            continue;
        }
        for (int h = 0; h < 2; h++) {
            int k = g + 4 * h;
            _mm_storeu_si128((__m128i *)(b->i + k), low32(_mm256_srli_epi64(m1[h], 32)));
            _mm_storeu_si128((__m128i *)(b->j + k), low32(_mm256_srli_epi64(m2[h], 32)));
            _mm256_storeu_pd(b->u + k, unit52(u[h], 0x3ff0000000000000LL, 1.0));
            __m256d q = unit52(r[h], 0x3ff0000000000000LL, 1.0);
            _mm256_storeu_pd(b->r2 + k, _mm256_mul_pd(q, q));
        }
    }
    lanes_store(&x, &sys->cand);
    dsmc_prefetch_batch(sys, b);
}

/* The trial points of fill_dirs_portable 4 at a time; those inside the disc are appended in
 * lane order (no compress instruction: a store per lane, kept when inside). */
RG_AVX2 static void fill_dirs_avx2(rg_dsmc_system *sys)
{
    int k = sys->ebuf_len;
    const __m256d one = _mm256_set1_pd(1.0), two = _mm256_set1_pd(2.0),
                  sign = _mm256_set1_pd(-0.0);
    lanes4x2 x;
    lanes_load(&x, &sys->dir);
    while (k < RG_DSMC_EBUF) {
        __m256i X[2], Y[2];
        lanes_next8(&x, X), lanes_next8(&x, Y);
        for (int h = 0; h < 2; h++) {
            __m256d px = unit52(X[h], 0x4000000000000000LL, 3.0),
                    py = unit52(Y[h], 0x4000000000000000LL, 3.0);
            __m256d q = _mm256_add_pd(_mm256_mul_pd(px, px), _mm256_mul_pd(py, py));
            __m256d f = _mm256_mul_pd(two, _mm256_sqrt_pd(_mm256_andnot_pd(sign, _mm256_sub_pd(one, q))));
            double ex[4], ey[4], ez[4];
            _mm256_storeu_pd(ex, _mm256_mul_pd(px, f));
            _mm256_storeu_pd(ey, _mm256_mul_pd(py, f));
            _mm256_storeu_pd(ez, _mm256_sub_pd(one, _mm256_mul_pd(two, q)));
            int in = _mm256_movemask_pd(_mm256_cmp_pd(q, one, _CMP_LT_OQ));
            for (int l = 0; l < 4; l++) {
                sys->ex[k] = ex[l], sys->ey[k] = ey[l], sys->ez[k] = ez[l];
                k += (in >> l) & 1;
            }
        }
    }
    lanes_store(&x, &sys->dir);
    sys->ebuf_len = k;
}

const dsmc_ops dsmc_avx2 = {
    .draw_batch = draw_batch_avx2,
    .fill_dirs = fill_dirs_avx2,
    .collision_pass = dsmc_collision_pass_avx2,
    .maintenance_sums = dsmc_maintenance_sums_avx2,
    .fast_list = dsmc_fast_list_avx2,
};

#endif
