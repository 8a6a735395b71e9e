// The `high_gain` observer (synthesis/high_gain_observer.cpp), its discrete
// map evaluated by GiNaC at points: the gains alpha_j / epsilon^j, the
// observer's rate against f + g u + dPhi/dx^-1 L e written out by hand, the
// regularised inverse on and off the singular set of the zero-bias bearing,
// the pendulum's estimate converging from a wrong start within a stated
// bound with the peaking clamped to the region, the refusals, the same
// expressions from two parses, and the generated observer in the compiled
// loop with the law on its estimate.
#include "observer_loop.hpp"
#include "pendulum_angle/hg.hpp"
#include "pendulum_angle/hold.hpp"
#include "run_ctrlgen.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "synthesis/observer.hpp"
#include "synthesis/observer_methods.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace ctrlgen::test {
namespace {

using namespace GiNaC;

std::string read_text(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

const std::string kPendulum = std::string(CTRLGEN_SOURCE_DIR) + "/tests/textbook/observers/pendulum_angle.toml";

// The pendulum spec with its [[observer]] table replaced by `observer`.
Model pendulum_with(const std::string& observer, const std::string& replace = "", const std::string& by = "") {
    std::string text = read_text(kPendulum);
    text = text.substr(0, text.find("[[observer]]")) + observer;
    if (!replace.empty()) text.replace(text.find(replace), replace.size(), by);
    return parse_spec(text, "pendulum_angle.toml");
}

// amb_flux3 with a region and a high-gain observer of the gap.
Model bearing(const std::string& observer_keys) {
    std::string text = read_text(spec_path("amb_flux3.toml"));
    text = text.substr(0, text.find("[[controller]]"));
    text.replace(text.find("unit = \"m\"\ndoc  = \"rotor position q\""), 0, "range = [-0.00058, 0.00058]\n");
    text.replace(text.find("unit = \"m/s\""), 0, "range = [-0.5, 0.5]\n");
    text.replace(text.find("unit = \"Wb\""), 0, "range = [-0.001, 0.001]\n");
    text += "[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\nmeasurements = [\"y\"]\n" + observer_keys;
    return parse_spec(text, "amb_flux3_observed.toml");
}

// One update() of the observer as GiNaC computes it: the signals in order,
// then every state's next value. `memory`: the observer's states (estimates,
// then previous measurements); returns the new memory and the signals.
struct Update {
    std::vector<double> memory;
    std::map<std::string, double> signals;
    std::vector<double> estimate, innovation;
};
Update update(const Model& m, const Observer& o, const std::vector<double>& memory, const std::vector<double>& y,
              const std::vector<double>& u, double dt) {
    lst at = m.parameter_values();
    for (const LawParameter& p : o.parameters) at.append(p.symbol == p.value);
    for (size_t i = 0; i < o.states.size(); ++i) at.append(o.states[i].symbol == memory[i]);
    for (size_t i = 0; i < y.size(); ++i) at.append(o.measurement_symbols[i] == y[i]);
    for (size_t j = 0; j < u.size(); ++j) at.append(m.inputs[j].symbol == u[j]);
    at.append(o.dt == dt);
    Update out;
    for (const Signal& s : o.signals) {
        const double v = to_double(s.expr, at);
        out.signals[s.name] = v;
        at.append(s.symbol == v);
    }
    for (const ObserverState& s : o.states) out.memory.push_back(to_double(s.next, at));
    for (const ex& e : o.estimate) out.estimate.push_back(to_double(e, at));
    for (const ex& e : o.innovation) out.innovation.push_back(to_double(e, at));
    return out;
}

std::vector<double> initial_memory(const Observer& o) {
    std::vector<double> memory;
    for (const ObserverState& s : o.states) memory.push_back(s.initial);
    return memory;
}

TEST(HighGain, PendulumGainsAreAlphaOverEpsilonPowers) {
    const Model m = pendulum_with(read_text(kPendulum).substr(read_text(kPendulum).find("[[observer]]")));
    const Observer o = high_gain_observer(m, m.observers[0]);
    EXPECT_EQ(o.method, "high_gain");
    ASSERT_EQ(o.states.size(), 3u);  // theta_hat, omega_hat, angle_previous
    EXPECT_EQ(o.states[0].name, "theta_hat");
    EXPECT_EQ(o.states[2].name, "angle_previous");
    // Poles -1, -2: s^2 + 3 s + 2; epsilon 0.05: L = (3/0.05, 2/0.05^2) = (60, 800).
    const Update u = update(m, o, initial_memory(o), {0.0}, {0.0}, 1e-3);
    EXPECT_NEAR(u.signals.at("l_angle_1"), 60, 1e-9);
    EXPECT_NEAR(u.signals.at("l_angle_2"), 800, 1e-9);
    ASSERT_EQ(o.estimate_range.size(), 2u);
    EXPECT_EQ(o.estimate_range[1], (std::pair<double, double>(-8, 8)));
    EXPECT_TRUE(same_expression(o.estimate[0], o.states[0].next));  // the new estimate
}

// Phi = x for the pendulum: the stage-1 rate is f + g u + L (y_previous - theta^).
TEST(HighGain, PendulumRateIsTheModelPlusTheCorrection) {
    const Model m = pendulum_with(read_text(kPendulum).substr(read_text(kPendulum).find("[[observer]]")));
    const Observer o = high_gain_observer(m, m.observers[0]);
    const double th = 0.4, om = -1.5, yprev = 0.55, u = 0.3;
    const Update up = update(m, o, {th, om, yprev}, {0.6}, {u}, 1e-3);
    const double e = yprev - th;
    EXPECT_NEAR(up.signals.at("rate1_theta"), om + 60 * e, 1e-12);
    EXPECT_NEAR(up.signals.at("rate1_omega"), -9.81 * std::sin(th) - 0.2 * om + 10 * u + 800 * e, 1e-9);
    EXPECT_NEAR(up.memory[2], 0.6, 0);  // the new measurement is the next previous one
    // update() returns the new estimate, and the innovation at the prediction.
    EXPECT_EQ(up.estimate, std::vector<double>(up.memory.begin(), up.memory.begin() + 2));
    ASSERT_EQ(up.innovation.size(), 1u);
    EXPECT_NEAR(up.innovation[0], 0.6 - up.signals.at("predicted_theta"), 1e-15);
}

// Closed form for amb_flux3 from the gap: dPhi/dx = diag(1, 1, 2|x3|/kappa),
// its inverse diag(1, 1, kappa/(2|x3|)), regularised to kappa|x3|/(2(x3^2 + delta^2)).
TEST(HighGain, BearingInverseIsRegularisedOnlyWhereItDivides) {
    const Model m = bearing("poles = [-1, -2, -3]\nepsilon = 0.01\nregularization = 1e-6\n");
    const Observer o = high_gain_observer(m, m.observers[0]);
    const double kappa = 2.5 * 1.25e-6 * 0.0014, N = 108;
    const double l1 = 6 / 0.01, l2 = 11 / 1e-4, l3 = 6 / 1e-6;
    auto correction = [&](double x3, size_t state) {
        const std::vector<double> memory{1e-4, 0.01, x3, 2e-4};  // y_previous = 2e-4: innovation 1e-4
        const Update up = update(m, o, memory, {2e-4}, {1.0}, 5e-5);
        const char* names[] = {"rate1_x1", "rate1_x2", "rate1_x3"};
        const double model_rate[] = {0.01, x3 * std::abs(x3) / kappa, 1.0 / N};
        return up.signals.at(names[state]) - model_rate[state];
    };
    const double e = 1e-4;
    // The rows the measurement sees directly are not faded, on or off the set.
    EXPECT_NEAR(correction(0.0, 0), l1 * e, 1e-12 * l1 * e);
    EXPECT_NEAR(correction(0.0, 1), l2 * e, 1e-9 * l2 * e);
    // On the set the flux is not corrected: exactly the model's rate with the known voltage.
    EXPECT_EQ(correction(0.0, 2), 0.0);
    // Off it the exact inverse within (delta/x3)^2 = 4e-6.
    const double x3 = 5e-4, exact = kappa / (2 * x3) * l3 * e;
    EXPECT_NEAR(correction(x3, 2), exact, 5e-6 * exact);
    // Bounded near it: at most kappa l3 e / (4 delta).
    EXPECT_LE(std::abs(correction(1e-6, 2)), kappa * l3 * e / (4 * 1e-6) * (1 + 1e-9));
}

// The true pendulum (RK4, 10 substeps a period, the torque held over each
// period) and the observer from a wrong start: theta 1 rad, omega 0 against
// the estimate's (0, 0). The error poles are -20 and -40 rad/s: after 1 s the
// initial error has decayed by e^-20, and what is left is the discretisation
// (Heun, 1 ms) of a 3 rad/s motion: bounded by 1e-5 rad and 5e-5 rad/s.
// Without the region the estimate of omega peaks to about L_2 e0 / (4 * 20)
// = 10 rad/s (the error e2 = L_2 e0 (e^-20t - e^-40t) / 20 at t = ln 2 / 20)
// while the true |omega| stays below 3.1; the region [-8, 8] clamps it.
struct PendulumRun {
    double peak_omega_hat = 0, theta_error = 0, omega_error = 0;
};
PendulumRun run_pendulum(const Model& m, const Observer& o) {
    const double dt = 1e-3, g0 = 9.81, l = 1.0, k = 0.02, mass = 0.1;
    auto rate = [&](double th, double om, double u, double& dth, double& dom) {
        dth = om;
        dom = -(g0 / l) * std::sin(th) - k / mass * om + u / (mass * l * l);
    };
    double th = 1.0, om = 0.0;
    std::vector<double> memory = initial_memory(o);
    PendulumRun r;
    for (int step = 0; step < 2000; ++step) {
        const double u = 0.1 * std::sin(2 * step * dt);
        const double h = dt / 10;
        for (int s = 0; s < 10; ++s) {
            double a1, b1, a2, b2, a3, b3, a4, b4;
            rate(th, om, u, a1, b1);
            rate(th + h / 2 * a1, om + h / 2 * b1, u, a2, b2);
            rate(th + h / 2 * a2, om + h / 2 * b2, u, a3, b3);
            rate(th + h * a3, om + h * b3, u, a4, b4);
            th += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
            om += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
        }
        memory = update(m, o, memory, {th}, {u}, dt).memory;
        r.peak_omega_hat = std::max(r.peak_omega_hat, std::abs(memory[1]));
        if (step >= 1000) {
            r.theta_error = std::max(r.theta_error, std::abs(memory[0] - th));
            r.omega_error = std::max(r.omega_error, std::abs(memory[1] - om));
        }
    }
    return r;
}

TEST(HighGain, PendulumEstimateConvergesFromAWrongStartWithThePeakingClamped) {
    const Model m = pendulum_with(read_text(kPendulum).substr(read_text(kPendulum).find("[[observer]]")));
    const PendulumRun clamped = run_pendulum(m, high_gain_observer(m, m.observers[0]));
    EXPECT_LT(clamped.theta_error, 1e-5);  // 1.9e-6 measured
    EXPECT_LT(clamped.omega_error, 5e-5);  // 9.5e-6 measured
    EXPECT_LE(clamped.peak_omega_hat, 8.0);
    EXPECT_GE(clamped.peak_omega_hat, 7.99);  // it did reach the bound: the clamp acted
    const Model wide = pendulum_with(read_text(kPendulum).substr(read_text(kPendulum).find("[[observer]]")),
                                     "range = [-8.0, 8.0]", "range = [-1000.0, 1000.0]");
    const PendulumRun peaking = run_pendulum(wide, high_gain_observer(wide, wide.observers[0]));
    EXPECT_GT(peaking.peak_omega_hat, 9.0);
    EXPECT_LT(peaking.theta_error, 1e-5);
}

TEST(HighGain, AlphaGivesTheSameObserverAsItsPoles) {
    const Model by_poles = pendulum_with("[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\nmeasurements = [\"angle\"]\npoles = [[-1, -2]]\nepsilon = 0.05\n");
    const Model by_alpha = pendulum_with("[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\nmeasurements = [\"angle\"]\nalpha = [3, 2]\nepsilon = 0.05\n");
    const Observer a = high_gain_observer(by_poles, by_poles.observers[0]);
    const Observer b = high_gain_observer(by_alpha, by_alpha.observers[0]);
    const std::vector<double> memory{0.2, -0.3, 0.25};
    const Update ua = update(by_poles, a, memory, {0.3}, {0.1}, 1e-3), ub = update(by_alpha, b, memory, {0.3}, {0.1}, 1e-3);
    for (size_t i = 0; i < ua.memory.size(); ++i) EXPECT_NEAR(ua.memory[i], ub.memory[i], 1e-12);
}

void expect_refused(const Model& m, const std::string& what) {
    try {
        high_gain_observer(m, m.observers[0]);
        ADD_FAILURE() << "not refused: " << what;
    } catch (const SpecError& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        EXPECT_EQ(std::string(e.what()).rfind("pendulum_angle.toml:", 0) == 0 || std::string(e.what()).rfind("amb_flux3_observed.toml:", 0) == 0, true)
            << e.what();
    }
}

TEST(HighGain, Refusals) {
    const std::string table = "[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\nmeasurements = [\"angle\"]\n";
    expect_refused(pendulum_with(table + "poles = [-1, -2]\nepsilon = 0.05\n", "range = [-8.0, 8.0]\n", ""),
                   "high_gain saturates its estimates to the model's region against peaking: give [[state]] `omega` a range");
    expect_refused(pendulum_with(table + "poles = [-1, -2]\nepsilon = 0\n"), "must be > 0");
    expect_refused(pendulum_with(table + "poles = [-1, -2]\n"), "missing key `epsilon`");
    expect_refused(pendulum_with(table + "poles = [-1, -2, -3]\nepsilon = 0.1\n"), "observability index 2");
    expect_refused(pendulum_with(table + "alpha = [-3, 2]\nepsilon = 0.1\n"), "Hurwitz");
    expect_refused(pendulum_with(table + "epsilon = 0.1\n"), "give one of `poles`");
    expect_refused(pendulum_with(table + "poles = [-1, -2]\nepsilon = 0.1\nregularization = 1e-3\n"), "nothing to regularise");
    expect_refused(pendulum_with(table + "poles = [-1, -2]\nepsilon = 0.1\ngain = 3\n"), "gain");
    expect_refused(bearing("poles = [-1, -2, -3]\nepsilon = 0.01\n"), "dPhi/dx is singular where");
    expect_refused(bearing("poles = [-1, -2, -3]\nepsilon = 1e-120\nregularization = 1e-6\n"), "the gain L_3 = alpha_3 / epsilon^3 of `y` is");
    expect_refused(bearing("poles = [-1, -2, -3]\nepsilon = 0.01\nregularization = 1e-170\n"), "its square");
    // A second sensor of the angle adds nothing: refused at `measurements`.
    expect_refused(pendulum_with("[[output]]\nname = \"twice\"\nexpr = \"2*theta\"\n" + table.substr(0, table.find("measurements")) +
                                 "measurements = [\"angle\", \"twice\"]\npoles = [[-1, -2], []]\nepsilon = 0.1\n"),
                   "`twice` adds nothing the measurements before it do not show (observability index 0)");
    // The velocity alone does not see the angle's offset: not observable.
    expect_refused(pendulum_with("[[output]]\nname = \"speed\"\nexpr = \"omega\"\n[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\n"
                                 "measurements = [\"speed\"]\npoles = [-1, -2]\nepsilon = 0.1\n",
                                 "-(g0/l)*sin(theta)", "-(g0/l)*0"),
                   "not observable");
}

// Two parses (other symbol serial numbers, other term orders) give the same
// canonical text of every signal and next value.
TEST(HighGain, SameExpressionsFromTwoParses) {
    auto texts = [] {
        const Model m = bearing("poles = [-1, -2, -3]\nepsilon = 0.01\nregularization = 1e-6\n");
        const Observer o = high_gain_observer(m, m.observers[0]);
        std::vector<std::string> t;
        for (const Signal& s : o.signals) t.push_back(s.name + " = " + to_text(s.expr));
        for (const ObserverState& s : o.states) t.push_back(s.name + "' = " + to_text(s.next));
        return t;
    };
    const std::vector<std::string> first = texts();
    EXPECT_EQ(first, texts());
}

// x1' = x2 + x1^2, x2' = u, y = x1: Phi = (x1, x2 + x1^2), dPhi/dx = [[1, 0],
// [2 x1, 1]], its inverse [[1, 0], [-2 x1, 1]]: the correction of x2 is
// (L_2 - 2 x1 L_1) e.
TEST(HighGain, InverseOfATriangularJacobian) {
    const Model m = parse_spec(R"spec(
name = "square_chain"
[[state]]
name = "x1"
rate = "x2 + x1^2"
range = [-2, 2]
[[state]]
name = "x2"
rate = "u"
range = [-10, 10]
[[input]]
name = "u"
[[output]]
name = "y"
expr = "x1"
[[observer]]
name = "hg"
method = "high_gain"
measurements = ["y"]
poles = [-2, -3]
epsilon = 0.1
)spec", "square_chain.toml");
    const Observer o = high_gain_observer(m, m.observers[0]);
    const double x1 = 0.7, x2 = -0.4, u = 1.5, e = 0.05, l1 = 5 / 0.1, l2 = 6 / 0.01;
    const Update up = update(m, o, {x1, x2, x1 + e}, {x1}, {u}, 1e-3);
    EXPECT_NEAR(up.signals.at("rate1_x1"), x2 + x1 * x1 + l1 * e, 1e-12);
    EXPECT_NEAR(up.signals.at("rate1_x2"), u + (l2 - 2 * x1 * l1) * e, 1e-10);
    // Heun's step by hand: the predictor and the second stage (innovation 0 there: y = x1).
    const double dt = 1e-3;
    const double k1a = x2 + x1 * x1 + l1 * e, k1b = u + (l2 - 2 * x1 * l1) * e;
    const double pa = x1 + dt * k1a, pb = x2 + dt * k1b, e2 = x1 - pa;
    const double k2a = pb + pa * pa + l1 * e2, k2b = u + (l2 - 2 * pa * l1) * e2;
    EXPECT_NEAR(up.memory[0], x1 + dt / 2 * (k1a + k2a), 1e-14);
    EXPECT_NEAR(up.memory[1], x2 + dt / 2 * (k1b + k2b), 1e-12);
}

// Two measurements, one chain each: L block diagonal, the gains per chain.
TEST(HighGain, TwoMeasurementsGiveOneChainEach) {
    const Model m = parse_spec(R"spec(
name = "two_chains"
[[state]]
name = "x1"
rate = "x2"
range = [-1, 1]
[[state]]
name = "x2"
rate = "u1 + x3^2"
range = [-1, 1]
[[state]]
name = "x3"
rate = "x4"
range = [-1, 1]
[[state]]
name = "x4"
rate = "u2 - sin(x1)"
range = [-1, 1]
[[input]]
name = "u1"
[[input]]
name = "u2"
[[output]]
name = "ya"
expr = "x1"
[[output]]
name = "yb"
expr = "x3"
[[observer]]
name = "hg"
method = "high_gain"
measurements = ["ya", "yb"]
poles = [[-1, -2], [-3, -4]]
epsilon = 0.5
)spec", "two_chains.toml");
    const Observer o = high_gain_observer(m, m.observers[0]);
    std::map<std::string, double> alpha;
    for (const LawParameter& p : o.parameters) alpha[p.name] = p.value;
    EXPECT_NEAR(alpha.at("alpha_ya_1"), 3, 1e-12);
    EXPECT_NEAR(alpha.at("alpha_ya_2"), 2, 1e-12);
    EXPECT_NEAR(alpha.at("alpha_yb_1"), 7, 1e-12);
    EXPECT_NEAR(alpha.at("alpha_yb_2"), 12, 1e-12);
    const double ea = 0.1, eb = -0.2;
    const Update up = update(m, o, {0.1, 0.2, 0.3, 0.4, 0.1 + ea, 0.3 + eb}, {0.0, 0.0}, {0.5, -0.5}, 1e-3);
    EXPECT_NEAR(up.signals.at("rate1_x1"), 0.2 + 3 / 0.5 * ea, 1e-12);
    EXPECT_NEAR(up.signals.at("rate1_x2"), 0.5 + 0.09 + 2 / 0.25 * ea, 1e-12);
    EXPECT_NEAR(up.signals.at("rate1_x3"), 0.4 + 7 / 0.5 * eb, 1e-12);
    EXPECT_NEAR(up.signals.at("rate1_x4"), -0.5 - std::sin(0.1) + 12 / 0.25 * eb, 1e-12);
}

// The generated observer against GiNaC's map: one update of hg.hpp in double
// from the same memory and measurement gives the same next memory.
TEST(HighGain, GeneratedUpdateIsTheObserversMap) {
    const Model m = parse_spec(read_text(kPendulum), "pendulum_angle.toml");
    const Observer o = high_gain_observer(m, m.observers[0]);
    const std::vector<double> memory{0.4, -1.5, 0.55};
    const Update expected = update(m, o, memory, {0.6}, {0.3}, 1e-3);
    pendulum_angle::hg::Memory<double> mem{};
    mem.theta_hat = memory[0], mem.omega_hat = memory[1], mem.angle_previous = memory[2];
    ctrlgen::Vector<double, 1> y;
    y[0] = 0.6;
    pendulum_angle::InputVector<double> u;
    u[0] = 0.3;
    const auto out = pendulum_angle::hg::update(pendulum_angle::Params<double>{}, pendulum_angle::hg::Gains<double>{}, y, u, mem, 1e-3);
    EXPECT_TRUE(close(mem.theta_hat, expected.memory[0], 1e-14));
    EXPECT_TRUE(close(mem.omega_hat, expected.memory[1], 1e-13));
    EXPECT_EQ(mem.angle_previous, 0.6);
    EXPECT_EQ(out.x[0], mem.theta_hat);
    EXPECT_TRUE(close(out.innovation[0], expected.innovation[0], 1e-12));
}

// The loop the firmware runs: the angle sensor only (1e-4 rad rms noise),
// 1 kHz, one sample of delay, the generated hg then `hold` (poles -3, -4)
// on its estimate, from theta = 0.5 rad at rest with the estimate at 0: the
// pendulum settles into |theta| <= 2e-3 rad within 1.2 times the law on the
// true state (2.290 s; the loop 2.293 s), the estimates are within 3e-4 rad
// and 3e-3 rad/s after 1 s (6.9e-5 and 7.5e-4 measured, the sensor's noise
// filtered), and the estimate never leaves the region in the peaking, in
// double and in float.
template <typename Scalar>
observer_loop::Trace pendulum_loop(double noise, bool through_the_observer) {
    using namespace pendulum_angle;
    hold::Loop<Scalar> loop{};
    const Params<Scalar> p{};
    const hold::Gains<Scalar> c{};
    const hg::Gains<Scalar> oc{};
    StateVector<double> start{};
    start[0] = 0.5;
    StateVector<double> truth{};
    const auto rate = [](const StateVector<double>& x, const InputVector<double>& u) {
        return pendulum_angle::rate(Params<double>{}, x, u, DisturbanceVector<double>{});
    };
    return observer_loop::run<StateVector<double>, InputVector<double>>(
        start, 1e-3, 5.0, 10, 1, noise, 3, rate,
        [&](const StateVector<double>& x) {
            truth = x;
            ctrlgen::Vector<double, 1> y;
            y[0] = x[0];
            return y;
        },
        [&](const ctrlgen::Vector<double, 1>& y) {
            StateVector<double> estimate;
            InputVector<double> u;
            if (through_the_observer) {
                ctrlgen::Vector<Scalar, 1> ys;
                ys[0] = static_cast<Scalar>(y[0]);
                const auto out = hold::step(p, c, oc, ys, loop, static_cast<Scalar>(1e-3));
                for (int i = 0; i < 2; ++i) estimate[i] = static_cast<double>(loop.estimate[i]);
                u[0] = static_cast<double>(out.u[0]);
            } else {
                StateVector<Scalar> xs;
                for (int i = 0; i < 2; ++i) xs[i] = static_cast<Scalar>(truth[i]);
                u[0] = static_cast<double>(hold::control(p, c, xs).u[0]);
                estimate = truth;
            }
            return std::pair<InputVector<double>, StateVector<double>>{u, estimate};
        });
}

template <typename Scalar>
void expect_pendulum_loop_settles() {
    const observer_loop::Trace state = pendulum_loop<Scalar>(0.0, false);
    const observer_loop::Trace loop = pendulum_loop<Scalar>(1e-4, true);
    ASSERT_TRUE(loop.finite);
    const double state_settling = observer_loop::settling_time(state, 0, 2e-3);
    const double loop_settling = observer_loop::settling_time(loop, 0, 2e-3);
    EXPECT_GT(state_settling, 0.0);
    EXPECT_GT(loop_settling, 0.0);
    EXPECT_LE(loop_settling, 1.2 * state_settling) << "state feedback " << state_settling << " s, loop " << loop_settling << " s";
    EXPECT_LT(observer_loop::estimate_error(loop, 0, 1.0), 3e-4);  // 6.9e-5 measured
    EXPECT_LT(observer_loop::estimate_error(loop, 1, 1.0), 3e-3);  // 7.5e-4 measured
    double peak = 0;
    for (const auto& e : loop.estimate) peak = std::max(peak, std::abs(e[1]));
    EXPECT_LE(peak, 8.0);
}

TEST(HighGain, CompiledLoopSettlesOnTheEstimateInDouble) { expect_pendulum_loop_settles<double>(); }
TEST(HighGain, CompiledLoopSettlesOnTheEstimateInFloat) { expect_pendulum_loop_settles<float>(); }

// Every file of the pendulum and of the bearing's high-gain observer (the
// regularised inverse) the same bytes from four processes, each with its own
// addresses and so its own GiNaC term order.
TEST(HighGain, FourProcessesWriteTheSameBytes) {
    ScratchDir scratch;
    std::string bearing_text = read_text(spec_path("amb_flux3.toml"));
    bearing_text = bearing_text.substr(0, bearing_text.find("[[controller]]"));
    bearing_text.replace(bearing_text.find("unit = \"m\"\ndoc  = \"rotor position q\""), 0, "range = [-0.00058, 0.00058]\n");
    bearing_text.replace(bearing_text.find("unit = \"m/s\""), 0, "range = [-0.5, 0.5]\n");
    bearing_text.replace(bearing_text.find("unit = \"Wb\""), 0, "range = [-0.001, 0.001]\n");
    bearing_text += "[[observer]]\nname = \"hg\"\nmethod = \"high_gain\"\nmeasurements = [\"y\"]\npoles = [-1, -2, -3]\n"
                    "epsilon = 0.01\nregularization = 1e-6\n";
    const std::string bearing = scratch.write("amb_flux3.toml", bearing_text);
    std::vector<std::string> first;
    for (int run = 0; run < 4; ++run) {
        const std::string out = scratch.file("out" + std::to_string(run));
        const RunResult r = run_ctrlgen({"generate", kPendulum, bearing, "-o", out});
        ASSERT_EQ(r.exit_code, 0) << r.err;
        std::vector<std::string> files;
        for (const std::string& f : {"pendulum_angle/hg.hpp", "pendulum_angle/hold.hpp", "pendulum_angle/derivation.md",
                                     "amb_flux3/hg.hpp", "amb_flux3/derivation.md"})
            files.push_back(file_bytes(out + "/" + f));
        EXPECT_FALSE(files[3].empty());
        if (run == 0) first = files;
        else EXPECT_EQ(files, first) << "run " << run;
    }
}

// generate: a state without a range is an error at the observer's table, exit 1.
TEST(HighGain, GenerateRefusesAStateWithoutRange) {
    ScratchDir scratch;
    std::string text = read_text(kPendulum);
    text.replace(text.find("range = [-8.0, 8.0]\n"), std::string("range = [-8.0, 8.0]\n").size(), "");
    const std::string spec = scratch.write("pendulum_angle.toml", text);
    const RunResult r = run_ctrlgen({"generate", spec, "-o", scratch.file("out")});
    EXPECT_EQ(r.exit_code, 1);
    const size_t line = text.find("[[observer]]");
    const int observer_line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(line), '\n'));
    EXPECT_NE(r.err.find(spec + ":" + std::to_string(observer_line) + ": "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("give [[state]] `omega` a range"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ctrlgen::test
