// The two flux-controlled bearing models of Mystkowski et al. (2017): every
// derived quantity against the closed form the paper prints (eq. 10-13 and
// 17-24), compared as expressions. The derivations come from the generator;
// the closed forms are typed from the paper (corrected where
// docs/paper-errata.md says so).
#include "analysis/derivation.hpp"
#include "spec/parse.hpp"
#include "symbolic/definition.hpp"
#include "support.hpp"

#include <fstream>
#include <sstream>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::compiled;
using ctrlgen::test::same_expression;

namespace {

ex symbol_of(const Model& m, const std::string& name) {
    const Variable* v = m.find(name);
    if (!v) throw std::runtime_error("no symbol " + name);
    return v->symbol;
}

struct Flux3 {
    const Compiled& c = compiled("amb_flux3.toml");
    const Model& m = c.model;
    ex x1 = symbol_of(m, "x1"), x2 = symbol_of(m, "x2"), x3 = symbol_of(m, "x3");
    ex N = symbol_of(m, "N"), kappa = symbol_of(m, "m") * symbol_of(m, "mu0") * symbol_of(m, "Ag");
    // The spec's definition kappa = m mu0 Ag, which derived expressions keep by name.
    ex kappa_named = m.definitions.at(0).expr;
    const OutputDegree& y = c.derivation.outputs.at(0);
};

// The fourth-order model's symbols, for the closed forms (of any compiled
// variant of the spec: its symbols are new objects with the same names).
struct SelfSensing4 {
    explicit SelfSensing4(const Compiled& compiled_spec = compiled("amb_selfsensing4.toml")) : c(compiled_spec) {}
    const Compiled& c;
    const Model& m = c.model;
    ex x1 = symbol_of(m, "x1"), x2 = symbol_of(m, "x2"), x3 = symbol_of(m, "x3"), x4 = symbol_of(m, "x4");
    ex u1 = symbol_of(m, "u1"), u2 = symbol_of(m, "u2"), fe = symbol_of(m, "fe");
    ex N = symbol_of(m, "N"), R = symbol_of(m, "R"), Ag = symbol_of(m, "Ag"), mu0 = symbol_of(m, "mu0");
    ex s0 = symbol_of(m, "s0"), mass = symbol_of(m, "m");
    const Derivation& d = c.derivation;

    // u = A^-1 (v - b) with v = (v1, v2).
    matrix law(const realsymbol& v1, const realsymbol& v2) const {
        matrix v(2, 1);
        v(0, 0) = v1;
        v(1, 0) = v2;
        return linearizing_law(d.decoupling, v);
    }
};

}  // namespace

TEST(Flux3, OutputDerivativesEq10) {
    Flux3 s;
    ASSERT_EQ(s.y.lie_f.size(), 4u);
    EXPECT_TRUE(same_expression(s.y.lie_f[1], s.x2));
    EXPECT_TRUE(same_expression(s.y.lie_f[2], s.x3 * abs(s.x3) / s.kappa));
    EXPECT_TRUE(same_expression(s.y.lie_f[3], 0));  // L_f^3 h = 0, used for (13)
}

TEST(Flux3, RelativeDegreeAndDecouplingEq11And12) {
    Flux3 s;
    ASSERT_TRUE(s.y.relative_degree.has_value());
    EXPECT_EQ(*s.y.relative_degree, 3);
    // The paper's (|x3| + sgn(x3) x3)/(N kappa) is 2|x3|/(N kappa).
    const ex paper = (abs(s.x3) + sign(s.x3) * s.x3) / (s.N * s.kappa);
    EXPECT_TRUE(same_expression(s.y.lg_lf[0], paper));
    EXPECT_TRUE(s.y.lg_lf[0].is_equal(simplify(2 * abs(s.x3) / (s.N * s.kappa_named)))) << to_text(s.y.lg_lf[0]);
    EXPECT_TRUE(without_definitions(s.y.lg_lf[0]).is_equal(simplify(2 * abs(s.x3) / (s.N * s.kappa))));
    // No division by |x3| anywhere in the derivatives.
    for (const ex& e : s.y.lie_f) EXPECT_FALSE(e.has(pow(abs(s.x3), -1))) << to_text(e);
    ASSERT_EQ(s.c.derivation.decoupling.singular_set.size(), 1u);
    EXPECT_EQ(s.c.derivation.decoupling.singular_set[0].description, "x3 = 0");
}

