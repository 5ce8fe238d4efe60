/* md.h — event-driven molecular dynamics (EDMD) of inelastic rough hard spheres in a periodic
 * cubic box: the paper's third method, which checks the molecular chaos that the Boltzmann–
 * Enskog equation (GS theory, DSMC) assumes (docs/DESIGN.md, "Event-driven MD").
 *
 * n spheres of diameter σ = 1 and mass 1 at packing fraction φ = nπ/(6L³). Between collisions
 * they fly freely; a collision applies the one collision rule of collision.h at contact, with
 * σ̂ the unit vector between the centres. The dynamics is exact and event-driven:
 *   - cells of side ≥ 1 (about 0.4 particles each in a dilute gas, at least 3 per side) and
 *     cell-crossing events, so that a particle's possible partners are in its 27 cells;
 *   - every particle carries its earliest collision and its cell crossing; a calendar queue
 *     over the particles gives the next event (O(1), in the order of (time, particle)); a
 *     collision invalidates the events of others through
 *     collision counters, checked when such an event comes up; after a crossing only the 9 new
 *     cells are searched (the earliest collision found before still holds while its partner
 *     has not collided);
 *   - particles are advanced lazily (position at its own time);
 *   - an overlapping pair that approaches collides at once (stable detection after rounding).
 * Speed (docs/DESIGN.md, "MD speed"): events come in time order, not in space, so each would wait
 * for memory. A particle's flight, the rest of it and its queue entry are three records of 64,
 * 64 and 16 bytes, each within a cache line; the loads of the next event's particles and of
 * the neighbours its search will read, and of the partners whose counts the events will check,
 * are started an event or a bucket ahead; the neighbours' list heads are found from tables of
 * offsets; the pair tests run in two passes so that the random approach/recede decision is not
 * a branch, nor whether a cell is empty. None of this changes an event: the trajectory is the
 * same bit for bit.
 * Cooling without bound: T_t is kept within 2^±40 in the units of v by multiplying v and ω by a
 * power of two (exact) at the maintenance passes; times are then re-based and the events
 * recomputed. Inelastic collapse: the Luding–McNamara TC model — a collision of a particle
 * within t_c of its previous one is elastic (α = 1, β = −1: no energy loss) — counted in
 * tc_collisions; t_c = RG_MD_TC_FRACTION of the current mean free time. A run whose collisions are
 * mostly such fails instead of spinning.
 *
 * Time: N = binary collisions / n, as in DSMC. τ_B = ∫ 2n√(πT_t) dt is the reduced time with the
 * Boltzmann rate (χ = 1); N/τ_B measures the Enskog factor χ (times 1 − a20/16). */
#ifndef RG_MD_H
#define RG_MD_H

#include <math.h>
#include <stdint.h>

#include "collision.h"
#include "moments.h"
#include "rg_error.h"
#include "rng.h"
#include "sim.h"

#define RG_MD_TC_FRACTION 1e-6   /* t_c in units of the current mean free time */
#define RG_MD_PHI_MAX 0.3        /* random sequential placement succeeds well below 0.38 */
/* A box narrower than this many mean free paths warns (docs/DESIGN.md, "MD beside DSMC"): pairs
 * meet again through the periodic images within a few free flights. At (0.9, −0.78), φ = 0.005,
 * MD's θ sat (1.0 ± 0.2) % above DSMC's in a box of 4 mean free paths, (0.4 ± 0.2) % in one
 * of 6.4. */
#define RG_MD_MIN_BOX_MFP 5.0
#define RG_MD_BYTES_PER_PARTICLE 162.0 /* 64 + 64 + 16-byte records, an int, 2.5 cells, 1 bucket */

/* A particle's flight, 64 bytes, one cache line: all that a pair test reads of its partner. */
typedef struct {
    double r[3], t, v[3];    /* position at its own time t, velocity */
    int32_t next;            /* the next particle in its cell's list (-1: none) */
    int32_t cell_of;         /* its cell's coordinates, 10 bits each */
} rg_md_particle;

/* The rest of a particle, 64 bytes, one cache line: its spin (at the same stride in doubles as
 * v, for the moments), its collision history and its two candidate events. */
typedef struct {
    double w[3];             /* spin */
    double t_last;           /* the time of its last collision (TC model) */
    double coll_t;           /* its earliest collision (INFINITY: none) … */
    double cross_t;          /* when it leaves its cell … */
    int32_t coll_partner;    /* … with this partner … */
    uint32_t coll_pcount;    /* … whose count was this when it was computed */
    uint32_t count;          /* its collisions (event validity) */
    int8_t cross_dir;        /* … through which wall (2·axis + (v > 0)) */
    char pad[3];
} rg_md_body;

/* A particle's entry in the event queue (md.c), 16 bytes: four to a cache line, so that the
 * queue's work reads few lines. */
typedef struct {
    double ev_t;             /* its earliest event, min(coll_t, cross_t) */
    int32_t q_next;          /* the next entry of its bucket's list, or its place among the
                              * current events, or none (md.c) */
    int32_t partner;         /* its coll_partner (the queue asks for that record early) */
} rg_md_qentry;

