// The vibrating-base experiment of Sivrioglu (2007, section 4) on the
// generated flywheel rotor (specs/amb_flywheel.toml): the whole rigid rotor,
// upper and lower bearings coupled, with one generated law per bearing axis,
// either the four adaptive output backstepping laws or the four biased PIDs.
// The base is shaken at 45 degrees to the actuators (the paper's set-up:
// a_x = a_y = A sin(2 pi f t) / sqrt(2), A ramped up over a soft start and
// then held for the rest of the run); the rotor touches down when a
// bearing displacement reaches the touchdown clearance. Each control period
// the laws read the four displacements and their coil inputs are held over
// the period (zero-order hold) while the plant is integrated (RK4).
#pragma once

#include "amb_flywheel/adaptive_xl.hpp"
#include "amb_flywheel/adaptive_xu.hpp"
#include "amb_flywheel/adaptive_yl.hpp"
#include "amb_flywheel/adaptive_yu.hpp"
#include "amb_flywheel/model.hpp"
#include "amb_flywheel/pid_xl.hpp"
#include "amb_flywheel/pid_xu.hpp"
#include "amb_flywheel/pid_yl.hpp"
#include "amb_flywheel/pid_yu.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace flywheel_scenario {

namespace fw = amb_flywheel;

enum class Controller { adaptive, pid };
inline const char* name(Controller c) { return c == Controller::adaptive ? "adaptive" : "pid"; }

struct Shaking {
    double amplitude = 0;      // A [m/s^2], reached after the soft start, then constant
    double soft_start = 0.5;   // the amplitude ramps up from 0 over this time [s]
    double frequency = 10;     // f [Hz]
    double spin = 0;           // rotor speed [rad/s] (gyroscopic terms of (26) in the plant only)
    double duration = 2.5;     // [s]
    double step = 1e-5;        // control period = integration step [s]
    double clearance = fw::Params<double>{}.clearance;  // touchdown clearance [m], the spec's
    double pid_current_limit = 0;  // > 0: the PIDs' coil-current limit instead of the spec's [A]
    double ramp = 0;           // > 0: the amplitude grows as ramp * t [m/s^2 per s] instead (no hold)
};

struct Outcome {
    bool touched = false;
    double time = 0;           // of touchdown, or the duration
    double amplitude = 0;      // the amplitude then
    double largest = 0;        // largest |bearing displacement| [m]
    double largest_current = 0;  // [A]
    int touched_at = -1;       // the state (x_u, x_l, y_u or y_l) that reached the clearance
};

// One axis: its law, its memory, where it reads and writes.
template <typename Law>
struct Axis {
    typename Law::template ControllerMemory<double> memory{};
    int output;      // index of the measured output
    int inputs[2];   // model inputs the law drives
    typename Law::template Gains<double> gains{};
};

// The laws of one kind for the four axes, in the order x_u, x_l, y_u, y_l.
template <typename Xu, typename Xl, typename Yu, typename Yl>
struct Laws {
    Axis<Xu> xu{{}, fw::output::y_xu, {fw::input::u1, fw::input::u3}, {}};
    Axis<Xl> xl{{}, fw::output::y_xl, {fw::input::u5, fw::input::u7}, {}};
    Axis<Yu> yu{{}, fw::output::y_yu, {fw::input::u2, fw::input::u4}, {}};
    Axis<Yl> yl{{}, fw::output::y_yl, {fw::input::u6, fw::input::u8}, {}};
};

template <typename Law, typename Params>
void drive(Axis<Law>& axis, const Params& p, const fw::OutputVector<double>& y, double h, fw::InputVector<double>& u) {
    const typename Law::template Measurements<double> measured{{y[axis.output]}};
    const auto out = Law::step(p, axis.gains, measured, axis.memory, h);
    u[axis.inputs[0]] = out.u[0];
    u[axis.inputs[1]] = out.u[1];
}

// Namespaces as types, so that Axis<Law> can name Law::step.
#define FLYWHEEL_LAW(NAME)                                                                 \
    struct NAME {                                                                          \
        template <typename S> using Gains = fw::NAME::Gains<S>;                           \
        template <typename S> using Measurements = fw::NAME::Measurements<S>;             \
        template <typename S> using ControllerMemory = fw::NAME::ControllerMemory<S>;     \
        template <typename... A> static auto step(A&&... a) { return fw::NAME::step(a...); } \
    };
