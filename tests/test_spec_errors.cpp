// Rejected specs: every error names the file and the right line, the key and
// the name at fault. Each test changes one thing in a small valid spec, so the
// error can only come from that change; the line expected is found from the
// changed text itself, not counted by hand. The last tests run the executable
// on bad files: exit code 1, the message on stderr, no crash, nothing written.
#include "pipeline.hpp"
#include "run_ctrlgen.hpp"
#include "spec/expression_checks.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "spec/spec_file.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include <sys/stat.h>

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

using namespace std::string_literals;

namespace ctrlgen::test {
namespace {

// Third order with relative degree 3, a definition and a parameter: enough
// for every kind of error, and valid (see TheBaseSpecIsValid).
const std::string kValid = R"(name = "plant"

[parameters]
k = 2

[definitions]
d = "k*x3"

[[state]]
name = "x1"
rate = "x2"

[[state]]
name = "x2"
rate = "x3"

[[state]]
name = "x3"
rate = "-d + u"

[[input]]
name = "u"

[[output]]
name = "y"
expr = "x1"

[[controller]]
name = "c"
method = "io_linearization"
poles = [[-1, -2, -3]]
)";

// Where `needle` starts; missing or ambiguous, it is a mistake in the test.
size_t unique_offset(const std::string& text, const std::string& needle) {
    const size_t at = text.find(needle);
    if (at == std::string::npos || text.find(needle, at + 1) != std::string::npos)
        throw std::logic_error("test setup: `" + needle + "` must occur exactly once in the spec");
    return at;
}

// kValid with the one change: the text `from` (which occurs once) becomes `to`.
std::string valid_with(const std::string& from, const std::string& to) {
    std::string spec = kValid;
    return spec.replace(unique_offset(spec, from), from.size(), to);
}

// "FILE:LINE" for the line where `needle` (once in `spec`) starts.
std::string location(const std::string& spec, const std::string& needle, const std::string& file = "bad.toml") {
    const size_t at = unique_offset(spec, needle);
    int line = 1;
    for (size_t i = 0; i < at; ++i) line += spec[i] == '\n';
    return file + ":" + std::to_string(line);
}

// The prefix of a message about that line.
std::string where(const std::string& spec, const std::string& needle, const std::string& file = "bad.toml") {
    return location(spec, needle, file) + ": ";
}

std::string rejection(const std::function<void()>& action) {
    try {
        action();
    } catch (const SpecError& e) {
        return e.what();
    }
    ADD_FAILURE() << "accepted, but a SpecError was expected";
    return {};
}

std::string parse_error(const std::string& spec) {
    return rejection([&] { parse_spec(spec, "bad.toml"); });
}

// For what only synthesis can see (methods, gains): the parser must accept
// the spec, or the test would pass for the wrong reason.
std::string compile_error(const std::string& spec) {
    const Model model = parse_spec(spec, "bad.toml");
    return rejection([&] { compile_model(model); });
}

// The message starts with `prefix` ("FILE:LINE: ") and contains every part.
::testing::AssertionResult reported(const std::string& message, const std::string& prefix,
                                    const std::vector<std::string>& parts) {
    if (message.rfind(prefix, 0) != 0)
        return ::testing::AssertionFailure() << "message does not start with `" << prefix << "`:\n" << message;
    for (const std::string& part : parts)
        if (message.find(part) == std::string::npos)
            return ::testing::AssertionFailure() << "message lacks `" << part << "`:\n" << message;
    return ::testing::AssertionSuccess();
}

// x3's rate replaced by `rate`, which is not affine in u.
::testing::AssertionResult rejected_as_not_affine(const std::string& rate, std::vector<std::string> parts = {}) {
    const std::string line = "rate = \"" + rate + "\"";
    const std::string spec = valid_with("rate = \"-d + u\"", line);
    parts.insert(parts.begin(), {"key `rate` of [[state]] `x3`: not affine in the inputs", "f(x) + g(x) u"});
    return reported(parse_error(spec), where(spec, line), parts);
}

TEST(SpecErrors, TheBaseSpecIsValid) {
    const Compiled c = compile_model(parse_spec(kValid, "good.toml"));
    EXPECT_EQ(c.model.states.size(), 3u);
    ASSERT_EQ(c.laws.size(), 1u);
    EXPECT_EQ(c.laws[0].name, "c");
}

TEST(SpecErrors, TomlSyntaxError) {
    const std::string spec = valid_with("k = 2", "k = = 2");
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "k = = 2"), {"TOML syntax error"}));
}

TEST(SpecErrors, ExpressionThatDoesNotParse) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2 +* 3\"");
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"x2 +* 3\""),
                         {"key `rate` of [[state]] `x1`: expression does not parse", "`x2 +* 3`"}));
}

TEST(SpecErrors, UnknownNameInAnExpression) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2 + q\"");
    EXPECT_EQ(parse_error(spec),
              where(spec, "rate = \"x2 + q\"") + "key `rate` of [[state]] `x1`: unknown name `q` in `x2 + q`");
}

TEST(SpecErrors, ParameterAndStateWithTheSameName) {
    const std::string spec = valid_with("k = 2", "k = 2\nx1 = 3");
    EXPECT_EQ(parse_error(spec), where(spec, "name = \"x1\"") +
                                     "duplicate name `x1`: the state `x1` is already declared as a parameter at " +
                                     location(spec, "x1 = 3"));
}

TEST(SpecErrors, StateWithoutRate) {
    const std::string spec = valid_with("rate = \"x2\"\n", "");
    EXPECT_EQ(parse_error(spec), where(spec, "[[state]]\nname = \"x1\"") +
                                     "[[state]] `x1`: missing key `rate` (its time derivative), or list the state in a [[mass_matrix]]'s `states`");
}

TEST(SpecErrors, RateQuadraticInTheInput) { EXPECT_TRUE(rejected_as_not_affine("-d + u^2", {"d(rate)/du"})); }

TEST(SpecErrors, RateWithAbsOfTheInput) { EXPECT_TRUE(rejected_as_not_affine("abs(u)", {"through `abs(u)`"})); }

// d sign(u)/du = 0 almost everywhere, so the derivative test alone passes it.
TEST(SpecErrors, RateWithSignOfTheInput) { EXPECT_TRUE(rejected_as_not_affine("sign(u)*x1", {"through `sign(u)`"})); }

// Rates that are not polynomials in the input: rejected before u = 0 is
// substituted (which divided by zero: "internal error: power::eval()").
TEST(SpecErrors, RateDividingByTheInput) {
    EXPECT_TRUE(rejected_as_not_affine("1/u", {"depends on the input `u` through `1/u`, not as a polynomial"}));
    EXPECT_TRUE(rejected_as_not_affine("u^(-1)", {"through `1/u`"}));
    EXPECT_TRUE(rejected_as_not_affine("log(u)", {"through `log(u)`"}));
    EXPECT_TRUE(rejected_as_not_affine("x1/(1+u)", {"through `1/(1 + u)`"}));
}

