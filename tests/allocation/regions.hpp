// Operating regions of the specs in generated/, for the tests that call every
// generated function (test_allocation, test_float): one SPEC_region per spec
// (the tests call it by that name, so a new spec fails to compile there until
// it has one), and a deterministic sequence of uniform numbers.
#pragma once

#include "generated_headers.hpp"

#include <cmath>
#include <cstdint>
#include <type_traits>

namespace ctrlgen::test {

// A 64-bit linear congruential generator (Knuth's MMIX constants): the same
// sequence on every platform, unlike <random>'s distributions.
class Sequence {
public:
    // The next value, uniform in [lo, hi), as a Scalar.
    template <typename Scalar>
    Scalar uniform(double lo, double hi) noexcept {
        state_ = state_ * 6364136223846793005u + 1442695040888963407u;
        return static_cast<Scalar>(lo + (hi - lo) * static_cast<double>(state_ >> 11) * 0x1p-53);
    }

private:
    std::uint64_t state_ = 0x853c49e6748fea9bu;
};

// A ctrlgen::Vector with every entry uniform in [-half_width, half_width).
template <typename Vec>
Vec uniform_vector(Sequence& s, double half_width) noexcept {
    using Scalar = std::remove_all_extents_t<decltype(Vec::data)>;
    Vec v{};
    for (auto& e : v.data) e = s.uniform<Scalar>(-half_width, half_width);
    return v;
}

// Operating regions: the rotor within 90% of the air gap s0, a few cm/s, fluxes
// of either sign up to about 1 T over the pole area (1.4e-3 m^2), voltages and
// load forces of either sign.
constexpr double kMaxGapFraction = 0.9;
constexpr double kMaxVelocity = 0.05;  // m/s
constexpr double kMaxFlux = 1.5e-3;    // Wb
constexpr double kMaxVoltage = 50;     // V
constexpr double kMaxForce = 20;       // N

// One SPEC_region per spec in generated/ (the tests below call it by that
// name, so a new spec fails to compile here until it has one).

template <typename Scalar>
amb_flux3::StateVector<Scalar> amb_flux3_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_flux3::Params<double>{}.s0;
    // A quarter of the points in the controllers' singular band |x3| <= 1e-6,
    // so the band branch of each law runs as often as it would near zero flux.
    const double max_flux = s.uniform<double>(0, 1) < 0.25 ? 1e-6 : kMaxFlux;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity),
             s.uniform<Scalar>(-max_flux, max_flux)}};
}

template <typename Scalar>
amb_selfsensing4::StateVector<Scalar> amb_selfsensing4_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_selfsensing4::Params<double>{}.s0;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity),
             s.uniform<Scalar>(-kMaxFlux, kMaxFlux), s.uniform<Scalar>(-kMaxFlux, kMaxFlux)}};
}

// The lift-off specs are the bearings above with an amplifier's range.
template <typename Scalar>
amb_liftoff3::StateVector<Scalar> amb_liftoff3_region(Sequence& s) noexcept {
    return amb_flux3_region<Scalar>(s);
}

template <typename Scalar>
amb_liftoff4::StateVector<Scalar> amb_liftoff4_region(Sequence& s) noexcept {
    return amb_selfsensing4_region<Scalar>(s);
}

template <typename Scalar>
amb_switching_axis::StateVector<Scalar> amb_switching_axis_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_switching_axis::Params<double>{}.X0;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity)}};
}

template <typename Scalar>
amb_flywheel::StateVector<Scalar> amb_flywheel_region(Sequence& s) noexcept {
    // Bearing displacements within the gap, velocities as for the other rotors.
    const double max_position = kMaxGapFraction * 0.0005;
    amb_flywheel::StateVector<Scalar> x{};
    for (int i = 0; i < amb_flywheel::kStates; ++i)
        x[i] = i < amb_flywheel::kStates / 2 ? s.uniform<Scalar>(-max_position, max_position)
                                             : s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity);
    return x;
}

template <typename Scalar>
amb_voltage1::StateVector<Scalar> amb_voltage1_region(Sequence& s) noexcept {
    const double max_position = kMaxGapFraction * amb_voltage1::Params<double>{}.X0;
    return {{s.uniform<Scalar>(-max_position, max_position), s.uniform<Scalar>(-kMaxVelocity, kMaxVelocity),
             s.uniform<Scalar>(-1, 1), s.uniform<Scalar>(-1, 1)}};  // currents around the bias [A]
}

template <typename Scalar>
planar_arm3::StateVector<Scalar> planar_arm3_region(Sequence& s) noexcept {
    // Any joint angles, joint rates up to 3 rad/s.
    planar_arm3::StateVector<Scalar> x{};
    for (int i = 0; i < 3; ++i) x[i] = s.uniform<Scalar>(-3.14159, 3.14159);
    for (int i = 3; i < 6; ++i) x[i] = s.uniform<Scalar>(-3, 3);
    return x;
}

