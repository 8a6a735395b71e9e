// analysis/flatness: the codistributions H_k of eq. (25), Brunovsky chains,
// flat outputs and their verifier, on the fourth-order bearing of section
// 3.2.2 and on systems with known answers that are not from the papers.
#include "analysis/analyses.hpp"
#include "analysis/flatness.hpp"
#include "analysis/lie.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/function_algebra.hpp"
#include "symbolic/numeric_form.hpp"
#include "synthesis/law.hpp"

#include <cmath>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::same_expression;

namespace {

matrix column_of(std::initializer_list<ex> entries) {
    matrix m(static_cast<unsigned>(entries.size()), 1);
    unsigned i = 0;
    for (const ex& e : entries) m(i++, 0) = e;
    return m;
}

// g from its columns g_1, ..., g_m.
matrix columns_of(std::initializer_list<matrix> columns) {
    const unsigned n = columns.begin()->rows();
    matrix g(n, static_cast<unsigned>(columns.size()));
    unsigned j = 0;
    for (const matrix& c : columns) {
        for (unsigned i = 0; i < n; ++i) g(i, j) = c(i, 0);
        ++j;
    }
    return g;
}

::testing::AssertionResult form_is(const OneForm& omega, std::initializer_list<ex> expected, const lst& x) {
    if (omega.coefficients.size() != expected.size())
        return ::testing::AssertionFailure() << "wrong length: " << to_text(omega, x);
    size_t i = 0;
    for (const ex& e : expected) {
        if (!vanishes(omega.coefficients[i] - e))
            return ::testing::AssertionFailure() << to_text(omega, x) << ": coefficient of d" << to_text(x.op(i))
                                                 << " is not " << to_text(e);
        ++i;
    }
    return ::testing::AssertionSuccess();
}

std::vector<std::string> descriptions(const std::vector<SingularFactor>& set) {
    std::vector<std::string> out;
    for (const SingularFactor& s : set) out.push_back(s.description);
    return out;
}

std::vector<int> lengths(const FlatnessAnalysis& a) {
    std::vector<int> out;
    for (const Chain& c : a.chains) out.push_back(c.length);
    return out;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace

// ---------------------------------------------------------------------------
// The paper's system: eqs. (26)-(28) and the two choices of section 3.2.2.

TEST(Flatness, SelfSensingBearingHasTheChainsOfSection322) {
    const Model& model = ctrlgen::test::compiled("amb_selfsensing4.toml").model;
    const lst x = model.state_symbols();
    const ex x1 = x.op(0), x3 = x.op(2), x4 = x.op(3);
    const FlatnessAnalysis a = flatness(model.f, model.g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    // H_2 is the annihilator of g = (e3, e4)/N: span{dx1, dx2} (27); H_3 = span{dx1} (26).
    EXPECT_EQ(a.dimensions, (std::vector<int>{4, 2, 1, 0}));
    ASSERT_EQ(a.H[1].dimension(), 2u);
    EXPECT_TRUE(form_is(a.H[1].basis[0], {1, 0, 0, 0}, x));
    EXPECT_TRUE(form_is(a.H[1].basis[1], {0, 1, 0, 0}, x));
    ASSERT_EQ(a.H[2].dimension(), 1u);
    EXPECT_TRUE(form_is(a.H[2].basis[0], {1, 0, 0, 0}, x));
    for (const Codistribution& H : a.H) EXPECT_TRUE(H.integrable);
    // dim H_k - dim H_(k+1) = 2, 1, 1 chains of length >= 1, 2, 3: lengths 3 and 1.
    EXPECT_EQ(lengths(a), (std::vector<int>{3, 1}));
    EXPECT_TRUE(form_is(a.chains[0].start, {1, 0, 0, 0}, x));
    EXPECT_TRUE(form_is(a.chains[1].start, {0, 0, 1, 0}, x));
    // (28): dx3 or dx4 completes dx1, dx2, d(x1'') to a basis of H_1.
    ASSERT_EQ(a.candidates.size(), 2u);
    const FlatOutputCandidate& with_x3 = a.candidates[0];
    const FlatOutputCandidate& with_x4 = a.candidates[1];
    ASSERT_TRUE(with_x3.valid) << with_x3.diagnostic;
    ASSERT_TRUE(with_x4.valid) << with_x4.diagnostic;
    ASSERT_EQ(with_x3.outputs.size(), 2u);
    EXPECT_TRUE(same_expression(with_x3.outputs[0], x1));
    EXPECT_TRUE(same_expression(with_x3.outputs[1], x3));
    EXPECT_TRUE(same_expression(with_x4.outputs[0], x1));
    EXPECT_TRUE(same_expression(with_x4.outputs[1], x4));
    EXPECT_EQ(with_x3.relative_degrees, (std::vector<int>{3, 1}));
    EXPECT_EQ(with_x4.relative_degrees, (std::vector<int>{3, 1}));
    // (32) needs x4 != 0, (36) needs x3 != 0.
    EXPECT_EQ(descriptions(with_x3.singular_set), std::vector<std::string>{"x4 = 0"});
    EXPECT_EQ(descriptions(with_x4.singular_set), std::vector<std::string>{"x3 = 0"});
    EXPECT_TRUE(contains(with_x3.diagnostic, "x4 = 0")) << with_x3.diagnostic;
}

TEST(Flatness, VerifierRejectsWrongCandidatesForTheBearing) {
    const Model& model = ctrlgen::test::compiled("amb_selfsensing4.toml").model;
    const lst x = model.state_symbols();
    // (x1, x2): relative degrees 3 and 2 overcount n = 4.
    const FlatOutputCandidate c = verify_flat_outputs({x.op(0), x.op(1)}, model.f, model.g, x);
    EXPECT_FALSE(c.valid);
    EXPECT_EQ(c.relative_degrees, (std::vector<int>{3, 2}));
    EXPECT_TRUE(contains(c.diagnostic, "relative degrees (3, 2) sum to 5, not n = 4")) << c.diagnostic;
    // One function for two inputs.
    const FlatOutputCandidate one = verify_flat_outputs({x.op(0)}, model.f, model.g, x);
    EXPECT_FALSE(one.valid);
    EXPECT_TRUE(contains(one.diagnostic, "1 functions for 2 inputs")) << one.diagnostic;
}

// ---------------------------------------------------------------------------
// Systems not from the papers.

TEST(Flatness, CascadedTanksAreFlatInTheLowerLevel) {
    // dh1 = -c1 sqrt(h1) + u, dh2 = c1 sqrt(h1) - c2 sqrt(h2). H_2 = span{dh2}
    // (the annihilator of g = e1), and L_f dh2 = c1/(2 sqrt(h1)) dh1 + ...
    // leaves it, so H_3 = 0: one chain of length 2 starting at dh2, flat output
    // h2, with L_g L_f h2 = c1/(2 sqrt(h1)): valid where the upper tank is not empty.
    const realsymbol h1("h1"), h2("h2"), c1("c1"), c2("c2");
    const lst x{h1, h2};
    const matrix f = column_of({-c1 * sqrt(h1), c1 * sqrt(h1) - c2 * sqrt(h2)}), g = column_of({1, 0});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{2, 1, 0}));
    EXPECT_TRUE(form_is(a.H[1].basis[0], {0, 1}, x));
    EXPECT_EQ(lengths(a), std::vector<int>{2});
    ASSERT_EQ(a.candidates.size(), 1u);
    const FlatOutputCandidate& c = a.candidates[0];
    ASSERT_TRUE(c.valid) << c.diagnostic;
    EXPECT_TRUE(same_expression(c.outputs[0], h2));
    EXPECT_EQ(c.relative_degrees, std::vector<int>{2});
    EXPECT_TRUE(same_expression(c.decoupling(0, 0), c1 / (2 * sqrt(h1))));
    EXPECT_EQ(descriptions(c.singular_set), std::vector<std::string>{"h1 = 0"});
}

TEST(Flatness, TwoInputsWithChainsOfDifferentLengths) {
    // dx1 = x2 + x3^2, dx2 = -sin(x1) + u1, dx3 = u2. H_2 = span{dx1};
    // L_f dx1 = dx2 + 2 x3 dx3 leaves it, so H_3 = 0: dims 3, 1, 0, chains of
    // lengths 2 (dx1) and 1. dx1, dx2 + 2 x3 dx3 are completed by dx2 or by
    // dx3: (x1, x2) with A = [[1, 2 x3], [1, 0]], singular where x3 = 0, and
    // (x1, x3) with A = [[1, 2 x3], [0, 1]], regular everywhere.
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const matrix f = column_of({x2 + pow(x3, 2), -sin(x1), 0});
    const matrix g = columns_of({column_of({0, 1, 0}), column_of({0, 0, 1})});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 1, 0}));
    EXPECT_EQ(lengths(a), (std::vector<int>{2, 1}));
    ASSERT_EQ(a.candidates.size(), 2u);
    const FlatOutputCandidate& with_x2 = a.candidates[0];
    const FlatOutputCandidate& with_x3 = a.candidates[1];
    ASSERT_TRUE(with_x2.valid) << with_x2.diagnostic;
    ASSERT_TRUE(with_x3.valid) << with_x3.diagnostic;
    EXPECT_TRUE(same_expression(with_x2.outputs[0], x1));
    EXPECT_TRUE(same_expression(with_x2.outputs[1], x2));
    EXPECT_TRUE(same_expression(with_x3.outputs[1], x3));
    EXPECT_EQ(with_x2.relative_degrees, (std::vector<int>{2, 1}));
    EXPECT_TRUE(same_expression(with_x2.decoupling(0, 1), 2 * x3));
    EXPECT_EQ(descriptions(with_x2.singular_set), std::vector<std::string>{"x3 = 0"});
    EXPECT_TRUE(with_x3.singular_set.empty());
    EXPECT_TRUE(contains(with_x3.diagnostic, "regular everywhere")) << with_x3.diagnostic;
}