FLYWHEEL_LAW(adaptive_xu)
FLYWHEEL_LAW(adaptive_xl)
FLYWHEEL_LAW(adaptive_yu)
FLYWHEEL_LAW(adaptive_yl)
FLYWHEEL_LAW(pid_xu)
FLYWHEEL_LAW(pid_xl)
FLYWHEEL_LAW(pid_yu)
FLYWHEEL_LAW(pid_yl)
#undef FLYWHEEL_LAW

// The base acceleration along x (and y) at t: A sin(2 pi f t)/sqrt(2), the
// amplitude ramped up over the soft start (a sudden start would add a
// transient that decides touchdown in the first period).
inline double amplitude_at(const Shaking& s, double t) {
    if (s.ramp > 0) return s.ramp * t;
    return (s.soft_start > 0 ? std::min(1.0, t / s.soft_start) : 1.0) * s.amplitude;
}
inline double base_acceleration(const Shaking& s, double t) {
    const double pi = 3.14159265358979323846;
    return amplitude_at(s, t) * std::sin(2 * pi * s.frequency * t) / std::sqrt(2.0);
}

// A sample of a run for figures: t, x_l, y_l [m], the lower x coils' currents
// i5, i7 [A], the base acceleration along x [m/s^2].
using TraceRow = std::array<double, 6>;

template <typename L>
Outcome run_with(L laws, const Shaking& s, std::vector<TraceRow>* trace = nullptr, int every = 10) {
    fw::Params<double> p{};
    p.omega = s.spin;
    fw::StateVector<double> x{};
    Outcome o;
    const long steps = std::lround(s.duration / s.step);
    for (long n = 0; n < steps; ++n) {
        const double t = static_cast<double>(n) * s.step;
        const auto y = fw::outputs(p, x);
        fw::InputVector<double> u{};
        drive(laws.xu, p, y, s.step, u);
        drive(laws.xl, p, y, s.step, u);
        drive(laws.yu, p, y, s.step, u);
        drive(laws.yl, p, y, s.step, u);
        for (int j = 0; j < fw::kInputs; ++j) o.largest_current = std::max(o.largest_current, std::sqrt(std::max(u[j], 0.0)));
        const auto rate = [&](double tau, const fw::StateVector<double>& state) {
            const double a = base_acceleration(s, tau);
            return fw::rate(p, state, u, fw::DisturbanceVector<double>{{a, a}});
        };
        if (trace && n % every == 0) {
            const double a = base_acceleration(s, t);
            trace->push_back({t, x[fw::state::x_l], x[fw::state::y_l], std::sqrt(std::max(u[fw::input::u5], 0.0)),
                              std::sqrt(std::max(u[fw::input::u7], 0.0)), a});
        }
        x = ctrlgen::rk4_step(rate, t, x, s.step);
        for (int i = 0; i < 4; ++i) {
            o.largest = std::max(o.largest, std::abs(x[i]));
            if (!(std::abs(x[i]) < s.clearance) && o.touched_at < 0) o.touched_at = i;
        }
        if (!(o.largest < s.clearance)) {
            o.touched = true;
            o.time = t + s.step;
            o.amplitude = amplitude_at(s, o.time);
            return o;
        }
    }
    o.time = s.duration;
    o.amplitude = amplitude_at(s, o.time);
    return o;
}

inline Outcome run(Controller c, const Shaking& s, std::vector<TraceRow>* trace = nullptr) {
    if (c == Controller::adaptive) return run_with(Laws<adaptive_xu, adaptive_xl, adaptive_yu, adaptive_yl>{}, s, trace);
    Laws<pid_xu, pid_xl, pid_yu, pid_yl> pids;
    if (s.pid_current_limit > 0)
        pids.xu.gains.current_limit = pids.xl.gains.current_limit = pids.yu.gains.current_limit = pids.yl.gains.current_limit =
            s.pid_current_limit;
    return run_with(pids, s, trace);
}

// The largest amplitude the controller survives for the whole duration, by
// bisection over constant amplitudes between 0 and `ceiling` [m/s^2], to
// the relative resolution `resolution`.
inline double largest_survived(Controller c, Shaking s, double ceiling, double resolution = 0.005) {
    double low = 0, high = ceiling;
    s.amplitude = high;
    if (!run(c, s).touched) return high;
    while (high - low > resolution * high) {
        s.amplitude = 0.5 * (low + high);
        (run(c, s).touched ? high : low) = s.amplitude;
    }
    return low;
}

// The amplitude at touchdown when it grows slowly, as in the paper's
// experiment: ramp [m/s^2 per s] from 0, for at most `duration`.
inline Outcome ramped_until_touchdown(Controller c, Shaking s, double ramp, double duration) {
    s.ramp = ramp;
    s.duration = duration;
    return run(c, s);
}

}  // namespace flywheel_scenario
