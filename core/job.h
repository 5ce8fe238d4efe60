/* job.h — running a job and its result document.
 *
 * rg_job_run is the one entry point that `roughgas run --local`, the daemon's workers and batch
 * scripts share: it dispatches on the kind and returns the result document (docs/DESIGN.md, "Jobs, documents and the API contract", the
 * API contract) as a jansson object:
 *   {"kind", "params" (normalized), "engine_version", … engine fields …}
 * The engines add their own fields to the document (see engine.h). */
#ifndef RG_JOB_H
#define RG_JOB_H

#include <jansson.h>

#include "hooks.h"
#include "params.h"
#include "rg_error.h"


/* Runs the job and sets *doc to a new result document. On failure *doc is NULL and err says
 * why. A job with p->max_seconds > 0 that runs longer than that (wall time) is stopped within
 * the engine's hook period and fails with RG_ETIMEOUT naming "max_seconds". */
rg_status rg_job_run(const rg_params *p, const rg_hooks *hooks, json_t **doc, rg_error *err);

/* Serializes a document the way every layer does (compact, keys in insertion order, reals with
 * 15 significant digits: one formatting for local runs, the store and the API), except the
 * reals of any object member named "params", written in the shortest form that reads back to
 * the same double, the form of the cache key. malloc'd; NULL for a non-finite real. */
char *rg_json_dump(const json_t *doc);
/* A parameters object itself (rg_params_to_json) the way rg_json_dump writes it as "params". */
char *rg_json_dump_params(const json_t *params);

/* Helpers for engines building documents: a JSON array of n doubles (NULL on OOM), non-finite
 * values written as null. */
json_t *rg_json_array_of(const double *x, int n);
/* A number, or null where it is undefined (NaN or infinite): JSON has neither. */
json_t *rg_json_number(double x);

/* The curves of a result document restricted to `quantity` (comma-separated names; NULL or ""
 * for every array of "curves"): N, then each named curve and its "_se" twin where the document
 * has them, taken from "curves" or, for the moments, from "moments.curves". A name of the
 * quantity table is always accepted (omitted where the document lacks it); any other name must
 * be a curve of this document (T_t, ln_T_t, …). NULL with bad (48 bytes) holding the first name
 * that is neither, or NULL with bad "" when out of memory. An empty document checks the names
 * against the table alone. */
json_t *rg_curves_select(const json_t *doc, const char *quantity, char bad[48]);

/* The "curves" object of a document as CSV: a header line, then one line per N. Columns are
 * the object's arrays in their order (N first); names listed in `only` (comma-separated, NULL
 * for all) restrict the columns, N always kept. malloc'd; NULL on OOM or a malformed object. */
char *rg_curves_csv(const json_t *curves, const char *only);

#endif
