// symbolic/functions: the one function table. Each entry's double value, its
// error bound and its precise value against GiNaC's own evaluation of the
// call the entry builds, at random points; each entry recognises the call it
// builds; smoothness against finite differences; the reader accepts exactly
// the entries a spec may write, and refuses every other function GiNaC's
// parser knows at FILE:LINE, naming the known ones.
#include "support.hpp"

#include "spec/parse.hpp"
#include "symbolic/functions.hpp"
#include "symbolic/numeric_form.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>
#include <regex>
#include <set>

using namespace GiNaC;
using namespace ctrlgen;

namespace {

// GiNaC's value of the entry's call at `args`, or NaN where it is not real
// (asin(2)) or undefined (log(0), atan2(0, 0)).
double ginac_value(const FunctionEntry& f, const std::vector<double>& args) {
    exvector numbers;
    for (double a : args) numbers.push_back(numeric(a));
    try {
        const ex value = f.make(numbers).evalf();
        if (!is_a<numeric>(value) || !ex_to<numeric>(value).is_real()) return NAN;
        return ex_to<numeric>(value).to_double();
    } catch (const std::exception&) {
        return NAN;
    }
}

// Random arguments: mostly in [-3, 3], for the projections with low < high
// and an estimate sometimes at a bound.
std::vector<double> random_arguments(const FunctionEntry& f, std::mt19937& rng) {
    std::uniform_real_distribution<double> any(-3, 3);
    std::vector<double> args;
    for (unsigned i = 0; i < f.arity; ++i) args.push_back(any(rng));
    if (f.arity == 4) {
        if (args[2] > args[3]) std::swap(args[2], args[3]);
        const size_t estimate = std::string(f.name) == "project" ? 1 : 0;
        if (rng() % 3 == 0) args[estimate] = args[rng() % 2 ? 2 : 3];
    }
    return args;
}

TEST(FunctionTable, EveryValueEqualsGinacsEvaluationAtRandomPoints) {
    // GiNaC's values to 40 digits: exact, beside double's rounding.
    const long saved_digits = static_cast<long>(Digits);
    Digits = 40;
    std::mt19937 rng(24);
    for (const FunctionEntry& f : function_table()) {
        int real = 0;
        for (int trial = 0; trial < 2000; ++trial) {
            const std::vector<double> args = random_arguments(f, rng);
            const double expected = ginac_value(f, args);
            const double value = f.value(args.data());
            const std::string at = fmt::format("{}({})", f.name, fmt::join(args, ", "));
            if (std::isnan(expected)) {
                EXPECT_FALSE(std::isfinite(value)) << at << " = " << value << ", GiNaC: not real";
                continue;
            }
            ++real;
            EXPECT_NEAR(value, expected, 1e-14 * (1 + std::fabs(expected))) << at;
            // The bound holds the exact value (GiNaC's) when the arguments are exact.
            const std::vector<double> none(args.size(), 0.0);
            const BoundedValue b = f.bounded(args.data(), none.data());
            if (std::isfinite(b.error)) EXPECT_LE(std::fabs(b.value - expected), b.error + 1e-300) << at;
            // In 40 digits, to double's precision.
            std::vector<numeric> exact;
            for (double a : args) exact.push_back(numeric(a));
            const std::optional<numeric> precise = f.precise(exact.data());
            ASSERT_TRUE(precise) << at;
            EXPECT_NEAR(precise->to_double(), expected, 1e-15 * (1 + std::fabs(expected))) << at;
        }
        EXPECT_GT(real, 100) << f.name << ": too few points with a real value";
    }
    Digits = saved_digits;
}

TEST(FunctionTable, EveryEntryRecognisesTheCallItBuilds) {
    const realsymbol a("a"), b("b"), c("c"), d("d");
    const exvector symbols{a, b, c, d};
    for (const FunctionEntry& f : function_table()) {
        const ex call = f.make(exvector(symbols.begin(), symbols.begin() + f.arity));
        EXPECT_EQ(function_of(call), &f) << f.name;
        EXPECT_EQ(find_function(f.name), &f) << f.name;
        if (is_a<function>(call)) EXPECT_EQ(call.nops(), f.arity) << f.name;  // sqrt and pow are powers
    }
    // Arithmetic is not a call.
    EXPECT_EQ(function_of(a * b), nullptr);
    EXPECT_EQ(function_of(pow(a, 3)), nullptr);
    EXPECT_EQ(function_of(pow(a, numeric(3, 2))), nullptr);
    EXPECT_EQ(find_function("zeta"), nullptr);
}

// The slope of f along argument i at args, from the left and from the right.
std::pair<double, double> one_sided_slopes(const FunctionEntry& f, std::vector<double> args, size_t i) {
    constexpr double h = 1e-6;
    const double at = f.value(args.data());
    args[i] += h;
    const double right = (f.value(args.data()) - at) / h;
    args[i] -= 2 * h;
    const double left = (at - f.value(args.data())) / h;
    return {left, right};
}

TEST(FunctionTable, SmoothEntriesHaveOneSlopeAndTheOthersAKinkOrAJump) {
    std::mt19937 rng(7);
    // Where abs, sign and side (at 0) and the projections (an estimate at a
    // bound, the rate or increment at 0) are not differentiable.
    const std::vector<std::vector<double>> corners = {{0, 0, 0, 0}, {0, 1, -1, 1}, {1, 0, -1, 1}};
    for (const FunctionEntry& f : function_table()) {
        if (f.smooth) {
            for (int trial = 0; trial < 100; ++trial) {
                const std::vector<double> args = random_arguments(f, rng);
                if (!std::isfinite(f.value(args.data()))) continue;
                for (size_t i = 0; i < f.arity; ++i) {
                    const auto [left, right] = one_sided_slopes(f, args, i);
                    if (std::isfinite(left) && std::isfinite(right) && std::fabs(left) < 1e4)
                        EXPECT_NEAR(left, right, 1e-3 * (1 + std::fabs(left))) << f.name << " along " << i;
                }
            }
            continue;
        }
        bool kink = false;
        for (const std::vector<double>& corner : corners)
            for (size_t i = 0; i < f.arity; ++i) {
                std::vector<double> args(corner.begin(), corner.begin() + f.arity);
                const auto [left, right] = one_sided_slopes(f, args, i);
                args[i] = 1e-6;
                const double above = f.value(args.data());
                args[i] = -1e-6;
                const bool jump = !(std::fabs(above - f.value(args.data())) < 0.5);
                kink = kink || jump || !(std::fabs(left - right) < 0.5);
            }
        EXPECT_TRUE(kink) << f.name << " is marked not smooth but has one slope at every corner";
    }
}

TEST(FunctionTable, NumericFormEvaluatesThroughTheTable) {
    const realsymbol x("x"), y("y");
    const ex e = atan2(y, x) + sign(x - 1) * abs(y) + project(x, y, -1, 1) + sqrt(x * x + 1);
    NumericForm form({e}, {x, y});
    for (double xv : {-2.0, 0.5, 3.0})
        for (double yv : {-1.0, 0.25, 1.0}) {
            const double xy[] = {yv, xv}, xm1[] = {xv - 1}, ay[] = {yv}, pr[] = {xv, yv, -1, 1};
            const double expected = find_function("atan2")->value(xy) + find_function("sign")->value(xm1) *
                                    std::fabs(ay[0]) + find_function("project")->value(pr) + std::sqrt(xv * xv + 1);
            EXPECT_DOUBLE_EQ(form.evaluate({xv, yv})[0], expected) << xv << ", " << yv;
        }
}

TEST(FunctionTable, PrintersSpellEveryCall) {
    EXPECT_EQ(cpp_spelling("sin"), "ctrlgen::sin");  // the runtime's, of bounded cost (runtime.hpp)
    EXPECT_EQ(cpp_spelling("sqrt"), "std::sqrt");
    EXPECT_EQ(c_spelling("cos", true), "ctrlgen_cos_f");
    EXPECT_EQ(cpp_spelling("sign"), "ctrlgen::sign");
    EXPECT_EQ(c_spelling("abs", false), "fabs");
    EXPECT_EQ(c_spelling("abs", true), "fabsf");
    EXPECT_EQ(c_spelling("project_step", true), "ctrlgen_project_step_f");
    EXPECT_THROW(cpp_spelling("zeta"), std::invalid_argument);
    for (const FunctionEntry& f : function_table()) {
        const std::string cpp = f.cpp, d = f.c_double, s = f.c_float;
        const bool runtime = cpp.rfind("ctrlgen::", 0) == 0;
        EXPECT_TRUE(runtime || cpp.rfind("std::", 0) == 0) << f.name;
        // C99: <math.h>'s double function and its float twin, or the C runtime's _d and _f kernels.
        if (runtime) {
            EXPECT_EQ(d, "ctrlgen_" + std::string(f.name) + "_d");
            EXPECT_EQ(s, "ctrlgen_" + std::string(f.name) + "_f");
        } else {
            EXPECT_EQ(s, d + "f") << f.name;
        }
    }
}

std::string spec_with(const std::string& expression) {
    return "name = \"m\"\n[[state]]\nname = \"x1\"\nrate = \"" + expression + "\"\n";
}

TEST(FunctionTable, TheReaderAcceptsExactlyTheSpecFunctions) {
    std::set<std::string> names;
    for (const auto& [proto, reader] : get_default_reader()) names.insert(proto.first);
    for (const FunctionEntry& f : function_table()) names.insert(f.name);
    const std::regex refused("m\\.toml:4: key `rate` of \\[\\[state\\]\\] `x1`: unknown function `([a-zA-Z0-9_]+)` in "
                             "`[^`]+` \\(the expression language's functions are abs, acos, .*pow \\(2 arguments\\).*\\)");
    size_t accepted = 0;
    for (const std::string& name : names) {
        const FunctionEntry* f = find_function(name);
        const unsigned arity = f ? f->arity : 1;
        std::string call = name + "(x1";
        for (unsigned i = 1; i < arity; ++i) call += " + 1, 0.5";
        call += ")";
        try {
            parse_spec(spec_with(call), "m.toml");
            EXPECT_TRUE(f && f->in_spec) << name << " was accepted";
            ++accepted;
        } catch (const SpecError& e) {
            EXPECT_FALSE(f && f->in_spec) << name << ": " << e.what();
            std::smatch m;
            const std::string what = e.what();
            EXPECT_TRUE(std::regex_match(what, m, refused) && m[1] == name) << what;
        }
    }
    size_t in_spec = 0;
    for (const FunctionEntry& f : function_table()) in_spec += f.in_spec;
    EXPECT_EQ(accepted, in_spec);
    EXPECT_GT(names.size(), in_spec + 20) << "GiNaC's parser should know many functions the language leaves out";
}

TEST(FunctionTable, TheReaderRefusesAWrongNumberOfArguments) {
    try {
        parse_spec(spec_with("atan2(x1) + sin(x1, 2)"), "m.toml");
        ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
        EXPECT_EQ(std::string(e.what()),
                  "m.toml:4: key `rate` of [[state]] `x1`: `atan2` takes 2 arguments, not 1, in `atan2(x1) + sin(x1, 2)`");
    }
    try {
        parse_spec(spec_with("sin(atan2(x1, (1, 2)), 2)"), "m.toml");
        ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
        EXPECT_EQ(std::string(e.what()), "m.toml:4: key `rate` of [[state]] `x1`: `sin` takes 1 argument, not 2, in "
                                         "`sin(atan2(x1, (1, 2)), 2)`");
    }
}

}  // namespace
