/* engine.c — the engine table: see engine.h. */
#include "engine.h"

#include <string.h>

#include "buf.h"
#include "dsmc.h"
#include "md.h"
#ifdef RG_EXTRA_ENGINE_H
#include RG_EXTRA_ENGINE_H /* a test build's extra row, RG_EXTRA_ENGINE_ROW (test_toy_engine.c) */
#endif

/* The parameters every kind takes (defaults: N_max, grid points), and those of every simulation
 * (particles, replicas; seed 1, threads 0 = one per core, the window chosen automatically; no
 * precision fields). */
#define RG_EVERY_KIND(collisions, samples)                                                         \
    {"kind", 0, RG_CAP_NONE}, {"alpha", 0, RG_CAP_NONE}, {"beta", 0, RG_CAP_NONE},                \
        {"kappa", 0.4, RG_CAP_NONE}, {"theta0", 1.0, RG_CAP_NONE},                                 \
        {"collisions", collisions, RG_CAP_NONE}, {"samples", samples, RG_CAP_NONE},                \
        {"spacing", RG_SPACING_LOG, RG_CAP_NONE}, {"max_seconds", 0.0, RG_CAP_NONE}
#define RG_EVERY_SIMULATION(particles, replicas)                                                   \
    {"particles", particles, RG_CAP_NONE}, {"replicas", replicas, RG_CAP_NONE},                    \
        {"seed", 1, RG_CAP_NONE}, {"threads", 0, RG_CAP_NONE}, {"average_from", -1.0, RG_CAP_NONE}, \
        {"target_se", 0, RG_CAP_NONE}, {"resolve", 0, RG_CAP_NONE}, {"max_replicas", 0, RG_CAP_NONE}

static const rg_engine_param theory_params[] = {
    RG_EVERY_KIND(1000.0, 200),
    /* The ODEs run far beyond a simulation's N: their own cap. */
    {"collisions", 1000.0, RG_CAP_THEORY_COLLISIONS},
    {NULL, 0, RG_CAP_NONE}};
static const rg_engine_param dsmc_params[] = {
    RG_EVERY_KIND(100.0, 100), RG_EVERY_SIMULATION(100000, 4), {NULL, 0, RG_CAP_NONE}};
static const rg_engine_param md_params[] = {
    RG_EVERY_KIND(50.0, 100), RG_EVERY_SIMULATION(10000, 4),
    {"packing_fraction", 0.01, RG_CAP_NONE}, {NULL, 0, RG_CAP_NONE}};

/* The quantities: the state and τ (every kind), those of every simulation. */
#define RG_Q_STATE_TAU                                                                             \
    (RG_QBIT(THETA) | RG_QBIT(A20) | RG_QBIT(A02) | RG_QBIT(A11) | RG_QBIT(A00_1) | RG_QBIT(TAU))
#define RG_Q_SIMULATION                                                                            \
    (RG_Q_STATE_TAU | RG_QBIT(T_T) | RG_QBIT(T_R) | RG_QBIT(LN_T_T) | RG_QBIT(LN_T_R) |            \
     RG_QBIT(C6) | RG_QBIT(W6) | RG_QBIT(C8) | RG_QBIT(W8))

/* The nominal rates are one core of a 2020s server, measured by bench/: a GS job in well under
 * 0.1 s, DSMC ~4e6 and MD ~1e5 binary collisions per second on the portable paths. */
static const rg_engine engines[] = {
    {.kind = RG_KIND_THEORY, .name = "theory", .version = "theory-1", .params = theory_params,
     .quantities = RG_Q_STATE_TAU | RG_QBIT(LN_THETA), .fill = rg_theory_fill,
     .seconds_per_job = 0.1, .stored_bytes_per_job = 4e3, .stored_bytes_per_sample = 70.0},
    {.kind = RG_KIND_DSMC, .name = "dsmc", .version = "dsmc-5", .params = dsmc_params,
     .quantities = RG_Q_SIMULATION | RG_QBIT(ACCEPTANCE), .fill = rg_simulation_fill,
     .seconds_per_job = 0.1, .seconds_per_collision = 1.0 / 4e6,
     .bytes_per_particle = RG_DSMC_BYTES_PER_PARTICLE, .replicas = &rg_dsmc_replicas,
     .keys = rg_dsmc_keys, .stored_bytes_per_job = 12e3, .stored_bytes_per_sample = 700.0},
    {.kind = RG_KIND_MD, .name = "md", .version = "md-1", .params = md_params,
     .quantities = RG_Q_SIMULATION | RG_QBIT(FLOW_EXCESS) | RG_QBIT(DENSITY_VARIANCE),
     .fill = rg_simulation_fill, .seconds_per_job = 0.1, .seconds_per_collision = 1.0 / 1e5,
     .bytes_per_particle = RG_MD_BYTES_PER_PARTICLE, .replicas = &rg_md_replicas,
     .keys = rg_md_keys, .stored_bytes_per_job = 16e3, .stored_bytes_per_sample = 1000.0},
#ifdef RG_EXTRA_ENGINE_ROW
    RG_EXTRA_ENGINE_ROW,
#endif
};

#define NENGINES (sizeof engines / sizeof engines[0])
_Static_assert(NENGINES == RG_NKINDS, "one engine row per kind");

const rg_engine *rg_engine_of(rg_kind kind)
{
    for (size_t i = 0; i < NENGINES; i++)
        if (engines[i].kind == kind)
            return &engines[i];
    return NULL;
}

const rg_engine *rg_engine_named(const char *name)
{
    for (size_t i = 0; i < NENGINES; i++)
        if (strcmp(engines[i].name, name) == 0)
            return &engines[i];
    return NULL;
}

const rg_engine_param *rg_engine_param_named(const rg_engine *e, const char *name)
{
    /* The last entry of a name wins: a row may restate a shared entry with its own cap. */
    const rg_engine_param *found = NULL;
    for (const rg_engine_param *q = e->params; q->name; q++)
        if (strcmp(q->name, name) == 0)
            found = q;
    return found;
}

double rg_engine_cost_seconds(const rg_params *p)
{
    const rg_engine *e = rg_engine_of(p->kind);
    if (e == NULL)
        return 0.0;
    /* (particles is 0 for a kind without particles) */
    double binary = 0.5 * (double)p->particles * (double)p->replicas * p->collisions;
    return e->seconds_per_job + binary * e->seconds_per_collision;
}

double rg_engine_stored_bytes(const rg_params *p)
{
    const rg_engine *e = rg_engine_of(p->kind);
    if (e == NULL)
        return 0.0;
    return e->stored_bytes_per_job + e->stored_bytes_per_sample * (p->samples > 0 ? p->samples : 0);
}

int rg_engine_simulates(rg_kind kind)
{
    const rg_engine *e = rg_engine_of(kind);
    return e != NULL && e->replicas != NULL;
}

static const char *engine_name(int i)
{
    return engines[i].name;
}

void rg_kind_list(char *buf, size_t size)
{
    rg_name_list(buf, size, (int)NENGINES, engine_name, "\"");
}

const char *rg_kind_name(rg_kind kind)
{
    const rg_engine *e = rg_engine_of(kind);
    return e ? e->name : "unknown";
}

int rg_kind_from_name(const char *name)
{
    const rg_engine *e = rg_engine_named(name);
    return e ? (int)e->kind : -1;
}

const char *rg_engine_version(rg_kind kind)
{
    const rg_engine *e = rg_engine_of(kind);
    return e ? e->version : "unknown";
}
