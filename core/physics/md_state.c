/* md_state.c — one MD replica's exact state as bytes (sim_state.h).
 *
 * The future of an event-driven system depends on more than its particles: the events it has
 * already computed (each from the positions at the time it was computed; computed again later
 * they would differ in the last bits), the stale ones that come up and are recomputed, the
 * order of the cell lists and of the calendar queue. So the records are written as they are,
 * and a restore checks that they form one consistent structure (every particle in exactly one
 * cell list, the lists and the queue free of loops, every index in range, the events what the
 * records say) instead of trusting them.
 *
 * Fields in the order written (sim_state.h: little-endian, doubles as their bits):
 *   head "RGMD", format, n                          u32 tag-bytes, u32, u64
 *   φ, cells per side, q_mask                       f64, u32, u64 (checked against the system)
 *   the job's rule, the TC model's elastic rule     6 f64 each (derived ones checked)
 *   q_kc, q_cur_n, q_count                          i64
 *   q_inv_w, now, t_c, Σ|v|², dτ_B/dt, τ_B          f64
 *   collisions, events, tc_collisions, tc_since, coll_since   u64
 *   scale_exp, scale_exp_w                          i32
 *   rescale_below, max_mean_rel, broken             f64, f64, u32
 *   per particle (141 bytes):
 *     flight: r xyz, t, v xyz, next, cell_of        f64 × 7, i32, i32
 *     body: ω xyz, t_last, coll_t, cross_t,         f64 × 6,
 *           coll_partner, coll_pcount, count, cross_dir       i32, u32, u32, u8
 *     queue entry: ev_t, q_next, partner            f64, i32, i32
 *   the current bucket's events q_cur[0..q_cur_n)   i32
 *   the cell list heads (cells³), the bucket heads (q_mask + 1)   i32
 * Not written: the pointers, the geometry (from n and φ at allocation), cancel, failure. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "md.h"
#include "sim_state.h"
#include "sim_state_io.h"

/* The queue's markers in q_next (md.c). */
#define Q_NONE (-2)
#define Q_CUR(k) (-3 - (int32_t)(k))
#define Q_FAR 0x1p60

static size_t cells(const rg_md_system *sys)
{
    return (size_t)sys->nc * (size_t)sys->nc * (size_t)sys->nc;
}

#define MD_RECORD_BYTES (7 * 8 + 2 * 4 + 6 * 8 + 3 * 4 + 1 + 8 + 2 * 4)

