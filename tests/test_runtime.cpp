// The runtime's exact discretisation of linear states (ctrlgen::zero_order_hold,
// hold_step) against Eigen's matrix exponential of the augmented matrix, for
// random systems and steps from 1e-6 to 10 times their time constants, in
// double and float; the generated step() of amb_voltage1's linear K(s)
// states against Runge-Kutta integration of its controller_rates(); and
// amb_voltage4's step(), whose K(s) states advance in four independent blocks,
// against the dense discretisation of all eight.
#include "amb_voltage1/backstepping.hpp"
#include "amb_voltage4/backstepping.hpp"
#include "ctrlgen/runtime.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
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

namespace {

// The larger of worst and e; NaN when e is (std::max would drop it).
double worse(double worst, double e) { return e <= worst ? worst : e; }

// amb_voltage4's K(s) states, in the order of controller_state.
template <typename Scalar>
ctrlgen::Vector<Scalar, 8> voltage4_states(const amb_voltage4::backstepping::Memory<Scalar>& m) {
    return {{m.xk_f_x_1, m.xk_f_x_2, m.xk_f_y_1, m.xk_f_y_2, m.xk_tau_y_1, m.xk_tau_y_2, m.xk_tau_x_1, m.xk_tau_x_2}};
}

// The worst relative difference, over 500 steps of random measurements,
// between amb_voltage4's step() (four blocks of two states, with their
// Ad, Bd and only the products that are not 0 for every dt) and
// hold_step() with the dense zero_order_hold() of the whole A (8 x 8) and B
// (8 x 12, one column per measurement), read off controller_rates(): the
// rates are linear, so their values at unit vectors are A's and B's columns.
// Checks on the way that the dense Ad, Bd are 0 outside the blocks and equal
// the blocks' own inside them.
template <typename Scalar>
double voltage4_block_step_error(double dt) {
    namespace law = amb_voltage4::backstepping;
    constexpr int n = law::kControllerStates, m = law::kMeasurements;
    const amb_voltage4::Params<Scalar> p{};
    const law::Gains<Scalar> c{};
    const decltype(law::Control<Scalar>{}.u) u{};
    ctrlgen::Matrix<Scalar, n, n> A, Ad;
    ctrlgen::Matrix<Scalar, n, m> B, Bd;
    for (int j = 0; j < n; ++j) {
        law::ControllerStateVector<Scalar> unit{};
        unit[j] = Scalar(1);
        const auto column = law::controller_rates(p, c, law::MeasurementVector<Scalar>{}, u, unit);
        for (int i = 0; i < n; ++i) A(i, j) = column[i];
    }
    for (int j = 0; j < m; ++j) {
        law::MeasurementVector<Scalar> unit{};
        unit[j] = Scalar(1);
        const auto column = law::controller_rates(p, c, unit, u, law::ControllerStateVector<Scalar>{});
        for (int i = 0; i < n; ++i) B(i, j) = column[i];
    }
    ctrlgen::zero_order_hold(A, B, static_cast<Scalar>(dt), Ad, Bd);
    law::Memory<Scalar> memory{};
    law::prepare(memory, static_cast<Scalar>(dt));
    // Block b is the states 2b, 2b + 1 and reads the position y[b]; the four
    // loops' K(s) are equal, so the blocks share one 2 x 2 Ad and 2 x 1 Bd.
    const ctrlgen::Matrix<Scalar, 2, 2>& block_Ad = memory.hold_Ad;
    const ctrlgen::Matrix<Scalar, 2, 1>& block_Bd = memory.hold_Bd;
    double worst = 0;
    const double Ad_scale = 1, Bd_scale = std::abs(static_cast<double>(Bd(1, 0))) + std::abs(static_cast<double>(Bd(0, 0)));
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const double blocked = i / 2 == j / 2 ? static_cast<double>(block_Ad(i % 2, j % 2)) : 0.0;
            worst = worse(worst, std::abs(static_cast<double>(Ad(i, j)) - blocked) / Ad_scale);
        }
        for (int j = 0; j < m; ++j) {
            const double blocked = j == i / 2 ? static_cast<double>(block_Bd(i % 2, 0)) : 0.0;
            worst = worse(worst, std::abs(static_cast<double>(Bd(i, j)) - blocked) / Bd_scale);
        }
    }
    std::mt19937 random(11);
    std::uniform_real_distribution<double> position(-2e-4, 2e-4), current(-0.5, 0.5);
    for (int k = 0; k < 500; ++k) {
        law::MeasurementVector<Scalar> y{};
        for (int j = 0; j < m; ++j) y[j] = static_cast<Scalar>(j < 4 ? position(random) : current(random));
        const ctrlgen::Vector<Scalar, n> before = voltage4_states(memory);
        const ctrlgen::Vector<Scalar, n> dense = ctrlgen::hold_step(Ad, Bd, before, y);
        const auto out = law::step(p, c, y, memory, static_cast<Scalar>(dt));
        EXPECT_NE(out.mode, law::Mode::fault);
        const ctrlgen::Vector<Scalar, n> blocked = voltage4_states(memory);
        double scale = 0;
        for (int i = 0; i < n; ++i) scale = std::max(scale, std::abs(static_cast<double>(dense[i])));
        EXPECT_GT(scale, 0.0);
        for (int i = 0; i < n; ++i)
            worst = worse(worst, std::abs(static_cast<double>(blocked[i]) - static_cast<double>(dense[i])) / scale);
    }
    return worst;
}

}  // namespace

