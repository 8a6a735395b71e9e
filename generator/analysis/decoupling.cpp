#include "analysis/decoupling.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"

#include <algorithm>

namespace ctrlgen {

using namespace GiNaC;

namespace {

void collect_factors(const ex& e, exvector& out) {
    if (is_a<mul>(e)) {
        for (size_t i = 0; i < e.nops(); ++i) collect_factors(e.op(i), out);
        return;
    }
    if (is_a<power>(e)) {
        collect_factors(e.op(0), out);
        return;
    }
    if (is_ex_the_function(e, abs)) {
        collect_factors(e.op(0), out);
        return;
    }
    out.push_back(e);
}

// Between e and -e, the one whose canonical text is shorter or, equally long,
// smaller: a deterministic representative of the factor's sign.
ex sign_representative(const ex& e) {
    const ex minus = (-e).expand();
    const std::string a = to_text(e.expand()), b = to_text(minus);
    if (b.size() < a.size() || (b.size() == a.size() && b < a)) return minus;
    return e.expand();
}

std::string describe(const ex& factor, const lst& x) {
    // A factor linear in exactly one state reads better solved for it.
    for (const ex& s : x) {
        if (!factor.has(s)) continue;
        try {
            const ex rest = factor.subs(s == 0);  // throws where the factor has a pole at s = 0
            const ex slope = simplify(derivative(factor, ex_to<symbol>(s)));
            if (!depends_on(slope, x) && !depends_on(rest, x) && !slope.is_zero()) {
                const ex value = simplify(-rest / slope);
                return to_text(s) + " = " + to_text(value);
            }
        } catch (const std::exception&) {  // not linear in s: the next state, or the plain form
        }
    }
    return to_text(factor) + " = 0";
}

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

}  // namespace

std::vector<SingularFactor> zero_set(const ex& e, const lst& x) {
    // Factor by factor: a determinant is often a product of many factors
    // (one per output of a chain), and normal() of the whole product
    // multiplies them out, which grows exponentially with their number.
    exvector top;
    collect_factors(simplify_nonsmooth(e), top);
    exvector factors;
    for (const ex& t : top) {
        if (!depends_on(t, x)) continue;
        const ex nd = simplify_nonsmooth(t).normal().numer_denom();
        for (int part = 0; part < 2; ++part) {
            const ex polynomial = nd.op(part);
            ex factored = polynomial;
            try {
                factored = factor(polynomial);
            } catch (const std::exception&) {
            }
            collect_factors(factored, factors);
        }
    }
    std::vector<SingularFactor> out;
    std::vector<std::string> seen;
    for (const ex& f : factors) {
        if (!depends_on(f, x)) continue;
        const ex representative = sign_representative(f);
        const std::string key = to_text(representative);
        if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
        seen.push_back(key);
        out.push_back({representative, describe(representative, x)});
    }
    std::sort(out.begin(), out.end(),
              [](const SingularFactor& a, const SingularFactor& b) { return a.description < b.description; });
    return out;
}

Decoupling decoupling(const std::vector<OutputDegree>& outputs, size_t inputs, const lst& x) {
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
                       "): no vector relative degree exists for these outputs, so no static i/o-linearizing law";
        return d;
    }
    d.singular_set = zero_set(d.determinant, x);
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
