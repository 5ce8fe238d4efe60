/* dsmc_avx512.c — the AVX-512 implementation of the passes of dsmc_portable.c: the same
 * arithmetic in the same order, 8 or 16 lanes at a time, so that both give the same bits (the
 * tests compare them state for state). Compiled with target attributes on x86-64 and used only
 * where rg_cpu_has_avx512() says the CPU has every extension it needs. */
#include "dsmc_internal.h"

#ifdef RG_HAVE_AVX512_PATH
#include <immintrin.h>
#include <string.h>

#define RG_AVX512 __attribute__((target("avx512f,avx512dq,avx512vl,avx512bw,bmi,bmi2")))

/* xoshiro256++ on the 8 lanes of a generator, one lane per 64-bit element. */
RG_AVX512 static inline __m512i lanes_next(__m512i *s0, __m512i *s1, __m512i *s2, __m512i *s3)
{
    __m512i r = _mm512_add_epi64(_mm512_rol_epi64(_mm512_add_epi64(*s0, *s3), 23), *s0);
    __m512i t = _mm512_slli_epi64(*s1, 17);
    *s2 = _mm512_xor_si512(*s2, *s0);
    *s3 = _mm512_xor_si512(*s3, *s1);
    *s1 = _mm512_xor_si512(*s1, *s2);
    *s0 = _mm512_xor_si512(*s0, *s3);
    *s2 = _mm512_xor_si512(*s2, t);
    *s3 = _mm512_rol_epi64(*s3, 45);
    return r;
}

/* rg_unit52 (exponent 0x3ff, minus 1) and rg_sym52 (exponent 0x400, minus 3) on 8 lanes. */
RG_AVX512 static inline __m512d unit52(__m512i x, long long exponent_bits, double minus)
{
    __m512i m = _mm512_or_si512(_mm512_srli_epi64(x, 12), _mm512_set1_epi64(exponent_bits));
    return _mm512_sub_pd(_mm512_castsi512_pd(m), _mm512_set1_pd(minus));
}

/* Lane offsets of particles in doubles: RG_DSMC_STRIDE = 6 times the index. */
RG_AVX512 static inline __m512i offsets(__m256i idx)
{
    __m512i x = _mm512_cvtepu32_epi64(idx);
    return _mm512_add_epi64(_mm512_slli_epi64(x, 2), _mm512_slli_epi64(x, 1));
}

RG_AVX512 static void draw_batch_avx512(rg_dsmc_system *sys, rg_dsmc_batch *b)
{
    uint64_t n = (uint64_t)sys->n;
    __m512i N = _mm512_set1_epi64((long long)n), N1 = _mm512_set1_epi64((long long)(n - 1));
    __m512i lo = _mm512_set1_epi64(0xffffffffLL);
    __m512i T1 = _mm512_set1_epi64(sys->lemire_t1), T2 = _mm512_set1_epi64(sys->lemire_t2);
    rg_rng_lanes *gen = &sys->cand;
    __m512i s0 = _mm512_loadu_si512(gen->s[0]), s1 = _mm512_loadu_si512(gen->s[1]),
            s2 = _mm512_loadu_si512(gen->s[2]), s3 = _mm512_loadu_si512(gen->s[3]);
    /* compress in registers, then a full store: the memory form of vcompress is slow */
    uint32_t pi[RG_DSMC_BATCH + RG_RNG_LANES], pj[RG_DSMC_BATCH + RG_RNG_LANES];
    int np = 0;
    for (int g = 0; g < RG_DSMC_BATCH; g += RG_RNG_LANES) {
        __m512i a = lanes_next(&s0, &s1, &s2, &s3), u = lanes_next(&s0, &s1, &s2, &s3),
                r = lanes_next(&s0, &s1, &s2, &s3);
        __m512i m1 = _mm512_mul_epu32(_mm512_srli_epi64(a, 32), N), m2 = _mm512_mul_epu32(a, N1);
        __mmask8 rej = _mm512_cmplt_epu64_mask(_mm512_and_si512(m1, lo), T1) |
                       _mm512_cmplt_epu64_mask(_mm512_and_si512(m2, lo), T2);
        if (__builtin_expect(rej != 0, 0)) {
            uint64_t A[RG_RNG_LANES], U[RG_RNG_LANES], R[RG_RNG_LANES];
            _mm512_storeu_si512(A, a), _mm512_storeu_si512(U, u), _mm512_storeu_si512(R, r);
            dsmc_candidates_from_bits(sys, b, g, A, U, R);
            continue;
        }
        __m512i i = _mm512_srli_epi64(m1, 32), j = _mm512_srli_epi64(m2, 32);
        __m256i i32 = _mm512_cvtepi64_epi32(i), j32 = _mm512_cvtepi64_epi32(j);
        _mm256_storeu_si256((__m256i *)(b->i + g), i32);
        _mm256_storeu_si256((__m256i *)(b->j + g), j32);
        __m512d uu = unit52(u, 0x3ff0000000000000LL, 1.0);
        _mm512_storeu_pd(b->u + g, uu);
        __m512d x = unit52(r, 0x3ff0000000000000LL, 1.0);
        _mm512_storeu_pd(b->r2 + g, _mm512_mul_pd(x, x));
        /* Large systems: prefetch the particles of the candidates whose level-0 test passes
         * with today's bounds (most still will when the batch is used). Below a few MB the
         * particles are near enough that this costs more than it saves. */
        if (sys->n < RG_DSMC_PREFETCH_FROM || sys->n >= RG_DSMC_TWO_STAGE_FROM)
            continue; /* (from RG_DSMC_TWO_STAGE_FROM on: current_batch) */
        __m512d si = _mm512_cvtps_pd(_mm256_i32gather_ps(sys->s, i32, 4));
        __m512d y0 = _mm512_sub_pd(_mm512_mul_pd(uu, _mm512_set1_pd(sys->wtot)), _mm512_set1_pd(sys->w1));
        __mmask8 guess = _mm512_cmp_pd_mask(y0, _mm512_mul_pd(_mm512_set1_pd((double)n), si), _CMP_LT_OQ);
        __m256i jj = _mm256_mask_add_epi32(j32, _mm256_cmpge_epu32_mask(j32, i32), j32, _mm256_set1_epi32(1));
        _mm256_storeu_si256((__m256i *)(pi + np), _mm256_maskz_compress_epi32(guess, i32));
        _mm256_storeu_si256((__m256i *)(pj + np), _mm256_maskz_compress_epi32(guess, jj));
        np += __builtin_popcount(guess);
    }
    _mm512_storeu_si512(gen->s[0], s0), _mm512_storeu_si512(gen->s[1], s1);
    _mm512_storeu_si512(gen->s[2], s2), _mm512_storeu_si512(gen->s[3], s3);
    for (int l = 0; l < np; l++) {
        const double *a = sys->p + (size_t)RG_DSMC_STRIDE * pi[l], *c = sys->p + (size_t)RG_DSMC_STRIDE * pj[l];
        prefetch_row(a), prefetch_row(c);
    }
}

