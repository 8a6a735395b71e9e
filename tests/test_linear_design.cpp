// The linear designs at an equilibrium (methods lqr and pole_placement,
// issue 23 item 3):
// - the Riccati solvers against closed forms (scalar CARE and DARE, the double
//   integrator's P) and by their residuals and closed loops at random systems;
//   the discrete design tending to the continuous one as the period shrinks;
//   the generator's zero-order hold against the runtime's;
// - pole placement (Ackermann, Kautsky-Nichols-Van Dooren) placing the poles
//   exactly at random systems, complex pairs and repeated poles included;
// - the generated laws' gains against a design on the generated plant's
//   linearisation by finite differences, and the closed-loop eigenvalues;
// - the closed loops against the NONLINEAR generated plants (specs/
//   cart_pole_lqr.toml, tora_lqr.toml, acrobot_lqr.toml, pvtol_hover.toml:
//   two inputs, hover thrust found by the search), continuous and
//   sampled, with the region of attraction in the initial angle or
//   displacement found by bisection (the numbers docs/choosing-a-method.md
//   states);
// - the refusals (uncontrollable modes named, undetectable or wrong weights,
//   poles of the wrong count or without their conjugate).
#include "acrobot_lqr/lqr.hpp"
#include "acrobot_lqr/model.hpp"
#include "cart_pole_lqr/lqr.hpp"
#include "cart_pole_lqr/lqr_sampled.hpp"
#include "cart_pole_lqr/model.hpp"
#include "cart_pole_lqr/place.hpp"
#include "pvtol_hover/lqr.hpp"
#include "pvtol_hover/model.hpp"
#include "pvtol_hover/place.hpp"
#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "synthesis/linear_design.hpp"
#include "synthesis/placement.hpp"
#include "synthesis/riccati.hpp"
#include "tora_lqr/lqr.hpp"
#include "tora_lqr/model.hpp"
#include "tora_lqr/place_sampled.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

using namespace ctrlgen;
using ctrlgen::test::close;
using Eigen::MatrixXd;

namespace {

// --- Riccati equations --------------------------------------------------------

TEST(Riccati, ScalarCareClosedForm) {
    // 2 a p - b^2 p^2 / r + q = 0: p = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
    for (const double a : {-3.0, 0.0, 2.0}) {
        const double b = 3, q = 5, r = 0.7;
        const auto s = solve_care(MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, b), MatrixXd::Constant(1, 1, q),
                                  MatrixXd::Constant(1, 1, r));
        ASSERT_TRUE(s);
        const double p = r * (a + std::sqrt(a * a + b * b * q / r)) / (b * b);
        EXPECT_TRUE(close(s->P(0, 0), p, 1e-13));
        EXPECT_TRUE(close(s->K(0, 0), b * p / r, 1e-13));
    }
}

TEST(Riccati, DoubleIntegratorCareClosedForm) {
    // A = [[0, 1], [0, 0]], B = [0; 1], Q = diag(q1, q2): p12 = sqrt(q1 r),
    // p22 = sqrt(r (q2 + 2 p12)), p11 = p12 p22 / r.
    const double q1 = 4, q2 = 1, r = 0.5;
    MatrixXd A(2, 2), B(2, 1), Q = MatrixXd::Zero(2, 2);
    A << 0, 1, 0, 0;
    B << 0, 1;
    Q(0, 0) = q1, Q(1, 1) = q2;
    const auto s = solve_care(A, B, Q, MatrixXd::Constant(1, 1, r));
    ASSERT_TRUE(s);
    const double p12 = std::sqrt(q1 * r), p22 = std::sqrt(r * (q2 + 2 * p12)), p11 = p12 * p22 / r;
    EXPECT_TRUE(close(s->P(0, 0), p11, 1e-13));
    EXPECT_TRUE(close(s->P(0, 1), p12, 1e-13));
    EXPECT_TRUE(close(s->P(1, 0), p12, 1e-13));
    EXPECT_TRUE(close(s->P(1, 1), p22, 1e-13));
}

TEST(Riccati, ScalarDareClosedForm) {
    // p = a^2 p r / (r + b^2 p) + q: b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0.
    for (const double a : {0.5, 1.0, 1.7}) {
        const double b = 0.3, q = 2, r = 0.4;
        const auto s = solve_dare(MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, b), MatrixXd::Constant(1, 1, q),
                                  MatrixXd::Constant(1, 1, r));
        ASSERT_TRUE(s);
        const double c = r - a * a * r - q * b * b;
        const double p = (-c + std::sqrt(c * c + 4 * b * b * q * r)) / (2 * b * b);
        EXPECT_TRUE(close(s->P(0, 0), p, 1e-12));
        EXPECT_TRUE(close(s->K(0, 0), b * p * a / (r + b * b * p), 1e-12));
    }
}

