// Closed loop of the generated third-order plant under the generated laws,
// from the paper's initial condition (x1 = 250 um, x3 = 1 uWb), with three
// fixed steps spanning two decades: the placed-pole law with the regularized
// band converges the same way at every step; the paper's band law (14) and
// its Table 1 gains do not do what the paper claims (docs/paper-errata.md).
// The fourth-order model's closed loops are in test_section4.cpp.
#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_paper.hpp"
#include "amb_flux3/fl_sign_band.hpp"
#include "amb_flux3_scenario.hpp"

#include <gtest/gtest.h>

#include <utility>

namespace {

using amb_flux3_scenario::Result;
constexpr double kSteps[] = {1e-6, 1e-5, 1e-4};

template <typename Gains, typename Evaluate>
auto law_of(const Gains& gains, const Evaluate& evaluate) {
    return [gains, evaluate](const amb_flux3::StateVector<double>& x) {
        const auto out = evaluate(amb_flux3::Params<double>{}, gains, x);
        return std::pair<double, bool>{out.u[0], static_cast<int>(out.mode) == 0};
    };
}

}  // namespace

TEST(ClosedLoop, PlacedPolesConvergeAtEveryStep) {
    const auto law = law_of(amb_flux3::fl::Gains<double>{}, [](const auto&... a) { return amb_flux3::fl::evaluate(a...); });
    std::vector<Result> runs;
    for (double h : kSteps) {
        const Result r = amb_flux3_scenario::run(law, h, 2.0);
        SCOPED_TRACE("h = " + std::to_string(h));
        EXPECT_TRUE(r.finite);
        EXPECT_GE(r.micron_time, 0.0) << "never stays within 1 um";
        EXPECT_LT(r.micron_time, 1.0);
        EXPECT_GE(r.settling_time, 0.0);
        EXPECT_LT(r.settling_time, 0.8) << "settles well under 1 s";
        EXPECT_LT(r.final_error, 1e-6);
        EXPECT_LT(r.peak_voltage, 5.0) << "bounded voltage";
        EXPECT_GE(r.flux_crossings, 1) << "the flux crosses zero (the singular set) without NaN";
        EXPECT_EQ(r.coil_overlap, 0.0) << "only one coil flux is non-zero at a time";
        EXPECT_LT(r.coil_mismatch, 1e-15);
        EXPECT_LT(r.peak_flux, 1e-4);  // far below saturation (about 1.7e-3 Wb at 1.2 T over Ag)
        runs.push_back(r);
    }
    // The same trajectory whatever the step: the band behaviour is continuous.
    for (const Result& r : runs) {
        EXPECT_NEAR(r.settling_time, runs[0].settling_time, 1e-3);
        EXPECT_NEAR(r.peak_voltage, runs[0].peak_voltage, 1e-3 * runs[0].peak_voltage);
    }
}

TEST(ClosedLoop, PaperBandLawDependsOnTheStepAndDoesNotSettle) {
    // u = -k sgn(x3) in the band pushes the flux back to zero, where there is
    // no force: the outcome is decided by how far one step overshoots the band.
    const auto placed = law_of(amb_flux3::fl_sign_band::Gains<double>{}, [](const auto&... a) { return amb_flux3::fl_sign_band::evaluate(a...); });
    const auto paper = law_of(amb_flux3::fl_paper::Gains<double>{}, [](const auto&... a) { return amb_flux3::fl_paper::evaluate(a...); });
    int settled = 0;
    for (double h : kSteps) {
        const Result a = amb_flux3_scenario::run(placed, h, 2.0), b = amb_flux3_scenario::run(paper, h, 2.0);
        EXPECT_EQ(a.peak_voltage, 1000.0);  // every entry into the band applies the full k
        EXPECT_LT(b.micron_time, 0.0) << "h = " << h;
        settled += a.micron_time >= 0;
    }
    EXPECT_LT(settled, 3) << "with the paper's band law the placed-pole loop no longer settles at every step";
}

TEST(ClosedLoop, TableOneGainsSettleInMinutesNotUnderOneSecond) {
    // s^3 + 180 s^2 + 8 s + 0.2 has poles near -0.022 +- 0.025i: the paper's
    // "settling time below 1 s" does not hold for law (15) with these gains.
    const amb_flux3::fl_paper::Gains<double> table1;
    amb_flux3::fl::Gains<double> gains;  // the regularized band, to isolate the gains
    gains.alpha_y_0 = table1.alpha_y_0;
    gains.alpha_y_1 = table1.alpha_y_1;
    gains.alpha_y_2 = table1.alpha_y_2;
    const Result r = amb_flux3_scenario::run(law_of(gains, [](const auto&... a) { return amb_flux3::fl::evaluate(a...); }), 1e-3, 400.0);
    EXPECT_TRUE(r.finite);
    EXPECT_GT(r.settling_time, 150.0);
    EXPECT_LT(r.settling_time, 250.0);
}

