/* md.c — event-driven molecular dynamics of rough hard spheres (see md.h): the hot path, i.e.
 * the cell lists' searches, the event queue, event prediction and the collision loop. The
 * system's memory, initial state, maintenance and measurements are in md_system.c. */
#include "md_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- cells */

/* (Singly linked: a dilute cell holds a particle or two, so finding i's predecessor costs less
 * than keeping back links in other particles' records.) */
MD_INLINE void cell_remove(rg_md_system *sys, int32_t i)
{
    int32_t *link = &sys->head[cell_head(sys, sys->p[i].cell_of)];
    while (*link != i)
        link = &sys->p[*link].next;
    *link = sys->p[i].next;
}

/* The first particles of the cells at x offsets −1, 0, +1 (xs) of row r = z·nc + y that are not
 * empty, appended to first[m…]; the new count. (Without branches: which cells are empty is
 * random, and a mispredicted branch costs more than reading the head.) */
static inline int row_firsts(const rg_md_system *sys, size_t r, const size_t *xs, int32_t *first,
                             int m)
{
    const int32_t *head = sys->head + r * (size_t)sys->nc;
    for (int a = 0; a < 3; a++) {
        int32_t j = head[xs[a]];
        first[m] = j;
        m += j >= 0;
    }
    return m;
}

/* Whether cell cc is one cell away from every wall of the box (its neighbours need no wrapping). */
static inline int cell_interior(const rg_md_system *sys, const int *cc)
{
    unsigned in = (unsigned)sys->nc - 2; /* (cc − 1 < nc − 2 unsigned: 0 < cc < nc − 1) */
    return (unsigned)(cc[0] - 1) < in && (unsigned)(cc[1] - 1) < in && (unsigned)(cc[2] - 1) < in;
}

/* The first particles of the occupied cells among those at offsets off[0..k-1] from the head of
 * interior cell cc. */
MD_INLINE int offset_firsts(const rg_md_system *sys, const int *cc, const int32_t *off, int k,
                                int32_t *first)
{
    const int32_t *head = sys->head + cell_head(sys, cell_code(cc[0], cc[1], cc[2]));
    int m = 0;
#pragma GCC unroll 27
    for (int a = 0; a < k; a++) {
        int32_t j = head[off[a]];
        first[m] = j;
        m += j >= 0;
    }
    return m;
}

/* The first particles of the occupied cells among the 27 around cc (z outer, x inner), into
 * first[]; their count. */
static inline int neighbour_firsts(const rg_md_system *sys, const int *cc, int32_t *first)
{
    if (cell_interior(sys, cc))
        return offset_firsts(sys, cc, sys->near_off, 27, first);
    size_t nc = (size_t)sys->nc, xs[3], ys[3], zs[3];
    axis_rows(sys, cc[0], 1, xs);
    axis_rows(sys, cc[1], 1, ys);
    axis_rows(sys, cc[2], nc, zs);
    int m = 0;
    for (int c = 0; c < 3; c++)
        for (int b = 0; b < 3; b++)
            m = row_firsts(sys, zs[c] + ys[b], xs, first, m);
    return m;
}

/* The same for the 9 cells of the face ahead of cc after a crossing through wall dir: offset
 * +1 (or −1) along its axis, every offset along the two others. */
