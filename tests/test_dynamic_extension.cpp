// Dynamic extension (analysis/dynamic_extension.hpp, synthesis/extended_law.hpp):
// the algorithm's steps against the textbooks' answers (the unicycle, the
// PVTOL, the quadrotor; a plant that needs a non-trivial column compression;
// one no extension decouples), the refusal that proposes it, and the
// generated laws in closed loop against the generated plants: in continuous
// time the output errors follow the placed linear error dynamics to 1e-9 of
// the initial error, and sampled they track a trajectory.
#include "unicycle/model.hpp"
#include "unicycle/tracking.hpp"
#include "pvtol/model.hpp"
#include "pvtol/tracking.hpp"
#include "quadrotor/model.hpp"
#include "quadrotor/tracking.hpp"

#include "run_ctrlgen.hpp"

#include "analysis/analyses.hpp"
#include "analysis/lie.hpp"
#include "pipeline.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <complex>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace ctrlgen;
using GiNaC::ex;
using GiNaC::lst;

std::string spec_path(const std::string& name) { return std::string(CTRLGEN_SOURCE_DIR) + "/specs/" + name + ".toml"; }

Model spec_from_text(const std::string& text) {
    const std::string path = std::string(CTRLGEN_TEST_OUTPUT_DIR) + "/dynext_case.toml";
    FILE* f = std::fopen(path.c_str(), "w");
    std::fputs(text.c_str(), f);
    std::fclose(f);
    return parse_spec_file(path);
}

std::vector<std::string> state_names(const DynamicExtension& e) {
    std::vector<std::string> names;
    for (const ExtensionState& s : e.states) names.push_back(s.name);
    return names;
}

double at(const ex& e, const lst& point) { return to_double(e, point); }

std::string fmt_g(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", v);
    return text;
}

// ---------------------------------------------------------------- analysis

// The flatness analysis searches for flat outputs that need a prolongation
// where no static feedback linearizes (docs/spec-format.md): the books' flat
// outputs of the unicycle (its position), the PVTOL (its centre of
// oscillation, the spec's outputs; its position is not flat) and the
// quadrotor (position and yaw).
std::vector<std::vector<std::string>> prolonged(const std::string& spec) {
    const Model model = parse_spec_file(spec_path(spec));  // Analyses keeps a reference to it
    Analyses analyses(model);
    const FlatnessAnalysis& fa = analyses.flatness();
    EXPECT_FALSE(fa.static_feedback_linearizable) << spec;
    EXPECT_FALSE(fa.prolongation_search.empty()) << spec;
    std::vector<std::vector<std::string>> found;
    for (const auto& [names, summary] : fa.with_prolongation) found.push_back(names);
    return found;
}

TEST(DynamicExtension, FlatnessFindsTheBooksFlatOutputsWithAProlongation) {
    // The unicycle's spec outputs are its position, px and py: found once.
    EXPECT_EQ(prolonged("unicycle"), (std::vector<std::vector<std::string>>{{"x_pos", "y_pos"}}));
    // The PVTOL: the centre of oscillation (the spec's y1, y2), and no pair of
    // states among the 15 (x, y among them: not flat for eps != 0).
    EXPECT_EQ(prolonged("pvtol"), (std::vector<std::vector<std::string>>{{"y1", "y2"}}));
    EXPECT_EQ(prolonged("quadrotor"), (std::vector<std::vector<std::string>>{{"x_pos", "y_pos", "z_pos", "yaw"}}));
}

TEST(DynamicExtension, UnicycleDelaysTheSpeedOnce) {
    const Model model = parse_spec_file(spec_path("unicycle"));
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const DynamicExtension& e = extended.extension;
    ASSERT_TRUE(e.regular) << e.diagnostic;
    ASSERT_EQ(e.steps.size(), 1u);
    EXPECT_EQ(e.steps[0].rank, 1u);
    EXPECT_EQ(e.steps[0].relative_degrees, (std::vector<int>{1, 1}));
    EXPECT_EQ(e.steps[0].delayed, (std::vector<std::string>{"v"}));
    EXPECT_EQ(e.steps[0].independent_outputs, (std::vector<std::string>{"x_pos"}));
    EXPECT_EQ(e.steps[0].dependent_outputs, (std::vector<std::string>{"y_pos"}));
    EXPECT_TRUE(e.steps[0].compression.empty());
    EXPECT_EQ(state_names(e), (std::vector<std::string>{"xi_v"}));
    EXPECT_EQ(e.relative_degrees, (std::vector<int>{2, 2}));
    EXPECT_EQ(to_text(e.spec_inputs[0]), "xi_v");
    EXPECT_EQ(to_text(e.spec_inputs[1]), "omega");
    // The extended decoupling matrix: [[cos th, -xi sin th], [sin th, xi cos th]], det = xi.
    const Derivation& d = extended.analyses->derivation();
    const Model& m = e.model;
    ASSERT_EQ(m.states.size(), 4u);
    for (double th : {0.3, 2.1, -1.2})
        for (double xi : {0.7, -1.9}) {
            lst p{m.states[2].symbol == th, m.states[3].symbol == xi};
            EXPECT_NEAR(at(d.decoupling.A(0, 0), p), std::cos(th), 1e-14);
            EXPECT_NEAR(at(d.decoupling.A(0, 1), p), -xi * std::sin(th), 1e-14);
            EXPECT_NEAR(at(d.decoupling.A(1, 0), p), std::sin(th), 1e-14);
            EXPECT_NEAR(at(d.decoupling.A(1, 1), p), xi * std::cos(th), 1e-14);
            EXPECT_NEAR(at(d.decoupling.determinant, p), xi, 1e-14);
        }
    ASSERT_EQ(d.decoupling.singular_set.size(), 1u);
    EXPECT_EQ(to_text(d.decoupling.singular_set[0].factor), "xi_v");
}

