// Method `pid` on any output (synthesis/pid.cpp), generated for three plants
// of specs/: the tank's level (a PI; Torricelli's sqrt outflow), the DC
// motor's speed (a PID, relative degree 2, Coulomb friction) and the heated
// block's thermistor resistance (a reverse-acting PI on a transcendental
// output). Checked here:
//   - step() against the hand-derived exact discretisation at random points:
//     integral+ = integral + dt (y_d - y), filtered+ = exp(-dt/Tf) filtered +
//     (1 - exp(-dt/Tf)) y, and u = offset + kp e + ki integral - kd (y -
//     filtered)/Tf, with the offset the plant's input at its operating point,
//     computed here from the plant's equations;
//   - anti-windup: while the input is at its limit the integral holds, so it
//     stays bounded when the set point is out of reach, and the loop recovers
//     from the limit far sooner than the same PID integrating throughout;
//   - bumpless mode changes: u is continuous where the law enters and leaves
//     its saturated mode, a fault leaves the memory as it was (u after it is u
//     before it), a hand-over from a manual input with the memory set from it
//     starts at that input, and a step of the set point moves u by kp times
//     the step with the derivative on the measurement (kd/Tf more on the error);
//   - each loop in closed loop against the generated nonlinear plant, sampled,
//     in double and float; and the textbook Van de Vusse reactor
//     (tests/textbook/) held by a PI as GiNaC evaluates the law;
//   - the refusals a control engineer reads: gains of the wrong sign for the
//     high-frequency gain, an output the input does not reach, a gain that
//     vanishes at the operating point, filter keys without a derivative; the
//     warnings of a relative degree of 3 and of a non-minimum-phase output;
//     and `pid` with the coil pair's keys is `biased_pid`.
#include "dc_motor_speed/model.hpp"
#include "dc_motor_speed/speed_pid.hpp"
#include "dc_motor_speed/speed_pid_on_error.hpp"
#include "tank_level/level_pi.hpp"
#include "tank_level/model.hpp"
#include "thermal_plant/model.hpp"
#include "thermal_plant/temperature_pi.hpp"

#include "emit/cpp_emitter.hpp"
#include "pipeline.hpp"
#include "spec/parse.hpp"
#include "spec/spec_file.hpp"
#include "support.hpp"
#include "symbolic/calculus.hpp"
#include "synthesis/law.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <string>

