/* rg_error.h — the one error type of roughgas, used by every layer.
 *
 * A function that can fail returns an rg_status (RG_OK = 0, failures negative) and fills an
 * rg_error the caller provides: a code, the parameter field it concerns (empty when none) and a
 * human message. The daemon maps the code to an HTTP status through its own table
 * (server/errors.h), without parsing the message. */
#ifndef RG_ERROR_H
#define RG_ERROR_H

/* The codes and their stable names (JSON "code"). X(ID, value, name). The engines' and the job
 * layer's codes: a job that fails with one of them is stored with it. The daemon adds its own
 * (the store's and the API's) and the HTTP status of every code in server/errors.h. */
#define RG_STATUS_MAP(X)                                                                           \
    X(OK, 0, "ok")                                                                                 \
    X(EINVAL, -1, "invalid_parameter")    /* a job parameter is wrong: see field */                \
    X(ETOOBIG, -2, "too_big")             /* a size is over a configured cap */                    \
    X(ENOMEM, -3, "out_of_memory")        /* an allocation failed */                               \
    X(ENOROOT, -4, "no_stationary_root")  /* no physical stationary root was found */              \
    X(ENUMERIC, -5, "numerical_failure")  /* an integrator or solver failed */                     \
    X(ECANCELLED, -6, "cancelled")        /* the caller asked to stop (progress hook) */           \
    X(EINTERNAL, -7, "internal_error")    /* a bug or an impossible state */                       \
    X(ETIMEOUT, -8, "time_limit")         /* the run went past its budget (max_seconds) */

typedef enum {
#define RG_STATUS_ENUM(id, value, name) RG_##id = value,
    RG_STATUS_MAP(RG_STATUS_ENUM)
#undef RG_STATUS_ENUM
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