TEST(SpecErrors, CycleInDefinitions) {
    const std::string spec = valid_with("d = \"k*x3\"", "d = \"k*x3\"\na = \"b\"\nb = \"a\"");
    EXPECT_EQ(parse_error(spec), where(spec, "a = \"b\"") + "cycle in [definitions]: a -> b -> a");
}

TEST(SpecErrors, UnknownKeyInAState) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2\"\nunti = \"m\"");
    EXPECT_EQ(parse_error(spec), where(spec, "unti") +
                                     "unknown key `unti` in [[state]] `x1` (expected `name`, `rate`, `unit`, `doc` or `range`)");
}

TEST(SpecErrors, UnknownTopLevelKey) {
    const std::string spec = valid_with("name = \"plant\"", "name = \"plant\"\ncolour = \"red\"");
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "colour"),
                         {"unknown key `colour` in the top level", "`parameters`", "`controller`"}));
}

TEST(SpecErrors, UnknownControllerKey) {
    const std::string spec = valid_with("poles = ", "colour = 1\npoles = ");
    EXPECT_EQ(compile_error(spec), where(spec, "colour") +
                                       "[[controller]] `c`: unknown key `colour` for method `io_linearization` "
                                       "(expected `outputs`, `gains`, `poles`, `singular_band`, `tracking`, `zero_dynamics` or `dynamic_extension`)");
}

TEST(SpecErrors, ModelNameNotAnIdentifier) {
    const std::string spec = valid_with("name = \"plant\"", "name = \"1-dof\"");
    EXPECT_EQ(parse_error(spec), where(spec, "name = \"1-dof\"") +
                                     "key `name`: model name `1-dof` is not a C++ identifier (it becomes the "
                                     "namespace of the generated code)");
}

TEST(SpecErrors, ModelNameIsACppKeyword) {
    const std::string spec = valid_with("name = \"plant\"", "name = \"class\"");
    EXPECT_TRUE(
        reported(parse_error(spec), where(spec, "name = \"class\""), {"key `name`: model name `class` is a C++ keyword"}));
}

TEST(SpecErrors, UnknownControllerMethod) {
    const std::string spec = valid_with("io_linearization", "magic");
    EXPECT_TRUE(reported(compile_error(spec), where(spec, "method = \"magic\""),
                         {"[[controller]] `c`: key `method`: unknown method `magic`", "`io_linearization`"}));
}

TEST(SpecErrors, GainCountDoesNotMatchTheRelativeDegree) {
    const std::string spec = valid_with("poles = [[-1, -2, -3]]", "gains = [[6, 11]]");
    EXPECT_EQ(compile_error(spec), where(spec, "gains") +
                                       "[[controller]] `c`: key `gains`: output `y` has relative degree 3, so it "
                                       "needs 3 gains (alpha^0..alpha^2), got 2");
}

TEST(SpecErrors, NumberThatDoesNotFitADouble) {
    // It would be printed as Scalar(inf) in the generated code.
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2 + 1e400\"");
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"x2 + 1e400\""),
                         {"key `rate` of [[state]] `x1`: in `x2 + 1e400` the number 1e+400 is beyond double's range (1.8e308)"}));
}

TEST(SpecErrors, ParameterThatIsNotFinite) {
    const std::string spec = valid_with("k = 2", "k = inf");
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "k = inf"), {"parameter `k`: the value must be a finite number"}));
}

TEST(SpecErrors, EmptyFile) {
    EXPECT_EQ(parse_error(""), "bad.toml:1: the spec is empty: it needs at least `name` and one [[state]]");
}

TEST(SpecErrors, WhitespaceOnlyFile) {
    EXPECT_EQ(parse_error(" \n\t\r\n  \n"), "bad.toml:1: the spec is empty: it needs at least `name` and one [[state]]");
}

TEST(SpecErrors, NulByte) {
    const std::string spec = valid_with("name = \"u\"", "name = \"u\0\""s);
    EXPECT_EQ(parse_error(spec), where(spec, "name = \"u") + "binary data (a NUL byte at offset " +
                                     std::to_string(spec.find('\0')) + "): a spec is a UTF-8 TOML text file");
}

// A comment saved as Latin-1: the e-acute is one byte 0xE9, not UTF-8.
TEST(SpecErrors, InvalidUtf8) {
    const std::string spec = valid_with("[[input]]", "# voltage of the caf\xe9 machine\n[[input]]");
    EXPECT_EQ(parse_error(spec), where(spec, "# voltage") + "binary data (invalid UTF-8 at offset " +
                                     std::to_string(spec.find('\xe9')) + "): a spec is a UTF-8 TOML text file");
}

TEST(SpecErrors, UnknownOutputInOutputsList) {
    const std::string spec = valid_with("poles = ", "outputs = [\"z\"]\npoles = ");
    EXPECT_EQ(compile_error(spec), where(spec, "outputs") + "[[controller]] `c`: key `outputs`: unknown output `z`");
}

TEST(SpecErrors, BothGainsAndPoles) {
    const std::string spec = valid_with("poles = ", "gains = [[6, 11, 6]]\npoles = ");
    EXPECT_EQ(compile_error(spec),
              where(spec, "poles") + "[[controller]] `c`: key `poles`: give either `gains` or `poles`, not both");
}

TEST(SpecErrors, PoleInTheRightHalfPlane) {
    const std::string spec = valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, 2, -3]]");
    EXPECT_EQ(compile_error(spec),
              where(spec, "poles") + "[[controller]] `c`: key `poles`: pole 2 is not in the open left half-plane");
}

// s^3 + 6 s^2 + 11 s - 6 has the real root 0.434841 (and -3.21742 +- 1.85643i).
TEST(SpecErrors, NonHurwitzGains) {
    const std::string spec = valid_with("poles = [[-1, -2, -3]]", "gains = [[-6, 11, 6]]");
    EXPECT_TRUE(reported(compile_error(spec), where(spec, "gains"),
                         {"[[controller]] `c`: key `gains`: the gains of output `y` do not make", "Hurwitz",
                          "roots 0.434841, "}));
}

// f and g are the rate without disturbances: x1/fe has none at fe = 0.
TEST(SpecErrors, RateUndefinedWithoutTheDisturbance) {
    std::string spec = valid_with("[[output]]", "[[disturbance]]\nname = \"fe\"\n\n[[output]]");
    const std::string rate = "rate = \"x3\"";
    spec.replace(spec.find(rate), rate.size(), "rate = \"x3 + x1/fe\"");
    EXPECT_EQ(parse_error(spec), where(spec, "rate = \"x3 + x1/fe\"") +
                                     "key `rate` of [[state]] `x2`: rate is undefined with the disturbance `fe` at 0 "
                                     "(division by zero): the drift f and the input matrix g are the rate without disturbances");
}

