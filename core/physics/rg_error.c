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
    rg_utf8_sanitize(err->field);
    rg_utf8_sanitize(err->message);
    return code;
}

/* Length of the valid UTF-8 sequence at s (1-4), 0 when it is invalid or cut short. */
static int utf8_seq(const unsigned char *s)
{
    unsigned c = s[0];
    int n;
    unsigned min;
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF)
        n = 2, min = 0x80;
    else if (c >= 0xE0 && c <= 0xEF)
        n = 3, min = 0x800;
    else if (c >= 0xF0 && c <= 0xF4)
        n = 4, min = 0x10000;
    else
        return 0;
    unsigned cp = c & (0x3F >> (n - 1));
    for (int i = 1; i < n; i++) {
        if ((s[i] & 0xC0) != 0x80) /* also stops at the terminating NUL */
            return 0;
        cp = (cp << 6) | (s[i] & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
        return 0;
    return n;
}

void rg_utf8_sanitize(char *s)
{
    unsigned char *p = (unsigned char *)s;
    while (*p) {
        int n = utf8_seq(p);
        if (n > 0) {
            p += n;
            continue;
        }
        /* A lead byte whose sequence runs into the end of the string was cut: drop it. */
        size_t rest = strlen((char *)p);
        if (*p >= 0xC2 && *p <= 0xF4 && rest < 4) {
            int cut = 1;
            for (size_t i = 1; i < rest; i++)
                cut &= (p[i] & 0xC0) == 0x80;
            if (cut) {
                *p = '\0';
                return;
            }
        }
        *p++ = '?';
    }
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
#define RG_STATUS_NAME(id, value, name)                                                            \
    case RG_##id:                                                                                  \
        return name;
        RG_STATUS_MAP(RG_STATUS_NAME)
#undef RG_STATUS_NAME
    }
    return "unknown";
}
