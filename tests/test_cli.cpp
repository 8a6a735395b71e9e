// The command line through the built executable: help (exit 0), usage errors
// (exit 2, message and usage on stderr), `analyze --json`, and `eval --json`
// with its keys as docs/cli.md and eval --help list them and its numbers
// those of the in-process analyses and laws at its point. What the analyses
// find (relative degrees, decoupling matrices, flat outputs, singular sets)
// is tested on Analyses itself (test_analysis.cpp, test_flatness.cpp,
// test_dynamic_extension.cpp); the laws' closed forms where one is worked out
// by hand (fl below) stay here while no synthesis test has them.
#include "run_ctrlgen.hpp"
#include "analysis/relative_degree.hpp"
#include "spec/parse.hpp"
#include "support.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <sys/resource.h>

namespace ctrlgen::test {
namespace {

using nlohmann::json;
using GiNaC::ex;
using GiNaC::lst;
using GiNaC::matrix;

// specs/amb_flux3.toml and specs/amb_selfsensing4.toml share these values.
constexpr double m = 2.5, mu0 = 1.25e-6, Ag = 0.0014, N = 108;
constexpr double kappa = m * mu0 * Ag;
constexpr double kTolerance = 1e-12;

const std::string kFlux3 = spec_path("amb_flux3.toml");
const std::string kSelfSensing4 = spec_path("amb_selfsensing4.toml");

// A JSON number within kTolerance (relative) of the value worked out by hand.
::testing::AssertionResult near(const json& value, double expected) {
    if (!value.is_number()) return ::testing::AssertionFailure() << value << " is not a number";
    return close(value.get<double>(), expected, kTolerance);
}

std::set<std::string> keys_of(const json& object) {
    std::set<std::string> keys;
    for (const auto& [key, value] : object.items()) keys.insert(key);
    return keys;
}

// Exit 0 and stdout parsed as JSON (a parse error fails the test by throwing).
json run_json(const std::vector<std::string>& args) {
    const RunResult run = run_ctrlgen(args);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.err, "");
    return json::parse(run.out);
}

json eval_json(const std::string& spec, const std::string& at, const std::vector<std::string>& more = {}) {
    std::vector<std::string> args = {"eval", spec, "--at", at, "--json"};
    args.insert(args.end(), more.begin(), more.end());
    return run_json(args);
}

// Exit 2, nothing on stdout, "ctrlgen: MESSAGE" and the usage on stderr.
::testing::AssertionResult usage_error(const std::vector<std::string>& args, const std::string& message) {
    const RunResult run = run_ctrlgen(args);
    if (run.exit_code != 2)
        return ::testing::AssertionFailure() << "exit code " << run.exit_code << ", expected 2; stderr:\n" << run.err;
    if (!run.out.empty()) return ::testing::AssertionFailure() << "stdout is not empty:\n" << run.out;
    if (run.err.rfind("ctrlgen: " + message, 0) != 0)
        return ::testing::AssertionFailure() << "stderr does not start with `ctrlgen: " << message << "`:\n" << run.err;
    if (run.err.find("usage: ctrlgen generate SPEC...") == std::string::npos)
        return ::testing::AssertionFailure() << "stderr lacks the usage:\n" << run.err;
    return ::testing::AssertionSuccess();
}

// Coefficients c0..c(r-1) of prod (s - p) = s^r + c(r-1) s^(r-1) + ... + c0.
std::vector<double> monic_coefficients(const std::vector<double>& poles) {
    std::vector<double> c{1.0};  // c[k]: coefficient of s^k
    for (double p : poles) {
        std::vector<double> next(c.size() + 1, 0.0);
        for (size_t k = 0; k < c.size(); ++k) {
            next[k + 1] += c[k];
            next[k] -= p * c[k];
        }
        c = next;
    }
    c.pop_back();
    return c;
}

TEST(Cli, HelpWithoutVerb) {
    const RunResult run = run_ctrlgen({"--help"});
    EXPECT_EQ(run.exit_code, 0);
    EXPECT_EQ(run.out.rfind("usage: ctrlgen generate SPEC... [-o DIR] [--language cpp|c99] [--python]\n", 0), 0u) << run.out;
    EXPECT_NE(run.out.find("ctrlgen eval"), std::string::npos) << run.out;
}

TEST(Cli, HelpForEveryVerb) {
    for (const std::string verb : {"generate", "analyze", "eval"}) {
        SCOPED_TRACE(verb);
        const RunResult run = run_ctrlgen({verb, "--help"});
        EXPECT_EQ(run.exit_code, 0);
        EXPECT_EQ(run.err, "");
        EXPECT_EQ(run.out.rfind("usage: ctrlgen " + verb + " SPEC", 0), 0u) << run.out;
    }
}

TEST(Cli, NoVerb) { EXPECT_TRUE(usage_error({}, "no verb given")); }

TEST(Cli, UnknownVerb) { EXPECT_TRUE(usage_error({"frobnicate"}, "unknown verb `frobnicate`")); }

TEST(Cli, UnknownOption) { EXPECT_TRUE(usage_error({"analyze", kFlux3, "--frob"}, "analyze: unknown option `--frob`")); }

TEST(Cli, EvalWithoutAt) { EXPECT_TRUE(usage_error({"eval", kFlux3, "--json"}, "eval: --at is required")); }

TEST(Cli, AtWithAnUnknownName) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=0,q=1"}, "--at: unknown state, input or disturbance `q`"));
}

TEST(Cli, AtWithAParameter) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "m=5"}, "--at: `m` is a parameter: give it with --set"));
}

TEST(Cli, SetWithAnUnknownName) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=0", "--set", "zz=1"}, "--set: unknown parameter `zz`"));
}

TEST(Cli, MalformedAt) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1"}, "--at: expected name=value, got `x1`"));
}

TEST(Cli, NonFiniteValuesAreUsageErrors) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=nan"}, "--at: `nan` is not a finite number"));
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=0", "--set", "m=inf"}, "--set: `inf` is not a finite number"));
}

TEST(Cli, AnalyzeJson) {
    const json j = run_json({"analyze", kFlux3, "--json"});
    EXPECT_EQ(j.at("model"), "amb_flux3");
    const json& y = j.at("outputs").at(0);
    EXPECT_EQ(y.at("name"), "y");
    EXPECT_EQ(y.at("relative_degree"), 3);
    // Derived expressions keep the spec's definition kappa = m*mu0*Ag by name.
    EXPECT_EQ(y.at("lie_f"), json({"x1", "x2", "abs(x3)*x3/kappa", "0"}));
    EXPECT_EQ(j.at("decoupling_matrix"), json({{"2*abs(x3)/(N*kappa)"}}));
    EXPECT_EQ(j.at("definitions"), json::parse(R"([{"name": "kappa", "expression": "Ag*m*mu0"}])"));
}

