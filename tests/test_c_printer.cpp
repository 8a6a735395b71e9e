// The C99 printer (generator/print/c_printer.hpp) on modules built by hand:
// the printed .h/.c pairs compile as C99 under -Wall -Wextra -Wpedantic
// -Wconversion -Werror, for the host and a Cortex-M4F, and, run, compute
// what the program says: the same formulas written here in C++ in the same
// order of operations, bit for bit, in double and in float.
#include "ctrlgen/runtime.hpp"
#include "lower/program.hpp"
#include "print/c_names.hpp"
#include "print/c_printer.hpp"
#include "symbolic/calculus.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace ctrlgen::lower;
namespace fs = std::filesystem;

// ---------------------------------------------------------------- building programs

struct Builder {
    ExprPool& pool;
    ExprId num(double v) { return pool.number(GiNaC::numeric(v)); }
    ExprId num(int v) { return pool.number(GiNaC::numeric(v)); }
    ExprId at(std::string root, std::string field = {}, std::vector<int> index = {}) {
        return pool.read(Place{std::move(root), std::move(field), std::move(index)});
    }
    ExprId sum(std::vector<ExprId> args, std::vector<bool> negated) {
        Expr e;
        e.kind = Expr::Kind::sum;
        e.args = std::move(args);
        e.negated = std::move(negated);
        return pool.add(std::move(e));
    }
    ExprId product(bool negative, std::vector<ExprId> args, std::vector<ExprId> denominator = {}, bool grouped = false) {
        Expr e;
        e.kind = Expr::Kind::product;
        e.negative = negative;
        e.args = std::move(args);
        e.denominator = std::move(denominator);
        e.grouped = grouped;
        return pool.add(std::move(e));
    }
    ExprId pi() {
        Expr e;
        e.kind = Expr::Kind::constant;
        e.name = "pi";
        return pool.add(std::move(e));
    }
    ExprId mode_index(Place p) {
        Expr e;
        e.kind = Expr::Kind::mode_index;
        e.place = std::move(p);
        return pool.add(std::move(e));
    }
};

Field scalar_field(std::string name, std::optional<ExprId> initial, std::string doc) {
    return {std::move(name), Type::scalar(), initial, std::move(doc)};
}

// The model `toy`: Params {m = 2, k = 0.1}, drift(p, x) = (x[1], -k x[0] / m),
// and energy(p, x) = d0 d0 + d1 d1 pi of d = drift(p, x) (an array result
// into a local).
Module toy_model() {
    Module m;
    m.model = "toy";
    m.spec_identity = "toy.toml (a test)";
    m.banner = {"A toy plant"};
    Builder b{m.expressions};
    m.constants.push_back({"", "kStates", Type::integer(), "2", "states of the plant"});
    m.enumerations.push_back({"", "state", {"x1", "x2"}, {"position [m]", "velocity [m/s]"}, {"the states"}});
    m.records.push_back({"Params", {scalar_field("m", b.num(2), "mass [kg]"), scalar_field("k", b.num(0.1), "stiffness")},
                         {"Model parameters"}, true});
    Function drift;
    drift.name = "drift";
    drift.result = Type::vector(2, "kStates");
    drift.result_name = "out";
    drift.arguments = {{"p", Type::record("Params")}, {"x", Type::vector(2, "kStates")}};
    drift.body = {Statement::assign({"out", "", {0}}, b.at("x", "", {1})),
                  Statement::assign({"out", "", {1}}, b.product(true, {b.at("p", "k"), b.at("x", "", {0})}, {b.at("p", "m")})),
                  Statement::ret_named("out")};
    drift.doc = "f(x): the drift.";
    Function energy;
    energy.name = "energy";
    energy.result = Type::scalar();
    energy.arguments = {{"p", Type::record("Params")}, {"x", Type::vector(2)}};
    energy.body = {Statement::declare(Type::vector(2), "d", m.expressions.invoke("drift", {b.at("p"), b.at("x")})),
                   Statement::ret(b.sum({b.product(false, {b.at("d", "", {0}), b.at("d", "", {0})}),
                                         b.product(false, {b.at("d", "", {1}), b.at("d", "", {1}), b.pi()})},
                                        {false, false}))};
    m.functions = {drift, energy};
    return m;
}

