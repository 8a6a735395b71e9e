// ctrlgen runtime: what generated code and simulations share. Header-only,
// C++17, no heap, no exceptions: fixed-size vectors, sign and saturation,
// fixed-step RK4 and Heun integrators, the exact discretisation of linear
// states, and a sine and cosine of bounded cost.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

#define CTRLGEN_RUNTIME_VERSION 6

namespace ctrlgen {

// A fixed-size vector of N scalars (N may be 0).
template <typename Scalar, int N>
struct Vector {
    Scalar data[N > 0 ? N : 1] = {};

    static constexpr int size() noexcept { return N; }
    constexpr Scalar& operator[](int i) noexcept { return data[i]; }
    constexpr const Scalar& operator[](int i) const noexcept { return data[i]; }

    constexpr Vector& operator+=(const Vector& o) noexcept {
        for (int i = 0; i < N; ++i) data[i] += o.data[i];
        return *this;
    }
    friend constexpr Vector operator+(Vector a, const Vector& b) noexcept { return a += b; }
    friend constexpr Vector operator*(Scalar s, Vector a) noexcept {
        for (int i = 0; i < N; ++i) a.data[i] *= s;
        return a;
    }
};

// A fixed-size R x C matrix, row-major.
template <typename Scalar, int R, int C>
struct Matrix {
    Scalar data[(R * C) > 0 ? R * C : 1] = {};

    static constexpr int rows() noexcept { return R; }
    static constexpr int cols() noexcept { return C; }
    constexpr Scalar& operator()(int r, int c) noexcept { return data[r * C + c]; }
    constexpr const Scalar& operator()(int r, int c) const noexcept { return data[r * C + c]; }
};

// Whether Scalar's arithmetic runs in software on this target: an ARM core
// whose FPU lacks that precision (a Cortex-M4F's is single precision only,
// __ARM_FP 4; a Cortex-M0 or M3 has none). There x - x and a comparison are
// two library calls (about 90 cycles in double on a Cortex-M4F), where a test
// of the exponent's bits is a few integer instructions.
template <typename Scalar>
constexpr bool software_arithmetic() noexcept {
#if defined(__arm__) || defined(__thumb__)
#if defined(__ARM_FP)
    constexpr int hardware = __ARM_FP;  // bit 2: single precision, bit 3: double
#else
    constexpr int hardware = 0;
#endif
    return std::numeric_limits<Scalar>::is_iec559 &&
           ((sizeof(Scalar) == 8 && !(hardware & 8)) || (sizeof(Scalar) == 4 && !(hardware & 4)));
#else
    return false;
#endif
}

// x finite: its exponent's bits not all ones (IEEE binary32 or binary64).
template <typename Scalar>
inline bool finite_bits(Scalar x) noexcept {
    if constexpr (sizeof(Scalar) == 8) {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &x, sizeof bits);
        return (bits & 0x7ff0000000000000u) != 0x7ff0000000000000u;
    } else {
        std::uint32_t bits = 0;
        std::memcpy(&bits, &x, sizeof bits);
        return (bits & 0x7f800000u) != 0x7f800000u;
    }
}

// True when every entry of v and every further scalar is finite (no NaN,
// no infinity). x - x is 0 for a finite x and NaN otherwise, so one sum
// tells for all: two additions an entry and one comparison, no branch per
// entry (each mode of a generated law tests its inputs and the measurements
// a NaN could hide in with it, once per call). The sum starts at -0, which
// adding x leaves x (a compiler may drop that addition; from +0 it may not).
// It needs IEEE arithmetic: -ffast-math or -ffinite-math-only let the
// compiler assume the answer. Where the scalar's arithmetic is software
// (software_arithmetic()), each entry's exponent bits are tested instead.
// From 4 entries on they are summed by a fold over their indices, not a
// loop: GCC keeps a longer loop as a loop, through the stack with a branch an
// entry, and unrolls shorter ones itself (docs/performance.md, "Why the code
// looks as it does: measurements").
template <typename Scalar, int N, int... I, typename... More>
constexpr bool all_finite_at(const Vector<Scalar, N>& v, std::integer_sequence<int, I...>, More... more) noexcept {
    Scalar sum = Scalar(-0.0);
    ((sum += v.data[I] - v.data[I]), ...);
    ((sum += Scalar(more) - Scalar(more)), ...);
    return sum == Scalar(0);
}

