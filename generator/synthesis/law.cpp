#include "synthesis/law.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

bool holds(const ex& relation, const lst& point) {
    const ex r = relation.subs(point).evalf();
    if (!is_a<relational>(r)) throw std::runtime_error("a guard is not a relation");
    if (!is_a<numeric>((r.op(0) - r.op(1)).evalf()))
        throw std::runtime_error("a guard does not evaluate to a number");
    // With a numeric difference, GiNaC's relational converts to its truth value.
    return static_cast<bool>(ex_to<relational>(r));
}

ex add_parameter(Law& law, const std::string& name, double value, const std::string& doc) {
    law.parameters.push_back({name, realsymbol(name), value, doc});
    return law.parameters.back().symbol;
}

ex add_state(Law& law, const std::string& name, double initial, const std::string& doc) {
    law.states.push_back({name, realsymbol(name), initial, 0, doc});
    return law.states.back().symbol;
}

void add_design_time(Law& law, const Parameter& parameter, double value, const std::string& why) {
    for (DesignTimeParameter& known : law.design_time)
        if (known.name == parameter.name) {
            known.why += "; " + why;
            return;
        }
    law.design_time.push_back({parameter.name, value, why});
}

std::string design_time_summary(const Law& law) {
    std::string out;
    for (size_t i = 0; i < law.design_time.size();) {
        size_t end = i;
        std::string names;
        while (end < law.design_time.size() && law.design_time[end].why == law.design_time[i].why) {
            names += fmt::format("{}{} = {}", names.empty() ? "" : ", ", law.design_time[end].name, law.design_time[end].value);
            ++end;
        }
        out += (out.empty() ? "" : "; ") + names + ": " + law.design_time[i].why;
        i = end;
    }
    return out;
}

std::vector<std::string> parameters_not_read(const Model& model, const Law& law) {
    std::vector<ex> code;
    for (const Signal& s : law.signals) code.push_back(s.expr);
    for (const Decision& d : law.decisions)
        for (const auto& clause : d.clauses) code.insert(code.end(), clause.begin(), clause.end());
    for (const Mode& m : law.modes) {
        code.insert(code.end(), m.guards.begin(), m.guards.end());
        code.insert(code.end(), m.outputs.begin(), m.outputs.end());
    }
    for (const ControllerState& z : law.states) code.push_back(z.derivative);
    for (const auto& range : law.input_ranges)
        if (range) code.push_back(range->low), code.push_back(range->high);
    std::set<std::string> read;  // symbols_of() sees through definitions (their values count)
    for (const ex& symbol : symbols_of(code)) read.insert(ex_to<GiNaC::symbol>(symbol).get_name());
    std::vector<std::string> out;
    for (const Parameter& p : model.parameters) {
        const bool design_time = std::any_of(law.design_time.begin(), law.design_time.end(),
                                             [&](const DesignTimeParameter& d) { return d.name == p.name; });
        if (!p.fold && !design_time && !read.count(p.name)) out.push_back(p.name);
    }
    return out;
}

// Values in double through each expression's compiled numeric form
// (value_at): subs() and evalf() of the whole growing point into every
// signal rebuilt each signal's tree at every evaluation.
const Reference& add_reference(Law& law, const Model& model, const std::string& output, int order) {
    Reference reference{output, {}, ""};
    for (const Output& o : model.outputs)
        if (o.name == output) reference.unit = o.unit;
    for (int k = 0; k <= order; ++k) reference.derivatives.emplace_back(output + "_d" + std::to_string(k));
    law.references.push_back(reference);
    return law.references.back();
}

void add_input_ranges(const Model& model, Law& law) {
    law.input_ranges.assign(law.outputs.size(), std::nullopt);
    for (size_t j = 0; j < law.outputs.size(); ++j) {
        const Variable* input = model.find(law.outputs[j]);
        if (!input || !input->range) continue;
        InputRange range;
        for (const auto& [suffix, value] : {std::pair{"_low", input->range->first}, std::pair{"_high", input->range->second}}) {
            const std::string name = input->name + suffix;
            for (const LawParameter& p : law.parameters)
                if (p.name == name)
                    throw SpecError(input->where, "input `" + input->name + "`: the range's parameter `" + name +
                                                      "` would be the law `" + law.name + "`'s own `" + name + "`");
            const ex symbol = add_parameter(law, name, value,
                                            std::string(suffix == std::string("_low") ? "lowest" : "highest") + " value of " +
                                                input->name + " (its [[input]] range): the law saturates there");
            (suffix == std::string("_low") ? range.low : range.high) = symbol;
        }
        law.input_ranges[j] = range;
    }
}

LawValue evaluate(const Law& law, const lst& point) {
    LawValue out;
    lst known = point;
    for (const Signal& s : law.signals) {
        const double value = value_at(s.expr, known);
        out.signals.push_back(value);
        known.append(s.symbol == value);
    }
    for (const Decision& d : law.decisions) {
        bool yes = false;
        for (const auto& clause : d.clauses) {
            bool all = true;
            for (const ex& r : clause) all = all && holds(r, known);  // in order, as far as needed
            yes = yes || all;
            if (yes) break;
        }
        out.decisions.push_back(yes);
        known.append(d.symbol == (yes ? 1 : 0));
    }
    for (size_t m = 0; m < law.modes.size(); ++m) {
        const bool last = m + 1 == law.modes.size();
        bool all = true;
        for (const ex& g : law.modes[m].guards) all = all && holds(g, known);
        if (!last && !all) continue;
        out.mode = m;
        for (const ex& e : law.modes[m].outputs) out.outputs.push_back(value_at(e, known));
        break;
    }
    for (size_t j = 0; j < law.input_ranges.size() && j < out.outputs.size(); ++j) {
        const auto& range = law.input_ranges[j];
        if (!range || !std::isfinite(out.outputs[j])) continue;  // a fault, not a saturation
        const double low = value_at(range->low, known), high = value_at(range->high, known);
        if (out.outputs[j] < low || out.outputs[j] > high) {
            out.outputs[j] = out.outputs[j] < low ? low : high;
            out.saturated = true;
        }
    }
    if (!law.states.empty()) {
        if (law.output_symbols.size() != out.outputs.size()) throw std::logic_error("a dynamic law needs its output symbols");
        for (size_t j = 0; j < out.outputs.size(); ++j) known.append(law.output_symbols[j] == out.outputs[j]);
        for (const ControllerState& z : law.states) out.state_rates.push_back(value_at(z.derivative, known));
    }
    return out;
}

}  // namespace ctrlgen