TEST(Cli, EvalJsonHasTheDocumentedKeys) {
    const json j = eval_json(kFlux3, "x1=0.00025,x3=1e-6");
    EXPECT_EQ(keys_of(j), (std::set<std::string>{"model", "definitions", "f", "g", "outputs", "decoupling_matrix", "decoupling", "linearization", "flat_outputs", "controllers", "observability"}));
    // kappa = m mu0 Ag at the spec's parameters.
    EXPECT_DOUBLE_EQ(j.at("definitions").at("kappa").get<double>(), 2.5 * 1.25e-6 * 0.0014);
    ASSERT_EQ(j.at("outputs").size(), 1u);
    EXPECT_EQ(keys_of(j.at("outputs").at(0)), (std::set<std::string>{"name", "relative_degree", "lie_f", "lg_lf"}));
    EXPECT_EQ(keys_of(j.at("controllers")), (std::set<std::string>{"fl", "fl_gap", "fl_paper", "fl_sign_band"}));
    for (const auto& [name, controller] : j.at("controllers").items()) {
        SCOPED_TRACE(name);
        EXPECT_EQ(controller.at("u").size(), 1u);
        EXPECT_TRUE(controller.at("mode").is_string());
    }
}

// The point as eval takes it: the spec's parameter values, the states given, the others 0.
lst eval_point(const Model& m, const std::map<std::string, double>& states) {
    lst point = m.parameter_values();
    for (const State& s : m.states) point.append(s.symbol == (states.count(s.name) ? states.at(s.name) : 0.0));
    return point;
}

// eval prints the analyses' values at its point: f, g, per output the
// relative degree there, L_f^k h and L_g L_f^(r-1) h, and the decoupling
// matrix, each the in-process Derivation's expression at the point. (What
// those expressions are is analysis' to test: AnalysesOfSpecs in
// tests/test_analysis.cpp, which has the hand computations this test had.)
::testing::AssertionResult eval_prints_the_derivation(const std::string& spec, const std::string& at,
                                                      const std::map<std::string, double>& states) {
    const json j = eval_json(spec_path(spec), at);
    const Compiled& c = compiled(spec);
    const lst point = eval_point(c.model, states);
    auto same = [&](const json& printed, const ex& e, const std::string& what) -> ::testing::AssertionResult {
        const auto ok = near(printed, to_double(e, point));
        return ok ? ok : ::testing::AssertionFailure() << what << ": " << ok.message();
    };
    for (unsigned i = 0; i < c.model.states.size(); ++i) {
        if (auto ok = same(j.at("f").at(i), c.model.f(i, 0), "f"); !ok) return ok;
        for (unsigned k = 0; k < c.model.inputs.size(); ++k)
            if (auto ok = same(j.at("g").at(i).at(k), c.model.g(i, k), "g"); !ok) return ok;
    }
    if (j.at("outputs").size() != c.derivation.outputs.size()) return ::testing::AssertionFailure() << "outputs";
    for (size_t o = 0; o < c.derivation.outputs.size(); ++o) {
        const OutputDegree& y = c.derivation.outputs[o];
        const json& printed = j.at("outputs").at(o);
        if (printed.at("name") != c.derivation.output_names[o]) return ::testing::AssertionFailure() << "name " << printed.at("name");
        if (printed.at("relative_degree") != *relative_degree_at(y, point).relative_degree)
            return ::testing::AssertionFailure() << "relative degree " << printed.at("relative_degree");
        if (printed.at("lie_f").size() != y.lie_f.size()) return ::testing::AssertionFailure() << "lie_f's length";
        for (size_t k = 0; k < y.lie_f.size(); ++k)
            if (auto ok = same(printed.at("lie_f").at(k), y.lie_f[k], "lie_f"); !ok) return ok;
        for (size_t k = 0; k < y.lg_lf.size(); ++k)
            if (auto ok = same(printed.at("lg_lf").at(k), y.lg_lf[k], "lg_lf"); !ok) return ok;
    }
    const matrix& A = c.derivation.decoupling.A;
    for (unsigned r = 0; r < A.rows(); ++r)
        for (unsigned k = 0; k < A.cols(); ++k)
            if (auto ok = same(j.at("decoupling_matrix").at(r).at(k), A(r, k), "decoupling_matrix"); !ok) return ok;
    return ::testing::AssertionSuccess();
}

TEST(Cli, EvalPrintsTheDerivationAtItsPoint) {
    EXPECT_TRUE(eval_prints_the_derivation("amb_flux3.toml", "x1=0.00025,x3=1e-6", {{"x1", 0.00025}, {"x3", 1e-6}}));
    // Two outputs, a 2 x 2 decoupling matrix (diagonal: AnalysesOfSpecs.SelfSensing4DecouplingMatrixIsDiagonal).
    EXPECT_TRUE(eval_prints_the_derivation("amb_selfsensing4.toml", "x1=1e-4,x3=1e-4,x4=2e-4", {{"x1", 1e-4}, {"x3", 1e-4}, {"x4", 2e-4}}));
}

// Where the output has no relative degree (the singular set x3 = 0:
// AnalysesOfSpecs.Flux3HasNoRelativeDegreeOnTheSingularSet), eval prints null
// and the analysis' diagnostic.
TEST(Cli, EvalOnTheSingularSet) {
    const json y = eval_json(kFlux3, "x1=0.00025,x3=0").at("outputs").at(0);
    EXPECT_TRUE(y.at("relative_degree").is_null());
    const Compiled& c = compiled("amb_flux3.toml");
    EXPECT_EQ(y.at("diagnostic"), relative_degree_at(c.derivation.outputs[0], eval_point(c.model, {{"x1", 0.00025}})).diagnostic);
    EXPECT_EQ(y.at("lg_lf"), json({0.0}));
}

TEST(Cli, EvalSetOverridesAParameter) {
    const double x3 = 1e-6;
    const json j = eval_json(kFlux3, "x3=1e-6", {"--set", "m=5"});
    EXPECT_TRUE(near(j.at("f").at(1), x3 * std::abs(x3) / (5 * mu0 * Ag)));
}

// The real poles controller `fl` asks for in amb_flux3.toml, read from the
// spec so that retuning it does not break the test.
std::vector<double> fl_poles() {
    const Model model = parse_spec_file(kFlux3);
    for (const ControllerRequest& c : model.controllers) {
        if (c.name != "fl") continue;
        std::vector<double> poles;
        for (const Value& p : c.keys.find("poles")->items.at(0).items) {
            if (p.kind != Value::Kind::number) throw std::logic_error("test expects real poles for `fl`");
            poles.push_back(p.number);
        }
        return poles;
    }
    throw std::logic_error("amb_flux3.toml has no controller `fl`");
}

