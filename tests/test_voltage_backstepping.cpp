// Liu and He's output feedback (Theorem 1) as ctrlgen generates it for
// amb_voltage1, checked in closed loop with the generated plant:
//   - the generated law and controller rates equal GiNaC's evaluation of the
//     Law at random points (double and float);
//   - the allocation delivers f*, keeps both currents at or above the bias,
//     is continuous across its switching surface and is the least copper
//     loss (against a search over the idle coil's current); the paper's own
//     surface f* = 0 makes the currents jump and is rejected;
//   - the law equals (30) with w_i, v_i of Theorem 1 (with the bias current
//     in their denominators, see docs/paper-errata.md);
//   - dV/dt, by the chain rule through the generated law and plant, equals
//     the closed form after (31), -|zeta - P_bar b_c f_e + b_c w/2|^2 -
//     (c1 + R) e1^2 - (c2 + R) e2^2, and is <= 0, at 10^4 states in both
//     switching regions;
//   - V never increases along closed-loop trajectories, also where the
//     allocation switches;
//   - from displacements up to 0.9 X0 either way the rotor converges.
#include "amb_voltage1/backstepping.hpp"
#include "amb_voltage1/model.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "synthesis/linear_controller.hpp"
#include "synthesis/methods.hpp"
#include "voltage_scenario.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <set>
#include <sstream>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::compiled;

namespace {

namespace plant = amb_voltage1;
namespace law = amb_voltage1::backstepping;

const Compiled& spec() { return compiled("amb_voltage1.toml"); }

const Law& backstepping() {
    for (const Law& l : spec().laws)
        if (l.name == "backstepping") return l;
    throw std::runtime_error("no controller backstepping");
}

const realsymbol& state_symbol(const std::string& name) {
    for (const State& s : spec().model.states)
        if (s.name == name) return s.symbol;
    throw std::runtime_error("no state " + name);
}

// Theorem 1's constants from the spec's K(s) with the library's Lyapunov solver.
const RotorLoop& paper_loop() {
    static const RotorLoop loop = [] {
    const Model& model = spec().model;
    const ControllerKeys keys(model, model.controllers.at(0), {"loops", "c", "switching"});
    const Value& loop = keys.get("loops")->items.at(0);
    const plant::Params<double> p{};
    return rotor_loop(keys, loop, read_linear_controller(keys, *loop.find("K"), "K"), p.M);
    }();
    return loop;
}
// K(s) as the law realises it (its states scaled to the rotor's).
const LinearController& K() { return paper_loop().loops.at(0).K; }

// A random plant state and controller memory: positions within 0.9 X0,
// currents from just above zero to 1 A above the bias, the filter states
// such that f* spans +-20 N (both switching regions).
struct RandomState {
    std::mt19937 random{5};
    double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); }
    std::pair<plant::StateVector<double>, law::Memory<double>> operator()() {
        const plant::Params<double> p{};
        plant::StateVector<double> x{{uniform(-0.9, 0.9) * p.X0, uniform(-0.05, 0.05), uniform(-0.9, 10) * p.eps, uniform(-0.9, 10) * p.eps}};
        law::Memory<double> m{};
        m.xk1 = uniform(-10, 10) / std::abs(K().c(0));
        m.xk2 = uniform(-10, 10) / std::abs(K().c(1));
        return {x, m};
    }
};

// Model parameters, the plant's states, the law's states and gains: what the
// Law's certificate reads.
lst certificate_point(const plant::StateVector<double>& x, const law::Memory<double>& m) {
    const Law& l = backstepping();
    lst at = spec().model.parameter_values();
    const char* names[] = {"x1", "x2", "xi1", "xi2"};
    for (int i = 0; i < 4; ++i) at.append(state_symbol(names[i]) == x[i]);
    at.append(l.states[0].symbol == m.xk1);
    at.append(l.states[1].symbol == m.xk2);
    for (const LawParameter& q : l.parameters) at.append(q.symbol == q.value);
    return at;
}

// Model parameters, measurements, law states and gains: what the law reads.
lst law_point(const plant::StateVector<double>& x, const law::Memory<double>& m) {
    const Law& l = backstepping();
    const plant::Params<double> p{};
    const auto y = law::measure(p, x);
    lst at = spec().model.parameter_values();
    for (size_t i = 0; i < l.measurements.size(); ++i) at.append(l.measurements[i].symbol == y[static_cast<int>(i)]);
    at.append(l.states[0].symbol == m.xk1);
    at.append(l.states[1].symbol == m.xk2);
    for (const LawParameter& q : l.parameters) at.append(q.symbol == q.value);
    return at;
}

