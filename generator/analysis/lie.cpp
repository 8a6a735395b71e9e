#include "analysis/lie.hpp"

#include "symbolic/calculus.hpp"

#include <unordered_set>
#include <vector>

namespace ctrlgen {

using namespace GiNaC;

size_t distinct_nodes(const ex& e, size_t limit) {
    std::unordered_set<const basic*> seen;
    std::vector<ex> pending{e};
    while (!pending.empty() && seen.size() <= limit) {
        const ex next = pending.back();
        pending.pop_back();
        if (!seen.insert(&ex_to<basic>(next)).second) continue;
        for (size_t i = 0; i < next.nops(); ++i) pending.push_back(next.op(i));
    }
    return seen.size();
}

namespace {

ex within_bound(ex e, const char* what) {
    if (distinct_nodes(e, kMaxDerivedNodes) > kMaxDerivedNodes)
        throw ExpressionTooLarge(std::string(what) + " has more than " + std::to_string(kMaxDerivedNodes) +
                                 " distinct terms: the spec's expressions are too deeply nested or their derivatives "
                                 "grow too fast to derive a law from (write nested parts as [definitions])");
    return e;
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
    return within_bound(simplify_nonsmooth(sum), "a Lie derivative");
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
