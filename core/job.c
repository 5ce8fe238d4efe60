/* job.c — see job.h. */
#include "job.h"

#include "buf.h"

#include "engine.h"
#include "quantity.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double monotonic_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The wall-time budget sits between the engine and the caller's hooks: every engine calls its
 * progress hook at least every ~0.25 s in every phase, so one check here bounds every kind. */
typedef struct {
    const rg_hooks *outer;
    double deadline;
    int expired;
} budget;

static int budget_progress(void *ctx, double fraction)
{
    budget *b = ctx;
    if (monotonic_seconds() > b->deadline) {
        b->expired = 1;
        return 1;
    }
    return rg_hooks_progress(b->outer, fraction);
}

/* The caller's checkpoint hooks, through the budget's context. */
static int budget_checkpoint_due(void *ctx)
{
    const rg_hooks *o = ((budget *)ctx)->outer;
    return rg_hooks_checkpoint_due(o);
}

static int budget_checkpoint(void *ctx, const void *state, size_t len)
{
    const rg_hooks *o = ((budget *)ctx)->outer;
    return o->checkpoint(o->ctx, state, len);
}

static void budget_resume_refused(void *ctx, const char *why)
{
    rg_hooks_resume_refused(((budget *)ctx)->outer, why);
}

rg_status rg_job_run(const rg_params *p, const rg_hooks *hooks, json_t **doc, rg_error *err)
{
    *doc = NULL;
    budget b = {hooks, monotonic_seconds() + p->max_seconds, 0};
    rg_hooks bounded = {.progress = budget_progress, .ctx = &b};
    if (hooks != NULL) {
        bounded.checkpoint_due = budget_checkpoint_due;
        bounded.checkpoint = hooks->checkpoint ? budget_checkpoint : NULL;
        bounded.resume = hooks->resume, bounded.resume_len = hooks->resume_len;
        bounded.resume_refused = budget_resume_refused;
    }
    if (p->max_seconds > 0.0)
        hooks = &bounded;
    json_t *d = json_object();
    json_t *params = rg_params_to_json(p);
    if (d == NULL || params == NULL ||
        json_object_set_new(d, "kind", json_string(rg_kind_name(p->kind))) ||
        json_object_set_new(d, "params", params) ||
        json_object_set_new(d, "engine_version", json_string(rg_engine_version(p->kind)))) {
        json_decref(d);
        return rg_fail(err, RG_ENOMEM, "", "out of memory building the result document");
    }
    const rg_engine *e = rg_engine_of(p->kind);
    if (hooks && hooks->resume && (e == NULL || e->replicas == NULL)) {
        char why[96]; /* (only the shared runner of the simulations resumes) */
        snprintf(why, sizeof why, "a %s job takes no checkpoints: it starts afresh",
                 rg_kind_name(p->kind));
        rg_hooks_resume_refused(hooks, why);
    }
    rg_status s = e ? e->fill(p, hooks, d, err)
                    : rg_fail(err, RG_EINVAL, "kind", "no engine for kind %d", (int)p->kind);
    if (s == RG_ECANCELLED && b.expired)
        s = rg_fail(err, RG_ETIMEOUT, "max_seconds",
                    "the job ran past its wall-time budget of max_seconds = %g s and was stopped "
                    "(nothing was stored)", p->max_seconds);
    if (s != RG_OK) {
        json_decref(d);
        return s;
    }
    *doc = d;
    return RG_OK;
}

/* A real the way jansson writes one (a ".0" where the text would read back as an integer, no
 * '+' nor leading zeros in the exponent): with 15 significant digits, or (exact) where those do
 * not read back to the same double, in the shortest form that does. */
static void dump_real(rg_buf *b, double x, int exact)
{
    char t[40];
    snprintf(t, sizeof t, "%.15g", x);
    if (exact && strtod(t, NULL) != x) /* (1000 stays 1000.0, not 1e3) */
        rg_format_double(x, t, sizeof t);
    char *e = strchr(t, 'e');
    if (e == NULL && strchr(t, '.') == NULL)
        strcat(t, ".0");
    if (e) {
        char *from = e + 1, *to = e + 1;
        if (*from == '+')
            from++;
        else if (*from == '-')
            from++, to++;
        while (from[0] == '0' && from[1] != '\0')
            from++;
        memmove(to, from, strlen(from) + 1);
    }
    rg_buf_add(b, t, strlen(t));
}

/* A string (or a key) escaped by jansson itself. */
static int dump_string(rg_buf *b, const json_t *v)
{
    char *t = json_dumps(v, JSON_ENCODE_ANY);
    if (t == NULL)
        return -1;
    rg_buf_add(b, t, strlen(t));
    free(t);
    return 0;
}

/* The compact form of v; exact inside a "params" object, whose reals must read back to the
 * doubles they were keyed by (resubmitting a job's shown parameters is then a cache hit). */
