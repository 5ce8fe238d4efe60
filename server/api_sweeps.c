/* api_sweeps.c — the routes of /v1/sweeps: submit a sweep (its points become jobs), list,
 * read one as JSON or CSV. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"

void rg_api_post_sweep(rg_call *k)
{
    rg_server *srv = k->srv;
    sqlite3 *db = k->db;
    rg_reply *rp = k->rp;
    json_t *body = rg_body_json(k->r, rp);
    if (body == NULL)
        return;
    char label[129];
    if (rg_take_label(body, label, rp)) {
        json_decref(body);
        return;
    }
    rg_params *pts;
    int n;
    rg_error err;
    rg_error_clear(&err);
    rg_status s = rg_sweep_expand(body, &srv->limits, &pts, &n, &err);
    if (s != RG_OK) {
        json_decref(body);
        rg_reply_core_error(rp, &err);
        return;
    }
    /* Every point stores a curve row per sample: the sweep's rows are bounded as a whole. */
    int samples = pts[0].samples;
    if ((double)n * samples > RG_MAX_SWEEP_ROWS) {
        json_decref(body);
        free(pts);
        rg_reply_error(rp, RG_ETOOBIG, "samples",
                       "%d points x %d samples = %.3g curve rows, over the cap of %d for one sweep",
                    n, samples, (double)n * samples, RG_MAX_SWEEP_ROWS);
        return;
    }
    char *text = json_dumps(body, JSON_COMPACT | JSON_PRESERVE_ORDER);
    json_decref(body);
    int64_t sid = 0;
    int cached = 0, existing = 0;
    rg_submitter who = rg_submitter_of(srv, k->r, label);
    rg_quota_excess ex;
    rg_status rc = text ? rg_store_sweep_create(db, text, pts, n, &who, &sid, &cached, &existing,
                                                &ex)
                        : RG_ESTORE;
    free(text);
    free(pts);
    if (rc == RG_EQUOTA) {
        rg_reply_quota(srv, rp, &ex);
        return;
    }
    if (rc != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    rg_log("sweep %lld%s: %d points, %d cached", (long long)sid, existing ? " (existing)" : "", n,
           cached);
    if (cached < n)
        rg_server_kick(srv);
    json_t *o;
    if (rg_store_sweep_json(db, sid, srv->n_workers, &o) != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    json_object_set_new(o, "cached", json_integer(cached));
    json_object_set_new(o, "existing", json_boolean(existing));
    snprintf(rp->location, sizeof rp->location, "/v1/sweeps/%lld", (long long)sid);
    rg_reply_json(rp, existing ? 200 : 201, o);
}

void rg_api_list_sweeps(rg_call *k)
{
    rg_reply *rp = k->rp;
    long long limit = 100, after = 0;
    rg_job_filter f;
    if (rg_listing_args(k->c, rp, 0, &f, &limit, &after))
        return;
    json_t *o;
    if (rg_store_list_sweeps(k->db, &f, (int)limit, after, &o) != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    rg_reply_json(rp, 200, o);
}

void rg_api_get_sweep(rg_call *k)
{
    long long id = k->id;
    rg_reply *rp = k->rp;
    int csv;
    if (rg_format_arg(k->c, rp, &csv))
        return;
    json_t *o;
    int rc = rg_store_sweep_json(k->db, id, k->srv->n_workers, &o);
    if (rc == RG_ENOTFOUND) {
        rg_reply_not_found(rp, "sweep", id);
        return;
    }
    if (rc != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    if (!csv) {
        rg_reply_json(rp, 200, o);
        return;
    }
    char *text = rg_sweep_csv(o);
    json_decref(o);
    if (text == NULL)
        rg_reply_error(rp, RG_ENOMEM, "", "out of memory");
    else
        rg_reply_text(rp, 200, text, "text/csv");
}
