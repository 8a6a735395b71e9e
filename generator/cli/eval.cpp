#include "cli/eval.hpp"

#include "cli/linearization.hpp"
#include "cli/text.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"

#include <vector>

namespace ctrlgen::cli {

using GiNaC::ex;
using nlohmann::json;

namespace {

json values(const std::vector<ex>& expressions, const Point& point) {
    json out = json::array();
    for (const ex& e : expressions) out.push_back(number(point.value(e)));
    return out;
}

json row_values(const GiNaC::matrix& M, const Point& point) {
    json out = json::array();
    for (unsigned r = 0; r < M.rows(); ++r) {
        json row = json::array();
        for (unsigned k = 0; k < M.cols(); ++k) row.push_back(number(point.value(M(r, k))));
        out.push_back(row);
    }
    return out;
}

json outputs_view(const Derivation& d, const Point& point) {
    json outputs = json::array();
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const OutputDegree& o = d.outputs[i];
        json out;
        out["name"] = d.output_names[i];
        const PointDegree here = relative_degree_at(o, point.substitution);
        out["relative_degree"] = here.relative_degree ? json(*here.relative_degree) : json(nullptr);
        if (!here.relative_degree) out["diagnostic"] = here.diagnostic;
        out["lie_f"] = values(o.lie_f, point);
        out["lg_lf"] = values(o.lg_lf, point);
        outputs.push_back(out);
    }
    return outputs;
}

// What analyze says of the decoupling matrix, so that a matrix of zeros (or
// none) at this point is not read as a singular point only.
json decoupling_view(const Decoupling& dec) {
    json j = json::object();
    j["defined"] = dec.defined;
    j["singular_everywhere"] = dec.singular_everywhere;
    if (!dec.diagnostic.empty()) j["diagnostic"] = dec.diagnostic;
    return j;
}

json flat_outputs_view(const Compiled& c, const Point& point) {
    json out = json::array();
    const std::vector<FlatOutputCandidate> none;
    for (const FlatOutputCandidate& cand : c.flatness ? c.flatness->candidates : none) {
        if (!cand.valid) continue;
        json o;
        o["functions"] = json::array();
        for (const ex& y : cand.outputs) o["functions"].push_back(to_text(y));
        o["relative_degrees"] = cand.relative_degrees;
        o["decoupling_matrix"] = row_values(cand.decoupling, point);
        out.push_back(o);
    }
    return out;
}

json controller_view(const Law& law, const Point& point) {
    // Exact numbers throughout (the gains as the decimals they are), so that
    // evaluate() decides its guards exactly where double cannot.
    GiNaC::lst full = point.substitution;
    for (const LawParameter& p : law.parameters) full.append(p.symbol == exact_decimal(p.value));
    // A law that remembers its mode is evaluated as on its first call.
    if (law.remembers_mode) full.append(law.previous_mode == static_cast<int>(law.initial_mode));
    // A tracking law's references as --at gives them, 0 where it does not
    // (regulation, as its calls without a Reference).
    for (const Reference& r : law.references)
        for (const GiNaC::realsymbol& derivative : r.derivatives) {
            const auto given = point.exact_references.find(derivative.get_name());
            full.append(derivative == (given == point.exact_references.end() ? GiNaC::numeric(0) : given->second));
        }
    json cj;
    try {
        const LawValue lv = evaluate(law, full);
        cj["u"] = json::array();
        for (double u : lv.outputs) cj["u"].push_back(number(u));
        cj["mode"] = law.modes[lv.mode].name + (lv.saturated ? "_saturated" : "");
        for (size_t s = 0; s < law.signals.size(); ++s) cj[law.signals[s].name] = number(lv.signals[s]);
    } catch (const std::exception& e) {
        cj["u"] = nullptr;
        cj["diagnostic"] = std::string("cannot evaluate here: ") + e.what();
    }
    return cj;
}

}  // namespace

