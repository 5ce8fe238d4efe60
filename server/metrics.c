/* metrics.c — the daemon's own routes: /healthz, and /metrics in Prometheus' text format (the
 * store's job counts and this process's counters). */
#include <stdatomic.h>

#include "buf.h"
#include "executor.h"
#include "jobstate.h"
#include "api.h"
#include "server.h"

rg_status rg_metrics_text(rg_server *srv, sqlite3 *db, char **out)
{
    *out = NULL;
    int64_t counts[RG_NJOBSTATES];
    double stored_coll;
    rg_status st = rg_store_counts(db, counts, &stored_coll);
    double stored_bytes = 0.0;
    if (st == RG_OK)
        st = rg_store_stored_bytes(db, &stored_bytes);
    if (st != RG_OK)
        return st;
    rg_buf b;
    rg_buf_init(&b, (size_t)1 << 20);
#define M(...) rg_buf_printf(&b, __VA_ARGS__)
    M("# HELP roughgas_queue_depth Jobs waiting for a worker.\n# TYPE roughgas_queue_depth gauge\n"
      "roughgas_queue_depth %lld\n", (long long)counts[RG_JOB_QUEUED]);
    M("# HELP roughgas_jobs Jobs in the store by state.\n# TYPE roughgas_jobs gauge\n");
    for (int i = 0; i < RG_NJOBSTATES; i++)
        M("roughgas_jobs{state=\"%s\"} %lld\n", rg_job_state_name((rg_job_state)i),
          (long long)counts[i]);
    M("# HELP roughgas_workers Worker threads.\n# TYPE roughgas_workers gauge\n"
      "roughgas_workers %d\n", srv->n_workers);
    M("# HELP roughgas_jobs_finished_total Jobs this process ran to an end state.\n"
      "# TYPE roughgas_jobs_finished_total counter\nroughgas_jobs_finished_total %lld\n",
      (long long)atomic_load(&srv->jobs_finished));
    M("# HELP roughgas_jobs_succeeded_total Jobs this process ran to success.\n"
      "# TYPE roughgas_jobs_succeeded_total counter\nroughgas_jobs_succeeded_total %lld\n",
      (long long)atomic_load(&srv->jobs_succeeded));
    M("# HELP roughgas_jobs_requeued_total Running jobs put back in the queue at shutdown.\n"
      "# TYPE roughgas_jobs_requeued_total counter\nroughgas_jobs_requeued_total %lld\n",
      (long long)atomic_load(&srv->jobs_requeued));
    double coll = atomic_load(&srv->dsmc_collisions), secs = atomic_load(&srv->dsmc_seconds);
    M("# HELP roughgas_dsmc_collisions_total Binary collisions simulated by this process.\n"
      "# TYPE roughgas_dsmc_collisions_total counter\nroughgas_dsmc_collisions_total %.17g\n",
      coll);
    M("# HELP roughgas_dsmc_collisions_per_second Collisions per wall second of DSMC jobs run by "
      "this process (per job, averaged).\n# TYPE roughgas_dsmc_collisions_per_second gauge\n"
      "roughgas_dsmc_collisions_per_second %.6g\n", secs > 0 ? coll / secs : 0.0);
    M("# HELP roughgas_stored_dsmc_collisions Binary collisions behind all stored DSMC results.\n"
      "# TYPE roughgas_stored_dsmc_collisions gauge\nroughgas_stored_dsmc_collisions %.17g\n",
      stored_coll);
    M("# HELP roughgas_http_requests_total HTTP requests answered, by status class.\n"
      "# TYPE roughgas_http_requests_total counter\n"
      "roughgas_http_requests_total{class=\"all\"} %lld\n"
      "roughgas_http_requests_total{class=\"4xx\"} %lld\n"
      "roughgas_http_requests_total{class=\"5xx\"} %lld\n",
      (long long)atomic_load(&srv->requests_total), (long long)atomic_load(&srv->requests_4xx),
      (long long)atomic_load(&srv->requests_5xx));
    M("# HELP roughgas_http_connections_reaped_total Connections shut down because their request "
      "did not arrive within its deadline or an answer was read too slowly.\n"
      "# TYPE roughgas_http_connections_reaped_total counter\n"
      "roughgas_http_connections_reaped_total %lld\n",
      (long long)atomic_load(&srv->connections_reaped));
    double ck_bytes;
    long ck_files;
    rg_checkpoint_usage(srv->state_dir, &ck_bytes, &ck_files);
    M("# HELP roughgas_checkpoint_bytes Bytes of the running jobs' checkpoints in the state "
      "directory.\n# TYPE roughgas_checkpoint_bytes gauge\nroughgas_checkpoint_bytes %.0f\n"
      "# HELP roughgas_checkpoint_files Checkpoint files in the state directory.\n"
      "# TYPE roughgas_checkpoint_files gauge\nroughgas_checkpoint_files %ld\n", ck_bytes,
      ck_files);
    M("# HELP roughgas_stored_bytes What the stored results take (documents and rows), "
      "measured as they were stored.\n# TYPE roughgas_stored_bytes gauge\n"
      "roughgas_stored_bytes %.0f\n", stored_bytes);
    json_t *users = NULL;
    if (rg_store_user_list(db, &users) == RG_OK) {
        M("# HELP roughgas_user_stored_bytes A user's stored results and their queued and running "
          "jobs' estimates (the --user-storage measure).\n"
          "# TYPE roughgas_user_stored_bytes gauge\n");
        size_t i;
        json_t *u;
        json_array_foreach(json_object_get(users, "users"), i, u)
            M("roughgas_user_stored_bytes{user=\"%s\"} %.0f\n",
              json_string_value(json_object_get(u, "name")),
              json_number_value(json_object_get(u, "stored_bytes")) +
                  json_number_value(json_object_get(u, "expected_bytes")));
        json_decref(users);
    }
    M("# HELP roughgas_store_write_failing 1 while a worker cannot write a job's outcome (a full "
      "disk, an I/O error): it keeps the outcome and retries.\n"
      "# TYPE roughgas_store_write_failing gauge\nroughgas_store_write_failing %d\n"
      "# HELP roughgas_store_write_failures_total Outcome writes the store refused (each retried).\n"
      "# TYPE roughgas_store_write_failures_total counter\nroughgas_store_write_failures_total %lld\n",
      atomic_load(&srv->store_failing), (long long)atomic_load(&srv->store_failures));
    M("# HELP roughgas_http_connections_evicted_total Connections closed at --max-connections to "
      "admit a new one (the one waiting longest for a request head).\n"
      "# TYPE roughgas_http_connections_evicted_total counter\n"
      "roughgas_http_connections_evicted_total %lld\n",
      (long long)atomic_load(&srv->connections_evicted));
    M("# HELP roughgas_uptime_seconds Seconds since the daemon started.\n"
      "# TYPE roughgas_uptime_seconds gauge\nroughgas_uptime_seconds %.3f\n",
      rg_now() - srv->started_at);
#undef M
    *out = rg_buf_take(&b);
    return *out ? RG_OK : RG_ENOMEM;
}

void rg_api_healthz(rg_call *k)
{
    rg_server *srv = k->srv;
    sqlite3 *db = k->db;
    rg_reply *rp = k->rp;
    if (rg_store_ping(db) != RG_OK) {
        rg_reply_store_error(rp, RG_ESTORE);
        return;
    }
    /* A store that refuses the workers' writes (a full disk) answers reads but cannot finish a
     * job: degraded, 503, until a write goes through again. */
    int failing = atomic_load(&srv->store_failing);
    rg_reply_json(rp, failing ? 503 : 200,
                  json_pack("{s:s,s:i,s:i,s:f,s:b}", "status", failing ? "degraded" : "ok",
                            "schema_version", rg_store_schema_version(), "workers",
                            srv->n_workers, "uptime_seconds", rg_now() - srv->started_at,
                            "store_writable", !failing));
}

void rg_api_metrics(rg_call *k)
{
    rg_server *srv = k->srv;
    sqlite3 *db = k->db;
    rg_reply *rp = k->rp;
    char *text;
    rg_status st = rg_metrics_text(srv, db, &text);
    if (st != RG_OK)
        rg_reply_store_error(rp, st);
    else
        rg_reply_text(rp, 200, text, "text/plain; version=0.0.4");
}
