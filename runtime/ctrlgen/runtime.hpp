// ctrlgen runtime: what generated code and simulations share. Header-only,
// C++17, no heap, no exceptions: fixed-size vectors, sign and saturation,
// fixed-step RK4 and Heun integrators and the exact discretisation of linear
// states.
#pragma once

#include <cmath>
#include <cstdint>
#include <utility>

#define CTRLGEN_RUNTIME_VERSION 5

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

// True when every entry of v and every further scalar is finite (no NaN,
// no infinity). x - x is 0 for a finite x and NaN otherwise, so one sum
// tells for all: two additions an entry and one comparison, no branch per
// entry (each mode of a generated law tests its inputs and the measurements
// a NaN could hide in with it, once per call). The sum starts at -0, which
// adding x leaves x (a compiler may drop that addition; from +0 it may not).
// It needs IEEE arithmetic: -ffast-math or -ffinite-math-only let the
// compiler assume the answer.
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
    if constexpr (N >= 4) {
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
