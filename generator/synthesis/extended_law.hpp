// A static linearizing method run on the dynamic extension of the plant
// (analysis/dynamic_extension.hpp): the method designs its law on the
// extended model, and the law is folded back onto the spec's plant: the
// extension states become the law's own states (integrators, so that step()
// advances them with the new inputs held; Memory holds them; they hold while
// an input is at its limit), the new inputs w become signals, and each input
// of the plant is what the extension makes of it (the integrator's state
// for a delayed input).
#pragma once

#include "analysis/analyses.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"

namespace ctrlgen {

using Method = Law (*)(const Model&, const ControllerRequest&, Analyses&);

// The law `method` designs for the controller of `keys` (without its
// `dynamic_extension` key) on the extension `extended` (of the outputs the
// controller holds), folded back onto keys.model(). Refuses (keys.fail) where
// the algorithm fails, where the decoupling matrix was regular already, and
// band laws (one mode only).
Law extended_law(const ControllerKeys& keys, Analyses::Extended& extended, Method method);

// For a refusal of a singular decoupling matrix: the sentence proposing
// `dynamic_extension = true` when the algorithm makes the matrix regular
// for these outputs, empty otherwise.
std::string extension_proposal(Analyses& analyses, const std::vector<size_t>& outputs);

}  // namespace ctrlgen
