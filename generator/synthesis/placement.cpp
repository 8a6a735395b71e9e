#include "synthesis/placement.hpp"

#include "synthesis/keys.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ctrlgen {

namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;

std::optional<Placement> ackermann(const MatrixXd& A, const MatrixXd& b, const std::vector<std::complex<double>>& poles,
                                   std::string& failure) {
    const Eigen::Index n = A.rows();
    MatrixXd C(n, n);
    C.col(0) = b.col(0);
    for (Eigen::Index k = 1; k < n; ++k) C.col(k) = A * C.col(k - 1);
    Eigen::FullPivLU<MatrixXd> lu(C.transpose());
    if (!lu.isInvertible()) {
        failure = "the controllability matrix [b, Ab, ...] is singular";
        return std::nullopt;
    }
    // phi(A) = A^n + alpha^(n-1) A^(n-1) + ... + alpha^0 I, by Horner's rule.
    const std::vector<double> alpha = characteristic_coefficients(poles);
    MatrixXd phi = MatrixXd::Identity(n, n);
    for (size_t k = alpha.size(); k-- > 0;) phi = phi * A + alpha[k] * MatrixXd::Identity(n, n);
    Eigen::VectorXd last = Eigen::VectorXd::Zero(n);
    last(n - 1) = 1;
    const Eigen::VectorXd w = lu.solve(last);  // e_n' C^-1
    return Placement{MatrixXd(w.transpose() * phi), 1.0};
}

// An orthonormal basis of null(U1^H (A - p I)): the eigenvectors for p that
// some K reaches.
MatrixXcd allowed_subspace(const MatrixXd& A, const MatrixXd& U1, std::complex<double> p) {
    const Eigen::Index n = A.rows();
    const MatrixXcd shifted = A.cast<std::complex<double>>() - p * MatrixXcd::Identity(n, n);
    const MatrixXcd constraint = shifted.adjoint() * U1.cast<std::complex<double>>();  // n x (n - m)
    const Eigen::HouseholderQR<MatrixXcd> qr(constraint);
    const MatrixXcd Q = qr.householderQ() * MatrixXcd::Identity(n, n);
    return Q.rightCols(n - U1.cols());
}

// The partner of each complex pole: its conjugate, the next one not taken; -1 for a real pole.
std::vector<long> conjugate_partners(const std::vector<std::complex<double>>& poles) {
    std::vector<long> partner(poles.size(), -1);
    for (size_t j = 0; j < poles.size(); ++j)
        if (poles[j].imag() > 0)
            for (size_t k = 0; k < poles.size(); ++k)
                if (partner[k] < 0 && k != j && poles[k] == std::conj(poles[j])) {
                    partner[j] = static_cast<long>(k), partner[k] = static_cast<long>(j);
                    break;
                }
    return partner;
}

double condition_number(const MatrixXcd& X) {
    const Eigen::JacobiSVD<MatrixXcd> svd(X);
    const auto& s = svd.singularValues();
    return s(s.size() - 1) > 0 ? s(0) / s(s.size() - 1) : std::numeric_limits<double>::infinity();
}

// KNV's method 0: each vector in turn replaced by the projection on its S_j
// of the normal to the others, until the condition number stops improving.
// A complex pole's partner follows as its conjugate. Returns the condition.
double orthogonalise(MatrixXcd& X, const std::vector<MatrixXcd>& S, const std::vector<long>& partner,
                     const std::vector<std::complex<double>>& poles) {
    const Eigen::Index n = X.rows(), count = X.cols();
    double best = condition_number(X);
    for (int sweep = 0; sweep < 60; ++sweep) {
        for (Eigen::Index j = 0; j < count; ++j) {
            const size_t at = static_cast<size_t>(j);
            if (partner[at] >= 0 && poles[at].imag() < 0) continue;  // follows its partner
            MatrixXcd others(n, count - 1);
            for (Eigen::Index k = 0, c = 0; k < count; ++k)
                if (k != j) others.col(c++) = X.col(k);
            const Eigen::HouseholderQR<MatrixXcd> oq(others);
            const VectorXcd normal = (oq.householderQ() * MatrixXcd::Identity(n, n)).col(n - 1);
            const VectorXcd projected = S[at] * (S[at].adjoint() * normal);
            if (projected.norm() < 1e-12) continue;
            // A complex pole's vector must stay independent of its conjugate
            // (x' x = 0 for a circular one, |x' x| = 1 for a real one up to phase).
            const VectorXcd x = projected.normalized();
            if (partner[at] >= 0 && std::abs(x.transpose().dot(x.conjugate())) > 0.9) continue;
            X.col(j) = x;
            if (partner[at] >= 0) X.col(partner[at]) = x.conjugate();
        }
        const double now = condition_number(X);
        const bool settled = now > best * (1 - 1e-9);
        best = std::min(best, now);
        if (settled) break;
    }
    return best;
}

