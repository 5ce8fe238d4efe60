/* test_http_flood.c — a connection flood cannot lock a normal client out. 1,000 sockets
 * trickle a request head a byte a second and 600 sit idle, from 30 loopback addresses (each
 * under --max-connections-per-ip), and reconnect whenever the daemon closes them: together
 * they are past --max-connections. Meanwhile a normal client, on a new connection each time,
 * asks /healthz and a job's status every second: every probe must be answered, each within
 * PROBE_LIMIT. (The daemon closes a head that is not in within --header-timeout and, at its
 * connection limit, the connection that has waited longest for a head.) */
#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "testlib.h"
#include "testlib_http.h"

#define N_TRICKLE 1000
#define N_IDLE 600
#define N_SOCK (N_TRICKLE + N_IDLE)
#define N_ADDR 30
#define N_PROBES 24
/* The brief's bound for a probe's answer; on a loaded 2-core machine under ASan a probe's own
 * request takes some tens of ms, so this is a margin of more than ten. */
#define PROBE_LIMIT 1.0

static rg_test_daemon g_d;
static int g_port;
static atomic_int g_stop;

typedef struct {
    int fd, trickle, connecting;
    size_t sent;
    double next_send;
    char src[16];
} flood_sock;

static atomic_long g_reconnects, g_open;

static void flood_open(flood_sock *s)
{
    s->fd = rg_test_tcp(g_port, s->src, 0, 1);
    s->connecting = s->fd >= 0;
    s->sent = 0;
    s->next_send = rg_test_now();
}

static void flood_close(flood_sock *s)
{
    if (s->fd >= 0)
        close(s->fd);
    s->fd = -1;
    atomic_fetch_add(&g_reconnects, 1);
}

/* The flood: keeps every socket open (reconnecting at once when closed), the trickling ones
 * sending one byte of a head that never ends each second. */
static void *flood(void *arg)
{
    flood_sock *socks = arg;
    static const char head[] = "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ";
    struct pollfd *p = calloc(N_SOCK, sizeof *p);
    if (p == NULL)
        return NULL;
    while (!atomic_load(&g_stop)) {
        long open = 0;
        for (int i = 0; i < N_SOCK; i++) {
            if (socks[i].fd < 0)
                flood_open(&socks[i]);
            p[i].fd = socks[i].fd;
            p[i].events = socks[i].connecting ? POLLOUT : POLLIN;
            p[i].revents = 0;
            open += socks[i].fd >= 0 && !socks[i].connecting;
        }
        atomic_store(&g_open, open);
        poll(p, N_SOCK, 100);
        double now = rg_test_now();
        for (int i = 0; i < N_SOCK; i++) {
            flood_sock *s = &socks[i];
            if (s->fd < 0)
                continue;
            if (s->connecting && (p[i].revents & (POLLOUT | POLLERR | POLLHUP))) {
                int err = 0;
                socklen_t l = sizeof err;
                getsockopt(s->fd, SOL_SOCKET, SO_ERROR, &err, &l);
                if (err)
                    flood_close(s);
                else
                    s->connecting = 0;
                continue;
            }
            if (p[i].revents & (POLLIN | POLLERR | POLLHUP)) { /* closed, or answered: again */
                flood_close(s);
                continue;
            }
            if (s->trickle && !s->connecting && now >= s->next_send) {
                char c = s->sent < sizeof head - 1 ? head[s->sent] : 'a';
                if (send(s->fd, &c, 1, MSG_NOSIGNAL) != 1 && errno != EAGAIN)
                    flood_close(s);
                else
                    s->sent++;
                s->next_send = now + 1;
            }
        }
    }
    free(p);
    return NULL;
}

static size_t drop(char *p, size_t size, size_t n, void *ud)
{
    (void)p;
    (void)ud;
    return size * n;
}

