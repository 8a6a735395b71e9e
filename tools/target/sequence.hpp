// The uniform numbers of tools/target/'s search for inputs, the same on every
// machine: no libc, no <random> (whose distributions differ between libraries).
#pragma once

#include <cstdint>

namespace target {

// x_{k+1} = 1664525 x_k + 1013904223: uniform numbers without libc.
struct Sequence {
    std::uint32_t state = 12345;
    double uniform(double lo, double hi) {
        state = 1664525u * state + 1013904223u;
        return lo + (hi - lo) * static_cast<double>(state >> 8) / 16777216.0;
    }
};

}  // namespace target
