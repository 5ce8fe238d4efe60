/* server.h — the daemon's shared state: the store, the worker pool, the HTTP front, counters. */
#ifndef RG_SERVER_H
#define RG_SERVER_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>

#include "log.h"
#include "params.h"
#include "store.h"

#define RG_MAX_BODY (1024 * 1024) /* request bodies are capped at 1 MiB (413 past it) */
#define RG_MAX_ATTEMPTS 3         /* a job the daemon died running this often is failed */
#define RG_MAX_SWEEP_POINTS 10000
#define RG_MAX_SWEEP_ROWS 2000000    /* points x samples of one sweep: the curve rows it may store */
#define RG_MAX_REPLY_BYTES (8 << 20) /* a listing stops past this many bytes and gives "next" */

struct rg_server;
struct MHD_Connection;
#define RG_HEAVY_QUEUE 1024 /* heavy requests waiting for a place; 503 busy past it */

/* How the HTTP front is set up (main.c fills it from the command line). */
typedef struct {
    int fd;                  /* the bound, listening socket (rg_http_bind) */
    int ipv6, loopback;      /* the address family, and whether only this machine can connect */
    int port;                /* the port bound */
    char host[128];          /* as given, without brackets */
    int no_auth;             /* --no-auth: beyond loopback without accounts, on purpose */
    int require_auth;        /* every request but /healthz and the page's files needs a token */
    const char *allow_hosts; /* --allow-host: more Host names (comma-separated), or NULL */
    double user_quota;       /* --user-quota: core-seconds of queued work per member; 0 = none */
    double user_storage;     /* --user-storage: bytes of results per member; 0 = none */
    long long queue_cap;     /* --max-queued: queued jobs in all; 0 = none */
    double request_timeout;  /* --request-timeout: headers and body must arrive within it, s */
    double header_timeout;   /* --header-timeout: the head, from the connection or last reply, s */
    double body_timeout;     /* --body-timeout: the body after its head (plus its length at min_rate) */
    double send_timeout;     /* --send-timeout: an answer's whole sending, s */
    double min_rate;         /* --min-rate: bytes/s a body or an answer must average */
    int heavy_limit;         /* --heavy-requests: heavy routes answered at once (0: threads / 2) */
    double response_memory;  /* --max-response-memory: bytes of answers held at once */
    unsigned conn_limit, per_ip_limit;
    char *tls_cert, *tls_key; /* PEM text (--tls-cert, --tls-key), or NULL */
} rg_http_config;

/* An open connection, for the reaper that enforces the deadlines and rates of http.c and for
 * the choice of which connection to close when the daemon is at its connection limit. */
typedef enum {
    RG_CONN_HEAD,    /* waiting for a request's head (idle between requests included) */
    RG_CONN_BODY,    /* the head is in; reading the body */
    RG_CONN_HANDLING,/* the handler runs: no deadline (it is the daemon's own work) */
    RG_CONN_SENDING, /* an answer is being sent: the send deadline and the minimum rate */
} rg_conn_phase;
typedef struct rg_conn {
    struct rg_conn *prev, *next;
    int fd;
    rg_conn_phase phase;
    int reaped;
    double deadline;          /* Unix s by which the head or the body must be complete */
    double since;             /* when it connected or last finished an answer */
    double send_t0;           /* when its answer was queued */
    _Atomic long long sent;   /* bytes of that answer handed to the socket */
} rg_conn;

/* What one worker is running, so that DELETE can flag it without waiting for the worker's
 * next database round trip. */
typedef struct {
    struct rg_server *srv;
    _Atomic long long job; /* id of the running job, 0 when idle */
    _Atomic long long cancel_id; /* the job DELETE asked to stop: compared with the running
                                  * id, so a late flag cannot hit the next job on this slot */
} rg_slot;

/* Recently checked tokens (and the user count), so that a request does not cost a database
 * round trip to authenticate: an entry is trusted for RG_AUTH_TTL seconds, which is how long a
 * removed user or a replaced token may still be honoured. */
#define RG_AUTH_TTL 2.0
#define RG_AUTH_SLOTS 64
typedef struct {
    pthread_mutex_t mu;
    struct {
        char hash[65];
        rg_user user;
        double until;
    } slot[RG_AUTH_SLOTS];
    int64_t users;       /* the count at users_until */
    double users_until;
} rg_auth_cache;

