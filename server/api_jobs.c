/* api_jobs.c — the routes of /v1/jobs: submit, list, read, cancel, and a job's result. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "job.h"
#include "jobstate.h"

/* A job's JSON with "cached" and, when it has one, its result document spliced in. */
static void reply_job_with_result(rg_reply *rp, sqlite3 *db, int64_t id, int status, int cached)
{
    json_t *j;
    rg_status rc = rg_store_job_json(db, id, &j);
    if (rc != RG_OK) {
        rg_reply_store_error(rp, rc);
        return;
    }
    json_object_set_new(j, "cached", json_boolean(cached));
    char *doc = NULL;
    rg_job_state state;
    if (cached && rg_store_result_text(db, id, &doc, &state) == RG_OK) {
        char *head = rg_json_dump(j);
        size_t hl = head ? strlen(head) : 0, dl = strlen(doc);
        char *text = head ? malloc(hl + dl + 16) : NULL;
        if (text) {
            memcpy(text, head, hl - 1); /* without the closing brace */
            memcpy(text + hl - 1, ",\"result\":", 10);
            memcpy(text + hl + 9, doc, dl);
            memcpy(text + hl + 9 + dl, "}", 2);
        }
        free(head);
        free(doc);
        json_decref(j);
        if (text == NULL) {
            rg_reply_error(rp, RG_ENOMEM, "", "out of memory");
            return;
        }
        rg_reply_text(rp, status, text, "application/json");
        return;
    }
    free(doc);
    rg_reply_json(rp, status, j);
}

void rg_api_post_job(rg_call *k)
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
    rg_params p;
    rg_error err;
    rg_error_clear(&err);
    rg_status s = rg_params_from_json(body, &srv->limits, &p, &err);
    json_decref(body);
    if (s != RG_OK) {
        rg_reply_core_error(rp, &err);
        return;
    }
    int64_t id;
    int outcome;
    rg_submitter who = rg_submitter_of(srv, k->r, label);
    rg_quota_excess ex;
    s = rg_store_submit(db, &p, 0, &who, &id, &outcome, &ex);
    if (s == RG_EQUOTA) {
        rg_reply_quota(srv, rp, &ex);
        return;
    }
    if (s != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    if (outcome != RG_SUBMIT_CACHED) {
        rg_log("job %lld %s (%s)", (long long)id, outcome == RG_SUBMIT_NEW ? "-> queued"
                                                    : "re-run -> queued", rg_kind_name(p.kind));
        rg_server_kick(srv);
    }
    snprintf(rp->location, sizeof rp->location, "/v1/jobs/%lld", (long long)id);
    reply_job_with_result(rp, db, id, outcome == RG_SUBMIT_CACHED ? 200 : 201,
                          outcome == RG_SUBMIT_CACHED);
}

