#include "cli/point.hpp"

#include "cli/usage.hpp"
#include "generated_numbers.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"

#include <cmath>
#include <cstdlib>
#include <utility>
#include <vector>

namespace ctrlgen::cli {

namespace {

struct Assignment {
    std::string name;
    double value;
    GiNaC::numeric exact;  // the rational the text denotes: 0.1 is 1/10
};

// The number as typed, exactly: a decimal is the rational it denotes; any
// other form strtod takes (a hex float) is the double it is.
GiNaC::numeric exact_number(const std::string& text, double value) {
    try {
        return exact_decimal(text);
    } catch (const std::exception&) {
        return exact_rational(value);
    }
}

// "a=1,b=2" -> assignments; a malformed item is a usage error.
std::vector<Assignment> assignments(const std::string& text, const std::string& flag) {
    std::vector<Assignment> out;
    std::map<std::string, std::string> seen;  // name -> the item that gave it
    size_t start = 0;
    while (start <= text.size()) {
        const size_t comma = text.find(',', start);
        const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        const size_t eq = item.find('=');
        if (eq == std::string::npos || eq == 0) throw UsageError(flag + ": expected name=value, got `" + item + "`");
        // strtod, not stod: stod refuses a subnormal (1e-310) as out of
        // range, although it is a double, as the spec reader reads it.
        const std::string number = item.substr(eq + 1);
        char* end = nullptr;
        const double v = std::strtod(number.c_str(), &end);
        if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(v))
            throw UsageError(flag + ": `" + number + "` is not a finite number (in `" + item + "`)");
        out.push_back({item.substr(0, eq), v, exact_number(number, v)});
        // Taking the last of two values would hide a typo in a long list.
        const auto [earlier, first_time] = seen.emplace(item.substr(0, eq), item);
        if (!first_time)
            throw UsageError(flag + ": `" + earlier->first + "` is given twice (`" + earlier->second + "` and `" + item + "`)");
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

}  // namespace

double Point::value(const GiNaC::ex& e) const {
    try {
        // In double where its error bound tells it from 0 (only its last bit
        // may follow GiNaC's term order), exactly otherwise, as sign_at()
        // decides: 0 where the value is exactly 0 (a double rounded in term
        // order gave 0 or 1e-19 from run to run).
        try {
            const NumericForm::Bounded b = bounded_value_at(e, substitution);
            if (sign_is_certain(b)) return b.value;
        } catch (const std::runtime_error&) {  // a function the numeric form does not know: exactly
        }
        return exact_value_at(e, substitution);
    } catch (const std::exception&) {
        return std::nan("");
    }
}

Point point_of(const Model& m, const std::string& at, const std::string& set, const std::vector<std::string>& references) {
    Point point;
    for (const std::string& r : references) point.references[r] = 0;
    for (const State& x : m.states) point.variables[x.name] = 0;
    for (const Variable& v : m.inputs) point.variables[v.name] = 0;
    for (const Variable& v : m.disturbances) point.variables[v.name] = 0;
    std::map<std::string, GiNaC::numeric> exact;  // every value, as the exact rational it denotes
    for (const auto& [name, value] : point.variables) exact[name] = 0;
    for (const auto& [name, value] : point.references) point.exact_references[name] = 0;
    std::map<std::string, double> params;
    for (const Parameter& p : m.parameters) params[p.name] = p.value;
    if (!at.empty())
        for (const Assignment& a : assignments(at, "--at")) {
            if (point.references.count(a.name)) {
                point.references[a.name] = a.value;
                point.exact_references[a.name] = a.exact;
                continue;
            }
            if (!point.variables.count(a.name)) {
                if (params.count(a.name)) throw UsageError("--at: `" + a.name + "` is a parameter: give it with --set");
                throw UsageError("--at: unknown state, input or disturbance" + std::string(references.empty() ? "" : " or reference") +
                                 " `" + a.name + "`");
            }
            point.variables[a.name] = a.value;
            exact[a.name] = a.exact;
        }
    // The spec's values as the exact rationals the spec's decimals denote.
    GiNaC::lst parameters = m.exact_parameter_values();
    if (!set.empty())
        for (const Assignment& a : assignments(set, "--set")) {
            if (!params.count(a.name)) {
                if (point.variables.count(a.name)) throw UsageError("--set: `" + a.name + "` is not a parameter: give it with --at");
                throw UsageError("--set: unknown parameter `" + a.name + "`");
            }
            for (size_t i = 0; i < m.parameters.size(); ++i)
                if (m.parameters[i].name == a.name) parameters.let_op(i) = m.parameters[i].symbol == a.exact;
        }
    // First the exponents: undefined_with() computes with the exact values, 10^(10^154) too.
    if (!set.empty()) check_parameter_exponents(m, parameters, " (given with --set)");
    if (const auto undefined = undefined_with(m, parameters))
        throw SpecError(undefined->where, undefined->owner + ": " + describe(*undefined) + " (given with --set)");
    // Exact rationals, so that whether a quantity vanishes here is decided
    // exactly (sign_at()) and its value does not depend on GiNaC's term order.
    point.substitution = parameters;
    for (const State& x : m.states) point.substitution.append(x.symbol == exact[x.name]);
    for (const Variable& v : m.inputs) point.substitution.append(v.symbol == exact[v.name]);
    for (const Variable& v : m.disturbances) point.substitution.append(v.symbol == exact[v.name]);
    return point;
}

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace ctrlgen::cli
