/* sim_run_internal.h — the runner's state that sim_run.c (the threads) and sim_checkpoint.c
 * (its serialization) share. Not for other files. */
#ifndef RG_SIM_RUN_INTERNAL_H
#define RG_SIM_RUN_INTERNAL_H

#include <pthread.h>

#include "dsmc.h"

/* Where replica r is: not started, claimed by a worker, done, or waiting in a resumed state. */
enum { REP_NEW = 0, REP_RUNNING = 1, REP_DONE = 2, REP_RESUMABLE = 3 };

typedef struct {
    int phase;
    int k;                /* next grid point to record (RUNNING at a pause, RESUMABLE) */
    uint64_t next_maint;  /* collisions of the next maintenance pass */
    void *sys;            /* RUNNING at a pause: the worker's system */
    const unsigned char *state; /* RESUMABLE: the engine state inside the resume buffer */
    size_t state_len;
} rep_state;

typedef struct {
    const rg_dsmc_config *cfg;
    rg_dsmc_result *res;
    rg_rng base;
    uint64_t *targets;          /* collisions at each grid point */
    uint64_t maint_step, chunk;
    pthread_mutex_t lock;
    pthread_cond_t cond;        /* to the controller: a worker ended or paused */
    pthread_cond_t go;          /* to the workers: the pause is over */
    int replicas;               /* of the current batch (res->replicas) */
    rep_state *rep;             /* [replicas], under lock */
    int next_replica;           /* under lock */
    int running;                /* workers not finished, under lock */
    int paused;                 /* workers waiting at a consistent point, under lock */
    int pause;                  /* atomic: the controller asks the workers to stop and wait */
    rg_status status;           /* first failure, under lock */
    rg_error err;
    int cancel;                 /* atomic */
    uint64_t progress;          /* atomic: collisions done by all replicas */
    uint64_t candidates;        /* under lock: of the replicas done */
    uint64_t tc_collisions;     /* under lock: of the replicas done */
    double max_mean_rel;        /* under lock: of the replicas done */
    /* Progress against an estimated total that may grow: fraction = f0 + (1 − f0)(done −
     * d0)/(total − d0), restarted from where it is whenever the estimate changes. */
    double f0, d0, total;
    const rg_replica_ops *ops;  /* what a replica is */
} run_state;

/* The whole run at a pause (every worker waiting) as bytes: malloc'd, NULL with err set when
 * out of memory or when an engine state cannot be saved. */
unsigned char *rg_run_state_save(const run_state *st, size_t *len, rg_error *err);

/* Loads a saved run into st (allocated for cfg->replicas, targets and steps set): grows the
 * arrays to the saved batch, fills the replicas done, marks those in flight RESUMABLE (their
 * engine states point into buf, which must outlive the run) and sets the counters. Checks
 * everything, restoring every engine state once into a scratch system; RG_EINVAL naming what
 * is wrong leaves st as a fresh run's. */
rg_status rg_run_state_load(run_state *st, const void *buf, size_t len, rg_error *err);

/* Makes room for R replicas in st->res and st->rep (new ones zeroed and NEW). */
rg_status rg_run_grow(run_state *st, int R, rg_error *err);

#endif
