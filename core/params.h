/* params.h — job parameters: parsing from JSON, validation, defaults, canonical form, grid.
 *
 * A job is (kind, parameters). Everything that enters a computation is in rg_params, so the
 * canonical form of rg_params (plus the engine version) identifies a result: it is the cache
 * key. `threads` and `max_seconds` are the exceptions: results are bit-identical for any thread
 * count, and a wall-time budget bounds a run, not its numbers, so both are left out of the key
 * (the table in params.c says which fields are in it). Field names are the JSON names of the API (docs/API.md). */
#ifndef RG_PARAMS_H
#define RG_PARAMS_H

#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

#include "quantity_map.h"
#include "rg_error.h"

/* The quantities of the table (quantity.h's RG_NQUANTITIES, which includes this header). */
#define RG_PQ_COUNT(id, name, symbol, meaning, flags, slot) +1
enum { RG_PARAMS_NQ = 0 RG_QUANTITY_MAP(RG_PQ_COUNT) };
#undef RG_PQ_COUNT

/* What a precision job resolves (the bits of rg_params.resolve). */
#define RG_RESOLVE_N_R 1

/* The kinds, one per row of the engine table (engine.c). RG_EXTRA_KIND: one more, for a test
 * build with an extra engine row (tests/test_toy_engine.c). */
typedef enum {
    RG_KIND_THEORY = 0,
    RG_KIND_DSMC = 1,
    RG_KIND_MD = 2,
#ifdef RG_EXTRA_KIND
    RG_EXTRA_KIND,
#endif
    RG_NKINDS
} rg_kind;
typedef enum { RG_SPACING_LOG = 0, RG_SPACING_LINEAR = 1 } rg_spacing;

typedef struct {
    rg_kind kind;
    double alpha;       /* normal restitution, [0, 1] */
    double beta;        /* tangential restitution, [-1, 1] (-1 smooth, +1 perfectly rough) */
    double kappa;       /* reduced moment of inertia 4I/(m sigma^2), [1e-3, 2/3]; default 2/5 */
    double theta0;      /* initial T_r/T_t of the two-temperature Maxwellian, > 0; default 1 */
    double collisions;  /* N_max: collisions per particle to evolve to */
    int samples;        /* points of the output grid in N, N = 0 included */
    rg_spacing spacing; /* log (default) or linear grid in N */
    /* Simulations (zero for the kinds that do not take them: the engines' rows). */
    int64_t particles;
    int replicas;
    uint64_t seed;
    int threads;         /* worker threads for the replicas; 0 = one per core; not in the key */
    double average_from; /* start N of the stationary average window; < 0 = choose automatically */
    double packing_fraction; /* MD only: φ = nπσ³/(6L³) of the periodic box */
    /* Every kind; like threads, not in the cache key (it bounds a run, not its numbers). */
    double max_seconds;  /* wall-time budget of a run; 0 = the caller's default (none locally) */
    /* Precision (simulations; all zero: a plain job of `replicas`). With a target or resolve,
     * `replicas` is the first batch and the batch quantum (docs/DESIGN.md, "Precision and
     * checkpoints"); in the key and the document only when given. */
    double target_se[RG_PARAMS_NQ]; /* absolute se asked of a stationary value (0: none),
                                     * indexed by rg_quantity */
    int resolve;                    /* RG_RESOLVE_N_R: until nothing is noise-limited */
    int max_replicas;               /* the cap on replicas (the limits' when not given) */
} rg_params;

/* Caps that refuse absurd jobs. The server may change them; rg_limits_default gives the
 * values used by `roughgas run --local` and by default in roughgasd. */
typedef struct {
    int64_t max_particles;
    int max_replicas;
    int max_threads;
    int max_samples;
    double max_collisions;     /* N_max cap for DSMC */
    double max_theory_collisions;
    double max_memory_bytes;   /* particles * replicas * bytes per particle */
    double max_work;           /* particles * replicas * collisions: binary collisions in all */
    double max_seconds;        /* the largest wall-time budget a job may ask for (max_seconds) */
} rg_limits;

void rg_limits_default(rg_limits *lim);

/* The smallest kappa and N_max a job may ask for (see params.c). */
#define RG_KAPPA_MIN 1e-3
#define RG_COLLISIONS_MIN 1e-6

/* The parameter table (params.c): one row per field a job may carry, read by validation, the
 * normalized document, the canonical form (the cache key) and the documentation. Which kinds
 * take a field, and its default for each, are in the engines' rows (engine.c). */
