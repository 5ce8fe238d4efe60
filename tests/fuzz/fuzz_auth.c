/* fuzz_auth.c — libFuzzer over the Authorization header of a daemon with accounts
 * (rg_authorization, what http.c asks before it hashes a token): the input is the header's value.
 * A token it lets through is exactly "rg_" and 64 hex digits inside the value, after the scheme
 * Bearer in any case, with only blanks around it; the path (public or not) does not change the
 * verdict of a header that is there; a refusal is a 401 naming Authorization. */
#include <ctype.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "verdict_check.h"

static const char *const fields[] = {"Authorization", NULL};

static void check_token(const char *value, const char *t)
{
    int ok = t >= value && t + RG_TOKEN_LEN <= value + strlen(value) &&
             strncasecmp(value, "Bearer", 6) == 0 && strncmp(t, "rg_", 3) == 0;
    for (const char *p = value + 6; ok && p < t; p++)
        ok = *p == ' ' || *p == '\t';
    ok = ok && t > value + 6;
    for (int i = 3; ok && i < RG_TOKEN_LEN; i++)
        ok = isxdigit((unsigned char)t[i]);
    for (const char *p = t + RG_TOKEN_LEN; ok && *p; p++)
        ok = *p == ' ' || *p == '\t';
    if (!ok) {
        fprintf(stderr, "a token let through that is not rg_ and 64 hex digits: \"%s\"\n", value);
        abort();
    }
    char hash[RG_HASH_HEX];
    if (rg_sha256_hex(t, RG_TOKEN_LEN, hash) != RG_OK || strlen(hash) != 64)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *value = malloc(size + 1);
    if (value == NULL)
        return 0;
    memcpy(value, data, size);
    value[size] = '\0'; /* MHD's values are C strings: what a NUL cuts off is not seen */
    const char *tok_api = NULL, *tok_pub = NULL;
    rg_verdict va, vp;
    int api = rg_authorization(value, "/v1/jobs", &tok_api, &va);
    int pub = rg_authorization(value, "/healthz", &tok_pub, &vp);
    if (api != pub || tok_api != tok_pub || (api == 0) != (tok_api != NULL)) {
        fprintf(stderr, "the path changes the verdict of a header: \"%s\"\n", value);
        abort();
    }
    if (api == 0)
        check_token(value, tok_api);
    else if (va.code != RG_EUNAUTH || strcmp(va.message, vp.message) != 0)
        abort();
    else
        check_verdict(&va, fields);
    free(value);
    return 0;
}
