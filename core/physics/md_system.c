/* md_system.c — an MD system's memory, random initial state, maintenance (the power-of-two
 * rescaling, t_c, the queue's rebuild, the collapse test) and measurements (see md.h; the hot
 * path is md.c). */
#include "md_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gs.h"

/* ---------------------------------------------------------------- memory */

/* The layout the cache-line arguments of md.h rely on, and the moments' common stride. */
_Static_assert(sizeof(rg_md_particle) == 64 && sizeof(rg_md_body) == 64 &&
                   sizeof(rg_md_qentry) == 16,
               "md records: 64, 64 and 16 bytes");

rg_status rg_md_system_alloc(rg_md_system *sys, int64_t n, double phi, rg_error *err)
{
    memset(sys, 0, sizeof *sys);
    if (n < 2 || n > INT32_MAX / 2)
        return rg_fail(err, RG_EINVAL, "particles", "particles must be in [2, 2^30], got %lld",
                       (long long)n);
    if (!(phi > 0.0 && phi <= RG_MD_PHI_MAX))
        return rg_fail(err, RG_EINVAL, "packing_fraction",
                       "packing_fraction must be in (0, %g], got %.17g", RG_MD_PHI_MAX, phi);
    sys->n = n;
    sys->phi = phi;
    sys->L = cbrt((double)n * M_PI / (6.0 * phi));
    sys->half_L = 0.5 * sys->L;
    sys->density = (double)n / (sys->L * sys->L * sys->L);
    /* Cells of side ≥ 1 holding about 0.4 particles in a dilute gas (measured with 32,000
     * particles: 0.4 per cell against 1 and 2.5 gave ×1.5 and ×2.4 the collision rate at φ =
     * 0.01, the crossings being cheap next to the pair tests), and at least 3 per side so the
     * 27 neighbours are distinct. */
    int nc = (int)floor(sys->L / fmax(1.0, cbrt(0.4 / sys->density)));
    if (nc < 3)
        return rg_fail(err, RG_EINVAL, "particles",
                       "the box (side %.3g) holds fewer than 3 cells per side: use more particles "
                       "or a higher packing_fraction",
                       sys->L);
    if (nc > 1024)
        nc = 1024;
    sys->nc = nc;
    /* The offsets of the 27 neighbours' heads from a cell's, and of the 9 of each face, in the
     * orders of neighbour_firsts and face_firsts (an interior cell's: no wrapping). */
    int32_t ncz = nc * nc, k = 0;
    for (int dz = -1; dz <= 1; dz++)
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++)
                sys->near_off[k++] = dz * ncz + dy * nc + dx;
    for (int dir = 0; dir < 6; dir++) {
        int f = dir & 1 ? 1 : -1, m = 0;
        for (int u = -1; u <= 1; u++)
            for (int w = -1; w <= 1; w++)
                sys->face_off[dir][m++] = dir >> 1 == 0   ? w * ncz + u * nc + f /* y outer, z inner */
                                          : dir >> 1 == 1 ? u * ncz + f * nc + w /* z outer, x inner */
                                                          : f * ncz + u * nc + w; /* y outer, x inner */
    }
    sys->cell = sys->L / nc;
    sys->inv_cell = 1.0 / sys->cell;
    size_t N = (size_t)n, C = (size_t)nc * (size_t)nc * (size_t)nc, B = 16;
    while (B < N)
        B *= 2;
    sys->q_mask = (int64_t)B - 1;
    size_t bytes = N * (sizeof(rg_md_particle) + sizeof(rg_md_body) + sizeof(rg_md_qentry) +
                        sizeof(int32_t)) +
                   (C + B) * sizeof(int32_t);
    sys->mem = aligned_alloc(64, (bytes + 63) / 64 * 64);
    if (sys->mem == NULL)
        return rg_fail(err, RG_ENOMEM, "particles", "out of memory for %lld particles",
                       (long long)n);
    /* The records first, each array at a multiple of 64 bytes: a record never straddles a cache
     * line. */
    sys->p = sys->mem;
    sys->b = (rg_md_body *)(void *)(sys->p + N);
    sys->q = (rg_md_qentry *)(void *)(sys->b + N);
    int32_t *s = (int32_t *)(void *)(sys->q + N);
    sys->q_cur = s, sys->head = s + N, sys->q_bucket = sys->head + C;
    return RG_OK;
}

void rg_md_system_free(rg_md_system *sys)
{
    free(sys->mem);
    memset(sys, 0, sizeof *sys);
}

/* The list heads of the 27 cells around cell cc, z outer, x inner (the slow paths: placement,
 * checks). */
