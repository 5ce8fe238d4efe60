/* rg_error.c — see rg_error.h. */
#include "rg_error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

rg_status rg_fail(rg_error *err, rg_status code, const char *field, const char *fmt, ...)
{
    if (err == NULL)
        return code;
    err->code = code;
    snprintf(err->field, sizeof err->field, "%s", field ? field : "");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    return code;
}

void rg_error_clear(rg_error *err)
{
    if (err == NULL)
        return;
    err->code = RG_OK;
    err->field[0] = '\0';
    err->message[0] = '\0';
}

const char *rg_status_name(rg_status code)
{
    switch (code) {
    case RG_OK: return "ok";
    case RG_EINVAL: return "invalid_parameter";
    case RG_ETOOBIG: return "too_big";
    case RG_ENOMEM: return "out_of_memory";
    case RG_ENOROOT: return "no_stationary_root";
    case RG_ENUMERIC: return "numerical_failure";
    case RG_ECANCELLED: return "cancelled";
    case RG_EINTERNAL: return "internal_error";
    }
    return "unknown";
}
