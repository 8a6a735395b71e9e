// Figure data of the vibrating-base comparison (tools/figures.sh): at 10 Hz,
// both controllers at 95 % of the PID's largest survived amplitude (both
// stay up), then each at 1.05 times its own largest (both touch down).
// Writes DIR/vibrating_base_{adaptive,pid}_{held,lost}.csv.
#include "flywheel_scenario.hpp"

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
    using namespace flywheel_scenario;
    const std::string dir = argc > 1 ? argv[1] : ".";
    Shaking s;
    s.frequency = 10;
    const double pid_largest = largest_survived(Controller::pid, s, 50.0);
    for (Controller c : {Controller::adaptive, Controller::pid}) {
        const double own = c == Controller::pid ? pid_largest : largest_survived(c, s, 50.0);
        for (const auto& [what, amplitude] : {std::pair{"held", 0.95 * pid_largest}, std::pair{"lost", 1.05 * own}}) {
            Shaking at = s;
            at.amplitude = amplitude;
            std::vector<TraceRow> trace;
            const Outcome o = run(c, at, &trace);
            const std::string path = dir + "/vibrating_base_" + name(c) + "_" + what + ".csv";
            std::FILE* f = std::fopen(path.c_str(), "w");
            if (!f) return 1;
            std::fprintf(f, "t,x_l,y_l,i5,i7,a_x\n");
            for (const TraceRow& r : trace) std::fprintf(f, "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", r[0], r[1], r[2], r[3], r[4], r[5]);
            std::fclose(f);
            std::printf("%s: %s, A = %.4f m/s^2, %s\n", path.c_str(), name(c), amplitude,
                        o.touched ? ("touchdown at t = " + std::to_string(o.time) + " s").c_str() : "held");
        }
    }
    return 0;
}