json eval_view(const Compiled& c, const Point& point) {
    const Model& m = c.model;
    json j;
    j["model"] = m.name;
    // The values of the definitions the derived expressions are written with.
    j["definitions"] = json::object();
    for (const auto* list : {&m.definitions, &m.intermediates})
        for (const Definition& def : *list) j["definitions"][def.name] = number(point.value(def.expr));
    j["f"] = json::array();
    for (unsigned i = 0; i < m.f.rows(); ++i) j["f"].push_back(number(point.value(m.f(i, 0))));
    j["g"] = row_values(m.g, point);
    const Derivation& d = c.derivation;
    j["outputs"] = outputs_view(d, point);
    j["decoupling_matrix"] = d.decoupling.defined ? row_values(d.decoupling.A, point) : json(nullptr);
    j["decoupling"] = decoupling_view(d.decoupling);
    j["linearization"] = linearization_view(m, point);
    j["flat_outputs"] = flat_outputs_view(c, point);
    // The tracking laws' references the controllers were evaluated with.
    if (!point.references.empty()) {
        j["references"] = json::object();
        for (const auto& [name, value] : point.references) j["references"][name] = number(value);
    }
    j["controllers"] = json::object();
    for (const Law& law : c.laws) j["controllers"][law.name] = controller_view(law, point);
    for (const Refusal& r : c.refusals)
        if (r.observer) j["observers"][r.controller] = {{"refused", r.message}};
        else j["controllers"][r.controller] = {{"u", nullptr}, {"refused", r.message}};
    return j;
}

std::string eval_text(const json& j) {
    std::string s = "model " + j["model"].get<std::string>() + " at";
    for (const auto& [name, value] : j["linearization"]["at"].items()) s += " " + name + "=" + values_text(value);
    if (j.contains("references"))
        for (const auto& [name, value] : j["references"].items()) s += " " + name + "=" + values_text(value);
    s += "\n";
    for (const auto& [name, value] : j["definitions"].items()) s += "definition " + name + " = " + values_text(value) + "\n";
    s += "f = " + values_text(j["f"]) + "\ng = " + values_text(j["g"]) + "\n";
    for (const json& o : j["outputs"]) {
        s += "output " + values_text(o["name"]) + ": relative degree " +
             (o["relative_degree"].is_null() ? "undefined (" + values_text(o["diagnostic"]) + ")" : values_text(o["relative_degree"])) +
             "\n  lie_f = " + values_text(o["lie_f"]) + "\n  lg_lf = " + values_text(o["lg_lf"]) + "\n";
    }
    s += "decoupling matrix = " + values_text(j["decoupling_matrix"]) + "\n";
    if (j["decoupling"].contains("diagnostic")) s += "  " + values_text(j["decoupling"]["diagnostic"]) + "\n";
    s += linearization_text(j["linearization"]);
    for (const json& o : j["flat_outputs"])
        s += "flat outputs " + values_text(o["functions"]) + ": relative degrees " + values_text(o["relative_degrees"]) +
             ", decoupling matrix " + values_text(o["decoupling_matrix"]) + "\n";
    if (j.contains("observers"))
        for (const auto& [name, o] : j["observers"].items()) s += "observer " + name + ": refused: " + values_text(o["refused"]) + "\n";
    for (const auto& [name, c] : j["controllers"].items()) {
        s += "controller " + name + ": ";
        if (c["u"].is_null()) {
            s += (c.contains("refused") ? "refused: " + values_text(c["refused"]) : values_text(c["diagnostic"])) + "\n";
            continue;
        }
        s += "mode " + values_text(c["mode"]) + ", u = " + values_text(c["u"]);
        for (const auto& [signal, value] : c.items())
            if (signal != "mode" && signal != "u") s += ", " + signal + " = " + values_text(value);
        s += "\n";
    }
    return s;
}

}  // namespace ctrlgen::cli
