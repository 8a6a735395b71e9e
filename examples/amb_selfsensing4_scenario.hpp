// Section 4.2 of Mystkowski et al. (2017) on the generated fourth-order plant:
// the rotor released at x1 = 250 um with both fluxes at 1 uWb (Table 1),
// regulated to x1 = 0 by a switched flat-output law. Shared by the tests.
#pragma once

#include "amb_selfsensing4/model.hpp"
#include "ctrlgen/simulate.hpp"

#include <algorithm>
#include <cmath>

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
};

// law(x) returns {u1, u2, alternative (0 or 1)}; the plant has no load.
template <typename Law>
Result run(Law& law, double h, double t_end, const amb_selfsensing4::Params<double>& p = {},
           State x0 = paper_initial_state()) {
    Result r;
    const double x1_0 = std::abs(x0[0]);
    int last_alternative = -1;
    const amb_selfsensing4::DisturbanceVector<double> no_load{};
    auto control = [&](double, const State& x) {
        const auto [u1, u2, alternative] = law(x);
        if (last_alternative >= 0 && alternative != last_alternative) ++r.switches;
        last_alternative = alternative;
        amb_selfsensing4::InputVector<double> u;
        u[0] = u1;
        u[1] = u2;
        return u;
    };
    auto plant = [&](double, const State& x, const amb_selfsensing4::InputVector<double>& u) {
        return amb_selfsensing4::rate(p, x, u, no_load);
    };
    auto observe = [&](double t, const State& x, const amb_selfsensing4::InputVector<double>& u) {
        for (int i = 0; i < 4; ++i) r.finite = r.finite && std::isfinite(x[i]);
        r.finite = r.finite && std::isfinite(u[0]) && std::isfinite(u[1]);
        r.peak_voltage = std::max({r.peak_voltage, std::abs(u[0]), std::abs(u[1])});
        const double e = std::abs(x[0]);
        r.peak_position = std::max(r.peak_position, e);
        if (e > 0.02 * x1_0) r.settling_time = -1;
        else if (r.settling_time < 0) r.settling_time = t;
        if (!(e < 1e-6)) r.micron_time = -1;
        else if (r.micron_time < 0) r.micron_time = t;
        r.final_error = e;
    };
    ctrlgen::simulate(x0, t_end, h, control, plant, observe);
    return r;
}

}  // namespace amb_selfsensing4_scenario
