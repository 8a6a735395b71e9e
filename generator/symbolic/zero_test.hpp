// The one zero test of the analysis: is an expression of the states and
// parameters identically zero, what is the generic rank of a matrix of such
// expressions. Decided by evaluation at pseudo-random real points, not by
// expanding (which grows exponentially with the model); see
// docs/zero-test.md for the method, the points, the digits and the
// probability of a wrong verdict.
//
// States and parameters are real, so identities of real functions hold:
// sin^2 + cos^2 = 1, sqrt(x^2) = |x|, |x y| = |x| |y|. "Identically zero"
// means zero wherever the expression is defined, up to a set of measure zero
// (the derivatives of |x| and sign(x) are taken almost everywhere).
#pragma once

#include <ginac/ginac.h>

#include <vector>

namespace ctrlgen {

// True when e is zero at every real point where it is defined (almost
// everywhere). A structural zero costs nothing; anything else is evaluated.
bool vanishes(const GiNaC::ex& e);

// True when the sum of `terms` vanishes to within `relative` of the sum of
// their magnitudes at every sample point of vanishes() (a rounding bound of
// the double evaluation on top): for an identity whose numbers were computed
// in double (a Lyapunov matrix solved and rounded), which holds to that
// accuracy only. With relative = 0 it is vanishes() of the sum. True also
// where no sample point gives finite terms (nothing shows a mismatch there).
bool vanishes_within(const std::vector<GiNaC::ex>& terms, double relative);

// The rank of the matrix (given by its rows, every row `columns` long) at
// almost every real point: its rank at random points, in high precision.
size_t generic_rank(const std::vector<std::vector<GiNaC::ex>>& rows, size_t columns);
size_t generic_rank(const GiNaC::matrix& M);

// The decisions at one point: "is this zero here", "which side of 0 is it
// on". The point is `symbol == number` relations (what subs() takes); a
// floating-point number in it counts as the exact rational it is (0.1 as
// 3602879701896397/2^55), so give decimals as exact rationals (1/10) where the
// decimal is meant. Decided exactly, never by a value rounded in GiNaC's term
// order (which follows addresses): e is substituted with the exact numbers, so
// a rational function of rationals is an exact rational; what remains (sqrt,
// sin, exp of rationals) is evaluated at 80 and at 160 digits:
//   - the two agree to 10 digits on a non-zero value: that sign;
//   - the 160-digit value is 0, or below 10^-40 of the 80-digit one, or
//     below 10^-120 while the 80-digit one is 0 (rounding noise of a zero
//     shrinks with the digits): zero;
//   - a division by zero, a value that is not real, or anything else
//     (noise that grows with the digits: a division by a zero): undefined.
// Throws std::runtime_error when e has a symbol the point leaves free.
// docs/zero-test.md, "Decisions at a point".
enum class PointSign { negative, zero, positive, undefined };
PointSign sign_at(const GiNaC::ex& e, const GiNaC::lst& point);

// e's value at the point (numbers as sign_at() takes them) computed as
// sign_at() decides, then rounded to double: exact where it is a rational
// (0 where it is exactly 0), else from 80 digits. Throws UndefinedValue
// (symbolic/numeric_form.hpp) where sign_at() says undefined, and
// std::runtime_error for a symbol left free. Far slower than value_at():
// for the points where double cannot be trusted.
double exact_value_at(const GiNaC::ex& e, const GiNaC::lst& point);

// The point with every floating-point number replaced by the exact rational
// it is (exact_rational()): what sign_at() substitutes.
GiNaC::lst exact_point(const GiNaC::lst& point);

}  // namespace ctrlgen
