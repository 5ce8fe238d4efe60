/* bench_memory.c — what a random particle access costs on this machine, the floor under the DSMC
 * loop's speed: ns per read of a random 64-byte line in arrays sized like the particles of 10^3,
 * 10^5 and 10^6 particles, without and with software prefetch 32 reads ahead (independent reads,
 * so the processor overlaps as many as it can). Prints one JSON object; best of 3.
 *   build/bench_memory */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "dsmc.h"
#include "bench_util.h"

#define NIDX (1 << 16)

/* ns per read of `reads` random lines among `lines`, prefetching `ahead` reads ahead (0: none). */
static double ns_per_read(const double *p, const uint32_t *idx, long reads, int ahead, double *sink)
{
    double s = 0.0, t0 = now();
    for (long k = 0; k < reads; k++) {
        if (ahead)
            __builtin_prefetch(p + 8 * (size_t)idx[(k + ahead) & (NIDX - 1)]);
        s += p[8 * (size_t)idx[k & (NIDX - 1)]];
    }
    *sink += s;
    return (now() - t0) * 1e9 / (double)reads;
}

int main(void)
{
    const long sizes[] = {1000, 100000, 1000000}; /* particles, RG_DSMC_BYTES_PER_PARTICLE each */
    double sink = 0.0;
    printf("{\"what\":\"ns per random 64-byte line read\"");
    for (int q = 0; q < 3; q++) {
        size_t lines = (size_t)((double)sizes[q] * RG_DSMC_BYTES_PER_PARTICLE / 64) + 1;
        double *p = malloc(lines * 64);
        uint32_t *idx = malloc(NIDX * sizeof *idx);
        if (!p || !idx)
            return 1;
        for (size_t i = 0; i < lines * 8; i++)
            p[i] = (double)i;
        uint64_t x = 88172645463325252ULL;
        for (int i = 0; i < NIDX; i++) {
            x ^= x << 13, x ^= x >> 7, x ^= x << 17;
            idx[i] = (uint32_t)(((x >> 32) * lines) >> 32);
        }
        double plain = 1e300, pre = 1e300;
        for (int rep = 0; rep < 3; rep++) {
            double a = ns_per_read(p, idx, 20000000, 0, &sink);
            double b = ns_per_read(p, idx, 20000000, 32, &sink);
            plain = a < plain ? a : plain;
            pre = b < pre ? b : pre;
        }
        printf(",\"%ld_particles\":{\"bytes\":%zu,\"plain\":%.2f,\"prefetch_32\":%.2f}", sizes[q],
               lines * 64, plain, pre);
        free(p);
        free(idx);
    }
    printf(",\"sink\":%g}\n", sink > 0 ? 1.0 : 0.0);
    return 0;
}
