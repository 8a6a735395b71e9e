/* The C runtime's sine and cosine as external functions (trig_kernels.c), one
 * set per build of that file. */
#ifndef CTRLGEN_TEST_TRIG_KERNELS_H
#define CTRLGEN_TEST_TRIG_KERNELS_H

#ifdef __cplusplus
extern "C" {
#endif

#define CTRLGEN_TEST_TRIG_DECLARATIONS(variant)      \
    float trig_c_sin_f_##variant(float x);           \
    float trig_c_cos_f_##variant(float x);           \
    double trig_c_sin_d_##variant(double x);         \
    double trig_c_cos_d_##variant(double x);

CTRLGEN_TEST_TRIG_DECLARATIONS(plain)
CTRLGEN_TEST_TRIG_DECLARATIONS(fused)
CTRLGEN_TEST_TRIG_DECLARATIONS(libm)

#ifdef __cplusplus
}
#endif

#endif
