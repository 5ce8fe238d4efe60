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
#include "slurm.h"

static void usage(void)
{
    fprintf(stderr,
            "usage: roughgasd [--db PATH] [--listen HOST:PORT | [IPv6]:PORT] [--workers N]\n"
            "                 [--http-threads N] [--max-job-seconds S] [--user-quota S]\n"
            "                 [--max-queued N] [--request-timeout S] [--max-connections N]\n"
            "                 [--max-connections-per-ip N] [--allow-host NAME[,NAME]]\n"
            "                 [--tls-cert PEM --tls-key PEM] [--no-auth]\n"
            "       roughgasd user add NAME --role reader|member|admin [--db PATH]\n"
            "       roughgasd user token NAME | user remove NAME | user list   [--db PATH]\n"
            "       roughgasd clean --older-than DAYS [--db PATH]\n"
            "  defaults: --db var/roughgas.db --listen 127.0.0.1:8080 --workers <cores>\n"
            "            --max-job-seconds 86400 --user-quota 0 (none) --max-queued 100000\n"
            "            --request-timeout 30 --max-connections 1024 --max-connections-per-ip 64\n"
            "  Without accounts (roughgasd user add) only a loopback --listen is allowed, unless\n"
            "  --no-auth says that anyone who can connect may do everything.\n"
            "%s", rg_slurm_usage());
}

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

/* A number option in [lo, hi]: 0, or -1 with a message. */
static int num_opt(const char *name, const char *v, double lo, double hi, double *x)
{
    char *end;
    *x = strtod(v, &end);
    if (*v == '\0' || *end || !(*x >= lo && *x <= hi)) {
        fprintf(stderr, "roughgasd: %s must be a number in [%g, %g], got \"%s\"\n", name, lo, hi,
                v);
        return -1;
    }
    return 0;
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

int main(int argc, char **argv)
{
    /* GSL's default handler aborts the process; the core checks every GSL status itself. */
    gsl_set_error_handler_off();
    if (argc > 1 && (strcmp(argv[1], "user") == 0 || strcmp(argv[1], "clean") == 0))
        return rg_admin_main(argc - 1, argv + 1);
    const char *db = NULL, *listen = "127.0.0.1:8080", *tls_cert = NULL, *tls_key = NULL;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int workers = cores > 0 ? (int)cores : 1, http_threads = 4;
    double max_job_seconds = 0.0;
    static rg_server srv; /* the one daemon of this process */
    memset(&srv, 0, sizeof srv);
    rg_http_config *h = &srv.http;
    h->queue_cap = 100000;
    h->request_timeout = 30;
    h->conn_limit = 1024;
    h->per_ip_limit = 64;
    rg_slurm_config slurm_cfg; /* --executor, --slurm-* (slurm.c parses them) */
    rg_slurm_config_default(&slurm_cfg);
    int r;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage();
            return 0;
        }
        if (strcmp(a, "--no-auth") == 0) {
            h->no_auth = 1;
            continue;
        }
        if (i + 1 >= argc) {
            usage();
            return 2;
        }
        const char *v = argv[++i];
        double x;
        int bad = 0;
        if (strcmp(a, "--db") == 0)
            db = v;
        else if (strcmp(a, "--listen") == 0)
            listen = v;
        else if (strcmp(a, "--tls-cert") == 0)
            tls_cert = v;
        else if (strcmp(a, "--tls-key") == 0)
            tls_key = v;
        else if (strcmp(a, "--allow-host") == 0)
            h->allow_hosts = v;
        else if (strcmp(a, "--workers") == 0 && !(bad = num_opt(a, v, 1, 256, &x)) && x == (int)x)
            workers = (int)x;
        else if (strcmp(a, "--http-threads") == 0 && !(bad = num_opt(a, v, 1, 256, &x)) &&
                 x == (int)x)
            http_threads = (int)x;
        else if (strcmp(a, "--max-job-seconds") == 0 && !(bad = num_opt(a, v, 1e-3, 1e9, &x)))
            max_job_seconds = x;
        else if (strcmp(a, "--user-quota") == 0 && !(bad = num_opt(a, v, 0, 1e15, &x)))
            h->user_quota = x;
        else if (strcmp(a, "--max-queued") == 0 && !(bad = num_opt(a, v, 0, 1e9, &x)))
            h->queue_cap = (long long)x;
        else if (strcmp(a, "--request-timeout") == 0 && !(bad = num_opt(a, v, 1, 3600, &x)))
            h->request_timeout = x;
        else if (strcmp(a, "--max-connections") == 0 && !(bad = num_opt(a, v, 4, 1e6, &x)))
            h->conn_limit = (unsigned)x;
        else if (strcmp(a, "--max-connections-per-ip") == 0 &&
                 !(bad = num_opt(a, v, 1, 1e6, &x)))
            h->per_ip_limit = (unsigned)x;
        else if ((r = rg_slurm_option(&slurm_cfg, a, v)) != 0) {
            if (r < 0)
                return 2;
        } else {
            if (!bad)
                usage();
            return 2;
        }
    }
    if ((tls_cert == NULL) != (tls_key == NULL)) {
        fprintf(stderr, "roughgasd: --tls-cert and --tls-key go together\n");
        return 2;
    }
    if (tls_cert && ((h->tls_cert = read_file(tls_cert)) == NULL ||
                     (h->tls_key = read_file(tls_key)) == NULL)) {
        fprintf(stderr, "roughgasd: cannot read %s: %s\n", h->tls_cert ? tls_key : tls_cert,
                strerror(errno));
        return 1;
    }
    unsigned fds = fd_budget();
    if (h->conn_limit > fds) {
        fprintf(stderr, "roughgasd: --max-connections %u lowered to %u (open files limit)\n",
                h->conn_limit, fds);
        h->conn_limit = fds;
    }
    if (db == NULL) {
        if (mkdir("var", 0755) != 0 && errno != EEXIST) {
            fprintf(stderr, "roughgasd: cannot create ./var: %s\n", strerror(errno));
            return 1;
        }
        db = "var/roughgas.db";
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
    if (max_job_seconds > 0.0)
        srv.limits.max_seconds = max_job_seconds;
    srv.n_workers = workers;
    /* Workers share the cores: a job gets its share, so a full pool does not oversubscribe.
     * Results do not depend on it (threads is not part of the cache key). */
    srv.job_threads = cores > workers ? (int)(cores / workers) : 1;
    srv.started_at = rg_now();
    pthread_mutex_init(&srv.mu, NULL);
    pthread_cond_init(&srv.cv, NULL);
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
