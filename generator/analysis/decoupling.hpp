// Decoupling matrix A(x) of a set of outputs with relative degrees, its
// determinant and singular set, and the i/o-linearizing law u = A^-1 (v - b).
#pragma once

#include "analysis/relative_degree.hpp"

#include <ginac/ginac.h>

#include <string>
#include <vector>

namespace ctrlgen {

// One piece of the singular set: `factor` = 0 (a factor of det A's numerator,
// or of its denominator, where A is not defined).
struct SingularFactor {
    GiNaC::ex factor;
    std::string description;   // "x3 = 0", "x1 = s0", ...
};

struct Decoupling {
    bool defined = false;               // every output has a relative degree
    GiNaC::matrix A;                    // m x m: rows L_gj L_f^(ri-1) h_i
    GiNaC::matrix b;                    // m x 1: L_f^ri h_i
    GiNaC::ex determinant;
    bool singular_everywhere = false;   // det A == 0 identically: no vector relative degree
    std::vector<SingularFactor> singular_set;
    std::string diagnostic;
};

// `x` are the states: factors that do not depend on them are not singular.
Decoupling decoupling(const std::vector<OutputDegree>& outputs, size_t inputs, const GiNaC::lst& x);

// u = A^-1 (v - b) = adj(A) (v - b) / det A. A must be square and non-singular.
GiNaC::matrix linearizing_law(const Decoupling& d, const GiNaC::matrix& v);
// adj(A) (v - b): the numerator of the law, for laws that treat det A apart
// (the singular band of the io_linearization method).
GiNaC::matrix law_numerator(const Decoupling& d, const GiNaC::matrix& v);

// The factors of e (after normal()) that depend on x, with abs() and powers
// stripped, in canonical order: the set where e or 1/e vanishes.
std::vector<SingularFactor> zero_set(const GiNaC::ex& e, const GiNaC::lst& x);

}  // namespace ctrlgen
