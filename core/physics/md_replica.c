/* md_replica.c — an event-driven MD system as a replica of the shared runner (sim.h,
 * sim_run.c). */
#include <math.h>

#include "md.h"
#include "sim_state.h"


static rg_status md_alloc(void *sys, const rg_dsmc_config *cfg, rg_error *err)
{
    return rg_md_system_alloc(sys, cfg->particles, cfg->packing_fraction, err);
}

static void md_free(void *sys)
{
    rg_md_system_free(sys);
}

static rg_status md_init(void *p, const rg_dsmc_config *cfg, const rg_rng *rng,
                         const int *cancel, rg_error *err)
{
    rg_md_system *sys = p;
    sys->rescale_below = cfg->rescale_below;
    sys->cancel = cancel;
    return rg_md_system_init(sys, cfg->alpha, cfg->beta, cfg->kappa, cfg->theta0, rng, err);
}

static void md_collide(void *sys, uint64_t count)
{
    rg_md_collide(sys, count);
}

static void md_maintain(void *sys)
{
    rg_md_maintain(sys);
}

/* τ is τ_B χ_CS: the reduced time with the Carnahan–Starling Enskog rate (the document also
 * gives the measured N/τ_B). */
static void md_record(void *p, double *q, rg_histogram *hc, rg_histogram *hw)
{
    rg_md_system *sys = p;
    rg_moments m;
    rg_md_measure_scaled(sys, &m, hc, hw);
    rg_replica_put_moments(q, &m, sys->scale_exp, sys->scale_exp_w);
    q[RG_DQ_CANDIDATES] = (double)sys->events;
    double phi = sys->phi;
    q[RG_DQ_TAU] = sys->tau_b * (1.0 - 0.5 * phi) / ((1.0 - phi) * (1.0 - phi) * (1.0 - phi));
    rg_md_homogeneity(sys, &q[RG_DQ_FLOW_EXCESS], &q[RG_DQ_DENSITY_VARIANCE]);
}

static uint64_t md_collisions(const void *sys)
{
    return ((const rg_md_system *)sys)->collisions;
}

static uint64_t md_events(const void *sys)
{
    return ((const rg_md_system *)sys)->events;
}

static uint64_t md_tc(const void *sys)
{
    return ((const rg_md_system *)sys)->tc_collisions;
}

static double md_max_mean_rel(const void *sys)
{
    return ((const rg_md_system *)sys)->max_mean_rel;
}

static int md_broken(const void *sys)
{
    return ((const rg_md_system *)sys)->broken;
}

static const char *md_why(const void *sys)
{
    return ((const rg_md_system *)sys)->broken == 2
               ? "inelastic collapse: most collisions of a maintenance interval came within t_c "
                 "of a particle's previous one (the TC model had to make them elastic)"
               : "the velocities stopped being finite, or nothing was left to collide";
}

static size_t md_state_size(const void *sys)
{
    return rg_md_state_size(sys);
}

static rg_status md_save(const void *sys, void *buf, size_t size, rg_error *err)
{
    return rg_md_state_save(sys, buf, size, err);
}

/* The system keeps its path and its cancel flag across a restore (sim_state.h): it watches the
 * run's, as an initialised one does. */
static rg_status md_restore(void *p, const rg_dsmc_config *cfg, const void *buf, size_t size,
                            const int *cancel, rg_error *err)
{
    (void)cfg;
    rg_md_system *sys = p;
    sys->cancel = cancel;
    return rg_md_state_restore(sys, buf, size, err);
}

const rg_replica_ops rg_md_replicas = {
    .system_size = sizeof(rg_md_system),
    .alloc = md_alloc,
    .free = md_free,
    .init = md_init,
    .advance = md_collide,
    .maintain = md_maintain,
    .measure = md_record,
    .collisions = md_collisions,
    .candidates = md_events,
    .tc_collisions = md_tc,
    .max_mean_rel = md_max_mean_rel,
    .broken = md_broken,
    .why = md_why,
    .state_size = md_state_size,
    .save = md_save,
    .restore = md_restore,
};
