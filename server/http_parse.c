/* http_parse.c — the pure checks of a request's head and the parsing of the API's query
 * arguments (no MHD connection). See http_parse.h. */
#include "http_parse.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "api.h"
#include "buf.h"
#include "jobstate.h"

static int refuse(rg_verdict *v, rg_status code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static int refuse(rg_verdict *v, rg_status code, const char *field, const char *fmt, ...)
{
    v->code = code;
    v->field = field;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->message, sizeof v->message, fmt, ap);
    va_end(ap);
    return -1;
}

/* ---- the head ---- */

const char *rg_uri_refusal(const char *uri)
{
    size_t path = strcspn(uri, "?");
    for (const char *p = uri; (p = strchr(p, '%')) != NULL; p++) {
        if (p[1] == '0' && p[2] == '0')
            return "%00 (an encoded NUL) is refused in a URI";
        if ((size_t)(p - uri) < path && p[1] == '2' && (p[2] == 'f' || p[2] == 'F'))
            return "%2F (an encoded '/') is refused in a path";
    }
    return NULL;
}

/* Whether a header's name is an HTTP token (RFC 9110 section 5.6.2). */
static int is_token(const char *s)
{
    if (*s == '\0')
        return 0;
    for (; *s; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9') ||
              strchr("!#$%&'*+-.^_`|~", *s)))
            return 0;
    return 1;
}

void rg_head_add(rg_head *hd, const char *name, const char *value)
{
    if (hd->bad_name == NULL && !is_token(name))
        hd->bad_name = name;
    static const struct {
        const char *name;
        size_t at; /* the member of rg_head that keeps its first value */
    } first[] = {
        {"Host", offsetof(rg_head, host)},
        {"Origin", offsetof(rg_head, origin)},
        {"Content-Type", offsetof(rg_head, content_type)},
        {"Authorization", offsetof(rg_head, authorization)},
        {"Transfer-Encoding", offsetof(rg_head, te)},
    };
    if (strcasecmp(name, "Content-Length") == 0) {
        if ((hd->cl && strcmp(hd->cl, value) != 0) || strchr(value, ','))
            hd->cl_conflict = 1;
        if (hd->cl == NULL)
            hd->cl = value;
        return;
    }
    for (size_t i = 0; i < sizeof first / sizeof *first; i++) {
        const char **slot = (const char **)((char *)hd + first[i].at);
        if (strcasecmp(name, first[i].name) == 0 && *slot == NULL)
            *slot = value;
    }
}

int rg_host_allowed(const rg_http_config *h, const char *host)
{
    if (host == NULL || *host == '\0')
        return 0;
    char name[256];
    const char *e;
    if (host[0] == '[') {
        e = strchr(host, ']');
        if (e == NULL)
            return 0;
        host++;
    } else {
        e = strrchr(host, ':');
        if (e == NULL)
            e = host + strlen(host);
    }
    size_t n = (size_t)(e - host);
    if (n == 0 || n >= sizeof name)
        return 0;
    for (size_t i = 0; i < n; i++)
        name[i] = (char)(host[i] >= 'A' && host[i] <= 'Z' ? host[i] + 32 : host[i]);
    name[n] = '\0';
    if (strcmp(name, "localhost") == 0 || strcmp(name, "127.0.0.1") == 0 ||
        strcmp(name, "::1") == 0)
        return 1;
    for (int i = 0; i < h->n_addr; i++)
        if (strcmp(name, h->addr[i].host) == 0)
            return 1;
    return h->allow_hosts &&
           (rg_list_has(h->allow_hosts, "*", 1) || rg_list_has(h->allow_hosts, name, n));
}

int rg_origin_allowed(const char *origin, const char *host)
{
    if (origin == NULL)
        return 1; /* not a browser's cross-origin request (curl, the client) */
    const char *rest = strncmp(origin, "http://", 7) == 0    ? origin + 7
                       : strncmp(origin, "https://", 8) == 0 ? origin + 8
                                                             : NULL;
    return rest && host && strcasecmp(rest, host) == 0;
}

