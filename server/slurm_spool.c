/* slurm_spool.c — the Slurm executor's spool directory, shared with the compute nodes: in/ (a
 * job's input), out/ (its result or error, renamed there when complete), progress/ (what its
 * run has done so far), rejected/ (results that failed the checks, kept for inspection), sub/
 * (each array task's list of jobs, and task 0's report of the worker's version), log/ (Slurm's
 * output of each task), ckpt/ (each running job's checkpoint, JOB.ckpt, written by its runner)
 * and the task script rg-task.sh. Private to the daemon's user unless
 * --slurm-spool-mode says otherwise. */
#include <errno.h>
#include <gnutls/crypto.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "executor.h"
#include "job.h"
#include "slurm_internal.h"

/* The task script: static text (the paths come as arguments, never spliced into shell). */
static const char task_script[] =
    "#!/bin/sh\n"
    "# roughgas Slurm array task, written by roughgasd --executor slurm. Arguments: the roughgas\n"
    "# binary, the spool directory, the submission number, the umask of the files it writes.\n"
    "# Runs each job listed for this task with `roughgas run --local -`; its result document (or\n"
    "# the job's own error) is renamed into out/ only when complete, so the daemon never reads\n"
    "# half a file. A run that crashes fails the task, and the daemon retries the jobs without a\n"
    "# result. Task 0 first reports the worker's version on its node (sub/N/version).\n"
    "set -u\n"
    "rg=$1 spool=$2 sub=$3\n"
    "umask \"${4:-077}\"\n"
    "list=\"$spool/sub/$sub/${SLURM_ARRAY_TASK_ID:?not a Slurm array task}\"\n"
    "if [ \"$SLURM_ARRAY_TASK_ID\" = 0 ]; then\n"
    "  { hostname; \"$rg\" version; } >\"$spool/sub/$sub/.version\" 2>&1\n"
    "  mv -f \"$spool/sub/$sub/.version\" \"$spool/sub/$sub/version\"\n"
    "fi\n"
    "while read -r name; do\n"
    "  out=\"$spool/out/$name.json\"\n"
    "  [ -e \"$out\" ] && continue\n"
    "  tmp=\"$spool/out/.$name.${SLURM_JOB_ID:-0}\"\n"
    "  echo \"roughgas-task: job $name on $(hostname) (Slurm job ${SLURM_JOB_ID:-?})\"\n"
    "  \"$rg\" run --local - <\"$spool/in/$name.json\" >\"$tmp.out\" 2>\"$tmp.err\"\n"
    "  rc=$?\n"
    "  # (the runner's own lines, its checkpoints', go to the task's log; its error is the last)\n"
    "  if [ $rc -eq 0 ]; then\n"
    "    cat \"$tmp.err\" >&2\n"
    "    mv -f \"$tmp.out\" \"$out\"\n"
    "  elif [ $rc -le 2 ] && [ \"$(tail -n 1 \"$tmp.err\" | head -c 9)\" = '{\"error\":' ]; then\n"
    "    sed '$d' \"$tmp.err\" >&2\n"
    "    tail -n 1 \"$tmp.err\" >\"$tmp.out\" && mv -f \"$tmp.out\" \"$out\"\n"
    "  else\n"
    "    cat \"$tmp.err\" >&2\n"
    "    echo \"roughgas-task: job $name: roughgas exited with status $rc\" >&2\n"
    "    rm -f \"$tmp.out\" \"$tmp.err\"\n"
    "    exit 1\n"
    "  fi\n"
    "  rm -f \"$tmp.out\" \"$tmp.err\"\n"
    "done <\"$list\"\n";

