/* slurm_submit.c — the Slurm executor's submissions: queued jobs claimed (the store's ordinary
 * claim: state running, attempts + 1), their inputs written into the spool, packed into array
 * tasks (points estimated shorter than --slurm-batch-seconds share a task) and submitted with
 * one sbatch. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "buf.h"
#include "engine.h"
#include "slurm_internal.h"

#define MAX_ARRAY 1000               /* tasks of one submission (Slurm's MaxArraySize is 1001) */
#define EST_SAFETY 10.0              /* time limit = estimate x this + EST_SLACK (ASan, busy nodes) */
#define EST_SLACK 120.0

/* The estimate of a job's run in seconds on `threads` threads (for packing and --time): the
 * engine table's nominal cost (the one the quotas use), the replicas shared by the threads. */
static double estimate_seconds(const rg_params *p, int threads)
{
    int t = p->kind == RG_KIND_THEORY ? 1 : threads < p->replicas ? threads : p->replicas;
    return 1.0 + rg_engine_cost_seconds(p) / (t > 0 ? t : 1);
}

typedef struct {
    int64_t id;
    int attempt;
    int task;
    int threads;
    double est, limit, mem;
} claimed;

/* What every task of one array asks for. */
typedef struct {
    int tasks, cpus, mem_mb, minutes;
} request;

/* Claims up to cap queued jobs into c, each one's input written to the spool. Returns how many. */
static int claim_jobs(rg_server *srv, sqlite3 *db, claimed *c, int cap)
{
    struct rg_slurm *sl = srv->slurm;
    int n = 0;
    while (n < cap && !atomic_load(&srv->stopping)) {
        int64_t id;
        char *params = NULL;
        int attempts = 0;
        double budget = 0.0;
        if (rg_store_claim(db, &id, &params, &attempts, &budget) != RG_OK)
            break;
        atomic_fetch_add(&srv->jobs_claimed, 1);
        rg_params p;
        if (rg_claimed_params(srv, db, id, params, &p)) {
            free(params);
            continue;
        }
        claimed *k = &c[n];
        k->id = id;
        k->attempt = attempts;
        /* The job's own threads, else the daemon's --slurm-threads, at most one per replica
         * (the engines run replicas in parallel). */
        int own = 0;
        rg_store_job_threads(db, id, &own);
        int want = own > 0 ? own : sl->cfg.threads;
        k->threads = p.kind == RG_KIND_THEORY ? 1
                     : want < p.replicas ? want
                                         : (p.replicas > 0 ? p.replicas : 1);
        double b = budget > 0.0 ? budget : srv->limits.max_seconds;
        k->est = estimate_seconds(&p, k->threads);
        /* The job's own max_seconds is its time request; else the estimate, within the
         * daemon's budget. */
        k->limit = budget > 0.0 ? budget + EST_SLACK
                                : fmin(k->est * EST_SAFETY + EST_SLACK, b + EST_SLACK);
        k->mem = rg_params_memory_bytes(&p);
        char name[48], nonce[RG_SLURM_NONCE_LEN + 1], *canon = NULL;
        double started = 0.0;
        rg_slurm_job_name(id, attempts, name, sizeof name);
        int ok = rg_store_slurm_run(db, id, &canon, &started) == RG_OK;
        free(canon);
        if (ok)
            rg_slurm_nonce(id, attempts, started, nonce);
        if (!ok || rg_slurm_write_input(sl, srv, params, &p, k->threads, budget, id, name, nonce) != 0) {
            rg_error e2;
            rg_fail(&e2, RG_EINTERNAL, "", "the job's input could not be written to the spool");
            rg_store_finish_err(db, id, RG_JOB_FAILED, &e2);
            atomic_fetch_add(&srv->jobs_finished, 1);
            free(params);
            continue;
        }
        free(params);
        n++;
    }
    return n;
}

/* Packs in claim order (a sweep's points are consecutive): a task takes jobs while their
 * estimates add up to at most --slurm-batch-seconds; a longer job has a task of its own. An
 * array's tasks share one request: the most CPUs and memory, the longest task. */
