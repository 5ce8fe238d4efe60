/* fuzz_params.c — libFuzzer over a job body (rg_params_from_text, what POST /v1/jobs reads).
 * A body that parses must key and show itself consistently: its canonical text, and its shown
 * parameters (rg_json_dump_params) read back, give the same canonical text, so resubmitting a
 * job's shown parameters is a cache hit. Any other outcome aborts (a finding). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "params.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    rg_params p;
    rg_error err;
    if (rg_params_from_text((const char *)data, size, NULL, &p, &err) != RG_OK)
        return 0;
    char *canon = rg_params_canonical(&p);
    json_t *shown = rg_params_to_json(&p);
    char *text = shown ? rg_json_dump_params(shown) : NULL;
    if (canon == NULL || text == NULL)
        abort();
    rg_params q;
    if (rg_params_from_text(text, strlen(text), NULL, &q, &err) != RG_OK) {
        fprintf(stderr, "shown parameters do not parse: %s (%s)\n", text, err.message);
        abort();
    }
    char *again = rg_params_canonical(&q);
    if (again == NULL || strcmp(again, canon) != 0) {
        fprintf(stderr, "shown parameters key another job:\n%s\n%s\n", canon, again);
        abort();
    }
    free(again);
    free(text);
    free(canon);
    json_decref(shown);
    return 0;
}
