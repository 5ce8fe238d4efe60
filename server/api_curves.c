/* api_curves.c — the curves of the store: a job's curves and distributions, and the curves of
 * every succeeded job with given parameters (/v1/curves), streamed a job at a time.
 *
 * CSV of /v1/curves (format=csv): one block per job, a comment line "# job ID PARAMS" (the
 * parameters as the JSON shows them), the header N,name,… and one row per sample; blocks are
 * separated by two blank lines, so that gnuplot's `index` picks a job. A page with more to come
 * ends with the comment line "# next ID" (its "after"). A job's own curves (/v1/jobs/{id}/curves)
 * are one such block without its comment line: the header comes first, as its readers expect. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "job.h"
#include "quantity.h"

/* One job's curves as a CSV block (with the two blank lines before it when not the first). */
static int csv_block(rg_buf *out, long long id, const json_t *params, const json_t *sel, int first)
{
    char *p = rg_json_dump(params);
    char *rows = rg_curves_csv(sel, NULL);
    int bad = p == NULL || rows == NULL ||
              rg_buf_printf(out, "%s# job %lld %s\n%s", first ? "" : "\n\n", id, p, rows) != RG_OK;
    free(p);
    free(rows);
    return bad ? -1 : 0;
}

void rg_api_get_curves(rg_call *k)
{
    struct MHD_Connection *c = k->c;
    long long id = k->id;
    rg_reply *rp = k->rp;
    int csv;
    const char *q;
    if (rg_format_arg(c, rp, &csv) || rg_quantity_arg(c, rp, &q))
        return;
    char bad[48] = "";
    json_t *doc = rg_api_load_doc(k->db, id, rp);
    if (doc == NULL)
        return;
    json_t *sel = rg_curves_select(doc, q, bad);
    if (sel == NULL && bad[0]) { /* say what this job does have */
        rg_buf names;
        rg_buf_init(&names, 2048);
        const char *key;
        json_t *v;
        json_object_foreach(json_object_get(doc, "curves"), key, v)
            if (json_is_array(v) && strcmp(key, "N") != 0)
                rg_buf_printf(&names, "%s%s", names.len ? ", " : "", key);
        json_object_foreach(json_object_get(json_object_get(doc, "moments"), "curves"), key, v)
            if (json_is_array(v) && strcmp(key, "N") != 0)
                rg_buf_printf(&names, "%s%s", names.len ? ", " : "", key);
        char *list = rg_buf_take(&names);
        rg_reply_error(rp, RG_EINVAL, "quantity", "job %lld has no curve \"%s\" (it has: %s)", id,
                       bad, list ? list : "");
        free(list);
        json_decref(doc);
        return;
    }
    if (sel == NULL) {
        json_decref(doc);
        rg_reply_error(rp, RG_ENOMEM, "", "out of memory selecting the curves");
        return;
    }
    if (!csv) {
        json_decref(doc);
        rg_reply_json(rp, 200, sel);
        return;
    }
    /* One job: the block's rows without the "# job" comment, as the client and gnuplot
     * scripts written for this route read it (header first). */
    char *text = rg_curves_csv(sel, NULL);
    json_decref(sel);
    json_decref(doc);
    if (text == NULL)
        rg_reply_error(rp, RG_ENOMEM, "", "out of memory writing the CSV");
    else
        rg_reply_text(rp, 200, text, "text/csv");
}

void rg_api_get_distributions(rg_call *k)
{
    long long id = k->id;
    json_t *doc = rg_api_load_doc(k->db, id, k->rp);
    if (doc == NULL)
        return;
    json_t *d = json_object_get(doc, "distributions"), *h = json_object_get(doc, "histograms");
    json_t *o = json_pack("{s:I,s:O,s:O}", "job", (json_int_t)id, "distributions",
                          d ? d : json_null(), "histograms", h ? h : json_null());
    json_decref(doc);
    rg_reply_json(k->rp, 200, o);
}

/* /v1/curves as it is sent: a cursor over the matching jobs, one job per piece. */
typedef struct {
    rg_stream base;
    rg_server *srv;
    rg_result_filter f;
    char kind[32];
    char *quantity; /* NULL: all curves */
    int csv, limit, started, shown;
    int n, nids;   /* jobs read, of the page's ids */
    int64_t *ids;  /* the page's candidates (limit + 1: one more says there is a next page) */
    int64_t after; /* the page's start */
    int64_t cursor; /* the last job read */
    size_t bytes; /* of documents read: a page ends past RG_MAX_REPLY_BYTES */
} curves_stream;

static void curves_free(rg_stream *base)
{
    curves_stream *s = (curves_stream *)base;
    free(s->quantity);
    free(s->ids);
    free(s);
}

