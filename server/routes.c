/* routes.c — the route table of the API and its router (docs/API.md lists the same routes; a
 * test holds the two together). A route is one row: method, path, handler, the role it needs
 * and its query parameters. The router, the dispatch, the role decision before the body and
 * the 405's Allow header all read the table. */
#include <stdio.h>
#include <string.h>

#include "api.h"
#include "buf.h"
#include "web.h"

/* GET first on each path: the Allow header lists a path's methods in table order. */
static const rg_route routes[] = {
    {"GET", "/healthz", rg_api_healthz, RG_ROLE_NONE, "", 0},
    {"GET", "/metrics", rg_api_metrics, RG_ROLE_READER, "", 0},
    {"GET", "/v1/jobs", rg_api_list_jobs, RG_ROLE_READER,
     "status,kind,limit,after,user,label,alpha,beta,since,order", 1},
    {"POST", "/v1/jobs", rg_api_post_job, RG_ROLE_MEMBER, "", 0},
    {"GET", "/v1/jobs/{id}", rg_api_get_job, RG_ROLE_READER, "", 0},
    /* a member withdraws their interest, an admin may stop it outright: the handler tells
     * them apart (docs/API.md, "Shared jobs") */
    {"DELETE", "/v1/jobs/{id}", rg_api_cancel_job, RG_ROLE_MEMBER, "force", 0},
    {"POST", "/v1/jobs/{id}/labels", rg_api_job_labels, RG_ROLE_MEMBER, "", 0},
    {"GET", "/v1/jobs/{id}/result", rg_api_get_result, RG_ROLE_READER, "", 1},
    {"GET", "/v1/jobs/{id}/curves", rg_api_get_curves, RG_ROLE_READER, "quantity,format", 1},
    {"GET", "/v1/jobs/{id}/distributions", rg_api_get_distributions, RG_ROLE_READER, "", 1},
    {"GET", "/v1/sweeps", rg_api_list_sweeps, RG_ROLE_READER,
     "kind,limit,after,user,label,alpha,beta,since,order", 1},
    {"POST", "/v1/sweeps", rg_api_post_sweep, RG_ROLE_MEMBER, "", 0},
    {"GET", "/v1/sweeps/{id}", rg_api_get_sweep, RG_ROLE_READER, "format", 1},
    {"POST", "/v1/sweeps/{id}/labels", rg_api_sweep_labels, RG_ROLE_MEMBER, "", 0},
    {"GET", "/v1/curves", rg_api_find_curves, RG_ROLE_READER,
     "kind,alpha,beta,kappa,quantity,limit,after,format", 1},
};
#define NROUTES ((int)(sizeof routes / sizeof routes[0]))
#define MAX_SEGS 4 /* the deepest path of the table */

const rg_route *rg_routes(int *n)
{
    *n = NROUTES;
    return routes;
}

/* A request's path in segments. */
typedef struct {
    int n; /* MAX_SEGS + 1: deeper than any route */
    const char *seg[MAX_SEGS];
    size_t len[MAX_SEGS];
} path_segs;

/* Splits url after its leading slashes; a trailing slash is ignored. */
static void split(const char *url, path_segs *p)
{
    p->n = 0;
    const char *s = url;
    while (*s == '/')
        s++;
    while (*s) {
        const char *e = strchr(s, '/');
        if (p->n == MAX_SEGS) {
            p->n = MAX_SEGS + 1;
            return;
        }
        p->seg[p->n] = s;
        p->len[p->n] = e ? (size_t)(e - s) : strlen(s);
        p->n++;
        if (e == NULL || e[1] == '\0')
            return;
        s = e + 1;
    }
}

/* Whether the route's path pattern fits the segments; *idseg gets its {id} segment. */
static int path_fits(const char *pattern, const path_segs *p, int *idseg)
{
    const char *s = pattern + 1;
    *idseg = -1;
    for (int i = 0; i < p->n; i++) {
        if (*s == '\0')
            return 0;
        const char *e = strchr(s, '/');
        size_t l = e ? (size_t)(e - s) : strlen(s);
        if (l == 4 && strncmp(s, "{id}", 4) == 0)
            *idseg = i;
        else if (l != p->len[i] || strncmp(s, p->seg[i], l) != 0)
            return 0;
        s += l + (e != NULL);
    }
    return *s == '\0' && p->n > 0;
}

