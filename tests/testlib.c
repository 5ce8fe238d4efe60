/* testlib.c — see testlib.h. */
#include "testlib.h"

#include <math.h>
#include <string.h>

#include "job.h"
#include "params.h"

#include <stdarg.h>

int rg_test_passed, rg_test_failed;

int rg_test_check(int cond, const char *file, int line, const char *fmt, ...)
{
    if (cond) {
        rg_test_passed++;
        return 1;
    }
    rg_test_failed++;
    fprintf(stderr, "FAIL %s:%d: ", file, line);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return 0;
}

int rg_test_done(void)
{
    printf("%d passed, %d failed\n", rg_test_passed, rg_test_failed);
    if (rg_test_passed == 0 && rg_test_failed == 0) {
        /* A test that checks nothing proves nothing (one that cannot run returns rg_test_skip). */
        printf("FAIL: no check ran\n");
        return 1;
    }
    return rg_test_failed ? 1 : 0;
}

int rg_test_skip(const char *why)
{
    printf("SKIP: %s\n", why);
    return RG_TEST_SKIP;
}

json_t *rg_test_run_job(const char *text)
{
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    if (!rg_test_check(rg_params_from_text(text, strlen(text), NULL, &p, &err) == RG_OK,
                       __FILE__, __LINE__, "parse %s: %s", text, err.message))
        return NULL;
    if (!rg_test_check(rg_job_run(&p, NULL, &doc, &err) == RG_OK, __FILE__, __LINE__,
                       "run %s: %s", text, err.message))
        return NULL;
    return doc;
}

double rg_test_gauss(rg_rng *r)
{
    double x, y, s;
    do {
        x = 2 * rg_rng_uniform(r) - 1, y = 2 * rg_rng_uniform(r) - 1, s = x * x + y * y;
    } while (s >= 1 || s == 0);
    return x * sqrt(-2 * log(s) / s);
}

void rg_test_drifting_sample(double *v, double *w, size_t n, double kappa)
{
    rg_rng rng;
    rg_rng_seed(&rng, 2024);
    double I = kappa / 4;
    for (size_t i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            v[3 * i + d] = (d == 0 ? 3.0 : d == 2 ? -1.0 : 0.0) + sqrt(2.0) * rg_test_gauss(&rng);
            w[3 * i + d] = sqrt(0.5 / I) * rg_test_gauss(&rng);
        }
}

unsigned char *rg_test_slurp(const char *path, size_t *len)
{
    *len = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = n > 0 ? malloc((size_t)n) : NULL;
    if (b && fread(b, 1, (size_t)n, f) != (size_t)n) {
        free(b);
        b = NULL;
    }
    fclose(f);
    *len = b ? (size_t)n : 0;
    return b;
}

int rg_test_parse_job(const char *text, rg_params *p)
{
    rg_error err;
    rg_error_clear(&err);
    return CHECK(rg_params_from_text(text, strlen(text), NULL, p, &err) == RG_OK, "parse %s: %s",
                 text, err.message);
}
