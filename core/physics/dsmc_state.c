/* dsmc_state.c — one DSMC replica's exact state as bytes (sim_state.h).
 *
 * Fields in the order written (sim_state.h: little-endian, doubles as their bits):
 *   head "RGDS", format, n                       u32 tag-bytes, u32, u64
 *   α β κ α̃ β̃ spin_factor                       6 f64 (the derived ones checked on restore)
 *   rescale_below                                f64
 *   rng, cand (4 × 8 lanes), dir (4 × 8), fix    u64 each, cand/dir word-major
 *   lemire_t1, lemire_t2                         u32 (checked against n)
 *   ring[0..3]: i[64], j[64], u[64], r²[64]      u32, u32, f64, f64 (the candidates drawn ahead)
 *   ring_cur, ring_pos                           u32
 *   ebuf_len, ebuf_pos, ex/ey/ez[0..ebuf_len)    u32, u32, f64 × 3 × ebuf_len (unit vectors ahead)
 *   smax, T₀, d1, 1/d1, W₁, W, 1/g_max           f64, f32, f64 × 5 (the majorant as it is)
 *   nfast, C₁, fast[0..nfast)                    u32, u32, u32 × nfast (the flags follow from it)
 *   collisions, candidates                       u64
 *   inv_g_sum, τ, √T_t at the last pass           f64
 *   scale_exp, scale_exp_w                       i32
 *   max_mean_rel, broken                         f64, u32
 *   per particle: v xyz, ω xyz, s                f64 × 6, f32 (52 bytes)
 * Not written: the pointers, sys->simd and sys->cancel (the caller's), in_fast (rebuilt). */
#include <math.h>
#include <string.h>

#include "dsmc_internal.h"
#include "sim_state.h"
#include "sim_state_io.h"

#define EBUF_CAP (RG_DSMC_EBUF + 2 * RG_RNG_LANES)

static void put_rng(st_writer *w, const rg_rng *r)
{
    for (int q = 0; q < 4; q++)
        st_put_u64(w, r->s[q]);
}

static void put_lanes(st_writer *w, const rg_rng_lanes *g)
{
    for (int q = 0; q < 4; q++)
        for (int l = 0; l < RG_RNG_LANES; l++)
            st_put_u64(w, g->s[q][l]);
}

static void get_rng(st_reader *r, rg_rng *g)
{
    for (int q = 0; q < 4; q++)
        g->s[q] = st_get_u64(r);
}

static void get_lanes(st_reader *r, rg_rng_lanes *g)
{
    for (int q = 0; q < 4; q++)
        for (int l = 0; l < RG_RNG_LANES; l++)
            g->s[q][l] = st_get_u64(r);
}

