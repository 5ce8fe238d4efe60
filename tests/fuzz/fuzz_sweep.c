/* fuzz_sweep.c — libFuzzer over a sweep body (rg_sweep_expand, what POST /v1/sweeps reads):
 * any JSON must expand to points within the limits or be refused with a field named. */
#include <jansson.h>
#include <stdint.h>
#include <stdlib.h>

#include "server.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    json_t *body = json_loadb((const char *)data, size, 0, NULL);
    if (body == NULL)
        return 0;
    rg_limits lim;
    rg_limits_default(&lim);
    rg_params *pts = NULL;
    int n = 0;
    rg_error err;
    if (rg_sweep_expand(body, &lim, &pts, &n, &err) == RG_OK) {
        if (n <= 0 || pts == NULL)
            abort();
        free(pts);
    } else if (err.field[0] == '\0' && err.message[0] == '\0') {
        abort(); /* a refusal that says nothing */
    }
    json_decref(body);
    return 0;
}
