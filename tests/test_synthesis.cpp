// synthesis/: the switched flat-output law (flat_linearization) on the
// fourth-order bearing: its modes agree with the paper's (32) and (36), it
// switches with hysteresis, and it rejects choices that are not flat outputs.
#include "spec/parse.hpp"
#include "support.hpp"
#include "synthesis/keys.hpp"
#include "symbolic/numeric_form.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <complex>
#include <tuple>
#include <vector>

#include <fstream>
#include <sstream>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::compiled;

namespace {

const Law& flat_law() {
    for (const Law& l : compiled("amb_selfsensing4.toml").laws)
        if (l.name == "flat") return l;
    throw std::runtime_error("no flat controller in amb_selfsensing4.toml");
}

size_t mode_index(const Law& law, const std::string& name) {
    for (size_t i = 0; i < law.modes.size(); ++i)
        if (law.modes[i].name == name) return i;
    throw std::runtime_error("no mode " + name);
}

// The law's mode at a state (x1 = 1e-4, x2 = 0) with the given fluxes, after `previous`.
std::string mode_at(double x3, double x4, const std::string& previous) {
    const Law& law = flat_law();
    const Model& m = compiled("amb_selfsensing4.toml").model;
    lst at = m.parameter_values();
    const double x[4] = {1e-4, 0, x3, x4};
    for (size_t i = 0; i < 4; ++i) at.append(m.states[i].symbol == x[i]);
    for (const LawParameter& p : law.parameters) at.append(p.symbol == p.value);
    at.append(law.previous_mode == static_cast<int>(mode_index(law, previous)));
    return law.modes[evaluate(law, at).mode].name;
}

std::string spec_with_controller(const std::string& controller) {
    std::ifstream in(ctrlgen::test::spec_path("amb_selfsensing4.toml"));
    std::stringstream text;
    text << in.rdbuf();
    std::string spec = text.str();
    return spec.substr(0, spec.find("[[controller]]")) + controller;
}

std::string error_of(const std::string& controller) {
    try {
        compile_model(parse_spec(spec_with_controller(controller), "flat.toml"));
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(FlatLinearization, ModesAreTheLawsOfThePaper) {
    const Law& law = flat_law();
    const Model& m = compiled("amb_selfsensing4.toml").model;
    ASSERT_EQ(law.modes.size(), 4u);
    EXPECT_TRUE(law.remembers_mode);
    auto sym = [&](const std::string& n) { return m.find(n)->symbol; };
    auto gain = [&](const std::string& n) {
        for (const LawParameter& p : law.parameters)
            if (p.name == n) return ex(p.symbol);
        throw std::runtime_error("no gain " + n);
    };
    const ex x1 = sym("x1"), x2 = sym("x2"), x3 = sym("x3"), x4 = sym("x4"), N = sym("N"), R = sym("R"), Ag = sym("Ag"),
             mu0 = sym("mu0"), s0 = sym("s0"), mass = sym("m");
    // (37): v1 = -(alpha^2 y'' + alpha^1 y' + alpha^0 y) with y = x1, v2 = -alpha_2^0 y2.
    const ex ddy = (pow(x3, 2) - pow(x4, 2)) / (Ag * mass * mu0);
    const ex v1 = -(gain("alpha_flat1_2") * ddy + gain("alpha_flat1_1") * x2 + gain("alpha_flat1_0") * x1);
    const ex c = Ag * N * mu0;
    // (32), flat outputs (x1, x3), with (37): mode a1.
    const ex v2_32 = -gain("alpha_flat2_0") * x3;
    const Mode& a1 = law.modes[mode_index(law, "a1")];
    EXPECT_TRUE(ctrlgen::test::same_expression(a1.outputs[0], 2 * R * (s0 - x1) * x3 / c + N * v2_32));
    EXPECT_TRUE(ctrlgen::test::same_expression(
        a1.outputs[1], 2 * R * (s0 + x1) * x4 / c - N * Ag * mass * mu0 * v1 / (2 * x4) + N * x3 * v2_32 / x4));
    // (36), flat outputs (x1, x4): mode a2.
    const ex v2_36 = -gain("alpha_flat2_0") * x4;
    const Mode& a2 = law.modes[mode_index(law, "a2")];
    EXPECT_TRUE(ctrlgen::test::same_expression(
        a2.outputs[0], 2 * R * (s0 - x1) * x3 / c + N * Ag * mass * mu0 * v1 / (2 * x3) + N * x4 * v2_36 / x3));
    EXPECT_TRUE(ctrlgen::test::same_expression(a2.outputs[1], 2 * R * (s0 + x1) * x4 / c + N * v2_36));
    // In a1's band the singular flux is held at epsilon where the law divides by it.
    const Mode& a1_band = law.modes[mode_index(law, "a1_band")];
    EXPECT_FALSE(a1_band.outputs[1].has(pow(x4, -1)));
    EXPECT_TRUE(ctrlgen::test::same_expression(a1_band.outputs[0], a1.outputs[0]));
}

// On its first call (previous_mode the initial mode, as `eval` evaluates it)
// the switched law starts with (x1, x3): |x3| = 2 |x4| is not more than
// hysteresis 2 times |x4|; with both fluxes below epsilon = 1e-7, its band
// (was Cli.EvalGivesFlatOutputsAndTheSwitchedLawsMode).
TEST(FlatLinearization, TheFirstCallsMode) {
    const std::string initial = flat_law().modes[flat_law().initial_mode].name;
    EXPECT_EQ(mode_at(2e-6, 1e-6, initial), "a1");
    EXPECT_EQ(mode_at(2e-8, 1e-8, initial), "a1_band");
}

TEST(FlatLinearization, SwitchesWithHysteresis) {
    // hysteresis = 2: the inactive alternative must be twice as far from its singular set.
    EXPECT_EQ(mode_at(1.5e-5, 1e-5, "a1"), "a1");  // |x3| = 1.5 |x4|: stay with (x1, x3), valid while x4 != 0
    EXPECT_EQ(mode_at(3e-5, 1e-5, "a1"), "a2");    // |x3| = 3 |x4|: switch to (x1, x4)
    EXPECT_EQ(mode_at(1e-5, 1.5e-5, "a2"), "a2");  // and back only past the same ratio
    EXPECT_EQ(mode_at(1e-5, 3e-5, "a2"), "a1");
    EXPECT_EQ(mode_at(1e-5, 1.5e-5, "a2_band"), "a2");
    EXPECT_EQ(mode_at(6e-8, 5e-8, "a1"), "a1_band");  // both fluxes below epsilon = 1e-7
    EXPECT_EQ(mode_at(6e-8, 5e-8, "a1_band"), "a1_band");
    EXPECT_EQ(mode_at(6e-7, 5e-7, "a1"), "a1");
}

TEST(FlatLinearization, HandsOverInsideTheBandWhenItsFluxHeadsIntoZero) {
    // At x1 = 1e-4, x2 = 0 with both fluxes tiny, the rotor must be pulled back
    // (negative force: coil 2, x4). (x1, x4)'s band law drives x3 towards zero
    // and (x1, x3)'s drives x4 away from it: from a2's band the law hands over
    // to a1; from a1's band it stays.
    const Law& law = flat_law();
    const Model& m = compiled("amb_selfsensing4.toml").model;
    lst at = m.parameter_values();
    const double x[4] = {1e-4, 0, 5e-8, 6e-8};
    for (size_t i = 0; i < 4; ++i) at.append(m.states[i].symbol == x[i]);
    for (const LawParameter& p : law.parameters) at.append(p.symbol == p.value);
    at.append(law.previous_mode == static_cast<int>(mode_index(law, "a2_band")));
    const LawValue v = evaluate(law, at);
    // signals: distance_a1, distance_a2, heading_a1, heading_a2
    ASSERT_EQ(v.signals.size(), 4u);
    EXPECT_GE(v.signals[2], 0.0) << "a1 drives x4 away from zero";
    EXPECT_LT(v.signals[3], 0.0) << "a2 drives x3 into zero";
    EXPECT_EQ(law.modes[v.mode].name, "a1_band");
    EXPECT_EQ(mode_at(5e-8, 6e-8, "a1_band"), "a1_band");
}

TEST(FlatLinearization, RejectsWhatIsNotFlat) {
    const std::string head = "[[controller]]\nname = \"f\"\nmethod = \"flat_linearization\"\n";
    const std::string band = "\n[controller.singular_band]\nepsilon = 1e-6\n";
    EXPECT_NE(error_of(head + "alternatives = [[\"x3\", \"x4\"]]\ngains = [[1], [1]]" + band)
                  .find("is not a set of flat outputs: the relative degrees sum to 2, not n = 4"),
              std::string::npos);
    EXPECT_NE(error_of(head + "alternatives = [[\"x1\", \"x3\"], [\"x1\", \"x4\"]]\ngains = [[9000, 24000, 2200], [0.1]]")
                  .find("needs a `singular_band`"),
              std::string::npos);
    EXPECT_NE(error_of(head + "alternatives = [[\"x1\"]]\ngains = [[1, 1, 1]]" + band).find("one per input"), std::string::npos);
    EXPECT_NE(error_of(head + "alternatives = [[\"x1\", \"x3\"], [\"x1\", \"x4\"]]\ngains = [[9000, 24000, 2200], [0.1]]\nhysteresis = 0.5" + band)
                  .find("must be at least 1"),
              std::string::npos);
}

TEST(FlatLinearization, ProposesTheAlternativesOfTheFlatnessAnalysis) {
    // Without `alternatives` the law switches between what the flatness
    // analysis finds, (x1, x3) and (x1, x4): the same law as the spec's.
    const std::string controller =
        "[[controller]]\nname = \"flat\"\nmethod = \"flat_linearization\"\ngains = [[9000, 24000, 2200], [0.1]]\n"
        "hysteresis = 2\n[controller.singular_band]\nepsilon = 1e-6\n";
    const Compiled proposed = compile_model(parse_spec(spec_with_controller(controller), "flat.toml"));
    const Law& law = proposed.laws.at(0);
    const Law& written = flat_law();
    ASSERT_EQ(law.modes.size(), written.modes.size());
    // Both laws' symbols come from different parses: compare their printed forms.
    for (size_t m = 0; m < law.modes.size(); ++m) {
        EXPECT_EQ(law.modes[m].name, written.modes[m].name);
        for (size_t j = 0; j < law.modes[m].outputs.size(); ++j)
            EXPECT_EQ(to_text(law.modes[m].outputs[j]), to_text(written.modes[m].outputs[j])) << law.modes[m].name;
    }
    EXPECT_NE(law.report.at(0).text.find("proposed (x1, x3), (x1, x4)"), std::string::npos) << law.report.at(0).text;
}

TEST(FlatLinearization, RefusesAPlantThatNeedsADynamicExtension) {
    // The planar VTOL aircraft is flat only after a dynamic extension: asked
    // for a flat-output law without alternatives, the generator must say so
    // and emit nothing.
    const std::string spec = R"SPEC(name = "pvtol"
[parameters]
eps = 0.1
[[state]]
name = "px"
rate = "vx"
[[state]]
name = "vx"
rate = "-u1*sin(th) + eps*u2*cos(th)"
[[state]]
name = "pz"
rate = "vz"
[[state]]
name = "vz"
rate = "u1*cos(th) + eps*u2*sin(th) - 1"
[[state]]
name = "th"
rate = "om"
[[state]]
name = "om"
rate = "u2"
[[input]]
name = "u1"
[[input]]
name = "u2"
[[controller]]
name = "flat"
method = "flat_linearization"
gains = [[1, 2], [1, 2]]
)SPEC";
    try {
        compile_model(parse_spec(spec, "pvtol.toml"));
        FAIL() << "a law was synthesised for a plant without static feedback linearization";
    } catch (const SpecError& e) {
        const std::string what = e.what();
        const auto line = std::count(spec.begin(), spec.begin() + static_cast<long>(spec.find("[[controller]]")), '\n') + 1;
        EXPECT_EQ(what.rfind("pvtol.toml:" + std::to_string(line) +
                                 ": [[controller]] `flat`: no `alternatives` given, and the flatness analysis finds no flat outputs",
                             0),
                  0u)
            << what;
        EXPECT_NE(what.find("dynamic extension"), std::string::npos) << what;
    }
}

// The Hurwitz check of io_linearization on an integrator chain of n states:
// the gains are the characteristic coefficients of the poles asked for.
namespace {

std::string chain_spec(int n, const std::string& key, const std::vector<double>& numbers) {
    std::string spec = "name = \"chain\"\n";
    for (int i = 1; i <= n; ++i)
        spec += fmt::format("[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i, i < n ? fmt::format("x{}", i + 1) : "u");
    spec += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n";
    spec += "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\n" + key + " = [[";
    for (size_t k = 0; k < numbers.size(); ++k) spec += (k ? ", " : "") + fmt::format("{}", numbers[k]);
    return spec + "]]\n";
}

std::vector<double> poles_from(double first, double step, int count) {
    std::vector<double> poles;
    for (int k = 0; k < count; ++k) poles.push_back(first + step * k);
    return poles;
}

const Law& chain_law(const Compiled& c) { return c.laws.at(0); }

std::string chain_error(int n, const std::string& key, const std::vector<double>& numbers) {
    try {
        compile_model(parse_spec(chain_spec(n, key, numbers), "chain.toml"));
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

// Good designs the root-based check refused: wide magnitudes and high orders.
TEST(HurwitzCheck, AcceptsWidePolesAndHighOrders) {
    for (const auto& [first, step, count] : std::vector<std::tuple<double, double, int>>{
             {-1000, -1000, 5}, {-100, -100, 6}, {-1000, -1000, 8}, {-1, -1, 16}, {-1, -1, 30}}) {
        const std::vector<double> poles = poles_from(first, step, count);
        const Compiled c = compile_model(parse_spec(chain_spec(count, "poles", poles), "chain.toml"));
        const Law& law = chain_law(c);
        const std::vector<std::complex<double>> as_complex(poles.begin(), poles.end());
        const std::vector<double> alpha = characteristic_coefficients(as_complex);
        ASSERT_EQ(law.parameters.size(), static_cast<size_t>(count));
        for (int k = 0; k < count; ++k) EXPECT_EQ(law.parameters[static_cast<size_t>(k)].value, alpha[static_cast<size_t>(k)]);
        // The report lists the poles asked for (the slowest first), not roots recomputed in double.
        bool listed = false;
        for (const ReportItem& item : law.report)
            listed = listed || item.text.find(fmt::format("have the poles {}, {}, ", first, first + step)) != std::string::npos;
        EXPECT_TRUE(listed) << count << " poles from " << first;
        // The same numbers as gains pass the exact Routh-Hurwitz test.
        EXPECT_EQ(chain_error(count, "gains", alpha), "") << count << " poles from " << first;
    }
    // (s + 1000) ... (s + 5000) as written: s^5 + 15000 s^4 + 8.5e7 s^3 + 2.25e11 s^2 + 2.74e14 s + 1.2e17.
    const Compiled c = compile_model(parse_spec(chain_spec(5, "gains", {1.2e17, 2.74e14, 2.25e11, 8.5e7, 15000}), "chain.toml"));
    bool listed = false;
    for (const ReportItem& item : chain_law(c).report)
        listed = listed || item.text.find("have the poles -1000, -2000, -3000, -4000, -5000;") != std::string::npos;
    EXPECT_TRUE(listed);
}

TEST(HurwitzCheck, RejectsWhatIsNotHurwitz) {
    // s^4 + 2 s^2 + 1 = (s^2 + 1)^2: roots on the imaginary axis.
    EXPECT_NE(chain_error(4, "gains", {1, 0, 2, 0}).find("do not make s^r + alpha^(r-1) s^(r-1) + ... + alpha^0 Hurwitz"),
              std::string::npos);
    // (s - 1)(s + 2)(s + 3): the computed roots agree with the exact test, so they are printed.
    EXPECT_NE(chain_error(3, "gains", {-6, 1, 4}).find("(roots 1, -2, -3)"), std::string::npos) << chain_error(3, "gains", {-6, 1, 4});
    // The 30 poles -1..-30 with the sign of alpha^29 flipped: one sign change... counted exactly.
    std::vector<std::complex<double>> poles;
    for (int k = 1; k <= 30; ++k) poles.emplace_back(-k, 0);
    std::vector<double> alpha = characteristic_coefficients(poles);
    alpha[29] = -alpha[29];
    const std::string message = chain_error(30, "gains", alpha);
    EXPECT_NE(message.find("Hurwitz ("), std::string::npos) << message;
    EXPECT_EQ(message.find("0, 0, 0"), std::string::npos) << message;
    EXPECT_EQ(routh_hurwitz(alpha).hurwitz, false);
    EXPECT_EQ(routh_hurwitz(characteristic_coefficients(poles)).hurwitz, true);
    EXPECT_EQ(routh_hurwitz({-6, 1, 4}).sign_changes, 1);
    EXPECT_TRUE(routh_hurwitz({1, 0, 2, 0}).degenerate);
    EXPECT_NE(chain_error(2, "poles", {-1, 0.5}).find("pole 0.5 is not in the open left half-plane"), std::string::npos);
}

// `neglect` of a parameter that keeps the design model finite: X0 in
// K/(X0 - y)^2 leaves K/y^2, undefined at y = 0 where the axis is designed;
// X0 dividing by itself cannot be set to 0 at all. Both were internal errors.
TEST(Axis, NeglectingAParameterThatDivides) {
    std::ifstream in(ctrlgen::test::spec_path("amb_switching_axis.toml"));
    std::stringstream text;
    text << in.rdbuf();
    const std::string original = text.str();
    const std::string k_line = "k           = 50";
    auto with = [&](const std::string& from, const std::string& to, const std::string& spec) {
        std::string s = spec;
        const size_t at = s.find(from);
        if (at == std::string::npos) throw std::logic_error("test setup: `" + from + "` not in the spec");
        return s.replace(at, from.size(), to);
    };
    auto error_at = [](const std::string& spec) -> std::string {
        try {
            compile_model(parse_spec(spec, "axis.toml"));
        } catch (const SpecError& e) {
            return e.what();
        }
        return "accepted";
    };
    auto line_of = [](const std::string& spec, const std::string& needle) {
        int line = 1;
        for (size_t i = 0; i < spec.find(needle); ++i) line += spec[i] == '\n';
        return "axis.toml:" + std::to_string(line) + ": ";
    };
    const std::string neglected = with(k_line, "neglect = [\"X0\"]\n" + k_line, original);
    EXPECT_EQ(error_at(neglected), line_of(neglected, "neglect = ") +
                                       "[[controller]] `adaptive`: key `neglect`: with X0 = 0 the design model is "
                                       "undefined at y = 0, where the law is designed: in dx2/dt the gain of `u1` is "
                                       "K*a_u/y^2 (division by zero)");
    const std::string rate = "a_u*K*(u1/(X0 - x1)^2 - u3/(X0 + x1)^2) - a_base";
    const std::string divides = with(rate, "a_u*K/X0^2*(u1 - u3) - a_base", neglected);
    const std::string rate_at = line_of(divides, "rate = \"a_u*K/X0^2");  // "axis.toml:LINE: "
    EXPECT_EQ(error_at(divides), line_of(divides, "neglect = ") +
                                     "[[controller]] `adaptive`: key `neglect`: `X0` cannot be neglected: key `rate` of "
                                     "[[state]] `x2` (" + rate_at.substr(0, rate_at.size() - 2) +
                                     "): `1/X0^2` is undefined (division by zero) with the parameter `X0` = 0");
}

// evaluate() decides a guard exactly where double cannot: at x = 3/10,
// y = 1/10, z = 3/100 the signal x y - z is exactly 0, in double
// 0.3 * 0.1 - 0.03 = 3.5e-18; `s > 0` must not hold, `s >= 0` must.
TEST(LawEvaluation, GuardsOnAnExactZeroAreDecidedExactly) {
    const realsymbol x("x"), y("y"), z("z"), w("w");
    Law law;
    law.signals.push_back({"s", realsymbol("s"), x * y - z, "x y - z"});
    const ex s = law.signals[0].symbol;
    law.modes.push_back({"strict", {s > 0}, {ex(1)}, ""});
    law.modes.push_back({"closed", {s >= 0}, {ex(2)}, ""});
    law.modes.push_back({"other", {}, {1 / s}, ""});
    const lst exact{x == numeric(3, 10), y == numeric(1, 10), z == numeric(3, 100)};
    const LawValue at_zero = evaluate(law, exact);
    EXPECT_EQ(at_zero.mode, 1u);
    EXPECT_LE(std::fabs(at_zero.signals[0]), 1e-17);  // the value is double's, the decision exact
    EXPECT_EQ(at_zero.outputs[0], 2.0);
    // Off the zero, double decides and the values are double's.
    const LawValue off = evaluate(law, lst{x == numeric(3, 10), y == numeric(1, 10), z == numeric(1, 100)});
    EXPECT_EQ(off.mode, 0u);
    EXPECT_NEAR(off.signals[0], 0.02, 1e-16);
    // A law dividing by the exact zero has no value there, not 1/3.5e-18.
    law.modes.erase(law.modes.begin(), law.modes.begin() + 2);
    EXPECT_THROW(evaluate(law, exact), UndefinedValue);
}
