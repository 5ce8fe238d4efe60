/* params.c — job parameters: see params.h. */
#include "params.h"

#include "dsmc.h"
#include "engine.h"
#include "md.h"
#include "quantity.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void rg_limits_default(rg_limits *lim)
{
    lim->max_particles = 20000000;
    lim->max_replicas = 256;
    lim->max_threads = 256;
    lim->max_samples = 10000;
    lim->max_collisions = 1e6;
    lim->max_theory_collisions = 1e8;
    lim->max_memory_bytes = 8.0 * 1024 * 1024 * 1024;
    lim->max_work = 1e12;
    lim->max_seconds = 86400.0; /* a day: roughgasd --max-job-seconds */
}

/* ---------------------------------------------------------------- the parameter table */

#define P(field) offsetof(rg_params, field)

/* Every parameter a job may carry, in the order of the normalized document. A field its kind's
 * engine row (engine.c) does not list is refused, so a typo ("aplha") is an error rather than a
 * silent default. Ranges are checked first; a cap from rg_limits then refuses with `over`
 * (RG_ETOOBIG for the sizes, RG_EINVAL where the cap is the range itself). */
static const rg_param_info params[] = {
    {"kind", RG_PT_CHOICE, RG_PC_KIND, P(kind), 1, 0, 0, 0, RG_CAP_NONE, RG_OK, 1, 1,
     "the engine (engine.c's table)"},
    {"alpha", RG_PT_REAL, RG_PC_DOUBLE, P(alpha), 1, 0.0, 1.0, 0, RG_CAP_NONE, RG_OK, 1, 1,
     "normal restitution α"},
    {"beta", RG_PT_REAL, RG_PC_DOUBLE, P(beta), 1, -1.0, 1.0, 0, RG_CAP_NONE, RG_OK, 1, 1,
     "tangential restitution β (−1 smooth, +1 perfectly rough)"},
    /* κ → 0 puts all the mass at the centre: spins ~ 1/√κ overflow the estimators long before
     * it, so the range stops at 1e-3 (hollow shells are 2/3, uniform spheres 2/5). */
    {"kappa", RG_PT_REAL, RG_PC_DOUBLE, P(kappa), 0, RG_KAPPA_MIN, 2.0 / 3.0, 0, RG_CAP_NONE,
     RG_OK, 1, 1, "reduced moment of inertia κ = 4I/(mσ²)"},
    {"theta0", RG_PT_REAL, RG_PC_DOUBLE, P(theta0), 0, 0.0, 1e6, 1, RG_CAP_NONE, RG_OK, 1, 1,
     "initial temperature ratio T_r/T_t"},
    {"collisions", RG_PT_REAL, RG_PC_DOUBLE, P(collisions), 0, RG_COLLISIONS_MIN, INFINITY, 0,
     RG_CAP_COLLISIONS, RG_ETOOBIG, 1, 1, "N_max, collisions per particle to run to"},
    {"samples", RG_PT_INT, RG_PC_INT, P(samples), 0, 2, INFINITY, 0, RG_CAP_SAMPLES, RG_EINVAL,
     1, 1, "points of the output grid in N"},
    {"spacing", RG_PT_CHOICE, RG_PC_SPACING, P(spacing), 0, 0, 0, 0, RG_CAP_NONE, RG_OK, 1, 1,
     "the grid in N: \"log\" or \"linear\""},
    {"particles", RG_PT_INT, RG_PC_INT64, P(particles), 0, 2, 9.0e15, 0, RG_CAP_PARTICLES,
     RG_ETOOBIG, 1, 1, "simulated particles per replica"},
    {"replicas", RG_PT_INT, RG_PC_INT, P(replicas), 0, 1, 1e9, 0, RG_CAP_REPLICAS, RG_ETOOBIG, 1,
     1, "independent replicas (they give the error bars)"},
    {"seed", RG_PT_INT, RG_PC_UINT64, P(seed), 0, 0, 9.2e18, 0, RG_CAP_NONE, RG_OK, 1, 1,
     "the seed of every random stream"},
    /* Results are bit-identical for any thread count: not in the key. */
    {"threads", RG_PT_INT, RG_PC_INT, P(threads), 0, 0, INFINITY, 0, RG_CAP_THREADS, RG_EINVAL,
     0, 1, "worker threads for the replicas (0: one per core)"},
    {"average_from", RG_PT_REAL_OR_AUTO, RG_PC_DOUBLE, P(average_from), 0, 0.0, INFINITY, 0,
     RG_CAP_NONE, RG_OK, 1, 1, "start N of the stationary average window, or \"auto\""},
    /* The MD box: random placement succeeds well below φ = 0.3 (md.h). */
    {"packing_fraction", RG_PT_REAL, RG_PC_DOUBLE, P(packing_fraction), 0, 0.0, RG_MD_PHI_MAX, 1,
     RG_CAP_NONE, RG_OK, 1, 1, "MD: the packing fraction φ of the periodic box"},
    /* Bounds a run, not its numbers: not in the key, nor in the document. */
    {"max_seconds", RG_PT_REAL, RG_PC_DOUBLE, P(max_seconds), 0, 0.0, INFINITY, 1,
     RG_CAP_SECONDS, RG_EINVAL, 0, 0, "wall-time budget of the run, s"},
    /* Precision: in the key and the document only when given, so plain jobs keep theirs. */
    {"target_se", RG_PT_SE_OBJECT, RG_PC_TARGETS, P(target_se), 0, 0.0, INFINITY, 1,
     RG_CAP_NONE, RG_OK, 2, 2,
     "absolute standard errors asked of stationary values, {\"a02\": 0.01, …}: replicas are "
     "added in batches of `replicas` until they are reached"},
    {"resolve", RG_PT_NAMES, RG_PC_RESOLVE, P(resolve), 0, 0, 0, 0, RG_CAP_NONE, RG_OK, 2, 2,
     "[\"N_r\"]: replicas are added until no relaxation period is noise-limited"},
    {"max_replicas", RG_PT_INT, RG_PC_INT, P(max_replicas), 0, 1, 1e9, 0, RG_CAP_REPLICAS,
     RG_ETOOBIG, 2, 2, "the cap on replicas of a precision job (default: the server's cap)"},
};

