#include "synthesis/extended_law.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"

#include <fmt/format.h>

namespace ctrlgen {

using namespace GiNaC;

namespace {

std::string joined(const std::vector<std::string>& parts) {
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : ", ") + p;
    return s;
}

std::string degrees_text(const std::vector<int>& degrees) {
    std::string s;
    for (int r : degrees) s += (s.empty() ? "" : ", ") + std::to_string(r);
    return s;
}

// LaTeX of an extension state's name: xi_v -> \xi_{v}, xi_u1_1 -> \xi_{u1,1};
// of anything else, the text itself.
std::string state_latex(const ExtensionState& s) {
    return s.order == 0 ? "\\xi_{" + s.input + "}" : fmt::format("\\xi_{{{},{}}}", s.input, s.order);
}
std::string text_latex(const std::string& text) { return "\\text{" + text + "}"; }

// What derivation.md says of the extension: the steps, the states, the map
// from the new inputs to the plant's, the extended singular set.
std::vector<ReportItem> extension_report(const Model& model, const DynamicExtension& e, const Derivation& extended) {
    std::vector<ReportItem> items;
    items.push_back({fmt::format("Dynamic extension (Isidori, Nonlinear Control Systems, section 5.4, after Descusse and Moog): "
                                 "the decoupling matrix of the outputs {} is singular everywhere, so no static law decouples them; "
                                 "the algorithm delays inputs through integrators until the extended decoupling matrix is regular.",
                                 joined(e.output_names)),
                     {}});
    for (size_t k = 0; k < e.steps.size(); ++k) {
        const ExtensionStep& s = e.steps[k];
        std::string text = fmt::format("Step {}: relative degrees {}, decoupling matrix of rank {} < {}; independent outputs {}, dependent {}; "
                                       "delayed through one integrator: {}.",
                                       k + 1, degrees_text(s.relative_degrees), s.rank, e.output_names.size(),
                                       joined(s.independent_outputs), joined(s.dependent_outputs), joined(s.delayed));
        std::vector<std::pair<std::string, ex>> equations;
        if (!s.compression.empty()) text += " The inputs were compressed first (A beta = [A_P 0]):";
        for (const auto& [input, value] : s.compression) equations.push_back({text_latex(input), value});
        items.push_back({text, equations});
    }
    std::vector<std::pair<std::string, ex>> rates, inputs;
    const size_t n = model.states.size();
    for (size_t k = 0; k < e.states.size(); ++k) rates.push_back({"\\dot{" + state_latex(e.states[k]) + "}", e.model.states[n + k].rate});
    for (size_t j = 0; j < model.inputs.size(); ++j) inputs.push_back({text_latex(model.inputs[j].name), e.spec_inputs[j]});
    items.push_back({fmt::format("The extended plant has {} states ({} of the plant, {} of the extension, which the law keeps as "
                                 "its own states); its decoupling matrix is regular with relative degrees {} (sum {}). "
                                 "The extension's integrators:",
                                 n + e.states.size(), n, e.states.size(), degrees_text(e.relative_degrees),
                                 [&] {
                                     int sum = 0;
                                     for (int r : e.relative_degrees) sum += r;
                                     return sum;
                                 }()),
                     rates});
    items.push_back({"The plant's inputs, as the law applies them:", inputs});
    std::vector<std::string> set;
    for (const SingularFactor& f : extended.decoupling.singular_set) set.push_back(f.description);
    items.push_back({set.empty() ? std::string("The extended decoupling matrix is regular everywhere.")
                                 : "The extended law is undefined on its singular set: " + joined(set) + ".",
                     {}});
    return items;
}

// The law's first value of an extension state: the spec's [operating_point]
// value of the input it holds, 0 for a derivative (or without one).
double initial_value(const Model& model, const ExtensionState& s) {
    if (s.order != 0) return 0;
    for (const auto& [index, value] : model.operating_point.inputs)
        if (model.inputs[index].name == s.input) return value;
    return 0;
}

// The extended model's equilibrium as the plant's: its states, and the inputs the law applies there.
Equilibrium plant_equilibrium(const Model& model, const DynamicExtension& e, Equilibrium at) {
    if (!at.found) return at;
    lst point = e.model.parameter_values();
    for (size_t i = 0; i < e.model.states.size() && i < at.x.size(); ++i) point.append(e.model.states[i].symbol == at.x[i]);
    for (size_t j = 0; j < e.model.inputs.size() && j < at.u.size(); ++j) point.append(e.model.inputs[j].symbol == at.u[j]);
    std::vector<double> u;
    for (const ex& value : e.spec_inputs) u.push_back(to_double(value, point));
    at.x.resize(model.states.size());
    at.u = u;
    for (Equilibrium& other : at.others) other = plant_equilibrium(model, e, other);
    return at;
}

}  // namespace

