#include "synthesis/linear_controller.hpp"

#include "symbolic/connected_groups.hpp"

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

namespace {

// The solution of A' X + X A + Q = 0 by the Kronecker form.
Eigen::MatrixXd lyapunov_kronecker(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
    // vec(A' X + X A) = (I kron A' + A' kron I) vec(X).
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
    const Eigen::MatrixXd X = Eigen::Map<const Eigen::MatrixXd>(p.data(), n, n);
    return 0.5 * (X + X.transpose());
}

// Powers of two t_i, t_i = 1 for i < fixed, that make row i and column i of
// T^-1 A T alike (Osborne's iteration): a diagonal similarity, exact in
// floating point, that balances a matrix whose states have unlike scales.
Eigen::VectorXd balancing(const Eigen::MatrixXd& A, Eigen::Index fixed) {
    const Eigen::Index n = A.rows();
    Eigen::VectorXd t = Eigen::VectorXd::Ones(n);
    for (int sweep = 0; sweep < 100; ++sweep) {
        bool changed = false;
        for (Eigen::Index i = fixed; i < n; ++i) {
            double row = 0, column = 0;
            for (Eigen::Index j = 0; j < n; ++j)
                if (j != i) row += std::abs(A(i, j) * t(j) / t(i)), column += std::abs(A(j, i) * t(i) / t(j));
            if (row == 0 || column == 0) continue;
            const double f = std::exp2(std::round(0.5 * std::log2(row / column)));
            if (f != 1) t(i) *= f, changed = true;
        }
        if (!changed) break;
    }
    return t;
}

}  // namespace

Eigen::MatrixXd lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
    // Uncoupled groups of states (decentralised loops) are solved one by one:
    // P is zero between them exactly, not to the solver's rounding (which
    // the law would compute as products by 1e-13 every period).
    const auto groups = connected_groups(static_cast<size_t>(A.rows()), [&](size_t i, size_t j) {
        const auto r = static_cast<Eigen::Index>(i), c = static_cast<Eigen::Index>(j);
        return A(r, c) != 0 || Q(r, c) != 0;
    });
    if (groups.size() > 1) {
        Eigen::MatrixXd P = Eigen::MatrixXd::Zero(A.rows(), A.cols());
        for (const auto& g : groups) {
            const auto m = static_cast<Eigen::Index>(g.size());
            Eigen::MatrixXd Ag(m, m), Qg(m, m);
            const auto at = [&](size_t k) { return static_cast<Eigen::Index>(g[k]); };
            for (size_t i = 0; i < g.size(); ++i)
                for (size_t j = 0; j < g.size(); ++j)
                    Ag(Eigen::Index(i), Eigen::Index(j)) = A(at(i), at(j)), Qg(Eigen::Index(i), Eigen::Index(j)) = Q(at(i), at(j));
            const Eigen::MatrixXd Pg = lyapunov(Ag, Qg);
            for (size_t i = 0; i < g.size(); ++i)
                for (size_t j = 0; j < g.size(); ++j) P(at(i), at(j)) = Pg(Eigen::Index(i), Eigen::Index(j));
        }
        return P;
    }
    // A loop in SI units mixes metres with filter states and gains of 1e9:
    // solved as is, the Kronecker system loses every digit. Balance A first,
    // solve A_b' X + X A_b + T Q T = 0 for A_b = T^-1 A T, map back
    // P = T^-1 X T^-1, then refine on the residual.
    const Eigen::VectorXd t = balancing(A, 0);
    const Eigen::MatrixXd T = t.asDiagonal(), T_inverse = t.cwiseInverse().asDiagonal();
    const Eigen::MatrixXd balanced = T_inverse * A * T;
    auto solve = [&](const Eigen::MatrixXd& R) { return Eigen::MatrixXd(T_inverse * lyapunov_kronecker(balanced, T * R * T) * T_inverse); };
    Eigen::MatrixXd P = solve(Q);
    for (int refinement = 0; refinement < 3; ++refinement) P += solve(A.transpose() * P + P * A + Q);
    return 0.5 * (P + P.transpose());
}

