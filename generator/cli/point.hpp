// The point `eval --at ... --set ...` and `analyze --at ...` evaluate at:
// states, inputs and disturbances (0 where --at does not name them) and the
// parameters (the spec's values where --set does not name them).
#pragma once

#include "spec/model.hpp"

#include <ginac/ginac.h>
#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

namespace ctrlgen::cli {

struct Point {
    // Every state, input and disturbance by name, with its value.
    std::map<std::string, double> variables;
    // The tracking laws' references (`<output>_d<k>`) --at may give, 0 where
    // it does not (regulation).
    std::map<std::string, double> references;
    // The same references as the exact rationals --at gives (0.1 is 1/10).
    std::map<std::string, GiNaC::numeric> exact_references;
    // parameter == value, then state, input and disturbance == value, every
    // value an exact rational (the decimal typed, or the spec's): what
    // value() and sign_at() substitute.
    GiNaC::lst substitution;

    // e at the point: in double where its error bound tells it from 0,
    // otherwise exactly (exact_value_at(): exact rationals, transcendental
    // constants in 80 digits, 0 where it is exactly 0); NaN where it has no
    // value there (a pole, a symbol left free).
    double value(const GiNaC::ex& e) const;
};

// From the text of --at and --set (either may be empty). A malformed item, a
// name given twice, an unknown name or one given to the wrong option is a
// UsageError; parameters that make part of the model undefined (--set m=0
// where the rates divide by m) are a SpecError at that part.
Point point_of(const Model& model, const std::string& at, const std::string& set,
               const std::vector<std::string>& references = {});

// A number as JSON: null where it is not finite (JSON has no NaN).
nlohmann::json number(double v);

}  // namespace ctrlgen::cli