static void encode(const rg_md_system *sys, st_writer *w)
{
    st_put_head(w, "RGMD", sys->n);
    st_put_f64(w, sys->phi), st_put_u32(w, (uint32_t)sys->nc), st_put_u64(w, (uint64_t)sys->q_mask);
    st_put_coeffs(w, &sys->coeffs);
    st_put_coeffs(w, &sys->elastic);
    st_put_u64(w, (uint64_t)sys->q_kc), st_put_u64(w, (uint64_t)sys->q_cur_n);
    st_put_u64(w, (uint64_t)sys->q_count);
    st_put_f64(w, sys->q_inv_w), st_put_f64(w, sys->now), st_put_f64(w, sys->tc);
    st_put_f64(w, sys->sum_v2), st_put_f64(w, sys->tau_rate), st_put_f64(w, sys->tau_b);
    st_put_u64(w, sys->collisions), st_put_u64(w, sys->events), st_put_u64(w, sys->tc_collisions);
    st_put_u64(w, sys->tc_since), st_put_u64(w, sys->coll_since);
    st_put_u32(w, (uint32_t)sys->scale_exp), st_put_u32(w, (uint32_t)sys->scale_exp_w);
    st_put_f64(w, sys->rescale_below), st_put_f64(w, sys->max_mean_rel);
    st_put_u32(w, (uint32_t)sys->broken);
    size_t nb = (size_t)sys->q_mask + 1;
    if (w->p == NULL) { /* (counting) */
        w->n += (size_t)sys->n * MD_RECORD_BYTES +
                4 * ((size_t)sys->q_cur_n + cells(sys) + nb);
        return;
    }
    for (int64_t i = 0; i < sys->n; i++) {
        const rg_md_particle *p = &sys->p[i];
        const rg_md_body *b = &sys->b[i];
        const rg_md_qentry *q = &sys->q[i];
        for (int d = 0; d < 3; d++)
            st_put_f64(w, p->r[d]);
        st_put_f64(w, p->t);
        for (int d = 0; d < 3; d++)
            st_put_f64(w, p->v[d]);
        st_put_u32(w, (uint32_t)p->next), st_put_u32(w, (uint32_t)p->cell_of);
        for (int d = 0; d < 3; d++)
            st_put_f64(w, b->w[d]);
        st_put_f64(w, b->t_last), st_put_f64(w, b->coll_t), st_put_f64(w, b->cross_t);
        st_put_u32(w, (uint32_t)b->coll_partner), st_put_u32(w, b->coll_pcount);
        st_put_u32(w, b->count);
        uint8_t dir = (uint8_t)b->cross_dir;
        st_put_bytes(w, &dir, 1);
        st_put_f64(w, q->ev_t), st_put_u32(w, (uint32_t)q->q_next);
        st_put_u32(w, (uint32_t)q->partner);
    }
    for (int64_t k = 0; k < sys->q_cur_n; k++)
        st_put_u32(w, (uint32_t)sys->q_cur[k]);
    for (size_t c = 0; c < cells(sys); c++)
        st_put_u32(w, (uint32_t)sys->head[c]);
    for (size_t k = 0; k < nb; k++)
        st_put_u32(w, (uint32_t)sys->q_bucket[k]);
}

size_t rg_md_state_size(const rg_md_system *sys)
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

rg_status rg_md_state_save(const rg_md_system *sys, void *buf, size_t size, rg_error *err)
{
    return st_save(encode_any, sys, "MD", buf, size, err);
}

static rg_status bad(rg_error *err, const char *what)
{
    return rg_fail(err, RG_EINVAL, "state", "inconsistent MD state: %s", what);
}

/* The scalars after the head and the rules. */
static rg_status decode_scalars(rg_md_system *sys, st_reader *r, rg_error *err)
{
    sys->q_kc = st_get_i64(r), sys->q_cur_n = st_get_i64(r), sys->q_count = st_get_i64(r);
    sys->q_inv_w = st_get_f64(r), sys->now = st_get_f64(r), sys->tc = st_get_f64(r);
    sys->sum_v2 = st_get_f64(r), sys->tau_rate = st_get_f64(r), sys->tau_b = st_get_f64(r);
    sys->collisions = st_get_u64(r), sys->events = st_get_u64(r);
    sys->tc_collisions = st_get_u64(r), sys->tc_since = st_get_u64(r);
    sys->coll_since = st_get_u64(r);
    sys->scale_exp = st_get_i32(r), sys->scale_exp_w = st_get_i32(r);
    sys->rescale_below = st_get_f64(r), sys->max_mean_rel = st_get_f64(r);
    uint32_t broken = st_get_u32(r);
    if (r->bad)
        return bad(err, "truncated in its scalars");
    if (sys->q_cur_n < 0 || sys->q_cur_n > sys->n || sys->q_count < sys->q_cur_n ||
        sys->q_count > sys->n)
        return bad(err, "the queue's counts are out of range");
    if (!(sys->q_inv_w > 0.0 && sys->q_inv_w < INFINITY) || !isfinite(sys->now))
        return bad(err, "the queue's bucket width or the time is not finite");
    if (!(sys->rescale_below > 0.0 && sys->rescale_below < 1.0))
        return bad(err, "rescale_below is not in (0, 1)");
    if (broken > 2)
        return bad(err, "the broken flag is not 0, 1 or 2");
    sys->broken = (int)broken;
    return RG_OK;
}

