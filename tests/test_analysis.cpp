// analysis/ on systems with known answers, none from the papers: Lie brackets,
// relative degrees (generic, at a point, undefined), decoupling matrices
// (regular, singular everywhere), normal forms and zero-dynamics verdicts.
#include "analysis/analyses.hpp"
#include "analysis/derivation.hpp"
#include "analysis/lie.hpp"
#include "spec/parse.hpp"
#include "symbolic/canonical.hpp"
#include "support.hpp"

#include <map>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::same_expression;

namespace {

const realsymbol x1("x1"), x2("x2"), x3("x3");

matrix column_of(std::initializer_list<ex> entries) {
    matrix m(static_cast<unsigned>(entries.size()), 1);
    unsigned i = 0;
    for (const ex& e : entries) m(i++, 0) = e;
    return m;
}

// A spec with the given states ("name: rate"), one input u (or more), outputs.
Model model_of(const std::string& body) {
    return parse_spec("name = \"m\"\n[parameters]\nk = 2\n" + body, "test.toml");
}

}  // namespace

TEST(Lie, BracketsOfThePendulum) {
    const lst x{x1, x2};
    const matrix f = column_of({x2, -sin(x1)}), g = column_of({0, 1});
    EXPECT_TRUE(same_expression(lie_derivative(x1, f, x), x2));
    EXPECT_TRUE(same_expression(lie_derivative(x1, f, x, 2), -sin(x1)));
    const matrix fg = lie_bracket(f, g, x);  // [f, g] = Dg f - Df g = (-1, 0)
    EXPECT_TRUE(same_expression(fg(0, 0), -1));
    EXPECT_TRUE(same_expression(fg(1, 0), 0));
    const matrix ad2 = ad(f, g, x, 2);  // [f, [f, g]] = (0, -cos x1)
    EXPECT_TRUE(same_expression(ad2(0, 0), 0));
    EXPECT_TRUE(same_expression(ad2(1, 0), -cos(x1)));
    // Antisymmetry.
    const matrix gf = lie_bracket(g, f, x);
    EXPECT_TRUE(same_expression(gf(0, 0), 1));
}

TEST(RelativeDegree, GenericAndAtAPoint) {
    // dx1 = x2, dx2 = x1 u: y = x1 has r = 2 except where x1 = 0.
    const lst x{x1, x2};
    const OutputDegree d = relative_degree(x1, column_of({x2, 0}), column_of({0, x1}), x);
    ASSERT_TRUE(d.relative_degree.has_value());
    EXPECT_EQ(*d.relative_degree, 2);
    EXPECT_TRUE(same_expression(d.lg_lf[0], x1));
    EXPECT_EQ(relative_degree_at(d, lst{x1 == 0.5, x2 == 0}).relative_degree, 2);
    const PointDegree at_zero = relative_degree_at(d, lst{x1 == 0, x2 == 1});
    EXPECT_FALSE(at_zero.relative_degree.has_value());
    EXPECT_NE(at_zero.diagnostic.find("vanishes here"), std::string::npos) << at_zero.diagnostic;
}

TEST(RelativeDegree, UndefinedWhenTheInputNeverReachesTheOutput) {
    // dx1 = u, dx2 = -x2: y = x2 never sees u.
    const lst x{x1, x2};
    const OutputDegree d = relative_degree(x2, column_of({0, -x2}), column_of({1, 0}), x);
    EXPECT_FALSE(d.relative_degree.has_value());
    EXPECT_NE(d.diagnostic.find("no input ever reaches"), std::string::npos);
}

TEST(Decoupling, SingularEverywhereIsReportedHonestly) {
    // Two inputs acting on one direction only: y1 = x1, y2 = x1 + x2.
    const Model m = model_of(
        "[[state]]\nname = \"x1\"\nrate = \"u1 + u2\"\n[[state]]\nname = \"x2\"\nrate = \"0\"\n"
        "[[input]]\nname = \"u1\"\n[[input]]\nname = \"u2\"\n"
        "[[output]]\nname = \"y1\"\nexpr = \"x1\"\n[[output]]\nname = \"y2\"\nexpr = \"x1 + x2\"\n");
    const Derivation d = derive(m);
    EXPECT_TRUE(d.decoupling.singular_everywhere);
    EXPECT_NE(d.decoupling.diagnostic.find("no vector relative degree"), std::string::npos) << d.decoupling.diagnostic;
    EXPECT_FALSE(d.normal_form.available);
}