static inline int face_firsts(const rg_md_system *sys, const int *cc, int dir, int32_t *first)
{
    if (cell_interior(sys, cc))
        return offset_firsts(sys, cc, sys->face_off[dir], 9, first);
    int m = 0, axis = dir >> 1, up = dir & 1, nc = sys->nc;
    int f = up ? (cc[axis] == nc - 1 ? 0 : cc[axis] + 1) : (cc[axis] == 0 ? nc - 1 : cc[axis] - 1);
    size_t xs[3], ys[3], zs[3];
    axis_rows(sys, cc[1], 1, ys);
    axis_rows(sys, cc[2], (size_t)nc, zs);
    if (axis == 0) { /* single cells at x = f, y outer */
        for (int b = 0; b < 3; b++)
            for (int c = 0; c < 3; c++) {
                int32_t j = sys->head[(zs[c] + ys[b]) * (size_t)nc + (size_t)f];
                first[m] = j;
                m += j >= 0;
            }
        return m;
    }
    axis_rows(sys, cc[0], 1, xs);
    if (axis == 1)
        for (int c = 0; c < 3; c++)
            m = row_firsts(sys, zs[c] + (size_t)f, xs, first, m);
    else
        for (int b = 0; b < 3; b++)
            m = row_firsts(sys, (size_t)f * (size_t)nc + ys[b], xs, first, m);
    return m;
}

/* ---------------------------------------------------------------- the event queue */

/* A calendar queue over the particles' earliest events (one entry a particle; G. Paul, J.
 * Comput. Phys. 221, 615, 2007, in the form of R. Brown's calendar): time is cut into buckets of
 * width w, bucket k = ⌊t/w⌋ kept in list k mod nb (unsorted, singly linked); the events of the
 * current bucket kc are kept sorted, the earliest last. Every listed event has k > kc ≥ k of
 * every current event, so the last current event is the earliest: the order is the (time,
 * particle) order of a heap over all particles, at O(1) per event instead of O(log n). w is set
 * at every rebuild so that a bucket holds about two events: then taking the earliest needs no
 * branch and putting one in its place moves one or two (a binary heap there cost more: a call,
 * and branches that went either way). */

#define Q_NONE (-2)                    /* q_next of a particle with no event (ev_t = ∞) */
#define Q_CUR(k) (-3 - (int32_t)(k))   /* q_next of the current event at position k */
#define Q_FAR 0x1p60    /* bucket of events too far to count (rebuilt before they matter) */

static int earlier(const rg_md_system *sys, int32_t a, int32_t b)
{
    return sys->q[a].ev_t < sys->q[b].ev_t || (sys->q[a].ev_t == sys->q[b].ev_t && a < b);
}

static int64_t bucket_k(const rg_md_system *sys, double t)
{
    double k = t * sys->q_inv_w;
    return k < Q_FAR ? (int64_t)k : (int64_t)Q_FAR;
}

static void cur_put(rg_md_system *sys, int64_t k, int32_t i)
{
    sys->q_cur[k] = i;
    sys->q[i].q_next = Q_CUR(k);
}

/* Puts i among the current events in its place (after those later than it). */
static void cur_insert(rg_md_system *sys, int32_t i)
{
    int64_t k = sys->q_cur_n++;
    while (k > 0 && earlier(sys, sys->q_cur[k - 1], i)) {
        cur_put(sys, k, sys->q_cur[k - 1]);
        k--;
    }
    cur_put(sys, k, i);
}

/* Takes i out of the queue (before its ev_t changes). The bucket lists are singly linked: a
 * bucket holds about two events, and most removals are of the earliest current event. */
MD_INLINE void queue_remove(rg_md_system *sys, int32_t i)
{
    int32_t nx = sys->q[i].q_next;
    if (nx == Q_NONE)
        return;
    if (nx < Q_NONE) { /* a current event: those after it move down (none for the earliest) */
        int64_t n = --sys->q_cur_n;
        for (int64_t k = Q_CUR(0) - nx; k < n; k++)
            cur_put(sys, k, sys->q_cur[k + 1]);
    } else {
        int32_t *link = &sys->q_bucket[bucket_k(sys, sys->q[i].ev_t) & sys->q_mask];
        while (*link != i)
            link = &sys->q[*link].q_next;
        *link = nx;
    }
    sys->q[i].q_next = Q_NONE;
    sys->q_count--;
}

