/* http_parse.h — the pure part of reading a request (no MHD connection): the checks of its head
 * before the body is read (the raw URI, how the body's end is said, Host, Origin, the
 * Authorization header, Content-Type, the declared length) and the parsing of the API's query
 * arguments. http.c and reply.c feed them what MHD parsed; the fuzz targets of tests/fuzz feed
 * them bytes. Each check returns 0 (accepted) or -1 with a verdict: the code, field and message
 * of the 4xx to answer (rg_reply_verdict in api.h turns it into the reply). */
#ifndef RG_HTTP_PARSE_H
#define RG_HTTP_PARSE_H

#include "server.h"

#define RG_MAX_DROP ((size_t)64 * 1024 * 1024) /* an oversized body up to this is read, then 413 */

/* Why a request is refused. field is a constant name ("Host", "limit", …), never request bytes;
 * message may echo them (the reply makes it valid UTF-8). */
typedef struct {
    rg_status code;
    const char *field;
    char message[512];
} rg_verdict;

/* ---- the head ---- */

/* Why a raw URI (query included) is refused, or NULL: MHD decodes %2F into a '/' before routing
 * (so that /v1/jobs%2F1 would be /v1/jobs/1), and %00 would cut the path or a parameter short. */
const char *rg_uri_refusal(const char *uri);

/* The headers a head's checks read, gathered one header at a time (rg_head_add, in the order
 * received): the first of each, as MHD's lookup gives it, and the framing's conflicts. The
 * values are not copied: they must outlive the checks. */
typedef struct {
    const char *host, *origin, *content_type, *authorization;
    const char *cl;  /* the first Content-Length */
    int cl_conflict; /* another one with a different value, or a list ("5, 6") */
    const char *te;  /* Transfer-Encoding */
    const char *bad_name; /* the first name that is no token (a blank before its colon…) */
} rg_head;

/* Adds one header (its name in any case). */
void rg_head_add(rg_head *hd, const char *name, const char *value);

/* What is checked before who asks: the headers' names, the body's framing, Host (unless h
 * requires tokens without --allow-host) and Origin. */
int rg_head_check_front(const rg_http_config *h, const rg_head *hd, rg_verdict *v);

/* What is checked once the role is known: a POST's Content-Type is JSON, and a declared length
 * past RG_MAX_DROP is refused (413) at once. */
int rg_head_check_body(const rg_head *hd, const char *method, rg_verdict *v);

/* Whether a Host header's value names this daemon: a loopback name, an address it listens on,
 * or one of --allow-host ("*" allows any). The port is not compared (a proxy may change it). */
int rg_host_allowed(const rg_http_config *h, const char *host);

/* Whether a browser's Origin is this very daemon as the request's Host names it (no Origin: not a
 * browser's cross-origin request). */
int rg_origin_allowed(const char *origin, const char *host);

/* The Authorization header of a daemon with accounts, for a request to url: 0 with *token NULL
 * when there is none and url is public (the request is nobody's), 0 with *token (RG_TOKEN_LEN
 * bytes, inside authorization) to look up, or -1 with a 401 verdict (no header where one is
 * needed, not Bearer, a malformed token). */
int rg_authorization(const char *authorization, const char *url, const char **token,
                     rg_verdict *v);

/* ---- the query ---- */

/* Where a request's query arguments come from: get returns the first value of name, NULL when
 * it is absent or empty (MHD's arguments in the daemon, a parsed string in the fuzz target). */
typedef struct {
    const char *(*get)(void *ctx, const char *name);
    void *ctx;
} rg_query;

/* limit (1..1000, default: *limit untouched) and after (an id, the "next" of the previous page). */
int rg_query_page(const rg_query *q, long long *limit, long long *after, rg_verdict *v);
/* alpha, beta and (when k is not NULL) kappa: finite numbers, NaN when absent. */
int rg_query_reals(const rg_query *q, double *a, double *b, double *k, rg_verdict *v);
/* The kind filter (NULL when absent): an engine's name. */
int rg_query_kind(const rg_query *q, const char **kind, rg_verdict *v);
/* The quantity list (NULL when absent): comma-separated curve names (letters, digits, '_'; under
 * 40 bytes), none empty (a,,b and a trailing comma are refused). */
int rg_query_quantity(const rg_query *q, const char **list, rg_verdict *v);
/* format=json|csv into *csv (absent: json). */
int rg_query_format(const rg_query *q, int *csv, rg_verdict *v);
/* order (newest|oldest) and since (Unix s, in [0, 1e11)) into f. */
int rg_query_order(const rg_query *q, rg_job_filter *f, rg_verdict *v);
/* The filters of a listing, in the order they are checked: status (GET /v1/jobs only: with_status),
 * kind, user, label, limit and after, alpha and beta, order and since. f is filled whole. */
int rg_query_listing(const rg_query *q, int with_status, rg_job_filter *f, long long *limit,
                     long long *after, rg_verdict *v);

#endif
