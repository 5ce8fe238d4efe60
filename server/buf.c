/* buf.c — see buf.h. */
#include "buf.h"

#include <stdlib.h>
#include <string.h>

void rg_buf_init(rg_buf *b, size_t max)
{
    b->data = NULL;
    b->len = b->cap = 0;
    b->max = max;
    b->overflow = 0;
}

int rg_buf_add(rg_buf *b, const void *data, size_t n)
{
    if (b->overflow)
        return RG_BUF_TOO_BIG;
    if (n > b->max - b->len) {
        rg_buf_free(b);
        b->overflow = 1;
        return RG_BUF_TOO_BIG;
    }
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->len + n + 1)
            cap *= 2;
        if (cap > b->max + 1)
            cap = b->max + 1;
        char *d = realloc(b->data, cap);
        if (d == NULL)
            return RG_BUF_NOMEM;
        b->data = d;
        b->cap = cap;
    }
    memcpy(b->data + b->len, data, n);
    b->len += n;
    b->data[b->len] = '\0';
    return RG_BUF_OK;
}

void rg_buf_free(rg_buf *b)
{
    free(b->data);
    b->data = NULL;
    b->len = b->cap = 0;
}
