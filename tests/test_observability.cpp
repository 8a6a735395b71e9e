// The observability analysis (analysis/observability.hpp) against closed
// forms derived by hand: the zero-bias bearing amb_flux3 with the gap
// measured (rank 3 except where the flux is 0), the pendulum with its angle
// measured (full rank everywhere), a plant observable only with input, a
// two-output plant (indices per output) and linear plants against the
// Kalman rank test; the normal form's Phi' times the rate against the
// chain's z' at random points; the rank and the scaled singular values at
// points.
#include "analysis/observability.hpp"

#include "emit/report.hpp"

#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"
#include "support.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <random>

namespace ctrlgen::test {
namespace {

using namespace GiNaC;

std::string textbook_observer_spec(const std::string& name) {
    return std::string(CTRLGEN_SOURCE_DIR) + "/tests/textbook/observers/" + name;
}

size_t output_index(const Model& m, const std::string& name) {
    for (size_t i = 0; i < m.outputs.size(); ++i)
        if (m.outputs[i].name == name) return i;
    ADD_FAILURE() << "no output " << name;
    return 0;
}

// Every state, input and parameter at a value (parameters at the spec's, as
// exact decimals), for observability_at() and numeric checks.
lst point_of(const Model& m, const std::vector<double>& states, const std::vector<double>& inputs) {
    lst p = m.exact_parameter_values();
    for (size_t i = 0; i < m.states.size(); ++i) p.append(m.states[i].symbol == exact_decimal(states[i]));
    for (size_t j = 0; j < m.inputs.size(); ++j) p.append(m.inputs[j].symbol == exact_decimal(inputs[j]));
    return p;
}

double value(const ex& e, const lst& at) { return to_double(e, at); }

// dPhi/dx (f + g u) = (z_2, ..., phi) + (L_g Phi) u, row by row, at random
// states and inputs: the normal form describes the plant.
void expect_normal_form_holds(const Model& m, const ObservabilityNormalForm& nf, double state_scale, unsigned seed) {
    ASSERT_TRUE(nf.available) << nf.diagnostic;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1, 1);
    const size_t n = m.states.size();
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<double> x(n), u(m.inputs.size());
        for (double& v : x) v = state_scale * unit(rng);
        for (double& v : u) v = unit(rng);
        const lst at = point_of(m, x, u);
        size_t row = 0;
        for (size_t chain = 0; chain < nf.indices.size(); ++chain)
            for (int k = 0; k < nf.indices[chain]; ++k, ++row) {
                double dz = 0;  // Phi_row' along the plant's rate
                for (size_t j = 0; j < n; ++j) {
                    double rate = value(m.f(static_cast<unsigned>(j), 0), at);
                    for (size_t i = 0; i < u.size(); ++i) rate += value(m.g(static_cast<unsigned>(j), static_cast<unsigned>(i)), at) * u[i];
                    dz += value(nf.jacobian(static_cast<unsigned>(row), static_cast<unsigned>(j)), at) * rate;
                }
                const bool last = k + 1 == nf.indices[chain];
                double chain_rate = last ? value(nf.last_rows[chain], at) : value(nf.coordinates[row + 1], at);
                for (size_t i = 0; i < u.size(); ++i)
                    chain_rate += value(nf.input_gains(static_cast<unsigned>(row), static_cast<unsigned>(i)), at) * u[i];
                EXPECT_TRUE(close(dz, chain_rate, 1e-10, 1e-12)) << "row " << row << " trial " << trial;
            }
    }
}

