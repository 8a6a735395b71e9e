// spec: TOML text -> Model. Strict: every unknown key, unknown name, duplicate,
// cycle or non-affine rate is a SpecError naming file, line, key and name.
#pragma once

#include "spec/model.hpp"

#include <string>
#include <vector>

namespace ctrlgen {

Model parse_spec_file(const std::string& path);
Model parse_spec(const std::string& text, const std::string& file);

// "`a`", "`a` or `b`", "`a`, `b` or `c`": alternatives in an error message.
std::string one_of(const std::vector<std::string>& names);

// True for a valid C++ identifier that is not a keyword.
// A GiNaC expression from spec text over the model's symbols; `context`
// names the key and its owner for the error message.
GiNaC::ex parse_expression(const Model& model, const std::string& text, const Location& where,
                           const std::string& context);

}  // namespace ctrlgen