TEST(Flux3, LinearizingLawEq13) {
    Flux3 s;
    const realsymbol v("v");
    matrix vv(1, 1);
    vv(0, 0) = v;
    const matrix u = linearizing_law(s.c.derivation.decoupling, vv);
    EXPECT_TRUE(same_expression(u(0, 0), v * s.N * s.kappa / (abs(s.x3) + sign(s.x3) * s.x3)));
    // Closing the loop: y''' = L_f^3 h + L_g L_f^2 h u = v.
    EXPECT_TRUE(same_expression(s.y.lie_f[3] + s.y.lg_lf[0] * u(0, 0), v));
}

TEST(SelfSensing4, CurrentDerivativesEq17) {
    SelfSensing4 s;
    const ex c = s.Ag * s.N * s.mu0;
    const ex dy1 = 2 * (s.s0 - s.x1) * s.u1 / (s.Ag * pow(s.N, 2) * s.mu0) -
                   4 * s.R * pow(s.s0 - s.x1, 2) * s.x3 / (pow(c, 2) * s.N) - 2 * s.x2 * s.x3 / c;
    const ex dy2 = 2 * (s.s0 + s.x1) * s.u2 / (s.Ag * pow(s.N, 2) * s.mu0) -
                   4 * s.R * pow(s.s0 + s.x1, 2) * s.x4 / (pow(c, 2) * s.N) + 2 * s.x2 * s.x4 / c;
    const ex derived[2] = {s.d.outputs[0].lie_f[1] + s.d.outputs[0].lg_lf[0] * s.u1 + s.d.outputs[0].lg_lf[1] * s.u2,
                           s.d.outputs[1].lie_f[1] + s.d.outputs[1].lg_lf[0] * s.u1 + s.d.outputs[1].lg_lf[1] * s.u2};
    EXPECT_TRUE(same_expression(derived[0], dy1));
    EXPECT_TRUE(same_expression(derived[1], dy2));
    // The L_f h the paper prints after (19).
    const ex lfh1 = 2 * s.x3 * (-2 * s.R * pow(s.s0 - s.x1, 2) - s.Ag * pow(s.N, 2) * s.mu0 * s.x2) /
                    (pow(s.Ag, 2) * pow(s.N, 3) * pow(s.mu0, 2));
    const ex lfh2 = 2 * s.x4 * (-2 * s.R * pow(s.s0 + s.x1, 2) + s.Ag * pow(s.N, 2) * s.mu0 * s.x2) /
                    (pow(s.Ag, 2) * pow(s.N, 3) * pow(s.mu0, 2));
    EXPECT_TRUE(same_expression(s.d.outputs[0].lie_f[1], lfh1));
    EXPECT_TRUE(same_expression(s.d.outputs[1].lie_f[1], lfh2));
}

TEST(SelfSensing4, RelativeDegreesAndDecouplingEq18And19) {
    SelfSensing4 s;
    EXPECT_EQ(*s.d.outputs[0].relative_degree, 1);
    EXPECT_EQ(*s.d.outputs[1].relative_degree, 1);
    const matrix& A = s.d.decoupling.A;
    EXPECT_TRUE(same_expression(A(0, 0), 2 * (s.s0 - s.x1) / (s.Ag * pow(s.N, 2) * s.mu0)));
    EXPECT_TRUE(same_expression(A(0, 1), 0));
    EXPECT_TRUE(same_expression(A(1, 0), 0));
    EXPECT_TRUE(same_expression(A(1, 1), 2 * (s.s0 + s.x1) / (s.Ag * pow(s.N, 2) * s.mu0)));
    ASSERT_EQ(s.d.decoupling.singular_set.size(), 2u);  // the edges of the air gap
    EXPECT_EQ(s.d.decoupling.singular_set[0].description, "x1 = -s0");
    EXPECT_EQ(s.d.decoupling.singular_set[1].description, "x1 = s0");
}

