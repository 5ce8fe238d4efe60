/* testlib.c — see testlib.h. */
#include "testlib.h"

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
    return rg_test_failed ? 1 : 0;
}

int rg_test_skip(const char *why)
{
    printf("SKIP: %s\n", why);
    return RG_TEST_SKIP;
}
