// The generated EKF (method ekf) against an EKF written here from the model's
// own generated rate, Jacobians and outputs with Eigen: F = expm(A dt) by
// Eigen's matrix exponential, Qd = integral_0^dt e^(A t) Q e^(A t)^T dt by
// Simpson's rule, P- = F P F^T + Qd, the measurements one at a time with the
// textbook gain K = P H^T / (H P H^T + r) and Joseph's update, then each
// known relation's state set from the measurement with the relation's
// covariance. At random estimates, covariances, inputs and measurements, in
// double. amb_flux3's Jacobian is nilpotent (the generated F and Qd are
// exact: agreement to rounding); amb_selfsensing4's is not (second order:
// agreement to the third-order terms, (|A| dt)^3); the DC motor's rate is
// linear (F, Qd and the prediction exact to double's rounding: the discrete
// Kalman filter of the plant's zero-order hold).
#include "amb_flux3/ekf.hpp"
#include "amb_selfsensing4/selfsensing.hpp"
#include "dc_motor_current/ekf.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>
#include <vector>

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kPeriod = 1.0 / 20000;

// x_e = psi(x, y_j): a state the measurement j determines, with d psi/dx and d psi/dy.
struct Relation {
    int state = 0, measurement = 0;
    std::function<double(const VectorXd&, double)> psi;
};

struct Plant {
    bool linear = false;  // the prediction the exact one, x + int_0^dt e^(A s) ds rate(x, u), not Heun's
    std::function<VectorXd(const VectorXd&, const VectorXd&)> rate;
    std::function<MatrixXd(const VectorXd&, const VectorXd&)> A;
    std::function<VectorXd(const VectorXd&)> h;      // the measured outputs
    std::function<MatrixXd(const VectorXd&)> H;      // their Jacobian
    std::vector<Relation> relations;
};

struct Filter {
    VectorXd x;
    MatrixXd P;
};

Filter reference_update(const Plant& plant, Filter f, const VectorXd& q, const VectorXd& r, const VectorXd& y, const VectorXd& u,
                        double dt) {
    const long n = f.x.size();
    const VectorXd k1 = plant.rate(f.x, u), k2 = plant.rate(f.x + dt * k1, u);
    VectorXd prediction = f.x + dt / 2 * (k1 + k2);
    const MatrixXd A = plant.A(f.x, u);
    if (plant.linear) {  // int_0^dt e^(A s) ds: the upper right block of e^([A I; 0 0] dt)
        MatrixXd M = MatrixXd::Zero(2 * n, 2 * n);
        M.topLeftCorner(n, n) = A;
        M.topRightCorner(n, n) = MatrixXd::Identity(n, n);
        const MatrixXd E = (M * dt).exp();
        prediction = f.x + E.topRightCorner(n, n) * k1;
    }
    const MatrixXd F = (A * dt).exp();
    MatrixXd Qd = MatrixXd::Zero(n, n);
    const int intervals = 200;
    for (int i = 0; i <= intervals; ++i) {
        const double t = dt * i / intervals, w = (i == 0 || i == intervals) ? 1 : (i % 2 ? 4 : 2);
        const MatrixXd E = (A * t).exp();
        Qd += w * E * q.asDiagonal() * E.transpose();
    }
    Qd *= dt / intervals / 3;
    f.P = F * f.P * F.transpose() + Qd;
    f.x = prediction;
    const VectorXd h = plant.h(prediction);
    const MatrixXd H = plant.H(prediction);
    for (long j = 0; j < y.size(); ++j) {
        const Eigen::RowVectorXd Hj = H.row(j);
        const double innovation = y(j) - h(j) - Hj.dot(f.x - prediction);
        const double S = (Hj * f.P * Hj.transpose())(0, 0) + r(j);
        const VectorXd K = f.P * Hj.transpose() / S;
        f.x += K * innovation;
        const MatrixXd I_KH = MatrixXd::Identity(n, n) - K * Hj;
        f.P = I_KH * f.P * I_KH.transpose() + r(j) * K * K.transpose();
    }
    // Relations: d x_e = g d x (the other states) + g_y d y_j, by central differences.
    const VectorXd corrected = f.x;
    MatrixXd G = MatrixXd::Identity(n, n);
    VectorXd noise_gain = VectorXd::Zero(n);
    std::vector<int> measurement_of(static_cast<size_t>(n), -1);
    for (const Relation& rel : plant.relations) {
        G.row(rel.state).setZero();
        for (long k = 0; k < n; ++k) {
            bool determined = false;
            for (const Relation& other : plant.relations) determined = determined || other.state == k;
            if (determined) continue;
            const double step = 1e-6 * std::max(std::abs(corrected(k)), 1e-6);
            VectorXd up = corrected, down = corrected;
            up(k) += step;
            down(k) -= step;
            G(rel.state, k) = (rel.psi(up, y(rel.measurement)) - rel.psi(down, y(rel.measurement))) / (2 * step);
        }
        const double ystep = 1e-6 * std::max(std::abs(y(rel.measurement)), 1e-9);
        noise_gain(rel.state) = (rel.psi(corrected, y(rel.measurement) + ystep) - rel.psi(corrected, y(rel.measurement) - ystep)) / (2 * ystep);
        measurement_of[static_cast<size_t>(rel.state)] = rel.measurement;
        f.x(rel.state) = rel.psi(corrected, y(rel.measurement));
    }
    MatrixXd noise = MatrixXd::Zero(n, n);
    for (long a = 0; a < n; ++a)
        if (measurement_of[static_cast<size_t>(a)] >= 0) noise(a, a) = noise_gain(a) * noise_gain(a) * r(measurement_of[static_cast<size_t>(a)]);
    f.P = G * f.P * G.transpose() + noise;
    return f;
}

