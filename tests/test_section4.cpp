// Section 4 of Mystkowski et al. (2017) (Figs. 3-9) reproduced with the
// generated plants and laws (examples/section4.hpp, the same runs the figure
// program section4 draws), each with the Table 1 gains and with the placed
// poles, at several fixed steps that must agree. Every test writes its CSV into
// CTRLGEN_TEST_OUTPUT_DIR. What holds and what does not: docs/paper-errata.md.
#include "section4.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using section4::Gains;
constexpr double kSteps[] = {1e-6, 1e-5, 1e-4};
constexpr double kX1_0 = 250e-6;

std::string csv(const std::string& name) { return std::string(CTRLGEN_TEST_OUTPUT_DIR) + "/section4_" + name + ".csv"; }

// Writes the CSV once, at h = 1e-5 (the runs at the other steps only compare).
std::string csv_at(double h, const std::string& name) { return h == 1e-5 ? csv(name) : std::string{}; }

void expect_relative(double a, double b, double tolerance, const char* what) {
    EXPECT_NEAR(a, b, tolerance * std::max(std::abs(a), std::abs(b))) << what;
}

// Agreement across steps: tight for h <= 1e-5 s; at 1e-4 s the held input
// samples the fast flux loop (poles to -2200 /s) coarsely, so voltage-based
// quantities (J2, peak |u|) differ by a few per cent there.
double tolerance(double h, double fine, double coarse) { return h < 5e-5 ? fine : coarse; }

// Near a switch no state changes per step by more than h times the largest
// |dx/dt| seen (no jump; 10 % margin for the rate's variation inside a step),
// and the rotor's x1, x2 by no more than far from switches. The fluxes do
// change fastest right at a handover (the new coil's voltage steps from ~0 to
// about 0.1 V), which is continuous, not a jump.
void expect_no_jump_at_switches(const amb_selfsensing4_scenario::Result& r, double h) {
    for (int i = 0; i < 4; ++i) {
        SCOPED_TRACE("state x" + std::to_string(i + 1));
        EXPECT_LE(r.max_change_at_switch[i], 1.1 * h * r.max_rate[i] + 1e-300);
        if (i < 2) EXPECT_LE(r.max_change_at_switch[i], 1.1 * r.max_change[i] + 1e-300);
    }
}

}  // namespace

// ---- 1. third order from Table 1's x(0) (Figs. 3-5) ----------------------------

TEST(Section4, Flux3PlacedPolesConvergeWithOneCoilAtATime) {
    std::vector<amb_flux3_scenario::Result> runs;
    for (double h : kSteps) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto r = section4::flux3(Gains::placed, h, 2.0, csv_at(h, "flux3_placed"));
        EXPECT_TRUE(r.finite);
        EXPECT_GT(r.settling_time, 0.3);
        EXPECT_LT(r.settling_time, 0.5);
        EXPECT_LT(r.micron_time, 0.6);
        EXPECT_LT(r.final_error, 1e-6);
        EXPECT_LT(std::abs(r.final_state[1]), 1e-5) << "velocity converges";
        EXPECT_LT(std::abs(r.final_state[2]), 1e-6) << "flux converges";
        EXPECT_EQ(r.coil_overlap, 0.0) << "at most one coil flux non-zero at every instant";
        EXPECT_LT(r.coil_mismatch, 1e-15);
        EXPECT_GE(r.flux_crossings, 1);
        EXPECT_NEAR(r.J2_coils, r.J2, 1e-12 * r.J2) << "switching (9): V1^2 + V2^2 = u^2";
        runs.push_back(r);
    }
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const auto& r = runs[k];
        const double h = kSteps[k];
        EXPECT_NEAR(r.settling_time, runs[0].settling_time, 1e-3);
        expect_relative(r.peak_voltage, runs[0].peak_voltage, 1e-3, "peak |u|");
        expect_relative(r.J1, runs[0].J1, 1e-3, "J1");
        expect_relative(r.J2, runs[0].J2, tolerance(h, 3e-3, 3e-2), "J2");
    }
}

