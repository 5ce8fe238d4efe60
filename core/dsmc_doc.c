/* dsmc_doc.c — DSMC's own keys of the simulation document (sim_doc.c builds the rest):
 * "candidates" (pairs tested, all replicas) and "acceptance" (collisions per candidate). */
#include "engine.h"
#include "job.h"

int rg_dsmc_keys(const rg_params *p, const rg_dsmc_result *res, const double *N, double from,
                 json_t *doc, double *m, double *se)
{
    (void)p, (void)N, (void)from, (void)m, (void)se;
    int bad = json_object_set_new(doc, "candidates", json_integer((json_int_t)res->candidates));
    bad |= json_object_set_new(doc, "acceptance",
                               rg_json_number((double)res->collisions / (double)res->candidates));
    return bad;
}
