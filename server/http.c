/* http.c — the HTTP front over libmicrohttpd: what is checked before a request's body is read
 * (the raw URI, Host, Origin, the token and the role its route needs; what needs no connection
 * is in http_parse.c), the connections' deadline, MHD's callbacks and the listening socket. The routes are a table (routes.c), their
 * handlers one file per resource (api_*.c); docs/DESIGN.md, "Jobs, documents and the API
 * contract", says what they answer.
 *
 * MHD runs a pool of threads (internal polling, epoll where available); each request is
 * answered from the store and never runs a job. Bodies go into an rg_buf capped at 1 MiB: an
 * overflowing body is read to its end and answered 413. Every answer is JSON (errors as
 * {"error":{"code","message","field"}}) except CSV variants and /metrics. One log line per
 * request is written when MHD says the request is complete.
 *
 * Status codes: 200 ok / cache hit, 201 created (new job, re-run of a failed/cancelled one,
 * new sweep), 202 cancel requested for a running job, 400 bad input (field named), 404
 * unknown path or id, 405 wrong method (Allow given), 409 the job is not in a state that has
 * the thing asked (result of a queued job, cancel of a succeeded one), 413 body over 1 MiB,
 * 500/503 store failures. */
#include <arpa/inet.h>
#include <errno.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "api.h"
#include "buf.h"
#include "http_parse.h"

/* ---- what is checked before a request's body is read ---- */

static const char *header(struct MHD_Connection *c, const char *name)
{
    return MHD_lookup_connection_value(c, MHD_HEADER_KIND, name);
}

/* The number of users, from the cache when it is fresh and not 0. */
static rg_status user_count(rg_server *srv, int64_t *n)
{
    rg_auth_cache *ac = &srv->auth;
    double now = rg_now();
    pthread_mutex_lock(&ac->mu);
    int fresh = now < ac->users_until;
    *n = ac->users;
    pthread_mutex_unlock(&ac->mu);
    if (fresh)
        return RG_OK;
    sqlite3 *db = rg_store_get(&srv->store);
    rg_status st = db ? rg_store_user_count(db, n) : RG_ESTORE;
    rg_store_put(&srv->store, db);
    if (st == RG_OK && *n > 0) { /* no accounts is never cached: the first one counts at once */
        pthread_mutex_lock(&ac->mu);
        ac->users = *n;
        ac->users_until = now + RG_AUTH_TTL;
        pthread_mutex_unlock(&ac->mu);
    }
    return st;
}

/* The user of a token hash, from the cache when it is fresh (slot by the hash's first bytes). */
static rg_status user_by_token(rg_server *srv, const char *hash, rg_user *u)
{
    rg_auth_cache *ac = &srv->auth;
    unsigned k = 0;
    for (int i = 0; i < 4; i++) /* the hash is uniform: its first hex digits pick the slot */
        k = k * 16 + (unsigned)(hash[i] <= '9' ? hash[i] - '0' : hash[i] - 'a' + 10);
    k %= RG_AUTH_SLOTS;
    double now = rg_now();
    pthread_mutex_lock(&ac->mu);
    int hit = now < ac->slot[k].until && strcmp(ac->slot[k].hash, hash) == 0;
    if (hit)
        *u = ac->slot[k].user;
    pthread_mutex_unlock(&ac->mu);
    if (hit)
        return RG_OK;
    sqlite3 *db = rg_store_get(&srv->store);
    rg_status st = db ? rg_store_user_by_token(db, hash, u) : RG_ESTORE;
    rg_store_put(&srv->store, db);
    if (st == RG_OK) {
        pthread_mutex_lock(&ac->mu);
        memcpy(ac->slot[k].hash, hash, sizeof ac->slot[k].hash);
        ac->slot[k].user = *u;
        ac->slot[k].until = now + RG_AUTH_TTL;
        pthread_mutex_unlock(&ac->mu);
    }
    return st;
}

