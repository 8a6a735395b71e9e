#include "analysis/decoupling.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"

#include <algorithm>

namespace ctrlgen {

using namespace GiNaC;

// Determinant by cofactor expansion. GiNaC's own determinant() and inverse()
// normalise their results, and normal() chooses the signs of denominators by
// hash order, which would change the emitted code from run to run.
ex cofactor_determinant(const matrix& A) {
    const unsigned n = A.rows();
    if (n == 0) return 1;
    if (n == 1) return A(0, 0);
    ex sum = 0;
    for (unsigned j = 0; j < n; ++j) {
        if (A(0, j).is_zero()) continue;
        matrix minor(n - 1, n - 1);
        for (unsigned r = 1; r < n; ++r)
            for (unsigned c = 0, k = 0; c < n; ++c)
                if (c != j) minor(r - 1, k++) = A(r, c);
        sum += ((j % 2) ? -1 : 1) * A(0, j) * cofactor_determinant(minor);
    }
    return sum;
}

matrix adjugate(const matrix& A) {
    const unsigned n = A.rows();
    matrix adj(n, n);
    if (n == 1) {
        adj(0, 0) = 1;
        return adj;
    }
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j) {
            matrix minor(n - 1, n - 1);
            for (unsigned r = 0, rr = 0; r < n; ++r) {
                if (r == i) continue;
                for (unsigned c = 0, cc = 0; c < n; ++c)
                    if (c != j) minor(rr, cc++) = A(r, c);
                ++rr;
            }
            adj(j, i) = (((i + j) % 2) ? -1 : 1) * cofactor_determinant(minor);
        }
    return adj;
}

Decoupling decoupling(const std::vector<OutputDegree>& outputs, size_t inputs, const lst& x, const lst& parameter_values) {
    Decoupling d;
    for (const OutputDegree& o : outputs)
        if (!o.relative_degree) {
            d.diagnostic = "an output has no relative degree, so there is no decoupling matrix";
            return d;
        }
    const unsigned m = static_cast<unsigned>(outputs.size());
    d.A = matrix(m, static_cast<unsigned>(inputs));
    d.b = matrix(m, 1);
    for (unsigned i = 0; i < m; ++i) {
        for (unsigned j = 0; j < inputs; ++j) d.A(i, j) = outputs[i].lg_lf[j];
        d.b(i, 0) = outputs[i].lie_f.back();
    }
    d.defined = true;
    if (m != inputs) {
        d.diagnostic = "the decoupling matrix is " + std::to_string(m) + "x" + std::to_string(inputs) +
                       ": i/o linearization needs as many outputs as inputs";
        return d;
    }
    // Kept as the product of entries the cofactor expansion gives (not
    // expanded), so that dividing the adjugate by it cancels common factors.
    d.determinant = simplify_nonsmooth(cofactor_determinant(d.A));
    if (vanishes(d.determinant)) {
        d.singular_everywhere = true;
        d.determinant = 0;
        d.diagnostic = "the decoupling matrix is singular everywhere (det A = 0 identically, rank " +
                       std::to_string(generic_rank(d.A)) + " < " + std::to_string(m) +
                       "): no vector relative degree exists for these outputs, so no static i/o-linearizing law (a dynamic "
                       "extension, delaying inputs through integrators, or flat outputs, which `ctrlgen analyze --flatness` "
                       "looks for, may give one)";
        return d;
    }
    FactorSet set = zero_set(d.determinant, x, parameter_values);
    d.singular_set = std::move(set.factors);
    d.dropped = std::move(set.dropped);
    if (!set.vanishing_constants.empty()) {
        std::string constants;
        for (const ex& c : set.vanishing_constants) constants += (constants.empty() ? "" : ", ") + to_text(c);
        d.singular_everywhere = true;
        d.diagnostic = "the decoupling matrix is singular for every x at the spec's parameters: det A has the factor " +
                       constants + ", which is 0 there, so there is no static i/o-linearizing law with these values";
    }
    return d;
}

matrix law_numerator(const Decoupling& d, const matrix& v) {
    const matrix numerator = adjugate(d.A).mul(v.sub(d.b));
    matrix out(numerator.rows(), 1);
    for (unsigned i = 0; i < numerator.rows(); ++i) out(i, 0) = simplify_nonsmooth(numerator(i, 0));
    return out;
}

matrix linearizing_law(const Decoupling& d, const matrix& v) {
    const matrix numerator = law_numerator(d, v);
    matrix out(numerator.rows(), 1);
    for (unsigned i = 0; i < numerator.rows(); ++i)
        out(i, 0) = simplify_nonsmooth(numerator(i, 0) / d.determinant);
    return out;
}

}  // namespace ctrlgen
