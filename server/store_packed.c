/* store_packed.c — a theory result stored packed, and any stored result read back as its text.
 *
 * A theory document is ~36 KB of JSON, 80 % of it numbers that the curves and distributions
 * rows held a second time. Packed, the results row holds the document's "skeleton" (the
 * document with each curve array replaced by its length and the distributions by null) and a
 * blob of the curves' doubles, exact (IEEE-754, little-endian); the distributions are rebuilt
 * from the stationary a20 and a02 (rg_theory_distributions, the function the engine itself
 * uses), which the blob keeps at full precision. The text read back is byte for byte the
 * document's rg_json_dump. A document that does not have exactly that shape is stored whole.
 *
 * Blob: "RGT1", a20, a02, then the curves' values in the skeleton's order (null: a NaN). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "store_internal.h"

static const char magic[4] = {'R', 'G', 'T', '1'};
#define HEAD_BYTES (sizeof magic + 16)

static void put_f64(unsigned char *p, double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(u >> (8 * i));
}

static double get_f64(const unsigned char *p)
{
    uint64_t u = 0;
    for (int i = 0; i < 8; i++)
        u |= (uint64_t)p[i] << (8 * i);
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* The number of curve values, or -1 when a curve is not an array of reals and nulls. */
static long curve_values(const json_t *curves)
{
    long total = 0;
    const char *k;
    json_t *a;
    json_object_foreach((json_t *)curves, k, a) {
        size_t i;
        json_t *x;
        if (!json_is_array(a))
            return -1;
        json_array_foreach(a, i, x)
            if (!json_is_real(x) && !json_is_null(x))
                return -1;
        total += (long)json_array_size(a);
    }
    return total;
}

rg_status store_theory_pack(const json_t *doc, char **skeleton, rg_packed *out)
{
    *skeleton = NULL;
    out->bytes = NULL;
    out->len = 0;
    const json_t *kind = json_object_get(doc, "kind"), *curves = json_object_get(doc, "curves"),
                 *dist = json_object_get(doc, "distributions"),
                 *st = json_object_get(doc, "stationary");
    const json_t *a20 = json_object_get(st, "a20"), *a02 = json_object_get(st, "a02");
    if (!json_is_string(kind) || strcmp(json_string_value(kind), rg_kind_name(RG_KIND_THEORY)) ||
        !json_is_object(curves) || !json_is_object(dist) || !json_is_real(a20) ||
        !json_is_real(a02))
        return RG_EINVAL;
    long nvals = curve_values(curves);
    if (nvals < 0)
        return RG_EINVAL;
    /* Only when the rebuilt distributions are these, number for number. */
    json_t *again = rg_theory_distributions(json_real_value(a20), json_real_value(a02));
    int same = again && json_equal(again, (json_t *)dist);
    json_decref(again);
    if (!same)
        return RG_EINVAL;
    json_t *skel = json_copy((json_t *)doc), *lengths = json_object();
    unsigned char *bytes = malloc(HEAD_BYTES + 8 * (size_t)nvals);
    int bad = skel == NULL || lengths == NULL || bytes == NULL;
    unsigned char *p = bytes;
    if (!bad) {
        memcpy(p, magic, sizeof magic);
        put_f64(p + 4, json_real_value(a20));
        put_f64(p + 12, json_real_value(a02));
        p += HEAD_BYTES;
    }
    const char *k;
    json_t *a;
    json_object_foreach((json_t *)curves, k, a) {
        if (bad)
            break;
        size_t i;
        json_t *x;
        json_array_foreach(a, i, x) {
            put_f64(p, json_is_real(x) ? json_real_value(x) : NAN);
            p += 8;
        }
        bad |= json_object_set_new(lengths, k, json_integer((json_int_t)json_array_size(a)));
    }
    /* (set in place: the members keep their order; set_new takes lengths either way) */
    if (bad)
        json_decref(lengths);
    else
        bad = json_object_set_new(skel, "curves", lengths) ||
              json_object_set_new(skel, "distributions", json_null());
    char *text = bad ? NULL : rg_json_dump(skel);
    json_decref(skel);
    if (text == NULL) {
        free(bytes);
        return RG_ENOMEM;
    }
    *skeleton = text;
    out->bytes = bytes;
    out->len = HEAD_BYTES + 8 * (size_t)nvals;
    return RG_OK;
}

json_t *store_theory_unpack(const char *skeleton, const void *blob, size_t len)
{
    const unsigned char *p = blob, *end = p + len;
    if (len < HEAD_BYTES || memcmp(p, magic, sizeof magic) != 0)
        return NULL;
    json_t *doc = json_loads(skeleton, 0, NULL);
    json_t *curves = json_object_get(doc, "curves");
    json_t *dist = rg_theory_distributions(get_f64(p + 4), get_f64(p + 12));
    p += HEAD_BYTES;
    int bad = !json_is_object(curves) || dist == NULL ||
              json_object_set_new(doc, "distributions", dist);
    dist = NULL;
    const char *k;
    json_t *n;
    json_object_foreach(curves, k, n) {
        json_int_t m = json_integer_value(n);
        if (bad || !json_is_integer(n) || m < 0 || (end - p) / 8 < m) {
            bad = 1;
            break;
        }
        json_t *a = json_array();
        for (json_int_t i = 0; a && i < m; i++, p += 8) {
            double x = get_f64(p);
            if (json_array_append_new(a, isnan(x) ? json_null() : json_real(x))) {
                json_decref(a);
                a = NULL;
            }
        }
        bad |= a == NULL || json_object_set_new(curves, k, a);
    }
    if (bad || p != end) {
        json_decref(doc);
        return NULL;
    }
    return doc;
}

char *store_result_text(sqlite3_stmt *s, int doc_col, int packed_col)
{
    if (sqlite3_column_type(s, packed_col) == SQLITE_NULL)
        return strdup(store_col_text(s, doc_col));
    const void *blob = sqlite3_column_blob(s, packed_col);
    json_t *doc = store_theory_unpack(store_col_text(s, doc_col), blob,
                                      (size_t)sqlite3_column_bytes(s, packed_col));
    char *text = doc ? rg_json_dump(doc) : NULL;
    if (text == NULL)
        rg_log("store: a packed result could not be read back");
    json_decref(doc);
    return text;
}