TEST(VoltageBackstepping, GeneratedLawIsTheDerivation) {
    const Law& l = backstepping();
    const plant::Params<double> p{};
    const law::Gains<double> c{};
    RandomState draw;
    int compared = 0;
    auto signal = [&](const LawValue& value, const std::string& name) {
        for (size_t k = 0; k < l.signals.size(); ++k)
            if (l.signals[k].name == name) return value.signals[k];
        ADD_FAILURE() << "no signal " << name;
        return 0.0;
    };
    for (int k = 0; k < 1000; ++k) {
        const auto [x, m] = draw();
        const LawValue want = evaluate(l, law_point(x, m));
        const auto y = law::measure(p, x);
        const auto out = law::evaluate(p, c, y, m);
        ASSERT_EQ(static_cast<size_t>(out.mode), want.mode);
        for (int j = 0; j < 2; ++j) EXPECT_TRUE(close(out.u[j], want.outputs[static_cast<size_t>(j)], 1e-9)) << "u" << j + 1 << " at " << k;
        EXPECT_TRUE(close(out.f_star, signal(want, "f_star"), 1e-12));
        EXPECT_TRUE(close(out.xi_star_u1, signal(want, "xi_star_u1"), 1e-9, 1e-3));
        EXPECT_TRUE(close(out.xi_star_u2, signal(want, "xi_star_u2"), 1e-9, 1e-3));
        EXPECT_TRUE(close(out.root, signal(want, "root"), 1e-9, 1e-3));
        // The pair's root is the active coil's xi* + bias; the idle coil's xi* is 0.
        EXPECT_TRUE(close(out.root, std::max(out.xi_star_u1, out.xi_star_u2) + p.eps, 1e-12, 1e-12));
        EXPECT_EQ(std::min(out.xi_star_u1, out.xi_star_u2), 0.0);
        const auto rates = law::controller_rates(p, c, y, out.u, law::ControllerStateVector<double>{{m.xk1, m.xk2}});
        for (int i = 0; i < 2; ++i) EXPECT_TRUE(close(rates[i], want.state_rates[static_cast<size_t>(i)], 1e-12, 1e-12));
        // Float: the same law to float's precision, relative to the size of the voltages.
        const plant::Params<float> pf{};
        const law::Gains<float> cf{};
        law::Memory<float> mf{};
        mf.xk1 = static_cast<float>(m.xk1), mf.xk2 = static_cast<float>(m.xk2);
        const auto yf = law::measure(pf, plant::StateVector<float>{{static_cast<float>(x[0]), static_cast<float>(x[1]),
                                                                  static_cast<float>(x[2]), static_cast<float>(x[3])}});
        const auto outf = law::evaluate(pf, cf, yf, mf);
        if (static_cast<size_t>(outf.mode) == want.mode)
            for (int j = 0; j < 2; ++j) EXPECT_TRUE(close(outf.u[j], want.outputs[static_cast<size_t>(j)], 2e-3, 10.0)) << "float u" << j + 1;
        ++compared;
    }
    EXPECT_EQ(compared, 1000);
}