/* Particle i's records, with the checks that need only them. */
static rg_status decode_particle(rg_md_system *sys, st_reader *r, int32_t i, rg_error *err)
{
    rg_md_particle *p = &sys->p[i];
    rg_md_body *b = &sys->b[i];
    rg_md_qentry *q = &sys->q[i];
    for (int d = 0; d < 3; d++)
        p->r[d] = st_get_f64(r);
    p->t = st_get_f64(r);
    for (int d = 0; d < 3; d++)
        p->v[d] = st_get_f64(r);
    p->next = st_get_i32(r), p->cell_of = st_get_i32(r);
    for (int d = 0; d < 3; d++)
        b->w[d] = st_get_f64(r);
    b->t_last = st_get_f64(r), b->coll_t = st_get_f64(r), b->cross_t = st_get_f64(r);
    b->coll_partner = st_get_i32(r), b->coll_pcount = st_get_u32(r), b->count = st_get_u32(r);
    uint8_t dir;
    st_get_bytes(r, &dir, 1);
    b->cross_dir = (int8_t)dir;
    memset(b->pad, 0, sizeof b->pad);
    q->ev_t = st_get_f64(r), q->q_next = st_get_i32(r), q->partner = st_get_i32(r);
    int32_t n = (int32_t)sys->n, nc = sys->nc, c = p->cell_of;
    if (r->bad)
        return bad(err, "truncated in the particles");
    if (p->next < -1 || p->next >= n || c < 0 || (c & 1023) >= nc || (c >> 10 & 1023) >= nc ||
        (c >> 20) >= nc)
        return bad(err, "a particle's cell or cell list link is out of range");
    if (b->coll_partner < -1 || b->coll_partner >= n || b->coll_partner == i || dir >= 6 ||
        (b->coll_partner < 0 && b->coll_t < INFINITY) || q->partner != b->coll_partner)
        return bad(err, "a particle's collision partner or crossing is out of range");
    double ev = b->coll_t < b->cross_t ? b->coll_t : b->cross_t;
    if (memcmp(&ev, &q->ev_t, sizeof ev) != 0)
        return bad(err, "a queue entry's time is not its particle's earliest event");
    if (q->q_next == Q_NONE ? q->ev_t < INFINITY
                            : !isfinite(q->ev_t) || q->q_next < Q_CUR(sys->q_cur_n - 1) ||
                                  q->q_next >= n)
        return bad(err, "a queue entry's link is out of range");
    return RG_OK;
}

/* Every particle in exactly one cell list, that of its own cell: the walks from the heads,
 * within n steps in all (a loop would exceed them), meet only particles of the head's cell, and
 * n of them. */
static rg_status check_cells(const rg_md_system *sys, rg_error *err)
{
    int64_t seen = 0;
    int nc = sys->nc;
    for (int z = 0; z < nc; z++)
        for (int y = 0; y < nc; y++)
            for (int x = 0; x < nc; x++) {
                int32_t code = (int32_t)(x | y << 10 | z << 20);
                size_t h = ((size_t)z * (size_t)nc + (size_t)y) * (size_t)nc + (size_t)x;
                int32_t j = sys->head[h];
                if (j < -1 || j >= sys->n)
                    return bad(err, "a cell list head is out of range");
                for (; j >= 0; j = sys->p[j].next)
                    if (++seen > sys->n || sys->p[j].cell_of != code)
                        return bad(err, "the cell lists loop or hold a particle of another cell");
            }
    return seen == sys->n ? RG_OK : bad(err, "a particle is in no cell list");
}

/* The queue: the current events are the particles that say so, each bucket list is free of
 * loops and holds only its own bucket's events, and together they are all the events. */
