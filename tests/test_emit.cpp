// emit/: the C++ printer on its own: integer powers as products (repeated
// squaring beyond x^4), shared subexpressions as temporaries, folded
// constants as exact rationals.
#include "emit/expression_graph.hpp"
#include "support.hpp"

using namespace GiNaC;
using namespace ctrlgen;

namespace {

const realsymbol x("x"), y("y");

// The statements and the expression printing e, with x -> x[0], y -> x[1].
std::string printed(const ex& e) {
    ExpressionGraph graph({{"x", "x[0]"}, {"y", "x[1]"}});
    const int root = graph.add(e);
    CppBlock block(graph, "");
    block.plan({root});
    const std::string text = block.expression(root);
    return block.take_lines() + "= " + text;
}

}  // namespace

TEST(Emit, SmallIntegerPowersAreProducts) {
    EXPECT_EQ(printed(pow(x, 3)), "= x[0]*x[0]*x[0]");
    EXPECT_EQ(printed(pow(x, -2)), "= Scalar(1)/(x[0]*x[0])");
    EXPECT_EQ(printed(sqrt(x)), "= std::sqrt(x[0])");
}

TEST(Emit, LargeIntegerPowersAreRepeatedSquares) {
    // x^13 = x * x^4 * x^8: three squarings, two products.
    EXPECT_EQ(printed(pow(x, 13)), "const Scalar t0 = x[0]*x[0];\nconst Scalar t1 = t0*t0;\nconst Scalar t2 = t1*t1;\n= x[0]*t1*t2");
    const std::string big = printed(pow(x, 1000));
    EXPECT_EQ(std::count(big.begin(), big.end(), '*'), 9 + 5) << big;  // 9 squarings, 6 factors
    EXPECT_EQ(big.find("pow"), std::string::npos);
}

TEST(Emit, SharedSubexpressionsBecomeTemporaries) {
    const ex shared = sin(x + y);
    EXPECT_EQ(printed(shared * shared + 2 * shared), "const Scalar t0 = std::sin(x[0] + x[1]);\n= t0*t0 + Scalar(2)*t0");
}

TEST(Emit, ExactDecimals) {
    EXPECT_TRUE(exact_decimal(0.0014).is_equal(numeric(7, 5000)));
    EXPECT_TRUE(exact_decimal(1.25e-6).is_equal(numeric(1, 800000)));
    EXPECT_TRUE(exact_decimal(-108).is_equal(numeric(-108)));
    EXPECT_EQ(scalar_literal(exact_decimal(0.0014) * exact_decimal(2.5)), "Scalar(0.0035)");
}