RG_AVX512 static void fill_dirs_avx512(rg_dsmc_system *sys)
{
    int k = sys->ebuf_len;
    __m512d one = _mm512_set1_pd(1.0), two = _mm512_set1_pd(2.0);
    rg_rng_lanes *gen = &sys->dir;
    __m512i s0 = _mm512_loadu_si512(gen->s[0]), s1 = _mm512_loadu_si512(gen->s[1]),
            s2 = _mm512_loadu_si512(gen->s[2]), s3 = _mm512_loadu_si512(gen->s[3]);
    while (k < RG_DSMC_EBUF) {
        __m512i X = lanes_next(&s0, &s1, &s2, &s3), Y = lanes_next(&s0, &s1, &s2, &s3);
        __m512d x = unit52(X, 0x4000000000000000LL, 3.0), y = unit52(Y, 0x4000000000000000LL, 3.0);
        __m512d q = _mm512_add_pd(_mm512_mul_pd(x, x), _mm512_mul_pd(y, y));
        __m512d f = _mm512_mul_pd(two, _mm512_sqrt_pd(_mm512_abs_pd(_mm512_sub_pd(one, q))));
        __mmask8 in = _mm512_cmp_pd_mask(q, one, _CMP_LT_OQ);
        _mm512_storeu_pd(sys->ex + k, _mm512_maskz_compress_pd(in, _mm512_mul_pd(x, f)));
        _mm512_storeu_pd(sys->ey + k, _mm512_maskz_compress_pd(in, _mm512_mul_pd(y, f)));
        _mm512_storeu_pd(sys->ez + k, _mm512_maskz_compress_pd(in, _mm512_sub_pd(one, _mm512_mul_pd(two, q))));
        k += __builtin_popcount(in);
    }
    _mm512_storeu_si512(gen->s[0], s0), _mm512_storeu_si512(gen->s[1], s1);
    _mm512_storeu_si512(gen->s[2], s2), _mm512_storeu_si512(gen->s[3], s3);
    sys->ebuf_len = k;
}

/* a·b + c·d + e·f in the scalar code's order ((a·b + c·d) + e·f), without contraction. */
RG_AVX512 static inline __m512d dot3(__m512d a, __m512d b, __m512d c, __m512d d, __m512d e,
                                     __m512d f)
{
    return _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(a, b), _mm512_mul_pd(c, d)),
                         _mm512_mul_pd(e, f));
}

/* speed_bound of two sets of 8 lanes at once: the conversion rounds towards +∞. */
RG_AVX512 static inline void speed_bound16(__m512d va, __m512d vb, __m256 *ba, __m256 *bb)
{
    const __m512d lift = _mm512_set1_pd(1.0 + 0x1p-40);
    __m256 fa = _mm512_cvt_roundpd_ps(_mm512_mul_pd(va, lift), _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC),
           fb = _mm512_cvt_roundpd_ps(_mm512_mul_pd(vb, lift), _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC);
    __m512 r = _mm512_sqrt_ps(_mm512_insertf32x8(_mm512_castps256_ps512(fa), fb, 1));
    r = _mm512_castsi512_ps(_mm512_add_epi32(_mm512_castps_si512(r), _mm512_set1_epi32(1)));
    *ba = _mm512_castps512_ps256(r);
    *bb = _mm512_extractf32x8_ps(r, 1);
}

