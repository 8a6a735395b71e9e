/* The C runtime's kernels (runtime/ctrlgen/runtime.h) behind external
 * functions, compiled as C99, so that test_c_runtime.cpp can call the very
 * code a C compiler made of them beside the C++ kernels. */
#include "ctrlgen/runtime.h"

#include "runtime_kernels.h"

int c_runtime_version(void) { return CTRLGEN_RUNTIME_C_VERSION; }

#define CTRLGEN_TEST_KERNELS(S, X)                                                                          \
    bool c_all_finite_##X(const S *v, int n, S more) { return ctrlgen_all_finite_##X(v, n, more); }         \
    bool c_limit_##X(S *u, S low, S high) { return ctrlgen_limit_##X(u, low, high); }                       \
    S c_sign_##X(S x) { return ctrlgen_sign_##X(x); }                                                       \
    S c_side_##X(S x) { return ctrlgen_side_##X(x); }                                                       \
    S c_project_##X(S r, S e, S lo, S hi) { return ctrlgen_project_##X(r, e, lo, hi); }                     \
    S c_project_step_##X(S e, S i, S lo, S hi) { return ctrlgen_project_step_##X(e, i, lo, hi); }           \
    S c_saturate_##X(S x, S lo, S hi) { return ctrlgen_saturate_##X(x, lo, hi); }                           \
    void c_hold_step_##X(const S *ad, const S *bd, const S *z, const S *w, int n, int m, S *out) {          \
        ctrlgen_hold_step_##X(ad, bd, z, w, n, m, out);                                                     \
    }                                                                                                       \
    void c_zero_order_hold_##X(const S *a, const S *b, int n, int m, S h, S *ad, S *bd) {                   \
        ctrlgen_zero_order_hold_##X(a, b, n, m, h, ad, bd);                                                 \
    }                                                                                                       \
    /* dx/dt = A x for heun_step, A n x n in the context. */                                                \
    static void linear_rate_##X(const void *context, S t, const S *x, S *dxdt) {                            \
        const struct c_linear_rate_##X *r = (const struct c_linear_rate_##X *)context;                      \
        int i, j;                                                                                           \
        (void)t;                                                                                            \
        for (i = 0; i < r->n; ++i) {                                                                        \
            S sum = (S)0;                                                                                   \
            for (j = 0; j < r->n; ++j) {                                                                    \
                sum += r->a[(i * r->n) + j] * x[j];                                                         \
            }                                                                                               \
            dxdt[i] = sum + r->t_coefficient * t;                                                           \
        }                                                                                                   \
    }                                                                                                       \
    void c_heun_step_##X(const struct c_linear_rate_##X *rate, S t, S *x, S h) {                            \
        ctrlgen_heun_step_##X(linear_rate_##X, rate, t, x, rate->n, h);                                     \
    }

CTRLGEN_TEST_KERNELS(double, d)
CTRLGEN_TEST_KERNELS(float, f)