template <typename Scalar, int N, typename... More>
constexpr bool all_finite(const Vector<Scalar, N>& v, More... more) noexcept {
    if constexpr (software_arithmetic<Scalar>()) {
        bool finite = true;  // & of every test, no branch per entry
        for (int i = 0; i < N; ++i) finite &= finite_bits(v.data[i]);
        ((finite &= finite_bits(Scalar(more))), ...);
        return finite;
    } else if constexpr (N >= 4) {
        return all_finite_at(v, std::make_integer_sequence<int, N>{}, more...);
    } else {
        Scalar sum = Scalar(-0.0);
        for (int i = 0; i < N; ++i) sum += v.data[i] - v.data[i];
        ((sum += Scalar(more) - Scalar(more)), ...);
        return sum == Scalar(0);
    }
}

// u clamped to [low, high] in place; true when it was outside (a generated
// law reports the mode `<mode>_saturated` then). Called on finite u only.
template <typename Scalar>
constexpr bool limit(Scalar& u, Scalar low, Scalar high) noexcept {
    if (u < low) {
        u = low;
        return true;
    }
    if (u > high) {
        u = high;
        return true;
    }
    return false;
}

// sign(x) in {-1, 0, 1}; sign(NaN) = 0.
template <typename Scalar>
constexpr Scalar sign(Scalar x) noexcept {
    return x > Scalar(0) ? Scalar(1) : (x < Scalar(0) ? Scalar(-1) : Scalar(0));
}

// side(x): 1 for x >= 0, -1 otherwise (never 0).
template <typename Scalar>
constexpr Scalar side(Scalar x) noexcept {
    return x < Scalar(0) ? Scalar(-1) : Scalar(1);
}

// The projection of an adaptation law: rate, or 0 where the estimate is at or
// beyond a bound of [low, high] and the rate points further out. A NaN rate
// passes through (a fault stays visible).
template <typename Scalar>
constexpr Scalar project(Scalar rate, Scalar estimate, Scalar low, Scalar high) noexcept {
    const bool stopped = (estimate >= high && rate >= Scalar(0)) || (estimate <= low && rate <= Scalar(0));
    return stopped ? Scalar(0) : rate;
}

// One step of a projected estimate: estimate + increment, held where
// project() stops the rate (increment = dt times the rate), and stopped at a
// bound the step crosses from inside: where the exact solution stops.
template <typename Scalar>
constexpr Scalar project_step(Scalar estimate, Scalar increment, Scalar low, Scalar high) noexcept {
    const Scalar next = estimate + project(increment, estimate, low, high);
    if (next > high && estimate <= high) return high;
    if (next < low && estimate >= low) return low;
    return next;
}

// x clamped to [lo, hi].
template <typename Scalar>
constexpr Scalar saturate(Scalar x, Scalar lo, Scalar hi) noexcept {
    return x < lo ? lo : (x > hi ? hi : x);
}