_Static_assert((int)RG_PARAMS_NQ == (int)RG_NQUANTITIES,
               "rg_params.target_se has a slot per quantity");

#define NPARAMS ((int)(sizeof params / sizeof params[0]))

const rg_param_info *rg_param_table(int *n)
{
    *n = NPARAMS;
    return params;
}

static const rg_param_info *find_param(const char *name)
{
    for (int i = 0; i < NPARAMS; i++)
        if (strcmp(params[i].name, name) == 0)
            return &params[i];
    return NULL;
}

int rg_param_accepts(const rg_param_info *d, rg_kind kind)
{
    const rg_engine *e = rg_engine_of(kind);
    return e && rg_engine_param_named(e, d->name) != NULL;
}

double rg_param_default(const rg_param_info *d, rg_kind kind)
{
    const rg_engine *e = rg_engine_of(kind);
    const rg_engine_param *q = e ? rg_engine_param_named(e, d->name) : NULL;
    return q ? q->def : 0.0;
}


/* The value of a row in *p as a double, and back. */
static double get_value(const rg_params *p, const rg_param_info *d)
{
    const char *at = (const char *)p + d->offset;
    switch (d->ctype) {
    case RG_PC_DOUBLE: return *(const double *)at;
    case RG_PC_INT: return *(const int *)at;
    case RG_PC_INT64: return (double)*(const int64_t *)at;
    case RG_PC_UINT64: return (double)*(const uint64_t *)at;
    case RG_PC_SPACING: return *(const rg_spacing *)at;
    case RG_PC_KIND: return *(const rg_kind *)at;
    case RG_PC_TARGETS: {
        int n = 0; /* how many targets: nonzero when given */
        for (int q = 0; q < RG_NQUANTITIES; q++)
            n += p->target_se[q] > 0;
        return n;
    }
    case RG_PC_RESOLVE: return p->resolve;
    }
    return NAN;
}

static void set_value(rg_params *p, const rg_param_info *d, double x, int64_t i)
{
    char *at = (char *)p + d->offset;
    switch (d->ctype) {
    case RG_PC_DOUBLE: *(double *)at = x; break;
    case RG_PC_INT: *(int *)at = (int)i; break;
    case RG_PC_INT64: *(int64_t *)at = i; break;
    case RG_PC_UINT64: *(uint64_t *)at = (uint64_t)i; break;
    case RG_PC_SPACING: *(rg_spacing *)at = (rg_spacing)i; break;
    case RG_PC_KIND: *(rg_kind *)at = (rg_kind)i; break;
    case RG_PC_TARGETS: break; /* (read by read_targets; zero when absent) */
    case RG_PC_RESOLVE: *(int *)at = (int)i; break;
    }
}

