// The examples beyond bearings (issue 13, item 9), each law against GiNaC's
// evaluation of its Law at random states and random references, then in
// closed loop with the generated plant:
// - specs/two_link_arm.toml: computed torque tracking a sinusoid per joint;
// - specs/levitated_ball.toml: the ball lifted from rest by its tracking law
//   through a 0..24 V amplifier, and regulated from rest.
#include "closed_loop_setups.hpp"
#include "levitated_ball/lift.hpp"
#include "levitated_ball/model.hpp"
#include "support.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/numeric_form.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::compiled;

namespace {

using namespace ctrlgen::test::setups;

// --- Generated law against GiNaC ------------------------------------------

// A point of a law: the model's parameters, the state, the law's parameters
// (gains, band, range: `gain_values` overrides some by name) and the
// reference, ref[i][k] the k-th derivative of output i's desired value.
lst law_point(const Model& m, const Law& law, const std::vector<double>& x, const std::vector<std::vector<double>>& ref,
              const std::map<std::string, double>& gain_values) {
    lst at = m.parameter_values();
    for (size_t i = 0; i < m.states.size(); ++i) at.append(m.states[i].symbol == x[i]);
    for (const LawParameter& q : law.parameters) {
        const auto given = gain_values.find(q.name);
        at.append(q.symbol == (given == gain_values.end() ? q.value : given->second));
    }
    for (size_t i = 0; i < law.references.size(); ++i)
        for (size_t k = 0; k < law.references[i].derivatives.size(); ++k) at.append(law.references[i].derivatives[k] == ref[i][k]);
    return at;
}

// The generated Mode's index for GiNaC's mode: the Law's modes, then each
// one's `_saturated` form in the same order, then `fault`.
size_t generated_mode(const Law& law, const LawValue& v) { return v.mode + (v.saturated ? law.modes.size() : 0); }

static_assert(static_cast<int>(arm_law::Mode::regular_saturated) == 1, "Law modes, then their saturated forms");
static_assert(static_cast<int>(ball_law::Mode::band_saturated) == 2, "Law modes, then their saturated forms");

// Tallies the comparisons of one law: every mode must be seen.
struct Tally {
    std::vector<int> visits;
    int mismatches = 0;
};

template <typename Generated>
void compare(const Law& law, const LawValue& want, const Generated& got, const std::vector<double>& got_signals, Tally& tally) {
    const size_t mode = generated_mode(law, want);
    ++tally.visits.at(mode);
    if (static_cast<size_t>(got.mode) != mode) {
        if (tally.mismatches++ < 3) ADD_FAILURE() << law.name << ": generated mode " << static_cast<int>(got.mode) << ", GiNaC " << mode;
        return;
    }
    double scale = 1;
    for (double u : want.outputs) scale = std::max(scale, std::abs(u));
    for (size_t j = 0; j < want.outputs.size(); ++j)
        EXPECT_TRUE(close(got.u[static_cast<int>(j)], want.outputs[j], 1e-12, scale)) << law.name << ".u[" << j << "]";
    size_t s = 0;
    for (size_t k = 0; k < law.signals.size(); ++k)
        if (law.signals[k].in_output)
            EXPECT_TRUE(close(got_signals.at(s++), want.signals[k], 1e-12, 1)) << law.signals[k].name;
}

const Law& only_law(const Compiled& c) {
    EXPECT_EQ(c.laws.size(), 1u);
    return c.laws.at(0);
}

// --- The two-link arm -------------------------------------------------------

const Model& arm_model() { return compiled("two_link_arm.toml").model; }

ex named(const Model& m, const std::string& name) {
    for (const Definition& d : m.definitions)
        if (d.name == name) return d.expr;
    const Variable* v = m.find(name);
    if (!v) throw std::runtime_error("no " + name);
    return v->symbol;
}

double tracking_error(const two_link_arm::StateVector<double>& x, double t) {
    const auto r = arm_reference(t);
    return std::max(std::abs(x[0] - r.y1[0]), std::abs(x[1] - r.y2[0]));
}

// Each joint's error under the law, e'' + 40 e' + 400 e = 0 (the double pole
// at -20), from e(0) = e0, e'(0) = e1.
double predicted_error(double e0, double e1, double t) { return (e0 + (e1 + 20 * e0) * t) * std::exp(-20 * t); }

}  // namespace

