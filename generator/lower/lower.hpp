// The lowering: a Model and its Laws into the lowered program
// (lower/program.hpp), every decision about the generated code made here,
// none in a printer.
#pragma once

#include "lower/program.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"
#include "synthesis/observer.hpp"

namespace ctrlgen::lower {

// The plant's module: sizes, indices, Params, and drift, input_matrix, rate,
// outputs, state_jacobian and output_jacobian.
Module lower_model(const Model& model, const LoweringOptions& options = {});

// A law's module: Gains, Reference, Output, Control, Memory, Coefficients,
// the Mode, and evaluate(), control(), prepare(), step() (controller_rates()
// for a law with states), coefficients(), measure() and design_matches(), in
// two variants where the parameters' coefficients can be computed ahead.
Module lower_law(const Model& model, const Law& law, const LoweringOptions& options = {});

// An observer's module: Gains, Memory, Estimate, the Mode, the measurement
// indices, prepare(memory, dt) and update(p, c, y, u, memory, dt).
Module lower_observer(const Model& model, const Observer& observer);

// "NAME.toml (sha256 ...)": which spec, which bytes.
std::string spec_identity(const Model& model);

}  // namespace ctrlgen::lower
