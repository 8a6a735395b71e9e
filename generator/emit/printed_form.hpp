// The form in which the emitter prints an expression: equal to it, cheaper to
// evaluate. The derivation keeps the form that reads like the paper; the
// generated code gets this one.
#pragma once

#include <ginac/ginac.h>

#include <set>
#include <string>

namespace ctrlgen {

// True when e is made of numbers and the named symbols only (parameters,
// gains: what does not change within a call).
bool parameters_only(const GiNaC::ex& e, const std::set<std::string>& parameters);

// Arithmetic operations to evaluate e, with parameter-only subexpressions
// free (a compiler folds them when the parameters are constants; otherwise
// they are computed once per call and shared). An estimate: shared
// subexpressions are counted at each use.
int evaluation_cost(const GiNaC::ex& e, const std::set<std::string>& parameters);

// e rewritten, bottom up, into the cheapest of these equal forms:
// - common factors out of sums: a x + b x = (a + b) x;
// - a product's parameter factor into a sum whose terms can absorb it:
//   (4/N) (N a x + b y) = 4 a x + (4 b/N) y (N cancels);
// - a sum or a product of sums expanded into a polynomial in what is not a
//   parameter (states, |x3|, 1/x4, ...) and put in nested (Horner) form,
//   x2^2 (A x1 + B) + C x1 + D, when that needs fewer operations.
// Choices depend on the expression only, not on GiNaC's term order.
GiNaC::ex printed_form(const GiNaC::ex& e, const std::set<std::string>& parameters);

}  // namespace ctrlgen
