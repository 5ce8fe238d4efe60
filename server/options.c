/* options.c — the table of roughgasd's options and what reads it. See options.h. */
#include "options.h"

#include <stdlib.h>
#include <string.h>

#define O(field) offsetof(rg_daemon_opts, field)

static const rg_option options[] = {
    {"--db", "PATH", "var/roughgas.db", "the database; the default creates ./var", RG_OPT_TEXT,
     O(db), 0, 0},
    {"--listen", "HOST:PORT", "127.0.0.1:8080", "the address; an IPv6 one in brackets, [::1]:8080",
     RG_OPT_TEXT, O(listen), 0, 0},
    {"--workers", "N", "one per core",
     "worker threads; each job gets cores / N engine threads",
     RG_OPT_INTEGER, O(workers), 1, 256},
    {"--http-threads", "N", "4", "threads answering HTTP", RG_OPT_INTEGER, O(http_threads), 1,
     256},
    {"--max-job-seconds", "S", "86400", "a job's wall-time budget when it gives none, and the most "
     "it may ask for", RG_OPT_NUMBER, O(max_job_seconds), 1e-3, 1e9},
    {"--user-quota", "S", "0", "core-seconds of queued and running work a member may have (0: "
     "none)", RG_OPT_NUMBER, O(user_quota), 0, 1e15},
    {"--user-storage", "BYTES", "0", "bytes of results a member may keep, their queued and running "
     "jobs' estimates included (0: none)", RG_OPT_NUMBER, O(user_storage), 0, 1e18},
    {"--max-queued", "N", "100000", "queued jobs in all", RG_OPT_NUMBER, O(max_queued), 0, 1e9},
    {"--request-timeout", "S", "30", "a request's head and body must arrive within S",
     RG_OPT_NUMBER, O(request_timeout), 1, 3600},
    {"--header-timeout", "S", "10", "a request's head must arrive within S of the connection's "
     "start or of the previous answer", RG_OPT_NUMBER, O(header_timeout), 0.5, 3600},
    {"--body-timeout", "S", "10", "a body must arrive within S of its head, plus its length at "
     "--min-rate", RG_OPT_NUMBER, O(body_timeout), 0.5, 3600},
    {"--send-timeout", "S", "120", "an answer must be sent within S", RG_OPT_NUMBER,
     O(send_timeout), 1, 86400},
    {"--min-rate", "B", "1024", "bytes/s a body or an answer must average past its first "
     "--header-timeout s", RG_OPT_NUMBER, O(min_rate), 0, 1e9},
    {"--heavy-requests", "N", "http-threads - 1", "listings, curves and results answered at once "
     "(the rest wait, without a thread)", RG_OPT_INTEGER, O(heavy_requests), 1, 256},
    {"--max-response-memory", "MB", "256", "answer bytes held at once (503 beyond)",
     RG_OPT_NUMBER, O(max_response_memory), 1, 1e6},
    {"--max-connections", "N", "1024", "open connections (lowered to the open-files limit)",
     RG_OPT_NUMBER, O(max_connections), 4, 1e6},
    {"--max-connections-per-ip", "N", "64", "open connections from one address", RG_OPT_NUMBER,
     O(max_connections_per_ip), 1, 1e6},
    {"--allow-host", "NAME[,NAME]", "", "Host names besides the loopback ones and the listen "
     "address (*: any)", RG_OPT_TEXT, O(allow_hosts), 0, 0},
    {"--tls-cert", "PEM", "", "HTTPS: the certificate (with --tls-key)", RG_OPT_TEXT, O(tls_cert),
     0, 0},
    {"--tls-key", "PEM", "", "HTTPS: the private key (with --tls-cert)", RG_OPT_TEXT, O(tls_key),
     0, 0},
    {"--no-auth", NULL, "", "a non-loopback --listen without accounts: anyone who can "
     "connect may do everything", RG_OPT_FLAG, O(no_auth), 0, 0},
    {"--state-dir", "DIR", "DB.state", "the running jobs' checkpoints (created private, 0700)",
     RG_OPT_TEXT, O(state_dir), 0, 0},
    {"--checkpoint-seconds", "S", "300", "a running DSMC or MD job saves its state every S "
     "(fractions allowed; 0: never)", RG_OPT_NUMBER, O(checkpoint_seconds), 0, 1e9},
    {"--checkpoint-max-bytes", "B", "4000000000", "the checkpoints' total size: a save past it is "
     "skipped", RG_OPT_NUMBER, O(checkpoint_max_bytes), 0, 1e18},
    {"--executor", "local|slurm", "local", "run jobs in worker threads or through Slurm",
     RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-partition", "P", "", "sbatch's --partition", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-account", "A", "", "sbatch's --account", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-qos", "Q", "", "sbatch's --qos", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-option", "ARG", "", "one more sbatch argument (repeatable), e.g. --constraint=x",
     RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-spool", "DIR", "DB.slurm", "shared with the compute nodes", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-worker", "PATH", "beside roughgasd", "roughgas on the compute nodes", RG_OPT_SLURM,
     0, 0, 0},
    {"--slurm-poll", "S", "10", "seconds between squeue polls, [1, 3600]", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-batch-seconds", "S", "60", "points estimated under S share an array task",
     RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-threads", "N", "1", "CPUs per job, at most one per replica", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-mem", "MB", "", "every task's --mem instead of the estimate", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-time", "MIN", "", "every task's --time instead of the estimate", RG_OPT_SLURM, 0, 0,
     0},
    {"--slurm-max-jobs", "N", "1000", "jobs in flight in Slurm at most", RG_OPT_SLURM, 0, 0, 0},
    {"--slurm-spool-mode", "M", "0700", "the spool's directory mode, octal (0700: private)",
     RG_OPT_SLURM, 0, 0, 0},
};
#define NOPTIONS ((int)(sizeof options / sizeof options[0]))

