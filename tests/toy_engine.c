/* toy_engine.c — the toy engine's own code (toy_engine.h): its parameters, its replicas for the
 * shared runner and its own document key. */
#include "toy_engine.h"

#include <math.h>
#include <stdlib.h>

const rg_engine_param toy_params[] = {
    {"kind", 0, RG_CAP_NONE},         {"alpha", 0, RG_CAP_NONE},
    {"beta", 0, RG_CAP_NONE},         {"kappa", 0.4, RG_CAP_NONE},
    {"theta0", 1.0, RG_CAP_NONE},
    {"collisions", 10.0, RG_CAP_NONE}, {"samples", 11, RG_CAP_NONE},
    {"spacing", RG_SPACING_LINEAR, RG_CAP_NONE},
    {"particles", 64, RG_CAP_NONE},   {"replicas", 2, RG_CAP_NONE},
    {"seed", 1, RG_CAP_NONE},         {"threads", 0, RG_CAP_NONE},
    {"average_from", -1.0, RG_CAP_NONE}, {"max_seconds", 0.0, RG_CAP_NONE},
    {NULL, 0, RG_CAP_NONE}};

typedef struct {
    int64_t n;
    uint64_t collisions;
    double eps, theta0;
} toy_system;

static rg_status toy_alloc(void *sys, const rg_dsmc_config *cfg, rg_error *err)
{
    (void)err;
    ((toy_system *)sys)->n = cfg->particles;
    return RG_OK;
}

static void toy_free(void *sys)
{
    (void)sys;
}

static rg_status toy_init(void *p, const rg_dsmc_config *cfg, const rg_rng *rng,
                          const int *cancel, rg_error *err)
{
    (void)rng, (void)cancel, (void)err;
    toy_system *sys = p;
    sys->collisions = 0;
    sys->eps = (1.0 - cfg->alpha * cfg->alpha) / 3.0;
    sys->theta0 = cfg->theta0;
    return RG_OK;
}

static void toy_advance(void *sys, uint64_t count)
{
    ((toy_system *)sys)->collisions += count;
}

static void toy_maintain(void *sys)
{
    (void)sys;
}

static void toy_measure(void *p, double *q, rg_histogram *hc, rg_histogram *hw)
{
    (void)hc, (void)hw;
    toy_system *sys = p;
    double N = (double)sys->collisions / (double)sys->n, T = exp(-sys->eps * N);
    rg_moments m = {.T_t = T, .T_r = sys->theta0 * T, .theta = sys->theta0, .c6 = 105.0 / 8,
                    .w6 = 105.0 / 8, .c8 = 945.0 / 16, .w8 = 945.0 / 16};
    rg_replica_put_moments(q, &m, 0, 0);
    q[RG_DQ_TAU] = N;
    q[RG_DQ_CANDIDATES] = (double)sys->collisions;
    q[RG_DQ_FLOW_EXCESS] = q[RG_DQ_DENSITY_VARIANCE] = NAN;
}

static uint64_t toy_collisions(const void *sys)
{
    return ((const toy_system *)sys)->collisions;
}

static double toy_zero(const void *sys)
{
    (void)sys;
    return 0.0;
}

static int toy_broken(const void *sys)
{
    (void)sys;
    return 0;
}

static const char *toy_why(const void *sys)
{
    (void)sys;
    return "nothing breaks in the toy";
}

const rg_replica_ops toy_replicas = {
    .system_size = sizeof(toy_system),
    .alloc = toy_alloc,
    .free = toy_free,
    .init = toy_init,
    .advance = toy_advance,
    .maintain = toy_maintain,
    .measure = toy_measure,
    .collisions = toy_collisions,
    .candidates = toy_collisions,
    .max_mean_rel = toy_zero,
    .broken = toy_broken,
    .why = toy_why,
};

int toy_keys(const rg_params *p, const rg_dsmc_result *res, const double *N, double from,
             json_t *doc, double *m, double *se)
{
    (void)res, (void)N, (void)from, (void)m, (void)se;
    return json_object_set_new(doc, "toy", json_pack("{s:f}", "haff_rate",
                                                     (1.0 - p->alpha * p->alpha) / 3.0));
}
