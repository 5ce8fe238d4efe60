/* reproduce_judge.c — the numbers of the report, each taken from a stored document with the
 * job it comes from, and the verdict rule every numerical check uses. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "reproduce.h"

double rp_doc_num(const json_t *doc, const char *path)
{
    char key[128];
    const json_t *v = doc;
    for (const char *p = path; v && *p;) {
        const char *dot = strchr(p, '.');
        size_t n = dot ? (size_t)(dot - p) : strlen(p);
        if (n >= sizeof key)
            return NAN;
        memcpy(key, p, n);
        key[n] = '\0';
        v = json_object_get(v, key);
        p += n + (dot != NULL);
    }
    return rg_client_number(v);
}

/* Whether the document lists quantity q as too noisy for the 5 % band. */
static int noise_limited(const json_t *doc, const char *q)
{
    const json_t *lim = json_object_get(json_object_get(doc, "relaxation"), "noise_limited");
    size_t i;
    const json_t *v;
    json_array_foreach(lim, i, v) if (json_is_string(v) && strcmp(json_string_value(v), q) == 0)
        return 1;
    return 0;
}

json_t *rp_num(const rp_job *j, const char *label, const char *path, const char *se_path)
{
    json_t *n = json_pack("{s:s,s:s}", "label", label, "path", path);
    if (n == NULL || j == NULL)
        return n;
    json_object_set_new(n, "ref", rp_job_ref(j));
    if (se_path)
        json_object_set_new(n, "se_path", json_string(se_path));
    if (j->doc == NULL) {
        json_object_set_new(n, "value", json_null());
        json_object_set_new(n, "missing", json_string(j->error[0] ? j->error : "not run"));
        return n;
    }
    double x = rp_doc_num(j->doc, path), se = se_path ? rp_doc_num(j->doc, se_path) : NAN;
    static const char nr[] = "relaxation.N_r.";
    const char *q = strncmp(path, nr, sizeof nr - 1) == 0 ? path + sizeof nr - 1 : NULL;
    int sim = json_object_get(j->doc, "curves") && json_object_get(j->doc, "stationary_se");
    if (q && sim && noise_limited(j->doc, q)) {
        /* (a noise-limited N_r is never shown as a value: its noise is) */
        char rn[96];
        snprintf(rn, sizeof rn, "relaxation.relative_noise.%s", q);
        json_object_set_new(n, "value", json_null());
        json_object_set_new(n, "noise_limited", json_true());
        json_object_set_new(n, "relative_noise", rg_json_number(rp_doc_num(j->doc, rn)));
        json_object_set_new(n, "stored_value", rg_json_number(x));
        return n;
    }
    json_object_set_new(n, "value", rg_json_number(x));
    if (se_path)
        json_object_set_new(n, "se", rg_json_number(se));
    if (!isfinite(x))
        json_object_set_new(n, "note", json_string("null in the stored document"));
    return n;
}

json_t *rp_derived(const char *label, double value, double se, const char *how, json_t *inputs)
{
    json_t *n = json_pack("{s:s,s:o,s:s,s:o}", "label", label, "value", rg_json_number(value),
                          "derived", how, "inputs", inputs ? inputs : json_array());
    if (n && isfinite(se))
        json_object_set_new(n, "se", rg_json_number(se));
    return n;
}

double rp_val(const json_t *num)
{
    return rg_client_number(json_object_get(num, "value"));
}

double rp_se(const json_t *num)
{
    return rg_client_number(json_object_get(num, "se"));
}

const char *rp_at(char *buf, size_t n, const char *what, double a, double b)
{
    snprintf(buf, n, "%s at (%g, %g)", what, a, b);
    return buf;
}

const char *rp_fmt(char *buf, size_t size, const json_t *num)
{
    double x = rp_val(num), se = rp_se(num);
    if (json_is_true(json_object_get(num, "noise_limited")))
        snprintf(buf, size, "noise-limited (noise %.2g of X_s)",
                 rg_client_number(json_object_get(num, "relative_noise")));
    else if (!isfinite(x))
        snprintf(buf, size, "—");
    else if (isfinite(se) && se > 0)
        snprintf(buf, size, "%.4g ± %.2g", x, se);
    else
        snprintf(buf, size, "%.4g", x);
    return buf;
}

rp_verdict rp_judge(double x, double se, double target, double tol)
{
    rp_verdict v = {RP_NOT_RESOLVED, NAN, NAN, NAN};
    if (!isfinite(x) || !isfinite(target))
        return v;
    if (!isfinite(se))
        se = 0;
    double d = fabs(x - target);
    v.z = se > 0 ? (x - target) / se : NAN;
    v.rel = target != 0 ? (x - target) / fabs(target) : NAN;
    if (d + 2 * se <= tol)
        v.v = RP_REPRODUCED;
    else if (d - 2 * se > tol)
        v.v = RP_DIFFERS;
    else {
        /* se must fall to |d − tol|/2: the sample (particles × replicas) grows as its square */
        double need = fabs(d - tol) / 2;
        v.grow = need > 0 ? (se / need) * (se / need) : INFINITY;
    }
    return v;
}

const char *rp_verdict_name(int v)
{
    return v == RP_REPRODUCED ? "reproduced" : v == RP_DIFFERS ? "differs" : "not_resolved";
}

int rp_worse(int a, int b)
{
    static const int rank[3] = {0, 2, 1}; /* reproduced < not resolved < differs */
    return rank[a] >= rank[b] ? a : b;
}

void rp_claim_init(rp_claim_out *o)
{
    memset(o, 0, sizeof *o);
    o->gs = json_array(), o->dsmc = json_array(), o->md = json_array();
    o->paper = NAN, o->z = NAN, o->rel = NAN, o->grow = NAN;
    o->verdict = RP_REPRODUCED;
}