TEST(Flatness, PvtolNeedsADynamicExtension) {
    // The planar VTOL aircraft: x'' = -u1 sin(th) + eps u2 cos(th),
    // z'' = u1 cos(th) + eps u2 sin(th) - 1, th'' = u2. It is flat, with
    // outputs (x - eps sin(th), z + eps cos(th)), but only through a dynamic
    // extension of the thrust u1: H_3 = span{g, ad_f g}^perp has dimension 2 and
    // is not integrable ([g2, ad_f g1] = -(cos(th), sin(th)) in the velocity
    // directions is not in span{g, ad_f g}).
    const realsymbol px("x"), vx("vx"), pz("z"), vz("vz"), th("th"), om("om"), eps("eps");
    const lst x{px, vx, pz, vz, th, om};
    const matrix f = column_of({vx, 0, vz, -1, om, 0});
    const matrix g = columns_of({column_of({0, -sin(th), 0, cos(th), 0, 0}),
                                 column_of({0, eps * cos(th), 0, eps * sin(th), 0, 1})});
    const FlatnessAnalysis a = flatness(f, g, x);
    EXPECT_FALSE(a.static_feedback_linearizable);
    EXPECT_TRUE(a.candidates.empty());
    EXPECT_TRUE(a.chains.empty());
    ASSERT_GE(a.dimensions.size(), 3u);
    EXPECT_EQ(a.dimensions[1], 4);
    EXPECT_EQ(a.dimensions[2], 2);
    EXPECT_TRUE(a.H[1].integrable);
    EXPECT_FALSE(a.H[2].integrable);
    EXPECT_TRUE(contains(a.diagnostic, "not static feedback linearizable: H_3 is not integrable")) << a.diagnostic;
    EXPECT_TRUE(contains(a.diagnostic, "dynamic extension")) << a.diagnostic;
    // The known flat outputs, as static outputs: relative degrees (2, 2), 4 of 6 states.
    const FlatOutputCandidate c = verify_flat_outputs({px - eps * sin(th), pz + eps * cos(th)}, f, g, x);
    EXPECT_FALSE(c.valid);
    EXPECT_TRUE(contains(c.diagnostic, "relative degrees (2, 2) sum to 4, not n = 6")) << c.diagnostic;
}

TEST(Flatness, AnUnreachableStateStopsTheSequence) {
    // dx1 = x2, dx2 = u, dx3 = -x3: dx3 is differentiated into itself and
    // never meets u. H = span{dx}, span{dx1, dx3}, span{dx3}, span{dx3}.
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const FlatnessAnalysis a = flatness(column_of({x2, 0, -x3}), column_of({0, 1, 0}), x);
    EXPECT_FALSE(a.static_feedback_linearizable);
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 2, 1, 1}));
    EXPECT_TRUE(form_is(a.H[3].basis[0], {0, 0, 1}, x));
    EXPECT_TRUE(a.candidates.empty());
    EXPECT_TRUE(contains(a.diagnostic, "not accessible")) << a.diagnostic;
    EXPECT_TRUE(contains(a.diagnostic, "H_4 = H_3 of dimension 1")) << a.diagnostic;
}

TEST(Flatness, SingleInputChainInCurvedCoordinates) {
    // The chain z1' = z2, z2' = z3, z3' = u in the coordinates x1 = z1 - z2^2,
    // x2 = z2, x3 = z3: dx1 = x2 - 2 x2 x3, dx2 = x3, dx3 = u. H_2 = span{dx1, dx2},
    // H_3 = span{dx1 + 2 x2 dx2}, closed, integrating to the flat output x1 + x2^2 = z1.
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const matrix f = column_of({x2 - 2 * x2 * x3, x3, 0}), g = column_of({0, 0, 1});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 2, 1, 0}));
    EXPECT_TRUE(form_is(a.H[2].basis[0], {1, 2 * x2, 0}, x));
    EXPECT_EQ(lengths(a), std::vector<int>{3});
    ASSERT_EQ(a.candidates.size(), 1u);
    const FlatOutputCandidate& c = a.candidates[0];
    ASSERT_TRUE(c.valid) << c.diagnostic;
    EXPECT_TRUE(same_expression(c.outputs[0], x1 + pow(x2, 2)));
    EXPECT_EQ(c.relative_degrees, std::vector<int>{3});
    EXPECT_TRUE(c.singular_set.empty());
    // x1 alone is not flat: L_g L_f x1 = -2 x2, relative degree 2 of 3.
    const FlatOutputCandidate wrong = verify_flat_outputs({x1}, f, g, x);
    EXPECT_FALSE(wrong.valid);
    EXPECT_EQ(wrong.relative_degrees, std::vector<int>{2});
    EXPECT_TRUE(contains(wrong.diagnostic, "relative degrees (2) sum to 2, not n = 3")) << wrong.diagnostic;
    EXPECT_TRUE(contains(wrong.diagnostic, "zero dynamics of dimension 1")) << wrong.diagnostic;
}