// Sine and cosine of a cost bounded over the argument, and small (issue 25:
// the budgets hold in the worst call). A C library's sinf costs little up to
// pi/4 and more beyond (newlib's argument reduction: ~50 against up to ~130
// cycles on a Cortex-M4F), and an angle of a law's operating region goes
// beyond. In float, |x| <= kTrigReducedLimit is reduced here by pi/2
// (Cody-Waite, pi/2 in three parts; skipped below 0.75) to r + lo in
// [-pi/4, pi/4] and a quadrant, and sin or cos of r + lo is a minimax
// polynomial: at most 0.97 ulp
// from the true value for every float of that range (test_trig checks each
// one against double). Beyond it, and for NaN and infinity, the C library's
// sinf/cosf answers (NaN for NaN and +-inf). double forwards to std::sin and
// std::cos (a Cortex-M4F has no double unit: a double law pays the software
// arithmetic anyway). runtime.h's ctrlgen_sin_f and ctrlgen_cos_f do the same
// operations in the same order: the C and C++ laws agree bit for bit.
// -DCTRLGEN_LIBM_TRIG makes every call the C library's (std::sin in float,
// for firmware that wants its libm's accuracy or code size); the generator's
// interpreter and checks then no longer match the code bit for bit.
// IEEE float arithmetic is assumed, as by all_finite() (no -ffast-math: the
// rounding by 1.5 * 2^23 must not be reassociated away).
inline constexpr float kTrigReducedLimit = 256.0f;

// sin and cos are always inlined (GCC, Clang): where a law takes the sine and
// the cosine of one angle, the compiler then computes the reduction and both
// polynomials once for the two (each call computes both, branch-free, and
// the quadrant picks): a pair costs little more than one call.
#if defined(__GNUC__)
#define CTRLGEN_TRIG_INLINE inline __attribute__((always_inline))
#define CTRLGEN_TRIG_LIKELY(condition) __builtin_expect((condition), 1)
#else
#define CTRLGEN_TRIG_INLINE inline
#define CTRLGEN_TRIG_LIKELY(condition) (condition)
#endif

// a * b, rounded before the sum it enters: not fused into a multiply-add
// where the compiler can be told (GCC 12's __builtin_assoc_barrier), so that
// the kernels round as on a machine without FMA (the host's, the
// interpreter's) on a Cortex-M4F too, and cost less there (a VMUL and a VADD
// are 2 cycles, a VFMA 3). Elsewhere, or with -DCTRLGEN_TRIG_FUSED, a
// compiler may fuse them (-ffp-contract=fast, GCC's default), and the
// results differ in the last bit at some arguments: test_trig checks that
// build's error too. runtime.h has the same.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 12 && !defined(CTRLGEN_TRIG_FUSED)
#define CTRLGEN_TRIG_PRODUCT(a, b) __builtin_assoc_barrier((a) * (b))
#else
#define CTRLGEN_TRIG_PRODUCT(a, b) ((a) * (b))
#endif