/* Whether a row is in the key / the document of p (2: only when given). */
static int shown(const rg_params *p, const rg_param_info *d, int flag)
{
    return flag == 1 || (flag == 2 && get_value(p, d) != 0);
}

/* target_se: {"<stationary quantity the kind gives>": positive finite number, …}. */
static rg_status read_targets(const rg_param_info *d, const json_t *v, rg_kind kind,
                              rg_params *p, rg_error *err)
{
    char field[64];
    if (!json_is_object(v) || json_object_size(v) == 0)
        return rg_fail(err, RG_EINVAL, d->name,
                       "%s must be an object of stationary quantities and standard errors, "
                       "{\"a02\": 0.01}", d->name);
    const char *key;
    const json_t *x;
    json_object_foreach((json_t *)v, key, x) {
        snprintf(field, sizeof field, "%s.%.40s", d->name, key);
        int q = rg_quantity_from_name(key);
        if (q < 0 || !(rg_quantities[q].flags & (RG_QF_STATE | RG_QF_MOMENT)) ||
            !rg_engine_gives(rg_engine_of(kind), (rg_quantity)q)) {
            char list[160];
            rg_quantity_list(RG_QF_STATE, list, sizeof list);
            return rg_fail(err, RG_EINVAL, field,
                           "%s: \"%s\" is no stationary quantity of a %s job (%s, or a moment)",
                           d->name, key, rg_kind_name(kind), list);
        }
        double t = json_is_number(x) ? json_number_value(x) : NAN;
        if (!(t > 0.0 && isfinite(t)))
            return rg_fail(err, RG_EINVAL, field, "%s must be a positive number", field);
        p->target_se[q] = t;
    }
    return RG_OK;
}

/* resolve: a non-empty array of "N_r". */
static rg_status read_resolve(const rg_param_info *d, const json_t *v, rg_params *p,
                              rg_error *err)
{
    if (!json_is_array(v) || json_array_size(v) == 0)
        return rg_fail(err, RG_EINVAL, d->name, "%s must be a list of what to resolve, [\"N_r\"]",
                       d->name);
    size_t i;
    const json_t *x;
    json_array_foreach(v, i, x) {
        if (!json_is_string(x) || strcmp(json_string_value(x), "N_r") != 0)
            return rg_fail(err, RG_EINVAL, d->name, "%s knows only \"N_r\"", d->name);
        p->resolve |= RG_RESOLVE_N_R;
    }
    return RG_OK;
}

/* The cap a row's rg_limits member sets for a kind (INFINITY: none): the engine's own cap of
 * the field when it names one, else the table's. */
static double cap_of(const rg_param_info *d, rg_kind kind, const rg_limits *lim)
{
    const rg_engine *e = rg_engine_of(kind);
    const rg_engine_param *q = e ? rg_engine_param_named(e, d->name) : NULL;
    switch (q && q->cap != RG_CAP_NONE ? q->cap : d->cap) {
    case RG_CAP_NONE: return INFINITY;
    case RG_CAP_COLLISIONS: return lim->max_collisions;
    case RG_CAP_THEORY_COLLISIONS: return lim->max_theory_collisions;
    case RG_CAP_SAMPLES: return lim->max_samples;
    case RG_CAP_PARTICLES: return (double)lim->max_particles;
    case RG_CAP_REPLICAS: return lim->max_replicas;
    case RG_CAP_THREADS: return lim->max_threads;
    case RG_CAP_SECONDS: return lim->max_seconds;
    }
    return INFINITY;
}

/* x for a message: "%.15g" where that reads back exactly (86400, not 8.64e+04), else the
 * shortest exact form (0.6666666666666666). */
static void readable(double x, char *buf, size_t size)
{
    snprintf(buf, size, "%.15g", x);
    if (strtod(buf, NULL) != x)
        rg_format_double(x, buf, size);
}

