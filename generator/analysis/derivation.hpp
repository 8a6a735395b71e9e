// Everything the analysis derives for a model and a choice of outputs, in the
// order a person checks it: Lie derivatives, relative degrees, decoupling
// matrix and singular set, normal form and zero dynamics.
#pragma once

#include "analysis/decoupling.hpp"
#include "analysis/normal_form.hpp"
#include "analysis/relative_degree.hpp"
#include "analysis/zero_dynamics.hpp"
#include "spec/model.hpp"

#include <string>
#include <vector>

namespace ctrlgen {

struct Derivation {
    std::vector<std::string> output_names;
    std::vector<OutputDegree> outputs;
    // At the origin x = 0 with the spec's parameters: for zero-bias bearings
    // the operating point is on the singular set, and this says so.
    std::vector<PointDegree> at_origin;
    Decoupling decoupling;
    NormalForm normal_form;
    // At the equilibrium with the outputs at default_set_point(): h at the
    // spec's [operating_point], or 0.
    ZeroDynamicsVerdict zero_dynamics;
};

// Outputs by index into model.outputs; empty means all of them.
Derivation derive(const Model& model, const std::vector<size_t>& outputs = {});
// Any outputs y_i = h_i(x), named: candidate flat outputs, for instance.
Derivation derive(const Model& model, const std::vector<std::string>& names, const std::vector<GiNaC::ex>& outputs);
// The same from the outputs' relative degrees, already derived.
Derivation derive(const Model& model, const std::vector<std::string>& names, std::vector<OutputDegree> degrees);

}  // namespace ctrlgen