static void neighbour_cells(const rg_md_system *sys, const int *cc, size_t *h)
{
    size_t nc = (size_t)sys->nc, x[3], y[3], z[3];
    axis_rows(sys, cc[0], 1, x);
    axis_rows(sys, cc[1], nc, y);
    axis_rows(sys, cc[2], nc * nc, z);
    for (int c = 0; c < 3; c++)
        for (int b = 0; b < 3; b++) {
            size_t zy = z[c] + y[b];
            h[0] = zy + x[0], h[1] = zy + x[1], h[2] = zy + x[2];
            h += 3;
        }
}

/* The current mean free time (units of v): 1/(2√2 n √(πT_t)·…) ≈ 1/(4n√(πT_t)) per particle. */
static double mean_free_time(const rg_md_system *sys)
{
    double T = sys->sum_v2 / (3.0 * (double)sys->n);
    return T > 0.0 ? 1.0 / (4.0 * sys->density * sqrt(M_PI * T)) : INFINITY;
}

/* Whether a sphere at x overlaps one already placed (the cells are filled as placed). */
static int overlaps(const rg_md_system *sys, const double *x)
{
    int cc[3];
    cell_coords(cell_of_pos(sys, x), cc);
    size_t h[27];
    neighbour_cells(sys, cc, h);
    for (int k = 0; k < 27; k++)
        for (int32_t j = sys->head[h[k]]; j >= 0; j = sys->p[j].next) {
            double dr[3];
            min_image(sys, x, sys->p[j].r, dr);
            if (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2] < 1.0)
                return 1;
        }
    return 0;
}

rg_status rg_md_system_init(rg_md_system *sys, double alpha, double beta, double kappa,
                            double theta0, const rg_rng *rng, rg_error *err)
{
    rg_status s = rg_collision_init(&sys->coeffs, alpha, beta, kappa, err);
    if (s != RG_OK)
        return s;
    rg_collision_init(&sys->elastic, 1.0, -1.0, kappa, NULL);
    if (!(theta0 > 0.0 && isfinite(theta0)))
        return rg_fail(err, RG_EINVAL, "theta0", "theta0 must be > 0, got %.17g", theta0);
    rg_rng g = *rng;
    int64_t n = sys->n;
    size_t C = (size_t)sys->nc * (size_t)sys->nc * (size_t)sys->nc;
    for (size_t c = 0; c < C; c++)
        sys->head[c] = -1;
    /* Random sequential placement: each sphere at a uniform position that overlaps none placed
     * before (a few tries each well below φ = 0.3). */
    for (int32_t i = 0; i < n; i++) {
        if ((i & 0xfff) == 0 && sys->cancel && __atomic_load_n(sys->cancel, __ATOMIC_RELAXED))
            return rg_fail(err, RG_ECANCELLED, "", "cancelled while placing the spheres");
        double *x = sys->p[i].r;
        int tries = 0;
        do {
            if (++tries > 100000)
                return rg_fail(err, RG_EINVAL, "packing_fraction",
                               "cannot place sphere %d of %lld at packing_fraction %g: lower it",
                               (int)i, (long long)n, sys->phi);
            for (int d = 0; d < 3; d++) {
                x[d] = rg_rng_uniform(&g) * sys->L;
                if (x[d] >= sys->L)
                    x[d] = 0.0;
            }
        } while (overlaps(sys, x));
        int cc[3];
        cell_coords(cell_of_pos(sys, x), cc);
        cell_insert(sys, i, cc);
    }
    /* Two-temperature Maxwellian: v ~ N(0, 1), ω ~ N(0, 4θ0/κ), then exact T_t = 1, T_r = θ0
     * and zero momentum. */
    double sv[3] = {0, 0, 0}, sv2 = 0, sw2 = 0;
    for (int64_t i = 0; i < n; i++) {
        double g6[6];
        rg_rng_gauss2(&g, &g6[0], &g6[1]);
        rg_rng_gauss2(&g, &g6[2], &g6[3]);
        rg_rng_gauss2(&g, &g6[4], &g6[5]);
        for (int d = 0; d < 3; d++) {
            sys->p[i].v[d] = g6[d];
            sys->b[i].w[d] = g6[3 + d];
            sv[d] += g6[d];
        }
    }
    for (int64_t i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            sys->p[i].v[d] -= sv[d] / (double)n;
            sv2 += sys->p[i].v[d] * sys->p[i].v[d];
            sw2 += sys->b[i].w[d] * sys->b[i].w[d];
        }
    double fv = 1.0 / sqrt(sv2 / (3.0 * (double)n)),
           fw = sqrt(theta0 / (kappa / 4.0 * sw2 / (3.0 * (double)n)));
    double s2 = 0;
    for (int64_t i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            sys->p[i].v[d] *= fv;
            sys->b[i].w[d] *= fw;
            s2 += sys->p[i].v[d] * sys->p[i].v[d];
        }
    set_sum_v2(sys, s2);
    for (int64_t i = 0; i < n; i++) {
        sys->p[i].t = 0.0;
        sys->b[i].t_last = -INFINITY;
        sys->b[i].count = 0;
    }
    sys->now = 0.0;
    sys->tau_b = 0.0;
    sys->collisions = sys->events = sys->tc_collisions = 0;
    sys->tc_since = sys->coll_since = 0;
    sys->scale_exp = sys->scale_exp_w = 0;
    sys->broken = 0;
    sys->failure[0] = '\0';
    sys->max_mean_rel = 0.0;
    if (sys->rescale_below <= 0.0)
        sys->rescale_below = 0x1p-40;
    sys->tc = RG_MD_TC_FRACTION * mean_free_time(sys);
    md_schedule_all(sys);
    return RG_OK;
}

