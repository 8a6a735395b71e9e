// The runtime's exact discretisation of linear states (ctrlgen::zero_order_hold,
// hold_step) against Eigen's matrix exponential of the augmented matrix, for
// random systems and steps from 1e-6 to 10 times their time constants, in
// double and float; and the generated step() of amb_voltage1's linear K(s)
// states against Runge-Kutta integration of its controller_rates().
#include "amb_voltage1/backstepping.hpp"
#include "ctrlgen/runtime.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <gtest/gtest.h>

#include <random>

namespace {

constexpr int N = 5, M = 2;

template <typename Scalar>
double worst_error(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double h) {
    Eigen::MatrixXd augmented = Eigen::MatrixXd::Zero(N + M, N + M);
    augmented.topLeftCorner(N, N) = A * h;
    augmented.topRightCorner(N, M) = B * h;
    const Eigen::MatrixXd E = augmented.exp();
    ctrlgen::Matrix<Scalar, N, N> a, Ad;
    ctrlgen::Matrix<Scalar, N, M> b, Bd;
    for (int i = 0; i < N; ++i) {
        for (int j = 0; j < N; ++j) a(i, j) = static_cast<Scalar>(A(i, j));
        for (int j = 0; j < M; ++j) b(i, j) = static_cast<Scalar>(B(i, j));
    }
    ctrlgen::zero_order_hold(a, b, static_cast<Scalar>(h), Ad, Bd);
    const double scale = E.topRows(N).cwiseAbs().maxCoeff();
    double worst = 0;
    for (int i = 0; i < N; ++i) {
        for (int j = 0; j < N; ++j) worst = std::max(worst, std::abs(static_cast<double>(Ad(i, j)) - E(i, j)) / scale);
        for (int j = 0; j < M; ++j) worst = std::max(worst, std::abs(static_cast<double>(Bd(i, j)) - E(i, N + j)) / scale);
    }
    return worst;
}

}  // namespace

TEST(Runtime, ZeroOrderHoldIsTheExponentialOfTheAugmentedMatrix) {
    std::mt19937 random(17);
    std::normal_distribution<double> entry(0, 1);
    for (int trial = 0; trial < 50; ++trial) {
        // Entries over two orders of magnitude, as a balanced K(s) realisation has (256, -400, 2048).
        Eigen::MatrixXd A(N, N), B(N, M);
        for (int i = 0; i < N; ++i) {
            for (int j = 0; j < N; ++j) A(i, j) = 100 * entry(random);
            for (int j = 0; j < M; ++j) B(i, j) = 1000 * entry(random);
        }
        const double time_constant = 1 / A.cwiseAbs().rowwise().sum().maxCoeff();
        for (double steps : {1e-4, 0.05, 1.0, 10.0}) {
            const double h = steps * time_constant;
            SCOPED_TRACE(testing::Message() << "trial " << trial << ", h = " << h);
            EXPECT_LT(worst_error<double>(A, B, h), 1e-12);
            EXPECT_LT(worst_error<float>(A, B, h), 2e-5);
        }
    }
}

TEST(Runtime, HoldStepIsAdZPlusBdW) {
    ctrlgen::Matrix<double, 2, 2> Ad{{1, 2, 3, 4}};
    ctrlgen::Matrix<double, 2, 1> Bd{{5, 6}};
    const auto z = ctrlgen::hold_step(Ad, Bd, ctrlgen::Vector<double, 2>{{1, -1}}, ctrlgen::Vector<double, 1>{{2}});
    EXPECT_DOUBLE_EQ(z[0], 1 - 2 + 10);
    EXPECT_DOUBLE_EQ(z[1], 3 - 4 + 12);
}

// At 20 kHz the exact step and four RK4 steps of a quarter period agree to
// RK4's truncation error, which is far below float's resolution; and step()
// prepares the discretisation itself when dt changes.
TEST(Runtime, GeneratedLinearStepIsTheExactSolutionOfControllerRates) {
    namespace law = amb_voltage1::backstepping;
    const amb_voltage1::Params<double> p{};
    const law::Gains<double> c{};
    law::Memory<double> exact{};
    law::ControllerStateVector<double> z{};
    const double dt = 5e-5;
    std::mt19937 random(3);
    std::uniform_real_distribution<double> position(-2e-4, 2e-4), current(-0.5, 0.5);
    for (int k = 0; k < 2000; ++k) {
        const law::MeasurementVector<double> y{{position(random), current(random), current(random)}};
        const auto out = law::step(p, c, y, exact, dt);
        EXPECT_EQ(exact.hold_step, dt);
        const auto rates = [&](double, const law::ControllerStateVector<double>& at) noexcept {
            return law::controller_rates(p, c, y, out.u, at);
        };
        for (int q = 0; q < 4; ++q) z = ctrlgen::rk4_step(rates, 0.0, z, dt / 4);
        const double scale = std::max(std::abs(z[0]), std::abs(z[1])) + 1e-12;
        ASSERT_LT(std::abs(exact.xk1 - z[0]) / scale, 1e-9) << k;
        ASSERT_LT(std::abs(exact.xk2 - z[1]) / scale, 1e-9) << k;
    }
    // A new step length: the discretisation follows.
    law::step(p, c, law::MeasurementVector<double>{{1e-4, 0, 0}}, exact, 2 * dt);
    EXPECT_EQ(exact.hold_step, 2 * dt);
}
