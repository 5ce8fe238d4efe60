/* api.h — what the files of the HTTP front share: a request's context and reply (http.c), the
 * replies and request helpers (reply.c), the route table and its router (routes.c) and the
 * routes' handlers, one file per resource (api_jobs.c, api_sweeps.c, api_curves.c, metrics.c). */
#ifndef RG_API_H
#define RG_API_H

#include <microhttpd.h>
#include <stddef.h>

#include "buf.h"
#include "http_parse.h"
#include "server.h"

/* One request, from MHD's first call (uri_log) to its last (completed). */
typedef struct {
    rg_buf body;
    int nomem;
    int started;    /* the handler has seen the request once */
    size_t dropped; /* body bytes read past the cap */
    int status;
    double t0;
    const char *bad_uri; /* why the raw URI is refused (an encoded '/' or NUL), or NULL */
    rg_user user;        /* who asks: id 0 = nobody (no accounts) */
    rg_conn *conn;       /* the connection's deadline record */
    int heavy_granted;   /* a heavy route's place was handed to it while it waited */
    char method[12];
    char url[200]; /* as sent, query included (cut past 199 bytes) */
} rg_req;

/* An answer made piece by piece while it is sent (http.c calls next from MHD's send callback):
 * a slow reader holds the producer's cursor and one piece, never the whole answer, and no
 * database connection between pieces. */
typedef struct rg_stream {
    /* Appends the next piece to out (about one stored document at most). 0: more follows; 1:
     * that was the last; -1: failed (the answer is cut short and the connection closed). */
    int (*next)(struct rg_stream *s, rg_buf *out);
    void (*free)(struct rg_stream *s);
} rg_stream;

typedef struct {
    int status;
    char *body; /* malloc'd */
    rg_stream *stream; /* instead of body: the answer made while it is sent (200 only) */
    const char *ctype;
    char allow[32];       /* for 405 */
    char location[64];    /* for 201 */
    int retry_after;      /* for 429, s */
    int www_authenticate; /* for 401 */
    int suspended;        /* no answer yet: the request waits for a heavy place (routes.c) */
} rg_reply;

/* ---- replies (reply.c) ---- */