static rg_status range_error(const char *key, double x, double lo, double hi, int open_lo,
                             rg_error *err)
{
    char l[32], h[32], v[32];
    readable(lo, l, sizeof l);
    readable(hi, h, sizeof h);
    readable(x, v, sizeof v);
    if (!isfinite(hi))
        return rg_fail(err, RG_EINVAL, key, "%s must be %s %s, got %s", key,
                       open_lo ? "above" : "at least", l, v);
    return rg_fail(err, RG_EINVAL, key, "%s must be in %s%s, %s], got %s", key, open_lo ? "(" : "[",
                   l, h, v);
}

/* Reads row d from v (present) into *p: type, finiteness, range, cap. */
static rg_status read_param(const rg_param_info *d, const json_t *v, rg_kind kind,
                            const rg_limits *lim, rg_params *p, rg_error *err)
{
    const char *key = d->name;
    if (d->type == RG_PT_SE_OBJECT)
        return read_targets(d, v, kind, p, err);
    if (d->type == RG_PT_NAMES)
        return read_resolve(d, v, p, err);
    if (d->type == RG_PT_CHOICE) {
        const char *s = json_string_value(v);
        if (d->ctype == RG_PC_SPACING) {
            if (s && strcmp(s, "log") == 0)
                set_value(p, d, 0, RG_SPACING_LOG);
            else if (s && strcmp(s, "linear") == 0)
                set_value(p, d, 0, RG_SPACING_LINEAR);
            else
                return rg_fail(err, RG_EINVAL, key, "%s must be \"log\" or \"linear\"", key);
        }
        return RG_OK; /* (the kind was read first) */
    }
    if (d->type == RG_PT_REAL_OR_AUTO && json_is_string(v) &&
        strcmp(json_string_value(v), "auto") == 0) {
        set_value(p, d, -1.0, 0);
        return RG_OK;
    }
    if (!json_is_number(v))
        return rg_fail(err, RG_EINVAL, key, "%s must be %s", key,
                       d->type == RG_PT_INT ? "an integer"
                       : d->type == RG_PT_REAL_OR_AUTO ? "\"auto\" or a number"
                                                       : "a number");
    double cap = cap_of(d, kind, lim);
    if (d->type == RG_PT_INT) {
        double x = json_is_integer(v) ? (double)json_integer_value(v) : json_real_value(v);
        if (!isfinite(x) || x != floor(x))
            return rg_fail(err, RG_EINVAL, key, "%s must be an integer", key);
        double hi = d->over == RG_EINVAL && cap < d->hi ? cap : d->hi;
        if (x < d->lo || x > hi) {
            if (json_is_integer(v))
                return rg_fail(err, RG_EINVAL, key, "%s must be in [%.17g, %.17g], got %lld", key,
                               d->lo, hi, (long long)json_integer_value(v));
            return rg_fail(err, RG_EINVAL, key, "%s must be in [%.17g, %.17g], got %.17g", key,
                           d->lo, hi, x);
        }
        int64_t i = json_is_integer(v) ? (int64_t)json_integer_value(v) : (int64_t)x;
        if (x > cap)
            return rg_fail(err, d->over, key, "%s must be at most %.17g, got %lld", key, cap,
                           (long long)i);
        set_value(p, d, x, i);
        return RG_OK;
    }
    double x = json_number_value(v);
    if (!isfinite(x))
        return rg_fail(err, RG_EINVAL, key, "%s must be finite", key);
    x += 0.0; /* -0 becomes +0: one value, one cache key */
    double hi = d->over == RG_EINVAL && cap < d->hi ? cap : d->hi;
    if (x < d->lo || x > hi || (d->open_lo && x == d->lo))
        return range_error(key, x, d->lo, hi, d->open_lo, err);
    if (x > cap)
        return rg_fail(err, d->over, key, "%s must be at most %.17g, got %.17g", key, cap, x);
    set_value(p, d, x, 0);
    return RG_OK;
}

#define TRY(expr)                                                                                  \
    do {                                                                                           \
        rg_status s_ = (expr);                                                                     \
        if (s_ != RG_OK)                                                                           \
            return s_;                                                                             \
    } while (0)

