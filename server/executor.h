/* executor.h — how jobs run: one row of operations per executor, the local worker pool
 * (queue.c, the default) or Slurm (slurm.c, roughgasd --executor slurm). main.c chooses the row
 * (srv->executor); the rest of the daemon calls it through rg_workers_start/stop/cancel and
 * rg_server_kick (server.h) and never asks which one it is. Below the row: what every executor
 * shares (executor.c). */
#ifndef RG_EXECUTOR_H
#define RG_EXECUTOR_H

#include "options.h"
#include "server.h"

typedef struct rg_executor {
    const char *name; /* "local", "slurm" */
    /* Start-up recovery of the jobs a dead daemon left running, before start: requeued or failed
     * (rg_store_recover); *attached counts those left running for the executor to re-attach
     * to (the jobs in flight in Slurm). */
    rg_status (*recover)(sqlite3 *db, int max_attempts, int *requeued, int *abandoned,
                         int *attached);
    int (*start)(rg_server *srv);
    /* Sets srv->stopping and joins the executor's threads; what runs goes back to the queue
     * (local) or stays where it runs for the next start (Slurm). */
    void (*stop)(rg_server *srv);
    /* A cancel of job id was recorded in the store: stop it now. */
    void (*cancel)(rg_server *srv, int64_t id);
} rg_executor;

extern const rg_executor rg_executor_local; /* queue.c */

/* Sleeps until rg_server_kick, the daemon's stop, or a second has passed (a worker or the
 * Slurm dispatcher with nothing to do). */
void rg_server_nap(rg_server *srv);

/* The parameters of a job just claimed (rg_store_claim) into *p: 0, or -1 when they no longer
 * validate (caps lowered since), the job then failed naming why. */
int rg_claimed_params(rg_server *srv, sqlite3 *db, int64_t id, const char *params, rg_params *p);

/* Seconds left at the rate measured since (t1, f1), the first progress report with work done:
 * the set-up before it (drawing particles, the GS periods) says nothing about the rate, and
 * counting it made the first estimates 100× too long. NaN (shown as null) until a second of
 * progress is measured. */
double rg_eta_seconds(double t1, double f1, double t, double fraction);

/* A DSMC run's binary collisions and wall seconds, into the daemon's speed counters. */
void rg_count_dsmc(rg_server *srv, double collisions, double seconds);

/* ---- checkpoints of running jobs (docs/API.md, "Checkpoints") ---- */

/* The state directory from the options (--state-dir, DB.state by default: created 0700) and
 * the intervals into srv: 0, or -1 with a message on stderr. */
int rg_checkpoint_setup(rg_server *srv, const rg_daemon_opts *o, const char *db);
/* The checkpoint file of job id, DIR/ID.ckpt, into buf. */
void rg_checkpoint_path(const char *dir, int64_t id, char *buf, size_t size);
/* The total bytes and the number of the checkpoint files in dir (temporary files included). */
void rg_checkpoint_usage(const char *dir, double *bytes, long *files);
/* At start-up: removes the checkpoints of jobs that are neither queued nor running (ended, or
 * cleaned, while no daemon ran) and the temporary files of saves a kill interrupted, in the
 * state directory and (Slurm) the spool's ckpt/. */
void rg_checkpoint_prune(rg_server *srv, sqlite3 *db);

#endif
