/* slurm_spool.c — the Slurm executor's spool directory, shared with the compute nodes: in/ (a
 * job's input), out/ (its result or error, renamed there when complete), sub/ (each array
 * task's list of jobs), log/ (Slurm's output of each task) and the task script rg-task.sh. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "job.h"
#include "slurm_internal.h"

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

int rg_slurm_make_dir(const char *path)
{
    if (mkdir(path, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, "roughgasd: cannot create %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* Writes text to path through a temporary name and a rename. 0 or -1 (logged). */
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
    static const char *const sub[] = {"in", "out", "sub", "log"};
    for (int i = 0; i < 4; i++) {
        char d[PATH_MAX + 8];
        snprintf(d, sizeof d, "%s/%s", sl->spool, sub[i]);
        if (rg_slurm_make_dir(d) != 0)
            return -1;
    }
    snprintf(sl->script, sizeof sl->script, "%s/rg-task.sh", sl->spool);
    return rg_slurm_write_file(sl->script, task_script, 0755);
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

/* The job's input file: its canonical parameters with the threads and the budget it runs with. */
int rg_slurm_write_input(struct rg_slurm *sl, rg_server *srv, const char *canon,
                         const rg_params *p, int threads, double budget, const char *name)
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
    rg_slurm_spool_path(sl, "out", name, path, sizeof path);
    unlink(path);
    rg_slurm_spool_path(sl, "in", name, path, sizeof path);
    int rc = text ? rg_slurm_write_file(path, text, 0644) : -1;
    free(text);
    return rc;
}

