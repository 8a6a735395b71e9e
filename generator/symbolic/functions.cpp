#include "symbolic/functions.hpp"

#include "symbolic/calculus.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

namespace {

constexpr double u = 0x1p-53;  // the unit roundoff of double
constexpr double infinity = std::numeric_limits<double>::infinity();

// The rounding of a libm function: 2u|f| (one to two units in the last
// place) for those glibc documents within 1 ulp, twice that for sinh, cosh
// and tanh, which it documents within 2 (tanh(-0.5081020905888876) is 2 ulp
// off: tests/test_functions.cpp found it).
constexpr double kOneUlp = 2 * u, kTwoUlps = 4 * u;

// First order: |f'| times the argument's error, plus the rounding of f; no
// bound when the argument's error is not small beside the argument.
BoundedValue smooth(double f, double slope, double a, double e, double rounding) {
    return {f, (e < 0.1 * (1 + std::fabs(a)) ? std::fabs(slope) * e : infinity) + rounding * std::fabs(f)};
}

// A real number, or nullopt (asin(2), sqrt(-1), ... are complex).
std::optional<numeric> real_only(const numeric& r) {
    if (!r.is_real()) return std::nullopt;
    return r;
}

// The runtime's ctrlgen::project and ctrlgen::project_step, in double.
double project_value(double rate, double estimate, double low, double high) {
    const bool stopped = (estimate >= high && rate >= 0) || (estimate <= low && rate <= 0);
    return stopped ? 0.0 : rate;
}

double project_step_value(double estimate, double increment, double low, double high) {
    const double next = estimate + project_value(increment, estimate, low, high);
    if (next > high && estimate <= high) return high;
    if (next < low && estimate >= low) return low;
    return next;
}

// sign() and side() are exact where the argument is certainly away from 0.
BoundedValue sign_like(double value, double a, double e) {
    if (std::isnan(a)) return {NAN, infinity};
    return {value, std::fabs(a) > e ? 0 : infinity};
}

// project() and project_step(): exact where no comparison is in doubt,
// unknown (infinite) where one is. `r` is the argument compared with 0, `z`
// the estimate compared with the bounds (arguments 2 and 3).
bool projection_is_sure(const double* a, const double* e, size_t r, size_t z) {
    return std::fabs(a[r]) > e[r] && std::fabs(a[z] - a[2]) > e[z] + e[2] && std::fabs(a[z] - a[3]) > e[z] + e[3];
}

// x^p in double with its error (as NumericForm bounds a power).
BoundedValue power_bounded(double b, double p, double eb, double ep) {
    const double value = std::pow(b, p);
    if (!(eb < 0.5 * std::fabs(b))) return {value, infinity};
    return {value, std::fabs(p * value / b) * eb * 2 + std::fabs(std::log(std::fabs(b)) * value) * ep * 2 +
                       4 * u * std::fabs(value)};
}

bool is_sqrt(const ex& e) { return is_a<power>(e) && e.op(1).is_equal(numeric(1, 2)); }
bool is_pow(const ex& e) { return is_a<power>(e) && !is_a<numeric>(e.op(1)); }

#define CTRLGEN_IS(f) [](const ex& e) { return is_ex_the_function(e, f); }

// sin, cos, tan and their inverses.
std::vector<FunctionEntry> trigonometric_entries() {
    return {
        {"sin", 1, true, true, CTRLGEN_IS(sin), [](const exvector& a) -> ex { return sin(a[0]); },
         [](const double* a) { return std::sin(a[0]); },
         [](const double* a, const double* e) { return BoundedValue{std::sin(a[0]), std::min(e[0], 2.0) + 2 * u}; },
         [](const numeric* a) { return real_only(sin(a[0])); },
         "\\sin\\left(", "\\right)", "ctrlgen::sin", "ctrlgen_sin_d", "ctrlgen_sin_f"},
        {"cos", 1, true, true, CTRLGEN_IS(cos), [](const exvector& a) -> ex { return cos(a[0]); },
         [](const double* a) { return std::cos(a[0]); },
         [](const double* a, const double* e) { return BoundedValue{std::cos(a[0]), std::min(e[0], 2.0) + 2 * u}; },
         [](const numeric* a) { return real_only(cos(a[0])); },
         "\\cos\\left(", "\\right)", "ctrlgen::cos", "ctrlgen_cos_d", "ctrlgen_cos_f"},
        {"tan", 1, true, true, CTRLGEN_IS(tan), [](const exvector& a) -> ex { return tan(a[0]); },
         [](const double* a) { return std::tan(a[0]); },
         [](const double* a, const double* e) {
             const double t = std::tan(a[0]);
             return smooth(t, 2 * (1 + t * t), a[0], e[0], kOneUlp);
         },
         [](const numeric* a) { return real_only(tan(a[0])); },
         "\\tan\\left(", "\\right)", "std::tan", "tan", "tanf"},
        {"asin", 1, true, true, CTRLGEN_IS(asin), [](const exvector& a) -> ex { return asin(a[0]); },
         [](const double* a) { return std::asin(a[0]); },
         [](const double* a, const double* e) {
             const double reach = std::fabs(a[0]) + e[0], value = std::asin(a[0]);
             return BoundedValue{value, reach < 1 ? e[0] / std::sqrt(1 - reach * reach) + 2 * u * std::fabs(value) : infinity};
         },
         [](const numeric* a) { return real_only(asin(a[0])); },
         "\\arcsin\\left(", "\\right)", "std::asin", "asin", "asinf"},
        {"acos", 1, true, true, CTRLGEN_IS(acos), [](const exvector& a) -> ex { return acos(a[0]); },
         [](const double* a) { return std::acos(a[0]); },
         [](const double* a, const double* e) {
             const double reach = std::fabs(a[0]) + e[0], value = std::acos(a[0]);
             return BoundedValue{value, reach < 1 ? e[0] / std::sqrt(1 - reach * reach) + 2 * u * std::fabs(value) : infinity};
         },
         [](const numeric* a) { return real_only(acos(a[0])); },
         "\\arccos\\left(", "\\right)", "std::acos", "acos", "acosf"},
        {"atan", 1, true, true, CTRLGEN_IS(atan), [](const exvector& a) -> ex { return atan(a[0]); },
         [](const double* a) { return std::atan(a[0]); },
         [](const double* a, const double* e) {
             const double value = std::atan(a[0]);
             return BoundedValue{value, e[0] + 2 * u * std::fabs(value)};
         },
         [](const numeric* a) { return real_only(atan(a[0])); },
         "\\arctan\\left(", "\\right)", "std::atan", "atan", "atanf"},
        {"atan2", 2, true, true, CTRLGEN_IS(atan2), [](const exvector& a) -> ex { return atan2(a[0], a[1]); },
         [](const double* a) { return std::atan2(a[0], a[1]); },
         [](const double* a, const double* e) {
             const double r = std::hypot(a[0], a[1]), spread = e[0] + e[1], value = std::atan2(a[0], a[1]);
             return BoundedValue{value, spread < 0.5 * r ? 2 * spread / r + 2 * u * std::fabs(value) : infinity};
         },
         [](const numeric* a) -> std::optional<numeric> {
             if (a[0].is_zero() && a[1].is_zero()) return std::nullopt;
             return real_only(atan(a[0], a[1]));
         },
         "\\operatorname{atan2}\\left(", "\\right)", "std::atan2", "atan2", "atan2f"},
    };
}

// exp, log and the hyperbolic functions.
std::vector<FunctionEntry> exponential_entries() {
    return {
        {"exp", 1, true, true, CTRLGEN_IS(exp), [](const exvector& a) -> ex { return exp(a[0]); },
         [](const double* a) { return std::exp(a[0]); },
         [](const double* a, const double* e) {
             const double value = std::exp(a[0]);
             return BoundedValue{value, value * std::expm1(e[0]) + 2 * u * value};
         },
         [](const numeric* a) { return real_only(exp(a[0])); },
         "\\exp\\left(", "\\right)", "std::exp", "exp", "expf"},
        {"log", 1, true, true, CTRLGEN_IS(log), [](const exvector& a) -> ex { return log(a[0]); },
         [](const double* a) { return a[0] > 0 ? std::log(a[0]) : (a[0] == 0 ? -infinity : NAN); },
         [](const double* a, const double* e) {
             const double value = a[0] > 0 ? std::log(a[0]) : NAN;
             return BoundedValue{value, e[0] < 0.5 * a[0] ? 2 * e[0] / a[0] + 2 * u * std::fabs(value) : infinity};
         },
         [](const numeric* a) -> std::optional<numeric> {
             if (!a[0].is_positive()) return std::nullopt;
             return real_only(log(a[0]));
         },
         "\\log\\left(", "\\right)", "std::log", "log", "logf"},
        {"sinh", 1, true, true, CTRLGEN_IS(sinh), [](const exvector& a) -> ex { return sinh(a[0]); },
         [](const double* a) { return std::sinh(a[0]); },
         [](const double* a, const double* e) {
             return smooth(std::sinh(a[0]), 2 * std::cosh(std::fabs(a[0]) + e[0]), a[0], e[0], kTwoUlps);
         },
         [](const numeric* a) { return real_only(sinh(a[0])); },
         "\\sinh\\left(", "\\right)", "std::sinh", "sinh", "sinhf"},
        {"cosh", 1, true, true, CTRLGEN_IS(cosh), [](const exvector& a) -> ex { return cosh(a[0]); },
         [](const double* a) { return std::cosh(a[0]); },
         [](const double* a, const double* e) {
             return smooth(std::cosh(a[0]), 2 * std::cosh(std::fabs(a[0]) + e[0]), a[0], e[0], kTwoUlps);
         },
         [](const numeric* a) { return real_only(cosh(a[0])); },
         "\\cosh\\left(", "\\right)", "std::cosh", "cosh", "coshf"},
        {"tanh", 1, true, true, CTRLGEN_IS(tanh), [](const exvector& a) -> ex { return tanh(a[0]); },
         [](const double* a) { return std::tanh(a[0]); },
         [](const double* a, const double* e) {
             const double value = std::tanh(a[0]);
             return BoundedValue{value, e[0] + kTwoUlps * std::fabs(value)};
         },
         [](const numeric* a) { return real_only(tanh(a[0])); },
         "\\tanh\\left(", "\\right)", "std::tanh", "tanh", "tanhf"},
    };
}

// The powers a spec writes as calls (GiNaC makes them powers), abs and sign.
std::vector<FunctionEntry> power_and_sign_entries() {
    return {
        {"sqrt", 1, true, true, is_sqrt, [](const exvector& a) -> ex { return sqrt(a[0]); },
         [](const double* a) { return std::sqrt(a[0]); },
         [](const double* a, const double* e) {
             BoundedValue b = power_bounded(a[0], 0.5, e[0], 0);
             b.value = std::sqrt(a[0]);
             return b;
         },
         [](const numeric* a) -> std::optional<numeric> { return real_only(sqrt(a[0])); },
         "\\sqrt{", "}", "std::sqrt", "sqrt", "sqrtf"},
        {"pow", 2, true, true, is_pow, [](const exvector& a) -> ex { return pow(a[0], a[1]); },
         [](const double* a) { return std::pow(a[0], a[1]); },
         [](const double* a, const double* e) { return power_bounded(a[0], a[1], e[0], e[1]); },
         [](const numeric* a) -> std::optional<numeric> {
             if (a[0].is_zero()) return std::nullopt;
             return real_only(a[0].power(a[1]));
         },
         "\\operatorname{pow}\\left(", "\\right)", "std::pow", "pow", "powf"},
        {"abs", 1, true, false, CTRLGEN_IS(abs), [](const exvector& a) -> ex { return abs(a[0]); },
         [](const double* a) { return std::fabs(a[0]); },
         [](const double* a, const double* e) { return BoundedValue{std::fabs(a[0]), e[0]}; },
         [](const numeric* a) { return real_only(abs(a[0])); },
         "\\left|", "\\right|", "std::abs", "fabs", "fabsf"},
        {"sign", 1, true, false, CTRLGEN_IS(sign), [](const exvector& a) -> ex { return sign(a[0]); },
         [](const double* a) { return std::isnan(a[0]) ? NAN : static_cast<double>((a[0] > 0) - (a[0] < 0)); },
         [](const double* a, const double* e) { return sign_like((a[0] > 0) - (a[0] < 0), a[0], e[0]); },
         [](const numeric* a) -> std::optional<numeric> { return numeric(a[0].is_zero() ? 0 : a[0].is_positive() ? 1 : -1); },
         "\\operatorname{sign}\\left(", "\\right)", "ctrlgen::sign", "ctrlgen_sign_d", "ctrlgen_sign_f"},
    };
}

// The methods' own: a law's sign that is never 0, and the projection of an
// adaptive estimate (calculus.hpp says what each computes).
std::vector<FunctionEntry> method_entries() {
    return {
        {"side", 1, false, false, CTRLGEN_IS(side), [](const exvector& a) -> ex { return side(a[0]); },
         [](const double* a) { return std::isnan(a[0]) ? NAN : (a[0] < 0 ? -1.0 : 1.0); },
         [](const double* a, const double* e) { return sign_like(a[0] < 0 ? -1 : 1, a[0], e[0]); },
         [](const numeric* a) -> std::optional<numeric> { return numeric(a[0].is_negative() ? -1 : 1); },
         "\\operatorname{side}\\left(", "\\right)", "ctrlgen::side", "ctrlgen_side_d", "ctrlgen_side_f"},
        {"project", 4, false, false, CTRLGEN_IS(project),
         [](const exvector& a) -> ex { return project(a[0], a[1], a[2], a[3]); },
         [](const double* a) { return project_value(a[0], a[1], a[2], a[3]); },
         [](const double* a, const double* e) {
             return BoundedValue{project_value(a[0], a[1], a[2], a[3]), projection_is_sure(a, e, 0, 1) ? e[0] : infinity};
         },
         [](const numeric* a) -> std::optional<numeric> { return ex_to<numeric>(project(a[0], a[1], a[2], a[3])); },
         "\\operatorname{project}\\left(", "\\right)", "ctrlgen::project", "ctrlgen_project_d", "ctrlgen_project_f"},
        {"project_step", 4, false, false, CTRLGEN_IS(project_step),
         [](const exvector& a) -> ex { return project_step(a[0], a[1], a[2], a[3]); },
         [](const double* a) { return project_step_value(a[0], a[1], a[2], a[3]); },
         [](const double* a, const double* e) {
             const double value = project_step_value(a[0], a[1], a[2], a[3]);
             return BoundedValue{value, projection_is_sure(a, e, 1, 0) ? e[0] + e[1] + 2 * u * std::fabs(value) : infinity};
         },
         [](const numeric* a) -> std::optional<numeric> { return ex_to<numeric>(project_step(a[0], a[1], a[2], a[3])); },
         "\\operatorname{project\\_step}\\left(", "\\right)", "ctrlgen::project_step", "ctrlgen_project_step_d",
         "ctrlgen_project_step_f"},
    };
}

// The spec's functions by name (the order messages list them in), then the
// methods' own.
std::vector<FunctionEntry> make_table() {
    std::vector<FunctionEntry> table;
    for (auto group : {trigonometric_entries, exponential_entries, power_and_sign_entries, method_entries})
        for (const FunctionEntry& entry : group()) table.push_back(entry);
    std::stable_sort(table.begin(), table.end(), [](const FunctionEntry& a, const FunctionEntry& b) {
        return a.in_spec != b.in_spec ? a.in_spec : a.in_spec && std::string(a.name) < b.name;
    });
    return table;
}

#undef CTRLGEN_IS

}  // namespace

