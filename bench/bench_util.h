/* bench_util.h — what the bench/ programs share (each is one program; bench/ must not depend on
 * tests/): the monotonic clock, the core clock, and running a job from a printf-style body. */
#ifndef RG_BENCH_UTIL_H
#define RG_BENCH_UTIL_H

#include <gsl/gsl_multifit.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "job.h"
#include "params.h"

static inline double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The core clock in GHz, from a chain of dependent integer adds (one per cycle on current x86
 * cores); NaN elsewhere. Best of three. */
static inline double clock_ghz(void)
{
#if defined(__x86_64__) && defined(__GNUC__)
    double best = 0.0;
    for (int rep = 0; rep < 3; rep++) {
        const long n = 300000000;
        unsigned long x = 0;
        double t0 = now();
        for (long i = 0; i < n; i++)
            __asm__ volatile("add $1, %0" : "+r"(x));
        double ghz = (double)n / (now() - t0) * 1e-9;
        if (ghz > best && x == (unsigned long)n)
            best = ghz;
    }
    return best;
#else
    return NAN;
#endif
}

/* Runs the job whose body the format gives; the document, or NULL with a line saying why. */
static inline json_t *run(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static inline json_t *run(const char *fmt, ...)
{
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    if (rg_params_from_text(text, strlen(text), NULL, &p, &err) != RG_OK ||
        rg_job_run(&p, NULL, &doc, &err) != RG_OK) {
        printf("!! job %s failed: %s (%s)\n", text, err.message, err.field);
        fflush(stdout);
        return NULL;
    }
    return doc;
}

/* A number member (NaN when absent or null), and element i of an array member. */
static inline double num(const json_t *o, const char *k)
{
    const json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static inline double at(const json_t *o, const char *k, size_t i)
{
    const json_t *v = json_array_get(json_object_get(o, k), i);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* Least squares of y on (1, x) or, with quad, (1, x, x²) (GSL's multifit): the coefficients
 * into c, and the residual rms. */
static inline double fit(const double *x, const double *y, int n, int quad, double *c)
{
    int m = quad ? 3 : 2;
    gsl_matrix *X = gsl_matrix_alloc((size_t)n, (size_t)m);
    gsl_vector *Y = gsl_vector_alloc((size_t)n), *C = gsl_vector_alloc((size_t)m);
    gsl_matrix *cov = gsl_matrix_alloc((size_t)m, (size_t)m);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc((size_t)n, (size_t)m);
    double chisq = NAN;
    if (X && Y && C && cov && w) {
        for (int i = 0; i < n; i++) {
            gsl_matrix_set(X, (size_t)i, 0, 1.0);
            gsl_matrix_set(X, (size_t)i, 1, x[i]);
            if (quad)
                gsl_matrix_set(X, (size_t)i, 2, x[i] * x[i]);
            gsl_vector_set(Y, (size_t)i, y[i]);
        }
        if (gsl_multifit_linear(X, Y, C, cov, &chisq, w) != 0)
            chisq = NAN;
        for (int r = 0; r < m; r++)
            c[r] = gsl_vector_get(C, (size_t)r);
    }
    gsl_multifit_linear_free(w);
    gsl_matrix_free(cov), gsl_matrix_free(X);
    gsl_vector_free(C), gsl_vector_free(Y);
    return sqrt(chisq / n);
}

#endif
