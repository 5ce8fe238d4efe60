/* dsmc_portable.c — the collision loop (rg_dsmc_collide) and the portable implementation of the
 * passes that have an AVX-512 twin: drawing the candidates and the unit vectors, the collision
 * pass over a batch, the maintenance sums and the fast list. dsmc_avx512.c computes the same
 * bits; dsmc_ops_of picks the implementation. Also the helpers both paths share: the candidate
 * index draws, the direction buffer, and the change of the majorant after a collision. */
#include <float.h>
#include <math.h>
#include <string.h>

#include "dsmc_internal.h"

/* Eight candidates from three lane draws: a gives i uniform in [0, n) and j uniform in [0, n−1)
 * by Lemire's exact multiply-shift on its two 32-bit halves (a rejected half, probability
 * < n/2^32, is redrawn from sys->fix); u and r, uniform in [0, 1), are the two acceptance
 * variates (r is kept squared). The SIMD draw computes the same values and calls this
 * for a group with a rejected half, so the fix stream is consumed in the same order. */
void dsmc_candidates_from_bits(rg_dsmc_system *sys, rg_dsmc_batch *b, int g, const uint64_t *a,
                                 const uint64_t *u, const uint64_t *r)
{
    uint64_t n = (uint64_t)sys->n;
    for (int l = 0; l < RG_RNG_LANES; l++) {
        uint64_t m1 = (a[l] >> 32) * n, m2 = (a[l] & 0xffffffffu) * (n - 1);
        while (__builtin_expect((uint32_t)m1 < sys->lemire_t1, 0))
            m1 = (rg_rng_next(&sys->fix) >> 32) * n;
        while (__builtin_expect((uint32_t)m2 < sys->lemire_t2, 0))
            m2 = (rg_rng_next(&sys->fix) >> 32) * (n - 1);
        b->i[g + l] = (uint32_t)(m1 >> 32), b->j[g + l] = (uint32_t)(m2 >> 32);
        b->u[g + l] = rg_unit52(u[l]);
        double x = rg_unit52(r[l]);
        b->r2[g + l] = x * x;
    }
}

/* The particle a candidate's first test would settle on with today's weights: its slot's
 * particle for level 1 (when the slot is used), else its level-0 draw. *lv1 tells which. */
static inline uint32_t guess_i(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int l,
                               int *lv1, uint32_t *slot)
{
    double y = b->u[l] * sys->wtot;
    *lv1 = y < sys->w1;
    *slot = *lv1 ? (uint32_t)(y * sys->inv_d1) : UINT32_MAX;
    return b->i[l];
}

/* Large systems prefetch a batch in two stages, so that no load made for a prefetch waits on
 * memory, and only what the tests will likely read (at 10^7 particles the loop is bound by how
 * many lines are in flight, not by how early they are asked for). Stage 1, when the batch is
 * drawn: the bounds of its level-0 particles, and the list slots of its level-1 draws. */
static void prefetch_bounds(const rg_dsmc_system *sys, const rg_dsmc_batch *b)
{
    for (int l = 0; l < RG_DSMC_BATCH; l++) {
        int lv1;
        uint32_t slot, i = guess_i(sys, b, l, &lv1, &slot);
        __builtin_prefetch(lv1 ? (const void *)(sys->fast + (slot < sys->nfast ? slot : 0))
                               : (const void *)(sys->s + i));
    }
}

/* Stage 2, RG_DSMC_AHEAD / 2 batches later (what stage 1 asked for has arrived): the particles
 * and the partner's bound of the level-0 candidates whose first test passes with today's bounds (most still will when
 * the batch is used; branch-free, the guess is a coin flip for the predictor: one not expected
 * to pass prefetches particle 0, as good as nothing), and those of the list's slots. */
