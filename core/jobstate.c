/* jobstate.c — the job state table: see jobstate.h. */
#include "jobstate.h"

#include <string.h>

#include "buf.h"

static const struct {
    const char *name;
    int final;
} states[RG_NJOBSTATES] = {
#define RG_JOB_STATE_ROW(id, name, final) {name, final},
    RG_JOB_STATE_MAP(RG_JOB_STATE_ROW)
#undef RG_JOB_STATE_ROW
};

const char *rg_job_state_name(rg_job_state s)
{
    return (unsigned)s < RG_NJOBSTATES ? states[s].name : "unknown";
}

int rg_job_state_from_name(const char *name)
{
    for (int s = 0; s < RG_NJOBSTATES; s++)
        if (strcmp(states[s].name, name) == 0)
            return s;
    return -1;
}

int rg_job_state_final(rg_job_state s)
{
    return (unsigned)s < RG_NJOBSTATES && states[s].final;
}

static const char *state_name(int i)
{
    return states[i].name;
}

void rg_job_state_list(char *buf, size_t size)
{
    rg_name_list(buf, size, RG_NJOBSTATES, state_name, NULL);
}
