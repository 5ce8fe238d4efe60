/* slurm_dispatch.c — the Slurm executor's dispatcher thread, which replaces the worker pool:
 * cancels become scancel at once; squeue is asked at most once per --slurm-poll seconds, for
 * this user's jobs, and its states decide what happens to a job whose result has not come (the
 * table below); queued jobs are claimed and submitted (slurm_submit.c) every CLAIM_EVERY. The
 * store keeps which task runs which job at which attempt (schema 005_slurm.sql), so a daemon
 * that starts again re-attaches to the tasks in flight. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "slurm_internal.h"

#define CLAIM_EVERY 0.5              /* seconds between claim passes: a burst of POSTs is one array */
#define MISSES_VANISHED 2            /* polls in a row without the task: it vanished */

/* Slurm's job states (squeue %T) and what a job whose result has not come does in each.
 * ACTIVE: wait. DONE: the task ended; without the result the job is retried. CANCELLED: a
 * cancel asked for is done, otherwise (someone else's scancel) the job is retried. FAILED: the
 * task, its node or its limits failed: retried with the attempt counted. */
enum { SL_ACTIVE, SL_DONE, SL_CANCELLED, SL_FAILED };
#define SLURM_STATE_MAP(X)                                                                         \
    X("PENDING", SL_ACTIVE) X("CONFIGURING", SL_ACTIVE) X("RUNNING", SL_ACTIVE)                   \
    X("COMPLETING", SL_ACTIVE) X("SUSPENDED", SL_ACTIVE) X("REQUEUED", SL_ACTIVE)                 \
    X("REQUEUE_HOLD", SL_ACTIVE) X("REQUEUE_FED", SL_ACTIVE) X("RESIZING", SL_ACTIVE)             \
    X("SIGNALING", SL_ACTIVE) X("STAGE_OUT", SL_ACTIVE) X("STOPPED", SL_ACTIVE)                   \
    X("RESV_DEL_HOLD", SL_ACTIVE) X("SPECIAL_EXIT", SL_FAILED)                                    \
    X("COMPLETED", SL_DONE) X("CANCELLED", SL_CANCELLED) X("FAILED", SL_FAILED)                   \
    X("NODE_FAIL", SL_FAILED) X("BOOT_FAIL", SL_FAILED) X("TIMEOUT", SL_FAILED)                   \
    X("OUT_OF_MEMORY", SL_FAILED) X("PREEMPTED", SL_FAILED) X("DEADLINE", SL_FAILED)              \
    X("REVOKED", SL_FAILED)

static int slurm_state_class(const char *state)
{
#define SL_ROW(name, cls) if (strcmp(state, name) == 0) return cls;
    SLURM_STATE_MAP(SL_ROW)
#undef SL_ROW
    return SL_FAILED; /* a state this build does not know: the task is not running our job */
}

typedef struct {
    long long id;
    int index;
    long long submission; /* from the job name: a Slurm that lost its state reuses ids */
    char state[24];
} task_state;

/* This user's array tasks named with our prefix, from squeue. -1 when squeue failed. */
static int squeue_tasks(struct rg_slurm *sl, task_state **out, int *n)
{
    *out = NULL;
    *n = 0;
    char *argv[] = {"squeue", "--me", "--noheader", "--array", "--states=all",
                    "--format=%F|%K|%T|%j", NULL};
    char *text = NULL;
    int rc = rg_slurm_run(argv, &text);
    if (rc != 0 || text == NULL) {
        char line[160];
        rg_log("slurm: squeue failed (status %d): %s", rc, rg_slurm_first_line(text, line, sizeof line));
        free(text);
        return -1;
    }
    int cap = 0;
    size_t plen = strlen(sl->prefix);
    for (char *save = NULL, *line = strtok_r(text, "\n", &save); line;
         line = strtok_r(NULL, "\n", &save)) {
        char *f[4];
        int k = 0;
        for (char *p = line; k < 4; k++) {
            f[k] = p;
            char *bar = strchr(p, '|');
            if (bar == NULL) {
                k++;
                break;
            }
            *bar = '\0';
            p = bar + 1;
        }
        if (k < 4 || strncmp(f[3], sl->prefix, plen) != 0)
            continue;
        if (*n == cap) {
            cap = cap ? 2 * cap : 64;
            task_state *t = realloc(*out, (size_t)cap * sizeof *t);
            if (t == NULL) {
                free(text);
                return -1;
            }
            *out = t;
        }
        task_state *t = &(*out)[(*n)++];
        t->id = atoll(f[0]);
        t->index = atoi(f[1]);
        t->submission = atoll(f[3] + plen);
        snprintf(t->state, sizeof t->state, "%s", f[2]);
    }
    free(text);
    return 0;
}