static rg_status check_queue(const rg_md_system *sys, rg_error *err)
{
    int64_t listed = 0, queued = 0, cur = 0;
    for (int32_t i = 0; i < sys->n; i++) {
        int32_t nx = sys->q[i].q_next;
        queued += nx != Q_NONE;
        cur += nx < Q_NONE;
    }
    if (queued != sys->q_count || cur != sys->q_cur_n)
        return bad(err, "the queue's counts differ from its entries");
    for (int64_t k = 0; k < sys->q_cur_n; k++) {
        int32_t i = sys->q_cur[k];
        if (i < 0 || i >= sys->n || sys->q[i].q_next != Q_CUR(k))
            return bad(err, "a current event is not the particle that says so");
    }
    for (int64_t k = 0; k <= sys->q_mask; k++) {
        int32_t i = sys->q_bucket[k];
        if (i < -1 || i >= sys->n)
            return bad(err, "a bucket head is out of range");
        for (; i >= 0; i = sys->q[i].q_next) {
            double t = sys->q[i].ev_t * sys->q_inv_w;
            int64_t bk = t < Q_FAR ? (int64_t)t : (int64_t)Q_FAR;
            if (++listed > sys->q_count || sys->q[i].q_next < -1 || !(t > -Q_FAR) ||
                (bk & sys->q_mask) != k)
                return bad(err, "the bucket lists loop or hold an event of another bucket");
        }
    }
    return listed + sys->q_cur_n == sys->q_count ? RG_OK
                                                 : bad(err, "an event is in no bucket list");
}

static rg_status decode(rg_md_system *sys, st_reader *r, rg_error *err)
{
    double phi = st_get_f64(r);
    uint32_t nc = st_get_u32(r);
    uint64_t mask = st_get_u64(r);
    if (r->bad)
        return bad(err, "truncated in its geometry");
    if (memcmp(&phi, &sys->phi, sizeof phi) != 0 || nc != (uint32_t)sys->nc ||
        mask != (uint64_t)sys->q_mask)
        return rg_fail(err, RG_EINVAL, "state",
                       "the MD state is of another box (packing fraction %.17g, %u cells a side) "
                       "than the system (%.17g, %d)",
                       phi, (unsigned)nc, sys->phi, sys->nc);
    rg_status s = st_get_coeffs(r, &sys->coeffs, err);
    if (s == RG_OK)
        s = st_get_coeffs(r, &sys->elastic, err);
    if (s != RG_OK)
        return s;
    if (sys->elastic.alpha != 1.0 || sys->elastic.beta != -1.0 ||
        sys->elastic.kappa != sys->coeffs.kappa)
        return bad(err, "the TC model's rule is not the elastic one");
    s = decode_scalars(sys, r, err);
    for (int32_t i = 0; s == RG_OK && i < sys->n; i++)
        s = decode_particle(sys, r, i, err);
    if (s != RG_OK)
        return s;
    for (int64_t k = 0; k < sys->q_cur_n; k++)
        sys->q_cur[k] = st_get_i32(r);
    for (size_t c = 0; c < cells(sys); c++)
        sys->head[c] = st_get_i32(r);
    for (int64_t k = 0; k <= sys->q_mask; k++)
        sys->q_bucket[k] = st_get_i32(r);
    if (r->bad)
        return bad(err, "truncated in the lists");
    if (r->left != 0)
        return bad(err, "bytes after the lists");
    s = check_cells(sys, err);
    return s == RG_OK ? check_queue(sys, err) : s;
}

rg_status rg_md_state_restore(rg_md_system *sys, const void *buf, size_t size, rg_error *err)
{
    if (sys->mem == NULL)
        return rg_fail(err, RG_EINVAL, "state", "restore into an MD system that is not allocated");
    rg_md_system before = *sys;
    st_reader r = {buf, buf ? size : 0, 0};
    rg_status s = st_get_head(&r, "RGMD", "MD", sys->n, err);
    if (s == RG_OK)
        s = decode(sys, &r, err);
    if (s != RG_OK) {
        *sys = before;
        sys->broken = 1;
    }
    return s;
}
