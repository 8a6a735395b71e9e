// Section 4.2 of Mystkowski et al. (2017) on the generated fourth-order plant:
// the rotor released at x1 = 250 um with both fluxes at 1 uWb (Table 1),
// regulated to x1 = 0 by a switched flat-output law. Shared by the tests.
#pragma once

#include "amb_selfsensing4/model.hpp"
#include "ctrlgen/simulate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

namespace amb_selfsensing4_scenario {

using State = amb_selfsensing4::StateVector<double>;

inline State paper_initial_state() {
    State x;
    x[amb_selfsensing4::state::x1] = 250e-6;
    x[amb_selfsensing4::state::x2] = 0;
    x[amb_selfsensing4::state::x3] = 1e-6;
    x[amb_selfsensing4::state::x4] = 1e-6;
    return x;
}

struct Result {
    double settling_time = -1;  // last entry into |x1| <= 2 % of |x1(0)| (-1: never)
    double micron_time = -1;    // last entry into |x1| < 1 um (-1: never)
    double peak_voltage = 0;    // max |u1|, |u2|
    double peak_position = 0;   // max |x1|: must stay inside the air gap s0
    double final_error = 0;     // |x1(t_end)|
    int switches = 0;           // changes between the two choices of flat outputs
    bool finite = true;
    // What run_with adds:
    double J1 = 0;                        // eq. (38): integral of x1^2 + ... + x4^2 (rectangle rule)
    double J2 = 0;                        // eq. (38): integral of u1^2 + u2^2
    double peak_position_time = 0;        // when |x1| is largest
    std::array<double, 4> max_rate{};     // max |dx_i/dt| at the steps' starts
    std::array<double, 4> max_change{};   // max |x_i(t + h) - x_i(t)| away from switches
    std::array<double, 4> max_change_at_switch{};  // the same within switch_window steps of a switch
    State final_state{};                  // x(t_end)
};

// One step as a recorder sees it.
struct Sample {
    double t = 0;
    State x{};         // the plant's state
    State measured{};  // what the law was given
    double u1 = 0, u2 = 0;
    int alternative = 0;
    double fe = 0;
};

// What run_with adds to run: a load fe(t), a measurement model (the law gets
// measure(t, x) instead of x) and a per-step recorder (called once per step
// and once with the final state).
struct Options {
    amb_selfsensing4::Params<double> p{};
    State x0 = paper_initial_state();
    std::function<double(double)> load;                    // fe(t) [N]; empty: no load
    std::function<State(double, const State&)> measure;    // empty: the law sees x
    std::function<void(const Sample&)> record;             // empty: record nothing
    int switch_window = 10;                                // steps either side of a switch
};

// law(x) returns {u1, u2, alternative (0 or 1)}; the plant is
// amb_selfsensing4::rate with the load of options (none by default).
template <typename Law>
Result run_with(Law& law, double h, double t_end, const Options& options) {
    const amb_selfsensing4::Params<double>& p = options.p;
    const State x0 = options.x0;
    Result r;
    const double x1_0 = std::abs(x0[0]);
    int last_alternative = -1;
    const int window = std::max(options.switch_window, 1);
    long step = 0, last_switch = -1000000000L;
    std::array<std::array<double, 4>, 64> recent{};  // the last changes, for the steps before a switch
    State previous = x0, measured = x0;
    auto load = [&](double t) {
        amb_selfsensing4::DisturbanceVector<double> d{};
        if (options.load) d[0] = options.load(t);
        return d;
    };
    auto control = [&](double t, const State& x) {
        measured = options.measure ? options.measure(t, x) : x;
        const auto [u1, u2, alternative] = law(measured);
        if (last_alternative >= 0 && alternative != last_alternative) {
            ++r.switches;
            last_switch = step;
            for (int k = 1; k < std::min(window, 64) && k <= step; ++k)
                for (int i = 0; i < 4; ++i)
                    r.max_change_at_switch[i] = std::max(r.max_change_at_switch[i], recent[(step - k) % 64][i]);
        }
        last_alternative = alternative;
        amb_selfsensing4::InputVector<double> u;
        u[0] = u1;
        u[1] = u2;
        r.J1 += h * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
        r.J2 += h * (u1 * u1 + u2 * u2);
        return u;
    };
    auto plant = [&](double t, const State& x, const amb_selfsensing4::InputVector<double>& u) {
        return amb_selfsensing4::rate(p, x, u, load(t));
    };
    auto observe = [&](double t, const State& x, const amb_selfsensing4::InputVector<double>& u) {
        for (int i = 0; i < 4; ++i) r.finite = r.finite && std::isfinite(x[i]);
        r.finite = r.finite && std::isfinite(u[0]) && std::isfinite(u[1]);
        r.peak_voltage = std::max({r.peak_voltage, std::abs(u[0]), std::abs(u[1])});
        const double e = std::abs(x[0]);
        if (e > r.peak_position) {
            r.peak_position = e;
            r.peak_position_time = t;
        }
        if (e > 0.02 * x1_0) r.settling_time = -1;
        else if (r.settling_time < 0) r.settling_time = t;
        if (!(e < 1e-6)) r.micron_time = -1;
        else if (r.micron_time < 0) r.micron_time = t;
        r.final_error = e;
        r.final_state = x;
        // The change of the step that ended here (step - 1 -> step), and the rate at its start.
        const auto rate = amb_selfsensing4::rate(p, x, u, load(t));
        const bool near_switch = step - last_switch <= window;
        for (int i = 0; i < 4; ++i) {
            r.max_rate[i] = std::max(r.max_rate[i], std::abs(rate[i]));
            const double change = std::abs(x[i] - previous[i]);
            recent[step % 64][i] = change;
            double& bound = near_switch ? r.max_change_at_switch[i] : r.max_change[i];
            bound = std::max(bound, change);
        }
        previous = x;
        if (options.record) {
            Sample s;
            s.t = t;
            s.x = x;
            s.measured = measured;
            s.u1 = u[0];
            s.u2 = u[1];
            s.alternative = last_alternative;
            s.fe = load(t)[0];
            options.record(s);
        }
        ++step;
    };
    ctrlgen::simulate(x0, t_end, h, control, plant, observe);
    return r;
}

}  // namespace amb_selfsensing4_scenario
