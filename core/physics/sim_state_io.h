/* sim_state_io.h — the little-endian field writer and checked reader that dsmc_state.c and
 * md_state.c share (sim_state.h describes the format). One encoder per engine both counts (a
 * writer without a buffer: the state's size) and writes, so the order is written down once; the
 * reader never reads past its end: a short buffer sets `bad` and yields zeros, so a decoder
 * reads on and checks where it matters. */
#ifndef RG_SIM_STATE_IO_H
#define RG_SIM_STATE_IO_H

#include <stdint.h>
#include <string.h>

#include "collision.h"
#include "rg_error.h"
#include "sim_state.h"

typedef struct {
    unsigned char *p; /* NULL: only count the bytes (the state's size) */
    size_t n;         /* bytes written (or counted) so far */
} st_writer;

typedef struct {
    const unsigned char *p;
    size_t left;
    int bad; /* 1 once a read went past the end */
} st_reader;

static inline void st_put_u32(st_writer *w, uint32_t x)
{
    if (w->p) {
        for (int i = 0; i < 4; i++)
            w->p[i] = (unsigned char)(x >> (8 * i));
        w->p += 4;
    }
    w->n += 4;
}

static inline void st_put_u64(st_writer *w, uint64_t x)
{
    if (w->p) {
        for (int i = 0; i < 8; i++)
            w->p[i] = (unsigned char)(x >> (8 * i));
        w->p += 8;
    }
    w->n += 8;
}

static inline void st_put_f64(st_writer *w, double x)
{
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    st_put_u64(w, b);
}

static inline void st_put_f32(st_writer *w, float x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    st_put_u32(w, b);
}

static inline void st_put_bytes(st_writer *w, const void *x, size_t n)
{
    if (w->p) {
        memcpy(w->p, x, n);
        w->p += n;
    }
    w->n += n;
}

/* 1 when n more bytes are there (else marks the reader bad). */
static inline int st_have(st_reader *r, size_t n)
{
    if (r->bad || r->left < n) {
        r->bad = 1;
        return 0;
    }
    return 1;
}

static inline uint32_t st_get_u32(st_reader *r)
{
    if (!st_have(r, 4))
        return 0;
    uint32_t x = 0;
    for (int i = 0; i < 4; i++)
        x |= (uint32_t)r->p[i] << (8 * i);
    r->p += 4, r->left -= 4;
    return x;
}

static inline uint64_t st_get_u64(st_reader *r)
{
    if (!st_have(r, 8))
        return 0;
    uint64_t x = 0;
    for (int i = 0; i < 8; i++)
        x |= (uint64_t)r->p[i] << (8 * i);
    r->p += 8, r->left -= 8;
    return x;
}

static inline int32_t st_get_i32(st_reader *r)
{
    uint32_t u = st_get_u32(r);
    int32_t x;
    memcpy(&x, &u, sizeof x);
    return x;
}

static inline int64_t st_get_i64(st_reader *r)
{
    uint64_t u = st_get_u64(r);
    int64_t x;
    memcpy(&x, &u, sizeof x);
    return x;
}

static inline double st_get_f64(st_reader *r)
{
    uint64_t b = st_get_u64(r);
    double x;
    memcpy(&x, &b, sizeof x);
    return x;
}

static inline float st_get_f32(st_reader *r)
{
    uint32_t b = st_get_u32(r);
    float x;
    memcpy(&x, &b, sizeof x);
    return x;
}

static inline void st_get_bytes(st_reader *r, void *x, size_t n)
{
    if (!st_have(r, n)) {
        memset(x, 0, n);
        return;
    }
    memcpy(x, r->p, n);
    r->p += n, r->left -= n;
}

/* A save: the size counted by `encode`, then the bytes written by it into buf. */
static inline rg_status st_save(void (*encode)(const void *, st_writer *), const void *sys,
                                const char *engine, void *buf, size_t size, rg_error *err)
{
    st_writer count = {NULL, 0};
    encode(sys, &count);
    if (buf == NULL || size < count.n)
        return rg_fail(err, RG_EINVAL, "state", "the %s state needs %zu bytes, the buffer has %zu",
                       engine, count.n, buf ? size : 0);
    st_writer w = {buf, 0};
    encode(sys, &w);
    return w.n == count.n ? RG_OK
                          : rg_fail(err, RG_EINTERNAL, "state",
                                    "the %s state wrote %zu bytes, not %zu", engine, w.n, count.n);
}

/* The tag, the format and n: what every state starts with. */

static inline void st_put_head(st_writer *w, const char tag[4], int64_t n)
{
    st_put_bytes(w, tag, 4);
    st_put_u32(w, RG_SIM_STATE_FORMAT);
    st_put_u64(w, (uint64_t)n);
}

/* Checks the head against the tag and the system's n. */
static inline rg_status st_get_head(st_reader *r, const char tag[4], const char *engine, int64_t n,
                                    rg_error *err)
{
    char t[4];
    st_get_bytes(r, t, 4);
    uint32_t format = st_get_u32(r);
    uint64_t sn = st_get_u64(r);
    if (r->bad)
        return rg_fail(err, RG_EINVAL, "state", "the %s state is truncated (%s)", engine,
                       "shorter than its head");
    if (memcmp(t, tag, 4) != 0)
        return rg_fail(err, RG_EINVAL, "state", "not a %s state (its tag is wrong)", engine);
    if (format != RG_SIM_STATE_FORMAT)
        return rg_fail(err, RG_EINVAL, "state", "the %s state has format %u, this build reads %u",
                       engine, (unsigned)format, (unsigned)RG_SIM_STATE_FORMAT);
    if (sn != (uint64_t)n)
        return rg_fail(err, RG_EINVAL, "state",
                       "the %s state has %llu particles, the system %lld", engine,
                       (unsigned long long)sn, (long long)n);
    return RG_OK;
}

/* The collision rule's coefficients: α, β, κ and the three derived from them. */

static inline void st_put_coeffs(st_writer *w, const rg_collision_coeffs *c)
{
    st_put_f64(w, c->alpha), st_put_f64(w, c->beta), st_put_f64(w, c->kappa);
    st_put_f64(w, c->alpha_t), st_put_f64(w, c->beta_t), st_put_f64(w, c->spin_factor);
}

/* Reads coefficients and checks that the derived ones are what this build derives from α, β,
 * κ (bit for bit: another formula would give another trajectory). */
static inline rg_status st_get_coeffs(st_reader *r, rg_collision_coeffs *c, rg_error *err)
{
    double a = st_get_f64(r), b = st_get_f64(r), k = st_get_f64(r);
    double at = st_get_f64(r), bt = st_get_f64(r), sf = st_get_f64(r);
    if (r->bad)
        return rg_fail(err, RG_EINVAL, "state", "the state is truncated in its coefficients");
    rg_error e;
    if (rg_collision_init(c, a, b, k, &e) != RG_OK)
        return rg_fail(err, RG_EINVAL, "state", "the state's coefficients: %s", e.message);
    if (memcmp(&at, &c->alpha_t, 8) || memcmp(&bt, &c->beta_t, 8) ||
        memcmp(&sf, &c->spin_factor, 8))
        return rg_fail(err, RG_EINVAL, "state",
                       "the state's derived coefficients differ from this build's");
    return RG_OK;
}

#endif
