// analysis/ on systems with known answers, none from the papers: Lie brackets,
// relative degrees (generic, at a point, undefined), decoupling matrices
// (regular, singular everywhere), normal forms and zero-dynamics verdicts.
#include "analysis/derivation.hpp"
#include "analysis/lie.hpp"
#include "spec/parse.hpp"
#include "support.hpp"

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