namespace {

namespace tank = tank_level;
namespace motor = dc_motor_speed;
namespace thermal = thermal_plant;

// The plant over one control period dt with u held, by `substeps` RK4 steps.
template <typename Scalar, int N, typename Rate>
ctrlgen::Vector<Scalar, N> hold(const Rate& rate, ctrlgen::Vector<Scalar, N> x, Scalar dt, int substeps) {
    const Scalar h = dt / static_cast<Scalar>(substeps);
    for (int k = 0; k < substeps; ++k) x = ctrlgen::rk4_step(rate, Scalar(0), x, h);
    return x;
}

// The motor's voltage at its operating point w = 1 rad/s, from its equations:
// the current holds the friction, i = (bf w + Tc tanh(w/ws))/Km, and the
// voltage drives it against R and the back-EMF.
double motor_voltage_at(double w) {
    const motor::Params<double> p{};
    const double i = (p.bf * w + p.Tc * std::tanh(w / p.ws)) / p.Km;
    return p.R * i + p.Km * w;
}

TEST(PidOutput, StepIsTheExactHoldOfTheIntegralAndTheFilter) {
    namespace law = motor::speed_pid;
    const motor::Params<double> p{};
    law::Gains<double> c{};
    c.v_low = -1e9;  // no saturation here: the hold itself is tested
    c.v_high = 1e9;
    // The spec's gains [100, 200, 10] and filter_n = 10: Td = kd/kp = 0.1 s, Tf = Td/10.
    const double tf = 0.01;
    EXPECT_NEAR(c.offset, motor_voltage_at(1.0), 1e-9 * motor_voltage_at(1.0));
    std::mt19937 random(23);
    std::uniform_real_distribution<double> any(-2, 2), period(1e-4, 0.05);
    for (int trial = 0; trial < 200; ++trial) {
        law::Memory<double> memory{};
        memory.integral = any(random);
        memory.filtered = any(random);
        const double integral = memory.integral, filtered = memory.filtered;
        const law::MeasurementVector<double> y{{any(random)}};
        law::Reference<double> r{};
        r.speed[0] = any(random);
        const double dt = period(random);
        const auto out = law::step(p, c, y, r, memory, dt);
        ASSERT_EQ(out.mode, law::Mode::automatic);
        const double e = r.speed[0] - y[0];
        const double u = c.offset + c.kp * e + c.ki * integral - c.kd * (y[0] - filtered) / tf;
        EXPECT_NEAR(out.u[0], u, 1e-11 * (1 + std::abs(u)));
        EXPECT_NEAR(memory.integral, integral + dt * e, 1e-13 * (1 + std::abs(integral)));
        const double decay = std::exp(-dt / tf);
        EXPECT_NEAR(memory.filtered, decay * filtered + (1 - decay) * y[0], 1e-13 * (1 + std::abs(filtered) + std::abs(y[0])));
    }
}

// With the derivative on the error the filter low-passes e = y_d - y:
// filtered+ = exp(-dt/Tf) filtered + (1 - exp(-dt/Tf)) e, and the term is
// +kd (e - filtered)/Tf.
TEST(PidOutput, DerivativeOnTheErrorFiltersTheError) {
    namespace law = motor::speed_pid_on_error;
    const motor::Params<double> p{};
    law::Gains<double> c{};
    c.v_low = -1e9;
    c.v_high = 1e9;
    const double tf = 0.01;
    std::mt19937 random(29);
    std::uniform_real_distribution<double> any(-2, 2), period(1e-4, 0.05);
    for (int trial = 0; trial < 100; ++trial) {
        law::Memory<double> memory{};
        memory.integral = any(random);
        memory.filtered = any(random);
        const double integral = memory.integral, filtered = memory.filtered;
        const law::MeasurementVector<double> y{{any(random)}};
        law::Reference<double> r{};
        r.speed[0] = any(random);
        const double dt = period(random), e = r.speed[0] - y[0];
        const auto out = law::step(p, c, y, r, memory, dt);
        const double u = c.offset + c.kp * e + c.ki * integral + c.kd * (e - filtered) / tf;
        EXPECT_NEAR(out.u[0], u, 1e-11 * (1 + std::abs(u)));
        EXPECT_NEAR(memory.integral, integral + dt * e, 1e-13 * (1 + std::abs(integral)));
        const double decay = std::exp(-dt / tf);
        EXPECT_NEAR(memory.filtered, decay * filtered + (1 - decay) * e, 1e-13 * (1 + std::abs(filtered) + std::abs(e)));
    }
}

TEST(PidOutput, PiHasNoDerivativeStateAndHoldsItsIntegralAtTheLimit) {
    namespace law = tank::level_pi;
    static_assert(law::kControllerStates == 1, "a PI: the integral only");
    const tank::Params<double> p{};
    const law::Gains<double> c{};
    // The inflow that holds 1 m: a sqrt(2 g h).
    EXPECT_NEAR(c.offset, p.a * std::sqrt(2 * p.g0 * 1.0), 1e-10);
    std::mt19937 random(5);
    std::uniform_real_distribution<double> level(0.9, 1.1), integral(-1, 1);
    int saturated = 0, free = 0;
    for (int trial = 0; trial < 400; ++trial) {
        law::Memory<double> memory{};
        memory.integral = integral(random);
        const double before = memory.integral;
        const law::MeasurementVector<double> y{{level(random)}};
        law::Reference<double> r{};
        r.level[0] = level(random);
        const auto out = law::step(p, c, y, r, memory, 0.1);
        const double u = c.offset + c.kp * (r.level[0] - y[0]) + c.ki * before;
        if (u < c.q_low || u > c.q_high) {
            ++saturated;
            EXPECT_EQ(out.mode, law::Mode::automatic_saturated);
            EXPECT_EQ(out.u[0], u < c.q_low ? c.q_low : c.q_high);
            EXPECT_EQ(memory.integral, before) << "the integral holds at the limit";
        } else {
            ++free;
            EXPECT_EQ(out.mode, law::Mode::automatic);
            EXPECT_NEAR(out.u[0], u, 1e-15);
            EXPECT_NEAR(memory.integral, before + 0.1 * (r.level[0] - y[0]), 1e-15);
        }
    }
    EXPECT_GT(saturated, 50);
    EXPECT_GT(free, 50);
}

// The tank with a set point out of reach for `hold_time` (6 m: the pump's
// 0.05 m^3/s holds at most 5.09 m), then 1.5 m. With `windup` the integral
// integrates at the limit too. Returns the time after the change until the
// level stays within 2 cm of 1.5 m, and the largest |ki integral|.
struct Recovery {
    double time = 0, largest_integral_action = 0;
};
Recovery tank_recovery(bool windup, double hold_time) {
    namespace law = tank::level_pi;
    const tank::Params<double> p{};
    const law::Gains<double> c{};
    law::Memory<double> memory{};
    tank::StateVector<double> x{{1.0}};
    const double dt = 0.1;
    Recovery result;
    double settled_since = -1;
    const auto rate = [&](double, const tank::StateVector<double>& s, const tank::InputVector<double>& u) {
        return tank::rate(p, s, u, tank::DisturbanceVector<double>{});
    };
    for (long k = 0; k * dt < hold_time + 3000; ++k) {
        const double t = static_cast<double>(k) * dt;
        law::Reference<double> r{};
        r.level[0] = t < hold_time ? 6.0 : 1.5;
        const auto y = tank::outputs(p, x);
        const double integral = memory.integral;
        const auto out = law::step(p, c, y, r, memory, dt);
        if (windup) memory.integral = integral + dt * (r.level[0] - y[0]);
        result.largest_integral_action = std::max(result.largest_integral_action, std::abs(c.ki * memory.integral));
        x = hold<double, 1>([&](double tau, const tank::StateVector<double>& s) { return rate(tau, s, out.u); }, x, dt, 4);
        if (t >= hold_time) {
            if (std::abs(x[0] - 1.5) < 0.02) {
                if (settled_since < 0) settled_since = t - hold_time;
            } else {
                settled_since = -1;
            }
        }
    }
    result.time = settled_since < 0 ? std::numeric_limits<double>::infinity() : settled_since;
    return result;
}

TEST(PidOutput, AntiWindupKeepsTheIntegralBoundedAndRecoversSooner) {
    const tank::level_pi::Gains<double> c{};
    const Recovery held = tank_recovery(false, 600), wound = tank_recovery(true, 600);
    // Held at the limit, the integral's share of the inflow never exceeds the
    // pump's range; integrating at the limit, it grows with the time there.
    EXPECT_LE(held.largest_integral_action, c.q_high - c.q_low);
    EXPECT_GT(wound.largest_integral_action, 10 * (c.q_high - c.q_low));
    // With the pump off the tank drains from its 5.09 m limit to 1.5 m in
    // 2 A (sqrt(5.09) - sqrt(1.5))/(a sqrt(2 g)) = 47 s; the PI then settles
    // (poles near -0.2 1/s). Wound up, the integral must first unwind.
    EXPECT_LT(held.time, 150.0);
    EXPECT_GT(wound.time, 3 * held.time);
}

// The motor from rest to 1 rad/s: the step saturates the voltage at first.
// Every change between the modes automatic and automatic_saturated moves u
// by no more than the unclamped law v = offset + kp e + ki integral - kd D
// moved over that period (the clamp is continuous: u leaves the limit where v
// crosses it), and that is a small part of the range.
TEST(PidOutput, SaturationIsEnteredAndLeftWithoutABump) {
    namespace law = motor::speed_pid;
    const motor::Params<double> p{};
    const law::Gains<double> c{};
    law::Memory<double> memory{};
    memory.filtered = 0;  // a bumpless start from rest: the filter at the first measurement
    motor::StateVector<double> x{{0, 0}};
    const double dt = 1e-3, tf = 0.01;
    law::Reference<double> r{};
    r.speed[0] = 1;
    int changes = 0;
    double previous_u = 0, previous_v = 0;
    law::Mode previous_mode = law::Mode::fault;
    for (int k = 0; k < 3000; ++k) {
        const auto y = motor::outputs(p, x);
        const double v = c.offset + c.kp * (r.speed[0] - y[0]) + c.ki * memory.integral - c.kd * (y[0] - memory.filtered) / tf;
        const auto out = law::step(p, c, y, r, memory, dt);
        if (k > 0 && out.mode != previous_mode) {
            ++changes;
            EXPECT_LE(std::abs(out.u[0] - previous_u), std::abs(v - previous_v) + 1e-12) << "at t = " << k * dt;
            EXPECT_LE(std::abs(out.u[0] - previous_u), 0.05 * (c.v_high - c.v_low)) << "at t = " << k * dt;
        }
        previous_u = out.u[0];
        previous_v = v;
        previous_mode = out.mode;
        x = hold<double, 2>([&](double, const motor::StateVector<double>& s) {
            return motor::rate(p, s, out.u, motor::DisturbanceVector<double>{});
        }, x, dt, 2);
    }
    EXPECT_GE(changes, 1) << "the step should saturate the voltage";
    EXPECT_NEAR(x[0], 1.0, 1e-3);
}

// A fault (a sensor's NaN) returns u = 0 and leaves the memory as it was:
// when the measurement returns, the law goes on from where it stopped.
TEST(PidOutput, AFaultLeavesTheMemoryAsItWas) {
    namespace law = motor::speed_pid;
    const motor::Params<double> p{};
    const law::Gains<double> c{};
    law::Memory<double> memory{};
    law::Reference<double> r{};
    r.speed[0] = 1;
    const law::MeasurementVector<double> y{{0.9}};
    for (int k = 0; k < 100; ++k) law::step(p, c, y, r, memory, 1e-3);
    const law::Memory<double> before = memory;
    const auto resumed = law::control(p, c, y, r, memory);
    for (int k = 0; k < 20; ++k) {
        const auto out = law::step(p, c, law::MeasurementVector<double>{{std::nan("")}}, r, memory, 1e-3);
        EXPECT_EQ(out.mode, law::Mode::fault);
        EXPECT_EQ(out.u[0], 0.0);
    }
    EXPECT_EQ(memory.integral, before.integral);
    EXPECT_EQ(memory.filtered, before.filtered);
    EXPECT_EQ(law::step(p, c, y, r, memory, 1e-3).u[0], resumed.u[0]);
}

// The laws have no manual mode: firmware that drove the input by hand (u_m)
// hands over to the PID by setting its memory so that the law's first u is
// u_m (docs/spec-format.md, method `pid`): the filter at the measurement (no
// derivative) and ki integral = u_m - offset - kp e. The first automatic u is
// then u_m, and the next ones move from it as the plant does.
TEST(PidOutput, HandOverFromManualIsBumpless) {
    namespace law = motor::speed_pid;
    const motor::Params<double> p{};
    const law::Gains<double> c{};
    motor::StateVector<double> x{{0, 0}};
    const double dt = 1e-3, manual = 8.0;  // volts, by hand: the motor settles at about 0.6 rad/s
    auto plant_period = [&](double u) {
        x = hold<double, 2>([&](double, const motor::StateVector<double>& s) {
            return motor::rate(p, s, motor::InputVector<double>{{u}}, motor::DisturbanceVector<double>{});
        }, x, dt, 2);
    };
    for (int k = 0; k < 2000; ++k) plant_period(manual);
    law::Reference<double> r{};
    r.speed[0] = 1;
    const auto y = motor::outputs(p, x);
    // Handed over with the memory's defaults instead, the law jumps (to the limit here).
    EXPECT_GT(std::abs(law::control(p, c, y, r, law::Memory<double>{}).u[0] - manual), 5.0);
    law::Memory<double> memory{};
    memory.filtered = y[0];
    memory.integral = (manual - c.offset - c.kp * (r.speed[0] - y[0])) / c.ki;
    double previous = manual, largest_change = 0;
    for (int k = 0; k < 200; ++k) {
        const auto out = law::step(p, c, motor::outputs(p, x), r, memory, dt);
        if (k == 0) EXPECT_NEAR(out.u[0], manual, 1e-12 * manual);
        largest_change = std::max(largest_change, std::abs(out.u[0] - previous));
        previous = out.u[0];
        plant_period(out.u[0]);
    }
    // What the plant moves in a period: kp dw + kd d(dw_f/dt) + ki e dt, a fraction of a volt here.
    EXPECT_LT(largest_change, 0.5);
}

// A step dr of the set point at the same measurement and memory moves u by
// kp dr with the derivative on the measurement, and by (kp + kd/Tf) dr with
// it on the error (the filtered derivative of the error jumps by dr/Tf).
TEST(PidOutput, DerivativeOnTheMeasurementDoesNotKickAtASetPointStep) {
    const motor::Params<double> p{};
    motor::speed_pid::Gains<double> c{};
    motor::speed_pid_on_error::Gains<double> ce{};
    c.v_low = ce.v_low = -1e9;
    c.v_high = ce.v_high = 1e9;
    const double tf = 0.01, dr = 0.01;
    std::mt19937 random(11);
    std::uniform_real_distribution<double> any(-2, 2);
    for (int trial = 0; trial < 50; ++trial) {
        const motor::speed_pid::MeasurementVector<double> y{{any(random)}};
        motor::speed_pid::Memory<double> m{};
        m.integral = any(random);
        m.filtered = any(random);
        motor::speed_pid_on_error::Memory<double> me{};
        me.integral = m.integral;
        me.filtered = any(random);
        motor::speed_pid::Reference<double> r{}, stepped{};
        r.speed[0] = any(random);
        stepped.speed[0] = r.speed[0] + dr;
        const double kick = motor::speed_pid::control(p, c, y, stepped, m).u[0] - motor::speed_pid::control(p, c, y, r, m).u[0];
        EXPECT_NEAR(kick, c.kp * dr, 1e-9);
        motor::speed_pid_on_error::Reference<double> re{}, steppede{};
        re.speed[0] = r.speed[0];
        steppede.speed[0] = stepped.speed[0];
        const double kick_e = motor::speed_pid_on_error::control(p, ce, y, steppede, me).u[0] -
                              motor::speed_pid_on_error::control(p, ce, y, re, me).u[0];
        EXPECT_NEAR(kick_e, (ce.kp + ce.kd / tf) * dr, 1e-9);
    }
}

// ---- closed loops against the generated plants, double and float ----------

// The tank from 1 m to 1.5 m, then to 0.8 m: the level's error at the end of
// each 400 s (the PI's poles near -0.2 1/s, slower where the pump saturates).
template <typename Scalar>
std::pair<double, double> tank_loop() {
    namespace law = tank::level_pi;
    const tank::Params<Scalar> p{};
    const law::Gains<Scalar> c{};
    law::Memory<Scalar> memory{};
    tank::StateVector<Scalar> x{{Scalar(1)}};
    const Scalar dt = Scalar(0.1);
    std::pair<double, double> errors;
    for (int k = 0; k < 8000; ++k) {
        law::Reference<Scalar> r{};
        r.level[0] = k < 4000 ? Scalar(1.5) : Scalar(0.8);
        const auto out = law::step(p, c, tank::outputs(p, x), r, memory, dt);
        x = hold<Scalar, 1>([&](Scalar, const tank::StateVector<Scalar>& s) {
            return tank::rate(p, s, out.u, tank::DisturbanceVector<Scalar>{});
        }, x, dt, 4);
        if (k == 3999) errors.first = std::abs(static_cast<double>(x[0]) - 1.5);
    }
    errors.second = std::abs(static_cast<double>(x[0]) - 0.8);
    return errors;
}

TEST(PidOutput, TankLevelFollowsItsSetPoints) {
    const auto d = tank_loop<double>();
    EXPECT_LT(d.first, 1e-3);
    EXPECT_LT(d.second, 1e-3);
    const auto f = tank_loop<float>();
    EXPECT_LT(f.first, 1e-3);
    EXPECT_LT(f.second, 1e-3);
}

// The motor from rest to 1 rad/s, a load torque TL = 0.03 N m from t = 5 s:
// the speed's error just before the load and at t = 10 s, and the integral
// then, which must hold the load: ki integral = R TL/Km, the voltage that
// drives the current TL/Km (the speed, and so the friction and back-EMF, back
// at their values).
struct MotorRun {
    double error_before_load = 0, error_after = 0, integral = 0;
};
template <typename Scalar>
MotorRun motor_loop() {
    namespace law = motor::speed_pid;
    const motor::Params<Scalar> p{};
    const law::Gains<Scalar> c{};
    law::Memory<Scalar> memory{};
    memory.filtered = Scalar(0);  // the filter at the first measurement: no derivative kick at the start
    motor::StateVector<Scalar> x{{Scalar(0), Scalar(0)}};
    const Scalar dt = Scalar(1e-3);
    law::Reference<Scalar> r{};
    r.speed[0] = Scalar(1);
    MotorRun run;
    for (int k = 0; k < 10000; ++k) {
        const motor::DisturbanceVector<Scalar> load{{k < 5000 ? Scalar(0) : Scalar(0.03)}};
        const auto out = law::step(p, c, motor::outputs(p, x), r, memory, dt);
        x = hold<Scalar, 2>([&](Scalar, const motor::StateVector<Scalar>& s) { return motor::rate(p, s, out.u, load); }, x,
                            dt, 2);
        if (k == 4999) run.error_before_load = std::abs(static_cast<double>(x[0]) - 1);
    }
    run.error_after = std::abs(static_cast<double>(x[0]) - 1);
    run.integral = static_cast<double>(memory.integral);
    return run;
}

TEST(PidOutput, MotorSpeedHoldsItsSetPointAgainstALoad) {
    const motor::Params<double> p{};
    const motor::speed_pid::Gains<double> c{};
    const double held = p.R * 0.03 / (p.Km * c.ki);
    const MotorRun d = motor_loop<double>();
    EXPECT_LT(d.error_before_load, 1e-5);
    EXPECT_LT(d.error_after, 1e-5);
    EXPECT_NEAR(d.integral, held, 1e-4 * held);
    const MotorRun f = motor_loop<float>();
    EXPECT_LT(f.error_before_load, 1e-4);
    EXPECT_LT(f.error_after, 1e-4);
    EXPECT_NEAR(f.integral, held, 1e-2 * held);
}

// The block from 350 K to 360 K, the set point given as the thermistor's
// resistance at 360 K: the temperature's error after 3000 s.
template <typename Scalar>
double thermal_loop() {
    namespace law = thermal::temperature_pi;
    const thermal::Params<Scalar> p{};
    const law::Gains<Scalar> c{};
    law::Memory<Scalar> memory{};
    thermal::StateVector<Scalar> x{{Scalar(350)}};
    law::Reference<Scalar> r{};
    r.R_th[0] = p.R0 * std::exp(p.B * (Scalar(1) / Scalar(360) - Scalar(1) / p.T0));
    for (int k = 0; k < 3000; ++k) {
        const auto out = law::step(p, c, thermal::outputs(p, x), r, memory, Scalar(1));
        x = hold<Scalar, 1>([&](Scalar, const thermal::StateVector<Scalar>& s) {
            return thermal::rate(p, s, out.u, thermal::DisturbanceVector<Scalar>{});
        }, x, Scalar(1), 2);
    }
    return std::abs(static_cast<double>(x[0]) - 360);
}

TEST(PidOutput, ThermistorLoopHoldsTheTemperature) {
    EXPECT_LT(thermal_loop<double>(), 0.01);
    EXPECT_LT(thermal_loop<float>(), 0.05);
}

// ---- refusals and the two PIDs' names -------------------------------------

std::string spec_text(const std::string& name) { return ctrlgen::read_spec_text(ctrlgen::test::spec_path(name)); }

// The message of compiling `text` (as FILE), or "" when it compiles.
std::string refusal(const std::string& text, const std::string& file = "plant.toml") {
    try {
        ctrlgen::compile_model(ctrlgen::parse_spec(text, file));
    } catch (const ctrlgen::SpecError& e) {
        return e.what();
    }
    return "";
}

// The 1-based line of the first occurrence of `needle` in `text`.
int line_of(const std::string& text, const std::string& needle) {
    const size_t at = text.find(needle);
    return at == std::string::npos ? -1 : 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

TEST(PidOutput, GainsOfTheWrongSignAreRefusedAtTheirLine) {
    std::string text = spec_text("thermal_plant.toml");
    const std::string given = "gains    = [-0.44, -0.0087, 0]";
    ASSERT_NE(text.find(given), std::string::npos);
    text.replace(text.find(given), given.size(), "gains    = [0.44, 0.0087, 0]");
    const std::string message = refusal(text, "thermal_plant.toml");
    EXPECT_NE(message.find(fmt::format("thermal_plant.toml:{}:", line_of(text, "gains    = [0.44"))), std::string::npos) << message;
    EXPECT_NE(message.find("key `gains`"), std::string::npos) << message;
    EXPECT_NE(message.find("kp = 0.44 has the wrong sign"), std::string::npos) << message;
    EXPECT_NE(message.find("L_g h = -0.0905988"), std::string::npos) << message;  // -(B/T^2) R_th/C at 350 K
    EXPECT_NE(message.find("reverse-acting"), std::string::npos) << message;
    // One gain of the wrong sign is enough.
    text.replace(text.find("gains    = [0.44"), std::string("gains    = [0.44, 0.0087, 0]").size(), "gains    = [-0.44, 0.0087, 0]");
    EXPECT_NE(refusal(text).find("ki = 0.0087 has the wrong sign"), std::string::npos);
}

const std::string kTwoLags = R"(name = "lags"

[[state]]
name = "x1"
rate = "-x1 + u"

[[state]]
name = "x2"
rate = "-x2"

[[input]]
name = "u"

[[output]]
name = "y1"
expr = "x1"

[[output]]
name = "y2"
expr = "x2"

[[controller]]
name   = "c"
method = "pid"
output = "y2"
gains  = [1, 1, 0]
)";

TEST(PidOutput, AnOutputTheInputDoesNotReachIsRefused) {
    const std::string message = refusal(kTwoLags);
    EXPECT_NE(message.find(fmt::format("plant.toml:{}: [[controller]] `c`: key `output`", line_of(kTwoLags, "output = \"y2\""))),
              std::string::npos) << message;
    EXPECT_NE(message.find("does not respond to input `u`"), std::string::npos) << message;
    // With two outputs the PID must be told which.
    std::string unnamed = kTwoLags;
    unnamed.erase(unnamed.find("output = \"y2\"\n"), std::string("output = \"y2\"\n").size());
    EXPECT_NE(refusal(unnamed).find("the model has 2 outputs: name the one the PID measures with `output`"), std::string::npos);
    // y1 it reaches: generated.
    std::string reached = kTwoLags;
    reached.replace(reached.find("\"y2\"\ngains"), 4, "\"y1\"");
    EXPECT_EQ(refusal(reached), "");
}

TEST(PidOutput, AGainThatVanishesAtTheOperatingPointIsRefused) {
    // x' = -x + x u: u acts through x, which is 0 where y = x is held.
    const std::string text = R"(name = "bilinear"

[[state]]
name = "x"
rate = "-x + x*u"

[[input]]
name = "u"

[[output]]
name = "y"
expr = "x"

[[controller]]
name   = "c"
method = "pid"
gains  = [1, 1, 0]
)";
    const std::string message = refusal(text);
    EXPECT_NE(message.find("key `gains`: `u` does not act on `y` at the operating point"), std::string::npos) << message;
}

