// The voltage-driven bearing of Liu and He (specs/amb_voltage1.toml) in
// closed loop, shared by tests/test_voltage_backstepping.cpp and the demo:
//   - continuous_closed_loop: the generated law evaluated at every stage of
//     the integrator (the closed loop of Theorem 1, for checking V and its
//     convergence);
//   - sampled_closed_loop: a controller run every control period with its
//     voltages held (firmware), the plant integrated in between, with the
//     copper loss, peak voltages and currents recorded;
//   - Conventional: the baseline of the paper's motivation, a linear
//     controller with a large bias: differential currents I0 +- f*/k_i from
//     the same kind of K(s), placed at the same (s + 100)^4 for the rotor
//     with the bias' negative stiffness, and a proportional current loop.
#pragma once

#include "amb_voltage1/backstepping.hpp"
#include "amb_voltage1/model.hpp"
#include "ctrlgen/runtime.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace voltage {

namespace plant = amb_voltage1;
namespace law = amb_voltage1::backstepping;

struct Sample {
    double t;
    plant::StateVector<double> x;
    law::Memory<double> memory;
    bool coil1_active;  // the switching function s > 0: coil 1 above the bias
};

// The closed loop of Theorem 1, plant and law's states together, from
// x1 = x0, x2 = v0, both coils at the bias and K(s) at rest. The law's gains
// grow with the inductance of the near coil (w of Theorem 1 has L^3 of it,
// and the w^2 e/(4M^2) term of (30) squares w), so near a magnet the loop is stiff: RK4 with its step
// halved until two half steps agree with one full step (every state within
// `tolerance` of its scale) and grown again after. Records every accepted
// step at least `spacing` apart, and both sides of every switch of the allocation.
struct ContinuousRun {
    std::vector<Sample> samples;
    double peak_voltage[2] = {0, 0};  // max |u_i + R eps| [V]
    double peak_current[2] = {0, 0};  // max i_i [A]
    double smallest_step = 1;
    long steps = 0;
};
inline ContinuousRun continuous_closed_loop(double x0, double v0, double t_end, double spacing, double tolerance = 1e-9) {
    const plant::Params<double> p{};
    const law::Gains<double> c{};
    using Joint = ctrlgen::Vector<double, 6>;
    auto split = [](const Joint& j) {
        plant::StateVector<double> x{{j[0], j[1], j[2], j[3]}};
        law::Memory<double> m{};
        m.xk1 = j[4], m.xk2 = j[5];
        return std::pair{x, m};
    };
    auto control = [&](const Joint& j) {
        const auto [x, m] = split(j);
        return law::evaluate(p, c, law::measure(p, x), m);
    };
    auto rates = [&](double, const Joint& j) {
        const auto [x, m] = split(j);
        const auto y = law::measure(p, x);
        const auto out = law::evaluate(p, c, y, m);
        const auto dx = plant::rate(p, x, out.u, plant::DisturbanceVector<double>{});
        const auto dz = law::controller_rates(p, c, y, out.u, law::ControllerStateVector<double>{{m.xk1, m.xk2}});
        return Joint{{dx[0], dx[1], dx[2], dx[3], dz[0], dz[1]}};
    };
    // Each state's scale: the gap, 1 m/s, the bias, the filter states at the start's f*.
    const double scale[6] = {p.X0, 1.0, p.eps, p.eps, std::abs(x0) + p.X0, std::abs(x0) + p.X0};
    ContinuousRun run;
    Joint j{{x0, v0, 0, 0, 0, 0}};
    auto record = [&](double t) {
        const auto [x, m] = split(j);
        run.samples.push_back({t, x, m, control(j).s > 0});
    };
    record(0);
    double t = 0, dt = 1e-7;
    while (t < t_end) {
        const double h = std::min(dt, t_end - t);
        const Joint full = ctrlgen::rk4_step(rates, t, j, h);
        const Joint half = ctrlgen::rk4_step(rates, t + h / 2, ctrlgen::rk4_step(rates, t, j, h / 2), h / 2);
        double error = 0;
        for (int i = 0; i < 6; ++i) error = std::max(error, std::abs(full[i] - half[i]) / scale[i]);
        if (!(error <= tolerance) && h > 1e-12) {
            dt = h / 2;
            continue;
        }
        const bool before = run.samples.back().coil1_active;
        j = half;
        t += h;
        ++run.steps;
        run.smallest_step = std::min(run.smallest_step, h);
        const auto out = control(j);
        for (int i = 0; i < 2; ++i) {
            run.peak_voltage[i] = std::max(run.peak_voltage[i], std::abs(out.u[i] + p.R * p.eps));
            run.peak_current[i] = std::max(run.peak_current[i], j[2 + i] + p.eps);
        }
        if ((out.s > 0) != before || t - run.samples.back().t >= spacing) record(t);
        if (error < tolerance / 64) dt = 2 * h;
    }
    return run;
}

