// The voltage-driven 1-DOF bearing of Liu and He (section 2), specs/amb_voltage1.toml:
// the model against the paper's equations, and section 2.1's finding, derived:
// with zero bias (eps = 0) the relative degree of the force is not defined at
// the equilibrium, with a bias it is 1.
#include "analysis/lie.hpp"
#include "analysis/relative_degree.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::compiled;
using ctrlgen::test::same_expression;

namespace {

struct Voltage1 {
    const Compiled& c = compiled("amb_voltage1.toml");
    const Model& m = c.model;
    ex sym(const std::string& name) const { return m.find(name)->symbol; }
    ex x1 = sym("x1"), x2 = sym("x2"), xi1 = sym("xi1"), xi2 = sym("xi2"), k = sym("k"), X0 = sym("X0"), R = sym("R"),
       M = sym("M"), eps = sym("eps");
    ex L1 = 2 * k / (X0 - x1), L2 = 2 * k / (X0 + x1);  // eq. (8)
    ex i1 = xi1 + eps, i2 = xi2 + eps;                    // the shifted coordinates of section 2.1
    const OutputDegree& force() const { return c.derivation.outputs.at(1); }
    lst at(double bias) const {
        lst point;
        for (const Parameter& p : m.parameters) point.append(p.symbol == (p.name == "eps" ? bias : p.value));
        for (const State& s : m.states) point.append(s.symbol == 0);
        return point;
    }
};

}  // namespace

TEST(VoltageBearing, ModelIsThePapers) {
    const Voltage1 v;
    // (9): dL1/dx1 = L1^2/(2k), dL2/dx1 = -L2^2/(2k), which the spec's dL1, dL2 must be.
    for (const Definition& d : v.m.definitions) {
        if (d.name == "dL1") EXPECT_TRUE(same_expression(d.expr, diff(v.L1, ex_to<symbol>(v.x1))));
        if (d.name == "dL2") EXPECT_TRUE(same_expression(d.expr, diff(v.L2, ex_to<symbol>(v.x1))));
    }
    EXPECT_TRUE(same_expression(diff(v.L1, ex_to<symbol>(v.x1)), v.L1 * v.L1 / (2 * v.k)));
    EXPECT_TRUE(same_expression(diff(v.L2, ex_to<symbol>(v.x1)), -v.L2 * v.L2 / (2 * v.k)));
    // (7) and (14): f = k (i1^2/(X0 - x1)^2 - i2^2/(X0 + x1)^2) = (L1^2 i1^2 - L2^2 i2^2)/(4k).
    const ex f = v.force().h;
    EXPECT_TRUE(same_expression(f, (v.L1 * v.L1 * v.i1 * v.i1 - v.L2 * v.L2 * v.i2 * v.i2) / (4 * v.k)));
    // (10): dx2/dt = f/M, and an external force f_d the law does not know.
    EXPECT_TRUE(same_expression(v.m.rate(1, 0), (f + v.m.disturbances.at(0).symbol) / v.M));
    // (12)-(13): L_i dxi_i/dt = -R xi_i - dL_i/dx1 ibar_i x2 + u_i (for coil 2 with
    // ibar_2, where the printed (6) has ibar_1: docs/paper-errata.md).
    const ex u1 = v.m.inputs[0].symbol, u2 = v.m.inputs[1].symbol;
    EXPECT_TRUE(same_expression(v.m.rate(2, 0), (-v.R * v.xi1 - diff(v.L1, ex_to<symbol>(v.x1)) * v.i1 * v.x2 + u1) / v.L1));
    EXPECT_TRUE(same_expression(v.m.rate(3, 0), (-v.R * v.xi2 - diff(v.L2, ex_to<symbol>(v.x1)) * v.i2 * v.x2 + u2) / v.L2));
}

TEST(VoltageBearing, ForceHasRelativeDegreeOneOnlyWithABias) {
    const Voltage1 v;
    const OutputDegree& f = v.force();
    ASSERT_TRUE(f.relative_degree.has_value());
    EXPECT_EQ(*f.relative_degree, 1);
    // Section 2.1: (df/d xi_i)(1/L_i) = L_i ibar_i/(2k) (with the sign of the coil's pull).
    EXPECT_TRUE(same_expression(f.lg_lf.at(0), v.L1 * v.i1 / (2 * v.k)));
    EXPECT_TRUE(same_expression(f.lg_lf.at(1), -v.L2 * v.i2 / (2 * v.k)));
    // With the spec's bias (0.1 A) the relative degree at the equilibrium is 1.
    const PointDegree biased = relative_degree_at(f, v.at(0.1));
    ASSERT_TRUE(biased.relative_degree.has_value()) << biased.diagnostic;
    EXPECT_EQ(*biased.relative_degree, 1);
    EXPECT_TRUE(v.c.derivation.at_origin.at(1).relative_degree.has_value());
    // With zero bias it is not defined there: L_g f vanishes at the point but
    // not near it, and so do L_g L_f^k f for every k (the paper: "not defined
    // at all"): no derivative of f is reached by the inputs at the equilibrium.
    const PointDegree unbiased = relative_degree_at(f, v.at(0));
    EXPECT_FALSE(unbiased.relative_degree.has_value());
    EXPECT_NE(unbiased.diagnostic.find("vanishes here"), std::string::npos) << unbiased.diagnostic;
    const lst x = v.m.state_symbols();
    for (int order = 0; order < 4; ++order) {
        const ex lf = lie_derivative(f.h, v.m.f, x, order);
        for (unsigned j = 0; j < 2; ++j)
            EXPECT_NEAR(to_double(lie_derivative(lf, column(v.m.g, j), x), v.at(0)), 0.0, 1e-30) << "L_g" << j + 1 << " L_f^" << order << " f";
    }
    // Away from the equilibrium (a current flows) the zero-bias force has relative degree 1 again.
    lst flowing;
    for (const Parameter& p : v.m.parameters) flowing.append(p.symbol == (p.name == "eps" ? 0.0 : p.value));
    for (const State& s : v.m.states) flowing.append(s.symbol == (s.name == "xi1" ? 0.5 : 0.0));
    const PointDegree away = relative_degree_at(f, flowing);
    ASSERT_TRUE(away.relative_degree.has_value());
    EXPECT_EQ(*away.relative_degree, 1);
}
