/* slurm.c — the Slurm executor (roughgasd --executor slurm).
 *
 * One dispatcher thread replaces the worker pool. It claims queued jobs (the store's ordinary
 * claim: state running, attempts + 1), writes each one's parameters into the spool directory,
 * packs them into array tasks (points estimated shorter than --slurm-batch-seconds share a task)
 * and submits the array with one sbatch. On the node, the task script runs `roughgas run --local`
 * for each of its jobs and renames the result document (or the job's own error) into spool/out/.
 * The dispatcher ingests those files with rg_store_finish_ok, the same one transaction a local
 * worker's result goes through, so a result stored from Slurm is byte for byte the local one.
 *
 * squeue is asked at most once per --slurm-poll seconds, for this user's jobs, and its states
 * decide what happens to a job whose result has not come (the table below). Cancels become
 * scancel at once. Every command runs through posix_spawn with its arguments one by one (no
 * shell), with a deadline. The store keeps which task runs which job at which attempt (schema
 * 005_slurm.sql), so a daemon that starts again re-attaches to the tasks in flight. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "buf.h"
#include "job.h"
#include "engine.h"
#include "slurm.h"
#include "store_slurm.h"

extern char **environ;

#define CMD_TIMEOUT 60.0             /* seconds a Slurm command may take before it is killed */
#define CMD_OUTPUT_MAX (8u << 20)    /* bytes of a command's output kept */
#define MAX_ARRAY 1000               /* tasks of one submission (Slurm's MaxArraySize is 1001) */
#define CLAIM_EVERY 0.5              /* seconds between claim passes: a burst of POSTs is one array */
#define MISSES_VANISHED 2            /* polls in a row without the task: it vanished */
#define EST_SAFETY 10.0              /* time limit = estimate x this + EST_SLACK (ASan, busy nodes) */
#define EST_SLACK 120.0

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

struct rg_slurm {
    rg_slurm_config cfg;
    char spool[PATH_MAX];
    char worker[PATH_MAX + 16];
    char script[PATH_MAX + 16];
    char prefix[32]; /* job names are prefix + submission number */
    pthread_t thread;
    int started;
};

/* ---- configuration ---- */

void rg_slurm_config_default(rg_slurm_config *c)
{
    memset(c, 0, sizeof *c);
    c->poll = 10.0;
    c->batch_seconds = 60.0;
    c->threads = 1;
    c->max_jobs = 1000;
}