MatrixXd random_matrix(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index cols, double scale = 1) {
    std::normal_distribution<double> normal(0.0, scale);
    MatrixXd M(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i)
        for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = normal(rng);
    return M;
}

// Random systems with unstable modes, Q = C'C (rank below n for some), R positive definite.
TEST(Riccati, RandomSystemsResidualsAndStableClosedLoops) {
    std::mt19937_64 rng(23);
    int solved = 0;
    for (int trial = 0; trial < 40; ++trial) {
        const Eigen::Index n = 2 + trial % 7, m = 1 + trial % 3;
        const MatrixXd A = random_matrix(rng, n, n), B = random_matrix(rng, n, m);
        const MatrixXd C = random_matrix(rng, std::max<Eigen::Index>(1, n - trial % 2), n);
        const MatrixXd L = random_matrix(rng, m, m);
        const MatrixXd Q = C.transpose() * C, R = L * L.transpose() + 0.1 * MatrixXd::Identity(m, m);
        const auto c = solve_care(A, B, Q, R);
        ASSERT_TRUE(c) << "trial " << trial;
        EXPECT_LT(care_residual(A, B, Q, R, c->P), 1e-12) << "trial " << trial;
        EXPECT_LT(sorted_eigenvalues(A - B * c->K).front().real(), 0);
        EXPECT_GE(Eigen::SelfAdjointEigenSolver<MatrixXd>(c->P).eigenvalues()(0), -1e-9 * c->P.norm());
        // The discrete equation on a scaled A (eigenvalues outside the unit circle).
        const MatrixXd Ad = A / 1.5;
        const auto d = solve_dare(Ad, B, Q, R);
        ASSERT_TRUE(d) << "trial " << trial;
        EXPECT_LT(dare_residual(Ad, B, Q, R, d->P), 1e-12) << "trial " << trial;
        EXPECT_LT(std::abs(sorted_eigenvalues(Ad - B * d->K).front()), 1.0);
        double largest = 0;
        for (const auto& z : sorted_eigenvalues(Ad - B * d->K)) largest = std::max(largest, std::abs(z));
        EXPECT_LT(largest, 1.0);
        ++solved;
    }
    EXPECT_EQ(solved, 40);
}

// The cart-pole's linearisation at the upright (mc = 1, mp = 0.1, l = 0.5).
void cart_pole_pair(MatrixXd& A, MatrixXd& B) {
    const double mc = 1, mp = 0.1, l = 0.5, g = 9.81;
    A = MatrixXd::Zero(4, 4), B = MatrixXd::Zero(4, 1);
    A(0, 1) = 1, A(2, 3) = 1;
    A(1, 2) = -mp * g / mc, A(3, 2) = (mc + mp) * g / (mc * l);
    B(1, 0) = 1 / mc, B(3, 0) = -1 / (mc * l);
}

TEST(Riccati, DiscreteTendsToContinuousAsThePeriodShrinks) {
    MatrixXd A, B, Ad, Bd;
    cart_pole_pair(A, B);
    const MatrixXd Q = Eigen::Vector4d(1, 1, 10, 1).asDiagonal(), R = MatrixXd::Constant(1, 1, 0.1);
    const auto c = solve_care(A, B, Q, R);
    ASSERT_TRUE(c);
    double previous = 1e300;
    for (const double T : {1e-1, 1e-2, 1e-3, 1e-4}) {
        zero_order_hold(A, B, T, Ad, Bd);
        const auto d = solve_dare(Ad, Bd, Q, R);
        ASSERT_TRUE(d);
        const double error = (d->K - c->K).norm() / c->K.norm();
        EXPECT_LT(error, previous / 5) << "T = " << T;  // first order in T
        previous = error;
    }
    EXPECT_LT(previous, 1e-3);
}

TEST(Riccati, ZeroOrderHoldAsTheRuntimeComputesIt) {
    MatrixXd A, B, Ad, Bd;
    cart_pole_pair(A, B);
    zero_order_hold(A, B, 0.05, Ad, Bd);
    ctrlgen::Matrix<double, 4, 4> a{}, ad{};
    ctrlgen::Matrix<double, 4, 1> b{}, bd{};
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) a(i, j) = A(i, j);
        b(i, 0) = B(i, 0);
    }
    ctrlgen::zero_order_hold(a, b, 0.05, ad, bd);
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) EXPECT_TRUE(close(Ad(i, j), ad(i, j), 1e-13, 1.0));
        EXPECT_TRUE(close(Bd(i, 0), bd(i, 0), 1e-13, 1e-2));
    }
}

// --- Pole placement -------------------------------------------------------------

