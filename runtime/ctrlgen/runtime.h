/* ctrlgen runtime, the C99 twin of runtime.hpp: the kernels generated C code
 * calls, as static inline functions in a double (`_d`) and a float (`_f`)
 * form. No heap, no variable-length arrays, no recursion. Each kernel does
 * the floating-point operations of its C++ template in the same order, so
 * its results are bit for bit the C++ kernel's (tests/c99/ links both and
 * compares them at random inputs).
 *
 * A vector is an array of scalars with its length beside it; an R x C matrix
 * an array of R * C scalars, row-major (entry (r, c) at r * C + c), as
 * ctrlgen::Matrix stores it. Generated code passes constant sizes, so an
 * inlined kernel's loops have known bounds.
 *
 * IEEE arithmetic is assumed, as by the C++ runtime: -ffast-math or
 * -ffinite-math-only let the compiler assume the answer of all_finite.
 *
 * The float kernels are the double ones with float types, `f` literals and
 * fabsf, nothing else (test_c_runtime checks the two halves agree so).
 */
#ifndef CTRLGEN_RUNTIME_H
#define CTRLGEN_RUNTIME_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

/* The kernels' behaviour version: the C++ runtime's CTRLGEN_RUNTIME_VERSION
 * this twin follows (the two change together; a test checks they agree). */
#define CTRLGEN_RUNTIME_C_VERSION 6

/* The specifier of every generated C function's definition: `inline`, and
 * for GCC and Clang always inlined, so that within a translation unit that
 * holds a law's .c file the compiler inlines its functions into each other
 * and into the caller (step() and control() into the control loop), as it
 * inlines the C++ header's inline functions; without it GCC keeps most of
 * a law's functions as calls (an external function's body is emitted
 * anyway, which its heuristics weigh against inlining): up to 1.3 times the
 * C++ law's cycles on a Cortex-M4F (docs/c99-backend.md). Each definition
 * stays an external one, called as any other from other files: the header
 * declares it without `inline` (C99 6.7.4). MISRA C:2012 rule 8.10 asks an
 * inline function to be static and rule 1.2 no language extension: define
 * CTRLGEN_C_INLINE empty (-DCTRLGEN_C_INLINE=) for code held to them, at the
 * cost of those calls. */
#ifndef CTRLGEN_C_INLINE
#if defined(__GNUC__)
#define CTRLGEN_C_INLINE inline __attribute__((always_inline))
#else
#define CTRLGEN_C_INLINE inline
#endif
#endif

/* The most states (and inputs) zero_order_hold and heun_step take: their
 * scratch is fixed arrays of this size (squared) on the stack. Define it
 * before including this header to change it. */
#ifndef CTRLGEN_MAX_STATES
#define CTRLGEN_MAX_STATES 8
#endif

/* ------------------------------------------------------- sine, cosine */

/* Sine and cosine of bounded cost, ctrlgen::sin and ctrlgen::cos of the C++
 * runtime (runtime.hpp says why and how; docs/performance.md, "A sine and
 * cosine of bounded cost"): in float, for |x| <= CTRLGEN_TRIG_REDUCED_LIMIT,
 * a reduction by pi/2 in three parts and minimax polynomials on
 * [-pi/4, pi/4], the same operations in the same order as the C++ kernels
 * (bit for bit their results, and at most 0.97 ulp from the true value:
 * test_trig checks both); beyond it, and for NaN and infinity, sinf and
 * cosf. The double ones are sin and cos. -DCTRLGEN_LIBM_TRIG makes every
 * call the C library's. */
#define CTRLGEN_TRIG_REDUCED_LIMIT 256.0f

/* Always inlined (GCC, Clang), so that where a law takes the sine and the
 * cosine of one angle the compiler computes the reduction and both
 * polynomials once for the two (each call computes both, branch-free; the
 * quadrant picks). Static: an unused one is no warning, and not an external
 * function (the MISRA build's empty CTRLGEN_C_INLINE does not apply here). */
#if defined(__GNUC__)
#define CTRLGEN_C_TRIG_INLINE static inline __attribute__((always_inline))
#else
#define CTRLGEN_C_TRIG_INLINE static inline
#endif

