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

// The rank of the matrix (given by its rows, every row `columns` long) at
// almost every real point: its rank at random points, in high precision.
size_t generic_rank(const std::vector<std::vector<GiNaC::ex>>& rows, size_t columns);
size_t generic_rank(const GiNaC::matrix& M);

}  // namespace ctrlgen