template <typename Scalar>
two_link_arm::StateVector<Scalar> two_link_arm_region(Sequence& s) noexcept {
    // Any joint angles, joint rates up to 3 rad/s, as for the 3-link arm.
    two_link_arm::StateVector<Scalar> x{};
    for (int i = 0; i < 2; ++i) x[i] = s.uniform<Scalar>(-3.14159, 3.14159);
    for (int i = 2; i < 4; ++i) x[i] = s.uniform<Scalar>(-3, 3);
    return x;
}

template <typename Scalar>
levitated_ball::StateVector<Scalar> levitated_ball_region(Sequence& s) noexcept {
    // Gaps from 1 to 10 cm, up to 0.5 m/s either way, currents from 0 (the
    // unipolar amplifier keeps them >= 0) to twice the one that holds the
    // ball at its gap (a pull of four times its weight); a quarter of the
    // points in the law's singular band |x3| <= 0.01 A, either sign, so the
    // band's branch runs as often as at the start from rest.
    // Not the last centimetre before the magnet's face: there the law's terms
    // reach kilovolts, and where they cancel to a u of a few millivolts, float
    // is 1e-7 of the terms off, more than 1e-4 of u (test_float's bound, which
    // is relative to |u|): 1 to 3 of these 10^4 states with gaps from 0, the
    // worst 0.6 mV asked at 0.5 mm, 0.3 uV off.
    const levitated_ball::Params<double> p{};
    const double gap = s.uniform<double>(0.01, 0.1), velocity = s.uniform<double>(-0.5, 0.5);
    const double holding = std::sqrt(2 * p.m * p.g0 / (p.L0 * p.a)) * (p.a + gap);
    const bool in_band = s.uniform<double>(0, 1) < 0.25;
    const double current = in_band ? s.uniform<double>(-0.01, 0.01) : s.uniform<double>(0, 2 * holding);
    return {{static_cast<Scalar>(gap), static_cast<Scalar>(velocity), static_cast<Scalar>(current)}};
}

template <typename Scalar>
amb_voltage4::StateVector<Scalar> amb_voltage4_region(Sequence& s) noexcept {
    // Translations and tilts whose bearing displacements stay inside the gap,
    // currents around the bias.
    const amb_voltage4::Params<double> p{};
    const double translation = 0.4 * kMaxGapFraction * p.X0, tilt = 0.4 * kMaxGapFraction * p.X0 / p.l;
    amb_voltage4::StateVector<Scalar> x{};
    const double scale[8] = {translation, kMaxVelocity, translation, kMaxVelocity, tilt, kMaxVelocity / p.l, tilt, kMaxVelocity / p.l};
    for (int i = 0; i < 8; ++i) x[i] = s.uniform<Scalar>(-scale[i], scale[i]);
    for (int i = 8; i < amb_voltage4::kStates; ++i) x[i] = s.uniform<Scalar>(-1, 1);
    return x;
}

// The PID loops of method `pid` (tests/test_pid_output.cpp): the tank from
// nearly empty to nearly full (h > 0: the outflow's square root), the motor
// within +-3 rad/s and +-30 A, the block from 280 K to 520 K: beyond the
// 370 K its heater reaches, because these tests call the laws with a zero
// reference, and regulating the thermistor to 0 Ohm the PI is unsaturated
// only above 436 K (R_th < 152 Ohm).
template <typename Scalar>
tank_level::StateVector<Scalar> tank_level_region(Sequence& s) noexcept {
    return {{s.uniform<Scalar>(0.05, 5)}};
}

// Within a quarter turn of upright, up to 5 rad/s either way (the spec's ranges are wider: a full turn).
template <typename Scalar>
pendulum::StateVector<Scalar> pendulum_region(Sequence& s) noexcept {
    return {{s.uniform<Scalar>(-1.5, 1.5), s.uniform<Scalar>(-5, 5)}};
}

template <typename Scalar>
dc_motor_speed::StateVector<Scalar> dc_motor_speed_region(Sequence& s) noexcept {
    return {{s.uniform<Scalar>(-3, 3), s.uniform<Scalar>(-30, 30)}};
}

template <typename Scalar>
thermal_plant::StateVector<Scalar> thermal_plant_region(Sequence& s) noexcept {
    return {{s.uniform<Scalar>(280, 520)}};
}

template <typename Scalar>
flexible_joint::StateVector<Scalar> flexible_joint_region(Sequence& s) noexcept {
    // Link and motor angles within 1 rad, their rates up to 3 rad/s.
    flexible_joint::StateVector<Scalar> x{};
    for (int i = 0; i < 4; ++i) x[i] = i % 2 == 0 ? s.uniform<Scalar>(-1, 1) : s.uniform<Scalar>(-3, 3);
    return x;
}

// The |u| below which test_float compares absolutely: 1e-4 of this, not of |u|.
// 0 (relative everywhere) for every law but those below.
template <typename Params>
constexpr double u_floor = 0;
// The backstepping law of the flexible joint sums terms of up to J (k/I)^2 |x|,
// some 500 N m in this region, to a u within +-10 N m: float's rounding of
// them reaches 2.5e-5 N m (2.5e-6 of the range), which is more than 1e-4 of u
// wherever |u| is below 0.25 N m and the terms cancel (1.3e-3 of u at
// u = 4.6e-3 N m). Compared to 1e-4 of 1 N m there (a tenth of the range):
// 1e-4 N m.
template <>
constexpr double u_floor<flexible_joint::Params<double>> = 1;

