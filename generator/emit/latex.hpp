// LaTeX for the derivation report, from the canonical form (deterministic).
#pragma once

#include <ginac/ginac.h>

#include <string>

namespace ctrlgen {

std::string latex(const GiNaC::ex& e);
// x3 -> x_{3}, mu0 -> \mu_{0}, alpha_y_0 -> \alpha_{y,0}.
std::string latex_symbol(const std::string& name);

}  // namespace ctrlgen
