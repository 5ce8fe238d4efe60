/* dsmc_doc.c — the DSMC job's result document (stub until the DSMC engine lands). */
#include "job.h"

rg_status rg_dsmc_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc, rg_error *err)
{
    (void)p; (void)hooks; (void)doc;
    return rg_fail(err, RG_EINTERNAL, "kind", "the DSMC engine is not built yet");
}