Law extended_law(const ControllerKeys& keys, Analyses::Extended& extended, Method method) {
    const Model& model = keys.model();
    const Value& key = *keys.get("dynamic_extension");
    if (const Value* band = keys.get("singular_band"))
        keys.fail(*band, "singular_band",
                  "a singular band is not offered with dynamic_extension = true (the extension's integrators read one new input "
                  "in every mode): keep the trajectory away from the extended singular set instead");
    const DynamicExtension& e = extended.extension;
    if (!e.regular) keys.fail(key, "dynamic_extension", "no dynamic extension makes the decoupling matrix regular: " + e.diagnostic);
    if (e.states.empty())
        keys.fail(key, "dynamic_extension",
                  "the decoupling matrix of these outputs is regular without an extension: the static law needs no integrators (remove the key)");
    ControllerRequest inner = keys.request();
    auto& entries = inner.keys.entries;
    for (size_t i = 0; i < entries.size(); ++i)
        if (entries[i].first == "dynamic_extension") entries.erase(entries.begin() + static_cast<long>(i--));
    Law law = method(e.model, inner, *extended.analyses);
    if (law.modes.size() != 1 || !law.states.empty())
        keys.fail(key, "dynamic_extension", "the method's law on the extended plant has modes or states of its own, which the extension cannot fold");

    // The extended model's inputs as the law computes them: the spec's inputs
    // that stay inputs directly, the new inputs w of the extension as signals.
    lst applied;
    const Mode regular = law.modes[0];
    for (size_t j = 0; j < e.model.inputs.size(); ++j) {
        const Variable& input = e.model.inputs[j];
        bool spec_input = false;
        for (const Variable& u : model.inputs) spec_input = spec_input || u.symbol.is_equal(input.symbol);
        if (spec_input) {
            applied.append(input.symbol == regular.outputs[j]);
            continue;
        }
        law.signals.push_back({input.name, input.symbol, regular.outputs[j], input.doc});
        law.signals.back().held = true;  // the integrators advance with it held, as the plant with u
    }
    const size_t n = model.states.size();
    law.measurements.resize(n);
    for (size_t k = 0; k < e.states.size(); ++k) {
        const ExtensionState& s = e.states[k];
        const State& x = e.model.states[n + k];
        // The rate reads the spec's inputs as applied (clamped to their ranges), and w as the signal it is.
        law.states.push_back({s.name, s.symbol, initial_value(model, s), x.rate,
                              x.doc + " (set it to the actuator's present value before the first call)", true});
    }
    law.plant_inputs.clear();
    law.plant_input_symbols.clear();
    law.modes[0].outputs.clear();
    for (size_t j = 0; j < model.inputs.size(); ++j) {
        law.plant_inputs.push_back(model.inputs[j].name);
        law.plant_input_symbols.push_back(model.inputs[j].symbol);
        law.modes[0].outputs.push_back(e.spec_inputs[j].subs(applied));
    }
    law.doc += ", on the dynamic extension of the plant (" + extension_summary(e) + ")";
    const bool tracking = !law.references.empty();
    for (HeldOutputs& held : law.held_outputs) {
        ZeroDynamicsVerdict& v = held.zero_dynamics;
        if (!tracking && v.on_singular_set())
            keys.fail("the equilibrium the law would hold (the outputs at 0) is on the extended singular set (" +
                      joined(v.singular_at_equilibrium) +
                      "): at rest a delayed input is 0 there and the extended law divides by it, and no band is offered with "
                      "the extension. Track a trajectory that keeps away from it instead (`tracking = true`, a moving reference)");
        if (tracking && v.on_singular_set()) {
            // At rest a delayed input is often 0 (the unicycle's speed) and the extended
            // law divides by it there: a tracking law runs along trajectories away from it.
            law.warnings.push_back("[[controller]] `" + keys.request().name + "`: the equilibrium with the outputs at their set point is on "
                                   "the extended singular set (" + joined(v.singular_at_equilibrium) +
                                   "): the law tracks trajectories that keep away from it, and cannot hold the plant at rest there");
            v.singular_at_equilibrium.clear();
        }
        v.equilibrium = plant_equilibrium(model, e, v.equilibrium);
    }
    std::vector<ReportItem> report = extension_report(model, e, extended.analyses->derivation());
    report.insert(report.end(), law.report.begin(), law.report.end());
    law.report = std::move(report);
    return law;
}

std::string extension_proposal(Analyses& analyses, const std::vector<size_t>& outputs) {
    const DynamicExtension* extension = nullptr;
    try {
        extension = &analyses.dynamic_extension(outputs).extension;
    } catch (const ExpressionTooLarge&) {  // no proposal, the refusal as it is
        return {};
    }
    const DynamicExtension& e = *extension;
    if (!e.regular || e.states.empty()) return {};
    return ". A dynamic extension makes it regular: " + extension_summary(e) +
           "; `dynamic_extension = true` in the [[controller]] designs the law on the extended plant (the extension "
           "states become the controller's states)";
}

}  // namespace ctrlgen