TEST(VoltageBackstepping, AllocationDeliversTheForceWithTheLeastLossContinuously) {
    const plant::Params<double> p{};
    const law::Gains<double> c{};
    RandomState draw;
    const double bias_force = p.k * p.eps * p.eps / (p.X0 * p.X0);  // one coil at the bias, centred
    int plus = 0, minus = 0;
    for (int k = 0; k < 2000; ++k) {
        auto [x, m] = draw();
        const auto out = law::evaluate(p, c, law::measure(p, x), m);
        const double a = out.xi_star_u1, b = out.xi_star_u2;
        // One coil at the bias, the other at or above it.
        EXPECT_GE(a, 0);
        EXPECT_GE(b, 0);
        EXPECT_EQ(std::min(a, b), 0);
        (out.s > 0 ? plus : minus)++;
        // The model's force at the desired currents is f*.
        const auto force = plant::outputs(p, plant::StateVector<double>{{x[0], 0, a, b}})[plant::output::f];
        EXPECT_TRUE(close(force, out.f_star, 1e-9, bias_force)) << "at " << k;
        // No current pair with both currents at or above the bias delivers f*
        // with less sum of xi^2: raise the idle coil and solve for the other.
        const double L1 = 2 * p.k / (p.X0 - x[0]), L2 = 2 * p.k / (p.X0 + x[0]);
        for (double idle = 1e-4; idle < 1; idle *= 1.5) {
            double xi1, xi2;
            if (out.s > 0) {
                xi2 = idle;
                xi1 = std::sqrt(4 * p.k * out.f_star + L2 * L2 * (xi2 + p.eps) * (xi2 + p.eps)) / L1 - p.eps;
            } else {
                xi1 = idle;
                xi2 = std::sqrt(-4 * p.k * out.f_star + L1 * L1 * (xi1 + p.eps) * (xi1 + p.eps)) / L2 - p.eps;
            }
            EXPECT_GT(xi1 * xi1 + xi2 * xi2, a * a + b * b);
        }
    }
    EXPECT_GT(plus, 500);
    EXPECT_GT(minus, 500);
    // Continuity: on either side of the surface, both currents tend to the bias.
    for (double y0 : {-0.4e-3, -0.1e-3, 0.0, 0.2e-3, 0.4e-3}) {
        const double L1 = 2 * p.k / (p.X0 - y0), L2 = 2 * p.k / (p.X0 + y0);
        const double surface = p.eps * p.eps * (L1 * L1 - L2 * L2) / (4 * p.k);  // f* with both coils at the bias
        for (double side : {-1.0, 1.0}) {
            law::Memory<double> m{};
            m.xk1 = (surface + side * 1e-9 * bias_force) / K().c(0);
            const auto out = law::evaluate(p, c, law::measure(p, plant::StateVector<double>{{y0, 0, 0, 0}}), m);
            EXPECT_EQ(out.s > 0, side > 0);
            EXPECT_LT(std::abs(out.xi_star_u1) + std::abs(out.xi_star_u2), 1e-6 * p.eps) << "y = " << y0;
        }
        // The paper's surface f* = 0 instead: (23) just above it asks coil 1
        // for L2 eps / L1 - eps, below the bias where y > 0, and (24) just
        // below it asks coil 2 for L1 eps / L2 - eps: a jump unless y = 0.
        const double paper_plus = L2 * p.eps / L1 - p.eps, paper_minus = L1 * p.eps / L2 - p.eps;
        if (y0 != 0) EXPECT_GT(std::abs(paper_plus) + std::abs(paper_minus), 0.1 * p.eps * std::abs(y0) / p.X0);
    }
}

// A key the spec gets wrong is named with its line: an unknown parameter in
// `design`, a K(s) that is not strictly proper (Lemma 1).
TEST(VoltageBackstepping, BadKeysAreNamed) {
    std::ifstream in(ctrlgen::test::spec_path("amb_voltage1.toml"));
    std::stringstream text;
    text << in.rdbuf();
    const std::string original = text.str();
    auto rejected = [&](const std::string& from, const std::string& to) {
        std::string s = original;
        s.replace(s.find(from), from.size(), to);
        const Model model = parse_spec(s, "bad.toml");
        try {
            synthesise(model, model.controllers.at(0));
        } catch (const SpecError& e) {
            return std::string(e.what());
        }
        return std::string("accepted");
    };
    const std::string anchor = "method = \"output_feedback_backstepping\"\n";
    const std::string design = rejected(anchor, anchor + "design = { omega = 600 }\n");
    EXPECT_NE(design.find("bad.toml:"), std::string::npos) << design;
    EXPECT_NE(design.find("unknown parameter `omega`"), std::string::npos) << design;
    const std::string proper = rejected("numerator = [-4.312e7, -1.078e9]", "numerator = [1, -4.312e7, -1.078e9]");
    EXPECT_NE(proper.find("not strictly proper"), std::string::npos) << proper;
    EXPECT_NE(proper.find("Lemma 1"), std::string::npos) << proper;
}