template <int N, typename Vec>
VectorXd to_eigen(const Vec& v) {
    VectorXd e(N);
    for (int i = 0; i < N; ++i) e(i) = v[i];
    return e;
}

// The largest entry of |a - b| relative to the largest of |b| (per block).
double relative_difference(const MatrixXd& a, const MatrixXd& b) { return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff(); }

MatrixXd random_covariance(std::mt19937& g, const VectorXd& scale) {
    std::normal_distribution<double> n(0, 1);
    const long size = scale.size();
    MatrixXd L(size, size);
    for (long i = 0; i < size; ++i)
        for (long j = 0; j < size; ++j) L(i, j) = n(g);
    const MatrixXd S = L * L.transpose() + 0.1 * MatrixXd::Identity(size, size);
    return scale.asDiagonal() * S * scale.asDiagonal();
}

}  // namespace

TEST(Ekf, Flux3UpdateIsTheTextbookEkfWithTheExactTransition) {
    using namespace amb_flux3;
    const Params<double> p{};
    const ekf::Gains<double> c{};
    Plant plant;
    plant.rate = [&](const VectorXd& x, const VectorXd& u) {
        return to_eigen<3>(rate(p, StateVector<double>{{x(0), x(1), x(2)}}, InputVector<double>{{u(0)}}, DisturbanceVector<double>{}));
    };
    plant.A = [&](const VectorXd& x, const VectorXd& u) {
        const auto J = state_jacobian(p, StateVector<double>{{x(0), x(1), x(2)}}, InputVector<double>{{u(0)}}, DisturbanceVector<double>{});
        MatrixXd A(3, 3);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) A(i, j) = J(i, j);
        return A;
    };
    plant.h = [&](const VectorXd& x) { return to_eigen<1>(outputs(p, StateVector<double>{{x(0), x(1), x(2)}})); };
    plant.H = [&](const VectorXd& x) {
        const auto J = output_jacobian(p, StateVector<double>{{x(0), x(1), x(2)}});
        MatrixXd H(1, 3);
        for (int j = 0; j < 3; ++j) H(0, j) = J(0, j);
        return H;
    };
    plant.relations = {{0, 0, [](const VectorXd&, double y) { return y; }}};
    const VectorXd p0 = (VectorXd(3) << 1e-8, 1e-4, 1e-12).finished();  // the spec's
    const VectorXd scale = p0.cwiseSqrt();
    const VectorXd q = (VectorXd(3) << c.q_x1, c.q_x2, c.q_x3).finished(), r = (VectorXd(1) << c.r_y).finished();
    std::mt19937 g(5);
    std::uniform_real_distribution<double> unit(-1, 1);
    double worst_x = 0, worst_P = 0;
    for (int trial = 0; trial < 200; ++trial) {
        Filter f{(VectorXd(3) << 3e-4 * unit(g), 0.01 * unit(g), 3e-6 * unit(g)).finished(), random_covariance(g, scale)};
        const VectorXd u = (VectorXd(1) << 2 * unit(g)).finished();
        const VectorXd y = (VectorXd(1) << f.x(0) + 1e-6 * unit(g)).finished();
        ekf::Memory<double> m{};
        m.x1_hat = f.x(0), m.x2_hat = f.x(1), m.x3_hat = f.x(2);
        const MatrixXd Ps = scale.cwiseInverse().asDiagonal() * f.P * scale.cwiseInverse().asDiagonal();
        m.P_x1_x1 = Ps(0, 0), m.P_x1_x2 = Ps(0, 1), m.P_x1_x3 = Ps(0, 2), m.P_x2_x2 = Ps(1, 1), m.P_x2_x3 = Ps(1, 2), m.P_x3_x3 = Ps(2, 2);
        const auto out = ekf::update(p, c, ctrlgen::Vector<double, 1>{{y(0)}}, InputVector<double>{{u(0)}}, m, kPeriod);
        ASSERT_EQ(out.mode, ekf::Mode::estimating);
        const Filter expected = reference_update(plant, f, q, r, y, u, kPeriod);
        MatrixXd P(3, 3);
        P << m.P_x1_x1, m.P_x1_x2, m.P_x1_x3, m.P_x1_x2, m.P_x2_x2, m.P_x2_x3, m.P_x1_x3, m.P_x2_x3, m.P_x3_x3;
        P = scale.asDiagonal() * P * scale.asDiagonal();
        for (int i = 0; i < 3; ++i) worst_x = std::max(worst_x, std::abs(out.x[i] - expected.x(i)) / scale(i));
        worst_P = std::max(worst_P, relative_difference(P, expected.P));
    }
    EXPECT_LT(worst_x, 1e-9) << "estimate, in units of sqrt(p0)";
    EXPECT_LT(worst_P, 1e-8) << "covariance, relative";
    std::printf("amb_flux3 ekf against the textbook EKF: worst estimate difference %.3g sqrt(p0), covariance %.3g relative\n",
                worst_x, worst_P);
}

