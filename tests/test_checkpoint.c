/* test_checkpoint.c — a replica's exact state (core/physics/sim_state.h) and the checkpoint file
 * (core/checkpoint.h).
 *
 * A system run to k collisions, saved, restored into a fresh system and continued gives every
 * later measured quantity, and in the end the whole state, bit for bit as the uninterrupted
 * system: DSMC on the portable path and (where the CPU has it) the AVX-512 path and across the
 * two, MD; at several k, between maintenance passes and right after one, through rescalings.
 * A restore refuses states of another engine, size or format, truncated ones and inconsistent
 * ones (lists that loop, indices out of range) without a crash; a checkpoint file refuses
 * truncation at many lengths, every flipped byte, another engine version and other parameters,
 * each with its own reason. */
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "checkpoint.h"
#include "dsmc_internal.h"
#include "md.h"
#include "params.h"
#include "sim_state.h"
#include "testlib.h"

#define NREC 16 /* quantities recorded at a point */

/* ---- an engine behind one interface, as the runner drives it */

typedef struct {
    int md;
    union {
        rg_dsmc_system d;
        rg_md_system m;
    } u;
} sim;

/* An engine's system not allocated yet. */
static void sim_blank(sim *s, int md)
{
    memset(s, 0, sizeof *s);
    s->md = md;
}

static int sim_alloc(sim *s, int md, int64_t n, int simd)
{
    rg_error err;
    s->md = md;
    rg_status st = md ? rg_md_system_alloc(&s->u.m, n, 0.05, &err)
                      : rg_dsmc_system_alloc(&s->u.d, n, &err);
    if (!CHECK(st == RG_OK, "alloc %lld: %s", (long long)n, err.message))
        return 0;
    if (!md)
        s->u.d.simd = simd;
    return 1;
}

static int sim_init(sim *s, int64_t n, int simd, uint64_t seed)
{
    if (!sim_alloc(s, s->md, n, simd))
        return 0;
    rg_rng rng;
    rg_rng_seed(&rng, seed);
    rg_error err;
    rg_status st;
    if (s->md) {
        s->u.m.rescale_below = 0.25; /* rescale (and recompute every event) often */
        st = rg_md_system_init(&s->u.m, 0.8, 0.5, 0.4, 1.0, &rng, &err);
    } else {
        s->u.d.rescale_below = 0.25;
        st = rg_dsmc_system_init(&s->u.d, 0.5, 0.3, 0.4, 2.0, &rng, &err);
    }
    return CHECK(st == RG_OK, "init: %s", err.message);
}

static void sim_free(sim *s)
{
    if (s->md)
        rg_md_system_free(&s->u.m);
    else
        rg_dsmc_system_free(&s->u.d);
}

static int sim_allocated(const sim *s)
{
    return s->md ? s->u.m.mem != NULL : s->u.d.mem != NULL;
}

static int64_t sim_n(const sim *s)
{
    return s->md ? s->u.m.n : s->u.d.n;
}

static uint64_t sim_collisions(const sim *s)
{
    return s->md ? s->u.m.collisions : s->u.d.collisions;
}

/* To `upto` collisions with a maintenance pass every n/2, as rg_dsmc_run does. */
static void sim_advance(sim *s, uint64_t upto)
{
    uint64_t step = (uint64_t)sim_n(s) / 2;
    while (sim_collisions(s) < upto) {
        uint64_t c = sim_collisions(s), maint = (c / step + 1) * step;
        uint64_t next = maint < upto ? maint : upto;
        if (s->md)
            rg_md_collide(&s->u.m, next - c);
        else
            rg_dsmc_collide(&s->u.d, next - c);
        if (sim_collisions(s) != next)
            break; /* (broken) */
        if (next == maint) {
            if (s->md)
                rg_md_maintain(&s->u.m);
            else
                rg_dsmc_maintain(&s->u.d);
        }
    }
}

