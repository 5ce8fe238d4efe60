/* http.h — the client's one HTTP connection to roughgasd (libcurl easy interface).
 *
 * One rg_conn holds one curl handle, so that a command that polls (wait, sweep --wait) reuses
 * the same keep-alive connection. Every request has a connect timeout and a total timeout, and
 * the response body is accumulated into a buffer with a maximum (past it the request fails
 * rather than eating the memory). */
#ifndef RG_CLIENT_HTTP_H
#define RG_CLIENT_HTTP_H

#include <stddef.h>

typedef struct {
    void *curl;          /* CURL * (kept opaque so callers need not include curl.h) */
    void *headers;       /* struct curl_slist *: no Expect: 100-continue, the token if any */
    void *headers_json;  /* the same and Content-Type: application/json, for a request body */
    char base[512];      /* the server URL without a trailing slash */
    long timeout_ms;     /* whole request */
    long connect_ms;     /* connection only */
    int verbose;         /* libcurl's trace of every exchange (headers sent and received) on stderr */
    const char *cacert;  /* CA bundle (PEM) for an https server, NULL: libcurl's default */
    int insecure;        /* an https server's certificate is not checked */
} rg_conn;

/* The answer to one request: status is the HTTP status, or 0 when the request never got an
 * answer (then `error` says why, naming the URL). body is NUL-terminated, malloc'd, owned by
 * the caller (rg_reply_free). */
typedef struct {
    long status;
    char *body;
    size_t len;
    char content_type[128];
    char url[1024];
    char error[512];
    int tls_failed; /* no answer because TLS failed (a certificate not trusted, a handshake) */
} rg_reply;

/* The default server when neither --server nor ROUGHGAS_SERVER is given. */
#define RG_DEFAULT_SERVER "http://127.0.0.1:8080"

/* Largest response body accepted (curves of long DSMC runs are a few MB). */
#define RG_MAX_RESPONSE ((size_t)256 * 1024 * 1024)

/* Opens a connection object for `server` ("http://host:port", a trailing slash is dropped).
 * With a token (NULL: none) every request sends "Authorization: Bearer TOKEN"; every request
 * with a body sends "Content-Type: application/json". Returns 0, or -1 with a message in
 * errbuf. curl_global_init must have been called. */
int rg_conn_open(rg_conn *c, const char *server, const char *token, char *errbuf,
                 size_t errsize);
void rg_conn_close(rg_conn *c);

/* Sends `method path` (path starts with "/", query included) with an optional JSON body and
 * fills *r. Returns 0 when an HTTP answer came back (whatever its status), -1 otherwise. */
int rg_conn_request(rg_conn *c, const char *method, const char *path, const char *body,
                    rg_reply *r);
void rg_reply_free(rg_reply *r);

/* Percent-encodes one path segment or query value into out (NUL-terminated). Returns 0, or -1
 * when it does not fit. */
int rg_url_escape(const char *s, char *out, size_t size);

#endif
