/* jobstate.c — the job state table: see jobstate.h. */
#include "jobstate.h"

#include <stdio.h>
#include <string.h>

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

void rg_job_state_list(char *buf, size_t size)
{
    size_t len = 0;
    buf[0] = '\0';
    for (int s = 0; s < RG_NJOBSTATES && len < size; s++) {
        int n = snprintf(buf + len, size - len, "%s%s", s == 0 ? "" : s + 1 < RG_NJOBSTATES ? ", " : " or ",
                         states[s].name);
        if (n < 0)
            break;
        len += (size_t)n;
    }
}
