// The synthesis methods by name: each is one file in this folder and returns a Law.
#pragma once

#include "analysis/analyses.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <string>
#include <vector>

namespace ctrlgen {

Law io_linearization(const Model& model, const ControllerRequest& request, Analyses& analyses);
Law flat_linearization(const Model& model, const ControllerRequest& request, Analyses& analyses);
Law adaptive_output_backstepping(const Model& model, const ControllerRequest& request, Analyses& analyses);
// A PID on one output of any plant; with the keys of the coil pair's PID
// (bias, current_limit, ...) the same law as biased_pid.
Law pid(const Model& model, const ControllerRequest& request, Analyses& analyses);
Law biased_pid(const Model& model, const ControllerRequest& request, Analyses& analyses);
Law output_feedback_backstepping(const Model& model, const ControllerRequest& request, Analyses& analyses);
Law backstepping(const Model& model, const ControllerRequest& request, Analyses& analyses);
// Linear designs at an equilibrium (synthesis/linear_design.hpp).
Law lqr(const Model& model, const ControllerRequest& request, Analyses& analyses);
Law pole_placement(const Model& model, const ControllerRequest& request, Analyses& analyses);

std::vector<std::string> method_names();
// The Law for one [[controller]]; an unknown method is a SpecError at `method`.
Law synthesise(const Model& model, const ControllerRequest& request, Analyses& analyses);
// The same with analyses of its own (one controller on its own).
Law synthesise(const Model& model, const ControllerRequest& request);

}  // namespace ctrlgen
