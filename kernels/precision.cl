/* lfcl precision header: real_t and the fp64 pragma.  -D REAL=float|double (-D USE_FP64 with double). */
#ifndef LFCL_PRECISION_CL
#define LFCL_PRECISION_CL

#ifndef REAL
#error "REAL must be defined by the host (lfcl/programs.py)"
#endif

#if defined(USE_FP64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif

typedef REAL real_t;

#endif
