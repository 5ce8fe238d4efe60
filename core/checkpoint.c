/* checkpoint.c — see checkpoint.h. */
#include "checkpoint.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <gnutls/crypto.h>

static const char MAGIC[8] = {'R', 'G', 'C', 'K', 'P', 'T', '\r', '\n'};
#define HASH_HEX 64 /* the hex digits of a SHA-256 */
/* magic, format, version length; then the version, the params hash and the payload length */
#define FIXED_HEAD (8 + 4 + 4)

const char *rg_ckpt_problem_name(rg_ckpt_problem p)
{
    static const char *const names[] = {"ok",     "absent",    "io",      "not_checkpoint",
                                        "format", "truncated", "corrupt", "version",
                                        "params"};
    return (unsigned)p < sizeof names / sizeof names[0] ? names[p] : "unknown";
}

static void put_le(unsigned char *p, uint64_t x, int bytes)
{
    for (int i = 0; i < bytes; i++)
        p[i] = (unsigned char)(x >> (8 * i));
}

static uint64_t get_le(const unsigned char *p, int bytes)
{
    uint64_t x = 0;
    for (int i = 0; i < bytes; i++)
        x |= (uint64_t)p[i] << (8 * i);
    return x;
}

/* SHA-256 (GnuTLS, as the daemon's token hashes) in hex: begin, add, end; the hex without NUL. */
static void to_hex(const unsigned char d[32], char out[HASH_HEX])
{
    static const char hex[] = "0123456789abcdef";
    for (int i = 0; i < 32; i++)
        out[2 * i] = hex[d[i] >> 4], out[2 * i + 1] = hex[d[i] & 15];
}

static int sha256_hex(const void *data, size_t len, char out[HASH_HEX])
{
    unsigned char d[32];
    if (gnutls_hash_fast(GNUTLS_DIG_SHA256, data, len, d) != 0)
        return -1;
    to_hex(d, out);
    return 0;
}

static rg_status io_fail(rg_error *err, const char *what, const char *path)
{
    return rg_fail(err, RG_EINTERNAL, "checkpoint", "checkpoint %s: %s: %s", path, what,
                   strerror(errno));
}

static int write_all(int fd, const void *data, size_t len)
{
    const char *p = data;
    while (len > 0) {
        ssize_t w = write(fd, p, len);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return -1;
        p += w, len -= (size_t)w;
    }
    return 0;
}

/* The header into head (at most FIXED_HEAD + RG_CHECKPOINT_VERSION_MAX + HASH_HEX + 8 bytes);
 * its length, or 0 when the version is too long or the hash fails. */
static size_t make_head(unsigned char *head, const char *version, const char *canonical,
                        uint64_t payload_len)
{
    size_t vl = strlen(version);
    char ph[HASH_HEX];
    if (vl > RG_CHECKPOINT_VERSION_MAX || sha256_hex(canonical, strlen(canonical), ph) != 0)
        return 0;
    memcpy(head, MAGIC, 8);
    put_le(head + 8, RG_CHECKPOINT_FORMAT, 4);
    put_le(head + 12, vl, 4);
    memcpy(head + FIXED_HEAD, version, vl);
    memcpy(head + FIXED_HEAD + vl, ph, HASH_HEX);
    put_le(head + FIXED_HEAD + vl + HASH_HEX, payload_len, 8);
    return FIXED_HEAD + vl + HASH_HEX + 8;
}

/* The directory of path, for its fsync after the rename. */
static int fsync_dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    char dir[4096];
    if (slash == NULL)
        snprintf(dir, sizeof dir, ".");
    else if ((size_t)(slash - path) + 1 > sizeof dir)
        return (errno = ENAMETOOLONG), -1;
    else
        snprintf(dir, sizeof dir, "%.*s", slash == path ? 1 : (int)(slash - path), path);
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return -1;
    int r = fsync(fd);
    close(fd);
    return r;
}