TEST(VoltageBackstepping, ThePapersSwitchingSurfaceIsRejected) {
    std::ifstream in(ctrlgen::test::spec_path("amb_voltage1.toml"));
    std::stringstream text;
    text << in.rdbuf();
    std::string s = text.str();
    const std::string anchor = "method = \"output_feedback_backstepping\"\n";
    s.replace(s.find(anchor), anchor.size(), anchor + "switching = \"zero_force\"\n");
    const Model model = parse_spec(s, "paper.toml");
    try {
        synthesise(model, model.controllers.at(0));
        FAIL() << "the paper's surface was accepted";
    } catch (const SpecError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("paper.toml:"), std::string::npos) << what;
        EXPECT_NE(what.find("key `switching`"), std::string::npos) << what;
        EXPECT_NE(what.find("jump"), std::string::npos) << what;
    }
}

// (30) and the closed form after (31), written out from the paper with w_i,
// v_i as derived (bias currents in their denominators), the bias-force surface.
struct Paper {
    double u1, u2, V_rate;
};
Paper paper_law(const plant::StateVector<double>& x, const law::Memory<double>& m, const RotorLoop& loop) {
    const plant::Params<double> p{};
    const law::Gains<double> c{};
    const double x1 = x[0], x2 = x[1], xi1 = x[2], xi2 = x[3], eps = p.eps, k = p.k, M = p.M, R = p.R;
    const double L1 = 2 * k / (p.X0 - x1), L2 = 2 * k / (p.X0 + x1);
    Eigen::Vector2d xk(m.xk1, m.xk2);
    const double f_star = K().c.dot(xk);
    const double f_star_rate = K().c.dot(K().A * xk + K().b * x1);
    const double s = f_star - eps * eps * (L1 * L1 - L2 * L2) / (4 * k);
    double xs1 = 0, xs2 = 0, w1 = 0, w2 = 0, v1 = 0, v2 = 0;
    if (s > 0) {
        const double bar = std::sqrt(4 * k * f_star + L2 * L2 * eps * eps) / L1;
        xs1 = bar - eps;
        w1 = -M / (2 * k) * (L1 * L1 * bar + eps * eps * L2 * L2 * L2 / (L1 * bar));
        v1 = 2 * k * f_star_rate / (L1 * bar);
    } else {
        const double bar = std::sqrt(-4 * k * f_star + L1 * L1 * eps * eps) / L2;
        xs2 = bar - eps;
        w2 = M / (2 * k) * (L2 * L2 * bar + eps * eps * L1 * L1 * L1 / (L2 * bar));
        v2 = -2 * k * f_star_rate / (L2 * bar);
    }
    const double e1 = xi1 - xs1, e2 = xi2 - xs2;
    const double sum1 = xi1 + xs1 + 2 * eps, sum2 = xi2 + xs2 + 2 * eps;  // xibar_i + xibar_i*
    const double f_e = (L1 * L1 * sum1 * e1 - L2 * L2 * sum2 * e2) / (4 * k);
    const double w = w1 * e1 + w2 * e2;
    Paper out;
    out.u1 = R * xs1 - loop.lambda / (4 * k) * L1 * L1 * sum1 * f_e + v1 + loop.kappa * w1 * f_e - w1 * w1 * e1 / (4 * M * M) - c.c_u1 * e1;
    out.u2 = R * xs2 + loop.lambda / (4 * k) * L2 * L2 * sum2 * f_e + v2 + loop.kappa * w2 * f_e - w2 * w2 * e2 / (4 * M * M) - c.c_u2 * e2;
    Eigen::VectorXd zeta(4);
    zeta << x1, x2, m.xk1, m.xk2;
    const Eigen::VectorXd square = zeta - loop.P_bar * loop.bc * f_e + 0.5 * loop.bc * w;
    out.V_rate = -square.squaredNorm() - (c.c_u1 + R) * e1 * e1 - (c.c_u2 + R) * e2 * e2;
    return out;
}

TEST(VoltageBackstepping, LawIsTheorem1sVoltage) {
    const plant::Params<double> p{};
    const law::Gains<double> c{};
    const RotorLoop loop = paper_loop();
    RandomState draw;
    for (int k = 0; k < 2000; ++k) {
        const auto [x, m] = draw();
        const auto out = law::evaluate(p, c, law::measure(p, x), m);
        const Paper paper = paper_law(x, m, loop);
        // Relative to the voltages' scale: the terms of (30) cancel to a few volts.
        EXPECT_TRUE(close(out.u[0], paper.u1, 1e-7, 1e3)) << k;
        EXPECT_TRUE(close(out.u[1], paper.u2, 1e-7, 1e3)) << k;
    }
}