// The law `ctl` of `toy`, in the shape of a generated law: Gains with
// defaults, an Output and a Control with the Mode, a Memory, evaluate() with
// the fault test and saturation, a coefficients variant, and step() writing
// the Memory through a pointer.
Module toy_law() {
    Module m;
    m.model = "toy";
    m.law = "ctl";
    m.spec_identity = "toy.toml (a test)";
    m.banner = {"A toy plant"};
    Builder b{m.expressions};
    m.constants.push_back({"", "design_m", Type::scalar(), "2", "m at design time"});
    m.enumerations.push_back({"Mode", "", {"regular", "regular_saturated", "fault"}, {}, {"the law's modes"}});
    m.records.push_back({"Gains",
                         {scalar_field("g", b.num(3), "gain"), scalar_field("low", b.num(-1), "lowest u"),
                          scalar_field("high", b.num(1), "highest u")},
                         {"Gains"}, true});
    m.records.push_back({"Output", {{"u", Type::vector(1), {}, "inputs"}, {"mode", Type::mode(), {}, ""}, scalar_field("s", {}, "s")},
                         {"Output"}, true});
    m.records.push_back({"Control", {{"u", Type::vector(1), {}, "inputs"}, {"mode", Type::mode(), {}, ""}}, {"Control"}, true});
    m.records.push_back({"Memory",
                         {scalar_field("z", b.num(0), "integral"), {"mode", Type::mode(), m.expressions.mode_value("regular"), "last mode"},
                          {"hold_Ad", Type::matrix(2, 2), {}, "Ad"}, {"hold_Bd", Type::matrix(2, 1), {}, "Bd"}},
                         {"Memory"}, true});
    Function evaluate;
    evaluate.name = "evaluate";
    evaluate.result = Type::record("Output");
    evaluate.result_name = "out";
    evaluate.arguments = {{"p", Type::record("Params")}, {"c", Type::record("Gains")}, {"y", Type::vector(2)},
                          {"memory", Type::record("Memory")}};
    const ExprId s = b.sum({b.at("y", "", {0}), b.product(false, {b.at("y", "", {1}), b.at("t0")}, {b.at("p", "k"), b.at("c", "g")}, true),
                            b.product(false, {b.num(0.5), b.mode_index({"memory", "mode"})})},
                           {false, true, false});
    const ExprId root = m.expressions.call("sqrt", {b.sum({m.expressions.call("abs", {b.at("s")}), b.at("design_m")}, {false, false})});
    const ExprId u = b.sum({b.product(true, {b.at("c", "g"), b.at("r")}), b.product(false, {b.num(0.1), m.expressions.call("sign", {b.at("s")})})},
                           {false, false});
    const ExprId limited = m.expressions.call("limit", {b.at("out", "u", {0}), b.at("c", "low"), b.at("c", "high")});
    const ExprId finite = m.expressions.call("all_finite", {b.at("out", "u"), b.at("y", "", {0}), b.at("y", "", {1})});
    evaluate.body = {Statement::declare(Type::scalar(), "t0", b.product(false, {b.at("p", "m"), b.at("p", "m")})),
                     Statement::declare(Type::scalar(), "s", s),
                     Statement::assign({"out", "s"}, b.at("s")),
                     Statement::declare(Type::scalar(), "r", root),
                     Statement::comment("regular: the one mode"),
                     Statement::assign({"out", "mode"}, m.expressions.mode_value("regular")),
                     Statement::assign({"out", "u", {0}}, u),
                     Statement::if_then(limited, {Statement::assign({"out", "mode"}, m.expressions.mode_value("regular_saturated"))}),
                     Statement::if_then(m.expressions.negation(finite), {Statement::call("fault", {b.at("out")}), Statement::ret_named("out")}),
                     Statement::ret_named("out")};
    evaluate.doc = "The law at y.";
    Function ratio;  // the coefficients variant: `_k` in its name
    ratio.name = "ratio";
    ratio.variant = "coefficients";
    ratio.result = Type::scalar();
    ratio.arguments = {{"p", Type::record("Params")}, {"c", Type::record("Gains")}, {"unused", Type::scalar(), false, false}};
    ratio.body = {Statement::ret(b.product(false, {b.at("p", "k")}, {b.at("c", "g")}))};
    Function step;
    step.name = "step";
    step.result = Type::record("Control");
    step.result_name = "out";
    step.arguments = {{"p", Type::record("Params")}, {"c", Type::record("Gains")}, {"y", Type::vector(2)},
                      {"memory", Type::record("Memory"), true}, {"dt", Type::scalar()}};
    step.body = {Statement::declare(Type::record("Output"), "o",
                                    m.expressions.invoke("evaluate", {b.at("p"), b.at("c"), b.at("y"), b.at("memory")})),
                 Statement::assign({"out", "u", {0}}, b.at("o", "u", {0})),
                 Statement::assign({"out", "mode"}, b.at("o", "mode")),
                 Statement::assign({"memory", "z"}, b.sum({b.at("memory", "z"), b.product(false, {b.at("dt"), b.at("o", "s")})}, {false, false})),
                 Statement::assign({"memory", "mode"}, b.at("o", "mode")),
                 Statement::ret_named("out")};
    // prepare(memory, dt): the exact discretisation of z' = A z + B w, A and B
    // locals set entry by entry, and an if/else on dt.
    Function prepare;
    prepare.name = "prepare";
    prepare.result = Type::none();
    prepare.arguments = {{"memory", Type::record("Memory"), true}, {"dt", Type::scalar()}};
    Statement positive = Statement::if_then(m.expressions.relation(">", b.at("dt"), b.num(0)),
                                            {Statement::call("zero_order_hold", {b.at("A"), b.at("B"), b.at("dt"), b.at("memory", "hold_Ad"),
                                                                                 b.at("memory", "hold_Bd")})},
                                            "a step forward");
    positive.else_block = {Statement::assign({"memory", "hold_Ad", {0, 0}}, b.num(1)), Statement::assign({"memory", "hold_Ad", {1, 1}}, b.num(1))};
    Statement a_matrix = Statement::declare(Type::matrix(2, 2), "A", b.num(0));
    a_matrix.value.reset();
    Statement b_matrix = Statement::declare(Type::matrix(2, 1), "B", b.num(0));
    b_matrix.value.reset();
    prepare.body = {a_matrix, b_matrix,
                    Statement::assign({"A", "", {0, 1}}, b.num(256)), Statement::assign({"A", "", {1, 0}}, b.num(-234.375)),
                    Statement::assign({"A", "", {1, 1}}, b.num(-400)), Statement::assign({"B", "", {1, 0}}, b.num(2048)),
                    positive};
    m.functions = {evaluate, ratio, step, prepare};
    return m;
}