/* What the runner records at a grid point (τ brought up to date, as dsmc_run.c's record). */
static void sim_record(sim *s, double q[NREC])
{
    rg_moments m;
    memset(q, 0, NREC * sizeof(double));
    if (s->md) {
        rg_md_measure_scaled(&s->u.m, &m, NULL, NULL);
        q[10] = s->u.m.tau_b, q[11] = (double)s->u.m.events;
        q[12] = (double)s->u.m.tc_collisions;
        rg_md_homogeneity(&s->u.m, &q[13], &q[14]);
        q[15] = s->u.m.now;
    } else {
        dsmc_measure_scaled(&s->u.d, &m, NULL, NULL);
        dsmc_advance_tau(&s->u.d, m.T_t);
        q[10] = s->u.d.tau, q[11] = (double)s->u.d.candidates;
        q[12] = s->u.d.smax, q[13] = (double)s->u.d.scale_exp;
    }
    q[0] = m.theta, q[1] = m.a20, q[2] = m.a02, q[3] = m.a11, q[4] = m.a00_1;
    q[5] = m.T_t, q[6] = m.T_r, q[7] = m.c6, q[8] = m.w6, q[9] = (double)sim_collisions(s);
}

static size_t sim_size(const sim *s)
{
    return s->md ? rg_md_state_size(&s->u.m) : rg_dsmc_state_size(&s->u.d);
}

/* The state, malloc'd. */
static unsigned char *sim_save(const sim *s, size_t *len)
{
    *len = sim_size(s);
    unsigned char *b = malloc(*len);
    rg_error err;
    if (!CHECK(b != NULL, "out of memory"))
        return NULL;
    rg_status st = s->md ? rg_md_state_save(&s->u.m, b, *len, &err)
                         : rg_dsmc_state_save(&s->u.d, b, *len, &err);
    if (!CHECK(st == RG_OK, "save: %s", err.message)) {
        free(b);
        return NULL;
    }
    return b;
}

static rg_status sim_restore(sim *s, const void *b, size_t len, rg_error *err)
{
    return s->md ? rg_md_state_restore(&s->u.m, b, len, err)
                 : rg_dsmc_state_restore(&s->u.d, b, len, err);
}

static int sim_broken(const sim *s)
{
    return s->md ? s->u.m.broken : s->u.d.broken;
}

/* ---- bit-identical continuation */

/* The two paths draw the unit vectors ahead in steps of their own (the same sequence): across
 * paths everything else is compared. */
static int dsmc_same_but_directions(const rg_dsmc_system *a, const rg_dsmc_system *b)
{
    size_t n = (size_t)a->n;
    return memcmp(a->p, b->p, n * RG_DSMC_STRIDE * sizeof(double)) == 0 &&
           memcmp(a->s, b->s, n * sizeof(float)) == 0 && a->nfast == b->nfast &&
           memcmp(a->fast, b->fast, a->nfast * sizeof(uint32_t)) == 0 &&
           memcmp(a->in_fast, b->in_fast, n + 3) == 0 && a->fast_cap == b->fast_cap &&
           memcmp(a->ring, b->ring, sizeof a->ring) == 0 && a->ring_cur == b->ring_cur &&
           a->ring_pos == b->ring_pos && memcmp(&a->cand, &b->cand, sizeof a->cand) == 0 &&
           memcmp(&a->fix, &b->fix, sizeof a->fix) == 0 && a->collisions == b->collisions &&
           a->candidates == b->candidates && a->inv_g_sum == b->inv_g_sum && a->tau == b->tau &&
           a->sqrtT_last == b->sqrtT_last && a->smax == b->smax && a->t0 == b->t0 &&
           a->wtot == b->wtot && a->scale_exp == b->scale_exp &&
           a->scale_exp_w == b->scale_exp_w && a->broken == b->broken;
}

/* A runs to k (recording on the way), is saved and restored into a fresh B (on path simd_b);
 * both continue to `end`, recording at the same points: every record and the final states must
 * be the same bytes (across the DSMC paths: dsmc_same_but_directions). With `dir`, the state
 * goes through a checkpoint file. */
