/* executor.c — the calls through the executor's row, and what every executor shares. See
 * executor.h. */
#include <math.h>
#include <string.h>
#include <time.h>

#include "executor.h"

/* A server set up without a row (a test's) runs the local pool. */
static const rg_executor *executor_of(const rg_server *srv)
{
    return srv->executor ? srv->executor : &rg_executor_local;
}

int rg_workers_start(rg_server *srv)
{
    return executor_of(srv)->start(srv);
}

void rg_workers_stop(rg_server *srv)
{
    executor_of(srv)->stop(srv);
}

void rg_workers_cancel(rg_server *srv, int64_t id)
{
    executor_of(srv)->cancel(srv, id);
}

void rg_server_nap(rg_server *srv)
{
    pthread_mutex_lock(&srv->mu);
    if (!atomic_load(&srv->stopping)) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_sec += 1;
        pthread_cond_timedwait(&srv->cv, &srv->mu, &ts);
    }
    pthread_mutex_unlock(&srv->mu);
}

void rg_server_kick(rg_server *srv)
{
    pthread_mutex_lock(&srv->mu);
    pthread_cond_broadcast(&srv->cv);
    pthread_mutex_unlock(&srv->mu);
}

int rg_claimed_params(rg_server *srv, sqlite3 *db, int64_t id, const char *params, rg_params *p)
{
    rg_error err;
    rg_error_clear(&err);
    if (rg_params_from_text(params, strlen(params), &srv->limits, p, &err) == RG_OK)
        return 0;
    /* Stored parameters that no longer validate (caps lowered since): fail, naming why. */
    rg_store_finish_err(db, id, RG_JOB_FAILED, &err);
    rg_log("job %lld running -> failed (%s: %s)", (long long)id, err.field, err.message);
    atomic_fetch_add(&srv->jobs_finished, 1);
    return -1;
}

double rg_eta_seconds(double t1, double f1, double t, double fraction)
{
    if (t - t1 < 1.0 || !(fraction > f1))
        return NAN;
    return (1.0 - fraction) * (t - t1) / (fraction - f1);
}

static void atomic_add_double(_Atomic double *x, double d)
{
    double cur = atomic_load(x);
    while (!atomic_compare_exchange_weak(x, &cur, cur + d))
        ;
}

void rg_count_dsmc(rg_server *srv, double collisions, double seconds)
{
    atomic_add_double(&srv->dsmc_collisions, collisions);
    atomic_add_double(&srv->dsmc_seconds, seconds);
}
