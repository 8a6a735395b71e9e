// Definitions as named intermediates (symbolic/definition.hpp): their value is
// their expression for substitution, evaluation, has() and the chain rule;
// expansion and normal() keep them atoms; and a model written with them keeps
// its derived expressions short.
#include "analysis/derivation.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/numeric_form.hpp"

#include <fmt/format.h>

#include <random>

using namespace GiNaC;
using namespace ctrlgen;

namespace {

// Nodes of e's tree (shared subtrees counted once per use): its printed size.
size_t tree_size(const ex& e) {
    if (is_exactly_a<definition>(e)) return 1;
    size_t n = 1;
    for (size_t i = 0; i < e.nops(); ++i) n += tree_size(e.op(i));
    return n;
}

struct Symbols {
    realsymbol x{"x"}, y{"y"}, a{"a"};
    ex D = definition("D", sin(x * y) + a * pow(x, 2));
    ex E = definition("E", D * D + y);
};

}  // namespace

TEST(Definitions, ChainRuleGoesThroughThem) {
    Symbols s;
    const ex e = pow(s.E, 2) * s.x + abs(s.D);
    std::mt19937 random(7);
    std::uniform_real_distribution<double> value(-2, 2);
    for (const symbol* wrt : {&s.x, &s.y, &s.a}) {
        const ex named = derivative(e, *wrt);
        const ex pasted = derivative(without_definitions(e), *wrt);
        EXPECT_TRUE(named.has(s.E) || named.has(s.D)) << to_text(named);
        for (int k = 0; k < 20; ++k) {
            const lst point{s.x == value(random), s.y == value(random), s.a == value(random)};
            EXPECT_TRUE(test::close(value_at(named, point), value_at(pasted, point), 1e-12)) << wrt->get_name();
        }
        // GiNaC's own diff() reaches the same derivative of the definitions.
        EXPECT_TRUE(vanishes(s.D.diff(*wrt) - derivative(without_definitions(s.D), *wrt)));
    }
}

TEST(Definitions, SubstitutionSeesThroughAndDropsTheName) {
    Symbols s;
    // A substitution that changes the expression gives the expression, substituted.
    const ex at_x0 = s.D.subs(s.x == 0);
    EXPECT_FALSE(is_exactly_a<definition>(at_x0));
    EXPECT_TRUE(at_x0.is_zero()) << to_text(at_x0);
    // One that does not touch it keeps the name.
    realsymbol z("z");
    EXPECT_TRUE(is_exactly_a<definition>(s.D.subs(z == 1)));
    EXPECT_TRUE(s.E.has(s.x));
    EXPECT_DOUBLE_EQ(to_double(s.E, lst{s.x == 0.5, s.y == 2, s.a == 3}),
                     std::pow(std::sin(1.0) + 0.75, 2) + 2);
}

TEST(Definitions, ExpansionAndNormalFormKeepThemAtoms) {
    Symbols s;
    const ex expanded = expand(pow(s.E + 1, 2));
    EXPECT_EQ(expanded.nops(), 3u) << to_text(expanded);  // E^2 + 2 E + 1, nothing of E's expression
    EXPECT_LE(tree_size(expanded), 8u) << to_text(expanded);  // pasted, (D^2 + y + 1)^2 expands to far more
    EXPECT_TRUE(normal((pow(s.D, 2) - 1) / (s.D - 1)).is_equal(s.D + 1));
    EXPECT_EQ(to_text(s.D / s.E), "D/E");
}

TEST(Definitions, ZeroTestsEvaluateThem) {
    Symbols s;
    EXPECT_TRUE(vanishes(s.D - sin(s.x * s.y) - s.a * pow(s.x, 2)));
    EXPECT_FALSE(vanishes(s.D - s.a * pow(s.x, 2)));
    EXPECT_EQ(s.D.degree(s.a), 1);
    EXPECT_EQ(s.D.degree(s.y), 0);  // sin(x y) is no polynomial in y; GiNaC says 0 for it as for any function
    EXPECT_TRUE(s.D.coeff(s.a, 1).is_equal(pow(s.x, 2)));
}

TEST(Definitions, EqualByNameAndExpressionNotByObject) {
    realsymbol x("x");
    const ex one = definition("D", sin(x)), other = definition("D", sin(x)), different = definition("D", cos(x));
    EXPECT_TRUE(one.is_equal(other));
    EXPECT_FALSE(one.is_equal(different));
    EXPECT_EQ(one.gethash(), definition("D", exp(x)).gethash());  // from the name: no address enters the term order
}

// A chain of definitions, each the square of the one before plus a term: the
// pasted expression of D_k has 2^k copies of D_1, the named one stays short,
// and so do its Lie derivatives.
TEST(Definitions, DerivedExpressionsOfANestedModelStaySmall) {
    std::string spec = "name = \"nested\"\n[parameters]\nk = 0.3\n[definitions]\nD1 = \"sin(x1) + k*x2\"\n";
    for (int k = 2; k <= 12; ++k) spec += fmt::format("D{} = \"D{}^2/(1 + D{}^2) + k*x{}\"\n", k, k - 1, k - 1, k % 2 + 1);
    spec += "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"-D12 + u\"\n"
            "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n";
    const Model model = parse_spec(spec, "nested.toml");
    const Derivation d = derive(model);
    ASSERT_TRUE(d.outputs[0].relative_degree.has_value());
    EXPECT_EQ(*d.outputs[0].relative_degree, 2);
    const ex b = d.outputs[0].lie_f.at(2);
    EXPECT_LE(tree_size(b), 4u) << to_text(b);  // -D12
    // Its value is the pasted expression's, which is enormous.
    const ex pasted = without_definitions(b);
    EXPECT_GT(tree_size(pasted), 1000u);
    const lst point{model.states[0].symbol == 0.4, model.states[1].symbol == -0.7, model.parameters[0].symbol == 0.3};
    EXPECT_TRUE(test::close(value_at(b, point), value_at(pasted, point), 1e-13));
    // The derivation lists D1..D12 once, in the spec's order.
    ASSERT_EQ(model.definitions.size(), 12u);
    for (size_t i = 0; i < 12; ++i) EXPECT_EQ(model.definitions[i].name, "D" + std::to_string(i + 1));
}