namespace trig_detail {

// y = j pi/2 + r + lo for y = |x| and j the integer nearest y 2/pi, |r| <=
// pi/4 (a little more where y 2/pi rounds to a half), lo the part of the
// remainder below r's last bit, and quadrant = j mod 4. For y <= 256, j <=
// 163 (8 bits): j kHalfPi1 (12 bits) and j kHalfPi2 (16 bits) are exact, a
// is exact (y and j kHalfPi1 are within a factor 2), (a - r) - j kHalfPi2 is
// the rounding error of r (Fast2Sum), and j kHalfPi3 (the rest of pi/2 to
// 2e-21) rounds far below r's last bit. That the whole is accurate enough is
// what test_trig checks. |x|, not x, so that sin(-x) = -sin(x) and cos(-x) =
// cos(x) bit for bit, sin(-0) = -0 included (the sign is a quadrant: sin(-y)
// = sin(y + 2 pi/2)).
struct QuarterTurns {
    float r;
    float lo;
    std::uint32_t quadrant;
};

// The bits of a float (sign, exponent, mantissa): one move to a core register.
inline std::uint32_t bits_of(float x) noexcept {
    std::uint32_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    return bits;
}

// The float kTrigReducedLimit's bits: |x| <= the limit where x's bits without
// the sign are at most these (NaN's and infinity's are more).
inline constexpr std::uint32_t kTrigReducedLimitBits = 0x43800000u;  // 256.0f
// Below 0.75 (< pi/4), j is 0, r = |x| and lo = +0 exactly: the reduction is
// skipped, its result the same bits. A C library's sinf has this fast path
// too; without it, a law whose angles stay small (the pendulum's observer)
// costs more than with newlib. reduced() is one subtraction and one compare
// (both constants immediates of the instructions), the path that falls
// through: the worst case pays no more for the fast path than that.
inline constexpr std::uint32_t kTrigUnreducedBits = 0x3f400000u;  // 0.75f

inline bool reduced(std::uint32_t magnitude) noexcept {
    return CTRLGEN_TRIG_LIKELY(magnitude - kTrigUnreducedBits <= kTrigReducedLimitBits - kTrigUnreducedBits);
}

// rounded = y 2/pi + 1.5 * 2^23 is 1.5 * 2^23 + j with a last place of 1, so
// that j is rounded - 1.5 * 2^23 and its last two bits are j mod 4.
inline QuarterTurns quarter_turns(float y) noexcept {
    constexpr float kTwoOverPi = 0x1.45f306p-1f, kRounder = 0x1.8p23f;
    constexpr float kHalfPi1 = 0x1.922p+0f, kHalfPi2 = -0x1.2aeep-18f, kHalfPi3 = -0x1.e973dcp-35f;
    const float rounded = CTRLGEN_TRIG_PRODUCT(y, kTwoOverPi) + kRounder;
    const float j = rounded - kRounder;
    const float a = y - CTRLGEN_TRIG_PRODUCT(j, kHalfPi1);
    const float r = a - CTRLGEN_TRIG_PRODUCT(j, kHalfPi2);
    const float lo = ((a - r) - CTRLGEN_TRIG_PRODUCT(j, kHalfPi2)) - CTRLGEN_TRIG_PRODUCT(j, kHalfPi3);
    return {r, lo, bits_of(rounded) & 3u};
}

// sin(r + lo) for |r| <= pi/4: r + r^3 P(r^2), P of degree 2 (minimax
// coefficients in float), plus lo (cos(r) = 1 to float's precision where lo matters).
inline float sin_polynomial(float r, float lo) noexcept {
    constexpr float kS1 = -1.6666654611e-1f, kS2 = 8.3321608736e-3f, kS3 = -1.9515295891e-4f;
    const float w = r * r;
    const float p = CTRLGEN_TRIG_PRODUCT(r * w, kS1 + CTRLGEN_TRIG_PRODUCT(w, kS2 + CTRLGEN_TRIG_PRODUCT(w, kS3)));
    return r + (p + lo);
}

// cos(r + lo) for |r| <= pi/4: 1 - r^2/2 + r^4 Q(r^2), Q of degree 2, the
// rounding of 1 - r^2/2 carried in `tail` (exact: 1 >= r^2/2), minus r lo.
inline float cos_polynomial(float r, float lo) noexcept {
    constexpr float kC1 = 4.166664568298827e-2f, kC2 = -1.388731625493765e-3f, kC3 = 2.443315711809948e-5f;
    const float w = r * r;
    const float half = CTRLGEN_TRIG_PRODUCT(0.5f, w);
    const float head = 1.0f - half;
    const float tail = (1.0f - head) - half;
    const float q = CTRLGEN_TRIG_PRODUCT(w * w, kC1 + CTRLGEN_TRIG_PRODUCT(w, kC2 + CTRLGEN_TRIG_PRODUCT(w, kC3)));
    return head + ((q + tail) - CTRLGEN_TRIG_PRODUCT(r, lo));
}

// sin(x + turns pi/2) from x's quarter turns: sin(r), cos(r), -sin(r) or
// -cos(r) by the quadrant (cos x = sin(x + pi/2)). Both polynomials, then a
// choice: the same work for sin and cos of x, which the compiler shares.
inline float turned_sin(const QuarterTurns& t, std::uint32_t turns) noexcept {
    const std::uint32_t quadrant = (t.quadrant + turns) & 3u;
    const float sine = sin_polynomial(t.r, t.lo), cosine = cos_polynomial(t.r, t.lo);
    const float value = (quadrant & 1u) != 0u ? cosine : sine;
    return (quadrant & 2u) != 0u ? -value : value;
}

}  // namespace trig_detail