void rp_say(rp_claim_out *o, const char *fmt, ...)
{
    size_t n = strlen(o->detail);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(o->detail + n, sizeof o->detail - n, fmt, ap);
    va_end(ap);
}

void rp_fold(rp_claim_out *o, rp_verdict v)
{
    int was = o->verdict;
    o->verdict = rp_worse(o->verdict, v.v);
    if (v.v == RP_DIFFERS && (was != RP_DIFFERS || !(fabs(o->z) >= fabs(v.z))))
        o->z = v.z, o->rel = v.rel;
    if (v.v == RP_NOT_RESOLVED && isfinite(v.grow) && (!isfinite(o->grow) || v.grow > o->grow))
        o->grow = v.grow;
    if (v.v == RP_NOT_RESOLVED && !isfinite(v.grow))
        o->longer = 1;
}

/* "a paper-size run (×F particles × replicas) would resolve it", from the size table. */
static void resolve_text(const rp_ctx *c, const rp_claim_out *o, char *buf, size_t size)
{
    double have = (double)c->size->dsmc_particles * c->size->dsmc_replicas;
    size_t n = 0;
    if (o->longer || !isfinite(o->grow))
        n = (size_t)snprintf(buf, size, "longer runs (N_max past 2.5 x the GS N_r, as --size "
                                        "paper has: some checks have no stationary number yet)");
    if (!isfinite(o->grow) || o->grow <= 0)
        return;
    const char *sep = n ? "; and " : "";
    for (const rp_size *s = rp_sizes; s->name; s++)
        if ((double)s->dsmc_particles * s->dsmc_replicas >= o->grow * have && s != c->size &&
            (double)s->dsmc_particles * s->dsmc_replicas > have) {
            snprintf(buf + n, size - n, "%sabout %.3g x the particles x replicas of this size: "
                                        "--size %s", sep, o->grow, s->name);
            return;
        }
    snprintf(buf + n, size - n, "%sabout %.3g x the particles x replicas of this size (beyond "
                                "--size full)", sep, o->grow);
}

void rp_claim_add(rp_ctx *c, int id, rp_claim_out *o)
{
    const rp_claim *cl = &rp_claims[id - 1];
    json_t *paper = json_pack("{s:o,s:s}", "value", rg_json_number(o->paper), "text",
                              o->paper_text ? o->paper_text : "");
    json_t *rec = json_pack("{s:i,s:s,s:s,s:o,s:{s:o,s:o,s:o},s:s,s:s,s:s}", "id", id, "where",
                            cl->where, "statement", cl->statement, "paper", paper, "numbers",
                            "gs", o->gs, "dsmc", o->dsmc, "md", o->md, "verdict",
                            rp_verdict_name(o->verdict), "detail", o->detail, "runs", cl->sizes);
    if (rec && o->verdict == RP_DIFFERS)
        json_object_set_new(rec, "differs_by",
                            json_pack("{s:o,s:o}", "se", rg_json_number(o->z), "relative",
                                      rg_json_number(o->rel)));
    if (rec && o->verdict == RP_NOT_RESOLVED) {
        char buf[300];
        resolve_text(c, o, buf, sizeof buf);
        json_object_set_new(rec, "resolve_with", json_string(buf));
    }
    if (rec)
        json_array_append_new(c->claims, rec);
}

json_t *rp_push(json_t *arr, json_t *num)
{
    if (num == NULL || json_array_append_new(arr, num) != 0)
        return NULL;
    return num;
}

int rp_long_enough(const rp_job *j)
{
    const char *src = j && j->doc ? json_string_value(json_object_get(
                                        json_object_get(j->doc, "average_window"), "source"))
                                  : NULL;
    return src && strcmp(src, "gs_N_r") == 0;
}

double rp_sim_nr(const rp_job *j, const char *q)
{
    if (!rp_long_enough(j) || noise_limited(j->doc, q))
        return NAN;
    char path[64];
    snprintf(path, sizeof path, "relaxation.N_r.%s", q);
    return rp_doc_num(j->doc, path);
}

rp_verdict rp_bool(int ok)
{
    rp_verdict v = {ok ? RP_REPRODUCED : RP_DIFFERS, NAN, NAN, NAN};
    return v;
}

rp_verdict rp_positive(double x, double se)
{
    rp_verdict v = {RP_NOT_RESOLVED, NAN, NAN, NAN};
    if (!isfinite(x))
        return v;
    if (!isfinite(se))
        se = 0;
    v.z = se > 0 ? x / se : NAN;
    if (x - 2 * se > 0)
        v.v = RP_REPRODUCED;
    else if (x + 2 * se < 0)
        v.v = RP_DIFFERS;
    else
        v.grow = x != 0 ? (2 * se / fabs(x)) * (2 * se / fabs(x)) : INFINITY;
    return v;
}

rp_verdict rp_within(double r, double lo, double hi)
{
    rp_verdict v = {RP_NOT_RESOLVED, NAN, NAN, NAN};
    if (isfinite(r))
        v.v = r >= lo && r <= hi ? RP_REPRODUCED : RP_DIFFERS;
    if (isfinite(r) && v.v == RP_DIFFERS)
        v.rel = r < lo ? r / lo - 1 : r / hi - 1;
    return v;
}

rp_verdict rp_on(const rp_job *j, rp_verdict v)
{
    if (!rp_long_enough(j) && v.v != RP_NOT_RESOLVED) {
        v.v = RP_NOT_RESOLVED;
        v.grow = NAN; /* (a longer run, not a larger one) */
    }
    return v;
}
