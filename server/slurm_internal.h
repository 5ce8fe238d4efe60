/* slurm_internal.h — what the Slurm executor's files share: its state, and the functions of
 * each concept. slurm.c: the options, the set-up and the executor's row; slurm_cmd.c: running
 * Slurm's commands; slurm_spool.c: the spool directory (the task script, the jobs' input
 * files); slurm_submit.c: claiming queued jobs into one sbatch array; slurm_dispatch.c: the
 * dispatcher thread (squeue polls, cancels, re-attaching); slurm_ingest.c: the results that come
 * back. */
#ifndef RG_SLURM_INTERNAL_H
#define RG_SLURM_INTERNAL_H

#include <limits.h>
#include <sys/types.h>

#include "executor.h"
#include "slurm.h"
#include "store_slurm.h"

struct rg_slurm {
    rg_slurm_config cfg;
    char spool[PATH_MAX];
    char worker[PATH_MAX + 16];
    char script[PATH_MAX + 16];
    char prefix[32]; /* job names are prefix + submission number */
    pthread_t thread;
    int started;
};

/* ---- slurm_cmd.c ---- */
/* Runs argv (PATH lookup, no shell) with stdin from /dev/null; its stdout and stderr together
 * into *out (malloc'd, NUL-terminated; NULL on failure). Killed past a deadline. Returns the
 * exit status, or -1 when it could not run or was killed. */
int rg_slurm_run(char *const argv[], char **out);
/* The first line of a command's output into buf, for the log. */
const char *rg_slurm_first_line(const char *s, char *buf, size_t size);

/* ---- slurm_spool.c ---- */
/* mkdir that accepts a directory already there, which gets mode too. 0, or -1 with a message
 * on stderr. */
int rg_slurm_make_dir(const char *path, mode_t mode);
/* The mode of the files the daemon writes into the spool (--slurm-spool-mode without x). */
mode_t rg_slurm_file_mode(const struct rg_slurm *sl);
/* The spool's directories and the task script under sl->spool. 0, or -1 with a message on
 * stderr. */
int rg_slurm_spool_init(struct rg_slurm *sl);
/* Writes text to path through a temporary name and a rename. 0 or -1 (logged). */
int rg_slurm_write_file(const char *path, const char *text, mode_t mode);
/* The spool name of a job's attempt, "<job>.<attempt>". */
void rg_slurm_job_name(int64_t job, int attempt, char *buf, size_t size);
/* SPOOL/dir/name.json */
void rg_slurm_spool_path(const struct rg_slurm *sl, const char *dir, const char *name, char *buf,
                         size_t size);
/* The nonce of a job's run (hex): derived from its claim, so nothing more is stored. */
#define RG_SLURM_NONCE_LEN 32
void rg_slurm_nonce(int64_t job, int attempt, double started_at, char out[RG_SLURM_NONCE_LEN + 1]);
/* The job's input file in/NAME.json: its canonical parameters with the threads and the budget
 * it runs with, the run's nonce, its progress file and (checkpoints enabled, a simulation) its
 * checkpoint file ckpt/JOB.ckpt and interval. 0, or -1 (logged). */
int rg_slurm_write_input(struct rg_slurm *sl, rg_server *srv, const char *canon,
                         const rg_params *p, int threads, double budget, int64_t job,
                         const char *name, const char *nonce);
/* Removes job's checkpoint from the spool: the job has ended (a requeued one keeps it). */
void rg_slurm_ckpt_remove(const struct rg_slurm *sl, int64_t job);
/* Removes the input and progress files of a job's run that is over. */
void rg_slurm_forget(const struct rg_slurm *sl, const char *name);

/* ---- slurm_submit.c ---- */
/* Claims queued jobs (up to the room left under --slurm-max-jobs) and submits them as one
 * array. Returns the number submitted. */
int rg_slurm_submit_queued(rg_server *srv, sqlite3 *db, int in_flight);

/* ---- slurm_dispatch.c ---- */
int rg_slurm_dispatch_start(rg_server *srv);

/* ---- slurm_ingest.c ---- */
/* The result (or error) file of job j, if the task left one: checked against the job (nonce,
 * kind, engine version, parameters) and stored, or the job failed naming what differed and the
 * file moved to rejected/; 1 returned. 0 when there is no file. */
int rg_slurm_ingest(rg_server *srv, sqlite3 *db, const rg_slurm_job *j);
/* The progress file of job j's run, if there is one of this run: its progress and ETA stored. */
void rg_slurm_progress(rg_server *srv, sqlite3 *db, const rg_slurm_job *j);
/* The worker's `roughgas version` answer, from where (the head node, a node): a mismatch with
 * this daemon is logged loudly. Returns 0 when it matches. */
int rg_slurm_check_version(const char *where, const char *answer);

#endif
