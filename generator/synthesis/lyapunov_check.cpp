#include "synthesis/lyapunov_check.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// What writes an expression of the law in the plant's states: each measured
// output as h(x) (output feedback), each signal as its expression (later
// signals read earlier ones: each is written out once, over those before it),
// each design-time parameter as the value the method designed with, and, for
// a V computed in double (Law::lyapunov_rate_tolerance > 0), every other
// model parameter as its value.
exmap written_out(const Model& model, const Law& law) {
    exmap out;
    if (law.reads_outputs)
        for (const Variable& y : law.measurements) {
            const auto o = std::find_if(model.outputs.begin(), model.outputs.end(), [&](const Output& k) { return k.name == y.name; });
            if (o == model.outputs.end()) throw std::logic_error("the law measures `" + y.name + "`, which is no output of the model");
            out[y.symbol] = o->expr;
        }
    // A V whose numbers were computed at the parameters' values holds there only.
    if (law.lyapunov_rate_tolerance > 0)
        for (const Parameter& p : model.parameters) out[p.symbol] = exact_decimal(p.value);
    for (const DesignTimeParameter& d : law.design_time)
        for (const Parameter& p : model.parameters)
            if (p.name == d.name) out[p.symbol] = exact_decimal(d.value);
    for (const Signal& s : law.signals) out[s.symbol] = s.expr.subs(out, subs_options::no_pattern);
    return out;
}

// The terms of dV/dt - rate of one mode, whose sum must vanish; empty with
// `why` set when the chain rule cannot be formed.
std::vector<ex> rate_terms(const Model& model, const Law& law, size_t mode, const exmap& full, std::string& why) {
    const ex V = law.lyapunov[mode].subs(full, subs_options::no_pattern);
    exmap applied;  // the mode's inputs, no disturbance
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j)
        applied[law.plant_input_symbols[j]] = law.modes[mode].outputs[j].subs(full, subs_options::no_pattern);
    for (const Variable& d : model.disturbances) applied[d.symbol] = 0;
    auto along = [&](const ex& rate) { return rate.subs(full, subs_options::no_pattern).subs(applied, subs_options::no_pattern); };
    std::vector<ex> terms;
    auto add = [&](const ex& gradient, const ex& rate) {
        if (!gradient.is_zero()) terms.push_back(gradient * rate);
    };
    for (size_t i = 0; i < model.states.size(); ++i)
        add(derivative(V, model.states[i].symbol), along(model.rate(static_cast<unsigned>(i), 0)));
    for (const ControllerState& z : law.states) add(derivative(V, z.symbol), along(z.derivative));
    for (const Reference& r : law.references) {
        for (size_t k = 0; k + 1 < r.derivatives.size(); ++k) add(derivative(V, r.derivatives[k]), r.derivatives[k + 1]);
        if (!derivative(V, r.derivatives.back()).is_zero()) {
            why = "V reads " + r.derivatives.back().get_name() + ", the highest derivative of the reference, whose rate the law does not know";
            return {};
        }
    }
    terms.push_back(-law.lyapunov_rate[mode].subs(full, subs_options::no_pattern));
    return terms;
}

}  // namespace

std::optional<std::string> lyapunov_rate_mismatch(const Model& model, const Law& law) {
    if (law.lyapunov.empty()) return std::nullopt;
    if (law.lyapunov.size() != law.modes.size() || law.lyapunov_rate.size() != law.modes.size())
        return fmt::format("{} Lyapunov functions and {} rates for {} modes", law.lyapunov.size(), law.lyapunov_rate.size(),
                           law.modes.size());
    const exmap full = written_out(model, law);
    for (size_t mode = 0; mode < law.modes.size(); ++mode) {
        std::string why;
        const std::vector<ex> terms = rate_terms(model, law, mode, full, why);
        if (!why.empty()) return "mode `" + law.modes[mode].name + "`: " + why;
        if (!vanishes_within(terms, law.lyapunov_rate_tolerance))
            return "mode `" + law.modes[mode].name + "`: the rate the method gives is not dV/dt along the closed loop by the chain rule" +
                   (law.lyapunov_rate_tolerance > 0 ? fmt::format(" (to {:g} of its terms)", law.lyapunov_rate_tolerance) : std::string());
    }
    return std::nullopt;
}

void check_lyapunov_rates(const Model& model, const ControllerRequest& request, const Law& law) {
    if (const auto mismatch = lyapunov_rate_mismatch(model, law))
        throw SpecError(request.where, "[[controller]] `" + request.name + "` (method " + request.method +
                                           "): the law's Lyapunov certificate fails its check, " + *mismatch +
                                           ": a bug in the method `" + request.method +
                                           "`, not in the spec (please report it with the spec); no code is generated");
}

}  // namespace ctrlgen
