// The stabilising solutions of the algebraic Riccati equations of the linear
// quadratic regulator, solved at design time (methods `lqr`):
//
//   continuous (CARE):  A'P + PA - P B R^-1 B' P + Q = 0,        K = R^-1 B' P,
//   discrete (DARE):    P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q,   K = (R + B'PB)^-1 B'PA,
//
// A - BK Hurwitz (continuous) or Schur (discrete). Our own solvers:
// - CARE: the matrix sign function of the Hamiltonian H = [[A, -G], [-Q, -A']],
//   G = B R^-1 B' (Newton's iteration Z <- (c Z + (c Z)^-1)/2 with Byers'
//   determinant scaling c = |det Z|^(-1/2n)); the stable invariant subspace
//   [I; P] is the null space of sign(H) + I, solved for P by least squares;
//   then Newton-Kleinman steps (each a Lyapunov equation) polish P.
// - DARE: the structure-preserving doubling algorithm (Chu, Fan, Lin and
//   Wang 2004): A <- A (I + GH)^-1 A, G <- G + A (I + GH)^-1 G A',
//   H <- H + A' H (I + GH)^-1 A from (A, B R^-1 B', Q), H converging
//   quadratically to P; then Hewer's steps (each a Stein equation) polish it.
// Both need (A, B) stabilisable and (Q, A) detectable: the method checks
// that first (with the modes named), so these report only a failure to
// converge, which is then a numerically hopeless problem.
#pragma once

#include <Eigen/Dense>

#include <optional>

namespace ctrlgen {

struct RiccatiSolution {
    Eigen::MatrixXd P;  // symmetric, positive semidefinite
    Eigen::MatrixXd K;  // the optimal gain, u = -K x
    double residual = 0;  // of the equation, relative to the size of its terms
};

std::optional<RiccatiSolution> solve_care(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                                          const Eigen::MatrixXd& R);
std::optional<RiccatiSolution> solve_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                                          const Eigen::MatrixXd& R);

// The relative residuals the solvers report (for tests and the report).
double care_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                     const Eigen::MatrixXd& P);
double dare_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                     const Eigen::MatrixXd& P);

// The solution X of the Stein equation A' X A - X + Q = 0 (A Schur), by the
// Kronecker form with iterative refinement.
Eigen::MatrixXd stein(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);

}  // namespace ctrlgen
