// Liu and He's 4-DOF rotor (section 4, eqs. (32)-(43)) as specs/amb_voltage4.toml
// writes it, and the law the paper omits, generated:
//   - the forces and torques (36)-(39) are the derivatives of the magnetic
//     co-energy sum L_i i_i^2/2 by x_G, y_G, theta_y, theta_x with the spec's
//     bearing displacements; with the paper's (x_u = l sin(theta_y) - x_G, ...)
//     they are not (docs/paper-errata.md);
//   - the gyroscopic terms of (34)-(35) do no work; each circuit has the
//     motional voltage of its own bearing gap;
//   - the desired currents are the paper's list with s_1..s_4, switched where
//     both coils of a pair are at the bias;
//   - dV/dt of (43), by the chain rule through the generated law and plant,
//     equals the Law's closed form and is <= 0, designed at omega = 0 and at
//     omega = 600 rad/s;
//   - the rotor converges under the generated step(), still and spinning, at
//     20 kHz and (spinning) at 40 kHz.
#include "amb_voltage4/backstepping.hpp"
#include "amb_voltage4/backstepping_spinning.hpp"
#include "amb_voltage4/model.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::compiled;
using ctrlgen::test::same_expression;

namespace {

namespace plant = amb_voltage4;

const Compiled& spec() { return compiled("amb_voltage4.toml"); }
const Model& model() { return spec().model; }

const Law& law_named(const std::string& name) {
    for (const Law& l : spec().laws)
        if (l.name == name) return l;
    throw std::runtime_error("no controller " + name);
}

ex symbol_of(const std::string& name) {
    const Variable* v = model().find(name);
    if (!v) throw std::runtime_error("no variable " + name);
    return v->symbol;
}
ex output_of(const std::string& name) {
    for (const Output& o : model().outputs)
        if (o.name == name) return o.expr;
    throw std::runtime_error("no output " + name);
}

// L_i = 1/g_i of input u_i (the model's), and the current i_i = xi_i + eps.
ex inductance(int i) {
    const unsigned input = static_cast<unsigned>(i - 1), state = static_cast<unsigned>(7 + i);
    return pow(model().g(state, input), -1);
}
ex current(int i) { return symbol_of("xi" + std::to_string(i)) + symbol_of("eps"); }

TEST(VoltageRotor, ForcesAndTorquesAreTheCoEnergysDerivatives) {
    ex co_energy = 0;
    for (int i = 1; i <= 8; ++i) co_energy += inductance(i) * pow(current(i), 2) / 2;
    const std::pair<const char*, const char*> pairs[] = {{"x_G", "f_x"}, {"y_G", "f_y"}, {"theta_y", "tau_y"}, {"theta_x", "tau_x"}};
    for (const auto& [q, f] : pairs)
        EXPECT_TRUE(same_expression(diff(co_energy, ex_to<symbol>(symbol_of(q))), output_of(f))) << q;

    // The paper's displacements (small tilts), and its (36)-(39) with the
    // inductances they give.
    const ex l = symbol_of("l"), k = symbol_of("k"), X0 = symbol_of("X0");
    const ex xG = symbol_of("x_G"), yG = symbol_of("y_G"), ty = symbol_of("theta_y"), tx = symbol_of("theta_x");
    const ex x_u = l * ty - xG, x_l = l * ty + xG, y_u = l * tx - yG, y_l = l * tx + yG;
    const ex gaps[9] = {0, X0 - x_u, X0 - y_u, X0 + x_u, X0 + y_u, X0 - x_l, X0 - y_l, X0 + x_l, X0 + y_l};
    ex L[9], paper_energy = 0;
    for (int i = 1; i <= 8; ++i) L[i] = 2 * k / gaps[i], paper_energy += L[i] * pow(current(i), 2) / 2;
    auto term = [&](int i) { return pow(L[i], 2) * pow(current(i), 2) / (4 * k); };
    const ex f_x = term(1) - term(3) + term(5) - term(7);
    const ex tau_y = l * (term(1) - term(3) - term(5) + term(7));
    EXPECT_FALSE(vanishes(diff(paper_energy, ex_to<symbol>(xG)) - f_x)) << "the paper's x_u, x_l agree with (36)";
    EXPECT_FALSE(vanishes(diff(paper_energy, ex_to<symbol>(ty)) - tau_y)) << "the paper's x_u, x_l agree with (38)";
    // With them, the co-energy gives the upper bearing's force with the sign flipped.
    EXPECT_TRUE(vanishes(diff(paper_energy, ex_to<symbol>(xG)) - (-(term(1) - term(3)) + term(5) - term(7))));
}

TEST(VoltageRotor, GyroscopicTermsDoNoWorkAndTheCircuitsSeeTheirOwnGaps) {
    const Model& m = model();
    const char* velocities[] = {"v_xG", "v_yG", "w_y", "w_x"};
    const ex mass = symbol_of("m"), J_r = symbol_of("J_r");
    const ex inertia[] = {mass, mass, J_r, J_r};
    ex power = 0;  // d/dt of the kinetic energy
    for (int i = 0; i < 4; ++i) {
        const ex v = symbol_of(velocities[i]);
        for (unsigned s = 0; s < m.states.size(); ++s)
            if (v.is_equal(m.states[s].symbol)) power += inertia[i] * v * m.rate(s, 0);
    }
    EXPECT_TRUE(vanishes(diff(power, ex_to<symbol>(symbol_of("omega")))));
    // L_i dxi_i/dt = -R xi_i - (dL_i/dt) i_i + u_i, dL_i/dt along the motion of the rotor.
    for (int i = 1; i <= 8; ++i) {
        ex L_rate = 0;
        for (unsigned s = 0; s < 8; ++s) L_rate += diff(inductance(i), m.states[s].symbol) * m.rate(s, 0);
        const ex residual = inductance(i) * m.rate(static_cast<unsigned>(7 + i), 0) + symbol_of("R") * symbol_of("xi" + std::to_string(i)) +
                            L_rate * current(i) - symbol_of("u" + std::to_string(i));
        EXPECT_TRUE(vanishes(residual)) << "coil " << i;
    }
}

// A random state: bearing displacements within 0.8 of the gap, velocities,
// currents from just above zero to 1 A above the bias; filter states for
// requested forces of a few newtons.
template <typename Memory>
std::pair<plant::StateVector<double>, Memory> random_state(std::mt19937& random) {
    auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); };
    const plant::Params<double> p{};
    plant::StateVector<double> x{};
    const double translation = 0.4 * p.X0, tilt = 0.4 * p.X0 / p.l;
    const double scale[8] = {translation, 0.02, translation, 0.02, tilt, 0.02 / p.l, tilt, 0.02 / p.l};
    for (int i = 0; i < 8; ++i) x[i] = uniform(-scale[i], scale[i]);
    for (int i = 8; i < 16; ++i) x[i] = uniform(-0.9, 10) * p.eps;
    Memory m{};
    // The filters' states are scaled to the rotor's: about a position each.
    // The filters' states lead Memory, in order (the discretisation step() keeps follows them).
    double* z = reinterpret_cast<double*>(&m);
    for (int i = 0; i < plant::backstepping::kControllerStates; ++i) z[i] = uniform(-1, 1) * (i < 4 ? translation : tilt);
    return {x, m};
}

