/* The C runtime's sine and cosine (runtime/ctrlgen/runtime.h) behind external
 * functions, compiled as C99, for test_trig.cpp. Built three times, each with
 * its own TRIG_C_VARIANT: `plain` as generated C is compiled on the host,
 * `fused` with every multiply-add the compiler may fuse fused
 * (-DCTRLGEN_TRIG_FUSED, -ffp-contract=fast on an FMA unit: what a compiler
 * without __builtin_assoc_barrier makes for a Cortex-M4F), and `libm` with -DCTRLGEN_LIBM_TRIG. The kernels are static
 * inline, so each object has its own copy: the three cannot be merged. */
#include "ctrlgen/runtime.h"

#include "trig_kernels.h"

#define TRIG_C_JOIN(name, variant) name##_##variant
#define TRIG_C_NAME(name, variant) TRIG_C_JOIN(name, variant)

float TRIG_C_NAME(trig_c_sin_f, TRIG_C_VARIANT)(float x) { return ctrlgen_sin_f(x); }
float TRIG_C_NAME(trig_c_cos_f, TRIG_C_VARIANT)(float x) { return ctrlgen_cos_f(x); }
double TRIG_C_NAME(trig_c_sin_d, TRIG_C_VARIANT)(double x) { return ctrlgen_sin_d(x); }
double TRIG_C_NAME(trig_c_cos_d, TRIG_C_VARIANT)(double x) { return ctrlgen_cos_d(x); }