// ---------------------------------------------------------------- the same in C++

template <typename S>
struct Expected {
    S u, s;
    int mode;
};

template <typename S>
Expected<S> expected_evaluate(S y0, S y1, int previous_mode) {
    const S m = S(2), k = S(0.1), g = S(3), low = S(-1), high = S(1);
    const S t0 = m * m;
    const S s = y0 - y1 * t0 / (k * g) + S(0.5) * static_cast<S>(previous_mode);
    const S r = std::sqrt(std::abs(s) + static_cast<S>(2.0));
    const S sign = s > S(0) ? S(1) : (s < S(0) ? S(-1) : S(0));
    S u = -g * r + S(0.1) * sign;
    int mode = 0;
    if (u < low) u = low, mode = 1;
    else if (u > high) u = high, mode = 1;
    if (!(std::isfinite(u) && std::isfinite(y0) && std::isfinite(y1))) u = S(0), mode = 2;
    return {u, s, mode};
}

template <typename S>
S expected_energy(S x0, S x1) {
    const S d0 = x1, d1 = -S(0.1) * x0 / S(2);
    return d0 * d0 + d1 * d1 * static_cast<S>(3.14159265358979323846);
}

// ---------------------------------------------------------------- compiling and running

std::string run(const std::string& command) {
    std::string out;
    FILE* pipe = popen((command + " 2>&1").c_str(), "r");
    if (!pipe) return "cannot run " + command;
    char buffer[4096];
    while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
    const int status = pclose(pipe);
    return status == 0 ? out : "FAILED (" + std::to_string(status) + "): " + command + "\n" + out;
}

void write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

const char* kStrict = "-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Werror";

// Each printed file, written under dir/toy/.
fs::path print_toy(const std::string& name) {
    const fs::path dir = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / name / "toy";
    fs::create_directories(dir);
    const Module model = toy_model();
    for (const Module& m : {model, toy_law()})
        for (const auto& [file, text] : ctrlgen::print::print_c(m, m.law.empty() ? nullptr : &model)) write(dir / file, text);
    return dir;
}

