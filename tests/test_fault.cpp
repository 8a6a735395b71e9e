// The fault behaviour of generated laws: a measurement that is not finite (a
// sensor fault) or an input the law cannot compute finitely (a NaN gain, a
// division at a singular point) gives the mode `fault` and u = 0, and leaves
// the memory as it was, so that the law continues where it stood when good
// samples return.
#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_sign_band.hpp"
#include "amb_flywheel/adaptive_xu.hpp"
#include "amb_selfsensing4/flat_placed.hpp"
#include "amb_voltage1/backstepping.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <typename Memory>
bool same_bytes(const Memory& a, const Memory& b) {
    return std::memcmp(&a, &b, sizeof(Memory)) == 0;
}

TEST(Fault, NonFiniteStateOfAMemorylessLaw) {
    namespace law = amb_flux3::fl;
    const amb_flux3::Params<double> p{};
    const law::Gains<double> c{};
    for (int i = 0; i < 3; ++i)
        for (const double bad : {kNaN, kInf, -kInf}) {
            amb_flux3::StateVector<double> x{{1e-4, 0.0, 2e-5}};
            x[i] = bad;
            const auto out = law::evaluate(p, c, x);
            EXPECT_EQ(out.mode, law::Mode::fault) << "x[" << i << "] = " << bad;
            EXPECT_EQ(out.u[0], 0.0);
            const auto lean = law::control(p, c, x);
            EXPECT_EQ(lean.mode, law::Mode::fault);
            EXPECT_EQ(lean.u[0], 0.0);
        }
    // and a finite state is not one
    const auto good = law::evaluate(p, c, amb_flux3::StateVector<double>{{1e-4, 0.0, 2e-5}});
    EXPECT_EQ(good.mode, law::Mode::regular);
    EXPECT_TRUE(std::isfinite(good.u[0]) && good.u[0] != 0.0);
}

// The sign band law maps a NaN flux to sign(NaN) = 0, a finite u: the fault
// must come from the measurement, not from u.
TEST(Fault, NaNThatWouldGiveAFiniteInput) {
    namespace law = amb_flux3::fl_sign_band;
    const auto out = law::evaluate(amb_flux3::Params<double>{}, law::Gains<double>{},
                                   amb_flux3::StateVector<double>{{1e-4, 0.0, kNaN}});
    EXPECT_EQ(out.mode, law::Mode::fault);
    EXPECT_EQ(out.u[0], 0.0);
}

// A run-time epsilon of NaN skipped the band and x3 = 0 divided by zero (u =
// -inf): a fault. Away from the band the law does not use epsilon, and its u
// is right (parameters and gains are not tested each call: a bad one is a
// fault where it makes u so).
TEST(Fault, NaNGainAtTheSingularSet) {
    namespace law = amb_flux3::fl;
    law::Gains<double> c{};
    c.epsilon = kNaN;
    const amb_flux3::Params<double> p{};
    const auto singular = law::evaluate(p, c, amb_flux3::StateVector<double>{{1e-4, 0.0, 0.0}});
    EXPECT_EQ(singular.mode, law::Mode::fault);
    EXPECT_EQ(singular.u[0], 0.0);
    const amb_flux3::StateVector<double> away{{1e-4, 0.0, 2e-5}};
    const auto regular = law::evaluate(p, c, away);
    EXPECT_EQ(regular.mode, law::Mode::regular);
    EXPECT_EQ(regular.u[0], law::evaluate(p, law::Gains<double>{}, away).u[0]);
    const auto band = law::evaluate(amb_flux3::Params<double>{}, law::Gains<double>{},
                                    amb_flux3::StateVector<double>{{1e-4, 0.0, 0.0}});
    EXPECT_NE(band.mode, law::Mode::fault) << "x3 = 0 with the spec's epsilon is the band, not a fault";
    EXPECT_TRUE(std::isfinite(band.u[0]));
}

// One NaN sample switched flat_placed's remembered mode, and it stayed
// switched when good samples returned (u = (0.107, 1.150) for (0.380, 1.491)).
TEST(Fault, RememberedModeIsKeptThroughABadSample) {
    namespace law = amb_selfsensing4::flat_placed;
    const amb_selfsensing4::Params<double> p{};
    const law::Gains<double> c{};
    // A trajectory through both alternatives' regions.
    std::vector<amb_selfsensing4::StateVector<double>> samples;
    for (int k = 0; k < 40; ++k) {
        const double s = std::sin(0.3 * k), q = std::cos(0.2 * k);
        samples.push_back({{1e-4 * s, 1e-3 * q, 2e-5 * (1.2 + s), 2e-5 * (1.2 - q)}});
    }
    law::Memory clean{}, faulted{};
    int compared = 0, modes_seen = 0;
    law::Mode last = clean.mode;
    for (size_t k = 0; k < samples.size(); ++k) {
        if (k % 7 == 3) {
            for (const double bad : {kNaN, kInf}) {
                auto x = samples[k];
                x[k % 4] = bad;
                const law::Memory before = faulted;
                const auto out = law::evaluate(p, c, x, faulted);
                EXPECT_EQ(out.mode, law::Mode::fault);
                EXPECT_EQ(out.u[0], 0.0);
                EXPECT_EQ(out.u[1], 0.0);
                EXPECT_TRUE(same_bytes(before, faulted)) << "the memory changed on a fault at sample " << k;
            }
        }
        const auto a = law::evaluate(p, c, samples[k], clean);
        const auto b = law::evaluate(p, c, samples[k], faulted);
        EXPECT_EQ(a.mode, b.mode) << "sample " << k;
        EXPECT_EQ(a.u[0], b.u[0]) << "sample " << k;
        EXPECT_EQ(a.u[1], b.u[1]) << "sample " << k;
        EXPECT_NE(a.mode, law::Mode::fault);
        modes_seen += a.mode != last;
        last = a.mode;
        ++compared;
    }
    EXPECT_EQ(compared, 40);
    EXPECT_GT(modes_seen, 0) << "the trajectory should switch modes, or the test shows nothing";
}

