// spec: TOML text -> Model. Strict: every unknown key, unknown name, duplicate,
// cycle or non-affine rate is a SpecError naming file, line, key and name.
#pragma once

#include "spec/model.hpp"

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

Model parse_spec_file(const std::string& path);
Model parse_spec(const std::string& text, const std::string& file);

// "`a`", "`a` or `b`", "`a`, `b` or `c`": alternatives in an error message.
std::string one_of(const std::vector<std::string>& names);

// A part of the model that is undefined once some parameters are numbers:
// a division by something that is then 0 whatever the state (u/m with m = 0),
// or a function at its pole (log(m) with m = 0).
struct UndefinedPart {
    Location where;        // the expression's key
    std::string owner;     // "key `rate` of [[state]] `x2`"
    GiNaC::ex part;        // the smallest undefined subexpression
    std::string reason;    // "division by zero", "log(0)"
    std::vector<std::string> zero_parameters;  // the parameters of `part` with their values: "`m` = 0"
};
// The first such part of the definitions, rates, mass matrices and outputs
// with the parameters that `values` (parameter == number) sets to 0
// substituted, or nothing.
std::optional<UndefinedPart> undefined_with(const Model& model, const GiNaC::lst& values);
// "`1/m` is undefined (division by zero) with the parameter `m` = 0".
std::string describe(const UndefinedPart& part);

// A GiNaC expression from spec text over the model's symbols; `context`
// names the key and its owner for the error message.
GiNaC::ex parse_expression(const Model& model, const std::string& text, const Location& where,
                           const std::string& context);

}  // namespace ctrlgen