static void continuation(int md, int64_t n, uint64_t k, uint64_t end, int simd_a, int simd_b,
                         const char *dir)
{
    const char *what = md ? "MD" : "DSMC";
    sim a, b;
    sim_blank(&a, md);
    sim_blank(&b, md);
    if (!sim_init(&a, n, simd_a, 7))
        return;
    uint64_t every = (uint64_t)(0.37 * (double)n) + 1;
    double qa[NREC], qb[NREC];
    for (uint64_t c = every; c < k; c += every) {
        sim_advance(&a, c);
        sim_record(&a, qa);
    }
    sim_advance(&a, k);
    size_t len;
    unsigned char *st = sim_save(&a, &len);
    if (st == NULL || !sim_alloc(&b, md, n, simd_b)) {
        free(st);
        sim_free(&a);
        return;
    }
    rg_error err;
    if (dir != NULL) { /* through the file */
        char path[512];
        snprintf(path, sizeof path, "%s/cont.ckpt", dir);
        rg_ckpt_piece pc = {st, len};
        CHECK(rg_checkpoint_write(path, "v1", "{}", &pc, 1, &err) == RG_OK, "write: %s",
              err.message);
        free(st);
        st = NULL;
        void *pl;
        size_t got;
        CHECK(rg_checkpoint_read(path, "v1", "{}", &pl, &got, NULL, &err) == RG_OK, "read: %s",
              err.message);
        CHECK(got == len, "%s: the payload has the state's length", what);
        st = pl;
        rg_checkpoint_remove(path, NULL);
    }
    int ok = CHECK(st && sim_restore(&b, st, len, &err) == RG_OK, "%s n=%lld k=%llu: restore: %s",
                   what, (long long)n, (unsigned long long)k, st ? err.message : "no state");
    free(st);
    int same = ok, points = 0;
    for (uint64_t c = k + every / 2 + 1; same && c <= end; c += every, points++) {
        sim_advance(&a, c);
        sim_advance(&b, c);
        sim_record(&a, qa);
        sim_record(&b, qb);
        same = memcmp(qa, qb, sizeof qa) == 0 && !sim_broken(&a);
    }
    if (same && simd_a == simd_b) { /* the whole state */
        size_t la, lb;
        unsigned char *sa = sim_save(&a, &la), *sb = sim_save(&b, &lb);
        same = sa && sb && la == lb && memcmp(sa, sb, la) == 0;
        free(sa);
        free(sb);
    } else if (same) {
        same = dsmc_same_but_directions(&a.u.d, &b.u.d);
    }
    if (md && ok)
        CHECK(rg_md_check(&b.u.m, 1e-9) == 0, "MD: the restored system's spheres and cells");
    CHECK(same && points >= 3,
          "%s n=%lld k=%llu path %d->%d%s: %d points and the final state bit-identical to the "
          "uninterrupted run",
          what, (long long)n, (unsigned long long)k, simd_a, simd_b, dir ? " (file)" : "",
          points);
    sim_free(&a);
    sim_free(&b);
}

static void test_continuation(const char *dir)
{
    int simd = rg_dsmc_simd_available();
    if (!simd)
        printf("note: no AVX-512 on this CPU: the DSMC continuation runs on the portable path "
               "only\n");
    const int64_t sizes[] = {3000, 20000};
    for (int q = 0; q < 2; q++) {
        int64_t n = sizes[q];
        /* after init; between maintenance passes; right after one; later, mid-batch */
        const uint64_t ks[] = {0, (uint64_t)(0.3 * (double)n), (uint64_t)n / 2,
                               (uint64_t)(1.7 * (double)n) + 13};
        for (int i = q; i < 4; i += 1 + q) /* (the larger: mid-interval ones) */
            for (int pa = 0; pa <= simd; pa++)
                for (int pb = 0; pb <= simd; pb++)
                    continuation(0, n, ks[i], ks[i] + 2 * (uint64_t)n, pa, pb, NULL);
    }
    const uint64_t n = 1500, ks[] = {0, 450, 750, 2563};
    for (int i = 0; i < 4; i++)
        continuation(1, (int64_t)n, ks[i], ks[i] + 2 * n, 0, 0, NULL);
    continuation(0, 3000, 2113, 9000, simd, 0, dir);
    continuation(1, 1500, 2113, 5000, 0, 0, dir);
}

/* ---- refusals of a state */

/* A refused restore: RG_EINVAL, field "state", a message, and a system left broken. */
static int refused(sim *s, const void *b, size_t len, const char *what)
{
    rg_error err;
    err.message[0] = '\0';
    rg_status st = sim_restore(s, b, len, &err);
    return CHECK(st == RG_EINVAL && strcmp(err.field, "state") == 0 && err.message[0] &&
                     sim_broken(s),
                 "%s: refused (status %d, %s)", what, (int)st, err.message);
}

