/* store_slurm.h — the Slurm executor's rows (schema 005_slurm.sql): submissions, and which
 * array task runs which job at which attempt. Same conventions as store.h: one transaction per
 * write, rg_status results. */
#ifndef RG_STORE_SLURM_H
#define RG_STORE_SLURM_H

#include "store.h"

/* A job in flight in Slurm: state running, its slurm_jobs row of the current attempt. */
typedef struct {
    int64_t job;
    int attempt;
    int64_t submission;
    long long slurm_id; /* the array's Slurm job id; 0 while not recorded (sbatch interrupted) */
    int index;          /* array task */
    int cancel;         /* a cancel was requested (DELETE) */
    int scancelled;     /* scancel was sent for it */
    int misses;         /* polls in a row that did not find its task */
    char state[24];     /* the last Slurm state seen */
    double progress;    /* as stored (jobs.progress) */
    double started_at;  /* the claim of this attempt (jobs.started_at): its run's nonce */
} rg_slurm_job;

/* Start-up recovery under the Slurm executor: as rg_store_recover, except that the jobs in
 * flight in Slurm stay running (*attached counts them) for the executor to re-attach to. */
rg_status rg_store_slurm_recover(sqlite3 *db, int max_attempts, int *requeued, int *abandoned,
                                 int *attached);

/* Records a submission of n claimed jobs (jobs[i] at attempts[i] in array task index[i]) with
 * its resource request, in one transaction; *sub is its number. */
rg_status rg_store_slurm_submission(sqlite3 *db, const int64_t *jobs, const int *attempts,
                                    const int *index, int n, int tasks, int cpus, int mem_mb,
                                    int minutes, int64_t *sub);
/* The Slurm job id sbatch answered for submission sub. */
rg_status rg_store_slurm_submitted(sqlite3 *db, int64_t sub, long long slurm_id);

/* Every job in flight (malloc'd array of *n; NULL when none), by submission and task. */
rg_status rg_store_slurm_inflight(sqlite3 *db, rg_slurm_job **out, int *n);

/* The state the last poll saw for a job in flight, its misses and whether scancel was sent. */
rg_status rg_store_slurm_seen(sqlite3 *db, const rg_slurm_job *j);

/* A job whose Slurm task failed, ended without its result or vanished: back in the queue with
 * the attempt counted, or failed (internal_error, why in the message) once it used
 * max_attempts (*failed = 1). Nothing happens when the job is no longer at that attempt. */
rg_status rg_store_slurm_retry(sqlite3 *db, int64_t job, int attempt, int max_attempts,
                               const char *why, int *failed);

/* What a job's result must match: its canonical parameters (*params, malloc'd) and when its
 * current run started (its claim; the executor derives the run's nonce from it). */
rg_status rg_store_slurm_run(sqlite3 *db, int64_t job, char **params, double *started_at);

/* GET /v1/jobs/{id} of a job that went through Slurm: job["slurm"] = {"job_id", "array_index",
 * "attempt", "state"} of its last submission (nothing added for a job that never did). */
rg_status rg_store_slurm_annotate(sqlite3 *db, int64_t id, json_t *job);

#endif