TEST(DynamicExtension, PvtolDelaysTheThrustTwice) {
    const Model model = parse_spec_file(spec_path("pvtol"));
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const DynamicExtension& e = extended.extension;
    ASSERT_TRUE(e.regular) << e.diagnostic;
    ASSERT_EQ(e.steps.size(), 2u);
    EXPECT_EQ(e.steps[0].relative_degrees, (std::vector<int>{2, 2}));
    EXPECT_EQ(e.steps[1].relative_degrees, (std::vector<int>{3, 3}));
    EXPECT_EQ(e.steps[0].delayed, (std::vector<std::string>{"u1"}));
    EXPECT_EQ(state_names(e), (std::vector<std::string>{"xi_u1", "xi_u1_1"}));
    EXPECT_EQ(e.relative_degrees, (std::vector<int>{4, 4}));
    // Step 2: u2 reaches y''' through 2 eps w u2, so du1/dt is compressed with it.
    ASSERT_EQ(e.steps[1].compression.size(), 1u);
    EXPECT_EQ(e.steps[1].compression[0].first, "du1/dt");
    EXPECT_EQ(e.steps[1].delayed, (std::vector<std::string>{"du1/dt"}));
    // det of the extended matrix: the thrust less the centripetal part, -(xi_u1 - eps w^2) up to sign.
    const Derivation& d = extended.analyses->derivation();
    const Model& m = e.model;
    const double eps = 0.1;
    for (double xi : {9.81, 3.0})
        for (double w : {0.0, 1.5}) {
            lst p = m.parameter_values();
            for (const State& s : m.states) p.append(s.symbol == (s.name == "xi_u1" ? xi : s.name == "w" ? w : 0.37));
            EXPECT_NEAR(std::abs(at(d.decoupling.determinant, p)), std::abs(xi - eps * w * w), 1e-12);
        }
}

TEST(DynamicExtension, QuadrotorDelaysTheThrustTwice) {
    const Model model = parse_spec_file(spec_path("quadrotor"));
    Analyses analyses(model);
    const DynamicExtension& e = analyses.dynamic_extension().extension;
    ASSERT_TRUE(e.regular) << e.diagnostic;
    EXPECT_EQ(e.steps.size(), 2u);
    EXPECT_EQ(e.steps[0].rank, 2u);
    EXPECT_EQ(e.steps[0].dependent_outputs, (std::vector<std::string>{"y_pos", "z_pos"}));
    EXPECT_EQ(e.steps[0].delayed, (std::vector<std::string>{"u1"}));  // not the yaw torque: its row is independent
    EXPECT_EQ(state_names(e), (std::vector<std::string>{"xi_u1", "xi_u1_1"}));
    EXPECT_EQ(e.relative_degrees, (std::vector<int>{4, 4, 4, 2}));
    EXPECT_EQ(e.model.states.size(), 14u);
    EXPECT_TRUE(flat_after_extension(e));  // 4 + 4 + 4 + 2 = 12 + 2: flat outputs with the prolongation
}

// The unicycle driven through mixed inputs v = a + b, omega = b - a: the
// decoupling matrix [[c, c], [s, s]] has no zero column, and the algorithm
// compresses: a = xi_a - b, with xi_a the delayed combination a + b.
TEST(DynamicExtension, CompressesColumnsThatAreNotZero) {
    const Model model = spec_from_text(R"toml(
name = "mixed_unicycle"
[[state]]
name = "px"
rate = "(a + b)*cos(theta)"
[[state]]
name = "py"
rate = "(a + b)*sin(theta)"
[[state]]
name = "theta"
rate = "b - a"
[[input]]
name = "a"
[[input]]
name = "b"
[[output]]
name = "y1"
expr = "px"
[[output]]
name = "y2"
expr = "py"
)toml");
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const DynamicExtension& e = extended.extension;
    ASSERT_TRUE(e.regular) << e.diagnostic;
    ASSERT_EQ(e.steps.size(), 1u);
    ASSERT_EQ(e.steps[0].compression.size(), 1u);
    EXPECT_EQ(e.steps[0].compression[0].first, "a");
    EXPECT_EQ(to_text(e.steps[0].compression[0].second), "-b + xi_a");
    EXPECT_EQ(e.relative_degrees, (std::vector<int>{2, 2}));
    // theta' = b - a = 2 b - xi_a in the extended model; det of the extended matrix is +-2 xi_a.
    const Model& m = e.model;
    lst p{m.states[2].symbol == 0.4, m.states[3].symbol == 1.3};
    EXPECT_NEAR(std::abs(at(extended.analyses->derivation().decoupling.determinant, p)), 2 * 1.3, 1e-13);
}

// A unicycle towing a first-order state the outputs do not see: the same
// extension, relative degrees 2 + 2 = 4 < 4 + 1, so zero dynamics remain and
// the outputs are not flat outputs.
TEST(DynamicExtension, RegularButWithZeroDynamicsIsNotFlat) {
    const Model model = spec_from_text(R"toml(
name = "towing"
[[state]]
name = "px"
rate = "v*cos(theta)"
[[state]]
name = "py"
rate = "v*sin(theta)"
[[state]]
name = "theta"
rate = "omega"
[[state]]
name = "q"
rate = "px - q"
[[input]]
name = "v"
[[input]]
name = "omega"
[[output]]
name = "y1"
expr = "px"
[[output]]
name = "y2"
expr = "py"
)toml");
    const DynamicExtension e = dynamic_extension(model, {0, 1});
    ASSERT_TRUE(e.regular) << e.diagnostic;
    EXPECT_EQ(e.relative_degrees, (std::vector<int>{2, 2}));
    EXPECT_FALSE(flat_after_extension(e));
    EXPECT_EQ(extension_summary(e).find("flat outputs"), std::string::npos) << extension_summary(e);
}

TEST(DynamicExtension, FailsWhereOutputsStayCoupled) {
    // y1 - y2 never sees an input: no extension decouples y1 and y2.
    const Model model = spec_from_text(R"toml(
name = "coupled"
[[state]]
name = "x1"
rate = "u1"
[[state]]
name = "x2"
rate = "u1"
[[state]]
name = "x3"
rate = "u2"
[[input]]
name = "u1"
[[input]]
name = "u2"
[[output]]
name = "y1"
expr = "x1"
[[output]]
name = "y2"
expr = "x2"
)toml");
    const DynamicExtension e = dynamic_extension(model, {0, 1});
    EXPECT_FALSE(e.regular);
    EXPECT_FALSE(flat_after_extension(e));
    EXPECT_NE(e.diagnostic.find("after 3 steps"), std::string::npos) << e.diagnostic;
}

TEST(DynamicExtension, RefusalProposesIt) {
    Model model = parse_spec_file(spec_path("unicycle"));
    auto& keys = model.controllers.at(0).keys.entries;
    for (size_t i = 0; i < keys.size(); ++i)
        if (keys[i].first == "dynamic_extension") keys.erase(keys.begin() + static_cast<long>(i--));
    try {
        compile_model(model);
        FAIL() << "the static law was not refused";
    } catch (const SpecError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("singular everywhere"), std::string::npos) << what;
        EXPECT_NE(what.find("`dynamic_extension = true`"), std::string::npos) << what;
        EXPECT_NE(what.find("delaying v through 1 integrator (extension state xi_v)"), std::string::npos) << what;
    }
}

