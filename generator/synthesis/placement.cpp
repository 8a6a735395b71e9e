#include "synthesis/placement.hpp"

#include "synthesis/keys.hpp"

#include <algorithm>
#include <cmath>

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

std::optional<Placement> robust(const MatrixXd& A, const MatrixXd& B, const std::vector<std::complex<double>>& poles,
                                std::string& failure) {
    const Eigen::Index n = A.rows(), m = B.cols();
    const Eigen::HouseholderQR<MatrixXd> qr(B);
    const MatrixXd U = qr.householderQ() * MatrixXd::Identity(n, n);
    const MatrixXd Z = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
    if (Eigen::FullPivLU<MatrixXd>(B).rank() < m) {
        failure = "the inputs act along dependent directions at the equilibrium (B has rank below its columns)";
        return std::nullopt;
    }
    const MatrixXd U0 = U.leftCols(m), U1 = U.rightCols(n - m);
    const size_t count = poles.size();
    // The partner of a complex pole: its conjugate, the next unused one.
    std::vector<long> partner(count, -1);
    for (size_t j = 0; j < count; ++j)
        if (poles[j].imag() > 0)
            for (size_t k = 0; k < count; ++k)
                if (partner[k] < 0 && k != j && poles[k] == std::conj(poles[j])) {
                    partner[j] = static_cast<long>(k), partner[k] = static_cast<long>(j);
                    break;
                }
    std::vector<MatrixXcd> S;
    MatrixXcd X(n, static_cast<Eigen::Index>(count));
    std::vector<int> seen(count, 0);
    for (size_t j = 0; j < count; ++j) {
        S.push_back(allowed_subspace(A, U1, poles[j]));
        int occurrence = 0;
        for (size_t k = 0; k < j; ++k) occurrence += poles[k] == poles[j];
        if (occurrence >= m) {
            failure = "a pole repeated more often than the inputs' rank " + std::to_string(m) +
                      " (the closed loop would not be diagonalisable)";
            return std::nullopt;
        }
        const Eigen::Index a = occurrence % m, b = (occurrence + 1) % m;
        // A complex pole starts from s_a + i s_b, its partner from the conjugate: independent.
        X.col(static_cast<Eigen::Index>(j)) =
            poles[j].imag() != 0 ? VectorXcd(S[j].col(a) + std::complex<double>(0, 1) * S[j].col(b)) : VectorXcd(S[j].col(a));
        X.col(static_cast<Eigen::Index>(j)).normalize();
    }
    for (size_t j = 0; j < count; ++j)
        if (partner[j] >= 0 && poles[j].imag() < 0) X.col(static_cast<Eigen::Index>(j)) = X.col(partner[j]).conjugate();
    auto condition = [&] {
        const Eigen::JacobiSVD<MatrixXcd> svd(X);
        const auto& s = svd.singularValues();
        return s(s.size() - 1) > 0 ? s(0) / s(s.size() - 1) : std::numeric_limits<double>::infinity();
    };
    double best = condition();
    for (int sweep = 0; sweep < 60; ++sweep) {
        for (size_t j = 0; j < count; ++j) {
            if (partner[j] >= 0 && poles[j].imag() < 0) continue;  // follows its partner
            MatrixXcd others(n, static_cast<Eigen::Index>(count) - 1);
            for (size_t k = 0, c = 0; k < count; ++k)
                if (k != j) others.col(static_cast<Eigen::Index>(c++)) = X.col(static_cast<Eigen::Index>(k));
            const Eigen::HouseholderQR<MatrixXcd> oq(others);
            const VectorXcd normal = (oq.householderQ() * MatrixXcd::Identity(n, n)).col(n - 1);
            const VectorXcd projected = S[j] * (S[j].adjoint() * normal);
            if (projected.norm() < 1e-12) continue;
            // A complex pole's vector must stay independent of its conjugate
            // (x' x = 0 for a circular one, |x' x| = 1 for a real one up to phase).
            if (partner[j] >= 0 && std::abs(projected.normalized().transpose().dot(projected.normalized().conjugate())) > 0.9) continue;
            X.col(static_cast<Eigen::Index>(j)) = projected.normalized();
            if (partner[j] >= 0) X.col(partner[j]) = X.col(static_cast<Eigen::Index>(j)).conjugate();
        }
        const double now = condition();
        const bool settled = now > best * (1 - 1e-9);
        best = std::min(best, now);
        if (settled) break;
    }
    if (!std::isfinite(best) || best > 1e12) {
        failure = "the eigenvectors the inputs allow for these poles are (nearly) dependent";
        return std::nullopt;
    }
    VectorXcd p(static_cast<Eigen::Index>(count));
    for (size_t j = 0; j < count; ++j) p(static_cast<Eigen::Index>(j)) = poles[j];
    const MatrixXcd closed = X * p.asDiagonal() * X.inverse();
    const MatrixXd K = Z.triangularView<Eigen::Upper>().solve(MatrixXd(U0.transpose() * (A - closed.real())));
    return Placement{K, best};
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
