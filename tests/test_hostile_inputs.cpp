// Hostile inputs of issue 22, through the ctrlgen executable (exit code,
// stderr): numbers the generated code cannot hold as a double (a folded
// parameter, a literal, a product of constants, a derivative, a law's
// coefficient), design constants that make a method divide by zero, and
// names too long for the files they name. Each is a refusal with exit code 1
// and a message that starts with FILE:LINE of the line that causes it and
// names the key and the name; each accepted neighbour (the longest name that
// fits) is generated and written.
#include "cpp_block.hpp"
#include "emit/printed_form.hpp"
#include "run_ctrlgen.hpp"
#include "spec/names.hpp"
#include "symbolic/double_range.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace ctrlgen;
using ctrlgen::test::RunResult;
using ctrlgen::test::ScratchDir;
using ctrlgen::test::run_ctrlgen;

// A chain x1' = x2, x2' = RATE with one input and y = x1; PARAMETERS are the
// lines of [parameters]; CONTROLLER, when given, is appended.
std::string chain(const std::string& parameters, const std::string& rate, const std::string& controller = "") {
    return "name = \"hostile\"\n"
           "[parameters]\n" +
           parameters +
           "\n"
           "[[state]]\n"
           "name = \"x1\"\n"
           "rate = \"x2\"\n"
           "[[state]]\n"
           "name = \"x2\"\n"
           "rate = \"" +
           rate +
           "\"\n"
           "[[input]]\n"
           "name = \"u\"\n"
           "[[output]]\n"
           "name = \"y\"\n"
           "expr = \"x1\"\n" +
           controller;
}

const std::string kLinearizing = "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[-4, -5]]\n";

std::string spec_text(const std::string& name) {
    return test::file_bytes(std::string(CTRLGEN_SOURCE_DIR) + "/specs/" + name);
}

// `text` with its one occurrence of `from` replaced by `to`.
std::string replaced(std::string text, const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    if (at == std::string::npos || text.find(from, at + 1) != std::string::npos)
        throw std::logic_error("test setup: `" + from + "` must occur exactly once");
    return text.replace(at, from.size(), to);
}

// The line `needle` starts on (it occurs once in `text`).
int line_of(const std::string& text, const std::string& needle) {
    const size_t at = replaced(text, needle, needle).find(needle);
    int line = 1;
    for (size_t i = 0; i < at; ++i) line += text[i] == '\n';
    return line;
}

struct Refusal {
    std::string spec;                // the spec's text
    std::string at;                  // text that starts the line the message must name
    std::vector<std::string> parts;  // what the message must say
};

// `ctrlgen VERB` on the spec: exit code 1, one message that starts with
// FILE:LINE of `at` and says every part, nothing written.
::testing::AssertionResult refused(const Refusal& r, const std::string& verb = "generate") {
    const ScratchDir dir;
    const std::string path = dir.write("hostile.toml", r.spec);
    std::vector<std::string> args = {verb, path};
    if (verb == "generate") args.insert(args.end(), {"-o", dir.file("out")});
    if (verb == "eval") args.insert(args.end(), {"--at", "x1=0.001"});
    const RunResult run = run_ctrlgen(args);
    const std::string prefix = path + ":" + std::to_string(line_of(r.spec, r.at)) + ": ";
    if (run.exit_code != 1)
        return ::testing::AssertionFailure() << verb << " exited " << run.exit_code << ", expected 1; stderr:\n" << run.err;
    if (run.err.rfind(prefix, 0) != 0)
        return ::testing::AssertionFailure() << "the message does not start with `" << prefix << "`:\n" << run.err;
    if (run.err.find("internal error") != std::string::npos)
        return ::testing::AssertionFailure() << "an internal error:\n" << run.err;
    for (const std::string& part : r.parts)
        if (run.err.find(part) == std::string::npos)
            return ::testing::AssertionFailure() << "the message lacks `" << part << "`:\n" << run.err;
    if (verb == "generate" && std::filesystem::exists(dir.file("out")))
        return ::testing::AssertionFailure() << "a refused spec wrote files";
    return ::testing::AssertionSuccess();
}

// --- Numbers beyond double's range ------------------------------------------

TEST(HostileNumbers, FoldedTinyParameterInADivisor) {
    // 1/m = 1e320 would be printed as Scalar(inf).
    const std::string spec = chain("m = { value = 1e-320, fold = true }", "x1/m + u");
    EXPECT_TRUE(refused({spec, "m = {", {"parameter `m` (fold = true, value 1e-320)", "[[state]] `x2`: key `rate`", "1e+320",
                                         "beyond double's range"}}));
    EXPECT_TRUE(refused({spec, "m = {", {"parameter `m`", "1e+320"}}, "analyze"));
}