// A law with states: step() on a fault advances nothing.
template <typename Law, typename Params, typename Gains, typename Measured>
void expect_step_holds_on_fault(const Params& p, const Gains& c, const std::vector<Measured>& samples,
                                typename Law::template ControllerMemory<double> memory) {
    auto clean = memory, faulted = memory;
    const double dt = 5e-5;
    Law::prepare(clean, dt);
    Law::prepare(faulted, dt);
    for (size_t k = 0; k < samples.size(); ++k) {
        if (k % 5 == 2) {
            auto y = samples[k];
            y[0] = kNaN;
            const auto before = faulted;
            const auto out = Law::step(p, c, y, faulted, dt);
            EXPECT_EQ(out.mode, Law::fault_mode);
            EXPECT_TRUE(same_bytes(before, faulted)) << "step() advanced the states on a fault at " << k;
        }
        const auto a = Law::step(p, c, samples[k], clean, dt);
        const auto b = Law::step(p, c, samples[k], faulted, dt);
        for (int j = 0; j < a.u.size(); ++j) EXPECT_EQ(a.u[j], b.u[j]) << "sample " << k;
        EXPECT_NE(a.mode, Law::fault_mode);
    }
    EXPECT_TRUE(same_bytes(clean, faulted));
}

struct Voltage1 {
    template <typename Scalar>
    using ControllerMemory = amb_voltage1::backstepping::Memory<Scalar>;
    static constexpr auto fault_mode = amb_voltage1::backstepping::Mode::fault;
    template <typename... A> static void prepare(A&&... a) { amb_voltage1::backstepping::prepare(a...); }
    template <typename... A> static auto step(A&&... a) { return amb_voltage1::backstepping::step(a...); }
};

struct FlywheelAxis {
    template <typename Scalar>
    using ControllerMemory = amb_flywheel::adaptive_xu::Memory<Scalar>;
    static constexpr auto fault_mode = amb_flywheel::adaptive_xu::Mode::fault;
    template <typename... A> static void prepare(A&&... a) { amb_flywheel::adaptive_xu::prepare(a...); }
    template <typename... A> static auto step(A&&... a) { return amb_flywheel::adaptive_xu::step(a...); }
};

TEST(Fault, StepOfLinearStatesHoldsThem) {
    const amb_voltage1::Params<double> p{};
    std::vector<amb_voltage1::backstepping::Measurements<double>> samples;
    for (int k = 0; k < 20; ++k) {
        const amb_voltage1::StateVector<double> x{{0.3 * p.X0 * std::sin(0.4 * k), 0.0, 0.5 * p.eps, 0.7 * p.eps}};
        samples.push_back(amb_voltage1::backstepping::measure(p, x));
    }
    expect_step_holds_on_fault<Voltage1>(p, amb_voltage1::backstepping::Gains<double>{}, samples,
                                         amb_voltage1::backstepping::Memory<double>{});
}

TEST(Fault, StepOfNonlinearStatesHoldsThem) {
    const amb_flywheel::Params<double> p{};
    std::vector<amb_flywheel::adaptive_xu::Measurements<double>> samples;
    amb_flywheel::StateVector<double> x{};
    for (int k = 0; k < 20; ++k) {
        x[0] = 1e-5 * std::sin(0.4 * k);
        samples.push_back(amb_flywheel::adaptive_xu::measure(p, x));
    }
    expect_step_holds_on_fault<FlywheelAxis>(p, amb_flywheel::adaptive_xu::Gains<double>{}, samples,
                                             amb_flywheel::adaptive_xu::Memory<double>{});
}

// Float too: the check is IEEE arithmetic, which float has.
TEST(Fault, InFloat) {
    namespace law = amb_flux3::fl;
    const auto out = law::control(amb_flux3::Params<float>{}, law::Gains<float>{},
                                  amb_flux3::StateVector<float>{{1e-4f, std::numeric_limits<float>::quiet_NaN(), 2e-5f}});
    EXPECT_EQ(out.mode, law::Mode::fault);
    const auto good = law::control(amb_flux3::Params<float>{}, law::Gains<float>{}, amb_flux3::StateVector<float>{{1e-4f, 0.0f, 2e-5f}});
    EXPECT_EQ(good.mode, law::Mode::regular);
}

}  // namespace