TEST(Flatness, StartFormThatNeedsAnIntegratingFactor) {
    // The chain z1 = x1 exp(x2), z2 = x2, z3 = x3: dx1 = x2 exp(-x2) - x1 x3,
    // dx2 = x3, dx3 = u. H_3 = span{dx1 + x1 dx2} = span{dz1 / exp(x2)}, not
    // closed. Its first integral, by the flow of d/dx2 - x1 d/dx1 to x2 = 0,
    // is x1 exp(x2) = z1 itself, so L_g L_f^2 y = 1: regular everywhere.
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const matrix f = column_of({x2 * exp(-x2) - x1 * x3, x3, 0}), g = column_of({0, 0, 1});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 2, 1, 0}));
    EXPECT_TRUE(form_is(a.H[2].basis[0], {1, x1, 0}, x));
    EXPECT_FALSE(closed(a.H[2].basis[0], x));
    ASSERT_EQ(a.candidates.size(), 1u);
    const FlatOutputCandidate& c = a.candidates[0];
    ASSERT_TRUE(c.valid) << c.diagnostic;
    EXPECT_TRUE(same_expression(c.outputs[0], x1 * exp(x2)));
    EXPECT_TRUE(form_is(a.chains[0].start, {exp(x2), x1 * exp(x2), 0}, x));
    EXPECT_EQ(c.relative_degrees, std::vector<int>{3});
    EXPECT_TRUE(same_expression(c.decoupling(0, 0), 1));
    EXPECT_TRUE(c.singular_set.empty());
}

TEST(Flatness, StartFormExactAfterDividingByACoefficient) {
    // The chain z1 = x2 - 1/x1, z2 = x2, z3 = x3: dx1 = x1^2 (x2 - x3), dx2 = x3,
    // dx3 = u. H_3 = span{dx1 + x1^2 dx2}; its flow dx1/ds = -x1^2 is not
    // linear, but divided by x1^2 the form is d(x2 - 1/x1) = dz1.
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const matrix f = column_of({pow(x1, 2) * (x2 - x3), x3, 0}), g = column_of({0, 0, 1});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 2, 1, 0}));
    EXPECT_TRUE(form_is(a.H[2].basis[0], {1, pow(x1, 2), 0}, x));
    ASSERT_EQ(a.candidates.size(), 1u);
    const FlatOutputCandidate& c = a.candidates[0];
    ASSERT_TRUE(c.valid) << c.diagnostic;
    EXPECT_TRUE(same_expression(c.outputs[0], x2 - 1 / x1));
    EXPECT_EQ(c.relative_degrees, std::vector<int>{3});
}

TEST(Flatness, StartsThatCombineTheEchelonBasis) {
    // Flat outputs y1 = x1 + x2 x3, y2 = x2 with y1' = x4, y2' = x3:
    // dx1 = x4 - x3^2 - x2 u2, dx2 = x3, dx3 = u2, dx4 = u1. H_2 = ann(g) =
    // span{dx1 + x2 dx3, dx2}, H_3 = 0: two chains of length 2. Neither
    // dx1 + x2 dx3 nor its quotient by x2 is exact; dy1 = (dx1 + x2 dx3) + x3 dx2
    // is, and the flow of d/dx3 - x2 d/dx1 to x3 = 0 finds it. A = I.
    const realsymbol x1("x1"), x2("x2"), x3("x3"), x4("x4");
    const lst x{x1, x2, x3, x4};
    const matrix f = column_of({x4 - pow(x3, 2), x3, 0, 0});
    const matrix g = columns_of({column_of({0, 0, 0, 1}), column_of({-x2, 0, 1, 0})});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{4, 2, 0}));
    EXPECT_TRUE(form_is(a.H[1].basis[0], {1, 0, x2, 0}, x));
    EXPECT_TRUE(form_is(a.H[1].basis[1], {0, 1, 0, 0}, x));
    EXPECT_EQ(lengths(a), (std::vector<int>{2, 2}));
    ASSERT_EQ(a.candidates.size(), 1u);
    const FlatOutputCandidate& c = a.candidates[0];
    ASSERT_TRUE(c.valid) << c.diagnostic;
    EXPECT_TRUE(same_expression(c.outputs[0], x1 + x2 * x3));
    EXPECT_TRUE(same_expression(c.outputs[1], x2));
    EXPECT_EQ(c.relative_degrees, (std::vector<int>{2, 2}));
    EXPECT_TRUE(same_expression(c.decoupling(0, 0), 1));
    EXPECT_TRUE(same_expression(c.decoupling(0, 1), 0));
    EXPECT_TRUE(c.singular_set.empty());
}

TEST(Flatness, StartWithoutASymbolicFirstIntegralIsReturnedAsAForm) {
    // dx1 = 1 - (x1^2 + x2) x3, dx2 = x3, dx3 = u: H_3 = span{dx1 + (x1^2 + x2) dx2},
    // integrable, so the system is static feedback linearizable, but the flat
    // output is a first integral of the Riccati equation dx1/dx2 = -(x1^2 + x2)
    // (Airy functions): not found, and said so.
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const matrix f = column_of({1 - (pow(x1, 2) + x2) * x3, x3, 0}), g = column_of({0, 0, 1});
    const FlatnessAnalysis a = flatness(f, g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 2, 1, 0}));
    ASSERT_EQ(a.candidates.size(), 1u);
    const FlatOutputCandidate& c = a.candidates[0];
    EXPECT_FALSE(c.valid);
    EXPECT_TRUE(c.outputs.empty());
    ASSERT_EQ(c.starts.size(), 1u);
    EXPECT_TRUE(form_is(c.starts[0], {1, pow(x1, 2) + x2, 0}, x));
    EXPECT_TRUE(contains(c.diagnostic, "is not integrated")) << c.diagnostic;
    EXPECT_TRUE(contains(c.diagnostic, "returned as this one-form")) << c.diagnostic;
}

