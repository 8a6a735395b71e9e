// symbolic/: non-smooth differentiation, the |u|, sign(u) identities, the
// canonical (hash-independent) printing.
#include "support.hpp"
#include "symbolic/functions.hpp"

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::same_expression;

namespace {
const realsymbol x("x"), y("y"), a("a");
}

TEST(Calculus, AbsDifferentiatesToSign) {
    EXPECT_TRUE(derivative(abs(x), x).is_equal(sign(x)));
    EXPECT_TRUE(derivative(sign(x), x).is_zero());
    // The chain rule through abs: d|x^2 - a|/dx = 2x sign(x^2 - a).
    EXPECT_TRUE(same_expression(derivative(abs(x * x - a), x), 2 * x * sign(x * x - a)));
}

TEST(Calculus, XTimesAbsXGivesTwoAbsX) {
    const ex d = simplify(derivative(x * abs(x), x));
    EXPECT_TRUE(d.is_equal(2 * abs(x))) << to_text(d);
    // and never x^2/|x| + |x| (which divides by |x|)
    EXPECT_FALSE(d.has(pow(abs(x), -1)));
}

TEST(Calculus, NonsmoothIdentities) {
    EXPECT_TRUE(simplify_nonsmooth(x * sign(x)).is_equal(abs(x)));
    EXPECT_TRUE(simplify_nonsmooth(pow(abs(x), 2)).is_equal(pow(x, 2)));
    EXPECT_TRUE(simplify_nonsmooth(pow(sign(x), 2)).is_equal(1));
    EXPECT_TRUE(simplify_nonsmooth(sign(x) / x).is_equal(1 / abs(x)));
    EXPECT_TRUE(simplify_nonsmooth(abs(x) * sign(x)).is_equal(x));
    EXPECT_TRUE(simplify_nonsmooth(abs(-2 * x)).is_equal(2 * abs(x)));
    EXPECT_TRUE(ex(sign(-3 * x)).is_equal(-sign(x)));
    EXPECT_TRUE(ex(sign(numeric(-5, 2))).is_equal(ex(-1)));
    EXPECT_TRUE(ex(sign(ex(0))).is_zero());
    // Different bases do not mix.
    EXPECT_TRUE(simplify_nonsmooth(y * sign(x)).is_equal(y * sign(x)));
}

TEST(Calculus, SmoothFunctionsChainRule) {
    EXPECT_TRUE(same_expression(derivative(sin(x * y), x), y * cos(x * y)));
    EXPECT_TRUE(same_expression(derivative(sqrt(x), x), 1 / (2 * sqrt(x))));
    EXPECT_TRUE(same_expression(derivative(exp(abs(x)), x), sign(x) * exp(abs(x))));
    EXPECT_TRUE(same_expression(derivative(pow(x, y), x), y * pow(x, y - 1)));
}

TEST(Calculus, DerivativeAgreesWithFiniteDifference) {
    const ex e = x * abs(x) * sin(x) + sqrt(1 + x * x) / (2 + cos(x));
    const ex d = derivative(e, x);
    for (double at : {-1.3, -0.2, 0.4, 2.1}) {
        const double h = 1e-6;
        const double numeric_d = (to_double(e, lst{x == at + h}) - to_double(e, lst{x == at - h})) / (2 * h);
        EXPECT_TRUE(ctrlgen::test::close(to_double(d, lst{x == at}), numeric_d, 1e-7));
    }
}

// side() is +1 or -1 (side(0) = 1): an integer power of it is side() itself (odd) or 1 (even), so
// that a band law held at epsilon side(x) multiplies where it divided (on the Cortex-M4F a VMUL
// of 1 cycle where a VDIV took 14).
TEST(Calculus, SidePowersAreSideOrOne) {
    EXPECT_TRUE(ex(pow(side(x), -1)).is_equal(side(x)));
    EXPECT_TRUE(ex(pow(side(x), 3)).is_equal(side(x)));
    EXPECT_TRUE(ex(pow(side(x), -2)).is_equal(1));
    EXPECT_TRUE(same_expression(y / (a * side(x)), y * side(x) / a));
    EXPECT_TRUE(is_a<power>(ex(pow(side(x), numeric(1, 2)))));  // not an integer power: kept
    for (const double v : {-2.0, 0.0, 3.0}) {
        const ex at = (y / side(x)).subs(lst{x == v, y == 5}).evalf();
        EXPECT_EQ(ex_to<numeric>(at).to_double(), v < 0 ? -5.0 : 5.0) << v;
    }
}

TEST(Calculus, VanishesAlmostEverywhere) {
    EXPECT_TRUE(vanishes(abs(x) * abs(x) - x * x));
    EXPECT_TRUE(vanishes((x * x - 1) / (x - 1) - x - 1));
    EXPECT_FALSE(vanishes(abs(x) - x));
}

TEST(Canonical, PrintingIsIndependentOfRepresentation) {
    // -(a - x) and (x - a) are the same expression; GiNaC may hold either.
    EXPECT_EQ(to_text(-(a - x) * y), to_text((x - a) * y));
    EXPECT_EQ(to_text(1 / (a - x)), to_text(-1 / (x - a)));
    EXPECT_EQ(to_text(x - a), "-a + x");
    EXPECT_EQ(to_text(2 * abs(x) / (a * y)), "2*abs(x)/(a*y)");
}

TEST(Canonical, TextParsesBackToTheSameExpression) {
    const ex e = pow(a + 3 * x, 3) * sin(y) + cos(a * x) - x * abs(x) / (2 * a);
    symtab table{{"a", a}, {"x", x}, {"y", y}};
    parser p(table, true, spec_functions());
    EXPECT_TRUE(same_expression(p(to_text(e)), e));
}