TEST(HostileNumbers, FoldedTinyParameterAsAFactor) {
    // m x1 with m = 1e-320 folded: a subnormal literal, fewer digits than the spec gave.
    EXPECT_TRUE(refused({chain("m = { value = 1e-320, fold = true }", "m*x1 + u"), "m = {",
                         {"parameter `m`", "1e-320", "below double's normal range (2.2e-308)"}}));
}

TEST(HostileNumbers, FoldedParameterTimesTenOverflows) {
    EXPECT_TRUE(refused({chain("m = { value = 1e308, fold = true }", "m*10*x1 + u"), "m = {", {"parameter `m`", "1e+309"}}));
}

TEST(HostileNumbers, ProductOfTwoFoldedParametersNamesBoth) {
    // Neither alone leaves the range; together 1e400.
    const std::string spec = chain("m = { value = 1e200, fold = true }\nn = { value = 1e200, fold = true }", "m*n*x1 + u");
    EXPECT_TRUE(refused({spec, "m = {", {"parameter `m`", "with `n` folded too", "1e+400"}}));
}

TEST(HostileNumbers, FoldedParameterAsAnExponent) {
    EXPECT_TRUE(refused({chain("m = { value = 400, fold = true }", "10^m*x1 + u"), "m = {", {"parameter `m`", "1e+400"}}));
    EXPECT_TRUE(refused({chain("m = { value = 1e-320, fold = true }", "x2^m + u"), "m = {", {"parameter `m`", "1e-320", "below"}}));
}

TEST(HostileNumbers, ParameterAsAnExponentBeyondAThousand) {
    // GiNaC computes 10^(10^154) exactly with the parameters' exact values: it did not end.
    EXPECT_TRUE(refused({chain("m = { value = 1e154, fold = true }", "10^m*x1 + u", kLinearizing), "rate = \"10^m",
                         {"[[state]] `x2`: key `rate`: the exponent `m` is 1e+154", "at most 1000"}}));
    EXPECT_TRUE(refused({chain("m = 1.7976931348623157e308", "10^m*x1 + u", kLinearizing), "rate = \"10^m",
                         {"[[state]] `x2`: key `rate`: the exponent `m` is 1.7976931348623157e+308", "at most 1000"}}));
}

TEST(HostileNumbers, ExponentGivenWithSetBeyondAThousand) {
    // eval --set m=1e154 hung in undefined_with(), which computes with exact values.
    const ScratchDir dir;
    const std::string spec = chain("m = 2", "10^m*x1 + u");
    const std::string path = dir.write("set.toml", spec);
    const RunResult run = run_ctrlgen({"eval", path, "--at", "x1=0.1", "--set", "m=1e154"});
    EXPECT_EQ(run.exit_code, 1) << run.err;
    EXPECT_EQ(run.err.rfind(path + ":" + std::to_string(line_of(spec, "rate = \"10^m")) + ": [[state]] `x2`: key `rate`: the exponent `m` is 1e+154", 0), 0u)
        << run.err;
    EXPECT_NE(run.err.find("(given with --set)"), std::string::npos) << run.err;
    EXPECT_EQ(run_ctrlgen({"eval", path, "--at", "x1=0.1", "--set", "m=3"}).exit_code, 0);
}

TEST(HostileNumbers, SubnormalLiteralTimesTheInput) {
    // u*1e-310: the law divides by it, 1e310; the reader refuses the literal at its line.
    const std::string spec = chain("a = 1", "x1 + u*1e-310", kLinearizing);
    EXPECT_TRUE(refused({spec, "rate = \"x1 + u", {"key `rate` of [[state]] `x2`", "1e-310", "below double's normal range"}}));
}

TEST(HostileNumbers, LiteralProductBeyondDouble) {
    EXPECT_TRUE(refused({chain("a = 1", "1e200*x1*1e200 + u"), "rate = \"1e200", {"[[state]] `x2`", "1e+400", "beyond"}}));
}

TEST(HostileNumbers, DerivativeOfTheModelBeyondDouble) {
    // The rate's numbers fit; its Jacobian, which model.hpp prints, has 1e400.
    EXPECT_TRUE(refused({chain("a = 1", "1e200*sin(1e200*x1) + u"), "rate = \"1e200",
                         {"[[state]] `x2`: key `rate`: its derivative by `x1`", "state_jacobian", "1e+400"}}));
}