static void prefetch_particles(const rg_dsmc_system *sys, const rg_dsmc_batch *b)
{
    for (int l = 0; l < RG_DSMC_BATCH; l++) {
        int lv1;
        uint32_t slot, i = guess_i(sys, b, l, &lv1, &slot);
        size_t keep;
        if (slot < sys->nfast) {
            i = sys->fast[slot];
            keep = 1;
            __builtin_prefetch(sys->s + i);
        } else {
            keep = !lv1 && b->u[l] * sys->wtot - sys->w1 < (double)sys->n * (double)sys->s[i];
        }
        uint32_t j = b->j[l] + (b->j[l] >= i);
        __builtin_prefetch(sys->s + keep * j); /* the partner's bound, read by the pair test */
        prefetch_row(sys->p + keep * RG_DSMC_STRIDE * i);
        prefetch_row(sys->p + keep * RG_DSMC_STRIDE * j);
    }
}

/* Starts loading what the batch will need: the speed bounds of all its particles, and the
 * particles of the candidates whose first test passes with today's bounds (most still will). */
void dsmc_prefetch_batch(const rg_dsmc_system *sys, const rg_dsmc_batch *b)
{
    if (sys->n < RG_DSMC_PREFETCH_FROM || sys->n >= RG_DSMC_TWO_STAGE_FROM)
        return; /* (from RG_DSMC_TWO_STAGE_FROM on: current_batch) */
    for (int l = 0; l < RG_DSMC_BATCH; l++) {
        uint32_t i = b->i[l], j = b->j[l] + (b->j[l] >= i);
        __builtin_prefetch(sys->s + j);
        /* Branch-free (the guess is a coin flip for the predictor): a candidate not expected
         * to pass level 0's test prefetches particle 0, which is as good as nothing. */
        size_t keep = b->u[l] * sys->wtot - sys->w1 < (double)sys->n * (double)sys->s[i];
        const double *a = sys->p + keep * RG_DSMC_STRIDE * i,
                     *c = sys->p + keep * RG_DSMC_STRIDE * j;
        prefetch_row(a), prefetch_row(c);
    }
}

/* A batch is RG_DSMC_BATCH / 8 groups of eight candidates, group by group. */
static void draw_batch_portable(rg_dsmc_system *sys, rg_dsmc_batch *b)
{
    for (int g = 0; g < RG_DSMC_BATCH; g += RG_RNG_LANES) {
        uint64_t a[RG_RNG_LANES], u[RG_RNG_LANES], r[RG_RNG_LANES];
        rg_rng_lanes_next(&sys->cand, a);
        rg_rng_lanes_next(&sys->cand, u);
        rg_rng_lanes_next(&sys->cand, r);
        dsmc_candidates_from_bits(sys, b, g, a, u, r);
    }
    dsmc_prefetch_batch(sys, b);
}

/* The unit vectors, uniform on the sphere (Marsaglia 1972), are one sequence consumed in order:
 * each refill step turns two lane draws into 8 trial points of the square and appends, in lane
 * order, those inside the disc. dsmc_ensure_dirs keeps at least `need` (≤ RG_DSMC_EBUF) unused
 * vectors; when and how often it refills does not change the sequence. */
static void fill_dirs_portable(rg_dsmc_system *sys)
{
    int k = sys->ebuf_len;
    while (k < RG_DSMC_EBUF) {
        uint64_t X[RG_RNG_LANES], Y[RG_RNG_LANES];
        rg_rng_lanes_next(&sys->dir, X);
        rg_rng_lanes_next(&sys->dir, Y);
        for (int l = 0; l < RG_RNG_LANES; l++) {
            double x = rg_sym52(X[l]), y = rg_sym52(Y[l]);
            double q = x * x + y * y;
            double f = 2.0 * sqrt(fabs(1.0 - q)); /* fabs: a rejected trial must not give a NaN */
            /* Branch-free: every trial is written and kept only when inside (q < 1). */
            sys->ex[k] = x * f, sys->ey[k] = y * f, sys->ez[k] = 1.0 - 2.0 * q;
            k += q < 1.0;
        }
    }
    sys->ebuf_len = k;
}

