/* http.c — one libcurl easy handle per client connection; see http.h. */
#include "http.h"

#include <curl/curl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "buf.h"

/* The response goes into the capped buffer (core/buf.h): past the maximum the write callback
 * refuses and curl aborts the transfer. */
static size_t on_data(char *ptr, size_t size, size_t nmemb, void *userdata)
{
    size_t n = size * nmemb;
    return rg_buf_add(userdata, ptr, n) == RG_OK ? n : 0;
}

/* A bearer token goes into a header line: refuse anything that could end the line or is not
 * a printable character (RFC 6750's b64token is a subset of these). */
static int token_ok(const char *t)
{
    if (*t == '\0')
        return 0;
    for (; *t; t++)
        if (*t <= ' ' || *t > '~')
            return 0;
    return 1;
}

/* curl_slist_append that keeps the list (and sets *bad) when it cannot add the line. */
static struct curl_slist *append(struct curl_slist *l, const char *line, int *bad)
{
    struct curl_slist *n = *bad ? NULL : curl_slist_append(l, line);
    if (n == NULL)
        *bad = 1;
    return n ? n : l;
}

int rg_conn_open(rg_conn *c, const char *server, const char *token, char *errbuf,
                 size_t errsize)
{
    memset(c, 0, sizeof *c);
    size_t n = strlen(server);
    while (n > 0 && server[n - 1] == '/')
        n--;
    if (n == 0 || n >= sizeof c->base) {
        snprintf(errbuf, errsize, "bad server URL \"%s\"", server);
        return -1;
    }
    if (strncmp(server, "http://", 7) != 0 && strncmp(server, "https://", 8) != 0) {
        snprintf(errbuf, errsize, "server URL \"%s\" must start with http://", server);
        return -1;
    }
    if (token && !token_ok(token)) {
        snprintf(errbuf, errsize, "the token must be printable characters without spaces");
        return -1;
    }
    char auth[1100] = "";
    if (token && snprintf(auth, sizeof auth, "Authorization: Bearer %s", token) >= (int)sizeof auth) {
        snprintf(errbuf, errsize, "the token is longer than %zu characters", sizeof auth - 30);
        return -1;
    }
    memcpy(c->base, server, n);
    c->base[n] = '\0';
    c->timeout_ms = 120000;
    c->connect_ms = 5000;
    c->curl = curl_easy_init();
    /* Two header lists: every request has no Expect: 100-continue and the token; a request
     * with a body also says it is JSON (the daemon refuses a POST without it). */
    int bad = 0;
    struct curl_slist *h = append(NULL, "Expect:", &bad);
    if (token)
        h = append(h, auth, &bad);
    struct curl_slist *hj = append(NULL, "Content-Type: application/json", &bad);
    hj = append(hj, "Expect:", &bad);
    if (token)
        hj = append(hj, auth, &bad);
    if (c->curl == NULL || bad) {
        curl_slist_free_all(h);
        curl_slist_free_all(hj);
        curl_easy_cleanup(c->curl);
        c->curl = NULL;
        snprintf(errbuf, errsize, "out of memory initializing libcurl");
        return -1;
    }
    c->headers = h;
    c->headers_json = hj;
    return 0;
}

void rg_conn_close(rg_conn *c)
{
    if (c->curl)
        curl_easy_cleanup(c->curl);
    curl_slist_free_all(c->headers);
    curl_slist_free_all(c->headers_json);
    c->curl = NULL;
    c->headers = c->headers_json = NULL;
}

void rg_reply_free(rg_reply *r)
{
    free(r->body);
    r->body = NULL;
    r->len = 0;
}

int rg_conn_request(rg_conn *c, const char *method, const char *path, const char *body,
                    rg_reply *r)
{
    memset(r, 0, sizeof *r);
    snprintf(r->url, sizeof r->url, "%s%s", c->base, path);
    CURL *h = c->curl;
    rg_buf b;
    rg_buf_init(&b, RG_MAX_RESPONSE);
    char cerr[CURL_ERROR_SIZE] = "";

    /* The handle is reused for keep-alive; options are reset so one request's method or body
     * never leaks into the next. */
    curl_easy_reset(h);
    curl_easy_setopt(h, CURLOPT_URL, r->url);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, c->connect_ms);
    curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, c->timeout_ms);
    curl_easy_setopt(h, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(h, CURLOPT_HTTPHEADER,
                     (struct curl_slist *)(body ? c->headers_json : c->headers));
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &b);
    curl_easy_setopt(h, CURLOPT_ERRORBUFFER, cerr);
    curl_easy_setopt(h, CURLOPT_USERAGENT, "roughgas-client/1");
    curl_easy_setopt(h, CURLOPT_VERBOSE, (long)(c->verbose != 0));
    if (c->cacert)
        curl_easy_setopt(h, CURLOPT_CAINFO, c->cacert);
    if (c->insecure) {
        curl_easy_setopt(h, CURLOPT_SSL_VERIFYPEER, 0L);
        curl_easy_setopt(h, CURLOPT_SSL_VERIFYHOST, 0L);
    }
    if (strcmp(method, "GET") != 0)
        curl_easy_setopt(h, CURLOPT_CUSTOMREQUEST, method);
    if (body) {
        curl_easy_setopt(h, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(h, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)strlen(body));
    }

    CURLcode rc = curl_easy_perform(h);
    if (rc != CURLE_OK) {
        const char *why = b.overflow ? "response larger than the client's limit"
                          : cerr[0]  ? cerr
                                     : curl_easy_strerror(rc);
        snprintf(r->error, sizeof r->error, "%s %.300s: %.180s", method, r->url, why);
        r->tls_failed = rc == CURLE_PEER_FAILED_VERIFICATION || rc == CURLE_SSL_CONNECT_ERROR ||
                        rc == CURLE_SSL_CERTPROBLEM || rc == CURLE_SSL_CIPHER ||
                        rc == CURLE_SSL_CACERT_BADFILE || rc == CURLE_SSL_ISSUER_ERROR ||
                        rc == CURLE_SSL_CRL_BADFILE || rc == CURLE_SSL_PINNEDPUBKEYNOTMATCH ||
                        rc == CURLE_SSL_INVALIDCERTSTATUS || rc == CURLE_SSL_ENGINE_INITFAILED ||
                        rc == CURLE_USE_SSL_FAILED;
        rg_buf_free(&b);
        return -1;
    }
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &r->status);
    char *ct = NULL;
    curl_easy_getinfo(h, CURLINFO_CONTENT_TYPE, &ct);
    if (ct)
        snprintf(r->content_type, sizeof r->content_type, "%s", ct);
    r->len = b.len;
    r->body = rg_buf_take(&b);
    if (r->body == NULL) {
        snprintf(r->error, sizeof r->error, "out of memory");
        return -1;
    }
    return 0;
}

int rg_url_escape(const char *s, char *out, size_t size)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t j = 0;
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        int plain = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') ||
                    (ch >= '0' && ch <= '9') || ch == '-' || ch == '_' || ch == '.' || ch == '~';
        if (j + (plain ? 1 : 3) >= size)
            return -1;
        if (plain) {
            out[j++] = (char)ch;
        } else {
            out[j++] = '%';
            out[j++] = hex[ch >> 4];
            out[j++] = hex[ch & 15];
        }
    }
    out[j] = '\0';
    return 0;
}