typedef struct rg_server {
    rg_store store;
    rg_limits limits;
    int n_workers;
    int job_threads; /* engine threads per DSMC or MD job: cores / workers, at least 1 */
    pthread_t *workers;
    rg_slot *slots; /* one per worker */
    /* Workers sleep on cv until a submission (or a 1 s tick) and stop when stopping is set. */
    pthread_mutex_t mu;
    pthread_cond_t cv;
    atomic_int stopping;
    struct MHD_Daemon *mhd;
    rg_http_config http;
    rg_auth_cache auth;
    pthread_mutex_t conn_mu;
    rg_conn *conns;       /* open connections (conn_mu) */
    pthread_t reaper;
    int reaper_started;
    atomic_llong connections_reaped; /* closed at their deadline */
    atomic_llong connections_evicted; /* closed to admit a new one at the connection limit */
    int n_conns;                      /* open connections (conn_mu) */
    int soft_conns;                   /* past this many, a new one evicts the longest waiting */
    /* Heavy routes being answered (routes.c), and the requests waiting for one of the
     * --heavy-requests places, suspended (no thread held), oldest first (heavy_mu). */
    pthread_mutex_t heavy_mu;
    int heavy_running, heavy_nwait, heavy_first;
    struct rg_heavy_wait {
        struct MHD_Connection *c;
        int *granted; /* set to 1 when the place is handed over */
    } heavy_wait[RG_HEAVY_QUEUE];
    atomic_llong response_bytes;      /* answer bytes held by the senders (http.c) */
    const struct rg_executor *executor; /* how jobs run (executor.h); NULL: the local pool */
    struct rg_slurm *slurm; /* the Slurm executor's state (slurm.h) when it is the executor */
    double started_at;
    /* Checkpoints of running jobs (queue.c): DIR/JOB.ckpt; state_dir "" or seconds 0: none. */
    char state_dir[1024];
    double checkpoint_seconds, checkpoint_max_bytes;
    /* Counters since start, for /metrics. */
    atomic_llong requests_total;
    atomic_llong requests_4xx;
    atomic_llong requests_5xx;
    atomic_llong jobs_finished;  /* succeeded + failed + cancelled by this process */
    atomic_llong jobs_succeeded;
    atomic_llong jobs_claimed;
    atomic_llong jobs_requeued;
    atomic_int store_failing;      /* a worker cannot write its outcome (full disk, I/O) */
    atomic_llong store_failures;   /* failed outcome writes, retried */
    _Atomic double dsmc_collisions; /* binary collisions simulated by this process */
    _Atomic double dsmc_seconds;    /* wall seconds those took */
} rg_server;

/* Wakes the workers (or the Slurm dispatcher) after a submission. */
void rg_server_kick(rg_server *srv);

/* The workers: srv->executor's (executor.h), the local pool or the Slurm dispatcher. */
int rg_workers_start(rg_server *srv);
/* Stops job id now, wherever it runs (its cancel is recorded in the store already). */
void rg_workers_cancel(rg_server *srv, int64_t id);
/* Stops the workers and joins them: running jobs go back to the queue (local) or stay in Slurm. */
void rg_workers_stop(rg_server *srv);

/* HTTP front (http.c). Parses HOST:PORT ([v6]:PORT for IPv6) and binds and listens on it into
 * srv->http, before anything touches the database; on failure msg says why in a sentence. */
int rg_http_bind(rg_server *srv, const char *listen, char *msg, size_t msg_size);
/* Starts serving on the bound socket. */
int rg_http_start(rg_server *srv, int threads);
void rg_http_stop(rg_server *srv);
/* The port actually bound (for --listen HOST:0), or fallback when MHD cannot say. */
int rg_http_port(rg_server *srv, int fallback);

/* roughgasd user …, clean … and backup … (admin.c): argv[0] is "user", "clean" or "backup". */
int rg_admin_main(int argc, char **argv);

/* /metrics (metrics.c): the text, malloc'd into *out. */
rg_status rg_metrics_text(rg_server *srv, sqlite3 *db, char **out);

/* A sweep as CSV (sweep.c): one row per point, the state's quantities and, when any point has
 * them, their standard errors. malloc'd; NULL when out of memory. */
char *rg_sweep_csv(const json_t *sweep);

/* Sweeps (sweep.c): expands a sweep body into its points. pts is malloc'd (n points); on a bad
 * body returns an error naming the field and changes nothing. */
rg_status rg_sweep_expand(const json_t *body, const rg_limits *lim, rg_params **pts, int *n,
                          rg_error *err);

#endif
