/* slurm.c — the Slurm executor (roughgasd --executor slurm): its options, its set-up and its
 * row of operations (executor.h).
 *
 * One dispatcher thread (slurm_dispatch.c) replaces the worker pool. It claims queued jobs and
 * submits them as sbatch arrays (slurm_submit.c); on the node, the task script runs `roughgas
 * run --local` for each of its jobs and renames the result document (or the job's own error)
 * into the spool (slurm_spool.c), which the dispatcher ingests (slurm_ingest.c). Every Slurm
 * command runs through slurm_cmd.c. docs/DESIGN.md, "Executors", has the state mapping and the
 * spool's layout. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "slurm_internal.h"

/* ---- configuration ---- */

void rg_slurm_config_default(rg_slurm_config *c)
{
    memset(c, 0, sizeof *c);
    c->poll = 10.0;
    c->batch_seconds = 60.0;
    c->threads = 1;
    c->max_jobs = 1000;
    c->spool_mode = 0700;
}

static int num_option(const char *name, const char *v, double lo, double hi, double *out)
{
    char *end;
    double d = strtod(v, &end);
    if (*v == '\0' || *end || !(d >= lo && d <= hi)) {
        fprintf(stderr, "roughgasd: %s must be a number in [%g, %g]\n", name, lo, hi);
        return -1;
    }
    *out = d;
    return 1;
}

int rg_slurm_option(rg_slurm_config *c, const char *name, const char *v)
{
    double d;
    if (strcmp(name, "--executor") == 0) {
        if (strcmp(v, "slurm") != 0 && strcmp(v, "local") != 0) {
            fprintf(stderr, "roughgasd: --executor must be local or slurm\n");
            return -1;
        }
        c->enabled = strcmp(v, "slurm") == 0;
        return 1;
    }
    if (strncmp(name, "--slurm-", 8) != 0)
        return 0;
    const char *o = name + 8;
    if (strcmp(o, "partition") == 0 || strcmp(o, "account") == 0 || strcmp(o, "qos") == 0) {
        if (*v == '\0' || v[0] == '-') {
            fprintf(stderr, "roughgasd: %s wants a name\n", name);
            return -1;
        }
        *(o[0] == 'p' ? &c->partition : o[0] == 'a' ? &c->account : &c->qos) = v;
        return 1;
    }
    if (strcmp(o, "option") == 0) {
        if (c->n_extra == RG_SLURM_MAX_EXTRA || strncmp(v, "--", 2) != 0) {
            fprintf(stderr, "roughgasd: --slurm-option takes one sbatch option such as "
                            "--constraint=x (at most %d)\n", RG_SLURM_MAX_EXTRA);
            return -1;
        }
        c->extra[c->n_extra++] = v;
        return 1;
    }
    if (strcmp(o, "spool") == 0 || strcmp(o, "worker") == 0) {
        if (*v == '\0') {
            fprintf(stderr, "roughgasd: %s wants a path\n", name);
            return -1;
        }
        *(o[0] == 's' ? &c->spool : &c->worker) = v;
        return 1;
    }
    if (strcmp(o, "spool-mode") == 0) {
        char *end;
        unsigned long m = strtoul(v, &end, 8);
        /* The daemon's user must keep rwx: it writes the spool and runs the task script. */
        if (*v == '\0' || *end || m > 0777 || (m & 0700) != 0700) {
            fprintf(stderr, "roughgasd: --slurm-spool-mode must be an octal mode from 0700 to "
                            "0777 (e.g. 0750 for the group)\n");
            return -1;
        }
        c->spool_mode = (unsigned)m;
        return 1;
    }
    int r = 0;
    if (strcmp(o, "poll") == 0 && (r = num_option(name, v, 1, 3600, &d)) == 1)
        c->poll = d;
    else if (strcmp(o, "batch-seconds") == 0 && (r = num_option(name, v, 0, 1e7, &d)) == 1)
        c->batch_seconds = d;
    else if (strcmp(o, "threads") == 0 && (r = num_option(name, v, 1, 1024, &d)) == 1)
        c->threads = (int)d;
    else if (strcmp(o, "mem") == 0 && (r = num_option(name, v, 1, 1e8, &d)) == 1)
        c->mem_mb = (int)d;
    else if (strcmp(o, "time") == 0 && (r = num_option(name, v, 1, 1e7, &d)) == 1)
        c->time_minutes = (int)d;
    else if (strcmp(o, "max-jobs") == 0 && (r = num_option(name, v, 1, 1e6, &d)) == 1)
        c->max_jobs = (int)d;
    else if (r == 0) {
        fprintf(stderr, "roughgasd: unknown option %s\n", name);
        return -1;
    }
    return r;
}

/* Stops the dispatcher; jobs in flight stay in Slurm for the next start to re-attach to. */
static void slurm_stop(rg_server *srv)
{
    struct rg_slurm *sl = srv->slurm;
    if (sl == NULL)
        return;
    atomic_store(&srv->stopping, 1);
    rg_server_kick(srv);
    if (sl->started)
        pthread_join(sl->thread, NULL);
    free(sl);
    srv->slurm = NULL;
}

/* Wakes the dispatcher so that a cancel requested in the store reaches scancel now. */
static void slurm_cancel(rg_server *srv, int64_t id)
{
    (void)id; /* the store has the request; the dispatcher reads it */
    rg_server_kick(srv);
}

static const rg_executor slurm_executor = {"slurm", rg_store_slurm_recover,
                                           rg_slurm_dispatch_start, slurm_stop, slurm_cancel};

int rg_slurm_init(rg_server *srv, const rg_slurm_config *c, const char *db)
{
    struct rg_slurm *sl = calloc(1, sizeof *sl);
    if (sl == NULL)
        return -1;
    sl->cfg = *c;
    char spool[PATH_MAX];
    snprintf(spool, sizeof spool, "%s%s", c->spool ? c->spool : db, c->spool ? "" : ".slurm");
    if (rg_slurm_make_dir(spool, c->spool_mode) != 0 || realpath(spool, sl->spool) == NULL) {
        fprintf(stderr, "roughgasd: --slurm-spool %s: %s\n", spool, strerror(errno));
        free(sl);
        return -1;
    }
    if (c->worker) {
        snprintf(sl->worker, sizeof sl->worker, "%s", c->worker);
    } else {
        /* roughgas beside this roughgasd (a build directory, or an install's bin/). */
        char self[PATH_MAX];
        ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
        self[n > 0 ? n : 0] = '\0';
        char *slash = strrchr(self, '/');
        if (slash)
            *slash = '\0';
        snprintf(sl->worker, sizeof sl->worker, "%s/roughgas", n > 0 ? self : ".");
    }
    if (access(sl->worker, X_OK) != 0)
        rg_log("slurm: warning: %s is not executable here (it must be on the compute nodes)",
               sl->worker);
    if (rg_slurm_spool_init(sl) != 0) {
        free(sl);
        return -1;
    }
    /* Job names tell this daemon's jobs from any other's: a hash of the spool's path. */
    uint32_t h = 2166136261u;
    for (const char *p = sl->spool; *p; p++)
        h = (h ^ (unsigned char)*p) * 16777619u;
    snprintf(sl->prefix, sizeof sl->prefix, "rg-%08x-", h);
    srv->slurm = sl;
    srv->executor = &slurm_executor;
    srv->n_workers = 0;
    return 0;
}
