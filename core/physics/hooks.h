/* hooks.h — how a caller watches, stops, checkpoints and resumes a running computation.
 *
 * progress(ctx, fraction) is called only from the thread that started the computation, with
 * fraction in [0, 1] non-decreasing, at least every ~0.25 s of wall time in every phase of a
 * long run; a nonzero return asks the computation to stop, and it then returns RG_ECANCELLED
 * promptly (well within a second). hooks and progress may be NULL. The wall-time budget of a job
 * (job.h) and the daemon's cancel both arrive through this one hook. Callers write rg_hooks with
 * designated initializers, so members they do not name are NULL / 0. */
#ifndef RG_HOOKS_H
#define RG_HOOKS_H

#include <stddef.h>

typedef struct {
    int (*progress)(void *ctx, double fraction);
    void *ctx;
    /* Checkpoints (simulation kinds; NULL / 0: none). checkpoint_due is polled by the
     * computation's controlling thread right before each progress call; when it returns
     * nonzero the computation brings every replica to a consistent point, serializes its
     * WHOLE state (replicas done with their recorded arrays and histograms, replicas in
     * flight via the engines' state save (core/physics/sim_state.h), the batch/precision
     * position, the counters behind acceptance and progress) and calls checkpoint(ctx, state,
     * len) once, from the controlling thread, then goes on. A nonzero return of checkpoint
     * is ignored by the run (the caller logs it). */
    int (*checkpoint_due)(void *ctx);
    int (*checkpoint)(void *ctx, const void *state, size_t len);
    /* A state an earlier run of the SAME job saved (the caller has already checked the
     * engine version, the parameters and the checksum of its file), or NULL. When the
     * computation cannot use it (wrong format number, inconsistent sizes, another grid…)
     * it calls resume_refused(ctx, why) and starts from zero; never a wrong result. */
    const void *resume;
    size_t resume_len;
    void (*resume_refused)(void *ctx, const char *why);
} rg_hooks;

/* Calls hooks->progress when there is one; returns nonzero when the caller asked to stop. */
static inline int rg_hooks_progress(const rg_hooks *hooks, double fraction)
{
    if (hooks == NULL || hooks->progress == NULL)
        return 0;
    return hooks->progress(hooks->ctx, fraction);
}

/* Whether the caller wants a checkpoint now (0 without the hooks). */
static inline int rg_hooks_checkpoint_due(const rg_hooks *hooks)
{
    return hooks && hooks->checkpoint && hooks->checkpoint_due && hooks->checkpoint_due(hooks->ctx);
}

/* Tells the caller its resume state was not used, and why. */
static inline void rg_hooks_resume_refused(const rg_hooks *hooks, const char *why)
{
    if (hooks && hooks->resume_refused)
        hooks->resume_refused(hooks->ctx, why);
}

#endif