TEST(Section4, Flux3TableOneGainsConvergeInMinutesWithOneCoilAtATime) {
    // The first 5 s at every step (the loop has barely moved: poles near -0.022),
    // then the whole transient at 1e-4 s.
    std::vector<amb_flux3_scenario::Result> runs;
    for (double h : kSteps) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto r = section4::flux3(Gains::table1, h, 5.0);
        EXPECT_TRUE(r.finite);
        EXPECT_EQ(r.coil_overlap, 0.0);
        EXPECT_LT(r.peak_position, 260e-6) << "the initial flux pushes the rotor out by 8 um first";
        EXPECT_GT(r.final_error, 0.5 * kX1_0) << "after 5 s, x1 is still above half its start";
        runs.push_back(r);
    }
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const auto& r = runs[k];
        expect_relative(r.final_error, runs[0].final_error, 1e-3, "x1(5 s)");
        expect_relative(r.peak_position, runs[0].peak_position, 1e-3, "peak |x1|");
        expect_relative(r.J1, runs[0].J1, 1e-3, "J1");
        expect_relative(r.J2, runs[0].J2, tolerance(kSteps[k], 3e-3, 3e-2), "J2");
    }
    const auto r = section4::flux3(Gains::table1, 1e-4, section4::flux3_horizon(Gains::table1), csv("flux3_table1"));
    EXPECT_TRUE(r.finite);
    EXPECT_GT(r.settling_time, 180.0);
    EXPECT_LT(r.settling_time, 190.0);
    EXPECT_LT(r.final_error, 1e-6);
    EXPECT_LT(std::abs(r.final_state[1]), 1e-6);
    EXPECT_LT(std::abs(r.final_state[2]), 1e-6);
    EXPECT_EQ(r.coil_overlap, 0.0);
    EXPECT_LT(r.peak_voltage, 0.02);
}

// ---- 2. fourth order from Table 1's x(0) under the switched flat law (Fig. 6) ----

TEST(Section4, FlatPlacedPolesConvergeAndSwitchWithoutJumps) {
    std::vector<amb_selfsensing4_scenario::Result> runs;
    for (double h : kSteps) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto r = section4::flat(Gains::placed, h, 2.0, csv_at(h, "flat_placed"));
        EXPECT_TRUE(r.finite);
        // One switch from (x1, x3) to (x1, x4) at 0.11 s; one more hand-back near
        // the equilibrium (about 1.57 s), where the small remaining force reverses.
        EXPECT_GE(r.switches, 1) << "switches between (x1, x3) and (x1, x4)";
        EXPECT_LE(r.switches, 2);
        EXPECT_GT(r.settling_time, 0.3);
        EXPECT_LT(r.settling_time, 0.5);
        EXPECT_GE(r.micron_time, 0.0) << "stays within 1 um";
        EXPECT_LT(r.final_error, 1e-6);
        EXPECT_LT(r.peak_voltage, 5.0);
        for (int i = 1; i < 4; ++i) EXPECT_LT(std::abs(r.final_state[i]), 1e-6) << "x" << i + 1 << " converges";
        EXPECT_LT(r.peak_position, section4::kGap);
        expect_no_jump_at_switches(r, h);
        runs.push_back(r);
    }
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const auto& r = runs[k];
        const double h = kSteps[k];
        EXPECT_NEAR(r.settling_time, runs[0].settling_time, 1e-3);
        // The peak voltage is at the handover, where the law jumps: how the step samples it matters.
        expect_relative(r.peak_voltage, runs[0].peak_voltage, 6e-2, "peak |u|");
        expect_relative(r.J1, runs[0].J1, 1e-3, "J1");
        expect_relative(r.J2, runs[0].J2, tolerance(h, 1e-2, 6e-2), "J2");
    }
}