/* Puts i in the queue by its ev_t. */
MD_INLINE void queue_insert(rg_md_system *sys, int32_t i)
{
    double t = sys->q[i].ev_t;
    if (!(t < INFINITY)) {
        sys->q[i].q_next = Q_NONE;
        return;
    }
    sys->q_count++;
    int64_t k = bucket_k(sys, t);
    if (k <= sys->q_kc) {
        cur_insert(sys, i);
        return;
    }
    int32_t *head = &sys->q_bucket[k & sys->q_mask];
    sys->q[i].q_next = *head;
    *head = i;
}

/* Moves the events of bucket kc from its list into the (empty) current events. */
static void queue_load(rg_md_system *sys)
{
    int32_t *link = &sys->q_bucket[sys->q_kc & sys->q_mask];
    for (int32_t i = *link; i >= 0; i = *link) {
        if (bucket_k(sys, sys->q[i].ev_t) != sys->q_kc) {
            link = &sys->q[i].q_next; /* a later year's */
            continue;
        }
        *link = sys->q[i].q_next;
        cur_insert(sys, i);
        int32_t k = sys->q[i].partner; /* (its count is read at the event) */
        if (k >= 0)
            __builtin_prefetch(&sys->b[k]);
    }
    /* The next bucket's particles are what the events after these read first: its first two
     * (a third is rare), whose entries were asked for at the last load, and the first entry of
     * the bucket after it. Without branches (whether a bucket holds 0, 1 or 2 is random): an
     * absent particle is replaced by particle 0, whose records are asked for for nothing. */
    int32_t h1 = sys->q_bucket[(sys->q_kc + 1) & sys->q_mask];
    h1 = h1 < 0 ? 0 : h1;
    int32_t h2 = sys->q[h1].q_next;
    h2 = h2 < 0 ? 0 : h2;
    __builtin_prefetch(&sys->p[h1]);
    __builtin_prefetch(&sys->b[h1]);
    __builtin_prefetch(&sys->p[h2]);
    __builtin_prefetch(&sys->b[h2]);
    int32_t h3 = sys->q_bucket[(sys->q_kc + 2) & sys->q_mask];
    __builtin_prefetch(&sys->q[h3 < 0 ? 0 : h3]);
    __builtin_prefetch(&sys->q[h2]);
}

/* The particle with the earliest event, or -1 when no particle has one. */
static int32_t queue_top(rg_md_system *sys)
{
    int64_t empty = 0;
    while (sys->q_cur_n == 0) {
        if (sys->q_count == 0)
            return -1;
        if (++empty > sys->q_mask) {
            /* A whole year of empty buckets: jump to the earliest listed bucket. */
            int64_t kmin = INT64_MAX;
            for (int32_t i = 0; i < sys->n; i++)
                if (sys->q[i].q_next != Q_NONE) {
                    int64_t k = bucket_k(sys, sys->q[i].ev_t);
                    kmin = k < kmin ? k : kmin;
                }
            sys->q_kc = kmin;
            empty = 0;
        } else {
            sys->q_kc++;
        }
        queue_load(sys);
    }
    return sys->q_cur[sys->q_cur_n - 1];
}

/* The queue anew from every particle's ev_t, with the bucket width from the events' mean
 * distance ahead D: the n events come at a rate ≈ n/D, so w = 2D/nb (nb ≥ n buckets) gives
 * about 2n/nb events a bucket and a year of 2D (1D to 8D measured: within 3% of instructions). */
void md_queue_rebuild(rg_md_system *sys)
{
    double sum = 0.0;
    int64_t m = 0;
    for (int32_t i = 0; i < sys->n; i++)
        if (sys->q[i].ev_t < INFINITY)
            sum += sys->q[i].ev_t - sys->now, m++;
    double D = m > 0 ? sum / (double)m : 0.0;
    double w = 2.0 * D / (double)(sys->q_mask + 1);
    sys->q_inv_w = w > 0.0 && isfinite(w) ? 1.0 / w : 1.0;
    for (int64_t b = 0; b <= sys->q_mask; b++)
        sys->q_bucket[b] = -1;
    sys->q_cur_n = 0;
    sys->q_count = 0;
    sys->q_kc = bucket_k(sys, sys->now);
    for (int32_t i = 0; i < sys->n; i++)
        queue_insert(sys, i);
}

