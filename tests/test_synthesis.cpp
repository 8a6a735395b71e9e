// synthesis/: the switched flat-output law (flat_linearization) on the
// fourth-order bearing: its modes agree with the paper's (32) and (36), it
// switches with hysteresis, and it rejects choices that are not flat outputs.
#include "spec/parse.hpp"
#include "support.hpp"
#include "synthesis/methods.hpp"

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
