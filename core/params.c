/* params.c — job parameters: see params.h. */
#include "params.h"

#include <math.h>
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

const char *rg_kind_name(rg_kind kind)
{
    return kind == RG_KIND_DSMC ? "dsmc" : "theory";
}

int rg_kind_from_name(const char *name)
{
    if (strcmp(name, "theory") == 0)
        return RG_KIND_THEORY;
    if (strcmp(name, "dsmc") == 0)
        return RG_KIND_DSMC;
    return -1;
}

const char *rg_engine_version(rg_kind kind)
{
    return kind == RG_KIND_DSMC ? "dsmc-5" : "theory-1";
}

/* The fields a body may hold, per kind. A field not listed for the job's kind is refused, so a
 * typo ("aplha") is an error rather than a silent default. */
static const char *const theory_fields[] = {"kind", "alpha", "beta", "kappa", "theta0",
                                            "collisions", "samples", "spacing", "max_seconds",
                                            NULL};
static const char *const dsmc_fields[] = {"kind", "alpha", "beta", "kappa", "theta0",
                                          "collisions", "samples", "spacing", "particles",
                                          "replicas", "seed", "threads", "average_from",
                                          "max_seconds", NULL};

static int field_allowed(const char *const *fields, const char *key)
{
    for (; *fields; fields++)
        if (strcmp(*fields, key) == 0)
            return 1;
    return 0;
}

/* Reads a finite number into *x; absent keeps the default, and required makes absence an error. */
static rg_status get_real(const json_t *body, const char *key, int required, double *x,
                          rg_error *err)
{
    const json_t *v = json_object_get(body, key);
    if (v == NULL) {
        if (required)
            return rg_fail(err, RG_EINVAL, key, "%s is required", key);
        return RG_OK;
    }
    if (!json_is_number(v))
        return rg_fail(err, RG_EINVAL, key, "%s must be a number", key);
    double d = json_number_value(v);
    if (!isfinite(d))
        return rg_fail(err, RG_EINVAL, key, "%s must be finite", key);
    *x = d + 0.0; /* -0 becomes +0: one value, one cache key */
    return RG_OK;
}

/* Reads an integer in [lo, hi]; an integral real (1e5) is accepted. */
static rg_status get_int(const json_t *body, const char *key, double lo, double hi, int64_t *x,
                         rg_error *err)
{
    const json_t *v = json_object_get(body, key);
    if (v == NULL)
        return RG_OK;
    if (!json_is_number(v))
        return rg_fail(err, RG_EINVAL, key, "%s must be an integer", key);
    if (json_is_integer(v)) {
        json_int_t i = json_integer_value(v);
        if ((double)i < lo || (double)i > hi)
            return rg_fail(err, RG_EINVAL, key, "%s must be in [%.17g, %.17g], got %lld", key, lo,
                           hi, (long long)i);
        *x = (int64_t)i;
        return RG_OK;
    }
    double d = json_real_value(v);
    if (!isfinite(d) || d != floor(d))
        return rg_fail(err, RG_EINVAL, key, "%s must be an integer", key);
    if (d < lo || d > hi)
        return rg_fail(err, RG_EINVAL, key, "%s must be in [%.17g, %.17g], got %.17g", key, lo,
                       hi, d);
    *x = (int64_t)d;
    return RG_OK;
}

static rg_status check_range(const char *key, double x, double lo, double hi, int open_lo,
                             rg_error *err)
{
    if (x < lo || x > hi || (open_lo && x == lo)) {
        char l[32], h[32], v[32];
        rg_format_double(lo, l, sizeof l);
        rg_format_double(hi, h, sizeof h);
        rg_format_double(x, v, sizeof v);
        return rg_fail(err, RG_EINVAL, key, "%s must be in %s%s, %s], got %s", key,
                       open_lo ? "(" : "[", l, h, v);
    }
    return RG_OK;
}