void dsmc_ensure_dirs(rg_dsmc_system *sys, int need)
{
    int left = sys->ebuf_len - sys->ebuf_pos;
    if (left >= need)
        return;
    memmove(sys->ex, sys->ex + sys->ebuf_pos, (size_t)left * sizeof(double));
    memmove(sys->ey, sys->ey + sys->ebuf_pos, (size_t)left * sizeof(double));
    memmove(sys->ez, sys->ez + sys->ebuf_pos, (size_t)left * sizeof(double));
    sys->ebuf_len = left;
    sys->ebuf_pos = 0;
    dsmc_ops_of(sys)->fill_dirs(sys);
}

/* The accepted collision of pair (i, j): σ̂ with density ∝ (ĝ·σ̂) on the hemisphere around ĝ is
 * the direction of ĝ + e with e uniform on the unit sphere (a sphere through the origin seen
 * from the origin). Updates the two speed bounds and returns the larger. The reference for the
 * SIMD path's collide8. */
static inline double collide_pair(rg_dsmc_system *sys, const rg_collision_coeffs *co, uint32_t i,
                                  uint32_t j)
{
    double *v1 = sys->p + (size_t)RG_DSMC_STRIDE * i, *v2 = sys->p + (size_t)RG_DSMC_STRIDE * j;
    double g0 = v1[0] - v2[0], g1 = v1[1] - v2[1], g2 = v1[2] - v2[2];
    double gabs = sqrt(g0 * g0 + g1 * g1 + g2 * g2);
    dsmc_ensure_dirs(sys, 1);
    int k = sys->ebuf_pos++;
    double s[3] = {g0 + gabs * sys->ex[k], g1 + gabs * sys->ey[k], g2 + gabs * sys->ez[k]};
    double ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    double is = 1.0 / sqrt(dmax(ss, 1e-300)); /* ss = 0 only for e = −ĝ exactly */
    s[0] *= is, s[1] *= is, s[2] *= is;
    rg_collide(co, s, v1, v1 + 3, v2, v2 + 3);
    float b1 = speed_bound(v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2]);
    float b2 = speed_bound(v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2]);
    sys->s[i] = b1, sys->s[j] = b2;
    note_fast(sys, i, b1);
    note_fast(sys, j, b2);
    return dmax((double)b1, (double)b2);
}

/* Moves to the next batch when the current one is used up, drawing a new one in its place. */
static inline rg_dsmc_batch *current_batch(rg_dsmc_system *sys)
{
    if (sys->ring_pos == RG_DSMC_BATCH) {
        rg_dsmc_batch *drawn = &sys->ring[sys->ring_cur];
        dsmc_ops_of(sys)->draw_batch(sys, drawn);
        sys->ring_cur = (sys->ring_cur + 1) % RG_DSMC_AHEAD;
        sys->ring_pos = 0;
        if (sys->n >= RG_DSMC_TWO_STAGE_FROM) {
            prefetch_bounds(sys, drawn);
            prefetch_particles(sys, &sys->ring[(sys->ring_cur + RG_DSMC_AHEAD / 2) % RG_DSMC_AHEAD]);
        }
    }
    return &sys->ring[sys->ring_cur];
}

/* Changes W after a collision (rare): raises s_max to the new bound m when above it, and adds
 * slots to a full fast list. *epoch candidates were drawn against the old W: their weight goes
 * into the τ sum now. Returns 0 when the new bound is not finite (the run is broken). */