// A driver printing, for y0 y1 previous-mode on the command line, evaluate's
// u, s and mode and energy(y) in hexadecimal floating point, double then float.
const char* kDriver = R"(#include <stdio.h>
#include <stdlib.h>
#include "ctl.h"
int main(int argc, char **argv) {
    const double y[2] = {strtod(argv[1], NULL), strtod(argv[2], NULL)};
    const float yf[2] = {strtof(argv[1], NULL), strtof(argv[2], NULL)};
    const toy_Params_d p = toy_Params_defaults_d();
    const toy_Params_f pf = toy_Params_defaults_f();
    const toy_ctl_Gains_d c = toy_ctl_Gains_defaults_d();
    const toy_ctl_Gains_f cf = toy_ctl_Gains_defaults_f();
    toy_ctl_Memory_d memory = toy_ctl_Memory_defaults_d();
    toy_ctl_Memory_f memory_f = toy_ctl_Memory_defaults_f();
    toy_ctl_Output_d out;
    toy_ctl_Output_f out_f;
    toy_ctl_Control_d control;
    (void)argc;
    memory.mode = (toy_ctl_Mode)atoi(argv[3]);
    memory_f.mode = memory.mode;
    out = toy_ctl_evaluate_d(&p, &c, y, &memory);
    out_f = toy_ctl_evaluate_f(&pf, &cf, yf, &memory_f);
    printf("%a %a %d %a\n", out.u[0], out.s, (int)out.mode, toy_energy_d(&p, y));
    printf("%a %a %d %a\n", (double)out_f.u[0], (double)out_f.s, (int)out_f.mode, (double)toy_energy_f(&pf, yf));
    control = toy_ctl_step_d(&p, &c, y, &memory, 0.5);
    printf("%a %d %a %d %a\n", control.u[0], (int)control.mode, memory.z, (int)memory.mode, toy_ctl_ratio_k_d(&p, &c, 1.0));
    toy_ctl_prepare_d(&memory, 5e-5);
    toy_ctl_prepare_f(&memory_f, 5e-5f);
    printf("%a %a %a %a %a %a\n", memory.hold_Ad[0], memory.hold_Ad[1], memory.hold_Ad[2], memory.hold_Ad[3], memory.hold_Bd[0], memory.hold_Bd[1]);
    printf("%a %a %a %a %a %a\n", (double)memory_f.hold_Ad[0], (double)memory_f.hold_Ad[1], (double)memory_f.hold_Ad[2],
           (double)memory_f.hold_Ad[3], (double)memory_f.hold_Bd[0], (double)memory_f.hold_Bd[1]);
    return 0;
}
)";

TEST(CPrinter, PrintsAHeaderAndASourcePerModule) {
    const auto model = ctrlgen::print::print_c(toy_model());
    const Module model_module = toy_model();
    const auto law = ctrlgen::print::print_c(toy_law(), &model_module);
    ASSERT_EQ(model.size(), 2u);
    EXPECT_EQ(model[0].first, "model.h");
    EXPECT_EQ(model[1].first, "model.c");
    EXPECT_EQ(law[0].first, "ctl.h");
    EXPECT_EQ(law[1].first, "ctl.c");
    // Prototypes broken after a comma join with one space.
    std::string h = law[0].second;
    for (size_t at; (at = h.find(",\n        ")) != std::string::npos;) h.replace(at, 10, ", ");
    // Prefixes, suffixes, pointers to const records, float math, f literals.
    EXPECT_NE(h.find("toy_ctl_Output_d toy_ctl_evaluate_d(const toy_Params_d *p, const toy_ctl_Gains_d *c, const double y[2], "
                     "const toy_ctl_Memory_d *memory)"), std::string::npos) << h;
    EXPECT_NE(h.find("toy_ctl_Control_f toy_ctl_step_f(const toy_Params_f *p, const toy_ctl_Gains_f *c, const float y[2], "
                     "toy_ctl_Memory_f *memory, float dt)"), std::string::npos) << h;
    EXPECT_NE(h.find("double toy_ctl_ratio_k_d("), std::string::npos);
    EXPECT_NE(h.find("toy_ctl_mode_regular_saturated = 1"), std::string::npos);
    EXPECT_NE(h.find("#define toy_ctl_design_m (2.0)"), std::string::npos);
    EXPECT_NE(model[0].second.find("enum { toy_kStates = 2 };"), std::string::npos);
    EXPECT_NE(model[0].second.find("void toy_drift_d(const toy_Params_d *p, const double x[toy_kStates], double out[toy_kStates])"), std::string::npos);
    const std::string& c = law[1].second;
    EXPECT_NE(c.find("sqrtf(fabsf(s) + (float)toy_ctl_design_m)"), std::string::npos) << c;
    EXPECT_NE(c.find("ctrlgen_limit_f(&out.u[0], c->low, c->high)"), std::string::npos) << c;
    EXPECT_NE(c.find("ctrlgen_all_finite_d(out.u, 1, (y[0] - y[0]) + (y[1] - y[1]))"), std::string::npos) << c;
    EXPECT_NE(c.find("0.1f*ctrlgen_sign_f(s)"), std::string::npos) << c;
    // fault(out): the C++ template, a helper per record and scalar type.
    EXPECT_NE(c.find("static void toy_ctl_fault_Output_d(toy_ctl_Output_d *out)"), std::string::npos) << c;
    EXPECT_NE(c.find("toy_ctl_fault_Output_d(&out);"), std::string::npos) << c;
    EXPECT_NE(c.find("y[1]*t0/(p->k*c->g)"), std::string::npos) << c;
    EXPECT_EQ(c.find("Scalar"), std::string::npos);
    EXPECT_EQ(c.find("std::"), std::string::npos);
}