#define TRY(expr)                                                                                  \
    do {                                                                                           \
        rg_status s_ = (expr);                                                                     \
        if (s_ != RG_OK)                                                                           \
            return s_;                                                                             \
    } while (0)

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

    const json_t *jk = json_object_get(body, "kind");
    if (jk == NULL)
        return rg_fail(err, RG_EINVAL, "kind", "kind is required (\"theory\" or \"dsmc\")");
    if (!json_is_string(jk))
        return rg_fail(err, RG_EINVAL, "kind", "kind must be a string");
    int kind = rg_kind_from_name(json_string_value(jk));
    if (kind < 0)
        return rg_fail(err, RG_EINVAL, "kind", "unknown kind \"%s\" (\"theory\" or \"dsmc\")",
                       json_string_value(jk));

    const char *const *fields = kind == RG_KIND_DSMC ? dsmc_fields : theory_fields;
    const char *key;
    const json_t *val;
    json_object_foreach((json_t *)body, key, val) {
        (void)val;
        if (!field_allowed(fields, key))
            return rg_fail(err, RG_EINVAL, key, "unknown field \"%s\" for a %s job", key,
                           rg_kind_name(kind));
    }

    rg_params p;
    memset(&p, 0, sizeof p);
    p.kind = (rg_kind)kind;
    p.kappa = 0.4;
    p.theta0 = 1.0;
    p.spacing = RG_SPACING_LOG;
    p.collisions = kind == RG_KIND_DSMC ? 100.0 : 1000.0;
    p.samples = kind == RG_KIND_DSMC ? 100 : 200;
    p.average_from = kind == RG_KIND_DSMC ? -1.0 : 0.0;

    TRY(get_real(body, "alpha", 1, &p.alpha, err));
    TRY(check_range("alpha", p.alpha, 0.0, 1.0, 0, err));
    TRY(get_real(body, "beta", 1, &p.beta, err));
    TRY(check_range("beta", p.beta, -1.0, 1.0, 0, err));
    TRY(get_real(body, "kappa", 0, &p.kappa, err));
    /* κ → 0 puts all the mass at the centre: spins ~ 1/√κ overflow the estimators long before
     * it, so the range stops at 1e-3 (hollow shells are 2/3, uniform spheres 2/5). */
    TRY(check_range("kappa", p.kappa, RG_KAPPA_MIN, 2.0 / 3.0, 0, err));
    TRY(get_real(body, "theta0", 0, &p.theta0, err));
    if (!(p.theta0 > 0.0) || p.theta0 > 1e6)
        return rg_fail(err, RG_EINVAL, "theta0", "theta0 must be in (0, 1e6], got %.17g",
                       p.theta0);

    double nmax = kind == RG_KIND_DSMC ? lim->max_collisions : lim->max_theory_collisions;
    TRY(get_real(body, "collisions", 0, &p.collisions, err));
    if (!(p.collisions >= RG_COLLISIONS_MIN))
        return rg_fail(err, RG_EINVAL, "collisions",
                       "collisions (N_max, collisions per particle) must be at least %g, got %.17g",
                       RG_COLLISIONS_MIN, p.collisions);
    if (p.collisions > nmax)
        return rg_fail(err, RG_ETOOBIG, "collisions", "collisions must be at most %.17g, got %.17g",
                       nmax, p.collisions);

    int64_t samples = p.samples;
    TRY(get_int(body, "samples", 2, lim->max_samples, &samples, err));
    p.samples = (int)samples;

    TRY(get_real(body, "max_seconds", 0, &p.max_seconds, err));
    if (json_object_get(body, "max_seconds") != NULL &&
        !(p.max_seconds > 0.0 && p.max_seconds <= lim->max_seconds))
        return rg_fail(err, RG_EINVAL, "max_seconds",
                       "max_seconds (the wall-time budget) must be in (0, %.17g], got %.17g",
                       lim->max_seconds, p.max_seconds);

    const json_t *js = json_object_get(body, "spacing");
    if (js != NULL) {
        if (!json_is_string(js))
            return rg_fail(err, RG_EINVAL, "spacing", "spacing must be \"log\" or \"linear\"");
        if (strcmp(json_string_value(js), "log") == 0)
            p.spacing = RG_SPACING_LOG;
        else if (strcmp(json_string_value(js), "linear") == 0)
            p.spacing = RG_SPACING_LINEAR;
        else
            return rg_fail(err, RG_EINVAL, "spacing", "spacing must be \"log\" or \"linear\"");
    }

    if (kind == RG_KIND_DSMC) {
        int64_t particles = 100000, replicas = 4, threads = 0, seed = 1;
        TRY(get_int(body, "particles", 2, 9.0e15, &particles, err));
        if (particles > lim->max_particles)
            return rg_fail(err, RG_ETOOBIG, "particles", "particles must be at most %lld, got %lld",
                           (long long)lim->max_particles, (long long)particles);
        TRY(get_int(body, "replicas", 1, 1e9, &replicas, err));
        if (replicas > lim->max_replicas)
            return rg_fail(err, RG_ETOOBIG, "replicas", "replicas must be at most %d, got %lld",
                           lim->max_replicas, (long long)replicas);
        TRY(get_int(body, "threads", 0, lim->max_threads, &threads, err));
        TRY(get_int(body, "seed", 0, 9.2e18, &seed, err));
        p.particles = particles;
        p.replicas = (int)replicas;
        p.threads = (int)threads;
        p.seed = (uint64_t)seed;

        /* The particles of the replicas running at once (at most all of them) and every
         * replica's samples, kept until the replicas are combined. */
        double mem = (double)replicas * ((double)particles * RG_DSMC_BYTES_PER_PARTICLE +
                                         (double)p.samples * RG_DSMC_BYTES_PER_SAMPLE);
        if (mem > lim->max_memory_bytes)
            return rg_fail(err, RG_ETOOBIG, "particles",
                           "particles x replicas (and samples) need %.3g GiB, over the cap of %.3g GiB", mem / 1073741824.0,
                           lim->max_memory_bytes / 1073741824.0);
        double work = (double)particles * (double)replicas * p.collisions;
        if (work > lim->max_work)
            return rg_fail(err, RG_ETOOBIG, "collisions",
                           "particles x replicas x collisions = %.3g binary collisions, over the cap of %.3g",
                           work, lim->max_work);

        const json_t *ja = json_object_get(body, "average_from");
        if (ja != NULL && !(json_is_string(ja) && strcmp(json_string_value(ja), "auto") == 0)) {
            TRY(get_real(body, "average_from", 0, &p.average_from, err));
            if (p.average_from < 0.0 || p.average_from >= p.collisions)
                return rg_fail(err, RG_EINVAL, "average_from",
                               "average_from must be \"auto\" or in [0, collisions), got %.17g",
                               p.average_from);
        }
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

json_t *rg_params_to_json(const rg_params *p)
{
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    int bad = 0;
    bad |= json_object_set_new(o, "kind", json_string(rg_kind_name(p->kind)));
    bad |= json_object_set_new(o, "alpha", json_real(p->alpha));
    bad |= json_object_set_new(o, "beta", json_real(p->beta));
    bad |= json_object_set_new(o, "kappa", json_real(p->kappa));
    bad |= json_object_set_new(o, "theta0", json_real(p->theta0));
    bad |= json_object_set_new(o, "collisions", json_real(p->collisions));
    bad |= json_object_set_new(o, "samples", json_integer(p->samples));
    bad |= json_object_set_new(o, "spacing",
                               json_string(p->spacing == RG_SPACING_LINEAR ? "linear" : "log"));
    if (p->kind == RG_KIND_DSMC) {
        bad |= json_object_set_new(o, "particles", json_integer((json_int_t)p->particles));
        bad |= json_object_set_new(o, "replicas", json_integer(p->replicas));
        bad |= json_object_set_new(o, "seed", json_integer((json_int_t)p->seed));
        bad |= json_object_set_new(o, "threads", json_integer(p->threads));
        bad |= json_object_set_new(o, "average_from", p->average_from < 0.0
                                                          ? json_string("auto")
                                                          : json_real(p->average_from));
    }
    if (bad) {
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

/* Appends `"key":value` to the canonical text; keys are given in sorted order by the caller. */
static int put(char *buf, size_t size, size_t *len, const char *key, const char *val, int quote)
{
    int n = snprintf(buf + *len, size - *len, "%s\"%s\":%s%s%s", *len > 1 ? "," : "", key,
                     quote ? "\"" : "", val, quote ? "\"" : "");
    if (n < 0 || (size_t)n >= size - *len)
        return -1;
    *len += (size_t)n;
    return 0;
}

char *rg_params_canonical(const rg_params *p)
{
    size_t size = 1024, len = 1;
    char *buf = malloc(size);
    if (buf == NULL)
        return NULL;
    buf[0] = '{';
    char a[40], b[40], k[40], t[40], c[40], s[40], part[40], rep[40], seed[40], af[40];
    rg_format_double(p->alpha, a, sizeof a);
    rg_format_double(p->beta, b, sizeof b);
    rg_format_double(p->kappa, k, sizeof k);
    rg_format_double(p->theta0, t, sizeof t);
    rg_format_double(p->collisions, c, sizeof c);
    snprintf(s, sizeof s, "%d", p->samples);
    const char *spacing = p->spacing == RG_SPACING_LINEAR ? "linear" : "log";
    int dsmc = p->kind == RG_KIND_DSMC;
    int bad = 0;
    /* Sorted keys: alpha, average_from, beta, collisions, kappa, kind, particles, replicas,
     * samples, seed, spacing, theta0. */
    bad |= put(buf, size, &len, "alpha", a, 0);
    if (dsmc) {
        if (p->average_from < 0.0)
            bad |= put(buf, size, &len, "average_from", "auto", 1);
        else {
            rg_format_double(p->average_from, af, sizeof af);
            bad |= put(buf, size, &len, "average_from", af, 0);
        }
    }
    bad |= put(buf, size, &len, "beta", b, 0);
    bad |= put(buf, size, &len, "collisions", c, 0);
    bad |= put(buf, size, &len, "kappa", k, 0);
    bad |= put(buf, size, &len, "kind", rg_kind_name(p->kind), 1);
    if (dsmc) {
        snprintf(part, sizeof part, "%lld", (long long)p->particles);
        snprintf(rep, sizeof rep, "%d", p->replicas);
        bad |= put(buf, size, &len, "particles", part, 0);
        bad |= put(buf, size, &len, "replicas", rep, 0);
    }
    bad |= put(buf, size, &len, "samples", s, 0);
    if (dsmc) {
        snprintf(seed, sizeof seed, "%llu", (unsigned long long)p->seed);
        bad |= put(buf, size, &len, "seed", seed, 0);
    }
    bad |= put(buf, size, &len, "spacing", spacing, 1);
    bad |= put(buf, size, &len, "theta0", t, 0);
    if (bad || len + 2 > size) {
        free(buf);
        return NULL;
    }
    buf[len++] = '}';
    buf[len] = '\0';
    return buf;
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
