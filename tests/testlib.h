/* testlib.h — a tiny assertion kit for the ctest programs. Each check prints one line on
 * failure; rg_test_done() prints "N passed, M failed" and gives the exit status: a failure when
 * a check failed, and when no check ran at all. */
#ifndef RG_TESTLIB_H
#define RG_TESTLIB_H

#include <stdio.h>

extern int rg_test_passed, rg_test_failed;

/* Records one check; returns cond so a test can stop early. */
int rg_test_check(int cond, const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

#define CHECK(cond, ...) rg_test_check(!!(cond), __FILE__, __LINE__, __VA_ARGS__)
/* |a - b| <= tol, with the values printed on failure. */
#define CHECK_NEAR(a, b, tol, what)                                                                \
    rg_test_check(fabs((double)(a) - (double)(b)) <= (double)(tol), __FILE__, __LINE__,            \
                  "%s: %.17g vs %.17g (|diff| %.3g > tol %.3g)", (what), (double)(a), (double)(b), \
                  fabs((double)(a) - (double)(b)), (double)(tol))

int rg_test_done(void);

/* ---- helpers the physics tests share (testlib.c) */
#include <jansson.h>

#include "params.h"
#include "rng.h"

/* Parses and runs one job (a failed check when it cannot); the document or NULL. */
json_t *rg_test_run_job(const char *text);

/* Parses a job's text into *p with the default limits; 1 when it parses (a failed check naming
 * the text and the error when not). */
int rg_test_parse_job(const char *text, rg_params *p);

/* One standard normal deviate (polar method, the second deviate dropped). */
double rg_test_gauss(rg_rng *r);

/* The estimator tests' sample: n particles of a two-temperature Maxwellian with a drift, T_t = 2,
 * T_r = 0.5 (θ = 1/4), u = (3, 0, −1), from seed 2024 (v, w: 3n each, packed xyz). */
void rg_test_drifting_sample(double *v, double *w, size_t n, double kappa);

/* The whole file at path (malloc'd, *len bytes); NULL (*len = 0) when it cannot be read whole
 * or is empty. */
unsigned char *rg_test_slurp(const char *path, size_t *len);

/* The exit status of a test that cannot run here (ctest's SKIP_RETURN_CODE, shown "Skipped"). */
#define RG_TEST_SKIP 77
/* Prints "SKIP: why" and returns RG_TEST_SKIP, for `return rg_test_skip("...");` in main. */
int rg_test_skip(const char *why);

#endif