// c_i = sum_jk Gamma_ijk w_j w_k with the Christoffel symbols of the spec's M,
// and G = dV/dq of the links' potential: the spec's k1, k2, G1, G2 are those.
TEST(TwoLinkArm, SpecCoriolisAndGravityAreThoseOfItsM) {
    const Model& m = arm_model();
    const matrix& M = m.mass_matrix_blocks.at(0).M;
    std::vector<ex> q, w;
    for (int i = 0; i < 2; ++i) q.push_back(m.states[i].symbol), w.push_back(m.states[i + 2].symbol);
    auto d = [](const ex& e, const ex& x) { return derivative(e, ex_to<symbol>(x)); };
    const ex l1 = named(m, "l1"), l2 = named(m, "l2");
    // Uniform rods: the centres of mass halfway along them.
    const ex V = named(m, "g0") * (named(m, "m1") * l1 / 2 * sin(q[0]) + named(m, "m2") * (l1 * sin(q[0]) + l2 / 2 * sin(q[0] + q[1])));
    for (unsigned i = 0; i < 2; ++i) {
        ex c = 0;
        for (unsigned j = 0; j < 2; ++j)
            for (unsigned k = 0; k < 2; ++k) c += (d(M(i, j), q[k]) + d(M(i, k), q[j]) - d(M(j, k), q[i])) / 2 * w[j] * w[k];
        EXPECT_TRUE(vanishes(c - named(m, "k" + std::to_string(i + 1)))) << "k" << i + 1;
        EXPECT_TRUE(vanishes(d(V, q[i]) - named(m, "G" + std::to_string(i + 1)))) << "G" << i + 1;
    }
    // The kinetic energy of two uniform rods is w' M w / 2: M11 at q2 = 0 is the
    // inertia of the stretched arm about the shoulder, (m1/3 + m2) l1^2 + m2 (l2^2/3 + l1 l2).
    lst straight = m.parameter_values();
    straight.append(q[1] == 0);
    const double stretched = value_at(M(0, 0), straight);
    EXPECT_NEAR(stretched, (2.0 / 3 + 1.5) * 0.25 + 1.5 * (0.16 / 3 + 0.2), 1e-15);  // 0.9217 kg m^2
}

// At random states and random references (within 0.05 rad and 0.5 rad/s of
// the state, accelerations up to 150 rad/s^2, so that some points need more
// than 50 N m): u, mode and v as GiNaC has them.
TEST(TwoLinkArm, GeneratedLawIsGiNaCsAtRandomStatesAndReferences) {
    const Compiled& c = compiled("two_link_arm.toml");
    const Law& law = only_law(c);
    ASSERT_EQ(law.references.size(), 2u);
    ASSERT_EQ(law.references[0].derivatives.size(), 3u);  // relative degree 2: q_d, q_d', q_d''
    std::mt19937 random(13);
    std::uniform_real_distribution<double> angle(-3.1, 3.1), rate(-3, 3), near(-0.05, 0.05), acceleration(-150, 150);
    const two_link_arm::Params<double> p{};
    const arm_law::Gains<double> gains{};
    Tally tally{std::vector<int>(2 * law.modes.size(), 0)};
    for (int t = 0; t < 300; ++t) {
        const std::vector<double> x = {angle(random), angle(random), rate(random), rate(random)};
        // The reference near the state, so that about half the points need no more than 50 N m.
        const std::vector<std::vector<double>> ref = {{x[0] + near(random), x[2] + 10 * near(random), acceleration(random)},
                                                      {x[1] + near(random), x[3] + 10 * near(random), acceleration(random)}};
        const LawValue want = ctrlgen::evaluate(law, law_point(c.model, law, x, ref, {}));
        arm_law::Reference<double> r;
        for (int k = 0; k < 3; ++k) r.y1[k] = ref[0][static_cast<size_t>(k)], r.y2[k] = ref[1][static_cast<size_t>(k)];
        const auto got = arm_law::evaluate(p, gains, two_link_arm::StateVector<double>{{x[0], x[1], x[2], x[3]}}, r);
        compare(law, want, got, {got.v_y1, got.v_y2}, tally);
    }
    EXPECT_EQ(tally.mismatches, 0);
    // 300 points: 176 within the torques, 124 saturated (seed 13).
    for (size_t k = 0; k < tally.visits.size(); ++k) EXPECT_GT(tally.visits[k], 20) << "mode " << k;
}