#define VOLTAGE_ROTOR_LAW(NAME)                                                                 \
    struct NAME##_law {                                                                          \
        using Memory = plant::NAME::Memory<double>;                                              \
        using Gains = plant::NAME::Gains<double>;                                                \
        static constexpr const char* name = #NAME;                                               \
        template <typename... A> static auto evaluate(const A&... a) { return plant::NAME::evaluate(a...); } \
        template <typename... A> static auto rates(const A&... a) { return plant::NAME::controller_rates(a...); } \
        template <typename... A> static auto step(A&&... a) { return plant::NAME::step(a...); }          \
        template <typename... A> static auto measure(const A&... a) { return plant::NAME::measure(a...); } \
    };
VOLTAGE_ROTOR_LAW(backstepping)
VOLTAGE_ROTOR_LAW(backstepping_spinning)
#undef VOLTAGE_ROTOR_LAW

TEST(VoltageRotor, DesiredCurrentsAreThePapersWithTheBiasSurface) {
    const plant::Params<double> p{};
    const backstepping_law::Gains c{};
    std::mt19937 random(11);
    int above = 0;
    for (int n = 0; n < 2000; ++n) {
        const auto [x, m] = random_state<backstepping_law::Memory>(random);
        const auto out = backstepping_law::evaluate(p, c, backstepping_law::measure(p, x), m);
        // s_1 = f_x* + tau_y*/l, the paper's switching function of coils 1 and 3.
        const double s1 = out.f_star_f_x + out.f_star_tau_y / p.l;
        const double x_u = x[0] + p.l * x[4];
        const double L1 = 2 * p.k / (p.X0 - x_u), L3 = 2 * p.k / (p.X0 + x_u), eps = p.eps;
        const double surface = eps * eps * (L1 * L1 - L3 * L3) / (2 * p.k);  // s_1 with both coils at the bias
        const double xi1 = s1 > surface ? std::sqrt(2 * p.k * s1 + L3 * L3 * eps * eps) / L1 - eps : 0;
        const double xi3 = s1 > surface ? 0 : std::sqrt(-2 * p.k * s1 + L1 * L1 * eps * eps) / L3 - eps;
        EXPECT_TRUE(close(out.xi_star_u1, xi1, 1e-9, eps)) << n;
        EXPECT_TRUE(close(out.xi_star_u3, xi3, 1e-9, eps)) << n;
        above += s1 > surface;
    }
    EXPECT_GT(above, 500);
    EXPECT_LT(above, 1500);
}

