// print/: the C++ printer on its own, over the lowering of single expressions: integer powers as products (repeated
// squaring beyond x^4), shared subexpressions as temporaries, folded
// constants as exact rationals.
#include "cpp_block.hpp"
#include "emit/latex.hpp"
#include "emit/printed_form.hpp"
#include "spec/parse.hpp"
#include "support.hpp"

#include <fstream>
#include <iterator>

using namespace GiNaC;
using namespace ctrlgen;

namespace {

const realsymbol x("x"), y("y"), a("a"), b("b"), k("k");
const std::set<std::string> parameters = {"a", "b", "k"};

// The statements and the expression printing e, with x -> x[0], y -> x[1],
// and the parameters a, b, k -> p.a, p.b, p.k.
std::string printed(const ex& e) {
    ExpressionGraph graph({{"x", "x[0]"}, {"y", "x[1]"}, {"a", "p.a"}, {"b", "p.b"}, {"k", "p.k"}}, {}, parameters);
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
    // A square in a denominator keeps its parenthesis: x/(y*y), not x/y*y.
    EXPECT_EQ(printed(x * pow(y, -2)), "= x[0]/(x[1]*x[1])");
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
    // t0^2 + 2 t0 in Horner form: (2 + t0) t0, one operation less.
    EXPECT_EQ(printed(shared * shared + 2 * shared), "const Scalar t0 = ctrlgen::sin(x[0] + x[1]);\n= (Scalar(2) + t0)*t0");
}

TEST(Emit, ParameterFactorsAreGroupedToFold) {
    // The parameters' part of a product comes first, in one parenthesis, so
    // that a compiler folds it when the parameters are constants.
    EXPECT_EQ(printed(4 * a * x * y / b), "= (Scalar(4)*p.a/p.b)*x[0]*x[1]");
    EXPECT_EQ(printed(-4 * a * x / b), "= -(Scalar(4)*p.a/p.b)*x[0]");
    // ... and of a sum: the parameters' terms first.
    EXPECT_EQ(printed(a + x + b), "= (p.a + p.b) + x[0]");
    // A single parameter factor needs no parenthesis.
    EXPECT_EQ(printed(a * x), "= p.a*x[0]");
}

TEST(Emit, ParameterFactorsGoIntoSumsThatAbsorbThem) {
    // (4/k) (k a x + b y): k cancels, the constants combine, no product outside.
    EXPECT_EQ(printed(4 / k * (k * a * x + b * y)), "= (Scalar(4)*p.b/p.k)*x[1] + (Scalar(4)*p.a)*x[0]");
    // A sum with two bare terms keeps the factor outside: a (x + y) is cheaper than a x + a y.
    EXPECT_EQ(printed(a * (x + y)), "= (x[0] + x[1])*p.a");
}

TEST(Emit, PolynomialsInNestedForm) {
    // a x^2 y + b x^2 + k y: x^2 (a y + b) + k y, 5 operations instead of 7.
    const ex e = a * pow(x, 2) * y + b * pow(x, 2) + k * y;
    const ex form = printed_form(e, parameters);
    EXPECT_TRUE((form - e).expand().is_zero()) << form;
    EXPECT_LT(evaluation_cost(form, parameters), evaluation_cost(e, parameters)) << form;
    EXPECT_EQ(printed(e), "= (p.a*x[1] + p.b)*x[0]*x[0] + p.k*x[1]");
    // Expanding a product of sums is kept only when it is cheaper: (x + y)^3 is
    // 3 operations as it stands.
    EXPECT_EQ(printed(pow(x + y, 3)), "const Scalar t0 = x[0] + x[1];\n= t0*t0*t0");
}

TEST(Emit, PrintedFormIsEqualAndNotDearer) {
    // Random sums of products of sums; the printed form is the same
    // expression and never costs more to evaluate.
    std::mt19937 rng(3);
    const std::vector<ex> atoms = {x, y, a, b, k, abs(x), pow(y, -1), x - a, y + b * x};
    for (int trial = 0; trial < 200; ++trial) {
        ex e = 0;
        for (int t = 0; t < 1 + static_cast<int>(rng() % 4); ++t) {
            ex term = static_cast<int>(rng() % 5) - 2;
            for (int f = 0; f < 1 + static_cast<int>(rng() % 3); ++f) term *= pow(atoms[rng() % atoms.size()], 1 + rng() % 2);
            e += term;
        }
        const ex form = printed_form(e, parameters);
        EXPECT_TRUE(normal(form - e).is_zero()) << e << " printed as " << form;
        EXPECT_LE(evaluation_cost(form, parameters), evaluation_cost(e, parameters)) << e << " printed as " << form;
    }
}

TEST(Emit, ExactDecimals) {
    EXPECT_TRUE(exact_decimal(0.0014).is_equal(numeric(7, 5000)));
    EXPECT_TRUE(exact_decimal(1.25e-6).is_equal(numeric(1, 800000)));
    EXPECT_TRUE(exact_decimal(-108).is_equal(numeric(-108)));
    EXPECT_EQ(scalar_literal(exact_decimal(0.0014) * exact_decimal(2.5)), "Scalar(0.0035)");
}

// The derivation report's LaTeX: a sum in a denominator next to another
// factor keeps its parentheses (it printed a/(b - c d - e) for a/((b - c)(d - e))).
TEST(Emit, LatexDenominatorSumsKeepTheirParentheses) {
    const realsymbol a("a"), b("b"), c("c"), d("d");
    const std::string text = latex(a / ((b - c) * (d + c)));
    EXPECT_NE(text.find("\\left(b - c\\right)"), std::string::npos) << text;
    EXPECT_NE(text.find("\\left(c + d\\right)"), std::string::npos) << text;
    EXPECT_EQ(latex(a / (b - c)), "\\frac{a}{b - c}");
}

namespace {

// A spec of specs/ (NAME.toml) with `from` replaced by `to` (once), compiled,
// and the text of its controller header NAME/CONTROLLER.hpp.
std::string law_with(const std::string& spec, const std::string& controller,
                     const std::vector<std::pair<std::string, std::string>>& edits) {
    std::ifstream in(ctrlgen::test::spec_path(spec + ".toml"));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const auto& [from, to] : edits) {
        const size_t at = text.find(from);
        if (at == std::string::npos) throw std::runtime_error(spec + ".toml has no `" + from + "`");
        text.replace(at, from.size(), to);
    }
    const ctrlgen::Compiled c = ctrlgen::compile_model(ctrlgen::parse_spec(text, spec + ".toml"));
    for (const auto& [name, file] : ctrlgen::generated_files(c))
        if (name == spec + "/" + controller + ".hpp") return file;
    throw std::runtime_error("no " + controller + ".hpp");
}

std::string voltage1_law_with(const std::vector<std::pair<std::string, std::string>>& edits) {
    return law_with("amb_voltage1", "backstepping", edits);
}

}  // namespace

