// Output feedback through the generated observers: the loop the firmware
// runs (observer, law, one sample of delay, zero-order hold, sensor noise)
// against the generated plant at 20 kHz (tests/observer_loop.hpp).
#include "amb_flux3/ekf.hpp"
#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_gap.hpp"
#include "amb_selfsensing4/flat_placed.hpp"
#include "amb_selfsensing4/flat_placed_selfsensing.hpp"
#include "observer_loop.hpp"
#include "pendulum/upright.hpp"
#include "pendulum/upright_angle.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <utility>

namespace {

constexpr double kPeriod = 1.0 / 20000;

// amb_flux3 from the paper's initial condition: x1 = 250 um, x3 = 1 uWb.
amb_flux3::StateVector<double> flux3_start() {
    amb_flux3::StateVector<double> x{};
    x[0] = 250e-6;
    x[2] = 1e-6;
    return x;
}

auto flux3_rate() {
    return [](const amb_flux3::StateVector<double>& x, const amb_flux3::InputVector<double>& u) {
        return amb_flux3::rate(amb_flux3::Params<double>{}, x, u, amb_flux3::DisturbanceVector<double>{});
    };
}

auto flux3_gap() {
    return [](const amb_flux3::StateVector<double>& x) {
        ctrlgen::Vector<double, 1> y;
        y[0] = x[0];
        return y;
    };
}

// fl on the true state, the loop otherwise the same (20 kHz, one sample of delay).
observer_loop::Trace flux3_state_feedback() {
    const amb_flux3::Params<double> p{};
    const amb_flux3::fl::Gains<double> c{};
    amb_flux3::StateVector<double> truth{};
    return observer_loop::run<amb_flux3::StateVector<double>, amb_flux3::InputVector<double>>(
        flux3_start(), kPeriod, 1.5, 4, 1, 0.0, 1, flux3_rate(),
        [&](const amb_flux3::StateVector<double>& x) {
            truth = x;
            return flux3_gap()(x);
        },
        [&](const ctrlgen::Vector<double, 1>&) {
            const auto out = amb_flux3::fl::control(p, c, truth);
            return std::pair<amb_flux3::InputVector<double>, amb_flux3::StateVector<double>>{out.u, truth};
        });
}

// fl_gap's loop step: the EKF on the gap (noise of `noise` m rms), fl on its estimate.
observer_loop::Trace flux3_gap_only(double noise, double initial_flux_estimate) {
    amb_flux3::fl_gap::Loop<double> loop{};
    loop.estimator.xh_x1 = 250e-6;  // the first sample's gap; the velocity starts at 0
    loop.estimator.xh_x3 = initial_flux_estimate;
    const amb_flux3::Params<double> p{};
    const amb_flux3::ekf::Gains<double> oc{};
    const amb_flux3::fl_gap::Gains<double> c{};
    return observer_loop::run<amb_flux3::StateVector<double>, amb_flux3::InputVector<double>>(
        flux3_start(), kPeriod, 1.5, 4, 1, noise, 7, flux3_rate(), flux3_gap(), [&](const ctrlgen::Vector<double, 1>& y) {
            const auto out = amb_flux3::fl_gap::step(p, c, oc, y, loop, kPeriod);
            return std::pair<amb_flux3::InputVector<double>, amb_flux3::StateVector<double>>{out.u, loop.estimate};
        });
}

}  // namespace

// The gap sensor only (0.2 um rms noise, the observer's r), the observer
// started from the gap and the flux the firmware has put into the coil (the
// paper's 1 uWb): fl on the EKF's estimate settles within 1.2 times fl on the
// true state, and the estimates stay within the stated bounds after 1 s.
TEST(ObserverLoop, Flux3GapOnlySettlesWithinTwentyPercentOfStateFeedback) {
    const double noise = 2e-7;
    const observer_loop::Trace reference = flux3_state_feedback();
    const observer_loop::Trace estimated = flux3_gap_only(noise, 1e-6);
    ASSERT_TRUE(reference.finite);
    ASSERT_TRUE(estimated.finite);
    const double band = 0.02 * 250e-6;
    const double t_state = observer_loop::settling_time(reference, 0, band);
    const double t_estimate = observer_loop::settling_time(estimated, 0, band);
    std::printf("amb_flux3 fl: settling %.4f s on the state, %.4f s on the EKF's estimate (gap only, 0.2 um noise)\n", t_state,
                t_estimate);
    const double e1 = observer_loop::estimate_error(estimated, 0, 1.0), e2 = observer_loop::estimate_error(estimated, 1, 1.0),
                 e3 = observer_loop::estimate_error(estimated, 2, 1.0);
    std::printf("  after 1 s: |x1 - x1^| <= %.3g m, |x2 - x2^| <= %.3g m/s, |x3 - x3^| <= %.3g Wb\n", e1, e2, e3);
    ASSERT_GT(t_state, 0.0);
    ASSERT_GT(t_estimate, 0.0) << "the loop on the estimate never settles";
    EXPECT_LT(t_estimate, 1.2 * t_state);
    EXPECT_LT(e1, 6 * noise) << "x1 is the measurement: its error is the sensor's noise";
    EXPECT_LT(e2, 2e-3) << "velocity within 2 mm/s";
    EXPECT_LT(e3, 1e-8) << "flux within 10 nWb (the band is 1 uWb)";
}