void expect_placed(const MatrixXd& A, const MatrixXd& B, std::vector<std::complex<double>> poles, double tolerance) {
    std::string failure;
    const auto placed = place_poles(A, B, poles, failure);
    ASSERT_TRUE(placed) << failure;
    const auto got = sorted_eigenvalues(A - B * placed->K);
    std::sort(poles.begin(), poles.end(), [](auto a, auto b) { return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag(); });
    ASSERT_EQ(got.size(), poles.size());
    for (size_t k = 0; k < got.size(); ++k)
        EXPECT_LT(std::abs(got[k] - poles[k]), tolerance * std::max(1.0, std::abs(poles[k])))
            << "pole " << poles[k] << " placed at " << got[k];
}

TEST(PolePlacement, AckermannPlacesThePolesOfRandomSingleInputSystems) {
    std::mt19937_64 rng(5);
    for (int trial = 0; trial < 20; ++trial) {
        const Eigen::Index n = 2 + trial % 5;
        std::vector<std::complex<double>> poles;
        for (Eigen::Index k = 0; k < n; ++k) poles.emplace_back(-1.0 - static_cast<double>(k), 0.0);
        if (n >= 3) poles[0] = {-1, 2}, poles[1] = {-1, -2};
        expect_placed(random_matrix(rng, n, n), random_matrix(rng, n, 1), poles, 1e-7);
    }
    // Repeated poles: Ackermann places a Jordan block, to the accuracy double allows there.
    MatrixXd A, B;
    cart_pole_pair(A, B);
    std::string failure;
    const auto placed = place_poles(A, B, {-2.0, -2.0, -2.0, -2.0}, failure);
    ASSERT_TRUE(placed);
    const std::vector<double> want = characteristic_coefficients({-2.0, -2.0, -2.0, -2.0}),
                              got = characteristic_coefficients(sorted_eigenvalues(A - B * placed->K));
    for (size_t k = 0; k < want.size(); ++k) EXPECT_TRUE(close(got[k], want[k], 1e-9));
}

TEST(PolePlacement, RobustAssignmentPlacesThePolesOfRandomMultiInputSystems) {
    std::mt19937_64 rng(7);
    for (int trial = 0; trial < 20; ++trial) {
        const Eigen::Index n = 3 + trial % 5, m = 2 + trial % 2;
        std::vector<std::complex<double>> poles;
        for (Eigen::Index k = 0; k < n; ++k) poles.emplace_back(-0.5 - 0.7 * static_cast<double>(k), 0.0);
        poles[0] = {-1, 1.5}, poles[1] = {-1, -1.5};
        if (n >= 4) poles[3] = poles[2];  // a pole twice (at most m times)
        expect_placed(random_matrix(rng, n, n), random_matrix(rng, n, m), poles, 1e-8);
    }
}

TEST(PolePlacement, RobustAssignmentIsBetterConditionedThanTheStart) {
    // A square B: every eigenvector set is allowed, and the sweeps make X orthogonal (condition 1).
    std::mt19937_64 rng(11);
    const MatrixXd A = random_matrix(rng, 3, 3), B = random_matrix(rng, 3, 3);
    std::string failure;
    const auto placed = place_poles(A, B, {-1.0, -2.0, -3.0}, failure);
    ASSERT_TRUE(placed);
    EXPECT_LT(placed->condition, 1 + 1e-9);
    // More poles than the inputs' rank at one value: refused.
    EXPECT_FALSE(place_poles(A, B.leftCols(2), {-1.0, -1.0, -1.0}, failure));
    EXPECT_NE(failure.find("repeated"), std::string::npos);
}

// --- The generated laws against a design on the generated plant --------------

// A = d rate/dx and B = d rate/du of a generated plant by central differences.
template <int N, int M, typename Rate>
void finite_differences(const Rate& rate, const ctrlgen::Vector<double, N>& x0, const ctrlgen::Vector<double, M>& u0, MatrixXd& A,
                        MatrixXd& B) {
    A.resize(N, N), B.resize(N, M);
    const double h = 1e-6;
    for (int j = 0; j < N; ++j) {
        auto plus = x0, minus = x0;
        plus[j] += h, minus[j] -= h;
        const auto a = rate(plus, u0), b = rate(minus, u0);
        for (int i = 0; i < N; ++i) A(i, j) = (a[i] - b[i]) / (2 * h);
    }
    for (int j = 0; j < M; ++j) {
        auto plus = u0, minus = u0;
        plus[j] += h, minus[j] -= h;
        const auto a = rate(x0, plus), b = rate(x0, minus);
        for (int i = 0; i < N; ++i) B(i, j) = (a[i] - b[i]) / (2 * h);
    }
}

