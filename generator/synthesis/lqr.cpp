// The linear quadratic regulator at an equilibrium: u = u* - K (x - x*) with
// K minimising the integral (or, sampled with `period`, the sum) of
// (x - x*)' Q (x - x*) + (u - u*)' R (u - u*) on the plant linearised at
// (x*, u*) (synthesis/linear_design.hpp); K from the stabilising solution of
// the continuous or discrete algebraic Riccati equation (synthesis/riccati.hpp).
#include "synthesis/linear_design.hpp"
#include "synthesis/methods.hpp"
#include "synthesis/riccati.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen {

namespace {

using Eigen::MatrixXd;

// A weight: its diagonal as an array of `size` numbers, a full matrix as
// `size` rows of `size` numbers, or (size 1) one number.
MatrixXd weight(const ControllerKeys& keys, const std::string& key, Eigen::Index size, const std::string& of) {
    const Value* v = keys.get(key);
    const std::string shape = fmt::format("its diagonal as {0} numbers or a {0}x{0} matrix (one per {1})", size, of);
    if (!v) keys.fail(fmt::format("missing key `{}`: {}", key, shape));
    if (v->kind == Value::Kind::number && size == 1) return MatrixXd::Constant(1, 1, v->number);
    if (v->kind != Value::Kind::array || static_cast<Eigen::Index>(v->items.size()) != size)
        keys.fail(*v, key, fmt::format("must be {} (got {})", shape, v->kind == Value::Kind::array ? std::to_string(v->items.size()) + " entries" : "no array"));
    MatrixXd W = MatrixXd::Zero(size, size);
    const bool full = v->items.front().kind == Value::Kind::array;
    for (Eigen::Index i = 0; i < size; ++i) {
        const Value& item = v->items[static_cast<size_t>(i)];
        if (!full) {
            W(i, i) = keys.number(item, key);
            continue;
        }
        if (item.kind != Value::Kind::array || static_cast<Eigen::Index>(item.items.size()) != size)
            keys.fail(item, key, fmt::format("must be {}: every row needs {} numbers", shape, size));
        for (Eigen::Index j = 0; j < size; ++j) W(i, j) = keys.number(item.items[static_cast<size_t>(j)], key);
    }
    for (Eigen::Index i = 0; i < size; ++i)
        for (Eigen::Index j = 0; j < i; ++j)
            if (std::abs(W(i, j) - W(j, i)) > 1e-12 * W.cwiseAbs().maxCoeff())
                keys.fail(*v, key, fmt::format("must be symmetric: row {} column {} is {}, row {} column {} is {}", i + 1, j + 1,
                                               W(i, j), j + 1, i + 1, W(j, i)));
    if (!W.allFinite()) keys.fail(*v, key, "must be finite");
    return W;
}

// The smallest eigenvalue of a symmetric weight and its direction.
std::pair<double, Eigen::VectorXd> smallest(const MatrixXd& W) {
    const Eigen::SelfAdjointEigenSolver<MatrixXd> solver(W);
    return {solver.eigenvalues()(0), solver.eigenvectors().col(0)};
}

// (Q, A) detectable: no mode that is not stable escapes the weight
// (Hautus: [A - lambda I; Q] has full column rank at each such lambda).
void require_detectable(const ControllerKeys& keys, const LinearPlant& plant, const MatrixXd& Q) {
    const Eigen::Index n = Q.rows();
    const double a = std::max(plant.Ad.norm(), 1e-300), q = Q.norm();
    for (const std::complex<double>& lambda : [&] {
             const Eigen::VectorXcd v = plant.Ad.eigenvalues();
             return std::vector<std::complex<double>>(v.data(), v.data() + v.size());
         }()) {
        if (!not_stable(plant, lambda) || lambda.imag() < 0) continue;
        Eigen::MatrixXcd M(2 * n, n);
        M << (plant.Ad.cast<std::complex<double>>() - lambda * Eigen::MatrixXcd::Identity(n, n)) / a,
            (q > 0 ? MatrixXd(Q / q) : Q).cast<std::complex<double>>();
        const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(M, Eigen::ComputeFullV);
        if (svd.singularValues()(n - 1) > 1e-8) continue;
        keys.fail(*keys.get("q"), "q",
                  "(q, A) is not detectable: q does not weigh the " + mode_text(keys.model(), lambda, svd.matrixV().col(n - 1)) +
                      ", which is not stable, so the cost does not see it grow and the Riccati equation has no stabilising "
                      "solution: give the states along it weight");
    }
}

}  // namespace

Law lqr(const Model& model, const ControllerRequest& request, Analyses&) {
    std::vector<std::string> allowed = kLinearDesignKeys;
    allowed.insert(allowed.end(), {"q", "r"});
    const ControllerKeys keys(model, request, allowed);
    const LinearPlant plant = linear_plant(keys);
    const Eigen::Index n = plant.A.rows(), m = plant.B.cols();
    const MatrixXd Q = weight(keys, "q", n, "state, in the [[state]] order");
    const MatrixXd R = weight(keys, "r", m, "input, in the [[input]] order");
    if (const auto [low, along] = smallest(Q); low < -1e-12 * Q.cwiseAbs().maxCoeff())
        keys.fail(*keys.get("q"), "q", fmt::format("must be positive semidefinite: it has the eigenvalue {}", stable_text(low)));
    if (const auto [low, along] = smallest(R); !(low > 1e-12 * R.cwiseAbs().maxCoeff()))
        keys.fail(*keys.get("r"), "r", fmt::format("must be positive definite (every input costs): it has the eigenvalue {}", stable_text(low)));
    require_controllable(keys, plant, false, "lqr");
    require_detectable(keys, plant, Q);
    const auto solution = plant.discrete() ? solve_dare(plant.Ad, plant.Bd, Q, R) : solve_care(plant.A, plant.B, Q, R);
    if (!solution)
        keys.fail("the Riccati equation of the linearisation did not converge to a stabilising solution: the problem is "
                  "numerically ill-posed (weights or states of very different scales); rescale q and r");
    const std::string summary =
        "LQR: K minimises the " +
        std::string(plant.discrete() ? "sum over the samples of x_k' Q x_k + u_k' R u_k" : "integral of x' Q x + u' R u") +
        " (x, u the deviations from x*, u*) with Q = " + numbers_text(Q) + ", R = " + numbers_text(R) + ". " +
        (plant.discrete() ? "P solves the discrete Riccati equation P = Ad' P Ad - Ad' P Bd (R + Bd' P Bd)^-1 Bd' P Ad + Q "
                            "(structure-preserving doubling, then Hewer's iteration), K = (R + Bd' P Bd)^-1 Bd' P Ad"
                          : "P solves the continuous Riccati equation A' P + P A - P B R^-1 B' P + Q = 0 (matrix sign function "
                            "of the Hamiltonian, then Newton-Kleinman), K = R^-1 B' P") +
        "; P = " + numbers_text(solution->P) + ".";
    return linear_law(keys, plant, solution->K,
                      std::string("linear quadratic regulator at an equilibrium, u = u* - K (x - x*)") +
                          (plant.discrete() ? fmt::format(", sampled with period {}", plant.period) : ""),
                      summary);
}

}  // namespace ctrlgen