int rg_head_check_front(const rg_http_config *h, const rg_head *hd, rg_verdict *v)
{
    /* A body whose end two parties could see differently (a proxy in front by one header, the
     * daemon by another) is how requests are smuggled: refused, as RFC 9112 section 6.3 asks. */
    /* MHD keeps "Content-Length : 5" as a header named "Content-Length ", which is not the
     * body's length to it: a proxy that reads it as one would send a body MHD takes for the next
     * request. RFC 9112 section 5.1 asks for a 400. */
    if (hd->bad_name)
        return refuse(v, RG_EBADREQ, "header",
                      "the header name \"%.60s\" is not a token (no blank before its colon, no "
                      "control byte): the request could be read two ways", hd->bad_name);
    if (hd->cl_conflict)
        return refuse(v, RG_EBADREQ, "Content-Length",
                      "conflicting Content-Length headers: the body's length must be said once");
    if (hd->cl && hd->te)
        return refuse(v, RG_EBADREQ, "Transfer-Encoding",
                      "Transfer-Encoding (%s) with Content-Length: the body's end must be said "
                      "one way", hd->te);
    const char *host = hd->host;
    int check_host = !h->require_auth || h->allow_hosts;
    if (check_host && !rg_host_allowed(h, host))
        return refuse(v, RG_EFORBIDDEN, "Host",
                      "Host \"%s\" is not a name of this daemon (roughgasd --allow-host NAME adds "
                      "one)", host ? host : "");
    if (!rg_origin_allowed(hd->origin, host))
        return refuse(v, RG_EFORBIDDEN, "Origin",
                      "cross-origin requests are refused (Origin %s, Host %s)", hd->origin,
                      host ? host : "none");
    return 0;
}

int rg_head_check_body(const rg_head *hd, const char *method, rg_verdict *v)
{
    if (strcmp(method, "POST") == 0) {
        const char *ct = hd->content_type;
        size_t n = strlen("application/json");
        if (ct == NULL || strncasecmp(ct, "application/json", n) != 0 ||
            (ct[n] != '\0' && ct[n] != ';' && ct[n] != ' '))
            return refuse(v, RG_EMEDIA, "Content-Type",
                          "the body must be application/json (got %s)",
                          ct ? ct : "no Content-Type");
    }
    /* A body over the cap but within RG_MAX_DROP is read and dropped, then answered 413: an
     * answer before the client has sent it all would end in a reset that loses the answer.
     * Past RG_MAX_DROP the 413 goes at once, without reading 64 MiB first. */
    if (hd->cl && strtoull(hd->cl, NULL, 10) > RG_MAX_DROP)
        return refuse(v, RG_EBODY, "body", "the request body is over %d bytes", RG_MAX_BODY);
    return 0;
}

int rg_authorization(const char *authorization, const char *url, const char **token,
                     rg_verdict *v)
{
    *token = NULL;
    if (authorization == NULL) {
        if (rg_route_public(url))
            return 0;
        return refuse(v, RG_EUNAUTH, "Authorization",
                      "this daemon has accounts: send Authorization: Bearer <token> (roughgasd "
                      "user add NAME --role member prints one)");
    }
    const char *why = NULL;
    *token = rg_bearer_token(authorization, &why);
    if (*token == NULL)
        return refuse(v, RG_EUNAUTH, "Authorization", "%s", why);
    return 0;
}

/* ---- the query ---- */

/* An integer argument in [lo, hi]: 0 ok (or absent: *x untouched), -1 bad. */
static int int_arg(const rg_query *q, const char *name, long long lo, long long hi, long long *x)
{
    const char *s = q->get(q->ctx, name);
    if (s == NULL)
        return 0;
    char *end;
    errno = 0;
    long long n = strtoll(s, &end, 10);
    if (errno || *end || end == s || n < lo || n > hi)
        return -1;
    *x = n;
    return 0;
}

/* A finite real argument: 0 ok (absent leaves NaN), -1 bad. */
static int real_arg(const rg_query *q, const char *name, double *x)
{
    *x = NAN;
    const char *s = q->get(q->ctx, name);
    if (s == NULL)
        return 0;
    char *end;
    double d = strtod(s, &end);
    if (*end || end == s || !isfinite(d))
        return -1;
    *x = d;
    return 0;
}