/* The one list of the fields: counts when w->p is NULL. */
static void encode(const rg_dsmc_system *sys, st_writer *w)
{
    st_put_head(w, "RGDS", sys->n);
    st_put_coeffs(w, &sys->coeffs);
    st_put_f64(w, sys->rescale_below);
    put_rng(w, &sys->rng);
    put_lanes(w, &sys->cand);
    put_lanes(w, &sys->dir);
    put_rng(w, &sys->fix);
    st_put_u32(w, sys->lemire_t1), st_put_u32(w, sys->lemire_t2);
    for (int k = 0; k < RG_DSMC_AHEAD; k++) {
        const rg_dsmc_batch *b = &sys->ring[k];
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            st_put_u32(w, b->i[l]);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            st_put_u32(w, b->j[l]);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            st_put_f64(w, b->u[l]);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            st_put_f64(w, b->r2[l]);
    }
    st_put_u32(w, (uint32_t)sys->ring_cur), st_put_u32(w, (uint32_t)sys->ring_pos);
    st_put_u32(w, (uint32_t)sys->ebuf_len), st_put_u32(w, (uint32_t)sys->ebuf_pos);
    const double *e[3] = {sys->ex, sys->ey, sys->ez};
    for (int d = 0; d < 3; d++)
        for (int k = 0; k < sys->ebuf_len; k++)
            st_put_f64(w, e[d][k]);
    st_put_f64(w, sys->smax), st_put_f32(w, sys->t0);
    st_put_f64(w, sys->d1), st_put_f64(w, sys->inv_d1), st_put_f64(w, sys->w1);
    st_put_f64(w, sys->wtot), st_put_f64(w, sys->inv_gmax);
    st_put_u32(w, sys->nfast), st_put_u32(w, sys->fast_cap);
    for (uint32_t k = 0; k < sys->nfast; k++)
        st_put_u32(w, sys->fast[k]);
    st_put_u64(w, sys->collisions), st_put_u64(w, sys->candidates);
    st_put_f64(w, sys->inv_g_sum), st_put_f64(w, sys->tau), st_put_f64(w, sys->sqrtT_last);
    st_put_u32(w, (uint32_t)sys->scale_exp), st_put_u32(w, (uint32_t)sys->scale_exp_w);
    st_put_f64(w, sys->max_mean_rel), st_put_u32(w, (uint32_t)sys->broken);
    if (w->p == NULL) { /* (counting: the particles' bytes without the loop) */
        w->n += (size_t)sys->n * (RG_DSMC_STRIDE * 8 + 4);
        return;
    }
    for (int64_t i = 0; i < sys->n; i++) {
        const double *a = sys->p + RG_DSMC_STRIDE * i;
        for (int c = 0; c < RG_DSMC_STRIDE; c++)
            st_put_f64(w, a[c]);
        st_put_f32(w, sys->s[i]);
    }
}

size_t rg_dsmc_state_size(const rg_dsmc_system *sys)
{
    st_writer w = {NULL, 0};
    encode(sys, &w);
    return w.n;
}

/* (encode with the signature st_save takes) */
static void encode_any(const void *sys, st_writer *w)
{
    encode(sys, w);
}

rg_status rg_dsmc_state_save(const rg_dsmc_system *sys, void *buf, size_t size, rg_error *err)
{
    return st_save(encode_any, sys, "DSMC", buf, size, err);
}

static rg_status bad(rg_error *err, const char *what)
{
    return rg_fail(err, RG_EINVAL, "state", "inconsistent DSMC state: %s", what);
}