TEST(Decoupling, LawLinearisesThePendulum) {
    const Model m = model_of(
        "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"-k*sin(x1) + u/k\"\n"
        "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n");
    const Derivation d = derive(m);
    ASSERT_TRUE(d.decoupling.defined);
    EXPECT_TRUE(d.decoupling.singular_set.empty());
    const realsymbol v("v");
    const ex k = m.parameters[0].symbol;
    const matrix u = linearizing_law(d.decoupling, column_of({v}));
    EXPECT_TRUE(same_expression(u(0, 0), k * (v + k * sin(m.states[0].symbol))));
    EXPECT_EQ(d.zero_dynamics.kind, ZeroDynamicsKind::none) << d.zero_dynamics.verdict;
    EXPECT_NE(d.zero_dynamics.verdict.find("no zero dynamics"), std::string::npos);
}

TEST(Decoupling, SingularSetOfAStateDependentGain) {
    // dx1 = x2, dx2 = (x1 - 1) u: A = x1 - 1, singular at x1 = 1.
    const Model m = model_of(
        "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"(x1 - 1)*u\"\n"
        "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n");
    const Derivation d = derive(m);
    ASSERT_EQ(d.decoupling.singular_set.size(), 1u);
    EXPECT_EQ(d.decoupling.singular_set[0].description, "x1 = 1");
}

TEST(NormalForm, StableAndUnstableZeroDynamics) {
    // dx1 = a x1 + x2, dx2 = u, y = x2: the zero dynamics are dx1 = a x1.
    auto verdict = [](const std::string& a) {
        const Model m = model_of("[[state]]\nname = \"x1\"\nrate = \"" + a + "*x1 + x2\"\n[[state]]\nname = \"x2\"\n"
                                 "rate = \"u\"\n[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x2\"\n");
        return derive(m);
    };
    const Derivation stable = verdict("-3");
    ASSERT_TRUE(stable.normal_form.available) << stable.normal_form.diagnostic;
    EXPECT_EQ(stable.zero_dynamics.kind, ZeroDynamicsKind::stable) << stable.zero_dynamics.verdict;
    ASSERT_EQ(stable.normal_form.zero_dynamics.size(), 1u);
    EXPECT_TRUE(same_expression(stable.normal_form.zero_dynamics[0], -3 * stable.normal_form.z.op(1)));
    ASSERT_EQ(stable.zero_dynamics.eigenvalues.size(), 1u);
    EXPECT_NEAR(stable.zero_dynamics.eigenvalues[0].real(), -3, 1e-12);
    EXPECT_EQ(stable.zero_dynamics.method, "symbolic");
    const Derivation unstable = verdict("2");
    EXPECT_EQ(unstable.zero_dynamics.kind, ZeroDynamicsKind::unstable);
    EXPECT_NE(unstable.zero_dynamics.verdict.find("UNSTABLE"), std::string::npos);
}

TEST(NormalForm, CoordinatesAreADiffeomorphism) {
    // The inverse x(z) composed with z(x) is the identity, here on a nonlinear output.
    const Model m = model_of(
        "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"-x1\"\n[[state]]\nname = \"x3\"\n"
        "rate = \"u - x3\"\n[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"(1 + x1^2)*x3\"\n");
    const Derivation d = derive(m);
    const NormalForm& nf = d.normal_form;
    ASSERT_TRUE(nf.available) << nf.diagnostic;
    ASSERT_EQ(nf.coordinates.size(), 3u);
    lst z_of_x;
    for (size_t i = 0; i < 3; ++i) z_of_x.append(nf.z.op(i) == nf.coordinates[i]);
    for (const ex& eq : nf.inverse) EXPECT_TRUE(same_expression(eq.op(1).subs(z_of_x), eq.op(0)));
    // Internal dynamics of a harmonic oscillator: marginal, not asymptotically stable.
    EXPECT_EQ(d.zero_dynamics.kind, ZeroDynamicsKind::marginal) << d.zero_dynamics.verdict;
    EXPECT_NE(d.zero_dynamics.verdict.find("marginal"), std::string::npos) << d.zero_dynamics.verdict;
}

// x1' = 1 + x2 u, x2' = u, y = x1: A = x2 vanishes at the origin, which made
// analyze, eval and generate fail with "division by zero". The origin is not
// an equilibrium either: no point has 1 + x2 u = 0 with u = 0, so the
// verdict is undecided, for that reason.
TEST(NormalForm, SingularAtTheOriginIsReportedNotAFailure) {
    const Model m = model_of("[[state]]\nname = \"x1\"\nrate = \"1 + x2*u\"\n[[state]]\nname = \"x2\"\nrate = \"u\"\n"
                             "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n");
    const Derivation d = derive(m);
    ASSERT_TRUE(d.normal_form.available) << d.normal_form.diagnostic;
    EXPECT_EQ(d.zero_dynamics.kind, ZeroDynamicsKind::undecided);
    EXPECT_NE(d.zero_dynamics.verdict.find("no equilibrium with the outputs at their set point"), std::string::npos)
        << d.zero_dynamics.verdict;
    ASSERT_EQ(d.at_origin.size(), 1u);
    EXPECT_FALSE(d.at_origin[0].relative_degree);
    EXPECT_NE(d.at_origin[0].diagnostic.find("singular set"), std::string::npos) << d.at_origin[0].diagnostic;
}