/* Who asks: the token's user, or nobody when the daemon has no accounts. 0, or -1 with rp set. */
static int authenticate(rg_server *srv, const rg_head *hd, const char *url, rg_req *r,
                        rg_reply *rp)
{
    memset(&r->user, 0, sizeof r->user);
    int64_t users = 1;
    if (!srv->http.require_auth && user_count(srv, &users) != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return -1;
    }
    if (users == 0) { /* no accounts: everyone on this machine may do everything, token or not */
        r->user.role = RG_ROLE_ADMIN;
        return 0;
    }
    const char *token;
    rg_verdict v;
    if (rg_authorization(hd->authorization, url, &token, &v)) {
        rp->www_authenticate = 1;
        rg_reply_verdict(rp, &v);
        return -1;
    }
    if (token == NULL) { /* a public path without a token */
        r->user.role = RG_ROLE_NONE;
        return 0;
    }
    char hash[RG_HASH_HEX];
    rg_status st = rg_sha256_hex(token, RG_TOKEN_LEN, hash);
    if (st == RG_OK)
        st = user_by_token(srv, hash, &r->user);
    if (st == RG_ENOTFOUND) {
        rp->www_authenticate = 1;
        rg_reply_error(rp, RG_EUNAUTH, "Authorization", "unknown token");
        return -1;
    }
    if (st != RG_OK) {
        rg_reply_store_error(rp, st);
        return -1;
    }
    return 0;
}

static enum MHD_Result head_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                   const char *value)
{
    (void)kind;
    rg_head_add(cls, key, value);
    return MHD_YES;
}

/* The checks of a request's head, before its body is read: the raw URI, the framing, Host and
 * Origin (http_parse.c), the token and its role, the body's type and declared size. Fills rp
 * when the request is refused. */
static void check_head(rg_server *srv, struct MHD_Connection *c, const char *url,
                       const char *method, rg_req *r, rg_reply *rp)
{
    if (r->bad_uri) {
        rg_reply_error(rp, RG_EBADREQ, "path", "%s", r->bad_uri);
        return;
    }
    rg_head hd = {0};
    MHD_get_connection_values(c, MHD_HEADER_KIND, head_header, &hd);
    rg_verdict v;
    if (rg_head_check_front(&srv->http, &hd, &v)) {
        rg_reply_verdict(rp, &v);
        return;
    }
    if (authenticate(srv, &hd, url, r, rp))
        return;
    rg_role need = rg_route_role(method, url);
    if (need != RG_ROLE_NONE && r->user.role == RG_ROLE_NONE) {
        rp->www_authenticate = 1;
        rg_reply_error(rp, RG_EUNAUTH, "Authorization", "a token is needed");
        return;
    }
    if (r->user.role < need) {
        if (need == RG_ROLE_MEMBER)
            rg_reply_error(rp, RG_EFORBIDDEN, "Authorization",
                           "user %s is a %s: submitting and cancelling take a member or an admin",
                           r->user.name, rg_role_name(r->user.role));
        else
            rg_reply_error(rp, RG_EFORBIDDEN, "Authorization", "user %s is a %s: %s %s takes %s",
                           r->user.name, rg_role_name(r->user.role), method, url,
                           rg_role_name(need));
        return;
    }
    if (rg_head_check_body(&hd, method, &v))
        rg_reply_verdict(rp, &v);
}

/* ---- the connections' deadlines, rates and the connection limit ----
 *
 * Every connection has a record (rg_conn) in srv->conns. Its head must arrive within
 * --header-timeout of the connection's start or of its previous answer, the body within
 * --body-timeout of the head plus its length at --min-rate, both within --request-timeout;
 * an answer must be sent within --send-timeout and, past its first --header-timeout seconds,
 * at --min-rate on average. MHD's own timeout restarts with every byte: a client trickling a
 * byte a second would keep a connection for ever without these. At the connection limit, a
 * new connection closes the one that has waited longest for a head (idle or trickling): the
 * clients that send their request at once are the ones served. */

static void conn_phase(rg_server *srv, rg_conn *k, rg_conn_phase phase, double deadline)
{
    if (k == NULL)
        return;
    pthread_mutex_lock(&srv->conn_mu);
    k->phase = phase;
    k->deadline = deadline;
    if (phase == RG_CONN_SENDING) {
        k->send_t0 = rg_now();
        atomic_store(&k->sent, 0);
    }
    pthread_mutex_unlock(&srv->conn_mu);
}

