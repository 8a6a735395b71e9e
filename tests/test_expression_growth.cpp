// Expressions whose size must follow their true size, not the number of paths
// through them (issue: hostile inputs). Two shapes doubled with each step:
// - Lie derivatives along a chain of integrators of a transcendental output
//   (L_f^k sin(x1) has one term per partition of k, but its unexpanded form
//   repeats every sum of the product rule, twice as large per derivative);
// - definitions each using the one before several times (d_k = (d_(k-1) +
//   1)*(d_(k-1) - 2)), which every walk into a definition met once per path.
// The checks are on sizes and values, which are the same on every machine;
// the ctest timeout stands for "does not take 2^k steps".
#include "analysis/lie.hpp"
#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/expression_size.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::run_ctrlgen;
using ctrlgen::test::RunResult;
using ctrlgen::test::ScratchDir;

namespace {

// p(k), the partitions of k.
std::vector<size_t> partitions(int up_to) {
    std::vector<size_t> p(static_cast<size_t>(up_to) + 1, 0);
    p[0] = 1;
    for (int part = 1; part <= up_to; ++part)
        for (int k = part; k <= up_to; ++k) p[static_cast<size_t>(k)] += p[static_cast<size_t>(k - part)];
    return p;
}

// A chain of n integrators x_i' = x_(i+1), x_n' = u, with output `output`.
std::string chain_spec(int n, const std::string& output) {
    std::string s = fmt::format("name = \"chain{}\"\n", n);
    for (int i = 1; i <= n; ++i)
        s += fmt::format("[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i, i < n ? fmt::format("x{}", i + 1) : "u");
    s += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"" + output + "\"\n";
    std::string poles;
    for (int i = 0; i < n; ++i) poles += fmt::format("{}{}", i ? ", " : "", -1.0 - 0.25 * i);
    return s + "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[" + poles + "]]\n";
}

struct Chain {
    lst x;
    matrix f;
    explicit Chain(int n) : f(static_cast<unsigned>(n), 1) {
        for (int i = 1; i <= n; ++i) x.append(realsymbol(fmt::format("x{}", i)));
        for (unsigned i = 0; i + 1 < static_cast<unsigned>(n); ++i) f(i, 0) = x.op(i + 1);
    }
};

// L_f^k h by GiNaC's own diff, expanded after every step: the reference.
ex reference_lie_derivative(ex h, const Chain& c, int k) {
    for (int step = 0; step < k; ++step) {
        ex sum = 0;
        for (unsigned i = 0; i < c.x.nops(); ++i) sum += h.diff(ex_to<symbol>(c.x.op(i))) * c.f(i, 0);
        h = sum.expand();
    }
    return h;
}

double value_at(const ex& e, const lst& x, const std::vector<double>& point) {
    exmap m;
    for (size_t i = 0; i < x.nops(); ++i) m[x.op(i)] = point[i];
    return ex_to<numeric>(e.subs(m).evalf()).to_double();
}

}  // namespace

TEST(ExpressionGrowth, LieDerivativesOfSinAlongAChainHaveOneTermPerPartition) {
    const int n = 20;
    const Chain c(n);
    const std::vector<size_t> p = partitions(n);
    ex h = sin(c.x.op(0));
    for (int k = 1; k < n; ++k) {
        h = lie_derivative(h, c.f, c.x);
        // Expanded: one term per partition of k (Faa di Bruno), each a sin or
        // cos of x1 times a monomial of at most k factors.
        EXPECT_EQ(h.expand().nops(), k == 1 ? 2u : p[static_cast<size_t>(k)]) << "k = " << k;
        EXPECT_LE(tree_size(h, 1u << 30), 4 * static_cast<size_t>(k + 2) * p[static_cast<size_t>(k)]) << "k = " << k;
    }
    // The value: against GiNaC's diff at random points.
    const ex reference = reference_lie_derivative(sin(c.x.op(0)), c, n - 1);
    std::mt19937 random(3);
    std::uniform_real_distribution<double> coordinate(-1.5, 1.5);
    for (int trial = 0; trial < 5; ++trial) {
        std::vector<double> point;
        for (int i = 0; i < n; ++i) point.push_back(coordinate(random));
        const double expected = value_at(reference, c.x, point);
        EXPECT_NEAR(value_at(h, c.x, point), expected, 1e-12 * (1 + std::fabs(expected)));
    }
}

TEST(ExpressionGrowth, OtherTranscendentalOutputsStayPolynomialInTheChainLength) {
    const Chain c(12);
    const std::vector<std::function<ex(const ex&)>> outputs = {
        [](const ex& x1) { return exp(exp(exp(exp(x1)))); },
        [](const ex& x1) { return atan(x1); },
        [](const ex& x1) { return log(1 + pow(x1, 2)); },
        [](const ex& x1) { return x1 + sin(x1) * cos(x1); },
    };
    for (size_t which = 0; which < outputs.size(); ++which) {
        const ex h0 = outputs[which](c.x.op(0));
        ex h = h0;
        size_t before = 0;
        for (int k = 1; k <= 8; ++k) {
            h = lie_derivative(h, c.f, c.x);
            const size_t size = tree_size(h, 1u << 30);
            // Growth per derivative stays far below the doubling (and more) of
            // the unexpanded form; sizes are deterministic.
            if (k >= 4) EXPECT_LT(size, 6 * before) << "output " << which << ", k = " << k;
            before = size;
        }
        const ex reference = reference_lie_derivative(h0, c, 8);
        const std::vector<double> point = {0.3, -0.4, 0.5, 0.2, -0.1, 0.7, -0.6, 0.35, 0.1, -0.2, 0.4, 0.25};
        const double expected = value_at(reference, c.x, point);
        EXPECT_NEAR(value_at(h, c.x, point), expected, 1e-10 * (1 + std::fabs(expected))) << "output " << which;
    }
}

TEST(ExpressionGrowth, AnalyzeDerivesTwentyStatesOfSinAndRefusesWhatIsTooLarge) {
    ScratchDir dir;
    const RunResult sin20 = run_ctrlgen({"analyze", dir.write("sin20.toml", chain_spec(20, "sin(x1)"))});
    EXPECT_EQ(sin20.exit_code, 0) << sin20.err;
    EXPECT_NE(sin20.out.find("relative degree"), std::string::npos) << sin20.out.substr(0, 400);

    // exp(exp(exp(exp(x1)))) along 16 integrators has millions of terms
    // written out: refused at the output's line, not derived for minutes.
    const std::string spec = chain_spec(16, "exp(exp(exp(exp(x1))))");
    const RunResult exp16 = run_ctrlgen({"analyze", dir.write("exp16.toml", spec)});
    EXPECT_EQ(exp16.exit_code, 1);
    const size_t line = static_cast<size_t>(std::count(spec.begin(), spec.begin() + static_cast<long>(spec.find("name = \"y\"")), '\n')) + 1;
    EXPECT_NE(exp16.err.find(fmt::format("exp16.toml:{}: output `y`", line)), std::string::npos) << exp16.err;
    EXPECT_NE(exp16.err.find("Lie derivative"), std::string::npos) << exp16.err;
}

namespace {

// [definitions] d0 = "x1", d_k = shape(d_(k-1), d_(k-2)); one state x1' = d_depth + u.
std::string definitions_spec(int depth, const std::function<std::string(int)>& shape, const std::string& output = "x1") {
    std::string s = "name = \"deep\"\n[definitions]\nd0 = \"x1\"\nd1 = \"x1 + 1\"\n";
    for (int k = 2; k <= depth; ++k) s += fmt::format("d{} = \"{}\"\n", k, shape(k));
    return s + fmt::format("[[state]]\nname = \"x1\"\nrate = \"d{} + u\"\n", depth) +
           "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"" + output + "\"\n";
}

const Definition& definition_named(const Model& m, const std::string& name) {
    for (const Definition& d : m.definitions)
        if (d.name == name) return d;
    throw std::runtime_error("no definition " + name);
}

}  // namespace

TEST(ExpressionGrowth, TheIssuesChainOfDefinitionsIsReadAtOnce) {
    // Each definition uses the one before twice: 2^24 paths to x1.
    const std::string spec = definitions_spec(24, [](int k) { return fmt::format("(d{0} + 1)*(d{0} - 2)", k - 1); });
    const Model m = parse_spec(spec, "deep.toml");
    ASSERT_EQ(m.definitions.size(), 25u);
    const ex d24 = definition_named(m, "d24").expr;
    ASSERT_TRUE(is_exactly_a<definition>(d24));
    const realsymbol x1 = m.states[0].symbol;
    EXPECT_TRUE(d24.has(x1));
    EXPECT_FALSE(d24.has(realsymbol("x2")));
    // Substituted and evaluated through the levels: d_k(-1) follows the
    // recurrence, exactly (d1 = 0, d2 = -2, d3 = 4, d4 = 10, ...).
    const ex at = definition_named(m, "d12").expr.subs(x1 == -1);
    double value = 0;  // d1 at x1 = -1
    for (int k = 2; k <= 6; ++k) value = (value + 1) * (value - 2);
    EXPECT_DOUBLE_EQ(ex_to<numeric>(definition_named(m, "d6").expr.subs(x1 == -1)).to_double(), value);
    EXPECT_TRUE(is_a<numeric>(at));
    // The rate keeps the name: x1' = d24 + u.
    EXPECT_EQ(tree_size(m.states[0].rate, 100), 3u);
}

TEST(ExpressionGrowth, DerivativesThroughDefinitionsStayLinearInTheChain) {
    // Shapes using their predecessors two and three times, and two levels
    // back (a Fibonacci-like graph); each bounded, so values can be checked.
    const std::vector<std::function<std::string(int)>> shapes = {
        [](int k) { return fmt::format("d{0}*(1 - d{0})/2", k - 1); },
        [](int k) { return fmt::format("sin(d{0})*cos(d{0})/2 + d{0}^2/4", k - 1); },
        [](int k) { return fmt::format("(d{0}*d{1} + d{0})/3", k - 1, k - 2); },
    };
    for (size_t which = 0; which < shapes.size(); ++which) {
        const Model m = parse_spec(definitions_spec(60, shapes[which]), "deep.toml");
        const symbol& x1 = m.states[0].symbol;
        const ex d60 = definition_named(m, "d60").expr;
        const ex slope = derivative(d60, x1);
        // Names for the large derivatives, so the derivative is a chain of
        // them as long as the definitions' chain, not 2^60 terms.
        EXPECT_LE(tree_size(slope, 1u << 20), 600u) << "shape " << which;
        EXPECT_LE(definitions_in(slope).size(), 3u * 61u) << "shape " << which;
        // Its value against the central difference of d60's value.
        const double at = 0.3, step = 1e-6;
        auto value = [&](double x) { return ex_to<numeric>(d60.subs(x1 == x).evalf()).to_double(); };
        const double difference = (value(at + step) - value(at - step)) / (2 * step);
        const double exact = ex_to<numeric>(slope.subs(x1 == at).evalf()).to_double();
        EXPECT_NEAR(exact, difference, 1e-6 * (1 + std::fabs(exact))) << "shape " << which;
    }
}

TEST(ExpressionGrowth, DeepDefinitionsGoThroughAnalyzeAndAreRefusedByTheGeneratorOnlyWhereTooLarge) {
    ScratchDir dir;
    // The output itself through the definitions (its derivative is needed),
    // each using the one before three times (no coefficients: written out,
    // 1/4 of 1/4 of ... would be a number below double's range).
    auto spec = [](int depth) {
        return definitions_spec(depth, [](int k) { return fmt::format("sin(d{0})*cos(d{0}) - d{0}^2", k - 1); },
                                fmt::format("x1 + d{}/8", depth)) +
               "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[-2]]\n"
               // Where y = 0 the definitions' values are far out: no
               // equilibrium is found, which is not what this test is about.
               "zero_dynamics = \"accept_unstable\"\n";
    };
    // Six levels: generated, the header writing each definition out once.
    const std::string shallow = dir.write("shallow.toml", spec(6));
    const RunResult small = run_ctrlgen({"generate", shallow, "-o", dir.file("out")});
    EXPECT_EQ(small.exit_code, 0) << small.err;
    EXPECT_FALSE(ctrlgen::test::file_bytes(dir.file("out/deep/fl.hpp")).empty());
    // Twelve levels: 3^12 paths. analyze derives with the names; generate,
    // which writes definitions out, refuses at the rate's line instead of
    // running for minutes. (Deeper, the zero test's exact values at sample
    // points, which GiNaC builds as trees, grow again: 20 levels take 12 s.)
    const std::string deep_text = spec(12);
    const std::string deep = dir.write("deep.toml", deep_text);
    const RunResult analyzed = run_ctrlgen({"analyze", deep});
    EXPECT_EQ(analyzed.exit_code, 0) << analyzed.err;
    // Its loop check is skipped, not run on the definitions written out (which took a minute to lower).
    EXPECT_NE(analyzed.out.find("not checked: the laws cannot be printed, so not lowered for the check: " + deep + ":"),
              std::string::npos) << analyzed.out;
    const RunResult generated = run_ctrlgen({"generate", deep, "-o", dir.file("out40")});
    EXPECT_EQ(generated.exit_code, 1);
    const size_t rate_line =
        static_cast<size_t>(std::count(deep_text.begin(), deep_text.begin() + static_cast<long>(deep_text.find("rate =")), '\n')) + 1;
    EXPECT_NE(generated.err.find(fmt::format("deep.toml:{}: ", rate_line)), std::string::npos) << generated.err;
    EXPECT_NE(generated.err.find("rate of state `x1`: written out with the definitions it uses"), std::string::npos)
        << generated.err;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out40/deep/fl.hpp")));
}

// expanded_terms bounds what expand() writes before it pays for it (analysis/lie.cpp expands a derivative
// only where the count is at most 20,000: GiNaC builds a sum in time quadratic in its terms, and a random
// 7-state plant's dynamic extension spent minutes in one): exact where no like terms combine, an upper
// bound where they do, saturated at the limit.
TEST(ExpressionGrowth, ExpandedTermsCountWhatExpandWritesBeforeItPays) {
    const realsymbol a("a"), b("b"), c("c"), d("d"), e("e");
    const std::vector<ex> distinct = {(a + b) * (c + d + e), pow(a + b + c, 3), pow(a + b, 2) * (c + d), sin(a + b) * (c + d),
                                      (a + b) * pow(c + d, -1), pow(a + b, numeric(1, 2)) * (c + e), a * b * c, (a + 1) * (b + 2)};
    const auto terms = [](const ex& x) { return is_a<add>(x) ? x.nops() : size_t{1}; };
    for (const ex& x : distinct) EXPECT_EQ(expanded_terms(x, 1000), terms(x.expand())) << x;
    // Like terms combine: (a + b)(a - b) = a^2 - b^2 is counted 4, written 2.
    EXPECT_EQ(expanded_terms((a + b) * (a - b), 1000), 4u);
    EXPECT_EQ(terms(((a + b) * (a - b)).expand()), 2u);
    // Saturated: (a + b + c + d + e)^40 has C(44, 40) = 135,751 terms.
    EXPECT_EQ(expanded_terms(pow(a + b + c + d + e, 40), 1000), 1001u);
    EXPECT_EQ(expanded_terms(pow(a + b + c + d + e, 40), 200000), static_cast<size_t>(binomial(numeric(44), numeric(40)).to_long()));
    ex sum = 0;
    for (const ex& s : {a, b, c, d, e}) sum += s;
    sum += 1;
    const ex cubed = (sum + 1) * (sum + 2) * (sum + 3);
    EXPECT_EQ(expanded_terms(cubed, 100000), 216u);  // 6 terms each (5 symbols and a number)
    // A shared subexpression counted at each place it occurs: d_(k+1) = d_k (d_k + 1) has t_k (t_k + 1) terms,
    // 2, 6, 42, 1806, then beyond the limit.
    ex nested = a + b;
    std::vector<size_t> counts;
    for (int k = 0; k < 5; ++k, nested = nested * (nested + 1)) counts.push_back(expanded_terms(nested, 20000));
    EXPECT_EQ(counts, (std::vector<size_t>{2, 6, 42, 1806, 20001}));
}