// The law evaluated continuously (in every stage of the integrator, with the
// reference at the stage's time), so the closed loop is the design's: each
// joint's error obeys e'' + 40 e' + 400 e = 0 exactly, and after the transient
// the arm is on the sinusoids to the integrator's accuracy.
TEST(TwoLinkArm, ComputedTorqueTracksTwoSinusoidsToBetterThanAMicroradian) {
    const two_link_arm::Params<double> p{};
    const arm_law::Gains<double> gains{};
    const double dt = 1e-3;  // RK4 at 1 kHz
    auto x = kArmStart;
    const double e1_0 = kArmStart[0], e2_0 = kArmStart[1];
    const double de1_0 = -kShoulder.amplitude * kShoulder.frequency, de2_0 = -kElbow.amplitude * kElbow.frequency;
    double after_transient = 0, settled = 0, off_prediction = 0, largest_torque = 0;
    int saturated = 0;
    for (int k = 0; k <= 3000; ++k) {
        const double t = k * dt;
        const auto r = arm_reference(t);
        off_prediction = std::max({off_prediction, std::abs(x[0] - r.y1[0] - predicted_error(e1_0, de1_0, t)),
                                   std::abs(x[1] - r.y2[0] - predicted_error(e2_0, de2_0, t))});
        if (t > 1) after_transient = std::max(after_transient, tracking_error(x, t));
        if (t > 2) settled = std::max(settled, tracking_error(x, t));
        x = ctrlgen::rk4_step([&](double s, const two_link_arm::StateVector<double>& xs) {
            const auto out = arm_law::control(p, gains, xs, arm_reference(s));
            saturated += out.mode != arm_law::Mode::regular;
            largest_torque = std::max({largest_torque, std::abs(out.u[0]), std::abs(out.u[1])});
            return two_link_arm::rate(p, xs, out.u, two_link_arm::DisturbanceVector<double>{});
        }, t, x, dt);
    }
    EXPECT_EQ(saturated, 0);
    EXPECT_LT(largest_torque, 50.0);  // 28.1 N m at the start, the limit 50
    EXPECT_GT(largest_torque, 15.0);  // it held the arm against gravity (15.2 N m stretched)
    EXPECT_LT(off_prediction, 5e-9);  // 7.9e-10 rad (RK4's): the error is the double pole's
    EXPECT_LT(after_transient, 1e-6);  // 2.0e-8 rad, the transient's rest at t = 1 s, 8.4 e^-20
    EXPECT_LT(settled, 1e-10);         // 2.1e-11 rad
}