/* Both tests of candidates pos..end−1 of b, lane by lane first_test's arithmetic and then the
 * pair test: bit k of *acc set when candidate k is accepted, of *bad when it met a non-finite
 * bound or |g|², of *empty when it drew an empty slot (slot[k]); ri, rj get the pairs. The first
 * test reads only the bounds and the list; the ≈ 50 % that pass are packed into lanes for the
 * pair test, so that only they load particles. */
RG_AVX512 static inline void test_batch(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int pos,
                                        int end, uint64_t *acc, uint64_t *bad, uint32_t *ri,
                                        uint32_t *rj, uint32_t *slot, uint64_t *empty)
{
    const double *p = sys->p;
    uint64_t first = 0, bd = 0, em = 0;
    int c = 0;
    uint32_t ci[RG_DSMC_BATCH + RG_RNG_LANES], cj[RG_DSMC_BATCH + RG_RNG_LANES];
    double csi[RG_DSMC_BATCH + RG_RNG_LANES], cr2[RG_DSMC_BATCH + RG_RNG_LANES];
    const __m512d W = _mm512_set1_pd(sys->wtot), W1 = _mm512_set1_pd(sys->w1),
                  ID1 = _mm512_set1_pd(sys->inv_d1), D1 = _mm512_set1_pd(sys->d1),
                  ND = _mm512_set1_pd((double)sys->n), T0 = _mm512_set1_pd((double)sys->t0),
                  big = _mm512_set1_pd(FLT_MAX), zd = _mm512_setzero_pd();
    const __m256i CAP1 = _mm256_set1_epi32((int)(sys->fast_cap - 1)),
                  NF = _mm256_set1_epi32((int)sys->nfast), one = _mm256_set1_epi32(1);
    /* Two loops, so that the gathers of one do not wait for those of the other: the levels, the
     * list's particles and level 0's bounds first, then level 1's bounds and the tests. */
    const int g0 = pos & ~(RG_RNG_LANES - 1);
    float sb[RG_DSMC_BATCH];
    __mmask8 lv1m[RG_DSMC_BATCH / RG_RNG_LANES], usedm[RG_DSMC_BATCH / RG_RNG_LANES];
    for (int g = g0; g < end; g += RG_RNG_LANES) {
        __m256i I = _mm256_loadu_si256((const __m256i *)(b->i + g));
        __m512d y = _mm512_mul_pd(_mm512_loadu_pd(b->u + g), W);
        __mmask8 lv1 = _mm512_cmp_pd_mask(y, W1, _CMP_LT_OQ);
        __m256i sl = _mm256_min_epu32(_mm512_cvttpd_epu32(_mm512_mul_pd(y, ID1)), CAP1);
        __mmask8 used = lv1 & _mm256_cmplt_epu32_mask(sl, NF);
        _mm256_storeu_ps(sb + g, _mm256_mmask_i32gather_ps(_mm256_setzero_ps(), (__mmask8)~lv1, I, sys->s, 4));
        _mm256_storeu_si256((__m256i *)(ri + g), _mm256_mmask_i32gather_epi32(I, used, sl, (const int *)sys->fast, 4));
        _mm256_storeu_si256((__m256i *)(slot + g), sl);
        lv1m[g / RG_RNG_LANES] = lv1, usedm[g / RG_RNG_LANES] = used;
    }
    for (int g = g0; g < end; g += RG_RNG_LANES) {
        __mmask8 lv1 = lv1m[g / RG_RNG_LANES], used = usedm[g / RG_RNG_LANES],
                 e = lv1 & (__mmask8)~used;
        __m256i I = _mm256_loadu_si256((const __m256i *)(ri + g)),
                J = _mm256_loadu_si256((const __m256i *)(b->j + g)),
                sl = _mm256_loadu_si256((const __m256i *)(slot + g));
        __m512d y = _mm512_mul_pd(_mm512_loadu_pd(b->u + g), W);
        __m512d si = _mm512_cvtps_pd(_mm256_mmask_i32gather_ps(_mm256_loadu_ps(sb + g), used, I, sys->s, 4));
        __m512d rest = _mm512_max_pd(_mm512_sub_pd(y, _mm512_mul_pd(_mm512_cvtepu32_pd(sl), D1)), zd);
        __mmask8 k1 = _mm512_cmp_pd_mask(rest, _mm512_sub_pd(si, T0), _CMP_LT_OQ),
                 k0 = _mm512_cmp_pd_mask(_mm512_sub_pd(y, W1), _mm512_mul_pd(ND, si), _CMP_LT_OQ);
        __mmask8 f = (used & k1) | ((__mmask8)~lv1 & k0);
        J = _mm256_mask_add_epi32(J, _mm256_cmpge_epu32_mask(J, I), J, one);
        _mm256_storeu_si256((__m256i *)(rj + g), J);
        bd |= (uint64_t)_mm512_cmp_pd_mask(si, big, _CMP_NLE_UQ) << g;
        __mmask8 live = (__mmask8)(0xffu << (pos > g ? pos - g : 0));
        f &= live;
        em |= (uint64_t)(e & live) << g;
        first |= (uint64_t)f << g;
        _mm256_storeu_si256((__m256i *)(ci + c), _mm256_maskz_compress_epi32(f, I));
        _mm256_storeu_si256((__m256i *)(cj + c), _mm256_maskz_compress_epi32(f, J));
        _mm512_storeu_pd(csi + c, _mm512_maskz_compress_pd(f, si));
        _mm512_storeu_pd(cr2 + c, _mm512_maskz_compress_pd(f, _mm512_loadu_pd(b->r2 + g)));
        c += __builtin_popcount(f);
    }
    uint64_t pass = 0;
    __m512d z = _mm512_setzero_pd();
    for (int h = 0; h < c; h += RG_RNG_LANES) {
        __mmask8 m = c - h >= RG_RNG_LANES ? 0xff : (__mmask8)((1u << (c - h)) - 1u);
        __m256i I = _mm256_maskz_loadu_epi32(m, ci + h), J = _mm256_maskz_loadu_epi32(m, cj + h);
        __m512d sj = _mm512_cvtps_pd(_mm256_mmask_i32gather_ps(_mm256_setzero_ps(), m, J, sys->s, 4));
        __m512i ii = offsets(I), jj = offsets(J);
        __m512d g0 = _mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, ii, p, 8),
                                   _mm512_mask_i64gather_pd(z, m, jj, p, 8));
        __m512d g1 = _mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, ii, p + 1, 8),
                                   _mm512_mask_i64gather_pd(z, m, jj, p + 1, 8));
        __m512d g2 = _mm512_sub_pd(_mm512_mask_i64gather_pd(z, m, ii, p + 2, 8),
                                   _mm512_mask_i64gather_pd(z, m, jj, p + 2, 8));
        __m512d gg = dot3(g0, g0, g1, g1, g2, g2);
        __m512d lam = _mm512_add_pd(_mm512_maskz_loadu_pd(m, csi + h), sj);
        __m512d thr = _mm512_mul_pd(_mm512_maskz_loadu_pd(m, cr2 + h), _mm512_mul_pd(lam, lam));
        uint64_t nb = _mm512_mask_cmp_pd_mask(m, gg, _mm512_set1_pd(DBL_MAX), _CMP_NLE_UQ) |
                      _mm512_mask_cmp_pd_mask(m, sj, big, _CMP_NLE_UQ);
        bd |= _pdep_u64(nb << h, first);
        pass |= (uint64_t)_mm512_mask_cmp_pd_mask(m, gg, thr, _CMP_GT_OQ) << h;
    }
    *acc = _pdep_u64(pass, first);
    *bad = bd;
    *empty = em;
}

