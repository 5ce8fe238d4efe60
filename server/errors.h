/* errors.h — the codes only the daemon fails with, and the HTTP status of every code.
 *
 * core/physics/rg_error.h holds the engines' and the job layer's codes (the ones a job can be
 * stored failed with) and knows nothing of HTTP. The store and the API add theirs here, as
 * further values of rg_status below the core's, and RG_HTTP_STATUS_MAP is the one table of the
 * HTTP status a request that fails with a code gets: a row per core code, CORE(ID, http), and a
 * row per daemon code, API(ID, name, http), whose name is its JSON "code". */
#ifndef RG_ERRORS_H
#define RG_ERRORS_H

#include "rg_error.h"

#define RG_EJSON ((rg_status)-9)       /* a request body that is not JSON */
#define RG_EBODY ((rg_status)-10)      /* a request body over the cap */
#define RG_ENOTFOUND ((rg_status)-11)  /* no such id or route */
#define RG_EMETHOD ((rg_status)-12)    /* the route does not take that method */
#define RG_ECONFLICT ((rg_status)-13)  /* the job's state forbids it (cancel a finished job) */
#define RG_ENOTREADY ((rg_status)-14)  /* no result yet: queued or running */
#define RG_ENORESULT ((rg_status)-15)  /* failed or cancelled: it has no result */
#define RG_ESTORE ((rg_status)-16)     /* the database could not answer */
#define RG_ESHUTDOWN ((rg_status)-17)  /* the daemon is stopping */
#define RG_EUNAUTH ((rg_status)-18)    /* no token, or one the daemon does not know */
#define RG_EFORBIDDEN ((rg_status)-19) /* the token's role, Host or Origin does not allow it */
#define RG_EMEDIA ((rg_status)-20)     /* a body that is not application/json */
#define RG_EQUOTA ((rg_status)-21)     /* the user's or the daemon's queue is full */
#define RG_EBADREQ ((rg_status)-22)    /* the request itself (path, query) is malformed */
#define RG_ESTORAGEQUOTA ((rg_status)-23) /* the user's results would take more than --user-storage */
#define RG_EBUSY ((rg_status)-24)      /* the daemon's heavy reads or answer memory are full */

/* A core code is 400 when the request is what is wrong (validation), 409 when it was
 * cancelled, 503 when the machine is short of memory, 500 otherwise. */
#define RG_HTTP_STATUS_MAP(CORE, API)                                                              \
    CORE(OK, 200)                                                                                  \
    CORE(EINVAL, 400)                                                                              \
    CORE(ETOOBIG, 400)                                                                             \
    CORE(ENOMEM, 503)                                                                              \
    CORE(ENOROOT, 500)                                                                             \
    CORE(ENUMERIC, 500)                                                                            \
    CORE(ECANCELLED, 409)                                                                          \
    CORE(EINTERNAL, 500)                                                                           \
    CORE(ETIMEOUT, 500)                                                                            \
    API(EJSON, "malformed_json", 400)                                                              \
    API(EBODY, "payload_too_large", 413)                                                           \
    API(ENOTFOUND, "not_found", 404)                                                               \
    API(EMETHOD, "method_not_allowed", 405)                                                        \
    API(ECONFLICT, "conflict", 409)                                                                \
    API(ENOTREADY, "not_ready", 409)                                                               \
    API(ENORESULT, "no_result", 409)                                                               \
    API(ESTORE, "store_unavailable", 503)                                                          \
    API(ESHUTDOWN, "shutting_down", 503)                                                           \
    API(EUNAUTH, "unauthorized", 401)                                                              \
    API(EFORBIDDEN, "forbidden", 403)                                                              \
    API(EMEDIA, "unsupported_media_type", 415)                                                     \
    API(EQUOTA, "quota_exceeded", 429)                                                             \
    API(ESTORAGEQUOTA, "storage_quota_exceeded", 429)                                              \
    API(EBADREQ, "bad_request", 400)                                                               \
    API(EBUSY, "busy", 503)

/* The JSON "code" of any code, core or daemon ("unknown" for a value that is none). */
const char *rg_code_name(rg_status code);
/* The HTTP status of a request that fails with code (500 for a value that is no code). */
int rg_code_http(rg_status code);

#endif
