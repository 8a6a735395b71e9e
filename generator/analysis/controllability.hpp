// The rank of the controllability matrix [B, AB, ..., A^(n-1) B] of a
// linearisation, for `analyze --at`/`eval` and for the guard's remedies
// (observability: the same of (A^T, C^T)).
#pragma once

#include <Eigen/Dense>

#include <cstddef>

namespace ctrlgen {

// Each block A^k B scaled to unit size before the rank is taken: the powers
// of A differ by orders of magnitude (a bearing's 1e4 per power), and one
// threshold for the whole matrix would drop the small blocks' directions.
inline size_t controllability_rank(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
    const Eigen::Index n = A.rows(), m = B.cols();
    if (n == 0 || m == 0 || !A.allFinite() || !B.allFinite()) return 0;
    Eigen::MatrixXd C(n, n * m);
    Eigen::MatrixXd block = B;
    for (Eigen::Index k = 0; k < n; ++k, block = A * block) {
        const double size = block.cwiseAbs().maxCoeff();
        C.middleCols(k * m, m) = size > 0 ? Eigen::MatrixXd(block / size) : block;
    }
    Eigen::FullPivLU<Eigen::MatrixXd> lu(C);
    lu.setThreshold(1e-10);
    return static_cast<size_t>(lu.rank());
}

}  // namespace ctrlgen