TEST(SpecErrors, ListInAnExpression) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"{u, x1}\"");
    EXPECT_EQ(parse_error(spec), where(spec, "rate = \"{u, x1}\"") +
                                     "key `rate` of [[state]] `x1`: a list or matrix `{u, x1}` is not a scalar "
                                     "expression (an expression here is one number)");
}

// x^(10^12) failed in generate only ("Not a 32-bit integer", GiNaC's gcd);
// (x1 + u)^1000000 ran out of memory expanding.
TEST(SpecErrors, ExponentTooLarge) {
    const std::string big = valid_with("rate = \"x2\"", "rate = \"x2^(10^12)\"");
    EXPECT_EQ(parse_error(big), where(big, "rate = \"x2^(10^12)\"") +
                                    "key `rate` of [[state]] `x1`: the exponent 1000000000000 in `x2^(10^12)` is too "
                                    "large: at most 1000 in magnitude");
    const std::string sum = valid_with("rate = \"-d + u\"", "rate = \"(x1 + u)^1000000\"");
    EXPECT_EQ(parse_error(sum), where(sum, "rate = \"(x1 + u)^1000000\"") +
                                    "key `rate` of [[state]] `x3`: the exponent 1000000 in `(x1 + u)^1000000` is too "
                                    "large: at most 32 for a power of a sum (the derivation expands it)");
    // The bounds themselves are accepted.
    EXPECT_NO_THROW(parse_spec(valid_with("rate = \"x2\"", "rate = \"x2 + x1^1000\""), "ok.toml"));
    EXPECT_NO_THROW(parse_spec(valid_with("rate = \"x2\"", "rate = \"x2 + (x1 + 1)^32\""), "ok.toml"));
}

// GiNaC reads Pi, Euler and Catalan as its constants whatever the symbol
// table says, and the emitter had no C++ for them; pi is the constant.
TEST(SpecErrors, GinacConstantsAreNotNames) {
    const std::string pi = valid_with("rate = \"x2\"", "rate = \"Pi*x2\"");
    EXPECT_EQ(parse_error(pi), where(pi, "rate = \"Pi*x2\"") +
                                   "key `rate` of [[state]] `x1`: unknown name `Pi` in `Pi*x2`: the constant is written `pi`");
    for (const std::string name : {"Euler", "Catalan"}) {
        const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2 + " + name + "\"");
        EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"x2 + "),
                             {"unknown name `" + name + "`", "the expression language has one constant, `pi`"}));
    }
    // Not names inside longer ones, nor the exponent of a number.
    EXPECT_NO_THROW(parse_spec(valid_with("k = 2", "Pix = 2\nk = 2e5"), "ok.toml"));
}

TEST(SpecErrors, PiIsAConstant) {
    const Model model = parse_spec(valid_with("rate = \"-d + u\"", "rate = \"-d + pi*u\""), "pi.toml");
    const double g = to_double(model.g(2, 0), model.parameter_values());
    EXPECT_EQ(g, 3.141592653589793);
}

// A parameter of value 0 that an expression divides by: the plant and the
// law would divide by zero everywhere (eval said "internal error").
TEST(SpecErrors, ZeroParameterAsADivisor) {
    const std::string in_definition = valid_with("d = \"k*x3\"", "d = \"x3/k\"");
    const std::string zero = in_definition.substr(0, in_definition.find("k = 2")) + "k = 0" +
                             in_definition.substr(in_definition.find("k = 2") + 5);
    EXPECT_EQ(parse_error(zero), where(zero, "d = \"x3/k\"") +
                                     "definition `d`: `1/k` is undefined (division by zero) with the parameter `k` = 0");
    const std::string in_rate = valid_with("rate = \"-d + u\"", "rate = \"-d + u/k^2\"");
    const std::string zero_rate = in_rate.substr(0, in_rate.find("k = 2")) + "k = 0" + in_rate.substr(in_rate.find("k = 2") + 5);
    EXPECT_EQ(parse_error(zero_rate), where(zero_rate, "rate = \"-d + u/k^2\"") +
                                          "key `rate` of [[state]] `x3`: `1/k^2` is undefined (division by zero) with "
                                          "the parameter `k` = 0");
    // k = 0 where it only multiplies is a model (with A = 0 everywhere, which analysis reports).
    EXPECT_NO_THROW(parse_spec(valid_with("k = 2", "k = 0"), "ok.toml"));
}

// A subnormal parameter is the double TOML means (CLN's floats have no
// subnormals: "internal error: floating point underflow").
TEST(SpecErrors, SubnormalParameter) {
    const Model model = parse_spec(valid_with("k = 2", "k = 1e-320"), "tiny.toml");
    EXPECT_EQ(model.parameters.at(0).value, 1e-320);
    // d = k x3 at x3 = 2: 2e-320, exactly the double 2 * 1e-320.
    GiNaC::lst at = model.parameter_values();
    at.append(model.states[2].symbol == 2);
    EXPECT_EQ(to_double(model.f(2, 0), at), -2 * 1e-320);
    EXPECT_NO_THROW(compile_model(model));
}

TEST(SpecErrors, OutputDependingOnAnInput) {
    const std::string spec = valid_with("expr = \"x1\"", "expr = \"x1 + u\"");
    EXPECT_EQ(parse_error(spec), where(spec, "expr") +
                                     "key `expr` of [[output]] `y`: an output may depend on states and parameters "
                                     "only, not on the input `u`");
}

// `ctrlgen generate` on `spec` written to a file: exit code 1 without a crash,
// the message on stderr at the line of `needle`, and no file written.
::testing::AssertionResult generate_rejects(const std::string& spec, const std::string& needle,
                                            const std::vector<std::string>& parts) {
    const ScratchDir input, output;
    const std::string path = input.write("bad.toml", spec);
    const RunResult run = run_ctrlgen({"generate", path, "-o", output.path()});
    if (run.exit_code > 128) return ::testing::AssertionFailure() << "crashed (exit code " << run.exit_code << ")";
    if (run.exit_code != 1)
        return ::testing::AssertionFailure() << "exit code " << run.exit_code << ", expected 1; stderr:\n" << run.err;
    if (!output.is_empty()) return ::testing::AssertionFailure() << "files were written for a rejected spec";
    if (!run.out.empty()) return ::testing::AssertionFailure() << "stdout is not empty:\n" << run.out;
    return reported(run.err, where(spec, needle, path), parts);
}