void cart_pole_linearisation(MatrixXd& A, MatrixXd& B) {
    const cart_pole_lqr::Params<double> p{};
    finite_differences<4, 1>([&](const auto& x, const auto& u) { return cart_pole_lqr::rate(p, x, u, {}); },
                             cart_pole_lqr::StateVector<double>{}, cart_pole_lqr::InputVector<double>{}, A, B);
}

TEST(LinearDesign, CartPoleGainsAreTheRiccatiSolutionOfTheGeneratedPlant) {
    MatrixXd A, B, Fd, Gd;
    cart_pole_linearisation(A, B);
    const MatrixXd Q = Eigen::Vector4d(1, 1, 10, 1).asDiagonal(), R = MatrixXd::Constant(1, 1, 0.1);
    const auto continuous = solve_care(A, B, Q, R);
    ASSERT_TRUE(continuous);
    const cart_pole_lqr::lqr::Gains<double> c{};
    const double k[4] = {c.k_F_x, c.k_F_v, c.k_F_theta, c.k_F_omega};
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(close(k[i], continuous->K(0, i), 1e-6));
    // Sampled at 0.01: the discrete Riccati equation of the exact hold.
    zero_order_hold(A, B, 0.01, Fd, Gd);
    const auto sampled = solve_dare(Fd, Gd, Q, R);
    ASSERT_TRUE(sampled);
    const cart_pole_lqr::lqr_sampled::Gains<double> s{};
    const double ks[4] = {s.k_F_x, s.k_F_v, s.k_F_theta, s.k_F_omega};
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(close(ks[i], sampled->K(0, i), 1e-6));
    // Tracking: N = Nu + K Nx with Nx = e_x, Nu = 0 (the cart is at rest anywhere with F = 0).
    EXPECT_TRUE(close(c.n_F_y, c.k_F_x, 1e-9));
}

TEST(LinearDesign, CartPolePolesArePlacedOnTheGeneratedPlant) {
    MatrixXd A, B;
    cart_pole_linearisation(A, B);
    const cart_pole_lqr::place::Gains<double> c{};
    MatrixXd K(1, 4);
    K << c.k_F_x, c.k_F_v, c.k_F_theta, c.k_F_omega;
    const auto got = sorted_eigenvalues(A - B * K);
    const std::vector<std::complex<double>> want = {{-2, 0}, {-3, 0}, {-4, 1}, {-4, -1}};
    for (size_t k = 0; k < 4; ++k) EXPECT_LT(std::abs(got[k] - want[k]), 1e-6) << got[k];
}

TEST(LinearDesign, ToraSampledPolesAreAtTheirZOnTheGeneratedPlant) {
    const tora_lqr::Params<double> p{};
    MatrixXd A, B, Ad, Bd;
    finite_differences<4, 1>([&](const auto& x, const auto& u) { return tora_lqr::rate(p, x, u, {}); }, tora_lqr::StateVector<double>{},
                             tora_lqr::InputVector<double>{}, A, B);
    zero_order_hold(A, B, 0.05, Ad, Bd);
    const tora_lqr::place_sampled::Gains<double> c{};
    MatrixXd K(1, 4);
    K << c.k_v_x1, c.k_v_x2, c.k_v_x3, c.k_v_x4;
    const auto got = sorted_eigenvalues(Ad - Bd * K);
    std::vector<std::complex<double>> want;
    for (const std::complex<double> s : {std::complex<double>(-0.5, 0.8), {-0.5, -0.8}, {-1, 0}, {-1.5, 0}}) want.push_back(std::exp(s * 0.05));
    std::sort(want.begin(), want.end(), [](auto a, auto b) { return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag(); });
    for (size_t k = 0; k < 4; ++k) EXPECT_LT(std::abs(got[k] - want[k]), 1e-7) << got[k];
}

TEST(LinearDesign, GeneratedLawIsGiNaCsLaw) {
    const Compiled& compiled = ctrlgen::test::compiled("cart_pole_lqr.toml");
    const Law& law = compiled.laws.front();
    ASSERT_EQ(law.name, "lqr");
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> any(-0.3, 0.3);
    const cart_pole_lqr::Params<double> p{};
    const cart_pole_lqr::lqr::Gains<double> c{};
    for (int trial = 0; trial < 50; ++trial) {
        cart_pole_lqr::StateVector<double> x{};
        GiNaC::lst point = compiled.model.parameter_values();
        for (int i = 0; i < 4; ++i) x[i] = any(rng), point.append(compiled.model.states[size_t(i)].symbol == x[i]);
        cart_pole_lqr::lqr::Reference<double> r{};
        r.y[0] = any(rng);
        for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
        point.append(law.references[0].derivatives[0] == r.y[0]);
        const LawValue v = evaluate(law, point);
        const auto out = cart_pole_lqr::lqr::evaluate(p, c, x, r);
        EXPECT_TRUE(close(out.u[0], v.outputs[0], 1e-12, 1.0));
        EXPECT_EQ(out.mode == cart_pole_lqr::lqr::Mode::linear_saturated, v.saturated);
    }
}

