/* rg_error.h — the one error type of roughgas, used by every layer.
 *
 * A function that can fail returns an rg_status (RG_OK = 0, failures negative) and fills an
 * rg_error the caller provides: a code, the parameter field it concerns (empty when none) and a
 * human message. The HTTP layer maps the code to a status (RG_EINVAL/RG_ETOOBIG → 400 naming
 * err->field) without parsing the message. */
#ifndef RG_ERROR_H
#define RG_ERROR_H

typedef enum {
    RG_OK = 0,
    RG_EINVAL = -1,     /* a job parameter is wrong (type, range, unknown field): see field */
    RG_ETOOBIG = -2,    /* a size is over a configured cap (memory, particles, collisions, …) */
    RG_ENOMEM = -3,     /* an allocation failed */
    RG_ENOROOT = -4,    /* no physical stationary root was found */
    RG_ENUMERIC = -5,   /* an integrator or solver failed */
    RG_ECANCELLED = -6, /* the caller asked to stop (progress hook returned nonzero) */
    RG_EINTERNAL = -7,  /* a bug or an impossible state */
    RG_ETIMEOUT = -8    /* the run went past its wall-time budget (max_seconds) */
} rg_status;

typedef struct {
    rg_status code;
    char field[48];    /* the offending parameter ("alpha", "particles", …), or "" */
    char message[256];
} rg_error;

/* Fills err (when not NULL) and returns code, so that `return rg_fail(err, …);` reads well. */
rg_status rg_fail(rg_error *err, rg_status code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Resets err to RG_OK with empty strings. */
void rg_error_clear(rg_error *err);

/* Makes s valid UTF-8 in place: each byte that does not start a complete, valid sequence
 * becomes '?', and a sequence cut at the end (by truncation) is dropped. Messages echo user
 * input (field names, paths), and JSON text must be valid UTF-8. */
void rg_utf8_sanitize(char *s);

/* A stable lowercase name for a code ("invalid_parameter", "too_big", …), for JSON errors. */
const char *rg_status_name(rg_status code);

#endif