typedef struct {
    rg_collision_coeffs coeffs, elastic; /* the job's rule, and the TC model's elastic one */
    int64_t n;
    double phi, L, half_L, density; /* packing fraction, box side, L/2, number density n/L³ */
    int nc;                  /* cells per side */
    double cell, inv_cell;   /* cell side ≥ 1 */
    int32_t near_off[27];    /* an interior cell's neighbours, as offsets of their heads … */
    int32_t face_off[6][9];  /* … and those of the face ahead after a crossing through wall dir */
    rg_md_particle *p;       /* n: flight (position at the particle's own time t, velocity) */
    rg_md_body *b;           /* n: spin, collision history, candidate events */
    rg_md_qentry *q;         /* n: the event queue's entries */
    int32_t *head;           /* nc³ cell list heads */
    /* The event queue (md.c): nb = q_mask + 1 buckets of width 1/q_inv_w in time, lists through
     * q[].q_next; the current bucket q_kc's events sorted in q_cur (q_cur_n of them). */
    int32_t *q_cur, *q_bucket;
    int64_t q_mask, q_kc, q_cur_n, q_count;
    double q_inv_w;
    void *mem;
    double now;              /* the global time (units of the current velocities) */
    double tc;               /* the TC model's t_c */
    double sum_v2;           /* Σ|v|², kept current at every collision … */
    double tau_rate;         /* … and dτ_B/dt with it */
    double tau_b;            /* ∫ 2n√(πT_t) dt (T_t = sum_v2/(3n), u = 0) */
    uint64_t collisions, events, tc_collisions;
    uint64_t tc_since, coll_since; /* over the current maintenance interval (collapse test) */
    int scale_exp, scale_exp_w;
    double rescale_below;
    double max_mean_rel;
    int broken;              /* 1: non-finite, 2: inelastic collapse */
    char failure[160];
    const int *cancel;
} rg_md_system;

/* Allocates n ≥ 2 particles at packing fraction phi ∈ (0, RG_MD_PHI_MAX]. */
rg_status rg_md_system_alloc(rg_md_system *sys, int64_t n, double phi, rg_error *err);
void rg_md_system_free(rg_md_system *sys);

/* Random non-overlapping positions, the two-temperature Maxwellian (T_t = 1, T_r = θ0, zero
 * momentum), and the first events. RG_EINVAL naming packing_fraction when the placement fails;
 * RG_ECANCELLED when *sys->cancel becomes nonzero. */
rg_status rg_md_system_init(rg_md_system *sys, double alpha, double beta, double kappa,
                            double theta0, const rg_rng *rng, rg_error *err);

/* Processes events until `count` more binary collisions have happened (fewer when cancelled or
 * broken). */
void rg_md_collide(rg_md_system *sys, uint64_t count);

/* Recomputes Σ|v|², rescales by a power of two when T_t left [2^-40, 2^40], re-bases the time
 * and recomputes t_c and every event; checks for inelastic collapse. */
void rg_md_maintain(rg_md_system *sys);

/* Moments with T_t, T_r in the current units (see dsmc.h's measure); absolute ln T. */
void rg_md_measure_scaled(const rg_md_system *sys, rg_moments *m, rg_histogram *hc,
                          rg_histogram *hw);
/* (ln T at any N: rg_ln_T_unscaled of moments.h.) */

/* Homogeneity at the current time, on a coarse grid of ~64 particles per cell: the kinetic
 * energy of the coarse-grained flow over the total, divided by its value for independent
 * particles (≈ 1 in a homogeneous gas), and the variance of the cell counts over their mean
 * (1 for Poisson; a little less for hard spheres). */
void rg_md_homogeneity(const rg_md_system *sys, double *flow_excess, double *density_var);

/* The estimated critical box side L_c of the homogeneous cooling state's shear (transversal)
 * instability: a box of side L > L_c holds an unstable shear mode k = 2π/L, whose vortices then
 * cluster the gas. From the linearised Navier–Stokes transversal velocity in the HCS, with the
 * flow scaled by the thermal speed: d/dt = ζ/2 − η k²/(mn), unstable for k < k⊥ = √(mnζ/2η),
 * L_c = 2π/k⊥. ζ is the GS theory's HCS cooling rate of T_t, (2/3) μ20 per unit of its time τ
 * (dτ = 2nσ²χ√(πT_t/m) dt), μ20 at the stationary state; η = η0/χ, the elastic first-Sonine
 * Chapman–Enskog viscosity of smooth spheres η0 = (5/16σ²)√(mT_t/π) in its kinetic part.
 * Then L_c/λ = (π/2)√(15π/μ20) in mean free paths λ = 1/(√2 πnσ²χ), whatever φ and T_t.
 * λ (σ) from φ and the contact value χ (the caller's Carnahan–Starling one), set in any case.
 * INFINITY for an elastic gas (μ20 ≤ 0: no instability); RG_ENOROOT (from the GS theory) when it
 * has no stationary state. docs/DESIGN.md, "Event-driven MD", states the approximations' errors. */
rg_status rg_md_critical_length(double alpha, double beta, double kappa, double phi, double chi,
                                double *Lc_sigma, double *Lc_mfp, double *mfp, rg_error *err);

/* Checks the invariants over all particles: no two spheres overlap by more than tol (relative),
 * every particle in its cell. Returns the number of violations (tests). */
int64_t rg_md_check(const rg_md_system *sys, double tol);

/* The box side L = (nπ/6φ)^(1/3) of n spheres at packing fraction φ, and the Carnahan–Starling
 * contact value χ_CS = (1 − φ/2)/(1 − φ)³. */
static inline double rg_md_box_side(int64_t n, double phi)
{
    return cbrt((double)n * M_PI / (6.0 * phi));
}

static inline double rg_md_chi_cs(double phi)
{
    return (1.0 - 0.5 * phi) / ((1.0 - phi) * (1.0 - phi) * (1.0 - phi));
}

/* MD's replicas for the shared runner (sim.h; md_replica.c). */
extern const rg_replica_ops rg_md_replicas;

#endif
