#include "synthesis/riccati.hpp"

#include "synthesis/linear_controller.hpp"

#include <cmath>

namespace ctrlgen {

namespace {

using Eigen::MatrixXd;

MatrixXd symmetric(const MatrixXd& X) { return 0.5 * (X + X.transpose()); }

bool hurwitz(const MatrixXd& A) {
    const Eigen::VectorXcd values = A.eigenvalues();
    for (Eigen::Index i = 0; i < values.size(); ++i)
        if (!(values(i).real() < 0)) return false;
    return true;
}

bool schur(const MatrixXd& A) {
    const Eigen::VectorXcd values = A.eigenvalues();
    for (Eigen::Index i = 0; i < values.size(); ++i)
        if (!(std::abs(values(i)) < 1)) return false;
    return true;
}

// sign(H) by Newton's iteration with determinant scaling (scaling dropped
// once the iterates settle, where it would only slow the quadratic end).
std::optional<MatrixXd> matrix_sign(const MatrixXd& H) {
    const double order = static_cast<double>(H.rows());
    MatrixXd Z = H;
    bool scaling = true;
    for (int iteration = 0; iteration < 100; ++iteration) {
        const Eigen::PartialPivLU<MatrixXd> lu(Z);
        double log_det = 0;
        for (Eigen::Index i = 0; i < Z.rows(); ++i) log_det += std::log(std::abs(lu.matrixLU()(i, i)));
        if (!std::isfinite(log_det)) return std::nullopt;  // an eigenvalue on the imaginary axis
        const double c = scaling ? std::exp(-log_det / order) : 1.0;
        const MatrixXd next = 0.5 * (c * Z + lu.inverse() / c);
        if (!next.allFinite()) return std::nullopt;
        const double change = (next - Z).norm() / next.norm();
        Z = next;
        if (change < 1e-2) scaling = false;
        if (change <= 1e-14) return Z;
    }
    return std::nullopt;
}

}  // namespace

double care_residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R, const MatrixXd& P) {
    const MatrixXd PG = P * B * R.llt().solve(B.transpose());
    const MatrixXd AP = A.transpose() * P;
    const MatrixXd residual = AP + AP.transpose() - PG * P + Q;
    return residual.norm() / (2 * AP.norm() + (PG * P).norm() + Q.norm() + 1e-300);
}

double dare_residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R, const MatrixXd& P) {
    const MatrixXd BPA = B.transpose() * P * A;
    const MatrixXd correction = BPA.transpose() * (R + B.transpose() * P * B).ldlt().solve(BPA);
    const MatrixXd APA = A.transpose() * P * A;
    const MatrixXd residual = APA - correction + Q - P;
    return residual.norm() / (APA.norm() + correction.norm() + Q.norm() + P.norm() + 1e-300);
}

MatrixXd stein(const MatrixXd& A, const MatrixXd& Q) {
    // vec(A' X A) = (A' kron A') vec(X): (I - A' kron A') vec(X) = vec(Q).
    const Eigen::Index n = A.rows();
    MatrixXd big = MatrixXd::Identity(n * n, n * n);
    for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index j = 0; j < n; ++j) big.block(i * n, j * n, n, n) -= A(j, i) * A.transpose();
    const Eigen::FullPivLU<MatrixXd> lu(big);
    auto solve = [&](const MatrixXd& rhs) {
        const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(rhs.data(), n * n);
        const Eigen::VectorXd x = lu.solve(q);
        return MatrixXd(Eigen::Map<const MatrixXd>(x.data(), n, n));
    };
    MatrixXd X = solve(Q);
    for (int refinement = 0; refinement < 2; ++refinement) X += solve(A.transpose() * X * A - X + Q);
    return symmetric(X);
}

std::optional<RiccatiSolution> solve_care(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R) {
    const Eigen::Index n = A.rows();
    const MatrixXd G = B * R.llt().solve(B.transpose());
    MatrixXd H(2 * n, 2 * n);
    H << A, -G, -Q, -A.transpose();
    const auto W = matrix_sign(H);
    if (!W) return std::nullopt;
    // (sign(H) + I) [I; P] = 0 on the stable invariant subspace.
    MatrixXd M(2 * n, n), rhs(2 * n, n);
    M << W->topRightCorner(n, n), W->bottomRightCorner(n, n) + MatrixXd::Identity(n, n);
    rhs << -(W->topLeftCorner(n, n) + MatrixXd::Identity(n, n)), -W->bottomLeftCorner(n, n);
    RiccatiSolution s;
    s.P = symmetric(M.colPivHouseholderQr().solve(rhs));
    if (!s.P.allFinite()) return std::nullopt;
    s.residual = care_residual(A, B, Q, R, s.P);
    // Newton-Kleinman: K from P, then P of the closed loop's cost, while it helps.
    for (int step = 0; step < 4; ++step) {
        const MatrixXd K = R.llt().solve(B.transpose() * s.P);
        const MatrixXd closed = A - B * K;
        if (!hurwitz(closed)) break;
        const MatrixXd P = lyapunov(closed, Q + K.transpose() * R * K);
        const double residual = care_residual(A, B, Q, R, P);
        if (!(residual < s.residual)) break;
        s.P = P;
        s.residual = residual;
    }
    s.K = R.llt().solve(B.transpose() * s.P);
    if (!hurwitz(A - B * s.K) || !(s.residual < 1e-8)) return std::nullopt;
    return s;
}

std::optional<RiccatiSolution> solve_dare(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R) {
    const Eigen::Index n = A.rows();
    const MatrixXd I = MatrixXd::Identity(n, n);
    MatrixXd Ak = A, Gk = symmetric(B * R.llt().solve(B.transpose())), Hk = Q;
    bool converged = false;
    for (int iteration = 0; iteration < 80 && !converged; ++iteration) {
        const Eigen::PartialPivLU<MatrixXd> lu(I + Gk * Hk);
        const MatrixXd V1 = lu.solve(Ak), V2 = lu.solve(Gk);
        const MatrixXd Hn = symmetric(Hk + Ak.transpose() * Hk * V1);
        Gk = symmetric(Gk + Ak * V2 * Ak.transpose());
        Ak = Ak * V1;
        if (!Hn.allFinite() || !Gk.allFinite() || !Ak.allFinite()) return std::nullopt;
        converged = (Hn - Hk).norm() <= 1e-15 * Hn.norm() || Ak.norm() <= 1e-300;
        Hk = Hn;
    }
    RiccatiSolution s;
    s.P = Hk;
    s.residual = dare_residual(A, B, Q, R, s.P);
    auto gain = [&](const MatrixXd& P) {
        return MatrixXd((R + B.transpose() * P * B).ldlt().solve(B.transpose() * P * A));
    };
    // Hewer: K from P, then P of the closed loop's cost, while it helps.
    for (int step = 0; step < 4; ++step) {
        const MatrixXd K = gain(s.P);
        const MatrixXd closed = A - B * K;
        if (!schur(closed)) break;
        const MatrixXd P = stein(closed, Q + K.transpose() * R * K);
        const double residual = dare_residual(A, B, Q, R, P);
        if (!(residual < s.residual)) break;
        s.P = P;
        s.residual = residual;
    }
    s.K = gain(s.P);
    if (!schur(A - B * s.K) || !(s.residual < 1e-8)) return std::nullopt;
    return s;
}

}  // namespace ctrlgen
