// symbolic/zero_test and symbolic/numeric_form: the one zero test of the
// analysis decides identities of real functions by evaluation, without
// expanding, and the compiled numeric form agrees with GiNaC's evaluation.
#include "support.hpp"

#include "analysis/relative_degree.hpp"
#include "spec/parse.hpp"
#include "symbolic/numeric_form.hpp"

#include <random>

using namespace GiNaC;
using namespace ctrlgen;

namespace {
const realsymbol x("x"), y("y"), z("z"), a("a");
}

TEST(ZeroTest, IdentitiesOfRealFunctions) {
    EXPECT_TRUE(vanishes(pow(sin(x), 2) + pow(cos(x), 2) - 1));
    EXPECT_TRUE(vanishes(sqrt(pow(x, 2)) - abs(x)));
    EXPECT_TRUE(vanishes(abs(x * y) - abs(x) * abs(y)));
    EXPECT_TRUE(vanishes((x * x - 1) / (x - 1) - x - 1));
    EXPECT_TRUE(vanishes(abs(x) * abs(x) - x * x));
    EXPECT_TRUE(vanishes(sign(x) * x - abs(x)));
    EXPECT_TRUE(vanishes(exp(log(a)) - a));  // defined for a > 0 only
    EXPECT_TRUE(vanishes(sin(2 * x) - 2 * sin(x) * cos(x)));
    EXPECT_TRUE(vanishes(tan(x) * cos(x) - sin(x)));
    EXPECT_TRUE(vanishes(cosh(x) * cosh(x) - sinh(x) * sinh(x) - 1));
    EXPECT_TRUE(vanishes(atan2(y, x) - atan2(2 * y, 2 * x)));
}

TEST(ZeroTest, NonZeroFunctionsAreSeen) {
    EXPECT_FALSE(vanishes(abs(x) - x));           // zero for x > 0 only
    EXPECT_FALSE(vanishes(abs(x) + x));           // zero for x < 0 only
    EXPECT_FALSE(vanishes(sign(x * y) - 1));      // zero in two quadrants
    EXPECT_FALSE(vanishes(numeric(1, 1000000) * pow(numeric(10), -20) * x));  // small, not zero
    EXPECT_FALSE(vanishes(pow(sin(x), 2) + pow(cos(x), 2) - 1 + pow(numeric(10), -25) * y));
    EXPECT_FALSE(vanishes(sqrt(pow(x, 2)) - x));
    EXPECT_FALSE(vanishes(ex(3)));
}

TEST(ZeroTest, DoesNotExpand) {
    // The product of 40 binomials has 2^40 terms expanded: deciding this by
    // expand() or normal() would not finish.
    ex product = 1;
    std::vector<realsymbol> s;
    for (int i = 0; i < 40; ++i) s.emplace_back("s" + std::to_string(i));
    for (int i = 0; i < 40; ++i) product *= s[i] + s[(i + 1) % 40] + 1;
    EXPECT_TRUE(vanishes(product * (pow(sin(x), 2) + pow(cos(x), 2)) - product));
    EXPECT_FALSE(vanishes(product * (pow(sin(x), 2) + pow(cos(x), 2)) - product + s[3] * pow(numeric(10), -12)));
}

TEST(ZeroTest, VerdictsDoNotDependOnCreationOrder) {
    // Two symbols with one name are two variables, not one.
    const realsymbol z_state("z1"), z_coordinate("z1");
    EXPECT_FALSE(vanishes(z_state - z_coordinate));
    EXPECT_TRUE(vanishes(z_state - z_state));
}

