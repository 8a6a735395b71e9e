/* The C runtime's kernels as external functions (runtime_kernels.c), for C
 * and C++ callers alike. */
#ifndef CTRLGEN_TEST_RUNTIME_KERNELS_H
#define CTRLGEN_TEST_RUNTIME_KERNELS_H

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

int c_runtime_version(void);

/* dx/dt = A x + t_coefficient * t, A n x n row-major (heun_step's test rate). */
struct c_linear_rate_d {
    int n;
    double a[16];
    double t_coefficient;
};
struct c_linear_rate_f {
    int n;
    float a[16];
    float t_coefficient;
};

#define CTRLGEN_TEST_KERNEL_DECLARATIONS(S, X)                                              \
    bool c_all_finite_##X(const S *v, int n, S more);                                       \
    bool c_limit_##X(S *u, S low, S high);                                                  \
    S c_sign_##X(S x);                                                                      \
    S c_side_##X(S x);                                                                      \
    S c_project_##X(S rate, S estimate, S low, S high);                                     \
    S c_project_step_##X(S estimate, S increment, S low, S high);                           \
    S c_saturate_##X(S x, S lo, S hi);                                                      \
    void c_hold_step_##X(const S *ad, const S *bd, const S *z, const S *w, int n, int m, S *out); \
    void c_zero_order_hold_##X(const S *a, const S *b, int n, int m, S h, S *ad, S *bd);    \
    void c_heun_step_##X(const struct c_linear_rate_##X *rate, S t, S *x, S h);

CTRLGEN_TEST_KERNEL_DECLARATIONS(double, d)
CTRLGEN_TEST_KERNEL_DECLARATIONS(float, f)

#ifdef __cplusplus
}
#endif

#endif