const char *rg_slurm_usage(void)
{
    return "  --executor local|slurm   run jobs in worker threads (default) or through Slurm:\n"
           "    --slurm-partition P --slurm-account A --slurm-qos Q   sbatch's own options\n"
           "    --slurm-option ARG     one more sbatch argument (repeatable), e.g. --constraint=x\n"
           "    --slurm-spool DIR      shared with the compute nodes (default DB.slurm)\n"
           "    --slurm-worker PATH    roughgas on the compute nodes (default: beside roughgasd)\n"
           "    --slurm-poll S         seconds between squeue polls, [1, 3600] (default 10)\n"
           "    --slurm-batch-seconds S  points estimated under S share an array task (default 60)\n"
           "    --slurm-threads N      CPUs per job, at most one per replica (default 1)\n"
           "    --slurm-mem MB --slurm-time MIN  every task's --mem/--time instead of the estimate\n"
           "    --slurm-max-jobs N     jobs in flight in Slurm at most (default 1000)\n";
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

/* ---- commands ---- */

/* Runs argv (PATH lookup, no shell) with stdin from /dev/null; its stdout and stderr together
 * into *out (malloc'd, NUL-terminated; NULL on failure). Killed past CMD_TIMEOUT. Returns the
 * exit status, or -1 when it could not run or was killed. */
static int run_cmd(char *const argv[], char **out)
{
    *out = NULL;
    int fd[2];
    if (pipe(fd) != 0)
        return -1;
    fcntl(fd[0], F_SETFD, FD_CLOEXEC);
    posix_spawn_file_actions_t fa;
    posix_spawnattr_t at;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 1);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 2);
    posix_spawn_file_actions_addclose(&fa, fd[1]);
    posix_spawnattr_init(&at);
    /* The daemon blocks SIGTERM/SIGINT for sigwait and ignores SIGPIPE: not the child. */
    sigset_t none, def;
    sigemptyset(&none);
    sigemptyset(&def);
    sigaddset(&def, SIGPIPE);
    posix_spawnattr_setsigmask(&at, &none);
    posix_spawnattr_setsigdefault(&at, &def);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    pid_t pid;
    int e = posix_spawnp(&pid, argv[0], &fa, &at, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
    close(fd[1]);
    if (e != 0) {
        close(fd[0]);
        rg_log("slurm: cannot run %s: %s", argv[0], strerror(e));
        return -1;
    }
    rg_buf b;
    rg_buf_init(&b, CMD_OUTPUT_MAX);
    double deadline = rg_now() + CMD_TIMEOUT;
    int killed = 0;
    for (;;) {
        double left = deadline - rg_now();
        if (left <= 0.0) {
            kill(pid, SIGKILL);
            killed = 1;
            break;
        }
        struct pollfd p = {fd[0], POLLIN, 0};
        int n = poll(&p, 1, (int)(left * 1000.0) + 1);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            continue;
        char chunk[4096];
        ssize_t r = read(fd[0], chunk, sizeof chunk);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        if (!b.overflow)
            rg_buf_add(&b, chunk, (size_t)r); /* past the cap: read on, keep nothing more */
    }
    close(fd[0]);
    int st = 0;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
        ;
    *out = rg_buf_take(&b);
    if (killed) {
        rg_log("slurm: %s took over %.0f s and was killed", argv[0], CMD_TIMEOUT);
        return -1;
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The first line of a command's output, for the log. */
static const char *first_line(char *s, char *buf, size_t size)
{
    snprintf(buf, size, "%s", s ? s : "");
    buf[strcspn(buf, "\n")] = '\0';
    return buf;
}

/* ---- the spool ---- */

/* The task script: static text (the paths come as arguments, never spliced into shell). */
static const char task_script[] =
    "#!/bin/sh\n"
    "# roughgas Slurm array task, written by roughgasd --executor slurm. Arguments: the roughgas\n"
    "# binary, the spool directory, the submission number. Runs each job listed for this task\n"
    "# with `roughgas run --local -`; its result document (or the job's own error) is renamed\n"
    "# into out/ only when complete, so the daemon never reads half a file. A run that crashes\n"
    "# fails the task, and the daemon retries the jobs without a result.\n"
    "set -u\n"
    "rg=$1 spool=$2 sub=$3\n"
    "list=\"$spool/sub/$sub/${SLURM_ARRAY_TASK_ID:?not a Slurm array task}\"\n"
    "while read -r name; do\n"
    "  out=\"$spool/out/$name.json\"\n"
    "  [ -e \"$out\" ] && continue\n"
    "  tmp=\"$spool/out/.$name.${SLURM_JOB_ID:-0}\"\n"
    "  echo \"roughgas-task: job $name on $(hostname) (Slurm job ${SLURM_JOB_ID:-?})\"\n"
    "  \"$rg\" run --local - <\"$spool/in/$name.json\" >\"$tmp.out\" 2>\"$tmp.err\"\n"
    "  rc=$?\n"
    "  if [ $rc -eq 0 ]; then\n"
    "    mv -f \"$tmp.out\" \"$out\"\n"
    "  elif [ $rc -le 2 ] && [ \"$(head -c 9 \"$tmp.err\")\" = '{\"error\":' ]; then\n"
    "    mv -f \"$tmp.err\" \"$out\"\n"
    "  else\n"
    "    cat \"$tmp.err\" >&2\n"
    "    echo \"roughgas-task: job $name: roughgas exited with status $rc\" >&2\n"
    "    rm -f \"$tmp.out\" \"$tmp.err\"\n"
    "    exit 1\n"
    "  fi\n"
    "  rm -f \"$tmp.out\" \"$tmp.err\"\n"
    "done <\"$list\"\n";

static int make_dir(const char *path)
{
    if (mkdir(path, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, "roughgasd: cannot create %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* Writes text to path through a temporary name and a rename. 0 or -1 (logged). */
static int write_file(const char *path, const char *text, mode_t mode)
{
    char tmp[PATH_MAX + 8];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    int ok = f != NULL && fputs(text, f) >= 0;
    if (f != NULL && fclose(f) != 0)
        ok = 0;
    if (ok && chmod(tmp, mode) == 0 && rename(tmp, path) == 0)
        return 0;
    rg_log("slurm: cannot write %s: %s", path, strerror(errno));
    unlink(tmp);
    return -1;
}

int rg_slurm_init(rg_server *srv, const rg_slurm_config *c, const char *db)
{
    struct rg_slurm *sl = calloc(1, sizeof *sl);
    if (sl == NULL)
        return -1;
    sl->cfg = *c;
    char spool[PATH_MAX];
    snprintf(spool, sizeof spool, "%s%s", c->spool ? c->spool : db, c->spool ? "" : ".slurm");
    if (make_dir(spool) != 0 || realpath(spool, sl->spool) == NULL) {
        fprintf(stderr, "roughgasd: --slurm-spool %s: %s\n", spool, strerror(errno));
        free(sl);
        return -1;
    }
    static const char *const sub[] = {"in", "out", "sub", "log"};
    for (int i = 0; i < 4; i++) {
        char d[PATH_MAX + 8];
        snprintf(d, sizeof d, "%s/%s", sl->spool, sub[i]);
        if (make_dir(d) != 0) {
            free(sl);
            return -1;
        }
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
    snprintf(sl->script, sizeof sl->script, "%s/rg-task.sh", sl->spool);
    if (write_file(sl->script, task_script, 0755) != 0) {
        free(sl);
        return -1;
    }
    /* Job names tell this daemon's jobs from any other's: a hash of the spool's path. */
    uint32_t h = 2166136261u;
    for (const char *p = sl->spool; *p; p++)
        h = (h ^ (unsigned char)*p) * 16777619u;
    snprintf(sl->prefix, sizeof sl->prefix, "rg-%08x-", h);
    srv->slurm = sl;
    srv->n_workers = 0;
    return 0;
}

static void job_name(const rg_slurm_job *j, char *buf, size_t size)
{
    snprintf(buf, size, "%lld.%d", (long long)j->job, j->attempt);
}

static void spool_path(struct rg_slurm *sl, const char *dir, const char *name, char *buf,
                       size_t size)
{
    snprintf(buf, size, "%s/%s/%s.json", sl->spool, dir, name);
}

/* ---- submitting ---- */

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

/* The job's input file: its canonical parameters with the threads and the budget it runs with. */
static int write_input(struct rg_slurm *sl, rg_server *srv, const char *canon, const rg_params *p,
                       int threads, double budget, const char *name)
{
    json_t *j = json_loads(canon, 0, NULL);
    if (j == NULL)
        return -1;
    if (p->kind != RG_KIND_THEORY)
        json_object_set_new(j, "threads", json_integer(threads));
    json_object_set_new(j, "max_seconds", json_real(budget > 0.0 ? budget : srv->limits.max_seconds));
    char *text = rg_json_dump(j);
    json_decref(j);
    char path[PATH_MAX + 64];
    /* A result of this name left by an earlier database in the same spool is not this job's. */
    spool_path(sl, "out", name, path, sizeof path);
    unlink(path);
    spool_path(sl, "in", name, path, sizeof path);
    int rc = text ? write_file(path, text, 0644) : -1;
    free(text);
    return rc;
}

/* Claims queued jobs (up to the room left under --slurm-max-jobs) and submits them as one array.
 * Returns the number submitted. */
static int submit_queued(rg_server *srv, sqlite3 *db, int in_flight)
{
    struct rg_slurm *sl = srv->slurm;
    int room = sl->cfg.max_jobs - in_flight;
    if (room <= 0)
        return 0;
    int cap = room < MAX_ARRAY ? room : MAX_ARRAY, n = 0;
    claimed *c = calloc((size_t)cap, sizeof *c);
    if (c == NULL)
        return 0;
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
        char name[48];
        snprintf(name, sizeof name, "%lld.%d", (long long)id, attempts);
        if (write_input(sl, srv, params, &p, k->threads, budget, name) != 0) {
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
    if (n == 0) {
        free(c);
        return 0;
    }
    /* Pack in claim order (a sweep's points are consecutive): a task takes jobs while their
     * estimates add up to at most --slurm-batch-seconds; a longer job has a task of its own.
     * An array's tasks share one request: the most CPUs and memory, the longest task. */
    int tasks = 0, cpus = 1;
    double sum = 0.0, task_limit = 0.0, max_limit = 0.0, mem = 0.0;
    for (int i = 0; i < n; i++) {
        if (i == 0 || sum + c[i].est > sl->cfg.batch_seconds) {
            tasks++;
            sum = task_limit = 0.0;
        }
        c[i].task = tasks - 1;
        sum += c[i].est;
        task_limit += c[i].limit;
        max_limit = fmax(max_limit, task_limit);
        mem = fmax(mem, c[i].mem);
        cpus = c[i].threads > cpus ? c[i].threads : cpus;
    }
    /* Memory: the job's bytes, doubled for the engine's copies and the documents, plus 256 MB
     * for the process itself. */
    int mem_mb = sl->cfg.mem_mb ? sl->cfg.mem_mb : (int)ceil(256.0 + 2.0 * mem / 1048576.0);
    int minutes = sl->cfg.time_minutes ? sl->cfg.time_minutes : (int)ceil(max_limit / 60.0);
    int64_t *ids = malloc((size_t)n * sizeof *ids);
    int *att = malloc((size_t)n * sizeof *att), *idx = malloc((size_t)n * sizeof *idx);
    int64_t sub = 0;
    int ok = ids && att && idx;
    for (int i = 0; ok && i < n; i++)
        ids[i] = c[i].id, att[i] = c[i].attempt, idx[i] = c[i].task;
    ok = ok && rg_store_slurm_submission(db, ids, att, idx, n, tasks, cpus, mem_mb, minutes,
                                         &sub) == RG_OK;
    /* The task lists: sub/<submission>/<task>, one job name a line. */
    char dir[PATH_MAX + 32];
    snprintf(dir, sizeof dir, "%s/sub/%lld", sl->spool, (long long)sub);
    ok = ok && (mkdir(dir, 0755) == 0 || errno == EEXIST); /* EEXIST: a spool reused */
    for (int t = 0, i = 0; ok && t < tasks; t++) {
        rg_buf b;
        rg_buf_init(&b, 1u << 20);
        for (; i < n && c[i].task == t; i++)
            rg_buf_printf(&b, "%lld.%d\n", (long long)c[i].id, c[i].attempt);
        char *text = rg_buf_take(&b), path[PATH_MAX + 64];
        snprintf(path, sizeof path, "%s/%d", dir, t);
        ok = text != NULL && write_file(path, text, 0644) == 0;
        free(text);
    }
    char *out = NULL, why[200] = "the submission could not be prepared";
    long long slurm_id = 0;
    if (ok) {
        char array[32], jname[64], output[PATH_MAX + 32], chdir_[PATH_MAX + 16], cpu[32], memo[32],
            timeo[32], subs[32], part[160], acct[160], qos[160];
        snprintf(array, sizeof array, "--array=0-%d", tasks - 1);
        snprintf(jname, sizeof jname, "--job-name=%s%lld", sl->prefix, (long long)sub);
        snprintf(output, sizeof output, "--output=%s/log/%%A_%%a.out", sl->spool);
        snprintf(chdir_, sizeof chdir_, "--chdir=%s", sl->spool);
        snprintf(cpu, sizeof cpu, "--cpus-per-task=%d", cpus);
        snprintf(memo, sizeof memo, "--mem=%d", mem_mb);
        snprintf(timeo, sizeof timeo, "--time=%d", minutes);
        snprintf(subs, sizeof subs, "%lld", (long long)sub);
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
        argv[a] = NULL;
        int rc = run_cmd(argv, &out);
        char *end = NULL;
        /* --parsable answers "jobid" or "jobid;cluster". */
        if (rc == 0 && out)
            slurm_id = strtoll(out, &end, 10);
        if (rc != 0 || slurm_id <= 0 || (end && *end != '\0' && *end != ';' && *end != '\n')) {
            char line[160];
            snprintf(why, sizeof why, "sbatch failed (status %d): %s", rc,
                     first_line(out, line, sizeof line));
            slurm_id = 0;
        }
    }
    if (slurm_id > 0 && rg_store_slurm_submitted(db, sub, slurm_id) == RG_OK) {
        rg_log("slurm: submitted %d job(s) in %d task(s) as Slurm job %lld (%s%lld: %d CPU, %d MB, "
               "%d min)", n, tasks, slurm_id, sl->prefix, (long long)sub, cpus, mem_mb, minutes);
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
    free(out);
    free(ids);
    free(att);
    free(idx);
    free(c);
    return n;
}

/* ---- results ---- */

static rg_status status_from_name(const char *name)
{
#define RG_STATUS_BY_NAME(id, value, nm) if (strcmp(name, nm) == 0) return RG_##id;
    RG_STATUS_MAP(RG_STATUS_BY_NAME)
#undef RG_STATUS_BY_NAME
    return RG_EINTERNAL;
}

static const char *str_or(const json_t *o, const char *key, const char *dflt)
{
    const char *v = json_string_value(json_object_get(o, key));
    return v ? v : dflt;
}

/* The result (or error) file of job j, if the task left one: stored, and 1 returned. */
static int ingest(rg_server *srv, sqlite3 *db, const rg_slurm_job *j)
{
    struct rg_slurm *sl = srv->slurm;
    char name[48], in[PATH_MAX + 64], out[PATH_MAX + 64];
    job_name(j, name, sizeof name);
    spool_path(sl, "out", name, out, sizeof out);
    spool_path(sl, "in", name, in, sizeof in);
    if (access(out, F_OK) != 0)
        return 0;
    json_error_t jerr;
    json_t *doc = json_load_file(out, JSON_REJECT_DUPLICATES, &jerr);
    const json_t *e = json_object_get(doc, "error");
    rg_status rc;
    if (doc == NULL || json_is_object(e)) {
        rg_error err;
        if (doc == NULL)
            rg_fail(&err, RG_EINTERNAL, "", "the result from Slurm is not JSON: %s", jerr.text);
        else
            rg_fail(&err, status_from_name(str_or(e, "code", "")), str_or(e, "field", ""), "%s",
                    str_or(e, "message", "the job failed"));
        rc = rg_store_finish_err(db, j->job, RG_JOB_FAILED, &err);
        if (rc == RG_OK) {
            rg_log("job %lld running -> failed (%s %s: %s)", (long long)j->job,
                   rg_status_name(err.code), err.field, err.message);
            atomic_fetch_add(&srv->jobs_finished, 1);
        }
    } else {
        rc = rg_store_finish_ok(db, j->job, doc);
        if (rc == RG_OK) {
            const json_t *wall = json_object_get(doc, "wall_seconds");
            rg_log("job %lld running -> succeeded (Slurm %lld_%d, %.3f s)", (long long)j->job,
                   j->slurm_id, j->index, json_is_number(wall) ? json_number_value(wall) : 0.0);
            atomic_fetch_add(&srv->jobs_succeeded, 1);
            atomic_fetch_add(&srv->jobs_finished, 1);
            const json_t *col = json_object_get(doc, "collisions");
            if (json_is_number(col) && json_is_number(wall) &&
                strcmp(str_or(doc, "kind", ""), "dsmc") == 0) {
                double cur = atomic_load(&srv->dsmc_collisions);
                while (!atomic_compare_exchange_weak(&srv->dsmc_collisions, &cur,
                                                     cur + json_number_value(col)))
                    ;
                cur = atomic_load(&srv->dsmc_seconds);
                while (!atomic_compare_exchange_weak(&srv->dsmc_seconds, &cur,
                                                     cur + json_number_value(wall)))
                    ;
            }
        }
    }
    json_decref(doc);
    if (rc != RG_OK)
        return 1; /* the store is busy: the file stays, the next poll tries again */
    unlink(out);
    unlink(in);
    return 1;
}

/* ---- polling ---- */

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
    int rc = run_cmd(argv, &text);
    if (rc != 0 || text == NULL) {
        char line[160];
        rg_log("slurm: squeue failed (status %d): %s", rc, first_line(text, line, sizeof line));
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
    char name[48], in[PATH_MAX + 64];
    job_name(j, name, sizeof name);
    spool_path(srv->slurm, "in", name, in, sizeof in);
    unlink(in);
    if (j->cancel) {
        rg_error err;
        rg_fail(&err, RG_ECANCELLED, "", "cancelled while running (scancel)");
        int cancelled = 0;
        if (rg_store_stopped(db, j->job, &err, &cancelled) == RG_OK) {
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
        int rc = run_cmd(argv, &out);
        rg_log("job %lld: cancel requested -> scancel %s (status %d%s%s)", (long long)j->job,
               target, rc, out && *out ? ": " : "", first_line(out, line, sizeof line));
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
    for (int i = 0; i < n && !atomic_load(&srv->stopping); i++) {
        rg_slurm_job *j = &all[i];
        if (j->slurm_id <= 0 || ingest(srv, db, j))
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
            if (j->cancel && j->scancelled)
                j->scancelled = 0, changed = 1; /* still there after scancel: sent again */
            if (changed)
                rg_store_slurm_seen(db, j);
            continue;
        }
        /* A task that ended after our squeue may have left the result between the two looks. */
        if (ingest(srv, db, j))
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
            int rc = run_cmd(argv, &out);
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
                submit_queued(srv, db, n);
            }
        }
        free(all);
        /* Until a submission or a cancel (rg_server_kick), or the next claim/poll moment. */
        rg_server_nap(srv);
    }
    rg_store_disconnect(db);
    return NULL;
}

int rg_slurm_start(rg_server *srv)
{
    int e = pthread_create(&srv->slurm->thread, NULL, dispatcher_main, srv);
    if (e != 0) {
        rg_log("slurm: cannot start the dispatcher: %s", strerror(e));
        return -1;
    }
    srv->slurm->started = 1;
    rg_log("slurm: executor ready (spool %s, worker %s, poll every %g s, job names %s*)",
           srv->slurm->spool, srv->slurm->worker, srv->slurm->cfg.poll, srv->slurm->prefix);
    return 0;
}

void rg_slurm_stop(rg_server *srv)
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

void rg_slurm_cancel(rg_server *srv, int64_t id)
{
    (void)id; /* the store has the request; the dispatcher reads it */
    rg_server_kick(srv);
}