// The block split is exact: the states' step equals the dense discretisation's
// at 20 kHz and at a period 100 times longer (where the blocks' Ad are far
// from the identity), to rounding in double and float. (With GCC on x86-64
// the two are the same bits: the dense computation adds exact zeros, and its
// scaling picks the blocks' number of squarings, the norms being equal;
// contracted multiply-adds elsewhere may round differently.)
TEST(Runtime, BlockSplitLinearStepIsTheDenseDiscretisation) {
    for (double dt : {5e-5, 5e-3}) {
        SCOPED_TRACE(testing::Message() << "dt = " << dt);
        EXPECT_LT(voltage4_block_step_error<double>(dt), 1e-12);
        EXPECT_LT(voltage4_block_step_error<float>(dt), 1e-5);
    }
}

// The projection of the adaptive laws: the rate inside [low, high] and where
// it points back in; 0 at or beyond a bound it points out of; a NaN passes.
// A step stops at a bound it crosses from inside, and moves an estimate that
// started outside back towards the interval.
TEST(Runtime, ProjectionStopsAtTheBoundsAndPassesNaN) {
    using ctrlgen::project;
    using ctrlgen::project_step;
    EXPECT_EQ(project(0.5, 1.0, 0.0, 2.0), 0.5);
    EXPECT_EQ(project(-0.5, 1.0, 0.0, 2.0), -0.5);
    EXPECT_EQ(project(0.5, 2.0, 0.0, 2.0), 0.0);
    EXPECT_EQ(project(0.5, 2.5, 0.0, 2.0), 0.0);
    EXPECT_EQ(project(-0.5, 2.0, 0.0, 2.0), -0.5);
    EXPECT_EQ(project(-0.5, 0.0, 0.0, 2.0), 0.0);
    EXPECT_EQ(project(0.5, -1.0, 0.0, 2.0), 0.5);
    EXPECT_TRUE(std::isnan(project(std::nan(""), 2.0, 0.0, 2.0)));
    EXPECT_EQ(project_step(1.0, 0.5, 0.0, 2.0), 1.5);
    EXPECT_EQ(project_step(1.9, 0.5, 0.0, 2.0), 2.0);
    EXPECT_EQ(project_step(0.1, -0.5, 0.0, 2.0), 0.0);
    EXPECT_EQ(project_step(2.0, 0.5, 0.0, 2.0), 2.0);
    EXPECT_EQ(project_step(2.5, -0.25, 0.0, 2.0), 2.25);
    EXPECT_EQ(project_step(2.5, 0.25, 0.0, 2.0), 2.5);
    EXPECT_FLOAT_EQ(project_step(1.9f, 0.5f, 0.0f, 2.0f), 2.0f);
    EXPECT_TRUE(std::isnan(project_step(1.0, std::nan(""), 0.0, 2.0)));
}

// all_finite: false for a NaN or an infinity at any entry of the vector or in
// any further scalar, true for finite values however large or small (the
// sum of x - x is 0 for those, whatever their magnitude); float and double.
template <typename Scalar, int N>
void check_all_finite() {
    const Scalar bad[] = {std::numeric_limits<Scalar>::quiet_NaN(), std::numeric_limits<Scalar>::infinity(),
                          -std::numeric_limits<Scalar>::infinity()};
    ctrlgen::Vector<Scalar, N> v;
    for (int i = 0; i < N; ++i) v[i] = i % 2 ? std::numeric_limits<Scalar>::max() : -std::numeric_limits<Scalar>::denorm_min();
    EXPECT_TRUE(ctrlgen::all_finite(v, Scalar(-0.0), std::numeric_limits<Scalar>::lowest()));
    for (int i = 0; i < N; ++i)
        for (Scalar b : bad) {
            ctrlgen::Vector<Scalar, N> w = v;
            w[i] = b;
            EXPECT_FALSE(ctrlgen::all_finite(w, Scalar(1))) << "entry " << i << " of " << N << ": " << b;
        }
    for (Scalar b : bad) {
        EXPECT_FALSE(ctrlgen::all_finite(v, b, Scalar(1))) << b;
        EXPECT_FALSE(ctrlgen::all_finite(v, Scalar(1), b)) << b;
    }
}

// finite_bits, all_finite's test where the arithmetic is software (double on
// a Cortex-M4F): the exponent's bits, against std::isfinite over every
// exponent and sign with a spread of fractions (zero, one bit, all bits).
template <typename Scalar, typename Bits>
void check_finite_bits(int fraction_bits) {
    const int exponents = 1 << (8 * int(sizeof(Scalar)) - 1 - fraction_bits);
    const Bits all = (Bits(1) << fraction_bits) - 1;
    for (Bits sign : {Bits(0), Bits(1)})
        for (int e = 0; e < exponents; ++e)
            for (Bits fraction : {Bits(0), Bits(1), Bits(all >> 1), all}) {
                const Bits bits = (sign << (8 * sizeof(Scalar) - 1)) | (Bits(e) << fraction_bits) | fraction;
                Scalar x;
                std::memcpy(&x, &bits, sizeof x);
                EXPECT_EQ(ctrlgen::finite_bits(x), std::isfinite(x)) << "bits " << std::hex << bits;
            }
}

TEST(Runtime, FiniteBitsIsIsfiniteForEveryExponent) {
    check_finite_bits<float, std::uint32_t>(23);
    check_finite_bits<double, std::uint64_t>(52);
    EXPECT_FALSE(ctrlgen::software_arithmetic<double>());  // the host has both precisions in hardware
    EXPECT_FALSE(ctrlgen::software_arithmetic<float>());
}

TEST(Runtime, AllFiniteFindsANaNOrAnInfinityAnywhere) {
    check_all_finite<float, 1>();
    check_all_finite<float, 2>();
    check_all_finite<float, 8>();
    check_all_finite<double, 8>();
    check_all_finite<double, 16>();
}