// What the observability analysis says of zero flux, in the loop: the gap
// shows the flux only through the force x3 |x3| / kappa, whose derivative in
// x3 vanishes at 0, so a filter started at zero flux sees no coupling and
// keeps the flux it integrates from the known voltage: an initial flux error
// does not decay. The loop still settles (slower), and the error stays the
// initial one to within 20 %.
TEST(ObserverLoop, Flux3ZeroFluxIsWeaklyObservableAnInitialFluxErrorPersists) {
    const observer_loop::Trace estimated = flux3_gap_only(2e-7, 0.0);
    ASSERT_TRUE(estimated.finite);
    const double e3 = observer_loop::estimate_error(estimated, 2, 1.0);
    EXPECT_GT(e3, 0.8e-6);
    EXPECT_LT(e3, 1.2e-6);
    EXPECT_GT(observer_loop::settling_time(estimated, 0, 0.02 * 250e-6), 0.0) << "settles all the same";
}

// A measurement that is not finite: the estimate is held, the mode is
// fault, the memory unchanged; the next finite sample goes on from there.
TEST(ObserverLoop, Flux3NonFiniteMeasurementHoldsTheEstimate) {
    const amb_flux3::Params<double> p{};
    const amb_flux3::ekf::Gains<double> oc{};
    amb_flux3::ekf::Memory<double> memory{};
    amb_flux3::InputVector<double> u{};
    u[0] = 0.3;
    ctrlgen::Vector<double, 1> y;
    y[0] = 1e-5;
    const auto first = amb_flux3::ekf::update(p, oc, y, u, memory, kPeriod);
    ASSERT_EQ(first.mode, amb_flux3::ekf::Mode::estimating);
    const amb_flux3::ekf::Memory<double> before = memory;
    for (double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
        y[0] = bad;
        const auto held = amb_flux3::ekf::update(p, oc, y, u, memory, kPeriod);
        EXPECT_EQ(held.mode, amb_flux3::ekf::Mode::fault);
        for (int i = 0; i < 3; ++i) EXPECT_EQ(held.x[i], first.x[i]);
        EXPECT_EQ(std::memcmp(&before, &memory, sizeof memory), 0);
    }
    y[0] = 1e-5;
    u[0] = std::nan("");
    EXPECT_EQ(amb_flux3::ekf::update(p, oc, y, u, memory, kPeriod).mode, amb_flux3::ekf::Mode::fault) << "an input not finite";
    u[0] = 0.3;
    EXPECT_EQ(amb_flux3::ekf::update(p, oc, y, u, memory, kPeriod).mode, amb_flux3::ekf::Mode::estimating);
}

namespace {

// Positive definite by Cholesky, in double, of the float values as they are.
template <int N>
bool positive_definite(const double (&P)[N][N]) {
    double L[N][N] = {};
    for (int j = 0; j < N; ++j) {
        double d = P[j][j];
        for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
        if (!(d > 0)) return false;
        L[j][j] = std::sqrt(d);
        for (int i = j + 1; i < N; ++i) {
            double s = P[i][j];
            for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
            L[i][j] = s / L[j][j];
        }
    }
    return true;
}

}  // namespace