TEST(Flatness, PotentialsOfExactForms) {
    const realsymbol x1("x1"), x2("x2");
    const lst x{x1, x2};
    const std::optional<ex> square = potential(OneForm{{2 * x1, 0}}, x);
    ASSERT_TRUE(square.has_value());
    EXPECT_TRUE(same_expression(*square, pow(x1, 2)));
    const std::optional<ex> mixed = potential(OneForm{{x2, x1 + 3 * pow(x2, 2)}}, x);
    ASSERT_TRUE(mixed.has_value());
    EXPECT_TRUE(same_expression(*mixed, x1 * x2 + pow(x2, 3)));
    EXPECT_FALSE(potential(OneForm{{x2, 0}}, x).has_value());  // d(x2 dx1) = -dx1 ^ dx2
    EXPECT_FALSE(closed(OneForm{{x2, 0}}, x));
    EXPECT_EQ(to_text(OneForm{{1, 2 * x2}}, x), "dx1 + (2*x2)*dx2");
}

// The 3-state model of issue 10 made the elimination's entries swell until
// one normal() ran for minutes. The verdict needs no elimination: D_3 =
// span{g, [f, g]} is not involutive ([g, [f, g]] is independent of both at
// generic x), so H_3 is not integrable; its basis, which would swell, is not
// computed, and said so.
TEST(Flatness, TheVerdictNeedsNoEliminationWhereTheBasesWouldSwell) {
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    const lst x{x1, x2, x3};
    const matrix f = column_of({numeric(-3, 10) * exp(-pow(x1, 2)) + numeric(2, 5) * pow(x3, 2) * x1,
                                numeric(-7, 10) * x1 / (2 + cos(x1)),
                                numeric(-11, 10) * pow(x1, 3) - sin(x1 / 2 + x3) / 2});
    const matrix g = column_of({1, 0, sin(2 * x2)});
    const FlatnessAnalysis a = flatness(f, g, x);
    EXPECT_FALSE(a.static_feedback_linearizable);
    EXPECT_EQ(a.dimensions, (std::vector<int>{3, 2, 1, 0}));
    ASSERT_EQ(a.H.size(), 4u);
    EXPECT_TRUE(a.H[1].integrable);
    EXPECT_FALSE(a.H[2].integrable);
    EXPECT_FALSE(a.H[2].basis_computed);
    EXPECT_TRUE(a.H[2].basis.empty());
    // H_2 = ann(g): its basis annihilates g.
    ASSERT_TRUE(a.H[1].basis_computed);
    for (const OneForm& w : a.H[1].basis) EXPECT_TRUE(vanishes(w.coefficients[0] + w.coefficients[2] * sin(2 * x2)));
    // [g, [f, g]] against span{g, [f, g]}: rank 3, by brackets of lie.hpp.
    const matrix adf = lie_bracket(f, g, x), second = lie_bracket(g, adf, x);
    matrix span(3, 3);
    for (unsigned i = 0; i < 3; ++i) {
        span(0, i) = g(i, 0);
        span(1, i) = adf(i, 0);
        span(2, i) = second(i, 0);
    }
    EXPECT_EQ(generic_rank(span), 3u);
    EXPECT_TRUE(contains(a.diagnostic, "H_3 is not integrable")) << a.diagnostic;
    EXPECT_TRUE(contains(a.diagnostic, "single input")) << a.diagnostic;
    EXPECT_FALSE(contains(a.diagnostic, "not completed")) << a.diagnostic;
    EXPECT_TRUE(a.candidates.empty());
}

// ---------------------------------------------------------------------------
// Mass-matrix specs: the analysis works on the reader's named intermediates
// (D_M_2, L_M_2_1, g_v_F, ...) and never expands M^-1.

namespace {

// An overhead crane: a cart (mass mc, force F) with a pendulum load (mass ml
// on a rope of fixed length l), in the mass-matrix form of Lagrange's equations.
constexpr const char* kCrane = R"SPEC(name = "crane"
[parameters]
mc = { value = 10.0 }
ml = { value = 2.0 }
l  = { value = 1.5 }
g0 = { value = 9.81 }
b  = { value = 0.5 }
[definitions]
c = "cos(th)"
s = "sin(th)"
M11 = "mc + ml"
M12 = "ml*l*c"
M22 = "ml*l^2"
M = [["M11", "M12"], ["M12", "M22"]]
[[state]]
name = "xc"
rate = "v"
[[state]]
name = "th"
rate = "w"
[[state]]
name = "v"
[[state]]
name = "w"
[[mass_matrix]]
states = ["v", "w"]
M = "M"
forces = ["F + ml*l*s*w^2 - b*v", "-ml*g0*l*s"]
[[input]]
name = "F"
)SPEC";

// The acrobot (Spong 1995): two links, the torque at the elbow only.
constexpr const char* kAcrobot = R"SPEC(name = "acrobot"
[parameters]
m1 = { value = 1.0 }
m2 = { value = 1.0 }
l1 = { value = 1.0 }
lc1 = { value = 0.5 }
lc2 = { value = 0.5 }
I1 = { value = 0.083 }
I2 = { value = 0.33 }
g0 = { value = 9.81 }
[definitions]
c2 = "cos(q2)"
s2 = "sin(q2)"
M22 = "m2*lc2^2 + I2"
M12 = "M22 + m2*l1*lc2*c2"
M11 = "m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*c2) + I1 + I2"
M = [["M11", "M12"], ["M12", "M22"]]
k1 = "-m2*l1*lc2*s2*w2*(2*w1 + w2)"
k2 = "m2*l1*lc2*s2*w1^2"
G2 = "m2*lc2*g0*cos(q1 + q2)"
G1 = "(m1*lc1 + m2*l1)*g0*cos(q1) + G2"
[[state]]
name = "q1"
rate = "w1"
[[state]]
name = "q2"
rate = "w2"
[[state]]
name = "w1"
[[state]]
name = "w2"
[[mass_matrix]]
states = ["w1", "w2"]
M = "M"
forces = ["-k1 - G1", "tau - k2 - G2"]
[[input]]
name = "tau"
)SPEC";

// The rank of span{g, [f, g], [g, [f, g]]} at generic x, on the expanded
// rates (every definition and intermediate pasted in): an answer that does
// not go through the analysis' own named forms.
size_t rank_of_first_brackets(const Model& m) {
    const lst x = m.state_symbols();
    const size_t n = x.nops();
    matrix f(static_cast<unsigned>(n), 1), g(static_cast<unsigned>(n), 1);
    for (unsigned i = 0; i < n; ++i) {
        f(i, 0) = without_definitions(m.f(i, 0));
        g(i, 0) = without_definitions(m.g(i, 0));
    }
    const matrix adf = lie_bracket(f, g, x), second = lie_bracket(g, adf, x);
    std::vector<std::vector<ex>> rows(3, std::vector<ex>(n));
    for (unsigned i = 0; i < n; ++i) {
        rows[0][i] = g(i, 0);
        rows[1][i] = adf(i, 0);
        rows[2][i] = second(i, 0);
    }
    return generic_rank(rows, n);
}

}  // namespace

