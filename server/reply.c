/* reply.c — the HTTP front's replies (JSON, text, errors from the table of errors.h) and the
 * helpers that read a request: its query arguments and its JSON body. See api.h. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "job.h"
#include "jobstate.h"

/* ---- replies ---- */

void rg_reply_text(rg_reply *rp, int status, char *text, const char *ctype)
{
    rp->status = status;
    rp->body = text;
    rp->ctype = ctype;
}

void rg_reply_stream(rg_reply *rp, rg_stream *st, const char *ctype)
{
    if (rp->body) { /* an error was answered already */
        st->free(st);
        return;
    }
    rp->status = 200;
    rp->stream = st;
    rp->ctype = ctype;
}

/* Takes the reference j. */
void rg_reply_json(rg_reply *rp, int status, json_t *j)
{
    char *text = j ? rg_json_dump(j) : NULL;
    json_decref(j);
    if (text == NULL) {
        rg_reply_text(rp, 500, strdup("{\"error\":{\"code\":\"out_of_memory\",\"message\":"
                                      "\"out of memory\",\"field\":\"\"}}"),
                   "application/json");
        return;
    }
    rg_reply_text(rp, status, text, "application/json");
}

/* An error answer: the code's name and HTTP status from the table of errors.h. */
void rg_reply_error(rg_reply *rp, rg_status code, const char *field, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    char fld[128];
    snprintf(fld, sizeof fld, "%s", field ? field : "");
    rg_utf8_sanitize(msg); /* both may echo the request's bytes */
    rg_utf8_sanitize(fld);
    rg_reply_json(rp, rg_code_http(code), json_pack("{s:{s:s,s:s,s:s}}", "error", "code",
                                                    rg_code_name(code), "message", msg, "field",
                                                   fld));
}

/* A core error (validation: 400 naming the field, as RG_ETOOBIG: the request is what is wrong). */
void rg_reply_core_error(rg_reply *rp, const rg_error *err)
{
    rg_reply_error(rp, err->code, err->field[0] ? err->field : "body", "%s", err->message);
}

/* A store failure other than not-found or conflict. */
void rg_reply_store_error(rg_reply *rp, rg_status s)
{
    if (s == RG_ENOMEM)
        rg_reply_error(rp, RG_ENOMEM, "", "out of memory");
    else
        rg_reply_error(rp, RG_ESTORE, "", "the database could not answer; try again");
}

void rg_reply_not_found(rg_reply *rp, const char *what, long long id)
{
    rg_reply_error(rp, RG_ENOTFOUND, "id", "no %s with id %lld", what, id);
}

void rg_reply_verdict(rg_reply *rp, const rg_verdict *v)
{
    rg_reply_error(rp, v->code, v->field, "%s", v->message);
}


/* ---- request helpers ---- */

const char *rg_arg(struct MHD_Connection *c, const char *name)
{
    const char *v = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, name);
    return v && *v ? v : NULL;
}

/* Whether the JSON text holds a number that overflows a double or underflows to 0 or a
 * subnormal (jansson would refuse the first without naming the field and store the second as
 * 0). field gets the key last seen before it (the member, or the array's member), num the
 * number as written. */
