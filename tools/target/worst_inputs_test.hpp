// Two laws written by hand in the shape of a generated header, for
// tools/target/worst_inputs_test.sh: what the search of worst_inputs.cpp
// must find, and a mode it cannot, known in advance. The spec has a Km, so that
// law.hpp's region() draws its states as dc_motor_speed's (x1 within 3, x2
// within 30).
//
// `reachable` (here): `near` where |y1| <= 1e-6 (a band the region never draws into:
// the search must scale towards it), `far` elsewhere, `limited` where |y2| > 100
// (beyond the region: the search must scale out), `wound` where the memory's
// integral of y2 exceeds 100 (from its initial 10, at 5e-5 s a call: more
// calls than the search makes, so it must seed the memory), `fault` on a
// non-finite measurement. `unreachable` (worst_inputs_unreachable.hpp, a header
// of its own as each generated law has, with its own Mode enum): the same and a
// mode `never` that no input reaches; the search must fail and name it.
#pragma once

#include <cmath>
#include <cstdint>

#include "ctrlgen/runtime.hpp"

namespace worst_inputs_test {

constexpr int kStates = 2;
template <typename Scalar>
using StateVector = ctrlgen::Vector<Scalar, kStates>;
template <typename Scalar>
struct Params {
    Scalar Km = Scalar(1);
};

namespace reachable {

template <typename Scalar>
struct Gains {
    Scalar band = Scalar(1e-6);
    Scalar limit = Scalar(100);
    Scalar wound = Scalar(100);
};

enum class Mode : std::uint8_t { near = 0, far = 1, limited = 2, wound = 3, fault = 4 };

template <typename Scalar>
struct Control {
    ctrlgen::Vector<Scalar, 1> u;
    Mode mode;
};

template <typename Scalar>
struct Memory {
    Scalar integral = Scalar(10);
};

template <typename Scalar>
using Measurements = StateVector<Scalar>;
template <typename Scalar>
inline Measurements<Scalar> measure(const Params<Scalar>&, const StateVector<Scalar>& x) noexcept {
    return x;
}
template <typename Scalar>
using ControllerMemory = Memory<Scalar>;

template <typename Scalar>
inline void prepare(Memory<Scalar>&, Scalar) noexcept {}

// The mode of y at this memory, and the memory advanced.
template <typename Mode, typename Scalar, typename Memory>
inline Mode classify(const Gains<Scalar>& c, const Measurements<Scalar>& y, Memory& memory, Scalar dt) noexcept {
    if (!ctrlgen::all_finite(y)) return Mode::fault;
    memory.integral += y[1] * dt;
    if (memory.integral > c.wound) return Mode::wound;
    if (std::abs(y[1]) > c.limit) return Mode::limited;
    return std::abs(y[0]) <= c.band ? Mode::near : Mode::far;
}

template <typename Scalar>
inline Control<Scalar> step(const Params<Scalar>& p, const Gains<Scalar>& c, const Measurements<Scalar>& y,
                            Memory<Scalar>& memory, Scalar dt) noexcept {
    Control<Scalar> out{};
    out.mode = classify<Mode>(c, y, memory, dt);
    out.u[0] = p.Km * y[0];
    return out;
}

}  // namespace reachable


}  // namespace worst_inputs_test
