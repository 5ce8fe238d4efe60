/* gs_doc.c — the theory job's result document (stub until the GS theory lands). */
#include "job.h"

rg_status rg_theory_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc, rg_error *err)
{
    (void)p; (void)hooks; (void)doc;
    return rg_fail(err, RG_EINTERNAL, "kind", "the theory engine is not built yet");
}
