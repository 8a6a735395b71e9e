// The vibrating-base comparison of Sivrioglu (2007, section 4) on the whole
// generated flywheel rotor (examples/flywheel_scenario.hpp): the largest base
// acceleration amplitude A (shaken at 45 degrees, 10 Hz and 50 Hz) that the
// four adaptive laws and the four biased PIDs each survive (ramped up over
// 0.5 s, then held to 2.5 s) without touchdown, the same 2 A coil-current
// limit for both, the adaptive estimates projected, the PID tuned to the
// adaptive loop's slowest pole (docs/paper-errata.md, "vibrating base").
// The search is sound: each controller survives its reported A and touches
// down at 5 % above it, at two control periods; the ratio is recorded.
#include "flywheel_scenario.hpp"

#include <gtest/gtest.h>

#include <string>

using namespace flywheel_scenario;

namespace {

struct Case {
    double frequency, spin;
};

void check(const Case& k) {
    Shaking s;
    s.frequency = k.frequency;
    s.spin = k.spin;
    double largest[2] = {0, 0};
    for (Controller c : {Controller::adaptive, Controller::pid}) {
        const double a = largest_survived(c, s, 50.0);
        largest[c == Controller::adaptive ? 0 : 1] = a;
        ASSERT_GT(a, 0.0) << name(c);
        ASSERT_LT(a, 50.0) << name(c) << ": the search found no touchdown";
        for (double h : {1e-5, 5e-6}) {
            SCOPED_TRACE(std::string(name(c)) + ", h = " + std::to_string(h));
            Shaking at = s;
            at.step = h;
            at.amplitude = a;
            const Outcome survives = run(c, at);
            EXPECT_FALSE(survives.touched) << "touched down at t = " << survives.time << " with A = " << a;
            EXPECT_LE(survives.largest_current, 2.0 + 1e-9);
            at.amplitude = 1.05 * a;
            const Outcome lost = run(c, at);
            EXPECT_TRUE(lost.touched) << "survives 1.05 A = " << 1.05 * a;
            // Not spinning, at the lower bearing, the paper's worst case (its
            // smaller a_l: less authority). Spinning at 60 Hz the PIDs lose the
            // upper one (measured), the gyroscopic coupling moving the tilt.
            if (k.spin == 0)
                EXPECT_TRUE(lost.touched_at == fw::state::x_l || lost.touched_at == fw::state::y_l) << "touched at state " << lost.touched_at;
            EXPECT_GE(lost.touched_at, 0);
        }
    }
    const double ratio = largest[0] / largest[1];
    ::testing::Test::RecordProperty("adaptive_A", std::to_string(largest[0]));
    ::testing::Test::RecordProperty("pid_A", std::to_string(largest[1]));
    ::testing::Test::RecordProperty("ratio", std::to_string(ratio));
    std::printf("f = %g Hz, spin %g rad/s: adaptive survives A = %.4f m/s^2, PID %.4f, ratio %.3f\n", k.frequency, k.spin,
                largest[0], largest[1], ratio);
    // Measured on 2026-12-13: 1.12 (10 Hz), 1.93 (50 Hz), 1.99 (50 Hz, rotor at
    // 60 Hz); the paper reports about 2.
    EXPECT_GT(ratio, 0.5);
    EXPECT_LT(ratio, 4.0);
}

}  // namespace

TEST(VibratingBase, PidConfinedToItsLinearRange) {
    // With each PID coil kept at or below 2 i0 = 1 A (i within [-i0, i0]: the
    // linear differential range), the PID survives less: the ratio rises.
    // Measured on 2026-12-13: 10 Hz 2.38, 50 Hz 3.45 (2 A: 1.12, 1.93).
    for (double f : {10.0, 50.0}) {
        Shaking s;
        s.frequency = f;
        const double adaptive = largest_survived(Controller::adaptive, s, 50.0);
        s.pid_current_limit = 1.0;
        const double linear = largest_survived(Controller::pid, s, 50.0);
        s.pid_current_limit = 0;
        const double full = largest_survived(Controller::pid, s, 50.0);
        std::printf("f = %g Hz: PID within 1 A survives A = %.4f m/s^2 (2 A: %.4f), adaptive/PID = %.3f\n", f, linear, full,
                    adaptive / linear);
        EXPECT_LT(linear, 0.9 * full);
        EXPECT_GT(adaptive / linear, 1.5);
    }
}

TEST(VibratingBase, At10Hz) { check({10, 0}); }
TEST(VibratingBase, At50Hz) { check({50, 0}); }
TEST(VibratingBase, At50HzSpinningAt60Hz) { check({50, 2 * 3.14159265358979323846 * 60}); }

TEST(VibratingBase, SlowRampAsInThePaper) {
    // The paper's protocol: the amplitude grows slowly (0.1 m/s^2 per s at
    // 10 Hz, 1 at 50 Hz) until touchdown. The amplitude then is near the
    // largest held amplitude each controller survives (within 30 %); the
    // ratio is recorded. Measured on 2026-12-13: 10 Hz adaptive 1.107, PID
    // 1.157 m/s^2 (0.96); 50 Hz 19.30 and 11.20 (1.72).
    for (double f : {10.0, 50.0}) {
        Shaking s;
        s.frequency = f;
        const double ramp = f == 10 ? 0.1 : 1.0;
        double at_touchdown[2];
        for (Controller c : {Controller::adaptive, Controller::pid}) {
            const Outcome o = ramped_until_touchdown(c, s, ramp, 40.0);
            ASSERT_TRUE(o.touched) << name(c) << " at " << f << " Hz never touched down";
            const double held = largest_survived(c, s, 50.0);
            EXPECT_NEAR(o.amplitude, held, 0.3 * held) << name(c) << " at " << f << " Hz";
            at_touchdown[c == Controller::adaptive ? 0 : 1] = o.amplitude;
        }
        std::printf("f = %g Hz, slow ramp: adaptive touches down at A = %.3f m/s^2, PID at %.3f, ratio %.3f\n", f, at_touchdown[0],
                    at_touchdown[1], at_touchdown[0] / at_touchdown[1]);
        ::testing::Test::RecordProperty("ramp_ratio_" + std::to_string(static_cast<int>(f)), std::to_string(at_touchdown[0] / at_touchdown[1]));
    }
}
