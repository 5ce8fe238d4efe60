/* toy_engine.h — a toy engine that exists only in the test build of test_toy_engine: what a new
 * engine takes is its own files (here tests/toy_engine.c: its replicas and its document keys)
 * and one row of the engine table, this RG_EXTRA_ENGINE_ROW (docs/DESIGN.md, "Adding an
 * engine"). The kind RG_KIND_TOY is RG_EXTRA_KIND of params.h (CMakeLists.txt sets both). */
#ifndef RG_TOY_ENGINE_H
#define RG_TOY_ENGINE_H

#include "engine.h"

/* The toy "gas": every replica follows Haff's law T_t = exp(−ε N), ε = (1 − α²)/3, with
 * Maxwellian cumulants (all zero) and T_r = θ0 T_t, computed rather than simulated, through
 * the shared runner and statistics. 16 bytes a particle, for the memory cap. */
extern const rg_replica_ops toy_replicas;
extern const rg_engine_param toy_params[];
int toy_keys(const rg_params *p, const rg_dsmc_result *res, const double *N, double from,
             json_t *doc, double *m, double *se);

#define RG_EXTRA_ENGINE_ROW                                                                        \
    {.kind = RG_KIND_TOY, .name = "toy", .version = "toy-1", .params = toy_params,               \
     .quantities = RG_QBIT(THETA) | RG_QBIT(A20) | RG_QBIT(A02) | RG_QBIT(A11) | RG_QBIT(A00_1) |  \
                   RG_QBIT(TAU) | RG_QBIT(T_T) | RG_QBIT(T_R) | RG_QBIT(LN_T_T) | RG_QBIT(LN_T_R), \
     .fill = rg_simulation_fill, .seconds_per_job = 0.01, .seconds_per_collision = 1e-9,        \
     .bytes_per_particle = 16.0, .replicas = &toy_replicas, .keys = toy_keys}

#endif