TEST(SpecErrorsExecutable, ExpressionThatDoesNotParse) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2 +* 3\"");
    EXPECT_TRUE(generate_rejects(spec, "rate = \"x2 +* 3\"", {"key `rate` of [[state]] `x1`: expression does not parse"}));
}

TEST(SpecErrorsExecutable, UnknownControllerMethod) {
    const std::string spec = valid_with("io_linearization", "magic");
    EXPECT_TRUE(generate_rejects(spec, "method = \"magic\"", {"[[controller]] `c`: key `method`: unknown method `magic`"}));
}

TEST(SpecErrorsExecutable, RateDividingByTheInput) {
    const std::string spec = valid_with("rate = \"-d + u\"", "rate = \"-d + 1/u\"");
    EXPECT_TRUE(generate_rejects(spec, "rate = \"-d + 1/u\"", {"not affine in the inputs", "through `1/u`"}));
}

TEST(SpecErrorsExecutable, ExponentTooLargeForGenerate) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2 + x1^(10^12)\"");
    EXPECT_TRUE(generate_rejects(spec, "rate = \"x2 + x1^(10^12)\"", {"the exponent 1000000000000", "too large"}));
}

TEST(SpecErrorsExecutable, NulByte) {
    const std::string spec = valid_with("name = \"u\"", "name = \"u\0\""s);
    EXPECT_TRUE(generate_rejects(spec, "name = \"u", {"binary data (a NUL byte at offset"}));
}

// Numbers as TOML means them: an integer beyond 2^53 is the nearest double
// (toml++ has no double for it; it used to become 0 or garbage), and a
// controller's number must be finite.
TEST(SpecErrors, NumbersAsTomlMeansThem) {
    const Model big = parse_spec(valid_with("k = 2", "k = 123456789012345678"), "big.toml");
    EXPECT_EQ(big.parameters.at(0).value, 123456789012345678.0);
    const Model exact = parse_spec(valid_with("k = 2", "k = 9007199254740993"), "big.toml");
    EXPECT_EQ(exact.parameters.at(0).value, 9007199254740992.0);  // 2^53 + 1 rounds to 2^53, as a double must
    for (const char* bad : {"nan", "inf", "-inf"}) {
        const std::string spec = valid_with("poles = [[-1, -2, -3]]", std::string("poles = [[-1, -2, ") + bad + "]]");
        EXPECT_TRUE(reported(parse_error(spec), where(spec, "poles = [[-1, -2, "), {"a number of a [[controller]] must be finite"}))
            << bad;
    }
}

// A spec name equal to a name the law adds (its gains alpha_<output>_<k>, its
// signals v_<output>) would be one quantity in the generated code: the law
// would be wrong and still compile. The reader cannot know the law's names;
// the pipeline rejects the clash at the spec's name.
TEST(SpecErrors, SpecNameEqualToALawsSignalOrGain) {
    // kValid with its parameter k renamed.
    auto renamed = [](const std::string& name) {
        std::string spec = valid_with("k = 2", name + " = 2");
        const std::string use = "d = \"k*x3\"";
        return spec.replace(spec.find(use), use.size(), "d = \"" + name + "*x3\"");
    };
    const std::string signal = renamed("v_y");
    EXPECT_TRUE(reported(compile_error(signal), where(signal, "v_y = 2"),
                         {"the parameter `v_y` has the name of a signal of [[controller]] `c`", "rename the parameter"}));
    const std::string gain = renamed("alpha_y_1");
    EXPECT_TRUE(reported(compile_error(gain), where(gain, "alpha_y_1 = 2"),
                         {"the parameter `alpha_y_1` has the name of a gain of [[controller]] `c`"}));
}


// The names generated code cannot hold (tests/test_names.cpp runs every role
// against every keyword, macro and generated identifier; these are the
// classes, each at its line).
TEST(SpecErrors, NamesTheGeneratedCodeCannotHold) {
    const std::string macro = valid_with("name = \"x2\"\nrate = \"x3\"", "name = \"NULL\"\nrate = \"x3\"");
    const std::string macro_spec = [&] {
        std::string s = macro;
        return s.replace(s.find("rate = \"x2\""), 12, "rate = \"NULL\"");
    }();
    EXPECT_TRUE(reported(parse_error(macro_spec), where(macro_spec, "name = \"NULL\""),
                         {"state name `NULL` is a macro of the standard C and C++ headers"}));
    const std::string scalar = [] {
        std::string s = valid_with("k = 2", "Scalar = 2");
        return s.replace(s.find("k*x3"), 4, "Scalar*x3");
    }();
    EXPECT_TRUE(reported(parse_error(scalar), where(scalar, "Scalar = 2"),
                         {"parameter name `Scalar` is a name every generated header uses"}));
    const std::string controller = valid_with("name = \"c\"", "name = \"StateVector\"");
    EXPECT_TRUE(reported(parse_error(controller), where(controller, "name = \"StateVector\""),
                         {"[[controller]] name `StateVector` is a name the generated model.hpp uses"}));
    for (const char* model : {"main", "abs", "y0", "uint8_t"}) {
        const std::string spec = valid_with("name = \"plant\"", "name = \"" + std::string(model) + "\"");
        EXPECT_TRUE(reported(parse_error(spec), where(spec, "name = \"" + std::string(model) + "\""),
                             {"model name `" + std::string(model) + "`", "global scope"}));
    }
}

TEST(SpecErrors, SingularBandAroundAnInput) {
    const std::string spec =
        valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, -2, -3]]\n[controller.singular_band]\naround = \"u\"\nepsilon = 1e-6");
    EXPECT_TRUE(reported(compile_error(spec), where(spec, "around = \"u\""),
                         {"key `singular_band.around`: must be a function of the states, not of the input `u`"}));
    const std::string constant =
        valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, -2, -3]]\n[controller.singular_band]\naround = \"k\"\nepsilon = 1e-6");
    EXPECT_TRUE(reported(compile_error(constant), where(constant, "around = \"k\""), {"must depend on a state"}));
}

// ---------------------------------------------------------------------------
// Nesting (issue 12, item 5): a rate nested 8,000 levels deep used to
// overflow the stack (a segfault in analyze and eval, a silent exit 1 in
// generate). The text nests at most kMaxExpressionNesting levels; an
// expression, with its definitions written out, at most kMaxExpressionDepth
// operations.

// x3's rate `u - d + NEST`, NEST `levels` deep of one kind (there the law
// uses NEST without differentiating it: the tests stay fast). A sign and the
// parenthesis after it are two levels: `-(` nests levels / 2 times.
std::string nested(const std::string& kind, int levels) {
    std::string open, close;
    int times = levels;
    if (kind == "parentheses") open = "(", close = ")";
    if (kind == "sin") open = "sin(", close = ")";
    if (kind == "signs") open = "- ";
    if (kind == "minus") open = "-(", close = ")", times = levels / 2;
    std::string text;
    for (int i = 0; i < times; ++i) text += open;
    text += "x1";
    for (int i = 0; i < times; ++i) text += close;
    return text;
}