TEST(LinearDesign, InputLimitsAndFaultsAsEveryLaw) {
    const cart_pole_lqr::Params<double> p{};
    const cart_pole_lqr::lqr::Gains<double> c{};
    namespace law = cart_pole_lqr::lqr;
    // 0.8 rad asks for 46 N x 0.8 = 37 N: clamped to the range's 20 N.
    cart_pole_lqr::StateVector<double> x{};
    x[2] = 0.8;
    const auto far = law::control(p, c, x);
    EXPECT_EQ(far.mode, law::Mode::linear_saturated);
    EXPECT_EQ(far.u[0], 20.0);
    x[2] = 0.01;
    const auto near = law::control(p, c, x);
    EXPECT_EQ(near.mode, law::Mode::linear);
    EXPECT_TRUE(close(near.u[0], -c.k_F_theta * 0.01, 1e-15));
    // A measurement that is not finite: the fault mode, u = 0.
    x[1] = std::nan("");
    const auto fault = law::control(p, c, x);
    EXPECT_EQ(fault.mode, law::Mode::fault);
    EXPECT_EQ(fault.u[0], 0.0);
}

TEST(LinearDesign, AnalyzeAndTheReportListTheClosedLoopEigenvalues) {
    const auto run = ctrlgen::test::run_ctrlgen({"analyze", ctrlgen::test::spec_path("cart_pole_lqr.toml")});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    // The placed poles, as placed (to 8 digits), and the sampled loop's z.
    EXPECT_NE(run.out.find("controller place (pole_placement): generated\n  closed-loop eigenvalues at x = 0, v = 0, theta = 0, "
                           "omega = 0; F = 0 (s): -2.0, -3.0, -4.0+1.0i, -4.0-1.0i"),
              std::string::npos)
        << run.out;
    EXPECT_NE(run.out.find("(z, period 0.01): 0.98770"), std::string::npos) << run.out;
    const std::string report = ctrlgen::test::file_bytes(std::string(CTRLGEN_SOURCE_DIR) + "/generated/cart_pole_lqr/derivation.md");
    EXPECT_NE(report.find("Closed-loop eigenvalues at the equilibrium (s of A - B K): -2, -3, -4+1i, -4-1i."), std::string::npos);
    EXPECT_NE(report.find("Closed-loop eigenvalues at the equilibrium (z of Ad - Bd K): 0.987707"), std::string::npos);
}

// --- Closed loops against the nonlinear plants, regions of attraction -------

// Simulates `seconds` with the law applied every `dt` (held) and the plant by
// RK4 on `substeps` steps per period; true when the state ends within 1e-4
// (relative to `scale`) of the target and never left `bound`.
template <typename Plant, typename Law, typename State>
bool converges(const Plant& plant, const Law& law, State x, const State& target, double dt, int substeps, double seconds,
               double bound) {
    const long periods = static_cast<long>(seconds / dt + 0.5);
    for (long k = 0; k < periods; ++k) {
        const auto u = law(x);
        for (int s = 0; s < substeps; ++s)
            x = ctrlgen::rk4_step([&](double, const State& z) { return plant(z, u); }, 0.0, x, dt / substeps);
        for (int i = 0; i < State::size(); ++i)
            if (!std::isfinite(x[i]) || std::abs(x[i] - target[i]) > bound) return false;
    }
    for (int i = 0; i < State::size(); ++i)
        if (std::abs(x[i] - target[i]) > 1e-4) return false;
    return true;
}

// The largest initial value of entry `which` (the others at the target)
// from which the loop converges: the bracket halved 20 times from [0, high].
template <typename Converges>
double region(const Converges& from, double high) {
    double low = 0;
    if (from(high)) return high;
    for (int k = 0; k < 20; ++k) {
        const double mid = 0.5 * (low + high);
        (from(mid) ? low : high) = mid;
    }
    return low;
}

using CartState = cart_pole_lqr::StateVector<double>;
const cart_pole_lqr::Params<double> cart{};
auto cart_rate = [](const CartState& x, const cart_pole_lqr::InputVector<double>& u) { return cart_pole_lqr::rate(cart, x, u, {}); };

constexpr double kUpright = 1.5707963267948966;

