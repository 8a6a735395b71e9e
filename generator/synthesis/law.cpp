#include "synthesis/law.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// The point a law is evaluated at, known two ways: in double with a bound on
// each value's error (fast; what the tests' many points take), and exactly
// (sign_at(), exact_value_at()) for what double cannot decide: a guard
// within its error of 0, a value that cannot be told from 0 or has no bound
// (a division by something within its error of 0). So that the mode and the
// values at a point on a singular set, where a factor is exactly 0, do not
// follow the rounding of GiNaC's term order (0 or 1e-19 from run to run).
class LawPoint {
public:
    explicit LawPoint(const lst& point) : known_(point), point_(point) {}

    // The value of e, which may read every value added so far: double's
    // where its error is bounded (its last bits may follow GiNaC's term
    // order, as any value in double), exact where it is not (a division by
    // something within its error of 0: 1/1e-19 or a pole from run to run).
    double value(const ex& e, double* error = nullptr) {
        const NumericForm::Bounded b = bounded_value_at(e, known_, errors_);
        const bool bounded = std::isfinite(b.value) && std::isfinite(b.error);
        if (error) *error = bounded ? b.error : 0;
        return bounded ? b.value : exact_value_at(e, exact());
    }
    // Whether the relation holds.
    bool holds(const ex& relation) {
        if (!is_a<relational>(relation)) throw std::runtime_error("a guard is not a relation");
        const relational& r = ex_to<relational>(relation);
        const ex difference = r.lhs() - r.rhs();
        const NumericForm::Bounded b = bounded_value_at(difference, known_, errors_);
        PointSign sign = PointSign::undefined;
        if (sign_is_certain(b))
            sign = b.value > 0 ? PointSign::positive : b.value < 0 ? PointSign::negative : PointSign::zero;
        else
            sign = sign_at(difference, exact());
        if (sign == PointSign::undefined) throw UndefinedValue("a guard has no value at this point");
        const int s = sign == PointSign::negative ? -1 : sign == PointSign::zero ? 0 : 1;
        if (r.info(info_flags::relation_equal)) return s == 0;
        if (r.info(info_flags::relation_not_equal)) return s != 0;
        if (r.info(info_flags::relation_less)) return s < 0;
        if (r.info(info_flags::relation_less_or_equal)) return s <= 0;
        if (r.info(info_flags::relation_greater)) return s > 0;
        return s >= 0;
    }
    // symbol's value is `value` (within `error`), the value of `expression`.
    void add(const ex& symbol, const ex& expression, double value, double error) {
        known_.append(symbol == value);
        if (error > 0) errors_[symbol] = numeric(error);
        added_.push_back(symbol == expression);
    }

private:
    // The point and every value added so far, exactly: built when first
    // needed, then extended by the values added since (each substituted once).
    const lst& exact() {
        if (!exact_) exact_ = exact_point(point_);
        for (; exact_count_ < added_.size(); ++exact_count_) {
            const ex& relation = added_[exact_count_];
            exact_->append(relation.lhs() == relation.rhs().subs(*exact_, subs_options::no_pattern));
        }
        return *exact_;
    }

    lst known_;
    const lst point_;
    exmap errors_;  // looked up only, never iterated
    std::vector<ex> added_;
    std::optional<lst> exact_;
    size_t exact_count_ = 0;  // how many of added_ exact_ holds
};

}  // namespace

bool holds(const ex& relation, const lst& point) { return LawPoint(point).holds(relation); }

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
    law.input_ranges.assign(law.plant_inputs.size(), std::nullopt);
    for (size_t j = 0; j < law.plant_inputs.size(); ++j) {
        const Variable* input = model.find(law.plant_inputs[j]);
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
    LawPoint known(point);
    for (const Signal& s : law.signals) {
        double error = 0;
        const double value = known.value(s.expr, &error);
        out.signals.push_back(value);
        known.add(s.symbol, s.expr, value, error);
    }
    for (const Decision& d : law.decisions) {
        bool yes = false;
        for (const auto& clause : d.clauses) {
            bool all = true;
            for (const ex& r : clause) all = all && known.holds(r);  // in order, as far as needed
            yes = yes || all;
            if (yes) break;
        }
        out.decisions.push_back(yes);
        known.add(d.symbol, yes ? 1 : 0, yes ? 1 : 0, 0);
    }
    for (size_t m = 0; m < law.modes.size(); ++m) {
        const bool last = m + 1 == law.modes.size();
        bool all = true;
        for (const ex& g : law.modes[m].guards) all = all && known.holds(g);
        if (!last && !all) continue;
        out.mode = m;
        for (const ex& e : law.modes[m].outputs) out.outputs.push_back(known.value(e));
        break;
    }
    for (size_t j = 0; j < law.input_ranges.size() && j < out.outputs.size(); ++j) {
        const auto& range = law.input_ranges[j];
        if (!range || !std::isfinite(out.outputs[j])) continue;  // a fault, not a saturation
        const double low = known.value(range->low), high = known.value(range->high);
        if (out.outputs[j] < low || out.outputs[j] > high) {
            out.outputs[j] = out.outputs[j] < low ? low : high;
            out.saturated = true;
        }
    }
    if (!law.states.empty()) {
        if (law.plant_input_symbols.size() != out.outputs.size()) throw std::logic_error("a dynamic law needs its output symbols");
        for (size_t j = 0; j < out.outputs.size(); ++j) {
            const ex& u = law.plant_input_symbols[j];
            known.add(u, exact_rational(out.outputs[j]), out.outputs[j], 0);  // the input as applied (clamped)
        }
        for (const ControllerState& z : law.states) out.state_rates.push_back(known.value(z.derivative));
    }
    return out;
}

}  // namespace ctrlgen
