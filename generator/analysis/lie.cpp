#include "analysis/lie.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/expression_size.hpp"


namespace ctrlgen {

using namespace GiNaC;

namespace {

// The bound is on the expression's tree (every GiNaC algorithm after this
// one walks the tree), definitions counted by name: the same spec is
// refused on every machine, however fast, and as soon as a derivative is
// too large, not after the next one has been built.
ex within_bound(ex e, const char* what) {
    if (tree_size(e, kMaxDerivedNodes) > kMaxDerivedNodes)
        throw ExpressionTooLarge(std::string(what) + " has more than " + std::to_string(kMaxDerivedNodes) +
                                 " terms written out: the spec's expressions are too deeply nested or their derivatives "
                                 "grow too fast to derive a law from (write nested parts as [definitions])");
    return e;
}

// A derivative of a product of sums repeats the sums in every term of the
// product rule, so the unexpanded form of L_f^k h doubles with each k where
// its expansion follows the true number of terms (the Faa di Bruno terms of
// sin(x1) along a chain of integrators: 627 after 20 steps). Expanded only
// where that is smaller: the factored forms of a bearing's model, (s0 -
// x1)^2, print shorter and lose less in float than their expansion.
//
// Not where the expansion would have more than kMaxExpandedTerms terms before like terms combine: GiNaC
// builds such a sum in time quadratic in its terms (a random 7-state plant's dynamic extension spent
// minutes in one), and so many terms would have to cancel for it to be the smaller form.
ex smaller_of_expanded(const ex& e) {
    constexpr size_t kExpandAbove = 64;  // tree nodes; below, expanding cannot pay
    constexpr size_t kMaxExpandedTerms = 20000;
    const size_t written = tree_size(e, kMaxDerivedNodes);
    if (written <= kExpandAbove) return e;
    if (expanded_terms(e, kMaxExpandedTerms) > kMaxExpandedTerms) return e;
    const ex expanded = simplify_nonsmooth(e.expand());
    return tree_size(expanded, written) < written ? expanded : e;
}

}  // namespace

matrix jacobian(const matrix& F, const lst& x) {
    matrix J(F.rows(), static_cast<unsigned>(x.nops()));
    for (unsigned i = 0; i < F.rows(); ++i)
        for (unsigned j = 0; j < x.nops(); ++j) J(i, j) = simplify_nonsmooth(derivative(F(i, 0), ex_to<symbol>(x.op(j))));
    return J;
}

matrix gradient(const ex& h, const lst& x) {
    matrix row(1, 1);
    row(0, 0) = h;
    return jacobian(row, x);
}

ex lie_derivative(const ex& h, const matrix& f, const lst& x) {
    ex sum = 0;
    for (unsigned i = 0; i < x.nops(); ++i) {
        if (f(i, 0).is_zero()) continue;
        sum += derivative(h, ex_to<symbol>(x.op(i))) * f(i, 0);
    }
    return within_bound(smaller_of_expanded(simplify_nonsmooth(sum)), "a Lie derivative");
}

ex lie_derivative(const ex& h, const matrix& f, const lst& x, int k) {
    ex result = h;
    for (int i = 0; i < k; ++i) result = lie_derivative(result, f, x);
    return result;
}

matrix column(const matrix& G, unsigned j) {
    matrix c(G.rows(), 1);
    for (unsigned i = 0; i < G.rows(); ++i) c(i, 0) = G(i, j);
    return c;
}

matrix lie_bracket(const matrix& f, const matrix& g, const lst& x) {
    const matrix bracket = jacobian(g, x).mul(f).sub(jacobian(f, x).mul(g));
    matrix out(bracket.rows(), 1);
    for (unsigned i = 0; i < bracket.rows(); ++i) out(i, 0) = within_bound(simplify(bracket(i, 0)), "a Lie bracket");
    return out;
}

matrix ad(const matrix& f, const matrix& g, const lst& x, int k) {
    matrix result = g;
    for (int i = 0; i < k; ++i) result = lie_bracket(f, result, x);
    return result;
}

}  // namespace ctrlgen