TEST(SelfSensing4, LinearizingLawEq20) {
    SelfSensing4 s;
    const realsymbol v1("v1"), v2("v2");
    const matrix u = s.law(v1, v2);
    const ex c = s.Ag * s.N * s.mu0;
    const ex paper_u1 = 2 * s.R * s.x3 * (s.s0 - s.x1) / c + s.N * (c * v1 + 2 * s.x2 * s.x3) / (2 * (s.s0 - s.x1));
    const ex paper_u2 = 2 * s.R * s.x4 * (s.s0 + s.x1) / c + s.N * (c * v2 - 2 * s.x2 * s.x4) / (2 * (s.s0 + s.x1));
    EXPECT_TRUE(same_expression(u(0, 0), paper_u1));
    EXPECT_TRUE(same_expression(u(1, 0), paper_u2));
}

TEST(SelfSensing4, NormalFormEq21And23) {
    SelfSensing4 s;
    const NormalForm& nf = s.d.normal_form;
    ASSERT_TRUE(nf.available) << nf.diagnostic;
    ASSERT_EQ(nf.linear_part, 2u);
    const ex c = s.Ag * s.N * s.mu0;
    EXPECT_TRUE(same_expression(nf.coordinates[0], 2 * (s.s0 - s.x1) * s.x3 / c));
    EXPECT_TRUE(same_expression(nf.coordinates[1], 2 * (s.s0 + s.x1) * s.x4 / c));
    EXPECT_TRUE(same_expression(nf.coordinates[2], s.x1));
    EXPECT_TRUE(same_expression(nf.coordinates[3], s.x2));
    const ex z1 = nf.z.op(0), z2 = nf.z.op(1), z3 = nf.z.op(2), z4 = nf.z.op(3);
    ASSERT_EQ(nf.internal.size(), 2u);
    EXPECT_TRUE(same_expression(nf.internal[0], z4));
    const ex k = s.Ag * pow(s.N, 2) * s.mu0;
    EXPECT_TRUE(same_expression(nf.internal[1], s.fe / s.mass + k * pow(z1, 2) / (4 * s.mass * pow(s.s0 - z3, 2)) -
                                                    k * pow(z2, 2) / (4 * s.mass * pow(s.s0 + z3, 2))));
}

TEST(SelfSensing4, ZeroDynamicsEq24AreUnstable) {
    SelfSensing4 s;
    const NormalForm& nf = s.d.normal_form;
    EXPECT_TRUE(same_expression(nf.zero_dynamics[0], nf.z.op(3)));
    EXPECT_TRUE(same_expression(nf.zero_dynamics[1], s.fe / s.mass));
    const ZeroDynamicsVerdict& v = s.d.zero_dynamics;
    EXPECT_EQ(v.kind, ZeroDynamicsKind::unstable) << v.verdict;
    EXPECT_NE(v.verdict.find("double integrator"), std::string::npos) << v.verdict;
    EXPECT_NE(v.verdict.find("driven by the disturbance fe"), std::string::npos) << v.verdict;
}

TEST(Flux3, ZeroBiasLeavesTheRelativeDegreeUndefinedAtTheOrigin) {
    // The operating point x = 0 lies on the singular set |x3| = 0.
    Flux3 s;
    ASSERT_EQ(s.c.derivation.at_origin.size(), 1u);
    EXPECT_FALSE(s.c.derivation.at_origin[0].relative_degree.has_value());
    EXPECT_NE(s.c.derivation.at_origin[0].diagnostic.find("vanishes here"), std::string::npos);
}

TEST(SelfSensing4, RelativeDegreesAreDefinedAtTheOrigin) {
    SelfSensing4 s;
    for (const PointDegree& p : s.d.at_origin) EXPECT_EQ(p.relative_degree, 1) << p.diagnostic;
}

namespace {

// The fourth-order model with the flat-output candidates (x1, second) of
// section 3.2.2 as its outputs.
Compiled flat_candidate(const std::string& second) {
    std::ifstream in(ctrlgen::test::spec_path("amb_selfsensing4.toml"));
    std::stringstream text;
    text << in.rdbuf();
    std::string spec = text.str();
    spec = spec.substr(0, spec.find("[[output]]"));
    spec += "[[output]]\nname = \"yt1\"\nexpr = \"x1\"\n[[output]]\nname = \"yt2\"\nexpr = \"" + second + "\"\n";
    return compile_model(parse_spec(spec, "flat.toml"));
}

}  // namespace

