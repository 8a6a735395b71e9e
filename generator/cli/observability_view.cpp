#include "cli/observability_view.hpp"

#include "analysis/lie.hpp"
#include "analysis/observability.hpp"
#include "cli/text.hpp"
#include "cli/usage.hpp"
#include "symbolic/canonical.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

namespace ctrlgen::cli {

using nlohmann::json;

namespace {

// The analysis, or its failure as a diagnostic.
std::optional<Observability> analysed(const Model& model, const MeasuredChoice& choice, json& one) {
    one["of"] = choice.of;
    if (choice.measured.empty()) {
        one["diagnostic"] = "its `measurements` do not name outputs of the model (generate says why)";
        return std::nullopt;
    }
    one["measurements"] = json::array();
    for (size_t i : choice.measured) one["measurements"].push_back(model.outputs[i].name);
    try {
        return observability(model, choice.measured);
    } catch (const ExpressionTooLarge& e) {
        one["diagnostic"] = e.what();
        return std::nullopt;
    }
}

json normal_form_json(const ObservabilityNormalForm& nf, const std::vector<std::string>& inputs) {
    json j{{"available", nf.available}};
    if (!nf.available) {
        j["diagnostic"] = nf.diagnostic;
        return j;
    }
    j["coordinates"] = json::array();
    for (size_t r = 0; r < nf.coordinates.size(); ++r)
        j["coordinates"].push_back({{"name", nf.coordinate_names[r]}, {"expression", to_text(nf.coordinates[r])}});
    j["singular_set"] = json::array();
    for (const SingularFactor& f : nf.singular_set) j["singular_set"].push_back(f.description);
    j["last_rows"] = json::array();
    for (size_t chain = 0; chain < nf.last_rows.size(); ++chain)
        j["last_rows"].push_back(nf.indices[chain] > 0 ? json(to_text(nf.last_rows[chain])) : json(nullptr));
    j["input_dependence"] = nf.input_dependence;
    // Per coordinate its rate: the next coordinate of its chain, or the chain's
    // phi, plus L_g Phi_r u.
    j["rates"] = json::array();
    size_t row = 0;
    for (size_t chain = 0; chain < nf.indices.size(); ++chain)
        for (int k = 0; k < nf.indices[chain]; ++k, ++row) {
            const bool last = k + 1 == nf.indices[chain];
            std::string rate = last ? to_text(nf.last_rows[chain]) : fmt::format("z{}", row + 2);
            for (unsigned i = 0; i < nf.input_gains.cols(); ++i)
                if (!nf.input_gains(static_cast<unsigned>(row), i).is_zero())
                    rate += " + (" + to_text(nf.input_gains(static_cast<unsigned>(row), i)) + ")*" + inputs[i];
            j["rates"].push_back(rate);
        }
    return j;
}

}  // namespace

std::vector<MeasuredChoice> measured_choices(const Model& model, const std::string& measure, const std::string& verb) {
    std::vector<MeasuredChoice> choices;
    for (const ControllerRequest& o : model.observers)
        choices.push_back({"observer `" + o.name + "`", measured_outputs(model, o).value_or(std::vector<size_t>{})});
    if (measure.empty()) return choices;
    MeasuredChoice given{"--measure", {}};
    size_t start = 0;
    while (start <= measure.size()) {
        const size_t comma = std::min(measure.find(',', start), measure.size());
        const std::string name = measure.substr(start, comma - start);
        const auto y = std::find_if(model.outputs.begin(), model.outputs.end(), [&](const Output& out) { return out.name == name; });
        if (y == model.outputs.end()) {
            std::string outputs;
            for (const Output& out : model.outputs) outputs += (outputs.empty() ? "" : ", ") + out.name;
            throw UsageError(verb + ": --measure: `" + name + "` is not an output of the model (outputs: " +
                             (outputs.empty() ? "none" : outputs) + ")");
        }
        const size_t index = static_cast<size_t>(y - model.outputs.begin());
        if (std::find(given.measured.begin(), given.measured.end(), index) != given.measured.end())
            throw UsageError(verb + ": --measure: `" + name + "` is given twice");
        given.measured.push_back(index);
        start = comma + 1;
    }
    choices.push_back(given);
    return choices;
}

json observability_view(const Model& model, const std::vector<MeasuredChoice>& choices) {
    json out = json::array();
    for (const MeasuredChoice& choice : choices) {
        json one;
        const std::optional<Observability> o = analysed(model, choice, one);
        if (o) {
            one["rank"] = o->codistribution.rank;
            one["states"] = o->states;
            one["indices"] = json::object();
            for (size_t i = 0; i < o->names.size(); ++i) one["indices"][o->names[i]] = o->codistribution.indices[i];
            one["rows"] = json::array();
            for (const ObservabilityRow& r : o->codistribution.rows)
                one["rows"].push_back({{"output", o->names[r.output]}, {"order", r.order}, {"function", to_text(r.function)}});
            one["determinant"] = o->full_rank ? json(to_text(o->codistribution.determinant)) : json(nullptr);
            one["drops_where"] = json::array();
            for (const SingularFactor& f : o->codistribution.drops.factors) one["drops_where"].push_back(f.description);
            one["dropped_factors"] = json::array();
            for (const DroppedFactor& f : o->codistribution.drops.dropped)
                one["dropped_factors"].push_back({{"factor", to_text(f.factor)}, {"reason", f.reason}});
            one["summary"] = o->summary;
            std::vector<std::string> inputs;
            for (const Variable& u : model.inputs) inputs.push_back(u.name);
            one["normal_form"] = normal_form_json(o->normal_form, inputs);
        }
        out.push_back(one);
    }
    return out;
}

std::string observability_text(const json& view) {
    std::string s;
    for (const json& one : view) {
        s += "\nobservability (" + values_text(one["of"]) + ")";
        if (one.contains("diagnostic")) {
            s += ": " + values_text(one["diagnostic"]) + "\n";
            continue;
        }
        s += " from " + values_text(one["measurements"]) + ":\n";
        for (const json& r : one["rows"]) {
            const int k = r["order"].get<int>();
            const std::string lie = k == 0 ? "" : k == 1 ? "L_F " : fmt::format("L_F^{} ", k);
            s += "  d " + lie + values_text(r["output"]) + " = d(" + values_text(r["function"]) + ")\n";
        }
        if (!one["determinant"].is_null()) s += "  determinant of the rows: " + values_text(one["determinant"]) + "\n";
        for (const json& f : one["dropped_factors"])
            s += "  factor " + values_text(f["factor"]) + " left out: " + values_text(f["reason"]) + "\n";
        for (const json& sentence : one["summary"]) s += "  " + values_text(sentence) + "\n";
        const json& nf = one["normal_form"];
        if (nf["available"].get<bool>()) {
            size_t k = 0;
            for (const json& z : nf["coordinates"])
                s += fmt::format("  z{} = {} = {}\n", ++k, values_text(z["name"]), values_text(z["expression"]));
            k = 0;
            for (const json& rate : nf["rates"]) s += fmt::format("  z{}' = {}\n", ++k, values_text(rate));
        }
    }
    return s;
}

json observability_at_view(const Model& model, const std::vector<MeasuredChoice>& choices, const Point& point) {
    json out = json::array();
    for (const MeasuredChoice& choice : choices) {
        json one;
        const std::optional<Observability> o = analysed(model, choice, one);
        if (o) {
            const ObservabilityAtPoint at = observability_at(model, *o, point.substitution);
            one["states"] = o->states;
            one["generic_rank"] = o->codistribution.rank;
            if (!at.defined) {
                one["diagnostic"] = "an entry of the codistribution has no value at this point";
            } else {
                one["rank"] = at.rank;
                one["smallest_singular_value"] = number(at.smallest_singular_value);
                one["largest_singular_value"] = number(at.largest_singular_value);
            }
        }
        out.push_back(one);
    }
    return out;
}

std::string observability_at_text(const json& view) {
    std::string s;
    for (const json& one : view) {
        s += "observability (" + values_text(one["of"]) + ")";
        if (one.contains("measurements")) s += " from " + values_text(one["measurements"]);
        if (one.contains("diagnostic")) {
            s += ": " + values_text(one["diagnostic"]) + "\n";
            continue;
        }
        s += fmt::format(": rank {} of {} here (generically {}); singular values of the rows scaled per state: smallest {}, largest {}\n",
                         one["rank"].get<size_t>(), one["states"].get<size_t>(), one["generic_rank"].get<size_t>(),
                         values_text(one["smallest_singular_value"]), values_text(one["largest_singular_value"]));
    }
    return s;
}

}  // namespace ctrlgen::cli
