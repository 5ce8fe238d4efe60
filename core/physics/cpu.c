/* cpu.c — see cpu.h. */
#include "cpu.h"

int rg_cpu_has_avx512(void)
{
#if defined(__x86_64__) && defined(__GNUC__)
    /* (libgcc's constructor has filled in the CPU model before main: no __builtin_cpu_init,
     * which would write it again from every worker thread) */
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
#else
    return 0;
#endif
}

int rg_cpu_has_avx2(void)
{
#if defined(__x86_64__) && defined(__GNUC__)
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi") &&
           __builtin_cpu_supports("bmi2");
#else
    return 0;
#endif
}