// Outside the band |x3| <= 1e-6 the law is u = N kappa v / (2|x3|) with
// v = -(a0 x1 + a1 x2 + a2 x3|x3|/kappa), prod (s - p) = s^3 + a2 s^2 + a1 s + a0
// over fl's poles p.
::testing::AssertionResult fl_matches(double x1, double x2, double x3) {
    const std::vector<double> a = monic_coefficients(fl_poles());
    if (a.size() != 3) return ::testing::AssertionFailure() << a.size() << " poles for a relative degree 3 output";
    const double v = -(a[0] * x1 + a[1] * x2 + a[2] * x3 * std::abs(x3) / kappa);
    const json fl = eval_json(kFlux3, fmt::format("x1={},x2={},x3={}", x1, x2, x3)).at("controllers").at("fl");
    if (fl.at("mode") != "regular") return ::testing::AssertionFailure() << "mode " << fl.at("mode");
    const auto v_ok = near(fl.at("v_y"), v);
    if (!v_ok) return ::testing::AssertionFailure() << "v_y: " << v_ok.message();
    const auto u_ok = near(fl.at("u").at(0), N * kappa * v / (2 * std::abs(x3)));
    if (!u_ok) return ::testing::AssertionFailure() << "u: " << u_ok.message();
    return ::testing::AssertionSuccess();
}

TEST(Cli, EvalIoLinearizationOutsideTheBand) {
    EXPECT_TRUE(fl_matches(0.00025, 0.01, 2e-5));
    EXPECT_TRUE(fl_matches(-0.0001, 0.003, -3e-5));  // |x3| and sign(x3) enter differently
}

// The gains the test derives from the poles are the ones the generated header carries.
TEST(Cli, GeneratedFlGainsComeFromThePoles) {
    const std::string header = file_bytes(std::string(CTRLGEN_SOURCE_DIR) + "/generated/amb_flux3/fl.hpp");
    const std::vector<double> a = monic_coefficients(fl_poles());
    ASSERT_EQ(a.size(), 3u);
    for (size_t k = 0; k < a.size(); ++k) {
        const std::string line = "Scalar alpha_y_" + std::to_string(k) + " = Scalar(" + std::to_string(std::lround(a[k])) + ")";
        EXPECT_NE(header.find(line), std::string::npos) << line;
    }
}

TEST(Cli, AnalyzeShowsTheFlatnessAnalysis) {
    const json f = run_json({"analyze", kSelfSensing4, "--json"}).at("flatness");
    EXPECT_EQ(f.at("dimensions"), json({4, 2, 1, 0}));
    EXPECT_EQ(f.at("H").at(2), json({"dx1"}));
    EXPECT_EQ(f.at("chains"), json({{{"length", 3}, {"start", "dx1"}}, {{"length", 1}, {"start", "dx3"}}}));
    ASSERT_EQ(f.at("candidates").size(), 2u);
    EXPECT_EQ(f.at("candidates").at(0).at("functions"), json({"x1", "x3"}));
    EXPECT_EQ(f.at("candidates").at(0).at("singular_set"), json({"x4 = 0"}));
    EXPECT_EQ(f.at("candidates").at(1).at("functions"), json({"x1", "x4"}));
    EXPECT_EQ(f.at("candidates").at(1).at("singular_set"), json({"x3 = 0"}));
    const RunResult text = run_ctrlgen({"analyze", kSelfSensing4});
    EXPECT_NE(text.out.find("H_3 (dim 1) = span{dx1}"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("flat outputs (x1, x4): relative degrees (3, 1), singular where x3 = 0"), std::string::npos);
}

// eval prints the flat outputs' relative degrees and decoupling matrices at
// its point, and the switched law's mode as on its first call, as the
// analyses and the law have them in process (what they are:
// Flatness.AnalysesOfTheSelfSensingBearingAsAnalyzeShowsThem,
// FlatLinearization.TheFirstCallsMode).
TEST(Cli, EvalGivesFlatOutputsAndTheSwitchedLawsMode) {
    const Compiled& c = compiled("amb_selfsensing4.toml");
    ASSERT_TRUE(c.flatness.has_value());
    for (const auto& [at, states] : std::vector<std::pair<std::string, std::map<std::string, double>>>{
             {"x1=1e-4,x3=2e-6,x4=1e-6", {{"x1", 1e-4}, {"x3", 2e-6}, {"x4", 1e-6}}},
             {"x1=1e-4,x3=2e-8,x4=1e-8", {{"x1", 1e-4}, {"x3", 2e-8}, {"x4", 1e-8}}}}) {
        SCOPED_TRACE(at);
        const json j = eval_json(kSelfSensing4, at);
        const lst point = eval_point(c.model, states);
        ASSERT_EQ(j.at("flat_outputs").size(), c.flatness->candidates.size());
        for (size_t k = 0; k < c.flatness->candidates.size(); ++k) {
            const FlatOutputCandidate& candidate = c.flatness->candidates[k];
            const json& printed = j.at("flat_outputs").at(k);
            EXPECT_EQ(printed.at("relative_degrees"), json(candidate.relative_degrees));
            for (unsigned r = 0; r < candidate.decoupling.rows(); ++r)
                for (unsigned q = 0; q < candidate.decoupling.cols(); ++q)
                    EXPECT_TRUE(near(printed.at("decoupling_matrix").at(r).at(q), to_double(candidate.decoupling(r, q), point)));
        }
        for (const Law& law : c.laws) {
            if (law.name != "flat") continue;
            lst with_law = point;
            for (const LawParameter& p : law.parameters) with_law.append(p.symbol == p.value);
            with_law.append(law.previous_mode == static_cast<int>(law.initial_mode));
            EXPECT_EQ(j.at("controllers").at("flat").at("mode"), law.modes[evaluate(law, with_law).mode].name);
        }
    }
}

// A subnormal value is a double: eval reads it (stod refused it as out of
// range) and keeps it (CLN's floats have none).
TEST(Cli, EvalAcceptsSubnormalValues) {
    const json j = eval_json(kFlux3, "x1=1e-310,x2=3e-320");
    EXPECT_EQ(j.at("outputs").at(0).at("lie_f").at(0).get<double>(), 1e-310);
    EXPECT_EQ(j.at("f").at(0).get<double>(), 3e-320);
}

// The line of `needle` in the file at `path`, as "PATH:LINE: ".
std::string line_of(const std::string& path, const std::string& needle) {
    const std::string text = file_bytes(path);
    const size_t at = text.find(needle);
    if (at == std::string::npos) throw std::logic_error("test setup: `" + needle + "` is not in " + path);
    int line = 1;
    for (size_t i = 0; i < at; ++i) line += text[i] == '\n';
    return path + ":" + std::to_string(line) + ": ";
}

// --set m=0: x2's rate divides by m (fe/m, and by kappa = m mu0 Ag): a
// spec error there, naming the parameter (it was an internal error).
TEST(Cli, EvalSetZeroDivisor) {
    const RunResult run = run_ctrlgen({"eval", kFlux3, "--at", "x1=1", "--set", "m=0"});
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_EQ(run.out, "");
    // Either division is reported (the first in GiNaC's term order).
    const std::string prefix = line_of(kFlux3, "rate = \"x3*abs(x3)/kappa") + "key `rate` of [[state]] `x2`: `1/";
    const std::string suffix = "` is undefined (division by zero) with the parameter `m` = 0 (given with --set)\n";
    EXPECT_TRUE(run.err == prefix + "m" + suffix || run.err == prefix + "kappa" + suffix) << run.err;
}

// A small model: x1' = x2, x2' = RATE, y = OUTPUT, one pole.
std::string small_spec(const std::string& rate, const std::string& output, const std::string& poles) {
    return "name = \"small\"\n[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"" + rate +
           "\"\n[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"" + output +
           "\"\n[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[" + poles + "]]\n";
}

// pi is a constant: analysed, evaluated and printed as a literal (generate
// said "the emitter has no C++ name for the symbol `Pi`").
TEST(Cli, PiIsAConstant) {
    const ScratchDir input, output;
    const std::string spec = input.write("pi.toml", small_spec("pi*x1 + u", "x1", "-1, -2"));
    // u = v - pi x1, v = -(2 x1 + 3 x2) at x1 = 1, x2 = 0.
    const json fl = eval_json(spec, "x1=1").at("controllers").at("fl");
    EXPECT_TRUE(near(fl.at("u").at(0), -2 - M_PI));
    const RunResult run = run_ctrlgen({"generate", spec, "-o", output.path()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(file_bytes(output.file("small/fl.hpp")).find("v_y - Scalar(3.14159265358979323846)*x[0]"), std::string::npos);
}

// y = x1^x2: its Lie derivatives have log(x1) and x1^(x2 - 1); at x1 = 0
// they cannot be evaluated, which eval reports instead of failing.
TEST(Cli, EvalWhereTheOutputCannotBeEvaluated) {
    const ScratchDir input;
    const std::string spec = input.write("pow.toml", small_spec("u", "x1^x2", "-1"));
    const json y = eval_json(spec, "x1=0,x2=0").at("outputs").at(0);
    EXPECT_TRUE(y.at("relative_degree").is_null());
    EXPECT_NE(y.at("diagnostic").get<std::string>().find("cannot be evaluated at this point"), std::string::npos) << y;
}

// ---------------------------------------------------------------------------
// Repeated values (issue 12, item 9): the last one used to win silently.

TEST(Cli, AtValueGivenTwice) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=1,x3=0,x1=2"}, "--at: `x1` is given twice (`x1=1` and `x1=2`)"));
}

TEST(Cli, SetValueGivenTwice) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=0", "--set", "m=1,m=2"}, "--set: `m` is given twice (`m=1` and `m=2`)"));
}

TEST(Cli, AtOrSetGivenTwice) {
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=1", "--at", "x3=2"},
                            "eval: --at is given twice: give all its values in one --at name=value,..."));
    EXPECT_TRUE(usage_error({"eval", kFlux3, "--at", "x1=1", "--set", "m=1", "--set", "N=2"}, "eval: --set is given twice"));
}