TEST(VoltageBackstepping, LyapunovRateIsTheClosedFormAfter31) {
    const Law& l = backstepping();
    const plant::Params<double> p{};
    const law::Gains<double> c{};
    const RotorLoop loop = paper_loop();
    // dV/dt's factors: the gradient of V in the plant's and the law's states
    // (V has |s| in it: d|s| = sign(s) ds).
    std::vector<realsymbol> by = {state_symbol("x1"), state_symbol("x2"), state_symbol("xi1"), state_symbol("xi2"), l.states[0].symbol,
                                  l.states[1].symbol};
    std::vector<std::vector<ex>> gradient(l.modes.size());
    for (size_t mode = 0; mode < l.modes.size(); ++mode)
        for (const realsymbol& s : by) gradient[mode].push_back(derivative(l.lyapunov[mode], s));
    RandomState draw;
    int in_mode[2] = {0, 0};
    for (int k = 0; k < 10000; ++k) {
        const auto [x, m] = draw();
        const auto y = law::measure(p, x);
        const auto out = law::evaluate(p, c, y, m);
        const auto x_rate = plant::rate(p, x, out.u, plant::DisturbanceVector<double>{});
        const auto z_rate = law::controller_rates(p, c, y, out.u, law::ControllerStateVector<double>{{m.xk1, m.xk2}});
        const size_t mode = static_cast<size_t>(out.mode);
        ++in_mode[out.s > 0 ? 0 : 1];
        const lst at = certificate_point(x, m);
        double rate = 0, scale = 0;
        for (size_t i = 0; i < by.size(); ++i) {
            const double term = to_double(gradient[mode][i], at) * (i < 4 ? x_rate[static_cast<int>(i)] : z_rate[static_cast<int>(i - 4)]);
            rate += term, scale += std::abs(term);
        }
        const double closed = to_double(l.lyapunov_rate[mode], at);
        const double paper = paper_law(x, m, loop).V_rate;
        ASSERT_TRUE(close(rate, closed, 1e-6, scale)) << "chain rule vs the Law's closed form at " << k;
        ASSERT_TRUE(close(closed, paper, 1e-6, scale)) << "the Law's closed form vs the paper's after (31) at " << k;
        ASSERT_LE(closed, 0) << k;
    }
    EXPECT_GT(in_mode[0], 2000);
    EXPECT_GT(in_mode[1], 2000);
}

TEST(VoltageBackstepping, VNeverIncreasesAlongTheClosedLoop) {
    const Law& l = backstepping();
    const plant::Params<double> p{};
    for (double x0 : {-0.5, -0.2, 0.3, 0.7}) {
        const voltage::ContinuousRun run = voltage::continuous_closed_loop(x0 * p.X0, 0.02 * x0, 0.05, 1e-4);
        double previous = 0;
        int switches = 0;
        for (size_t i = 0; i < run.samples.size(); ++i) {
            const auto& s = run.samples[i];
            const double V = to_double(l.lyapunov[0], certificate_point(s.x, s.memory));
            if (i > 0) {
                EXPECT_LE(V, previous * (1 + 1e-9)) << "x0 = " << x0 << " X0, t = " << s.t;
                if (s.coil1_active != run.samples[i - 1].coil1_active) ++switches;
            }
            previous = V;
        }
        EXPECT_GE(switches, 1) << "the allocation never switched from x0 = " << x0 << " X0";
    }
}

// Theorem 1's global asymptotic stability: the continuous closed loop from
// up to 0.9 X0 either way. The voltages it takes are reported: near a magnet
// w of Theorem 1 has L^3 of the near coil, and the w^2 e/(4 M^2) term of (30) squares it.
TEST(VoltageBackstepping, ConvergesFromNinetyPercentOfTheGapEitherWay) {
    const plant::Params<double> p{};
    for (double x0 : {-0.9, -0.5, 0.5, 0.9}) {
        const voltage::ContinuousRun run = voltage::continuous_closed_loop(x0 * p.X0, 0, 0.3, 1e-3);
        double largest = 0;
        for (const auto& s : run.samples) largest = std::max(largest, std::abs(s.x[0]));
        const auto& last = run.samples.back().x;
        EXPECT_LT(largest, std::abs(x0) * p.X0 * 1.001) << "from " << x0 << " X0 it went further out";
        EXPECT_LT(std::abs(last[0]), 1e-6 * p.X0) << "from " << x0 << " X0";
        EXPECT_LT(std::abs(last[2]) + std::abs(last[3]), 1e-6 * p.eps) << "the currents return to the bias";
        std::printf("from %+.1f X0: converged to %.1e m in 0.3 s; peak coil voltages %.4g V, %.4g V; peak currents %.3f A, %.3f A\n", x0,
                    last[0], run.peak_voltage[0], run.peak_voltage[1], run.peak_current[0], run.peak_current[1]);
    }
}

