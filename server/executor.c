/* executor.c — the calls through the executor's row, and what every executor shares. See
 * executor.h. */
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "executor.h"
#include "slurm.h"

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

int rg_checkpoint_setup(rg_server *srv, const rg_daemon_opts *o, const char *db)
{
    srv->checkpoint_seconds = o->checkpoint_seconds;
    srv->checkpoint_max_bytes = o->checkpoint_max_bytes;
    if (strcmp(o->state_dir, rg_option_default("--state-dir")) == 0)
        snprintf(srv->state_dir, sizeof srv->state_dir, "%s.state", db);
    else
        snprintf(srv->state_dir, sizeof srv->state_dir, "%s", o->state_dir);
    if (o->checkpoint_seconds <= 0.0) {
        srv->state_dir[0] = '\0'; /* no checkpoints: no directory either */
        return 0;
    }
    /* Private: a checkpoint holds a job's whole state, its parameters included. */
    if (mkdir(srv->state_dir, 0700) != 0 && errno != EEXIST) {
        fprintf(stderr, "roughgasd: cannot create the state directory %s: %s\n", srv->state_dir,
                strerror(errno));
        return -1;
    }
    return 0;
}

void rg_checkpoint_path(const char *dir, int64_t id, char *buf, size_t size)
{
    snprintf(buf, size, "%s/%lld.ckpt", dir, (long long)id);
}

/* Calls f on each file of dir named ID.ckpt (tmp 0) or ID.ckpt.tmpXXXXXX (tmp 1). */
static void each_checkpoint(const char *dir, void (*f)(void *, const char *, int64_t, int),
                            void *arg)
{
    DIR *d = dir[0] ? opendir(dir) : NULL;
    if (d == NULL)
        return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        char *end;
        long long id = strtoll(e->d_name, &end, 10);
        if (end == e->d_name || strncmp(end, ".ckpt", 5) != 0)
            continue;
        if (end[5] == '\0')
            f(arg, e->d_name, id, 0);
        else if (strncmp(end + 5, ".tmp", 4) == 0)
            f(arg, e->d_name, id, 1);
    }
    closedir(d);
}

typedef struct {
    const char *dir;
    double bytes;
    long files;
    sqlite3 *db;
} ckpt_walk;

static void add_size(void *arg, const char *name, int64_t id, int tmp)
{
    (void)id, (void)tmp;
    ckpt_walk *w = arg;
    char path[2048];
    struct stat st;
    snprintf(path, sizeof path, "%s/%s", w->dir, name);
    if (stat(path, &st) == 0) {
        w->bytes += (double)st.st_size;
        w->files++;
    }
}

void rg_checkpoint_usage(const char *dir, double *bytes, long *files)
{
    ckpt_walk w = {dir, 0.0, 0, NULL};
    each_checkpoint(dir, add_size, &w);
    *bytes = w.bytes, *files = w.files;
}

static void prune_one(void *arg, const char *name, int64_t id, int tmp)
{
    ckpt_walk *w = arg;
    rg_job_state st = RG_JOB_QUEUED;
    rg_status rc = tmp ? RG_OK : rg_store_job_state(w->db, id, &st);
    if (rc == RG_ESTORE || (!tmp && rc == RG_OK && (st == RG_JOB_QUEUED || st == RG_JOB_RUNNING)))
        return;
    char path[2048];
    snprintf(path, sizeof path, "%s/%s", w->dir, name);
    if (unlink(path) == 0)
        rg_log("checkpoint %s removed (%s)", path,
               tmp ? "an interrupted save" : rc == RG_OK ? "its job has ended" : "no such job");
}

void rg_checkpoint_prune(rg_server *srv, sqlite3 *db)
{
    ckpt_walk w = {srv->state_dir, 0.0, 0, db};
    each_checkpoint(srv->state_dir, prune_one, &w);
    char spool[PATH_MAX + 8];
    if (srv->slurm) { /* (the runners' checkpoints in the spool) */
        rg_slurm_ckpt_dir(srv->slurm, spool, sizeof spool);
        w.dir = spool;
        each_checkpoint(spool, prune_one, &w);
    }
}