// The documented default (docs/cli.md, eval --help, the README's example): a
// state, input or disturbance not in --at is 0.
// Equal JSON, numbers to 1e-14 relative: eval evaluates in double in GiNaC's
// term order, which follows addresses, so two runs may differ in the last bit.
::testing::AssertionResult same_values(const json& a, const json& b) {
    if (a.is_number() && b.is_number()) {
        const double x = a.get<double>(), y = b.get<double>();
        if (std::abs(x - y) <= 1e-14 * std::max(std::abs(x), std::abs(y))) return ::testing::AssertionSuccess();
        return ::testing::AssertionFailure() << x << " vs " << y;
    }
    if (a.type() != b.type() || a.size() != b.size()) return ::testing::AssertionFailure() << a << " vs " << b;
    if (a.is_object()) {
        for (auto it = a.begin(); it != a.end(); ++it) {
            if (!b.contains(it.key())) return ::testing::AssertionFailure() << "no " << it.key();
            if (auto r = same_values(it.value(), b.at(it.key())); !r) return r << " at " << it.key();
        }
        return ::testing::AssertionSuccess();
    }
    if (a.is_array()) {
        for (size_t i = 0; i < a.size(); ++i)
            if (auto r = same_values(a[i], b[i]); !r) return r << " at [" << i << "]";
        return ::testing::AssertionSuccess();
    }
    return a == b ? ::testing::AssertionSuccess() : ::testing::AssertionFailure() << a << " vs " << b;
}

// Two outputs that one combination of the inputs drives: det A = 0
// identically. eval's JSON said nothing of it (a matrix of ones looks like a
// point that happens to be singular); analyze did (issue 12, item 9).
TEST(Cli, EvalSaysWhenTheDecouplingMatrixIsSingularEverywhere) {
    const ScratchDir input;
    const std::string spec = input.write(
        "sing.toml", "name = \"sing\"\n[[state]]\nname = \"x1\"\nrate = \"u1 + u2\"\n[[state]]\nname = \"x2\"\n"
                     "rate = \"u1 + u2\"\n[[input]]\nname = \"u1\"\n[[input]]\nname = \"u2\"\n[[output]]\nname = \"y1\"\n"
                     "expr = \"x1\"\n[[output]]\nname = \"y2\"\nexpr = \"x2\"\n");
    const json d = eval_json(spec, "x1=1").at("decoupling");
    EXPECT_TRUE(d.at("singular_everywhere").get<bool>());
    EXPECT_NE(d.at("diagnostic").get<std::string>().find("det A = 0 identically, rank 1 < 2"), std::string::npos) << d;
    const json regular = eval_json(kFlux3, "x1=0.00025,x3=2e-5").at("decoupling");
    EXPECT_FALSE(regular.at("singular_everywhere").get<bool>());
    EXPECT_FALSE(regular.contains("diagnostic"));
}