TEST(CPrinter, PrintedCCompilesWarningFreeForHostAndCortexM4) {
    const fs::path dir = print_toy("c_printer_compile");
    const std::string include = " -I" + std::string(CTRLGEN_SOURCE_DIR) + "/runtime -I" + dir.string();
    for (const char* file : {"model.c", "ctl.c"}) {
        const std::string source = (dir / file).string();
        EXPECT_EQ(run(std::string("gcc ") + kStrict + " -O2" + include + " -c " + source + " -o " + source + ".o"), "");
        if (std::system("command -v arm-none-eabi-gcc > /dev/null") == 0)
            EXPECT_EQ(run(std::string("arm-none-eabi-gcc ") + kStrict +
                          " -O2 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb" + include + " -c " + source +
                          " -o " + source + ".arm.o"), "");
    }
}

template <typename S>
S parse(const std::string& word) {
    return static_cast<S>(std::strtod(word.c_str(), nullptr));
}

template <typename S>
bool same_bits(S a, S b) {
    return std::memcmp(&a, &b, sizeof(S)) == 0;
}

template <typename S>
void expect_hold(std::istream& lines) {
    ctrlgen::Matrix<S, 2, 2> A, Ad;
    ctrlgen::Matrix<S, 2, 1> B, Bd;
    A(0, 1) = S(256), A(1, 0) = S(-234.375), A(1, 1) = S(-400), B(1, 0) = S(2048);
    ctrlgen::zero_order_hold(A, B, static_cast<S>(5e-5), Ad, Bd);
    const S expected[6] = {Ad(0, 0), Ad(0, 1), Ad(1, 0), Ad(1, 1), Bd(0, 0), Bd(1, 0)};
    for (const S e : expected) {
        std::string word;
        lines >> word;
        EXPECT_TRUE(same_bits(parse<S>(word), e)) << word << " vs " << e;
    }
}