static int number_out_of_range(const char *t, size_t n, char field[64], char num[48])
{
    field[0] = '\0';
    char last[64] = "";
    size_t i = 0;
    while (i < n) {
        char ch = t[i];
        if (ch == '"') { /* a string: a key if a ':' follows */
            size_t j = i + 1;
            while (j < n && t[j] != '"')
                   j += t[j] == '\\' ? 2 : 1;
            size_t k = j + 1;
            while (k < n && (t[k] == ' ' || t[k] == '\t' || t[k] == '\n' || t[k] == '\r'))
                k++;
            if (k < n && t[k] == ':')
                snprintf(last, sizeof last, "%.*s", (int)(j - i - 1 < 63 ? j - i - 1 : 63),
                         t + i + 1);
            i = j + 1;
            continue;
        }
        if (ch == '-' || (ch >= '0' && ch <= '9')) {
            size_t j = i;
            while (j < n && strchr("+-.0123456789eE", t[j]))
                j++;
            char buf[400];
            size_t len = j - i < sizeof buf - 1 ? j - i : sizeof buf - 1;
            memcpy(buf, t + i, len);
            buf[len] = '\0';
            errno = 0;
            double x = strtod(buf, NULL);
            int zero_digits = 1; /* a written 0 (0.0, 0e-999) is in range */
            for (size_t k = 0; k < len && buf[k] != 'e' && buf[k] != 'E'; k++)
                zero_digits &= !(buf[k] >= '1' && buf[k] <= '9');
            if (!zero_digits && (errno == ERANGE || !isfinite(x) || (x != 0.0 && !isnormal(x)))) {
                snprintf(field, 64, "%s", last);
                snprintf(num, 48, "%.*s", (int)(len < 40 ? len : 40), buf);
                return 1;
            }
            i = j;
            continue;
        }
        i++;
    }
    return 0;
}

/* The body as a JSON object, or an error reply (413 from the buffer, 400 malformed). */
json_t *rg_body_json(rg_req *r, rg_reply *rp)
{
    if (r->body.overflow) {
        rg_reply_error(rp, RG_EBODY, "body", "the request body is over %d bytes",
                       RG_MAX_BODY);
        return NULL;
    }
    if (r->nomem) {
        rg_reply_error(rp, RG_ENOMEM, "body", "out of memory reading the body");
        return NULL;
    }
    if (r->body.len == 0) {
        rg_reply_error(rp, RG_EJSON, "body", "the request needs a JSON body");
        return NULL;
    }
    /* jansson stops at a NUL as at the end of the text: what follows it would go unread. */
    const char *nul = memchr(r->body.data, '\0', r->body.len);
    if (nul) {
        rg_reply_error(rp, RG_EJSON, "body",
                       "the body has a NUL byte at offset %zu: a JSON text has none, and nothing "
                       "may follow its value", (size_t)(nul - r->body.data));
        return NULL;
    }
    char field[64], num[48];
    if (number_out_of_range(r->body.data, r->body.len, field, num)) {
        rg_reply_error(rp, RG_EINVAL, field[0] ? field : "body",
                       "%s: %s is outside the range of a double (about 2.2e-308 to 1.8e308 in "
                    "magnitude, or 0)", field[0] ? field : "body", num);
        return NULL;
    }
    json_error_t jerr;
    json_t *j = json_loadb(r->body.data, r->body.len, JSON_REJECT_DUPLICATES, &jerr);
    if (j == NULL) {
        rg_reply_error(rp, RG_EJSON, "body", "malformed JSON at line %d column %d: %s",
                       jerr.line, jerr.column, jerr.text);
        return NULL;
    }
    if (!json_is_object(j)) {
        json_decref(j);
        rg_reply_error(rp, RG_EINVAL, "body", "the body must be a JSON object");
        return NULL;
    }
    return j;
}

/* Takes the request's "label" out of body (it names a job or sweep for its submitter and is
 * no parameter): into label[129], "" when absent. -1 with an error reply when it is not a short
 * printable string. */
int rg_label_ok(const json_t *l)
{
    const char *v = json_string_value(l);
    size_t n = v ? strlen(v) : 0;
    int ok = v && n >= 1 && n <= 128 && json_string_length(l) == n;
    for (size_t i = 0; ok && i < n; i++)
        ok = (unsigned char)v[i] >= 0x20 && v[i] != 0x7f;
    return ok;
}

int rg_take_label(json_t *body, char label[129], rg_reply *rp)
{
    label[0] = '\0';
    json_t *l = json_object_get(body, "label");
    if (l == NULL)
        return 0;
    const char *v = json_string_value(l);
    size_t n = v ? strlen(v) : 0;
    if (!rg_label_ok(l)) {
        rg_reply_error(rp, RG_EINVAL, "label",
                       "label must be a string of 1 to 128 printable characters");
        return -1;
    }
    memcpy(label, v, n + 1);
    json_object_del(body, "label");
    return 0;
}