double rg_params_memory_bytes(const rg_params *p)
{
    const rg_engine *e = rg_engine_of(p->kind);
    if (e == NULL || e->replicas == NULL)
        return 0.0;
    /* The particles of the replicas running at once (at most all of them) and every
     * replica's samples, kept until the replicas are combined. */
    double per = e->bytes_per_particle;
    if (rg_params_precision(p)) /* (a batch at once, every replica's samples) */
        return (double)p->replicas * (double)p->particles * per +
               (double)p->max_replicas * (double)p->samples * RG_DSMC_BYTES_PER_SAMPLE;
    return (double)p->replicas *
           ((double)p->particles * per + (double)p->samples * RG_DSMC_BYTES_PER_SAMPLE);
}

rg_status rg_params_from_json(const json_t *body, const rg_limits *lim, rg_params *out,
                              rg_error *err)
{
    rg_limits deflim;
    if (lim == NULL) {
        rg_limits_default(&deflim);
        lim = &deflim;
    }
    if (!json_is_object(body))
        return rg_fail(err, RG_EINVAL, "", "the job must be a JSON object");

    char kinds[64];
    rg_kind_list(kinds, sizeof kinds);
    const json_t *jk = json_object_get(body, "kind");
    if (jk == NULL)
        return rg_fail(err, RG_EINVAL, "kind", "kind is required (%s)", kinds);
    if (!json_is_string(jk))
        return rg_fail(err, RG_EINVAL, "kind", "kind must be a string");
    int kind = rg_kind_from_name(json_string_value(jk));
    if (kind < 0)
        return rg_fail(err, RG_EINVAL, "kind", "unknown kind \"%s\" (%s)", json_string_value(jk),
                       kinds);

    const char *key;
    const json_t *val;
    json_object_foreach((json_t *)body, key, val) {
        const rg_param_info *d = find_param(key);
        if (d == NULL || !rg_param_accepts(d, (rg_kind)kind))
            return rg_fail(err, RG_EINVAL, key, "unknown field \"%s\" for a %s job", key,
                           rg_kind_name((rg_kind)kind));
    }

    rg_params p;
    memset(&p, 0, sizeof p);
    p.kind = (rg_kind)kind;
    for (int i = 0; i < NPARAMS; i++) {
        const rg_param_info *d = &params[i];
        if (d->ctype == RG_PC_KIND)
            continue;
        double def = rg_param_default(d, p.kind);
        set_value(&p, d, def, (int64_t)def);
        if (!rg_param_accepts(d, p.kind))
            continue;
        const json_t *v = json_object_get(body, d->name);
        if (v == NULL) {
            if (d->required)
                return rg_fail(err, RG_EINVAL, d->name, "%s is required", d->name);
            continue;
        }
        TRY(read_param(d, v, p.kind, lim, &p, err));
    }

    /* Rules across fields, for the simulations. */
    if (rg_engine_of(p.kind)->replicas != NULL) {
        if (rg_params_precision(&p) && p.max_replicas == 0)
            p.max_replicas = lim->max_replicas;
        if (p.max_replicas != 0 && !rg_params_precision(&p))
            return rg_fail(err, RG_EINVAL, "max_replicas",
                           "max_replicas caps a precision job: give target_se or resolve too");
        if (p.max_replicas != 0 && p.max_replicas < p.replicas)
            return rg_fail(err, RG_EINVAL, "max_replicas",
                           "max_replicas must be at least replicas (the first batch), %d",
                           p.replicas);
        /* The particles of the replicas running at once (at most all of them) and every
         * replica's samples, kept until the replicas are combined. */
        double mem = rg_params_memory_bytes(&p);
        if (mem > lim->max_memory_bytes)
            return rg_fail(err, RG_ETOOBIG, "particles",
                           "particles x replicas (and samples) need %.3g GiB, over the cap of "
                           "%.3g GiB",
                           mem / 1073741824.0, lim->max_memory_bytes / 1073741824.0);
        double work = (double)p.particles *
                      (double)(p.max_replicas ? p.max_replicas : p.replicas) * p.collisions;
        if (work > lim->max_work)
            return rg_fail(err, RG_ETOOBIG, "collisions",
                           "particles x replicas x collisions = %.3g binary collisions, over the "
                           "cap of %.3g",
                           work, lim->max_work);
        if (p.average_from >= p.collisions)
            return rg_fail(err, RG_EINVAL, "average_from",
                           "average_from must be \"auto\" or in [0, collisions), got %.17g",
                           p.average_from);
    }
    *out = p;
    return RG_OK;
}

