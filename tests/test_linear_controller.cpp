// The linear part of Liu and He's design (synthesis/linear_controller):
// K(s) from a transfer function or a state space, Lemma 1's condition, the
// rotor's closed loop (19), the Lyapunov matrix (20) and Theorem 1's P_bar,
// lambda, kappa. The method that uses them (output_feedback_backstepping) is
// not written yet.
#include "spec/parse.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/linear_controller.hpp"

#include <gtest/gtest.h>

#include <complex>
#include <string>

using namespace ctrlgen;

namespace {

constexpr double kMass = 10.78;

// A spec whose controller table holds `linear_controller = TABLE`.
struct Spec {
    Model model;
    explicit Spec(const std::string& table)
        : model(parse_spec("name = \"m\"\n[parameters]\nM = 10.78\n[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\n"
                           "rate = \"u/M\"\n[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n[[controller]]\n"
                           "name = \"k\"\nmethod = \"output_feedback_backstepping\"\nlinear_controller = " + table + "\n",
                           "k.toml")) {}
    const ControllerRequest& request() const { return model.controllers.at(0); }
};

std::complex<double> transfer(const LinearController& K, std::complex<double> s) {
    const Eigen::Index n = K.A.rows();
    const Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(n, n) - K.A.cast<std::complex<double>>();
    const Eigen::VectorXcd x = M.fullPivLu().solve(K.b.cast<std::complex<double>>());
    return (K.c.cast<std::complex<double>>() * x)(0) + K.d;
}

std::string rejection(const std::string& table) {
    const Spec spec(table);
    const ControllerKeys keys(spec.model, spec.request(), {"linear_controller"});
    const Value& v = *keys.get("linear_controller");
    try {
        rotor_loop(keys, v, read_linear_controller(keys, v, "linear_controller"), kMass);
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

// K(s) = -M (4000 s + 10000)/(s^2 + 40 s + 600): the loop s^2 (s^2 + 40 s + 600)
// + 4000 s + 10000 = (s + 10)^4.
const std::string kPlaced = "{ numerator = [-43120, -107800], denominator = [1, 40, 600] }";

}  // namespace

TEST(LinearController, TransferFunctionRealisation) {
    const Spec spec("{ numerator = [3, -1, 2], denominator = [2, 5, 4, 1] }");
    const ControllerKeys keys(spec.model, spec.request(), {"linear_controller"});
    const LinearController K = read_linear_controller(keys, *keys.get("linear_controller"), "linear_controller");
    for (const std::complex<double> s : {std::complex<double>(0.3, 1.1), std::complex<double>(-2.0, 0.5), std::complex<double>(4.0, -3.0)}) {
        const std::complex<double> want = (3.0 * s * s - s + 2.0) / (2.0 * s * s * s + 5.0 * s * s + 4.0 * s + 1.0);
        EXPECT_LT(std::abs(transfer(K, s) - want), 1e-12 * std::abs(want)) << s;
    }
    EXPECT_EQ(relative_degree(K), 1);
    const Spec proper("{ numerator = [1, 2], denominator = [1, 3] }");
    const ControllerKeys pk(proper.model, proper.request(), {"linear_controller"});
    const LinearController Kp = read_linear_controller(pk, *pk.get("linear_controller"), "linear_controller");
    EXPECT_EQ(relative_degree(Kp), 0);
    EXPECT_DOUBLE_EQ(Kp.d, 1.0);
    EXPECT_LT(std::abs(transfer(Kp, {1.0, 2.0}) - (std::complex<double>(1.0, 2.0) + 2.0) / (std::complex<double>(1.0, 2.0) + 3.0)), 1e-12);
}

TEST(LinearController, StateSpaceAndTheRotorLoop) {
    const Spec spec(kPlaced);
    const ControllerKeys keys(spec.model, spec.request(), {"linear_controller"});
    const Value& v = *keys.get("linear_controller");
    const RotorLoop loop = rotor_loop(keys, v, read_linear_controller(keys, v, "linear_controller"), kMass);
    ASSERT_EQ(loop.Ac.rows(), 4);
    // det(sI - A_c) = (s + 10)^4, from the eigenvalues' polynomial.
    const Eigen::VectorXcd poles = loop.Ac.eigenvalues();
    std::vector<std::complex<double>> poly = {1.0};
    for (Eigen::Index i = 0; i < poles.size(); ++i) {
        std::vector<std::complex<double>> next(poly.size() + 1, 0.0);
        for (size_t k = 0; k < poly.size(); ++k) next[k] += poly[k], next[k + 1] -= poles(i) * poly[k];
        poly = next;
    }
    const double design[] = {1, 40, 600, 4000, 10000};
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(poly[static_cast<size_t>(k)].real(), design[k], 1e-7 * design[k]) << "s^" << 4 - k;
    // (20): A_c' P + P A_c + I = 0, P > 0.
    const Eigen::MatrixXd residual = loop.Ac.transpose() * loop.P + loop.P * loop.Ac + Eigen::MatrixXd::Identity(4, 4);
    EXPECT_LT(residual.norm(), 1e-9 * loop.P.norm());
    EXPECT_GT(loop.P.selfadjointView<Eigen::Lower>().eigenvalues().minCoeff(), 0.0);
    // Theorem 1's constants from their definitions.
    const Eigen::MatrixXd P_bar = loop.P - 0.5 * kMass * Eigen::MatrixXd::Identity(4, 4);
    EXPECT_LT((loop.P_bar - P_bar).norm(), 1e-12 * P_bar.norm());
    EXPECT_NEAR(loop.lambda, (P_bar * loop.bc).squaredNorm(), 1e-12 * loop.lambda);
    EXPECT_NEAR(loop.kappa, loop.bc.dot(P_bar * loop.bc), 1e-12 * std::abs(loop.kappa));
    // The same controller as a state space.
    const Spec ss("{ A = [[0, 1], [-600, -40]], b = [0, 1], c = [-107800, -43120] }");
    const ControllerKeys sk(ss.model, ss.request(), {"linear_controller"});
    const RotorLoop same = rotor_loop(sk, *sk.get("linear_controller"), read_linear_controller(sk, *sk.get("linear_controller"), "linear_controller"), kMass);
    EXPECT_LT((same.P - loop.P).norm(), 1e-9 * loop.P.norm());
}

TEST(LinearController, Rejections) {
    // Lemma 1: a proper but not strictly proper K(s) would need dy/dt.
    EXPECT_NE(rejection("{ numerator = [1, 2], denominator = [1, 3] }").find("not strictly proper"), std::string::npos);
    // Positive feedback does not stabilise the rotor.
    EXPECT_NE(rejection("{ numerator = [43120, 107800], denominator = [1, 40, 600] }").find("does not stabilise"), std::string::npos);
    EXPECT_NE(rejection("{ numerator = [1, 2, 3], denominator = [1, 3] }").find("must be proper"), std::string::npos);
    EXPECT_NE(rejection("{ A = [[0, 1], [-600, -40]], b = [0, 1, 2], c = [1, 0] }").find("b and c need 2 entries"), std::string::npos);
    const std::string unknown = rejection("{ numerator = [1], denominator = [1, 3], poles = 2 }");
    EXPECT_NE(unknown.find("k.toml:"), std::string::npos) << unknown;
    EXPECT_NE(unknown.find("poles"), std::string::npos) << unknown;
}
