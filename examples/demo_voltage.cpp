// Liu and He's motivation, measured: the copper loss of the voltage-driven
// bearing (specs/amb_voltage1.toml) under the generated nonlinear output
// feedback with a 0.1 A bias, against a conventional linear controller with
// a 1 A bias, on the same external force; and the generated law's
// convergence from 0.9 X0 in continuous time.
#include "voltage_scenario.hpp"

#include <cmath>
#include <cstdio>

namespace {

// A 1 N load step at 0.1 s and 0.5 N at 25 Hz on top, for 1 s (K(s) has
// no integrator: the step leaves 1 N / K(0) = 56 um).
double load(double t) {
    const double pi = 3.14159265358979323846;
    return (t >= 0.1 ? 1.0 : 0.0) + 0.5 * std::sin(2 * pi * 25 * t);
}

template <typename Controller>
void report(const char* name, const Controller& controller) {
    const voltage::Run run = voltage::sampled_closed_loop(controller, 0.0, 1.0, 5e-5, load);
    const voltage::plant::Params<double> p{};
    std::printf("  %-34s copper loss %7.3f J (mean %6.3f W), peak |x| %5.1f um, peak currents %.2f A / %.2f A, peak voltages %5.1f V / %5.1f V\n",
                name, run.copper_loss, run.copper_loss / run.final_time, run.max_gap_fraction * p.X0 * 1e6, run.peak_current[0],
                run.peak_current[1], run.peak_voltage[0], run.peak_voltage[1]);
}

}  // namespace

int main() {
    std::printf("Voltage-driven bearing (Liu and He), 1 s under a 1 N load step and 0.5 N at 25 Hz, control at 20 kHz:\n");
    report("generated backstepping, 0.1 A bias", voltage::Backstepping{});
    report("linear, 1 A bias", voltage::Conventional{});
    const voltage::Run low = voltage::sampled_closed_loop(voltage::Backstepping{}, 0.0, 1.0, 5e-5, load);
    const voltage::Run high = voltage::sampled_closed_loop(voltage::Conventional{}, 0.0, 1.0, 5e-5, load);
    std::printf("  the low-bias law takes %.1f %% of the linear controller's copper loss\n", 100 * low.copper_loss / high.copper_loss);
    const voltage::plant::Params<double> p{};
    std::printf("Theorem 1 in continuous time, from 0.9 X0 (the law's gains grow with the near coil's inductance: w has L^3 of it, (30) squares w):\n");
    for (double x0 : {0.5, 0.9}) {
        const voltage::ContinuousRun run = voltage::continuous_closed_loop(x0 * p.X0, 0, 0.3, 1e-3);
        std::printf("  from %.1f X0: x = %.1e m after 0.3 s, peak voltages %.4g V / %.4g V, peak currents %.2f A / %.2f A\n", x0,
                    run.samples.back().x[0], run.peak_voltage[0], run.peak_voltage[1], run.peak_current[0], run.peak_current[1]);
    }
    return 0;
}