/* ---------------------------------------------------------------- events */

/* The separation b − xi now and the relative velocity b − vi of particle b and a sphere at xi
 * with velocity vi; with `wrap`, the minimum image (without branches: x − L or x + L by a
 * multiple of L that is 0 or 1, the same bits as the tests). Inline: this is the inner loop. */
MD_INLINE void
pair_state(const rg_md_system *sys, const double *xi, const double *vi, const rg_md_particle *b,
           int wrap, double *x, double *u)
{
    double dt = sys->now - b->t;
    /* (written out per component: the compiler at -O2 leaves a loop of three as a loop) */
    x[0] = b->r[0] + b->v[0] * dt - xi[0];
    x[1] = b->r[1] + b->v[1] * dt - xi[1];
    x[2] = b->r[2] + b->v[2] * dt - xi[2];
    if (wrap) {
        double L = sys->L, h = sys->half_L;
        x[0] += (double)(x[0] < -h) * L - (double)(x[0] > h) * L;
        x[1] += (double)(x[1] < -h) * L - (double)(x[1] > h) * L;
        x[2] += (double)(x[2] < -h) * L - (double)(x[2] > h) * L;
    }
    u[0] = b->v[0] - vi[0], u[1] = b->v[1] - vi[1], u[2] = b->v[2] - vi[2];
}

/* The time from now until the pair (x, u) of pair_state touches while approaching (x·u < 0, the
 * caller's test), or INFINITY. An overlapping pair that approaches collides at once (rounding
 * after a collision must not let two spheres pass through each other). */
MD_INLINE double contact_time(const double *x, const double *u)
{
    double bb = x[0] * u[0] + x[1] * u[1] + x[2] * u[2];
    double r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
    if (r2 <= 1.0)
        return 0.0;
    double v2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    double disc = bb * bb - v2 * (r2 - 1.0);
    if (disc < 0.0)
        return INFINITY;
    /* (r2 − 1)/(−b + √disc): the smaller root without cancellation */
    return (r2 - 1.0) / (sqrt(disc) - bb);
}

#define MD_NEAR 32 /* approaching particles kept before they are solved (a crowd: in turns) */
/* The second pass over the k approaching particles near[] and their pair states xu[][6]. */
MD_INLINE void
contacts(int32_t i, const int32_t *near, double (*xu)[6], int k, double *bt, int32_t *bp)
{
    for (int q = 0; q < k; q++) {
        if (near[q] == i)
            continue;
        double dt = contact_time(xu[q], xu[q] + 3);
        if (dt < *bt)
            *bt = dt, *bp = near[q];
    }
}

/* The earliest collision of i (at xi now) with the particles of the m cell lists that start at
 * first[0..m-1], into best, partner. In two passes: the first keeps, without a branch, the
 * particles that approach i and are on a course to touch it (about half approach, at random: a
 * branch would be mispredicted every other time; and keeping only those that can touch leaves
 * the second pass mostly empty, its loop predicted), the second solves for their contact. (i
 * itself, in its own cell, neither approaches nor recedes: x = u = 0.) */
MD_INLINE void
scan_lists_with(const rg_md_system *sys, int32_t i, const double *xi, const int32_t *first, int m,
                double *best, int32_t *partner, int wrap)
{
    const double *vi = sys->p[i].v;
    double bt = *best;
    int32_t bp = *partner, near[MD_NEAR];
    double xu[MD_NEAR][6];
    int k = 0;
    for (int c = 0; c < m; c++)
        for (int32_t j = first[c]; j >= 0; j = sys->p[j].next) {
            double *x = xu[k], *u = xu[k] + 3;
            pair_state(sys, xi, vi, &sys->p[j], wrap, x, u);
            near[k] = j;
            /* Kept: approaching, and overlapping or on a course to touch (as contact_time). */
            double bb = x[0] * u[0] + x[1] * u[1] + x[2] * u[2];
            double r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
            double v2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
            k += (bb < 0.0) & ((r2 <= 1.0) | (bb * bb - v2 * (r2 - 1.0) >= 0.0));
            if (k == MD_NEAR) { /* (a crowd: solve those so far) */
                contacts(i, near, xu, k, &bt, &bp);
                k = 0;
            }
        }
    contacts(i, near, xu, k, &bt, &bp);
    *best = bt, *partner = bp;
}