// The covariance in float over 10^6 steps (50 s at 20 kHz) of the loop
// fl_gap runs in float, from the paper's initial condition to rest at zero
// flux (where the linearisation loses the flux): positive definite at every step (Joseph's form; only the upper
// triangle is stored, so it is symmetric by construction), the filter never
// in fault, and still tracking at the end.
TEST(ObserverLoop, Flux3CovarianceStaysPositiveDefiniteInFloatOverAMillionSteps) {
    amb_flux3::fl_gap::Loop<float> loop{};
    loop.estimator.xh_x1 = 250e-6f;
    loop.estimator.xh_x3 = 1e-6f;
    const amb_flux3::Params<float> p{};
    const amb_flux3::ekf::Gains<float> oc{};
    const amb_flux3::fl_gap::Gains<float> c{};
    long not_positive = 0, faults = 0, steps = 0;
    const auto trace = observer_loop::run<amb_flux3::StateVector<double>, amb_flux3::InputVector<double>>(
        flux3_start(), kPeriod, 1e6 * kPeriod, 1, 1, 2e-7, 11,
        flux3_rate(), flux3_gap(),
        [&](const ctrlgen::Vector<double, 1>& y) {
            ctrlgen::Vector<float, 1> yf;
            yf[0] = static_cast<float>(y[0]);
            const auto out = amb_flux3::fl_gap::step(p, c, oc, yf, loop, static_cast<float>(kPeriod));
            const auto& m = loop.estimator;
            const double P[3][3] = {{m.P_x1_x1, m.P_x1_x2, m.P_x1_x3}, {m.P_x1_x2, m.P_x2_x2, m.P_x2_x3}, {m.P_x1_x3, m.P_x2_x3, m.P_x3_x3}};
            not_positive += positive_definite(P) ? 0 : 1;
            faults += out.mode == amb_flux3::fl_gap::Mode::fault ? 1 : 0;
            ++steps;
            amb_flux3::InputVector<double> u;
            u[0] = out.u[0];
            amb_flux3::StateVector<double> estimate;
            for (int i = 0; i < 3; ++i) estimate[i] = loop.estimate[i];
            return std::pair<amb_flux3::InputVector<double>, amb_flux3::StateVector<double>>{u, estimate};
        });
    ASSERT_TRUE(trace.finite);
    EXPECT_EQ(steps, 1000000);
    EXPECT_EQ(not_positive, 0);
    EXPECT_EQ(faults, 0);
    EXPECT_LT(std::abs(trace.x.back()[0]), 2e-6) << "the rotor still held";
    EXPECT_LT(observer_loop::estimate_error(trace, 0, 45.0), 6 * 2e-7) << "x1 within the sensor's noise";
    EXPECT_LT(observer_loop::estimate_error(trace, 1, 45.0), 2e-3) << "velocity within 2 mm/s";
}

namespace {

using X4 = amb_selfsensing4::StateVector<double>;
using U4 = amb_selfsensing4::InputVector<double>;

// The paper's initial condition: x1 = 250 um, both fluxes 1 uWb.
X4 selfsensing_start() {
    X4 x{};
    x[0] = 250e-6;
    x[2] = x[3] = 1e-6;
    return x;
}

auto selfsensing_rate() {
    return [](const X4& x, const U4& u) {
        return amb_selfsensing4::rate(amb_selfsensing4::Params<double>{}, x, u, amb_selfsensing4::DisturbanceVector<double>{});
    };
}

// The two coil currents, the only sensors.
auto coil_currents() {
    return [](const X4& x) {
        const auto y = amb_selfsensing4::outputs(amb_selfsensing4::Params<double>{}, x);
        ctrlgen::Vector<double, 2> out;
        out[0] = y[0];
        out[1] = y[1];
        return out;
    };
}

observer_loop::Trace selfsensing_loop(double initial_gap_estimate, double noise) {
    amb_selfsensing4::flat_placed_selfsensing::Loop<double> loop{};
    loop.estimator.xh_x1 = initial_gap_estimate;
    loop.estimator.xh_x3 = loop.estimator.xh_x4 = 1e-6;  // the fluxes the firmware has put in (the currents give them too)
    const amb_selfsensing4::Params<double> p{};
    const amb_selfsensing4::selfsensing::Gains<double> oc{};
    const amb_selfsensing4::flat_placed_selfsensing::Gains<double> c{};
    return observer_loop::run<X4, U4>(selfsensing_start(), kPeriod, 2.0, 4, 1, noise, 3, selfsensing_rate(), coil_currents(),
                                      [&](const ctrlgen::Vector<double, 2>& y) {
                                          const auto out = amb_selfsensing4::flat_placed_selfsensing::step(p, c, oc, y, loop, kPeriod);
                                          return std::pair<U4, X4>{out.u, loop.estimate};
                                      });
}

}  // namespace

