// The vibrating-base comparison of Sivrioglu (2007, section 4) on the
// generated flywheel rotor: the largest base acceleration the adaptive laws
// and the biased PIDs each survive (examples/flywheel_scenario.hpp; the same
// search tests/test_vibrating_base.cpp checks).
#include "flywheel_scenario.hpp"

#include <cstdio>

int main() {
    using namespace flywheel_scenario;
    std::printf("\nVibrating base (Sivrioglu 2007): flywheel rotor on two zero-bias switching AMBs, the base shaken\n"
                "at 45 degrees to the actuators (amplitude ramped up over 0.5 s, then held to 2.5 s); 2 A per coil for\n"
                "both controllers; the PID (0.5 A bias) tuned to the adaptive loop's slowest pole (21 rad/s).\n"
                "Largest amplitude survived, touchdown at 0.25 mm:\n");
    struct Case {
        double frequency, spin;
        const char* what;
    };
    for (const Case& k : {Case{10, 0, "10 Hz, not spinning"}, Case{50, 0, "50 Hz, not spinning"},
                          Case{50, 2 * 3.14159265358979323846 * 60, "50 Hz, spinning at 60 Hz"}}) {
        Shaking s;
        s.frequency = k.frequency;
        s.spin = k.spin;
        const double adaptive = largest_survived(Controller::adaptive, s, 50.0);
        const double pid = largest_survived(Controller::pid, s, 50.0);
        std::printf("  %-26s adaptive %6.3f m/s^2, PID %6.3f m/s^2, adaptive/PID = %.2f (the paper: about 2)\n", k.what,
                    adaptive, pid, adaptive / pid);
    }
    std::printf("The paper's protocol, the amplitude growing slowly until touchdown:\n");
    for (const double f : {10.0, 50.0}) {
        Shaking s;
        s.frequency = f;
        const double ramp = f == 10 ? 0.1 : 1.0;
        const double adaptive = ramped_until_touchdown(Controller::adaptive, s, ramp, 40.0).amplitude;
        const double pid = ramped_until_touchdown(Controller::pid, s, ramp, 40.0).amplitude;
        std::printf("  %2.0f Hz, +%.1f m/s^2 per s       adaptive %6.3f m/s^2, PID %6.3f m/s^2, adaptive/PID = %.2f\n", f, ramp,
                    adaptive, pid, adaptive / pid);
    }
    return 0;
}