/* The collisions of the 8 pairs li[l], lj[l] of the lanes in pm (distinct particles), lane by
 * lane the arithmetic of collide_pair with the unit vectors ex..ez[ep + l]: the new v, ω of both
 * particles in r[0..5] and r[6..11], their speed bounds in *bi, *bj. Nothing is stored. */
RG_AVX512 static inline __attribute__((always_inline)) void
collide8(const rg_dsmc_system *sys, const rg_collision_coeffs *co, const uint32_t *li,
         const uint32_t *lj, __mmask8 pm, int ep, __m512d r[12], __m256 *bi, __m256 *bj)
{
    const double *p = sys->p;
    __m512i ii = offsets(_mm256_maskz_loadu_epi32(pm, li)), jj = offsets(_mm256_maskz_loadu_epi32(pm, lj));
    __m512d z = _mm512_setzero_pd();
#define RG_G(base, idx) _mm512_mask_i64gather_pd(z, pm, idx, base, 8)
    __m512d vi0 = RG_G(p, ii), vi1 = RG_G(p + 1, ii), vi2 = RG_G(p + 2, ii);
    __m512d vj0 = RG_G(p, jj), vj1 = RG_G(p + 1, jj), vj2 = RG_G(p + 2, jj);
    __m512d wi0 = RG_G(p + 3, ii), wi1 = RG_G(p + 4, ii), wi2 = RG_G(p + 5, ii);
    __m512d wj0 = RG_G(p + 3, jj), wj1 = RG_G(p + 4, jj), wj2 = RG_G(p + 5, jj);
#undef RG_G
    __m512d g0 = _mm512_sub_pd(vi0, vj0), g1 = _mm512_sub_pd(vi1, vj1), g2 = _mm512_sub_pd(vi2, vj2);
    __m512d gabs = _mm512_sqrt_pd(dot3(g0, g0, g1, g1, g2, g2));
    __m512d ex = _mm512_loadu_pd(sys->ex + ep), ey = _mm512_loadu_pd(sys->ey + ep),
            ez = _mm512_loadu_pd(sys->ez + ep);
    __m512d s0 = _mm512_add_pd(g0, _mm512_mul_pd(gabs, ex)),
            s1 = _mm512_add_pd(g1, _mm512_mul_pd(gabs, ey)),
            s2 = _mm512_add_pd(g2, _mm512_mul_pd(gabs, ez));
    __m512d ss = _mm512_max_pd(dot3(s0, s0, s1, s1, s2, s2), _mm512_set1_pd(1e-300));
    __m512d is = _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_sqrt_pd(ss));
    s0 = _mm512_mul_pd(s0, is), s1 = _mm512_mul_pd(s1, is), s2 = _mm512_mul_pd(s2, is);
    /* rg_collide, lane-wise in its order of operations. */
    __m512d W0 = _mm512_add_pd(wi0, wj0), W1 = _mm512_add_pd(wi1, wj1), W2 = _mm512_add_pd(wi2, wj2);
    __m512d gn = dot3(g0, s0, g1, s1, g2, s2);
    __m512d half = _mm512_set1_pd(0.5);
    __m512d ct0 = _mm512_sub_pd(_mm512_sub_pd(g0, _mm512_mul_pd(gn, s0)),
                                _mm512_mul_pd(half, _mm512_sub_pd(_mm512_mul_pd(s1, W2), _mm512_mul_pd(s2, W1))));
    __m512d ct1 = _mm512_sub_pd(_mm512_sub_pd(g1, _mm512_mul_pd(gn, s1)),
                                _mm512_mul_pd(half, _mm512_sub_pd(_mm512_mul_pd(s2, W0), _mm512_mul_pd(s0, W2))));
    __m512d ct2 = _mm512_sub_pd(_mm512_sub_pd(g2, _mm512_mul_pd(gn, s2)),
                                _mm512_mul_pd(half, _mm512_sub_pd(_mm512_mul_pd(s0, W1), _mm512_mul_pd(s1, W0))));
    __m512d an = _mm512_mul_pd(_mm512_set1_pd(co->alpha_t), gn), bt = _mm512_set1_pd(co->beta_t);
    __m512d d0 = _mm512_add_pd(_mm512_mul_pd(an, s0), _mm512_mul_pd(bt, ct0));
    __m512d d1 = _mm512_add_pd(_mm512_mul_pd(an, s1), _mm512_mul_pd(bt, ct1));
    __m512d d2 = _mm512_add_pd(_mm512_mul_pd(an, s2), _mm512_mul_pd(bt, ct2));
    __m512d k = _mm512_set1_pd(co->spin_factor);
    __m512d x0 = _mm512_mul_pd(k, _mm512_sub_pd(_mm512_mul_pd(s1, ct2), _mm512_mul_pd(s2, ct1)));
    __m512d x1 = _mm512_mul_pd(k, _mm512_sub_pd(_mm512_mul_pd(s2, ct0), _mm512_mul_pd(s0, ct2)));
    __m512d x2 = _mm512_mul_pd(k, _mm512_sub_pd(_mm512_mul_pd(s0, ct1), _mm512_mul_pd(s1, ct0)));
    r[0] = _mm512_sub_pd(vi0, d0), r[1] = _mm512_sub_pd(vi1, d1), r[2] = _mm512_sub_pd(vi2, d2);
    r[3] = _mm512_sub_pd(wi0, x0), r[4] = _mm512_sub_pd(wi1, x1), r[5] = _mm512_sub_pd(wi2, x2);
    r[6] = _mm512_add_pd(vj0, d0), r[7] = _mm512_add_pd(vj1, d1), r[8] = _mm512_add_pd(vj2, d2);
    r[9] = _mm512_sub_pd(wj0, x0), r[10] = _mm512_sub_pd(wj1, x1), r[11] = _mm512_sub_pd(wj2, x2);
    speed_bound16(dot3(r[0], r[0], r[1], r[1], r[2], r[2]), dot3(r[6], r[6], r[7], r[7], r[8], r[8]),
                  bi, bj);
}