// flat_linearization with dynamic_extension = true: flat outputs that need a
// prolongation of the inputs. y1 = x1, y2 = x2 see u1 alike at their first
// derivative; one integrator on u1 gives y'' = (w, w + u2): a regular
// constant decoupling matrix, relative degrees 2 + 2 = 4 = 3 + 1, so (x1, x2)
// are flat outputs of the extended plant. The flat law is the io law of the
// same outputs, at any point.
TEST(DynamicExtension, FlatOutputsThatNeedAProlongation) {
    const Model model = spec_from_text(R"toml(
name = "prolonged"
[[state]]
name = "x1"
rate = "u1"
[[state]]
name = "x2"
rate = "x3 + u1"
[[state]]
name = "x3"
rate = "u2 - x3"
[[input]]
name = "u1"
[[input]]
name = "u2"
[[output]]
name = "y1"
expr = "x1"
[[output]]
name = "y2"
expr = "x2"
[[controller]]
name = "io"
method = "io_linearization"
dynamic_extension = true
poles = [[-1, -2], [-3, -4]]
[[controller]]
name = "flat"
method = "flat_linearization"
alternatives = [["x1", "x2"]]
dynamic_extension = true
poles = [[-1, -2], [-3, -4]]
)toml");
    const Compiled c = compile_model(model);
    ASSERT_EQ(c.laws.size(), 2u);
    const Law &io = c.laws[0], &flat = c.laws[1];
    ASSERT_EQ(flat.states.size(), 1u);
    EXPECT_EQ(flat.states[0].name, "xi_u1");
    EXPECT_EQ(to_text(flat.modes.at(0).outputs.at(0)), "xi_u1");
    for (const auto& x : std::vector<std::vector<double>>{{0.3, -1.2, 0.7, 0.4}, {-2.0, 0.5, 1.1, -0.8}}) {
        lst io_point, flat_point;
        for (size_t i = 0; i < 3; ++i) {
            io_point.append(c.model.states[i].symbol == x[i]);
            flat_point.append(c.model.states[i].symbol == x[i]);
        }
        io_point.append(io.states[0].symbol == x[3]);
        flat_point.append(flat.states[0].symbol == x[3]);
        for (const LawParameter& p : io.parameters) io_point.append(p.symbol == p.value);
        for (const LawParameter& p : flat.parameters) flat_point.append(p.symbol == p.value);
        const LawValue a = evaluate(io, io_point), b = evaluate(flat, flat_point);
        ASSERT_EQ(a.outputs.size(), 2u);
        for (size_t j = 0; j < 2; ++j) EXPECT_NEAR(a.outputs[j], b.outputs[j], 1e-12);
        // By hand: y1' = xi, y1'' = w = v1 = -2 x1 - 3 xi (poles -1, -2: s^2 + 3 s + 2); y2' = x3 + xi,
        // y2'' = u2 - x3 + w = v2 = -12 x2 - 7 (x3 + xi) (poles -3, -4), so u2 = v2 + x3 - w.
        const double w = -2 * x[0] - 3 * x[3], v2 = -12 * x[1] - 7 * (x[2] + x[3]);
        EXPECT_NEAR(a.outputs[1], v2 + x[2] - w, 1e-12);
        EXPECT_NEAR(a.state_rates.at(0), w, 1e-12);
    }
}

TEST(DynamicExtension, FlatLawRefusedWhereItWouldNeedABand) {
    Model model = parse_spec_file(spec_path("pvtol"));
    ControllerRequest flat = model.controllers.at(0);
    flat.name = "flat";
    flat.method = "flat_linearization";
    Value alternatives, row, y1, y2;
    alternatives.kind = row.kind = Value::Kind::array;
    y1.kind = y2.kind = Value::Kind::string;
    y1.string = "px - eps*sin(theta)";
    y2.string = "pz + eps*cos(theta)";
    row.items = {y1, y2};
    alternatives.items = {row};
    flat.keys.entries.push_back({"alternatives", alternatives});
    model.controllers = {flat};
    try {
        compile_model(model);
        FAIL() << "not refused";
    } catch (const SpecError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("singular where w^2*eps - xi_u1 = 0"), std::string::npos) << what;
        EXPECT_NE(what.find("use io_linearization"), std::string::npos) << what;
    }
}

// A car-like robot (the kinematic bicycle: wheelbase L, steering angle phi
// driven at rate omega), its rear axle's position as outputs: the speed is
// delayed twice (the steering reaches the outputs only through theta'' ), so
// relative degrees 3, 3 = 4 states + 2. On the extended plant the law makes
// y^(3) = v exactly: b + A u = v at random points, with u the law's own values.
TEST(DynamicExtension, CarLikeRobotIsLinearisedExactly) {
    const Model model = spec_from_text(R"toml(
name = "car"
[parameters]
L = { value = 2.5, unit = "m" }
[[state]]
name = "px"
rate = "v*cos(theta)"
[[state]]
name = "py"
rate = "v*sin(theta)"
[[state]]
name = "theta"
rate = "v*tan(phi)/L"
[[state]]
name = "phi"
rate = "omega"
[[input]]
name = "v"
[[input]]
name = "omega"
[[output]]
name = "x_pos"
expr = "px"
[[output]]
name = "y_pos"
expr = "py"
[operating_point]
v = 2.0
[[controller]]
name = "drive"
method = "io_linearization"
dynamic_extension = true
tracking = true
poles = [[-1, -2, -3], [-1, -2, -3]]
)toml");
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const DynamicExtension& e = extended.extension;
    ASSERT_TRUE(e.regular) << e.diagnostic;
    EXPECT_EQ(state_names(e), (std::vector<std::string>{"xi_v", "xi_v_1"}));
    EXPECT_EQ(e.relative_degrees, (std::vector<int>{3, 3}));
    const Compiled c = compile_model(model);
    ASSERT_EQ(c.laws.size(), 1u);
    const Law& law = c.laws[0];
    const Derivation& d = extended.analyses->derivation();
    for (const auto& s : std::vector<std::vector<double>>{{1.0, -2.0, 0.4, 0.2, 1.7, 0.3}, {-3.0, 0.5, 2.2, -0.35, -1.1, -0.8}}) {
        lst point = c.model.parameter_values(), ext = e.model.parameter_values();
        for (size_t i = 0; i < 6; ++i) ext.append(e.model.states[i].symbol == s[i]);
        for (size_t i = 0; i < 4; ++i) point.append(c.model.states[i].symbol == s[i]);
        point.append(law.states[0].symbol == s[4]);
        point.append(law.states[1].symbol == s[5]);
        for (const LawParameter& p : law.parameters) point.append(p.symbol == p.value);
        const std::vector<double> yd{0.3, -0.2, 0.1, 0.05};  // reference entries, the same for both outputs
        for (const Reference& r : law.references)
            for (size_t k = 0; k < r.derivatives.size(); ++k) point.append(r.derivatives[k] == yd[k]);
        const LawValue value = evaluate(law, point);
        // The extended inputs the law applies: w_v (a signal) and omega.
        size_t w = 0;
        while (law.signals[w].name != "w_v") ++w;
        const double u_ext[2] = {value.signals[w], value.outputs[1]};
        EXPECT_EQ(value.outputs[0], s[4]);  // v = xi_v
        for (size_t i = 0; i < 2; ++i) {
            double y3 = at(d.decoupling.b(static_cast<unsigned>(i), 0), ext);
            for (unsigned j = 0; j < 2; ++j) y3 += at(d.decoupling.A(static_cast<unsigned>(i), j), ext) * u_ext[j];
            EXPECT_NEAR(y3, value.signals[i], 1e-9 * (1 + std::abs(y3))) << "output " << i;
        }
    }
}

