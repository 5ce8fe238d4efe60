/* testlib_http.h — what the API tests share: wall-clock timing, one HTTP request over libcurl
 * into a growable buffer, and a roughgasd of the build started on a free loopback port with a
 * fresh database in a temporary directory. (bench/ keeps its own copy: it must not depend on
 * tests/.) */
#ifndef RG_TESTLIB_HTTP_H
#define RG_TESTLIB_HTTP_H

#include <curl/curl.h>
#include <jansson.h>
#include <sys/resource.h>
#include <sys/types.h>

/* ---- time ---- */

/* Seconds on the wall clock (CLOCK_REALTIME, so that it compares with the daemon's
 * started_at/finished_at). */
double rg_test_now(void);

/* Sleeps s seconds. */
void rg_test_nap(double s);

/* ---- HTTP ---- */

/* One request on handle h to base (e.g. "http://127.0.0.1:8080") + path. body (NULL: none) is
 * sent as application/json, with no "Expect: 100-continue" for big bodies; method other than GET
 * is sent as given. Safe from threads (one handle per thread; no signals). Returns the HTTP status,
 * 0 when there was no answer; *out gets the body, malloc'd and NUL-terminated, "" when none. */
long rg_test_http(CURL *h, const char *base, const char *method, const char *path,
                  const char *body, char **out);

/* What a request may carry beyond rg_test_http's: a bearer token, up to 4 more header lines,
 * a body without the JSON Content-Type, TLS without certificate checks, a timeout (s), and the
 * response's header lines (malloc'd into *headers_out). Zero = as rg_test_http. */
typedef struct {
    const char *token;
    const char *headers[4];
    int no_content_type;
    int insecure_tls;
    long timeout;
    char **headers_out;
} rg_test_req;
long rg_test_http_ex(CURL *h, const char *base, const char *method, const char *path,
                     const char *body, const rg_test_req *opt, char **out);

/* rg_test_http with the answer parsed as JSON (NULL when it is not JSON); sets *status. */
json_t *rg_test_http_json(CURL *h, const char *base, const char *method, const char *path,
                          const char *body, long *status);

/* ---- raw sockets (the tests of framing, floods and slow readers) ---- */

/* A TCP socket to 127.0.0.1:port from the loopback address src ("127.0.0.7"; NULL: any), with
 * a receive buffer of rcvbuf bytes when > 0 (set before connect, so that a slow reader's kernel
 * does not take the answer for it), non-blocking when nonblock (the connect may be in
 * progress). -1 (errno set) when it cannot. */
int rg_test_tcp(int port, const char *src, int rcvbuf, int nonblock);

/* Sends req whole on a blocking socket to 127.0.0.1:port and reads the answer until the peer
 * closes or timeout s pass; returns the status of its first line (0 when none) and the whole
 * answer in *out (malloc'd, NUL-terminated; may be NULL). */
int rg_test_raw_http(int port, const char *req, size_t len, double timeout, char **out);

/* A process's resident memory (VmRSS), KiB; -1 when it cannot be read. */
long rg_test_rss_kib(pid_t pid);

/* Raises this process's open-files limit to its hard limit (the floods and slow readers open
 * hundreds of sockets); returns the soft limit after. */
rlim_t rg_test_raise_nofile(void);

/* ---- the daemon ---- */

typedef struct {
    char bin[1024];  /* BUILD_DIR/roughgasd */
    char dir[256];   /* the temporary directory: the database and daemon.log */
    char db[512];    /* dir/roughgas.db */
    char listen[64]; /* 127.0.0.1:PORT */
    char base[64];   /* http://127.0.0.1:PORT */
    pid_t pid;       /* the running daemon, -1 when none */
    const char *extra[21]; /* more roughgasd arguments, NULL-terminated (at most 20) */
} rg_test_daemon;

/* Names the daemon of build_dir; no directory, no port yet, not running. */
void rg_test_daemon_init(rg_test_daemon *d, const char *build_dir);

/* Makes the temporary directory from tmpl (mkdtemp, "…XXXXXX"). Returns 0 (errno set) when
 * it cannot. */
int rg_test_daemon_mkdir(rg_test_daemon *d, const char *tmpl);

/* Picks a loopback port that was free a moment ago for the next start. Returns 0 when none. */
int rg_test_daemon_pick_port(rg_test_daemon *d);

/* Forks `roughgasd --db db --listen d->listen --workers 2`, its output appended to
 * d->dir/daemon.log; returns the child's pid (d->pid is not touched: for daemons meant to be
 * refused). */
pid_t rg_test_daemon_spawn(const rg_test_daemon *d, const char *db);

/* Starts the daemon on d->db and polls /healthz on h every 50 ms for up to timeout seconds.
 * Returns 1 once it answers 200; 0 when it exits first or does not answer in time (then it is
 * killed), with d->pid = -1. */
int rg_test_daemon_start(rg_test_daemon *d, CURL *h, double timeout);

/* Waits up to timeout seconds for pid to exit, else kills it (SIGKILL). Returns its exit
 * status (128 + signal when a signal ended it), -1 when it had to be killed. */
int rg_test_exit_status(pid_t pid, double timeout);

/* Sends sig to the running daemon and waits as rg_test_exit_status; d->pid = -1 after.
 * Returns -1 when no daemon runs. */
int rg_test_daemon_stop(rg_test_daemon *d, int sig, double timeout);

/* Removes the temporary directory and everything in it (a line on stderr when it cannot). */
void rg_test_daemon_rmdir(const rg_test_daemon *d);

/* The end of a test's main: checks that the daemon stops on SIGTERM with status 0, cleans up h
 * and libcurl, removes the directory when every check passed (else says where the daemon log
 * is kept) and returns rg_test_done(). */
int rg_test_daemon_finish(rg_test_daemon *d, CURL *h);

#endif