// What firmware runs: step() once per period, the torque held over it. The
// law is exact at the sampling instants only; in between M(q) and n(q, q')
// move under the held torque, which costs an error proportional to the period.
TEST(TwoLinkArm, SampledComputedTorqueErrorIsProportionalToThePeriod) {
    auto largest_error = [](double dt) {
        const two_link_arm::Params<double> p{};
        const arm_law::Gains<double> gains{};
        arm_law::Memory memory;
        auto x = kArmStart;
        double largest = 0;
        const int steps = static_cast<int>(std::lround(3 / dt));
        for (int k = 0; k < steps; ++k) {
            const double t = k * dt;
            if (t > 1) largest = std::max(largest, tracking_error(x, t));
            const auto out = arm_law::step(p, gains, x, arm_reference(t), memory, dt);
            EXPECT_EQ(out.mode, arm_law::Mode::regular) << "t " << t;
            x = ctrlgen::rk4_step([&](double, const two_link_arm::StateVector<double>& xs) {
                return two_link_arm::rate(p, xs, out.u, two_link_arm::DisturbanceVector<double>{});
            }, t, x, dt);
        }
        return largest;
    };
    const double at_10khz = largest_error(1e-4), at_5khz = largest_error(2e-4);
    EXPECT_LT(at_10khz, 2e-5);                  // 1.28e-5 rad (1 kHz: 1.27e-4 rad)
    EXPECT_NEAR(at_5khz / at_10khz, 2.0, 0.1);  // 2.56e-5 / 1.28e-5 = 2.00
}

// --- The levitated ball ------------------------------------------------------

namespace {

bool saturated(ball_law::Mode mode) { return mode == ball_law::Mode::band_saturated || mode == ball_law::Mode::regular_saturated; }

}  // namespace

// At random states and references: u, mode and v as GiNaC has them. A third of
// the points have their current in the band |x3| <= 0.01 A; half of all are
// evaluated with the range widened to +-1e6 V through Gains (v_low, v_high),
// where the band's law mostly stays inside it.
TEST(LevitatedBall, GeneratedLawIsGiNaCsAtRandomStatesAndReferences) {
    const Compiled& c = compiled("levitated_ball.toml");
    const Law& law = only_law(c);
    ASSERT_EQ(law.references.size(), 1u);
    ASSERT_EQ(law.references[0].derivatives.size(), 4u);  // relative degree 3
    std::mt19937 random(17);
    auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(random); };
    const levitated_ball::Params<double> p{};
    Tally tally{std::vector<int>(2 * law.modes.size(), 0)};
    for (int t = 0; t < 300; ++t) {
        const double current = t % 3 == 0 ? uniform(-0.01, 0.01) : uniform(-15, 15);
        const std::vector<double> x = {uniform(0, 0.1), uniform(-0.5, 0.5), current};
        const std::vector<std::vector<double>> ref = {{uniform(0, 0.1), uniform(-1, 1), uniform(-20, 20), uniform(-500, 500)}};
        ball_law::Gains<double> gains{};
        std::map<std::string, double> gain_values;
        if (random() % 2 == 0) gains.v_low = gain_values["v_low"] = -1e6, gains.v_high = gain_values["v_high"] = 1e6;
        const LawValue want = ctrlgen::evaluate(law, law_point(c.model, law, x, ref, gain_values));
        ball_law::Reference<double> r;
        for (int k = 0; k < 4; ++k) r.y[k] = ref[0][static_cast<size_t>(k)];
        const auto got = ball_law::evaluate(p, gains, BallState{{x[0], x[1], x[2]}}, r);
        compare(law, want, got, {got.v_y}, tally);
    }
    EXPECT_EQ(tally.mismatches, 0);
    // band, regular, band_saturated, regular_saturated: 42, 144, 58, 56 (seed 17).
    for (size_t k = 0; k < tally.visits.size(); ++k) EXPECT_GT(tally.visits[k], 10) << "mode " << k;
}