static const char *find_state(const task_state *t, int n, const rg_slurm_job *j)
{
    for (int i = 0; i < n; i++)
        if (t[i].id == j->slurm_id && t[i].index == j->index && t[i].submission == j->submission)
            return t[i].state;
    return NULL;
}

/* Whether scancel was sent for j's task (for another job of it). */
static int task_scancelled(const rg_slurm_job *all, int n, const rg_slurm_job *j)
{
    for (int i = 0; i < n; i++)
        if (all[i].submission == j->submission && all[i].index == j->index && all[i].scancelled)
            return 1;
    return 0;
}

/* A job whose task ended (or vanished) without its result. */
static void ended(rg_server *srv, sqlite3 *db, const rg_slurm_job *all, int n,
                  const rg_slurm_job *j, const char *how)
{
    /* This attempt's input is done with: a retry writes its own. */
    char name[48];
    rg_slurm_job_name(j->job, j->attempt, name, sizeof name);
    rg_slurm_forget(srv->slurm, name);
    if (j->cancel) {
        rg_error err;
        rg_fail(&err, RG_ECANCELLED, "", "cancelled while running (scancel)");
        int cancelled = 0;
        if (rg_store_stopped(db, j->job, &err, &cancelled) == RG_OK) {
            if (cancelled)
                rg_slurm_ckpt_remove(srv->slurm, j->job);
            atomic_fetch_add(cancelled ? &srv->jobs_finished : &srv->jobs_requeued, 1);
            rg_log("job %lld running -> %s (Slurm %lld_%d %s)", (long long)j->job,
                   cancelled ? "cancelled" : "queued", j->slurm_id, j->index, how);
        }
        return;
    }
    if (task_scancelled(all, n, j)) {
        /* It shared a task with a job that was cancelled: not its failure. */
        if (rg_store_requeue(db, j->job) == RG_OK) {
            atomic_fetch_add(&srv->jobs_requeued, 1);
            rg_log("job %lld running -> queued (its Slurm task %lld_%d was cancelled for another "
                   "job)", (long long)j->job, j->slurm_id, j->index);
        }
        return;
    }
    char why[160];
    snprintf(why, sizeof why, "its Slurm task %lld_%d %s without its result", j->slurm_id,
             j->index, how);
    int failed = 0;
    if (rg_store_slurm_retry(db, j->job, j->attempt, RG_MAX_ATTEMPTS, why, &failed) == RG_OK) {
        if (failed)
            rg_slurm_ckpt_remove(srv->slurm, j->job);
        atomic_fetch_add(failed ? &srv->jobs_finished : &srv->jobs_requeued, 1);
        rg_log("job %lld running -> %s (%s, attempt %d)", (long long)j->job,
               failed ? "failed" : "queued", why, j->attempt);
    }
}