/* Restores and saves again: a corrupted copy of the state made through the structs. */
static unsigned char *mutated(sim *good, const unsigned char *st, size_t len, int which,
                              size_t *out_len)
{
    rg_error err;
    if (sim_restore(good, st, len, &err) != RG_OK)
        return NULL;
    if (good->md) {
        rg_md_system *m = &good->u.m;
        int32_t h = -1;
        size_t C = (size_t)m->nc * m->nc * m->nc, c = 0;
        while (c < C && (h = m->head[c]) < 0)
            c++;
        if (which == 0)
            m->p[h].next = h;               /* a loop in a cell list */
        else if (which == 1)
            m->head[c] = -1;                /* a lost cell list */
        else if (which == 2)
            m->p[h].cell_of ^= 1;           /* a particle in another cell's list */
        else if (which == 3)
            m->q[0].q_next = 1000000;       /* a queue link out of range */
        else if (which == 4)
            m->q_count++;                   /* a count that differs from the entries */
        else
            m->b[5].cross_dir = 9;          /* a wall that does not exist */
    } else {
        rg_dsmc_system *d = &good->u.d;
        if (which == 0)
            d->fast[1] = d->fast[0];        /* a particle twice in the fast list */
        else if (which == 1)
            d->ring[2].i[7] = (uint32_t)d->n; /* a candidate out of range */
        else if (which == 2)
            d->nfast = d->fast_cap + 1;     /* more particles than slots */
        else if (which == 3)
            d->ebuf_pos = d->ebuf_len + 1;  /* past the unit vectors drawn */
        else if (which == 4)
            d->ring_cur = RG_DSMC_AHEAD;
        else
            d->coeffs.beta_t *= 1.0 + 0x1p-52; /* a rule this build does not derive */
    }
    return sim_save(good, out_len);
}

static void test_state_refusals(int md)
{
    const char *what = md ? "MD" : "DSMC";
    int64_t n = md ? 64 : 50;
    if (md) /* (64 spheres at φ = 0.05 fill too few cells: a lower φ gives 3 a side) */
        n = 100;
    sim a, b, other;
    sim_blank(&a, md);
    sim_blank(&b, md);
    sim_blank(&other, md);
    if (!sim_init(&a, n, 0, 11))
        return;
    sim_advance(&a, (uint64_t)(1.3 * (double)n) + 1);
    size_t len;
    unsigned char *st = sim_save(&a, &len), *bad = malloc(len);
    if (!st || !bad || !sim_alloc(&b, md, n, 0) || !sim_alloc(&other, md, n + 40, 0))
        goto out;
    printf("%s state of %lld particles: %zu bytes\n", what, (long long)n, len);
    /* truncated at every length, and one byte too long */
    int all = 1;
    for (size_t l = 0; l < len && all; l++)
        all = refused(&b, st, l, "truncated");
    CHECK(all, "%s: every truncation refused", what);
    memcpy(bad, st, len);
    refused(&b, bad, len - 1, "one byte short");
    unsigned char *longer = malloc(len + 1);
    if (longer) {
        memcpy(longer, st, len);
        longer[len] = 0;
        refused(&b, longer, len + 1, "one byte too long");
        free(longer);
    }
    refused(&other, st, len, "another n");
    /* another engine's state, another tag, another format */
    sim x;
    sim_blank(&x, !md);
    if (sim_init(&x, md ? 50 : 100, 0, 3)) {
        size_t lx;
        unsigned char *sx = sim_save(&x, &lx);
        if (sx)
            refused(&b, sx, lx, "the other engine's state");
        free(sx);
        sim_free(&x);
    }
    memcpy(bad, st, len), bad[0] ^= 0x20;
    refused(&b, bad, len, "another tag");
    memcpy(bad, st, len), bad[4] ^= 1;
    refused(&b, bad, len, "another format");
    /* inconsistent structures */
    for (int which = 0; which < 6; which++) {
        size_t lm;
        unsigned char *m = mutated(&b, st, len, which, &lm);
        if (CHECK(m != NULL, "%s: mutation %d", what, which))
            refused(&b, m, lm, md ? "an inconsistent MD state" : "an inconsistent DSMC state");
        free(m);
    }
    /* any flipped byte: refused or accepted, never a crash (the file's checksum refuses them
     * all: test_file_refusals) */
    int nref = 0;
    size_t tried = 0;
    for (size_t p = 0; p < len; p += p < 2000 ? 1 : 3, tried++) {
        memcpy(bad, st, len);
        bad[p] ^= (unsigned char)(1u << (p % 8));
        rg_error err;
        nref += sim_restore(&b, bad, len, &err) != RG_OK;
    }
    printf("%s: %d of %zu single-bit flips refused by the state's own checks\n", what, nref,
           tried);
    /* and a refused system takes a good state again, and continues as the original */
    rg_error err;
    CHECK(sim_restore(&b, st, len, &err) == RG_OK && !sim_broken(&b),
          "%s: a good state after refusals: %s", what, err.message);
    uint64_t end = sim_collisions(&a) + (uint64_t)n;
    sim_advance(&a, end);
    sim_advance(&b, end);
    double qa[NREC], qb[NREC];
    sim_record(&a, qa);
    sim_record(&b, qb);
    CHECK(memcmp(qa, qb, sizeof qa) == 0, "%s: continues bit-identically after refusals", what);
out:
    free(st);
    free(bad);
    if (sim_allocated(&a))
        sim_free(&a);
    if (sim_allocated(&b))
        sim_free(&b);
    if (sim_allocated(&other))
        sim_free(&other);
}