void rg_api_list_jobs(rg_call *k)
{
    rg_reply *rp = k->rp;
    long long limit = 100, after = 0;
    rg_job_filter f;
    if (rg_listing_args(k->c, rp, 1, &f, &limit, &after))
        return;
    json_t *o;
    if (rg_store_list_jobs(k->db, &f, (int)limit, after, &o) != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    rg_reply_json(rp, 200, o);
}

void rg_api_get_job(rg_call *k)
{
    json_t *j;
    rg_status rc = rg_store_job_json(k->db, k->id, &j);
    if (rc == RG_ENOTFOUND)
        rg_reply_not_found(k->rp, "job", k->id);
    else if (rc != RG_OK)
        rg_reply_store_error(k->rp, rc);
    else
        rg_reply_json(k->rp, 200, j);
}

/* DELETE /v1/jobs/{id}: withdraws the caller's interest (docs/API.md, "Shared jobs"); the job
 * stops when no one holds one any more. An admin stops it outright with ?force=1, or when they
 * hold no interest of their own; so does a daemon without accounts. */
void rg_api_cancel_job(rg_call *k)
{
    const rg_req *r = k->r;
    long long id = k->id;
    rg_reply *rp = k->rp;
    const char *force = rg_arg(k->c, "force");
    if (force && strcmp(force, "1") != 0 && strcmp(force, "0") != 0) {
        rg_reply_error(rp, RG_EINVAL, "force", "force must be 1 or 0");
        return;
    }
    int admin = r->user.id <= 0 || r->user.role == RG_ROLE_ADMIN;
    int forced = force && strcmp(force, "1") == 0;
    if (forced && !admin) {
        rg_reply_error(rp, RG_EFORBIDDEN, "force", "only an admin can stop a job outright");
        return;
    }
    rg_withdrawal w;
    rg_status rc = rg_store_withdraw(k->db, id, r->user.id,
                                     forced  ? RG_CANCEL_STOP
                                     : admin ? RG_CANCEL_MINE_OR_STOP
                                             : RG_CANCEL_MINE, &w);
    if (rc == RG_ENOTFOUND) {
        rg_reply_not_found(rp, "job", id);
        return;
    }
    if (rc == RG_EFORBIDDEN) {
        rg_reply_error(rp, RG_EFORBIDDEN, "id",
                       "you hold no interest in job %lld: only its holders or an admin can "
                       "cancel it", id);
        return;
    }
    if (rc == RG_ECONFLICT && w.state != RG_JOB_CANCELLED) {
        rg_reply_error(rp, RG_ECONFLICT, "id", "job %lld already %s: nothing to cancel", id,
                       rg_job_state_name(w.state));
        return;
    }
    if (rc != RG_OK && rc != RG_ECONFLICT) {
        rg_reply_store_error(rp, rc);
        return;
    }
    if (rc == RG_OK && w.stopped) {
        rg_log("job %lld cancel requested (%s)", id, rg_job_state_name(w.state));
        if (w.state == RG_JOB_RUNNING)
            rg_workers_cancel(k->srv, id);
    }
    json_t *j;
    rc = rg_store_job_json(k->db, id, &j);
    if (rc != RG_OK) {
        rg_reply_store_error(rp, rc);
        return;
    }
    int wanted = rc == RG_OK && !w.stopped && w.others > 0;
    json_object_set_new(j, "cancel", json_string(wanted ? "interest withdrawn" : "job stopped"));
    if (wanted)
        json_object_set_new(j, "wanted_by", json_integer(w.others));
    /* 202: a running job stops within a second; poll GET /v1/jobs/{id}. */
    rg_reply_json(rp, w.stopped && w.state == RG_JOB_RUNNING ? 202 : 200, j);
}

json_t *rg_api_load_doc(sqlite3 *db, long long id, rg_reply *rp)
{
    char *text = NULL;
    rg_job_state state = RG_JOB_QUEUED;
    rg_status rc = rg_store_result_text(db, id, &text, &state);
    if (rc == RG_ENOTFOUND) {
        rg_reply_not_found(rp, "job", id);
        return NULL;
    }
    if (rc == RG_ECONFLICT) {
        int done = rg_job_state_final(state);
        rg_reply_error(rp, done ? RG_ENORESULT : RG_ENOTREADY, "id",
                       done ? "job %lld is %s: it has no result (GET /v1/jobs/%lld says why)"
                         : "job %lld is %s: no result yet (poll GET /v1/jobs/%lld)",
                    id, rg_job_state_name(state), id);
        return NULL;
    }
    if (rc != RG_OK) {
        rg_reply_store_error(rp, rc);
        return NULL;
    }
    json_t *doc = json_loads(text, 0, NULL);
    free(text);
    if (doc == NULL)
        rg_reply_error(rp, RG_EINTERNAL, "", "the stored document of job %lld is unreadable",
                       id);
    return doc;
}

void rg_api_get_result(rg_call *k)
{
    sqlite3 *db = k->db;
    long long id = k->id;
    rg_reply *rp = k->rp;
    char *text = NULL;
    rg_job_state state;
    if (rg_store_result_text(db, id, &text, &state) == RG_OK) {
        rg_reply_text(rp, 200, text, "application/json");
        return;
    }
    json_t *doc = rg_api_load_doc(db, id, rp); /* answers the error */
    json_decref(doc);
}