static int dump_value(rg_buf *b, const json_t *v, int exact)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT: {
        const char *key;
        json_t *m;
        int first = 1;
        rg_buf_add(b, "{", 1);
        json_object_foreach((json_t *)v, key, m) {
            json_t *k = json_string(key);
            int bad = k == NULL || (!first && rg_buf_add(b, ",", 1)) || dump_string(b, k);
            json_decref(k);
            if (bad || rg_buf_add(b, ":", 1) ||
                dump_value(b, m, exact || (json_is_object(m) && strcmp(key, "params") == 0)))
                return -1;
            first = 0;
        }
        return rg_buf_add(b, "}", 1) == RG_OK ? 0 : -1;
    }
    case JSON_ARRAY: {
        size_t i;
        json_t *m;
        rg_buf_add(b, "[", 1);
        json_array_foreach(v, i, m)
            if ((i && rg_buf_add(b, ",", 1)) || dump_value(b, m, exact))
                return -1;
        return rg_buf_add(b, "]", 1) == RG_OK ? 0 : -1;
    }
    case JSON_STRING: return dump_string(b, v);
    case JSON_INTEGER:
        return rg_buf_printf(b, "%" JSON_INTEGER_FORMAT, json_integer_value(v)) == RG_OK ? 0 : -1;
    case JSON_REAL:
        if (!isfinite(json_real_value(v)))
            return -1; /* as jansson: no JSON for them */
        dump_real(b, json_real_value(v), exact);
        return 0;
    case JSON_TRUE: return rg_buf_add(b, "true", 4) == RG_OK ? 0 : -1;
    case JSON_FALSE: return rg_buf_add(b, "false", 5) == RG_OK ? 0 : -1;
    case JSON_NULL: return rg_buf_add(b, "null", 4) == RG_OK ? 0 : -1;
    }
    return -1;
}

static char *dump(const json_t *doc, int exact)
{
    if (doc == NULL)
        return NULL;
    rg_buf b;
    rg_buf_init(&b, (size_t)-1 / 2);
    if (dump_value(&b, doc, exact) != 0) {
        rg_buf_free(&b);
        return NULL;
    }
    return rg_buf_take(&b);
}

char *rg_json_dump(const json_t *doc)
{
    return dump(doc, 0);
}

char *rg_json_dump_params(const json_t *params)
{
    return dump(params, 1);
}

json_t *rg_json_number(double x)
{
    return isfinite(x) ? json_real(x) : json_null();
}

json_t *rg_json_array_of(const double *x, int n)
{
    json_t *a = json_array();
    if (a == NULL)
        return NULL;
    for (int i = 0; i < n; i++) {
        json_t *v = rg_json_number(x[i]);
        if (v == NULL || json_array_append_new(a, v)) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

/* Copies member key of from into to when there is one; 0 on success. */
static int copy_member(json_t *to, const json_t *from, const char *key)
{
    json_t *v = json_object_get(from, key);
    return v ? json_object_set(to, key, v) : 0;
}

json_t *rg_curves_select(const json_t *doc, const char *quantity, char bad[48])
{
    bad[0] = '\0';
    const json_t *curves = json_object_get(doc, "curves");
    const json_t *moments = json_object_get(json_object_get(doc, "moments"), "curves");
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    if (quantity == NULL || *quantity == '\0') {
        const char *key;
        json_t *v;
        json_object_foreach((json_t *)curves, key, v)
            if (json_is_array(v) && json_object_set(o, key, v)) {
                json_decref(o);
                return NULL;
            }
        return o;
    }
    if (copy_member(o, curves, "N")) {
        json_decref(o);
        return NULL;
    }
    char name[48], se[56];
    for (const char *q = quantity; *q;) {
        const char *e = strchr(q, ',');
        size_t len = e ? (size_t)(e - q) : strlen(q);
        snprintf(name, sizeof name, "%.*s", (int)(len < 40 ? len : 40), q);
        int id = len < 40 ? rg_quantity_from_name(name) : -1;
        /* Beyond the table, any curve the document has (T_t, ln_T_t, a moment's own name). */
        const json_t *from = id >= 0 ? (rg_quantities[id].flags & RG_QF_MOMENT ? moments : curves)
                             : json_is_array(json_object_get(curves, name))  ? curves
                             : json_is_array(json_object_get(moments, name)) ? moments
                                                                             : NULL;
        if (len >= 40 || from == NULL) {
            snprintf(bad, 48, "%s", name);
            json_decref(o);
            return NULL;
        }
        snprintf(se, sizeof se, "%s_se", name);
        if (copy_member(o, from, name) || copy_member(o, from, se)) {
            json_decref(o);
            return NULL;
        }
        if (e == NULL)
            break;
        q = e + 1;
    }
    return o;
}

static int column_wanted(const char *name, const char *only)
{
    return only == NULL || strcmp(name, "N") == 0 || rg_list_has(only, name, strlen(name));
}

char *rg_curves_csv(const json_t *curves, const char *only)
{
    if (!json_is_object(curves))
        return NULL;
    const json_t *cols[64];
    const char *names[64];
    int nc = 0;
    size_t rows = 0;
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)curves, key, val) {
        if (!json_is_array(val) || !column_wanted(key, only) || nc == 64)
            continue;
        if (nc == 0 || json_array_size(val) < rows)
            rows = json_array_size(val);
        names[nc] = key;
        cols[nc++] = val;
    }
    size_t cap = 64 + rows * (size_t)nc * 24 + (size_t)nc * 16, len = 0;
    char *out = malloc(cap);
    if (out == NULL)
        return NULL;
    for (int c = 0; c < nc; c++)
        len += (size_t)snprintf(out + len, cap - len, "%s%s", c ? "," : "", names[c]);
    out[len++] = '\n';
    for (size_t r = 0; r < rows; r++) {
        for (int c = 0; c < nc; c++) {
            const json_t *v = json_array_get(cols[c], r);
            if (c)
                out[len++] = ',';
            if (json_is_number(v))
                len += (size_t)snprintf(out + len, cap - len, "%.15g", json_number_value(v));
            else
                len += (size_t)snprintf(out + len, cap - len, "nan");
        }
        out[len++] = '\n';
    }
    out[len] = '\0';
    return out;
}