TEST(Ekf, SelfSensingUpdateIsTheTextbookEkfToThirdOrder) {
    using namespace amb_selfsensing4;
    const Params<double> p{};
    const selfsensing::Gains<double> c{};
    auto state = [](const VectorXd& x) { return StateVector<double>{{x(0), x(1), x(2), x(3)}}; };
    Plant plant;
    plant.rate = [&](const VectorXd& x, const VectorXd& u) {
        return to_eigen<4>(rate(p, state(x), InputVector<double>{{u(0), u(1)}}, DisturbanceVector<double>{}));
    };
    plant.A = [&](const VectorXd& x, const VectorXd& u) {
        const auto J = state_jacobian(p, state(x), InputVector<double>{{u(0), u(1)}}, DisturbanceVector<double>{});
        MatrixXd A(4, 4);
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) A(i, j) = J(i, j);
        return A;
    };
    plant.h = [&](const VectorXd& x) { return to_eigen<2>(outputs(p, state(x))); };
    plant.H = [&](const VectorXd& x) {
        const auto J = output_jacobian(p, state(x));
        MatrixXd H(2, 4);
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 4; ++j) H(i, j) = J(i, j);
        return H;
    };
    const double c_coil = 2 / (p.Ag * p.N * p.mu0);
    plant.relations = {{2, 0, [&](const VectorXd& x, double y) { return y / (c_coil * (p.s0 - x(0))); }},
                       {3, 1, [&](const VectorXd& x, double y) { return y / (c_coil * (p.s0 + x(0))); }}};
    const VectorXd p0 = (VectorXd(4) << 1e-8, 1e-4, 1e-12, 1e-12).finished();
    const VectorXd scale = p0.cwiseSqrt();
    const VectorXd q = (VectorXd(4) << c.q_x1, c.q_x2, c.q_x3, c.q_x4).finished(), r = (VectorXd(2) << c.r_y1, c.r_y2).finished();
    std::mt19937 g(9);
    std::uniform_real_distribution<double> unit(-1, 1);
    double worst_x = 0, worst_P = 0;
    for (int trial = 0; trial < 200; ++trial) {
        Filter f{(VectorXd(4) << 3e-4 * unit(g), 0.01 * unit(g), 3e-6 * (1 + unit(g)), 3e-6 * (1 + unit(g))).finished(),
                 random_covariance(g, scale)};
        const VectorXd u = (VectorXd(2) << 2 * unit(g), 2 * unit(g)).finished();
        const VectorXd y = plant.h(f.x) + 1e-4 * (VectorXd(2) << unit(g), unit(g)).finished();
        selfsensing::Memory<double> m{};
        m.x1_hat = f.x(0), m.x2_hat = f.x(1), m.x3_hat = f.x(2), m.x4_hat = f.x(3);
        const MatrixXd Ps = scale.cwiseInverse().asDiagonal() * f.P * scale.cwiseInverse().asDiagonal();
        m.P_x1_x1 = Ps(0, 0), m.P_x1_x2 = Ps(0, 1), m.P_x1_x3 = Ps(0, 2), m.P_x1_x4 = Ps(0, 3);
        m.P_x2_x2 = Ps(1, 1), m.P_x2_x3 = Ps(1, 2), m.P_x2_x4 = Ps(1, 3);
        m.P_x3_x3 = Ps(2, 2), m.P_x3_x4 = Ps(2, 3), m.P_x4_x4 = Ps(3, 3);
        const auto out = selfsensing::update(p, c, ctrlgen::Vector<double, 2>{{y(0), y(1)}}, InputVector<double>{{u(0), u(1)}}, m, kPeriod);
        ASSERT_EQ(out.mode, selfsensing::Mode::estimating);
        const Filter expected = reference_update(plant, f, q, r, y, u, kPeriod);
        MatrixXd P(4, 4);
        P << m.P_x1_x1, m.P_x1_x2, m.P_x1_x3, m.P_x1_x4, m.P_x1_x2, m.P_x2_x2, m.P_x2_x3, m.P_x2_x4, m.P_x1_x3, m.P_x2_x3, m.P_x3_x3,
            m.P_x3_x4, m.P_x1_x4, m.P_x2_x4, m.P_x3_x4, m.P_x4_x4;
        P = scale.asDiagonal() * P * scale.asDiagonal();
        for (int i = 0; i < 4; ++i) worst_x = std::max(worst_x, std::abs(out.x[i] - expected.x(i)) / scale(i));
        worst_P = std::max(worst_P, relative_difference(P, expected.P));
    }
    EXPECT_LT(worst_x, 1e-7) << "estimate, in units of sqrt(p0)";
    EXPECT_LT(worst_P, 1e-7) << "covariance, relative";
    std::printf("amb_selfsensing4 ekf against the textbook EKF: worst estimate difference %.3g sqrt(p0), covariance %.3g relative\n",
                worst_x, worst_P);
}

