// Input-output linearization by static state feedback (Isidori; eq. (6) of
// Mystkowski et al.): u = A(x)^-1 (v - b(x)), v_i = -sum_k alpha_i^k L_f^k h_i,
// with gains given directly or placed from poles, and a defined behaviour in a
// band around the singular set of A, where the law itself is undefined.
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "synthesis/linearizing.hpp"
#include "synthesis/methods.hpp"

namespace ctrlgen {

using namespace GiNaC;

Law io_linearization(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    const ControllerKeys keys(model, request, {"outputs", "gains", "poles", "singular_band"});
    const Derivation& d = analyses.derivation(keys.outputs());
    for (size_t i = 0; i < d.outputs.size(); ++i)
        if (!d.outputs[i].relative_degree) keys.fail("output `" + d.output_names[i] + "`: " + d.outputs[i].diagnostic);
    if (d.decoupling.A.rows() != d.decoupling.A.cols() || d.decoupling.singular_everywhere) keys.fail(d.decoupling.diagnostic);

    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "input-output linearization u = A(x)^-1 (v - b(x))";
    for (const State& s : model.states) law.measurements.push_back(s);
    for (const Variable& u : model.inputs) law.outputs.push_back(u.name);

    const auto alpha = gain_parameters(d, read_gains(keys, d, law.report));
    for (const auto& row : alpha) law.parameters.insert(law.parameters.end(), row.begin(), row.end());
    const matrix v_expr = new_inputs(d, alpha);
    matrix v(v_expr.rows(), 1);
    for (unsigned i = 0; i < v_expr.rows(); ++i) {
        const std::string name = "v_" + d.output_names[i];
        law.signals.push_back({name, realsymbol(name), v_expr(i, 0), "new input: y_" + d.output_names[i] + "^(r) = v in the linearised loop"});
        v(i, 0) = law.signals.back().symbol;
    }
    Mode regular{"regular", {}, linearizing_inputs(d, v), "u = A^-1 (v - b)"};

    const auto band = read_band(keys, d, {"regularized", "sign"});
    if (!band) {
        if (!d.decoupling.singular_set.empty()) {
            std::string set;
            for (const auto& f : d.decoupling.singular_set) set += (set.empty() ? "" : ", ") + f.description;
            law.report.push_back({"The law is undefined on the singular set (" + set +
                                      "). No `singular_band` is given, so the generated code divides there: add one if the plant can reach it.",
                                  {}});
        }
        law.modes.push_back(regular);
        return law;
    }

    const std::string factor = to_text(band->factor);
    LawParameter eps{"epsilon", realsymbol("epsilon"), band->epsilon, "half-width of the singular band |" + factor + "| <= epsilon"};
    law.parameters.push_back(eps);
    Mode in_band{"band", {abs(band->factor) <= eps.symbol}, {}, ""};
    if (band->law == "regularized") {
        // The law with the factor held at the band's edge where it divides:
        // continuous there, finite inside, and of the sign the outer loop
        // asks for, so the trajectory crosses the band instead of being held in it.
        for (const ex& u : regular.outputs) {
            const auto held = regularized(u, band->factor, eps.symbol);
            if (!held)
                keys.fail(*band->where, "singular_band", "law = \"regularized\": the law " + to_text(u) +
                                                             " divides by " + factor + " in a form the band cannot hold");
            in_band.outputs.push_back(*held);
        }
        in_band.doc = "u = A^-1 (v - b) with |" + factor + "| held at epsilon where it divides";
        law.report.push_back({"Singular band |" + factor + "| <= epsilon: the law is evaluated with |" + factor +
                                  "| = epsilon wherever it divides by it, so the input is continuous at the band's edge, "
                                  "bounded inside it and pushes the flux through zero in the direction v asks for.",
                              {}});
    } else {
        if (model.inputs.size() != 1) keys.fail(*band->where, "singular_band.law", "law = \"sign\" is defined for one input only");
        LawParameter k{"k", realsymbol("k"), band->k, "gain of u = -k sign in the singular band"};
        law.parameters.push_back(k);
        in_band.outputs.push_back(-k.symbol * sign(band->factor));
        in_band.doc = "u = -k sign(" + factor + "), eq. (14) of Mystkowski et al.";
        law.report.push_back({"Singular band |" + factor + "| <= epsilon: u = -k sign(" + factor +
                                  ") as eq. (14) of Mystkowski et al. proposes. It drives the factor towards zero and "
                                  "holds it there (see docs/paper-errata.md).",
                              {}});
    }
    law.modes.push_back(in_band);
    law.modes.push_back(regular);
    return law;
}

}  // namespace ctrlgen