/* ---- the checkpoint file */

/* (A new file each time: ext4 flushes a file rewritten from length 0 at its close, slowly.) */
static int write_file(const char *path, const unsigned char *b, size_t len)
{
    unlink(path);
    FILE *f = fopen(path, "wb");
    if (f == NULL)
        return 0;
    int ok = fwrite(b, 1, len, f) == len;
    return fclose(f) == 0 && ok;
}

static int files_in(const char *dir)
{
    DIR *d = opendir(dir);
    int k = 0;
    if (d == NULL)
        return -1;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        k += e->d_name[0] != '.';
    closedir(d);
    return k;
}

/* Reads path and expects the refusal `want` (any refusal when want is RG_CKPT_OK). */
static int refuses(const char *path, const char *ver, const char *canon, rg_ckpt_problem want,
                   const char *what)
{
    void *pl = (void *)1;
    size_t len = 1;
    rg_ckpt_problem why = RG_CKPT_OK;
    rg_error err;
    err.message[0] = '\0';
    rg_status st = rg_checkpoint_read(path, ver, canon, &pl, &len, &why, &err);
    int ok = st != RG_OK && pl == NULL && len == 0 && err.message[0] != '\0' &&
             (want == RG_CKPT_OK ? why != RG_CKPT_OK && why != RG_CKPT_VERSION &&
                                       why != RG_CKPT_PARAMS && st == RG_EINVAL
                                 : why == want);
    return CHECK(ok, "%s: refused as %s (got %s, status %d: %s)", what,
                 want == RG_CKPT_OK ? "damaged" : rg_ckpt_problem_name(want),
                 rg_ckpt_problem_name(why), (int)st, err.message);
}

static char *canonical(const char *text)
{
    rg_params p;
    rg_error err;
    if (!CHECK(rg_params_from_text(text, strlen(text), NULL, &p, &err) == RG_OK, "params: %s",
               err.message))
        return NULL;
    return rg_params_canonical(&p);
}

