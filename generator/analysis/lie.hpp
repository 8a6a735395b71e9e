// Lie derivatives and brackets of vector fields given as GiNaC column matrices
// over the state symbols. Results are simplified with the non-smooth identities
// but not expanded: factored forms like (s0 - x1)^2 give shorter generated code
// that loses less precision in float than their expansion.
#pragma once

#include <ginac/ginac.h>

#include <stdexcept>
#include <string>

namespace ctrlgen {

// A derived expression grew beyond what the generator computes with (a spec
// whose derivatives explode, such as a function nested hundreds of levels
// deep): thrown by lie_derivative and lie_bracket, and reported by the
// pipeline as an error of the spec at the output (or model) it came from.
// The bound is on the expression's distinct nodes, so that the same spec is
// refused on every machine, however fast.
class ExpressionTooLarge : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};
constexpr size_t kMaxDerivedNodes = 200000;
// The number of distinct nodes of e (shared subexpressions once), counted up
// to `limit` (a count above it means "more than limit").
size_t distinct_nodes(const GiNaC::ex& e, size_t limit);

// d F / d x: rows of F, columns of x.
GiNaC::matrix jacobian(const GiNaC::matrix& F, const GiNaC::lst& x);
// Gradient of a scalar as a row.
GiNaC::matrix gradient(const GiNaC::ex& h, const GiNaC::lst& x);

// L_f h = (dh/dx) f.
GiNaC::ex lie_derivative(const GiNaC::ex& h, const GiNaC::matrix& f, const GiNaC::lst& x);
// L_f^k h (k >= 0).
GiNaC::ex lie_derivative(const GiNaC::ex& h, const GiNaC::matrix& f, const GiNaC::lst& x, int k);

// Column j of a matrix.
GiNaC::matrix column(const GiNaC::matrix& G, unsigned j);

// [f, g] = (dg/dx) f - (df/dx) g.
GiNaC::matrix lie_bracket(const GiNaC::matrix& f, const GiNaC::matrix& g, const GiNaC::lst& x);
// ad_f^k g: ad_f^0 g = g, ad_f^k g = [f, ad_f^(k-1) g].
GiNaC::matrix ad(const GiNaC::matrix& f, const GiNaC::matrix& g, const GiNaC::lst& x, int k);

}  // namespace ctrlgen
