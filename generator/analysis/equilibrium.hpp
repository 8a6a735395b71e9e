// The equilibrium where a controller holds its outputs: a state x* and an
// input u* with rate(x*, u*, d = 0) = 0 and h(x*) = y*, inside the model's
// domain (every rate and output finite there: square roots of non-negative
// numbers, logs of positive ones, no division by zero). The zero dynamics are
// judged there (analysis/zero_dynamics.hpp), not at x = 0, which need not be
// an equilibrium nor in the domain.
//
// Found by a damped Gauss-Newton search on [rate; h - y*] over (x, u) from a
// fixed sequence of starts: the spec's [operating_point] (a hint; what it
// leaves out starts at 0), the origin, then starts whose magnitudes are
// spread over the decades of the parameters' values, first in the positive
// orthant (levels, concentrations, speeds), then with mixed signs. The hint's
// or the origin's solution is taken when they converge; otherwise the one
// nearest the origin. Every start and its order depend on names and numbers
// only, never on GiNaC's term order. See docs/zero-test.md.
#pragma once

#include "spec/model.hpp"

#include <ginac/ginac.h>

#include <string>
#include <vector>

namespace ctrlgen {

struct Equilibrium {
    bool found = false;
    std::vector<double> x;          // per state
    std::vector<double> u;          // per input
    std::string how;                // where the search that found it started
    size_t distinct = 0;            // distinct equilibria the search met (this one included)
    // Without an [operating_point] that converged: the other equilibria met,
    // nearest first (at most 5); the zero dynamics are judged at each.
    std::vector<Equilibrium> others;
    std::string diagnostic;         // why none was found
};

// Outputs h and their set points y*, one each.
// `every_start` false: stop at the first equilibrium met, the origin's when it
// converges (outputs with no zero dynamics, whose verdict no other
// equilibrium changes).
Equilibrium find_equilibrium(const Model& model, const std::vector<GiNaC::ex>& outputs, const std::vector<double>& set_point,
                             bool every_start = true);

// value rounded to `digits` significant digits (0 stays 0): what a search or
// an eigenvalue solver computed, without the last bits that follow the order
// GiNaC's terms were summed in.
double round_to_digits(double value, int digits);

// A computed number in 6 digits, the same in every run although its last
// bits follow the order the terms were summed in (GiNaC's term order).
std::string stable_text(double value);

// "x1 = 0.05, x2 = 0, x3 = 6.26; v = 6.26": the point in the spec's names.
std::string equilibrium_text(const Model& model, const Equilibrium& e);

}  // namespace ctrlgen
