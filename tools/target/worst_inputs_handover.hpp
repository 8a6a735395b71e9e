// The law `handover` of tools/target/worst_inputs_test.sh: a law that
// remembers its mode, whose mode `jump` is reached only from `high`, so that
// which handovers (previous mode, mode) the search takes is known: every one
// but those into `jump` from another mode than `high`. `low` where y1 <= 0,
// `high` where y1 > 0, `jump` where y1 > 1 after a call in `high`, `fault`
// on a non-finite measurement.
#pragma once

#include "worst_inputs_test.hpp"

namespace worst_inputs_test {

namespace handover {

template <typename Scalar>
struct Gains {
    Scalar above = Scalar(1);
};

enum class Mode : std::uint8_t { low = 0, high = 1, jump = 2, fault = 3 };

template <typename Scalar>
struct Control {
    ctrlgen::Vector<Scalar, 1> u;
    Mode mode;
};

struct Memory {
    Mode mode = Mode::low;
};

using reachable::Measurements;
using reachable::measure;
template <typename Scalar>
using ControllerMemory = Memory;

template <typename Scalar>
inline void prepare(Memory&, Scalar) noexcept {}

template <typename Scalar>
inline Control<Scalar> step(const Params<Scalar>& p, const Gains<Scalar>& c, const Measurements<Scalar>& y, Memory& memory,
                            Scalar) noexcept {
    Control<Scalar> out{};
    if (!ctrlgen::all_finite(y)) out.mode = Mode::fault;
    else if (memory.mode == Mode::high && y[0] > c.above) out.mode = Mode::jump;
    else out.mode = y[0] > Scalar(0) ? Mode::high : Mode::low;
    memory.mode = out.mode;
    out.u[0] = p.Km * y[0];
    return out;
}

}  // namespace handover

}  // namespace worst_inputs_test