std::string with_nested_rate(const std::string& kind, int levels) {
    return valid_with("rate = \"-d + u\"", "rate = \"u - d + " + nested(kind, levels) + "\"");
}

const std::vector<std::string> kNestings = {"parentheses", "sin", "signs", "minus"};

TEST(SpecErrors, NestingUpToTheLimitIsRead) {
    for (const std::string& kind : kNestings) {
        SCOPED_TRACE(kind);
        // Calls have their own, lower limit (below).
        const int levels = kind == "sin" ? kMaxFunctionNesting : kMaxExpressionNesting;
        const Compiled c = compile_model(parse_spec(with_nested_rate(kind, levels), "deep.toml"));
        EXPECT_EQ(c.laws.size(), 1u);
    }
}

// Calls nested in calls: each Lie derivative of sin(sin(...(x1))) is a
// product of all its levels, and 100 of them took 34 s to analyze (the
// fuzzer found such specs hanging below the 200 levels above).
TEST(SpecErrors, FunctionsNestedBeyondTheirLimitAreRefused) {
    const std::string spec = with_nested_rate("sin", kMaxFunctionNesting + 1);
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"u - d + "),
                         {"key `rate` of [[state]] `x3`: functions nested more than 32 deep"}));
    // Parentheses around them do not count as calls.
    std::string both = nested("sin", kMaxFunctionNesting);
    for (int i = 0; i < 100; ++i) both = "(" + both + ")";
    EXPECT_NO_THROW(parse_spec(valid_with("rate = \"-d + u\"", "rate = \"u - d + " + both + "\""), "ok.toml"));
}

TEST(SpecErrors, NestingBeyondTheLimitIsRefused) {
    for (const std::string& kind : kNestings) {
        SCOPED_TRACE(kind);
        for (const int levels : {kMaxExpressionNesting + 2, 8000}) {  // + 2: `-(` comes in pairs
            const std::string spec = with_nested_rate(kind, levels);
            EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"u - d + "),
                                 {"key `rate` of [[state]] `x3`: the expression is nested more than 200 levels deep",
                                  "each parenthesis, function call and leading sign opens a level"}))
                << levels;
        }
    }
    // One level over, for the kinds that nest one level at a time.
    for (const std::string kind : {"parentheses", "sin", "signs"}) {
        const std::string spec = with_nested_rate(kind, kMaxExpressionNesting + 1);
        EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"u - d + "), {"nested more than 200 levels deep"})) << kind;
    }
}

// A sign takes the rest of its parenthesis in GiNaC's parser (`x*-y*-z`
// nests twice), and a comma ends a function's argument: the count follows.
TEST(SpecErrors, SignsNestUntilTheirParenthesisCloses) {
    std::string chain = "x1";
    for (int i = 0; i <= kMaxExpressionNesting; ++i) chain += "*-x1";
    const std::string deep = valid_with("rate = \"x2\"", "rate = \"" + chain + "\"");
    EXPECT_TRUE(reported(parse_error(deep), where(deep, "rate = \"x1*-x1"), {"nested more than 200 levels deep"}));
    std::string flat = "x1";
    for (int i = 0; i < 2 * kMaxExpressionNesting; ++i) flat += " - x1 + atan2(-x1, -x1)";
    EXPECT_NO_THROW(parse_spec(valid_with("rate = \"x2\"", "rate = \"" + flat + "\""), "flat.toml"));
}

// [definitions] e0 = "sin(x1)", e1 = "sin(e0)", ..., up to e<last>, and x1's
// rate `x1_rate`.
std::string with_definition_chain(int last, const std::string& x1_rate = "x2") {
    std::string chain = "d = \"k*x3\"\ne0 = \"sin(x1)\"\n";
    for (int i = 1; i <= last; ++i) chain += "e" + std::to_string(i) + " = \"sin(e" + std::to_string(i - 1) + ")\"\n";
    std::string spec = valid_with("d = \"k*x3\"\n", chain);
    const std::string rate = "rate = \"x2\"";
    return spec.replace(unique_offset(spec, rate), rate.size(), "rate = \"" + x1_rate + "\"");
}

TEST(SpecErrors, DefinitionsNestedBeyondTheDepthAreRefused) {
    // e<k> is k + 1 sines deep.
    EXPECT_NO_THROW(parse_spec(with_definition_chain(kMaxExpressionDepth - 1), "chain.toml"));
    const std::string deep = with_definition_chain(kMaxExpressionDepth);
    const std::string last = "e" + std::to_string(kMaxExpressionDepth) + " = ";
    EXPECT_TRUE(reported(parse_error(deep), where(deep, last),
                         {"definition `e1000`: the expression is more than 1000 operations deep with the definitions it uses written out"}));
    // x2 + e998 is 1000 deep, x2 + e999 one more.
    const int below = kMaxExpressionDepth - 2;
    EXPECT_NO_THROW(parse_spec(with_definition_chain(below + 1, "x2 + e" + std::to_string(below)), "chain.toml"));
    const std::string rate = "rate = \"x2 + e" + std::to_string(below + 1) + "\"";
    const std::string over = with_definition_chain(below + 1, "x2 + e" + std::to_string(below + 1));
    EXPECT_TRUE(reported(parse_error(over), where(over, rate), {"key `rate` of [[state]] `x1`: the expression is more than 1000 operations deep"}));
}

// The executable at the limit (the stack of analyze, eval and the process
// generate forks must hold what the reader accepts) and far beyond it (a
// message, not a crash).
TEST(SpecErrorsExecutable, NestingAtTheLimitRunsAndBeyondItIsRefused) {
    for (const std::string& kind : kNestings) {
        SCOPED_TRACE(kind);
        const ScratchDir input, output;
        const int levels = kind == "sin" ? kMaxFunctionNesting : kMaxExpressionNesting;
        const std::string at_limit = input.write("deep.toml", with_nested_rate(kind, levels));
        for (const std::vector<std::string>& args :
             {std::vector<std::string>{"analyze", at_limit}, {"eval", at_limit, "--at", "x1=0.5"},
              {"generate", at_limit, "-o", output.path()}}) {
            const RunResult run = run_ctrlgen(args);
            EXPECT_EQ(run.exit_code, 0) << args[0] << ": " << run.err;
        }
        const std::string spec = with_nested_rate(kind, 8000);
        const std::string beyond = input.write("bad.toml", spec);
        for (const std::vector<std::string>& args :
             {std::vector<std::string>{"analyze", beyond}, {"eval", beyond, "--at", "x1=0.5"}}) {
            const RunResult run = run_ctrlgen(args);
            EXPECT_EQ(run.exit_code, 1) << args[0] << ": " << run.err;
            EXPECT_TRUE(reported(run.err, where(spec, "rate = \"u - d + ", beyond), {"nested more than 200 levels deep"})) << args[0];
        }
        EXPECT_TRUE(generate_rejects(spec, "rate = \"u - d + ", {"nested more than 200 levels deep"}));
    }
}

