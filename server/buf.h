/* buf.h — a growable byte buffer with a mandatory maximum (after curl's dynbuf).
 *
 * Request bodies are accumulated here. Passing the maximum frees the contents and marks the
 * buffer as over its limit, so the 413 comes from the buffer rather than from checks spread
 * over the routes. */
#ifndef RG_BUF_H
#define RG_BUF_H

#include <stddef.h>

typedef struct {
    char *data;   /* NUL-terminated contents (NULL while empty) */
    size_t len;   /* bytes held, without the NUL */
    size_t cap;   /* bytes allocated */
    size_t max;   /* the limit: len never exceeds it */
    int overflow; /* 1 once an append went past max (contents freed, further appends refused) */
} rg_buf;

#define RG_BUF_OK 0
#define RG_BUF_TOO_BIG (-1)
#define RG_BUF_NOMEM (-2)

void rg_buf_init(rg_buf *b, size_t max);

/* Appends n bytes. Returns RG_BUF_OK, RG_BUF_TOO_BIG (the buffer is then freed and stays in
 * overflow) or RG_BUF_NOMEM. */
int rg_buf_add(rg_buf *b, const void *data, size_t n);

void rg_buf_free(rg_buf *b);

#endif
