#include "cli/analysis_view.hpp"
#include "check/loop.hpp"

#include "analysis/lie.hpp"
#include "cli/linearization.hpp"
#include "cli/text.hpp"
#include "symbolic/canonical.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace ctrlgen::cli {

using GiNaC::ex;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------------------
// The view: every expression as the canonical printer's text.

json texts(const std::vector<ex>& expressions) {
    json out = json::array();
    for (const ex& e : expressions) out.push_back(to_text(e));
    return out;
}

json column_texts(const GiNaC::matrix& M) {
    json out = json::array();
    for (unsigned i = 0; i < M.rows(); ++i) out.push_back(to_text(M(i, 0)));
    return out;
}

json row_texts(const GiNaC::matrix& M) {
    json out = json::array();
    for (unsigned i = 0; i < M.rows(); ++i) {
        json row = json::array();
        for (unsigned k = 0; k < M.cols(); ++k) row.push_back(to_text(M(i, k)));
        out.push_back(row);
    }
    return out;
}

template <typename Named>
json names(const std::vector<Named>& list) {
    json out = json::array();
    for (const Named& v : list) out.push_back(v.name);
    return out;
}

void add_model(json& j, const Model& m) {
    j["model"] = m.name;
    j["title"] = m.title;
    j["states"] = names(m.states);
    j["inputs"] = names(m.inputs);
    j["disturbances"] = names(m.disturbances);
    // The derived expressions below use the definitions by name.
    j["definitions"] = json::array();
    for (const Definition& def : m.definitions)
        j["definitions"].push_back({{"name", def.name}, {"expression", to_text(definition_expression(def))}});
    for (const Definition& def : m.intermediates)
        j["definitions"].push_back(
            {{"name", def.name}, {"expression", to_text(definition_expression(def))}, {"intermediate", true}});
    j["f"] = column_texts(m.f);
    j["g"] = row_texts(m.g);
}

json degree_or_null(const std::optional<int>& degree) { return degree ? json(*degree) : json(nullptr); }

json outputs_view(const Derivation& d) {
    json outputs = json::array();
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const OutputDegree& o = d.outputs[i];
        json out;
        out["name"] = d.output_names[i];
        out["relative_degree"] = degree_or_null(o.relative_degree);
        if (!o.relative_degree) out["diagnostic"] = o.diagnostic;
        const PointDegree& origin = d.at_origin[i];
        out["relative_degree_at_origin"] = degree_or_null(origin.relative_degree);
        if (!origin.relative_degree) out["diagnostic_at_origin"] = origin.diagnostic;
        out["lie_f"] = texts(o.lie_f);
        out["lg_lf"] = texts(o.lg_lf);
        outputs.push_back(out);
    }
    return outputs;
}

void add_decoupling(json& j, const Decoupling& dec) {
    if (!dec.defined) {
        j["decoupling_matrix"] = nullptr;
        if (!dec.diagnostic.empty()) j["diagnostic"] = dec.diagnostic;
        return;
    }
    const bool square = dec.A.rows() == dec.A.cols();
    j["decoupling_matrix"] = row_texts(dec.A);
    j["b"] = column_texts(dec.b);
    if (square) j["determinant"] = to_text(dec.determinant);
    j["singular_set"] = json::array();
    for (const SingularFactor& f : dec.singular_set) j["singular_set"].push_back(f.description);
    j["dropped_factors"] = json::array();
    for (const DroppedFactor& f : dec.dropped) j["dropped_factors"].push_back({{"factor", to_text(f.factor)}, {"reason", f.reason}});
    if (!dec.singular_everywhere && square) {
        GiNaC::matrix v(dec.A.rows(), 1);
        for (unsigned r = 0; r < dec.A.rows(); ++r) v(r, 0) = GiNaC::realsymbol("v" + std::to_string(r + 1));
        j["linearizing_law"] = column_texts(linearizing_law(dec, v));
    }
    if (!dec.diagnostic.empty()) j["diagnostic"] = dec.diagnostic;
}

}  // namespace

