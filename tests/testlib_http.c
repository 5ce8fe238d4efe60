/* testlib_http.c — see testlib_http.h. */
#include "testlib_http.h"

#include <fcntl.h>
#include <math.h>
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "buf.h"
#include "testlib.h"

double rg_test_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void rg_test_nap(double s)
{
    struct timespec t = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    nanosleep(&t, NULL);
}

/* ---- HTTP ---- */

/* libcurl's write callback: appends to the buffer (the project's rg_buf, which grows by
 * doubling: a buffer grown by each 16 KiB chunk copied a 9 MB listing ~500 times over, and under
 * ASan on a loaded machine the client then read so slowly that the daemon's idle timeout ended
 * the response); returning short makes curl fail the request. */
static size_t keep(char *p, size_t size, size_t n, void *ud)
{
    return rg_buf_add(ud, p, size * n) == RG_OK ? size * n : 0;
}

/* What a buffer held, never NULL (a failed one: ""). */
static char *taken(rg_buf *b)
{
    char *s = rg_buf_take(b);
    if (s == NULL)
        s = calloc(1, 1);
    if (s == NULL) {
        perror("rg_test_http");
        exit(1);
    }
    return s;
}

long rg_test_http_ex(CURL *h, const char *base, const char *method, const char *path,
                     const char *body, const rg_test_req *opt, char **out)
{
    char url[512];
    snprintf(url, sizeof url, "%s%s", base, path);
    rg_buf b, hb;
    rg_buf_init(&b, (size_t)1 << 30);
    rg_buf_init(&hb, (size_t)1 << 20);
    curl_easy_reset(h);
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, 5000L);
    curl_easy_setopt(h, CURLOPT_TIMEOUT, opt && opt->timeout > 0 ? opt->timeout : 60L);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, keep);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &b);
    curl_easy_setopt(h, CURLOPT_HEADERFUNCTION, keep);
    curl_easy_setopt(h, CURLOPT_HEADERDATA, &hb);
    if (opt && opt->insecure_tls) {
        curl_easy_setopt(h, CURLOPT_SSL_VERIFYPEER, 0L);
        curl_easy_setopt(h, CURLOPT_SSL_VERIFYHOST, 0L);
    }
    if (strcmp(method, "GET") != 0)
        curl_easy_setopt(h, CURLOPT_CUSTOMREQUEST, method);
    struct curl_slist *hdr = NULL;
    char auth[200];
    if (opt && opt->token) {
        snprintf(auth, sizeof auth, "Authorization: Bearer %s", opt->token);
        hdr = curl_slist_append(hdr, auth);
    }
    for (int i = 0; opt && i < 4 && opt->headers[i]; i++)
        hdr = curl_slist_append(hdr, opt->headers[i]);
    if (body) {
        if (!(opt && opt->no_content_type))
            hdr = curl_slist_append(hdr, "Content-Type: application/json");
        hdr = curl_slist_append(hdr, "Expect:");
        curl_easy_setopt(h, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(h, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)strlen(body));
    }
    if (hdr)
        curl_easy_setopt(h, CURLOPT_HTTPHEADER, hdr);
    long status = 0;
    if (curl_easy_perform(h) == CURLE_OK)
        curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &status);
    curl_slist_free_all(hdr);
    if (opt && opt->headers_out)
        *opt->headers_out = taken(&hb);
    else
        rg_buf_free(&hb);
    *out = taken(&b);
    return status;
}

long rg_test_http(CURL *h, const char *base, const char *method, const char *path,
                  const char *body, char **out)
{
    return rg_test_http_ex(h, base, method, path, body, NULL, out);
}

json_t *rg_test_http_json(CURL *h, const char *base, const char *method, const char *path,
                          const char *body, long *status)
{
    char *text;
    *status = rg_test_http(h, base, method, path, body, &text);
    json_t *j = json_loads(text, 0, NULL);
    free(text);
    return j;
}

/* ---- the daemon ---- */

void rg_test_daemon_init(rg_test_daemon *d, const char *build_dir)
{
    memset(d, 0, sizeof *d);
    snprintf(d->bin, sizeof d->bin, "%s/roughgasd", build_dir);
    d->pid = -1;
}

int rg_test_daemon_mkdir(rg_test_daemon *d, const char *tmpl)
{
    snprintf(d->dir, sizeof d->dir, "%s", tmpl);
    if (mkdtemp(d->dir) == NULL)
        return 0;
    snprintf(d->db, sizeof d->db, "%s/roughgas.db", d->dir);
    return 1;
}

int rg_test_daemon_pick_port(rg_test_daemon *d)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    int port = -1;
    if (fd >= 0 && bind(fd, (struct sockaddr *)&a, sizeof a) == 0 &&
        getsockname(fd, (struct sockaddr *)&a, &len) == 0)
        port = ntohs(a.sin_port);
    if (fd >= 0)
        close(fd);
    if (port < 0)
        return 0;
    snprintf(d->listen, sizeof d->listen, "127.0.0.1:%d", port);
    snprintf(d->base, sizeof d->base, "http://127.0.0.1:%d", port);
    return 1;
}