/* Cancels requested in the store become scancel of their tasks (once). */
static void send_cancels(rg_server *srv, sqlite3 *db, rg_slurm_job *all, int n)
{
    (void)srv;
    for (int i = 0; i < n; i++) {
        rg_slurm_job *j = &all[i];
        if (!j->cancel || j->scancelled || j->slurm_id <= 0)
            continue;
        char target[48];
        snprintf(target, sizeof target, "%lld_%d", j->slurm_id, j->index);
        char *argv[] = {"scancel", target, NULL}, *out = NULL, line[160];
        int rc = rg_slurm_run(argv, &out);
        rg_log("job %lld: cancel requested -> scancel %s (status %d%s%s)", (long long)j->job,
               target, rc, out && *out ? ": " : "", rg_slurm_first_line(out, line, sizeof line));
        free(out);
        if (rc != 0)
            continue; /* tried again at the next pass */
        for (int k = 0; k < n; k++)
            if (all[k].submission == j->submission && all[k].index == j->index) {
                all[k].scancelled = 1;
                rg_store_slurm_seen(db, &all[k]);
            }
    }
}

/* The version reports of the submissions' first tasks (the task script's sub/N/version: the
 * node's name, then `roughgas version`), each looked at once. */
static void check_nodes(struct rg_slurm *sl, const rg_slurm_job *all, int n)
{
    for (int i = 0; i < n; i++) {
        if (i > 0 && all[i].submission == all[i - 1].submission)
            continue;
        char path[PATH_MAX + 48], seen[PATH_MAX + 56];
        snprintf(path, sizeof path, "%s/sub/%lld/version", sl->spool, (long long)all[i].submission);
        snprintf(seen, sizeof seen, "%s.seen", path);
        FILE *f = fopen(path, "r");
        if (f == NULL)
            continue;
        char text[8192];
        size_t len = fread(text, 1, sizeof text - 1, f);
        fclose(f);
        text[len] = '\0';
        char *nl = strchr(text, '\n'), where[128];
        if (nl)
            *nl = '\0';
        snprintf(where, sizeof where, "node %.64s (Slurm %lld_0)", text, all[i].slurm_id);
        rg_slurm_check_version(where, nl ? nl + 1 : "");
        rename(path, seen);
    }
}

/* One poll: squeue, then each job in flight: its result if it came, else its task's state. */
static void poll_slurm(rg_server *srv, sqlite3 *db, rg_slurm_job *all, int n)
{
    struct rg_slurm *sl = srv->slurm;
    task_state *ts = NULL;
    int nts = 0;
    /* squeue first: a task seen ended has renamed its results before it ended, so the files
     * looked at after it are complete. */
    if (squeue_tasks(sl, &ts, &nts) != 0)
        return; /* no answer says nothing about the jobs: nothing is counted missing */
    check_nodes(sl, all, n);
    for (int i = 0; i < n && !atomic_load(&srv->stopping); i++) {
        rg_slurm_job *j = &all[i];
        if (j->slurm_id <= 0 || rg_slurm_ingest(srv, db, j))
            continue;
        const char *st = find_state(ts, nts, j);
        if (st == NULL) {
            if (++j->misses >= MISSES_VANISHED) {
                ended(srv, db, all, n, j, "vanished");
                continue;
            }
            rg_store_slurm_seen(db, j);
            continue;
        }
        int changed = strcmp(j->state, st) != 0 || j->misses != 0;
        snprintf(j->state, sizeof j->state, "%s", st);
        j->misses = 0;
        int cls = slurm_state_class(st);
        if (cls == SL_ACTIVE) {
            rg_slurm_progress(srv, db, j);
            if (j->cancel && j->scancelled)
                j->scancelled = 0, changed = 1; /* still there after scancel: sent again */
            if (changed)
                rg_store_slurm_seen(db, j);
            continue;
        }
        /* A task that ended after our squeue may have left the result between the two looks. */
        if (rg_slurm_ingest(srv, db, j))
            continue;
        char how[48];
        snprintf(how, sizeof how, "ended %s", st);
        if (cls == SL_CANCELLED && !j->cancel && !task_scancelled(all, n, j))
            snprintf(how, sizeof how, "was cancelled outside roughgas");
        rg_store_slurm_seen(db, j);
        ended(srv, db, all, n, j, how);
    }
    free(ts);
}