/* Stores lane l of the six vectors a[0..5] (one component each) as the 48-byte row of particle
 * x[l], for the lanes of cm: three 16-byte pieces per row, after one unpack per pair of
 * components (far fewer stores than six scatters of 8 doubles). */
RG_AVX512 static inline __attribute__((always_inline)) void
store_rows8(double *p, const uint32_t *x, __mmask8 cm, const __m512d a[6])
{
    /* e[c]: components 2c, 2c+1 of the even lanes, in lane order; o[c]: of the odd lanes */
    const __m512d e[3] = {_mm512_unpacklo_pd(a[0], a[1]), _mm512_unpacklo_pd(a[2], a[3]),
                          _mm512_unpacklo_pd(a[4], a[5])},
                  o[3] = {_mm512_unpackhi_pd(a[0], a[1]), _mm512_unpackhi_pd(a[2], a[3]),
                          _mm512_unpackhi_pd(a[4], a[5])};
#define RG_ROW(l, src, q)                                                                          \
    if (cm & (1u << (l))) {                                                                        \
        double *row = p + (size_t)RG_DSMC_STRIDE * x[l];                                           \
        for (int c = 0; c < 3; c++)                                                                \
            _mm_storeu_pd(row + 2 * c, _mm512_extractf64x2_pd(src[c], q));                         \
    }
    RG_ROW(0, e, 0) RG_ROW(1, o, 0) RG_ROW(2, e, 1) RG_ROW(3, o, 1)
    RG_ROW(4, e, 2) RG_ROW(5, o, 2) RG_ROW(6, e, 3) RG_ROW(7, o, 3)
#undef RG_ROW
}

