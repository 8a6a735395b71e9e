// What tools/target/harness.cpp (on the target) and tools/target/worst_inputs.cpp
// (on the host) share of one generated law: its namespaces and scalar, the
// period, the call the harness measures, and the states of the spec's
// operating region the search for inputs starts from. Built with the
// harness's macros: -DCTRLGEN_SPEC=amb_flux3 -DCTRLGEN_CONTROLLER=fl
// -DCTRLGEN_HEADER='"amb_flux3/fl.hpp"' [-DCTRLGEN_SCALAR=double]
// [-DCTRLGEN_COEFFICIENTS] [-DCTRLGEN_OBSERVER=ekf
// -DCTRLGEN_MEASURED=spec::output::y,...: the law's loop step(p, c, oc, y,
// loop, dt), estimator and law in one call, on the observer's measurements y,
// the model's outputs of those names].
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include CTRLGEN_HEADER
#include "sequence.hpp"

#ifndef CTRLGEN_SCALAR
#define CTRLGEN_SCALAR float
#endif

namespace target {

namespace spec = CTRLGEN_SPEC;
namespace law = CTRLGEN_SPEC::CTRLGEN_CONTROLLER;
using Scalar = CTRLGEN_SCALAR;

// The control period the harness runs the law at: 20 kHz.
constexpr Scalar kPeriod = Scalar(5e-5);

#ifdef CTRLGEN_OBSERVER
namespace observer = CTRLGEN_SPEC::CTRLGEN_OBSERVER;
using ObserverGains = observer::Gains<Scalar>;
using Measurement = observer::MeasurementVector<Scalar>;  // what the observer reads: y
using Memory = law::Loop<Scalar>;                         // the law's memory, the observer's, the inputs in flight
#else
struct ObserverGains {};  // a law alone has no observer
using Measurement = law::Measurements<Scalar>;
using Memory = law::ControllerMemory<Scalar>;
#endif

// The coefficients computed ahead (-DCTRLGEN_COEFFICIENTS), as firmware computes them when a
// parameter or gain changes: the law's k, and for a loop the observer's ok beside it.
#if defined(CTRLGEN_COEFFICIENTS) && defined(CTRLGEN_OBSERVER)
struct Coefficients {
    law::Coefficients<Scalar> k;
    observer::Coefficients<Scalar> ok;
};
inline Coefficients coefficients_of(const spec::Params<Scalar>& p, const law::Gains<Scalar>& c,
                                    const ObserverGains& oc) noexcept {
    return {law::coefficients(p, c), observer::coefficients(p, oc)};
}
#elif defined(CTRLGEN_COEFFICIENTS)
using Coefficients = law::Coefficients<Scalar>;
inline Coefficients coefficients_of(const spec::Params<Scalar>& p, const law::Gains<Scalar>& c,
                                    const ObserverGains&) noexcept {
    return law::coefficients(p, c);
}
#else
struct Coefficients {};  // the plain call has none
#endif

// The call measured: step() with the coefficients computed ahead under
// -DCTRLGEN_COEFFICIENTS, the loop step() with the observer under
// -DCTRLGEN_OBSERVER (with both, step(k, ok, p, c, oc, y, loop, dt)), else the
// plain step(p, c, y, memory, dt). The host's
// search for inputs calls the same, so that it sees the modes the target runs.
inline auto step_once(const Coefficients& k, const spec::Params<Scalar>& p, const law::Gains<Scalar>& c,
                      const ObserverGains& oc, const Measurement& y, Memory& memory) noexcept {
    static_cast<void>(k), static_cast<void>(oc);
#if defined(CTRLGEN_OBSERVER) && defined(CTRLGEN_COEFFICIENTS)
    return law::step(k.k, k.ok, p, c, oc, y, memory, kPeriod);
#elif defined(CTRLGEN_OBSERVER)
    return law::step(p, c, oc, y, memory, kPeriod);
#elif defined(CTRLGEN_COEFFICIENTS)
    return law::step(k, p, c, y, memory, kPeriod);
#else
    return law::step(p, c, y, memory, kPeriod);
#endif
}

// What firmware does before its control loop: a law with linear states (or an observer)
// computes its discretisation for the period.
inline void prepare_memory(Memory& memory) noexcept {
#ifdef CTRLGEN_OBSERVER
    law::prepare(memory.law, kPeriod);
    observer::prepare(memory.estimator, kPeriod);
#else
    law::prepare(memory, kPeriod);
#endif
}

// What the call reads when the plant is in state x: the law's measure(), or the model's
// outputs the observer measures.
template <class Params>
Measurement measure(const Params& p, const spec::StateVector<Scalar>& x) noexcept {
#ifdef CTRLGEN_OBSERVER
    constexpr int kMeasured[] = {CTRLGEN_MEASURED};
    static_assert(sizeof kMeasured / sizeof kMeasured[0] == Measurement::size());
    const auto all = spec::outputs(p, x);
    Measurement y{};
    for (int k = 0; k < y.size(); ++k) y[k] = all[kMeasured[k]];
    return y;
#else
    return law::measure(p, x);
#endif
}

// A state of the spec's operating region (as tests/allocation/test_allocation.cpp),
// told apart by the spec's parameters and size.
template <class P>
spec::StateVector<Scalar> region(Sequence& s) {
    spec::StateVector<Scalar> x{};
    constexpr double gap = 0.9, velocity = 0.05, flux = 1.5e-3;
    const P p{};
    auto u = [&](double bound) { return static_cast<Scalar>(s.uniform(-bound, bound)); };
    if constexpr (requires { p.mc; }) {  // cart_pole_lqr: a box around the upright
        const double scale[4] = {1, 2, 0.9, 2};
        for (int i = 0; i < 4; ++i) x[i] = u(scale[i]);
    } else if constexpr (spec::kStates == 6 && requires { p.eps; }) {  // pvtol_hover: near hover
        for (int i = 0; i < 6; ++i) x[i] = u(0.5);
    } else if constexpr (requires { p.eps; }) {  // tora_lqr: a box around the origin
        const double scale[4] = {5, 2, 3.14159, 2};
        for (int i = 0; i < 4; ++i) x[i] = u(scale[i]);
    } else if constexpr (requires { p.lc1; }) {  // acrobot_lqr: near the upright
        x = {{static_cast<Scalar>(1.5708 + s.uniform(-0.3, 0.3)), u(0.3), u(2), u(2)}};
    } else if constexpr (requires { p.s0; } && spec::kStates == 3) {  // amb_flux3: 1 in 8 in the band |x3| <= 1e-6
        const double band = s.uniform(0, 1) < 0.125 ? 1e-6 : flux;
        x = {{u(gap * p.s0), u(velocity), u(band)}};
    } else if constexpr (requires { p.s0; }) {  // amb_selfsensing4
        x = {{u(gap * p.s0), u(velocity), u(flux), u(flux)}};
    } else if constexpr (requires { p.l1; } && spec::kStates == 4) {  // two_link_arm
        for (int i = 0; i < 2; ++i) x[i] = u(3.1), x[i + 2] = u(3);
    } else if constexpr (requires { p.L0; }) {  // levitated_ball, as regions.hpp: 1 in 4 in the band |x3| <= 0.01 A
        const double gap = s.uniform(0.01, 0.1);
        const bool band = s.uniform(0, 1) < 0.25;
        const double holding = std::sqrt(2 * p.m * p.g0 / (p.L0 * p.a)) * (p.a + gap);
        x = {{static_cast<Scalar>(gap), u(velocity * 10), band ? u(0.01) : static_cast<Scalar>(s.uniform(0, 2 * holding))}};
    } else if constexpr (requires { p.l1; }) {  // planar_arm3
        for (int i = 0; i < 3; ++i) x[i] = u(3.1), x[i + 3] = u(3);
    } else if constexpr (requires { p.Km; }) {  // dc_motor_speed, as regions.hpp
        x = {{u(3), u(30)}};
    } else if constexpr (requires { p.R0; }) {  // thermal_plant, as regions.hpp: 280 K to 520 K
        x = {{static_cast<Scalar>(s.uniform(280, 520))}};
    } else if constexpr (requires { p.A; } && spec::kStates == 1) {  // tank_level: levels of 5 cm to 5 m
        x = {{static_cast<Scalar>(s.uniform(0.05, 5))}};
    } else if constexpr (requires { p.MgL; }) {  // flexible_joint, as regions.hpp: angles within 1 rad, rates 3 rad/s
        x = {{u(1), u(3), u(1), u(3)}};
    } else if constexpr (requires { p.Ix; }) {  // quadrotor, as regions.hpp: positions, attitudes within 0.5 rad
        for (int i = 0; i < spec::kStates; ++i) x[i] = u(i < 3 ? 2 : i < 6 ? 0.5 : 1);
    } else if constexpr (requires { p.eps; }) {  // pvtol
        x = {{u(2), u(2), u(0.5), u(1), u(1), u(1)}};
    } else if constexpr (std::is_empty_v<P> && spec::kStates == 3) {  // unicycle
        x = {{u(5), u(5), u(3.14)}};
    } else if constexpr (requires { p.g; p.l; } && spec::kStates == 2) {  // pendulum: its [[state]] ranges
        x = {{u(3.2), u(20)}};
    } else if constexpr (spec::kStates == 2) {  // amb_switching_axis
        x = {{u(gap * p.X0), u(velocity)}};
    } else if constexpr (spec::kStates == 4) {  // amb_voltage1
        x = {{u(gap * p.X0), u(velocity), u(1), u(1)}};
    } else if constexpr (spec::kStates == 8) {  // amb_flywheel
        for (int i = 0; i < 8; ++i) x[i] = i < 4 ? u(gap * 0.0005) : u(velocity);
    } else {  // amb_voltage4
        const double t = 0.4 * gap * p.X0, tilt = t / p.l;
        const double scale[8] = {t, velocity, t, velocity, tilt, velocity / p.l, tilt, velocity / p.l};
        for (int i = 0; i < 8; ++i) x[i] = u(scale[i]);
        for (int i = 8; i < spec::kStates; ++i) x[i] = u(1);
    }
    return x;
}

}  // namespace target
