// The numbers of the generated code, checked before anything is printed:
// every one must be 0 or a normal double (symbolic/double_range.hpp). A
// folded parameter (1/m with m = 1e-320 folded is 1e320), a product of
// constants (1e308 * 10), a derivative the emitter writes (the Jacobians of
// model.hpp) or a law's coefficient can leave that range although every
// number the spec wrote is inside it; the emitter would print `inf`, which
// does not compile, or a subnormal. Each is a SpecError at the line that
// causes it: the folded parameter's when folding it is what leaves the range,
// else the expression's (a state's rate, an output, a definition) or the
// controller's.
#pragma once

#include "spec/model.hpp"
#include "synthesis/law.hpp"

namespace ctrlgen {

// The model's expressions as model.hpp prints them: definitions,
// intermediates, f, g, the rates, the outputs and their Jacobians.
void check_model_numbers(const Model& model);

// The exponents made of parameters (10^m) at `values` (parameter == number:
// eval's --set), which the analyses compute powers with exactly: each at most
// kMaxPrintedExponent in magnitude, else a SpecError at the expression that
// ends with `given` (" (given with --set)"). check_model_numbers() does this
// at the spec's values.
void check_parameter_exponents(const Model& model, const GiNaC::lst& values, const std::string& given);

// A law's expressions as its header prints them: signals, decisions, guards,
// outputs, state derivatives, input ranges.
void check_law_numbers(const Model& model, const ControllerRequest& request, const Law& law);

}  // namespace ctrlgen
