/* api_curves.c — the curves of the store: a job's curves and distributions, and the curves of
 * every succeeded job with given parameters (/v1/curves). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "job.h"
#include "quantity.h"

void rg_api_get_curves(rg_call *k)
{
    struct MHD_Connection *c = k->c;
    long long id = k->id;
    rg_reply *rp = k->rp;
    int csv;
    if (rg_format_arg(c, rp, &csv))
        return;
    char bad[48] = "";
    json_t *doc = rg_api_load_doc(k->db, id, rp);
    if (doc == NULL)
        return;
    json_t *sel = rg_curves_select(doc, rg_arg(c, "quantity"), bad);
    if (sel == NULL && bad[0]) { /* say what this job does have */
        rg_buf names;
        rg_buf_init(&names, 2048);
        const char *k;
        json_t *v;
        json_object_foreach(json_object_get(doc, "curves"), k, v)
            if (json_is_array(v) && strcmp(k, "N") != 0)
                rg_buf_printf(&names, "%s%s", names.len ? ", " : "", k);
        json_object_foreach(json_object_get(json_object_get(doc, "moments"), "curves"), k, v)
            if (json_is_array(v) && strcmp(k, "N") != 0)
                rg_buf_printf(&names, "%s%s", names.len ? ", " : "", k);
        char *list = rg_buf_take(&names);
        rg_reply_error(rp, RG_EINVAL, "quantity", "job %lld has no curve \"%s\" (it has: %s)", id,
                       bad, list ? list : "");
        free(list);
        json_decref(doc);
        return;
    }
    json_decref(doc);
    if (sel == NULL) {
        rg_reply_error(rp, RG_EINTERNAL, "", "cannot select the curves");
        return;
    }
    if (!csv) {
        rg_reply_json(rp, 200, sel);
        return;
    }
    char *text = rg_curves_csv(sel, NULL);
    json_decref(sel);
    if (text == NULL)
        rg_reply_error(rp, RG_EINTERNAL, "", "cannot write the CSV");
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

void rg_api_find_curves(rg_call *k)
{
    struct MHD_Connection *c = k->c;
    rg_reply *rp = k->rp;
    const char *kind;
    if (rg_kind_arg(c, rp, &kind))
        return;
    double a, b, kappa;
    long long limit = 100, after = 0;
    if (rg_real_args(c, rp, &a, &b, &kappa) || rg_page_args(c, rp, &limit, &after))
        return;
    /* Names beyond the quantity table are curves some documents have: they must at least be
     * names (letters, digits, '_'); jobs without them are left out of the answer. */
    const char *q = rg_arg(c, "quantity");
    for (const char *p = q; p && *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
              *p == '_' || *p == ',')) {
            rg_reply_error(rp, RG_EINVAL, "quantity",
                           "quantity must be comma-separated curve names (letters, digits, _)");
            return;
        }
    json_t *o;
    if (rg_store_find_curves(k->db, kind, a, b, kappa, q, (int)limit, after, RG_MAX_REPLY_BYTES,
                             &o) != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    rg_reply_json(rp, 200, o);
}
