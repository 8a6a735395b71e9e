// The law `unreachable` of tools/target/worst_inputs_test.sh: reachable's modes
// (worst_inputs_test.hpp) and one more, `never`, that no input reaches.
#pragma once

#include "worst_inputs_test.hpp"

namespace worst_inputs_test {

namespace unreachable {

using reachable::Gains;
using reachable::Measurements;
using reachable::measure;
using reachable::ControllerMemory;
using reachable::prepare;

enum class Mode : std::uint8_t { near = 0, far = 1, limited = 2, wound = 3, fault = 4, never = 5 };

template <typename Scalar>
struct Control {
    ctrlgen::Vector<Scalar, 1> u;
    Mode mode;
};

template <typename Scalar>
inline Control<Scalar> step(const Params<Scalar>& p, const Gains<Scalar>& c, const Measurements<Scalar>& y,
                            ControllerMemory<Scalar>& memory, Scalar dt) noexcept {
    Control<Scalar> out{};
    out.mode = reachable::classify<Mode>(c, y, memory, dt);
    out.u[0] = p.Km * y[0];
    return out;
}

}  // namespace unreachable

}  // namespace worst_inputs_test
