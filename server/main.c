/* main.c — roughgasd: the daemon. Parses the command line, opens the store (schema applied,
 * jobs of a dead daemon requeued), starts the workers and the HTTP front, then waits for
 * SIGTERM/SIGINT: stop accepting, cancel running jobs back into the queue, exit 0. */
#include <gsl/gsl_errno.h>
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "executor.h"
#include "log.h"
#include "options.h"
#include "server.h"
#include "slurm.h"

/* A whole file into a malloc'd string (the PEM files), NULL with errno on failure. */
static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    char *text = NULL;
    size_t len = 0, cap = 0;
    for (;;) {
        if (len + 4096 + 1 > cap) {
            cap = cap ? 2 * cap : 8192;
            char *t = cap <= (1 << 20) ? realloc(text, cap) : NULL;
            if (t == NULL) {
                free(text);
                fclose(f);
                errno = ENOMEM;
                return NULL;
            }
            text = t;
        }
        size_t n = fread(text + len, 1, 4096, f);
        len += n;
        if (n < 4096)
            break;
    }
    fclose(f);
    text[len] = '\0';
    return text;
}

/* The file descriptors the connections may take: the soft limit raised to the hard one. */
static unsigned fd_budget(void)
{
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0)
        return 1024;
    if (rl.rlim_cur < rl.rlim_max) {
        rl.rlim_cur = rl.rlim_max > 65536 ? 65536 : rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
        getrlimit(RLIMIT_NOFILE, &rl);
    }
    return rl.rlim_cur > 128 ? (unsigned)(rl.rlim_cur - 128) : 16; /* the store, workers, logs */
}

/* The HTTP front's settings from the options: 0, or the exit status with a message. */
static int http_config(rg_http_config *h, const rg_daemon_opts *o)
{
    h->no_auth = o->no_auth;
    h->allow_hosts = o->allow_hosts;
    h->user_quota = o->user_quota;
    h->user_storage = o->user_storage;
    h->queue_cap = (long long)o->max_queued;
    h->request_timeout = o->request_timeout;
    h->header_timeout = o->header_timeout;
    h->body_timeout = o->body_timeout;
    h->send_timeout = o->send_timeout;
    h->min_rate = o->min_rate;
    h->heavy_limit = (int)o->heavy_requests;
    h->response_memory = o->max_response_memory * 1024 * 1024;
    h->conn_limit = (unsigned)o->max_connections;
    h->per_ip_limit = (unsigned)o->max_connections_per_ip;
    if ((o->tls_cert == NULL) != (o->tls_key == NULL)) {
        fprintf(stderr, "roughgasd: --tls-cert and --tls-key go together\n");
        return 2;
    }
    if (o->tls_cert && ((h->tls_cert = read_file(o->tls_cert)) == NULL ||
                        (h->tls_key = read_file(o->tls_key)) == NULL)) {
        fprintf(stderr, "roughgasd: cannot read %s: %s\n", h->tls_cert ? o->tls_key : o->tls_cert,
                strerror(errno));
        return 1;
    }
    unsigned fds = fd_budget();
    if (h->conn_limit > fds) {
        fprintf(stderr, "roughgasd: --max-connections %u lowered to %u (open files limit)\n",
                h->conn_limit, fds);
        h->conn_limit = fds;
    }
    return 0;
}

