/* sim_checkpoint.c — the whole state of a run of the shared runner (sim_run.c) as bytes, and
 * its checked load: what hooks.h's checkpoint receives and resume gives back.
 *
 * Format RG_RUN_STATE_FORMAT, little-endian (sim_state_io.h's writer and reader):
 *   "RGRN", u32 format;
 *   the job, to refuse another one's state: u64 engine system size, f64 α β κ θ0, u64 n,
 *   u64 seed, u32 samples, u64 FNV-1a of the grid's collision targets, f64 hist_from, u32/f64
 *   bins and width of φ_c and φ_w, u64 maintenance step, f64 rescale_below, f64 φ, u32 first
 *   batch, u32 precision (1: batches), u32 max_replicas (0 without batches);
 *   the run: u32 replicas of the current batch, u32 batches done, u32 replicas started,
 *   u64 collisions done (progress), u64 candidates, u64 TC collisions, f64 largest |u|/√T_t
 *   (the last three of the replicas done), f64 f0 d0 total (the progress estimate);
 *   per replica: u32 phase (0 not started, 1 in flight, 2 done); started ones: samples ×
 *   RG_DSMC_NQ f64 recorded so far (zeros after), φ_c and φ_w counts (bins+1 u64 each); in
 *   flight: u32 next grid point, u64 next maintenance, u64 length, the engine's state
 *   (sim_state.h) of that length;
 *   u64 FNV-1a of every byte before it (a state damaged on its way back is refused).
 * Nothing depends on the thread count: the replicas are where the workers paused them, between
 * two chunks of collisions after the maintenance pass and records due there, so a run resumed
 * with any number of threads goes on with the same bits. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim_run_internal.h"
#include "sim_state_io.h"

#define RG_RUN_STATE_FORMAT 1

/* FNV-1a, 64 bits: the grid's fingerprint and the state's checksum. */
static uint64_t fnv(uint64_t h, const unsigned char *p, size_t n)
{
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 1099511628211ULL;
    return h;
}
#define FNV_START 1469598103934665603ULL

static uint64_t grid_hash(const run_state *st)
{
    uint64_t h = FNV_START;
    for (int k = 0; k < st->cfg->samples; k++) {
        unsigned char b[8];
        for (int i = 0; i < 8; i++)
            b[i] = (unsigned char)(st->targets[k] >> (8 * i));
        h = fnv(h, b, 8);
    }
    return h;
}

/* The job's fields, in the order the format lists them; name[i] for messages. */
#define NJOB 20
static const char *const job_field[NJOB] = {
    "engine", "alpha", "beta", "kappa", "theta0", "particles", "seed", "samples", "grid",
    "hist_from", "histogram c bins", "histogram c width", "histogram w bins",
    "histogram w width", "maintenance step", "rescale_below", "packing_fraction", "replicas",
    "precision", "max_replicas"};

/* The job's fields as 64-bit words (doubles as their bits). */
static void job_words(const run_state *st, uint64_t w[NJOB])
{
    const rg_dsmc_config *c = st->cfg;
    const rg_dsmc_result *res = st->res;
    double d[] = {c->alpha, c->beta, c->kappa, c->theta0, c->hist_from, res->hist_c_width,
                  res->hist_w_width, c->rescale_below, c->packing_fraction};
    uint64_t b[9];
    memcpy(b, d, sizeof b);
    uint64_t x[NJOB] = {st->ops->system_size, b[0], b[1], b[2], b[3], (uint64_t)c->particles,
                        c->seed, (uint64_t)c->samples, grid_hash(st), b[4],
                        (uint64_t)res->hist_c_bins, b[5], (uint64_t)res->hist_w_bins, b[6],
                        st->maint_step, b[7], b[8], (uint64_t)c->replicas, c->more != NULL,
                        c->more ? (uint64_t)c->max_replicas : 0};
    memcpy(w, x, sizeof x);
}

static size_t bins_c(const run_state *st)
{
    return (size_t)st->res->hist_c_bins + 1;
}

static size_t bins_w(const run_state *st)
{
    return (size_t)st->res->hist_w_bins + 1;
}