/* Stores the lanes of cm of one collide8 result. */
RG_AVX512 static inline __attribute__((always_inline)) void
commit8(rg_dsmc_system *sys, const uint32_t *li, const uint32_t *lj, __mmask8 cm, const __m512d r[12],
        __m256 bi, __m256 bj)
{
    store_rows8(sys->p, li, cm, r);
    store_rows8(sys->p, lj, cm, r + 6);
    _mm256_mask_i32scatter_ps(sys->s, cm, _mm256_maskz_loadu_epi32(cm, li), bi, 4);
    _mm256_mask_i32scatter_ps(sys->s, cm, _mm256_maskz_loadu_epi32(cm, lj), bj, 4);
}

/* The lanes of cm whose particle x gets a bound b above T₀ and is not in the fast list yet:
 * they will add it (the flags are bytes, read 4 at a time). */
RG_AVX512 static inline unsigned fast_adds8(const rg_dsmc_system *sys, const uint32_t *x,
                                            __mmask8 cm, __m256 b)
{
    __m256i f = _mm256_mmask_i32gather_epi32(_mm256_setzero_si256(), cm,
                                             _mm256_maskz_loadu_epi32(cm, x),
                                             (const int *)sys->in_fast, 1);
    __mmask8 out = _mm256_testn_epi32_mask(f, _mm256_set1_epi32(0xff));
    return (unsigned)(cm & out & _mm256_cmp_ps_mask(b, _mm256_set1_ps(sys->t0), _CMP_GT_OQ));
}

/* The lanes of chain c (lanes 8c..8c+7) among the first np. */
static inline __mmask8 chain_mask(int np, int c)
{
    int left = np - RG_RNG_LANES * c;
    return left >= RG_RNG_LANES ? 0xff : left > 0 ? (__mmask8)((1u << left) - 1u) : 0;
}

/* The collisions of up to RG_DSMC_LANES pairs (lanes 0..np−1, distinct particles): independent
 * 8-lane chains, so that the processor overlaps their latency. Commits the lanes up to the first
 * after which W must change (its new speed bound exceeds s_max, or the fast list has fewer than
 * two free slots: collide_pair and majorant_changes, lane by lane), and adds the particles to
 * the fast list in the scalar order. Returns the lanes committed; when W must change,
 * *changed = 1 and *raise_m gets the last lane's larger bound. */
RG_AVX512 static int collide_lanes(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                                   const uint32_t *li, const uint32_t *lj, int np, double *raise_m,
                                   int *changed)
{
    enum { NCH = RG_DSMC_LANES / RG_RNG_LANES };
    dsmc_ensure_dirs(sys, RG_DSMC_LANES);
    const int ep = sys->ebuf_pos;
    __mmask8 m[NCH];
    __m512d r[NCH][12];
    __m256 bi[NCH], bj[NCH];
    for (int c = 0; c < NCH; c++) {
        m[c] = chain_mask(np, c);
        if (m[c]) /* (the processor runs the chains alongside each other: independent data) */
            collide8(sys, co, li + RG_RNG_LANES * c, lj + RG_RNG_LANES * c, m[c],
                     ep + RG_RNG_LANES * c, r[c], &bi[c], &bj[c]);
        else
            bi[c] = bj[c] = _mm256_setzero_ps();
    }
    const __m512d smax = _mm512_set1_pd(sys->smax);
    __m512d mx[NCH];
    uint64_t raise = 0, ai = 0, aj = 0;
    for (int c = 0; c < NCH; c++) {
        mx[c] = _mm512_max_pd(_mm512_cvtps_pd(bi[c]), _mm512_cvtps_pd(bj[c]));
        int sh = RG_RNG_LANES * c;
        raise |= (uint64_t)_mm512_mask_cmp_pd_mask(m[c], mx[c], smax, _CMP_GT_OQ) << sh;
        ai |= (uint64_t)fast_adds8(sys, li + sh, m[c], bi[c]) << sh;
        aj |= (uint64_t)fast_adds8(sys, lj + sh, m[c], bj[c]) << sh;
    }
    /* The lane after which the list would be full (rare: it has ≥ 64 free slots after a
     * maintenance pass or a growth, and about one collision in five adds a particle). */
    uint64_t full = 0;
    if ((int64_t)sys->fast_cap < sys->n && sys->nfast + 2 * (uint32_t)np + 2 > sys->fast_cap) {
        uint32_t nf = sys->nfast;
        for (int l = 0; l < np; l++) {
            nf += (uint32_t)((ai >> l & 1u) + (aj >> l & 1u));
            if (nf + 2 > sys->fast_cap) {
                full = UINT64_C(1) << l;
                break;
            }
        }
    }
    /* The usual case commits all lanes, decided by a branch rather than by data, so that the
     * next pass need not wait for these chains of square roots (a change is rare). */
    int nc = np;
    if (__builtin_expect((raise | full) != 0, 0)) {
        nc = __builtin_ctzll(raise | full) + 1;
        double mv[RG_DSMC_LANES];
        for (int c = 0; c < NCH; c++) {
            _mm512_storeu_pd(mv + RG_RNG_LANES * c, mx[c]);
            m[c] = chain_mask(nc, c);
        }
        *raise_m = mv[nc - 1];
        *changed = 1;
        ai &= below(nc), aj &= below(nc);
        __asm__ volatile("" ::: "memory"); /* keep this a branch */
    }
    for (int c = 0; c < NCH; c++)
        if (m[c])
            commit8(sys, li + RG_RNG_LANES * c, lj + RG_RNG_LANES * c, m[c], r[c], bi[c], bj[c]);
    for (uint64_t a = ai | aj; a; a &= a - 1) { /* in lane order, i before j, as collide_pair */
        int l = __builtin_ctzll(a);
        if (ai >> l & 1u)
            sys->in_fast[li[l]] = 1, sys->fast[sys->nfast++] = li[l];
        if (aj >> l & 1u)
            sys->in_fast[lj[l]] = 1, sys->fast[sys->nfast++] = lj[l];
    }
    sys->ebuf_pos += nc;
    return nc;
}