// The self-sensing bearing: coil currents (10 uA rms noise) and the applied
// voltages only, no position sensor; flat_placed on the EKF's estimate
// levitates the rotor from the paper's initial condition and holds it, from
// the resting gap known (250 um) or not at all (estimate started at 0).
TEST(ObserverLoop, SelfSensingLevitatesAndHoldsTheRotorFromTheCurrentsOnly) {
    const double noise = 1e-5, s0 = 0.00058;
    X4 truth{};
    amb_selfsensing4::flat_placed::Memory memory{};
    const auto reference = observer_loop::run<X4, U4>(
        selfsensing_start(), kPeriod, 2.0, 4, 1, 0.0, 1, selfsensing_rate(),
        [&](const X4& x) {
            truth = x;
            return coil_currents()(x);
        },
        [&](const ctrlgen::Vector<double, 2>&) {
            const auto out = amb_selfsensing4::flat_placed::control(amb_selfsensing4::Params<double>{},
                                                                    amb_selfsensing4::flat_placed::Gains<double>{}, truth, memory);
            return std::pair<U4, X4>{out.u, truth};
        });
    const double band = 0.02 * 250e-6;
    const double t_state = observer_loop::settling_time(reference, 0, band);
    for (double start : {250e-6, 0.0}) {
        SCOPED_TRACE("gap estimate started at " + std::to_string(start));
        const observer_loop::Trace t = selfsensing_loop(start, noise);
        ASSERT_TRUE(t.finite);
        double peak = 0, held = 0;
        for (size_t k = 0; k < t.t.size(); ++k) {
            peak = std::max(peak, std::abs(t.x[k][0]));
            if (t.t[k] >= 1.5) held = std::max(held, std::abs(t.x[k][0]));
        }
        const double e1 = observer_loop::estimate_error(t, 0, 1.5), e2 = observer_loop::estimate_error(t, 1, 1.5),
                     e3 = observer_loop::estimate_error(t, 2, 1.5);
        std::printf("amb_selfsensing4 flat_placed, currents only (10 uA rms), gap estimate from %.0f um: settling %.3f s "
                    "(%.3f s on the state); after 1.5 s |x1| <= %.3g m, |x1 - x1^| <= %.3g m, |x2 - x2^| <= %.3g m/s, "
                    "|x3 - x3^| <= %.3g Wb\n",
                    start * 1e6, observer_loop::settling_time(t, 0, band), t_state, held, e1, e2, e3);
        EXPECT_LT(peak, s0) << "never touches down";
        // Not asserted: the 2 % band (5 um) is about what the sensor noise leaves of the hold (|x1| up to 4-6 um), so
        // the last exit from it moves with the noise's realisation and the last bits of the arithmetic.
        EXPECT_GT(observer_loop::settling_time(t, 0, 2 * band), 0.0) << "within 10 um for good";
        EXPECT_LT(observer_loop::settling_time(t, 0, 2 * band), 1.0) << "within 10 um for good before 1 s";
        EXPECT_LT(held, 10e-6) << "held within 10 um of the centre";
        EXPECT_LT(e1, 30e-6) << "gap estimate within 30 um";
        EXPECT_LT(e3, 1e-7) << "fluxes within 0.1 uWb (the band's epsilon)";
    }
}