TEST(LinearDesignClosedLoop, CartPoleLqrRegionOfAttraction) {
    const cart_pole_lqr::lqr::Gains<double> c{};
    const auto law = [&](const CartState& x) { return cart_pole_lqr::lqr::control(cart, c, x).u; };
    const auto from = [&](double theta0) {
        CartState x{};
        x[2] = theta0;
        return converges(cart_rate, law, x, CartState{}, 1e-3, 1, 30.0, 10.0);
    };
    const double largest = region(from, kUpright);
    std::printf("cart-pole, lqr (continuous, 1 kHz, |F| <= 20 N): converges from theta0 up to %.4f rad\n", largest);
    EXPECT_GT(largest, 0.2);
    EXPECT_NEAR(largest, 0.954, 5e-3);  // docs/choosing-a-method.md
    EXPECT_TRUE(from(0.5 * largest));
    EXPECT_FALSE(from(largest + 0.01));
}

TEST(LinearDesignClosedLoop, CartPoleSampledLqrAndPlacementRegions) {
    const cart_pole_lqr::lqr_sampled::Gains<double> s{};
    cart_pole_lqr::lqr_sampled::Memory memory{};
    const auto sampled = [&](const CartState& x) { return cart_pole_lqr::lqr_sampled::step(cart, s, x, memory, 0.01).u; };
    const double largest_sampled = region(
        [&](double theta0) {
            CartState x{};
            x[2] = theta0;
            return converges(cart_rate, sampled, x, CartState{}, 0.01, 10, 30.0, 10.0);
        },
        kUpright);
    const cart_pole_lqr::place::Gains<double> pc{};
    const auto placed = [&](const CartState& x) { return cart_pole_lqr::place::control(cart, pc, x).u; };
    const double largest_placed = region(
        [&](double theta0) {
            CartState x{};
            x[2] = theta0;
            return converges(cart_rate, placed, x, CartState{}, 1e-3, 1, 30.0, 10.0);
        },
        kUpright);
    std::printf("cart-pole: lqr_sampled (100 Hz) up to %.4f rad, place up to %.4f rad\n", largest_sampled, largest_placed);
    EXPECT_NEAR(largest_sampled, 0.952, 5e-3);  // docs/choosing-a-method.md
    EXPECT_NEAR(largest_placed, 0.861, 5e-3);
}

TEST(LinearDesignClosedLoop, CartPoleTracksACartPosition) {
    const cart_pole_lqr::lqr::Gains<double> c{};
    cart_pole_lqr::lqr::Reference<double> r{};
    r.y[0] = 0.5;
    CartState x{}, target{};
    x[2] = 0.1;
    target[0] = 0.5;
    EXPECT_TRUE(converges(cart_rate, [&](const CartState& z) { return cart_pole_lqr::lqr::control(cart, c, z, r).u; }, x, target, 1e-3, 1,
                          30.0, 10.0));
}

TEST(LinearDesignClosedLoop, ToraLqrAndSampledPlacementRegions) {
    using State = tora_lqr::StateVector<double>;
    const tora_lqr::Params<double> p{};
    const auto rate = [&](const State& x, const tora_lqr::InputVector<double>& u) { return tora_lqr::rate(p, x, u, {}); };
    const tora_lqr::lqr::Gains<double> c{};
    const auto lqr = [&](const State& x) { return tora_lqr::lqr::control(p, c, x).u; };
    const double largest = region(
        [&](double x10) {
            State x{};
            x[0] = x10;
            return converges(rate, lqr, x, State{}, 1e-2, 2, 400.0, 1e3);
        },
        20.0);
    const tora_lqr::place_sampled::Gains<double> s{};
    tora_lqr::place_sampled::Memory memory{};
    const auto placed = [&](const State& x) { return tora_lqr::place_sampled::step(p, s, x, memory, 0.05).u; };
    const double largest_placed = region(
        [&](double x10) {
            State x{};
            x[0] = x10;
            return converges(rate, placed, x, State{}, 0.05, 5, 400.0, 1e3);
        },
        20.0);
    std::printf("TORA: lqr (|v| <= 2) converges from x1(0) up to %.4f, place_sampled (20 Hz) up to %.4f\n", largest, largest_placed);
    EXPECT_NEAR(largest, 6.51, 2e-2);  // docs/choosing-a-method.md
    EXPECT_NEAR(largest_placed, 2.34, 2e-2);
}

TEST(LinearDesignClosedLoop, AcrobotLqrRegionOfAttraction) {
    using State = acrobot_lqr::StateVector<double>;
    const acrobot_lqr::Params<double> p{};
    const auto rate = [&](const State& x, const acrobot_lqr::InputVector<double>& u) { return acrobot_lqr::rate(p, x, u, {}); };
    const acrobot_lqr::lqr::Gains<double> c{};
    const auto law = [&](const State& x) { return acrobot_lqr::lqr::control(p, c, x).u; };
    State upright{};
    upright[0] = kUpright;
    const double largest = region(
        [&](double offset) {
            State x = upright;
            x[0] += offset;
            return converges(rate, law, x, upright, 1e-3, 1, 20.0, 50.0);
        },
        1.0);
    std::printf("acrobot: lqr converges from q1(0) = pi/2 + %.4f rad\n", largest);
    EXPECT_NEAR(largest, 0.0228, 1e-3);  // docs/choosing-a-method.md
}