TEST(SelfSensing4, FlatOutputsX1X3Eq29To32) {
    const Compiled candidate = flat_candidate("x3");
    const SelfSensing4 s(candidate);
    const Derivation& d = s.d;
    const ex x1 = s.x1, x3 = s.x3, x4 = s.x4, N = s.N, R = s.R, Ag = s.Ag, mu0 = s.mu0, s0 = s.s0, mass = s.mass;
    EXPECT_EQ(*d.outputs[0].relative_degree, 3);
    EXPECT_EQ(*d.outputs[1].relative_degree, 1);
    // (29) as printed, [[2 x3, -2 x4], [1/N, 0]], lacks the factor 1/(Ag m N mu0) of its first row.
    const ex k = Ag * mass * N * mu0;
    EXPECT_TRUE(same_expression(d.decoupling.A(0, 0), 2 * x3 / k));
    EXPECT_TRUE(same_expression(d.decoupling.A(0, 1), -2 * x4 / k));
    EXPECT_TRUE(same_expression(d.decoupling.A(1, 0), 1 / N));
    EXPECT_FALSE(vanishes(d.decoupling.A(0, 0) - 2 * x3)) << "the misprinted (29) would pass";
    // (31)
    EXPECT_TRUE(same_expression(d.outputs[0].lie_f[3], 4 * R * ((-s0 + x1) * pow(x3, 2) + (s0 + x1) * pow(x4, 2)) /
                                                          (pow(Ag, 2) * mass * pow(N, 2) * pow(mu0, 2))));
    EXPECT_TRUE(same_expression(d.outputs[1].lie_f[1], 2 * R * (-s0 + x1) * x3 / (Ag * pow(N, 2) * mu0)));
    // (32)
    const realsymbol v1("v1"), v2("v2");
    const matrix u = s.law(v1, v2);
    const ex c1 = Ag * N * mu0;
    EXPECT_TRUE(same_expression(u(0, 0), 2 * R * (s0 - x1) * x3 / c1 + N * v2));
    EXPECT_TRUE(same_expression(u(1, 0), 2 * R * (s0 + x1) * x4 / c1 - N * Ag * mass * mu0 * v1 / (2 * x4) + N * x3 * v2 / x4));
    ASSERT_EQ(d.decoupling.singular_set.size(), 1u);
    EXPECT_EQ(d.decoupling.singular_set[0].description, "x4 = 0");
}

TEST(SelfSensing4, FlatOutputsX1X4Eq33To36) {
    const Compiled candidate = flat_candidate("x4");
    const SelfSensing4 s(candidate);
    const Derivation& d = s.d;
    const ex x1 = s.x1, x3 = s.x3, x4 = s.x4, N = s.N, R = s.R, Ag = s.Ag, mu0 = s.mu0, s0 = s.s0, mass = s.mass;
    const ex k = Ag * mass * N * mu0;
    // (33)
    EXPECT_TRUE(same_expression(d.decoupling.A(0, 0), 2 * x3 / k));
    EXPECT_TRUE(same_expression(d.decoupling.A(0, 1), -2 * x4 / k));
    EXPECT_TRUE(same_expression(d.decoupling.A(1, 0), 0));
    EXPECT_TRUE(same_expression(d.decoupling.A(1, 1), 1 / N));
    // (35)
    EXPECT_TRUE(same_expression(d.outputs[0].lie_f[3], 4 * R * (s0 * (-pow(x3, 2) + pow(x4, 2)) + x1 * (pow(x3, 2) + pow(x4, 2))) /
                                                          (pow(Ag, 2) * mass * pow(N, 2) * pow(mu0, 2))));
    EXPECT_TRUE(same_expression(d.outputs[1].lie_f[1], -2 * R * (s0 + x1) * x4 / (Ag * pow(N, 2) * mu0)));
    // (36)
    const realsymbol v1("v1"), v2("v2");
    const matrix u = s.law(v1, v2);
    const ex c1 = Ag * N * mu0;
    EXPECT_TRUE(same_expression(u(0, 0), 2 * R * (s0 - x1) * x3 / c1 + N * Ag * mass * mu0 * v1 / (2 * x3) + N * x4 * v2 / x3));
    EXPECT_TRUE(same_expression(u(1, 0), 2 * R * (s0 + x1) * x4 / c1 + N * v2));
    ASSERT_EQ(d.decoupling.singular_set.size(), 1u);
    EXPECT_EQ(d.decoupling.singular_set[0].description, "x3 = 0");
}