// Anti-windup of K(s): its states hold in step() while an input is saturated
// only when K has integral action (a pole at s = 0), and only with a range to
// saturate to.
TEST(Emit, KStatesHoldWhileSaturatedOnlyWithIntegralAction) {
    const std::string with_range = "name = \"u1\"\n";
    const std::string ranged = "name = \"u1\"\nrange = [-30, 30]\n";
    const std::string integrating = voltage1_law_with(
        {{"K      = { numerator = [-4.312e7, -1.078e9], denominator = [1, 400, 6e4] }",
          "K      = { numerator = [-4.312e7, -1.078e9, -1e10], denominator = [1, 400, 6e4, 0] }"},
         {with_range, ranged}});
    EXPECT_NE(integrating.find("const bool limited = out.mode == Mode::regular_saturated;"), std::string::npos);
    EXPECT_NE(integrating.find("if (!limited) memory.xk1 = z[0];"), std::string::npos);
    EXPECT_NE(integrating.find("ctrlgen::limit(out.u[0], c.u1_low, c.u1_high)"), std::string::npos);
    const std::string proportional = voltage1_law_with({{with_range, ranged}});  // the paper's K: no pole at 0
    EXPECT_NE(proportional.find("Mode::regular_saturated"), std::string::npos);
    EXPECT_EQ(proportional.find("if (!limited)"), std::string::npos);
    const std::string unranged = voltage1_law_with(
        {{"K      = { numerator = [-4.312e7, -1.078e9], denominator = [1, 400, 6e4] }",
          "K      = { numerator = [-4.312e7, -1.078e9, -1e10], denominator = [1, 400, 6e4, 0] }"}});
    EXPECT_EQ(unranged.find("_saturated"), std::string::npos);
    EXPECT_EQ(unranged.find("if (!limited)"), std::string::npos);
}

