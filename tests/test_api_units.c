/* test_api_units.c — the daemon's pieces without a daemon: the capped body buffer (the one
 * place a 413 comes from) and the sweep expansion (grid, rounding that lets overlapping sweeps
 * meet in the cache, errors naming the field). Sweep cases are rows of a table. */
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "buf.h"
#include "server.h"
#include "testlib.h"

static void t_buf(void)
{
    rg_buf b;
    rg_buf_init(&b, 10);
    CHECK(rg_buf_add(&b, "hello", 5) == RG_OK && b.len == 5 && !strcmp(b.data, "hello"),
          "append under the cap");
    CHECK(rg_buf_add(&b, "world", 5) == RG_OK && b.len == 10 && !strcmp(b.data, "helloworld"),
          "append up to exactly the cap");
    CHECK(rg_buf_add(&b, "!", 1) == RG_ETOOBIG, "one byte past the cap is refused");
    CHECK(b.overflow && b.data == NULL && b.len == 0, "and the buffer freed itself");
    CHECK(rg_buf_add(&b, "", 0) == RG_ETOOBIG, "it stays over its limit");
    rg_buf_free(&b);

    rg_buf_init(&b, 1024 * 1024);
    char chunk[4096];
    memset(chunk, 'x', sizeof chunk);
    int rc = RG_OK, n = 0;
    while (rc == RG_OK && n < 1000) {
        rc = rg_buf_add(&b, chunk, sizeof chunk);
        n++;
    }
    CHECK(rc == RG_ETOOBIG && n == 257, "a 1 MiB cap takes 256 chunks of 4 KiB and refuses the 257th (%d)", n);
    rg_buf_free(&b);
}

typedef struct {
    const char *body;
    int points;        /* expected number of points, or -1 for an error */
    const char *field; /* expected error field */
} sweep_case;

static const sweep_case sweeps[] = {
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0}", 1, ""},
    {"{\"kind\":\"theory\",\"alpha\":[0.7,0.9],\"beta\":{\"from\":-1,\"to\":1,\"step\":0.05}}", 82, ""},
    {"{\"kind\":\"theory\",\"alpha\":[0.7,0.9],\"beta\":{\"from\":0,\"to\":1,\"step\":0.05}}", 42, ""},
    {"{\"kind\":\"theory\",\"alpha\":{\"from\":0.1,\"to\":0.3,\"step\":0.1},\"beta\":[0,1]}", 6, ""},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":[0,0.5],\"particles\":2000}", 2, ""},
    {"{\"kind\":\"theory\",\"alpha\":0.9}", -1, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":[],\"beta\":0}", -1, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":[0.9,null],\"beta\":0}", -1, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":0,\"to\":1,\"step\":-0.1}}", -1, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":0,\"to\":1,\"step\":0.1,\"x\":1}}", -1, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":{\"from\":0,\"to\":1,\"step\":1e-6}}", -1, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":{\"from\":0,\"to\":1,\"step\":0.001},\"beta\":{\"from\":-1,\"to\":1,\"step\":0.01}}", -1, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":[0.9,1.1],\"beta\":0}", -1, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":-1}", -1, "kappa"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"particles\":5}", -1, "particles"},
    {"{\"kind\":\"nope\",\"alpha\":0.9,\"beta\":0}", -1, "kind"},
};

static void t_sweep_table(void)
{
    for (size_t i = 0; i < sizeof sweeps / sizeof sweeps[0]; i++) {
        json_t *body = json_loads(sweeps[i].body, 0, NULL);
        rg_params *pts = NULL;
        int n = -1;
        rg_error err;
        rg_error_clear(&err);
        rg_status s = rg_sweep_expand(body, NULL, &pts, &n, &err);
        if (sweeps[i].points >= 0)
            CHECK(s == RG_OK && n == sweeps[i].points, "sweep %zu: %d points, expected %d (%s)", i, n,
                  sweeps[i].points, err.message);
        else
            CHECK(s != RG_OK && !strcmp(err.field, sweeps[i].field) && pts == NULL,
                  "sweep %zu: refused naming \"%s\" (got %d, \"%s\": %s)", i, sweeps[i].field, s,
                  err.field, err.message);
        free(pts);
        json_decref(body);
    }
}

static void t_sweep_grid(void)
{
    json_t *body = json_loads("{\"kind\":\"theory\",\"alpha\":[0.7,0.9],\"beta\":{\"from\":-1,"
                              "\"to\":1,\"step\":0.05}}", 0, NULL);
    rg_params *p;
    int n;
    rg_error err;
    CHECK(rg_sweep_expand(body, NULL, &p, &n, &err) == RG_OK && n == 82, "2 x 41 grid");
    /* alpha-major; range points are the doubles of their decimals (cache keys meet). */
    CHECK(p[0].alpha == 0.7 && p[0].beta == -1.0 && p[40].beta == 1.0 && p[41].alpha == 0.9,
          "alpha-major order, end points exact");
    CHECK(p[29].beta == 0.45 && p[26].beta == 0.3 && p[20].beta == 0.0 && !signbit(p[20].beta),
          "-1 + 29 x 0.05 is 0.45, -1 + 26 x 0.05 is 0.3, the middle is +0 (%.17g %.17g %.17g)",
          p[29].beta, p[26].beta, p[20].beta);
    free(p);
    json_decref(body);
}

int main(void)
{
    t_buf();
    t_sweep_table();
    t_sweep_grid();
    return rg_test_done();
}