namespace {

// Ac of (19) for the loops as realised.
Eigen::MatrixXd loop_matrix(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const std::vector<Loop>& loops, Eigen::Index n) {
    const Eigen::Index nr = A.rows();
    Eigen::MatrixXd Ac = Eigen::MatrixXd::Zero(n, n);
    Ac.topLeftCorner(nr, nr) = A;
    Eigen::Index at = nr;
    for (const Loop& l : loops) {
        const Eigen::Index nk = l.K.A.rows();
        Ac.block(0, at, nr, nk) = B.col(l.force) * l.K.c;  // B c_k
        Ac.block(at, l.position, nk, 1) = l.K.b;              // b_k c
        Ac.block(at, at, nk, nk) = l.K.A;
        at += nk;
    }
    return Ac;
}

}  // namespace

RotorLoop closed_loop(const ControllerKeys& keys, const std::string& key, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                      const std::vector<Loop>& loops) {
    const Eigen::Index nr = A.rows();
    Eigen::Index n = nr;
    for (const Loop& l : loops) {
        // Lemma 1: the actuator (the force) has relative degree 1, so K(s) must have at least 1.
        const int r = relative_degree(l.K);
        if (r == 0) keys.fail(*l.where, key, "K(s) is not strictly proper (d != 0): Lemma 1 needs relative degree >= 1, "
                                             "the actuator's, so that f* needs no derivative of y");
        if (r < 0) keys.fail(*l.where, key, "K(s) is zero");
        n += l.K.A.rows();
    }
    // The controllers' states scaled to the rotor's: with SI units a filter
    // state of the canonical form is 1e-9 of the position, and the Lyapunov
    // matrix of (20), which weighs every state alike, would be 1e12 in its
    // directions (and the law's gains with it). K(s) is the same.
    const Eigen::VectorXd t = balancing(loop_matrix(A, B, loops, n), nr);
    RotorLoop loop;
    Eigen::Index at = nr;
    for (const Loop& l : loops) {
        const Eigen::Index nk = l.K.A.rows();
        const Eigen::VectorXd scale = t.segment(at, nk);
        Loop scaled = l;
        scaled.K.A = scale.cwiseInverse().asDiagonal() * l.K.A * scale.asDiagonal();
        scaled.K.b = scale.cwiseInverse().asDiagonal() * l.K.b;
        scaled.K.c = l.K.c * scale.asDiagonal();
        loop.loops.push_back(scaled);
        at += nk;
    }
    loop.Ac = loop_matrix(A, B, loop.loops, n);
    loop.Bc = Eigen::MatrixXd::Zero(n, B.cols());
    loop.Bc.topRows(nr) = B;
    const Eigen::VectorXcd poles = loop.Ac.eigenvalues();
    for (Eigen::Index i = 0; i < poles.size(); ++i)
        if (!(poles(i).real() < 0))
            keys.fail(*loops.front().where, key, fmt::format("K(s) does not stabilise the rotor: the loop has a pole at {}{:+}i",
                                                             poles(i).real(), poles(i).imag()));
    loop.P = lyapunov(loop.Ac, Eigen::MatrixXd::Identity(n, n));
    if (B.cols() == 1) loop.bc = loop.Bc.col(0);
    return loop;
}

RotorLoop rotor_loop(const ControllerKeys& keys, const Value& where, const LinearController& K, double M) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2), B = Eigen::MatrixXd::Zero(2, 1);
    A(0, 1) = 1;
    B(1, 0) = 1 / M;
    RotorLoop loop = closed_loop(keys, "linear_controller", A, B, {Loop{K, 0, 0, &where}});
    loop.P_bar = loop.P - 0.5 * M * Eigen::MatrixXd::Identity(loop.P.rows(), loop.P.cols());
    loop.lambda = (loop.P_bar * loop.bc).squaredNorm();
    loop.kappa = loop.bc.dot(loop.P_bar * loop.bc);
    return loop;
}

}  // namespace ctrlgen
