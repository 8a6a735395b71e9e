#include "synthesis/methods.hpp"

#include "synthesis/lyapunov_check.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"

#include <cln/exception.h>
#include <cln/float.h>
#include <ginac/ginac.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace ctrlgen {

namespace {
using Method = Law (*)(const Model&, const ControllerRequest&, Analyses&);
const std::map<std::string, Method>& registry() {
    static const std::map<std::string, Method> methods = {
        {"io_linearization", &io_linearization},
        {"flat_linearization", &flat_linearization},
        {"adaptive_output_backstepping", &adaptive_output_backstepping},
        {"pid", &pid},
        {"biased_pid", &biased_pid},
        {"output_feedback_backstepping", &output_feedback_backstepping},
        {"backstepping", &backstepping},
        {"lqr", &lqr},
        {"pole_placement", &pole_placement},
    };
    return methods;
}

// A method that divides by a number of its keys (a gain, a filter constant,
// a `design` point's parameter) that is 0 meets GiNaC's division by zero
// (power::eval(), numeric::div()) wherever it computes with it; the methods
// refuse the zeros they know of at their keys (keys.fail), and this is the
// net under them: a SpecError at the controller's `design` key when it has
// one (the parameter values it designs at), else at the [[controller]].
SpecError divides_by_zero(const ControllerRequest& request, const std::exception& e) {
    const Value* design = request.keys.find("design");
    return SpecError(design ? design->where : request.where,
                     "[[controller]] `" + request.name + "` (method " + request.method + "): " +
                         (design ? "key `design`: " : "") + "the design divides by zero (" + ginac_reason(e) +
                         ") with the controller's numbers: a gain, design constant or `design` parameter of 0 where the "
                         "method divides by it (docs/spec-format.md lists each key's range)");
}

}  // namespace

std::vector<std::string> method_names() {
    std::vector<std::string> names;
    for (const auto& [name, method] : registry()) names.push_back(name);
    return names;
}

namespace {

// `estimator = "NAME"` (an [[observer]] of the spec) and `input_delay = 0 | 1`, taken out of the request.
void read_loop_keys(const Model& model, ControllerRequest& request, std::string& estimator, int& input_delay) {
    const std::string owner = "[[controller]] `" + request.name + "`";
    std::vector<std::pair<std::string, Value>> rest;
    bool delay_given = false;
    Location delay_where;
    for (auto& [key, value] : request.keys.entries) {
        if (key == "estimator") {
            if (value.kind != Value::Kind::string) throw SpecError(value.where, owner + ": key `estimator`: must be the name of an [[observer]]");
            bool known = false;
            for (const ControllerRequest& o : model.observers) known = known || o.name == value.string;
            if (!known) throw SpecError(value.where, owner + ": key `estimator`: the spec has no [[observer]] `" + value.string + "`");
            estimator = value.string;
        } else if (key == "input_delay") {
            if (value.kind != Value::Kind::number || (value.number != 0 && value.number != 1))
                throw SpecError(value.where, owner + ": key `input_delay`: must be 0 (the input acts at once) or 1 (from the next sample)");
            input_delay = static_cast<int>(value.number);
            delay_given = true;
            delay_where = value.where;
        } else {
            rest.emplace_back(key, value);
        }
    }
    if (delay_given && estimator.empty())
        throw SpecError(delay_where, owner + ": key `input_delay`: only with `estimator` (it says what input the observer was given)");
    request.keys.entries = std::move(rest);
}

}  // namespace

Law synthesise(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    const auto it = registry().find(request.method);
    if (it == registry().end()) {
        std::string known;
        for (const std::string& n : method_names()) known += (known.empty() ? "`" : ", `") + n + "`";
        throw SpecError(request.method_where, "[[controller]] `" + request.name + "`: key `method`: unknown method `" +
                                                  request.method + "` (known: " + known + ")");
    }
    try {
        // The loop's keys are every method's: read here, the method sees the rest.
        ControllerRequest own = request;
        std::string estimator;
        int input_delay = 1;
        read_loop_keys(model, own, estimator, input_delay);
        Law law = it->second(model, own, analyses);
        if (!estimator.empty() && law.reads_outputs)
            throw SpecError(request.keys.find("estimator")->where, "[[controller]] `" + request.name + "`: key `estimator`: method " +
                                                                    request.method + " measures outputs, not the state an observer estimates");
        law.estimator = estimator;
        law.input_delay = input_delay;
        check_lyapunov_rates(model, request, law);
        add_input_ranges(model, law);
        // The design-time parameters in the model's order, whatever order the method found them in.
        auto order = [&](const DesignTimeParameter& d) {
            size_t i = 0;
            while (i < model.parameters.size() && model.parameters[i].name != d.name) ++i;
            return i;
        };
        std::stable_sort(law.design_time.begin(), law.design_time.end(),
                         [&](const DesignTimeParameter& a, const DesignTimeParameter& b) { return order(a) < order(b); });
        // A design constant the spec's numbers take beyond double's range
        // (a bound twice a nominal value near the largest double) would be
        // printed as inf, or tiny, as 0: refused, as the derivation's own
        // numbers are.
        for (const LawParameter& p : law.parameters)
            if (!std::isfinite(p.value) || (p.value != 0 && std::fabs(p.value) < std::numeric_limits<double>::min()))
                throw SpecError(request.where, "[[controller]] `" + request.name + "` (method " + request.method +
                                                   "): its design constant `" + p.name + "` (" + p.doc + ") is " +
                                                   fmt::format("{}", p.value) +
                                                   ", outside double's normal range: rescale the spec's parameters");
        for (const ControllerState& z : law.states)
            if (!std::isfinite(z.initial))
                throw SpecError(request.where, "[[controller]] `" + request.name + "` (method " + request.method +
                                                   "): the initial value of its state `" + z.name + "` is " +
                                                   fmt::format("{}", z.initial) + ": rescale the spec's parameters");
        return law;
    } catch (const GiNaC::pole_error& e) {
        throw divides_by_zero(request, e);
    } catch (const std::overflow_error& e) {
        if (std::string(e.what()).find("division by zero") == std::string::npos) throw;
        throw divides_by_zero(request, e);
    } catch (const cln::division_by_0_exception& e) {
        throw divides_by_zero(request, e);
    } catch (const cln::floating_point_underflow_exception&) {
        throw SpecError(request.where, "[[controller]] `" + request.name + "` (method " + request.method +
                                           "): a number of the design falls below double's range (floating-point "
                                           "underflow): a number of the controller or a parameter is too small for its units");
    } catch (const cln::floating_point_overflow_exception&) {
        throw SpecError(request.where, "[[controller]] `" + request.name + "` (method " + request.method +
                                           "): a number of the design is beyond double's range (floating-point "
                                           "overflow): a number of the controller or a parameter is too large for its units");
    } catch (const UndefinedValue& e) {
        // A method's numeric design or checks (at the spec's values, the
        // design point, random states of the operating region) met a point
        // where the model has no value: the spec's numbers put a singularity
        // there (a gap X0 = 0, say).
        const Value* design = request.keys.find("design");
        throw SpecError(design ? design->where : request.where,
                        "[[controller]] `" + request.name + "` (method " + request.method + "): " +
                            (design ? "key `design`: " : "") + "the model has no value where the method evaluates it (" +
                            e.what() + "): check the parameters' values" + (design ? " at the design point" : "") +
                            " and the operating region");
    }
}

Law synthesise(const Model& model, const ControllerRequest& request) {
    Analyses analyses(model);
    return synthesise(model, request, analyses);
}

}  // namespace ctrlgen
