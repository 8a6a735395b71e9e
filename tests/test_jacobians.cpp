// The model headers' Jacobians, A = d(dx/dt)/dx (state_jacobian) and C =
// dh/dx (output_jacobian), against central differences of rate() and
// outputs() at random points of every checked-in model, and B = input_matrix
// against differences in u.
#include "amb_flux3/model.hpp"
#include "amb_flywheel/model.hpp"
#include "amb_selfsensing4/model.hpp"
#include "amb_switching_axis/model.hpp"
#include "amb_voltage1/model.hpp"
#include "amb_voltage4/model.hpp"
#include "planar_arm3/model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

namespace {

// Each entry within 1e-5 of the largest of its row (the rows mix units; the
// differences are good to about 1e-6 of it).
template <typename Matrix, typename Difference>
void expect_rows_match(const Matrix& exact, const Difference& difference, int rows, int cols, const std::string& what) {
    for (int i = 0; i < rows; ++i) {
        double scale = 0;
        for (int j = 0; j < cols; ++j) scale = std::max({scale, std::abs(exact(i, j)), std::abs(difference(i, j))});
        for (int j = 0; j < cols; ++j)
            EXPECT_LE(std::abs(exact(i, j) - difference(i, j)), 1e-5 * scale + 1e-300)
                << what << "(" << i << ", " << j << "): " << exact(i, j) << " vs " << difference(i, j);
    }
}

// Random states away from 0 (abs() and sign() have their kinks there) and
// far inside every gap; the Jacobian is checked where the model is smooth.
template <typename M>
void check_model(const std::string& name, unsigned seed) {
    SCOPED_TRACE(name);
    using StateVector = typename M::template StateVector<double>;
    using InputVector = typename M::template InputVector<double>;
    using DisturbanceVector = typename M::template DisturbanceVector<double>;
    constexpr int n = StateVector::size(), m = InputVector::size(), q = DisturbanceVector::size();
    constexpr int o = M::kOutputs;
    std::mt19937 random(seed);
    std::uniform_real_distribution<double> uniform(0.2, 1.0);
    const typename M::template Params<double> p{};
    for (int trial = 0; trial < 20; ++trial) {
        StateVector x{};
        InputVector u{};
        DisturbanceVector d{};
        for (int j = 0; j < n; ++j) x[j] = 1e-4 * uniform(random);
        for (int j = 0; j < m; ++j) u[j] = uniform(random);
        for (int j = 0; j < q; ++j) d[j] = uniform(random);
        const auto A = M::state_jacobian(p, x, u, d);
        const auto B = M::input_matrix(p, x);
        const auto C = M::output_jacobian(p, x);
        ctrlgen::Matrix<double, n, n> A_fd{};
        ctrlgen::Matrix<double, o, n> C_fd{};
        ctrlgen::Matrix<double, n, (m > 0 ? m : 1)> B_fd{};
        for (int j = 0; j < n; ++j) {
            const double h = 1e-3 * std::abs(x[j]);  // truncation (h/x)^2 ~ 1e-6 of the curvature, rounding 1e-9
            StateVector plus = x, minus = x;
            plus[j] += h;
            minus[j] -= h;
            const auto rp = M::rate(p, plus, u, d), rm = M::rate(p, minus, u, d);
            const auto yp = M::outputs(p, plus), ym = M::outputs(p, minus);
            for (int i = 0; i < n; ++i) A_fd(i, j) = (rp[i] - rm[i]) / (2 * h);
            for (int k = 0; k < o; ++k) C_fd(k, j) = (yp[k] - ym[k]) / (2 * h);
        }
        for (int j = 0; j < m; ++j) {
            InputVector plus = u, minus = u;
            plus[j] += 1e-3;
            minus[j] -= 1e-3;
            const auto rp = M::rate(p, x, plus, d), rm = M::rate(p, x, minus, d);
            for (int i = 0; i < n; ++i) B_fd(i, j) = (rp[i] - rm[i]) / 2e-3;  // exact: rate is affine in u
        }
        expect_rows_match(A, A_fd, n, n, "A");
        expect_rows_match(C, C_fd, o, n, "C");
        expect_rows_match(B, B_fd, n, m, "B");
    }
}

#define CTRLGEN_MODEL(ns)                                                              \
    struct ns##_model {                                                                \
        template <typename S> using StateVector = ns::StateVector<S>;                  \
        template <typename S> using InputVector = ns::InputVector<S>;                  \
        template <typename S> using DisturbanceVector = ns::DisturbanceVector<S>;      \
        template <typename S> using Params = ns::Params<S>;                            \
        static constexpr int kOutputs = ns::kOutputs;                                  \
        template <typename... A> static auto rate(A&&... a) { return ns::rate(a...); } \
        template <typename... A> static auto outputs(A&&... a) { return ns::outputs(a...); } \
        template <typename... A> static auto input_matrix(A&&... a) { return ns::input_matrix(a...); } \
        template <typename... A> static auto state_jacobian(A&&... a) { return ns::state_jacobian(a...); } \
        template <typename... A> static auto output_jacobian(A&&... a) { return ns::output_jacobian(a...); } \
    };

CTRLGEN_MODEL(amb_flux3)
CTRLGEN_MODEL(amb_selfsensing4)
CTRLGEN_MODEL(amb_flywheel)
CTRLGEN_MODEL(amb_switching_axis)
CTRLGEN_MODEL(amb_voltage1)
CTRLGEN_MODEL(amb_voltage4)
CTRLGEN_MODEL(planar_arm3)

TEST(Jacobians, AgainstCentralDifferencesOfEveryModel) {
    check_model<amb_flux3_model>("amb_flux3", 1);
    check_model<amb_selfsensing4_model>("amb_selfsensing4", 2);
    check_model<amb_flywheel_model>("amb_flywheel", 3);
    check_model<amb_switching_axis_model>("amb_switching_axis", 4);
    check_model<amb_voltage1_model>("amb_voltage1", 5);
    check_model<amb_voltage4_model>("amb_voltage4", 6);
    check_model<planar_arm3_model>("planar_arm3", 7);
}

}  // namespace
