/* slurm.h — the Slurm executor of roughgasd (--executor slurm): queued jobs become sbatch array
 * submissions that run `roughgas run --local` on the compute nodes, and their results come back
 * through a spool directory on shared storage. docs/DESIGN.md, "The Slurm executor", has the
 * state mapping and the spool's layout. */
#ifndef RG_SLURM_H
#define RG_SLURM_H

#include "server.h"

#define RG_SLURM_MAX_EXTRA 32

/* The command line's --executor and --slurm-* options. */
typedef struct {
    int enabled;           /* --executor slurm (default local) */
    const char *partition; /* --slurm-partition P (default: the cluster's) */
    const char *account;   /* --slurm-account A */
    const char *qos;       /* --slurm-qos Q */
    const char *extra[RG_SLURM_MAX_EXTRA]; /* --slurm-option ARG, repeatable: one sbatch argument each */
    int n_extra;
    const char *spool;     /* --slurm-spool DIR: shared with the nodes (default DB.slurm) */
    const char *worker;    /* --slurm-worker PATH: roughgas on the nodes (default: beside roughgasd) */
    double poll;           /* --slurm-poll S: seconds between squeue polls, [1, 3600] (default 10) */
    double batch_seconds;  /* --slurm-batch-seconds S: points estimated shorter share a task (60) */
    int threads;           /* --slurm-threads N: CPUs per job, at most its replicas (default 1) */
    int mem_mb;            /* --slurm-mem MB: every task's --mem instead of the estimate */
    int time_minutes;      /* --slurm-time MIN: every task's --time instead of the estimate */
    int max_jobs;          /* --slurm-max-jobs N: jobs in flight at most (default 1000) */
    unsigned spool_mode;   /* --slurm-spool-mode MODE: the spool's directories (default 0700:
                            * the daemon's user only); its files get the same without x */
} rg_slurm_config;

void rg_slurm_config_default(rg_slurm_config *c);
/* One command-line option: 1 when it was one of these (value taken), 0 when it is not, -1 when
 * its value is bad (a message on stderr names the option). */
int rg_slurm_option(rg_slurm_config *c, const char *name, const char *value);

/* Prepares the executor for srv (spool directories, the task script): srv->executor becomes
 * the Slurm executor's row (executor.h), srv->slurm its state. db is the database path (the
 * spool's default place). -1 with a message on stderr. */
int rg_slurm_init(rg_server *srv, const rg_slurm_config *c, const char *db);
/* The spool's directory of the jobs' checkpoints, SPOOL/ckpt (the runner's, per job id: a
 * task run again resumes where the last one saved). */
void rg_slurm_ckpt_dir(const struct rg_slurm *sl, char *buf, size_t size);

#endif