int dsmc_change_majorant(rg_dsmc_system *sys, double m, uint64_t *epoch)
{
    sys->inv_g_sum += (double)*epoch * sys->inv_gmax;
    *epoch = 0;
    if (!(m <= DBL_MAX)) { /* an infinite bound rejects all */
        sys->broken = 1;
        return 0;
    }
    if (m > sys->smax)
        sys->smax = m;
    if (fast_list_full(sys)) {
        uint64_t grow = sys->fast_cap / 2 > 64 ? sys->fast_cap / 2 : 64,
                 cap = (uint64_t)sys->fast_cap + grow;
        sys->fast_cap = (uint32_t)(cap < (uint64_t)sys->n ? cap : (uint64_t)sys->n);
    }
    dsmc_set_majorant(sys);
    return 1;
}

/* The first test of candidate k (dsmc.h): y = u W chooses level 1 when below W₁, and then the
 * slot ⌊y/d1⌋, whose particle is kept when the rest y − slot d1 is below s_i − T₀ (empty slots
 * keep nothing); level 0 keeps particle b->i[k] when y − W₁ < n s_i. Returns whether i is kept;
 * sets the pair it settled on, and for an empty slot *slot (else UINT32_MAX). The SIMD path's
 * test_batch does the same arithmetic lane by lane. */
static inline int first_test(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int k,
                             uint32_t *ri, uint32_t *rj, uint32_t *slot_out, int *bad)
{
    double y = b->u[k] * sys->wtot, si = 0.0;
    uint32_t i = b->i[k];
    int keep = 0;
    *slot_out = UINT32_MAX;
    if (y < sys->w1) {
        uint32_t slot = (uint32_t)(y * sys->inv_d1);
        if (slot > sys->fast_cap - 1)
            slot = sys->fast_cap - 1; /* y just below W₁, rounded up */
        if (slot < sys->nfast) {
            i = sys->fast[slot];
            si = (double)sys->s[i];
            keep = dmax(y - (double)slot * sys->d1, 0.0) < si - (double)sys->t0;
        } else {
            *slot_out = slot;
        }
    } else {
        si = (double)sys->s[i];
        keep = y - sys->w1 < (double)sys->n * si;
    }
    *bad = !(si <= FLT_MAX);
    uint32_t j = b->j[k];
    *ri = i, *rj = j + (j >= i);
    return keep;
}

/* The scalar path: for each candidate, the first test above, then the pair test |g|² > r²
 * (s_i + s_j)² (the pair is then accepted with probability |g|/(s_i + s_j) ≤ 1), see dsmc.h,
 * each candidate against the state the earlier ones left. The first test of a pass's
 * candidates is done for all of them without branches on its outcome (it reads only the bounds
 * and the list), and redone for the later ones whenever a collision changes what it reads. */
static uint64_t first_tests(const rg_dsmc_system *sys, const rg_dsmc_batch *b, int from, int end,
                            uint32_t *ri, uint32_t *rj, uint32_t *slot, uint64_t *empty,
                            uint64_t *bad)
{
    uint64_t f = 0, bd = 0, em = 0;
    for (int k = from; k < end; k++) {
        int bk;
        f |= (uint64_t)first_test(sys, b, k, ri + k, rj + k, slot + k, &bk) << k;
        bd |= (uint64_t)bk << k;
        em |= (uint64_t)(slot[k] != UINT32_MAX) << k;
    }
    *bad = bd;
    *empty = em;
    return f;
}

/* Whether particle x may be in the signature (no false negatives). */
#define RG_SIG_WORDS 64 /* 4096 bits of a hash of the particle index */

static inline int sig_has(const uint64_t sig[RG_SIG_WORDS], uint32_t x)
{
    return (int)((sig[(x >> 6) & (RG_SIG_WORDS - 1)] >> (x & 63)) & 1u);
}

/* One pass over candidates pos..end−1 of b (pass_end), the same decisions as collision_pass_avx512: both
 * tests for all of them without branches, then the accepted ones in order until one (or a
 * candidate before it) touches a particle that an earlier collision of the pass changed. */