pid_t rg_test_daemon_spawn(const rg_test_daemon *d, const char *db)
{
    char log[300];
    snprintf(log, sizeof log, "%s/daemon.log", d->dir);
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd >= 0) {
            dup2(fd, 1);
            dup2(fd, 2);
        }
        const char *argv[32] = {"roughgasd", "--db", db, "--listen", d->listen, "--workers", "2"};
        int n = 7;
        for (int i = 0; i < 20 && d->extra[i]; i++)
            argv[n++] = d->extra[i];
        argv[n] = NULL;
        execv(d->bin, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

int rg_test_daemon_start(rg_test_daemon *d, CURL *h, double timeout)
{
    d->pid = rg_test_daemon_spawn(d, d->db);
    if (d->pid < 0)
        return 0;
    for (double t0 = rg_test_now(); rg_test_now() - t0 < timeout;) {
        char *body;
        long st = rg_test_http(h, d->base, "GET", "/healthz", NULL, &body);
        free(body);
        if (st == 200)
            return 1;
        if (waitpid(d->pid, NULL, WNOHANG) == d->pid) {
            d->pid = -1; /* it died (port taken? database refused?) */
            return 0;
        }
        rg_test_nap(0.05);
    }
    rg_test_daemon_stop(d, SIGKILL, 60);
    return 0;
}

int rg_test_exit_status(pid_t pid, double timeout)
{
    double t0 = rg_test_now();
    int st;
    while (rg_test_now() - t0 < timeout) {
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid)
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        rg_test_nap(0.02);
    }
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    return -1;
}

int rg_test_daemon_stop(rg_test_daemon *d, int sig, double timeout)
{
    if (d->pid <= 0)
        return -1;
    kill(d->pid, sig);
    int rc = rg_test_exit_status(d->pid, timeout);
    d->pid = -1;
    return rc;
}

void rg_test_daemon_rmdir(const rg_test_daemon *d)
{
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", d->dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", d->dir);
}

/* ---- raw sockets ---- */

int rg_test_tcp(int port, const char *src, int rcvbuf, int nonblock)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | (nonblock ? SOCK_NONBLOCK : 0), 0);
    if (fd < 0)
        return -1;
    struct sockaddr_in a = {.sin_family = AF_INET};
    if (rcvbuf > 0)
        setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    if (src) {
        inet_pton(AF_INET, src, &a.sin_addr);
        if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
            int e = errno;
            close(fd);
            errno = e;
            return -1;
        }
    }
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    a.sin_port = htons((uint16_t)port);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0 && errno != EINPROGRESS) {
        int e = errno;
        close(fd);
        errno = e;
        return -1;
    }
    return fd;
}

int rg_test_raw_http(int port, const char *req, size_t len, double timeout, char **out)
{
    if (out)
        *out = NULL;
    int fd = rg_test_tcp(port, NULL, 0, 0);
    if (fd < 0)
        return 0;
    for (size_t off = 0; off < len;) {
        ssize_t n = send(fd, req + off, len - off, MSG_NOSIGNAL);
        if (n <= 0)
            break;
        off += (size_t)n;
    }
    rg_buf b;
    rg_buf_init(&b, (size_t)64 << 20);
    double until = rg_test_now() + timeout;
    char chunk[16384];
    for (;;) {
        double left = until - rg_test_now();
        struct pollfd p = {fd, POLLIN, 0};
        if (left <= 0 || poll(&p, 1, (int)(left * 1000) + 1) <= 0)
            break;
        ssize_t n = recv(fd, chunk, sizeof chunk, 0);
        if (n <= 0 || rg_buf_add(&b, chunk, (size_t)n) != RG_OK)
            break;
    }
    close(fd);
    char *text = rg_buf_take(&b);
    int status = 0;
    if (text && strncmp(text, "HTTP/1.", 7) == 0 && strlen(text) > 12)
        status = atoi(text + 9);
    if (out)
        *out = text;
    else
        free(text);
    return status;
}

long rg_test_rss_kib(pid_t pid)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return -1;
    long kib = -1;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0)
            kib = atol(line + 6);
    fclose(f);
    return kib;
}

rlim_t rg_test_raise_nofile(void)
{
    struct rlimit rl;
    getrlimit(RLIMIT_NOFILE, &rl);
    if (rl.rlim_cur < rl.rlim_max) {
        rl.rlim_cur = rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
    }
    return rl.rlim_cur;
}

int rg_test_daemon_finish(rg_test_daemon *d, CURL *h)
{
    CHECK(rg_test_daemon_stop(d, SIGTERM, 30) == 0, "the daemon stops with status 0");
    curl_easy_cleanup(h);
    curl_global_cleanup();
    if (rg_test_failed == 0)
        rg_test_daemon_rmdir(d);
    else
        fprintf(stderr, "daemon log kept in %s\n", d->dir);
    return rg_test_done();
}