// A definition chain at the depth limit, through the executable: x1' = e998
// + u is 1000 operations deep.
TEST(SpecErrorsExecutable, DefinitionChainAtTheDepthRuns) {
    std::string spec = "name = \"chain\"\n\n[definitions]\ne0 = \"sin(x1)\"\n";
    for (int i = 1; i <= kMaxExpressionDepth - 2; ++i)
        spec += "e" + std::to_string(i) + " = \"sin(e" + std::to_string(i - 1) + ")\"\n";
    spec += "\n[[state]]\nname = \"x1\"\nrate = \"e" + std::to_string(kMaxExpressionDepth - 2) +
            " + u\"\n\n[[input]]\nname = \"u\"\n\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n\n"
            "[[controller]]\nname = \"c\"\nmethod = \"io_linearization\"\npoles = [[-1]]\n";
    const ScratchDir input, output;
    const std::string path = input.write("chain.toml", spec);
    for (const std::vector<std::string>& args : {std::vector<std::string>{"analyze", path}, {"eval", path, "--at", "x1=0.5"},
                                                 {"generate", path, "-o", output.path()}}) {
        const RunResult run = run_ctrlgen(args);
        EXPECT_EQ(run.exit_code, 0) << args[0] << ": " << run.err;
    }
}

// ---------------------------------------------------------------------------
// Characters outside the expression language (issue 12, item 9): GiNaC
// stopped at the `₁` of `x₁` and reported an unknown name `x`.
TEST(SpecErrors, NonAsciiCharacterInAnExpression) {
    const std::string spec = valid_with("rate = \"-d + u\"", "rate = \"u + x₁\"");
    EXPECT_EQ(parse_error(spec), where(spec, "rate = \"u + x") +
                                     "key `rate` of [[state]] `x3`: the character `₁` (U+2081) at column 6 is not part "
                                     "of the expression language (names, numbers and operators are ASCII) in `u + x₁`");
}

// A control character is named by its code, and the text is not printed
// (it could rewrite the terminal).
TEST(SpecErrors, ControlCharacterInAnExpression) {
    const std::string spec = valid_with("rate = \"-d + u\"", "rate = \"u\\u001b[2J + x3\"");
    EXPECT_EQ(parse_error(spec), where(spec, "rate = \"u\\u001b") +
                                     "key `rate` of [[state]] `x3`: the character (U+001B) at column 2 is not part "
                                     "of the expression language (names, numbers and operators are ASCII)");
}

// ---------------------------------------------------------------------------
// Reading the spec file (issue 12, item 6): the reason a file cannot be
// read; no FIFO (it blocked forever) or device (/dev/zero was read without
// end); at most kMaxSpecBytes.

// Exit code 1 and exactly "PATH: MESSAGE" on stderr, for analyze and generate.
::testing::AssertionResult file_refused(const std::string& path, const std::string& message) {
    const ScratchDir output;
    for (const std::vector<std::string>& args : {std::vector<std::string>{"analyze", path}, {"generate", path, "-o", output.path()}}) {
        const RunResult run = run_ctrlgen(args);
        if (run.exit_code != 1)
            return ::testing::AssertionFailure() << args[0] << ": exit code " << run.exit_code << "; stderr:\n" << run.err;
        if (run.err != path + ": " + message + "\n")
            return ::testing::AssertionFailure() << args[0] << ": stderr is\n" << run.err << "expected\n" << path << ": " << message;
    }
    if (!output.is_empty()) return ::testing::AssertionFailure() << "files were written";
    return ::testing::AssertionSuccess();
}

TEST(SpecErrorsExecutable, MissingFileSaysWhy) {
    const ScratchDir dir;
    EXPECT_TRUE(file_refused(dir.file("missing.toml"), "cannot open the spec file: No such file or directory"));
    EXPECT_TRUE(file_refused(dir.file("missing/plant.toml"), "cannot open the spec file: No such file or directory"));
}