/* The next request's window on a connection (at its start, and after each answer). */
static void conn_idle(rg_server *srv, rg_conn *k)
{
    if (k == NULL)
        return;
    const rg_http_config *h = &srv->http;
    double now = rg_now();
    pthread_mutex_lock(&srv->conn_mu);
    k->phase = RG_CONN_HEAD;
    k->since = now;
    k->deadline = now + (h->header_timeout < h->request_timeout ? h->header_timeout
                                                                 : h->request_timeout);
    pthread_mutex_unlock(&srv->conn_mu);
}

/* The head is in: the body has body_timeout plus its length at min_rate, within the request's
 * whole window. */
static void conn_body(rg_server *srv, rg_conn *k, struct MHD_Connection *c)
{
    if (k == NULL)
        return;
    const rg_http_config *h = &srv->http;
    const char *cl = header(c, "Content-Length");
    double len = cl ? strtod(cl, NULL) : 0;
    double by = rg_now() + h->body_timeout + (h->min_rate > 0 ? len / h->min_rate : 0);
    pthread_mutex_lock(&srv->conn_mu);
    double whole = k->since + h->request_timeout;
    k->phase = RG_CONN_BODY;
    k->deadline = by < whole ? by : whole;
    pthread_mutex_unlock(&srv->conn_mu);
}

/* Shuts a connection down so that MHD closes it at once, with a reset (conn_mu held): as nginx's
 * reset_timedout_connection, what the kernel still holds for a slow reader is dropped, not sent
 * ahead of a FIN the client would only see once it has read it all. */
static void conn_cut(rg_conn *k)
{
    struct linger now = {1, 0};
    setsockopt(k->fd, SOL_SOCKET, SO_LINGER, &now, sizeof now);
    shutdown(k->fd, SHUT_RDWR);
    k->reaped = 1;
}

/* At the soft limit (conn_mu held): the connection that has waited longest for its request (a
 * head or a body still coming) is shut down, so that the new one, likely a client with its
 * request ready, is served. */
static void evict_one(rg_server *srv)
{
    rg_conn *victim = NULL;
    for (rg_conn *k = srv->conns; k; k = k->next)
        if ((k->phase == RG_CONN_HEAD || k->phase == RG_CONN_BODY) && !k->reaped &&
            (victim == NULL || k->since < victim->since))
            victim = k;
    if (victim) {
        conn_cut(victim);
        atomic_fetch_add(&srv->connections_evicted, 1);
    }
}

/* Connections past which a new one evicts another: MHD's own limit less what its pool threads
 * may hold unevenly, so that MHD never stops accepting. */
static int soft_limit(const rg_http_config *h, int threads)
{
    int margin = (int)h->conn_limit / 16 > 2 * threads ? (int)h->conn_limit / 16 : 2 * threads;
    int soft = (int)h->conn_limit - margin;
    return soft > 1 ? soft : 1;
}

static void conn_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                        enum MHD_ConnectionNotificationCode code)
{
    rg_server *srv = cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        rg_conn *k = calloc(1, sizeof *k);
        const union MHD_ConnectionInfo *ci =
            MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (k == NULL || ci == NULL) {
            free(k);
            return; /* without a record the connection has MHD's idle timeout only */
        }
        k->fd = ci->connect_fd;
        *socket_context = k;
        conn_idle(srv, k);
        pthread_mutex_lock(&srv->conn_mu);
        if (++srv->n_conns > srv->soft_conns)
            evict_one(srv);
        k->next = srv->conns;
        if (srv->conns)
            srv->conns->prev = k;
        srv->conns = k;
        pthread_mutex_unlock(&srv->conn_mu);
    } else if (code == MHD_CONNECTION_NOTIFY_CLOSED && *socket_context) {
        /* MHD says so before it closes the socket: under conn_mu the reaper never shuts down a
         * descriptor that was closed and reused. */
        rg_conn *k = *socket_context;
        pthread_mutex_lock(&srv->conn_mu);
        srv->n_conns--;
        if (k->prev)
            k->prev->next = k->next;
        else
            srv->conns = k->next;
        if (k->next)
            k->next->prev = k->prev;
        pthread_mutex_unlock(&srv->conn_mu);
        free(k);
        *socket_context = NULL;
    }
}

