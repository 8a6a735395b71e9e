// Input-output linearization by static state feedback (Isidori; eq. (6) of
// Mystkowski et al.): u = A(x)^-1 (v - b(x)), v_i = -sum_k alpha_i^k L_f^k h_i,
// with gains given directly or placed from poles, and a defined behaviour in a
// band around the singular set of A, where the law itself is undefined.
#include "analysis/derivation.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace {

std::string pole_text(std::complex<double> p) {
    if (std::abs(p.imag()) < 1e-12 * (1 + std::abs(p.real()))) return fmt::format("{:.6g}", p.real());
    return fmt::format("{:.6g} {} {:.6g}i", p.real(), p.imag() < 0 ? "-" : "+", std::abs(p.imag()));
}

// Gains alpha_i^0..alpha_i^(r_i-1) for every output, from `gains` or `poles`.
std::vector<std::vector<double>> read_gains(const ControllerKeys& keys, const Derivation& d, std::vector<ReportItem>& report) {
    const Value* gains = keys.get("gains");
    const Value* poles = keys.get("poles");
    if (gains && poles) keys.fail(*poles, "poles", "give either `gains` or `poles`, not both");
    if (!gains && !poles) keys.fail("needs `gains` (alpha^0..alpha^(r-1) per output) or `poles` (r per output)");
    const std::string key = gains ? "gains" : "poles";
    const Value& value = gains ? *gains : *poles;
    std::vector<std::vector<double>> rows;
    std::vector<std::vector<std::complex<double>>> pole_rows;
    if (gains) {
        rows = keys.number_rows(value, key);
    } else {
        pole_rows = keys.pole_rows(value, key);
        for (const auto& row : pole_rows) rows.push_back(characteristic_coefficients(row));
    }
    if (rows.size() != d.outputs.size())
        keys.fail(value, key, fmt::format("{} row{} for {} output{}", rows.size(), rows.size() == 1 ? "" : "s",
                                          d.outputs.size(), d.outputs.size() == 1 ? "" : "s"));
    for (size_t i = 0; i < rows.size(); ++i) {
        const int r = *d.outputs[i].relative_degree;
        const size_t count = gains ? rows[i].size() : pole_rows[i].size();
        if (count != static_cast<size_t>(r))
            keys.fail(value.items[i], key,
                      fmt::format("output `{}` has relative degree {}, so it needs {} {} ({}), got {}", d.output_names[i],
                                  r, r, gains ? "gains" : "poles",
                                  gains ? fmt::format("alpha^0..alpha^{}", r - 1) : std::string("one per derivative"), count));
        if (!gains)
            for (const auto& p : pole_rows[i])
                if (p.real() >= 0) keys.fail(value.items[i], key, "pole " + pole_text(p) + " is not in the open left half-plane");
        const auto roots = characteristic_roots(rows[i]);
        std::string list;
        double slowest = -1e300;
        for (const auto& p : roots) {
            list += (list.empty() ? "" : ", ") + pole_text(p);
            slowest = std::max(slowest, p.real());
        }
        if (slowest >= 0)
            keys.fail(value.items[i], key, "the gains of output `" + d.output_names[i] +
                                               "` do not make s^r + alpha^(r-1) s^(r-1) + ... + alpha^0 Hurwitz (roots " +
                                               list + ")");
        report.push_back({fmt::format("Output `{}`: the error dynamics y^({}) + ... have the poles {}; the slowest, "
                                      "{:.6g} 1/s, sets a 2 % settling time of about {:.3g} s (4/|Re p|, more with "
                                      "repeated or complex poles).",
                                      d.output_names[i], r, list, slowest, 4.0 / std::abs(slowest)),
                          {}});
    }
    return rows;
}

}  // namespace

