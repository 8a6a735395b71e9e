// What `analyze` shows of a compiled spec, built once as one structured view
// (the JSON `analyze --json` prints) and rendered as text from that view, so
// that the text and the JSON cannot disagree. Every expression in the view is
// the canonical printer's text (symbolic/canonical.hpp), independent of
// GiNaC's term order.
#pragma once

#include "cli/point.hpp"
#include "pipeline.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace ctrlgen::cli {

// model, title, states, inputs, disturbances (names); definitions (name,
// expression; "intermediate": true for the ones the reader made of a
// mass-matrix block); f, g; outputs (name, relative_degree or null with a
// diagnostic, relative_degree_at_origin or null with diagnostic_at_origin,
// lie_f, lg_lf); decoupling_matrix (rows, or null), b (L_f^r h, one per
// output), determinant, singular_set, dropped_factors (factor, reason: what
// the singular set leaves out, proved), linearizing_law (u = A^-1 (v - b), where
// A is square and not singular everywhere), diagnostic; normal_form
// (available, diagnostic or coordinates, inverse, linear_part,
// internal_dynamics, zero_dynamics, stable, stability); flatness (computed,
// dimensions, H, integrable, chains, static_feedback_linearizable,
// candidates, diagnostic); dynamic_extension (per extension the pipeline ran:
// outputs, regular, summary, steps, states, inputs, relative_degrees,
// singular_set; analysis/dynamic_extension.hpp); with a point, linearization (linearization.hpp)
// there.
nlohmann::json analysis_view(const Compiled& compiled, const Point* at = nullptr);

// verdict (none, stable, unstable, marginal, undecided), text, set_point,
// equilibrium (states, inputs by name, found_from, distinct), singular_at_equilibrium,
// eigenvalues ([re, im] each), method (symbolic or numeric).
nlohmann::json zero_dynamics_view(const Model& model, const ZeroDynamicsVerdict& verdict);

// The view as the text `analyze` prints.
std::string analysis_text(const nlohmann::json& view);

}  // namespace ctrlgen::cli
