// The closed-loop scenario of Mystkowski et al. (2017), section 4.1, on the
// generated third-order plant: the rotor released at x1 = 250 um with a flux of
// 1 uWb, regulated to x1 = 0. Shared by the demo and the closed-loop tests.
#pragma once

#include "amb_flux3/model.hpp"
#include "ctrlgen/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <functional>

namespace amb_flux3_scenario {

// "0.428 s", or "never" for a time the run never reached (-1): for printing results.
inline std::string time_text(double t) {
    if (t < 0) return "never";
    char s[32];
    std::snprintf(s, sizeof s, "%.3f s", t);
    return s;
}

using State = amb_flux3::StateVector<double>;

inline State paper_initial_state() {
    State x;
    x[amb_flux3::state::x1] = 250e-6;
    x[amb_flux3::state::x2] = 0;
    x[amb_flux3::state::x3] = 1e-6;
    return x;
}

// What a run shows: the numbers the demo prints and the tests bound.
struct Result {
    double settling_time = -1;   // last entry into |x1| <= 2 % of |x1(0)| (-1: never)
    double micron_time = -1;     // last entry into |x1| < 1 um (-1: never)
    double peak_voltage = 0;     // max |u|
    double final_error = 0;      // |x1(t_end)|
    double peak_flux = 0;        // max |x3|
    double band_fraction = 0;    // share of steps in the singular band
    double coil_overlap = 0;     // max over time of min(phi1, phi2): 0 if only one coil is ever energised
    double coil_mismatch = 0;    // max |(phi1 - phi2) - x3|
    int flux_crossings = 0;      // sign changes of x3
    bool finite = true;          // no NaN or infinity anywhere
    double peak_position = 0;    // max |x1|
    double J1 = 0;               // eq. (38): integral of x1^2 + x2^2 + x3^2 over the run (rectangle rule)
    double J2 = 0;               // eq. (38): integral of u^2 (the generalized voltage)
    double J2_coils = 0;         // integral of V1^2 + V2^2, the coil voltages of switching (9)
    State final_state{};         // x(t_end)
};

// One step as a recorder sees it: the state at t, the input held over [t, t + h)
// and how switching (9) distributes it over the coils.
struct Sample {
    double t = 0;
    State x{};
    double u = 0;
    bool in_band = false;
    double phi1 = 0, phi2 = 0;  // coil fluxes
    double V1 = 0, V2 = 0;      // coil voltages: V1 = u while phi1 - phi2 >= 0, else V2 = -u
    double fe = 0;              // load at t
};

// What run_with adds to run: a load fe(t) on the rotor and a per-step recorder
// (called once per step and once with the final state).
struct Options {
    amb_flux3::Params<double> p{};
    State x0 = paper_initial_state();
    std::function<double(double)> load;              // fe(t) [N]; empty: no load
    std::function<void(const Sample&)> record;       // empty: record nothing
};

// Coil fluxes under the voltage switching (9): V1 = u, V2 = 0 while phi >= 0;
// V2 = -u, V1 = 0 while phi < 0. The input is held over a step, so each coil's
// flux is linear in time and a zero crossing inside the step is exact: the
// energised coil reaches zero and the other one takes the rest of the step.
struct Coils {
    double phi1 = 0, phi2 = 0;
    void step(double u, double N, double h) {
        double change = u * h / N;  // d(phi1 - phi2) over the step
        if (phi1 - phi2 >= 0) {
            const double to_zero = std::max(-phi1, change);  // coil 1 cannot go below zero
            phi1 += to_zero;
            change -= to_zero;
            phi2 -= change;  // what is left drives coil 2 (V2 = -u)
        } else {
            const double to_zero = std::min(phi2, change);
            phi2 -= to_zero;
            change -= to_zero;
            phi1 += change;
        }
    }
};

// law(x) returns {u, in_band}; the plant is amb_flux3::rate with the load of
// options (none by default).
template <typename Law>
Result run_with(const Law& law, double h, double t_end, const Options& options) {
    const amb_flux3::Params<double>& p = options.p;
    const State x0 = options.x0;
    Result r;
    Coils coils;
    coils.phi1 = std::max(x0[2], 0.0);
    coils.phi2 = std::max(-x0[2], 0.0);
    const double x1_0 = std::abs(x0[0]);
    long steps = 0, band_steps = 0;
    double last_flux = x0[2];
    bool last_in_band = false;
    auto load = [&](double t) {
        amb_flux3::DisturbanceVector<double> d{};
        if (options.load) d[0] = options.load(t);
        return d;
    };
    auto control = [&](double, const State& x) {
        const auto [u, in_band] = law(x);
        amb_flux3::InputVector<double> input;
        input[0] = u;
        band_steps += in_band ? 1 : 0;
        last_in_band = in_band;
        // Costs (38) over [t, t + h): the state at t, the input held over the step.
        r.J1 += h * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        r.J2 += h * u * u;
        const bool coil1 = coils.phi1 - coils.phi2 >= 0;
        const double V1 = coil1 ? u : 0.0, V2 = coil1 ? 0.0 : -u;
        r.J2_coils += h * (V1 * V1 + V2 * V2);
        return input;
    };
    auto plant = [&](double t, const State& x, const amb_flux3::InputVector<double>& u) {
        return amb_flux3::rate(p, x, u, load(t));
    };
    auto observe = [&](double t, const State& x, const amb_flux3::InputVector<double>& u) {
        for (int i = 0; i < 3; ++i) r.finite = r.finite && std::isfinite(x[i]);
        r.finite = r.finite && std::isfinite(u[0]);
        r.peak_voltage = std::max(r.peak_voltage, std::abs(u[0]));
        r.peak_flux = std::max(r.peak_flux, std::abs(x[2]));
        r.coil_overlap = std::max(r.coil_overlap, std::min(coils.phi1, coils.phi2));
        r.coil_mismatch = std::max(r.coil_mismatch, std::abs(coils.phi1 - coils.phi2 - x[2]));
        if ((x[2] < 0) != (last_flux < 0)) ++r.flux_crossings;
        last_flux = x[2];
        const double e = std::abs(x[0]);
        r.peak_position = std::max(r.peak_position, e);
        if (e > 0.02 * x1_0) r.settling_time = -1;
        else if (r.settling_time < 0) r.settling_time = t;
        if (!(e < 1e-6)) r.micron_time = -1;
        else if (r.micron_time < 0) r.micron_time = t;
        r.final_error = e;
        r.final_state = x;
        if (options.record) {
            Sample s;
            s.t = t;
            s.x = x;
            s.u = u[0];
            s.in_band = last_in_band;
            s.phi1 = coils.phi1;
            s.phi2 = coils.phi2;
            const bool coil1 = coils.phi1 - coils.phi2 >= 0;
            s.V1 = coil1 ? u[0] : 0.0;
            s.V2 = coil1 ? 0.0 : -u[0];
            s.fe = load(t)[0];
            options.record(s);
        }
        coils.step(u[0], p.N, h);
        ++steps;
    };
    ctrlgen::simulate(x0, t_end, h, control, plant, observe);
    r.band_fraction = static_cast<double>(band_steps) / static_cast<double>(std::max(steps, 1L));
    return r;
}

// The scenario without load or recorder (what the demo and the closed-loop tests run).
template <typename Law>
Result run(const Law& law, double h, double t_end, const amb_flux3::Params<double>& p = {},
           State x0 = paper_initial_state()) {
    Options options;
    options.p = p;
    options.x0 = x0;
    return run_with(law, h, t_end, options);
}

}  // namespace amb_flux3_scenario