/* Whether connection k is past its deadline or below the minimum rate at now (conn_mu held). */
static int conn_late(const rg_http_config *h, const rg_conn *k, double now)
{
    if (k->phase == RG_CONN_HEAD || k->phase == RG_CONN_BODY)
        return k->deadline < now;
    if (k->phase != RG_CONN_SENDING)
        return 0;
    double t = now - k->send_t0;
    return t > h->send_timeout ||
           (t > h->header_timeout && (double)atomic_load(&k->sent) < h->min_rate * t);
}

/* Shuts down every connection past its deadline or below the minimum rate. */
static void *reaper(void *arg)
{
    rg_server *srv = arg;
    while (!atomic_load(&srv->stopping)) {
        struct timespec ts = {0, 200 * 1000 * 1000};
        nanosleep(&ts, NULL);
        double now = rg_now();
        pthread_mutex_lock(&srv->conn_mu);
        for (rg_conn *k = srv->conns; k; k = k->next)
            if (!k->reaped && conn_late(&srv->http, k, now)) {
                conn_cut(k);
                atomic_fetch_add(&srv->connections_reaped, 1);
            }
        pthread_mutex_unlock(&srv->conn_mu);
    }
    return NULL;
}

/* ---- MHD's callbacks ---- */

/* ---- sending: every answer through one bounded sender ---- */

#define RG_SEND_BLOCK (32 * 1024) /* what MHD asks of the sender at a time */
#define RG_PIECE_MAX ((size_t)64 << 20) /* one stream piece: a stored document at most */

/* An answer as MHD sends it: a whole text, or a stream's current piece. Its bytes count in
 * srv->response_bytes while held, for --max-response-memory. */
typedef struct {
    rg_server *srv;
    rg_conn *conn; /* valid while MHD calls read (the connection is open then) */
    rg_stream *stream;
    char *text; /* the text, or the piece being sent (malloc'd) */
    size_t len, off, counted;
    int done;
} sender;

static void sender_hold(sender *s, char *text, size_t len)
{
    atomic_fetch_sub(&s->srv->response_bytes, (long long)s->counted);
    free(s->text);
    s->text = text;
    s->len = len;
    s->off = 0;
    s->counted = len;
    atomic_fetch_add(&s->srv->response_bytes, (long long)len);
}

static ssize_t sender_read(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)pos;
    sender *s = cls;
    while (s->off == s->len) {
        if (s->stream == NULL || s->done)
            return MHD_CONTENT_READER_END_OF_STREAM;
        rg_buf piece;
        rg_buf_init(&piece, RG_PIECE_MAX);
        int r = s->stream->next(s->stream, &piece);
        size_t n = piece.len;
        char *t = rg_buf_take(&piece);
        if (r < 0 || t == NULL) {
            free(t);
            rg_log("http: an answer could not be made to its end; the connection is closed");
            return MHD_CONTENT_READER_END_WITH_ERROR;
        }
        s->done = r == 1;
        sender_hold(s, t, n);
    }
    size_t n = s->len - s->off < max ? s->len - s->off : max;
    memcpy(buf, s->text + s->off, n);
    s->off += n;
    if (s->conn)
        atomic_fetch_add(&s->conn->sent, (long long)n);
    return (ssize_t)n;
}

static void sender_free(void *cls)
{
    sender *s = cls;
    sender_hold(s, NULL, 0);
    if (s->stream)
        s->stream->free(s->stream);
    free(s);
}

/* Whether an answer of len more bytes would pass --max-response-memory. */
static int over_memory(rg_server *srv, size_t len)
{
    return (double)atomic_load(&srv->response_bytes) + (double)len > srv->http.response_memory;
}