TEST(HostileNumbers, DefinitionTimesANumberBeyondDouble) {
    // D is 1e308 x1, in range; 2 D is printed as one product, 2e308 x1.
    std::string spec = chain("a = 1", "2*D + u");
    spec = replaced(spec, "[[state]]\nname = \"x1\"", "[definitions]\nD = \"1e308*x1\"\n[[state]]\nname = \"x1\"");
    EXPECT_TRUE(refused({spec, "rate = \"2*D", {"[[state]] `x2`: key `rate`", "2e+308"}}));
}

TEST(HostileNumbers, LawCoefficientBeyondDouble) {
    // The model's numbers fit (1e200, 1e-250); the linearizing law divides
    // the drift by the input's gain: 1e450.
    const std::string spec = chain("a = 1", "1e200*x1 + 1e-250*u", kLinearizing);
    EXPECT_TRUE(refused({spec, "[[controller]]", {"[[controller]] `fl` (method io_linearization)", "its mode", "beyond"}}));
    // With the gain a folded parameter, folding it is the cause: its line.
    const std::string folded = chain("m = { value = 1e-150, fold = true }", "1e200*x1 + m*1e-100*u", kLinearizing);
    EXPECT_TRUE(refused({folded, "m = {", {"parameter `m`", "[[controller]] `fl`", "beyond"}}));
}

TEST(HostileNumbers, SubnormalNumberOfAController) {
    const std::string spec = chain("a = 1", "x1 + u", replaced(kLinearizing, "[[-4, -5]]", "[[-4, -1e-320]]"));
    EXPECT_TRUE(refused({spec, "poles", {"the number -1e-320 of a [[controller]]", "below double's normal range"}}));
}

TEST(HostileNumbers, NumbersInsideTheRangeAreGenerated) {
    // The neighbours: folded values at the ends of the range that stay inside it.
    const ScratchDir dir;
    const std::string spec =
        chain("m = { value = 1e-300, fold = true }\nn = { value = 1e300, fold = true }", "m*x1 + n*x2*1e-10 + u", kLinearizing);
    const RunResult run = run_ctrlgen({"generate", dir.write("ok.toml", spec), "-o", dir.file("out")});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    const std::string model = test::file_bytes(dir.file("out/hostile/model.hpp"));
    EXPECT_NE(model.find("Scalar(1e-300)"), std::string::npos) << model;
    EXPECT_EQ(model.find("inf"), std::string::npos);
}

TEST(HostileNumbers, OneTestOfWhatADoubleHolds) {
    EXPECT_TRUE(outside_double(GiNaC::numeric(0)).empty());
    EXPECT_TRUE(outside_double(GiNaC::numeric(1, 3)).empty());
    const GiNaC::numeric ten(10);
    EXPECT_TRUE(outside_double(ten.power(308)).empty());
    EXPECT_FALSE(outside_double(ten.power(309)).empty());
    EXPECT_TRUE(outside_double(ten.power(-307)).empty());
    EXPECT_FALSE(outside_double(ten.power(-308) / 5).empty());  // 2e-309: subnormal
    EXPECT_FALSE(outside_double(ten.power(-400)).empty());      // 0 in double
    EXPECT_EQ(number_text(ten.power(320)), "1e+320");
    EXPECT_EQ(number_text(-ten.power(-330) * 25 / 10), "-2.5e-330");
    // The largest beyond the range is reported, whatever GiNaC's term order.
    GiNaC::realsymbol x("x"), y("y");
    const GiNaC::ex e = ten.power(400) * x + ten.power(500) * y + ten.power(-400);
    ASSERT_TRUE(number_outside_double(e));
    EXPECT_EQ(*number_outside_double(e), ten.power(500));
}