TEST(Flatness, CraneWithAMassMatrixIsNotFlat) {
    const Model m = parse_spec(kCrane, "crane.toml");
    const lst x = m.state_symbols();
    const FlatnessAnalysis a = flatness(m.f, m.g, x);
    EXPECT_FALSE(contains(a.diagnostic, "not completed")) << a.diagnostic;
    EXPECT_FALSE(a.static_feedback_linearizable);
    // H_2 = ann(g) = span{dxc, dth, dv - (g_v/g_w) dw}; H_3 = span{g, ad_f g}^perp
    // is not integrable: [g, ad_f g] leaves span{g, ad_f g}.
    EXPECT_EQ(a.dimensions, (std::vector<int>{4, 3, 2, 0}));
    EXPECT_TRUE(a.H[1].integrable);
    EXPECT_FALSE(a.H[2].integrable);
    EXPECT_EQ(rank_of_first_brackets(m), 3u);
    ASSERT_EQ(a.H[1].basis.size(), 3u);
    for (const OneForm& w : a.H[1].basis) {
        ex along_g = 0;
        for (unsigned i = 0; i < 4; ++i) along_g += w.coefficients[i] * m.g(i, 0);
        EXPECT_TRUE(vanishes(without_definitions(along_g))) << to_text(w, x);
    }
    EXPECT_TRUE(contains(a.diagnostic, "H_3 is not integrable")) << a.diagnostic;
    EXPECT_TRUE(contains(a.diagnostic, "not flat")) << a.diagnostic;
    EXPECT_TRUE(a.candidates.empty());
    // The load's position x_L = xc + l sin(th) is not a flat output either:
    // F appears in its second derivative, leaving zero dynamics of dimension 2.
    const FlatOutputCandidate load = verify_flat_outputs({x.op(0) + m.find("l")->symbol * sin(x.op(1))}, m.f, m.g, x);
    EXPECT_FALSE(load.valid);
    EXPECT_EQ(load.relative_degrees, std::vector<int>{2});
}

TEST(Flatness, AcrobotWithAMassMatrixIsNotFlat) {
    const Model m = parse_spec(kAcrobot, "acrobot.toml");
    const lst x = m.state_symbols();
    const FlatnessAnalysis a = flatness(m.f, m.g, x);
    EXPECT_FALSE(contains(a.diagnostic, "not completed")) << a.diagnostic;
    EXPECT_FALSE(a.static_feedback_linearizable);
    // span{g, ad_f g} is involutive, span{g, ad_f g, ad_f^2 g} is not: H_4 fails.
    EXPECT_EQ(a.dimensions, (std::vector<int>{4, 3, 2, 1, 0}));
    EXPECT_TRUE(a.H[2].integrable);
    EXPECT_FALSE(a.H[3].integrable);
    EXPECT_TRUE(a.H[2].basis_computed);
    EXPECT_FALSE(a.H[3].basis_computed);
    EXPECT_EQ(rank_of_first_brackets(m), 2u);
    EXPECT_TRUE(contains(a.diagnostic, "H_4 is not integrable")) << a.diagnostic;
    EXPECT_TRUE(contains(a.diagnostic, "not flat")) << a.diagnostic;
    EXPECT_TRUE(a.candidates.empty());
}

// An overhead crane with hoisting: cart force F and rope force T on a load
// hanging from a rope of varying length Lr. Two inputs, so a dynamic
// extension may help (the load's position is its classic flat output, but
// only through one); no static feedback linearizes it: D_3 = span{g, ad_f g}
// (dimension 4) is not involutive.
TEST(Flatness, HoistingCraneWithAMassMatrixNeedsADynamicExtension) {
    const Model m = parse_spec(R"SPEC(name = "crane2"
[parameters]
mc = { value = 10.0 }
ml = { value = 2.0 }
g0 = { value = 9.81 }
[definitions]
c = "cos(th)"
s = "sin(th)"
M = [["mc + ml", "ml*s", "ml*Lr*c"], ["ml*s", "ml", "0"], ["ml*Lr*c", "0", "ml*Lr^2"]]
[[state]]
name = "xc"
rate = "v"
[[state]]
name = "Lr"
rate = "r"
[[state]]
name = "th"
rate = "w"
[[state]]
name = "v"
[[state]]
name = "r"
[[state]]
name = "w"
[[mass_matrix]]
states = ["v", "r", "w"]
M = "M"
forces = ["F - ml*w*(2*r*c - Lr*w*s)", "-T + Lr*ml*w^2 + g0*ml*c", "-2*Lr*ml*r*w - Lr*g0*ml*s"]
[[input]]
name = "F"
[[input]]
name = "T"
)SPEC",
                               "crane2.toml");
    const lst x = m.state_symbols();
    const FlatnessAnalysis a = flatness(m.f, m.g, x);
    EXPECT_FALSE(contains(a.diagnostic, "not completed")) << a.diagnostic;
    EXPECT_FALSE(a.static_feedback_linearizable);
    EXPECT_EQ(a.dimensions, (std::vector<int>{6, 4, 2, 0}));
    EXPECT_TRUE(a.H[1].integrable);
    EXPECT_FALSE(a.H[2].integrable);
    EXPECT_TRUE(a.H[3].basis_computed);  // H_4 = 0
    EXPECT_TRUE(contains(a.diagnostic, "dynamic extension")) << a.diagnostic;
    // The load's position as a static output: relative degrees (2, 2), 4 of 6 states.
    const ex Lr = x.op(1), th = x.op(2);
    const FlatOutputCandidate load = verify_flat_outputs({x.op(0) + Lr * sin(th), -Lr * cos(th)}, m.f, m.g, x);
    EXPECT_FALSE(load.valid);
    EXPECT_EQ(load.relative_degrees, (std::vector<int>{2, 2}));
}

namespace {

std::string derivation_md(const Compiled& c) {
    for (const auto& [path, text] : generated_files(c))
        if (path.size() >= 13 && path.compare(path.size() - 13, 13, "derivation.md") == 0) return text;
    return "";
}

}  // namespace

// derivation.md says which bases it leaves out and why the crane is not flat.
TEST(Flatness, ReportOfTheCraneSaysWhichBasesAreLeftOut) {
    CompileOptions options;
    options.flatness = true;
    const std::string md = derivation_md(compile_model(parse_spec(kCrane, "crane.toml"), options));
    EXPECT_TRUE(contains(md, "$\\mathcal{H}_{3}$: dimension 2, not integrable, basis not computed.")) << md;
    EXPECT_TRUE(contains(md, "the system is not flat")) << md;
}

// A fully actuated arm with a mass matrix is linearizable: chains (2, 2, 2)
// from dq1, dq2, dq3, the joint angles its flat outputs (computed torque).
TEST(Flatness, ThreeLinkArmWithAMassMatrixHasTheJointAnglesAsFlatOutputs) {
    const Model& m = ctrlgen::test::compiled("planar_arm3.toml").model;
    const lst x = m.state_symbols();
    const FlatnessAnalysis a = flatness(m.f, m.g, x);
    ASSERT_TRUE(a.static_feedback_linearizable) << a.diagnostic;
    EXPECT_EQ(a.dimensions, (std::vector<int>{6, 3, 0}));
    EXPECT_EQ(lengths(a), (std::vector<int>{2, 2, 2}));
    ASSERT_EQ(a.candidates.size(), 1u);
    ASSERT_TRUE(a.candidates[0].valid) << a.candidates[0].diagnostic;
    for (size_t i = 0; i < 3; ++i) EXPECT_TRUE(same_expression(a.candidates[0].outputs[i], x.op(i)));
}