static int method_fits(const char *row, const char *method)
{
    return strcmp(row, method) == 0 || (strcmp(row, "GET") == 0 && strcmp(method, "HEAD") == 0);
}

/* The row of (method, url), NULL when none. *path_known: some row has that path (then allow, if
 * not NULL, gets its methods); *idseg: the {id} segment, -1 when the path has none. */
static const rg_route *find(const char *method, const path_segs *p, int *path_known, int *idseg,
                            char *allow, size_t allow_size)
{
    const rg_route *hit = NULL;
    *path_known = 0;
    if (allow)
        allow[0] = '\0';
    for (int i = 0; i < NROUTES; i++) {
        int id;
        if (!path_fits(routes[i].path, p, &id))
            continue;
        *path_known = 1;
        *idseg = id;
        if (allow) {
            size_t l = strlen(allow);
            snprintf(allow + l, allow_size - l, "%s%s", l ? ", " : "", routes[i].method);
        }
        if (hit == NULL && method_fits(routes[i].method, method))
            hit = &routes[i];
    }
    return hit;
}

int rg_route_public(const char *url)
{
    path_segs p;
    split(url, &p);
    for (int i = 0; i < NROUTES; i++) {
        int id;
        if (path_fits(routes[i].path, &p, &id) && routes[i].role != RG_ROLE_NONE)
            return 0;
    }
    return 1;
}

static int is_write(const char *method)
{
    return strcmp(method, "POST") == 0 || strcmp(method, "DELETE") == 0 ||
           strcmp(method, "PUT") == 0 || strcmp(method, "PATCH") == 0;
}

rg_role rg_route_role(const char *method, const char *url)
{
    path_segs p;
    split(url, &p);
    int known, id;
    const rg_route *rt = find(method, &p, &known, &id, NULL, 0);
    if (rt)
        return rt->role;
    return is_write(method) ? RG_ROLE_MEMBER : RG_ROLE_NONE;
}

/* A decimal id in [1, 2^62]; 0 when s is not one. */
static long long parse_id(const char *s, size_t len)
{
    if (len == 0 || len > 18)
        return 0;
    long long v = 0;
    for (size_t i = 0; i < len; i++) {
        if (s[i] < '0' || s[i] > '9')
            return 0;
        v = v * 10 + (s[i] - '0');
    }
    return v;
}

typedef struct {
    const char *allowed;
    char bad[64];
} query_check;

static enum MHD_Result query_key(void *cls, enum MHD_ValueKind kind, const char *key,
                                 const char *value)
{
    (void)kind;
    (void)value;
    query_check *q = cls;
    if (rg_list_has(q->allowed, key, strlen(key)))
        return MHD_YES;
    snprintf(q->bad, sizeof q->bad, "%s", key);
    return MHD_NO;
}

/* A place among the heavy reads being answered: 0 when it has one; 1 when the request is
 * suspended until one is handed to it (MHD calls the handler again then, and no thread waits);
 * -1 with a 503 (Retry-After) when the queue of waiters is full. The light routes (/healthz, a
 * job's status, submissions) never wait behind the heavy ones. */
static int heavy_enter(rg_server *srv, struct MHD_Connection *c, rg_req *r, rg_reply *rp)
{
    if (r->heavy_granted)
        return 0;
    pthread_mutex_lock(&srv->heavy_mu);
    int got = srv->heavy_running < srv->http.heavy_limit && srv->heavy_nwait == 0;
    int queued = !got && srv->heavy_nwait < RG_HEAVY_QUEUE && !atomic_load(&srv->stopping);
    if (got) {
        srv->heavy_running++;
    } else if (queued) {
        /* Suspended under heavy_mu: heavy_leave cannot resume it before it is suspended. */
        struct rg_heavy_wait *w =
            &srv->heavy_wait[(srv->heavy_first + srv->heavy_nwait++) % RG_HEAVY_QUEUE];
        w->c = c;
        w->granted = &r->heavy_granted;
        MHD_suspend_connection(c);
    }
    pthread_mutex_unlock(&srv->heavy_mu);
    if (got)
        return 0;
    if (queued) {
        rp->suspended = 1;
        return 1;
    }
    rp->retry_after = 1;
    rg_reply_error(rp, RG_EBUSY, "", "%d heavy reads (listings, curves, results) wait already; "
                   "try again in a second", RG_HEAVY_QUEUE);
    return -1;
}