static enum MHD_Result send_reply(rg_server *srv, struct MHD_Connection *c, rg_req *r,
                                  rg_reply *rp)
{
    if (rp->body == NULL && rp->stream == NULL)
        rg_reply_error(rp, RG_EINTERNAL, "", "no reply");
    size_t len = rp->body ? strlen(rp->body) : 0;
    /* A stream's first piece is not known yet: it is admitted while the held bytes are under
     * the cap by at least one block. */
    if (rp->status < 400 && over_memory(srv, rp->stream ? RG_SEND_BLOCK : len)) {
        if (rp->stream)
            rp->stream->free(rp->stream);
        rp->stream = NULL;
        free(rp->body);
        rp->body = NULL;
        rp->ctype = NULL;
        rp->retry_after = 1;
        rg_reply_error(rp, RG_EBUSY, "", "the daemon holds its most answer memory (%.0f MiB, "
                       "--max-response-memory); try again in a second",
                       srv->http.response_memory / 1048576);
        len = strlen(rp->body);
    }
    sender *s = calloc(1, sizeof *s);
    if (s == NULL) {
        free(rp->body);
        if (rp->stream)
            rp->stream->free(rp->stream);
        return MHD_NO;
    }
    s->srv = srv;
    s->conn = r->conn;
    s->stream = rp->stream;
    if (rp->body)
        sender_hold(s, rp->body, len);
    struct MHD_Response *resp = MHD_create_response_from_callback(
        rp->stream ? MHD_SIZE_UNKNOWN : len, RG_SEND_BLOCK, sender_read, s, sender_free);
    if (resp == NULL) {
        sender_free(s);
        return MHD_NO;
    }
    MHD_add_response_header(resp, "Content-Type", rp->ctype ? rp->ctype : "application/json");
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    if (rp->allow[0])
        MHD_add_response_header(resp, "Allow", rp->allow);
    if (rp->location[0])
        MHD_add_response_header(resp, "Location", rp->location);
    if (rp->www_authenticate)
        MHD_add_response_header(resp, "WWW-Authenticate", "Bearer realm=\"roughgas\"");
    if (rp->retry_after > 0) {
        char ra[16];
        snprintf(ra, sizeof ra, "%d", rp->retry_after);
        MHD_add_response_header(resp, "Retry-After", ra);
    }
    r->status = rp->status;
    conn_phase(srv, r->conn, RG_CONN_SENDING, 0);
    enum MHD_Result ret = MHD_queue_response(c, (unsigned)rp->status, resp);
    MHD_destroy_response(resp);
    return ret;
}

static enum MHD_Result handler(void *cls, struct MHD_Connection *c, const char *url,
                               const char *method, const char *version, const char *upload_data,
                               size_t *upload_data_size, void **con_cls)
{
    (void)version;
    rg_server *srv = cls;
    rg_req *r = *con_cls;
    if (r == NULL) /* uri_log could not allocate */
        return MHD_NO;
    if (!r->started) {
        /* The head is complete: refuse now what can be refused without the body (MHD then
         * answers without reading it and closes the connection). */
        r->started = 1;
        snprintf(r->method, sizeof r->method, "%s", method);
        rg_reply rp = {0};
        if (atomic_load(&srv->stopping))
            rg_reply_error(&rp, RG_ESHUTDOWN, "", "the daemon is stopping");
        else
            check_head(srv, c, url, method, r, &rp);
        if (rp.status)
            return send_reply(srv, c, r, &rp);
        conn_body(srv, r->conn, c);
        return MHD_YES;
    }
    if (*upload_data_size) {
        /* Past the cap the buffer refuses and frees itself; the rest of the body is read and
         * dropped so that the 413 can be answered (a body without a Content-Length), up to
         * RG_MAX_DROP, past which the connection is simply closed. */
        rg_status add = rg_buf_add(&r->body, upload_data, *upload_data_size);
        if (add == RG_ENOMEM)
            r->nomem = 1;
        if (add == RG_ETOOBIG) {
            r->dropped += *upload_data_size;
            if (r->dropped > RG_MAX_DROP)
                return MHD_NO;
        }
        *upload_data_size = 0;
        return MHD_YES;
    }
    /* The request is whole: the handler's time is the daemon's own, then the send deadline. */
    conn_phase(srv, r->conn, RG_CONN_HANDLING, 0);
    rg_reply rp = {0};
    if (atomic_load(&srv->stopping))
        rg_reply_error(&rp, RG_ESHUTDOWN, "", "the daemon is stopping");
    else
        rg_route_dispatch(srv, c, url, method, r, &rp);
    if (rp.suspended) /* waiting for a heavy place: MHD calls again once it is resumed */
        return MHD_YES;
    return send_reply(srv, c, r, &rp);
}

