// ctrlgen runtime: what generated code and simulations share. Header-only,
// C++17, no heap, no exceptions: fixed-size vectors, sign and saturation,
// a fixed-step RK4 integrator.
#pragma once

#include <cmath>
#include <cstdint>

#define CTRLGEN_RUNTIME_VERSION 1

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

}  // namespace ctrlgen
