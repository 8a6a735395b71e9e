// The synthesis methods by name: each is one file in this folder and returns a Law.
#pragma once

#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <string>
#include <vector>

namespace ctrlgen {

Law io_linearization(const Model& model, const ControllerRequest& request);
Law flat_linearization(const Model& model, const ControllerRequest& request);
Law adaptive_output_backstepping(const Model& model, const ControllerRequest& request);
Law pid(const Model& model, const ControllerRequest& request);
Law output_feedback_backstepping(const Model& model, const ControllerRequest& request);

std::vector<std::string> method_names();
// The Law for one [[controller]]; an unknown method is a SpecError at `method`.
Law synthesise(const Model& model, const ControllerRequest& request);

}  // namespace ctrlgen
