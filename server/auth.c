/* auth.c — roles, tokens and SHA-256 (GnuTLS does the hashing and the randomness). See auth.h. */
#include "auth.h"

#include <gnutls/crypto.h>
#include <gnutls/gnutls.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

static const char *const role_names[] = {"reader", "member", "admin"};

const char *rg_role_name(rg_role r)
{
    return r >= RG_ROLE_READER && r <= RG_ROLE_ADMIN ? role_names[r] : "none";
}

rg_role rg_role_from_name(const char *s)
{
    for (int r = RG_ROLE_READER; s && r <= RG_ROLE_ADMIN; r++)
        if (strcmp(s, role_names[r]) == 0)
            return (rg_role)r;
    return RG_ROLE_NONE;
}

const char *rg_role_list(void)
{
    return "reader, member or admin";
}

int rg_user_name_ok(const char *s)
{
    size_t n = s ? strlen(s) : 0;
    if (n == 0 || n > RG_USER_NAME_MAX)
        return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '.' || c == '-'))
            return 0;
    }
    return 1;
}

const char *rg_bearer_token(const char *a, const char **why)
{
    size_t n = a ? strcspn(a, " \t") : 0;
    if (n != 6 || strncasecmp(a, "Bearer", 6) != 0) {
        *why = "the Authorization scheme must be Bearer: send Authorization: Bearer <token>";
        return NULL;
    }
    const char *t = a + n + strspn(a + n, " \t");
    size_t len = strlen(t);
    while (len > 0 && (t[len - 1] == ' ' || t[len - 1] == '\t'))
        len--;
    int hex = len == RG_TOKEN_LEN && strncmp(t, "rg_", 3) == 0;
    for (size_t i = 3; hex && i < len; i++)
        hex = (t[i] >= '0' && t[i] <= '9') || (t[i] >= 'a' && t[i] <= 'f') ||
              (t[i] >= 'A' && t[i] <= 'F');
    if (!hex) { /* (a blank or other byte inside would be hashed and looked up for nothing) */
        *why = "the bearer token is malformed: a token is rg_ and 64 hex digits, as roughgasd "
               "user add or user token printed it";
        return NULL;
    }
    return t;
}

static void to_hex(const unsigned char *b, size_t n, char *out)
{
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < n; i++) {
        out[2 * i] = hex[b[i] >> 4];
        out[2 * i + 1] = hex[b[i] & 15];
    }
    out[2 * n] = '\0';
}

rg_status rg_token_new(char out[RG_TOKEN_LEN + 1])
{
    unsigned char key[32];
    if (gnutls_rnd(GNUTLS_RND_KEY, key, sizeof key) != 0)
        return RG_EINTERNAL;
    memcpy(out, "rg_", 3);
    to_hex(key, sizeof key, out + 3);
    return RG_OK;
}

rg_status rg_sha256_hex(const void *data, size_t len, char out[RG_HASH_HEX])
{
    unsigned char d[32];
    if (gnutls_hash_fast(GNUTLS_DIG_SHA256, data, len, d) != 0)
        return RG_EINTERNAL;
    to_hex(d, sizeof d, out);
    return RG_OK;
}

rg_status rg_hasher_begin(rg_hasher *h)
{
    gnutls_hash_hd_t hd;
    if (gnutls_hash_init(&hd, GNUTLS_DIG_SHA256) != 0) {
        h->h = NULL;
        return RG_ENOMEM;
    }
    h->h = hd;
    return RG_OK;
}

rg_status rg_hasher_add(rg_hasher *h, const void *data, size_t len)
{
    return h->h && gnutls_hash((gnutls_hash_hd_t)h->h, data, len) == 0 ? RG_OK : RG_EINTERNAL;
}

rg_status rg_hasher_end(rg_hasher *h, char out[RG_HASH_HEX])
{
    if (h->h == NULL)
        return RG_EINTERNAL;
    unsigned char d[32];
    gnutls_hash_deinit((gnutls_hash_hd_t)h->h, d);
    h->h = NULL;
    to_hex(d, sizeof d, out);
    return RG_OK;
}
