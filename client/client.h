/* client.h — the roughgas command line: shared pieces of the local runner and the HTTP client. */
#ifndef RG_CLIENT_H
#define RG_CLIENT_H

#include <jansson.h>
#include <stdio.h>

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

/* `roughgas run --local …`. */
int rg_client_run_local(int argc, char **argv);

/* The commands over the HTTP API (submit, status, wait, cancel, result, curves, sweep):
 * argv[0] is the command. Returns an exit status. */
int rg_client_remote(int argc, char **argv);

/* `roughgas figure 1|2|3|4|all …` (figure.c): argv[0] is the figure. */
int rg_client_figure(int argc, char **argv);

/* The usage lines of the HTTP commands. */
void rg_client_remote_usage(FILE *f);

#endif