Law io_linearization(const Model& model, const ControllerRequest& request) {
    const ControllerKeys keys(model, request, {"outputs", "gains", "poles", "singular_band"});
    const std::vector<size_t> chosen = keys.outputs();
    const Derivation d = derive(model, chosen);
    for (size_t i = 0; i < d.outputs.size(); ++i)
        if (!d.outputs[i].relative_degree)
            keys.fail("output `" + d.output_names[i] + "`: " + d.outputs[i].diagnostic);
    if (d.decoupling.A.rows() != d.decoupling.A.cols() || d.decoupling.singular_everywhere)
        keys.fail(d.decoupling.diagnostic);

    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "input-output linearization u = A(x)^-1 (v - b(x))";
    for (const State& s : model.states) law.measurements.push_back(s);
    for (const Variable& u : model.inputs) law.outputs.push_back(u.name);

    const auto gains = read_gains(keys, d, law.report);
    const lst x = model.state_symbols();

    // v_i = -sum_k alpha_i^k L_f^k h_i (regulation to y = 0).
    matrix v(static_cast<unsigned>(d.outputs.size()), 1);
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        ex vi = 0;
        for (size_t k = 0; k < gains[i].size(); ++k) {
            LawParameter p{fmt::format("alpha_{}_{}", d.output_names[i], k), realsymbol(fmt::format("alpha_{}_{}", d.output_names[i], k)),
                           gains[i][k], fmt::format("alpha^{} of output {}", k, d.output_names[i])};
            vi -= p.symbol * d.outputs[i].lie_f[k];
            law.parameters.push_back(p);
        }
        Signal s{"v_" + d.output_names[i], realsymbol("v_" + d.output_names[i]), simplify_nonsmooth(vi),
                 "new input: y_" + d.output_names[i] + "^(r) = v in the linearised loop"};
        law.signals.push_back(s);
        v(static_cast<unsigned>(i), 0) = s.symbol;
    }

    const matrix numerator = law_numerator(d.decoupling, v);
    const ex determinant = d.decoupling.determinant;
    Mode regular{"regular", {}, {}, "u = A^-1 (v - b)"};
    for (unsigned j = 0; j < numerator.rows(); ++j) regular.outputs.push_back(simplify_nonsmooth(numerator(j, 0) / determinant));

    const Value* band = keys.get("singular_band");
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

    keys.check_table(*band, "singular_band", {"around", "epsilon", "law", "k"});
    const Value* around = band->find("around");
    ex factor;
    if (around) {
        factor = parse_expression(model, keys.string(*around, "singular_band.around"), around->where,
                                  keys.owner() + ": key `singular_band.around`");
    } else {
        if (d.decoupling.singular_set.size() != 1) {
            std::string set;
            for (const auto& f : d.decoupling.singular_set) set += (set.empty() ? "" : ", ") + f.description;
            keys.fail(*band, "singular_band", "the singular set has " + std::to_string(d.decoupling.singular_set.size()) +
                                                  " parts (" + set + "): name the one the band is around with `around`");
        }
        factor = d.decoupling.singular_set[0].factor;
    }
    const Value* epsilon_value = band->find("epsilon");
    if (!epsilon_value) keys.fail(*band, "singular_band", "missing key `epsilon` (the band is |" + to_text(factor) + "| <= epsilon)");
    const double epsilon = keys.number(*epsilon_value, "singular_band.epsilon");
    if (!(epsilon > 0)) keys.fail(*epsilon_value, "singular_band.epsilon", "must be positive");
    const std::string behaviour = band->find("law") ? keys.string(*band->find("law"), "singular_band.law") : "regularized";

    LawParameter eps{"epsilon", realsymbol("epsilon"), epsilon, "half-width of the singular band |" + to_text(factor) + "| <= epsilon"};
    law.parameters.push_back(eps);
    Mode in_band{"band", {abs(factor) <= eps.symbol}, {}, ""};

    if (behaviour == "regularized") {
        if (band->find("k")) keys.fail(*band->find("k"), "singular_band.k", "only law = \"sign\" takes a gain k");
        // det A with |factor| held at epsilon: continuous at the band's edge,
        // finite inside, and of the sign the outer loop asks for, so the
        // trajectory crosses the band instead of being held in it.
        const ex clamped = determinant.subs(abs(factor) == eps.symbol);
        if (clamped.has(factor) || vanishes(clamped))
            keys.fail(*band, "singular_band", "law = \"regularized\" needs det A to depend on |" + to_text(factor) +
                                                  "| only; here det A = " + to_text(determinant));
        for (unsigned j = 0; j < numerator.rows(); ++j) in_band.outputs.push_back(simplify_nonsmooth(numerator(j, 0) / clamped));
        in_band.doc = "u = adj(A) (v - b) / det A with |" + to_text(factor) + "| replaced by epsilon";
        law.report.push_back({"Singular band |" + to_text(factor) + "| <= epsilon: the decoupling matrix's determinant is "
                              "evaluated with |" + to_text(factor) + "| = epsilon, so the input is continuous at the band's "
                              "edge, bounded inside it and pushes the flux through zero in the direction v asks for.",
                              {{"\\det A_{\\text{band}}", clamped}}});
    } else if (behaviour == "sign") {
        if (model.inputs.size() != 1) keys.fail(*band, "singular_band.law", "law = \"sign\" is defined for one input only");
        const Value* k_value = band->find("k");
        if (!k_value) keys.fail(*band, "singular_band", "law = \"sign\" needs the gain `k` (u = -k sign(" + to_text(factor) + "))");
        LawParameter k{"k", realsymbol("k"), keys.number(*k_value, "singular_band.k"), "gain of u = -k sign in the singular band"};
        law.parameters.push_back(k);
        in_band.outputs.push_back(-k.symbol * sign(factor));
        in_band.doc = "u = -k sign(" + to_text(factor) + "), eq. (14) of Mystkowski et al.";
        law.report.push_back({"Singular band |" + to_text(factor) + "| <= epsilon: u = -k sign(" + to_text(factor) +
                                  ") as eq. (14) of Mystkowski et al. proposes. It drives the factor towards zero and "
                                  "holds it there (see docs/paper-errata.md).",
                              {}});
    } else {
        keys.fail(*band->find("law"), "singular_band.law", "unknown band law `" + behaviour + "` (known: `regularized`, `sign`)");
    }
    law.modes.push_back(in_band);
    law.modes.push_back(regular);
    return law;
}

}  // namespace ctrlgen
