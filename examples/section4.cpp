// section4 OUTDIR: the scenarios of section 4 of Mystkowski et al. (2017)
// (section4.hpp) with the Table 1 gains and the placed poles; writes one CSV per
// scenario and gain set (SCENARIO_GAINS.csv) and costs.csv (eq. (38)) into
// OUTDIR, and prints a summary. tools/figures.sh draws them.
#include "section4.hpp"

#include <cstdio>
#include <string>

namespace {

using section4::Gains;


}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: section4 OUTDIR\n");
        return 2;
    }
    const std::string dir = argv[1];
    auto path = [&](const char* scenario, Gains g) { return dir + "/" + scenario + "_" + section4::name(g) + ".csv"; };
    std::FILE* costs = std::fopen((dir + "/costs.csv").c_str(), "w");
    if (!costs) {
        std::fprintf(stderr, "section4: cannot write %s/costs.csv\n", dir.c_str());
        return 1;
    }
    std::fprintf(costs, "model,gains,horizon,h,J1,J2,J2_coils\n");
    for (Gains g : {Gains::table1, Gains::placed}) {
        const char* gn = section4::name(g);
        // Third order (Figs. 3-5); the long Table 1 run is also its settled cost.
        const double h3 = g == Gains::table1 ? 1e-4 : 1e-5;
        const auto a = section4::flux3(g, h3, section4::flux3_horizon(g), path("flux3", g));
        std::printf("flux3  %-6s h=%g: settling (2%%) %s, < 1 um from %s, peak |u| %.3g V, peak |x3| %.3g Wb, coil overlap %g\n",
                    gn, h3, amb_flux3_scenario::time_text(a.settling_time).c_str(), amb_flux3_scenario::time_text(a.micron_time).c_str(), a.peak_voltage, a.peak_flux, a.coil_overlap);
        // Fourth order from Table 1's x(0) (Fig. 6).
        const auto b = section4::flat(g, 1e-5, section4::flat_horizon(g), path("flat", g));
        std::printf("flat   %-6s h=1e-5: settling (2%%) %s, < 1 um from %s, peak |u| %.3g V, switches %d\n", gn,
                    amb_flux3_scenario::time_text(b.settling_time).c_str(), amb_flux3_scenario::time_text(b.micron_time).c_str(), b.peak_voltage, b.switches);
        // Load pulse (Fig. 7).
        const auto e = section4::load(g, 1e-5, section4::kLoadHorizon, path("load", g));
        const auto& c = e.run;
        std::printf("load   %-6s h=1e-5: peak |x1| %.4g m while on, x1 %.4g m at the end of the pulse, %.4g m after; "
                    "overall %.4g m at %.3f s (gap %.2g m: %s), |x1(%g s)| %.3g m, peak |u| %.3g V, switches %d\n",
                    gn, e.peak_while_on, e.x1_at_off, e.peak_after, c.peak_position, c.peak_position_time, section4::kGap,
                    c.peak_position >= section4::kGap ? "TOUCHDOWN" : "inside", section4::kLoadHorizon, c.final_error,
                    c.peak_voltage, c.switches);
        // Current ripple (Fig. 8), against the undisturbed run.
        const auto d = section4::ripple_effect(g, 1e-6, section4::kRippleHorizon, path("ripple", g));
        std::printf("ripple %-6s h=1e-6: max |x1 - x1 undisturbed| %.3g m at %.4f s (%.3g m after %.1f s), peak |u| %.3g V "
                    "(undisturbed %.3g V), switches %d (undisturbed %d)\n",
                    gn, d.max_x1_difference, d.max_x1_difference_time, d.max_x1_difference_after, section4::kRippleEnd + 0.1,
                    d.disturbed.peak_voltage, d.clean.peak_voltage, d.disturbed.switches, d.clean.switches);
        // Costs (38) over 5 s, and until settled for the Table 1 gains.
        const auto a5 = section4::flux3(g, 1e-5, section4::kCostShortHorizon);
        const auto b5 = section4::flat(g, 1e-5, section4::kCostShortHorizon);
        std::fprintf(costs, "3rd,%s,%g,%g,%.9g,%.9g,%.9g\n", gn, section4::kCostShortHorizon, 1e-5, a5.J1, a5.J2, a5.J2_coils);
        std::fprintf(costs, "4th,%s,%g,%g,%.9g,%.9g,%.9g\n", gn, section4::kCostShortHorizon, 1e-5, b5.J1, b5.J2, b5.J2);
        std::printf("costs  %-6s 5 s: 3rd J1 %.4g J2 %.4g (coils %.4g); 4th J1 %.4g J2 %.4g\n", gn, a5.J1, a5.J2, a5.J2_coils,
                    b5.J1, b5.J2);
        if (g == Gains::table1) {
            std::fprintf(costs, "3rd,%s,%g,%g,%.9g,%.9g,%.9g\n", gn, section4::flux3_horizon(g), h3, a.J1, a.J2, a.J2_coils);
            std::fprintf(costs, "4th,%s,%g,%g,%.9g,%.9g,%.9g\n", gn, section4::flat_horizon(g), 1e-5, b.J1, b.J2, b.J2);
            std::printf("costs  %-6s settled (%g s / %g s): 3rd J1 %.4g J2 %.4g; 4th J1 %.4g J2 %.4g\n", gn,
                        section4::flux3_horizon(g), section4::flat_horizon(g), a.J1, a.J2, b.J1, b.J2);
        }
    }
    std::fclose(costs);
    return 0;
}