/* Who submits, with the caps that apply to them (an admin's own work is not capped). */
rg_submitter rg_submitter_of(rg_server *srv, const rg_req *r, const char *label)
{
    int admin = r->user.role == RG_ROLE_ADMIN;
    rg_submitter w = {r->user.id, label && *label ? label : NULL,
                      admin ? 0.0 : srv->http.user_quota, srv->http.queue_cap,
                      admin ? 0.0 : srv->http.user_storage};
    return w;
}

/* 429: what is over its cap, and when to try again (the excess shared by the workers). */
void rg_reply_quota(rg_server *srv, rg_reply *rp, const rg_quota_excess *ex)
{
    if (ex->user == RG_QUOTA_STORAGE) {
        rg_reply_error(rp, RG_ESTORAGEQUOTA, "user",
                       "this would make your stored and expected results %.0f bytes, over your "
                       "storage quota of %.0f; delete finished jobs (roughgasd clean --user) or "
                       "ask for fewer samples", ex->used, ex->limit);
    } else if (ex->user) {
        double wait = (ex->used - ex->limit) / (srv->n_workers > 0 ? srv->n_workers : 1);
        rp->retry_after = wait < 1 ? 1 : wait > 86400 ? 86400 : (int)ceil(wait);
        rg_reply_error(rp, RG_EQUOTA, "user",
                       "this would make your queued and running work %.3g core-seconds, over your "
                    "quota of %.3g; wait for your jobs to finish or cancel some",
                    ex->used, ex->limit);
    } else {
        rp->retry_after = 60;
        rg_reply_error(rp, RG_EQUOTA, "queue",
                       "the daemon's queue would hold %.0f jobs, over its cap of %.0f; try later",
                    ex->used, ex->limit);
    }
}

/* ---- the query arguments, parsed by http_parse.c ---- */

static const char *mhd_arg(void *c, const char *name)
{
    return rg_arg(c, name);
}

/* rc with the verdict answered when it is a refusal. */
static int answered(rg_reply *rp, int rc, const rg_verdict *v)
{
    if (rc)
        rg_reply_verdict(rp, v);
    return rc;
}

int rg_page_args(struct MHD_Connection *c, rg_reply *rp, long long *limit, long long *after)
{
    rg_query q = {mhd_arg, c};
    rg_verdict v;
    return answered(rp, rg_query_page(&q, limit, after, &v), &v);
}

int rg_listing_args(struct MHD_Connection *c, rg_reply *rp, int with_status, rg_job_filter *f,
                    long long *limit, long long *after)
{
    rg_query q = {mhd_arg, c};
    rg_verdict v;
    return answered(rp, rg_query_listing(&q, with_status, f, limit, after, &v), &v);
}

int rg_real_args(struct MHD_Connection *c, rg_reply *rp, double *a, double *b, double *k)
{
    rg_query q = {mhd_arg, c};
    rg_verdict v;
    return answered(rp, rg_query_reals(&q, a, b, k, &v), &v);
}

int rg_kind_arg(struct MHD_Connection *c, rg_reply *rp, const char **kind)
{
    rg_query q = {mhd_arg, c};
    rg_verdict v;
    return answered(rp, rg_query_kind(&q, kind, &v), &v);
}

int rg_quantity_arg(struct MHD_Connection *c, rg_reply *rp, const char **list)
{
    rg_query q = {mhd_arg, c};
    rg_verdict v;
    return answered(rp, rg_query_quantity(&q, list, &v), &v);
}

int rg_format_arg(struct MHD_Connection *c, rg_reply *rp, int *csv)
{
    rg_query q = {mhd_arg, c};
    rg_verdict v;
    return answered(rp, rg_query_format(&q, csv, &v), &v);
}