TEST(CPrinter, PrintedCComputesWhatTheProgramSays) {
    const fs::path dir = print_toy("c_printer_run");
    write(dir / "driver.c", kDriver);
    const std::string include = " -I" + std::string(CTRLGEN_SOURCE_DIR) + "/runtime -I" + dir.string();
    const std::string exe = (dir / "driver").string();
    ASSERT_EQ(run(std::string("gcc ") + kStrict + " -O2" + include + " " + (dir / "driver.c").string() + " " +
                  (dir / "ctl.c").string() + " " + (dir / "model.c").string() + " -lm -o " + exe), "");
    // Saturated low, inside, saturated high, a fault (NaN), and each previous mode.
    const std::vector<std::vector<std::string>> inputs = {
        {"0.3", "0.01", "0"}, {"0.25", "-0.125", "1"}, {"-3.7", "0.2", "2"}, {"1e-3", "2e-4", "0"}, {"nan", "0.1", "0"}, {"5", "-0.3", "1"}};
    for (const auto& in : inputs) {
        std::istringstream lines(run(exe + " " + in[0] + " " + in[1] + " " + in[2]));
        std::string u, s, mode, energy;
        const int previous = std::atoi(in[2].c_str());
        {
            lines >> u >> s >> mode >> energy;
            const double y0 = std::strtod(in[0].c_str(), nullptr), y1 = std::strtod(in[1].c_str(), nullptr);
            const Expected<double> e = expected_evaluate<double>(y0, y1, previous);
            EXPECT_TRUE(same_bits(parse<double>(u), e.u)) << in[0] << ": " << u << " vs " << e.u;
            EXPECT_TRUE(same_bits(parse<double>(s), e.s) || (std::isnan(e.s) && std::isnan(parse<double>(s))));
            EXPECT_EQ(std::atoi(mode.c_str()), e.mode) << in[0];
            const double en = expected_energy<double>(y0, y1);
            EXPECT_TRUE(same_bits(parse<double>(energy), en) || std::isnan(en)) << energy << " vs " << en;
        }
        {
            lines >> u >> s >> mode >> energy;
            const float y0 = std::strtof(in[0].c_str(), nullptr), y1 = std::strtof(in[1].c_str(), nullptr);
            const Expected<float> e = expected_evaluate<float>(y0, y1, previous);
            EXPECT_TRUE(same_bits(parse<float>(u), e.u)) << in[0] << ": " << u << " vs " << e.u;
            EXPECT_TRUE(same_bits(parse<float>(s), e.s) || (std::isnan(e.s) && std::isnan(parse<float>(s))));
            EXPECT_EQ(std::atoi(mode.c_str()), e.mode);
            const float en = expected_energy<float>(y0, y1);
            EXPECT_TRUE(same_bits(parse<float>(energy), en) || std::isnan(en)) << energy << " vs " << en;
        }
        std::string step_u, step_mode, z, memory_mode, ratio;
        lines >> step_u >> step_mode >> z >> memory_mode >> ratio;
        const Expected<double> e = expected_evaluate<double>(std::strtod(in[0].c_str(), nullptr), std::strtod(in[1].c_str(), nullptr), previous);
        EXPECT_TRUE(same_bits(parse<double>(step_u), e.u));
        EXPECT_EQ(std::atoi(memory_mode.c_str()), e.mode);
        EXPECT_TRUE(same_bits(parse<double>(z), 0.0 + 0.5 * e.s) || std::isnan(e.s));
        EXPECT_TRUE(same_bits(parse<double>(ratio), 0.1 / 3.0));
        // prepare(): the runtime's zero_order_hold of the C++ kernel, double and float.
        expect_hold<double>(lines);
        expect_hold<float>(lines);
    }
}

// A literal reads back, as C reads it (strtod, strtof), as the C++
// Scalar(double literal) converts: the double nearest the number, then the
// float nearest that double. Random doubles of every magnitude float holds,
// integers, and rationals that are no double.
TEST(CPrinter, LiteralsRoundAsTheCppScalarConversion) {
    std::mt19937_64 rng(3);
    for (int trial = 0; trial < 20000; ++trial) {
        const double mantissa = std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
        const double v = std::ldexp(mantissa, std::uniform_int_distribution<int>(-120, 120)(rng));
        const GiNaC::numeric n = trial % 10 == 0 ? GiNaC::numeric(static_cast<long>(trial) * 7919 - 3000000)
                                                 : (trial % 10 == 1 ? GiNaC::numeric(trial + 1, 3 * trial + 7)
                                                                    : GiNaC::numeric(v));
        const double nearest = ctrlgen::double_of(n);
        const std::string d = ctrlgen::print::c::literal(n, ctrlgen::print::c::double_scalar());
        const std::string f = ctrlgen::print::c::literal(n, ctrlgen::print::c::float_scalar());
        ASSERT_TRUE(same_bits(std::strtod(d.c_str(), nullptr), nearest)) << d;
        ASSERT_EQ(f.back(), 'f') << f;
        ASSERT_TRUE(same_bits(std::strtof(f.c_str(), nullptr), static_cast<float>(nearest))) << f;
        ASSERT_NE(d.find_first_of(".e"), std::string::npos) << d;  // a floating literal, never an int
    }
}

}  // namespace