rg_status rg_params_from_text(const char *text, size_t len, const rg_limits *lim,
                              rg_params *out, rg_error *err)
{
    json_error_t jerr;
    json_t *body = json_loadb(text, len, JSON_REJECT_DUPLICATES, &jerr);
    if (body == NULL)
        return rg_fail(err, RG_EINVAL, "", "malformed JSON at line %d column %d: %s", jerr.line,
                       jerr.column, jerr.text);
    rg_status s = rg_params_from_json(body, lim, out, err);
    json_decref(body);
    return s;
}

/* A row's value as JSON (the document's form). */
static json_t *value_json(const rg_params *p, const rg_param_info *d)
{
    double x = get_value(p, d);
    switch (d->ctype) {
    case RG_PC_KIND: return json_string(rg_kind_name(p->kind));
    case RG_PC_SPACING: return json_string(p->spacing == RG_SPACING_LINEAR ? "linear" : "log");
    case RG_PC_INT: return json_integer((json_int_t)x);
    case RG_PC_INT64: return json_integer((json_int_t)p->particles);
    case RG_PC_UINT64: return json_integer((json_int_t)p->seed);
    case RG_PC_DOUBLE:
        return d->type == RG_PT_REAL_OR_AUTO && x < 0.0 ? json_string("auto") : json_real(x);
    case RG_PC_TARGETS: {
        json_t *o = json_object();
        for (int q = 0; q < RG_NQUANTITIES && o; q++)
            if (p->target_se[q] > 0 && json_object_set_new(o, rg_quantity_name((rg_quantity)q),
                                                           json_real(p->target_se[q]))) {
                json_decref(o);
                o = NULL;
            }
        return o;
    }
    case RG_PC_RESOLVE: return json_pack("[s]", "N_r");
    }
    return json_null();
}

json_t *rg_params_to_json(const rg_params *p)
{
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    for (int i = 0; i < NPARAMS; i++)
        if (shown(p, &params[i], params[i].in_doc) && rg_param_accepts(&params[i], p->kind) &&
            json_object_set_new(o, params[i].name, value_json(p, &params[i]))) {
            json_decref(o);
            return NULL;
        }
    return o;
}

void rg_format_double(double x, char *buf, size_t size)
{
    for (int prec = 1; prec <= 17; prec++) {
        snprintf(buf, size, "%.*g", prec, x);
        if (strtod(buf, NULL) == x)
            break;
    }
}

/* target_se's canonical text: its names sorted, each value in its shortest round-trip form. */
static void canonical_targets(const rg_params *p, char *buf, size_t size)
{
    int idx[RG_NQUANTITIES], n = 0;
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if (p->target_se[q] > 0) {
            int k = n++;
            while (k > 0 && strcmp(rg_quantity_name((rg_quantity)idx[k - 1]),
                                   rg_quantity_name((rg_quantity)q)) > 0) {
                idx[k] = idx[k - 1];
                k--;
            }
            idx[k] = q;
        }
    size_t len = (size_t)snprintf(buf, size, "{");
    for (int k = 0; k < n && len < size; k++) {
        char v[32];
        rg_format_double(p->target_se[idx[k]], v, sizeof v);
        len += (size_t)snprintf(buf + len, size - len, "%s\"%s\":%s", k ? "," : "",
                                rg_quantity_name((rg_quantity)idx[k]), v);
    }
    if (len < size)
        snprintf(buf + len, size - len, "}");
}

/* The canonical text of a row's value: shortest round-trip reals, integers, quoted strings. */
static void canonical_value(const rg_params *p, const rg_param_info *d, char *buf, size_t size)
{
    double x = get_value(p, d);
    switch (d->ctype) {
    case RG_PC_KIND: snprintf(buf, size, "\"%s\"", rg_kind_name(p->kind)); return;
    case RG_PC_SPACING:
        snprintf(buf, size, "\"%s\"", p->spacing == RG_SPACING_LINEAR ? "linear" : "log");
        return;
    case RG_PC_INT: snprintf(buf, size, "%d", (int)x); return;
    case RG_PC_INT64: snprintf(buf, size, "%lld", (long long)p->particles); return;
    case RG_PC_UINT64: snprintf(buf, size, "%llu", (unsigned long long)p->seed); return;
    case RG_PC_DOUBLE:
        if (d->type == RG_PT_REAL_OR_AUTO && x < 0.0)
            snprintf(buf, size, "\"auto\"");
        else
            rg_format_double(x, buf, size);
        return;
    case RG_PC_TARGETS: canonical_targets(p, buf, size); return;
    case RG_PC_RESOLVE: snprintf(buf, size, "[\"N_r\"]"); return;
    }
}

