/* cpu.h — what the CPU can run, checked in one place for every module with a vector path. */
#ifndef RG_CPU_H
#define RG_CPU_H

/* 1 when this CPU has every extension the AVX-512 paths use (F, DQ, VL, BW and BMI1/2), on
 * x86-64 with GCC or Clang; 0 elsewhere. Cheap: it reads what libgcc filled in at start-up. */
int rg_cpu_has_avx512(void);

/* 1 when this CPU has what the AVX2 paths use (AVX2 and BMI1/2; no FMA: the paths keep the
 * scalar code's separate roundings), on x86-64 with GCC or Clang; 0 elsewhere. */
int rg_cpu_has_avx2(void);

#endif
