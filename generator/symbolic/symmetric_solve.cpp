#include "symbolic/symmetric_solve.hpp"

#include "symbolic/definition.hpp"

#include <fmt/format.h>

namespace ctrlgen {

using namespace GiNaC;

SymmetricFactors::SymmetricFactors(const matrix& M, const std::string& name,
                                   std::function<std::string(const std::string&)> unique) {
    const size_t n = M.rows();
    D_.resize(n);
    L_.assign(n, std::vector<ex>(n, 0));
    for (size_t j = 0; j < n; ++j) {
        ex pivot = M(static_cast<unsigned>(j), static_cast<unsigned>(j));
        for (size_t k = 0; k < j; ++k) pivot -= L_[j][k] * L_[j][k] * D_[k];
        D_[j] = named(unique(fmt::format("D_{}_{}", name, j + 1)), pivot);
        for (size_t i = j + 1; i < n; ++i) {
            ex entry = M(static_cast<unsigned>(i), static_cast<unsigned>(j));
            for (size_t k = 0; k < j; ++k) entry -= L_[i][k] * L_[j][k] * D_[k];
            L_[i][j] = entry.is_zero() ? ex(0) : named(unique(fmt::format("L_{}_{}_{}", name, i + 1, j + 1)), entry / D_[j]);
        }
    }
}

std::vector<ex> SymmetricFactors::solve(const std::vector<ex>& F, const std::vector<std::string>& names) const {
    const size_t n = D_.size();
    // L y = F, then L' a = D^-1 y.
    std::vector<ex> y(n), a(n);
    for (size_t i = 0; i < n; ++i) {
        y[i] = F[i];
        for (size_t k = 0; k < i; ++k) y[i] -= L(i, k) * y[k];
    }
    for (size_t i = n; i-- > 0;) {
        ex value = y[i] / D_[i];
        for (size_t k = i + 1; k < n; ++k) value -= L(k, i) * a[k];
        a[i] = named(names[i], value);
    }
    return a;
}

}  // namespace ctrlgen