namespace {

size_t occurrences(const std::string& text, const std::string& what) {
    size_t count = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++count;
    return count;
}

// The states' updates z[i] = ... that step() prints (every overload), from
// the comment before them to the first store into memory after them.
std::string updates(const std::string& text) {
    std::string out;
    for (size_t at = text.find("// z+ = Ad z + Bd w"); at != std::string::npos; at = text.find("// z+ = Ad z + Bd w", at + 1))
        out += text.substr(at, text.find("\n    memory.", at) - at);
    return out;
}

}  // namespace

// Linear states advance block by block, with the products that are not 0 for
// every dt only. A K(s) of order 3 with a pole at 0 is one block of three
// coupled states (controllable form: z1' and z2' read the next state, z3' all
// but z1, whose column of A is 0 then), so nothing reaches z1 but z1 itself:
// Ad has 7 products that are not 0 for every dt, not 9, and Bd 3 (w drives z3,
// which reaches all). amb_voltage4's four loops, two states each reading one
// position, are four blocks of 2 x 2 and 2 x 1: 6 products a block, 24 for the
// 8 x 8 and 8 x 4 of a dense step (96); its loops' K(s) are equal, so the
// blocks share one Ad, Bd, computed once; with the first loop's K(s) of order
// 3 they are a block of 3 with its own Ad0, Bd0 and three of 2 sharing Ad1,
// Bd1. (Both step() overloads print the same update, hence the factors 2.)
TEST(Emit, LinearStatesAdvanceInIndependentBlocks) {
    const std::string order3_header = voltage1_law_with(
        {{"K      = { numerator = [-4.312e7, -1.078e9], denominator = [1, 400, 6e4] }",
          "K      = { numerator = [-4.312e7, -1.078e9, -1e10], denominator = [1, 400, 6e4, 0] }"}});
    EXPECT_NE(order3_header.find("    ctrlgen::Matrix<Scalar, 3, 3> hold_Ad{};\n"), std::string::npos);
    EXPECT_NE(order3_header.find("    ctrlgen::Matrix<Scalar, 3, 1> hold_Bd{};\n"), std::string::npos);
    EXPECT_NE(order3_header.find("ctrlgen::zero_order_hold(A, B, dt, memory.hold_Ad, memory.hold_Bd);"), std::string::npos);
    EXPECT_EQ(order3_header.find("hold_Ad0"), std::string::npos);
    const std::string order3 = updates(order3_header);
    EXPECT_EQ(occurrences(order3, "*memory.xk1"), 2u * 1);  // z1 reaches z1 only
    EXPECT_EQ(occurrences(order3, "*memory.xk2"), 2u * 3);
    EXPECT_EQ(occurrences(order3, "*memory.xk3"), 2u * 3);
    EXPECT_EQ(occurrences(order3, "memory.hold_Ad("), 2u * 7);
    EXPECT_EQ(occurrences(order3, "memory.hold_Bd("), 2u * 3);

    std::ifstream in(std::string(CTRLGEN_SOURCE_DIR) + "/generated/amb_voltage4/backstepping.hpp");
    const std::string voltage4_header((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_FALSE(voltage4_header.empty());
    EXPECT_NE(voltage4_header.find("    ctrlgen::Matrix<Scalar, 2, 2> hold_Ad{};"), std::string::npos);
    EXPECT_NE(voltage4_header.find("    ctrlgen::Matrix<Scalar, 2, 1> hold_Bd{};"), std::string::npos);
    EXPECT_EQ(voltage4_header.find("hold_Ad0"), std::string::npos);  // the four loops' K(s) are equal: one Ad, Bd
    EXPECT_EQ(occurrences(voltage4_header, "ctrlgen::zero_order_hold("), 1u);
    EXPECT_EQ(voltage4_header.find("Matrix<Scalar, 8, 8>"), std::string::npos);
    EXPECT_EQ(voltage4_header.find("hold_step("), std::string::npos);
    const std::string voltage4 = updates(voltage4_header);
    EXPECT_EQ(occurrences(voltage4, "memory.hold_Ad("), 2u * 4 * 4);
    EXPECT_EQ(occurrences(voltage4, "memory.hold_Bd("), 2u * 4 * 2);
    for (const std::string state : {"xk_f_x_1", "xk_f_x_2", "xk_f_y_1", "xk_f_y_2", "xk_tau_y_1", "xk_tau_y_2", "xk_tau_x_1",
                                    "xk_tau_x_2"})
        EXPECT_EQ(occurrences(voltage4, "*memory." + state + " "), 2u * 2) << state;  // the 2 states of its block
    for (const std::string position : {"y[0]", "y[1]", "y[2]", "y[3]"})
        EXPECT_EQ(occurrences(voltage4, "*" + position + ";"), 2u * 2) << position;

    const std::string mixed_header = law_with(
        "amb_voltage4", "backstepping",
        {{"K      = { numerator = [-4.312e+07, -1.078e+09], denominator = [1, 400, 60000] }",
          "K      = { numerator = [-4.312e7, -1.078e9, -1e10], denominator = [1, 400, 6e4, 0] }"}});
    EXPECT_NE(mixed_header.find("    ctrlgen::Matrix<Scalar, 3, 3> hold_Ad0{};"), std::string::npos);
    EXPECT_NE(mixed_header.find("    ctrlgen::Matrix<Scalar, 3, 1> hold_Bd0{};"), std::string::npos);
    EXPECT_NE(mixed_header.find("    ctrlgen::Matrix<Scalar, 2, 2> hold_Ad1{};\n"), std::string::npos);
    EXPECT_NE(mixed_header.find("    ctrlgen::Matrix<Scalar, 2, 1> hold_Bd1{};"), std::string::npos);
    EXPECT_EQ(mixed_header.find("hold_Ad2"), std::string::npos);
    EXPECT_EQ(occurrences(mixed_header, "ctrlgen::zero_order_hold("), 2u);
    const std::string mixed = updates(mixed_header);
    EXPECT_EQ(occurrences(mixed, "memory.hold_Ad0("), 2u * 7);
    EXPECT_EQ(occurrences(mixed, "memory.hold_Bd0("), 2u * 3);
    EXPECT_EQ(occurrences(mixed, "memory.hold_Ad1("), 2u * 3 * 4);
    EXPECT_EQ(occurrences(mixed, "memory.hold_Bd1("), 2u * 3 * 2);
}

// Two varying bases with reciprocals: one division for both, 1/u = v/(u v)
// and 1/v = u/(u v) (three products for a division), and each reciprocal's
// powers by products. A single reciprocal divides as before.
TEST(Emit, TwoReciprocalsShareOneDivision) {
    const ex u = x - a, v = x + a;
    const std::string both = printed(pow(u, -2) + y * pow(u, -1) + pow(v, -3) + y * pow(v, -1));
    EXPECT_EQ(std::count(both.begin(), both.end(), '/'), 1) << both;
    EXPECT_NE(both.find("Scalar(1)/(t0*t1)"), std::string::npos) << both;
    const std::string one = printed(pow(u, -2) + y * pow(u, -1));
    EXPECT_EQ(std::count(one.begin(), one.end(), '/'), 1) << one;
    EXPECT_NE(one.find("Scalar(1)/t0;"), std::string::npos) << one;
    // t3 = 1/(a + x) = 1/v, t4 = 1/(a - x) = -1/u: u^-2 + y/u + v^-3 + y/v.
    EXPECT_NE(both.find("= t3*x[1] - t4*x[1] + t4*t4 + t3*t3*t3"), std::string::npos) << both;
}

// A sum whose first term (in canonical order) is negative leads with one that
// is not: the product then prints with its number's magnitude, 0.5*x*y as
// elsewhere, which a compiler shares with the same product in another sum.
TEST(Emit, ASumLeadsWithATermThatIsNotNegative) {
    const std::string text = printed(-x * y / 2 + sin(y) + cos(x));
    EXPECT_EQ(text.find("= Scalar(-0.5)"), std::string::npos) << text;
    EXPECT_NE(text.find(" - Scalar(0.5)*x[0]*x[1]"), std::string::npos) << text;
    // All negative: nothing to lead with.
    const std::string negative = printed(-x * y / 2 - sin(y));
    EXPECT_EQ(negative.find("= Scalar(-0.5)*x[0]*x[1] - ctrlgen::sin(x[1])"), 0u) << negative;
}