/* MHD's first call for a request, with the URI as sent (query included): the request's
 * context starts here, so that the log line shows what was asked. */
static void *uri_log(void *cls, const char *uri, struct MHD_Connection *c)
{
    (void)cls;
    rg_req *r = calloc(1, sizeof *r);
    if (r == NULL)
        return NULL;
    rg_buf_init(&r->body, RG_MAX_BODY);
    r->t0 = rg_now();
    r->bad_uri = rg_uri_refusal(uri);
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    r->conn = ci ? ci->socket_context : NULL;
    snprintf(r->method, sizeof r->method, "?");
    snprintf(r->url, sizeof r->url, "%s", uri);
    return r;
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    (void)c;
    rg_server *srv = cls;
    rg_req *r = *con_cls;
    if (r == NULL)
        return;
    conn_idle(srv, r->conn);
    atomic_fetch_add(&srv->requests_total, 1);
    if (r->status >= 400 && r->status < 500)
        atomic_fetch_add(&srv->requests_4xx, 1);
    else if (r->status >= 500)
        atomic_fetch_add(&srv->requests_5xx, 1);
    rg_log("http %s %s %d %.2f ms%s%s%s", r->method, r->url, r->status, (rg_now() - r->t0) * 1e3,
           r->user.name[0] ? " user " : "", r->user.name,
           toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " (connection ended early)");
    rg_buf_free(&r->body);
    free(r);
    *con_cls = NULL;
}

/* ---- listening ---- */