// The generated step() at 20 kHz, voltages held over each period, as firmware
// runs it: it converges from 0.7 X0 either way (from 0.8 X0 the near coil's
// gain needs a faster loop than any period tried, 10-50 us: docs/paper-errata.md).
TEST(VoltageBackstepping, SampledAtTwentyKilohertzConvergesFromSeventyPercent) {
    const plant::Params<double> p{};
    for (double x0 : {-0.7, -0.3, 0.3, 0.7}) {
        const voltage::Run run = voltage::sampled_closed_loop(voltage::Backstepping{}, x0 * p.X0, 0.3, 5e-5, [](double) { return 0.0; });
        EXPECT_LT(run.max_gap_fraction, std::abs(x0) * 1.001) << "from " << x0 << " X0";
        EXPECT_LT(std::abs(run.final_x[0]), 1e-6 * p.X0) << "from " << x0 << " X0";
        EXPECT_LT(std::abs(run.final_x[2]) + std::abs(run.final_x[3]), 1e-6 * p.eps);
    }
}

// The paper's motivation: with a slight bias the copper loss is a small
// part of a conventional linear controller's with a large bias (1 A), on the
// same external force (a 1 N step and 0.5 N at 25 Hz), both keeping the
// rotor well inside the gap. (The demo prints the numbers.)
TEST(VoltageBackstepping, CopperLossIsAFractionOfTheLargeBiasLinearControllers) {
    const plant::Params<double> p{};
    auto load = [](double t) { return (t >= 0.1 ? 1.0 : 0.0) + 0.5 * std::sin(2 * 3.14159265358979323846 * 25 * t); };
    const voltage::Run low = voltage::sampled_closed_loop(voltage::Backstepping{}, 0.0, 1.0, 5e-5, load);
    const voltage::Run high = voltage::sampled_closed_loop(voltage::Conventional{}, 0.0, 1.0, 5e-5, load);
    EXPECT_LT(low.max_gap_fraction, 0.2);
    EXPECT_LT(high.max_gap_fraction, 0.2);
    EXPECT_LT(low.copper_loss, 0.1 * high.copper_loss) << low.copper_loss << " J vs " << high.copper_loss << " J";
    // And the linear one does deliver the load at its bias: its mean loss is about 2 R I0^2.
    EXPECT_TRUE(close(high.copper_loss, 2 * p.R * 1.0 * 1.0, 0.05));
}

std::string voltage1_spec() {
    std::ifstream in(ctrlgen::test::spec_path("amb_voltage1.toml"));
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
}

// amb_voltage1's spec with `from` replaced by `to` (which must be in it).
std::string voltage1_spec_with(const std::string& from, const std::string& to) {
    std::string s = voltage1_spec();
    const size_t at = s.find(from);
    if (at == std::string::npos) {
        ADD_FAILURE() << "amb_voltage1.toml has no " << from;
        return s;
    }
    return s.replace(at, from.size(), to);
}