/* The rows that say how much to run, not what: left out of the physics key. */
static int sizes_only(const rg_param_info *d)
{
    return d->offset == P(replicas) || d->offset == P(target_se) || d->offset == P(resolve) ||
           d->offset == P(max_replicas);
}

/* The canonical form, without the sizes when `physics`. */
static char *canonical(const rg_params *p, int physics)
{
    /* The key rows of the kind, in sorted order of their names. */
    int idx[NPARAMS], n = 0;
    for (int i = 0; i < NPARAMS; i++)
        if (shown(p, &params[i], params[i].in_key) && rg_param_accepts(&params[i], p->kind) &&
            !(physics && sizes_only(&params[i]))) {
            int k = n++;
            while (k > 0 && strcmp(params[idx[k - 1]].name, params[i].name) > 0) {
                idx[k] = idx[k - 1];
                k--;
            }
            idx[k] = i;
        }
    size_t size = 1024, len = 1;
    char *buf = malloc(size);
    if (buf == NULL)
        return NULL;
    buf[0] = '{';
    for (int k = 0; k < n; k++) {
        char val[512];
        canonical_value(p, &params[idx[k]], val, sizeof val);
        int w = snprintf(buf + len, size - len, "%s\"%s\":%s", k ? "," : "", params[idx[k]].name,
                         val);
        if (w < 0 || (size_t)w >= size - len) {
            free(buf);
            return NULL;
        }
        len += (size_t)w;
    }
    if (len + 2 > size) {
        free(buf);
        return NULL;
    }
    buf[len++] = '}';
    buf[len] = '\0';
    return buf;
}

char *rg_params_canonical(const rg_params *p)
{
    return canonical(p, 0);
}

char *rg_params_physics_key(const rg_params *p)
{
    return canonical(p, 1);
}

int rg_params_precision(const rg_params *p)
{
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if (p->target_se[q] > 0)
            return 1;
    return p->resolve != 0;
}

/* The stationary se of quantity q in a document (the state's or the moments'), NaN if none. */
static double doc_se(const json_t *doc, rg_quantity q)
{
    const json_t *se = json_object_get(doc, "stationary_se");
    const json_t *x = json_object_get(se, rg_quantity_name(q));
    if (x == NULL)
        x = json_object_get(json_object_get(json_object_get(doc, "moments"), "stationary_se"),
                            rg_quantity_name(q));
    return json_is_number(x) ? json_number_value(x) : NAN;
}

int rg_precision_met(const rg_params *request, const json_t *doc)
{
    if (!json_is_object(doc))
        return 0;
    int targets = 0;
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if (request->target_se[q] > 0) {
            targets = 1;
            if (!(doc_se(doc, (rg_quantity)q) <= request->target_se[q]))
                return 0;
        }
    if (request->resolve & RG_RESOLVE_N_R) {
        const json_t *lim = json_object_get(json_object_get(doc, "relaxation"), "noise_limited");
        if (!json_is_array(lim) || json_array_size(lim) != 0)
            return 0;
    }
    if (targets || request->resolve)
        return 1;
    const json_t *pr = json_object_get(json_object_get(doc, "precision"), "replicas");
    if (pr == NULL)
        pr = json_object_get(json_object_get(doc, "params"), "replicas");
    return json_is_integer(pr) && json_integer_value(pr) >= request->replicas;
}

void rg_grid_fill(const rg_params *p, double *N)
{
    int n = p->samples;
    N[0] = 0.0;
    if (p->spacing == RG_SPACING_LINEAR) {
        for (int i = 1; i < n; i++)
            N[i] = p->collisions * (double)i / (double)(n - 1);
    } else {
        double lo = fmin(0.01, p->collisions / 10.0);
        double r = log(p->collisions / lo);
        for (int i = 1; i < n; i++)
            N[i] = n == 2 ? p->collisions : lo * exp(r * (double)(i - 1) / (double)(n - 2));
    }
    N[n - 1] = p->collisions; /* exact end point, free of rounding */
}