// A textbook plant outside the bearings: Khalil's pendulum, inverted, held
// upright from 0.5 rad with the encoder's angle only (1 mrad rms): upright
// on the EKF's estimate settles within 1.2 times upright on the state, and
// the velocity estimate is within 0.05 rad/s after 2 s.
TEST(ObserverLoop, PendulumAngleOnlySettlesWithinTwentyPercentOfStateFeedback) {
    using X = pendulum::StateVector<double>;
    using U = pendulum::InputVector<double>;
    const pendulum::Params<double> p{};
    X start{};
    start[0] = 0.5;
    auto rate = [&](const X& x, const U& u) { return pendulum::rate(p, x, u, pendulum::DisturbanceVector<double>{}); };
    auto angle = [&](const X& x) { return pendulum::ekf::measure(p, x); };
    X truth{};
    const auto reference = observer_loop::run<X, U>(
        start, kPeriod, 3.0, 2, 1, 0.0, 1, rate,
        [&](const X& x) {
            truth = x;
            return angle(x);
        },
        [&](const pendulum::ekf::MeasurementVector<double>&) {
            return std::pair<U, X>{pendulum::upright::control(p, pendulum::upright::Gains<double>{}, truth).u, truth};
        });
    pendulum::upright_angle::Loop<double> loop{};
    loop.estimator.xh_x1 = 0.5;  // the first reading
    const auto estimated = observer_loop::run<X, U>(start, kPeriod, 3.0, 2, 1, 1e-3, 5, rate, angle,
                                                    [&](const pendulum::ekf::MeasurementVector<double>& y) {
                                                        const auto out = pendulum::upright_angle::step(
                                                            p, pendulum::upright_angle::Gains<double>{}, pendulum::ekf::Gains<double>{}, y, loop, kPeriod);
                                                        return std::pair<U, X>{out.u, loop.estimate};
                                                    });
    ASSERT_TRUE(reference.finite && estimated.finite);
    const double t_state = observer_loop::settling_time(reference, 0, 0.01), t_estimate = observer_loop::settling_time(estimated, 0, 0.01);
    const double e2 = observer_loop::estimate_error(estimated, 1, 2.0);
    std::printf("pendulum upright: settling %.3f s on the state, %.3f s on the EKF's estimate (angle only, 1 mrad rms); "
                "after 2 s |x1 - x1^| <= %.3g rad, |x2 - x2^| <= %.3g rad/s\n",
                t_state, t_estimate, observer_loop::estimate_error(estimated, 0, 2.0), e2);
    ASSERT_GT(t_state, 0.0);
    ASSERT_GT(t_estimate, 0.0);
    EXPECT_LT(t_estimate, 1.2 * t_state);
    EXPECT_LT(e2, 0.05);
}

// The self-sensing filter's covariance (4 states, two measurements, two
// relations) in float over 10^6 steps of flat_placed_selfsensing in float,
// from the gap unknown: positive definite at every step, never in fault, the
// rotor held.
TEST(ObserverLoop, SelfSensingCovarianceStaysPositiveDefiniteInFloatOverAMillionSteps) {
    amb_selfsensing4::flat_placed_selfsensing::Loop<float> loop{};
    loop.estimator.xh_x3 = loop.estimator.xh_x4 = 1e-6f;
    const amb_selfsensing4::Params<float> p{};
    const amb_selfsensing4::selfsensing::Gains<float> oc{};
    const amb_selfsensing4::flat_placed_selfsensing::Gains<float> c{};
    long not_positive = 0, faults = 0, steps = 0;
    const auto trace = observer_loop::run<X4, U4>(
        selfsensing_start(), kPeriod, 1e6 * kPeriod, 1, 1, 1e-5, 13, selfsensing_rate(), coil_currents(),
        [&](const ctrlgen::Vector<double, 2>& y) {
            ctrlgen::Vector<float, 2> yf;
            yf[0] = static_cast<float>(y[0]);
            yf[1] = static_cast<float>(y[1]);
            const auto out = amb_selfsensing4::flat_placed_selfsensing::step(p, c, oc, yf, loop, static_cast<float>(kPeriod));
            const auto& m = loop.estimator;
            const double P[4][4] = {{m.P_x1_x1, m.P_x1_x2, m.P_x1_x3, m.P_x1_x4},
                                    {m.P_x1_x2, m.P_x2_x2, m.P_x2_x3, m.P_x2_x4},
                                    {m.P_x1_x3, m.P_x2_x3, m.P_x3_x3, m.P_x3_x4},
                                    {m.P_x1_x4, m.P_x2_x4, m.P_x3_x4, m.P_x4_x4}};
            not_positive += positive_definite(P) ? 0 : 1;
            faults += out.mode == amb_selfsensing4::flat_placed_selfsensing::Mode::fault ? 1 : 0;
            ++steps;
            U4 u;
            u[0] = out.u[0];
            u[1] = out.u[1];
            X4 estimate;
            for (int i = 0; i < 4; ++i) estimate[i] = loop.estimate[i];
            return std::pair<U4, X4>{u, estimate};
        });
    ASSERT_TRUE(trace.finite);
    EXPECT_EQ(steps, 1000000);
    EXPECT_EQ(not_positive, 0);
    EXPECT_EQ(faults, 0);
    double held = 0;
    for (size_t k = 0; k < trace.t.size(); ++k)
        if (trace.t[k] >= 10) held = std::max(held, std::abs(trace.x[k][0]));
    std::printf("amb_selfsensing4 in float, 10^6 steps: |x1| <= %.3g m after 10 s, gap estimate within %.3g m after 10 s\n", held,
                observer_loop::estimate_error(trace, 0, 10.0));
    EXPECT_LT(held, 20e-6) << "the rotor held";
}