// What a sampled run reports.
struct Run {
    plant::StateVector<double> final_x{};
    double max_gap_fraction = 0;      // max |x1| / X0
    double copper_loss = 0;           // integral of R (i1^2 + i2^2) dt [J]
    double peak_voltage[2] = {0, 0};  // max |V_i|, V_i = u_i + R eps the coil's voltage [V]
    double peak_current[2] = {0, 0};  // max i_i [A]
    double final_time = 0;
};

// The generated law, called once per control period.
struct Backstepping {
    law::Memory<double> memory{};
    law::Gains<double> gains{};
    double bias(const plant::Params<double>& p) const { return p.eps; }
    plant::InputVector<double> operator()(const plant::Params<double>& p, const plant::StateVector<double>& x, double h) {
        return law::step(p, gains, law::measure(p, x), memory, h).u;
    }
};

// The linear baseline with bias I0: f* = K(s) y with K placing the
// linearised rotor M s^2 - k_s (k_s = 4 k I0^2/X0^3, the bias' negative
// stiffness) at (s + w)^4, currents I0 +- f*/k_i (k_i = 4 k I0/X0^2, each
// at least 0), and voltages R i* + k_c (i* - i). It measures the same x1
// and currents.
struct Conventional {
    double I0 = 1.0, w = 100, k_c = 300;
    double xk1 = 0, xk2 = 0;
    double bias(const plant::Params<double>&) const { return I0; }
    plant::InputVector<double> operator()(const plant::Params<double>& p, const plant::StateVector<double>& x, double h) {
        const double k_s = 4 * p.k * I0 * I0 / (p.X0 * p.X0 * p.X0), k_i = 4 * p.k * I0 / (p.X0 * p.X0);
        const double a1 = 4 * w, a0 = 6 * w * w + k_s / p.M;
        const double b1 = 4 * p.M * w * w * w + k_s * a1, b0 = p.M * w * w * w * w + k_s * a0;
        const double f_star = -b0 * xk1 - b1 * xk2;
        const double wanted[2] = {std::max(0.0, I0 + f_star / k_i), std::max(0.0, I0 - f_star / k_i)};
        plant::InputVector<double> u{};
        for (int i = 0; i < 2; ++i) {
            const double current = x[2 + i] + p.eps;
            u[i] = p.R * wanted[i] + k_c * (wanted[i] - current) - p.R * p.eps;  // the model's input is V - R eps
        }
        // K's states over the period (forward Euler at the control rate is
        // what firmware does; h is small against 1/w).
        const double d1 = xk2, d2 = -a0 * xk1 - a1 * xk2 + x[0];
        xk1 += h * d1, xk2 += h * d2;
        return u;
    }
};

// The controller every h seconds, its voltages held; the plant by RK4 in
// 10 substeps per period, under the external force f_d(t); from x1 = x0 at
// rest with both coils at the controller's bias.
template <typename Controller, typename Force>
Run sampled_closed_loop(Controller controller, double x0, double t_end, double h, const Force& f_d) {
    const plant::Params<double> p{};
    const double start = controller.bias(p) - p.eps;
    plant::StateVector<double> x{{x0, 0, start, start}};
    Run run;
    const long periods = std::lround(t_end / h);
    const int substeps = 10;
    const double dt = h / substeps;
    for (long k = 0; k < periods; ++k) {
        const plant::InputVector<double> u = controller(p, x, h);
        for (int i = 0; i < 2; ++i) run.peak_voltage[i] = std::max(run.peak_voltage[i], std::abs(u[i] + p.R * p.eps));
        for (int s = 0; s < substeps; ++s) {
            const double t = k * h + s * dt;
            auto loss = [&](const plant::StateVector<double>& at) {
                const double i1 = at[2] + p.eps, i2 = at[3] + p.eps;
                return p.R * (i1 * i1 + i2 * i2);
            };
            const double before = loss(x);
            const auto rate = [&](double tau, const plant::StateVector<double>& at) {
                return plant::rate(p, at, u, plant::DisturbanceVector<double>{{f_d(tau)}});
            };
            x = ctrlgen::rk4_step(rate, t, x, dt);
            run.copper_loss += 0.5 * (before + loss(x)) * dt;
            run.max_gap_fraction = std::max(run.max_gap_fraction, std::abs(x[0]) / p.X0);
            for (int i = 0; i < 2; ++i) run.peak_current[i] = std::max(run.peak_current[i], x[2 + i] + p.eps);
            if (!(run.max_gap_fraction < 1)) {
                run.final_x = x, run.final_time = t;
                return run;
            }
        }
    }
    run.final_x = x;
    run.final_time = t_end;
    return run;
}

}  // namespace voltage
