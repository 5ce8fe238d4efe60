/* test_golden.c — result documents of a fixed list of theory, DSMC and MD jobs against stored
 * copies.
 *
 * tests/golden/jobs.jsonl holds one job per line; tests/golden/NN.json the document that job
 * gave when the file was written (reals with 17 significant digits, so every bit is kept). A
 * change that is meant to leave the numbers alone (a restructuring, an exact rescaling) must
 * leave every value in these files equal bit for bit. New keys in today's document are allowed
 * (a document may grow); a key that is gone or a value that differs fails. Timings, the thread
 * count and the engine version are not compared. NN.dump holds the same document as every layer
 * serializes it (rg_json_dump, less timings and thread count): it must match byte for byte, so a
 * change of key order or formatting shows too (rewrite both when a document is meant to grow).
 * A job runs with its own "threads" (2 when it has none); consecutive jobs that differ only in
 * "threads" must give the same document byte for byte (less params.threads). One MD job runs
 * long enough for its velocities to be rescaled by a power of two (T_t below 2^-40, md_system.c).
 *
 *   build/test_golden --write   rewrites the stored copies (only when numbers are meant to change,
 *                               saying why in the commit). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "job.h"
#include "params.h"
#include "testlib.h"

#ifndef RG_SOURCE_DIR
#error "RG_SOURCE_DIR must name the source tree"
#endif

static const char *const volatile_keys[] = {"wall_seconds", "collisions_per_second",
                                            "threads_used", "engine_version"};

static int is_volatile(const char *key)
{
    for (size_t i = 0; i < sizeof volatile_keys / sizeof *volatile_keys; i++)
        if (strcmp(key, volatile_keys[i]) == 0)
            return 1;
    return 0;
}

/* Every value of `want` present and equal in `got` (reals bit for bit); reports the first
 * difference under path. */
static int subset_equal(const json_t *want, const json_t *got, char *path, size_t cap)
{
    if (json_is_object(want)) {
        if (!json_is_object(got))
            return 0;
        size_t len = strlen(path);
        const char *key;
        json_t *w;
        json_object_foreach((json_t *)want, key, w) {
            if (is_volatile(key))
                continue;
            snprintf(path + len, cap - len, ".%s", key);
            if (!subset_equal(w, json_object_get(got, key), path, cap))
                return 0;
            path[len] = '\0';
        }
        return 1;
    }
    if (json_is_array(want)) {
        if (!json_is_array(got) || json_array_size(got) != json_array_size(want))
            return 0;
        size_t len = strlen(path);
        for (size_t i = 0; i < json_array_size(want); i++) {
            snprintf(path + len, cap - len, "[%zu]", i);
            if (!subset_equal(json_array_get(want, i), json_array_get(got, i), path, cap))
                return 0;
            path[len] = '\0';
        }
        return 1;
    }
    if (json_is_number(want)) /* 17 digits read back exactly; an integer equals its real */
        return json_is_number(got) && json_number_value(want) == json_number_value(got);
    return json_equal((json_t *)want, (json_t *)got);
}

/* The document less params.threads and the volatile keys, serialized. */
static char *threadless_text(const json_t *doc)
{
    json_t *c = json_deep_copy(doc);
    if (c == NULL)
        return NULL;
    json_object_del(json_object_get(c, "params"), "threads");
    for (size_t v = 0; v < sizeof volatile_keys / sizeof *volatile_keys; v++)
        json_object_del(c, volatile_keys[v]);
    char *text = rg_json_dump(c);
    json_decref(c);
    return text;
}

/* A job whose cache key equals the previous one's (they differ in threads at most) must give
 * the previous document byte for byte. */
static void same_as_previous(const json_t *doc, int n, char **prev_key, char **prev_text)
{
    rg_params p;
    rg_error err;
    char *text = threadless_text(doc), *key = NULL;
    json_t *params = json_object_get(doc, "params");
    char *ptext = json_dumps(params, JSON_COMPACT);
    if (ptext && rg_params_from_text(ptext, strlen(ptext), NULL, &p, &err) == RG_OK)
        key = rg_params_canonical(&p);
    free(ptext);
    CHECK(text && key, "job %d: cannot serialize its document or key", n);
    if (text && key && *prev_key && strcmp(key, *prev_key) == 0)
        CHECK(strcmp(text, *prev_text) == 0,
              "job %d: another thread count gave another document than job %d", n, n - 1);
    free(*prev_key), free(*prev_text);
    *prev_key = key, *prev_text = text;
}