static request pack(const rg_slurm_config *cfg, claimed *c, int n)
{
    request r = {0, 1, 0, 0};
    double sum = 0.0, task_limit = 0.0, max_limit = 0.0, mem = 0.0;
    for (int i = 0; i < n; i++) {
        if (i == 0 || sum + c[i].est > cfg->batch_seconds) {
            r.tasks++;
            sum = task_limit = 0.0;
        }
        c[i].task = r.tasks - 1;
        sum += c[i].est;
        task_limit += c[i].limit;
        max_limit = fmax(max_limit, task_limit);
        mem = fmax(mem, c[i].mem);
        r.cpus = c[i].threads > r.cpus ? c[i].threads : r.cpus;
    }
    /* Memory: the job's bytes, doubled for the engine's copies and the documents, plus 256 MB
     * for the process itself. */
    r.mem_mb = cfg->mem_mb ? cfg->mem_mb : (int)ceil(256.0 + 2.0 * mem / 1048576.0);
    r.minutes = cfg->time_minutes ? cfg->time_minutes : (int)ceil(max_limit / 60.0);
    return r;
}

/* Records the submission in the store (*sub its number) and writes its task lists,
 * sub/<submission>/<task>, one job name a line. 0 or -1. */
static int record(struct rg_slurm *sl, sqlite3 *db, const claimed *c, int n, const request *r,
                  int64_t *sub)
{
    int64_t *ids = malloc((size_t)n * sizeof *ids);
    int *att = malloc((size_t)n * sizeof *att), *idx = malloc((size_t)n * sizeof *idx);
    int ok = ids && att && idx;
    for (int i = 0; ok && i < n; i++)
        ids[i] = c[i].id, att[i] = c[i].attempt, idx[i] = c[i].task;
    ok = ok && rg_store_slurm_submission(db, ids, att, idx, n, r->tasks, r->cpus, r->mem_mb,
                                         r->minutes, sub) == RG_OK;
    free(ids);
    free(att);
    free(idx);
    char dir[PATH_MAX + 32];
    snprintf(dir, sizeof dir, "%s/sub/%lld", sl->spool, (long long)*sub);
    ok = ok && (mkdir(dir, sl->cfg.spool_mode) == 0 || errno == EEXIST); /* EEXIST: a spool reused */
    for (int t = 0, i = 0; ok && t < r->tasks; t++) {
        rg_buf b;
        rg_buf_init(&b, 1u << 20);
        for (; i < n && c[i].task == t; i++)
            rg_buf_printf(&b, "%lld.%d\n", (long long)c[i].id, c[i].attempt);
        char *text = rg_buf_take(&b), path[PATH_MAX + 64];
        snprintf(path, sizeof path, "%s/%d", dir, t);
        ok = text != NULL && rg_slurm_write_file(path, text, rg_slurm_file_mode(sl)) == 0;
        free(text);
    }
    return ok ? 0 : -1;
}

