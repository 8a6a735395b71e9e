// The observability sections of `analyze` and `eval`
// (analysis/observability.hpp): one per [[observer]] of the spec (its
// `measurements`) and one for `--measure y1,y2` when given. Built as a JSON
// view and rendered as text from it, as the other sections are.
#pragma once

#include "cli/point.hpp"
#include "spec/model.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace ctrlgen::cli {

// What is measured, and who asks: "observer `hg`" or "--measure".
struct MeasuredChoice {
    std::string of;
    std::vector<size_t> measured;  // indices into Model::outputs; empty: the observer's key is unreadable
};

// Every [[observer]]'s measurements, then `--measure`'s (its text, empty when
// not given: comma-separated output names; an unknown or repeated name is a
// UsageError).
std::vector<MeasuredChoice> measured_choices(const Model& model, const std::string& measure, const std::string& verb);

// analyze: per choice of, measurements, rank, states, indices, rows (output,
// order, function), determinant, drops_where, dropped_factors, summary,
// normal_form (available, diagnostic or coordinates (name, expression),
// singular_set, last_rows, input_dependence).
nlohmann::json observability_view(const Model& model, const std::vector<MeasuredChoice>& choices);
std::string observability_text(const nlohmann::json& view);

// eval: per choice of, measurements, states, rank at the point,
// smallest_singular_value and largest_singular_value of the rows scaled per
// state (or a diagnostic where an entry has no value there).
nlohmann::json observability_at_view(const Model& model, const std::vector<MeasuredChoice>& choices, const Point& point);
std::string observability_at_text(const nlohmann::json& view);

}  // namespace ctrlgen::cli