void rg_reply_text(rg_reply *rp, int status, char *text, const char *ctype);
/* A 200 made while it is sent; takes s (freed by the sender, or here when rp has a body). */
void rg_reply_stream(rg_reply *rp, rg_stream *s, const char *ctype);
/* Takes the reference j. */
void rg_reply_json(rg_reply *rp, int status, json_t *j);
/* An error answer: the code's name and HTTP status from the table of errors.h. */
void rg_reply_error(rg_reply *rp, rg_status code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* A core error (validation: 400 naming the field, as RG_ETOOBIG: the request is what is wrong). */
void rg_reply_core_error(rg_reply *rp, const rg_error *err);
/* A store failure other than not-found or conflict. */
void rg_reply_store_error(rg_reply *rp, rg_status s);
void rg_reply_not_found(rg_reply *rp, const char *what, long long id);
/* A refusal of http_parse.c: its code, field and message. */
void rg_reply_verdict(rg_reply *rp, const rg_verdict *v);

/* ---- a route's call ---- */

/* What a handler gets: the request, its {id} when the route's path has one, a database
 * connection of the store's pool, and the reply to fill. */
typedef struct {
    rg_server *srv;
    struct MHD_Connection *c;
    sqlite3 *db;
    rg_req *r;
    long long id;
    rg_reply *rp;
} rg_call;

typedef void (*rg_handler)(rg_call *k);

/* One route: a row of the table in routes.c, from which the router, the dispatch, the role a
 * request needs, the 405's Allow header and the route list of docs/API.md all come. A path
 * takes an id where it has the segment {id}. */
typedef struct {
    const char *method; /* GET (which answers HEAD too), POST or DELETE */
    const char *path;   /* e.g. /v1/jobs/{id}/result: exact segment counts */
    rg_handler handler;
    rg_role role;       /* the least role that may ask; RG_ROLE_NONE: public, no token */
    const char *query;  /* the query parameters it takes, comma-separated ("" none) */
    int heavy;          /* reads the store in proportion to a page: --heavy-requests at once */
} rg_route;

/* The table, n rows. */
const rg_route *rg_routes(int *n);
/* Whether a path is one that any client may read without a token: a public route, or what is
 * no API route (the web page's files and shells, whose data come from /v1, and 404s). Decided
 * by the router's own parser, so that no spelling of a path (//v1/jobs, a trailing slash)
 * reaches an API route as a public one. */
int rg_route_public(const char *url);
/* The role a request needs, decided before its body is read: its route's; for a method its path
 * does not take (405 later) and for what is no API route, RG_ROLE_NONE to read and
 * RG_ROLE_MEMBER to write. */
rg_role rg_route_role(const char *method, const char *url);
/* Answers a whole request: routes it (the web page for what is no API route), checks its method
 * and query parameters, and runs its handler. */
void rg_route_dispatch(rg_server *srv, struct MHD_Connection *c, const char *url,
                       const char *method, rg_req *r, rg_reply *rp);

/* Resumes every request waiting for a heavy place (at shutdown: they answer 503 then). */
void rg_route_release_waiters(rg_server *srv);

/* ---- request helpers (reply.c) ---- */

/* A query argument, NULL when absent or empty. */
const char *rg_arg(struct MHD_Connection *c, const char *name);
/* The body as a JSON object, or an error reply (413 from the buffer, 400 malformed). */
json_t *rg_body_json(rg_req *r, rg_reply *rp);
/* Takes the request's "label" out of body (it names a job or sweep for its submitter and is no
 * parameter): into label[129], "" when absent. -1 with an error reply when it is not a short
 * printable string. */
int rg_take_label(json_t *body, char label[129], rg_reply *rp);
/* Whether l is a label: a string of 1 to 128 printable characters. */
int rg_label_ok(const json_t *l);
/* Who submits, with the caps that apply to them (an admin's own work is not capped). */
rg_submitter rg_submitter_of(rg_server *srv, const rg_req *r, const char *label);
/* 429: what is over its cap, and when to try again (the excess shared by the workers). */
void rg_reply_quota(rg_server *srv, rg_reply *rp, const rg_quota_excess *ex);
/* The query arguments, each parsed by http_parse.c's rg_query_* of the same name; -1 with the
 * refusal answered (a 400 naming the argument). */
/* limit (1..1000, default: untouched) and after (the "next" of the previous page). */
int rg_page_args(struct MHD_Connection *c, rg_reply *rp, long long *limit, long long *after);
/* A listing's filters (GET /v1/jobs with_status, /v1/sweeps), paging, order and since into f. */
int rg_listing_args(struct MHD_Connection *c, rg_reply *rp, int with_status, rg_job_filter *f,
                    long long *limit, long long *after);
/* alpha, beta and (when k is not NULL) kappa filters: NaN when absent. */
int rg_real_args(struct MHD_Connection *c, rg_reply *rp, double *a, double *b, double *k);
/* The kind filter (NULL when absent). */
int rg_kind_arg(struct MHD_Connection *c, rg_reply *rp, const char **kind);
/* The quantity list (NULL when absent). */
int rg_quantity_arg(struct MHD_Connection *c, rg_reply *rp, const char **q);
/* format=json|csv into *csv. */
int rg_format_arg(struct MHD_Connection *c, rg_reply *rp, int *csv);

/* ---- the handlers ---- */

void rg_api_post_job(rg_call *k);
void rg_api_list_jobs(rg_call *k);
void rg_api_get_job(rg_call *k);
void rg_api_cancel_job(rg_call *k);
/* POST /v1/jobs/{id}/labels and /v1/sweeps/{id}/labels (api_labels.c). */
void rg_api_job_labels(rg_call *k);
void rg_api_sweep_labels(rg_call *k);
void rg_api_get_result(rg_call *k);
/* The stored document of job id, or an error reply: 404 unknown, 409 no result (yet). */
json_t *rg_api_load_doc(sqlite3 *db, long long id, rg_reply *rp);
void rg_api_get_curves(rg_call *k);
void rg_api_get_distributions(rg_call *k);
void rg_api_find_curves(rg_call *k);
void rg_api_post_sweep(rg_call *k);
void rg_api_list_sweeps(rg_call *k);
void rg_api_get_sweep(rg_call *k);
void rg_api_healthz(rg_call *k);
void rg_api_metrics(rg_call *k);

#endif