/* One job's item ({"job","params","curves"}) or CSV block into out; a job without a named curve
 * adds nothing. 0, or -1 out of memory. */
static int curves_item(curves_stream *s, int64_t id, json_t *params, const char *text, rg_buf *out)
{
    json_t *doc = json_loads(text, 0, NULL);
    char badq[48] = "";
    json_t *sel = doc ? rg_curves_select(doc, s->quantity, badq) : NULL;
    json_decref(doc);
    if (sel == NULL)
        return doc == NULL || badq[0] == '\0' ? -1 : 0; /* unreadable, or no such curve */
    int fail;
    if (s->csv) {
        fail = csv_block(out, id, params, sel, s->shown == 0);
        json_decref(sel);
    } else {
        json_t *item = json_pack("{s:I,s:O,s:o}", "job", (json_int_t)id, "params", params,
                                 "curves", sel); /* "o" takes sel, success or not */
        char *t = item ? rg_json_dump(item) : NULL;
        json_decref(item);
        fail = t == NULL || rg_buf_printf(out, "%s%s", s->shown ? "," : "", t) != RG_OK;
        free(t);
    }
    s->shown++;
    return fail ? -1 : 0;
}

/* The pool's connection only for one query at a time: none is held while the reader is slow. */
static int curves_next(rg_stream *base, rg_buf *out)
{
    curves_stream *s = (curves_stream *)base;
    sqlite3 *db = NULL;
    rg_status rc = RG_OK;
    if (!s->started) { /* the page's ids: one indexed query, ~8 kB */
        s->started = 1;
        db = rg_store_get(&s->srv->store);
        rc = db ? rg_store_result_ids(db, &s->f, s->after, s->limit + 1, s->ids, &s->nids)
                : RG_ESTORE;
        rg_store_put(&s->srv->store, db);
        return rc == RG_OK && (s->csv || rg_buf_printf(out, "{\"curves\":[") == RG_OK) ? 0 : -1;
    }
    int full = s->n == s->limit || (s->n > 0 && s->bytes > RG_MAX_REPLY_BYTES);
    if (full || s->n == s->nids) { /* the page's end; an id past it means a next page */
        int more = s->n < s->nids;
        rg_status w = s->csv ? (more ? rg_buf_printf(out, "# next %lld\n", (long long)s->cursor)
                                     : RG_OK)
                    : more ? rg_buf_printf(out, "],\"next\":%lld}", (long long)s->cursor)
                           : rg_buf_printf(out, "],\"next\":null}");
        return w == RG_OK ? 1 : -1;
    }
    int64_t id = s->ids[s->n++];
    json_t *params = NULL;
    char *text = NULL;
    db = rg_store_get(&s->srv->store);
    rc = db ? rg_store_result_of(db, id, &params, &text) : RG_ESTORE;
    rg_store_put(&s->srv->store, db);
    s->cursor = id;
    if (rc == RG_ENOTFOUND) /* deleted since the ids were read */
        return 0;
    if (rc != RG_OK)
        return -1;
    s->bytes += strlen(text);
    int fail = curves_item(s, id, params, text, out);
    json_decref(params);
    free(text);
    return fail;
}

void rg_api_find_curves(rg_call *k)
{
    struct MHD_Connection *c = k->c;
    rg_reply *rp = k->rp;
    const char *kind, *q;
    int csv;
    double a, b, kappa;
    long long limit = 100, after = 0;
    if (rg_kind_arg(c, rp, &kind) || rg_real_args(c, rp, &a, &b, &kappa) ||
        rg_page_args(c, rp, &limit, &after) || rg_quantity_arg(c, rp, &q) ||
        rg_format_arg(c, rp, &csv))
        return;
    /* Names beyond the quantity table are curves some documents have: jobs without them are
     * left out of the answer. */
    curves_stream *s = calloc(1, sizeof *s);
    if (s == NULL || (q && (s->quantity = strdup(q)) == NULL) ||
        (s->ids = malloc(sizeof *s->ids * (size_t)(limit + 1))) == NULL) {
        if (s)
            free(s->quantity);
        free(s);
        rg_reply_error(rp, RG_ENOMEM, "", "out of memory");
        return;
    }
    s->base.next = curves_next;
    s->base.free = curves_free;
    s->srv = k->srv;
    snprintf(s->kind, sizeof s->kind, "%s", kind ? kind : "");
    s->f = (rg_result_filter){kind ? s->kind : NULL, a, b, kappa};
    s->csv = csv;
    s->limit = (int)limit;
    s->after = s->cursor = after;
    rg_reply_stream(rp, &s->base, csv ? "text/csv" : "application/json");
}