/* a * b, rounded before the sum it enters: not fused into a multiply-add
 * where the compiler can be told (GCC 12's __builtin_assoc_barrier), as in
 * runtime.hpp: the kernels round as without FMA on a Cortex-M4F too (and a
 * VMUL and a VADD cost 2 cycles there, a VFMA 3). Elsewhere, or with
 * -DCTRLGEN_TRIG_FUSED, a compiler may fuse them (test_trig checks that
 * build's error too). */
#if defined(__GNUC__) && !defined(__clang__) && (__GNUC__ >= 12) && !defined(CTRLGEN_TRIG_FUSED)
#define CTRLGEN_C_TRIG_PRODUCT(a, b) __builtin_assoc_barrier((a) * (b))
#else
#define CTRLGEN_C_TRIG_PRODUCT(a, b) ((a) * (b))
#endif

/* y = j pi/2 + r + lo for y = |x|, j the integer nearest y 2/pi, |r| <= pi/4,
 * lo the part below r's last bit; quadrant = j mod 4, the last two bits of
 * rounded = y 2/pi + 1.5 * 2^23 (ctrlgen::trig_detail::quarter_turns; the
 * sign of x is a quadrant). */
struct ctrlgen_quarter_turns {
    float r;
    float lo;
    uint32_t quadrant;
};

/* The bits of a float: one move to a core register. */
static inline uint32_t ctrlgen_bits_of_f(float x)
{
    uint32_t bits;
    (void)memcpy(&bits, &x, sizeof bits);
    return bits;
}

/* The bits of CTRLGEN_TRIG_REDUCED_LIMIT: |x| is at most the limit where x's
 * bits without the sign are at most these (NaN's and infinity's are more). */
#define CTRLGEN_TRIG_REDUCED_LIMIT_BITS 0x43800000u

/* Up to 0.75 (< pi/4) the reduction is skipped: j = 0, r = |x|, lo = +0,
 * the bits it would give (ctrlgen::trig_detail::kTrigUnreducedBits). */
#define CTRLGEN_TRIG_UNREDUCED_BITS 0x3f400000u

/* The quarter turns of y <= 0.75: none. */
static inline struct ctrlgen_quarter_turns ctrlgen_no_turns_f(float y)
{
    struct ctrlgen_quarter_turns t;
    t.r = y;
    t.lo = 0.0f;
    t.quadrant = 0u;
    return t;
}

static inline struct ctrlgen_quarter_turns ctrlgen_quarter_turns_f(float y)
{
    const float two_over_pi = 0x1.45f306p-1f;
    const float rounder = 0x1.8p23f;
    const float half_pi1 = 0x1.922p+0f;
    const float half_pi2 = -0x1.2aeep-18f;
    const float half_pi3 = -0x1.e973dcp-35f;
    const float rounded = CTRLGEN_C_TRIG_PRODUCT(y, two_over_pi) + rounder;
    const float j = rounded - rounder;
    const float a = y - CTRLGEN_C_TRIG_PRODUCT(j, half_pi1);
    struct ctrlgen_quarter_turns t;
    t.r = a - CTRLGEN_C_TRIG_PRODUCT(j, half_pi2);
    t.lo = ((a - t.r) - CTRLGEN_C_TRIG_PRODUCT(j, half_pi2)) - CTRLGEN_C_TRIG_PRODUCT(j, half_pi3);
    t.quadrant = ctrlgen_bits_of_f(rounded) & 3u;
    return t;
}

/* sin(r + lo) for |r| <= pi/4. */
static inline float ctrlgen_sin_polynomial_f(float r, float lo)
{
    const float s1 = -1.6666654611e-1f;
    const float s2 = 8.3321608736e-3f;
    const float s3 = -1.9515295891e-4f;
    const float w = r * r;
    const float p = CTRLGEN_C_TRIG_PRODUCT(r * w, s1 + CTRLGEN_C_TRIG_PRODUCT(w, s2 + CTRLGEN_C_TRIG_PRODUCT(w, s3)));
    return r + (p + lo);
}