// The generated evaluate() and controller_rates() against GiNaC's
// evaluation of the Law at random states (double).
template <typename Traits>
void check_generated_law() {
    const Law& l = law_named(Traits::name);
    const plant::Params<double> p{};
    const typename Traits::Gains c{};
    std::mt19937 random(17);
    for (int n = 0; n < 200; ++n) {
        const auto [x, m] = random_state<typename Traits::Memory>(random);
        const auto y = Traits::measure(p, x);
        const auto out = Traits::evaluate(p, c, y, m);
        constexpr int nz = plant::backstepping::kControllerStates;  // the filters' states, which lead Memory
        ctrlgen::Vector<double, nz> z{};
        const double* memory = reinterpret_cast<const double*>(&m);
        for (int i = 0; i < nz; ++i) z[i] = memory[i];
        lst at = model().parameter_values();
        for (size_t i = 0; i < l.measurements.size(); ++i) at.append(l.measurements[i].symbol == y[static_cast<int>(i)]);
        for (size_t i = 0; i < l.states.size(); ++i) at.append(l.states[i].symbol == z[static_cast<int>(i)]);
        for (const LawParameter& q : l.parameters) at.append(q.symbol == q.value);
        const LawValue want = evaluate(l, at);
        const auto rates = Traits::rates(p, c, y, out.u, z);
        for (int j = 0; j < 8; ++j) EXPECT_TRUE(close(out.u[j], want.outputs[static_cast<size_t>(j)], 1e-8, 10.0)) << Traits::name << " u" << j + 1 << " at " << n;
        for (int i = 0; i < nz; ++i) EXPECT_TRUE(close(rates[i], want.state_rates[static_cast<size_t>(i)], 1e-12, 1e-9));
    }
}

TEST(VoltageRotor, GeneratedLawsAreTheDerivation) {
    check_generated_law<backstepping_law>();
    check_generated_law<backstepping_spinning_law>();
}

template <typename Traits>
void check_lyapunov_rate(double omega) {
    const Law& l = law_named(Traits::name);
    plant::Params<double> p{};
    p.omega = omega;
    const typename Traits::Gains c{};
    std::vector<realsymbol> by;
    for (const State& s : model().states) by.push_back(s.symbol);
    for (const ControllerState& z : l.states) by.push_back(z.symbol);
    std::vector<ex> gradient;
    for (const realsymbol& s : by) gradient.push_back(derivative(l.lyapunov[0], s));
    std::mt19937 random(3);
    for (int n = 0; n < 300; ++n) {
        const auto [x, m] = random_state<typename Traits::Memory>(random);
        const auto y = Traits::measure(p, x);
        const auto out = Traits::evaluate(p, c, y, m);
        const auto x_rate = plant::rate(p, x, out.u, plant::DisturbanceVector<double>{});
        constexpr int nz = plant::backstepping::kControllerStates;  // the filters' states, which lead Memory
        ctrlgen::Vector<double, nz> z{};
        const double* memory = reinterpret_cast<const double*>(&m);
        for (int i = 0; i < nz; ++i) z[i] = memory[i];
        const auto z_rate = Traits::rates(p, c, y, out.u, z);
        lst at;
        for (const Parameter& q : model().parameters) at.append(q.symbol == (q.name == "omega" ? omega : q.value));
        for (size_t i = 0; i < 16; ++i) at.append(by[i] == x[static_cast<int>(i)]);
        for (int i = 0; i < nz; ++i) at.append(by[16 + static_cast<size_t>(i)] == z[i]);
        for (const LawParameter& q : l.parameters) at.append(q.symbol == q.value);
        double rate = 0, scale = 0;
        for (size_t i = 0; i < by.size(); ++i) {
            const double term = to_double(gradient[i], at) * (i < 16 ? x_rate[static_cast<int>(i)] : z_rate[static_cast<int>(i - 16)]);
            rate += term, scale += std::abs(term);
        }
        const double closed = to_double(l.lyapunov_rate[0], at);
        ASSERT_TRUE(close(rate, closed, 1e-6, scale)) << Traits::name << " at " << n;
        ASSERT_LE(closed, 0) << Traits::name << " at " << n;
    }
}

