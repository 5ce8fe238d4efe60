/* verdict_check.h — what every refusal of http_parse.c must be (fuzz_head, fuzz_auth,
 * fuzz_query): a 4xx of the errors table, a field named (one of the names the caller allows, when
 * it gives them), a message, and an answer that is valid JSON (the message echoes request bytes)
 * with that code's name and that field. Anything else aborts: a finding. */
#ifndef RG_FUZZ_VERDICT_CHECK_H
#define RG_FUZZ_VERDICT_CHECK_H

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "errors.h"

static inline void check_verdict(const rg_verdict *v, const char *const *fields)
{
    int http = rg_code_http(v->code);
    if (v->field == NULL || v->field[0] == '\0' || v->message[0] == '\0' || http < 400 ||
        http > 499) {
        fprintf(stderr, "a refusal that is no 4xx naming a field: %d %s \"%s\"\n", http,
                v->field ? v->field : "(null)", v->message);
        abort();
    }
    int known = fields == NULL;
    for (int i = 0; fields && fields[i]; i++)
        known |= strcmp(v->field, fields[i]) == 0;
    if (!known) {
        fprintf(stderr, "a refusal names the field \"%s\", not one the request has\n", v->field);
        abort();
    }
    rg_reply rp = {0};
    rg_reply_verdict(&rp, v);
    json_t *j = rp.body ? json_loads(rp.body, 0, NULL) : NULL;
    const char *code = json_string_value(json_object_get(json_object_get(j, "error"), "code"));
    const char *field = json_string_value(json_object_get(json_object_get(j, "error"), "field"));
    if (rp.status != http || code == NULL || strcmp(code, rg_code_name(v->code)) != 0 ||
        field == NULL || strcmp(field, v->field) != 0) {
        fprintf(stderr, "the answer of a refusal is not its error: %d %s\n", rp.status,
                rp.body ? rp.body : "(none)");
        abort();
    }
    json_decref(j);
    free(rp.body);
}

#endif