TEST(ZeroTest, GenericRank) {
    EXPECT_EQ(generic_rank({{pow(sin(x), 2) + pow(cos(x), 2), x}, {1, x}}, 2), 1u);
    EXPECT_EQ(generic_rank({{x, y}, {y, x}}, 2), 2u);
    EXPECT_EQ(generic_rank({{x * y, y * y}, {x * x, x * y}}, 2), 1u);
    EXPECT_EQ(generic_rank({{0, 0}, {0, 0}}, 2), 0u);
    EXPECT_EQ(generic_rank({{abs(x * y) - abs(x) * abs(y), 0}, {0, sqrt(x * x) - abs(x)}}, 2), 0u);
    // 16 x 16 of full rank with entries of very different size.
    matrix M(16, 16);
    for (unsigned i = 0; i < 16; ++i)
        for (unsigned j = 0; j < 16; ++j) M(i, j) = (i == j ? pow(numeric(10), -8) * x : ex(0)) + (j > i ? sin(x * (i + 1)) : ex(0));
    EXPECT_EQ(generic_rank(M), 16u);
}

TEST(ZeroTest, RelativeDegreeSeesTrigonometricIdentities) {
    // x1' = x2 + (sin^2 x2 + cos^2 x2 - 1) u, x2' = u, y = x1: L_g h is 0
    // identically, the relative degree is 2 (it was reported as 1 with
    // L_g h = 5.4e-20, and a law dividing by it).
    const Model m = parse_spec(R"(
name = "trig"
[[state]]
name = "x1"
rate = "x2 + (sin(x2)^2 + cos(x2)^2 - 1)*u"
[[state]]
name = "x2"
rate = "u"
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
)", "trig.toml");
    const OutputDegree d = relative_degree(m.outputs[0].expr, m.f, m.g, m.state_symbols());
    ASSERT_TRUE(d.relative_degree);
    EXPECT_EQ(*d.relative_degree, 2);
}

TEST(NumericForm, AgreesWithGinacAtRandomPoints) {
    const std::vector<ex> expressions = {
        sin(x) * exp(-y * y) / (1 + z * z) + pow(x, 7) - 3 * abs(y - x) * sign(z),
        sqrt(x * x + y * y + 1) * atan2(y, x) + cosh(z) - tanh(x * y) + log(1 + x * x),
        pow(x + 2 * y, -3) + pow(abs(z) + 1, numeric(3, 2)) + pow(2 + sin(y), x) + Pi * asin(z / 3),
    };
    const std::vector<ex> variables = {x, y, z};
    const NumericForm form(expressions, variables);
    std::mt19937 random(5);
    std::uniform_real_distribution<double> value(-2, 2);
    for (int trial = 0; trial < 200; ++trial) {
        const std::vector<double> point = {value(random), value(random), value(random)};
        const lst at{x == point[0], y == point[1], z == point[2]};
        const std::vector<double> fast = form.evaluate(point);
        const std::vector<NumericForm::Bounded> bounded = form.evaluate_bounded(point);
        for (size_t k = 0; k < expressions.size(); ++k) {
            const double expected = ex_to<numeric>(expressions[k].subs(at).evalf()).to_double();
            EXPECT_NEAR(fast[k], expected, 1e-12 * (1 + std::fabs(expected))) << k;
            EXPECT_EQ(bounded[k].value, fast[k]);
            // The bound covers the true rounding error.
            EXPECT_LE(std::fabs(bounded[k].value - expected), bounded[k].error + 1e-300) << k;
        }
    }
}

TEST(NumericForm, PreciseValuesAndDomain) {
    const NumericForm form({sqrt(x), 1 / x, pow(sin(x), 2) + pow(cos(x), 2) - 1}, {x});
    const auto negative = form.evaluate_precise({numeric(-1, 2)}, 40);
    EXPECT_FALSE(negative);  // sqrt(-1/2) is not real
    const auto zero = form.evaluate_precise({numeric(0)}, 40);
    EXPECT_FALSE(zero);      // a pole
    const auto good = form.evaluate_precise({numeric(1, 3)}, 60);
    ASSERT_TRUE(good);
    EXPECT_LT(abs((*good)[2]), numeric(1, 10).power(50));
    EXPECT_THROW(NumericForm({x + y}, {x}), std::invalid_argument);  // y is not a variable
    EXPECT_DOUBLE_EQ(value_at(x * y + 1, lst{x == 2, y == 3}), 7.0);
    EXPECT_THROW(value_at(1 / x, lst{x == 0}), std::runtime_error);
}

