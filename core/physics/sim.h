/* sim.h — the runner that DSMC and MD share (sim_run.c): R replicas of one job in parallel
 * threads on independent streams, recorded at every point of the output grid, and their
 * statistics (dsmc_stats.c). What a replica is comes from its engine's rg_replica_ops. */
#ifndef RG_SIM_H
#define RG_SIM_H

#include <stddef.h>
#include <stdint.h>

#include "hooks.h"
#include "moments.h"
#include "quantity_map.h"
#include "rg_error.h"
#include "rng.h"

/* The quantities recorded at every output point of every replica: a slot for each quantity of
 * the table (quantity_map.h) whose slot column is R, in the table's order, then the candidate
 * count (DSMC: candidates tested by this replica so far, for the acceptance; MD: events). */
#define RG_DQ_SLOT_R(id) RG_DQ_##id,
#define RG_DQ_SLOT_N(id)
#define RG_DQ_ENUM(id, name, symbol, meaning, flags, slot) RG_DQ_SLOT_##slot(id)
enum {
    RG_QUANTITY_MAP(RG_DQ_ENUM)
    RG_DQ_CANDIDATES,
    RG_DSMC_NQ
};
#undef RG_DQ_ENUM

/* Bytes of recorded quantities per replica and grid point (RG_DSMC_NQ doubles): what the job
 * layer's memory cap counts beside the engine's bytes per particle. */
#define RG_DSMC_BYTES_PER_SAMPLE 136.0

/* A run of R replicas. */
struct rg_replica_ops;
typedef struct rg_replica_ops rg_replica_ops;
struct rg_dsmc_result;

/* What a precision run's decision after a batch knows besides the replicas so far. */
typedef struct {
    int batches;     /* batches completed (this one included) */
    double seconds;  /* wall time of this call of rg_dsmc_run so far */
    double rate;     /* binary collisions per second in this call so far (0: none yet) */
} rg_batch_info;

typedef struct {
    double alpha, beta, kappa, theta0;
    int64_t particles;
    int replicas;
    uint64_t seed;
    int threads;          /* 0 = one per online core; never more than replicas */
    const double *N;      /* the output grid: N[0] = 0, non-decreasing, samples ≥ 1 points */
    int samples;
    double hist_from;     /* histograms add up the grid points with N ≥ hist_from */
    int hist_c_bins, hist_w_bins;        /* 0: defaults (|c| < 6 and |w| < 20, width 0.05) */
    double hist_c_width, hist_w_width;
    double maintain_every; /* N between maintenance passes; 0: 0.5 */
    double rescale_below;  /* 0: RG_DSMC_RESCALE_BELOW */
    int portable;          /* 1: the scalar path even where AVX-512 runs (same numbers) */
    const rg_replica_ops *ops; /* what a replica is (an engine row's); NULL: DSMC */
    double packing_fraction; /* MD only */
    /* Batches (precision jobs; NULL: one batch of `replicas`). After every batch `more` gets
     * the replicas so far and returns how many the run should have in all: more than now runs
     * another batch (at most max_replicas), else the run ends. It must depend on the result
     * only (and on info->seconds for a wall-time budget), so the numbers stay reproducible. */
    int (*more)(void *ctx, const struct rg_dsmc_result *res, const rg_batch_info *info);
    void *more_ctx;
    int max_replicas;
} rg_dsmc_config;

typedef struct rg_dsmc_result {
    int samples, replicas;
    int batches;               /* batches run (1 without cfg->more) */
    double *q;                 /* q[(r * samples + k) * RG_DSMC_NQ + quantity] */
    uint64_t *hist_c, *hist_w; /* per replica: [r * (bins + 1) + i], bins+1 = overflow */
    int hist_c_bins, hist_w_bins;
    double hist_c_width, hist_w_width;
    int hist_points;           /* grid points that went into the histograms */
    uint64_t collisions, candidates; /* all replicas (MD: candidates = events) */
    uint64_t tc_collisions;    /* MD: collisions made elastic by the TC model, all replicas */
    double max_mean_rel;       /* momentum check: largest |u|/√T_t removed by maintenance */
    double wall_seconds;
    int threads_used;
} rg_dsmc_result;