int rg_query_page(const rg_query *q, long long *limit, long long *after, rg_verdict *v)
{
    if (int_arg(q, "limit", 1, 1000, limit))
        return refuse(v, RG_EINVAL, "limit", "limit must be an integer in [1, 1000]");
    if (int_arg(q, "after", 0, (long long)1 << 62, after))
        return refuse(v, RG_EINVAL, "after",
                      "after must be an id (the \"next\" of the previous page)");
    return 0;
}

int rg_query_reals(const rg_query *q, double *a, double *b, double *k, rg_verdict *v)
{
    static const char *const names[] = {"alpha", "beta", "kappa"};
    double *vals[] = {a, b, k};
    for (int i = 0; i < 3; i++)
        if (vals[i] && real_arg(q, names[i], vals[i]))
            return refuse(v, RG_EINVAL, names[i], "%s must be a finite number", names[i]);
    return 0;
}

int rg_query_kind(const rg_query *q, const char **kind, rg_verdict *v)
{
    *kind = q->get(q->ctx, "kind");
    if (*kind && rg_kind_from_name(*kind) < 0) {
        char kinds[64];
        rg_kind_list(kinds, sizeof kinds);
        return refuse(v, RG_EINVAL, "kind", "kind must be %s", kinds);
    }
    return 0;
}

int rg_query_quantity(const rg_query *q, const char **list, rg_verdict *v)
{
    *list = q->get(q->ctx, "quantity");
    for (const char *p = *list; p && *p;) {
        size_t len = strcspn(p, ",");
        int ok = len > 0 && len < 40;
        for (size_t i = 0; ok && i < len; i++)
            ok = (p[i] >= 'a' && p[i] <= 'z') || (p[i] >= 'A' && p[i] <= 'Z') ||
                 (p[i] >= '0' && p[i] <= '9') || p[i] == '_';
        if (!ok || (p[len] == ',' && p[len + 1] == '\0'))
            return refuse(v, RG_EINVAL, "quantity",
                          "quantity must be comma-separated curve names (letters, digits, _; "
                          "none empty), got \"%.60s\"", *list);
        p += len + (p[len] == ',');
    }
    return 0;
}

int rg_query_format(const rg_query *q, int *csv, rg_verdict *v)
{
    const char *f = q->get(q->ctx, "format");
    *csv = 0;
    if (f == NULL || strcmp(f, "json") == 0)
        return 0;
    if (strcmp(f, "csv") == 0) {
        *csv = 1;
        return 0;
    }
    return refuse(v, RG_EINVAL, "format", "format must be json or csv");
}

int rg_query_order(const rg_query *q, rg_job_filter *f, rg_verdict *v)
{
    const char *order = q->get(q->ctx, "order"), *since = q->get(q->ctx, "since");
    if (order && strcmp(order, "newest") != 0 && strcmp(order, "oldest") != 0)
        return refuse(v, RG_EINVAL, "order", "order must be newest or oldest");
    f->newest = order && strcmp(order, "newest") == 0;
    char *end = NULL;
    f->since = since ? strtod(since, &end) : 0;
    if (since && (*since == '\0' || *end || !(f->since >= 0 && f->since < 1e11)))
        return refuse(v, RG_EINVAL, "since", "since must be a Unix time in seconds");
    return 0;
}

int rg_query_listing(const rg_query *q, int with_status, rg_job_filter *f, long long *limit,
                     long long *after, rg_verdict *v)
{
    rg_job_filter none = {NULL, NULL, NULL, NULL, NAN, NAN, 0, 0};
    *f = none;
    f->state = with_status ? q->get(q->ctx, "status") : NULL;
    if (f->state && rg_job_state_from_name(f->state) < 0) {
        char states[96];
        rg_job_state_list(states, sizeof states);
        return refuse(v, RG_EINVAL, "status", "status must be %s", states);
    }
    if (rg_query_kind(q, &f->kind, v))
        return -1;
    f->user = q->get(q->ctx, "user");
    f->label = q->get(q->ctx, "label");
    return rg_query_page(q, limit, after, v) || rg_query_reals(q, &f->alpha, &f->beta, NULL, v) ||
                   rg_query_order(q, f, v)
               ? -1
               : 0;
}