/* cos(r + lo) for |r| <= pi/4, the rounding of 1 - r^2/2 carried in tail. */
static inline float ctrlgen_cos_polynomial_f(float r, float lo)
{
    const float c1 = 4.166664568298827e-2f;
    const float c2 = -1.388731625493765e-3f;
    const float c3 = 2.443315711809948e-5f;
    const float w = r * r;
    const float half = CTRLGEN_C_TRIG_PRODUCT(0.5f, w);
    const float head = 1.0f - half;
    const float tail = (1.0f - head) - half;
    const float q = CTRLGEN_C_TRIG_PRODUCT(w * w, c1 + CTRLGEN_C_TRIG_PRODUCT(w, c2 + CTRLGEN_C_TRIG_PRODUCT(w, c3)));
    return head + ((q + tail) - CTRLGEN_C_TRIG_PRODUCT(r, lo));
}

/* sin(x + turns pi/2) from x's quarter turns. */
static inline float ctrlgen_turned_sin_f(struct ctrlgen_quarter_turns t, uint32_t turns)
{
    const uint32_t quadrant = (t.quadrant + turns) & 3u;
    const float sine = ctrlgen_sin_polynomial_f(t.r, t.lo);
    const float cosine = ctrlgen_cos_polynomial_f(t.r, t.lo);
    const float value = ((quadrant & 1u) != 0u) ? cosine : sine;
    return ((quadrant & 2u) != 0u) ? -value : value;
}

/* sin(x + turns pi/2) into *value for |x| <= CTRLGEN_TRIG_REDUCED_LIMIT,
 * and true; false beyond it, and for NaN and infinity
 * (ctrlgen::trig_detail::bounded_sin). */
CTRLGEN_C_TRIG_INLINE bool ctrlgen_bounded_sin_f(float x, uint32_t turns, float *value)
{
    const uint32_t magnitude = ctrlgen_bits_of_f(x) & 0x7fffffffu;
    bool bounded = true;
    if ((magnitude - CTRLGEN_TRIG_UNREDUCED_BITS) <= (CTRLGEN_TRIG_REDUCED_LIMIT_BITS - CTRLGEN_TRIG_UNREDUCED_BITS)) {
        *value = ctrlgen_turned_sin_f(ctrlgen_quarter_turns_f(fabsf(x)), turns);
    } else if (magnitude < CTRLGEN_TRIG_UNREDUCED_BITS) {
        *value = ctrlgen_turned_sin_f(ctrlgen_no_turns_f(fabsf(x)), turns);
    } else {
        bounded = false;
    }
    return bounded;
}

CTRLGEN_C_TRIG_INLINE float ctrlgen_sin_f(float x)
{
    float result = 0.0f;
#ifndef CTRLGEN_LIBM_TRIG
    if (!ctrlgen_bounded_sin_f(x, (ctrlgen_bits_of_f(x) >> 31) * 2u, &result)) {
        result = sinf(x);
    }
#else
    result = sinf(x);
#endif
    return result;
}

/* cos x = sin(x + pi/2). */
CTRLGEN_C_TRIG_INLINE float ctrlgen_cos_f(float x)
{
    float result = 0.0f;
#ifndef CTRLGEN_LIBM_TRIG
    if (!ctrlgen_bounded_sin_f(x, 1u, &result)) {
        result = cosf(x);
    }
#else
    result = cosf(x);
#endif
    return result;
}

static inline double ctrlgen_sin_d(double x) { return sin(x); }

static inline double ctrlgen_cos_d(double x) { return cos(x); }

/* ---------------------------------------------------------------- double */

/* True when every entry of v[0..n) is finite (no NaN, no infinity) and
 * `more` is 0 or -0. `more` is the sum of x - x over further scalars x (0 for
 * a finite x, NaN otherwise), or -0 when there are none (sum + -0 is exact and
 * dropped where the call is inlined; sum + 0 must be computed, as it turns -0
 * into +0): x - x tells for every
 * x, so one sum starting at -0 and one comparison decide, as
 * ctrlgen::all_finite (a sum of zeros and NaNs compared with 0, whose result
 * does not depend on the order of the terms). */