// y = x1^x2 at the origin: pow(0, 0). The relative degree there is
// undefined, with the reason, instead of an exception.
TEST(RelativeDegree, AtAPointWhereTheOutputCannotBeEvaluated) {
    const Model m = model_of("[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"u\"\n"
                             "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1^x2\"\n");
    const Derivation d = derive(m);
    ASSERT_EQ(d.at_origin.size(), 1u);
    EXPECT_FALSE(d.at_origin[0].relative_degree);
    // L_g h = log(x1) x1^x2: GiNaC meets log(0) or pow(0, 0) first, as its
    // term order has it, so the message names neither (one message in every run).
    EXPECT_EQ(d.at_origin[0].diagnostic, "cannot be evaluated at this point: L_g1 L_f^0 h has no real value here");
}

// Facts of specs/amb_flux3.toml and specs/amb_selfsensing4.toml that
// tests/test_cli.cpp checked through `analyze --json` and `eval --json`, here
// on Analyses itself (the CLI tests keep what the CLI adds: keys, the
// printed form, that eval prints these values at its point).
namespace {

// The two specs share these values.
constexpr double kM = 2.5, kMu0 = 1.25e-6, kAg = 0.0014, kN = 108, kS0 = 0.00058;
constexpr double kKappa = kM * kMu0 * kAg;

// The spec's parameter values and the states given (the others 0), as eval takes a point.
lst point_of(const Model& m, const std::map<std::string, double>& states) {
    lst point = m.parameter_values();
    for (const State& s : m.states) point.append(s.symbol == (states.count(s.name) ? states.at(s.name) : 0.0));
    return point;
}

ex state_of(const Model& m, const std::string& name) { return m.states[static_cast<size_t>(m.state_index(m.find(name)->symbol))].symbol; }

}  // namespace

// f = [x2, x3|x3|/kappa, 0], g = [0, 0, 1/N], L_f^k h = [x1, x2, x3|x3|/kappa, 0],
// L_g L_f^2 h = 2|x3|/(N kappa), the definition kappa = m mu0 Ag kept by name;
// their values at x1 = 0.00025, x3 = 1e-6 (was Cli.AnalyzeJson and Cli.EvalNumbersMatchTheHandComputation).
TEST(AnalysesOfSpecs, Flux3DerivationIsTheHandComputation) {
    const Model m = parse_spec_file(ctrlgen::test::spec_path("amb_flux3.toml"));
    Analyses analyses(m);
    const Derivation& d = analyses.derivation();
    ASSERT_EQ(d.outputs.size(), 1u);
    EXPECT_EQ(d.output_names, std::vector<std::string>{"y"});
    const OutputDegree& y = d.outputs[0];
    EXPECT_EQ(y.relative_degree, 3);
    ASSERT_EQ(m.definitions.size(), 1u);
    EXPECT_EQ(m.definitions[0].name, "kappa");
    EXPECT_EQ(to_text(y.lie_f.at(2)), "abs(x3)*x3/kappa");
    EXPECT_EQ(to_text(d.decoupling.A(0, 0)), "2*abs(x3)/(N*kappa)");
    const ex X1 = state_of(m, "x1"), X2 = state_of(m, "x2"), X3 = state_of(m, "x3");
    const ex N = m.find("N")->symbol, kappa_by_value = m.find("m")->symbol * m.find("mu0")->symbol * m.find("Ag")->symbol;
    const std::vector<ex> lie = {X1, X2, X3 * abs(X3) / kappa_by_value, 0};
    ASSERT_EQ(y.lie_f.size(), 4u);
    for (size_t k = 0; k < 4; ++k) EXPECT_TRUE(same_expression(y.lie_f[k], lie[k])) << k;
    ASSERT_EQ(y.lg_lf.size(), 1u);
    EXPECT_TRUE(same_expression(y.lg_lf[0], 2 * abs(X3) / (N * kappa_by_value)));
    EXPECT_TRUE(same_expression(d.decoupling.A(0, 0), 2 * abs(X3) / (N * kappa_by_value)));
    // At the point, in numbers worked out by hand.
    const double x1 = 0.00025, x3 = 1e-6, force = x3 * std::abs(x3) / kKappa, lg_lf = 2 * std::abs(x3) / (kN * kKappa);
    const lst at = point_of(m, {{"x1", x1}, {"x3", x3}});
    const std::vector<double> f = {0, force, 0}, g = {0, 0, 1 / kN}, lie_at = {x1, 0, force, 0};
    for (unsigned i = 0; i < 3; ++i) {
        EXPECT_TRUE(ctrlgen::test::close(to_double(m.f(i, 0), at), f[i], 1e-12)) << "f " << i;
        EXPECT_TRUE(ctrlgen::test::close(to_double(m.g(i, 0), at), g[i], 1e-12)) << "g " << i;
    }
    for (size_t k = 0; k < 4; ++k) EXPECT_TRUE(ctrlgen::test::close(to_double(y.lie_f[k], at), lie_at[k], 1e-12)) << "lie_f " << k;
    EXPECT_TRUE(ctrlgen::test::close(to_double(y.lg_lf[0], at), lg_lf, 1e-12));
    EXPECT_TRUE(ctrlgen::test::close(to_double(d.decoupling.A(0, 0), at), lg_lf, 1e-12));
    EXPECT_EQ(relative_degree_at(y, at).relative_degree, 3);
}