TEST(PidOutput, FilterKeysNeedADerivative) {
    std::string text = spec_text("tank_level.toml");
    text.replace(text.find("tracking = true"), std::string("tracking = true").size(), "tracking = true\nfilter_time = 0.5");
    EXPECT_NE(refusal(text).find("key `filter_time`: the derivative gain kd is 0: there is no derivative to filter"), std::string::npos);
}

// A key of the coil pair's PID makes `pid` that PID; where it does not fit,
// the refusal says which PID the key chose.
TEST(PidOutput, ACoilPairKeyOnAnotherPlantSaysWhichPidItChose) {
    std::string text = spec_text("tank_level.toml");
    text.replace(text.find("tracking = true"), std::string("tracking = true").size(), "tracking = true\nbandwidth = 0.2");
    const std::string message = refusal(text);
    EXPECT_NE(message.find("(method `pid` with the key `bandwidth` is the coil pair's biased PID, `biased_pid`"), std::string::npos)
        << message;
}

// A zero gain leaves its term and its state out: [kp, 0, kd] is a PD, with
// the filter only; with kp = 0 the filter needs its time constant.
TEST(PidOutput, AZeroGainLeavesItsTermOut) {
    std::string text = spec_text("dc_motor_speed.toml");
    const std::string given = "gains    = [100, 200, 10]";
    text.replace(text.find(given), given.size(), "gains    = [100, 0, 10]");
    const ctrlgen::Compiled compiled = ctrlgen::compile_model(ctrlgen::parse_spec(text, "dc_motor_speed.toml"));
    const ctrlgen::Law& pd = compiled.laws[0];
    ASSERT_EQ(pd.states.size(), 1u);
    EXPECT_EQ(pd.states[0].name, "filtered");
    for (const ctrlgen::LawParameter& q : pd.parameters) EXPECT_NE(q.name, "ki");
    EXPECT_EQ(pd.doc.substr(0, 2), "PD");
    std::string no_kp = spec_text("dc_motor_speed.toml");
    no_kp.replace(no_kp.find(given), given.size(), "gains    = [0, 200, 10]");
    EXPECT_NE(refusal(no_kp).find("with kp = 0 the derivative time kd/kp is undefined"), std::string::npos);
}