static inline bool ctrlgen_all_finite_d(const double *v, int n, double more)
{
    double sum = -0.0;
    int i;
    for (i = 0; i < n; ++i) {
        sum += v[i] - v[i];
    }
    sum += more;
    return sum == 0.0;
}

/* *u clamped to [low, high] in place; true when it was outside. */
static inline bool ctrlgen_limit_d(double *u, double low, double high)
{
    bool clamped = false;
    if (*u < low) {
        *u = low;
        clamped = true;
    } else if (*u > high) {
        *u = high;
        clamped = true;
    } else {
        /* inside: unchanged */
    }
    return clamped;
}

/* sign(x) in {-1, 0, 1}; sign(NaN) = 0. */
static inline double ctrlgen_sign_d(double x)
{
    return (x > 0.0) ? 1.0 : ((x < 0.0) ? -1.0 : 0.0);
}

/* side(x): 1 for x >= 0, -1 otherwise (never 0). */
static inline double ctrlgen_side_d(double x)
{
    return (x < 0.0) ? -1.0 : 1.0;
}

/* The projection of an adaptation law: rate, or 0 where the estimate is at
 * or beyond a bound of [low, high] and the rate points further out. */
static inline double ctrlgen_project_d(double rate, double estimate, double low, double high)
{
    const bool stopped = ((estimate >= high) && (rate >= 0.0)) || ((estimate <= low) && (rate <= 0.0));
    return stopped ? 0.0 : rate;
}

/* One step of a projected estimate: estimate + increment, held where
 * project() stops the rate, stopped at a bound the step crosses from inside. */
static inline double ctrlgen_project_step_d(double estimate, double increment, double low, double high)
{
    const double next = estimate + ctrlgen_project_d(increment, estimate, low, high);
    double result = next;
    if ((next > high) && (estimate <= high)) {
        result = high;
    } else if ((next < low) && (estimate >= low)) {
        result = low;
    } else {
        /* within the bounds, or outside and not crossing one */
    }
    return result;
}