static void test_file(const char *dir)
{
    char path[512], copy[512];
    snprintf(path, sizeof path, "%s/job.ckpt", dir);
    snprintf(copy, sizeof copy, "%s/bad.ckpt", dir);
    char *c1 = canonical("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.5,\"collisions\":3,"
                         "\"particles\":500,\"seed\":1}");
    char *c2 = canonical("{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.5,\"collisions\":3,"
                         "\"particles\":500,\"seed\":2}");
    const char *ver = rg_engine_version(RG_KIND_DSMC);
    sim a;
    sim_blank(&a, 0);
    if (!c1 || !c2 || !sim_init(&a, 8, 0, 5))
        goto out;
    size_t la, lm = 1000;
    unsigned char *sa = sim_save(&a, &la), *sm = malloc(lm);
    if (sm)
        for (size_t i = 0; i < lm; i++)
            sm[i] = (unsigned char)(i * 37);
    rg_ckpt_piece pieces[3] = {{sa, la}, {NULL, 0}, {sm, lm}};
    rg_error err;
    rg_ckpt_problem why;
    void *pl;
    size_t len;
    CHECK(rg_checkpoint_read(path, ver, c1, &pl, &len, &why, &err) == RG_OK &&
              why == RG_CKPT_ABSENT && pl == NULL && len == 0,
          "no file: RG_OK, absent, no payload");
    /* written twice (the second replaces the first), read back whole */
    CHECK(rg_checkpoint_write(path, ver, c2, pieces, 1, &err) == RG_OK, "write: %s", err.message);
    CHECK(rg_checkpoint_write(path, ver, c1, pieces, 3, &err) == RG_OK, "write: %s", err.message);
    CHECK(files_in(dir) == 1, "no temporary file left beside the checkpoint");
    int ok = rg_checkpoint_read(path, ver, c1, &pl, &len, &why, &err) == RG_OK;
    CHECK(ok && why == RG_CKPT_OK && len == la + lm && memcmp(pl, sa, la) == 0 &&
              memcmp((char *)pl + la, sm, lm) == 0,
          "read back: the pieces' bytes (%s)", ok ? "ok" : err.message);
    if (ok)
        free(pl);
    size_t flen = 0;
    unsigned char *file = rg_test_slurp(path, &flen);
    if (!CHECK(file != NULL, "read the file"))
        goto out2;
    printf("checkpoint of an 8-particle DSMC state and 1000 bytes: %zu bytes\n", flen);
    /* truncated at many lengths: the whole header, then every 61st byte, and the last ones */
    int all = 1;
    for (size_t l = 0; l < flen && all; l += l < 400 ? 1 : l + 70 > flen ? 1 : 61)
        all = write_file(copy, file, l) && refuses(copy, ver, c1, RG_CKPT_TRUNCATED, "truncated");
    CHECK(all, "every truncation refused as truncated");
    unsigned char *longer = malloc(flen + 1);
    if (longer) {
        memcpy(longer, file, flen);
        longer[flen] = '\n';
        CHECK(write_file(copy, longer, flen + 1), "write");
        refuses(copy, ver, c1, RG_CKPT_CORRUPT, "a byte appended");
        free(longer);
    }
    /* one flipped bit anywhere: the header, the payload (every 13th byte), the checksum */
    all = 1;
    for (size_t p = 0; p < flen && all; p += p < 200 || p + 80 > flen ? 1 : 13) {
        file[p] ^= (unsigned char)(1u << (p % 8));
        all = write_file(copy, file, flen) && refuses(copy, ver, c1, RG_CKPT_OK, "flipped");
        file[p] ^= (unsigned char)(1u << (p % 8));
    }
    CHECK(all, "every flipped byte refused");
    file[20] ^= 4; /* in the version: caught by the checksum, not taken for another version */
    CHECK(write_file(copy, file, flen), "write");
    refuses(copy, ver, c1, RG_CKPT_CORRUPT, "a flipped byte of the version");
    file[20] ^= 4;
    file[8] = 2;
    CHECK(write_file(copy, file, flen), "write");
    refuses(copy, ver, c1, RG_CKPT_FORMAT, "another file format");
    CHECK(write_file(copy, (const unsigned char *)"{\"kind\": \"dsmc\"}\n", 17), "write");
    refuses(copy, ver, c1, RG_CKPT_NOT_CHECKPOINT, "a JSON file");
    /* whole files of another version, other parameters */
    refuses(path, "0.0.0-other", c1, RG_CKPT_VERSION, "another engine version");
    refuses(path, ver, c2, RG_CKPT_PARAMS, "other parameters");
    CHECK(rg_checkpoint_write(path, "0.0.0-other", c1, pieces, 3, &err) == RG_OK, "write");
    refuses(path, ver, c1, RG_CKPT_VERSION, "written by another engine version");
    /* removal, twice; a write that cannot happen leaves no file */
    CHECK(rg_checkpoint_remove(path, &err) == RG_OK && access(path, F_OK) != 0, "removed");
    CHECK(rg_checkpoint_remove(path, &err) == RG_OK, "removing nothing is fine");
    unlink(copy);
    char nodir[600];
    snprintf(nodir, sizeof nodir, "%s/none/job.ckpt", dir);
    CHECK(rg_checkpoint_write(nodir, ver, c1, pieces, 3, &err) == RG_EINTERNAL &&
              strcmp(err.field, "checkpoint") == 0,
          "a directory that does not exist: RG_EINTERNAL (%s)", err.message);
    CHECK(files_in(dir) == 0, "nothing left in the directory");
    free(file);
out2:
    free(sa);
    free(sm);
out:
    if (sim_allocated(&a))
        sim_free(&a);
    free(c1);
    free(c2);
}

int main(void)
{
    char dir[] = "/tmp/rg_ckpt_XXXXXX";
    if (mkdtemp(dir) == NULL)
        return rg_test_skip("cannot create a temporary directory");
    test_state_refusals(0);
    test_state_refusals(1);
    test_file(dir);
    test_continuation(dir);
    rmdir(dir);
    return rg_test_done();
}