// From rest (on the support, no current) to 5 cm along the trajectory, control
// at 10 kHz: the voltage stays within 0..24 V, saturated only while the
// current builds, the ball lifts when the magnet outweighs it and follows the
// trajectory without overshoot, to the set point.
TEST(LevitatedBall, LiftsFromRestAlongTheTrajectoryWithinTheAmplifier) {
    const levitated_ball::Params<double> p{};
    const ball_law::Gains<double> gains{};
    ball_law::Memory memory;
    const double dt = 1e-4;
    BallState x{{kRest, 0, 0}};
    ball_law::Mode first_mode = ball_law::Mode::fault;
    int regular_saturated = 0;
    double lowest_voltage = 1e9, highest_voltage = -1e9, last_saturated = -1, lift_off = -1;
    double closest_to_magnet = kRest, tracking = 0, at_arrival = 1, settled = 0;
    int saturated_periods = 0;
    for (int k = 0; k < 15000; ++k) {
        const double t = k * dt;
        const auto r = lift_reference(t);
        const auto out = ball_law::step(p, gains, x, r, memory, dt);
        if (k == 0) first_mode = out.mode;
        if (saturated(out.mode)) ++saturated_periods, last_saturated = t;
        regular_saturated += out.mode == ball_law::Mode::regular_saturated;
        lowest_voltage = std::min(lowest_voltage, out.u[0]);
        highest_voltage = std::max(highest_voltage, out.u[0]);
        if (lift_off < 0 && x[0] < kRest - 1e-6) lift_off = t;
        if (lift_off > 0) tracking = std::max(tracking, std::abs(x[0] - r.y[0]));
        if (k == static_cast<int>(std::lround(kLiftTime / dt))) at_arrival = std::abs(x[0] - r.y[0]);
        if (t > kLiftTime + 0.3) settled = std::max(settled, std::abs(x[0] - kSetPoint));
        x = ball_period(p, x, out.u, dt);
        closest_to_magnet = std::min(closest_to_magnet, x[0]);
    }
    EXPECT_EQ(first_mode, ball_law::Mode::band_saturated);  // no current: the band's law (below)
    EXPECT_GT(regular_saturated, 10);                        // 26: out of the band after one period
    EXPECT_GE(lowest_voltage, 0.0);                          // 6.05 V
    EXPECT_LE(highest_voltage, 24.0);                        // 24 V, the clamp
    EXPECT_GT(saturated_periods, 10);                        // 27 periods,
    EXPECT_LT(last_saturated, 0.005);                        // the last at 2.6 ms; never again
    EXPECT_GT(lift_off, 0.03);                               // 0.051 s: the current reaches 8.1 A,
    EXPECT_LT(lift_off, 0.08);                               // where the magnet outweighs the ball
    // The ball lags while it lies on the support and the reference moves
    // (the law takes the support for a fall it must stop): 0.33 mm at 0.12 s,
    // of a 30 mm lift; then the lag decays with the poles.
    EXPECT_LT(tracking, 5e-4);
    EXPECT_LT(at_arrival, 2e-6);                             // 7.0e-7 m at 0.5 s, where y_d arrives
    EXPECT_GT(closest_to_magnet, kSetPoint - 1e-5);          // no overshoot towards the magnet (0 m)
    EXPECT_LT(settled, 1e-6);                                // 7.3e-9 m from 0.8 s on
    EXPECT_LT(std::abs(x[1]), 1e-6);
    // At rest the current carries the weight: L0 a i^2 / (2 (a + y)^2) = m g.
    const double holding = std::sqrt(2 * p.m * p.g0 / (p.L0 * p.a)) * (p.a + kSetPoint);  // 6.264 A
    EXPECT_NEAR(x[2], holding, 1e-6);
    // What the law asked at the first call, without the amplifier's limit.
    ball_law::Gains<double> unlimited{};
    unlimited.v_low = -std::numeric_limits<double>::infinity();
    unlimited.v_high = std::numeric_limits<double>::infinity();
    const auto asked = ball_law::evaluate(p, unlimited, BallState{{kRest, 0, 0}}, lift_reference(0));
    EXPECT_EQ(asked.mode, ball_law::Mode::band);
    EXPECT_GT(asked.u[0], 5000.0);  // 5,929 V
    EXPECT_LT(asked.u[0], 7000.0);
}