void rg_md_maintain(rg_md_system *sys)
{
    int64_t n = sys->n;
    double s2 = 0, u[3] = {0, 0, 0};
    for (int64_t i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            s2 += sys->p[i].v[d] * sys->p[i].v[d];
            u[d] += sys->p[i].v[d];
        }
    set_sum_v2(sys, s2); /* (the running sum drifts by rounding) */
    double T = s2 / (3.0 * (double)n);
    double um = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) / (double)n / sqrt(T);
    if (um > sys->max_mean_rel)
        sys->max_mean_rel = um;
    if (!isfinite(T)) {
        sys->broken = 1;
        return;
    }
    /* Collisions conserve momentum to rounding, but the rounding of a hot gas stays while the gas
     * cools, so the mean velocity grows relative to √T_t: removed (as in the DSMC) once it is
     * noticeable. The velocities change, so every event is computed again. */
    int respeed = 0;
    if (um > 1e-9) {
        for (int64_t i = 0; i < n; i++) {
            advance(sys, (int32_t)i, sys->now);
            for (int d = 0; d < 3; d++)
                sys->p[i].v[d] -= u[d] / (double)n;
        }
        s2 = 0;
        for (int64_t i = 0; i < n; i++)
            for (int d = 0; d < 3; d++)
                s2 += sys->p[i].v[d] * sys->p[i].v[d];
        set_sum_v2(sys, s2);
        T = s2 / (3.0 * (double)n);
        respeed = 1;
    }
    /* Inelastic collapse: most collisions of the last n or more needed the TC model. */
    if (sys->coll_since >= (uint64_t)n) {
        if (sys->tc_since * 2 > sys->coll_since) {
            sys->broken = 2;
            return;
        }
        sys->tc_since = sys->coll_since = 0;
    }
    /* The float-free MD has no bounds to protect, but T_t must stay a normal double at any N:
     * the same power-of-two rule as the DSMC. Times then scale by 1/f: re-based at now = 0 and
     * every event recomputed (cheap next to the collisions between two rescalings). */
    if (T > 0.0 && (T < sys->rescale_below || T * sys->rescale_below > 1.0)) {
        int k = (int)floor(-0.5 * log2(T));
        double f = ldexp(1.0, k);
        int smooth = sys->coeffs.beta_t == 0.0;
        for (int64_t i = 0; i < n; i++) {
            advance(sys, (int32_t)i, sys->now);
            sys->p[i].t = 0.0;
            sys->b[i].t_last = (sys->b[i].t_last - sys->now) / f;
            for (int d = 0; d < 3; d++) {
                sys->p[i].v[d] *= f;
                if (!smooth)
                    sys->b[i].w[d] *= f;
            }
        }
        sys->now = 0.0;
        set_sum_v2(sys, sys->sum_v2 * f * f);
        sys->scale_exp += k;
        sys->scale_exp_w += smooth ? 0 : k;
        sys->tc = RG_MD_TC_FRACTION * mean_free_time(sys);
        md_schedule_all(sys);
        return;
    }
    sys->tc = RG_MD_TC_FRACTION * mean_free_time(sys);
    if (respeed)
        md_schedule_all(sys);
    else
        md_queue_rebuild(sys); /* the bucket width follows the cooling */
}

/* ---------------------------------------------------------------- measurements */