/* One pass over the unused candidates pos..end−1 of the current batch (pass_end), all tested
 * against the current state. The accepted ones before the first candidate that shares a particle
 * with an earlier accepted one (it must see that collision first) are independent: up to
 * RG_DSMC_LANES of them collide together (collide_lanes). Returns the collisions done; *pos_out
 * is where the next pass starts, and *epoch counts the candidates consumed against the current
 * W. */
RG_AVX512 static int collision_pass_avx512(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                               const rg_dsmc_batch *b, int pos, uint64_t room, int *pos_out,
                               uint64_t *epoch)
{
    const int end = pass_end(sys, pos);
    const uint64_t live = (~UINT64_C(0) << pos) & below(end);
    uint64_t acc = 0, bad = 0, empty = 0;
    uint32_t ri[RG_DSMC_BATCH] = {0}, rj[RG_DSMC_BATCH] = {0}, slot[RG_DSMC_BATCH];
    test_batch(sys, b, pos, end, &acc, &bad, ri, rj, slot, &empty);
    acc &= live;
    if (__builtin_expect((bad & live) != 0, 0)) {
        sys->broken = 1; /* a non-finite pair: stop rather than reject it for ever */
        *pos_out = pos;
        return 0;
    }
    if (acc == 0) {
        *epoch += (uint64_t)(end - pos);
        *pos_out = end;
        return 0;
    }
    /* Walk the accepted candidates in order; each one's particles make the later candidates
     * that touch them wait. Stop at the first waiting one, at RG_DSMC_LANES lanes, or at `room`. */
    /* The low 16 bits of the pass's particles, 32 candidates per vector: a later candidate that
     * shares a particle with an accepted one matches there (compared 32 at a time), and the rare
     * matches are checked on the full indices. */
    enum { NV = RG_DSMC_BATCH / 32 };
    __m512i I[NV], J[NV];
    for (int v = 0; v < NV; v++) {
        const uint32_t *a = ri + 32 * v, *c = rj + 32 * v;
        I[v] = _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi32_epi16(_mm512_loadu_si512(a))),
                                  _mm512_cvtepi32_epi16(_mm512_loadu_si512(a + 16)), 1);
        J[v] = _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi32_epi16(_mm512_loadu_si512(c))),
                                  _mm512_cvtepi32_epi16(_mm512_loadu_si512(c + 16)), 1);
    }
    uint32_t li[RG_DSMC_LANES], lj[RG_DSMC_LANES];
    int lk[RG_DSMC_LANES], np = 0;
    uint64_t wait = empty_slot_waits(sys, empty & live, slot, acc);
    uint64_t cap = RG_DSMC_LANES;
    if (__builtin_expect(room < cap, 0)) { /* a branch: the usual cap is a constant */
        cap = room;
        __asm__ volatile("" ::: "memory");
    }
    for (uint64_t a = acc; a; a &= a - 1) {
        int k = __builtin_ctzll(a);
        /* k waits, or a candidate before it does (it must be tested again first) */
        if ((uint64_t)np == cap || (wait & ((UINT64_C(2) << k) - 1)) != 0)
            break;
        uint32_t x = ri[k], y = rj[k];
        li[np] = x, lj[np] = y, lk[np] = k, np++;
        __m512i X = _mm512_set1_epi16((short)x), Y = _mm512_set1_epi16((short)y);
        __mmask32 t[NV];
        for (int v = 0; v < NV; v++)
            t[v] = _kor_mask32(_kor_mask32(_mm512_cmpeq_epi16_mask(I[v], X),
                                           _mm512_cmpeq_epi16_mask(I[v], Y)),
                               _kor_mask32(_mm512_cmpeq_epi16_mask(J[v], X),
                                           _mm512_cmpeq_epi16_mask(J[v], Y)));
        uint64_t hit = _cvtmask64_u64(_mm512_kunpackd((__mmask64)t[1], (__mmask64)t[0])) &
                       (~UINT64_C(1) << k);
        for (; hit; hit &= hit - 1) { /* rare: a shared particle, or equal low bits */
            int q = __builtin_ctzll(hit);
            wait |= (uint64_t)((ri[q] == x) | (ri[q] == y) | (rj[q] == x) | (rj[q] == y)) << q;
        }
    }
    for (int l = np; l < RG_DSMC_LANES; l++)
        li[l] = lj[l] = 0; /* masked off, but loaded */
    double m = 0.0;
    int changed = 0;
    int nc = collide_lanes(sys, co, li, lj, np, &m, &changed);
    int last = lk[nc - 1], stop;
    if (changed) { /* after lane nc−1, W changes: candidates pos..last saw the old one */
        *epoch += (uint64_t)(last + 1 - pos);
        dsmc_change_majorant(sys, m, epoch);
        *pos_out = last + 1;
        return nc;
    }
    if ((uint64_t)nc == room) {
        stop = last + 1; /* the call is complete: what follows is tested in the next one */
    } else {
        /* the first candidate to test again: a waiting one, or an accepted one left out */
        uint64_t again = (wait | (acc & (~UINT64_C(1) << last))) & live;
        stop = again ? __builtin_ctzll(again) : end;
    }
    *epoch += (uint64_t)(stop - pos);
    *pos_out = stop;
    return nc;
}