int rg_slurm_make_dir(const char *path, mode_t mode)
{
    if (mkdir(path, mode) != 0 && errno != EEXIST) {
        fprintf(stderr, "roughgasd: cannot create %s: %s\n", path, strerror(errno));
        return -1;
    }
    /* An existing directory (an older daemon made them 0755) gets the mode too. */
    if (chmod(path, mode) != 0) {
        fprintf(stderr, "roughgasd: cannot chmod %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

int rg_slurm_write_file(const char *path, const char *text, mode_t mode)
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

int rg_slurm_spool_init(struct rg_slurm *sl)
{
    static const char *const sub[] = {"in", "out", "progress", "rejected", "sub", "log", "ckpt"};
    for (size_t i = 0; i < sizeof sub / sizeof sub[0]; i++) {
        char d[PATH_MAX + 16];
        snprintf(d, sizeof d, "%s/%s", sl->spool, sub[i]);
        if (rg_slurm_make_dir(d, sl->cfg.spool_mode) != 0)
            return -1;
    }
    snprintf(sl->script, sizeof sl->script, "%s/rg-task.sh", sl->spool);
    return rg_slurm_write_file(sl->script, task_script, sl->cfg.spool_mode | 0700);
}

mode_t rg_slurm_file_mode(const struct rg_slurm *sl)
{
    return sl->cfg.spool_mode & 0666;
}

void rg_slurm_job_name(int64_t job, int attempt, char *buf, size_t size)
{
    snprintf(buf, size, "%lld.%d", (long long)job, attempt);
}

void rg_slurm_spool_path(const struct rg_slurm *sl, const char *dir, const char *name, char *buf,
                         size_t size)
{
    snprintf(buf, size, "%s/%s/%s.json", sl->spool, dir, name);
}

void rg_slurm_ckpt_dir(const struct rg_slurm *sl, char *buf, size_t size)
{
    snprintf(buf, size, "%s/ckpt", sl->spool);
}

void rg_slurm_ckpt_remove(const struct rg_slurm *sl, int64_t job)
{
    char dir[PATH_MAX + 8], path[PATH_MAX + 40];
    rg_slurm_ckpt_dir(sl, dir, sizeof dir);
    rg_checkpoint_path(dir, job, path, sizeof path);
    unlink(path);
}

void rg_slurm_nonce(int64_t job, int attempt, double started_at, char out[RG_SLURM_NONCE_LEN + 1])
{
    /* The claim's time is this database's and this attempt's alone: a file left by an earlier
     * attempt, another database or another daemon sharing the spool carries another one. */
    char text[96];
    int len = snprintf(text, sizeof text, "roughgas-run %lld.%d %a", (long long)job, attempt,
                       started_at);
    unsigned char d[32];
    memset(d, 0, sizeof d);
    gnutls_hash_fast(GNUTLS_DIG_SHA256, text, (size_t)len, d);
    for (int i = 0; i < RG_SLURM_NONCE_LEN / 2; i++)
        snprintf(out + 2 * i, 3, "%02x", d[i]);
}

int rg_slurm_write_input(struct rg_slurm *sl, rg_server *srv, const char *canon,
                         const rg_params *p, int threads, double budget, int64_t job,
                         const char *name, const char *nonce)
{
    json_t *j = json_loads(canon, 0, NULL);
    if (j == NULL)
        return -1;
    if (p->kind != RG_KIND_THEORY)
        json_object_set_new(j, "threads", json_integer(threads));
    json_object_set_new(j, "max_seconds", json_real(budget > 0.0 ? budget : srv->limits.max_seconds));
    /* Not parameters: the runner takes them out, echoes the nonce into what it writes and
     * writes its progress to the file named (client/local.c). */
    char path[PATH_MAX + 64];
    rg_slurm_spool_path(sl, "progress", name, path, sizeof path);
    json_object_set_new(j, "executor_nonce", json_string(nonce));
    json_object_set_new(j, "executor_progress", json_string(path));
    if (srv->checkpoint_seconds > 0.0 && p->kind != RG_KIND_THEORY) {
        char dir[PATH_MAX + 8];
        rg_slurm_ckpt_dir(sl, dir, sizeof dir);
        rg_checkpoint_path(dir, job, path, sizeof path);
        json_object_set_new(j, "executor_checkpoint", json_string(path));
        json_object_set_new(j, "executor_checkpoint_seconds", json_real(srv->checkpoint_seconds));
    }
    char *text = rg_json_dump(j);
    json_decref(j);
    /* A result of this name left by an earlier database in the same spool is not this job's. */
    rg_slurm_spool_path(sl, "out", name, path, sizeof path);
    unlink(path);
    rg_slurm_spool_path(sl, "in", name, path, sizeof path);
    int rc = text ? rg_slurm_write_file(path, text, rg_slurm_file_mode(sl)) : -1;
    free(text);
    return rc;
}

void rg_slurm_forget(const struct rg_slurm *sl, const char *name)
{
    char path[PATH_MAX + 64];
    rg_slurm_spool_path(sl, "in", name, path, sizeof path);
    unlink(path);
    rg_slurm_spool_path(sl, "progress", name, path, sizeof path);
    unlink(path);
}
