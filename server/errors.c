/* errors.c — see errors.h. */
#include "errors.h"

#define RG_NO_CORE(id, http)
#define RG_NO_API(id, name, http)

const char *rg_code_name(rg_status code)
{
    switch ((int)code) { /* a code in two rows would be a duplicate case: it does not compile */
#define RG_API_NAME(id, name, http)                                                                \
    case RG_##id:                                                                                  \
        return name;
        RG_HTTP_STATUS_MAP(RG_NO_CORE, RG_API_NAME)
#undef RG_API_NAME
    }
    return rg_status_name(code);
}

int rg_code_http(rg_status code)
{
    switch (code) { /* -Wswitch: a core code without a row does not compile */
#define RG_CORE_HTTP(id, http)                                                                     \
    case RG_##id:                                                                                  \
        return http;
        RG_HTTP_STATUS_MAP(RG_CORE_HTTP, RG_NO_API)
#undef RG_CORE_HTTP
    }
    switch ((int)code) {
#define RG_API_HTTP(id, name, http)                                                                \
    case RG_##id:                                                                                  \
        return http;
        RG_HTTP_STATUS_MAP(RG_NO_CORE, RG_API_HTTP)
#undef RG_API_HTTP
    }
    return 500;
}
