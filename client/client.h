/* client.h — the roughgas command line: shared pieces of the local runner and the HTTP client. */
#ifndef RG_CLIENT_H
#define RG_CLIENT_H

#include <jansson.h>
#include <stdio.h>

#include "http.h"
#include "jobstate.h"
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
    const char *cacert; /* --cacert FILE, else $CURL_CA_BUNDLE, else $SSL_CERT_FILE: the CAs
                         * an https daemon's certificate is checked against (else the system's) */
    int insecure;       /* --insecure: an https daemon's certificate is not checked at all */
} rg_client_globals;

/* `roughgas run --local …` (argv: the arguments after `run`). */
int rg_client_run_local(int argc, char **argv);
/* `roughgas version`: {"roughgas":"0.5.0","engines":{"theory":…,…}} on stdout (local.c). */
int rg_client_version(void);

/* ---- over the API (api.c), for the commands (remote.c) and the figures (figure.c) */

/* Opens *c to server (NULL: $ROUGHGAS_SERVER, else the default) with g's token (NULL:
 * $ROUGHGAS_TOKEN, else none) and TLS settings, curl initialized; g->verbose traces the
 * exchanges on stderr. Returns an exit status (error printed). */
int rg_client_connect(rg_conn *c, const char *server, const rg_client_globals *g);
void rg_client_disconnect(rg_conn *c);
/* method path with an optional JSON body (taken: freed here); *out is the answer's JSON.
 * Returns an exit status (the server's error printed on stderr). */
int rg_client_call(rg_conn *c, const char *method, const char *path, json_t *body,
                   json_t **out);
/* Polls the job or sweep at path ("/v1/jobs/7", "/v1/sweeps/3") until it ends, with a
 * progress bar on a terminal, at the default pace of `roughgas wait`; *out is its final state.
 * Returns an exit status. */
int rg_client_await(rg_conn *c, const char *path, json_t **out);

/* method path with an optional JSON body (taken: freed here). Returns the exit status (the
 * error printed); on RG_EXIT_OK *r holds the answer (rg_reply_free), else nothing is left to
 * free. */
int rg_client_send(rg_conn *c, const char *method, const char *path, json_t *body,
                   rg_reply *r);
/* One request whose answer is printed on stdout as it came (on success). */
int rg_client_request_print(rg_conn *c, const char *method, const char *path);
/* Writes text to f with exactly one trailing newline. */
void rg_client_print_text(FILE *f, const char *text, size_t len);
/* "prefix/<escaped id>suffix" into buf; -1 when it does not fit. */
int rg_client_id_path(char *buf, size_t size, const char *prefix, const char *id,
                      const char *suffix);
/* The text of an id the server gave as a JSON string or integer; -1 when it is neither. */
int rg_client_id_text(const json_t *id, char *buf, size_t size);

/* A job's or a sweep point's state ("state", else "status"), or NULL. */
const char *rg_client_state(const json_t *obj);
/* Whether obj's state is st. */
int rg_client_in_state(const json_t *obj, rg_job_state st);
/* "STATE" or "STATE: why" of a job that ended (its error's message) into buf, for messages;
 * *field is the error's field ("" when none). */
void rg_client_ending(const json_t *job, char *buf, size_t size, const char **field);
/* A JSON number's value, or NaN for anything else (null included). */
double rg_client_number(const json_t *v);

/* Polls path until done says the object has ended (with its progress in frac, eta, state),
 * drawing a progress bar labelled `what` when stderr is a terminal. On success *final is the
 * last answer (parsed) and *text its body (rg_reply_free). Returns an exit status (RG_EXIT_OK
 * when the object ended, whatever its state). */
typedef int (*rg_done_fn)(const json_t *obj, double *frac, double *eta, const char **state);
typedef struct {
    double interval; /* the longest pause between polls, s (0: half a second) */
    double timeout;  /* give up after this many seconds; 0 = never */
    double retry;    /* how long an unanswering daemon is retried, s */
} rg_poll;
int rg_client_poll(rg_conn *c, const char *path, const char *what, const rg_poll *pace,
                   rg_done_fn done, json_t **final, rg_reply *text);
int rg_client_job_done(const json_t *job, double *frac, double *eta, const char **state);
int rg_client_sweep_done(const json_t *sw, double *frac, double *eta, const char **state);

/* Monotonic seconds, for progress and timeouts. */
double rg_client_now(void);

#endif
