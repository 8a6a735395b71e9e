// The closed loops of tests/test_examples.cpp beyond the bearings, shared with
// tests/python/closed_loops.cpp (the C++ loops the Python simulations are
// checked against): the two-link arm's reference and start, the levitated
// ball's lift trajectory and its support.
#pragma once

#include "ctrlgen/runtime.hpp"
#include "levitated_ball/lift.hpp"
#include "levitated_ball/model.hpp"
#include "two_link_arm/computed_torque.hpp"
#include "two_link_arm/model.hpp"

#include <algorithm>
#include <cmath>

namespace ctrlgen::test::setups {

namespace arm_law = two_link_arm::computed_torque;
namespace ball_law = levitated_ball::lift;

// q_d(t) = A sin(w t) per joint, and its derivatives.
struct Sinusoid {
    double amplitude, frequency;
    ctrlgen::Vector<double, 3> at(double t) const {
        const double s = std::sin(frequency * t), c = std::cos(frequency * t);
        return {{amplitude * s, amplitude * frequency * c, -amplitude * frequency * frequency * s}};
    }
};
constexpr Sinusoid kShoulder{0.8, 2.0}, kElbow{0.5, 3.0};

inline arm_law::Reference<double> arm_reference(double t) {
    arm_law::Reference<double> r;
    r.y1 = kShoulder.at(t);
    r.y2 = kElbow.at(t);
    return r;
}

// The arm starts at rest off the trajectory: 0.3 rad and -0.4 rad from q_d(0) = 0,
// while q_d moves at 1.6 and 1.5 rad/s.
constexpr two_link_arm::StateVector<double> kArmStart{{0.3, -0.4, 0, 0}};

using BallState = levitated_ball::StateVector<double>;

// The ball rests on a support 8 cm below the magnet and is lifted to 5 cm.
constexpr double kRest = 0.08, kSetPoint = 0.05;
constexpr double kLiftTime = 0.5;  // s

// y_d(t) and its first three derivatives, from kRest to kSetPoint in kLiftTime along s(tau) = 35 tau^4 - 84 tau^5
// + 70 tau^6 - 20 tau^7, whose first three derivatives vanish at both ends:
// y_d''' (what the relative degree 3 law reads) is continuous.
inline ctrlgen::Vector<double, 4> lift_trajectory(double t) {
    const double tau = std::clamp(t / kLiftTime, 0.0, 1.0), T = kLiftTime, d = kSetPoint - kRest;
    const double s = tau * tau * tau * tau * (35 - 84 * tau + 70 * tau * tau - 20 * tau * tau * tau);
    const double s1 = 140 * std::pow(tau * (1 - tau), 3) / T;
    const double s2 = 420 * tau * tau * (1 - tau) * (1 - tau) * (1 - 2 * tau) / (T * T);
    const double s3 = 840 * tau * (1 - tau) * (5 * tau * tau - 5 * tau + 1) / (T * T * T);
    return {{kRest + d * s, d * s1, d * s2, d * s3}};
}

inline ball_law::Reference<double> lift_reference(double t) {
    ball_law::Reference<double> r;
    r.y = lift_trajectory(t);
    return r;
}

// The plant with its support: while the ball lies on it and the magnet pulls
// less than its weight, the support's force fs holds it (no law reads fs).
inline BallState ball_rate(const levitated_ball::Params<double>& p, const BallState& x, const levitated_ball::InputVector<double>& u) {
    levitated_ball::DisturbanceVector<double> support{};
    auto rate = levitated_ball::rate(p, x, u, support);
    if (x[0] >= kRest && rate[1] > 0) {
        support[0] = p.m * rate[1];
        rate = levitated_ball::rate(p, x, u, support);
        rate[0] = std::min(rate[0], 0.0);
    }
    return rate;
}

// One period of the plant under the held voltage u; the support stops the ball.
inline BallState ball_period(const levitated_ball::Params<double>& p, const BallState& x, const levitated_ball::InputVector<double>& u,
                      double dt) {
    BallState next = ctrlgen::rk4_step([&](double, const BallState& s) { return ball_rate(p, s, u); }, 0.0, x, dt);
    if (next[0] > kRest) next[0] = kRest, next[1] = std::min(next[1], 0.0);
    return next;
}

}  // namespace ctrlgen::test::setups