TEST(Observability, ZeroBiasBearingFromTheGapDropsWhereTheFluxIsZero) {
    const Compiled& c = compiled("amb_flux3.toml");
    const Model& m = c.model;
    const Observability o = observability(m, {output_index(m, "y")});
    EXPECT_EQ(o.codistribution.rank, 3u);
    EXPECT_TRUE(o.full_rank);
    EXPECT_EQ(o.codistribution.indices, std::vector<int>{3});
    // Rows dx1, dx2, (0, 0, 2|x3|/kappa): the determinant is 2|x3|/kappa.
    const ex x3 = m.states[2].symbol;
    ex kappa;
    for (const Definition& d : m.definitions)
        if (d.name == "kappa") kappa = d.expr;
    EXPECT_TRUE(same_expression(o.codistribution.determinant, 2 * abs(x3) / kappa));
    ASSERT_EQ(o.codistribution.drops.factors.size(), 1u);
    EXPECT_NE(o.codistribution.drops.factors[0].description.find("x3"), std::string::npos)
        << o.codistribution.drops.factors[0].description;
    EXPECT_FALSE(o.drops_everywhere);
    // The normal form: Phi = (x1, x2, x3 |x3| / kappa), the input in the last row only.
    const ObservabilityNormalForm& nf = o.normal_form;
    ASSERT_TRUE(nf.available) << nf.diagnostic;
    EXPECT_TRUE(same_expression(nf.coordinates[2], x3 * abs(x3) / kappa));
    EXPECT_TRUE(nf.inputs_in_last_rows_only);
    ASSERT_EQ(nf.singular_set.size(), 1u);
    EXPECT_TRUE(same_expression(nf.input_gains(2, 0), 2 * abs(x3) / (kappa * m.parameters[1].symbol)));
    expect_normal_form_holds(m, nf, 1e-4, 1);
    // The summary says where it drops.
    bool says = false;
    for (const std::string& s : o.summary) says = says || s.find("drops rank where") != std::string::npos;
    EXPECT_TRUE(says);
    // At a point: rank 2 on the set, 3 off it.
    EXPECT_EQ(observability_at(m, o, point_of(m, {1e-4, 0, 0}, {0})).rank, 2u);
    EXPECT_EQ(observability_at(m, o, point_of(m, {1e-4, 0, 2e-4}, {0})).rank, 3u);
    EXPECT_EQ(observability_at(m, o, point_of(m, {1e-4, 0, 0}, {0})).smallest_singular_value, 0.0);
}

TEST(Observability, PendulumFromTheAngleHasFullRankEverywhere) {
    const Compiled c = compile_spec(textbook_observer_spec("pendulum_angle.toml"));
    const Model& m = c.model;
    const Observability o = observability(m, {0});
    EXPECT_EQ(o.codistribution.rank, 2u);
    EXPECT_TRUE(o.codistribution.drops.factors.empty());
    EXPECT_TRUE(same_expression(o.codistribution.determinant, 1));
    ASSERT_TRUE(o.normal_form.available);
    EXPECT_TRUE(same_expression(o.normal_form.coordinates[1], m.states[1].symbol));
    EXPECT_TRUE(o.normal_form.inputs_in_last_rows_only);
    EXPECT_TRUE(o.normal_form.singular_set.empty());
    expect_normal_form_holds(m, o.normal_form, 3.0, 2);
    // Rows (1, 0) and (0, 1) scaled by the ranges' half-widths (3.5, 8) and
    // normalised: the identity, both singular values 1.
    const ObservabilityAtPoint at = observability_at(m, o, point_of(m, {0.3, -1}, {0.5}));
    EXPECT_EQ(at.rank, 2u);
    EXPECT_NEAR(at.smallest_singular_value, 1.0, 1e-12);
    EXPECT_NEAR(at.largest_singular_value, 1.0, 1e-12);
}

// x1' = x2 u, x2' = -x2: y = x1 sees x2 only through the input. Along
// f + g u the rows are (1, 0), (0, u): rank 2, dropping where u = 0; along
// the drift alone L_f h = 0: no normal form.
TEST(Observability, PlantObservableOnlyWithInput) {
    const Model m = parse_spec(R"spec(
name = "bilinear"
[[state]]
name = "x1"
rate = "x2*u"
[[state]]
name = "x2"
rate = "-x2"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
)spec", "bilinear.toml");
    const Observability o = observability(m, {0});
    EXPECT_EQ(o.codistribution.rank, 2u);
    EXPECT_TRUE(same_expression(o.codistribution.determinant, m.inputs[0].symbol));
    ASSERT_EQ(o.codistribution.drops.factors.size(), 1u);
    EXPECT_NE(o.codistribution.drops.factors[0].description.find("u"), std::string::npos);
    EXPECT_FALSE(o.normal_form.available);
    EXPECT_NE(o.normal_form.diagnostic.find("observable only with input"), std::string::npos) << o.normal_form.diagnostic;
    EXPECT_EQ(observability_at(m, o, point_of(m, {0.1, 0.2}, {0})).rank, 1u);
    EXPECT_EQ(observability_at(m, o, point_of(m, {0.1, 0.2}, {0.5})).rank, 2u);
}

