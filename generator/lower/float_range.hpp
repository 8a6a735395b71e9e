// Which parameter-only parts of a lowered function a float cannot hold: each
// expression of the function that reads only the given places (Params and
// Gains at the spec's values), run by the interpreter in double as the code
// computes it, whose value is beyond float's range (3.4e38) or a float
// subnormal (below 1.2e-38, not 0). An instantiation in float must not
// compile there (Function::outside_float); this is what ExpressionGraph's
// own double walk over its parameter-only nodes decides today, from the
// program instead of the graph, so that one evaluator serves.
#pragma once

#include "lower/interpreter.hpp"

#include <vector>

namespace ctrlgen::lower {

struct OutsideFloat {
    ExprId expression;  // the node (a printer spells it for the message)
    double value;       // its value in double
};

// In the order the function's statements reach them, each node once; a node
// that reads anything but `values` (a measurement, a local, a state) is not
// parameter-only, nor is one that calls a function of the module or a kernel
// that writes its arguments.
std::vector<OutsideFloat> outside_float_range(const Module& module, const Function& f,
                                              const Interpreter<double>::Bindings& values);
// The same of statements not yet in a function (a block as it is lowered).
std::vector<OutsideFloat> outside_float_range(const Module& module, const Block& block,
                                              const Interpreter<double>::Bindings& values);

}  // namespace ctrlgen::lower