/* The place goes to the oldest waiter, else back to the pool. */
static void heavy_leave(rg_server *srv)
{
    pthread_mutex_lock(&srv->heavy_mu);
    if (srv->heavy_nwait > 0) {
        struct rg_heavy_wait *w = &srv->heavy_wait[srv->heavy_first];
        srv->heavy_first = (srv->heavy_first + 1) % RG_HEAVY_QUEUE;
        srv->heavy_nwait--;
        *w->granted = 1;
        MHD_resume_connection(w->c);
    } else {
        srv->heavy_running--;
    }
    pthread_mutex_unlock(&srv->heavy_mu);
}

void rg_route_release_waiters(rg_server *srv)
{
    pthread_mutex_lock(&srv->heavy_mu);
    while (srv->heavy_nwait > 0) {
        struct rg_heavy_wait *w = &srv->heavy_wait[srv->heavy_first];
        srv->heavy_first = (srv->heavy_first + 1) % RG_HEAVY_QUEUE;
        srv->heavy_nwait--;
        MHD_resume_connection(w->c); /* not granted: it answers "stopping" */
    }
    pthread_mutex_unlock(&srv->heavy_mu);
}

void rg_route_dispatch(rg_server *srv, struct MHD_Connection *c, const char *url,
                       const char *method, rg_req *r, rg_reply *rp)
{
    /* Which route, and which methods and query parameters it takes, before any database work. */
    path_segs p;
    split(url, &p);
    int known, idseg;
    const rg_route *rt = find(method, &p, &known, &idseg, rp->allow, sizeof rp->allow);
    if (!known) {
        rp->allow[0] = '\0';
        /* The web page (web.c): with its data only for a request that may read (no accounts,
         * or a reader's token); a browser's navigation sends none and gets the page's shell. */
        int heavy = strncmp(url, "/static/", 8) != 0; /* the page's lists read the store */
        if (heavy && heavy_enter(srv, c, r, rp))
            return;
        if (!rg_web_route(srv, c, url, method, r->user.role != RG_ROLE_NONE, &rp->status,
                          &rp->body, &rp->ctype))
            rg_reply_error(rp, RG_ENOTFOUND, "path", "no route %s %s", method, url);
        if (heavy)
            heavy_leave(srv);
        return;
    }
    if (rt == NULL) {
        rg_reply_error(rp, RG_EMETHOD, "method", "%s is not allowed here (allowed: %s)", method,
                       rp->allow);
        return;
    }
    rp->allow[0] = '\0'; /* only a 405 says Allow */
    query_check q = {rt->query, ""};
    MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, query_key, &q);
    if (q.bad[0]) {
        rg_reply_error(rp, RG_EBADREQ, q.bad, "unknown query parameter \"%s\" for %s %s (%s%s)",
                       q.bad, method, url, q.allowed[0] ? "it takes: " : "it takes none",
                       q.allowed);
        return;
    }
    if (rt->role != RG_ROLE_NONE && r->user.role == RG_ROLE_NONE) { /* check_head let nobody in */
        rp->www_authenticate = 1;
        rg_reply_error(rp, RG_EUNAUTH, "Authorization", "a token is needed");
        return;
    }
    rg_call k = {srv, c, NULL, r, 0, rp};
    if (idseg >= 0 && (k.id = parse_id(p.seg[idseg], p.len[idseg])) <= 0) {
        rg_reply_error(rp, RG_ENOTFOUND, "id", "\"%.*s\" is not an id", (int)p.len[idseg],
                       p.seg[idseg]);
        return;
    }
    if (rt->heavy && heavy_enter(srv, c, r, rp))
        return;
    k.db = rg_store_get(&srv->store);
    if (k.db == NULL)
        rg_reply_store_error(rp, RG_ESTORE);
    else
        rt->handler(&k);
    rg_store_put(&srv->store, k.db);
    if (rt->heavy)
        heavy_leave(srv);
}