static inline __attribute__((always_inline)) int
collision_pass_body(rg_dsmc_system *sys, const rg_collision_coeffs *co, const rg_dsmc_batch *b,
                    int pos, uint64_t room, int *pos_out, uint64_t *epoch)
{
    const double *p = sys->p;
    const int end = pass_end(sys, pos);
    uint32_t ri[RG_DSMC_BATCH], rj[RG_DSMC_BATCH], slot[RG_DSMC_BATCH];
    uint64_t bad, empty, acc = 0;
    uint64_t first = first_tests(sys, b, pos, end, ri, rj, slot, &empty, &bad);
    for (uint64_t f = first; f; f &= f - 1) {
        int k = __builtin_ctzll(f);
        uint32_t i = ri[k], j = rj[k];
        double si = sys->s[i], sj = sys->s[j];
        const double *a = p + (size_t)RG_DSMC_STRIDE * i, *c = p + (size_t)RG_DSMC_STRIDE * j;
        double g0 = a[0] - c[0], g1 = a[1] - c[1], g2 = a[2] - c[2];
        double gg = g0 * g0 + g1 * g1 + g2 * g2, lam = si + sj;
        acc |= (uint64_t)(gg > b->r2[k] * (lam * lam)) << k;
        bad |= (uint64_t)!(gg <= DBL_MAX && sj <= FLT_MAX) << k;
    }
    if (__builtin_expect(bad != 0, 0)) {
        sys->broken = 1; /* a non-finite speed or pair: stop rather than spin on it for ever */
        *pos_out = pos;
        return 0;
    }
    if (acc == 0) {
        *epoch += (uint64_t)(end - pos);
        *pos_out = end;
        return 0;
    }
    /* Which particles occur more than once among the pass's candidates (hashed, so a few
     * false alarms): only those can make a later candidate wait. */
    uint64_t once[RG_SIG_WORDS] = {0}, twice[RG_SIG_WORDS] = {0};
    for (int q = pos; q < end; q++) {
        uint32_t x[2] = {ri[q], rj[q]};
        for (int e = 0; e < 2; e++) {
            int w = (int)((x[e] >> 6) & (RG_SIG_WORDS - 1));
            uint64_t bit = UINT64_C(1) << (x[e] & 63);
            twice[w] |= once[w] & bit;
            once[w] |= bit;
        }
    }
    int nc = 0, last = pos;
    uint64_t wait = empty_slot_waits(sys, empty, slot, acc);
    for (uint64_t m = acc; m; m &= m - 1) {
        int k = __builtin_ctzll(m);
        if ((wait & ((UINT64_C(2) << k) - 1)) != 0)
            break; /* k waits, or a candidate before it does */
        uint32_t i = ri[k], j = rj[k];
        double smax_new = collide_pair(sys, co, i, j);
        nc++, last = k;
        if (__builtin_expect(majorant_changes(sys, smax_new), 0)) {
            *epoch += (uint64_t)(k + 1 - pos); /* candidates pos..k saw the old W */
            dsmc_change_majorant(sys, smax_new, epoch);
            *pos_out = k + 1;
            return nc;
        }
        if ((uint64_t)nc == room)
            break;
        if (sig_has(twice, i) || sig_has(twice, j))
            for (int q = k + 1; q < end; q++)
                wait |= (uint64_t)((ri[q] == i) | (ri[q] == j) | (rj[q] == i) | (rj[q] == j))
                        << q;
    }
    int stop;
    if ((uint64_t)nc == room) {
        stop = last + 1;
    } else {
        uint64_t again = wait | (acc & (~UINT64_C(1) << last));
        stop = again ? __builtin_ctzll(again) : end;
    }
    *epoch += (uint64_t)(stop - pos);
    *pos_out = stop;
    return nc;
}

static int collision_pass_portable(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                                   const rg_dsmc_batch *b, int pos, uint64_t room, int *pos_out,
                                   uint64_t *epoch)
{
    return collision_pass_body(sys, co, b, pos, room, pos_out, epoch);
}