// What the key refuses, in the spec's terms.
TEST(DynamicExtension, RefusesWhereItDoesNotApply) {
    auto refusal = [](const std::string& spec) {
        try {
            compile_model(spec_from_text(spec));
        } catch (const SpecError& e) {
            return std::string(e.what());
        }
        return std::string("not refused");
    };
    const std::string plant = R"toml(
name = "plant"
[[state]]
name = "x1"
rate = "u1"
[[state]]
name = "x2"
rate = "u2"
[[state]]
name = "x3"
rate = "u1"
[[input]]
name = "u1"
[[input]]
name = "u2"
[[output]]
name = "y1"
expr = "x1"
)toml";
    // Regular already: no integrators needed.
    const std::string regular = refusal(plant + R"toml([[output]]
name = "y2"
expr = "x2"
[[controller]]
name = "c"
method = "io_linearization"
dynamic_extension = true
poles = [[-1], [-2]]
)toml");
    EXPECT_NE(regular.find("dynext_case.toml:"), std::string::npos) << regular;
    EXPECT_NE(regular.find("regular without an extension"), std::string::npos) << regular;
    // Outputs no extension decouples: y1 - y2 never sees an input.
    const std::string coupled = refusal(plant + R"toml([[output]]
name = "y2"
expr = "x3"
[[controller]]
name = "c"
method = "io_linearization"
dynamic_extension = true
poles = [[-1], [-2]]
)toml");
    EXPECT_NE(coupled.find("no dynamic extension makes the decoupling matrix regular"), std::string::npos) << coupled;
    EXPECT_NE(coupled.find("after 3 steps"), std::string::npos) << coupled;
    EXPECT_NE(coupled.find("key `dynamic_extension`"), std::string::npos) << coupled;
    // Without the key, the refusal does not propose what would not work.
    const std::string plain = refusal(plant + R"toml([[output]]
name = "y2"
expr = "x3"
[[controller]]
name = "c"
method = "io_linearization"
poles = [[-1], [-2]]
)toml");
    EXPECT_NE(plain.find("singular everywhere"), std::string::npos) << plain;
    EXPECT_EQ(plain.find("dynamic_extension = true"), std::string::npos) << plain;
    // A band: the integrators read one new input in every mode.
    const std::string band = refusal(plant + R"toml([[output]]
name = "y2"
expr = "x3"
[[controller]]
name = "c"
method = "io_linearization"
dynamic_extension = true
poles = [[-1], [-2]]
[controller.singular_band]
epsilon = 0.1
)toml");
    EXPECT_NE(band.find("key `singular_band`: a singular band is not offered with dynamic_extension = true"), std::string::npos) << band;
    // Not a boolean.
    const std::string typed = refusal(plant + R"toml([[output]]
name = "y2"
expr = "x2"
[[controller]]
name = "c"
method = "io_linearization"
dynamic_extension = "yes"
)toml");
    EXPECT_NE(typed.find("dynamic_extension"), std::string::npos) << typed;
    EXPECT_NE(typed.find("dynext_case.toml:"), std::string::npos) << typed;
}

// What analyze reports of the extensions (below), on Analyses: the PVTOL's
// extension state xi_u1_1' = w_u1, extended relative degrees 4, 4, singular
// where w^2*eps - xi_u1 = 0; the unicycle's extended singular set xi_v = 0,
// its thrust delayed.
TEST(DynamicExtension, TheExtensionsAnalyzeReports) {
    const Model pvtol = parse_spec_file(spec_path("pvtol"));
    Analyses analyses(pvtol);
    const auto& extended = analyses.dynamic_extension();
    EXPECT_EQ(extended.extension.relative_degrees, (std::vector<int>{4, 4}));
    const Model& m = extended.extension.model;
    const auto xi = std::find_if(m.states.begin(), m.states.end(), [](const State& s) { return s.name == "xi_u1_1"; });
    ASSERT_NE(xi, m.states.end());
    EXPECT_EQ(to_text(xi->rate), "w_u1");
    std::vector<std::string> singular;
    for (const SingularFactor& f : extended.analyses->derivation().decoupling.singular_set) singular.push_back(f.description);
    EXPECT_EQ(singular, std::vector<std::string>{"w^2*eps - xi_u1 = 0"});
    const Model unicycle = parse_spec_file(spec_path("unicycle"));
    Analyses of_unicycle(unicycle);
    const auto& delayed = of_unicycle.dynamic_extension();
    ASSERT_EQ(delayed.extension.steps.size(), 1u);
    EXPECT_EQ(delayed.extension.steps[0].delayed, (std::vector<std::string>{"v"}));
    ASSERT_EQ(delayed.analyses->derivation().decoupling.singular_set.size(), 1u);
    EXPECT_EQ(delayed.analyses->derivation().decoupling.singular_set[0].description, "xi_v = 0");
}

