// The lowering: a Model and its Laws into the lowered program
// (lower/program.hpp), every decision about the generated code made here,
// none in a printer.
#pragma once

#include "lower/program.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

namespace ctrlgen::lower {

// The plant's module: sizes, indices, Params, and drift, input_matrix, rate,
// outputs, state_jacobian and output_jacobian.
Module lower_model(const Model& model);

// Choices of the lowering that the measurements make (docs/performance.md,
// "One body per variant"); the default is what ctrlgen generates, the others
// keep the alternatives available, to measure them side by side.
struct LoweringOptions {
    // Which of evaluate, control, step and controller_rates have a body of
    // their own in both variants (without k, reading p and c; with k, reading
    // the coefficients): `both` (each body twice); `plain_forwards` (the call
    // without k computes k = coefficients(p, c) and calls the one with k);
    // `k_forwards` (the call with k calls the one without, p and c); or
    // `by_rule`, as lower_law() decides per law (one_body_rule(): k_forwards
    // for a law without coefficients, else both).
    enum class Bodies : std::uint8_t { by_rule, both, plain_forwards, k_forwards };
    Bodies bodies = Bodies::by_rule;
};

// A law's module: Gains, Reference, Output, Control, Memory, Coefficients,
// the Mode, and evaluate(), control(), prepare(), step() (controller_rates()
// for a law with states), coefficients(), measure() and design_matches(), in
// two variants where the parameters' coefficients can be computed ahead.
Module lower_law(const Model& model, const Law& law, const LoweringOptions& options = {});

// "NAME.toml (sha256 ...)": which spec, which bytes.
std::string spec_identity(const Model& model);

}  // namespace ctrlgen::lower
