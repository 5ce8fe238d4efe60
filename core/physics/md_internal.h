/* md_internal.h — what md.c (the hot path) and md_system.c (memory, initial state,
 * maintenance, measurements) share and nobody else sees: the cell and flight helpers, inlined
 * in both, and the two functions of one that the other calls. See md.h for the method. */
#ifndef RG_MD_INTERNAL_H
#define RG_MD_INTERNAL_H

#include <math.h>
#include <stddef.h>

#include "md.h"

/* The hot paths, inlined where the compiler would have called them. */
#define MD_INLINE static inline __attribute__((always_inline))
#define MD_STRIDE (sizeof(rg_md_particle) / sizeof(double)) /* v and w, in doubles */

/* A cell is named by its coordinates packed 10 bits each (nc ≤ 1024): a crossing or a search
 * needs them, and unpacking is two shifts where the linear index needed two divisions. */
static inline int32_t cell_code(int cx, int cy, int cz)
{
    return (int32_t)(cx | cy << 10 | cz << 20);
}

static inline void cell_coords(int32_t code, int *cc)
{
    cc[0] = code & 1023, cc[1] = code >> 10 & 1023, cc[2] = code >> 20;
}

/* The index of a cell's list head. */
static inline size_t cell_head(const rg_md_system *sys, int32_t code)
{
    size_t nc = (size_t)sys->nc;
    return ((size_t)(code >> 20) * nc + (size_t)(code >> 10 & 1023)) * nc + (size_t)(code & 1023);
}

/* The cell of a position in [0, L) (clamped: rounding may put a coordinate at L). */
static inline int32_t cell_of_pos(const rg_md_system *sys, const double *x)
{
    int c[3];
    for (int d = 0; d < 3; d++) {
        int k = (int)(x[d] * sys->inv_cell);
        c[d] = k < 0 ? 0 : k >= sys->nc ? sys->nc - 1 : k;
    }
    return cell_code(c[0], c[1], c[2]);
}

/* Puts i in cell cc (coordinates) at the head of its list. */
MD_INLINE void cell_insert(rg_md_system *sys, int32_t i, const int *cc)
{
    int32_t code = cell_code(cc[0], cc[1], cc[2]), *head = &sys->head[cell_head(sys, code)];
    sys->p[i].cell_of = code;
    sys->p[i].next = *head;
    *head = i;
}

/* Along axis d (its stride mul in the heads): the rows at c − 1, c, c + 1, periodic. */
static inline void axis_rows(const rg_md_system *sys, int c, size_t mul, size_t *out)
{
    int lo = c == 0 ? sys->nc - 1 : c - 1, hi = c == sys->nc - 1 ? 0 : c + 1;
    out[0] = (size_t)lo * mul, out[1] = (size_t)c * mul, out[2] = (size_t)hi * mul;
}

/* The minimum-image separation b − a. */
static inline void min_image(const rg_md_system *sys, const double *a, const double *b, double *dr)
{
    for (int d = 0; d < 3; d++) {
        double x = b[d] - a[d];
        if (x > sys->half_L)
            x -= sys->L;
        else if (x < -sys->half_L)
            x += sys->L;
        dr[d] = x;
    }
}

/* Particle i's position at time t (not stored). */
static inline void position_at(const rg_md_system *sys, int32_t i, double t, double *x)
{
    const rg_md_particle *a = &sys->p[i];
    double dt = t - a->t;
    for (int d = 0; d < 3; d++)
        x[d] = a->r[d] + a->v[d] * dt;
}

/* Moves particle i's stored position to time t. */
static inline void advance(rg_md_system *sys, int32_t i, double t)
{
    rg_md_particle *a = &sys->p[i];
    double dt = t - a->t;
    for (int d = 0; d < 3; d++)
        a->r[d] += a->v[d] * dt;
    a->t = t;
}

/* Σ|v|² and with it dτ_B/dt = 2n√(πT_t) (once a collision, not once an event). */
static inline void set_sum_v2(rg_md_system *sys, double s2)
{
    sys->sum_v2 = s2;
    double T = s2 / (3.0 * (double)sys->n);
    sys->tau_rate = 2.0 * sys->density * sqrt(M_PI * T);
}

/* Every particle to now, and every event again (after a rescaling, or at the start). */
void md_schedule_all(rg_md_system *sys);
/* The queue anew from every particle's ev_t (the bucket width follows the cooling). */
void md_queue_rebuild(rg_md_system *sys);

#endif