#ifdef RG_HAVE_AVX512_PATH
/* The AVX2 path's pass (dsmc_avx2.c): this code, compiled for AVX2. */
RG_AVX2 int dsmc_collision_pass_avx2(rg_dsmc_system *sys, const rg_collision_coeffs *co,
                                     const rg_dsmc_batch *b, int pos, uint64_t room, int *pos_out,
                                     uint64_t *epoch)
{
    return collision_pass_body(sys, co, b, pos, room, pos_out, epoch);
}
#endif

void rg_dsmc_collide(rg_dsmc_system *sys, uint64_t count)
{
    dsmc_pass_fn pass = dsmc_ops_of(sys)->collision_pass;
    const rg_collision_coeffs co = sys->coeffs;
    uint64_t done = 0, cand = 0, epoch = 0;
    unsigned passes = 0;
    while (done < count && !sys->broken) {
        const rg_dsmc_batch *b = current_batch(sys);
        int pos = sys->ring_pos, next;
        done += (uint64_t)pass(sys, &co, b, pos, count - done, &next, &epoch);
        cand += (uint64_t)(next - pos);
        sys->ring_pos = next;
        /* A cancel must get through whatever the acceptance and the machine's speed are: every
         * 16 passes (≤ 1024 candidates: microseconds in a Release build, a few milliseconds
         * under ASan on a loaded machine), not every so many collisions. */
        if ((++passes & 15) == 0 && sys->cancel &&
            __atomic_load_n(sys->cancel, __ATOMIC_RELAXED))
            break;
    }
    sys->inv_g_sum += (double)epoch * sys->inv_gmax;
    sys->collisions += done;
    sys->candidates += cand;
}

/* The sums of a maintenance pass in 8 lanes, with the speed bounds and their maximum. */
static inline __attribute__((always_inline)) double
maintenance_sums_body(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
    const double *p = sys->p;
    double smax = 0.0;
    memset(sums, 0, SUM_N * RG_RNG_LANES * sizeof(double));
    for (int64_t i = 0; i < sys->n; i++) {
        const double *a = p + RG_DSMC_STRIDE * i, *b = a + 3;
        int l = (int)(i & (RG_RNG_LANES - 1));
        double x = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        sums[SUM_VX][l] += a[0], sums[SUM_VY][l] += a[1], sums[SUM_VZ][l] += a[2];
        sums[SUM_V2][l] += x;
        sums[SUM_W2][l] += b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        float sb = speed_bound(x);
        sys->s[i] = sb;
        smax = dmax(smax, (double)sb);
    }
    return smax;
}

static double maintenance_sums_portable(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
    return maintenance_sums_body(sys, sums);
}

#ifdef RG_HAVE_AVX512_PATH
/* (with gathers of the rows, as the AVX-512 path does, it took twice as long on this AMD core) */
RG_AVX2 double dsmc_maintenance_sums_avx2(rg_dsmc_system *sys, double sums[SUM_N][RG_RNG_LANES])
{
    return maintenance_sums_body(sys, sums);
}
#endif

/* The fast list of the current bounds: the particles with s_k > T₀ in index order, and their
 * flags. Returns how many. */
static inline __attribute__((always_inline)) uint32_t fast_list_body(rg_dsmc_system *sys)
{
    uint32_t c = 0;
    const float t0 = sys->t0;
    for (int64_t k = 0; k < sys->n; k++) {
        uint8_t in = sys->s[k] > t0;
        sys->fast[c] = (uint32_t)k; /* branch-free: kept when in */
        c += in;
        sys->in_fast[k] = in;
    }
    return c;
}

static uint32_t fast_list_portable(rg_dsmc_system *sys)
{
    return fast_list_body(sys);
}

#ifdef RG_HAVE_AVX512_PATH
RG_AVX2 uint32_t dsmc_fast_list_avx2(rg_dsmc_system *sys)
{
    return fast_list_body(sys);
}
#endif

const dsmc_ops dsmc_portable = DSMC_OPS(portable);