// The linearisation at the point: A = df/dx + d(g u)/dx, B = g, C = dh/dx,
// for amb_flux3 in closed form: A(1, 2) = 2 |x3| / kappa, B(2, 0) = 1/N.
TEST(Cli, EvalGivesTheLinearization) {
    const json l = eval_json(kFlux3, "x1=1e-4,x3=2e-5").at("linearization");
    const double kappa = 2.5 * 1.25e-6 * 0.0014;
    EXPECT_TRUE(near(l.at("A").at(1).at(2), 2 * 2e-5 / kappa));
    EXPECT_TRUE(near(l.at("A").at(0).at(1), 1.0));
    EXPECT_TRUE(near(l.at("B").at(2).at(0), 1.0 / 108));
    EXPECT_TRUE(near(l.at("C").at(0).at(0), 1.0));
    EXPECT_EQ(l.at("eigenvalues").size(), 3u);
    EXPECT_EQ(l.at("controllability_rank").get<int>(), 3);
    EXPECT_EQ(l.at("observability_rank").get<int>(), 3);
    // At x3 = 0 the flux no longer moves the rotor: A(1, 2) = 0 and the
    // linearisation loses controllability (rank 1: only x3).
    const json zero = eval_json(kFlux3, "x1=1e-4,x3=0").at("linearization");
    EXPECT_TRUE(near(zero.at("A").at(1).at(2), 0.0));
    EXPECT_EQ(zero.at("controllability_rank").get<int>(), 1);
}

// ---------------------------------------------------------------------------
// The linearisation of a textbook plant at a point, through eval and analyze
// --at (issue 13, item 4). A damped pendulum, m l^2 w' = u - c w - m gr l
// sin(th), y = th:
//   A = [[0, 1], [-(gr/l) cos th, -c/(m l^2)]], B = [[0], [1/(m l^2)]], C = [[1, 0]],
// the eigenvalues the roots of s^2 + (c/(m l^2)) s + (gr/l) cos th. With l =
// 0.5 and m = 2 every factor is a power of two: A, B and C are exact doubles.

constexpr double kGravity = 9.81, kLength = 0.5, kMass = 2, kDamping = 0.1;
constexpr double kInertia = kMass * kLength * kLength;  // m l^2 = 0.5

std::string pendulum(double gravity, const std::string& output) {
    return fmt::format("name = \"pendulum\"\n\n[parameters]\ngr = {}\nl = {}\nm = {}\nc = {}\n\n"
                       "[[state]]\nname = \"th\"\nrate = \"w\"\n\n[[state]]\nname = \"w\"\n"
                       "rate = \"(u - c*w)/(m*l^2) - gr/l*sin(th)\"\n\n[[input]]\nname = \"u\"\n\n"
                       "[[output]]\nname = \"y\"\nexpr = \"{}\"\n",
                       gravity, kLength, kMass, kDamping, output);
}

// [re, im] within 1e-12 of the expected value, relative to its magnitude.
::testing::AssertionResult eigenvalue_near(const json& pair, double re, double im) {
    const double scale = std::max(1.0, std::hypot(re, im));
    const double a = pair.at(0).get<double>(), b = pair.at(1).get<double>();
    if (std::abs(a - re) <= 1e-12 * scale && std::abs(b - im) <= 1e-12 * scale) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << pair << " vs [" << re << ", " << im << "]";
}

// Hanging (th = 0): -0.1 +- i sqrt(19.62 - 0.01), the positive imaginary part first.
TEST(Cli, AnalyzeAtLinearizesThePendulumHanging) {
    const ScratchDir input;
    const std::string spec = input.write("pendulum.toml", pendulum(kGravity, "th"));
    const json l = run_json({"analyze", spec, "--at", "th=0", "--json"}).at("linearization");
    EXPECT_EQ(l.at("at"), json({{"th", 0.0}, {"u", 0.0}, {"w", 0.0}}));  // w and u not given: 0
    ASSERT_EQ(l.at("A").size(), 2u);
    EXPECT_EQ(l.at("A").at(0), json({0.0, 1.0}));
    EXPECT_TRUE(near(l.at("A").at(1).at(0), -kGravity / kLength));
    EXPECT_TRUE(near(l.at("A").at(1).at(1), -kDamping / kInertia));
    EXPECT_EQ(l.at("B").at(0), json({0.0}));
    EXPECT_TRUE(near(l.at("B").at(1).at(0), 1 / kInertia));
    EXPECT_EQ(l.at("C"), json({{1.0, 0.0}}));
    const double re = -kDamping / (2 * kInertia), im = std::sqrt(kGravity / kLength - re * re);
    ASSERT_EQ(l.at("eigenvalues").size(), 2u);
    EXPECT_TRUE(eigenvalue_near(l.at("eigenvalues").at(0), re, im));
    EXPECT_TRUE(eigenvalue_near(l.at("eigenvalues").at(1), re, -im));
    EXPECT_EQ(l.at("controllability_rank"), 2);
    EXPECT_EQ(l.at("observability_rank"), 2);
    // eval gives the same linearisation at the same point.
    EXPECT_EQ(eval_json(spec, "th=0").at("linearization"), l);
}

// Upright (th = pi): cos th = -1, real eigenvalues -0.1 +- sqrt(0.01 + 19.62),
// one unstable, the largest first.
TEST(Cli, EvalLinearizesThePendulumUpright) {
    const ScratchDir input;
    const std::string spec = input.write("pendulum.toml", pendulum(kGravity, "th"));
    const json l = eval_json(spec, fmt::format("th={}", M_PI)).at("linearization");
    EXPECT_TRUE(near(l.at("A").at(1).at(0), kGravity / kLength));
    const double re = -kDamping / (2 * kInertia), root = std::sqrt(re * re + kGravity / kLength);
    ASSERT_EQ(l.at("eigenvalues").size(), 2u);
    EXPECT_TRUE(eigenvalue_near(l.at("eigenvalues").at(0), re + root, 0));
    EXPECT_TRUE(eigenvalue_near(l.at("eigenvalues").at(1), re - root, 0));
    EXPECT_EQ(l.at("controllability_rank"), 2);
    EXPECT_EQ(l.at("observability_rank"), 2);
}

// Without gravity and measuring only the rate w, the angle cannot be
// observed: [C; CA] = [[0, 1], [0, -0.2]], rank 1; [B AB] = [[0, 2], [2,
// -0.4]] keeps rank 2. The eigenvalues are 0 and -c/(m l^2).
TEST(Cli, AnalyzeAtFindsTheUnobservableAngle) {
    const ScratchDir input;
    const std::string spec = input.write("pendulum.toml", pendulum(0, "w"));
    const json l = run_json({"analyze", spec, "--at", "th=0.3,w=1", "--json"}).at("linearization");
    EXPECT_EQ(l.at("A").at(1).at(0), 0.0);
    EXPECT_EQ(l.at("C"), json({{0.0, 1.0}}));
    EXPECT_TRUE(eigenvalue_near(l.at("eigenvalues").at(0), 0, 0));
    EXPECT_TRUE(eigenvalue_near(l.at("eigenvalues").at(1), -kDamping / kInertia, 0));
    EXPECT_EQ(l.at("controllability_rank"), 2);
    EXPECT_EQ(l.at("observability_rank"), 1);
}

