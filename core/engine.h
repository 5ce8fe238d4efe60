/* engine.h — the engines a job can run: one row per kind, read by everyone (engine.c).
 *
 * A row is everything the job layer knows of an engine: its name (the job's "kind") and version,
 * the parameters it takes with their defaults (the parameter table of params.c keeps each one's
 * type, range and meaning), the quantities its documents give (quantity.h), its nominal cost and
 * memory, the function that fills its result document and, for a simulation, what a replica is
 * (core/physics/sim.h: the shared runner calls those operations) and the engine's own keys of
 * the shared simulation document (core/sim_doc.c).
 *
 * A job's result document is {"kind", "params", "engine_version", … the engine's fields …}. The
 * version is part of the cache key: it is bumped whenever the numbers an engine gives could
 * change, so that no stale stored result is served for a new engine. docs/DESIGN.md, "Adding an
 * engine", says what a new engine takes: its files and one row here. */
#ifndef RG_ENGINE_H
#define RG_ENGINE_H

#include <jansson.h>
#include <stdint.h>

#include "hooks.h"
#include "params.h"
#include "quantity.h"
#include "rg_error.h"
#include "sim.h"

typedef rg_status (*rg_engine_fill_fn)(const rg_params *p, const rg_hooks *hooks, json_t *doc,
                                       rg_error *err);

/* A simulation engine's own keys of the document, added after "collisions" (sim_doc.c): the
 * run's result, the grid, the start of the averaging window; m and se are scratch arrays of
 * res->samples doubles. Returns nonzero when out of memory. */
typedef int (*rg_engine_keys_fn)(const rg_params *p, const rg_dsmc_result *res, const double *N,
                                 double from, json_t *doc, double *m, double *se);

/* A parameter an engine takes: its row of the parameter table (by name), its default for this
 * engine, and (when not RG_CAP_NONE) the rg_limits cap that bounds it for this engine instead of
 * the table's. */
typedef struct {
    const char *name;
    double def;
    rg_param_cap cap;
} rg_engine_param;

/* Bit of a quantity in rg_engine.quantities. */
#define RG_QBIT(id) (UINT64_C(1) << RG_Q_##id)
_Static_assert(RG_NQUANTITIES <= 64, "rg_engine.quantities has a bit per quantity");

typedef struct {
    rg_kind kind;
    const char *name;    /* the job's "kind" */
    const char *version; /* "dsmc-5": in the cache key and every document */
    const rg_engine_param *params; /* the parameters it takes, up to one with name NULL */
    uint64_t quantities; /* RG_QBIT of each quantity its documents give */
    rg_engine_fill_fn fill;
    /* Nominal cost, for the daemon's queue quotas (not the ETA, which is measured): seconds of
     * one core per job, plus per binary collision (particles x replicas x collisions / 2). */
    double seconds_per_job, seconds_per_collision;
    double bytes_per_particle; /* what a simulated particle holds (the memory cap); 0: none */
    /* What a stored result takes (document and rows), measured on the engine's documents with a
     * margin: a fixed part plus the curves' share per sample (the --user-storage estimate; a
     * theory result is stored packed, 8 bytes a curve value: server/store_packed.c). */
    double stored_bytes_per_job, stored_bytes_per_sample;
    const rg_replica_ops *replicas; /* a simulation's replicas (sim.h); NULL: no simulation */
    rg_engine_keys_fn keys;         /* a simulation's own document keys */
} rg_engine;

/* The row of a kind (NULL for a value that is no kind), or of a name (NULL when unknown). */
const rg_engine *rg_engine_of(rg_kind kind);
const rg_engine *rg_engine_named(const char *name);

/* The engine's entry for parameter `name`, or NULL when the engine does not take it. */
const rg_engine_param *rg_engine_param_named(const rg_engine *e, const char *name);

/* Whether the engine's documents give quantity q. */
static inline int rg_engine_gives(const rg_engine *e, rg_quantity q)
{
    return (e->quantities >> q) & 1u;
}

/* The estimated core-seconds of a run of p, from its engine's nominal cost. */
double rg_engine_cost_seconds(const rg_params *p);
/* The estimated bytes of p's stored result, from its engine's row. */
double rg_engine_stored_bytes(const rg_params *p);
/* 1 when the kind's engine simulates replicas (and so has threads, checkpoints, a physics key). */
int rg_engine_simulates(rg_kind kind);

/* The engines' fill functions (core/gs_doc.c; the simulations' shared one, core/sim_doc.c) and
 * the simulations' own keys (core/dsmc_doc.c, core/md_doc.c). */
rg_status rg_theory_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc, rg_error *err);
/* A theory document's "distributions": the GS marginals phi_c, phi_w at the stationary a20, a02
 * on the fixed grid (the store rebuilds them from these two instead of keeping 804 numbers). */
json_t *rg_theory_distributions(double a20, double a02);
rg_status rg_simulation_fill(const rg_params *p, const rg_hooks *hooks, json_t *doc,
                             rg_error *err);
int rg_dsmc_keys(const rg_params *p, const rg_dsmc_result *res, const double *N, double from,
                 json_t *doc, double *m, double *se);
int rg_md_keys(const rg_params *p, const rg_dsmc_result *res, const double *N, double from,
               json_t *doc, double *m, double *se);

#endif