TEST(SpecErrorsExecutable, NonRegularFilesAreRefused) {
    const ScratchDir dir;
    EXPECT_TRUE(file_refused(dir.path(), "cannot read the spec file: it is a directory, not a regular file"));
    EXPECT_TRUE(file_refused("/dev/zero", "cannot read the spec file: it is a character device, not a regular file"));
    const std::string fifo = dir.file("spec.fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_TRUE(file_refused(fifo, "cannot read the spec file: it is a FIFO (named pipe), not a regular file"));
}

TEST(SpecErrorsExecutable, SpecsLargerThanTheBoundAreRefused) {
    // kValid padded with a comment to exactly the bound is read; one byte more is not.
    std::string spec = kValid + "#" + std::string(kMaxSpecBytes - kValid.size() - 2, ' ') + "\n";
    ASSERT_EQ(spec.size(), kMaxSpecBytes);
    const ScratchDir dir, output;
    const std::string fits = dir.write("fits.toml", spec);
    const RunResult run = run_ctrlgen({"generate", fits, "-o", output.path()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    const std::string big = dir.write("big.toml", spec + " ");
    EXPECT_TRUE(file_refused(big, "the spec file is 4194305 bytes, more than the 4 MiB a spec may have (a spec is a "
                                  "hand-written TOML text)"));
}

}  // namespace

// [operating_point]: states and inputs by name, finite numbers, an input within its range.
TEST(SpecErrors, OperatingPoint) {
    const std::string table = "[operating_point]\n";
    auto with = [&](const std::string& entries) { return valid_with("[[controller]]", table + entries + "\n[[controller]]"); };
    EXPECT_NO_THROW(parse_spec(with("x1 = 0.5\nu = 1"), "bad.toml"));
    const std::string unknown = with("q = 1");
    EXPECT_EQ(parse_error(unknown), where(unknown, "q = 1") + "[operating_point] key `q`: not a state or input of the spec");
    const std::string parameter = with("k = 1");
    EXPECT_EQ(parse_error(parameter), where(parameter, "k = 1") +
                                          "[operating_point] key `k`: `k` is a parameter: an operating point gives states and inputs only");
    const std::string text = with("x1 = \"high\"");
    EXPECT_EQ(parse_error(text), where(text, "x1 = \"high\"") +
                                     "[operating_point] key `x1`: must be a number (the value of the state or input there)");
    const std::string infinite = with("x1 = inf");
    EXPECT_EQ(parse_error(infinite), where(infinite, "x1 = inf") + "[operating_point] key `x1`: the value must be a finite number");
    const std::string ranged = valid_with("name = \"u\"", "name = \"u\"\nrange = [0, 24]");
    std::string outside = ranged;
    outside.replace(unique_offset(outside, "[[controller]]"), 14, "[operating_point]\nu = 30\n[[controller]]");
    EXPECT_EQ(parse_error(outside), where(outside, "u = 30") + "[operating_point] key `u`: 30 is outside the input's range [0, 24]");
    const std::string not_table = valid_with("name = \"plant\"", "name = \"plant\"\noperating_point = 3");
    EXPECT_TRUE(reported(parse_error(not_table), where(not_table, "operating_point = 3"), {"`operating_point` must be a table"}));
}

TEST(SpecErrors, ZeroDynamicsPolicy) {
    const std::string spec = valid_with("poles = ", "zero_dynamics = \"ignore\"\npoles = ");
    EXPECT_TRUE(reported(compile_error(spec), where(spec, "zero_dynamics"),
                         {"[[controller]] `c`", "key `zero_dynamics`", "\"accept_unstable\"", "\"refuse\""}));
}

}  // namespace ctrlgen::test

namespace ctrlgen::test {
namespace {

// GiNaC's parser reads a sign after an operator as applying to all that
// follows (x1*-x2 + u as x1*(u - x2)): a wrong law from a spec that reads
// right. The reader binds the sign to its operand first.
TEST(SpecExpressions, SignsAfterAnOperatorBindTheirOperand) {
    const double x1 = 2, x2 = 3, u = 0.5;
    const std::vector<std::pair<std::string, double>> cases = {
        {"x1*-x2 + u", x1 * -x2 + u},
        {"x1^-2*x2 + u", std::pow(x1, -2) * x2 + u},
        {"x1 - -x2 + u", x1 + x2 + u},
        {"x1*-1 + u", -x1 + u},
        {"x1/-x2 + u", -x1 / x2 + u},
        {"2*-sin(x1)^2 + u", -2 * std::pow(std::sin(x1), 2) + u},
        {"x1*--x2 + u", x1 * x2 + u},
        {"x1^-x2^-2 + u", std::pow(x1, -std::pow(x2, -2)) + u},
        {"x1*-(x2 + 1) + u", -x1 * (x2 + 1) + u},
        {"x1 + -x2*x1 + u", x1 - x2 * x1 + u},
        {"-x1*x2 + u", -x1 * x2 + u},
        {"x1*+x2 - u", x1 * x2 - u},
        {"1e-3*-x1 + u", -1e-3 * x1 + u},
    };
    for (const auto& [rate, expected] : cases) {
        const std::string spec = "name = \"s\"\n[[state]]\nname = \"x1\"\nrate = \"" + rate +
                                 "\"\n[[state]]\nname = \"x2\"\nrate = \"0\"\n[[input]]\nname = \"u\"\n";
        const Model m = parse_spec(spec, "s.toml");
        const GiNaC::ex value = m.states[0].rate.subs(GiNaC::lst{m.states[0].symbol == x1, m.states[1].symbol == x2,
                                                             m.inputs[0].symbol == u}).evalf();
        ASSERT_TRUE(GiNaC::is_a<GiNaC::numeric>(value)) << rate;
        EXPECT_NEAR(GiNaC::ex_to<GiNaC::numeric>(value).to_double(), expected, 1e-12) << rate;
    }
}

}  // namespace
}  // namespace ctrlgen::test

namespace ctrlgen::test {
namespace {

// A divisor the parameters' values make zero whatever the state: not only
// a parameter at 0 (u/m, m = 0) but a difference of equal ones (u/(k - m),
// k = m), for which generate used to write a plant that divides by zero and
// a law u = (k - m) v = 0.
TEST(SpecErrors, DivisorThatTheParametersMakeZero) {
    const std::string spec = "name = \"km\"\n[parameters]\nk = 1.5\nm = 1.5\n[[state]]\nname = \"x1\"\nrate = \"x2\"\n"
                             "[[state]]\nname = \"x2\"\nrate = \"u/(k - m)\"\n[[input]]\nname = \"u\"\n";
    // (The part is printed as GiNaC holds it, 1/(k - m) or -1/(m - k): its
    // term order follows addresses.)
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "rate = \"u/(k - m)\""),
                         {"key `rate` of [[state]] `x2`: `", "` is undefined (division by zero) with the parameters "
                          "`k` = 1.5, `m` = 1.5"}));
    std::string fine = spec;
    fine.replace(fine.find("m = 1.5"), 7, "m = 1.25");
    EXPECT_NO_THROW(parse_spec(fine, "km.toml"));
}

// A call with no argument: GiNaC's parser builds it and its evaluation
// crashed the generator (found by the fuzzer, seed 7).
TEST(SpecErrors, CallWithoutArgument) {
    const std::string spec = "name = \"t\"\n[[state]]\nname = \"x1\"\nrate = \"u\"\n[[input]]\nname = \"u\"\n"
                             "[[output]]\nname = \"y\"\nexpr = \"x1^abs()\"\n";
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "expr = \"x1^abs()\""), {"key `expr` of [[output]] `y`: `abs()` has no argument in `x1^abs()`"}));
}

// An input's range and a controller's tracking key (issue 13).
TEST(SpecErrors, InputRangeAndTracking) {
    const std::string base = "name = \"t\"\n[parameters]\nk = 2\n[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\n"
                             "name = \"x2\"\nrate = \"k*u\"\n[[input]]\nname = \"u\"\nRANGE\n[[output]]\nname = \"y\"\n"
                             "expr = \"x1\"\n[[controller]]\nname = \"c\"\nmethod = \"io_linearization\"\n"
                             "poles = [[-1, -2]]\nTRACKING\n";
    auto spec = [&](const std::string& range, const std::string& tracking) {
        std::string s = base;
        s.replace(s.find("RANGE"), 5, range);
        s.replace(s.find("TRACKING"), 8, tracking);
        return s;
    };
    const std::string reversed = spec("range = [24, -24]", "");
    EXPECT_TRUE(reported(parse_error(reversed), where(reversed, "range = [24, -24]"),
                         {"input `u`: key `range`: needs low < high, got [24, -24]"}));
    const std::string one = spec("range = 24", "");
    EXPECT_TRUE(reported(parse_error(one), where(one, "range = 24"), {"input `u`: key `range`: must be [low, high], two numbers"}));
    const std::string infinite = spec("range = [-inf, 24]", "");
    EXPECT_TRUE(reported(parse_error(infinite), where(infinite, "range = [-inf, 24]"), {"the limits must be finite"}));
    const std::string not_boolean = spec("", "tracking = 1");
    EXPECT_TRUE(reported(compile_error(not_boolean), where(not_boolean, "tracking = 1"),
                         {"[[controller]] `c`: key `tracking`: must be true or false"}));
    // The reference's names are <output>_d0 .. <output>_d2: a parameter y_d1 is refused.
    std::string taken = spec("range = [-24, 24]", "tracking = true");
    taken.replace(taken.find("k = 2"), 5, "k = 2\ny_d1 = 3");
    EXPECT_TRUE(reported(compile_error(taken), where(taken, "y_d1 = 3"),
                         {"the parameter `y_d1` has the name of a reference of [[controller]] `c`"}));
    EXPECT_NO_THROW(compile_model(parse_spec(spec("range = [-24, 24]", "tracking = true"), "t.toml")));
}

}  // namespace
}  // namespace ctrlgen::test