// Two chains of integrators, y = (x1, x3): indices 2 and 2, the rows grouped by output.
TEST(Observability, TwoOutputsGiveTheirIndices) {
    const Model m = parse_spec(R"spec(
name = "two_chains"
[[state]]
name = "x1"
rate = "x2"
[[state]]
name = "x2"
rate = "u1 + x3^2"
[[state]]
name = "x3"
rate = "x4"
[[state]]
name = "x4"
rate = "u2 - sin(x1)"
[[input]]
name = "u1"
[[input]]
name = "u2"
[[output]]
name = "ya"
expr = "x1"
[[output]]
name = "yb"
expr = "x3"
)spec", "two_chains.toml");
    const Observability o = observability(m, {0, 1});
    EXPECT_EQ(o.codistribution.indices, (std::vector<int>{2, 2}));
    ASSERT_TRUE(o.normal_form.available);
    EXPECT_EQ(o.normal_form.coordinate_names, (std::vector<std::string>{"ya", "L_f ya", "yb", "L_f yb"}));
    EXPECT_TRUE(o.normal_form.inputs_in_last_rows_only);
    expect_normal_form_holds(m, o.normal_form, 2.0, 3);
    // A second sensor of the same thing (y = 2 x1 beside x1) adds no row: index 0, no chain.
    const Model twice = parse_spec(R"spec(
name = "twice"
[[state]]
name = "x1"
rate = "x2"
[[state]]
name = "x2"
rate = "u"
[[input]]
name = "u"
[[output]]
name = "ya"
expr = "x1"
[[output]]
name = "yb"
expr = "2*x1"
)spec", "twice.toml");
    const Observability redundant = observability(twice, {0, 1});
    EXPECT_EQ(redundant.codistribution.indices, (std::vector<int>{2, 0}));
    ASSERT_TRUE(redundant.normal_form.available);
    EXPECT_EQ(redundant.normal_form.indices, (std::vector<int>{2, 0}));
    expect_normal_form_holds(twice, redundant.normal_form, 1.0, 6);
    // Measured in the other order: the chains follow the measurements.
    const Observability swapped = observability(m, {1, 0});
    EXPECT_EQ(swapped.normal_form.coordinate_names, (std::vector<std::string>{"yb", "L_f yb", "ya", "L_f ya"}));
}

// An input above the last row, triangular (its gain a function of z1) and not.
TEST(Observability, InputsAboveTheLastRowAreJudgedTriangularOrNot) {
    const Model triangular = parse_spec(R"spec(
name = "tri"
[[state]]
name = "x1"
rate = "x2 + x1*u"
[[state]]
name = "x2"
rate = "-x1"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
)spec", "tri.toml");
    const Observability a = observability(triangular, {0});
    ASSERT_TRUE(a.normal_form.available);
    EXPECT_FALSE(a.normal_form.inputs_in_last_rows_only);
    EXPECT_EQ(a.normal_form.triangular, (std::vector<bool>{true, true}));
    expect_normal_form_holds(triangular, a.normal_form, 1.0, 4);
    const Model not_triangular = parse_spec(R"spec(
name = "nontri"
[[state]]
name = "x1"
rate = "x2 + x2*u"
[[state]]
name = "x2"
rate = "-x1"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
)spec", "nontri.toml");
    const Observability b = observability(not_triangular, {0});
    ASSERT_TRUE(b.normal_form.available);
    EXPECT_FALSE(b.normal_form.triangular[0]);
    EXPECT_NE(b.normal_form.input_dependence.find("only for some inputs"), std::string::npos);
    // u = -1 cancels x2 from y's rate: the codistribution drops where 1 + u = 0.
    ASSERT_EQ(b.codistribution.drops.factors.size(), 1u);
    EXPECT_EQ(observability_at(not_triangular, b, point_of(not_triangular, {0.2, 0.3}, {-1})).rank, 1u);
}