/* x clamped to [lo, hi]. */
static inline double ctrlgen_saturate_d(double x, double lo, double hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* out (n entries) = Ad z + Bd w, Ad n x n, Bd n x m (ctrlgen::hold_step). */
static inline void ctrlgen_hold_step_d(const double *ad, const double *bd, const double *z, const double *w, int n,
                                       int m, double *out)
{
    int i;
    int j;
    for (i = 0; i < n; ++i) {
        double sum = 0.0;
        for (j = 0; j < n; ++j) {
            sum += ad[(i * n) + j] * z[j];
        }
        for (j = 0; j < m; ++j) {
            sum += bd[(i * m) + j] * w[j];
        }
        out[i] = sum;
    }
}

/* The rate of a state x at t for ctrlgen_heun_step_d, written to dxdt. */
typedef void (*ctrlgen_rate_d)(const void *context, double t, const double *x, double *dxdt);

/* One step of Heun's method (ctrlgen::heun_step) of dx/dt = rate(t, x):
 * x (n entries, n at most CTRLGEN_MAX_STATES) advanced in place from t to t + h. */
static inline void ctrlgen_heun_step_d(ctrlgen_rate_d rate, const void *context, double t, double *x, int n,
                                       double h)
{
    double k1[CTRLGEN_MAX_STATES] = {0};
    double k2[CTRLGEN_MAX_STATES] = {0};
    double xe[CTRLGEN_MAX_STATES] = {0};
    int i;
    rate(context, t, x, k1);
    for (i = 0; i < n; ++i) {
        xe[i] = x[i] + (h * k1[i]);
    }
    rate(context, t + h, xe, k2);
    for (i = 0; i < n; ++i) {
        x[i] = x[i] + ((h / 2.0) * (k1[i] + k2[i]));
    }
}

/* The infinity norm of h [A B], A n x n, B n x m. */
static inline double ctrlgen_hold_norm_d(const double *a, const double *b, int n, int m, double h)
{
    double norm = 0.0;
    int i;
    int j;
    for (i = 0; i < n; ++i) {
        double row = 0.0;
        for (j = 0; j < n; ++j) {
            row += fabs(a[(i * n) + j] * h);
        }
        for (j = 0; j < m; ++j) {
            row += fabs(b[(i * m) + j] * h);
        }
        norm = (row > norm) ? row : norm;
    }
    return norm;
}

/* out (r x c) = (left (r x k) right (k x c)) * scale * inverse, each entry
 * summed from 0 in the order of k (a Taylor term of zero_order_hold). */
static inline void ctrlgen_hold_term_d(const double *left, const double *right, int r, int k, int c, double scale,
                                       double inverse, double *out)
{
    int i;
    int j;
    int l;
    for (i = 0; i < r; ++i) {
        for (j = 0; j < c; ++j) {
            double sum = 0.0;
            for (l = 0; l < k; ++l) {
                sum += left[(i * k) + l] * right[(l * c) + j];
            }
            out[(i * c) + j] = (sum * scale) * inverse;
        }
    }
}

/* [[P, Q], [0, I]] squared in place: Q = P Q + Q (summed from Q), P = P P. */
static inline void ctrlgen_hold_square_d(double *ad, double *bd, int n, int m)
{
    double p[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    double q[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    int i;
    int j;
    int l;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < m; ++j) {
            double sum = bd[(i * m) + j];
            for (l = 0; l < n; ++l) {
                sum += ad[(i * n) + l] * bd[(l * m) + j];
            }
            q[(i * m) + j] = sum;
        }
        for (j = 0; j < n; ++j) {
            double sum = 0.0;
            for (l = 0; l < n; ++l) {
                sum += ad[(i * n) + l] * ad[(l * n) + j];
            }
            p[(i * n) + j] = sum;
        }
    }
    for (i = 0; i < (n * n); ++i) {
        ad[i] = p[i];
    }
    for (i = 0; i < (n * m); ++i) {
        bd[i] = q[i];
    }
}

/* Exact discretisation of z' = A z + B w with w held over a step h
 * (ctrlgen::zero_order_hold): Ad = e^(A h), n x n, and Bd, n x m (m and n at
 * most CTRLGEN_MAX_STATES), by the same scaling and squaring and 12 Taylor
 * terms in the same order of operations. */
static inline void ctrlgen_zero_order_hold_d(const double *a, const double *b, int n, int m, double h, double *ad,
                                             double *bd)
{
    double term[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    double next[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    double norm = ctrlgen_hold_norm_d(a, b, n, m, h);
    double scale = h;
    int squarings;
    int i;
    int k;
    /* Halved until the norm is at most 1/2 (a NaN norm stops too), at most 60 times. */
    for (squarings = 0; squarings < 60; ++squarings) {
        if (!(norm > 0.5)) {
            break;
        }
        norm /= 2.0;
        scale /= 2.0;
    }
    for (i = 0; i < (n * n); ++i) {
        term[i] = ((i % (n + 1)) == 0) ? 1.0 : 0.0;
        ad[i] = term[i];
    }
    for (i = 0; i < (n * m); ++i) {
        bd[i] = 0.0;
    }
    for (k = 1; k <= 12; ++k) {
        const double inverse_k = 1.0 / (double)k;
        ctrlgen_hold_term_d(term, b, n, n, m, scale, inverse_k, next);
        for (i = 0; i < (n * m); ++i) {
            bd[i] += next[i];
        }
        ctrlgen_hold_term_d(term, a, n, n, n, scale, inverse_k, next);
        for (i = 0; i < (n * n); ++i) {
            term[i] = next[i];
            ad[i] += term[i];
        }
    }
    for (k = 0; k < squarings; ++k) {
        ctrlgen_hold_square_d(ad, bd, n, m);
    }
}

/* ---------------------------------------------------------------- float */

/* True when every entry of v[0..n) is finite (no NaN, no infinity) and
 * `more` is 0 or -0. `more` is the sum of x - x over further scalars x (0 for
 * a finite x, NaN otherwise), or -0 when there are none (sum + -0 is exact and
 * dropped where the call is inlined; sum + 0 must be computed, as it turns -0
 * into +0): x - x tells for every
 * x, so one sum starting at -0 and one comparison decide, as
 * ctrlgen::all_finite (a sum of zeros and NaNs compared with 0, whose result
 * does not depend on the order of the terms). */
static inline bool ctrlgen_all_finite_f(const float *v, int n, float more)
{
    float sum = -0.0f;
    int i;
    for (i = 0; i < n; ++i) {
        sum += v[i] - v[i];
    }
    sum += more;
    return sum == 0.0f;
}

/* *u clamped to [low, high] in place; true when it was outside. */
static inline bool ctrlgen_limit_f(float *u, float low, float high)
{
    bool clamped = false;
    if (*u < low) {
        *u = low;
        clamped = true;
    } else if (*u > high) {
        *u = high;
        clamped = true;
    } else {
        /* inside: unchanged */
    }
    return clamped;
}

/* sign(x) in {-1, 0, 1}; sign(NaN) = 0. */
static inline float ctrlgen_sign_f(float x)
{
    return (x > 0.0f) ? 1.0f : ((x < 0.0f) ? -1.0f : 0.0f);
}

/* side(x): 1 for x >= 0, -1 otherwise (never 0). */
static inline float ctrlgen_side_f(float x)
{
    return (x < 0.0f) ? -1.0f : 1.0f;
}

/* The projection of an adaptation law: rate, or 0 where the estimate is at
 * or beyond a bound of [low, high] and the rate points further out. */
static inline float ctrlgen_project_f(float rate, float estimate, float low, float high)
{
    const bool stopped = ((estimate >= high) && (rate >= 0.0f)) || ((estimate <= low) && (rate <= 0.0f));
    return stopped ? 0.0f : rate;
}

/* One step of a projected estimate: estimate + increment, held where
 * project() stops the rate, stopped at a bound the step crosses from inside. */
static inline float ctrlgen_project_step_f(float estimate, float increment, float low, float high)
{
    const float next = estimate + ctrlgen_project_f(increment, estimate, low, high);
    float result = next;
    if ((next > high) && (estimate <= high)) {
        result = high;
    } else if ((next < low) && (estimate >= low)) {
        result = low;
    } else {
        /* within the bounds, or outside and not crossing one */
    }
    return result;
}

/* x clamped to [lo, hi]. */
static inline float ctrlgen_saturate_f(float x, float lo, float hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* out (n entries) = Ad z + Bd w, Ad n x n, Bd n x m (ctrlgen::hold_step). */
static inline void ctrlgen_hold_step_f(const float *ad, const float *bd, const float *z, const float *w, int n,
                                       int m, float *out)
{
    int i;
    int j;
    for (i = 0; i < n; ++i) {
        float sum = 0.0f;
        for (j = 0; j < n; ++j) {
            sum += ad[(i * n) + j] * z[j];
        }
        for (j = 0; j < m; ++j) {
            sum += bd[(i * m) + j] * w[j];
        }
        out[i] = sum;
    }
}

/* The rate of a state x at t for ctrlgen_heun_step_f, written to dxdt. */
typedef void (*ctrlgen_rate_f)(const void *context, float t, const float *x, float *dxdt);

/* One step of Heun's method (ctrlgen::heun_step) of dx/dt = rate(t, x):
 * x (n entries, n at most CTRLGEN_MAX_STATES) advanced in place from t to t + h. */
static inline void ctrlgen_heun_step_f(ctrlgen_rate_f rate, const void *context, float t, float *x, int n,
                                       float h)
{
    float k1[CTRLGEN_MAX_STATES] = {0};
    float k2[CTRLGEN_MAX_STATES] = {0};
    float xe[CTRLGEN_MAX_STATES] = {0};
    int i;
    rate(context, t, x, k1);
    for (i = 0; i < n; ++i) {
        xe[i] = x[i] + (h * k1[i]);
    }
    rate(context, t + h, xe, k2);
    for (i = 0; i < n; ++i) {
        x[i] = x[i] + ((h / 2.0f) * (k1[i] + k2[i]));
    }
}

/* The infinity norm of h [A B], A n x n, B n x m. */
static inline float ctrlgen_hold_norm_f(const float *a, const float *b, int n, int m, float h)
{
    float norm = 0.0f;
    int i;
    int j;
    for (i = 0; i < n; ++i) {
        float row = 0.0f;
        for (j = 0; j < n; ++j) {
            row += fabsf(a[(i * n) + j] * h);
        }
        for (j = 0; j < m; ++j) {
            row += fabsf(b[(i * m) + j] * h);
        }
        norm = (row > norm) ? row : norm;
    }
    return norm;
}

/* out (r x c) = (left (r x k) right (k x c)) * scale * inverse, each entry
 * summed from 0 in the order of k (a Taylor term of zero_order_hold). */
static inline void ctrlgen_hold_term_f(const float *left, const float *right, int r, int k, int c, float scale,
                                       float inverse, float *out)
{
    int i;
    int j;
    int l;
    for (i = 0; i < r; ++i) {
        for (j = 0; j < c; ++j) {
            float sum = 0.0f;
            for (l = 0; l < k; ++l) {
                sum += left[(i * k) + l] * right[(l * c) + j];
            }
            out[(i * c) + j] = (sum * scale) * inverse;
        }
    }
}

/* [[P, Q], [0, I]] squared in place: Q = P Q + Q (summed from Q), P = P P. */
static inline void ctrlgen_hold_square_f(float *ad, float *bd, int n, int m)
{
    float p[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    float q[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    int i;
    int j;
    int l;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < m; ++j) {
            float sum = bd[(i * m) + j];
            for (l = 0; l < n; ++l) {
                sum += ad[(i * n) + l] * bd[(l * m) + j];
            }
            q[(i * m) + j] = sum;
        }
        for (j = 0; j < n; ++j) {
            float sum = 0.0f;
            for (l = 0; l < n; ++l) {
                sum += ad[(i * n) + l] * ad[(l * n) + j];
            }
            p[(i * n) + j] = sum;
        }
    }
    for (i = 0; i < (n * n); ++i) {
        ad[i] = p[i];
    }
    for (i = 0; i < (n * m); ++i) {
        bd[i] = q[i];
    }
}

/* Exact discretisation of z' = A z + B w with w held over a step h
 * (ctrlgen::zero_order_hold): Ad = e^(A h), n x n, and Bd, n x m (m and n at
 * most CTRLGEN_MAX_STATES), by the same scaling and squaring and 12 Taylor
 * terms in the same order of operations. */
static inline void ctrlgen_zero_order_hold_f(const float *a, const float *b, int n, int m, float h, float *ad,
                                             float *bd)
{
    float term[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    float next[CTRLGEN_MAX_STATES * CTRLGEN_MAX_STATES] = {0};
    float norm = ctrlgen_hold_norm_f(a, b, n, m, h);
    float scale = h;
    int squarings;
    int i;
    int k;
    /* Halved until the norm is at most 1/2 (a NaN norm stops too), at most 60 times. */
    for (squarings = 0; squarings < 60; ++squarings) {
        if (!(norm > 0.5f)) {
            break;
        }
        norm /= 2.0f;
        scale /= 2.0f;
    }
    for (i = 0; i < (n * n); ++i) {
        term[i] = ((i % (n + 1)) == 0) ? 1.0f : 0.0f;
        ad[i] = term[i];
    }
    for (i = 0; i < (n * m); ++i) {
        bd[i] = 0.0f;
    }
    for (k = 1; k <= 12; ++k) {
        const float inverse_k = 1.0f / (float)k;
        ctrlgen_hold_term_f(term, b, n, n, m, scale, inverse_k, next);
        for (i = 0; i < (n * m); ++i) {
            bd[i] += next[i];
        }
        ctrlgen_hold_term_f(term, a, n, n, n, scale, inverse_k, next);
        for (i = 0; i < (n * n); ++i) {
            term[i] = next[i];
            ad[i] += term[i];
        }
    }
    for (k = 0; k < squarings; ++k) {
        ctrlgen_hold_square_f(ad, bd, n, m);
    }
}

#endif /* CTRLGEN_RUNTIME_H */