// Decisions at a point: exact where the numbers are, certified where
// transcendental constants remain, never by a double rounded in term order.
TEST(SignAt, ExactZeroOfRationalFunctions) {
    // 0.37*0.53 - 0.53*0.37 in double is 0 or 1e-17 by the order of the terms.
    const ex e = numeric(37, 100) * x - numeric(53, 100) * y;
    const lst singular{x == numeric(53, 100), y == numeric(37, 100)};
    EXPECT_EQ(sign_at(e, singular), PointSign::zero);
    EXPECT_EQ(sign_at(e * (x + y) / (1 + x * x), singular), PointSign::zero);
    EXPECT_EQ(sign_at(e, lst{x == numeric(53, 100), y == numeric(36, 100)}), PointSign::positive);
    EXPECT_EQ(sign_at(e, lst{x == numeric(53, 100), y == numeric(38, 100)}), PointSign::negative);
    EXPECT_EQ(exact_value_at(e, singular), 0.0);
}

TEST(SignAt, TinyNonZeroValuesAreNotZero) {
    const numeric tiny = numeric(1, 10).power(30);  // 1e-30 exactly
    EXPECT_EQ(sign_at(x - numeric(1, 10), lst{x == numeric(1, 10) + tiny}), PointSign::positive);
    EXPECT_EQ(sign_at(x - numeric(1, 10), lst{x == numeric(1, 10) - tiny}), PointSign::negative);
    // Through transcendental constants: 1e-30 next to terms of size 1.
    const ex circle = pow(sin(x), 2) + pow(cos(x), 2) - 1;
    EXPECT_EQ(sign_at(circle + y, lst{x == numeric(1, 3), y == tiny}), PointSign::positive);
    EXPECT_EQ(sign_at(circle - y, lst{x == numeric(1, 3), y == tiny}), PointSign::negative);
    EXPECT_NEAR(exact_value_at(circle + y, lst{x == numeric(1, 3), y == tiny}), 1e-30, 1e-44);
    // A double in the point is the rational it is: 0.1 is not 1/10.
    EXPECT_EQ(sign_at(x - numeric(1, 10), lst{x == 0.1}), PointSign::positive);
}

TEST(SignAt, ZerosThroughIdentitiesAtRationalPoints) {
    const ex circle = pow(sin(x), 2) + pow(cos(x), 2) - 1;
    EXPECT_EQ(sign_at(circle, lst{x == numeric(1, 3)}), PointSign::zero);
    EXPECT_EQ(sign_at(circle * y + z, lst{x == numeric(7, 5), y == numeric(-3), z == 0}), PointSign::zero);
    EXPECT_EQ(exact_value_at(circle, lst{x == numeric(1, 3)}), 0.0);
    EXPECT_EQ(sign_at(pow(sqrt(x), 2) - 2, lst{x == 2}), PointSign::zero);          // sqrt(2)^2 - 2
    EXPECT_EQ(sign_at(sqrt(x) * sqrt(y) - sqrt(x * y), lst{x == 2, y == 3}), PointSign::zero);
    EXPECT_EQ(sign_at(exp(x) * exp(-x) - 1, lst{x == numeric(2, 7)}), PointSign::zero);
    EXPECT_EQ(sign_at(sqrt(x) - numeric(141421356, 100000000), lst{x == 2}), PointSign::positive);
}

TEST(SignAt, UndefinedWhereThereIsNoValue) {
    EXPECT_EQ(sign_at(1 / (x - numeric(1, 2)), lst{x == numeric(1, 2)}), PointSign::undefined);
    EXPECT_EQ(sign_at(log(x), lst{x == 0}), PointSign::undefined);
    EXPECT_EQ(sign_at(sqrt(x), lst{x == -1}), PointSign::undefined);  // not real
    // A division by a zero that only the digits can see: noise that grows.
    EXPECT_EQ(sign_at(1 / (pow(sin(x), 2) + pow(cos(x), 2) - 1), lst{x == numeric(1, 3)}), PointSign::undefined);
    EXPECT_THROW(exact_value_at(1 / x, lst{x == 0}), UndefinedValue);
    EXPECT_THROW(sign_at(x + y, lst{x == 1}), std::runtime_error);  // y has no value
}