/* Writes (or counts) the state; RG_OK unless an engine state could not be saved. */
static rg_status encode(const run_state *st, st_writer *w, rg_error *err)
{
    const rg_dsmc_result *res = st->res;
    size_t S = (size_t)res->samples;
    uint64_t job[NJOB];
    job_words(st, job);
    st_put_bytes(w, "RGRN", 4);
    st_put_u32(w, RG_RUN_STATE_FORMAT);
    for (int i = 0; i < NJOB; i++)
        st_put_u64(w, job[i]);
    st_put_u32(w, (uint32_t)st->replicas), st_put_u32(w, (uint32_t)res->batches);
    st_put_u32(w, (uint32_t)st->next_replica);
    st_put_u64(w, st->progress), st_put_u64(w, st->candidates), st_put_u64(w, st->tc_collisions);
    st_put_f64(w, st->max_mean_rel);
    st_put_f64(w, st->f0), st_put_f64(w, st->d0), st_put_f64(w, st->total);
    for (int r = 0; r < st->replicas; r++) {
        const rep_state *rp = &st->rep[r];
        st_put_u32(w, (uint32_t)rp->phase);
        if (rp->phase == REP_NEW)
            continue;
        const double *q = res->q + (size_t)r * S * RG_DSMC_NQ;
        for (size_t i = 0; i < S * RG_DSMC_NQ; i++)
            st_put_f64(w, q[i]);
        for (size_t i = 0; i < bins_c(st); i++)
            st_put_u64(w, res->hist_c[(size_t)r * bins_c(st) + i]);
        for (size_t i = 0; i < bins_w(st); i++)
            st_put_u64(w, res->hist_w[(size_t)r * bins_w(st) + i]);
        if (rp->phase != REP_RUNNING)
            continue;
        if (rp->sys == NULL)
            return rg_fail(err, RG_EINTERNAL, "state", "replica %d is not at a pause", r);
        size_t len = st->ops->state_size(rp->sys);
        st_put_u32(w, (uint32_t)rp->k), st_put_u64(w, rp->next_maint), st_put_u64(w, len);
        if (w->p) {
            rg_status s = st->ops->save(rp->sys, w->p, len, err);
            if (s != RG_OK)
                return s;
            w->p += len;
        }
        w->n += len;
    }
    return RG_OK;
}

unsigned char *rg_run_state_save(const run_state *st, size_t *len, rg_error *err)
{
    st_writer count = {NULL, 0};
    if (encode(st, &count, err) != RG_OK)
        return NULL;
    unsigned char *buf = malloc(count.n + 8);
    if (buf == NULL) {
        rg_fail(err, RG_ENOMEM, "state", "out of memory for a checkpoint of %zu bytes", count.n);
        return NULL;
    }
    st_writer w = {buf, 0};
    if (encode(st, &w, err) != RG_OK || w.n != count.n) {
        free(buf);
        return NULL;
    }
    st_put_u64(&w, fnv(FNV_START, buf, count.n));
    *len = w.n;
    return buf;
}

static rg_status refuse(rg_error *err, const char *why, int r)
{
    if (r >= 0)
        return rg_fail(err, RG_EINVAL, "resume", "the saved run is inconsistent: replica %d: %s",
                       r, why);
    return rg_fail(err, RG_EINVAL, "resume", "the saved run cannot be used: %s", why);
}

/* Checks an in-flight replica's engine state by restoring it into the scratch system: it must
 * stand where a pause leaves a replica (after the records due, before the next target and
 * maintenance). Adds its collisions to *done. */
static rg_status check_running(run_state *st, void *scratch, const rep_state *rp, int r,
                               uint64_t *done, rg_error *err)
{
    const rg_replica_ops *ops = st->ops;
    rg_error e;
    if (ops->restore(scratch, st->cfg, rp->state, rp->state_len, &st->cancel, &e) != RG_OK)
        return refuse(err, e.message, r);
    uint64_t c = ops->collisions(scratch);
    if (ops->broken(scratch) || rp->k >= st->cfg->samples || st->targets[rp->k] <= c ||
        (rp->k > 0 && st->targets[rp->k - 1] > c) || rp->next_maint <= c ||
        rp->next_maint - c > st->maint_step || rp->next_maint % st->maint_step != 0)
        return refuse(err, "its grid point or maintenance does not fit its collisions", r);
    *done += c;
    return RG_OK;
}

/* The replicas' part of the load; *done gets the collisions they hold. */
static rg_status load_replicas(run_state *st, st_reader *rd, void *scratch, uint64_t *done,
                               uint64_t *cand, rg_error *err)
{
    rg_dsmc_result *res = st->res;
    size_t S = (size_t)res->samples;
    for (int r = 0; r < st->replicas; r++) {
        rep_state *rp = &st->rep[r];
        uint32_t phase = st_get_u32(rd);
        if (r < st->next_replica ? phase != REP_RUNNING && phase != REP_DONE : phase != REP_NEW)
            return refuse(err, "its phase does not fit the replicas started", r);
        if (phase == REP_NEW)
            continue;
        double *q = res->q + (size_t)r * S * RG_DSMC_NQ;
        for (size_t i = 0; i < S * RG_DSMC_NQ; i++)
            q[i] = st_get_f64(rd);
        for (size_t i = 0; i < bins_c(st); i++)
            res->hist_c[(size_t)r * bins_c(st) + i] = st_get_u64(rd);
        for (size_t i = 0; i < bins_w(st); i++)
            res->hist_w[(size_t)r * bins_w(st) + i] = st_get_u64(rd);
        if (rd->bad)
            return refuse(err, "the state is truncated", -1);
        if (phase == REP_DONE) {
            rp->phase = REP_DONE;
            *done += st->targets[S - 1];
            *cand += (uint64_t)q[(S - 1) * RG_DSMC_NQ + RG_DQ_CANDIDATES];
            continue;
        }
        rp->k = (int)st_get_u32(rd);
        rp->next_maint = st_get_u64(rd);
        uint64_t len = st_get_u64(rd);
        if (rd->bad || len > rd->left)
            return refuse(err, "the state is truncated", -1);
        rp->state = rd->p, rp->state_len = (size_t)len;
        rd->p += len, rd->left -= (size_t)len;
        rp->phase = REP_RESUMABLE;
        rg_status s = check_running(st, scratch, rp, r, done, err);
        if (s != RG_OK)
            return s;
    }
    return RG_OK;
}

