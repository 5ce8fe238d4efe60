/* bench_checkpoint.c — what a checkpoint costs: the bytes per particle of a DSMC and an MD
 * replica's state (core/physics/sim_state.h), and the time to save a 10^5-particle DSMC and a
 * 10^4-sphere MD state into a buffer, to write it as a checkpoint file (core/checkpoint.h:
 * SHA-256, write, fsync, rename, fsync of the directory), and to read, verify and restore it;
 * with the share of a --checkpoint-seconds interval (default 300 s) that a save and a write
 * take per replica. Best of five (noise only ever slows a run down). Prints one JSON object.
 *   build/bench_checkpoint [DIR]   (the files go to DIR, default /tmp: use the daemon's state
 *                                   directory's file system to measure its fsync) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bench_util.h"
#include "checkpoint.h"
#include "sim_state.h"

#define REPS 5

typedef struct {
    double save, write, read, restore; /* seconds, best of REPS */
    size_t bytes;
} cost;

/* Times the state's save, the file's write and read and the restore into `fresh`. */
static int measure(const char *path, size_t (*size)(const void *),
                   rg_status (*save)(const void *, void *, size_t, rg_error *),
                   rg_status (*restore)(void *, const void *, size_t, rg_error *),
                   const void *sys, void *fresh, cost *c)
{
    rg_error err;
    c->bytes = size(sys);
    unsigned char *buf = malloc(c->bytes);
    if (buf == NULL)
        return 0;
    c->save = c->write = c->read = c->restore = 1e300;
    for (int r = 0; r < REPS; r++) {
        double t0 = now();
        if (save(sys, buf, c->bytes, &err) != RG_OK)
            goto fail;
        double t1 = now();
        rg_ckpt_piece pc = {buf, c->bytes};
        if (rg_checkpoint_write(path, "bench", "{}", &pc, 1, &err) != RG_OK)
            goto fail;
        double t2 = now();
        void *pl;
        size_t len;
        if (rg_checkpoint_read(path, "bench", "{}", &pl, &len, NULL, &err) != RG_OK)
            goto fail;
        double t3 = now();
        rg_status s = restore(fresh, pl, len, &err);
        double t4 = now();
        free(pl);
        if (s != RG_OK)
            goto fail;
        c->save = fmin(c->save, t1 - t0), c->write = fmin(c->write, t2 - t1);
        c->read = fmin(c->read, t3 - t2), c->restore = fmin(c->restore, t4 - t3);
    }
    free(buf);
    rg_checkpoint_remove(path, NULL);
    return 1;
fail:
    printf("!! %s\n", err.message);
    free(buf);
    return 0;
}

static size_t dsmc_size(const void *s)
{
    return rg_dsmc_state_size(s);
}
static rg_status dsmc_save(const void *s, void *b, size_t n, rg_error *e)
{
    return rg_dsmc_state_save(s, b, n, e);
}
static rg_status dsmc_restore(void *s, const void *b, size_t n, rg_error *e)
{
    return rg_dsmc_state_restore(s, b, n, e);
}
static size_t md_size(const void *s)
{
    return rg_md_state_size(s);
}
static rg_status md_save(const void *s, void *b, size_t n, rg_error *e)
{
    return rg_md_state_save(s, b, n, e);
}
static rg_status md_restore(void *s, const void *b, size_t n, rg_error *e)
{
    return rg_md_state_restore(s, b, n, e);
}

static void print(const char *name, int64_t n, const cost *c, int last)
{
    printf("  \"%s\": {\"particles\": %lld, \"state_bytes\": %zu, \"bytes_per_particle\": %.2f, "
           "\"save_ms\": %.3f, \"write_ms\": %.3f, \"read_verify_ms\": %.3f, "
           "\"restore_ms\": %.3f, \"overhead_at_300s_percent\": %.5f}%s\n",
           name, (long long)n, c->bytes, (double)c->bytes / (double)n, 1e3 * c->save,
           1e3 * c->write, 1e3 * c->read, 1e3 * c->restore, 100.0 * (c->save + c->write) / 300.0,
           last ? "" : ",");
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "/tmp";
    char path[4096];
    snprintf(path, sizeof path, "%s/bench_checkpoint.%d.ckpt", dir, (int)getpid());
    rg_error err;
    rg_rng rng;
    rg_rng_seed(&rng, 1);
    /* DSMC: 10^5 particles after 2 collisions per particle (a fast list like a running job's) */
    const int64_t nd = 100000, nm = 10000;
    rg_dsmc_system d, d2;
    if (rg_dsmc_system_alloc(&d, nd, &err) != RG_OK ||
        rg_dsmc_system_alloc(&d2, nd, &err) != RG_OK ||
        rg_dsmc_system_init(&d, 0.9, 0.5, 0.4, 1.0, &rng, &err) != RG_OK) {
        printf("!! %s\n", err.message);
        return 1;
    }
    for (int k = 0; k < 4; k++) {
        rg_dsmc_collide(&d, (uint64_t)nd / 2);
        rg_dsmc_maintain(&d);
    }
    rg_dsmc_collide(&d, (uint64_t)nd / 4);
    cost cd;
    if (!measure(path, dsmc_size, dsmc_save, dsmc_restore, &d, &d2, &cd))
        return 1;
    /* MD: 10^4 spheres at φ = 0.05 after 2 collisions per particle */
    rg_md_system m, m2;
    if (rg_md_system_alloc(&m, nm, 0.05, &err) != RG_OK ||
        rg_md_system_alloc(&m2, nm, 0.05, &err) != RG_OK ||
        rg_md_system_init(&m, 0.9, 0.5, 0.4, 1.0, &rng, &err) != RG_OK) {
        printf("!! %s\n", err.message);
        return 1;
    }
    for (int k = 0; k < 4; k++) {
        rg_md_collide(&m, (uint64_t)nm / 2);
        rg_md_maintain(&m);
    }
    rg_md_collide(&m, (uint64_t)nm / 4);
    cost cm;
    if (!measure(path, md_size, md_save, md_restore, &m, &m2, &cm))
        return 1;
    printf("{\n  \"dir\": \"%s\",\n", dir);
    print("dsmc", nd, &cd, 0);
    print("md", nm, &cm, 1);
    printf("}\n");
    rg_dsmc_system_free(&d);
    rg_dsmc_system_free(&d2);
    rg_md_system_free(&m);
    rg_md_system_free(&m2);
    return 0;
}