// x' = A x + B u, y = C x: the generic rank is the rank of [C; CA; CA^2],
// for an observable pair and one with an unobservable mode.
TEST(Observability, LinearPlantsAgreeWithTheKalmanRankTest) {
    struct Case {
        Eigen::Matrix3d A;
        Eigen::RowVector3d C;
    };
    Eigen::Matrix3d A1, A2;
    A1 << 0, 1, 0, 0, 0, 1, -2, -3, -4;
    A2 << -1, 0, 0, 0, -2, 1, 0, 0, -3;  // x1 decoupled from y = x2 + x3
    const std::vector<Case> cases{{A1, Eigen::RowVector3d(1, 0, 0)},
                                  {A2, Eigen::RowVector3d(0, 1, 1)},
                                  {A1, Eigen::RowVector3d(0, 1, 0)}};
    for (const Case& k : cases) {
        std::string spec = "name = \"linear\"\n";
        for (int i = 0; i < 3; ++i) {
            std::string rate;
            for (int j = 0; j < 3; ++j)
                if (k.A(i, j) != 0) rate += fmt::format("{}({})*x{}", rate.empty() ? "" : " + ", k.A(i, j), j + 1);
            if (i == 2) rate += " + u";
            if (rate.empty()) rate = "0";
            spec += fmt::format("[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i + 1, rate);
        }
        std::string y;
        for (int j = 0; j < 3; ++j)
            if (k.C(j) != 0) y += fmt::format("{}({})*x{}", y.empty() ? "" : " + ", k.C(j), j + 1);
        spec += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"" + y + "\"\n";
        const Model m = parse_spec(spec, "linear.toml");
        Eigen::Matrix3d O;
        O << k.C, k.C * k.A, k.C * k.A * k.A;
        const size_t kalman = static_cast<size_t>(Eigen::FullPivLU<Eigen::Matrix3d>(O).rank());
        const Observability o = observability(m, {0});
        EXPECT_EQ(o.codistribution.rank, kalman) << spec;
        EXPECT_EQ(o.full_rank, kalman == 3) << spec;
        if (kalman == 3) expect_normal_form_holds(m, o.normal_form, 1.0, 5);
        else EXPECT_FALSE(o.normal_form.available);
    }
}

TEST(Observability, MeasuredOutputsOfAnObserverTable) {
    const Compiled c = compile_spec(textbook_observer_spec("pendulum_angle.toml"));
    ASSERT_EQ(c.model.observers.size(), 1u);
    EXPECT_EQ(measured_outputs(c.model, c.model.observers[0]), std::optional<std::vector<size_t>>(std::vector<size_t>{0}));
    ControllerRequest unknown = c.model.observers[0];
    for (auto& [key, v] : unknown.keys.entries)
        if (key == "measurements") v.items[0].string = "nothing";
    EXPECT_FALSE(measured_outputs(c.model, unknown));
}

// The command line: analyze shows a section per [[observer]] and for
// --measure, eval the rank and the scaled singular values at the point; an
// unknown output is a usage error.
TEST(Observability, AnalyzeAndEvalShowIt) {
    const RunResult analyze = run_ctrlgen({"analyze", spec_path("amb_flux3.toml"), "--measure", "y", "--json"});
    ASSERT_EQ(analyze.exit_code, 0) << analyze.err;
    const nlohmann::json view = nlohmann::json::parse(analyze.out)["observability"];
    ASSERT_EQ(view.size(), 2u);  // the spec's [[observer]] `ekf`, then --measure
    EXPECT_EQ(view[0]["of"], "observer `ekf`");
    EXPECT_EQ(view[1]["of"], "--measure");
    for (const nlohmann::json& one : view) {
        EXPECT_EQ(one["rank"], 3);
        EXPECT_EQ(one["drops_where"], nlohmann::json::array({"x3 = 0"}));
        EXPECT_EQ(one["normal_form"]["rates"][2], "0 + (2*abs(x3)/(N*kappa))*u");
    }
    const RunResult text = run_ctrlgen({"analyze", textbook_observer_spec("pendulum_angle.toml")});
    ASSERT_EQ(text.exit_code, 0) << text.err;
    EXPECT_NE(text.out.find("observability (observer `hg`) from [angle]:"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("it has full rank everywhere"), std::string::npos) << text.out;
    const RunResult at_zero = run_ctrlgen({"eval", spec_path("amb_flux3.toml"), "--at", "x3=0", "--measure", "y", "--json"});
    ASSERT_EQ(at_zero.exit_code, 0) << at_zero.err;
    const nlohmann::json here = nlohmann::json::parse(at_zero.out)["observability"][1];
    EXPECT_EQ(here["rank"], 2);
    EXPECT_EQ(here["generic_rank"], 3);
    EXPECT_EQ(here["smallest_singular_value"], 0.0);
    const RunResult unknown = run_ctrlgen({"analyze", spec_path("amb_flux3.toml"), "--measure", "y,gap"});
    EXPECT_EQ(unknown.exit_code, 2);
    EXPECT_NE(unknown.err.find("--measure: `gap` is not an output of the model (outputs: y)"), std::string::npos) << unknown.err;
}

// derivation.md: a section per [[observer]] with the summary, the rows, the
// determinant and the normal form.
TEST(Observability, DerivationReportHasASectionPerObserver) {
    const Compiled c = compile_spec(textbook_observer_spec("pendulum_angle.toml"));
    const std::string report = derivation_report(c.model, c.derivation, nullptr, c.laws, c.observers);
    const size_t section = report.find("Observer `hg` (high_gain)");
    ASSERT_NE(section, std::string::npos) << report;
    const std::string rest = report.substr(section);
    EXPECT_NE(rest.find("### Observability of its measurements"), std::string::npos) << rest;
    EXPECT_NE(rest.find("generic rank 2 of 2"), std::string::npos) << rest;
    EXPECT_NE(rest.find("It has full rank everywhere"), std::string::npos) << rest;
    EXPECT_NE(rest.find("$$\\det = 1$$"), std::string::npos) << rest;
    EXPECT_NE(rest.find("$$z_{2} = \\omega$$"), std::string::npos) << rest;
    // The observer's own report: its gains and L_j = alpha_j / epsilon^j.
    EXPECT_NE(rest.find("| $\\epsilon$ | 0.05 |"), std::string::npos) << rest;
    EXPECT_NE(rest.find("$$L_{2} = \\frac{\\alpha_{angle,2}}{{\\epsilon}^{2}}$$"), std::string::npos) << rest;
    // The bearing's ekf gets one, saying where the rank drops; a spec without observers none.
    const Compiled& bearing = compiled("amb_flux3.toml");
    const std::string with_ekf = derivation_report(bearing.model, bearing.derivation, nullptr, bearing.laws, bearing.observers);
    const size_t ekf = with_ekf.find("Observer `ekf` (ekf)");
    ASSERT_NE(ekf, std::string::npos);
    EXPECT_NE(with_ekf.find("It drops rank where x3 = 0", ekf), std::string::npos);
    const Compiled& tank = compiled("tank_level.toml");
    EXPECT_EQ(derivation_report(tank.model, tank.derivation, nullptr, tank.laws, tank.observers).find("Observability of its measurements"),
              std::string::npos);
}

// An observer its method cannot build (here: x1 is not observable from y, so
// there is no normal form for a high-gain observer) is a refusal like a
// controller's: analyze lists it and the controller that names it as its
// estimator, and exits 0; generate exits 1 with the observer's message.
TEST(Observability, ARefusedObserverIsListedAndRefusesItsLaw) {
    const std::string spec = "name = \"unobservable\"\n"
                             "[[state]]\nname = \"x1\"\nrate = \"-x1\"\nrange = [-1, 1]\n"
                             "[[state]]\nname = \"x2\"\nrate = \"-x2 + u\"\nrange = [-1, 1]\n"
                             "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x2\"\n"
                             "[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\nmeasurements = [\"y\"]\npoles = [-1, -2]\nepsilon = 0.05\n"
                             "[[controller]]\nname = \"on_estimate\"\nmethod = \"io_linearization\"\npoles = [[-3]]\nestimator = \"hg\"\n"
                             "[[controller]]\nname = \"on_state\"\nmethod = \"io_linearization\"\npoles = [[-3]]\n";
    const ScratchDir dir;
    const std::string path = dir.write("unobservable.toml", spec);
    const RunResult analyze = run_ctrlgen({"analyze", path, "--json"});
    ASSERT_EQ(analyze.exit_code, 0) << analyze.err;
    const nlohmann::json view = nlohmann::json::parse(analyze.out);
    ASSERT_EQ(view["observers"].size(), 1u);
    const std::string refused = view["observers"][0]["refused"];
    EXPECT_NE(refused.find("unobservable.toml:15: [[observer]] `hg`"), std::string::npos) << refused;
    EXPECT_NE(refused.find("not observable from these outputs (rank 1 < n = 2)"), std::string::npos) << refused;
    ASSERT_EQ(view["controllers"].size(), 2u);
    const std::string law = view["controllers"][0]["refused"];
    EXPECT_NE(law.find("[[controller]] `on_estimate`: refused: its estimator, [[observer]] `hg`, was refused"), std::string::npos) << law;
    EXPECT_FALSE(view["controllers"][1].contains("refused")) << "the law on the state is generated";
    const RunResult text = run_ctrlgen({"analyze", path});
    EXPECT_NE(text.out.find("observer hg (high_gain): REFUSED"), std::string::npos) << text.out;
    const RunResult eval = run_ctrlgen({"eval", path, "--at", "x1=0"});
    ASSERT_EQ(eval.exit_code, 0) << eval.err;
    EXPECT_NE(eval.out.find("observer hg: refused:"), std::string::npos) << eval.out;
    const RunResult generate = run_ctrlgen({"generate", path, "-o", dir.file("out")});
    EXPECT_EQ(generate.exit_code, 1);
    EXPECT_NE(generate.err.find("[[observer]] `hg`: no observability normal form"), std::string::npos) << generate.err;
}

}  // namespace
}  // namespace ctrlgen::test