// A linear plant whose Jacobian is not nilpotent: the generated filter is the
// discrete Kalman filter of the exact zero-order hold, to double's rounding,
// at the period the spec states (1 kHz) and at 20 kHz.
TEST(Ekf, LinearPlantIsTheDiscreteKalmanFilterOfItsExactHold) {
    using namespace dc_motor_current;
    const Params<double> p{};
    const ekf::Gains<double> c{};
    Plant plant;
    plant.linear = true;
    plant.rate = [&](const VectorXd& x, const VectorXd& u) {
        return to_eigen<2>(rate(p, StateVector<double>{{x(0), x(1)}}, InputVector<double>{{u(0)}}, DisturbanceVector<double>{}));
    };
    plant.A = [&](const VectorXd&, const VectorXd&) {
        MatrixXd A(2, 2);
        A << -p.bf / p.J, p.Km / p.J, -p.Km / p.La, -p.R / p.La;  // the tutorial's matrix, typed from its equations
        return A;
    };
    plant.h = [](const VectorXd& x) { return (VectorXd(1) << x(0)).finished(); };
    plant.H = [](const VectorXd&) { return (MatrixXd(1, 2) << 1, 0).finished(); };
    plant.relations = {{0, 0, [](const VectorXd&, double y) { return y; }}};  // the speed sensor determines w
    const VectorXd scale = VectorXd::Ones(2);  // p0 = [1, 1]
    const VectorXd q = (VectorXd(2) << c.q_w, c.q_i).finished(), r = (VectorXd(1) << c.r_speed).finished();
    std::mt19937 g(3);
    std::uniform_real_distribution<double> unit(-1, 1);
    for (const double dt : {1e-3, 5e-5}) {
        double worst_x = 0, worst_P = 0;
        for (int trial = 0; trial < 200; ++trial) {
            Filter f{(VectorXd(2) << 10 * unit(g), 2 * unit(g)).finished(), random_covariance(g, scale)};
            const VectorXd u = (VectorXd(1) << 12 * unit(g)).finished();
            const VectorXd y = (VectorXd(1) << f.x(0) + 0.1 * unit(g)).finished();
            ekf::Memory<double> m{};
            m.w_hat = f.x(0), m.i_hat = f.x(1);
            m.P_w_w = f.P(0, 0), m.P_w_i = f.P(0, 1), m.P_i_i = f.P(1, 1);
            const auto out = ekf::update(p, c, ctrlgen::Vector<double, 1>{{y(0)}}, InputVector<double>{{u(0)}}, m, dt);
            ASSERT_EQ(out.mode, ekf::Mode::estimating);
            const Filter expected = reference_update(plant, f, q, r, y, u, dt);
            MatrixXd P(2, 2);
            P << m.P_w_w, m.P_w_i, m.P_w_i, m.P_i_i;
            for (int i = 0; i < 2; ++i) worst_x = std::max(worst_x, std::abs(out.x[i] - expected.x(i)) / (1 + std::abs(expected.x(i))));
            worst_P = std::max(worst_P, relative_difference(P, expected.P));
        }
        // Rounding only: Heun's prediction and a second-order F would differ by (|A| dt)^3 / 6 ~ 2e-7 at 1 kHz.
        EXPECT_LT(worst_x, 1e-13) << "dt " << dt;
        EXPECT_LT(worst_P, 1e-12) << "dt " << dt;
        std::printf("dc_motor_current ekf against the Kalman filter of the exact hold at dt %g: estimate %.3g, covariance %.3g relative\n",
                    dt, worst_x, worst_P);
    }
}