// The text of eval and analyze --at shows the same linearisation as their
// JSON, one matrix a line (eval printed it before analyze had a point).
TEST(Cli, TextShowsTheLinearization) {
    const ScratchDir input;
    const std::string spec = input.write("pendulum.toml", pendulum(kGravity, "th"));
    const std::string expected = "linearization at th=0.0, u=0.0, w=0.0:\n"
                                 "  A = [[0.0, 1.0], [-19.62, -0.2]]\n"
                                 "  B = [[0.0], [2.0]]\n"
                                 "  C = [[1.0, 0.0]]\n"
                                 "  eigenvalues of A: ";
    for (const std::vector<std::string>& args : {std::vector<std::string>{"eval", spec, "--at", "th=0"},
                                                 std::vector<std::string>{"analyze", spec, "--at", "th=0"}}) {
        SCOPED_TRACE(args[0]);
        const RunResult run = run_ctrlgen(args);
        EXPECT_EQ(run.exit_code, 0) << run.err;
        EXPECT_NE(run.out.find(expected), std::string::npos) << run.out;
        EXPECT_NE(run.out.find("  controllability rank 2 of 2, observability rank 2 of 2\n"), std::string::npos) << run.out;
    }
}

// Without --at, analyze linearises nowhere: the origin need not be an
// equilibrium (the pendulum's is; a levitated ball's is not) nor a regular
// point (the zero-bias bearings' origin is on the singular set).
TEST(Cli, AnalyzeWithoutAtHasNoLinearization) {
    EXPECT_FALSE(run_json({"analyze", kFlux3, "--json"}).contains("linearization"));
    const RunResult run = run_ctrlgen({"analyze", kFlux3});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.out.find("\nlinearization"), std::string::npos) << run.out;
}

TEST(Cli, AnalyzeAtUsageErrors) {
    EXPECT_TRUE(usage_error({"analyze", kFlux3, "--at", "x1=0,q=1"}, "--at: unknown state, input or disturbance `q`"));
    EXPECT_TRUE(usage_error({"analyze", kFlux3, "--at", "m=5"}, "--at: `m` is a parameter: give it with --set"));
    EXPECT_TRUE(usage_error({"analyze", kFlux3, "--at", "x1=1", "--at", "x3=2"}, "analyze: --at is given twice"));
    EXPECT_TRUE(usage_error({"analyze", kFlux3, "--at"}, "analyze: --at needs name=value,..."));
    // analyze derives at the spec's parameter values; eval --set overrides them.
    EXPECT_TRUE(usage_error({"analyze", kFlux3, "--at", "x1=0", "--set", "m=1"}, "analyze: unknown option `--set`"));
}

// analyze's text is rendered from its JSON: what the JSON derives, the text shows.
TEST(Cli, AnalyzeTextShowsWhatItsJsonHas) {
    const json j = run_json({"analyze", kSelfSensing4, "--json"});
    const RunResult text = run_ctrlgen({"analyze", kSelfSensing4});
    ASSERT_EQ(text.exit_code, 0) << text.err;
    for (const json& o : j.at("outputs")) {
        EXPECT_NE(text.out.find("output " + o.at("name").get<std::string>() + "\n"), std::string::npos);
        EXPECT_NE(text.out.find("  relative degree " + o.at("relative_degree").dump() + "\n"), std::string::npos);
        for (const json& e : o.at("lie_f")) EXPECT_NE(text.out.find(" = " + e.get<std::string>() + "\n"), std::string::npos) << e;
        for (const json& e : o.at("lg_lf")) EXPECT_NE(text.out.find(" = " + e.get<std::string>() + "\n"), std::string::npos) << e;
    }
    EXPECT_NE(text.out.find("det A = " + j.at("determinant").get<std::string>() + "\n"), std::string::npos);
    for (const json& law : j.at("linearizing_law")) EXPECT_NE(text.out.find(" = " + law.get<std::string>() + "\n"), std::string::npos);
    const json& nf = j.at("normal_form");
    for (const char* key : {"coordinates", "internal_dynamics", "zero_dynamics"})
        for (const json& e : nf.at(key)) EXPECT_NE(text.out.find("  " + e.get<std::string>() + "\n"), std::string::npos) << e;
    EXPECT_NE(text.out.find(nf.at("stability").get<std::string>() + "\n"), std::string::npos);
}

TEST(Cli, EvalStatesNotGivenAreZero) {
    json omitted = eval_json(kFlux3, "x1=0.00025,x3=2e-5");
    json explicit_zero = eval_json(kFlux3, "x1=0.00025,x2=0,x3=2e-5,u=0,fe=0");
    EXPECT_TRUE(same_values(omitted, explicit_zero));
    EXPECT_NE(omitted, eval_json(kFlux3, "x1=0.00025,x2=0.01,x3=2e-5"));  // x2 is used
}

// ---------------------------------------------------------------------------
// generate's output folder (issue 12, item 6).

// A one-state plant NAME with controller `c` and, if asked, `d`.
std::string plant(const std::string& name, bool with_d) {
    std::string spec = "name = \"" + name +
                       "\"\n\n[[state]]\nname = \"x1\"\nrate = \"x1 + u\"\n\n[[input]]\nname = \"u\"\n\n"
                       "[[output]]\nname = \"y\"\nexpr = \"x1\"\n\n"
                       "[[controller]]\nname = \"c\"\nmethod = \"io_linearization\"\npoles = [[-1]]\n";
    if (with_d) spec += "\n[[controller]]\nname = \"d\"\nmethod = \"io_linearization\"\npoles = [[-2]]\n";
    return spec;
}

// Every regular file under `root`, relative path -> bytes.
std::map<std::string, std::string> tree(const std::string& root) {
    std::map<std::string, std::string> files;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(root))
        if (entry.is_regular_file()) files[std::filesystem::relative(entry.path(), root).string()] = file_bytes(entry.path().string());
    return files;
}

std::string lines(const std::vector<std::string>& paths) {
    std::string s;
    for (const std::string& p : paths) s += p + "\n";
    return s;
}

TEST(CliGenerate, OutputGivenTwice) {
    EXPECT_TRUE(usage_error({"generate", kFlux3, "-o", "a", "-o", "b"},
                            "generate: -o is given twice (`a` and `b`): one invocation writes into one directory"));
}

TEST(CliGenerate, OutputThatIsAFile) {
    const ScratchDir dir;
    const std::string file = dir.write("out", "not a folder");
    EXPECT_TRUE(usage_error({"generate", kFlux3, "-o", file}, "generate: -o `" + file + "` is a file, not a directory"));
    EXPECT_EQ(file_bytes(file), "not a folder");
}

