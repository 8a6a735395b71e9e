// Fixed-step closed-loop simulation: the plant integrated with RK4 while the
// law's input is held over each step (zero-order hold, as firmware does).
// No heap: everything is on the stack and passed by value.
#pragma once

#include "ctrlgen/runtime.hpp"

namespace ctrlgen {

// Runs from t = 0 to t_end with step h. control(t, x) returns the input held
// over [t, t + h); plant(t, x, u) returns dx/dt; observe(t, x, u) is called at
// the start of every step with the input it applies, and once at the end with
// the final state (u then is the last input). Returns the final state.
template <typename Scalar, int N, typename Control, typename Plant, typename Observe>
Vector<Scalar, N> simulate(Vector<Scalar, N> x, Scalar t_end, Scalar h, const Control& control, const Plant& plant,
                           const Observe& observe) noexcept {
    const long steps = static_cast<long>(t_end / h + Scalar(0.5));
    decltype(control(Scalar(0), x)) u{};
    for (long k = 0; k < steps; ++k) {
        const Scalar t = static_cast<Scalar>(k) * h;
        u = control(t, x);
        observe(t, x, u);
        const auto rate = [&](Scalar tau, const Vector<Scalar, N>& s) { return plant(tau, s, u); };
        x = rk4_step(rate, t, x, h);
    }
    observe(static_cast<Scalar>(steps) * h, x, u);
    return x;
}

}  // namespace ctrlgen
