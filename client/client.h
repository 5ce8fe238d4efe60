/* client.h — the roughgas command line: shared pieces of the local runner and the HTTP client. */
#ifndef RG_CLIENT_H
#define RG_CLIENT_H

#include <jansson.h>
#include <stdio.h>

#include "http.h"
#include "rg_error.h"

/* Exit statuses: 0 ok, 1 the job or the server failed, 2 bad usage or a bad job. */
enum { RG_EXIT_OK = 0, RG_EXIT_FAIL = 1, RG_EXIT_USAGE = 2 };

/* Prints {"error":{"code","message","field"}} on stderr. */
void rg_client_print_error(const char *code, const char *message, const char *field);

/* Builds a job body from `--name value` flags (argv[i..]): a value that parses as a number is a
 * number, else a string. Unknown flags are passed through for the core to refuse by name.
 * "-" as the only argument means: read the body from stdin. Flags the caller handles itself
 * (e.g. --curves, --server) are skipped when listed in `skip` (NULL-terminated). On error
 * prints a JSON error and returns NULL. */
json_t *rg_client_job_body(int argc, char **argv, const char *const *skip);

/* The global options, given before the command (`roughgas --server URL status 1`); the same
 * options after the command win over them. NULL: not given. */
typedef struct {
    const char *server; /* --server URL, else $ROUGHGAS_SERVER, else RG_DEFAULT_SERVER */
    const char *token;  /* --token T, else $ROUGHGAS_TOKEN: sent as Authorization: Bearer T */
    int verbose;        /* --verbose: the HTTP exchanges (headers) on stderr */
} rg_client_globals;

/* `roughgas run --local …`. */
int rg_client_run_local(int argc, char **argv);
/* `roughgas version`: {"roughgas":"0.5.0","engines":{"theory":…,…}} on stdout (local.c). */
int rg_client_version(void);

/* The commands over the HTTP API (submit, status, wait, cancel, result, curves, sweep):
 * argv[0] is the command. Returns an exit status. */
int rg_client_remote(int argc, char **argv, const rg_client_globals *g);

/* `roughgas figure 1|2|3|4|all …` (figure.c): argv[0] is the figure. */
int rg_client_figure(int argc, char **argv, const rg_client_globals *g);

/* For commands built on the API (figure.c), from remote.c: */
/* Opens *c to server (NULL: $ROUGHGAS_SERVER, else the default) with token (NULL:
 * $ROUGHGAS_TOKEN, else none), curl initialized; verbose traces the exchanges on stderr.
 * Returns an exit status (error printed). */
int rg_client_connect(rg_conn *c, const char *server, const char *token, int verbose);
void rg_client_disconnect(rg_conn *c);
/* method path with an optional JSON body (taken: freed here); *out is the answer's JSON.
 * Returns an exit status (the server's error printed on stderr). */
int rg_client_call(rg_conn *c, const char *method, const char *path, json_t *body,
                   json_t **out);
/* Polls the job or sweep at path ("/v1/jobs/7", "/v1/sweeps/3") until it ends, with a
 * progress bar on a terminal; *out is its final state. Returns an exit status. */
int rg_client_await(rg_conn *c, const char *path, json_t **out);

/* The usage lines of the HTTP commands. */
void rg_client_remote_usage(FILE *f);

#endif
