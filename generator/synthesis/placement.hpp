// Pole placement by state feedback, solved at design time (method
// `pole_placement`): a gain K with eig(A - B K) the given poles (conjugate
// pairs complete; the same for a discrete pair (Ad, Bd) and poles z).
// - One input: Ackermann's formula K = e_n' C^-1 phi(A), C = [b, Ab, ...,
//   A^(n-1) b], phi the desired characteristic polynomial (any multiplicity).
// - Several inputs: the robust eigenstructure assignment of Kautsky, Nichols
//   and Van Dooren (1985, their method 0): each closed-loop eigenvector x_j
//   is chosen in the subspace S_j = null(U1' (A - p_j I)) the inputs allow
//   (B = [U0 U1] [Z; 0]), and the vectors are swept, each made as orthogonal
//   to the others as S_j lets it, so that the eigenvector matrix X is as well
//   conditioned as the subspaces allow (its eigenvalues move least under
//   errors of A and B); then B K = A - X diag(p) X^-1, K = Z^-1 U0' (A - X
//   diag(p) X^-1). A pole may repeat at most rank(B) times there (the closed
//   loop stays diagonalisable).
#pragma once

#include <Eigen/Dense>

#include <complex>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

struct Placement {
    Eigen::MatrixXd K;
    double condition = 1;  // of the closed loop's eigenvector matrix (several inputs; 1 for one input)
};

// Poles: conjugate pairs complete (checked by the caller). Nothing, with
// `failure` set, where the pair is not controllable enough to place them.
std::optional<Placement> place_poles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                     const std::vector<std::complex<double>>& poles, std::string& failure);

// Eigenvalues sorted by real part, then imaginary part, largest first.
std::vector<std::complex<double>> sorted_eigenvalues(const Eigen::MatrixXd& A);

}  // namespace ctrlgen