TEST(HostileNumbers, PrinterTakesNoRewriteThatLeavesTheRange) {
    // 1e300 (x + 1e10 y) sin(y): moving the coefficient into the sum (the
    // printer's coefficient_into_sum) would print Scalar(1e+310), inf. The
    // C++ keeps every number a double; printed_form() keeps the value.
    GiNaC::realsymbol x("x"), y("y");
    const GiNaC::numeric ten(10);
    const GiNaC::ex e = ten.power(300) * (x + ten.power(10) * y) * sin(y);
    ASSERT_FALSE(number_outside_double(e));
    ExpressionGraph graph({{"x", "x[0]"}, {"y", "x[1]"}});
    const int root = graph.add(e);
    CppBlock block(graph, "    ");
    block.plan({root});
    const std::string text = block.expression(root);
    const std::string code = block.take_lines() + text;
    EXPECT_EQ(code.find("inf"), std::string::npos) << code;
    EXPECT_NE(code.find("Scalar(1e+300)"), std::string::npos) << code;
    const GiNaC::ex printed = printed_form(e, {});
    EXPECT_FALSE(number_outside_double(printed)) << printed;
    const GiNaC::lst at{x == GiNaC::numeric(3, 7), y == GiNaC::numeric(-2, 9)};
    EXPECT_TRUE((printed.subs(at) - e.subs(at)).evalf().is_zero() ||
                abs(GiNaC::ex_to<GiNaC::numeric>((printed.subs(at) / e.subs(at) - 1).evalf())) < GiNaC::numeric(1, 1000000000))
        << printed;
}

// --- Design constants that a method divides by ------------------------------

TEST(HostileDesign, ZeroMassAtTheVoltageBearingsDesignPoint) {
    // Was: "internal error: power::eval(): division by zero", no line, in analyze, generate and eval.
    const std::string spec =
        replaced(spec_text("amb_voltage1.toml"), "method = \"output_feedback_backstepping\"\n",
                 "method = \"output_feedback_backstepping\"\ndesign = { M = 0 }\n");
    const Refusal r{spec, "design = {", {"[[controller]] `backstepping`: key `design`", "`1/M` is undefined", "`M` = 0"}};
    EXPECT_TRUE(refused(r, "generate"));
    // analyze and eval show the plant and list the refused controller with the same message.
    const ScratchDir dir;
    const std::string path = dir.write("v.toml", spec);
    const std::string message = path + ":" + std::to_string(line_of(spec, "design = {")) + ": [[controller]] `backstepping`: key `design`";
    for (const std::vector<std::string>& args : {std::vector<std::string>{"analyze", path},
                                                 std::vector<std::string>{"eval", path, "--at", "x1=0.0001"}}) {
        const RunResult run = run_ctrlgen(args);
        EXPECT_EQ(run.exit_code, 0) << args[0] << ": " << run.err;
        EXPECT_EQ(run.err.find("internal error"), std::string::npos) << run.err;
        EXPECT_NE((run.out + run.err).find(message), std::string::npos) << args[0] << ":\n" << run.out << run.err;
    }
}

TEST(HostileDesign, EveryDesignPointThatBreaksTheRotorModel) {
    const std::string voltage4 = spec_text("amb_voltage4.toml");
    struct Case {
        std::string parameter, says;
    };
    for (const Case& c : std::vector<Case>{{"m", "`1/m` is undefined"},
                                           {"J_r", "`1/J_r` is undefined"},
                                           {"k", "`1/k` is undefined"},
                                           {"l", "do not determine the rotor's forces"}}) {
        const std::string spec = replaced(voltage4, "design = { omega = 600 }", "design = { " + c.parameter + " = 0 }");
        EXPECT_TRUE(refused({spec, "design = {", {"[[controller]] `backstepping_spinning`: key `design`", c.says}})) << c.parameter;
    }
}

// Every method's keys that it divides by, at 0 (and the neighbours of 0 the
// methods refuse): each a refusal at the key's line that names the key.
TEST(HostileDesign, ZeroKeysOfEveryMethod) {
    struct Case {
        std::string spec, from, to, at, key;  // `at`: the line the refusal names, after the change
    };
    const std::string adaptive = "name        = \"adaptive\"\nmethod      = \"adaptive_output_backstepping\"\n";
    const std::vector<Case> cases = {
        {"amb_voltage1.toml", "c      = 20", "c      = 0", "c      = 0", "key `c`"},
        {"amb_voltage1.toml", "denominator = [1, 400, 6e4]", "denominator = [0, 400, 6e4]", "K      = { numerator = [-4.312e7",
         "key `loops.K.denominator`"},
        {"levitated_ball.toml", "epsilon = 0.01", "epsilon = 0", "epsilon = 0", "key `singular_band.epsilon`"},
        {"levitated_ball.toml", "[[-20, -25, -30]]", "[[-20, 0, -30]]", "poles    =", "key `poles`"},
        {"amb_switching_axis.toml", adaptive + "k           = 50", adaptive + "k           = 0", "k           = 0", "key `k`"},
        {"amb_switching_axis.toml", adaptive + "k           = 50\nc           = [20, 40]",
         adaptive + "k           = 50\nc           = [0, 40]", "c           = [0, 40]", "key `c`"},
        {"amb_switching_axis.toml", "input_limit = 4\nestimate_range = [0.5, 2]\ntracking", "input_limit = 0\nestimate_range = [0.5, 2]\ntracking",
         "input_limit = 0", "key `input_limit`"},
        {"amb_switching_axis.toml", "bias          = 0.5", "bias          = 0", "bias          = 0", "key `bias`"},
        {"amb_switching_axis.toml", "bandwidth     = 60", "bandwidth     = 0", "bandwidth     = 0", "key `bandwidth`"},
        {"amb_switching_axis.toml", "bandwidth     = 60", "bandwidth     = 60\nfilter        = 0", "filter        = 0", "key `filter`"},
        {"amb_switching_axis.toml", "bandwidth     = 60", "gains         = [1, 1, 1]\nfilter        = 0", "filter        = 0", "key `filter`"},
        {"amb_liftoff4.toml", "hysteresis = 2", "hysteresis = 0", "hysteresis = 0", "key `hysteresis`"},
    };
    for (const Case& c : cases)
        EXPECT_TRUE(refused({replaced(spec_text(c.spec), c.from, c.to), c.at, {c.key}})) << c.spec << ": " << c.to;
}

