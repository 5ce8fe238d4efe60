/* fuzz_route.c — libFuzzer over the router's pure part (routes.c): an input "METHOD URL" (split
 * at the first space) goes through rg_route_public and rg_route_role, which parse the path
 * (segments, ids) the way the dispatch does. A path the router calls public must need no role
 * to read. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *in = malloc(size + 1);
    if (in == NULL)
        return 0;
    memcpy(in, data, size);
    in[size] = '\0';
    char *url = strchr(in, ' ');
    const char *method = "GET";
    if (url) {
        *url++ = '\0';
        method = in;
    } else {
        url = in;
    }
    int pub = rg_route_public(url);
    rg_role role = rg_route_role(method, url);
    if (pub && strcmp(method, "GET") == 0 && role != RG_ROLE_NONE)
        abort();
    free(in);
    return 0;
}