/* One request on a new connection: its status (0 when none in PROBE_LIMIT) and time. */
static long probe(const char *path, double *took)
{
    CURL *h = curl_easy_init();
    char url[256];
    snprintf(url, sizeof url, "%s%s", g_d.base, path);
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, (long)(PROBE_LIMIT * 1000));
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, drop);
    double t0 = rg_test_now();
    long st = 0;
    if (curl_easy_perform(h) == CURLE_OK)
        curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &st);
    *took = rg_test_now() - t0;
    curl_easy_cleanup(h);
    return st;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_http_flood BUILD_DIR\n");
        return 2;
    }
    if (rg_test_raise_nofile() < N_SOCK + 2200) /* the flood here, and the daemon's 1024 + its own */
        return rg_test_skip("the open-files limit is under the flood's 3,800 sockets");
    if (rg_test_tcp(0, "127.0.0.31", 0, 1) < 0 && errno == EADDRNOTAVAIL)
        return rg_test_skip("no 127.0.0.x source addresses here");
    rg_test_daemon_init(&g_d, argv[1]);
    if (!rg_test_daemon_mkdir(&g_d, "/tmp/rg_test_flood.XXXXXX") || !rg_test_daemon_pick_port(&g_d))
        return rg_test_skip("no temporary directory or free port");
    g_port = atoi(strrchr(g_d.listen, ':') + 1);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    CURL *h = curl_easy_init();
    /* The defaults but a smaller connection limit, so that the flood is well past it. */
    g_d.extra[0] = "--max-connections";
    g_d.extra[1] = "1000";
    if (!CHECK(rg_test_daemon_start(&g_d, h, 60), "the daemon starts (log in %s)", g_d.dir))
        return rg_test_done();
    long st;
    json_t *j = rg_test_http_json(h, g_d.base, "POST", "/v1/jobs",
                                  "{\"kind\":\"theory\",\"alpha\":0.8,\"beta\":0,\"samples\":20}", &st);
    long long id = (long long)json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    CHECK(st == 201 && id > 0, "a job to ask the status of (%ld)", st);

    flood_sock *socks = calloc(N_SOCK, sizeof *socks);
    if (socks == NULL)
        return rg_test_skip("out of memory");
    for (int i = 0; i < N_SOCK; i++) {
        socks[i].fd = -1;
        socks[i].trickle = i < N_TRICKLE;
        snprintf(socks[i].src, sizeof socks[i].src, "127.0.0.%d", 2 + i % N_ADDR);
    }
    pthread_t th;
    pthread_create(&th, NULL, flood, socks);
    rg_test_nap(4); /* the flood opens */
    long open_at_start = atomic_load(&g_open);
    char status_path[64];
    snprintf(status_path, sizeof status_path, "/v1/jobs/%lld", id);
    int answered = 0;
    double worst = 0;
    for (int k = 0; k < N_PROBES; k++) {
        double t1, t2;
        long s1 = probe("/healthz", &t1);
        long s2 = probe(status_path, &t2);
        answered += (s1 == 200) + (s2 == 200);
        worst = t1 > worst ? t1 : worst;
        worst = t2 > worst ? t2 : worst;
        if (s1 != 200 || s2 != 200)
            fprintf(stderr, "probe %d: /healthz %ld in %.3f s, status %ld in %.3f s\n", k, s1, t1,
                    s2, t2);
        rg_test_nap(1.0 - (t1 + t2 < 1 ? t1 + t2 : 0.99));
    }
    long reconnects = atomic_load(&g_reconnects);
    atomic_store(&g_stop, 1);
    pthread_join(th, NULL);
    for (int i = 0; i < N_SOCK; i++)
        if (socks[i].fd >= 0)
            close(socks[i].fd);
    free(socks);
    printf("flood: %ld sockets open after 4 s, %ld closed by the daemon and reopened; probes "
           "answered %d of %d, the slowest in %.3f s\n", open_at_start, reconnects, answered,
           2 * N_PROBES, worst);
    CHECK(open_at_start >= 900, "the flood holds the daemon at its limit (%ld open)", open_at_start);
    CHECK(answered == 2 * N_PROBES, "every probe answered within %.1f s under the flood (%d of %d)",
          PROBE_LIMIT, answered, 2 * N_PROBES);
    char *m;
    st = rg_test_http(h, g_d.base, "GET", "/metrics", NULL, &m);
    const char *ev = m ? strstr(m, "\nroughgas_http_connections_evicted_total ") : NULL;
    CHECK(st == 200 && ev && atoll(ev + 41) > 0, "the daemon evicted connections at its limit "
          "(%s)", ev ? ev + 1 : "no counter");
    free(m);
    return rg_test_daemon_finish(&g_d, h);
}