RG_AVX512 static double maintenance_sums_avx512(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
    const double *p = sys->p;
    __m512d acc[SUM_N], smax = _mm512_setzero_pd();
    for (int q = 0; q < SUM_N; q++)
        acc[q] = _mm512_setzero_pd();
    __m512i off = _mm512_set_epi64(42, 36, 30, 24, 18, 12, 6, 0);
    __m512d z = _mm512_setzero_pd();
    for (int64_t i = 0; i < sys->n; i += RG_RNG_LANES) {
        int64_t left = sys->n - i;
        __mmask8 m = left >= RG_RNG_LANES ? 0xff : (__mmask8)((1u << left) - 1u);
        const double *a = p + RG_DSMC_STRIDE * i;
        __m512d v0 = _mm512_mask_i64gather_pd(z, m, off, a, 8),
                v1 = _mm512_mask_i64gather_pd(z, m, off, a + 1, 8),
                v2 = _mm512_mask_i64gather_pd(z, m, off, a + 2, 8),
                w0 = _mm512_mask_i64gather_pd(z, m, off, a + 3, 8),
                w1 = _mm512_mask_i64gather_pd(z, m, off, a + 4, 8),
                w2 = _mm512_mask_i64gather_pd(z, m, off, a + 5, 8);
        __m512d x = dot3(v0, v0, v1, v1, v2, v2);
        acc[SUM_VX] = _mm512_add_pd(acc[SUM_VX], v0);
        acc[SUM_VY] = _mm512_add_pd(acc[SUM_VY], v1);
        acc[SUM_VZ] = _mm512_add_pd(acc[SUM_VZ], v2);
        acc[SUM_V2] = _mm512_add_pd(acc[SUM_V2], x);
        acc[SUM_W2] = _mm512_add_pd(acc[SUM_W2], dot3(w0, w0, w1, w1, w2, w2));
        __m256 b, unused;
        speed_bound16(x, x, &b, &unused);
        _mm256_mask_storeu_ps(sys->s + i, m, b);
        smax = _mm512_max_pd(smax, _mm512_maskz_mov_pd(m, _mm512_cvtps_pd(b)));
    }
    for (int q = 0; q < SUM_N; q++)
        _mm512_storeu_pd(sums[q], acc[q]);
    return _mm512_reduce_max_pd(smax);
}

/* The same, 16 particles at a time. */
RG_AVX512 static uint32_t fast_list_avx512(rg_dsmc_system *sys)
{
    uint32_t c = 0;
    const __m512 t0 = _mm512_set1_ps(sys->t0);
    __m512i k = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
    const __m512i step = _mm512_set1_epi32(16);
    for (int64_t i = 0; i < sys->n; i += 16, k = _mm512_add_epi32(k, step)) {
        int64_t left = sys->n - i;
        __mmask16 m = left >= 16 ? 0xffff : (__mmask16)((1u << left) - 1u);
        __mmask16 in = _mm512_mask_cmp_ps_mask(m, _mm512_maskz_loadu_ps(m, sys->s + i), t0, _CMP_GT_OQ);
        _mm512_mask_storeu_epi32(sys->fast + c, (__mmask16)((1u << __builtin_popcount(in)) - 1u),
                                 _mm512_maskz_compress_epi32(in, k));
        c += (uint32_t)__builtin_popcount(in);
        uint64_t lo = _pdep_u64(in & 0xffu, UINT64_C(0x0101010101010101)),
                 hi = _pdep_u64(in >> 8, UINT64_C(0x0101010101010101));
        uint8_t bytes[16];
        memcpy(bytes, &lo, 8), memcpy(bytes + 8, &hi, 8);
        memcpy(sys->in_fast + i, bytes, (size_t)(left >= 16 ? 16 : left));
    }
    return c;
}

const dsmc_ops dsmc_avx512 = DSMC_OPS(avx512);

#endif