TEST(CliGenerate, TwoSpecsWithOneModelNameAreRefused) {
    const ScratchDir input, output;
    const std::string a = input.write("a.toml", plant("plant", false));
    const std::string b = input.write("b.toml", "# the same model name\n" + plant("plant", true));
    const RunResult run = run_ctrlgen({"generate", a, b, "-o", output.path()});
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_EQ(run.out, "");
    EXPECT_EQ(run.err, b + ":2: key `name`: the model `plant` is also the model of " + a + ":1: both would be written to " +
                           output.file("plant") + "/ (rename one, or generate them into different -o directories)\n");
    EXPECT_TRUE(output.is_empty());
}

TEST(CliGenerate, OneSpecGivenTwiceIsWrittenOnce) {
    const ScratchDir input, output;
    const std::string a = input.write("a.toml", plant("plant", false));
    const RunResult run = run_ctrlgen({"generate", a, input.path() + "/./a.toml", a, "-o", output.path()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.out, lines({output.file("plant/model.hpp"), output.file("plant/c.hpp"), output.file("plant/derivation.md")}));
}

// --python: the C++ files and NAME/python_module.cpp, the same bytes on every run; a run without it
// removes the module's source as a stale file of ctrlgen's; not with --language c99.
TEST(CliGenerate, PythonAddsTheModulesSource) {
    const ScratchDir input, first, second;
    const std::string a = input.write("a.toml", plant("plant", true));
    const RunResult run = run_ctrlgen({"generate", "--python", a, "-o", first.path()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.out, lines({first.file("plant/model.hpp"), first.file("plant/c.hpp"), first.file("plant/d.hpp"),
                              first.file("plant/derivation.md"), first.file("plant/python_module.cpp")}));
    ASSERT_EQ(run_ctrlgen({"generate", a, "--python", "-o", second.path()}).exit_code, 0);
    const std::string module = file_bytes(first.file("plant/python_module.cpp"));
    EXPECT_EQ(module, file_bytes(second.file("plant/python_module.cpp")));
    EXPECT_NE(module.find("PYBIND11_MODULE(plant, m)"), std::string::npos);
    EXPECT_NE(module.find("#if !defined(CTRLGEN_PYTHON_SELECT) || defined(CTRLGEN_PYTHON_c)"), std::string::npos);
    ASSERT_EQ(run_ctrlgen({"generate", a, "-o", first.path()}).exit_code, 0);
    EXPECT_FALSE(std::filesystem::exists(first.file("plant/python_module.cpp")));
    EXPECT_TRUE(usage_error({"generate", "--python", kFlux3, "--language", "c99"},
                            "generate: --python binds the C++ headers: it does not go with --language c99"));
    EXPECT_TRUE(usage_error({"generate", "--python", "--python", kFlux3}, "generate: --python is given twice"));
}

// Controller `d` removed from the spec: its header goes, the user's files
// in the folder (and ctrlgen's in other models' folders) stay.
TEST(CliGenerate, RemovesTheHeadersOfRemovedControllers) {
    const ScratchDir input, output;
    const std::string spec = input.path() + "/plant.toml";
    input.write("plant.toml", plant("plant", true));
    ASSERT_EQ(run_ctrlgen({"generate", spec, "-o", output.path()}).exit_code, 0);
    const std::string generated_d = file_bytes(output.file("plant/d.hpp"));
    ASSERT_EQ(generated_d.rfind("// Generated by ctrlgen from plant.toml", 0), 0u);
    const std::map<std::string, std::string> users = {
        {"plant/mine.hpp", "// my own helpers\n"},
        {"plant/notes.txt", generated_d},                        // ctrlgen's text, but not a header
        {"plant/quoted.hpp", "// about:\n" + generated_d},        // the marker, not on the first line
        {"plant/sub/d.hpp", generated_d},                        // not in the model's folder itself
        {"other/d.hpp", generated_d}};                           // another model's folder
    for (const auto& [path, bytes] : users) {
        std::filesystem::create_directories(std::filesystem::path(output.file(path)).parent_path());
        output.write(path, bytes);
    }
    input.write("plant.toml", plant("plant", false));
    const RunResult run = run_ctrlgen({"generate", spec, "-o", output.path()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.out, lines({output.file("plant/model.hpp"), output.file("plant/c.hpp"), output.file("plant/derivation.md")}));
    EXPECT_EQ(run.err, "ctrlgen: removed " + output.file("plant/d.hpp") +
                           ": written by an earlier run, no longer generated from the spec\n");
    std::map<std::string, std::string> expected = users;
    for (const std::string f : {"plant/model.hpp", "plant/c.hpp", "plant/derivation.md"}) expected[f] = file_bytes(output.file(f));
    EXPECT_EQ(tree(output.path()), expected);
}

// ctrlgen with no file larger than `bytes` (RLIMIT_FSIZE; with SIGXFSZ
// ignored, the write() that goes past it fails with "File too large").
RunResult generate_with_file_size_limit(const std::vector<std::string>& args, rlim_t bytes) {
    return run_ctrlgen_watched(
        args,
        [bytes] {
            ::signal(SIGXFSZ, SIG_IGN);
            const rlimit limit{bytes, bytes};
            ::setrlimit(RLIMIT_FSIZE, &limit);
        },
        [](pid_t) {});
}

// One invocation writes all its files or none: a write that fails after
// model.hpp leaves the folder as it was (the earlier run's files, no
// temporary files), and a folder it made for the run is gone again.
TEST(CliGenerate, AFailedWriteLeavesTheFolderAsItWas) {
    const ScratchDir input, output;
    const std::string spec = input.write("plant.toml", plant("plant", true));
    ASSERT_EQ(run_ctrlgen({"generate", spec, "-o", output.path()}).exit_code, 0);
    const std::map<std::string, std::string> before = tree(output.path());
    // A limit model.hpp fits in and some later file does not.
    const size_t model_size = before.at("plant/model.hpp").size();
    size_t largest = 0;
    for (const auto& [path, bytes] : before) largest = std::max(largest, bytes.size());
    ASSERT_GT(largest, model_size + 1);
    input.write("plant.toml", "# changed\n" + plant("plant", true));  // every file's sha256 line changes
    for (const std::string& out : {output.path(), output.file("new/folder")}) {
        SCOPED_TRACE(out);
        const RunResult run = generate_with_file_size_limit({"generate", spec, "-o", out}, model_size + 1);
        EXPECT_EQ(run.exit_code, 1);
        EXPECT_EQ(run.out, "");
        EXPECT_EQ(run.err.rfind("ctrlgen: cannot write " + out + "/plant/", 0), 0u) << run.err;
        EXPECT_NE(run.err.find(": File too large\n"), std::string::npos) << run.err;
        EXPECT_EQ(tree(output.path()), before);
        EXPECT_FALSE(std::filesystem::exists(output.file("new")));
    }
    // Without the limit the same run writes.
    EXPECT_EQ(run_ctrlgen({"generate", spec, "-o", output.path()}).exit_code, 0);
    EXPECT_NE(tree(output.path()), before);
}

TEST(CliGenerate, ADirectoryInTheWay) {
    const ScratchDir input, output;
    const std::string spec = input.write("plant.toml", plant("plant", true));
    ASSERT_EQ(run_ctrlgen({"generate", spec, "-o", output.path()}).exit_code, 0);
    std::filesystem::remove(output.file("plant/d.hpp"));
    std::filesystem::create_directory(output.file("plant/d.hpp"));
    const std::map<std::string, std::string> before = tree(output.path());
    input.write("plant.toml", "# changed\n" + plant("plant", true));
    const RunResult run = run_ctrlgen({"generate", spec, "-o", output.path()});
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_EQ(run.err, "ctrlgen: cannot write " + output.file("plant/d.hpp") + ": a directory of that name is in the way\n");
    EXPECT_EQ(tree(output.path()), before);
}

// The processes whose parent is `parent` (from /proc/PID/stat).
std::vector<pid_t> children_of(pid_t parent) {
    std::vector<pid_t> children;
    for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
        const std::string name = entry.path().filename().string();
        if (name.find_first_not_of("0123456789") != std::string::npos) continue;
        const std::string stat = file_bytes(entry.path().string() + "/stat");
        const size_t end_of_name = stat.rfind(')');
        if (end_of_name == std::string::npos) continue;
        std::istringstream rest(stat.substr(end_of_name + 1));
        std::string state;
        pid_t ppid = 0;
        if (rest >> state >> ppid && ppid == parent) children.push_back(static_cast<pid_t>(std::stol(name)));
    }
    return children;
}

// A process generate forks that dies by a signal (a stack overflow is
// SIGSEGV) is reported: it used to give exit 1 with nothing on stderr.
// amb_voltage4 takes its child most of a second to compile: time to send it
// SIGSEGV from here.
TEST(CliGenerate, AChildKilledByASignalIsReported) {
    const ScratchDir output;
    const std::string spec = spec_path("amb_voltage4.toml");
    bool sent = false;
    const RunResult run = run_ctrlgen_watched(
        {"generate", spec, "-o", output.path()},
        [] {
            const rlimit no_core{0, 0};
            ::setrlimit(RLIMIT_CORE, &no_core);
        },
        [&](pid_t ctrlgen) {
            if (sent) return;
            for (pid_t child : children_of(ctrlgen)) sent = sent || ::kill(child, SIGSEGV) == 0;
        });
    ASSERT_TRUE(sent) << "the child finished before it could be signalled; exit " << run.exit_code;
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_EQ(run.out, "");
    EXPECT_EQ(run.err, "ctrlgen: internal error: " + spec + ": the process that compiled it was killed by signal " +
                           std::to_string(SIGSEGV) + " (SIGSEGV)\n");
    EXPECT_TRUE(output.is_empty());
}

// A tracking law's references by name in --at (0 where not given): amb_liftoff3's
// fl_track at x1 = 1e-4, x3 = 1e-4 with poles -150, -180, -210 (alpha 5.67e6,
// 96300, 540): v = -alpha0 (x1 - y_d0) - alpha1 (x2 - y_d1) - alpha2 (x3|x3|/kappa - y_d2) + y_d3.
TEST(Cli, EvalTakesAReferenceByName) {
    const std::string spec = spec_path("amb_liftoff3.toml");
    const double kappa = 2.5 * 1.25e-6 * 0.0014, lf2 = 1e-4 * 1e-4 / kappa;
    const json zero = eval_json(spec, "x1=1e-4,x3=1e-4");
    EXPECT_NEAR(zero.at("controllers").at("fl_track").at("v_y").get<double>(), -5.67e6 * 1e-4 - 540 * lf2, 1e-9);
    EXPECT_EQ(zero.at("references").at("y_d0"), 0.0);
    const json on = eval_json(spec, "x1=1e-4,x3=1e-4,y_d0=1e-4,y_d3=7");
    EXPECT_NEAR(on.at("controllers").at("fl_track").at("v_y").get<double>(), -540 * lf2 + 7, 1e-9);
    EXPECT_EQ(on.at("references").at("y_d3"), 7.0);
    EXPECT_TRUE(usage_error({"eval", spec, "--at", "x1=0,q_d0=1"}, "--at: unknown state, input or disturbance or reference `q_d0`"));
}

// ---------------------------------------------------------------------------
// generate --language (issue 24, item 5): C99 .h/.c pairs instead of .hpp.

TEST(CliGenerate, LanguageUsageErrors) {
    EXPECT_TRUE(usage_error({"generate", kFlux3, "--language", "fortran"}, "generate: --language `fortran`: cpp or c99"));
    EXPECT_TRUE(usage_error({"generate", kFlux3, "--language"}, "generate: --language needs a value (cpp or c99)"));
    EXPECT_TRUE(usage_error({"generate", kFlux3, "--language", "c99", "--language", "cpp"},
                            "generate: --language is given twice"));
}

TEST(CliGenerate, C99WritesHeaderAndSourcePairs) {
    const ScratchDir input, output;
    const std::string spec = input.write("plant.toml", plant("plant", true));
    const RunResult run = run_ctrlgen({"generate", spec, "-o", output.path(), "--language", "c99"});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.out, lines({output.file("plant/model.h"), output.file("plant/model.c"), output.file("plant/c.h"),
                              output.file("plant/c.c"), output.file("plant/d.h"), output.file("plant/d.c"),
                              output.file("plant/derivation.md")}));
    EXPECT_NE(file_bytes(output.file("plant/c.h")).find("plant_c_Output_d plant_c_evaluate_d("), std::string::npos);
    // A controller removed from the spec: its .h and .c go, as a .hpp does.
    input.write("plant.toml", plant("plant", false));
    const RunResult again = run_ctrlgen({"generate", spec, "-o", output.path(), "--language", "c99"});
    EXPECT_EQ(again.exit_code, 0) << again.err;
    EXPECT_EQ(again.err, "ctrlgen: removed " + output.file("plant/d.c") + ": written by an earlier run, no longer generated from the spec\n" +
                             "ctrlgen: removed " + output.file("plant/d.h") + ": written by an earlier run, no longer generated from the spec\n");
}

}  // namespace
}  // namespace ctrlgen::test