TEST(VoltageRotor, LyapunovRateIsTheClosedFormAndNonPositiveStill) { check_lyapunov_rate<backstepping_law>(0); }
TEST(VoltageRotor, LyapunovRateIsTheClosedFormAndNonPositiveSpinning) { check_lyapunov_rate<backstepping_spinning_law>(600); }

// The generated step() every h, voltages held; the plant by RK4 in 10
// substeps. Returns the largest bearing displacement over the gap and the
// final state.
template <typename Traits>
std::pair<double, plant::StateVector<double>> sampled_run(double omega, double t_end, double h) {
    plant::Params<double> p{};
    p.omega = omega;
    const typename Traits::Gains c{};
    typename Traits::Memory memory{};
    plant::StateVector<double> x{};
    x[0] = 0.1e-3, x[2] = -0.08e-3, x[4] = 0.4e-3, x[6] = -0.3e-3;
    double largest = 0;
    for (long k = 0; k < std::lround(t_end / h); ++k) {
        const auto u = Traits::step(p, c, Traits::measure(p, x), memory, h).u;
        for (int s = 0; s < 10; ++s) {
            x = ctrlgen::rk4_step([&](double, const plant::StateVector<double>& at) { return plant::rate(p, at, u, plant::DisturbanceVector<double>{}); },
                                  0.0, x, h / 10);
            for (double gap : {x[0] + p.l * x[4], x[0] - p.l * x[4], x[2] - p.l * x[6], x[2] + p.l * x[6]})
                largest = std::max(largest, std::abs(gap) / p.X0);
            if (!(largest < 1)) return {largest, x};
        }
    }
    return {largest, x};
}

// Still, the loops are placed at (s + 100)^4, and 20 kHz does; spinning at
// 600 rad/s the gyroscopic coupling splits the tilt into nutation and a slow
// precession (its pole near -5.3 1/s), so those runs are longer. The spinning
// design converges at 40 kHz and at 20 kHz: with K's states advanced by one
// Runge-Kutta step per period it diverged within 10 ms at 20 kHz; their exact
// discretisation (step() since prepare()) removed that.
TEST(VoltageRotor, ConvergesStillAndSpinning) {
    const plant::Params<double> p{};
    const auto still = sampled_run<backstepping_law>(0, 0.5, 5e-5);
    const auto spinning = sampled_run<backstepping_spinning_law>(600, 3.0, 2.5e-5);
    const auto spinning_20khz = sampled_run<backstepping_spinning_law>(600, 3.0, 5e-5);
    for (const auto& [largest, x] : {still, spinning, spinning_20khz}) {
        EXPECT_LT(largest, 0.5);
        for (int i : {0, 2}) EXPECT_LT(std::abs(x[i]), 1e-3 * 0.1e-3);
        for (int i : {4, 6}) EXPECT_LT(std::abs(x[i]), 1e-3 * 0.4e-3);
        for (int i = 8; i < 16; ++i) EXPECT_LT(std::abs(x[i]), 1e-3 * p.eps);
    }
    std::printf("still: largest bearing displacement %.3f X0; spinning at 600 rad/s: %.3f X0\n", still.first, spinning.first);
    // The law designed still, on the rotor spinning at 600 rad/s: reported, not required.
    const auto mismatched = sampled_run<backstepping_law>(600, 3.0, 5e-5);
    std::printf("designed at omega = 0, run at 600 rad/s for 3 s: largest bearing displacement %.3f X0, final |theta_y| %.2e rad\n",
                mismatched.first, std::abs(mismatched.second[4]));
}

}  // namespace
