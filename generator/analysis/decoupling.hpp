// Decoupling matrix A(x) of a set of outputs with relative degrees, its
// determinant and singular set, and the i/o-linearizing law u = A^-1 (v - b).
#pragma once

#include "analysis/relative_degree.hpp"
#include "symbolic/factor_set.hpp"

#include <ginac/ginac.h>

#include <string>
#include <vector>

namespace ctrlgen {

struct Decoupling {
    bool defined = false;               // every output has a relative degree
    GiNaC::matrix A;                    // m x m: rows L_gj L_f^(ri-1) h_i
    GiNaC::matrix b;                    // m x 1: L_f^ri h_i
    GiNaC::ex determinant;
    bool singular_everywhere = false;   // det A == 0 identically: no vector relative degree
    // det A = 0 or undefined where one of these factors vanishes
    // (symbolic/factor_set.hpp: factored, simplified, and only what is proved
    // never to vanish at the spec's parameters left out)...
    std::vector<SingularFactor> singular_set;
    // ...and what was left out of it, with the reason (each a proof).
    std::vector<DroppedFactor> dropped;
    std::string diagnostic;
};

// `x` are the states: factors that do not depend on them are not singular.
// `parameter_values` (`p == value`, Model::parameter_values()) are what the
// proofs that a factor never vanishes use; a factor without states that is 0
// there makes A singular everywhere. Empty: no parameter has a known value.
Decoupling decoupling(const std::vector<OutputDegree>& outputs, size_t inputs, const GiNaC::lst& x,
                      const GiNaC::lst& parameter_values = GiNaC::lst());

// det M and adj(M) of a square matrix by cofactor expansion: GiNaC's own
// determinant() and inverse() normalise, choosing signs by hash order.
GiNaC::ex cofactor_determinant(const GiNaC::matrix& M);
GiNaC::matrix adjugate(const GiNaC::matrix& M);

// u = A^-1 (v - b) = adj(A) (v - b) / det A. A must be square and non-singular.
GiNaC::matrix linearizing_law(const Decoupling& d, const GiNaC::matrix& v);
// adj(A) (v - b): the numerator of the law, for laws that treat det A apart
// (the singular band of the io_linearization method).
GiNaC::matrix law_numerator(const Decoupling& d, const GiNaC::matrix& v);

}  // namespace ctrlgen