int main(int argc, char **argv)
{
    /* GSL's default handler aborts the process; the core checks every GSL status itself. */
    gsl_set_error_handler_off();
    if (argc > 1 && (strcmp(argv[1], "user") == 0 || strcmp(argv[1], "clean") == 0 ||
                      strcmp(argv[1], "backup") == 0))
        return rg_admin_main(argc - 1, argv + 1);
    static rg_server srv; /* the one daemon of this process */
    memset(&srv, 0, sizeof srv);
    rg_http_config *h = &srv.http;
    rg_daemon_opts o;
    rg_options_default(&o);
    rg_slurm_config slurm_cfg; /* --executor, --slurm-* (slurm.c parses them) */
    rg_slurm_config_default(&slurm_cfg);
    int r = rg_options_parse(argc, argv, &o, &slurm_cfg);
    if (r != 0)
        return r == 1 ? 0 : 2;
    const char *db = o.db, *listen = o.listen;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int workers = o.workers > 0 ? (int)o.workers : cores > 0 ? (int)cores : 1;
    int http_threads = (int)o.http_threads;
    if ((r = http_config(h, &o)) != 0)
        return r;
    if (strcmp(db, rg_option_default("--db")) == 0 && mkdir("var", 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, "roughgasd: cannot create ./var: %s\n", strerror(errno));
        return 1;
    }
    /* One daemon per database: start-up recovery requeues every `running` job, which would
     * steal the jobs of a live daemon. The lock dies with the process, kill -9 included. */
    char lockpath[1100];
    snprintf(lockpath, sizeof lockpath, "%s.lock", db);
    int lockfd = open(lockpath, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lockfd < 0 || flock(lockfd, LOCK_EX | LOCK_NB) != 0) {
        fprintf(stderr, "roughgasd: %s: %s\n", lockpath,
                lockfd < 0 ? strerror(errno) : "another roughgasd is using this database");
        return 1;
    }

    /* The address before the database: a port in use or a bad address is said before the
     * database is created or migrated (the lock above only creates DB.lock). */
    char msg[256];
    if (rg_http_bind(&srv, listen, msg, sizeof msg) != 0) {
        fprintf(stderr, "roughgasd: %s\n", msg);
        return 1;
    }
    if (!srv.http.loopback && !h->no_auth && access(db, F_OK) != 0) {
        fprintf(stderr, "roughgasd: %s is not a loopback address and the database %s does not "
                        "exist yet, so it has no accounts: create one first (roughgasd user add "
                        "NAME --role admin --db %s), or pass --no-auth\n",
                h->host, db, db);
        return 1;
    }
    /* Signals are taken by sigwait below, in this thread only: block them before any thread
     * exists so every thread inherits the mask. */
    sigset_t sigs;
    sigemptyset(&sigs);
    sigaddset(&sigs, SIGTERM);
    sigaddset(&sigs, SIGINT);
    pthread_sigmask(SIG_BLOCK, &sigs, NULL);
    signal(SIGPIPE, SIG_IGN);

    rg_limits_default(&srv.limits);
    srv.limits.max_seconds = o.max_job_seconds;
    srv.n_workers = workers;
    /* Workers share the cores: a job gets its share, so a full pool does not oversubscribe.
     * Results do not depend on it (threads is not part of the cache key). */
    srv.job_threads = cores > workers ? (int)(cores / workers) : 1;
    srv.started_at = rg_now();
    pthread_mutex_init(&srv.mu, NULL);
    pthread_cond_init(&srv.cv, NULL);
    if (rg_checkpoint_setup(&srv, &o, db) != 0)
        return 1;
    srv.executor = &rg_executor_local; /* rg_slurm_init sets the Slurm executor's row */
    if (slurm_cfg.enabled && rg_slurm_init(&srv, &slurm_cfg, db) != 0)
        return 1;

    rg_error err;
    if (rg_store_open(&srv.store, db, &err) != RG_OK) {
        fprintf(stderr, "roughgasd: %s\n", err.message);
        return 1;
    }
    sqlite3 *c = rg_store_get(&srv.store);
    int requeued = 0, abandoned = 0, attached = 0;
    /* Under Slurm, the jobs in flight there stay running: the executor re-attaches to them. */
    if (c == NULL ||
        srv.executor->recover(c, RG_MAX_ATTEMPTS, &requeued, &abandoned, &attached) != RG_OK) {
        fprintf(stderr, "roughgasd: cannot recover the queue of %s\n", db);
        rg_store_put(&srv.store, c);
        rg_store_close(&srv.store);
        return 1;
    }
    int64_t users = 0;
    rg_store_user_count(c, &users);
    rg_checkpoint_prune(&srv, c); /* the files of jobs that ended or were cleaned meanwhile */
    rg_store_put(&srv.store, c);
    /* Without accounts anyone who can connect may do everything: only this machine, unless
     * --no-auth says otherwise on purpose. With accounts every request needs a token. */
    if (users == 0 && !h->loopback && !h->no_auth) {
        fprintf(stderr, "roughgasd: %s is not a loopback address and %s has no accounts: add "
                        "one (roughgasd user add NAME --role admin --db %s), or pass --no-auth "
                        "to let anyone who can connect use the daemon\n", h->host, db, db);
        rg_store_close(&srv.store);
        return 1;
    }
    h->require_auth = users > 0;
    if (requeued || abandoned)
        rg_log("recovered: %d interrupted job(s) requeued, %d failed after %d attempts", requeued,
               abandoned, RG_MAX_ATTEMPTS);
    if (attached)
        rg_log("recovered: %d job(s) in flight in Slurm, re-attached", attached);
    if (rg_workers_start(&srv) != 0) {
        rg_workers_stop(&srv);
        rg_store_close(&srv.store);
        return 1;
    }
    if (rg_http_start(&srv, http_threads) != 0) {
        rg_workers_stop(&srv);
        rg_store_close(&srv.store);
        return 1;
    }
    rg_log("listening on %s://%s%s%s:%d (database %s, schema %d, %d workers, %d http threads, %s)",
           h->tls_cert ? "https" : "http", h->ipv6 ? "[" : "", h->host, h->ipv6 ? "]" : "",
           rg_http_port(&srv, 0), db, rg_store_schema_version(), srv.n_workers, http_threads,
           h->require_auth ? "tokens required" : users ? "accounts" : "no accounts: loopback only");

    int sig = 0;
    while (sigwait(&sigs, &sig) != 0)
        ;
    rg_log("%s: stopping (no new requests; running jobs go back to the queue)",
           sig == SIGTERM ? "SIGTERM" : "SIGINT");
    atomic_store(&srv.stopping, 1);
    rg_http_stop(&srv);
    rg_workers_stop(&srv);
    rg_store_close(&srv.store);
    pthread_mutex_destroy(&srv.mu);
    pthread_cond_destroy(&srv.cv);
    rg_log("stopped");
    close(lockfd);
    free(h->tls_cert);
    free(h->tls_key);
    return 0;
}