/* Parses one HOST:PORT and binds and listens on it into *a. 0, or -1 with msg. */
static int bind_one(const char *listen_at, int v6only, rg_listen_addr *a, int *loopback,
                    char *msg, size_t msg_size)
{
    char host[128];
    const char *port_s;
    if (listen_at[0] == '[') { /* [v6]:port */
        const char *e = strchr(listen_at, ']');
        if (e == NULL || e[1] != ':' || (size_t)(e - listen_at - 1) >= sizeof host) {
            snprintf(msg, msg_size, "--listen wants [IPv6]:PORT, got \"%s\"", listen_at);
            return -1;
        }
        snprintf(host, sizeof host, "%.*s", (int)(e - listen_at - 1), listen_at + 1);
        port_s = e + 2;
    } else {
        const char *colon = strrchr(listen_at, ':');
        if (colon == NULL || (size_t)(colon - listen_at) >= sizeof host ||
            memchr(listen_at, ':', (size_t)(colon - listen_at))) {
            snprintf(msg, msg_size,
                     "--listen wants HOST:PORT (an IPv6 address in brackets: [::1]:8080), got "
                     "\"%s\"", listen_at);
            return -1;
        }
        snprintf(host, sizeof host, "%.*s", (int)(colon - listen_at), listen_at);
        port_s = colon + 1;
    }
    char *end;
    long port = strtol(port_s, &end, 10);
    if (*port_s == '\0' || *end || port < 0 || port > 65535) {
        snprintf(msg, msg_size, "--listen: \"%s\" is not a port (0 to 65535)", port_s);
        return -1;
    }
    snprintf(a->host, sizeof a->host, "%s", strcmp(host, "localhost") == 0 ? "127.0.0.1" : host);
    struct sockaddr_storage ss;
    memset(&ss, 0, sizeof ss);
    socklen_t slen;
    struct sockaddr_in *a4 = (struct sockaddr_in *)&ss;
    struct sockaddr_in6 *a6 = (struct sockaddr_in6 *)&ss;
    if (inet_pton(AF_INET, a->host, &a4->sin_addr) == 1) {
        a4->sin_family = AF_INET;
        a4->sin_port = htons((uint16_t)port);
        slen = sizeof *a4;
        a->ipv6 = a->dual = 0;
        *loopback = (ntohl(a4->sin_addr.s_addr) >> 24) == 127;
    } else if (inet_pton(AF_INET6, a->host, &a6->sin6_addr) == 1) {
        a6->sin6_family = AF_INET6;
        a6->sin6_port = htons((uint16_t)port);
        slen = sizeof *a6;
        a->ipv6 = 1;
        /* [::] takes IPv4 as well unless --listen-v6only: one address for both families, as a
         * user who writes "any address" means. A specific IPv6 address never sees IPv4. */
        a->dual = !v6only && IN6_IS_ADDR_UNSPECIFIED(&a6->sin6_addr);
        *loopback = IN6_IS_ADDR_LOOPBACK(&a6->sin6_addr);
    } else {
        snprintf(msg, msg_size, "--listen: \"%s\" is not an IPv4 or IPv6 address", host);
        return -1;
    }
    /* Non-blocking: MHD's pool threads all watch it, and the one that loses a race to accept()
     * must not sleep in it. A deep backlog (the kernel caps it at somaxconn): under a flood of
     * reconnections a full one drops a new client's SYN, which it resends only a second later. */
    int fd = socket(ss.ss_family, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    int one = 1, v6 = !a->dual;
    if (fd < 0 || setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        (a->ipv6 && setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &v6, sizeof v6) != 0) ||
        bind(fd, (struct sockaddr *)&ss, slen) != 0 || listen(fd, 4096) != 0) {
        snprintf(msg, msg_size, "cannot listen on %s: %s", listen_at, strerror(errno));
        if (fd >= 0)
            close(fd);
        return -1;
    }
    getsockname(fd, (struct sockaddr *)&ss, &slen);
    a->port = ntohs(a->ipv6 ? a6->sin6_port : a4->sin_port);
    a->fd = fd;
    return 0;
}

int rg_http_bind(rg_server *srv, const char *const *listen_at, int n, char *msg, size_t msg_size)
{
    rg_http_config *h = &srv->http;
    if (n < 1 || n > RG_MAX_LISTEN) {
        snprintf(msg, msg_size, "--listen: 1 to %d addresses, got %d", RG_MAX_LISTEN, n);
        return -1;
    }
    h->loopback = 1;
    for (int i = 0; i < n; i++) {
        int loopback = 0;
        if (bind_one(listen_at[i], h->v6only, &h->addr[i], &loopback, msg, msg_size) != 0) {
            while (i-- > 0)
                close(h->addr[i].fd);
            return -1;
        }
        h->loopback &= loopback;
    }
    h->n_addr = n;
    snprintf(h->host, sizeof h->host, "%s", h->addr[0].host);
    h->ipv6 = h->addr[0].ipv6;
    h->port = h->addr[0].port;
    return 0;
}