TEST(PidOutput, RelativeDegreeThreeIsWarned) {
    const std::string text = R"(name = "chain"

[[state]]
name = "x1"
rate = "-x1 + x2"

[[state]]
name = "x2"
rate = "-x2 + x3"

[[state]]
name = "x3"
rate = "-x3 + u"

[[input]]
name = "u"

[[output]]
name = "y"
expr = "x1"

[[controller]]
name   = "c"
method = "pid"
gains  = [0.5, 0.2, 0.5]
)";
    const ctrlgen::Compiled compiled = ctrlgen::compile_model(ctrlgen::parse_spec(text, "chain.toml"));
    ASSERT_EQ(compiled.laws.size(), 1u);
    ASSERT_EQ(compiled.laws[0].warnings.size(), 1u);
    EXPECT_NE(compiled.laws[0].warnings[0].find("relative degree 3"), std::string::npos);
}

// The textbook corpus's Van de Vusse reactors (tests/textbook/) with a PI in
// place of their controller: the output CB - CBs regulated to 0. Raising the
// dilution lowers CB (L_g h = -CB): a reverse-acting loop, negative gains.
std::string van_de_vusse_with_pi(const std::string& spec, const std::string& gains) {
    std::string text = ctrlgen::read_spec_text(std::string(CTRLGEN_SOURCE_DIR) + "/tests/textbook/" + spec);
    const size_t at = text.find("[[controller]]");
    EXPECT_NE(at, std::string::npos);
    return text.substr(0, at) + "[[controller]]\nname   = \"pi\"\nmethod = \"pid\"\ngains  = " + gains + "\n";
}

