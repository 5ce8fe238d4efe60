/* fuzz_query.c — libFuzzer over a query string as the API reads it (http_parse.c's rg_query_*):
 * the input is what follows the '?', split and decoded as MHD does ('&', '=', '+' as a blank,
 * %HH; a name's first occurrence in any case is its value, an empty one is absent). It goes
 * through the raw URI's check, then what each route that takes a query parses: the jobs' and
 * sweeps' listings, /v1/curves, a job's curves. What is accepted is within the documented bounds
 * (limit 1..1000, after an id, finite α β κ or NaN when absent, since in [0, 1e11), a known kind
 * and state, curve names of [A-Za-z0-9_] under 40 bytes, none empty, json or csv) and parses the
 * same twice; a refusal names an argument of the query and is a well-formed 400. */
#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "jobstate.h"
#include "verdict_check.h"

#define MAX_ARGS 64

static const char *const fields[] = {"path", "status", "kind", "limit", "after", "alpha", "beta",
                                     "kappa", "order", "since", "quantity", "format", NULL};

typedef struct {
    char *key[MAX_ARGS], *value[MAX_ARGS];
    int n;
} args;

/* MHD_http_unescape: %HH with two hex digits becomes its byte; anything else stays. */
static void unescape(char *s)
{
    char *w = s;
    for (char *r = s; *r; r++) {
        if (*r == '+') {
            *w++ = ' ';
        } else if (r[0] == '%' && isxdigit((unsigned char)r[1]) && isxdigit((unsigned char)r[2])) {
            char hex[3] = {r[1], r[2], '\0'};
            *w++ = (char)strtol(hex, NULL, 16);
            r += 2;
        } else {
            *w++ = *r;
        }
    }
    *w = '\0';
}

static void parse_query(char *s, args *a)
{
    a->n = 0;
    while (s && *s && a->n < MAX_ARGS) {
        char *item = strsep(&s, "&");
        char *eq = strchr(item, '=');
        if (eq)
            *eq++ = '\0';
        unescape(item);
        if (eq)
            unescape(eq);
        a->key[a->n] = item;
        a->value[a->n++] = eq;
    }
}

static const char *get(void *ctx, const char *name)
{
    const args *a = ctx;
    for (int i = 0; i < a->n; i++)
        if (strcasecmp(a->key[i], name) == 0)
            return a->value[i] && a->value[i][0] ? a->value[i] : NULL;
    return NULL;
}

static void fail(const char *what, const char *query)
{
    fprintf(stderr, "%s accepted in \"%s\"\n", what, query);
    abort();
}

static void check_real(const rg_query *q, const char *name, double x, const char *query)
{
    if (get(q->ctx, name) ? !isfinite(x) : !isnan(x))
        fail(name, query);
}

static void check_quantity(const char *list, const char *query)
{
    for (const char *p = list; p;) {
        size_t len = strcspn(p, ",");
        if (len == 0 || len >= 40)
            fail("an empty or long curve name", query);
        for (size_t i = 0; i < len; i++)
            if (!isalnum((unsigned char)p[i]) && p[i] != '_')
                fail("a curve name of other characters", query);
        p = p[len] ? p + len + 1 : NULL;
    }
}

/* A listing of GET /v1/jobs (with_status) or /v1/sweeps. */
static void listing(const rg_query *q, int with_status, const char *query)
{
    rg_job_filter f, g;
    long long limit = 100, after = 0, limit2 = 100, after2 = 0;
    rg_verdict v, w;
    int rc = rg_query_listing(q, with_status, &f, &limit, &after, &v);
    int rc2 = rg_query_listing(q, with_status, &g, &limit2, &after2, &w);
    if (rc != rc2 || (rc && (strcmp(v.field, w.field) != 0 || strcmp(v.message, w.message))))
        fail("a verdict that changes", query);
    if (rc) {
        check_verdict(&v, fields);
        return;
    }
    if (limit < 1 || limit > 1000 || after < 0 || after > (long long)1 << 62)
        fail("a limit or after out of bounds", query);
    if ((f.state && rg_job_state_from_name(f.state) < 0) || (f.state && !with_status) ||
        (f.kind && rg_kind_from_name(f.kind) < 0))
        fail("an unknown status or kind", query);
    check_real(q, "alpha", f.alpha, query);
    check_real(q, "beta", f.beta, query);
    if (!(f.since >= 0 && f.since < 1e11))
        fail("a since out of bounds", query);
    const char *order = get(q->ctx, "order");
    if (f.newest != (order && strcmp(order, "newest") == 0))
        fail("an order read otherwise", query);
}

/* GET /v1/curves and GET /v1/jobs/{id}/curves, in their handlers' order. */
static void curves(const rg_query *q, const char *query)
{
    const char *kind, *list;
    double a, b, k;
    long long limit = 100, after = 0;
    int csv = -1;
    rg_verdict v;
    if (rg_query_kind(q, &kind, &v) || rg_query_reals(q, &a, &b, &k, &v) ||
        rg_query_page(q, &limit, &after, &v) || rg_query_quantity(q, &list, &v) ||
        rg_query_format(q, &csv, &v)) {
        check_verdict(&v, fields);
    } else {
        check_real(q, "alpha", a, query);
        check_real(q, "beta", b, query);
        check_real(q, "kappa", k, query);
        check_quantity(list, query);
        const char *f = get(q->ctx, "format");
        if (csv != (f && strcmp(f, "csv") == 0))
            fail("a format read otherwise", query);
    }
    if (rg_query_format(q, &csv, &v) || rg_query_quantity(q, &list, &v))
        check_verdict(&v, fields);
    else
        check_quantity(list, query);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *uri = malloc(size + 2), *query = malloc(size + 1);
    if (uri == NULL || query == NULL) {
        free(uri);
        free(query);
        return 0;
    }
    uri[0] = '?';
    memcpy(uri + 1, data, size);
    uri[size + 1] = '\0';
    snprintf(query, size + 1, "%s", uri + 1); /* the input as shown in a finding */
    const char *bad = rg_uri_refusal(uri);
    if (bad == NULL) {
        args a;
        parse_query(uri + 1, &a);
        rg_query q = {get, &a};
        listing(&q, 1, query);
        listing(&q, 0, query);
        curves(&q, query);
    } else if (strstr(uri, "%00") == NULL) {
        fail("a refusal of no %00", query); /* no path here: only an encoded NUL is refused */
    }
    free(uri);
    free(query);
    return 0;
}
