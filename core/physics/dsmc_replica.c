/* dsmc_replica.c — a DSMC system as a replica of the shared runner (sim.h, sim_run.c). */
#include <math.h>

#include "dsmc_internal.h"
#include "sim_state.h"


static rg_status dsmc_alloc(void *sys, const rg_dsmc_config *cfg, rg_error *err)
{
    rg_status s = rg_dsmc_system_alloc(sys, cfg->particles, err);
    if (s == RG_OK && cfg->portable)
        ((rg_dsmc_system *)sys)->simd = 0;
    return s;
}

static void dsmc_free(void *sys)
{
    rg_dsmc_system_free(sys);
}

static rg_status dsmc_init(void *p, const rg_dsmc_config *cfg, const rg_rng *rng,
                           const int *cancel, rg_error *err)
{
    rg_dsmc_system *sys = p;
    sys->rescale_below = cfg->rescale_below;
    sys->cancel = cancel;
    return rg_dsmc_system_init(sys, cfg->alpha, cfg->beta, cfg->kappa, cfg->theta0, rng, err);
}

static void dsmc_collide(void *sys, uint64_t count)
{
    rg_dsmc_collide(sys, count);
}

static void dsmc_maintain(void *sys)
{
    rg_dsmc_maintain(sys);
}

/* Brings τ up to date with the measured T_t first (the majorant is left as the last maintenance
 * pass made it: refreshing it at every point of a dense grid would cost a pass over the
 * particles each time). */
static void dsmc_record(void *p, double *q, rg_histogram *hc, rg_histogram *hw)
{
    rg_dsmc_system *sys = p;
    rg_moments m;
    dsmc_measure_scaled(sys, &m, hc, hw);
    dsmc_advance_tau(sys, m.T_t);
    rg_replica_put_moments(q, &m, sys->scale_exp, sys->scale_exp_w);
    q[RG_DQ_CANDIDATES] = (double)sys->candidates;
    q[RG_DQ_TAU] = sys->tau;
    q[RG_DQ_FLOW_EXCESS] = q[RG_DQ_DENSITY_VARIANCE] = NAN;
}

static uint64_t dsmc_collisions(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->collisions;
}

static uint64_t dsmc_candidates(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->candidates;
}

static double dsmc_max_mean_rel(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->max_mean_rel;
}

static int dsmc_broken(const void *sys)
{
    return ((const rg_dsmc_system *)sys)->broken;
}

static const char *dsmc_why(const void *sys)
{
    (void)sys;
    return "the velocities stopped being finite";
}

static size_t dsmc_state_size(const void *sys)
{
    return rg_dsmc_state_size(sys);
}

static rg_status dsmc_save(const void *sys, void *buf, size_t size, rg_error *err)
{
    return rg_dsmc_state_save(sys, buf, size, err);
}

/* The system keeps its path and its cancel flag across a restore (sim_state.h): it watches the
 * run's, as an initialised one does. */
static rg_status dsmc_restore(void *p, const rg_dsmc_config *cfg, const void *buf, size_t size,
                              const int *cancel, rg_error *err)
{
    (void)cfg;
    rg_dsmc_system *sys = p;
    sys->cancel = cancel;
    return rg_dsmc_state_restore(sys, buf, size, err);
}

const rg_replica_ops rg_dsmc_replicas = {
    .system_size = sizeof(rg_dsmc_system),
    .alloc = dsmc_alloc,
    .free = dsmc_free,
    .init = dsmc_init,
    .advance = dsmc_collide,
    .maintain = dsmc_maintain,
    .measure = dsmc_record,
    .collisions = dsmc_collisions,
    .candidates = dsmc_candidates,
    .max_mean_rel = dsmc_max_mean_rel,
    .broken = dsmc_broken,
    .why = dsmc_why,
    .state_size = dsmc_state_size,
    .save = dsmc_save,
    .restore = dsmc_restore,
};