// ---------------------------------------------------------------------------
// Integrating factors: chain starts that become exact only after multiplying
// by a function.

namespace {

// y = k Y + offset for a constant k != 0, by the zero test: what "the flat
// output, up to a constant factor and offset" means.
::testing::AssertionResult affine_in(const ex& y, const ex& Y, const lst& x) {
    const ex dY = derivative(Y, ex_to<symbol>(x.op(x.nops() - 1)));
    const ex k = tidy(derivative(y, ex_to<symbol>(x.op(x.nops() - 1))) / dY);
    if (k.is_zero() || depends_on(k, x)) return ::testing::AssertionFailure() << to_text(y) << " is not a multiple of " << to_text(Y);
    for (size_t i = 0; i < x.nops(); ++i) {
        const symbol& xi = ex_to<symbol>(x.op(i));
        if (!vanishes(derivative(y, xi) - k * derivative(Y, xi)))
            return ::testing::AssertionFailure() << to_text(y) << " is not " << to_text(k) << " * (" << to_text(Y) << ") + constant";
    }
    return ::testing::AssertionSuccess();
}

// d y = mu * start, componentwise.
::testing::AssertionResult differential_is(const ex& y, const ex& mu, const OneForm& start, const lst& x) {
    for (size_t i = 0; i < x.nops(); ++i)
        if (!vanishes(derivative(y, ex_to<symbol>(x.op(i))) - mu * start.coefficients[i]))
            return ::testing::AssertionFailure() << "d" << to_text(y) << " is not (" << to_text(mu) << ") * (" << to_text(start, x) << ")";
    return ::testing::AssertionSuccess();
}

}  // namespace

TEST(Flatness, FieldControlledMotorNeedsTheDenominatorAsIntegratingFactor) {
    // Khalil (Nonlinear Systems, Example 13.9): a field-controlled DC motor,
    // x1 the field current, x2 the armature current, x3 the speed; u the
    // field voltage. H_3 = span{g, ad_f g}^perp = span{dx2 + (c x3/(theta x2)) dx3},
    // not exact; times theta x2 it is d(theta x2^2/2 + c x3^2/2). The flows
    // do not solve it (dx2/ds = -c s/(theta x2) is not linear in x2).
    const realsymbol x1("x1"), x2("x2"), x3("x3"), a("a"), b("b"), k("k"), c("c"), theta("theta");
    const lst x{x1, x2, x3};
    const matrix f = column_of({-a * x1, -b * x2 + k - c * x1 * x3, theta * x1 * x2}), g = column_of({1, 0, 0});
    const FlatnessAnalysis fa = flatness(f, g, x);
    ASSERT_TRUE(fa.static_feedback_linearizable) << fa.diagnostic;
    EXPECT_EQ(fa.dimensions, (std::vector<int>{3, 2, 1, 0}));
    EXPECT_TRUE(form_is(fa.H[2].basis[0], {0, 1, c * x3 / (theta * x2)}, x));
    EXPECT_FALSE(closed(fa.H[2].basis[0], x));
    ASSERT_EQ(fa.candidates.size(), 1u);
    const FlatOutputCandidate& cand = fa.candidates[0];
    ASSERT_TRUE(cand.valid) << cand.diagnostic;
    EXPECT_TRUE(affine_in(cand.outputs[0], theta * pow(x2, 2) + c * pow(x3, 2), x));
    ASSERT_EQ(cand.integrating_factors.size(), 1u);
    EXPECT_FALSE(cand.integrating_factors[0].is_equal(1));
    EXPECT_TRUE(differential_is(cand.outputs[0], cand.integrating_factors[0], cand.starts[0], x));
    EXPECT_EQ(cand.relative_degrees, std::vector<int>{3});
    // L_g L_f^2 Y = -c theta x3 (k - 2 b x2) for Y = theta x2^2/2 + c x3^2/2, y = s Y + offset.
    const ex scale = tidy(derivative(cand.outputs[0], x3) / (c * x3));
    EXPECT_TRUE(vanishes(cand.decoupling(0, 0) - scale * (-c * theta * x3 * (k - 2 * b * x2))));
    EXPECT_EQ(descriptions(cand.singular_set), (std::vector<std::string>{"x2 = k/(2*b)", "x3 = 0"}));
}

TEST(Flatness, SeparatelyExcitedMotorDrivenByItsFieldCurrentHasItsEnergyAsFlatOutput) {
    // L di/dt = V - R i - K u w, J dw/dt = K u i - B w, u the field current:
    // H_2 = ann(g) = span{di + (J w/(L i)) dw}, exact after the factor L i:
    // the stored energy L i^2/2 + J w^2/2.
    const realsymbol i("i"), w("w"), L("L"), R("R"), K("K"), J("J"), B("B"), V("V");
    const lst x{i, w};
    const matrix f = column_of({(V - R * i) / L, -B * w / J}), g = column_of({-K * w / L, K * i / J});
    const FlatnessAnalysis fa = flatness(f, g, x);
    ASSERT_TRUE(fa.static_feedback_linearizable) << fa.diagnostic;
    ASSERT_EQ(fa.candidates.size(), 1u);
    const FlatOutputCandidate& cand = fa.candidates[0];
    ASSERT_TRUE(cand.valid) << cand.diagnostic;
    EXPECT_TRUE(affine_in(cand.outputs[0], L * pow(i, 2) + J * pow(w, 2), x));
    EXPECT_TRUE(differential_is(cand.outputs[0], cand.integrating_factors[0], cand.starts[0], x));
    EXPECT_EQ(cand.relative_degrees, std::vector<int>{2});
}

TEST(Flatness, BoostConverterHasItsStoredEnergyAsFlatOutput) {
    // The averaged boost converter: L di/dt = E - (1 - u) v, C dv/dt = (1 - u) i - v/R.
    // g = (v/L, -i/C), H_2 = span{di + (C v/(L i)) dv}: times L i, the energy.
    const realsymbol i("i"), v("v"), L("L"), C("C"), E("E"), R("R");
    const lst x{i, v};
    const matrix f = column_of({(E - v) / L, (i - v / R) / C}), g = column_of({v / L, -i / C});
    const FlatnessAnalysis fa = flatness(f, g, x);
    ASSERT_TRUE(fa.static_feedback_linearizable) << fa.diagnostic;
    EXPECT_TRUE(form_is(fa.H[1].basis[0], {1, C * v / (L * i)}, x));
    ASSERT_EQ(fa.candidates.size(), 1u);
    const FlatOutputCandidate& cand = fa.candidates[0];
    ASSERT_TRUE(cand.valid) << cand.diagnostic;
    EXPECT_TRUE(affine_in(cand.outputs[0], L * pow(i, 2) / 2 + C * pow(v, 2) / 2, x));
    EXPECT_TRUE(differential_is(cand.outputs[0], cand.integrating_factors[0], cand.starts[0], x));
    EXPECT_FALSE(depends_on(tidy(cand.integrating_factors[0] / (L * i)), x));  // mu is a multiple of L i
    EXPECT_EQ(cand.relative_degrees, std::vector<int>{2});
    // Y' = E i - v^2/R for Y = L i^2/2 + C v^2/2 (u cancels), so L_g L_f Y =
    // E v/L + 2 i v/(R C); y = s Y + offset.
    const ex scale = tidy(derivative(cand.outputs[0], v) / (C * v));
    EXPECT_TRUE(vanishes(cand.decoupling(0, 0) - scale * (E * v / L + 2 * i * v / (R * C))));
}