/* The load proper; on failure the caller resets st. */
static rg_status load(run_state *st, const void *buf, size_t len, void *scratch, rg_error *err)
{
    if (len < 16)
        return refuse(err, "the state is truncated", -1);
    st_reader sum = {(const unsigned char *)buf + len - 8, 8, 0};
    if (st_get_u64(&sum) != fnv(FNV_START, buf, len - 8))
        return refuse(err, "its checksum does not match (damaged or truncated)", -1);
    st_reader rd = {buf, len - 8, 0};
    char tag[4];
    st_get_bytes(&rd, tag, 4);
    uint32_t format = st_get_u32(&rd);
    if (rd.bad || memcmp(tag, "RGRN", 4) != 0)
        return refuse(err, "it is not a run state (its tag is wrong)", -1);
    if (format != RG_RUN_STATE_FORMAT)
        return rg_fail(err, RG_EINVAL, "resume", "the saved run has format %u, this build reads %u",
                       (unsigned)format, (unsigned)RG_RUN_STATE_FORMAT);
    uint64_t job[NJOB];
    job_words(st, job);
    for (int i = 0; i < NJOB; i++)
        if (st_get_u64(&rd) != job[i] && !rd.bad)
            return rg_fail(err, RG_EINVAL, "resume", "the saved run is of another job (its %s "
                           "differs)", job_field[i]);
    const rg_dsmc_config *cfg = st->cfg;
    uint32_t R = st_get_u32(&rd), batches = st_get_u32(&rd), next = st_get_u32(&rd);
    uint64_t progress = st_get_u64(&rd), cand = st_get_u64(&rd), tc = st_get_u64(&rd);
    double mm = st_get_f64(&rd), f0 = st_get_f64(&rd), d0 = st_get_f64(&rd);
    double total = st_get_f64(&rd);
    uint32_t most = (uint32_t)(cfg->more ? cfg->max_replicas : cfg->replicas);
    if (rd.bad)
        return refuse(err, "the state is truncated", -1);
    if (R < (uint32_t)cfg->replicas || R > most || next > R || batches > R)
        return refuse(err, "its replica counts do not fit the job", -1);
    if (!(mm >= 0 && f0 >= 0 && f0 <= 1 && d0 >= 0 && total >= d0 && isfinite(total)))
        return refuse(err, "its counters are out of range", -1);
    rg_status s = rg_run_grow(st, (int)R, err);
    if (s != RG_OK)
        return s;
    st->next_replica = (int)next;
    st->res->batches = (int)batches;
    uint64_t done = 0, cand_done = 0;
    if ((s = load_replicas(st, &rd, scratch, &done, &cand_done, err)) != RG_OK)
        return s;
    if (rd.bad || rd.left != 0)
        return refuse(err, rd.bad ? "the state is truncated" : "bytes follow its end", -1);
    if (done != progress || cand_done != cand)
        return refuse(err, "its counters do not add up to its replicas'", -1);
    st->progress = progress, st->candidates = cand, st->tc_collisions = tc;
    st->max_mean_rel = mm, st->f0 = f0, st->d0 = d0, st->total = total;
    return RG_OK;
}

rg_status rg_run_state_load(run_state *st, const void *buf, size_t len, rg_error *err)
{
    void *scratch = calloc(1, st->ops->system_size);
    rg_status s = scratch ? st->ops->alloc(scratch, st->cfg, err)
                          : rg_fail(err, RG_ENOMEM, "resume", "out of memory for a replica");
    int allocated = s == RG_OK;
    if (s == RG_OK)
        s = load(st, buf, len, scratch, err);
    if (allocated)
        st->ops->free(scratch);
    free(scratch);
    if (s != RG_OK) {
        /* a fresh run's state (the arrays may stay larger: rg_run_grow reallocates) */
        rg_dsmc_result *res = st->res;
        size_t n = (size_t)st->cfg->replicas, S = (size_t)res->samples;
        memset(res->q, 0, n * S * RG_DSMC_NQ * sizeof *res->q);
        memset(res->hist_c, 0, n * bins_c(st) * sizeof *res->hist_c);
        memset(res->hist_w, 0, n * bins_w(st) * sizeof *res->hist_w);
        memset(st->rep, 0, n * sizeof *st->rep);
        res->replicas = st->replicas = st->cfg->replicas;
        res->batches = 0;
        st->next_replica = 0;
    }
    return s;
}
