/* auth.h — accounts of roughgasd: roles, bearer tokens and their hashes.
 *
 * A user has one role. reader: every GET. member: a reader who also submits jobs and sweeps and
 * cancels the jobs they submitted. admin: everything, cancelling anyone's job included. A token
 * is 32 random bytes written as "rg_" + 64 hex digits; the store keeps only its SHA-256, so a
 * stolen database does not give a working token. */
#ifndef RG_AUTH_H
#define RG_AUTH_H

#include <stddef.h>
#include <stdint.h>

#include "rg_error.h"

typedef enum { RG_ROLE_NONE = -1, RG_ROLE_READER = 0, RG_ROLE_MEMBER = 1, RG_ROLE_ADMIN = 2 } rg_role;

#define RG_TOKEN_LEN 67 /* "rg_" + 64 hex digits */
#define RG_HASH_HEX 65  /* 64 hex digits + NUL */
#define RG_USER_NAME_MAX 64

/* Who a request is: a user of the store, or nobody (id 0) when the daemon has no accounts. */
typedef struct {
    int64_t id;
    rg_role role;
    char name[RG_USER_NAME_MAX + 1];
} rg_user;

const char *rg_role_name(rg_role r);
/* The role of a name ("reader", "member", "admin"), RG_ROLE_NONE for anything else. */
rg_role rg_role_from_name(const char *s);
/* "reader, member or admin", for messages. */
const char *rg_role_list(void);
/* Whether s is a valid user name: 1 to 64 of [A-Za-z0-9_.-]. */
int rg_user_name_ok(const char *s);

/* The token of an Authorization header's value: its scheme is "Bearer" in any case (HTTP's
 * schemes are case-insensitive), one or more spaces, then the token. NULL when it is not, with
 * *why saying whether the scheme or the token is wrong. */
const char *rg_bearer_token(const char *authorization, const char **why);

/* A new random token into out[RG_TOKEN_LEN + 1]. */
rg_status rg_token_new(char out[RG_TOKEN_LEN + 1]);
/* The hex SHA-256 of data into out[RG_HASH_HEX]. */
rg_status rg_sha256_hex(const void *data, size_t len, char out[RG_HASH_HEX]);

/* SHA-256 over several pieces (the sweep key): begin, add as often as needed, end. */
typedef struct { void *h; } rg_hasher;
rg_status rg_hasher_begin(rg_hasher *h);
rg_status rg_hasher_add(rg_hasher *h, const void *data, size_t len);
rg_status rg_hasher_end(rg_hasher *h, char out[RG_HASH_HEX]);

#endif