void rg_md_measure_scaled(const rg_md_system *sys, rg_moments *m, rg_histogram *hc,
                          rg_histogram *hw)
{
    rg_moments_compute(sys->p[0].v, sys->b[0].w, MD_STRIDE,
                       (size_t)sys->n, sys->coeffs.kappa, m, hc, hw);
    if (sys->scale_exp != sys->scale_exp_w)
        m->theta = ldexp(m->theta, 2 * (sys->scale_exp - sys->scale_exp_w));
}

void rg_md_homogeneity(const rg_md_system *sys, double *flow_excess, double *density_var)
{
    int M = (int)floor(cbrt((double)sys->n / 64.0));
    if (M < 2) {
        *flow_excess = *density_var = NAN;
        return;
    }
    size_t C = (size_t)M * M * M;
    double *acc = calloc(C * 4, sizeof(double)); /* count, Σv per coarse cell */
    if (acc == NULL) {
        *flow_excess = *density_var = NAN;
        return;
    }
    double total = 0.0, inv = (double)M / sys->L;
    for (int32_t i = 0; i < sys->n; i++) {
        double x[3];
        position_at(sys, i, sys->now, x);
        int c[3];
        for (int d = 0; d < 3; d++) {
            double y = fmod(x[d], sys->L);
            if (y < 0)
                y += sys->L;
            int k = (int)(y * inv);
            c[d] = k < 0 ? 0 : k >= M ? M - 1 : k;
        }
        double *a = acc + 4 * (((size_t)c[2] * M + c[1]) * M + c[0]);
        a[0] += 1.0;
        for (int d = 0; d < 3; d++) {
            a[1 + d] += sys->p[i].v[d];
            total += sys->p[i].v[d] * sys->p[i].v[d];
        }
    }
    /* Relative to the mean velocity, so that a drift of the whole box is no flow. */
    double u[3] = {0, 0, 0};
    for (size_t c = 0; c < C; c++)
        for (int d = 0; d < 3; d++)
            u[d] += acc[4 * c + 1 + d];
    for (int d = 0; d < 3; d++)
        u[d] /= (double)sys->n;
    total -= (double)sys->n * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    double flow = 0.0, mean = (double)sys->n / (double)C, var = 0.0;
    for (size_t c = 0; c < C; c++) {
        const double *a = acc + 4 * c;
        if (a[0] > 0)
            for (int d = 0; d < 3; d++)
                flow += (a[1 + d] - a[0] * u[d]) * (a[1 + d] - a[0] * u[d]) / a[0];
        var += (a[0] - mean) * (a[0] - mean);
    }
    free(acc);
    /* Independent particles: Σ_c n_c|u_c|² ≈ 3T per occupied cell, against Σ|v|² = 3Tn. */
    *flow_excess = total > 0 ? flow / total * (double)sys->n / (double)C : NAN;
    *density_var = var / (double)C / mean;
}

rg_status rg_md_critical_length(double alpha, double beta, double kappa, double phi, double chi,
                                double *Lc_sigma, double *Lc_mfp, double *mfp, rg_error *err)
{
    *Lc_sigma = *Lc_mfp = NAN;
    *mfp = 1.0 / (6.0 * M_SQRT2 * phi * chi); /* n = 6φ/π (whether or not L_c can be had) */
    rg_gs_state st;
    rg_status s = rg_gs_stationary(alpha, beta, kappa, &st, err);
    if (s != RG_OK)
        return s;
    rg_gs_moments mu;
    rg_gs_moments_eval(alpha, beta, kappa, &st, &mu); /* (θ is not read for smooth spheres) */
    *Lc_mfp = mu.mu20 > 0.0 ? 0.5 * M_PI * sqrt(15.0 * M_PI / mu.mu20) : INFINITY;
    *Lc_sigma = *Lc_mfp * *mfp;
    return RG_OK;
}

int64_t rg_md_check(const rg_md_system *sys, double tol)
{
    int64_t bad = 0;
    for (int32_t i = 0; i < sys->n; i++) {
        double xi[3];
        position_at(sys, i, sys->now, xi);
        int cc[3];
        cell_coords(sys->p[i].cell_of, cc);
        for (int d = 0; d < 3; d++) {
            double lo = cc[d] * sys->cell, hi = lo + sys->cell, eps = 1e-9 * sys->L;
            bad += xi[d] < lo - eps || xi[d] > hi + eps;
        }
        size_t h[27];
        neighbour_cells(sys, cc, h);
        for (int k = 0; k < 27; k++)
            for (int32_t j = sys->head[h[k]]; j >= 0; j = sys->p[j].next) {
                if (j <= i)
                    continue;
                double xj[3], dr[3];
                position_at(sys, j, sys->now, xj);
                min_image(sys, xi, xj, dr);
                bad += dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2] < 1.0 - tol;
            }
    }
    return bad;
}