/* Runs the replicas (cfg->ops: DSMC when NULL). hooks->progress is called only from the
 * calling thread, every ~0.1 s;
 * a nonzero return stops all replicas within a few milliseconds and gives RG_ECANCELLED.
 * Checkpoints and resume (hooks.h) work for engines whose ops have the state pair; the state's
 * format is sim_checkpoint.c's (RG_RUN_STATE_FORMAT), independent of the thread count, and a
 * resumed run gives the same bits as an uninterrupted one.
 * On success *res owns its arrays (rg_dsmc_result_free). */
rg_status rg_dsmc_run(const rg_dsmc_config *cfg, const rg_hooks *hooks, rg_dsmc_result *res,
                      rg_error *err);
void rg_dsmc_result_free(rg_dsmc_result *res);

/* Value of quantity q at grid point k of replica r. */
static inline double rg_dsmc_q(const rg_dsmc_result *res, int r, int k, int q)
{
    return res->q[((int64_t)r * res->samples + k) * RG_DSMC_NQ + q];
}

/* Replica mean and standard error (sd/√R; NaN when R = 1) of quantity q at every grid point. */
void rg_dsmc_curve(const rg_dsmc_result *res, int q, double *mean, double *se);

/* Time average of quantity q over the grid points with N ≥ from (trapezoidal in N), averaged over
 * replicas, with its standard error: across the replicas' own time averages when R ≥ 2, else from
 * batch means (5 batches in N). Returns the number of grid points used (0: none). */
int rg_dsmc_time_average(const rg_dsmc_result *res, const double *N, int q, double from,
                         double *mean, double *se);


/* What a replica of an engine does, for the shared runner (sim_run.c): an engine's row
 * (core/engine.c) points at one of these (dsmc_replica.c, md_replica.c). Rows are written with
 * designated initializers, so an operation added here leaves every engine that lacks it at
 * NULL without an edit. */
struct rg_replica_ops {
    size_t system_size; /* bytes of the engine's system struct (one per worker thread) */
    rg_status (*alloc)(void *sys, const rg_dsmc_config *cfg, rg_error *err);
    void (*free)(void *sys);
    /* The initial state of a replica from its own stream; RG_ECANCELLED when *cancel is set. */
    rg_status (*init)(void *sys, const rg_dsmc_config *cfg, const rg_rng *rng, const int *cancel,
                      rg_error *err);
    void (*advance)(void *sys, uint64_t collisions); /* that many more binary collisions */
    void (*maintain)(void *sys);                     /* every cfg->maintain_every */
    /* The quantities of the current state into q[RG_DSMC_NQ], adding to the histograms. */
    void (*measure)(void *sys, double *q, rg_histogram *hc, rg_histogram *hw);
    uint64_t (*collisions)(const void *sys);
    uint64_t (*candidates)(const void *sys);    /* DSMC: candidates; MD: events */
    uint64_t (*tc_collisions)(const void *sys); /* NULL: none */
    double (*max_mean_rel)(const void *sys);
    int (*broken)(const void *sys);
    const char *(*why)(const void *sys); /* what broke */
    /* The exact state for checkpoints (core/physics/sim_state.h; NULL: the engine has none,
     * and its runs neither take checkpoints nor resume): its size now, the save, and a restore
     * into a system alloc'd for cfg that then watches *cancel like an initialised one. */
    size_t (*state_size)(const void *sys);
    rg_status (*save)(const void *sys, void *buf, size_t size, rg_error *err);
    rg_status (*restore)(void *sys, const rg_dsmc_config *cfg, const void *buf, size_t size,
                         const int *cancel, rg_error *err);
};

/* The moments into their slots of q; T_t, T_r and their logarithms in absolute units (the
 * velocities were multiplied by 2^se, the spins by 2^sew): as doubles, 0 once they underflow,
 * and as logarithms, which hold at any N (for the engines' measure). */
void rg_replica_put_moments(double *q, const rg_moments *m, int se, int sew);

#endif