/* The same, from a cell cc whose neighbours may lie across the box's walls (minimum images), or
 * not: with nc ≥ 5 and cc one cell away from every wall, every pair is nearer than L/2 along
 * each axis and the minimum image is the pair itself (the same bits, without the tests). */
MD_INLINE void scan_lists(const rg_md_system *sys, int32_t i, const double *xi, const int *cc,
                          const int32_t *first, int m, double *best, int32_t *partner)
{
    if (sys->nc >= 5 && cell_interior(sys, cc))
        scan_lists_with(sys, i, xi, first, m, best, partner, 0);
    else
        scan_lists_with(sys, i, xi, first, m, best, partner, 1);
}

/* Particle i's event from its earliest collision and crossing; updates its queue entry. */
MD_INLINE void set_event(rg_md_system *sys, int32_t i)
{
    queue_remove(sys, i);
    const rg_md_body *b = &sys->b[i];
    sys->q[i].ev_t = b->coll_t < b->cross_t ? b->coll_t : b->cross_t;
    sys->q[i].partner = b->coll_partner;
    queue_insert(sys, i);
}

/* When i (at xi now, in cell cc) leaves its cell: the first wall it reaches. */
MD_INLINE void schedule_crossing(rg_md_system *sys, int32_t i, const double *xi, const int *cc)
{
    /* Without branches (which wall comes first is random): the times to the three walls ahead
     * (∞ along an axis without motion; a negative time, rounding having put it just across, is
     * 0: cross now) are ≥ 0, and such doubles are ordered as their bits are as integers. */
    const double *v = sys->p[i].v;
    uint64_t t[3];
    for (int d = 0; d < 3; d++) {
        double vd = v[d], dt = ((cc[d] + (vd > 0.0)) * sys->cell - xi[d]) / (vd != 0.0 ? vd : 1.0);
        dt = vd != 0.0 ? dt : INFINITY;
        uint64_t bits;
        memcpy(&bits, &dt, sizeof bits);
        t[d] = bits & ~(uint64_t)((int64_t)bits >> 63); /* (a negative time's bits become 0) */
    }
    int a01 = t[1] < t[0];
    uint64_t m01 = a01 ? t[1] : t[0];
    int a2 = t[2] < m01, axis = a01 + a2 * (2 - a01); /* (arithmetic: gcc made a branch of ?:) */
    uint64_t keep2 = -(uint64_t)a2, bits = (t[2] & keep2) | (m01 & ~keep2);
    double best;
    memcpy(&best, &bits, sizeof best);
    sys->b[i].cross_t = sys->now + best;
    sys->b[i].cross_dir = (int8_t)(2 * axis + (v[axis] > 0.0));
}

/* Particle i's events from now, searching all 27 cells around it (after a collision of i, or
 * when the partner of its earliest collision collided first). */
static void schedule(rg_md_system *sys, int32_t i)
{
    double xi[3];
    position_at(sys, i, sys->now, xi);
    int cc[3];
    cell_coords(sys->p[i].cell_of, cc);
    int32_t first[27];
    int m = neighbour_firsts(sys, cc, first);
    schedule_crossing(sys, i, xi, cc);
    double best = INFINITY;
    int32_t partner = -1;
    scan_lists(sys, i, xi, cc, first, m, &best, &partner);
    rg_md_body *b = &sys->b[i];
    b->coll_t = sys->now + best;
    b->coll_partner = partner;
    b->coll_pcount = partner >= 0 ? sys->b[partner].count : 0;
    set_event(sys, i);
}