TEST(LinearDesignClosedLoop, PvtolHoverTwoInputs) {
    using State = pvtol_hover::StateVector<double>;
    const pvtol_hover::Params<double> p{};
    const auto rate = [&](const State& x, const pvtol_hover::InputVector<double>& u) { return pvtol_hover::rate(p, x, u, {}); };
    // The equilibrium: the hover thrust u1 = g0 found by the search.
    const pvtol_hover::lqr::Gains<double> c{};
    EXPECT_EQ(c.u1_eq, 1.0);
    // The robust two-input placement on the generated plant (finite differences): the poles, each twice.
    MatrixXd A, B;
    pvtol_hover::InputVector<double> hover{};
    hover[0] = 1;
    finite_differences<6, 2>(rate, State{}, hover, A, B);
    const pvtol_hover::place::Gains<double> g{};
    MatrixXd K(2, 6);
    K << g.k_u1_x, g.k_u1_vx, g.k_u1_y, g.k_u1_vy, g.k_u1_theta, g.k_u1_omega, g.k_u2_x, g.k_u2_vx, g.k_u2_y, g.k_u2_vy, g.k_u2_theta,
        g.k_u2_omega;
    const std::vector<double> want = characteristic_coefficients({-1.0, -1.0, -2.0, -2.0, {-1.5, 1}, {-1.5, -1}}),
                              got = characteristic_coefficients(sorted_eigenvalues(A - B * K));
    for (size_t k = 0; k < want.size(); ++k) EXPECT_TRUE(close(got[k], want[k], 1e-6)) << k;
    // Tracking a position (two outputs, two inputs), from rest at the origin.
    pvtol_hover::lqr::Reference<double> r{};
    r.px[0] = 1, r.py[0] = 0.5;
    State target{};
    target[0] = 1, target[2] = 0.5;
    EXPECT_TRUE(converges(rate, [&](const State& x) { return pvtol_hover::lqr::control(p, c, x, r).u; }, State{}, target, 1e-2, 2, 60.0, 10.0));
    // The region in the horizontal displacement, for both laws.
    const auto lqr = [&](const State& x) { return pvtol_hover::lqr::control(p, c, x).u; };
    const auto placed = [&](const State& x) { return pvtol_hover::place::control(p, g, x).u; };
    auto region_of = [&](const auto& law) {
        return region(
            [&](double x0) {
                State x{};
                x[0] = x0;
                return converges(rate, law, x, State{}, 1e-2, 2, 60.0, 1e3);
            },
            100.0);
    };
    const double largest_lqr = region_of(lqr), largest_placed = region_of(placed);
    std::printf("PVTOL: lqr converges from x(0) up to %.4f, place up to %.4f\n", largest_lqr, largest_placed);
    EXPECT_NEAR(largest_lqr, 7.89, 2e-2);  // docs/choosing-a-method.md
    EXPECT_NEAR(largest_placed, 2.15, 2e-2);
}

// --- Refusals ---------------------------------------------------------------

// A double integrator with an unstable drift (x1, x2) and a third state
// x3' = RATE3; the controller's keys KEYS.
std::string plant(const std::string& rate3, const std::string& keys) {
    return "name = \"plant\"\n\n[[state]]\nname = \"x1\"\nrate = \"x2\"\n\n[[state]]\nname = \"x2\"\nrate = \"x1 + u\"\n\n"
           "[[state]]\nname = \"x3\"\nrate = \"" + rate3 + "\"\n\n[[input]]\nname = \"u\"\n\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n\n"
           "[[controller]]\nname = \"c\"\n" + keys + "\n";
}