// Regulation (no reference) to y = 0, the magnet's face, from rest: the
// band's law asks 15.6 kV at the first call; clamped, the amplifier gives 24 V
// until the current has built up, and the ball rises to the face without
// touching it, the current settling at what holds it there.
TEST(LevitatedBall, RegulationFromRestStartsSaturated) {
    const levitated_ball::Params<double> p{};
    const ball_law::Gains<double> gains{};
    const BallState rest{{kRest, 0, 0}};
    const auto first = ball_law::evaluate(p, gains, rest);
    EXPECT_EQ(first.mode, ball_law::Mode::band_saturated);
    EXPECT_EQ(first.u[0], gains.v_high);
    ball_law::Gains<double> unlimited{};
    unlimited.v_low = -std::numeric_limits<double>::infinity();
    unlimited.v_high = std::numeric_limits<double>::infinity();
    const auto asked = ball_law::evaluate(p, unlimited, rest);
    EXPECT_EQ(asked.mode, ball_law::Mode::band);
    EXPECT_GT(asked.u[0], 10000.0);  // 15,601 V
    EXPECT_LT(asked.u[0], 20000.0);

    ball_law::Memory memory;
    const double dt = 1e-4;
    BallState x = rest;
    double lowest_gap = kRest, last_saturated = -1;
    int saturated_periods = 0;
    for (int k = 0; k < 10000; ++k) {
        const double t = k * dt;
        const auto out = ball_law::step(p, gains, x, memory, dt);
        ASSERT_GE(out.u[0], 0.0);
        ASSERT_LE(out.u[0], 24.0);
        if (saturated(out.mode)) ++saturated_periods, last_saturated = t;
        x = ball_period(p, x, out.u, dt);
        lowest_gap = std::min(lowest_gap, x[0]);
    }
    EXPECT_GT(saturated_periods, 50);  // 79 periods,
    EXPECT_LT(last_saturated, 0.01);   // the last at 7.8 ms
    EXPECT_GT(lowest_gap, 0.0);        // it never reaches the face, it approaches it
    EXPECT_LT(x[0], 1e-6);             // 2.9e-9 m after 1 s
    const double holding = std::sqrt(2 * p.m * p.g0 / (p.L0 * p.a)) * p.a;  // 3.132 A at the face
    EXPECT_NEAR(x[2], holding, 1e-3);
}

// The README's first example, as it reads there (tests/readme_example.cmake
// checks that its lines are these): the lift in a control loop.
TEST(LevitatedBall, TheReadmesControlLoop) {
    namespace law = levitated_ball::lift;
    const levitated_ball::Params<double> params{};  // the spec's values
    const law::Gains<double> gains{};               // its poles, band and 0..24 V
    law::Memory memory;                             // empty: the law has no states
    const double dt = 1e-4;                         // 10 kHz
    law::prepare(memory, dt);
    levitated_ball::StateVector<double> x{{0.08, 0, 0}};  // at rest on the support, no current
    int saturated_periods = 0;
    for (int k = 0; k < 10000; ++k) {
        law::Reference<double> r;
        r.y = lift_trajectory(k * dt);  // y_d, dy_d/dt, d2y_d/dt2, d3y_d/dt3 at t = k dt
        const auto out = law::step(params, gains, x, r, memory, dt);
        if (out.mode == law::Mode::band_saturated || out.mode == law::Mode::regular_saturated) ++saturated_periods;
        x = ball_period(params, x, out.u, dt);  // firmware: apply out.u[0] volts for dt, measure x
    }
    EXPECT_NEAR(x[0], kSetPoint, 1e-6);  // 5 cm below the magnet after 1 s
    EXPECT_GT(saturated_periods, 10);    // 27, as in LiftsFromRestAlongTheTrajectoryWithinTheAmplifier
    EXPECT_LT(saturated_periods, 50);
}