/* After i entered a new cell through wall dir: its earliest collision so far still holds when
 * its partner has not collided since (i's own velocity is unchanged and no other old neighbour
 * changed without searching for i itself), so only the 9 cells that came into range are
 * searched; otherwise all 27. */
static void schedule_after_crossing(rg_md_system *sys, int32_t i, int dir, const int *cc)
{
    rg_md_body *b = &sys->b[i];
    int32_t k = b->coll_partner;
    if (k >= 0 && b->coll_pcount != sys->b[k].count) {
        schedule(sys, i);
        return;
    }
    int32_t first[9];
    int m = face_firsts(sys, cc, dir, first);
    double xi[3];
    position_at(sys, i, sys->now, xi);
    schedule_crossing(sys, i, xi, cc);
    double best = b->coll_t - sys->now;
    int32_t partner = k;
    scan_lists(sys, i, xi, cc, first, m, &best, &partner);
    if (partner != k) {
        b->coll_t = sys->now + best;
        b->coll_partner = partner;
        b->coll_pcount = sys->b[partner].count;
    }
    set_event(sys, i);
}

/* Every particle to now, and every event again (after a rescaling, or at the start). */
void md_schedule_all(rg_md_system *sys)
{
    for (int32_t i = 0; i < sys->n; i++) {
        advance(sys, i, sys->now);
        sys->q[i].ev_t = sys->b[i].coll_t = sys->b[i].cross_t = INFINITY;
        sys->b[i].coll_partner = -1;
        sys->q[i].q_next = Q_NONE;
        sys->q[i].partner = -1;
    }
    sys->q_count = sys->q_cur_n = 0;
    sys->q_inv_w = 0.0; /* (every event in the one bucket 0 until the rebuild) */
    sys->q_kc = -1, sys->q_bucket[0] = -1;
    for (int32_t i = 0; i < sys->n; i++)
        schedule(sys, i);
    md_queue_rebuild(sys);
}

/* Moves the global time to t, adding to τ_B over the stretch (T_t is constant between
 * collisions). */
static void advance_clock(rg_md_system *sys, double t)
{
    double dt = t - sys->now;
    if (dt > 0.0)
        sys->tau_b += sys->tau_rate * dt;
    sys->now = t;
}

static void collide_pair(rg_md_system *sys, int32_t i, int32_t j)
{
    advance(sys, i, sys->now);
    advance(sys, j, sys->now);
    double dr[3];
    min_image(sys, sys->p[i].r, sys->p[j].r, dr);
    double d = sqrt(dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]);
    double s[3] = {dr[0] / d, dr[1] / d, dr[2] / d};
    double *vi = sys->p[i].v, *vj = sys->p[j].v;
    double before = vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2] + vj[0] * vj[0] +
                    vj[1] * vj[1] + vj[2] * vj[2];
    /* The TC model: a collision within t_c of either particle's previous one is elastic. */
    int tc = sys->now - sys->b[i].t_last < sys->tc || sys->now - sys->b[j].t_last < sys->tc;
    rg_collide(tc ? &sys->elastic : &sys->coeffs, s, vi, sys->b[i].w, vj, sys->b[j].w);
    double after = vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2] + vj[0] * vj[0] +
                   vj[1] * vj[1] + vj[2] * vj[2];
    set_sum_v2(sys, sys->sum_v2 + (after - before));
    if (!isfinite(after))
        sys->broken = 1;
    sys->b[i].t_last = sys->b[j].t_last = sys->now;
    sys->b[i].count++, sys->b[j].count++;
    sys->collisions++, sys->coll_since++;
    sys->tc_collisions += (uint64_t)tc, sys->tc_since += (uint64_t)tc;
}