/* Submissions whose sbatch answer was never recorded (the daemon died during it; the one
 * dispatcher records it before its next pass, so only a restart sees one) are looked up by
 * name; not found, their jobs go back to the queue uncounted. */
static void reattach(rg_server *srv, sqlite3 *db, rg_slurm_job *all, int n)
{
    struct rg_slurm *sl = srv->slurm;
    int64_t looked = 0;
    long long found = 0;
    for (int i = 0; i < n; i++) {
        rg_slurm_job *j = &all[i];
        if (j->slurm_id > 0)
            continue;
        if (j->submission != looked) {
            looked = j->submission;
            found = 0;
            char name[64];
            snprintf(name, sizeof name, "--name=%s%lld", sl->prefix, (long long)j->submission);
            char *argv[] = {"squeue", "--me", "--noheader", "--states=all", name, "--format=%F",
                            NULL};
            char *out = NULL;
            int rc = rg_slurm_run(argv, &out);
            if (rc == 0 && out)
                found = atoll(out);
            free(out);
            if (rc != 0) {
                found = -1; /* no answer: kept as they are, asked again at the next poll */
                rg_log("slurm: squeue cannot tell whether submission %s%lld exists (status %d)",
                       sl->prefix, (long long)j->submission, rc);
                continue;
            }
            if (found > 0 && rg_store_slurm_submitted(db, j->submission, found) == RG_OK)
                rg_log("slurm: submission %s%lld found in Slurm as job %lld", sl->prefix,
                       (long long)j->submission, found);
        }
        if (found == 0 && rg_store_requeue(db, j->job) == RG_OK)
            rg_log("job %lld running -> queued (its submission never reached Slurm)",
                   (long long)j->job);
    }
}

static void *dispatcher_main(void *arg)
{
    rg_server *srv = arg;
    struct rg_slurm *sl = srv->slurm;
    sqlite3 *db = rg_store_connect(&srv->store);
    if (db == NULL) {
        rg_log("slurm: cannot open the database");
        return NULL;
    }
    double last_poll = 0.0, last_claim = 0.0;
    while (!atomic_load(&srv->stopping)) {
        rg_slurm_job *all = NULL;
        int n = 0;
        if (rg_store_slurm_inflight(db, &all, &n) == RG_OK) {
            send_cancels(srv, db, all, n);
            double t = rg_now();
            if (n > 0 && t - last_poll >= sl->cfg.poll) {
                last_poll = t;
                int unrecorded = 0;
                for (int i = 0; i < n; i++)
                    unrecorded |= all[i].slurm_id <= 0;
                if (unrecorded)
                    reattach(srv, db, all, n); /* their turn comes at the next poll */
                else
                    poll_slurm(srv, db, all, n);
            }
            if (t - last_claim >= CLAIM_EVERY) {
                last_claim = t;
                rg_slurm_submit_queued(srv, db, n);
            }
        }
        free(all);
        /* Until a submission or a cancel (rg_server_kick), or the next claim/poll moment. */
        rg_server_nap(srv);
    }
    rg_store_disconnect(db);
    return NULL;
}

int rg_slurm_dispatch_start(rg_server *srv)
{
    int e = pthread_create(&srv->slurm->thread, NULL, dispatcher_main, srv);
    if (e != 0) {
        rg_log("slurm: cannot start the dispatcher: %s", strerror(e));
        return -1;
    }
    srv->slurm->started = 1;
    /* The worker as this host runs it (the nodes' own is checked with each submission's first
     * task, check_nodes). */
    char *argv[] = {srv->slurm->worker, "version", NULL}, *out = NULL;
    rg_slurm_run(argv, &out);
    rg_slurm_check_version("the head node", out);
    free(out);
    rg_log("slurm: executor ready (spool %s, worker %s, poll every %g s, job names %s*)",
           srv->slurm->spool, srv->slurm->worker, srv->slurm->cfg.poll, srv->slurm->prefix);
    return 0;
}
