// The closed-loop demo of the third-order bearing (Mystkowski et al. 2017,
// section 4.1) with the generated plant and laws: the placed-pole law the spec
// ships, the paper's Table 1 gains, and the paper's band law (14).
#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_paper.hpp"
#include "amb_flux3/fl_sign_band.hpp"
#include "amb_flux3_scenario.hpp"

#include <cstdio>

namespace {

template <typename Gains, typename Evaluate>
auto law_of(const Gains& gains, const Evaluate& evaluate) {
    return [gains, evaluate](const amb_flux3::StateVector<double>& x) {
        const amb_flux3::Params<double> p;
        const auto out = evaluate(p, gains, x);
        return std::pair<double, bool>{out.u[0], static_cast<int>(out.mode) == 0};
    };
}

void print(const char* what, double h, const amb_flux3_scenario::Result& r) {
    std::printf("  %-34s h = %-6g settling (2%%) %-9s |x1| < 1 um from %-9s peak |u| %8.3g V  final |x1| %9.3g m  peak |x3| %8.3g Wb%s\n",
                what, h, amb_flux3_scenario::time_text(r.settling_time).c_str(), amb_flux3_scenario::time_text(r.micron_time).c_str(), r.peak_voltage, r.final_error, r.peak_flux,
                r.finite ? "" : "  NaN/inf!");
}

}  // namespace

int main() {
    using namespace amb_flux3;
    std::printf("amb_flux3 closed loop from x1 = 250 um, x2 = 0, x3 = 1 uWb (Mystkowski et al. 2017, Table 1)\n\n");

    std::printf("controller fl: the spec's placed poles, regularized singular band:\n");
    for (double h : {1e-6, 1e-5, 1e-4}) print("fl", h, amb_flux3_scenario::run(law_of(fl::Gains<double>{}, [](const auto&... a) { return fl::evaluate(a...); }), h, 2.0));

    std::printf("\nthe paper's gains alpha = (0.2, 8, 180) with the regularized band (the poles of\n"
                "s^3 + 180 s^2 + 8 s + 0.2 are in generated/amb_flux3/derivation.md, controller fl_paper):\n");
    // fl's regularized band with fl_paper's gains (the spec's Table 1 values).
    const fl_paper::Gains<double> table1;
    fl::Gains<double> paper_gains;
    paper_gains.alpha_y_0 = table1.alpha_y_0;
    paper_gains.alpha_y_1 = table1.alpha_y_1;
    paper_gains.alpha_y_2 = table1.alpha_y_2;
    print("fl with Table 1 gains", 1e-4, amb_flux3_scenario::run(law_of(paper_gains, [](const auto&... a) { return fl::evaluate(a...); }), 1e-4, 400.0));

    std::printf("\nthe paper's band law (14), u = -k sgn(x3) with k = 1000 V in |x3| <= 1 uWb:\n");
    for (double h : {1e-6, 1e-5, 1e-4}) {
        print("placed poles (fl_sign_band)", h,
              amb_flux3_scenario::run(law_of(fl_sign_band::Gains<double>{}, [](const auto&... a) { return fl_sign_band::evaluate(a...); }), h, 2.0));
        print("Table 1 gains (fl_paper)", h,
              amb_flux3_scenario::run(law_of(fl_paper::Gains<double>{}, [](const auto&... a) { return fl_paper::evaluate(a...); }), h, 2.0));
    }
    std::printf("\nThe band law (14) holds the flux at zero (no force) and its outcome depends on the step;\n"
                "the regularized band gives the same result at every step. See docs/paper-errata.md.\n");
    return 0;
}
