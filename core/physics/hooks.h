/* hooks.h — how a caller watches and stops a running computation (progress and cancel).
 *
 * progress(ctx, fraction) is called only from the thread that started the computation, with
 * fraction in [0, 1] non-decreasing, at least every ~0.25 s of wall time in every phase of a
 * long run; a nonzero return asks the computation to stop, and it then returns RG_ECANCELLED
 * promptly (well within a second). hooks and progress may be NULL. The wall-time budget of a job
 * (job.h) and the daemon's cancel both arrive through this one hook. */
#ifndef RG_HOOKS_H
#define RG_HOOKS_H

#include <stddef.h>

typedef struct {
    int (*progress)(void *ctx, double fraction);
    void *ctx;
} rg_hooks;

/* Calls hooks->progress when there is one; returns nonzero when the caller asked to stop. */
static inline int rg_hooks_progress(const rg_hooks *hooks, double fraction)
{
    if (hooks == NULL || hooks->progress == NULL)
        return 0;
    return hooks->progress(hooks->ctx, fraction);
}

#endif