rg_status rg_checkpoint_write(const char *path, const char *engine_version,
                              const char *params_canonical, const rg_ckpt_piece *pieces,
                              int npieces, rg_error *err)
{
    uint64_t total = 0;
    for (int k = 0; k < npieces; k++)
        total += pieces[k].len;
    unsigned char head[FIXED_HEAD + RG_CHECKPOINT_VERSION_MAX + HASH_HEX + 8];
    size_t hl = make_head(head, engine_version, params_canonical, total);
    if (hl == 0)
        return rg_fail(err, RG_EINVAL, "checkpoint",
                       "checkpoint %s: the engine version is over %d bytes, or hashing failed",
                       path, RG_CHECKPOINT_VERSION_MAX);
    size_t pl = strlen(path);
    char *tmp = malloc(pl + 12);
    if (tmp == NULL)
        return rg_fail(err, RG_ENOMEM, "checkpoint", "checkpoint %s: out of memory", path);
    memcpy(tmp, path, pl);
    memcpy(tmp + pl, ".tmpXXXXXX", 11);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        rg_status s = io_fail(err, "cannot create the temporary file", path);
        free(tmp);
        return s;
    }
    gnutls_hash_hd_t h = NULL;
    char sum[HASH_HEX];
    const char *what = NULL;
    if (gnutls_hash_init(&h, GNUTLS_DIG_SHA256) != 0)
        h = NULL, what = "cannot hash";
    else if (gnutls_hash(h, head, hl) != 0)
        what = "cannot hash";
    else if (write_all(fd, head, hl) != 0)
        what = "cannot write";
    for (int k = 0; what == NULL && k < npieces; k++) {
        if (pieces[k].len == 0)
            continue;
        if (gnutls_hash(h, pieces[k].data, pieces[k].len) != 0)
            what = "cannot hash";
        else if (write_all(fd, pieces[k].data, pieces[k].len) != 0)
            what = "cannot write";
    }
    if (h != NULL) { /* (also frees the hash) */
        unsigned char d[32];
        gnutls_hash_deinit(h, d);
        to_hex(d, sum);
    }
    if (what == NULL && write_all(fd, sum, HASH_HEX) != 0)
        what = "cannot write";
    if (what == NULL && fsync(fd) != 0)
        what = "cannot fsync";
    if (close(fd) != 0 && what == NULL)
        what = "cannot close";
    if (what == NULL && rename(tmp, path) != 0)
        what = "cannot rename the temporary file";
    if (what == NULL && fsync_dir_of(path) != 0)
        what = "cannot fsync the directory";
    rg_status s = RG_OK;
    if (what != NULL) {
        s = io_fail(err, what, path);
        unlink(tmp); /* (fails harmlessly after the rename) */
    }
    free(tmp);
    return s;
}

static rg_status refuse(rg_ckpt_problem p, rg_ckpt_problem *why, rg_error *err,
                        const char *path, const char *what)
{
    if (why)
        *why = p;
    return rg_fail(err, RG_EINVAL, "checkpoint", "checkpoint %s refused (%s): %s", path,
                   rg_ckpt_problem_name(p), what);
}

/* The whole file into *buf (*size bytes). */
static rg_status slurp(const char *path, unsigned char **buf, size_t *size, rg_ckpt_problem *why,
                       rg_error *err)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        if (errno == ENOENT) {
            if (why)
                *why = RG_CKPT_ABSENT;
            *buf = NULL, *size = 0;
            return RG_OK;
        }
        if (why)
            *why = RG_CKPT_IO;
        return io_fail(err, "cannot open", path);
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || st.st_size < 0) {
        if (why)
            *why = RG_CKPT_IO;
        rg_status s = io_fail(err, "cannot stat", path);
        close(fd);
        return s;
    }
    size_t n = (size_t)st.st_size, got = 0;
    unsigned char *b = malloc(n ? n : 1);
    if (b == NULL) {
        close(fd);
        if (why)
            *why = RG_CKPT_IO;
        return rg_fail(err, RG_ENOMEM, "checkpoint", "checkpoint %s: out of memory for %zu bytes",
                       path, n);
    }
    while (got < n) {
        ssize_t r = read(fd, b + got, n - got);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    int e = errno;
    close(fd);
    if (got < n && e != 0) {
        free(b);
        if (why)
            *why = RG_CKPT_IO;
        errno = e;
        return io_fail(err, "cannot read", path);
    }
    *buf = b, *size = got; /* (a file that shrank meanwhile is seen as truncated) */
    return RG_OK;
}

