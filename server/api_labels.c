/* api_labels.c — POST /v1/jobs/{id}/labels and POST /v1/sweeps/{id}/labels: the caller's labels
 * on their own interest in a job or sweep, added and removed after the fact (docs/API.md,
 * "Shared jobs"). */
#include <string.h>

#include "api.h"

#define MAX_LABEL_EDITS 32 /* labels in one "add" or "remove" */

/* The labels of body's member key (absent: none) into out[], *n of them; -1 with an error reply
 * when it is not an array of labels. */
static int take_list(const json_t *body, const char *key, const char *out[MAX_LABEL_EDITS],
                     int *n, rg_reply *rp)
{
    *n = 0;
    const json_t *a = json_object_get(body, key);
    if (a == NULL)
        return 0;
    size_t i;
    const json_t *l;
    int ok = json_is_array(a) && json_array_size(a) <= MAX_LABEL_EDITS;
    json_array_foreach(a, i, l) {
        if (!ok || !rg_label_ok(l)) {
            ok = 0;
            break;
        }
        out[(*n)++] = json_string_value(l);
    }
    if (!ok)
        rg_reply_error(rp, RG_EINVAL, key, "%s must be an array of at most %d labels, each a "
                       "string of 1 to 128 printable characters", key, MAX_LABEL_EDITS);
    return ok ? 0 : -1;
}

static void post_labels(rg_call *k, rg_interest_of what)
{
    const char *noun = what == RG_INTEREST_JOB ? "job" : "sweep";
    rg_reply *rp = k->rp;
    json_t *body = rg_body_json(k->r, rp);
    if (body == NULL)
        return;
    const char *add[MAX_LABEL_EDITS], *rm[MAX_LABEL_EDITS];
    int n_add = 0, n_rm = 0;
    const char *key;
    json_t *v;
    json_object_foreach(body, key, v) {
        if (strcmp(key, "add") != 0 && strcmp(key, "remove") != 0) {
            rg_reply_error(rp, RG_EINVAL, key, "unknown field %s: a labels edit takes add and "
                           "remove", key);
            json_decref(body);
            return;
        }
    }
    if (take_list(body, "add", add, &n_add, rp) || take_list(body, "remove", rm, &n_rm, rp)) {
        json_decref(body);
        return;
    }
    rg_status rc = rg_store_labels(k->db, what, k->id, k->r->user.id, add, n_add, rm, n_rm);
    json_decref(body);
    if (rc == RG_ENOTFOUND) {
        rg_reply_not_found(rp, noun, k->id);
        return;
    }
    if (rc == RG_EFORBIDDEN) {
        rg_reply_error(rp, RG_EFORBIDDEN, "id", "you hold no interest in %s %lld: submit it (a "
                       "cache hit) to hold one, then label it", noun, k->id);
        return;
    }
    if (rc != RG_OK) {
        rg_reply_store_error(rp, rc);
        return;
    }
    json_t *o;
    rc = what == RG_INTEREST_JOB ? rg_store_job_json(k->db, k->id, &o)
                                 : rg_store_sweep_json(k->db, k->id, k->srv->n_workers, &o);
    if (rc != RG_OK)
        rg_reply_store_error(rp, rc);
    else
        rg_reply_json(rp, 200, o);
}

void rg_api_job_labels(rg_call *k)
{
    post_labels(k, RG_INTEREST_JOB);
}

void rg_api_sweep_labels(rg_call *k)
{
    post_labels(k, RG_INTEREST_SWEEP);
}
