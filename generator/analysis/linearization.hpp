// The plant's Jacobians for a linearisation at a point, as expressions:
// A = d rate/dx (the full rate: inputs and disturbances as symbols), B = g(x)
// = d rate/du, C = dh/dx of the given outputs. `analyze --at`/`eval` evaluate
// them at their point (cli/linearization.cpp), the linear designs at their
// equilibrium (synthesis/linear_design.cpp).
#pragma once

#include "analysis/lie.hpp"
#include "spec/model.hpp"

#include <ginac/ginac.h>

#include <algorithm>
#include <vector>

namespace ctrlgen {

struct LinearizationExpressions {
    GiNaC::matrix A, B;
    GiNaC::matrix C;  // one row per output; a row of zeros when there are none (GiNaC has no empty matrix)
};

inline LinearizationExpressions linearization_expressions(const Model& model, const std::vector<GiNaC::ex>& outputs) {
    const unsigned n = static_cast<unsigned>(model.states.size());
    GiNaC::matrix rates(n, 1), h(static_cast<unsigned>(std::max<size_t>(outputs.size(), 1)), 1);
    for (unsigned i = 0; i < n; ++i) rates(i, 0) = model.rate(i, 0);
    for (size_t k = 0; k < outputs.size(); ++k) h(static_cast<unsigned>(k), 0) = outputs[k];
    return {jacobian(rates, model.state_symbols()), model.g, jacobian(h, model.state_symbols())};
}

}  // namespace ctrlgen
