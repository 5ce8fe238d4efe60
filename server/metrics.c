/* metrics.c — the daemon's own routes: /healthz, and /metrics in Prometheus' text format (the
 * store's job counts and this process's counters). */
#include <stdatomic.h>

#include "buf.h"
#include "jobstate.h"
#include "api.h"
#include "server.h"

rg_status rg_metrics_text(rg_server *srv, sqlite3 *db, char **out)
{
    *out = NULL;
    int64_t counts[RG_NJOBSTATES];
    double stored_coll;
    rg_status st = rg_store_counts(db, counts, &stored_coll);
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
    rg_reply_json(rp, 200, json_pack("{s:s,s:i,s:i,s:f}", "status", "ok", "schema_version",
                                     rg_store_schema_version(), "workers", srv->n_workers,
                                  "uptime_seconds", rg_now() - srv->started_at));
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