TEST(Section4, FlatTableOneGainsConvergeInTenSecondsWithoutSwitching) {
    // From Table 1's x(0) with alpha_2^0 = 0.1 the law stays on (x1, x3) (both
    // fluxes decay slowly, x4 never approaches zero): no switch here; the load
    // test below switches with these gains.
    std::vector<amb_selfsensing4_scenario::Result> runs;
    for (double h : kSteps) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto r = section4::flat(Gains::table1, h, 15.0, csv_at(h, "flat_table1"));
        EXPECT_TRUE(r.finite);
        EXPECT_EQ(r.switches, 0);
        EXPECT_GT(r.settling_time, 9.5);
        EXPECT_LT(r.settling_time, 11.0);
        EXPECT_LT(r.final_error, 1e-6);
        EXPECT_LT(std::abs(r.final_state[1]), 1e-6);
        EXPECT_LT(r.peak_position, section4::kGap);
        runs.push_back(r);
    }
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const auto& r = runs[k];
        EXPECT_NEAR(r.settling_time, runs[0].settling_time, 1e-3);
        expect_relative(r.J1, runs[0].J1, 1e-3, "J1");
        expect_relative(r.J2, runs[0].J2, tolerance(kSteps[k], 1e-2, 0.1), "J2");
    }
}

// ---- 3. square load pulse fe = 0.1 N in [0.5, 1.0) s from rest (Fig. 7) ----------

TEST(Section4, LoadPulseTableOneGainsTouchDown) {
    // The static deflection of the linearized loop is alpha_1^2 fe / (m alpha_1^0)
    // = 2200 * 0.04 / 9000 = 9.8 mm: the rotor leaves the 0.58 mm gap during the pulse.
    std::vector<section4::LoadEffect> runs;
    for (double h : kSteps) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto e = section4::load(Gains::table1, h, section4::kLoadHorizon, csv_at(h, "load_table1"));
        EXPECT_TRUE(e.run.finite);
        EXPECT_GT(e.peak_while_on, section4::kGap) << "touchdown";
        EXPECT_GT(e.run.peak_position, 2.5 * section4::kGap);
        EXPECT_LT(e.run.peak_position, 3.0 * section4::kGap);
        EXPECT_EQ(e.run.switches, 1);
        expect_no_jump_at_switches(e.run, h);
        EXPECT_LT(e.run.final_error, e.run.peak_position) << "returning after the pulse";
        runs.push_back(e);
    }
    for (const auto& e : runs) {
        expect_relative(e.peak_while_on, runs[0].peak_while_on, 1e-3, "peak |x1| while on");
        expect_relative(e.run.peak_position, runs[0].run.peak_position, 1e-3, "peak |x1|");
    }
}

TEST(Section4, LoadPulsePlacedPolesStayInTheGapAndBrakeAfter) {
    // While the load acts x1 goes to alpha_1^2 fe / (m alpha_1^0) = 54 * 0.04 / 5670
    // = 0.381 mm, inside the gap. When it ends the rotor must be braked by coil 1,
    // whose flux the law (x1, x3) has driven to ~1e-11 Wb (v2 = -20 x3): the
    // switched law hands over to (x1, x4) as soon as its own law drives x4 into
    // zero while the other's drives x3 away from it, and the rotor comes back.
    std::vector<section4::LoadEffect> runs;
    for (double h : kSteps) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto e = section4::load(Gains::placed, h, section4::kLoadHorizon, csv_at(h, "load_placed"));
        EXPECT_TRUE(e.run.finite);
        EXPECT_LT(e.peak_while_on, section4::kGap);
        EXPECT_NEAR(e.peak_while_on, 54 * 0.04 / 5670, 0.02e-3);
        EXPECT_LT(e.peak_after, section4::kGap) << "braked after the pulse, no touchdown";
        EXPECT_GE(e.run.switches, 1) << "the other coil takes over to brake";
        EXPECT_LT(e.run.final_error, 1e-5);
        runs.push_back(e);
    }
    for (const auto& e : runs) {
        expect_relative(e.peak_while_on, runs[0].peak_while_on, 1e-3, "peak |x1| while on");
        expect_relative(e.peak_after, runs[0].peak_after, 1e-2, "peak |x1| after");
    }
}

// ---- 4. current ripple 0.45 A at 18 kHz in [0, 0.1] s (Fig. 8) ------------------