typedef enum {
    RG_PT_REAL, RG_PT_INT, RG_PT_CHOICE, RG_PT_REAL_OR_AUTO,
    RG_PT_SE_OBJECT, /* {"<stationary quantity>": positive number, …} */
    RG_PT_NAMES      /* ["N_r"]: what to resolve */
} rg_param_type;
typedef enum {
    RG_PC_DOUBLE, RG_PC_INT, RG_PC_INT64, RG_PC_UINT64, RG_PC_SPACING, RG_PC_KIND,
    RG_PC_TARGETS, /* double[RG_PARAMS_NQ] */
    RG_PC_RESOLVE  /* int, RG_RESOLVE_* bits */
} rg_param_ctype; /* how the value is stored in rg_params */
typedef enum {
    RG_CAP_NONE, RG_CAP_COLLISIONS, RG_CAP_THEORY_COLLISIONS, RG_CAP_SAMPLES, RG_CAP_PARTICLES,
    RG_CAP_REPLICAS, RG_CAP_THREADS, RG_CAP_SECONDS
} rg_param_cap; /* the rg_limits member that bounds a value further */

typedef struct {
    const char *name;     /* the JSON field */
    rg_param_type type;
    rg_param_ctype ctype;
    size_t offset;        /* offsetof(rg_params, …) */
    int required;
    double lo, hi;        /* the range [lo, hi] ((lo, hi] with open_lo) */
    int open_lo;
    rg_param_cap cap;     /* a cap from rg_limits … */
    rg_status over;       /* … refused with this code (RG_ETOOBIG for sizes) */
    int in_key;           /* part of the canonical form, the cache key (2: only when given, a
                           * nonzero value: the precision fields, so jobs without them keep
                           * their keys) */
    int in_doc;           /* shown in the normalized parameters of documents (2: when given) */
    const char *meaning;
} rg_param_info;

/* The table and its length. */
const rg_param_info *rg_param_table(int *n);

/* Whether a job of the kind takes the field, and its default there (0 when it does not). */
int rg_param_accepts(const rg_param_info *d, rg_kind kind);
double rg_param_default(const rg_param_info *d, rg_kind kind);

/* Validates a job body (a JSON object) and fills *out with defaults. Unknown fields, wrong
 * types, NaN/Inf, out-of-range values and sizes over `lim` are refused with err->field naming
 * the field. lim may be NULL for the defaults. */
rg_status rg_params_from_json(const json_t *body, const rg_limits *lim, rg_params *out,
                              rg_error *err);

/* Bytes a simulation job holds at most (0 for an engine without particles): particles x
 * replicas x the engine's bytes per particle, and the replicas' samples. The memory cap checks it; the Slurm executor
 * asks for it. */
double rg_params_memory_bytes(const rg_params *p);

/* The same from JSON text (malformed JSON → RG_EINVAL with field ""). */
rg_status rg_params_from_text(const char *text, size_t len, const rg_limits *lim,
                              rg_params *out, rg_error *err);

/* The normalized parameters as a JSON object (every field of the kind, defaults filled).
 * Returns a new reference, or NULL when out of memory. */
json_t *rg_params_to_json(const rg_params *p);

/* The canonical form: compact JSON, keys sorted, floats in their shortest round-trip form,
 * `threads` and `max_seconds` left out. Parsing it back gives bit-identical parameters. malloc'd; NULL on OOM. */
char *rg_params_canonical(const rg_params *p);

/* The canonical form without replicas, target_se, resolve and max_replicas: jobs with the
 * same physics key share their first replicas bit for bit (replica r depends on the seed, r and
 * the physics only). malloc'd; NULL on OOM. */
char *rg_params_physics_key(const rg_params *p);

/* 1 for a precision job: one with a target_se or a resolve. */
int rg_params_precision(const rg_params *p);

/* 1 when `doc`, a stored document of the same physics (rg_params_physics_key), meets the
 * request: every target_se reached (the document's stationary se at most the target), nothing
 * noise-limited when the request resolves N_r, and, when the request has neither, at least
 * the request's replicas. 0 otherwise (also for a document without these parts). */
int rg_precision_met(const rg_params *request, const json_t *doc);

/* "theory", "dsmc", "md"; rg_kind_from_name returns -1 for an unknown name (engine.c's table). */
const char *rg_kind_name(rg_kind kind);
int rg_kind_from_name(const char *name);
/* "\"theory\", \"dsmc\" or \"md\"" into buf, for messages. */
void rg_kind_list(char *buf, size_t size);

/* The engine version of a kind: part of the cache key; bumped whenever numbers could change. */
const char *rg_engine_version(rg_kind kind);

/* The output grid in N: fills N[0..p->samples-1] (N[0] = 0, increasing, N[last] = collisions).
 * Log spacing starts at min(0.01, collisions/10) after the initial point. */
void rg_grid_fill(const rg_params *p, double *N);

/* Writes the shortest decimal form of a finite x that strtod reads back exactly. */
void rg_format_double(double x, char *buf, size_t size);

#endif
