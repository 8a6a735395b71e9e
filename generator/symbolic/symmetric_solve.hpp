// Solves with a small symmetric matrix of functions, M(x) a = F, as named
// intermediates: M = L D L' (L unit lower triangular, D diagonal; no square
// roots, no pivoting, which a positive definite M does not need), each
// factor and each result a definition (symbolic/definition.hpp). The
// derivatives of the solution follow by the chain rule through the factors,
// and the code printed from it is the factorisation and two triangular
// solves, straight-line, with one division per pivot: never a symbolic
// inverse, whose entries grow as n! for an n x n matrix.
#pragma once

#include <ginac/ginac.h>

#include <functional>
#include <string>
#include <vector>

namespace ctrlgen {

class SymmetricFactors {
public:
    // `name` names the factors in reports: D_<name>_i, L_<name>_i_j. `unique`
    // turns a wanted name into one nobody else uses.
    SymmetricFactors(const GiNaC::matrix& M, const std::string& name,
                     std::function<std::string(const std::string&)> unique);

    // M^-1 F, one definition per entry, named names[i].
    std::vector<GiNaC::ex> solve(const std::vector<GiNaC::ex>& F, const std::vector<std::string>& names) const;

    const std::vector<GiNaC::ex>& pivots() const { return D_; }  // D_1..D_n

private:
    GiNaC::ex L(size_t i, size_t j) const { return L_[i][j]; }
    std::vector<GiNaC::ex> D_;
    std::vector<std::vector<GiNaC::ex>> L_;  // L_[i][j] for j < i
};

}  // namespace ctrlgen