/* One MHD daemon on address a: its own pool of threads. NULL when MHD refuses. */
static struct MHD_Daemon *start_one(rg_server *srv, const rg_listen_addr *a, int threads)
{
    rg_http_config *h = &srv->http;
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ITC | MHD_USE_ERROR_LOG |
                     MHD_ALLOW_SUSPEND_RESUME;
    if (MHD_is_feature_supported(MHD_FEATURE_EPOLL) == MHD_YES)
        flags |= MHD_USE_EPOLL;
    if (a->ipv6)
        flags |= MHD_USE_IPv6;
    if (h->tls_cert)
        flags |= MHD_USE_TLS;
    /* MHD's idle timeout (it restarts with every byte) only as a backstop: the reaper keeps the
     * deadlines, and a shorter one would close a connection whose handler ran long. */
    unsigned timeout = h->request_timeout >= 1 ? (unsigned)h->request_timeout : 1;
    struct MHD_OptionItem tls[] = {
        {h->tls_cert ? MHD_OPTION_HTTPS_MEM_CERT : MHD_OPTION_END, 0, h->tls_cert},
        {MHD_OPTION_HTTPS_MEM_KEY, 0, h->tls_key},
        {MHD_OPTION_END, 0, NULL},
    };
    return MHD_start_daemon(
        flags, 0, NULL, NULL, handler, srv,
        MHD_OPTION_LISTEN_SOCKET, a->fd,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)threads,
        MHD_OPTION_CONNECTION_TIMEOUT, timeout,
        MHD_OPTION_CONNECTION_LIMIT, h->conn_limit,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, h->per_ip_limit,
        MHD_OPTION_NOTIFY_COMPLETED, completed, srv,
        MHD_OPTION_NOTIFY_CONNECTION, conn_notify, srv,
        MHD_OPTION_URI_LOG_CALLBACK, uri_log, srv,
        MHD_OPTION_ARRAY, tls,
        MHD_OPTION_END);
}

static void stop_daemons(rg_server *srv)
{
    for (int i = 0; i < srv->http.n_addr; i++) /* stop accepting everywhere first */
        if (srv->http.addr[i].mhd)
            MHD_quiesce_daemon(srv->http.addr[i].mhd);
    for (int i = 0; i < srv->http.n_addr; i++) {
        if (srv->http.addr[i].mhd)
            MHD_stop_daemon(srv->http.addr[i].mhd);
        srv->http.addr[i].mhd = NULL;
        close(srv->http.addr[i].fd);
    }
    srv->mhd = NULL;
}

int rg_http_start(rg_server *srv, int threads)
{
    rg_http_config *h = &srv->http;
    if (h->tls_cert && MHD_is_feature_supported(MHD_FEATURE_TLS) != MHD_YES) {
        rg_log("--tls-cert: this libmicrohttpd was built without TLS");
        return -1;
    }
    if (h->heavy_limit <= 0)
        h->heavy_limit = threads - 1 > 0 ? threads - 1 : 1;
    if (h->response_memory <= 0)
        h->response_memory = 256.0 * 1024 * 1024;
    srv->soft_conns = soft_limit(h, threads);
    pthread_mutex_init(&srv->conn_mu, NULL);
    pthread_mutex_init(&srv->auth.mu, NULL);
    pthread_mutex_init(&srv->heavy_mu, NULL);
    for (int i = 0; i < h->n_addr; i++) {
        rg_listen_addr *a = &h->addr[i];
        a->mhd = start_one(srv, a, threads);
        if (a->mhd == NULL) {
            rg_log("cannot serve on %s%s%s:%d (libmicrohttpd refused the options; see above)",
                   a->ipv6 ? "[" : "", a->host, a->ipv6 ? "]" : "", a->port);
            stop_daemons(srv);
            return -1;
        }
        rg_log("listening on %s://%s%s%s:%d (%s)", h->tls_cert ? "https" : "http",
               a->ipv6 ? "[" : "", a->host, a->ipv6 ? "]" : "", a->port,
               a->dual ? "IPv6 and IPv4" : a->ipv6 ? "IPv6 only" : "IPv4");
    }
    srv->mhd = h->addr[0].mhd;
    if (pthread_create(&srv->reaper, NULL, reaper, srv) != 0) {
        rg_log("cannot start the connection reaper");
        stop_daemons(srv);
        return -1;
    }
    srv->reaper_started = 1;
    return 0;
}

int rg_http_port(rg_server *srv, int fallback)
{
    return srv->http.port > 0 ? srv->http.port : fallback;
}

void rg_http_stop(rg_server *srv)
{
    if (srv->mhd == NULL)
        return;
    if (srv->reaper_started) { /* stopping is set: it ends within 0.2 s */
        pthread_join(srv->reaper, NULL);
        srv->reaper_started = 0;
    }
    /* Stop accepting first, then let MHD close what is open (a suspended request is resumed to
     * answer "stopping"). */
    rg_route_release_waiters(srv);
    stop_daemons(srv);
}