// At the minimum-phase point (CB = 1.2, zero dynamics -1.757) the PI holds CB:
// from CB = 1.0 the loop, simulated with the law as GiNaC evaluates it
// (evaluate(), the reference of the generated code) against the spec's
// rate, settles at 1.2 with the integral supplying the dilution's change
// from the offset. The law regulates (no reference), its states linear: the
// header's step() is the exact hold.
TEST(PidOutput, TextbookReactorHoldsItsConcentration) {
    const ctrlgen::Compiled compiled =
        ctrlgen::compile_model(ctrlgen::parse_spec(van_de_vusse_with_pi("van_de_vusse.toml", "[-2, -10, 0]"), "van_de_vusse.toml"));
    ASSERT_EQ(compiled.laws.size(), 1u);
    const ctrlgen::Model& m = compiled.model;
    const ctrlgen::Law& law = compiled.laws[0];
    EXPECT_TRUE(law.warnings.empty());
    EXPECT_NE(ctrlgen::controller_header(m, law).find("ctrlgen::zero_order_hold"), std::string::npos);
    ASSERT_EQ(law.states.size(), 1u);
    const GiNaC::lst parameters = m.parameter_values();
    // The plant's and the PI's states together: CA, CB, integral.
    auto rates = [&](const std::array<double, 3>& s) {
        GiNaC::lst at = parameters;
        at.append(m.states[0].symbol == s[0]).append(m.states[1].symbol == s[1]);
        GiNaC::lst point = parameters;
        point.append(law.measurements[0].symbol == ctrlgen::to_double(m.outputs[0].expr, at));
        point.append(law.states[0].symbol == s[2]);
        for (const ctrlgen::LawParameter& q : law.parameters) point.append(q.symbol == q.value);
        const ctrlgen::LawValue v = ctrlgen::evaluate(law, point);
        at.append(m.inputs[0].symbol == v.outputs[0]);
        return std::array<double, 3>{ctrlgen::to_double(m.rate(0, 0), at), ctrlgen::to_double(m.rate(1, 0), at), v.state_rates[0]};
    };
    std::array<double, 3> s{5.5362186, 1.0, 0};
    const double h = 0.02;  // min
    for (int k = 0; k < 600; ++k) {  // RK4, 12 min
        auto add = [](std::array<double, 3> a, const std::array<double, 3>& b, double f) {
            for (int i = 0; i < 3; ++i) a[i] += f * b[i];
            return a;
        };
        const auto k1 = rates(s), k2 = rates(add(s, k1, h / 2)), k3 = rates(add(s, k2, h / 2)), k4 = rates(add(s, k3, h));
        for (int i = 0; i < 3; ++i) s[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    EXPECT_NEAR(s[1], 1.2, 1e-4);
    EXPECT_NEAR(s[0], 5.5362186, 1e-3);  // the equilibrium's CA: the minimum-phase one
    EXPECT_NEAR(s[2], 0, 1e-3);          // the offset is the equilibrium's dilution: the integral returns to 0
}

// At the benchmark's point (CB = 1.117, zero dynamics +2.818) the output is
// non-minimum phase: generated, with the warning.
TEST(PidOutput, NonMinimumPhaseOutputIsWarned) {
    const ctrlgen::Compiled compiled =
        ctrlgen::compile_model(ctrlgen::parse_spec(van_de_vusse_with_pi("van_de_vusse_nmp.toml", "[-0.1, -0.1, 0]"), "van_de_vusse_nmp.toml"));
    ASSERT_EQ(compiled.laws.size(), 1u);
    ASSERT_EQ(compiled.laws[0].warnings.size(), 1u);
    EXPECT_NE(compiled.laws[0].warnings[0].find("non-minimum-phase output"), std::string::npos) << compiled.laws[0].warnings[0];
    EXPECT_NE(compiled.laws[0].warnings[0].find("2.81"), std::string::npos) << compiled.laws[0].warnings[0];
}

// `pid` with the coil pair's keys and `biased_pid` are one law: the headers
// differ in the method's name only.
TEST(PidOutput, PidWithTheCoilPairsKeysIsBiasedPid) {
    const std::string text = spec_text("amb_switching_axis.toml");
    std::string renamed = text;
    const std::string method = "method        = \"pid\"";
    ASSERT_NE(renamed.find(method), std::string::npos);
    renamed.replace(renamed.find(method), method.size(), "method        = \"biased_pid\"");
    const ctrlgen::Compiled old_name = ctrlgen::compile_model(ctrlgen::parse_spec(text, "amb_switching_axis.toml"));
    const ctrlgen::Compiled new_name = ctrlgen::compile_model(ctrlgen::parse_spec(renamed, "amb_switching_axis.toml"));
    // From the line that names the controller on: the banner above it has the spec's hash.
    auto header = [](const ctrlgen::Compiled& c) {
        for (const ctrlgen::Law& law : c.laws)
            if (law.name == "pid") {
                const std::string text = ctrlgen::controller_header(c.model, law);
                return text.substr(text.find("// Controller `pid`"));
            }
        return std::string();
    };
    std::string expected = header(old_name);
    ASSERT_FALSE(expected.empty());
    const std::string tag = "(method pid)";
    ASSERT_NE(expected.find(tag), std::string::npos);
    expected.replace(expected.find(tag), tag.size(), "(method biased_pid)");
    EXPECT_EQ(header(new_name), expected);
}

}  // namespace