/* sbatch of submission sub: the Slurm job id, or 0 with why says what went wrong. */
static long long sbatch(struct rg_slurm *sl, int64_t sub, const request *r, char *why,
                        size_t why_size)
{
    char array[32], jname[64], output[PATH_MAX + 32], chdir_[PATH_MAX + 16], cpu[32], memo[32],
        timeo[32], subs[32], part[160], acct[160], qos[160], mask[8];
    snprintf(array, sizeof array, "--array=0-%d", r->tasks - 1);
    snprintf(jname, sizeof jname, "--job-name=%s%lld", sl->prefix, (long long)sub);
    snprintf(output, sizeof output, "--output=%s/log/%%A_%%a.out", sl->spool);
    snprintf(chdir_, sizeof chdir_, "--chdir=%s", sl->spool);
    snprintf(cpu, sizeof cpu, "--cpus-per-task=%d", r->cpus);
    snprintf(memo, sizeof memo, "--mem=%d", r->mem_mb);
    snprintf(timeo, sizeof timeo, "--time=%d", r->minutes);
    snprintf(subs, sizeof subs, "%lld", (long long)sub);
    snprintf(mask, sizeof mask, "%03o", ~sl->cfg.spool_mode & 0777u);
    char *argv[24 + RG_SLURM_MAX_EXTRA];
    int a = 0;
    argv[a++] = "sbatch";
    argv[a++] = "--parsable";
    /* roughgasd retries failed tasks itself, counting the attempts: Slurm must not. */
    argv[a++] = "--no-requeue";
    argv[a++] = array, argv[a++] = jname, argv[a++] = output, argv[a++] = chdir_;
    argv[a++] = cpu, argv[a++] = memo, argv[a++] = timeo;
    if (sl->cfg.partition) {
        snprintf(part, sizeof part, "--partition=%s", sl->cfg.partition);
        argv[a++] = part;
    }
    if (sl->cfg.account) {
        snprintf(acct, sizeof acct, "--account=%s", sl->cfg.account);
        argv[a++] = acct;
    }
    if (sl->cfg.qos) {
        snprintf(qos, sizeof qos, "--qos=%s", sl->cfg.qos);
        argv[a++] = qos;
    }
    for (int i = 0; i < sl->cfg.n_extra; i++)
        argv[a++] = (char *)sl->cfg.extra[i];
    argv[a++] = sl->script, argv[a++] = sl->worker, argv[a++] = sl->spool, argv[a++] = subs;
    argv[a++] = mask;
    argv[a] = NULL;
    char *out = NULL, *end = NULL;
    long long slurm_id = 0;
    int rc = rg_slurm_run(argv, &out);
    /* --parsable answers "jobid" or "jobid;cluster". */
    if (rc == 0 && out)
        slurm_id = strtoll(out, &end, 10);
    if (rc != 0 || slurm_id <= 0 || (end && *end != '\0' && *end != ';' && *end != '\n')) {
        char line[160];
        snprintf(why, why_size, "sbatch failed (status %d): %s", rc,
                 rg_slurm_first_line(out, line, sizeof line));
        slurm_id = 0;
    }
    free(out);
    return slurm_id;
}

int rg_slurm_submit_queued(rg_server *srv, sqlite3 *db, int in_flight)
{
    struct rg_slurm *sl = srv->slurm;
    int room = sl->cfg.max_jobs - in_flight;
    if (room <= 0)
        return 0;
    int cap = room < MAX_ARRAY ? room : MAX_ARRAY;
    claimed *c = calloc((size_t)cap, sizeof *c);
    if (c == NULL)
        return 0;
    int n = claim_jobs(srv, db, c, cap);
    if (n == 0) {
        free(c);
        return 0;
    }
    request r = pack(&sl->cfg, c, n);
    int64_t sub = 0;
    char why[200] = "the submission could not be prepared";
    long long slurm_id = record(sl, db, c, n, &r, &sub) == 0 ? sbatch(sl, sub, &r, why, sizeof why)
                                                             : 0;
    if (slurm_id > 0 && rg_store_slurm_submitted(db, sub, slurm_id) == RG_OK) {
        rg_log("slurm: submitted %d job(s) in %d task(s) as Slurm job %lld (%s%lld: %d CPU, %d MB, "
               "%d min)", n, r.tasks, slurm_id, sl->prefix, (long long)sub, r.cpus, r.mem_mb,
               r.minutes);
        for (int i = 0; i < n; i++)
            rg_log("job %lld queued -> running (Slurm %lld_%d, attempt %d)", (long long)c[i].id,
                   slurm_id, c[i].task, c[i].attempt);
    } else {
        /* Counted: a submission Slurm refuses (a wrong partition) ends the jobs failed with
         * sbatch's message after RG_MAX_ATTEMPTS, rather than retrying them for ever. */
        rg_log("slurm: %s", why);
        for (int i = 0; i < n; i++) {
            int failed = 0;
            rg_store_slurm_retry(db, c[i].id, c[i].attempt, RG_MAX_ATTEMPTS, why, &failed);
            if (failed)
                atomic_fetch_add(&srv->jobs_finished, 1);
            else
                atomic_fetch_add(&srv->jobs_requeued, 1);
        }
        n = 0;
    }
    free(c);
    return n;
}