TEST(SignAt, RelativeDegreeAtASingularPoint) {
    const realsymbol x1("x1"), x2("x2"), u("u");
    const matrix f = {{x2}, {-x1}};
    const matrix g = {{0}, {numeric(37, 100) * x1 - numeric(53, 100) * x2 + pow(sin(x1), 2) + pow(cos(x1), 2) - 1}};
    const OutputDegree d = relative_degree(x2, f, g, lst{x1, x2});
    ASSERT_EQ(d.relative_degree, 1);
    EXPECT_FALSE(relative_degree_at(d, lst{x1 == numeric(53, 100), x2 == numeric(37, 100)}).relative_degree);
    EXPECT_EQ(relative_degree_at(d, lst{x1 == numeric(53, 100), x2 == numeric(38, 100)}).relative_degree, 1);
    EXPECT_EQ(relative_degree_at(d, lst{x1 == numeric(53, 100) + numeric(1, 10).power(30), x2 == numeric(37, 100)})
                  .relative_degree,
              1);
}

TEST(ExactDecimal, TextIsTheRationalItDenotes) {
    EXPECT_EQ(exact_decimal(std::string("0.53")), numeric(53, 100));
    EXPECT_EQ(exact_decimal(std::string("-1.25e-3")), numeric(-1, 800));
    EXPECT_EQ(exact_decimal(std::string("+2E2")), numeric(200));
    EXPECT_EQ(exact_decimal(std::string(".5")), numeric(1, 2));
    EXPECT_EQ(exact_decimal(std::string("1e-310")), numeric(1, 10).power(310));
    EXPECT_EQ(exact_decimal(0.1), numeric(1, 10));
    for (const char* bad : {"", "-", "e5", "1e", "1.2.3", "0x1p3", "1e 5", "inf", "1e5x"})
        EXPECT_THROW(exact_decimal(std::string(bad)), std::runtime_error) << bad;
}

// vanishes_within(): the sum of terms against the terms' size. A residual of
// 1e-9 of the terms passes 1e-8 and fails 1e-11 (the size is that of the
// operations, which the rounding bound counts a few times over); cancellation inside a term
// (a huge sum that cancels) counts in the size; with 0 it is vanishes().
TEST(VanishesWithin, ResidualAgainstTheTermsSize) {
    const realsymbol x("x"), y("y");
    const ex square = pow(x, 2) + pow(y, 2);
    const std::vector<ex> off = {square, -square * (1 + numeric(1, 1000000000))};
    EXPECT_TRUE(vanishes_within(off, 1e-8));
    EXPECT_FALSE(vanishes_within(off, 1e-11));
    EXPECT_FALSE(vanishes_within(off, 0));
    EXPECT_TRUE(vanishes_within({pow(x + y, 2), -pow(x, 2) - 2 * x * y - pow(y, 2)}, 0));
    // 1e12 (x + y)^2 - 1e12 (x^2 + 2 x y + y^2) + x (GiNaC does not expand the
    // power) against -x (1 - 1e-5): 1e-5 of |x| but 1e-17 of the cancelling terms.
    const ex cancelling = numeric(1000000000000L) * pow(x + y, 2) - numeric(1000000000000L) * (pow(x, 2) + 2 * x * y + pow(y, 2)) + x;
    EXPECT_TRUE(vanishes_within({cancelling, -x * (1 - numeric(1, 100000))}, 1e-8));
    EXPECT_FALSE(vanishes_within({x, -x * (1 - numeric(1, 100000))}, 1e-8));
    // Non-smooth: zero on half the space only is not zero.
    EXPECT_FALSE(vanishes_within({abs(x), -x}, 1e-6));
    EXPECT_TRUE(vanishes_within({abs(x * y), -abs(x) * abs(y) * (1 + numeric(1, 10000000000L))}, 1e-8));
}
