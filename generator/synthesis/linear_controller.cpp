#include "synthesis/linear_controller.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen {

namespace {

std::vector<double> numbers(const ControllerKeys& keys, const Value& v, const std::string& key) {
    if (v.kind != Value::Kind::array || v.items.empty()) keys.fail(v, key, "an array of numbers");
    std::vector<double> out;
    for (const Value& item : v.items) out.push_back(keys.number(item, key));
    return out;
}

}  // namespace

LinearController read_linear_controller(const ControllerKeys& keys, const Value& table, const std::string& key) {
    LinearController K;
    if (table.kind != Value::Kind::table) keys.fail(table, key, "a table: {A, b, c} or {numerator, denominator}");
    const Value* num = table.find("numerator");
    if (num) {
        keys.check_table(table, key, {"numerator", "denominator"});
        const Value* den = table.find("denominator");
        if (!den) keys.fail(table, key, "missing `denominator`");
        std::vector<double> n = numbers(keys, *num, key + ".numerator"), d = numbers(keys, *den, key + ".denominator");
        if (d[0] == 0) keys.fail(*den, key + ".denominator", "the leading coefficient must not be zero");
        if (n.size() > d.size()) keys.fail(*num, key, "K(s) must be proper: the numerator's degree exceeds the denominator's");
        const double lead = d[0];
        for (double& x : d) x /= lead;
        for (double& x : n) x /= lead;
        const Eigen::Index order = static_cast<Eigen::Index>(d.size()) - 1;
        // Pad the numerator to the denominator's length; d (feedthrough) is its leading coefficient.
        std::vector<double> padded(d.size() - n.size(), 0.0);
        padded.insert(padded.end(), n.begin(), n.end());
        K.d = padded[0];
        K.A = Eigen::MatrixXd::Zero(order, order);
        K.b = Eigen::VectorXd::Zero(order);
        K.c = Eigen::RowVectorXd::Zero(order);
        // Controllable canonical form of s^n + d1 s^(n-1) + ... + dn.
        for (Eigen::Index i = 0; i + 1 < order; ++i) K.A(i, i + 1) = 1;
        for (Eigen::Index j = 0; j < order; ++j) K.A(order - 1, j) = -d[static_cast<size_t>(order - j)];
        if (order > 0) K.b(order - 1) = 1;
        // Numerator minus d times the denominator, in ascending powers.
        for (Eigen::Index j = 0; j < order; ++j)
            K.c(j) = padded[static_cast<size_t>(order - j)] - K.d * d[static_cast<size_t>(order - j)];
        return K;
    }
    keys.check_table(table, key, {"A", "b", "c", "d"});
    const Value* a = table.find("A");
    const Value* b = table.find("b");
    const Value* c = table.find("c");
    if (!a || !b || !c) keys.fail(table, key, "{A, b, c} (and optionally d) or {numerator, denominator}");
    const std::vector<std::vector<double>> rows = keys.number_rows(*a, key + ".A");
    const Eigen::Index order = static_cast<Eigen::Index>(rows.size());
    const std::vector<double> bv = numbers(keys, *b, key + ".b"), cv = numbers(keys, *c, key + ".c");
    if (static_cast<Eigen::Index>(bv.size()) != order || static_cast<Eigen::Index>(cv.size()) != order)
        keys.fail(table, key, fmt::format("A is {0}x{0}: b and c need {0} entries", order));
    K.A.resize(order, order);
    for (Eigen::Index i = 0; i < order; ++i) {
        if (static_cast<Eigen::Index>(rows[static_cast<size_t>(i)].size()) != order) keys.fail(*a, key + ".A", "must be square");
        for (Eigen::Index j = 0; j < order; ++j) K.A(i, j) = rows[static_cast<size_t>(i)][static_cast<size_t>(j)];
    }
    K.b = Eigen::Map<const Eigen::VectorXd>(bv.data(), order);
    K.c = Eigen::Map<const Eigen::RowVectorXd>(cv.data(), order);
    if (const Value* dv = table.find("d")) K.d = keys.number(*dv, key + ".d");
    return K;
}

int relative_degree(const LinearController& K) {
    if (K.d != 0) return 0;
    Eigen::VectorXd v = K.b;
    const double scale = std::max(1.0, K.c.norm() * K.b.norm());
    for (Eigen::Index r = 1; r <= K.A.rows(); ++r) {
        if (std::abs(K.c.dot(v)) > 1e-12 * scale) return static_cast<int>(r);
        v = K.A * v;
    }
    return -1;
}

Eigen::MatrixXd lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
    // vec(A' P + P A) = (I kron A' + A' kron I) vec(P).
    const Eigen::Index n = A.rows();
    Eigen::MatrixXd big = Eigen::MatrixXd::Zero(n * n, n * n);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index j = 0; j < n; ++j) {
            big.block(i * n, j * n, n, n) += I(i, j) * A.transpose();
            big.block(i * n, j * n, n, n) += A(j, i) * I;
        }
    const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n);
    const Eigen::VectorXd p = big.fullPivLu().solve(-q);
    Eigen::MatrixXd P = Eigen::Map<const Eigen::MatrixXd>(p.data(), n, n);
    return 0.5 * (P + P.transpose());
}

RotorLoop rotor_loop(const ControllerKeys& keys, const Value& where, const LinearController& K, double M) {
    // Lemma 1: the actuator (the force) has relative degree 1, so K(s) must have at least 1.
    const int r = relative_degree(K);
    if (r == 0) keys.fail(where, "linear_controller", "K(s) is not strictly proper (d != 0): Lemma 1 needs relative degree >= 1, "
                                                      "the actuator's, so that f* needs no derivative of y");
    if (r < 0) keys.fail(where, "linear_controller", "K(s) is zero");
    const Eigen::Index nk = K.A.rows(), n = 2 + nk;
    RotorLoop loop;
    loop.Ac = Eigen::MatrixXd::Zero(n, n);
    loop.Ac(0, 1) = 1;                                  // A of the rotor
    loop.Ac.block(1, 2, 1, nk) = K.c / M;               // b c_k
    loop.Ac.block(2, 0, nk, 1) = K.b;                   // b_k c
    loop.Ac.block(2, 2, nk, nk) = K.A;
    loop.bc = Eigen::VectorXd::Zero(n);
    loop.bc(1) = 1 / M;
    const Eigen::VectorXcd poles = loop.Ac.eigenvalues();
    for (Eigen::Index i = 0; i < poles.size(); ++i)
        if (!(poles(i).real() < 0))
            keys.fail(where, "linear_controller", fmt::format("K(s) does not stabilise the rotor: the loop has a pole at {}{:+}i",
                                                              poles(i).real(), poles(i).imag()));
    loop.P = lyapunov(loop.Ac, Eigen::MatrixXd::Identity(n, n));
    loop.P_bar = loop.P - 0.5 * M * Eigen::MatrixXd::Identity(n, n);
    loop.lambda = (loop.P_bar * loop.bc).squaredNorm();
    loop.kappa = loop.bc.dot(loop.P_bar * loop.bc);
    return loop;
}

}  // namespace ctrlgen