TEST(Flatness, IntegratingFactorsAndFormsThatHaveNone) {
    const realsymbol x1("x1"), x2("x2"), x3("x3");
    // x2 dx1 - x1 dx2: no denominators, neither reciprocal of a coefficient
    // works; the one-variable factor of the ODE, 1/x1^2, gives d(-x2/x1).
    {
        const lst x{x1, x2};
        const OneForm w{{x2, -x1}};
        EXPECT_FALSE(closed(w, x));
        const std::optional<IntegratedForm> y = integrate(w, x);
        ASSERT_TRUE(y.has_value());
        EXPECT_TRUE(differential_is(y->output, y->integrating_factor, w, x));
        EXPECT_TRUE(affine_in(y->output, x2 / x1, x) || affine_in(y->output, x1 / x2, x) ||
                    affine_in(y->output, log(abs(x2 / x1)), x))
            << to_text(y->output);
    }
    // x2 dx1 + dx3 (the contact form): w ^ dw = dx1 ^ dx2 ^ dx3 != 0, so no
    // factor makes it exact, and none is claimed.
    {
        const lst x{x1, x2, x3};
        const OneForm w{{x2, 0, 1}};
        EXPECT_FALSE(integrable(w, x));
        EXPECT_FALSE(integrate(w, x).has_value());
    }
    // The Riccati start of StartWithoutASymbolicFirstIntegralIsReturnedAsAForm:
    // integrable (two states), but no factor tried works: none is claimed.
    {
        const lst x{x1, x2, x3};
        const OneForm w{{1, pow(x1, 2) + x2, 0}};
        EXPECT_TRUE(integrable(w, x));
        EXPECT_FALSE(integrate(w, x).has_value());
    }
}

// The flat law of an output found with an integrating factor, in closed
// loop: a boost converter feeding a constant-current load I0. Its stored
// energy y = L i^2/2 + C v^2/2 has y' = E i - I0 v and L_g L_f y = E v/L +
// I0 i/C, which vanishes only on a line outside the operating region (i, v
// > 0): a proper singular set (the law's factor is C E v + I0 L i, 0.308 at
// the set point; the band holds it where it is below 0.01). flat_linearization, given no `alternatives`,
// takes the analysis' output; holding y at y* with y' = 0 pins the converter
// to i* = I0 v*/E. The plant below is written out by hand, not taken from the
// model, and the law evaluated by GiNaC, held over each step.
TEST(Flatness, FlatLawOfTheConverterEnergySettlesTheConverter) {
    const std::string spec = R"SPEC(name = "boost_cc"
[parameters]
L  = { value = 0.01 }
C  = { value = 0.001 }
E  = { value = 12.0 }
I0 = { value = 1.0 }
[[state]]
name = "i"
rate = "(E - v + u*v)/L"
[[state]]
name = "v"
rate = "(i - I0 - u*i)/C"
[[input]]
name = "u"
[[controller]]
name = "energy"
method = "flat_linearization"
poles = [[-200, -300]]
tracking = true
singular_band = { epsilon = 0.01 }
)SPEC";
    const Compiled c = compile_model(parse_spec(spec, "boost_cc.toml"));
    ASSERT_TRUE(c.flatness.has_value());
    ASSERT_EQ(c.laws.size(), 1u);
    const Law& law = c.laws[0];
    const FlatOutputCandidate& cand = c.flatness->candidates.at(0);
    ASSERT_TRUE(cand.valid) << cand.diagnostic;
    EXPECT_TRUE(contains(derivation_md(c), "integrating factors $(L i)$")) << derivation_md(c);
    const lst x = c.model.state_symbols();
    const ex i = x.op(0), v = x.op(1);
    const double L = 0.01, C = 0.001, E = 12, I0 = 1;
    const ex y = cand.outputs[0].subs(c.model.parameter_values());
    EXPECT_TRUE(affine_in(y, L * pow(i, 2) + C * pow(v, 2), x));
    EXPECT_FALSE(cand.integrating_factors.at(0).is_equal(1));
    // The set point: v* = 24 V, i* = I0 v*/E = 2 A, y* the law's own output there.
    const double v_star = 24, i_star = I0 * v_star / E;
    const double y_star = value_at(y, lst{i == i_star, v == v_star});
    ASSERT_EQ(law.references.size(), 1u);
    std::vector<double> s{1.5, 20.0};
    const double h = 1e-4;
    bool in_band = false;
    for (int step = 0; step < 1500; ++step) {
        lst at = c.model.parameter_values();
        at.append(i == s[0]);
        at.append(v == s[1]);
        for (const LawParameter& q : law.parameters) at.append(q.symbol == q.value);
        const Reference& r = law.references[0];
        for (size_t k = 0; k < r.derivatives.size(); ++k) at.append(r.derivatives[k] == (k == 0 ? y_star : 0.0));
        const LawValue out = evaluate(law, at);
        ASSERT_EQ(out.outputs.size(), 1u);
        in_band = in_band || law.modes[out.mode].name.find("band") != std::string::npos;
        const double u = out.outputs[0];
        const auto rate = [&](const std::vector<double>& q) {
            return std::vector<double>{(E - q[1] + u * q[1]) / L, (q[0] - I0 - u * q[0]) / C};
        };
        const auto along = [](const std::vector<double>& a, const std::vector<double>& b, double t) {
            return std::vector<double>{a[0] + t * b[0], a[1] + t * b[1]};
        };
        const auto k1 = rate(s), k2 = rate(along(s, k1, h / 2)), k3 = rate(along(s, k2, h / 2)), k4 = rate(along(s, k3, h));
        for (size_t j = 0; j < 2; ++j) s[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        ASSERT_TRUE(std::isfinite(s[0]) && std::isfinite(s[1])) << "step " << step;
    }
    EXPECT_FALSE(in_band) << "the loop stays away from the singular set";
    EXPECT_NEAR(s[0], i_star, 1e-3 * i_star);
    EXPECT_NEAR(s[1], v_star, 1e-3 * v_star);
}

