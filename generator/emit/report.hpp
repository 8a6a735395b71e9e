// The derivation report (generated/NAME/derivation.md): the equations in the
// order a person checks them against a paper.
#pragma once

#include "analysis/derivation.hpp"
#include "analysis/flatness.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"
#include "synthesis/observer.hpp"

#include <string>
#include <vector>

namespace ctrlgen {

std::string derivation_report(const Model& model, const Derivation& derivation, const FlatnessAnalysis* flatness,
                              const std::vector<Law>& laws, const std::vector<Observer>& observers = {});

}  // namespace ctrlgen