// --- Names too long for a file ------------------------------------------------

std::string named(const std::string& controller, const std::string& model = "hostile") {
    std::string spec = chain("a = 1", "x1 + u", replaced(kLinearizing, "name = \"fl\"", "name = \"" + controller + "\""));
    return replaced(spec, "name = \"hostile\"", "name = \"" + model + "\"");
}

TEST(HostileNames, TheLongestControllerNameIsWritten) {
    const size_t longest = kMaxFileName - (staged_file_name(".hpp", std::string(kMaxProcessIdDigits, '9')).size());
    EXPECT_EQ(longest, 227u);
    const ScratchDir dir;
    const std::string name(longest, 'c');
    const RunResult run = run_ctrlgen({"generate", dir.write("ok.toml", named(name)), "-o", dir.file("out")});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_TRUE(std::filesystem::exists(dir.file("out/hostile/" + name + ".hpp")));
}

TEST(HostileNames, AControllerNameOneLongerIsRefused) {
    for (const size_t length : {228, 233, 300}) {
        const std::string spec = named(std::string(length, 'c'));
        const Refusal r{spec, "name = \"ccc", {"[[controller]] name", "is " + std::to_string(length) + " characters long", "at most 227"}};
        EXPECT_TRUE(refused(r, "generate")) << length;
        EXPECT_TRUE(refused(r, "analyze")) << length;  // the reader refuses it, before any file
    }
}

TEST(HostileNames, TheLongestModelNameIsWritten) {
    const ScratchDir dir;
    const std::string name(kMaxFileName, 'm');
    const RunResult run = run_ctrlgen({"generate", dir.write("ok.toml", named("fl", name)), "-o", dir.file("out")});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_TRUE(std::filesystem::exists(dir.file("out/" + name + "/fl.hpp")));
    EXPECT_TRUE(std::filesystem::exists(dir.file("out/" + name + "/derivation.md")));
}

TEST(HostileNames, AModelNameOneLongerIsRefused) {
    for (const size_t length : {256, 5000}) {
        const std::string spec = named("fl", std::string(length, 'm'));
        EXPECT_TRUE(refused({spec, "name = \"mmm", {"key `name`: model name", "is " + std::to_string(length) + " characters long",
                                                     "at most 255"}}, "analyze"))
            << length;
        EXPECT_TRUE(refused({spec, "name = \"mmm", {"at most 255"}}, "generate")) << length;
    }
}

TEST(HostileNames, LongNamesThatNameNoFileAreGenerated) {
    // A state and a parameter of 300 characters: C++ identifiers, no file.
    const std::string state(300, 's'), parameter(300, 'p');
    std::string spec = named("fl");
    spec = replaced(spec, "a = 1", parameter + " = 2");
    spec = replaced(spec, "rate = \"x1 + u\"", "rate = \"" + parameter + "*x1 + " + state + " + u\"");
    spec = replaced(spec, "[[input]]", "[[state]]\nname = \"" + state + "\"\nrate = \"-" + state + "\"\n[[input]]");
    const ScratchDir dir;
    const RunResult run = run_ctrlgen({"generate", dir.write("ok.toml", spec), "-o", dir.file("out")});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(test::file_bytes(dir.file("out/hostile/model.hpp")).find(state), std::string::npos);
}

}  // namespace