/* The fields after the head and the coefficients (read into sys as they come). */
static rg_status decode(rg_dsmc_system *sys, st_reader *r, rg_error *err)
{
    int64_t n = sys->n;
    sys->rescale_below = st_get_f64(r);
    get_rng(r, &sys->rng);
    get_lanes(r, &sys->cand);
    get_lanes(r, &sys->dir);
    get_rng(r, &sys->fix);
    uint32_t t1 = st_get_u32(r), t2 = st_get_u32(r), n32 = (uint32_t)n;
    sys->lemire_t1 = (uint32_t)(-n32) % n32;
    sys->lemire_t2 = (uint32_t)(-(n32 - 1)) % (n32 - 1);
    if (r->bad)
        return bad(err, "truncated before the candidates");
    if (!(sys->rescale_below > 0.0 && sys->rescale_below < 1.0))
        return bad(err, "rescale_below is not in (0, 1)");
    if (t1 != sys->lemire_t1 || t2 != sys->lemire_t2)
        return bad(err, "the index thresholds do not follow from n");
    for (int k = 0; k < RG_DSMC_AHEAD; k++) {
        rg_dsmc_batch *b = &sys->ring[k];
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            b->i[l] = st_get_u32(r);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            b->j[l] = st_get_u32(r);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            b->u[l] = st_get_f64(r);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            b->r2[l] = st_get_f64(r);
        for (int l = 0; l < RG_DSMC_BATCH; l++)
            if (b->i[l] >= n32 || b->j[l] >= n32 - 1 || !(b->u[l] >= 0.0 && b->u[l] < 1.0) ||
                !(b->r2[l] >= 0.0 && b->r2[l] < 1.0))
                return bad(err, "a candidate drawn ahead is out of range");
    }
    uint32_t rc = st_get_u32(r), rp = st_get_u32(r), el = st_get_u32(r), ep = st_get_u32(r);
    if (r->bad)
        return bad(err, "truncated in the candidates");
    if (rc >= RG_DSMC_AHEAD || rp > RG_DSMC_BATCH || el > EBUF_CAP || ep > el)
        return bad(err, "a position in the candidates or the unit vectors is out of range");
    sys->ring_cur = (int)rc, sys->ring_pos = (int)rp;
    sys->ebuf_len = (int)el, sys->ebuf_pos = (int)ep;
    double *e[3] = {sys->ex, sys->ey, sys->ez};
    for (int d = 0; d < 3; d++)
        for (uint32_t k = 0; k < el; k++)
            e[d][k] = st_get_f64(r);
    sys->smax = st_get_f64(r), sys->t0 = st_get_f32(r);
    sys->d1 = st_get_f64(r), sys->inv_d1 = st_get_f64(r), sys->w1 = st_get_f64(r);
    sys->wtot = st_get_f64(r), sys->inv_gmax = st_get_f64(r);
    sys->nfast = st_get_u32(r), sys->fast_cap = st_get_u32(r);
    if (r->bad)
        return bad(err, "truncated before the fast list");
    if (!isfinite(sys->smax) || !isfinite(sys->t0) || !isfinite(sys->d1) ||
        !isfinite(sys->inv_d1) || !isfinite(sys->w1) || !isfinite(sys->wtot) ||
        !isfinite(sys->inv_gmax))
        return bad(err, "the majorant is not finite");
    if (sys->fast_cap < 1 || (int64_t)sys->fast_cap > n || sys->nfast > sys->fast_cap)
        return bad(err, "the fast list's length or capacity is out of range");
    /* The flags are those of the list's particles: no particle twice. */
    memset(sys->in_fast, 0, (size_t)n + 3);
    for (uint32_t k = 0; k < sys->nfast; k++) {
        uint32_t x = st_get_u32(r);
        if (r->bad)
            return bad(err, "truncated in the fast list");
        if (x >= n32 || sys->in_fast[x])
            return bad(err, "the fast list holds an index out of range or twice");
        sys->fast[k] = x;
        sys->in_fast[x] = 1;
    }
    sys->collisions = st_get_u64(r), sys->candidates = st_get_u64(r);
    sys->inv_g_sum = st_get_f64(r), sys->tau = st_get_f64(r), sys->sqrtT_last = st_get_f64(r);
    sys->scale_exp = st_get_i32(r), sys->scale_exp_w = st_get_i32(r);
    sys->max_mean_rel = st_get_f64(r);
    uint32_t broken = st_get_u32(r);
    if (broken > 1)
        return bad(err, "the broken flag is not 0 or 1");
    sys->broken = (int)broken;
    if (!st_have(r, (size_t)n * (RG_DSMC_STRIDE * 8 + 4)))
        return bad(err, "truncated in the particles");
    for (int64_t i = 0; i < n; i++) {
        double *a = sys->p + RG_DSMC_STRIDE * i;
        for (int c = 0; c < RG_DSMC_STRIDE; c++)
            a[c] = st_get_f64(r);
        sys->s[i] = st_get_f32(r);
    }
    if (r->left != 0)
        return bad(err, "bytes after the particles");
    return RG_OK;
}

rg_status rg_dsmc_state_restore(rg_dsmc_system *sys, const void *buf, size_t size, rg_error *err)
{
    if (sys->mem == NULL)
        return rg_fail(err, RG_EINVAL, "state", "restore into a DSMC system that is not allocated");
    rg_dsmc_system before = *sys;
    st_reader r = {buf, buf ? size : 0, 0};
    rg_status s = st_get_head(&r, "RGDS", "DSMC", sys->n, err);
    if (s == RG_OK)
        s = st_get_coeffs(&r, &sys->coeffs, err);
    if (s == RG_OK)
        s = decode(sys, &r, err);
    if (s != RG_OK) {
        *sys = before;
        sys->broken = 1;
    }
    return s;
}