// The field-controlled motor's flat output is singular on two parts, x2 =
// k/(2 b) and x3 = 0: the flat law has a band mode per set of parts (both,
// each), holding each part at +-epsilon where it divides. In closed loop from
// (0.1, 3.8, 9), y -> y* with y' = y'' = 0 pins x2 = k/b, x1 = 0 and x3 to
// +10 (inside Khalil's region x2 > k/(2 b), x3 > 0, which a faster loop or a
// start farther away leaves: x2 dips while the speed rises); on both parts
// at once the band law is finite.
TEST(Flatness, FlatLawOfTheFieldControlledMotorHoldsBothPartsOfItsSingularSet) {
    const std::string spec = R"SPEC(name = "field_motor"
[parameters]
a = { value = 10.0 }
b = { value = 5.0 }
k = { value = 20.0 }
c = { value = 0.5 }
theta = { value = 2.0 }
[[state]]
name = "x1"
rate = "-a*x1 + u"
[[state]]
name = "x2"
rate = "-b*x2 + k - c*x1*x3"
[[state]]
name = "x3"
rate = "theta*x1*x2"
[[input]]
name = "u"
[[controller]]
name = "flat"
method = "flat_linearization"
poles = [[-5, -6, -7]]
tracking = true
singular_band = { epsilon = 0.05 }
)SPEC";
    const Compiled c = compile_model(parse_spec(spec, "field_motor.toml"));
    const Law& law = c.laws.at(0);
    std::vector<std::string> names;
    for (const Mode& m : law.modes) names.push_back(m.name);
    EXPECT_EQ(names, (std::vector<std::string>{"a1_band_1_2", "a1_band_1", "a1_band_2", "a1"}));
    const FlatOutputCandidate& cand = c.flatness->candidates.at(0);
    const lst x = c.model.state_symbols();
    const ex y = cand.outputs[0].subs(c.model.parameter_values());
    const double a = 10, b = 5, k = 20, cc = 0.5, theta = 2;
    const std::vector<double> target{0, k / b, 10};
    const double y_star = value_at(y, lst{x.op(0) == target[0], x.op(1) == target[1], x.op(2) == target[2]});
    const auto law_at = [&](const std::vector<double>& s) {
        lst at = c.model.parameter_values();
        for (size_t j = 0; j < 3; ++j) at.append(x.op(j) == s[j]);
        for (const LawParameter& q : law.parameters) at.append(q.symbol == q.value);
        const Reference& r = law.references.at(0);
        for (size_t d = 0; d < r.derivatives.size(); ++d) at.append(r.derivatives[d] == (d == 0 ? y_star : 0.0));
        return evaluate(law, at);
    };
    // On both parts at once: the band law of both, finite.
    const LawValue on_both = law_at({0.3, k / (2 * b), 0});
    EXPECT_EQ(law.modes[on_both.mode].name, "a1_band_1_2");
    EXPECT_TRUE(std::isfinite(on_both.outputs.at(0)));
    std::vector<double> s{0.1, 3.8, 9};
    const double h = 1e-3;
    size_t regular = 0;
    for (int step = 0; step < 5000; ++step) {
        const LawValue out = law_at(s);
        regular += law.modes[out.mode].name == "a1";
        const double u = out.outputs.at(0);
        const auto rate = [&](const std::vector<double>& q) {
            return std::vector<double>{-a * q[0] + u, -b * q[1] + k - cc * q[0] * q[2], theta * q[0] * q[1]};
        };
        const auto along = [](const std::vector<double>& p, const std::vector<double>& d, double t) {
            return std::vector<double>{p[0] + t * d[0], p[1] + t * d[1], p[2] + t * d[2]};
        };
        const auto k1 = rate(s), k2 = rate(along(s, k1, h / 2)), k3 = rate(along(s, k2, h / 2)), k4 = rate(along(s, k3, h));
        for (size_t j = 0; j < 3; ++j) s[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        ASSERT_TRUE(std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2])) << "step " << step;
    }
    EXPECT_EQ(regular, 5000u) << "the loop stays off the singular set";
    for (size_t j = 0; j < 3; ++j) EXPECT_NEAR(s[j], target[j], 1e-3 * (1 + std::abs(target[j]))) << "state " << j + 1;
}

// What `analyze --json` and `eval --json` showed of amb_selfsensing4's
// flatness (tests/test_cli.cpp checked it through the command line), on
// Analyses::flatness(), which both call: H_3 = span{dx1}, chains of lengths 3
// and 1 from dx1 and dx3, the flat outputs (x1, x3) and (x1, x4) with
// relative degrees (3, 1), singular where x4 = 0 and x3 = 0, and the
// decoupling matrix of (x1, x3) at x1 = 1e-4, x3 = 2 uWb, x4 = 1 uWb:
// A = [[2 x3/k, -2 x4/k], [1/N, 0]], k = Ag m N mu0.
TEST(Flatness, AnalysesOfTheSelfSensingBearingAsAnalyzeShowsThem) {
    const Model model = parse_spec_file(ctrlgen::test::spec_path("amb_selfsensing4.toml"));
    Analyses analyses(model);
    const FlatnessAnalysis& a = analyses.flatness();
    const lst x = model.state_symbols();
    EXPECT_EQ(a.dimensions, (std::vector<int>{4, 2, 1, 0}));
    ASSERT_EQ(a.H.at(2).dimension(), 1u);
    EXPECT_TRUE(form_is(a.H[2].basis[0], {1, 0, 0, 0}, x));
    EXPECT_EQ(lengths(a), (std::vector<int>{3, 1}));
    EXPECT_TRUE(form_is(a.chains.at(0).start, {1, 0, 0, 0}, x));
    EXPECT_TRUE(form_is(a.chains.at(1).start, {0, 0, 1, 0}, x));
    ASSERT_EQ(a.candidates.size(), 2u);
    const FlatOutputCandidate& first = a.candidates[0];
    EXPECT_TRUE(same_expression(first.outputs.at(0), x.op(0)));
    EXPECT_TRUE(same_expression(first.outputs.at(1), x.op(2)));
    EXPECT_TRUE(same_expression(a.candidates[1].outputs.at(1), x.op(3)));
    EXPECT_EQ(descriptions(first.singular_set), std::vector<std::string>{"x4 = 0"});
    EXPECT_EQ(descriptions(a.candidates[1].singular_set), std::vector<std::string>{"x3 = 0"});
    EXPECT_EQ(first.relative_degrees, (std::vector<int>{3, 1}));
    const double m = 2.5, mu0 = 1.25e-6, Ag = 0.0014, N = 108, k = Ag * m * N * mu0;
    lst at = model.parameter_values();
    const double values[4] = {1e-4, 0, 2e-6, 1e-6};
    for (size_t i = 0; i < 4; ++i) at.append(model.states[i].symbol == values[i]);
    ASSERT_EQ(first.decoupling.rows(), 2u);
    EXPECT_NEAR(to_double(first.decoupling(0, 0), at), 2 * 2e-6 / k, 1e-9);
    EXPECT_NEAR(to_double(first.decoupling(0, 1), at), -2 * 1e-6 / k, 1e-9);
    EXPECT_NEAR(to_double(first.decoupling(1, 0), at), 1.0 / N, 1e-15);
    EXPECT_EQ(to_double(first.decoupling(1, 1), at), 0.0);
}