// On x3 = 0 L_g L_f^2 h = 0: no relative degree there, and the diagnostic
// says the point is on the singular set (was Cli.EvalOnTheSingularSet).
TEST(AnalysesOfSpecs, Flux3HasNoRelativeDegreeOnTheSingularSet) {
    const Model m = parse_spec_file(ctrlgen::test::spec_path("amb_flux3.toml"));
    Analyses analyses(m);
    const OutputDegree& y = analyses.derivation().outputs[0];
    const lst at = point_of(m, {{"x1", 0.00025}});
    const PointDegree there = relative_degree_at(y, at);
    EXPECT_FALSE(there.relative_degree.has_value());
    EXPECT_NE(there.diagnostic.find("singular set"), std::string::npos) << there.diagnostic;
    EXPECT_EQ(to_double(y.lg_lf[0], at), 0.0);
}

// The currents i1 = 2(s0 - x1) x3/(Ag N mu0), i2 = 2(s0 + x1) x4/(Ag N mu0):
// each has relative degree 1 and only its own coil's voltage reaches it
// (was Cli.SelfSensing4DecouplingMatrixIsDiagonal).
TEST(AnalysesOfSpecs, SelfSensing4DecouplingMatrixIsDiagonal) {
    const Model m = parse_spec_file(ctrlgen::test::spec_path("amb_selfsensing4.toml"));
    Analyses analyses(m);
    const Derivation& d = analyses.derivation();
    ASSERT_EQ(d.outputs.size(), 2u);
    EXPECT_EQ(d.outputs[0].relative_degree, 1);
    EXPECT_EQ(d.outputs[1].relative_degree, 1);
    const double x1 = 1e-4;
    const lst at = point_of(m, {{"x1", x1}, {"x3", 1e-4}, {"x4", 2e-4}});
    const matrix& A = d.decoupling.A;
    EXPECT_TRUE(ctrlgen::test::close(to_double(A(0, 0), at), 2 * (kS0 - x1) / (kAg * kN * kN * kMu0), 1e-12));
    EXPECT_TRUE(A(0, 1).is_zero());
    EXPECT_TRUE(A(1, 0).is_zero());
    EXPECT_TRUE(ctrlgen::test::close(to_double(A(1, 1), at), 2 * (kS0 + x1) / (kAg * kN * kN * kMu0), 1e-12));
}

// Two outputs that one combination of the inputs drives: det A = 0
// identically, rank 1 of 2; amb_flux3's is regular (was
// Cli.EvalSaysWhenTheDecouplingMatrixIsSingularEverywhere).
TEST(AnalysesOfSpecs, DecouplingSingularEverywhereSaysItsRank) {
    const Model m = model_of(
        "[[state]]\nname = \"x1\"\nrate = \"u1 + u2\"\n[[state]]\nname = \"x2\"\nrate = \"u1 + u2\"\n"
        "[[input]]\nname = \"u1\"\n[[input]]\nname = \"u2\"\n"
        "[[output]]\nname = \"y1\"\nexpr = \"x1\"\n[[output]]\nname = \"y2\"\nexpr = \"x2\"\n");
    Analyses analyses(m);
    const Decoupling& singular = analyses.derivation().decoupling;
    EXPECT_TRUE(singular.singular_everywhere);
    EXPECT_NE(singular.diagnostic.find("det A = 0 identically, rank 1 < 2"), std::string::npos) << singular.diagnostic;
    const Model flux3 = parse_spec_file(ctrlgen::test::spec_path("amb_flux3.toml"));
    Analyses regular(flux3);
    EXPECT_FALSE(regular.derivation().decoupling.singular_everywhere);
    EXPECT_EQ(regular.derivation().decoupling.diagnostic, "");
}