/* 1 when an MD document's ln T_t went below ln 2^-40, where md_system.c rescales the velocities. */
static int passed_rescaling(const json_t *doc)
{
    const char *kind = json_string_value(json_object_get(doc, "kind"));
    const json_t *ln = json_object_get(json_object_get(doc, "curves"), "ln_T_t");
    size_t n = json_array_size(ln);
    return kind && strcmp(kind, "md") == 0 && n > 0 &&
           json_number_value(json_array_get(ln, n - 1)) < -40.0 * log(2.0);
}

static json_t *run_job(const char *line, int lineno)
{
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    if (!CHECK(rg_params_from_text(line, strlen(line), NULL, &p, &err) == RG_OK,
               "job %d does not parse: %s", lineno, err.message))
        return NULL;
    if (strstr(line, "\"threads\"") == NULL)
        p.threads = 2; /* any thread count gives the same bits */
    if (!CHECK(rg_job_run(&p, NULL, &doc, &err) == RG_OK, "job %d failed: %s", lineno,
               err.message))
        return NULL;
    return doc;
}

int main(int argc, char **argv)
{
    int write = argc > 1 && strcmp(argv[argc - 1], "--write") == 0;
    const char *dir = RG_SOURCE_DIR "/tests/golden";
    char path[512];
    snprintf(path, sizeof path, "%s/jobs.jsonl", dir);
    FILE *f = fopen(path, "r");
    if (!CHECK(f != NULL, "cannot open %s", path))
        return rg_test_done();
    char line[4096];
    int n = 0, rescaled = 0;
    char *prev_key = NULL, *prev_text = NULL; /* the previous job's cache key and document */
    while (fgets(line, sizeof line, f)) {
        if (line[0] != '{')
            continue;
        n++;
        json_t *doc = run_job(line, n);
        if (doc == NULL)
            continue;
        same_as_previous(doc, n, &prev_key, &prev_text);
        rescaled |= passed_rescaling(doc);
        /* The document as every layer serializes it, less the volatile keys: byte for byte. */
        for (size_t v = 0; v < sizeof volatile_keys / sizeof *volatile_keys; v++)
            if (strcmp(volatile_keys[v], "engine_version") != 0)
                json_object_del(doc, volatile_keys[v]);
        char *text = rg_json_dump(doc);
        snprintf(path, sizeof path, "%s/%02d.dump", dir, n);
        if (write) {
            FILE *o = fopen(path, "w");
            CHECK(o && text && fputs(text, o) >= 0, "cannot write %s", path);
            if (o)
                fclose(o);
        } else {
            FILE *in = fopen(path, "r");
            char *want = NULL;
            long size = 0;
            if (in && fseek(in, 0, SEEK_END) == 0 && (size = ftell(in)) >= 0 &&
                fseek(in, 0, SEEK_SET) == 0 && (want = malloc((size_t)size + 1)) != NULL &&
                fread(want, 1, (size_t)size, in) == (size_t)size)
                want[size] = '\0';
            else
                free(want), want = NULL;
            if (in)
                fclose(in);
            CHECK(want && text && strcmp(want, text) == 0,
                  "job %d: the serialized document differs from %s byte for byte", n, path);
            free(want);
        }
        free(text);
        snprintf(path, sizeof path, "%s/%02d.json", dir, n);
        if (write) {
            CHECK(json_dump_file(doc, path, JSON_INDENT(1) | JSON_PRESERVE_ORDER |
                                                 JSON_REAL_PRECISION(17)) == 0,
                  "cannot write %s", path);
        } else {
            json_error_t je;
            json_t *want = json_load_file(path, 0, &je);
            char where[256] = "";
            if (CHECK(want != NULL, "cannot read %s: %s", path, je.text))
                CHECK(subset_equal(want, doc, where, sizeof where),
                      "job %d (%s): the document differs from the stored one at %s", n,
                      json_string_value(json_object_get(doc, "kind")),
                      where[0] ? where : "(top)");
            json_decref(want);
        }
        json_decref(doc);
    }
    fclose(f);
    free(prev_key), free(prev_text);
    CHECK(n >= 16, "only %d golden jobs", n);
    CHECK(rescaled, "no golden MD job runs long enough to rescale its velocities");
    return rg_test_done();
}