// [[observer]] tables and the loop's keys: each error at its line, naming the table, the key and the name.
namespace ctrlgen::test {
namespace {

const std::string kObserver = "\n[[observer]]\nname = \"o\"\nmethod = \"ekf\"\nmeasurements = [\"y\"]\nq = [0, 1, 1]\nr = [1e-6]\np0 = [1, 1, 1]\n";

std::string with_observer(const std::string& from = "", const std::string& to = "") {
    std::string spec = kValid + kObserver;
    if (!from.empty()) spec.replace(unique_offset(spec, from), from.size(), to);
    return spec;
}

TEST(SpecErrors, ObserverBaseIsValid) {
    const Compiled c = compile_model(parse_spec(with_observer(), "good.toml"));
    ASSERT_EQ(c.observers.size(), 1u);
    EXPECT_EQ(c.observers[0].name, "o");
    EXPECT_EQ(c.observers[0].determined_by[0], "x1 = y") << "the gap sensor determines x1";
}

TEST(SpecErrors, ObserverKeys) {
    struct Case {
        std::string from, to, needle;
        std::vector<std::string> parts;
    };
    const std::vector<Case> cases = {
        {"method = \"ekf\"", "method = \"luenberger\"", "method = \"luenberger\"", {"[[observer]] `o`", "unknown method `luenberger`", "`ekf` or `high_gain`"}},
        {"measurements = [\"y\"]\n", "", "[[observer]]", {"[[observer]] `o`", "missing key `measurements`"}},
        {"measurements = [\"y\"]", "measurements = [\"z\"]", "measurements = [\"z\"]", {"key `measurements`", "`z` is not an [[output]]"}},
        {"measurements = [\"y\"]", "measurements = [\"y\", \"y\"]", "measurements = [\"y\", \"y\"]", {"`y` is listed twice"}},
        {"q = [0, 1, 1]", "q = [0, 1]", "q = [0, 1]", {"[[observer]] `o`", "key `q`", "3 numbers", "`x1`, `x2` or `x3`"}},
        {"q = [0, 1, 1]", "q = [0, -1, 1]", "q = [0, -1, 1]", {"key `q`", "`x2` must be >= 0"}},
        {"r = [1e-6]", "r = [0]", "r = [0]", {"key `r`", "`y` must be > 0"}},
        {"p0 = [1, 1, 1]\n", "", "[[observer]]", {"missing key `p0`"}},
        {"r = [1e-6]", "r = [1e-6]\nlag = 2", "lag = 2", {"[[observer]] `o`", "unknown key `lag`"}},
        {"name = \"o\"", "name = \"c\"", "name = \"c\"\nmethod = \"ekf\"", {"duplicate [[observer]] name `c`"}},
        {"r = [1e-6]", "r = [1e-6]\nperiod = -1e-3", "period = -1e-3", {"[[observer]] `o`", "key `period`", "positive"}},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.to);
        const std::string spec = with_observer(c.from, c.to);
        const std::string message = rejection([&] { compile_model(parse_spec(spec, "bad.toml")); });
        EXPECT_TRUE(reported(message, where(spec, c.needle), c.parts));
    }
}

// A linear rate's series is taken to the order exact at `period`: a period
// too long for 12 terms is refused at the key, and the header states the order.
TEST(SpecErrors, ObserverPeriodOfALinearRate) {
    const std::string linear = "name = \"lin\"\n[parameters]\na = { value = 3.0 }\n"
                               "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"-a*x1 - x2 + u\"\n"
                               "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n"
                               "[[observer]]\nname = \"o\"\nmethod = \"ekf\"\nmeasurements = [\"y\"]\nq = [0, 1]\nr = [1e-6]\np0 = [1, 1]\n";
    const Compiled c = compile_model(parse_spec(linear, "lin.toml"));
    ASSERT_EQ(c.observers.size(), 1u);
    EXPECT_NE(c.observers[0].report[0].text.find("series to order"), std::string::npos) << c.observers[0].report[0].text;
    const std::string slow = linear + "period = 10\n";
    EXPECT_TRUE(reported(compile_error(slow), where(slow, "period = 10"), {"[[observer]] `o`", "key `period`", "more than 12 terms"}));
}

TEST(SpecErrors, EstimatorKeys) {
    const std::string unknown = valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, -2, -3]]\nestimator = \"nope\"") + kObserver;
    EXPECT_TRUE(reported(compile_error(unknown), where(unknown, "estimator = \"nope\""), {"[[controller]] `c`", "key `estimator`", "no [[observer]] `nope`"}));
    const std::string delay = valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, -2, -3]]\ninput_delay = 1");
    EXPECT_TRUE(reported(compile_error(delay), where(delay, "input_delay = 1"), {"key `input_delay`", "only with `estimator`"}));
    const std::string two = valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, -2, -3]]\nestimator = \"o\"\ninput_delay = 2") + kObserver;
    EXPECT_TRUE(reported(compile_error(two), where(two, "input_delay = 2"), {"key `input_delay`", "must be 0"}));
    const std::string good = valid_with("poles = [[-1, -2, -3]]", "poles = [[-1, -2, -3]]\nestimator = \"o\"") + kObserver;
    const Compiled c = compile_model(parse_spec(good, "good.toml"));
    EXPECT_EQ(c.laws[0].estimator, "o");
    EXPECT_EQ(c.laws[0].input_delay, 1);
}

TEST(SpecErrors, StateRange) {
    const std::string spec = valid_with("rate = \"x2\"", "rate = \"x2\"\nrange = [1, -1]");
    EXPECT_TRUE(reported(parse_error(spec), where(spec, "range = [1, -1]"), {"state `x1`: key `range`", "low < high"}));
}

}  // namespace
}  // namespace ctrlgen::test