// The linear designs at an equilibrium: states around it, as far as the laws hold them.
template <typename Scalar>
cart_pole_lqr::StateVector<Scalar> cart_pole_lqr_region(Sequence& s) noexcept {
    // The pendulum 0.3 to 0.9 rad off the upright, either side, the cart within
    // 0.2 m and 0.5 m/s, the pendulum's rate within 0.5 rad/s: u = u* - K (x - x*)
    // is a sum of terms up to 40 N, and where they cancel to a u near 0 float's
    // error relative to |u| (test_float's bound) is that of the terms, 1e-3 of
    // |u| one state in 10^4 over a box around the upright. Here the angle's
    // term dominates and |u| stays above 5 N.
    cart_pole_lqr::StateVector<Scalar> x{};
    const double angle = s.uniform<double>(0.3, 0.9);
    x[0] = s.uniform<Scalar>(-0.2, 0.2);
    x[1] = s.uniform<Scalar>(-0.5, 0.5);
    x[2] = static_cast<Scalar>(s.uniform<double>(0, 1) < 0.5 ? -angle : angle);
    x[3] = s.uniform<Scalar>(-0.5, 0.5);
    return x;
}

template <typename Scalar>
tora_lqr::StateVector<Scalar> tora_lqr_region(Sequence& s) noexcept {
    // Normalised cart displacements up to 5, any rotor angle, rates up to 2.
    const double scale[4] = {5, 2, 3.14159, 2};
    tora_lqr::StateVector<Scalar> x{};
    for (int i = 0; i < 4; ++i) x[i] = s.uniform<Scalar>(-scale[i], scale[i]);
    return x;
}

template <typename Scalar>
acrobot_lqr::StateVector<Scalar> acrobot_lqr_region(Sequence& s) noexcept {
    // The arm 0.1 to 0.3 rad off the upright (q1 = pi/2), either side, the
    // elbow within 0.02 rad, the rates within 0.1 rad/s: as for the cart-pole,
    // the shoulder's term (gain 310) dominates, so u does not cancel to near 0,
    // where float's error relative to |u| would be that of the terms.
    acrobot_lqr::StateVector<Scalar> x{};
    const double tilt = s.uniform<double>(0.1, 0.3);
    x[0] = static_cast<Scalar>(1.5707963267948966 + (s.uniform<double>(0, 1) < 0.5 ? -tilt : tilt));
    x[1] = s.uniform<Scalar>(-0.02, 0.02);
    for (int i = 2; i < 4; ++i) x[i] = s.uniform<Scalar>(-0.1, 0.1);
    return x;
}

template <typename Scalar>
pvtol_hover::StateVector<Scalar> pvtol_hover_region(Sequence& s) noexcept {
    // The roll 0.2 to 0.5 rad off level, either side, the rest within 0.05 of
    // hover: the roll's terms dominate both inputs (as for the cart-pole, so
    // that u does not cancel to near 0).
    pvtol_hover::StateVector<Scalar> x{};
    for (int i = 0; i < 6; ++i) x[i] = s.uniform<Scalar>(-0.05, 0.05);
    const double roll = s.uniform<double>(0.2, 0.5);
    x[4] = static_cast<Scalar>(s.uniform<double>(0, 1) < 0.5 ? -roll : roll);
    return x;
}

// The dynamic-extension examples: positions of a few metres, headings and
// velocities of either sign, attitudes within 0.5 rad of level.
template <typename Scalar>
unicycle::StateVector<Scalar> unicycle_region(Sequence& s) noexcept {
    return {{s.uniform<Scalar>(-5, 5), s.uniform<Scalar>(-5, 5), s.uniform<Scalar>(-3.14, 3.14)}};
}

template <typename Scalar>
pvtol::StateVector<Scalar> pvtol_region(Sequence& s) noexcept {
    return {{s.uniform<Scalar>(-2, 2), s.uniform<Scalar>(-2, 2), s.uniform<Scalar>(-0.5, 0.5), s.uniform<Scalar>(-1, 1),
             s.uniform<Scalar>(-1, 1), s.uniform<Scalar>(-1, 1)}};
}

template <typename Scalar>
quadrotor::StateVector<Scalar> quadrotor_region(Sequence& s) noexcept {
    quadrotor::StateVector<Scalar> x{};
    for (int i = 0; i < 3; ++i) x[i] = s.uniform<Scalar>(-2, 2);
    for (int i = 3; i < 6; ++i) x[i] = s.uniform<Scalar>(-0.5, 0.5);
    for (int i = 6; i < quadrotor::kStates; ++i) x[i] = s.uniform<Scalar>(-1, 1);
    return x;
}

}  // namespace ctrlgen::test
