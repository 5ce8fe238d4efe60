/* fuzz_head.c — libFuzzer over a request's head as http.c checks it before the body is read
 * (http_parse.c): the input is "METHOD URI" and header lines "Name: value" (\n or \r\n; MHD's
 * trimming of the value mimicked, and its keeping of the blanks of a name). It goes through the
 * raw URI's check, the names and framing, Host and Origin (for a daemon that checks Host, and
 * one that requires tokens without --allow-host), the Authorization header and the body's
 * checks, in http.c's order. Compared with the headers as sent: what is let through has names
 * that are tokens, one Content-Length value and not both it and Transfer-Encoding, a Host that
 * is one of the daemon's names whatever its case or port, an Origin that is the Host, a POST's
 * JSON Content-Type; every refusal is a well-formed 4xx. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "verdict_check.h"

#define MAX_HEADERS 64

static const char *const fields[] = {"path", "header", "Content-Length", "Transfer-Encoding", "Host",
                                     "Origin", "Authorization", "Content-Type", "body", NULL};

typedef struct {
    const char *name[MAX_HEADERS], *value[MAX_HEADERS];
    int n;
} headers;

/* Splits text (modified) into the request line and headers as MHD would present them. */
static void parse_head(char *text, char **method, char **uri, headers *h)
{
    char *line = strsep(&text, "\n");
    *method = strsep(&line, " ");
    *uri = line ? strsep(&line, " \r") : NULL;
    h->n = 0;
    while (text && h->n < MAX_HEADERS) {
        line = strsep(&text, "\n");
        size_t len = strlen(line);
        if (len && line[len - 1] == '\r')
            line[--len] = '\0';
        char *colon = strchr(line, ':');
        if (colon == NULL || colon == line)
            continue;
        *colon = '\0';
        char *v = colon + 1;
        v += strspn(v, " \t");
        for (len = strlen(v); len && (v[len - 1] == ' ' || v[len - 1] == '\t');)
            v[--len] = '\0';
        h->name[h->n] = line;
        h->value[h->n++] = v;
    }
}

/* The name of a Host value as the daemon compares it: lowercase, no port, no brackets. */
static int with_port(const char *host, char *out, size_t size)
{
    return host && !strchr(host, ':') && !strchr(host, ']') &&
           (size_t)snprintf(out, size, "%s:8080", host) < size;
}

static void check_front_accepted(const rg_http_config *cfg, const headers *h, const rg_head *hd)
{
    const char *cl = NULL, *te = NULL, *host = NULL;
    for (int i = 0; i < h->n; i++) {
        for (const char *c = h->name[i]; *c; c++)
            if (*c <= ' ' || *c >= 0x7f || strchr("\"(),/:;<=>?@[\\]{}", *c)) {
                fprintf(stderr, "the header name \"%s\" let through\n", h->name[i]);
                abort();
            }
        if (strcasecmp(h->name[i], "Content-Length") == 0) {
            if (strchr(h->value[i], ',') || (cl && strcmp(cl, h->value[i]) != 0)) {
                fprintf(stderr, "two Content-Length values let through\n");
                abort();
            }
            cl = h->value[i];
        }
        if (strcasecmp(h->name[i], "Transfer-Encoding") == 0)
            te = h->value[i];
        if (strcasecmp(h->name[i], "Host") == 0 && host == NULL)
            host = h->value[i];
    }
    if (cl && te) {
        fprintf(stderr, "Content-Length with Transfer-Encoding let through\n");
        abort();
    }
    if (!cfg->require_auth || cfg->allow_hosts) {
        char up[300], port[300];
        size_t n = host ? strlen(host) : 0;
        if (host && n < sizeof up) {
            for (size_t i = 0; i <= n; i++)
                up[i] = (char)(host[i] >= 'a' && host[i] <= 'z' ? host[i] - 32 : host[i]);
            if (!rg_host_allowed(cfg, up)) {
                fprintf(stderr, "Host \"%s\" is let through, \"%s\" is not\n", host, up);
                abort();
            }
        }
        if (with_port(host, port, sizeof port) && !rg_host_allowed(cfg, port)) {
            fprintf(stderr, "Host \"%s\" is let through, \"%s\" is not\n", host, port);
            abort();
        }
    }
    if (hd->origin && strcasecmp(strstr(hd->origin, "//") ? strstr(hd->origin, "//") + 2 : "",
                                 hd->host ? hd->host : "") != 0) {
        fprintf(stderr, "Origin \"%s\" let through for Host \"%s\"\n", hd->origin,
                hd->host ? hd->host : "");
        abort();
    }
}

/* http.c's check_head with a daemon that has accounts: 0 when the request would be looked up. */
static int head_verdict(const rg_http_config *cfg, const char *method, const char *uri,
                        const headers *h, rg_verdict *v)
{
    const char *bad = rg_uri_refusal(uri);
    if (bad) {
        v->code = RG_EBADREQ;
        v->field = "path";
        snprintf(v->message, sizeof v->message, "%s", bad);
        return -1;
    }
    rg_head hd = {0};
    for (int i = 0; i < h->n; i++)
        rg_head_add(&hd, h->name[i], h->value[i]);
    if (rg_head_check_front(cfg, &hd, v))
        return -1;
    check_front_accepted(cfg, h, &hd);
    char path[256];
    snprintf(path, sizeof path, "%.*s", (int)strcspn(uri, "?"), uri);
    const char *token;
    if (rg_authorization(hd.authorization, path, &token, v))
        return -1;
    if (rg_head_check_body(&hd, method, v))
        return -1;
    if (strcmp(method, "POST") == 0 &&
        (hd.content_type == NULL || strncasecmp(hd.content_type, "application/json", 16) != 0)) {
        fprintf(stderr, "a POST without a JSON Content-Type let through\n");
        abort();
    }
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (text == NULL)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    char *method, *uri;
    headers h;
    parse_head(text, &method, &uri, &h);
    if (uri == NULL || *uri == '\0') {
        free(text);
        return 0;
    }
    /* A daemon on 127.0.0.1 and [::] with two more names; one that requires tokens. */
    static rg_http_config open_cfg, token_cfg;
    if (open_cfg.n_addr == 0) {
        open_cfg.n_addr = 2;
        snprintf(open_cfg.addr[0].host, sizeof open_cfg.addr[0].host, "127.0.0.1");
        snprintf(open_cfg.addr[1].host, sizeof open_cfg.addr[1].host, "::");
        open_cfg.allow_hosts = "gas.example.org,lab";
        token_cfg = open_cfg;
        token_cfg.require_auth = 1;
        token_cfg.allow_hosts = NULL;
    }
    const rg_http_config *cfgs[] = {&open_cfg, &token_cfg};
    for (int i = 0; i < 2; i++) {
        rg_verdict v;
        if (head_verdict(cfgs[i], method, uri, &h, &v))
            check_verdict(&v, fields);
    }
    free(text);
    return 0;
}