/* Particle i leaves its cell through wall `dir` (2·axis + (v > 0)), wrapping at the box. */
/* Particle i leaves its cell through wall `dir` (2·axis + (v > 0)), wrapping at the box; cc
 * becomes the new cell's coordinates. */
static void cross(rg_md_system *sys, int32_t i, int dir, int *cc)
{
    advance(sys, i, sys->now);
    cell_coords(sys->p[i].cell_of, cc);
    cell_remove(sys, i);
    int d = dir / 2, up = dir % 2;
    cc[d] += up ? 1 : -1;
    if (cc[d] == sys->nc) {
        cc[d] = 0;
        sys->p[i].r[d] -= sys->L;
    } else if (cc[d] < 0) {
        cc[d] = sys->nc - 1;
        sys->p[i].r[d] += sys->L;
    }
    cell_insert(sys, i, cc);
}

/* The particle whose event probably comes after the earliest's (the earliest's own event may
 * change that), or -1: the second current one, or the first listed in the next bucket. */
static inline int32_t queue_peek_next(const rg_md_system *sys)
{
    if (sys->q_cur_n >= 2)
        return sys->q_cur[sys->q_cur_n - 2];
    return sys->q_bucket[(sys->q_kc + 1) & sys->q_mask];
}

/* Starts the loads of what the next event will read, so that they arrive while this one is
 * processed: events follow each other in time, not in space, and each would otherwise wait
 * for memory. */
static inline void prefetch_event(const rg_md_system *sys, int32_t n)
{
    if (n < 0)
        return;
    __builtin_prefetch(&sys->p[n]);
    __builtin_prefetch(&sys->b[n]);
    /* What its searches will read: the heads are read now and the records asked for. A
     * collision (1 event in 14 in a dilute gas): its two full searches read the 27 cells around
     * it (most of the partner's 27 are among them). A crossing: the 9 of the face ahead of the
     * cell it enters (with the heads' offsets from a table: through the general face_firsts this
     * cost more than it saved). */
    const rg_md_body *b = &sys->b[n];
    if (b->coll_t < b->cross_t) {
        int cc[3];
        int32_t first[27];
        cell_coords(sys->p[n].cell_of, cc);
        int m = neighbour_firsts(sys, cc, first);
        for (int c = 0; c < m; c++)
            __builtin_prefetch(&sys->p[first[c]]);
    } else {
        int cc[3], dir = b->cross_dir, axis = dir >> 1;
        cell_coords(sys->p[n].cell_of, cc);
        cc[axis] += dir & 1 ? 1 : -1;
        if (cell_interior(sys, cc)) {
            int32_t first[9];
            int m = offset_firsts(sys, cc, sys->face_off[dir], 9, first);
            for (int c = 0; c < m; c++)
                __builtin_prefetch(&sys->p[first[c]]);
        }
    }
}

void rg_md_collide(rg_md_system *sys, uint64_t count)
{
    uint64_t target = sys->collisions + count;
    unsigned k = 0;
    while (sys->collisions < target && !sys->broken) {
        if ((++k & 4095) == 0 && sys->cancel && __atomic_load_n(sys->cancel, __ATOMIC_RELAXED))
            break;
        int32_t i = queue_top(sys);
        if (i < 0) { /* nothing will ever happen: every particle at rest */
            sys->broken = 1;
            break;
        }
        prefetch_event(sys, queue_peek_next(sys));
        double t = sys->q[i].ev_t;
        advance_clock(sys, t);
        sys->events++;
        const rg_md_body *bi = &sys->b[i];
        int32_t j = bi->coll_partner;
        if (bi->cross_t <= bi->coll_t) {
            int dir = bi->cross_dir;
            int cc[3];
            cross(sys, i, dir, cc);
            schedule_after_crossing(sys, i, dir, cc);
        } else if (bi->coll_pcount != sys->b[j].count) {
            schedule(sys, i); /* the partner collided meanwhile: recompute */
        } else {
            collide_pair(sys, i, j);
            schedule(sys, i);
            schedule(sys, j);
        }
    }
}