namespace trig_detail {

// sin(x + turns pi/2) for |x| <= kTrigReducedLimit; beyond it, and for NaN
// and infinity, library(x). (The caller's turns: 1 for cos, the sign of x as
// 0 or 2 for sin; its library: std::sin or std::cos.)
template <typename Library>
CTRLGEN_TRIG_INLINE float turned_sin_or(float x, std::uint32_t turns, Library library) noexcept {
    const std::uint32_t magnitude = bits_of(x) & 0x7fffffffu;
    if (reduced(magnitude)) return turned_sin(quarter_turns(std::fabs(x)), turns);
    if (magnitude < kTrigUnreducedBits) return turned_sin({std::fabs(x), 0.0f, 0u}, turns);
    return library(x);
}

}  // namespace trig_detail

// sin(x): in float the bounded kernel above for |x| <= kTrigReducedLimit,
// else (and in double and long double) std::sin. For floating-point types
// only, so that code with `using namespace ctrlgen` calling sin() of
// another type (GiNaC's, say) still finds that type's own.
template <typename Scalar>
CTRLGEN_TRIG_INLINE std::enable_if_t<std::is_floating_point<Scalar>::value, Scalar> sin(Scalar x) noexcept {
#ifndef CTRLGEN_LIBM_TRIG
    if constexpr (std::is_same<Scalar, float>::value)
        return trig_detail::turned_sin_or(x, (trig_detail::bits_of(x) >> 31) * 2u, [](float y) { return std::sin(y); });
#endif
    return std::sin(x);
}

// cos(x), as sin(x): cos x = sin(x + pi/2).
template <typename Scalar>
CTRLGEN_TRIG_INLINE std::enable_if_t<std::is_floating_point<Scalar>::value, Scalar> cos(Scalar x) noexcept {
#ifndef CTRLGEN_LIBM_TRIG
    if constexpr (std::is_same<Scalar, float>::value)
        return trig_detail::turned_sin_or(x, 1u, [](float y) { return std::cos(y); });
#endif
    return std::cos(x);
}

// One classical Runge-Kutta step of dx/dt = rate(t, x) from t to t + h.
template <typename Scalar, int N, typename Rate>
Vector<Scalar, N> rk4_step(const Rate& rate, Scalar t, const Vector<Scalar, N>& x, Scalar h) noexcept {
    const Scalar half = h / Scalar(2);
    const Vector<Scalar, N> k1 = rate(t, x);
    const Vector<Scalar, N> k2 = rate(t + half, x + half * k1);
    const Vector<Scalar, N> k3 = rate(t + half, x + half * k2);
    const Vector<Scalar, N> k4 = rate(t + h, x + h * k3);
    return x + (h / Scalar(6)) * (k1 + Scalar(2) * k2 + Scalar(2) * k3 + k4);
}

// One step of Heun's method (the explicit trapezoidal rule, second order) of
// dx/dt = rate(t, x): two evaluations of the rate where RK4 needs four, for
// controller states whose dynamics are slow against the control period
// (the generated step() of a law with nonlinear states uses it).
template <typename Scalar, int N, typename Rate>
Vector<Scalar, N> heun_step(const Rate& rate, Scalar t, const Vector<Scalar, N>& x, Scalar h) noexcept {
    const Vector<Scalar, N> k1 = rate(t, x);
    const Vector<Scalar, N> k2 = rate(t + h, x + h * k1);
    return x + (h / Scalar(2)) * (k1 + k2);
}