json zero_dynamics_view(const Model& model, const ZeroDynamicsVerdict& v) {
    json z;
    z["verdict"] = zero_dynamics_word(v.kind);
    z["text"] = v.verdict;
    z["set_point"] = v.set_point;
    if (v.equilibrium.found) {
        json x = json::object(), u = json::object();
        for (size_t i = 0; i < v.equilibrium.x.size(); ++i) x[model.states[i].name] = v.equilibrium.x[i];
        for (size_t j = 0; j < v.equilibrium.u.size(); ++j) u[model.inputs[j].name] = v.equilibrium.u[j];
        z["equilibrium"] = {{"states", x}, {"inputs", u}, {"found_from", v.equilibrium.how}, {"distinct", v.equilibrium.distinct}};
    }
    z["singular_at_equilibrium"] = v.singular_at_equilibrium;
    z["eigenvalues"] = json::array();
    for (const auto& e : v.eigenvalues) z["eigenvalues"].push_back({e.real(), e.imag()});
    if (!v.method.empty()) z["method"] = v.method;
    return z;
}

namespace {

json normal_form_view(const NormalForm& nf, const ZeroDynamicsVerdict& verdict) {
    json n;
    n["available"] = nf.available;
    if (!nf.available) {
        n["diagnostic"] = nf.diagnostic;
        return n;
    }
    n["coordinates"] = json::array();
    for (size_t i = 0; i < nf.coordinates.size(); ++i)
        n["coordinates"].push_back(to_text(nf.z.op(i)) + " = " + to_text(nf.coordinates[i]));
    n["inverse"] = json::array();
    for (size_t i = 0; i < nf.inverse.nops(); ++i)
        n["inverse"].push_back(to_text(nf.inverse.op(i).op(0)) + " = " + to_text(nf.inverse.op(i).op(1)));
    n["linear_part"] = nf.linear_part;
    n["internal_dynamics"] = json::array();
    n["zero_dynamics"] = json::array();
    for (size_t i = 0; i < nf.internal.size(); ++i)
        n["internal_dynamics"].push_back("d" + to_text(nf.z.op(nf.linear_part + i)) + "/dt = " + to_text(nf.internal[i]));
    for (size_t i = 0; i < nf.zero_dynamics.size(); ++i)
        n["zero_dynamics"].push_back("d" + to_text(nf.z.op(nf.linear_part + i)) + "/dt = " + to_text(nf.zero_dynamics[i]));
    if (!nf.diagnostic.empty()) n["diagnostic"] = nf.diagnostic;
    n["stable"] = verdict.kind == ZeroDynamicsKind::stable || verdict.kind == ZeroDynamicsKind::none;
    n["stability"] = verdict.verdict;
    return n;
}

json candidate_view(const FlatOutputCandidate& cand, const GiNaC::lst& x) {
    json o;
    o["functions"] = texts(cand.outputs);
    o["starts"] = json::array();
    for (const OneForm& w : cand.starts) o["starts"].push_back(to_text(w, x));
    o["integrating_factors"] = texts(cand.integrating_factors);
    o["relative_degrees"] = cand.relative_degrees;
    o["valid"] = cand.valid;
    o["singular_set"] = json::array();
    for (const SingularFactor& f : cand.singular_set) o["singular_set"].push_back(f.description);
    if (!cand.diagnostic.empty()) o["diagnostic"] = cand.diagnostic;
    return o;
}

// The flatness analysis: H_k, chains, flat-output candidates.
json flatness_view(const Compiled& c) {
    json j;
    if (!c.flatness) {
        j["computed"] = false;
        j["diagnostic"] = "not run: no controller uses it (--flatness runs it)";
        return j;
    }
    const FlatnessAnalysis& fa = *c.flatness;
    const GiNaC::lst x = c.model.state_symbols();
    j["computed"] = true;
    j["dimensions"] = fa.dimensions;
    j["H"] = json::array();
    j["integrable"] = json::array();
    j["basis_computed"] = json::array();
    for (const Codistribution& h : fa.H) {
        json basis = json::array();
        for (const OneForm& w : h.basis) basis.push_back(to_text(w, x));
        j["H"].push_back(basis);
        j["integrable"].push_back(h.integrable);
        j["basis_computed"].push_back(h.basis_computed);
    }
    j["chains"] = json::array();
    for (const Chain& ch : fa.chains) j["chains"].push_back({{"length", ch.length}, {"start", to_text(ch.start, x)}});
    j["static_feedback_linearizable"] = fa.static_feedback_linearizable;
    if (!fa.diagnostic.empty()) j["diagnostic"] = fa.diagnostic;
    j["candidates"] = json::array();
    for (const FlatOutputCandidate& cand : fa.candidates) j["candidates"].push_back(candidate_view(cand, x));
    if (!fa.prolongation_search.empty()) {
        j["with_prolongation"] = json::array();
        for (const auto& [names, summary] : fa.with_prolongation)
            j["with_prolongation"].push_back({{"outputs", names}, {"extension", summary}});
        j["prolongation_search"] = fa.prolongation_search;
    }
    return j;
}

// ---------------------------------------------------------------------------
// The text, from the view only.

std::string string_of(const json& j) { return j.get<std::string>(); }

// ["a", "b"] -> "a<separator>b", each item as values_text() writes it.
std::string joined(const json& items, const std::string& separator) {
    std::string s;
    for (size_t i = 0; i < items.size(); ++i) s += (i ? separator : "") + values_text(items[i]);
    return s;
}

// Rows of texts -> "[[a, b], [c, d]]"; a column (one text a row) -> "[[a], [b]]".
std::string rows_text(const json& rows) {
    std::string s = "[";
    for (size_t i = 0; i < rows.size(); ++i) s += (i ? ", [" : "[") + joined(rows[i], ", ") + "]";
    return s + "]";
}

std::string column_text(const json& column) {
    std::string s = "[";
    for (size_t i = 0; i < column.size(); ++i) s += (i ? ", [" : "[") + string_of(column[i]) + "]";
    return s + "]";
}

std::string model_text(const json& j) {
    auto list = [](const json& names) { return names.empty() ? std::string("none") : joined(names, ", "); };
    std::string s = "model " + string_of(j["model"]) + (string_of(j["title"]).empty() ? "" : ": " + string_of(j["title"])) + "\n";
    s += "states: " + list(j["states"]) + "; inputs: " + list(j["inputs"]) + "; disturbances: " + list(j["disturbances"]) + "\n\n";
    for (const json& def : j["definitions"])
        s += std::string(def.value("intermediate", false) ? "intermediate " : "definition ") + string_of(def["name"]) + " = " +
             string_of(def["expression"]) + "\n";
    if (!j["definitions"].empty()) s += "\n";
    s += "f(x) = " + column_text(j["f"]) + "\n";
    s += "g(x) = " + rows_text(j["g"]) + "\n\n";
    return s;
}

std::string lie_label(size_t k) { return k == 0 ? "h" : k == 1 ? "L_f h" : fmt::format("L_f^{} h", k); }

std::string output_text(const json& o) {
    std::string s = "output " + string_of(o["name"]) + "\n";
    for (size_t k = 0; k < o["lie_f"].size(); ++k) s += fmt::format("  {:<12} = ", lie_label(k)) + string_of(o["lie_f"][k]) + "\n";
    if (o["relative_degree"].is_null()) return s + "  relative degree: undefined (" + string_of(o["diagnostic"]) + ")\n";
    const int r = o["relative_degree"].get<int>();
    for (size_t j = 0; j < o["lg_lf"].size(); ++j)
        s += fmt::format("  {:<12} = ", fmt::format("L_g{} L_f^{} h", j + 1, r - 1)) + string_of(o["lg_lf"][j]) + "\n";
    s += "  relative degree " + std::to_string(r) + "\n";
    s += "  at the origin x = 0: " +
         (o["relative_degree_at_origin"].is_null() ? string_of(o["diagnostic_at_origin"])
                                                   : "relative degree " + values_text(o["relative_degree_at_origin"])) +
         "\n";
    return s;
}

std::string decoupling_text(const json& j) {
    if (j["decoupling_matrix"].is_null()) return j.value("diagnostic", std::string()) + "\n\n";
    std::string s = "decoupling matrix A(x) = " + rows_text(j["decoupling_matrix"]) + "\n";
    s += "b(x) = L_f^r h = " + column_text(j["b"]) + "\n";
    if (j.contains("determinant")) s += "det A = " + string_of(j["determinant"]) + "\n";
    if (j.contains("diagnostic")) s += string_of(j["diagnostic"]) + "\n";
    if (j.contains("linearizing_law")) {
        s += "singular set: " +
             (j["singular_set"].empty() ? std::string("empty (A is non-singular everywhere)") : joined(j["singular_set"], "; ")) + "\n";
        for (const json& f : j["dropped_factors"])
            s += "  not singular: " + string_of(f["factor"]) + " (" + string_of(f["reason"]) + ")\n";
        s += "i/o-linearizing law u = A^-1 (v - b):\n";
        for (size_t r = 0; r < j["linearizing_law"].size(); ++r)
            s += "  " + string_of(j["inputs"][r]) + " = " + string_of(j["linearizing_law"][r]) + "\n";
    }
    return s + "\n";
}

std::string normal_form_text(const json& nf, size_t n) {
    if (!nf["available"].get<bool>()) return string_of(nf["diagnostic"]) + "\n";
    const size_t linear_part = nf["linear_part"].get<size_t>();
    if (linear_part == n)
        return fmt::format("normal form: the relative degrees sum to n = {}, no internal dynamics\n", n) + string_of(nf["stability"]) + "\n";
    std::string s = fmt::format("normal form (relative degrees sum to {} < n = {}):\n", linear_part, n);
    for (const json& c : nf["coordinates"]) s += "  " + string_of(c) + "\n";
    s += "  inverse: " + joined(nf["inverse"], ", ") + "\n";
    s += "internal dynamics under the linearizing law (dz/dt = v for the linear part):\n";
    for (const json& e : nf["internal_dynamics"]) s += "  " + string_of(e) + "\n";
    if (nf.contains("diagnostic")) s += string_of(nf["diagnostic"]) + "\n";
    else s += "zero dynamics (outputs held at 0, v = 0):\n";
    for (const json& e : nf["zero_dynamics"]) s += "  " + string_of(e) + "\n";
    return s + string_of(nf["stability"]) + "\n";
}

std::string candidate_text(const json& cand) {
    std::string s = "  flat outputs (" + joined(cand["functions"].empty() ? cand["starts"] : cand["functions"], ", ") +
                    "): relative degrees (" + joined(cand["relative_degrees"], ", ") + ")";
    if (!cand["valid"].get<bool>()) s += ", not valid: " + cand.value("diagnostic", std::string());
    else if (cand["singular_set"].empty()) s += ", decoupling matrix non-singular everywhere";
    else s += ", singular where " + joined(cand["singular_set"], " or ");
    const json& factors = cand["integrating_factors"];
    if (std::any_of(factors.begin(), factors.end(), [](const json& mu) { return mu.get<std::string>() != "1"; }))
        s += "; d(flat output) = integrating factor * chain start, integrating factors (" + joined(factors, ", ") + ")";
    return s + "\n";
}

std::string flatness_text(const json& f) {
    std::string s = "\nflatness (H_1 = span{dx}, H_k+1 = {w in H_k : dw/dt in H_k}):\n";
    if (!f["computed"].get<bool>()) return s + "  " + string_of(f["diagnostic"]) + "\n";
    for (size_t k = 0; k < f["H"].size(); ++k)
        s += fmt::format("  H_{} (dim {}) {}{}\n", k + 1, values_text(f["dimensions"][k]),
                         f["basis_computed"][k].get<bool>() ? "= span{" + joined(f["H"][k], ", ") + "}" : "basis not computed",
                         f["integrable"][k].get<bool>() ? "" : "  (not integrable)");
    if (!f["static_feedback_linearizable"].get<bool>()) {
        s += "  " + f.value("diagnostic", std::string()) + "\n";
        if (!f.contains("prolongation_search")) return s;
        s += "  flat outputs with a prolongation of the inputs (searched: " + string_of(f["prolongation_search"]) + "):" +
             (f["with_prolongation"].empty() ? " none found\n" : "\n");
        for (const json& w : f["with_prolongation"])
            s += "    (" + joined(w["outputs"], ", ") + "): " + string_of(w["extension"]) + "\n";
        return s;
    }
    for (const json& ch : f["chains"])
        s += "  Brunovsky chain of length " + values_text(ch["length"]) + " from " + string_of(ch["start"]) + "\n";
    for (const json& cand : f["candidates"]) s += candidate_text(cand);
    return s;
}

// The loop checked at the operating point (check/loop.hpp): the numbers, and
// the lines the text and derivation.md print.
json loop_view(const Model& model, const check::LoopCheck& c) {
    json out{{"checked", c.checked}, {"period", c.period}, {"lines", check::loop_lines(model, c)}};
    if (!c.checked) {
        out["why_not"] = c.why_not;
        return out;
    }
    json values = json::array(), margins = json::array();
    for (const auto& z : c.eigenvalues) values.push_back(json::array({z.real(), z.imag()}));
    for (const check::InputMargins& m : c.margins) {
        json one{{"input", m.input}, {"crossover_hz", m.crossover / (2 * M_PI)}};
        one["upper_gain"] = m.upper_gain ? json(*m.upper_gain) : json(nullptr);
        one["lower_gain"] = m.lower_gain ? json(*m.lower_gain) : json(nullptr);
        one["phase_margin_deg"] = m.phase_margin_deg ? json(*m.phase_margin_deg) : json(nullptr);
        one["delay_margin"] = m.delay_margin && std::isfinite(*m.delay_margin) ? json(*m.delay_margin) : json(nullptr);
        margins.push_back(one);
    }
    out.update({{"at", c.at}, {"mode", c.mode}, {"estimator", c.estimator}, {"eigenvalues", values}, {"stable", c.stable}, {"margins", margins},
                {"input_peak", {{"value", c.input_peak.value}, {"hz", c.input_peak.omega / (2 * M_PI)}}},
                {"sensor_peak", {{"value", c.sensor_peak.value}, {"hz", c.sensor_peak.omega / (2 * M_PI)}}},
                {"zone", c.zone}});
    out["sensitivity"] = json::array();  // [hz, |S| at the input, at the sensors]: tools/sensitivity.sh plots it
    for (const check::SensitivityPoint& p : check::sensitivity_curve(c, 200))
        out["sensitivity"].push_back(json::array({p.hz, p.input, p.sensors}));
    return out;
}

// The loop checks, or none where generate refuses to print the spec: the check lowers the laws as the
// printer prints them, with every definition written out (a chain of definitions each used three times
// in the next took a minute to lower, where generate refuses it at once).
std::vector<check::LoopCheck> loop_checks(const Compiled& c, const std::vector<Law>& printed) {
    try {
        check_printable(c);
    } catch (const SpecError& e) {
        std::vector<check::LoopCheck> out(printed.size());
        for (size_t k = 0; k < printed.size(); ++k) {
            out[k].law = printed[k].name;
            out[k].period = check::control_period(printed[k]);
            out[k].why_not = std::string("the laws cannot be printed, so not lowered for the check: ") + e.what();
        }
        return out;
    }
    return check::check_loops(c.model, printed, c.observers);
}

// Per [[controller]], in spec order: name, method, and either the law's
// warnings and the guard's verdict on each choice of outputs it holds, or why
// it was refused.
json controllers_view(const Compiled& c) {
    json out = json::array();
    std::vector<Law> printed;
    for (const Law& law : c.laws) printed.push_back(printed_law(c.model, law));
    const std::vector<check::LoopCheck> loops = loop_checks(c, printed);
    for (const ControllerRequest& request : c.model.controllers) {
        json one{{"name", request.name}, {"method", request.method}};
        for (const Refusal& r : c.refusals)
            if (r.controller == request.name) one["refused"] = r.message;
        for (const Law& law : c.laws) {
            if (law.name != request.name) continue;
            one["warnings"] = law.warnings;
            // Params fields the law does not read: designed with (regenerate to change them), or not used at all.
            one["design_time"] = json::array();
            for (const DesignTimeParameter& p : law.design_time)
                one["design_time"].push_back({{"name", p.name}, {"value", p.value}, {"why", p.why}});
            one["not_read"] = parameters_not_read(c.model, law);
            one["held_outputs"] = json::array();
            for (const HeldOutputs& held : law.held_outputs)
                one["held_outputs"].push_back({{"what", held.what}, {"zero_dynamics", zero_dynamics_view(c.model, held.zero_dynamics)}});
            if (law.closed_loop) {  // a linear design's closed loop at its equilibrium
                json values = json::array();
                for (const auto& z : law.closed_loop->eigenvalues) values.push_back(json::array({z.real(), z.imag()}));
                one["closed_loop"] = {{"at", law.closed_loop->at}, {"discrete", law.closed_loop->discrete},
                                      {"period", law.closed_loop->period}, {"eigenvalues", values}};
            }
            one["loop"] = loop_view(c.model, loops[static_cast<size_t>(&law - c.laws.data())]);
        }
        out.push_back(one);
    }
    return out;
}

// Per [[observer]], in spec order: name, method, and either what the filter
// is (its report's first paragraph, the states its measurements determine)
// or why it was refused.
json observers_view(const Compiled& c) {
    json out = json::array();
    for (const ControllerRequest& request : c.model.observers) {
        json one{{"name", request.name}, {"method", request.method}};
        for (const Refusal& r : c.refusals)
            if (r.observer && r.controller == request.name) one["refused"] = r.message;
        for (const Observer& o : c.observers) {
            if (o.name != request.name) continue;
            one["what"] = o.report.empty() ? json(nullptr) : json(o.report.front().text);
            one["determined_by"] = json::array();
            for (const std::string& d : o.determined_by)
                if (!d.empty()) one["determined_by"].push_back(d);
            one["warnings"] = o.warnings;
        }
        out.push_back(one);
    }
    return out;
}

std::string observers_text(const json& observers) {
    std::string s;
    for (const json& one : observers) {
        s += "\nobserver " + string_of(one["name"]) + " (" + string_of(one["method"]) + "): ";
        if (one.contains("refused")) {
            s += "REFUSED\n  " + string_of(one["refused"]) + "\n";
            continue;
        }
        s += "generated\n";
        if (!one["what"].is_null()) s += "  " + string_of(one["what"]) + "\n";
        for (const json& d : one["determined_by"]) s += "  determined by the measurements: " + string_of(d) + "\n";
        for (const json& w : one["warnings"]) s += "  warning: " + string_of(w) + "\n";
    }
    return s;
}

std::string controllers_text(const json& controllers) {
    std::string s;
    for (const json& one : controllers) {
        s += "\ncontroller " + string_of(one["name"]) + " (" + string_of(one["method"]) + "): ";
        if (one.contains("refused")) {
            s += "REFUSED\n  " + string_of(one["refused"]) + "\n";
            continue;
        }
        s += "generated\n";
        for (const json& held : one["held_outputs"]) s += "  " + string_of(held["what"]) + ": " + string_of(held["zero_dynamics"]["text"]) + "\n";
        if (one.contains("closed_loop")) {
            const json& loop = one["closed_loop"];
            std::string values;
            for (const json& z : loop["eigenvalues"])
                values += (values.empty() ? "" : ", ") + values_text(z[0]) +
                          (z[1].get<double>() == 0 ? "" : (z[1].get<double>() > 0 ? "+" : "-") + values_text(json(std::abs(z[1].get<double>()))) + "i");
            s += "  closed-loop eigenvalues at " + string_of(loop["at"]) + " (" +
                 (loop["discrete"].get<bool>() ? "z, period " + values_text(loop["period"]) : std::string("s")) + "): " + values + "\n";
        }
        if (one.contains("loop"))
            for (const json& line : one["loop"]["lines"]) s += "  " + string_of(line) + "\n";
        for (const json& p : one["design_time"])
            s += "  design-time constant " + string_of(p["name"]) + " = " + values_text(p["value"]) + ": " + string_of(p["why"]) + "\n";
        if (!one["not_read"].empty()) s += "  not read by this law: " + joined(one["not_read"], ", ") + "\n";
        for (const json& w : one["warnings"]) s += "  warning: " + string_of(w) + "\n";
    }
    return s;
}

// The dynamic extensions the pipeline ran: steps, states, inputs, the extended relative degrees and singular set.
json extensions_view(const Compiled& c) {
    json out = json::array();
    for (const ExtendedOutputs& x : c.extensions) {
        const DynamicExtension& e = x.extension;
        json one{{"outputs", e.output_names},
                 {"regular", e.regular},
                 {"flat_outputs", flat_after_extension(e)},
                 {"summary", extension_summary(e)}};
        if (!e.regular) one["diagnostic"] = e.diagnostic;
        one["steps"] = json::array();
        for (const ExtensionStep& s : e.steps) {
            json compression = json::array();
            for (const auto& [input, value] : s.compression) compression.push_back({{"input", input}, {"expression", to_text(value)}});
            one["steps"].push_back({{"relative_degrees", s.relative_degrees},
                                    {"rank", s.rank},
                                    {"independent_outputs", s.independent_outputs},
                                    {"dependent_outputs", s.dependent_outputs},
                                    {"delayed", s.delayed},
                                    {"compression", compression}});
        }
        one["states"] = json::array();
        const size_t n = c.model.states.size();
        for (size_t k = 0; k < e.states.size(); ++k)
            one["states"].push_back({{"name", e.states[k].name},
                                     {"input", e.states[k].input},
                                     {"order", e.states[k].order},
                                     {"rate", to_text(e.model.states[n + k].rate)}});
        if (e.regular) {
            one["relative_degrees"] = e.relative_degrees;
            one["inputs"] = json::array();
            for (size_t j = 0; j < c.model.inputs.size(); ++j)
                one["inputs"].push_back({{"input", c.model.inputs[j].name}, {"expression", to_text(e.spec_inputs[j])}});
            one["singular_set"] = x.singular_set;
        }
        out.push_back(one);
    }
    return out;
}

std::string extensions_text(const json& extensions) {
    std::string s;
    for (const json& e : extensions) {
        s += "\ndynamic extension of outputs " + joined(e["outputs"], ", ") + " (Isidori's algorithm): " + string_of(e["summary"]) + "\n";
        size_t k = 0;
        for (const json& step : e["steps"]) {
            s += fmt::format("  step {}: relative degrees {}, decoupling matrix of rank {}; independent outputs {}, dependent {}; delayed {}\n",
                             ++k, joined(step["relative_degrees"], ", "), step["rank"].get<size_t>(), joined(step["independent_outputs"], ", "),
                             joined(step["dependent_outputs"], ", "), joined(step["delayed"], ", "));
            for (const json& c : step["compression"])
                s += "    compressed: " + string_of(c["input"]) + " = " + string_of(c["expression"]) + "\n";
        }
        for (const json& state : e["states"]) s += "  extension state " + string_of(state["name"]) + "' = " + string_of(state["rate"]) + "\n";
        if (!e["regular"].get<bool>()) continue;
        for (const json& input : e["inputs"]) s += "  " + string_of(input["input"]) + " = " + string_of(input["expression"]) + "\n";
        s += "  extended relative degrees " + joined(e["relative_degrees"], ", ") + "; singular set: " +
             (e["singular_set"].empty() ? std::string("empty") : joined(e["singular_set"], "; ")) + "\n";
    }
    return s;
}

}  // namespace

json analysis_view(const Compiled& c, const Point* at) {
    json j;
    add_model(j, c.model);
    j["outputs"] = outputs_view(c.derivation);
    add_decoupling(j, c.derivation.decoupling);
    j["normal_form"] = normal_form_view(c.derivation.normal_form, c.derivation.zero_dynamics);
    j["zero_dynamics"] = zero_dynamics_view(c.model, c.derivation.zero_dynamics);
    j["flatness"] = flatness_view(c);
    j["dynamic_extension"] = extensions_view(c);
    if (at) j["linearization"] = linearization_view(c.model, *at);
    j["observers"] = observers_view(c);
    j["controllers"] = controllers_view(c);
    return j;
}

std::string analysis_text(const json& j) {
    std::string s = model_text(j);
    for (const json& o : j["outputs"]) s += output_text(o);
    s += "\n" + decoupling_text(j);
    s += normal_form_text(j["normal_form"], j["states"].size());
    s += flatness_text(j["flatness"]);
    s += extensions_text(j["dynamic_extension"]);
    if (j.contains("linearization")) s += "\n" + linearization_text(j["linearization"]);
    s += observers_text(j["observers"]);
    s += controllers_text(j["controllers"]);
    return s;
}

}  // namespace ctrlgen::cli