const std::vector<FunctionEntry>& function_table() {
    static const std::vector<FunctionEntry> table = make_table();
    return table;
}

const FunctionEntry* find_function(const std::string& name) {
    for (const FunctionEntry& f : function_table())
        if (name == f.name) return &f;
    return nullptr;
}

const FunctionEntry* function_of(const ex& e) {
    if (!is_a<function>(e) && !is_a<power>(e)) return nullptr;
    for (const FunctionEntry& f : function_table())
        if (f.is_call(e)) return &f;
    return nullptr;
}

std::string spec_function_list() {
    std::string out;
    for (const FunctionEntry& f : function_table()) {
        if (!f.in_spec) continue;
        out += (out.empty() ? "" : ", ") + std::string(f.name);
        if (f.arity != 1) out += " (" + std::to_string(f.arity) + " arguments)";
    }
    return out;
}

const prototype_table& spec_functions() {
    static const prototype_table table = [] {
        prototype_table t;
        const prototype_table& all = get_default_reader();
        for (const FunctionEntry& f : function_table()) {
            if (!f.in_spec) continue;
            const auto found = all.find({f.name, f.arity});
            if (found == all.end())
                throw std::logic_error(std::string("GiNaC's parser has no function ") + f.name + "() of " +
                                       std::to_string(f.arity) + " arguments");
            t.insert(*found);
        }
        return t;
    }();
    return table;
}

namespace {

const FunctionEntry& entry_named(const std::string& name) {
    const FunctionEntry* f = find_function(name);
    if (!f) throw std::invalid_argument("the function table has no function `" + name + "`");
    return *f;
}

}  // namespace

std::string cpp_spelling(const std::string& name) { return entry_named(name).cpp; }

std::string c_spelling(const std::string& name, bool single_precision) {
    const FunctionEntry& f = entry_named(name);
    return single_precision ? f.c_float : f.c_double;
}

}  // namespace ctrlgen