rg_status rg_checkpoint_read(const char *path, const char *engine_version,
                             const char *params_canonical, void **payload, size_t *len,
                             rg_ckpt_problem *why, rg_error *err)
{
    *payload = NULL, *len = 0;
    unsigned char *b = NULL;
    size_t n = 0;
    rg_status s = slurp(path, &b, &n, why, err);
    if (s != RG_OK || b == NULL) /* (no file: RG_OK, nothing to resume) */
        return s;
    /* In the order that gives each file its true reason: the lengths first (a truncated file
     * also fails its checksum), then the checksum (which covers the version and the parameters'
     * hash, so that those are compared only once they are known to be what was written). */
    const char *what = NULL;
    rg_ckpt_problem p = RG_CKPT_OK;
    size_t vl = 0, hl = 0;
    uint64_t pl = 0;
    if (n < 8 || memcmp(b, MAGIC, 8) != 0)
        p = n < 8 && memcmp(b, MAGIC, n) == 0 ? RG_CKPT_TRUNCATED : RG_CKPT_NOT_CHECKPOINT,
        what = p == RG_CKPT_TRUNCATED ? "shorter than its magic" : "not a roughgas checkpoint";
    else if (n < FIXED_HEAD)
        p = RG_CKPT_TRUNCATED, what = "shorter than its header";
    else if (get_le(b + 8, 4) != RG_CHECKPOINT_FORMAT)
        p = RG_CKPT_FORMAT, what = "a file format this build does not read";
    else if ((vl = (size_t)get_le(b + 12, 4)) > RG_CHECKPOINT_VERSION_MAX)
        p = RG_CKPT_CORRUPT, what = "its engine version's length is impossible";
    else if (n < (hl = FIXED_HEAD + vl + HASH_HEX + 8) + HASH_HEX)
        p = RG_CKPT_TRUNCATED, what = "shorter than its header and checksum";
    else if ((pl = get_le(b + hl - 8, 8)) > n - hl - HASH_HEX)
        p = RG_CKPT_TRUNCATED, what = "shorter than its header says";
    else if (n - hl - HASH_HEX > pl)
        p = RG_CKPT_CORRUPT, what = "longer than its header says";
    if (p == RG_CKPT_OK) {
        char sum[HASH_HEX], ph[HASH_HEX];
        if (sha256_hex(b, n - HASH_HEX, sum) != 0 ||
            sha256_hex(params_canonical, strlen(params_canonical), ph) != 0) {
            free(b);
            if (why)
                *why = RG_CKPT_IO;
            return rg_fail(err, RG_EINTERNAL, "checkpoint", "checkpoint %s: hashing failed",
                           path);
        }
        if (memcmp(sum, b + n - HASH_HEX, HASH_HEX) != 0)
            p = RG_CKPT_CORRUPT, what = "its checksum differs";
        else if (vl != strlen(engine_version) || memcmp(b + FIXED_HEAD, engine_version, vl) != 0)
            p = RG_CKPT_VERSION, what = "written by another engine version";
        else if (memcmp(b + FIXED_HEAD + vl, ph, HASH_HEX) != 0)
            p = RG_CKPT_PARAMS, what = "written for other parameters";
    }
    if (p != RG_CKPT_OK) {
        if (p == RG_CKPT_VERSION) { /* (the other version, for the log line: checked text) */
            char msg[64 + RG_CHECKPOINT_VERSION_MAX];
            snprintf(msg, sizeof msg, "written by engine version \"%.*s\", this is \"%s\"",
                     (int)vl, (const char *)b + FIXED_HEAD, engine_version);
            s = refuse(p, why, err, path, msg);
        } else {
            s = refuse(p, why, err, path, what);
        }
        free(b);
        return s;
    }
    memmove(b, b + hl, (size_t)pl);
    *payload = b, *len = (size_t)pl;
    if (why)
        *why = RG_CKPT_OK;
    return RG_OK;
}

rg_status rg_checkpoint_remove(const char *path, rg_error *err)
{
    if (unlink(path) != 0 && errno != ENOENT)
        return io_fail(err, "cannot remove", path);
    return RG_OK;
}

static double monotonic_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

rg_status rg_ckpt_begin(rg_ckpt_session *c, const char *path, const rg_params *p, double every,
                        rg_error *err)
{
    memset(c, 0, sizeof *c);
    snprintf(c->path, sizeof c->path, "%s", path);
    c->version = rg_engine_version(p->kind);
    c->every = every > 0.0 ? every : 0.0;
    c->last = monotonic_now();
    if ((c->canon = rg_params_canonical(p)) == NULL)
        return rg_fail(err, RG_ENOMEM, "checkpoint", "checkpoint %s: out of memory", path);
    rg_ckpt_problem why = RG_CKPT_OK;
    rg_status s = rg_checkpoint_read(c->path, c->version, c->canon, &c->resume, &c->resume_len,
                                     &why, err);
    if (s == RG_EINVAL) /* refused: never resumed, and not looked at again */
        rg_checkpoint_remove(c->path, NULL);
    return s;
}

int rg_ckpt_due(const rg_ckpt_session *c)
{
    return c->every > 0.0 && monotonic_now() - c->last >= c->every;
}

rg_status rg_ckpt_save(rg_ckpt_session *c, const void *state, size_t len, rg_error *err)
{
    c->last = monotonic_now();
    rg_ckpt_piece piece = {state, len};
    rg_status s = c->canon ? rg_checkpoint_write(c->path, c->version, c->canon, &piece, 1, err)
                           : rg_fail(err, RG_ENOMEM, "checkpoint", "checkpoint: no parameters");
    if (s == RG_OK)
        c->saved_len = len;
    return s;
}

void rg_ckpt_end(rg_ckpt_session *c, int remove)
{
    if (remove && c->path[0])
        rg_checkpoint_remove(c->path, NULL);
    free(c->canon);
    free(c->resume);
    c->canon = NULL, c->resume = NULL, c->resume_len = 0;
}