std::optional<Placement> robust(const MatrixXd& A, const MatrixXd& B, const std::vector<std::complex<double>>& poles,
                                std::string& failure) {
    const Eigen::Index n = A.rows(), m = B.cols();
    if (Eigen::FullPivLU<MatrixXd>(B).rank() < m) {
        failure = "the inputs act along dependent directions at the equilibrium (B has rank below its columns)";
        return std::nullopt;
    }
    const Eigen::HouseholderQR<MatrixXd> qr(B);
    const MatrixXd U = qr.householderQ() * MatrixXd::Identity(n, n);
    const MatrixXd Z = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
    const MatrixXd U0 = U.leftCols(m), U1 = U.rightCols(n - m);
    const std::vector<long> partner = conjugate_partners(poles);
    std::vector<MatrixXcd> S;
    MatrixXcd X(n, static_cast<Eigen::Index>(poles.size()));
    for (size_t j = 0; j < poles.size(); ++j) {
        S.push_back(allowed_subspace(A, U1, poles[j]));
        const Eigen::Index occurrence = std::count(poles.begin(), poles.begin() + static_cast<long>(j), poles[j]);
        if (occurrence >= m) {
            failure = "a pole repeated more often than the inputs' rank " + std::to_string(m) +
                      " (the closed loop would not be diagonalisable)";
            return std::nullopt;
        }
        // The k-th occurrence starts from column k of S_j; a complex pole from
        // s_a + i s_b, its partner from the conjugate: independent.
        const Eigen::Index a = occurrence % m, b = (occurrence + 1) % m;
        const auto col = static_cast<Eigen::Index>(j);
        X.col(col) = poles[j].imag() != 0 ? VectorXcd(S[j].col(a) + std::complex<double>(0, 1) * S[j].col(b)) : VectorXcd(S[j].col(a));
        X.col(col).normalize();
    }
    for (size_t j = 0; j < poles.size(); ++j)
        if (partner[j] >= 0 && poles[j].imag() < 0) X.col(static_cast<Eigen::Index>(j)) = X.col(partner[j]).conjugate();
    const double condition = orthogonalise(X, S, partner, poles);
    if (!std::isfinite(condition) || condition > 1e12) {
        failure = "the eigenvectors the inputs allow for these poles are (nearly) dependent";
        return std::nullopt;
    }
    VectorXcd p(static_cast<Eigen::Index>(poles.size()));
    for (size_t j = 0; j < poles.size(); ++j) p(static_cast<Eigen::Index>(j)) = poles[j];
    const MatrixXcd closed = X * p.asDiagonal() * X.inverse();
    const MatrixXd K = Z.triangularView<Eigen::Upper>().solve(MatrixXd(U0.transpose() * (A - closed.real())));
    return Placement{K, condition};
}

}  // namespace

std::vector<std::complex<double>> sorted_eigenvalues(const MatrixXd& A) {
    const VectorXcd values = A.eigenvalues();
    std::vector<std::complex<double>> out(values.data(), values.data() + values.size());
    std::sort(out.begin(), out.end(), [](auto a, auto b) { return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag(); });
    return out;
}

std::optional<Placement> place_poles(const MatrixXd& A, const MatrixXd& B, const std::vector<std::complex<double>>& poles,
                                     std::string& failure) {
    if (B.cols() == 1) return ackermann(A, B, poles, failure);
    return robust(A, B, poles, failure);
}

}  // namespace ctrlgen
