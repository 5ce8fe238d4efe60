/* jobstate.h — the states of a job, in one table: queued → running → succeeded | failed |
 * cancelled (a failed or cancelled job can be queued again by submitting it again). The store's
 * column, the API's status filter, the metrics and the client read it. */
#ifndef RG_JOBSTATE_H
#define RG_JOBSTATE_H

#include <stddef.h>

/* X(ID, name, final) */
#define RG_JOB_STATE_MAP(X)                                                                        \
    X(QUEUED, "queued", 0)                                                                         \
    X(RUNNING, "running", 0)                                                                       \
    X(SUCCEEDED, "succeeded", 1)                                                                   \
    X(FAILED, "failed", 1)                                                                         \
    X(CANCELLED, "cancelled", 1)

typedef enum {
#define RG_JOB_STATE_ENUM(id, name, final) RG_JOB_##id,
    RG_JOB_STATE_MAP(RG_JOB_STATE_ENUM)
#undef RG_JOB_STATE_ENUM
        RG_NJOBSTATES
} rg_job_state;

/* "queued", …; "unknown" for a value that is no state. */
const char *rg_job_state_name(rg_job_state s);
/* The state of a name, or -1. */
int rg_job_state_from_name(const char *name);
/* 1 for the states a job ends in (succeeded, failed, cancelled). */
int rg_job_state_final(rg_job_state s);
/* "queued, running, succeeded, failed or cancelled" into buf (for messages). */
void rg_job_state_list(char *buf, size_t size);

#endif