namespace {

void ripple_test(Gains g, double bound, double lower) {
    std::vector<section4::RippleEffect> runs;
    for (double h : {1e-6, 5e-7}) {
        SCOPED_TRACE("h = " + std::to_string(h));
        const auto e = section4::ripple_effect(g, h, section4::kRippleHorizon,
                                               h == 1e-6 ? csv(std::string("ripple_") + section4::name(g)) : std::string{});
        EXPECT_TRUE(e.disturbed.finite);
        EXPECT_LT(e.disturbed.peak_position, section4::kGap);
        EXPECT_LT(e.max_x1_difference, bound);
        EXPECT_GT(e.max_x1_difference, lower) << "the ripple is visible in x1";
        EXPECT_GT(e.disturbed.peak_voltage, 2 * e.clean.peak_voltage) << "the law passes the ripple to the voltages";
        runs.push_back(e);
    }
    expect_relative(runs[1].max_x1_difference, runs[0].max_x1_difference, 0.1, "x1 deviation");
}

}  // namespace

TEST(Section4, CurrentRippleTableOneGains) { ripple_test(Gains::table1, 1e-5, 3e-6); }

TEST(Section4, CurrentRipplePlacedPoles) { ripple_test(Gains::placed, 2e-4, 5e-5); }

// ---- 5. costs (38), third against fourth order (Fig. 9) ------------------------

TEST(Section4, CostsOfEquation38) {
    std::FILE* out = std::fopen(csv("costs").c_str(), "w");
    ASSERT_NE(out, nullptr);
    std::fprintf(out, "model,gains,horizon,h,J1,J2,J2_coils\n");
    struct Costs {
        double J1_3, J2_3, J1_4, J2_4;
    };
    auto costs = [&](Gains g, double horizon3, double horizon4, double h3, double h4) {
        const auto a = section4::flux3(g, h3, horizon3);
        const auto b = section4::flat(g, h4, horizon4);
        EXPECT_NEAR(a.J2_coils, a.J2, 1e-12 * a.J2);
        std::fprintf(out, "3rd,%s,%g,%g,%.9g,%.9g,%.9g\n", section4::name(g), horizon3, h3, a.J1, a.J2, a.J2_coils);
        std::fprintf(out, "4th,%s,%g,%g,%.9g,%.9g,%.9g\n", section4::name(g), horizon4, h4, b.J1, b.J2, b.J2);
        return Costs{a.J1, a.J2, b.J1, b.J2};
    };
    for (Gains g : {Gains::table1, Gains::placed}) {
        SCOPED_TRACE(section4::name(g));
        const Costs c = costs(g, 5.0, 5.0, 1e-5, 1e-5), fine = costs(g, 5.0, 5.0, 1e-6, 1e-6);
        expect_relative(fine.J1_3, c.J1_3, 1e-3, "J1 3rd");
        expect_relative(fine.J2_3, c.J2_3, 1e-2, "J2 3rd");
        expect_relative(fine.J1_4, c.J1_4, 1e-3, "J1 4th");
        expect_relative(fine.J2_4, c.J2_4, 1e-2, "J2 4th");
        // The paper: the fourth-order system is better on both. J2 does not hold.
        EXPECT_GT(c.J2_4, c.J2_3) << "the fourth-order loop uses more voltage";
        if (g == Gains::table1) {
            EXPECT_LT(c.J1_4, c.J1_3) << "J1: fourth order better";
            EXPECT_GT(c.J2_4, 100 * c.J2_3);
        } else {
            expect_relative(c.J1_4, c.J1_3, 0.01, "J1: the same poles give the same J1");
            EXPECT_LT(c.J2_4, 2 * c.J2_3);
        }
    }
    // Table 1 gains until settled: 400 s (third order), 30 s (fourth order).
    const Costs settled = costs(Gains::table1, section4::flux3_horizon(Gains::table1), section4::flat_horizon(Gains::table1),
                                1e-4, 1e-4);
    EXPECT_LT(settled.J1_4, settled.J1_3 / 10);
    EXPECT_GT(settled.J2_4, 100 * settled.J2_3);
    std::fclose(out);
}
