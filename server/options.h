/* options.h — roughgasd's command-line options, one table: each row's name, argument, default
 * and help give the usage text, the parser and the defaults; docs/API.md lists the same options
 * (a test holds the two together). The Slurm executor's rows are parsed by rg_slurm_option
 * (slurm.c), whose own defaults they show. */
#ifndef RG_OPTIONS_H
#define RG_OPTIONS_H

#include <stddef.h>
#include <stdio.h>

#include "slurm.h"

/* What the daemon's own options set. */
typedef struct {
    const char *db, *listen, *tls_cert, *tls_key, *allow_hosts, *state_dir;
    int no_auth;
    double workers; /* 0: one per core */
    double http_threads, max_job_seconds, user_quota, user_storage, max_queued, request_timeout;
    double max_connections, max_connections_per_ip;
    double checkpoint_seconds, checkpoint_max_bytes; /* a running job's saves (queue.c) */
    double header_timeout, body_timeout, send_timeout, min_rate, heavy_requests;
    double max_response_memory;
} rg_daemon_opts;

typedef enum {
    RG_OPT_FLAG,    /* no argument: sets an int to 1 */
    RG_OPT_TEXT,    /* a string */
    RG_OPT_NUMBER,  /* a real in [lo, hi] */
    RG_OPT_INTEGER, /* an integer in [lo, hi] */
    RG_OPT_SLURM,   /* the Slurm executor's: rg_slurm_option parses it */
} rg_option_kind;

typedef struct {
    const char *name; /* "--workers" */
    const char *arg;  /* "N"; NULL for a flag */
    const char *dflt; /* the default as written (a number, a path), "" for none */
    const char *help; /* one line */
    rg_option_kind kind;
    size_t offset; /* into rg_daemon_opts (not for RG_OPT_SLURM) */
    double lo, hi;
} rg_option;

/* The table, n rows. */
const rg_option *rg_options(int *n);
/* The default of the option name as the table writes it, "" for none or no such option. */
const char *rg_option_default(const char *name);
/* The usage text into f. */
void rg_options_usage(FILE *f);
/* The defaults of the table into o (a default that is no number,
 * "one per core", leaves 0). */
void rg_options_default(rg_daemon_opts *o);
/* Parses argv[1..] into o and s: 0 to run, 1 when the usage was asked for (printed on stdout:
 * exit 0), 2 for a bad command line (said on stderr: exit 2). */
int rg_options_parse(int argc, char **argv, rg_daemon_opts *o, rg_slurm_config *s);

#endif