const rg_option *rg_options(int *n)
{
    *n = NOPTIONS;
    return options;
}

const char *rg_option_default(const char *name)
{
    for (int i = 0; i < NOPTIONS; i++)
        if (strcmp(options[i].name, name) == 0)
            return options[i].dflt;
    return "";
}

void rg_options_usage(FILE *f)
{
    fprintf(f, "usage: roughgasd [OPTION]...\n"
               "       roughgasd user add NAME --role reader|member|admin [--db PATH]\n"
               "       roughgasd user token NAME | user remove NAME | user list   [--db PATH]\n"
               "       roughgasd clean --older-than DAYS | --user NAME [--older-than DAYS]   [--db PATH]\n"
               "       roughgasd backup DEST [--db PATH]\n"
               "       roughgasd help | --help\n"
               "options:\n");
    for (int i = 0; i < NOPTIONS; i++) {
        const rg_option *o = &options[i];
        char head[64];
        snprintf(head, sizeof head, "%s%s%s", o->name, o->arg ? " " : "", o->arg ? o->arg : "");
        fprintf(f, "  %-30s %s%s%s%s\n", head, o->help, o->dflt[0] ? " (default " : "", o->dflt,
                o->dflt[0] ? ")" : "");
    }
    fprintf(f, "Without accounts (roughgasd user add) only a loopback --listen is allowed, unless\n"
               "--no-auth says that anyone who can connect may do everything.\n");
}

void rg_options_default(rg_daemon_opts *o)
{
    memset(o, 0, sizeof *o);
    for (int i = 0; i < NOPTIONS; i++) {
        const rg_option *op = &options[i];
        char *at = (char *)o + op->offset;
        if (op->kind == RG_OPT_TEXT && op->dflt[0])
            *(const char **)at = op->dflt;
        else if (op->kind == RG_OPT_NUMBER || op->kind == RG_OPT_INTEGER)
            *(double *)at = strtod(op->dflt, NULL); /* "one per core": 0 */
    }
}

/* One option's value into o: 0, or 2 with a message. */
static int take(const rg_option *op, const char *v, rg_daemon_opts *o, rg_slurm_config *s)
{
    char *at = (char *)o + op->offset;
    if (op->kind == RG_OPT_SLURM)
        return rg_slurm_option(s, op->name, v) < 0 ? 2 : 0;
    if (op->kind == RG_OPT_TEXT) {
        *(const char **)at = v;
        return 0;
    }
    char *end;
    double x = strtod(v, &end);
    if (*v == '\0' || *end || !(x >= op->lo && x <= op->hi)) {
        fprintf(stderr, "roughgasd: %s must be a number in [%g, %g], got \"%s\"\n", op->name,
                op->lo, op->hi, v);
        return 2;
    }
    if (op->kind == RG_OPT_INTEGER && x != (int)x) {
        fprintf(stderr, "roughgasd: %s must be an integer, got \"%s\"\n", op->name, v);
        return 2;
    }
    *(double *)at = x;
    return 0;
}

int rg_options_parse(int argc, char **argv, rg_daemon_opts *o, rg_slurm_config *s)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0 ||
            (i == 1 && strcmp(a, "help") == 0)) {
            rg_options_usage(stdout);
            return 1;
        }
        const rg_option *op = NULL;
        for (int k = 0; k < NOPTIONS && op == NULL; k++)
            if (strcmp(a, options[k].name) == 0)
                op = &options[k];
        if (op == NULL || (op->arg && i + 1 >= argc)) {
            fprintf(stderr, op ? "roughgasd: %s wants %s\n" : "roughgasd: unknown option %s\n", a,
                    op ? op->arg : "");
            rg_options_usage(stderr);
            return 2;
        }
        if (op->kind == RG_OPT_FLAG) {
            *(int *)((char *)o + op->offset) = 1;
            continue;
        }
        if (take(op, argv[++i], o, s))
            return 2;
    }
    return 0;
}