// At 50 random measurements and filter states: how often voltage `input` of
// law a differs from law b's by more than 1e-6 (relative), each of a's
// voltages finite.
int voltages_differ(const Model& model_a, const Law& a, const Model& model_b, const Law& b, size_t input, unsigned seed) {
    std::mt19937 random(seed);
    std::uniform_real_distribution<double> position(-0.2e-3, 0.2e-3), current(-0.05, 0.3), filter(-1e-6, 1e-6);
    int differ = 0;
    for (int trial = 0; trial < 50; ++trial) {
        const double y = position(random), i1 = current(random), i2 = current(random), z1 = filter(random), z2 = filter(random);
        auto at = [&](const Model& m, const Law& law) {
            lst point;
            for (const Parameter& q : m.parameters) point.append(q.symbol == q.value);
            const double values[] = {y, i1, i2};
            for (size_t k = 0; k < law.measurements.size(); ++k) point.append(law.measurements[k].symbol == values[k]);
            point.append(law.states[0].symbol == z1), point.append(law.states[1].symbol == z2);
            for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
            return evaluate(law, point);
        };
        const LawValue va = at(model_a, a), vb = at(model_b, b);
        EXPECT_TRUE(std::isfinite(va.outputs[0]) && std::isfinite(va.outputs[1])) << trial;
        if (std::abs(va.outputs[input] - vb.outputs[input]) > 1e-6 * (std::abs(vb.outputs[input]) + 1)) ++differ;
    }
    return differ;
}

}  // namespace

// Coils of a pair with different biases: the law divides by each coil's own
// root xi* + b (with equal biases, one root per pair serves both coils). The
// generator checks the law's signals against the expanded derivation at
// random states and dV/dt against its closed form; here the law must come
// out of those checks, and its voltages at random states be finite and
// differ from the equal-bias law's.
TEST(VoltageBackstepping, CoilsWithDifferentBiasesGiveALaw) {
    const Model model = parse_spec(voltage1_spec_with("i2 = \"xi2 + eps\"", "i2 = \"xi2 + 1.5*eps\""), "biases.toml");
    const Model model_equal = parse_spec(voltage1_spec(), "equal.toml");
    const Law unequal = synthesise(model, model.controllers.at(0));
    const Law same = synthesise(model_equal, model_equal.controllers.at(0));
    EXPECT_GT(voltages_differ(model, unequal, model_equal, same, 1, 7), 40);
}

// Forces that do not come from the co-energy (here k X0 i^2/gap^3, against
// L' i^2/2 = k i^2/gap^2): the coil's own velocity coefficient g is then no
// constant times phi, and the law keeps g per coil and the sums e g over
// the coils (with forces from the co-energy, g = -phi and sum e g is -f_e).
// The generator checks those signals against the expanded derivation at
// random states and dV/dt against its closed form: the law must come out of
// those checks, name its g for the voltages to use, and differ from the
// co-energy law at random states.
TEST(VoltageBackstepping, ForcesNotFromTheCoEnergyKeepEachCoilsVelocityCoefficient) {
    const Model model = parse_spec(voltage1_spec_with("force = \"k*(i1^2/(X0 - x1)^2 - i2^2/(X0 + x1)^2)\"",
                                                      "force = \"k*X0*(i1^2/(X0 - x1)^3 - i2^2/(X0 + x1)^3)\""),
                                   "cubic.toml");
    const Model model_co_energy = parse_spec(voltage1_spec(), "co_energy.toml");
    const Law cubic = synthesise(model, model.controllers.at(0));
    const Law law_co_energy = synthesise(model_co_energy, model_co_energy.controllers.at(0));
    // What a voltage reads: its symbols, and those of the signals it reads, in turn.
    auto voltage_reads = [](const Law& law, size_t input, const std::string& name) {
        std::vector<ex> open = symbols_of(law.modes.at(0).outputs.at(input));
        std::set<std::string> seen;
        while (!open.empty()) {
            const std::string n = ex_to<symbol>(open.back()).get_name();
            open.pop_back();
            if (!seen.insert(n).second) continue;
            for (const Signal& signal : law.signals)
                if (signal.name == n)
                    for (const ex& x : symbols_of(signal.expr)) open.push_back(x);
        }
        return seen.count(name) > 0;
    };
    EXPECT_TRUE(voltage_reads(cubic, 0, "g_u1_x2") && voltage_reads(cubic, 1, "g_u2_x2"));
    EXPECT_TRUE(voltage_reads(cubic, 0, "g_u2_x2")) << "u1 reads sum e g over the coils";
    EXPECT_FALSE(voltage_reads(law_co_energy, 0, "g_u1_x2") || voltage_reads(law_co_energy, 1, "g_u2_x2"))
        << "with forces from the co-energy g = -phi";
    EXPECT_TRUE(voltage_reads(law_co_energy, 0, "phi_u1") && voltage_reads(law_co_energy, 0, "f_e"));
    EXPECT_GT(voltages_differ(model, cubic, model_co_energy, law_co_energy, 0, 11), 40);
}