// The message of the SpecError compiling `spec` throws ("" when it compiles).
std::string refusal(const std::string& spec) {
    try {
        compile_model(parse_spec(spec, "bad.toml"));
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

// The line `needle` is on, as "bad.toml:LINE: ".
std::string line_of(const std::string& spec, const std::string& needle) {
    const size_t at = spec.find(needle) + (needle.front() == '\n' ? 1 : 0);
    return "bad.toml:" + std::to_string(1 + std::count(spec.begin(), spec.begin() + static_cast<long>(at), '\n')) + ": ";
}

::testing::AssertionResult refused(const std::string& spec, const std::string& at, const std::vector<std::string>& parts) {
    const std::string message = refusal(spec);
    if (message.rfind(line_of(spec, at), 0) != 0)
        return ::testing::AssertionFailure() << "expected at " << line_of(spec, at) << ", got: " << message;
    for (const std::string& part : parts)
        if (message.find(part) == std::string::npos) return ::testing::AssertionFailure() << "lacks `" << part << "`: " << message;
    return ::testing::AssertionSuccess();
}

const std::string kLqr = "method = \"lqr\"\nq = [1, 1, 1]\nr = [1]";
const std::string kPlace = "method = \"pole_placement\"\npoles = [-1, -2, -3]";

TEST(LinearDesignRefusals, UncontrollableModesAreNamed) {
    // x3' = x3: no input reaches the unstable mode; lqr needs it stabilisable.
    const std::string unstable = plant("x3", kLqr);
    EXPECT_TRUE(refused(unstable, "[[controller]]", {"not stabilisable", "eigenvalue 1 (along x3)", "controllability rank 2 of 3"}));
    // x3' = -x3: stable, so lqr is content; pole placement cannot move it.
    EXPECT_EQ(refusal(plant("-x3", kLqr)), "");
    EXPECT_TRUE(refused(plant("-x3", kPlace), "[[controller]]", {"not controllable", "eigenvalue -1 (along x3)"}));
    // A combination of states: x3' = -x3 + x1 + ... reaches, x3 - x2 in x3' = x1 + u, with x2' = x1 + u, does not.
    EXPECT_TRUE(refused(plant("x1 + u", kPlace), "[[controller]]", {"eigenvalue 0 (along", "x2", "x3"}));
    EXPECT_EQ(refusal(plant("-2*x3 + u", kPlace)), "");
}

TEST(LinearDesignRefusals, WeightsOfTheWrongShapeOrSign) {
    auto lqr = [](const std::string& q, const std::string& r) { return plant("-2*x3 + u", "method = \"lqr\"\nq = " + q + "\nr = " + r); };
    EXPECT_TRUE(refused(lqr("[1, 1]", "[1]"), "q = ", {"key `q`", "3 numbers or a 3x3 matrix"}));
    EXPECT_TRUE(refused(lqr("[[1, 2, 0], [0, 1, 0], [0, 0, 1]]", "[1]"), "q = ", {"symmetric", "row 2 column 1 is 0", "row 1 column 2 is 2"}));
    EXPECT_TRUE(refused(lqr("[1, -1, 1]", "[1]"), "q = ", {"positive semidefinite", "-1"}));
    EXPECT_TRUE(refused(lqr("[1, 1, 1]", "[0]"), "\nr = ", {"positive definite"}));
    EXPECT_TRUE(refused(lqr("[1, 1, 1]", "[1, 2]"), "\nr = ", {"1 numbers or a 1x1 matrix"}));
    // The unstable modes of (x1, x2) unweighted: (q, A) not detectable.
    EXPECT_TRUE(refused(lqr("[0, 0, 1]", "[1]"), "q = ", {"not detectable", "eigenvalue 1 (along"}));
    EXPECT_EQ(refusal(lqr("[[2, 1, 0], [1, 2, 0], [0, 0, 1]]", "1")), "");
}

TEST(LinearDesignRefusals, PolesOfTheWrongCountOrWithoutConjugates) {
    auto place = [](const std::string& poles) { return plant("-2*x3 + u", "method = \"pole_placement\"\npoles = " + poles); };
    EXPECT_TRUE(refused(place("[-1, -2]"), "poles = ", {"gives 2 poles; the plant has 3 states"}));
    EXPECT_TRUE(refused(place("[-1, \"-1+2i\", \"-2-2i\"]"), "poles = ", {"no conjugate", "-1-2i"}));
    EXPECT_TRUE(refused(place("[1, -2, -3]"), "poles = ", {"open left half-plane"}));
    EXPECT_TRUE(refused(place("[-1, \"-2+x\", -3]"), "poles = ", {"is not a pole"}));
    EXPECT_EQ(refusal(place("[-1, \"-1+2i\", \"-1 - 2i\"]")), "");
    EXPECT_EQ(refusal(place("[-1, [-1, 2]]")), "");
}

TEST(LinearDesignRefusals, OtherKeys) {
    EXPECT_TRUE(refused(plant("-2*x3 + u", kLqr + "\nperiod = -1"), "period = ", {"positive number"}));
    EXPECT_TRUE(refused(plant("-2*x3 + u", kLqr + "\ngains = [1]"), "gains = ", {"unknown key `gains`", "lqr"}));
    EXPECT_TRUE(refused(plant("-2*x3 + u", kLqr + "\noutputs = [\"y\"]"), "outputs = ", {"tracking = true"}));
}

}  // namespace