// Exact discretisation of the linear system z' = A z + B w with w held over
// a step of length h (zero-order hold): z(t + h) = Ad z(t) + Bd w with
// Ad = e^(A h) and Bd = (integral from 0 to h of e^(A s) ds) B, the blocks of
// the exponential of the augmented matrix [[A, B], [0, 0]] h. Computed by
// scaling and squaring: h [A B] is halved until its infinity norm is at most
// 1/2, where 12 Taylor terms leave an error below 1e-14 of the result, and the
// result squared back ([[P, Q], [0, I]]^2 = [[P P, P Q + Q], [0, I]]).
template <typename Scalar, int N, int M>
void zero_order_hold(const Matrix<Scalar, N, N>& A, const Matrix<Scalar, N, M>& B, Scalar h, Matrix<Scalar, N, N>& Ad,
                     Matrix<Scalar, N, M>& Bd) noexcept {
    Scalar norm = Scalar(0);
    for (int i = 0; i < N; ++i) {
        Scalar row = Scalar(0);
        for (int j = 0; j < N; ++j) row += std::abs(A(i, j) * h);
        for (int j = 0; j < M; ++j) row += std::abs(B(i, j) * h);
        norm = row > norm ? row : norm;
    }
    int squarings = 0;
    Scalar scale = h;
    while (norm > Scalar(0.5) && squarings < 60) norm /= Scalar(2), scale /= Scalar(2), ++squarings;
    // P = sum_k F^k / k!, Q = sum_(k>=1) F^(k-1) G / k!, F = A scale, G = B scale.
    Matrix<Scalar, N, N> term{}, next{};
    for (int i = 0; i < N; ++i) term(i, i) = Scalar(1);
    Ad = term;
    Bd = Matrix<Scalar, N, M>{};
    for (int k = 1; k <= 12; ++k) {
        const Scalar inverse_k = Scalar(1) / static_cast<Scalar>(k);
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < M; ++j) {
                Scalar sum = Scalar(0);
                for (int l = 0; l < N; ++l) sum += term(i, l) * B(l, j);
                Bd(i, j) += sum * scale * inverse_k;
            }
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j) {
                Scalar sum = Scalar(0);
                for (int l = 0; l < N; ++l) sum += term(i, l) * A(l, j);
                next(i, j) = sum * scale * inverse_k;
            }
        term = next;
        for (int i = 0; i < N * N; ++i) Ad.data[i] += term.data[i];
    }
    for (int s = 0; s < squarings; ++s) {
        Matrix<Scalar, N, M> Q{};
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < M; ++j) {
                Scalar sum = Bd(i, j);
                for (int l = 0; l < N; ++l) sum += Ad(i, l) * Bd(l, j);
                Q(i, j) = sum;
            }
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j) {
                Scalar sum = Scalar(0);
                for (int l = 0; l < N; ++l) sum += Ad(i, l) * Ad(l, j);
                next(i, j) = sum;
            }
        Ad = next;
        Bd = Q;
    }
}

// z advanced by one step of a zero-order-hold discretisation: Ad z + Bd w.
// (A generated step() prints these sums itself, block by block of states that
// advance independently, with the products that are not 0 for every step.)
template <typename Scalar, int N, int M>
Vector<Scalar, N> hold_step(const Matrix<Scalar, N, N>& Ad, const Matrix<Scalar, N, M>& Bd, const Vector<Scalar, N>& z,
                            const Vector<Scalar, M>& w) noexcept {
    Vector<Scalar, N> out{};
    for (int i = 0; i < N; ++i) {
        Scalar sum = Scalar(0);
        for (int j = 0; j < N; ++j) sum += Ad(i, j) * z[j];
        for (int j = 0; j < M; ++j) sum += Bd(i, j) * w[j];
        out[i] = sum;
    }
    return out;
}

}  // namespace ctrlgen