// analyze reports the extension (text and JSON from one view): the facts are
// TheExtensionsAnalyzeReports'; this is their printed form.
TEST(DynamicExtension, AnalyzeReportsIt) {
    const test::RunResult text = test::run_ctrlgen({"analyze", spec_path("pvtol")});
    ASSERT_EQ(text.exit_code, 0) << text.err;
    EXPECT_NE(text.out.find("dynamic extension of outputs y1, y2"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("extension state xi_u1_1' = w_u1"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("extended relative degrees 4, 4; singular set: w^2*eps - xi_u1 = 0"), std::string::npos) << text.out;
    const test::RunResult json = test::run_ctrlgen({"analyze", "--json", spec_path("unicycle")});
    ASSERT_EQ(json.exit_code, 0) << json.err;
    EXPECT_NE(json.out.find("\"dynamic_extension\""), std::string::npos);
    EXPECT_NE(json.out.find("\"xi_v = 0\""), std::string::npos) << json.out;
    EXPECT_NE(json.out.find("\"delayed\""), std::string::npos) << json.out;
    EXPECT_NE(json.out.find("\"flat_outputs\": true"), std::string::npos) << json.out;
}

TEST(DynamicExtension, RegulatingTheUnicycleToAPointIsRefused) {
    Model model = parse_spec_file(spec_path("unicycle"));
    auto& keys = model.controllers.at(0).keys.entries;
    for (size_t i = 0; i < keys.size(); ++i)
        if (keys[i].first == "tracking") keys.erase(keys.begin() + static_cast<long>(i--));
    try {
        compile_model(model);
        FAIL() << "not refused";
    } catch (const SpecError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("on the extended singular set (xi_v = 0)"), std::string::npos) << what;
        EXPECT_NE(what.find("`tracking = true`"), std::string::npos) << what;
    }
}

TEST(DynamicExtension, LawKeepsTheExtensionStates) {
    const Compiled c = compile_spec(spec_path("pvtol"));
    ASSERT_EQ(c.laws.size(), 1u);
    const Law& law = c.laws[0];
    ASSERT_EQ(law.states.size(), 2u);
    EXPECT_EQ(law.states[0].name, "xi_u1");
    EXPECT_EQ(law.states[1].name, "xi_u1_1");
    EXPECT_EQ(law.states[0].initial, 9.81);  // the [operating_point]'s thrust
    EXPECT_EQ(law.states[1].initial, 0.0);
    EXPECT_TRUE(law.states[0].integrates && law.states[1].integrates);
    // Step 2 compressed the inputs: the second integrator's input is
    // d^2 u1/dt^2 less 2 eps w u2, so xi_u1' = xi_u1_1 + 2 eps w u2 (u2 as applied).
    const Model& m = c.model;
    const ex u2 = m.inputs[1].symbol, w = m.states[5].symbol, eps = m.parameters[0].symbol;
    EXPECT_EQ(m.parameters[0].name, "eps");
    const ex expected = law.states[1].symbol + 2 * eps * w * u2;
    EXPECT_TRUE((law.states[0].derivative - expected).expand().is_zero()) << to_text(law.states[0].derivative);
    ASSERT_FALSE(law.signals.empty());
    EXPECT_EQ(law.signals.back().name, "w_u1");
    EXPECT_TRUE(law.signals.back().held);
    EXPECT_TRUE(law.states[1].derivative.is_equal(law.signals.back().symbol));
    EXPECT_EQ(law.measurements.size(), 6u);
    EXPECT_EQ(to_text(law.modes.at(0).outputs.at(0)), "xi_u1");
    ASSERT_EQ(law.references.size(), 2u);
    EXPECT_EQ(law.references[0].derivatives.size(), 5u);  // y_d and its derivatives up to the 4th
    // derivation.md states the extension.
    std::string report;
    for (const ReportItem& item : law.report) report += item.text + "\n";
    EXPECT_NE(report.find("Dynamic extension"), std::string::npos);
    EXPECT_NE(report.find("relative degrees 4, 4 (sum 8)"), std::string::npos) << report;
    EXPECT_NE(report.find("singular set"), std::string::npos) << report;
}

// ---------------------------------------------------------------- closed loops

using Vec = std::vector<double>;

template <typename V>
Vec vec(const V& v, size_t n) {
    Vec out(n);
    for (size_t i = 0; i < n; ++i) out[i] = v[i];
    return out;
}

Vec rk4(const std::function<Vec(const Vec&, double)>& f, const Vec& x, double t, double h) {
    auto plus = [](Vec a, const Vec& b, double s) {
        for (size_t i = 0; i < a.size(); ++i) a[i] += s * b[i];
        return a;
    };
    const Vec k1 = f(x, t), k2 = f(plus(x, k1, h / 2), t + h / 2), k3 = f(plus(x, k2, h / 2), t + h / 2), k4 = f(plus(x, k3, h), t + h);
    Vec next = x;
    for (size_t i = 0; i < x.size(); ++i) next[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    return next;
}

// The solution of the error dynamics prod (s - p_k) e = 0 from e^(j)(0), j < r
// (distinct real poles): sum_k c_k exp(p_k t), the c_k from the Vandermonde system.
struct LinearError {
    std::vector<double> poles, c;
    LinearError(std::vector<double> p, const std::vector<double>& derivatives) : poles(std::move(p)) {
        const size_t r = poles.size();
        std::vector<std::vector<double>> V(r, std::vector<double>(r + 1));
        for (size_t j = 0; j < r; ++j) {
            for (size_t k = 0; k < r; ++k) V[j][k] = std::pow(poles[k], static_cast<double>(j));
            V[j][r] = derivatives[j];
        }
        for (size_t col = 0; col < r; ++col) {  // Gauss-Jordan with partial pivoting
            size_t best = col;
            for (size_t row = col; row < r; ++row)
                if (std::abs(V[row][col]) > std::abs(V[best][col])) best = row;
            std::swap(V[col], V[best]);
            for (size_t row = 0; row < r; ++row)
                if (row != col) {
                    const double f = V[row][col] / V[col][col];
                    for (size_t k = col; k <= r; ++k) V[row][k] -= f * V[col][k];
                }
        }
        for (size_t k = 0; k < r; ++k) c.push_back(V[k][r] / V[k][k]);
    }
    double operator()(double t) const {
        double e = 0;
        for (size_t k = 0; k < poles.size(); ++k) e += c[k] * std::exp(poles[k] * t);
        return e;
    }
};

// A reference: per output, y_d^(k)(t) for k = 0..r.
using ReferenceAt = std::function<std::vector<std::vector<double>>(double)>;

// The output errors' derivatives e^(k) = L_f^k h - y_d^(k) at the extended
// state s (GiNaC's Lie derivatives on the extended model), k < r.
std::vector<std::vector<double>> error_derivatives(const Analyses::Extended& extended, const Vec& s, const std::vector<std::vector<double>>& yd) {
    const Model& m = extended.extension.model;
    lst point = m.parameter_values();
    for (size_t i = 0; i < m.states.size(); ++i) point.append(m.states[i].symbol == s[i]);
    const Derivation& d = extended.analyses->derivation();
    std::vector<std::vector<double>> out;
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        out.emplace_back();
        for (int k = 0; k < *d.outputs[i].relative_degree; ++k) out.back().push_back(at(d.outputs[i].lie_f[static_cast<size_t>(k)], point) - yd[i][static_cast<size_t>(k)]);
    }
    return out;
}

struct LoopResult {
    double deviation = 0;      // largest |e(t) - e_lin(t)| over the run and the outputs
    double initial_error = 0;  // |(e, e', ..., e^(r-1))(0)| over every output
    double final_error = 0;    // largest |y - y_d| at the end
    bool finite = true;
};

// Continuous time: the law at every RK4 stage, its states integrated with the
// plant's. `law(s, t)` gives the plant's input and the controller states' rates.
LoopResult continuous_loop(const Analyses::Extended& extended, const Vec& start, const ReferenceAt& reference,
                           const std::function<Vec(const Vec&, double)>& closed_rate, const std::function<Vec(const Vec&)>& outputs,
                           const std::vector<std::vector<double>>& poles, double duration, double h) {
    LoopResult r;
    const auto e0 = error_derivatives(extended, start, reference(0));
    std::vector<LinearError> linear;
    for (size_t i = 0; i < e0.size(); ++i) {
        linear.emplace_back(poles[i], e0[i]);
        for (double v : e0[i]) r.initial_error += v * v;
    }
    r.initial_error = std::sqrt(r.initial_error);
    Vec s = start;
    const long steps = std::lround(duration / h);
    for (long k = 1; k <= steps && r.finite; ++k) {
        s = rk4(closed_rate, s, static_cast<double>(k - 1) * h, h);
        const double t = static_cast<double>(k) * h;
        const Vec y = outputs(s);
        const auto yd = reference(t);
        for (size_t i = 0; i < y.size(); ++i) {
            r.finite = r.finite && std::isfinite(y[i]);
            r.deviation = std::max(r.deviation, std::abs(y[i] - yd[i][0] - linear[i](t)));
            if (k == steps) r.final_error = std::max(r.final_error, std::abs(y[i] - yd[i][0]));
        }
    }
    return r;
}

// A circle of radius R at angular rate W, centred at (cx, cy), and its derivatives up to order r.
std::vector<double> circle(double R, double W, double t, int r, bool sine, double centre) {
    std::vector<double> d;
    for (int k = 0; k <= r; ++k) {
        // d^k/dt^k of R cos(W t) (or R sin(W t)): R W^k cos(W t + k pi/2).
        const double phase = W * t + k * M_PI / 2 - (sine ? M_PI / 2 : 0.0);
        d.push_back(R * std::pow(W, k) * std::cos(phase) + (k == 0 ? centre : 0.0));
    }
    return d;
}

namespace uni = unicycle::tracking;

uni::Reference<double> unicycle_reference(double t) {
    uni::Reference<double> r{};
    const auto x = circle(2, 0.5, t, 2, false, 0), y = circle(2, 0.5, t, 2, true, 0);
    for (size_t k = 0; k < 3; ++k) {
        r.x_pos[k] = x[k];
        r.y_pos[k] = y[k];
    }
    return r;
}

TEST(DynamicExtensionLoop, UnicycleFollowsTheLinearErrorDynamicsOnACircle) {
    const Model model = parse_spec_file(spec_path("unicycle"));
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const unicycle::Params<double> p{};
    const uni::Gains<double> c{};
    auto closed = [&](const Vec& s, double t) {
        const unicycle::StateVector<double> x{s[0], s[1], s[2]};
        uni::Memory<double> memory{};
        memory.xi_v = s[3];
        const auto r = unicycle_reference(t);
        const auto out = uni::evaluate(p, c, x, r, memory);
        const auto dx = unicycle::rate(p, x, out.u, {});
        const auto dz = uni::controller_rates(p, c, x, r, out.u, uni::ControllerStateVector<double>{s[3]});
        return Vec{dx[0], dx[1], dx[2], dz[0]};
    };
    auto outputs = [](const Vec& s) { return Vec{s[0], s[1]}; };
    const ReferenceAt reference = [](double t) {
        return std::vector<std::vector<double>>{circle(2, 0.5, t, 2, false, 0), circle(2, 0.5, t, 2, true, 0)};
    };
    // Off the circle, heading off the tangent, slower than the reference's 1 m/s.
    const LoopResult r = continuous_loop(extended, {2.4, -0.3, 1.2, 0.8}, reference, closed, outputs, {{-2, -3}, {-2, -3}}, 8.0, 1e-3);
    EXPECT_TRUE(r.finite);
    EXPECT_GT(r.initial_error, 0.3);
    RecordProperty("deviation_over_initial_error", fmt_g(r.deviation / r.initial_error));
    RecordProperty("final_error", fmt_g(r.final_error));
    EXPECT_LE(r.deviation, 1e-9 * r.initial_error);
    EXPECT_LT(r.final_error, 1e-4);
}

TEST(DynamicExtensionLoop, UnicycleSampledAt100HzTracksTheCircle) {
    const unicycle::Params<double> p{};
    const uni::Gains<double> c{};
    uni::Memory<double> memory{};
    EXPECT_EQ(memory.xi_v, 1.0);  // the [operating_point]'s speed
    memory.xi_v = 0.8;
    Vec s{2.4, -0.3, 1.2};
    const double period = 0.01, h = 0.001;
    double late = 0;
    for (int k = 0; k < 1000; ++k) {
        const double t = k * period;
        const unicycle::StateVector<double> x{s[0], s[1], s[2]};
        const auto out = uni::step(p, c, x, unicycle_reference(t), memory, period);
        ASSERT_EQ(out.mode, uni::Mode::regular) << "t = " << t;
        for (int j = 0; j < 10; ++j)
            s = rk4([&](const Vec& q, double) {
                        const auto dx = unicycle::rate(p, unicycle::StateVector<double>{q[0], q[1], q[2]}, out.u, {});
                        return Vec{dx[0], dx[1], dx[2]};
                    }, s, t + j * h, h);
        const auto r = unicycle_reference(t + period);
        if (t >= 5) late = std::max(late, std::hypot(s[0] - r.x_pos[0], s[1] - r.y_pos[0]));
    }
    RecordProperty("late_error", fmt_g(late));
    EXPECT_LT(late, 1e-3) << "within 1 mm of the circle after 5 s, sampled at 100 Hz";
}

namespace pv = pvtol::tracking;

std::vector<std::vector<double>> pvtol_reference_values(double t) {
    return {circle(1, 0.5, t, 4, false, 0), circle(1, 0.5, t, 4, true, 2)};
}

pv::Reference<double> pvtol_reference(double t) {
    pv::Reference<double> r{};
    const auto v = pvtol_reference_values(t);
    for (size_t k = 0; k < 5; ++k) {
        r.y1[k] = v[0][k];
        r.y2[k] = v[1][k];
    }
    return r;
}

TEST(DynamicExtensionLoop, PvtolFollowsTheLinearErrorDynamicsOnACircle) {
    const Model model = parse_spec_file(spec_path("pvtol"));
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const pvtol::Params<double> p{};
    const pv::Gains<double> c{};
    auto closed = [&](const Vec& s, double t) {
        pvtol::StateVector<double> x{};
        for (size_t i = 0; i < 6; ++i) x[i] = s[i];
        pv::Memory<double> memory{};
        memory.xi_u1 = s[6];
        memory.xi_u1_1 = s[7];
        const auto r = pvtol_reference(t);
        const auto out = pv::evaluate(p, c, x, r, memory);
        const auto dx = pvtol::rate(p, x, out.u, {});
        const auto dz = pv::controller_rates(p, c, x, r, out.u, pv::ControllerStateVector<double>{s[6], s[7]});
        Vec d = vec(dx, 6);
        d.push_back(dz[0]);
        d.push_back(dz[1]);
        return d;
    };
    auto outputs = [&](const Vec& s) {
        pvtol::StateVector<double> x{};
        for (size_t i = 0; i < 6; ++i) x[i] = s[i];
        const auto y = pvtol::outputs(p, x);
        return Vec{y[0], y[1]};
    };
    // Near hover, off the circle's start (1, 2), tilted.
    const LoopResult r = continuous_loop(extended, {0.7, 1.8, 0.1, 0.0, 0.2, -0.1, 9.5, 0.0}, pvtol_reference_values, closed,
                                         outputs, {{-2, -2.5, -3, -3.5}, {-2, -2.5, -3, -3.5}}, 10.0, 1e-3);
    EXPECT_TRUE(r.finite);
    EXPECT_GT(r.initial_error, 0.3);
    RecordProperty("deviation_over_initial_error", fmt_g(r.deviation / r.initial_error));
    RecordProperty("final_error", fmt_g(r.final_error));
    EXPECT_LE(r.deviation, 1e-9 * r.initial_error);
    EXPECT_LT(r.final_error, 1e-3);
}

TEST(DynamicExtensionLoop, PvtolSampledAt200HzTracksTheCircle) {
    const pvtol::Params<double> p{};
    const pv::Gains<double> c{};
    pv::Memory<double> memory{};
    Vec s{0.7, 1.8, 0.1, 0.0, 0.2, -0.1};
    const double period = 0.005, h = 0.0005;
    double late = 0;
    for (int k = 0; k < 2000; ++k) {
        const double t = k * period;
        pvtol::StateVector<double> x{};
        for (size_t i = 0; i < 6; ++i) x[i] = s[i];
        const auto out = pv::step(p, c, x, pvtol_reference(t), memory, period);
        ASSERT_EQ(out.mode, pv::Mode::regular) << "t = " << t;
        for (int j = 0; j < 10; ++j)
            s = rk4([&](const Vec& q, double) {
                        pvtol::StateVector<double> xq{};
                        for (size_t i = 0; i < 6; ++i) xq[i] = q[i];
                        const auto dx = pvtol::rate(p, xq, out.u, {});
                        return vec(dx, 6);
                    }, s, t + j * h, h);
        pvtol::StateVector<double> xe{};
        for (size_t i = 0; i < 6; ++i) xe[i] = s[i];
        const auto y = pvtol::outputs(p, xe);
        const auto r = pvtol_reference_values(t + period);
        if (t >= 6) late = std::max(late, std::hypot(y[0] - r[0][0], y[1] - r[1][0]));
    }
    RecordProperty("late_error", fmt_g(late));
    EXPECT_LT(late, 2e-3) << "within 2 mm of the circle after 6 s, sampled at 200 Hz";
}

// step() advances the integrators exactly with w held over the period (a
// zero-order hold of the new input, as of the plant's inputs).
TEST(DynamicExtensionLoop, StepAdvancesTheIntegratorsExactly) {
    {
        const unicycle::Params<double> p{};
        const uni::Gains<double> c{};
        uni::Memory<double> memory{};
        memory.xi_v = 0.8;
        const unicycle::StateVector<double> x{2.4, -0.3, 1.2};
        const auto r = unicycle_reference(0.3);
        const auto out = uni::evaluate(p, c, x, r, memory);
        const auto control = uni::step(p, c, x, r, memory, 0.01);
        EXPECT_EQ(control.u[0], 0.8);
        EXPECT_EQ(control.w_v, out.w_v);
        EXPECT_NEAR(memory.xi_v, 0.8 + 0.01 * out.w_v, 1e-15);
    }
    const pvtol::Params<double> p{};
    const pv::Gains<double> c{};
    pv::Memory<double> memory{};
    memory.xi_u1 = 9.5;
    memory.xi_u1_1 = 0.3;
    const pvtol::StateVector<double> x{0.7, 1.8, 0.1, 0.0, 0.2, -0.1};
    const auto r = pvtol_reference(0.2);
    const auto out = pv::evaluate(p, c, x, r, memory);
    const double dt = 0.005, w = out.w_u1;
    const auto control = pv::step(p, c, x, r, memory, dt);
    EXPECT_EQ(control.w_u1, w);
    EXPECT_NEAR(memory.xi_u1_1, 0.3 + dt * w, 1e-14);
    // xi_u1' = xi_u1_1 + 2 eps w_theta u2 with x and u held: the ramp integrated exactly.
    EXPECT_NEAR(memory.xi_u1, 9.5 + dt * 0.3 + dt * dt / 2 * w + dt * 2 * p.eps * x[5] * control.u[1], 1e-13);
}

// A reference that is not finite makes the new input w (and u) not finite: a
// fault, and the integrators keep their values (a NaN would stay in them for
// good). The fault test reads w itself, as it reads u.
TEST(DynamicExtensionLoop, NotFiniteNewInputIsAFault) {
    const unicycle::Params<double> p{};
    const uni::Gains<double> c{};
    uni::Memory<double> memory{};
    memory.xi_v = 0.8;
    auto r = unicycle_reference(0.3);
    r.x_pos[2] = std::numeric_limits<double>::infinity();  // w_v reads the reference's acceleration
    const auto out = uni::step(p, c, unicycle::StateVector<double>{2.4, -0.3, 1.2}, r, memory, 0.01);
    EXPECT_EQ(out.mode, uni::Mode::fault);
    EXPECT_EQ(memory.xi_v, 0.8);
    const std::string header = test::file_bytes(std::string(CTRLGEN_SOURCE_DIR) + "/generated/unicycle/tracking.hpp");
    EXPECT_NE(header.find("if (!ctrlgen::all_finite(out.u, out.w_v)) {"), std::string::npos);
}

namespace quad = quadrotor::tracking;

// A helix: a circle of radius 1 m at 0.5 rad/s, climbing at 0.2 m/s from 1 m, the yaw turning at 0.1 rad/s.
std::vector<std::vector<double>> helix(double t) {
    std::vector<double> z{1 + 0.2 * t, 0.2, 0, 0, 0}, yaw{0.1 * t, 0.1, 0};
    return {circle(1, 0.5, t, 4, false, 0), circle(1, 0.5, t, 4, true, 0), z, yaw};
}

quad::Reference<double> quadrotor_reference(double t) {
    quad::Reference<double> r{};
    const auto v = helix(t);
    for (size_t k = 0; k < 5; ++k) {
        r.x_pos[k] = v[0][k];
        r.y_pos[k] = v[1][k];
        r.z_pos[k] = v[2][k];
    }
    for (size_t k = 0; k < 3; ++k) r.yaw[k] = v[3][k];
    return r;
}

quadrotor::StateVector<double> quad_state(const Vec& s) {
    quadrotor::StateVector<double> x{};
    for (size_t i = 0; i < 12; ++i) x[i] = s[i];
    return x;
}

TEST(DynamicExtensionLoop, QuadrotorFollowsTheLinearErrorDynamicsOnAHelix) {
    const Model model = parse_spec_file(spec_path("quadrotor"));
    Analyses analyses(model);
    const auto& extended = analyses.dynamic_extension();
    const quadrotor::Params<double> p{};
    const quad::Gains<double> c{};
    bool regular = true;
    auto closed = [&](const Vec& s, double t) {
        const auto x = quad_state(s);
        quad::Memory<double> memory{};
        memory.xi_u1 = s[12];
        memory.xi_u1_1 = s[13];
        const auto r = quadrotor_reference(t);
        const auto out = quad::evaluate(p, c, x, r, memory);
        regular = regular && out.mode == quad::Mode::regular;
        const auto dx = quadrotor::rate(p, x, out.u, {});
        const auto dz = quad::controller_rates(p, c, x, r, out.u, quad::ControllerStateVector<double>{s[12], s[13]});
        Vec d = vec(dx, 12);
        d.push_back(dz[0]);
        d.push_back(dz[1]);
        return d;
    };
    auto outputs = [&](const Vec& s) { return vec(quadrotor::outputs(p, quad_state(s)), 4); };
    // Hovering off the helix's start (1, 0, 1), rolled and yawed a little, the thrust below the weight.
    const Vec start{0.6, 0.3, 0.8, 0.05, -0.04, 0.1, 0, 0, 0, 0, 0, 0, 6.0, 0.0};
    const LoopResult r = continuous_loop(extended, start, helix, closed, outputs,
                                         {{-2, -2.5, -3, -3.5}, {-2, -2.5, -3, -3.5}, {-2, -2.5, -3, -3.5}, {-2, -3}}, 10.0, 1e-3);
    EXPECT_TRUE(regular) << "the thrust stayed within its range";
    EXPECT_TRUE(r.finite);
    EXPECT_GT(r.initial_error, 0.3);
    RecordProperty("deviation_over_initial_error", fmt_g(r.deviation / r.initial_error));
    RecordProperty("final_error", fmt_g(r.final_error));
    EXPECT_LE(r.deviation, 1e-9 * r.initial_error);
    EXPECT_LT(r.final_error, 1e-3);
}

TEST(DynamicExtensionLoop, QuadrotorSampledAt200HzTracksTheHelix) {
    const quadrotor::Params<double> p{};
    const quad::Gains<double> c{};
    quad::Memory<double> memory{};
    EXPECT_EQ(memory.xi_u1, 6.3765);  // hover thrust, the [operating_point]'s
    Vec s{0.6, 0.3, 0.8, 0.05, -0.04, 0.1, 0, 0, 0, 0, 0, 0};
    const double period = 0.005, h = 0.0005;
    double late = 0;
    for (int k = 0; k < 2000; ++k) {
        const double t = k * period;
        const auto out = quad::step(p, c, quad_state(s), quadrotor_reference(t), memory, period);
        ASSERT_EQ(out.mode, quad::Mode::regular) << "t = " << t;
        for (int j = 0; j < 10; ++j)
            s = rk4([&](const Vec& q, double) { return vec(quadrotor::rate(p, quad_state(q), out.u, {}), 12); }, s, t + j * h, h);
        const auto y = quadrotor::outputs(p, quad_state(s));
        const auto r = helix(t + period);
        if (t >= 6)
            for (size_t i = 0; i < 4; ++i) late = std::max(late, std::abs(y[i] - r[i][0]));
    }
    RecordProperty("late_error", fmt_g(late));
    EXPECT_LT(late, 1e-3) << "within 1 mm (and 1 mrad of yaw) of the helix after 6 s, sampled at 200 Hz";
}

// Anti-windup: with the thrust at its limit (the spec's range [0, 15] N) the
// extension's integrators hold, as integral action does.
TEST(DynamicExtensionLoop, QuadrotorIntegratorsHoldWhileTheThrustIsLimited) {
    const quadrotor::Params<double> p{};
    const quad::Gains<double> c{};
    quad::Memory<double> memory{};
    memory.xi_u1 = 20;  // beyond the range: the applied thrust is 15
    memory.xi_u1_1 = 1;
    const auto x = quad_state({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0});
    const auto out = quad::step(p, c, x, quadrotor_reference(0), memory, 0.005);
    EXPECT_EQ(out.mode, quad::Mode::regular_saturated);
    EXPECT_EQ(out.u[0], 15.0);
    EXPECT_EQ(memory.xi_u1, 20.0);
    EXPECT_EQ(memory.xi_u1_1, 1.0);
    memory.xi_u1 = 7;  // inside: they move again
    const auto free = quad::step(p, c, x, quadrotor_reference(0), memory, 0.005);
    EXPECT_EQ(free.mode, quad::Mode::regular);
    EXPECT_NE(memory.xi_u1_1, 1.0);
}

}  // namespace
