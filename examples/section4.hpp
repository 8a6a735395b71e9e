// The scenarios of section 4 of Mystkowski et al. (2017) (Figs. 3-9) on the
// generated plants and laws, each with the paper's Table 1 gains and with the
// spec's placed poles. Shared by the figure program (section4.cpp) and the
// tests (tests/test_section4.cpp): both call the same functions, which run the
// scenario runners of amb_flux3_scenario.hpp and amb_selfsensing4_scenario.hpp.
//
//   flux3   third-order model from Table 1's x(0), law fl (regularized band)
//   flat    fourth-order model from Table 1's x(0), switched flat law
//   load    fourth-order model at rest at the origin with both fluxes at Table 1's
//           1 uWb (no net force), a square pulse fe = 0.1 N on the rotor for
//           t in [0.5, 1.0) s (Fig. 7). Not from both fluxes 0: there the law
//           (x1, x3) holds x3 at 0 for good (v2 = -alpha x3), coil 1 is never
//           energised and the rotor can only be pulled one way.
//   ripple  fourth-order model from Table 1's x(0); the law gets the fluxes
//           computed from measured currents i + 0.45 A sin(2 pi 18 kHz t) for
//           t in [0, 0.1] s, the plant integrates the true state (Fig. 8)
#pragma once

#include "amb_flux3/fl.hpp"
#include "amb_flux3/fl_paper.hpp"
#include "amb_flux3_scenario.hpp"
#include "amb_selfsensing4/flat.hpp"
#include "amb_selfsensing4/flat_placed.hpp"
#include "amb_selfsensing4_scenario.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace section4 {

enum class Gains { table1, placed };
inline const char* name(Gains g) { return g == Gains::table1 ? "table1" : "placed"; }

constexpr double kGap = 0.58e-3;           // s0: |x1| >= s0 is touchdown
constexpr double kLoad = 0.1;              // fe of Table 1 [N]
constexpr double kLoadOn = 0.5, kLoadOff = 1.0;
constexpr double kRippleAmplitude = 0.45;  // [A]
constexpr double kRippleFrequency = 18e3;  // [Hz]
constexpr double kRippleEnd = 0.1;         // [s]
constexpr double kPi = 3.14159265358979323846;

// ---- the laws -------------------------------------------------------------

// fl with its placed poles, or fl's regularized band with fl_paper's Table 1 gains.
inline amb_flux3::fl::Gains<double> flux3_gains(Gains g) {
    amb_flux3::fl::Gains<double> gains;
    if (g == Gains::table1) {
        const amb_flux3::fl_paper::Gains<double> table1;
        gains.alpha_y_0 = table1.alpha_y_0;
        gains.alpha_y_1 = table1.alpha_y_1;
        gains.alpha_y_2 = table1.alpha_y_2;
    }
    return gains;
}

inline auto flux3_law(Gains g) {
    return [gains = flux3_gains(g)](const amb_flux3::StateVector<double>& x) {
        const auto out = amb_flux3::fl::evaluate(amb_flux3::Params<double>{}, gains, x);
        return std::pair<double, bool>{out.u[0], out.mode == amb_flux3::fl::Mode::band};
    };
}

// The switched flat law `flat` (Table 1 gains) or `flat_placed`, with its memory;
// returns {u1, u2, alternative}, alternative 0 = (x1, x3), 1 = (x1, x4).
struct FlatLaw {
    Gains gains;
    amb_selfsensing4::flat::Gains<double> table1{};
    amb_selfsensing4::flat_placed::Gains<double> placed{};
    amb_selfsensing4::flat::Memory table1_memory{};
    amb_selfsensing4::flat_placed::Memory placed_memory{};
    std::tuple<double, double, int> operator()(const amb_selfsensing4::StateVector<double>& x) {
        const amb_selfsensing4::Params<double> p;
        if (gains == Gains::table1) {
            const auto out = amb_selfsensing4::flat::evaluate(p, table1, x, table1_memory);
            return {out.u[0], out.u[1], static_cast<int>(out.mode) / 2};
        }
        const auto out = amb_selfsensing4::flat_placed::evaluate(p, placed, x, placed_memory);
        return {out.u[0], out.u[1], static_cast<int>(out.mode) / 2};
    }
};

// ---- CSV output, decimated to at most about max_rows rows ---------------------

class Csv {
public:
    Csv(const std::string& path, const char* header, double h, double t_end, long max_rows = 5000)
        : file_(path.empty() ? nullptr : std::fopen(path.c_str(), "w")) {
        const long steps = static_cast<long>(t_end / h + 0.5) + 1;
        stride_ = std::max(1L, (steps + max_rows - 1) / max_rows);
        if (file_) std::fprintf(file_, "%s\n", header);
    }
    ~Csv() {
        if (file_) std::fclose(file_);
    }
    Csv(const Csv&) = delete;
    Csv& operator=(const Csv&) = delete;
    bool ok() const { return file_ != nullptr; }
    // Called once per step; writes every stride-th call.
    template <typename... Values>
    void row(const Values&... values) {
        if (!file_ || count_++ % stride_ != 0) return;
        const char* separator = "";
        ((std::fprintf(file_, "%s%.9g", separator, static_cast<double>(values)), separator = ","), ...);
        std::fprintf(file_, "\n");
    }

private:
    std::FILE* file_;
    long stride_ = 1;
    long count_ = 0;
};

// ---- the scenarios ----------------------------------------------------------
// csv: a path to write (empty: none).

inline amb_flux3_scenario::Result flux3(Gains g, double h, double t_end, const std::string& csv = {}) {
    Csv out(csv, "t,x1,x2,x3,u,phi1,phi2,V1,V2,mode", h, t_end);
    amb_flux3_scenario::Options options;
    if (!csv.empty())
        options.record = [&out](const amb_flux3_scenario::Sample& s) {
            out.row(s.t, s.x[0], s.x[1], s.x[2], s.u, s.phi1, s.phi2, s.V1, s.V2, s.in_band ? 0 : 1);
        };
    return amb_flux3_scenario::run_with(flux3_law(g), h, t_end, options);
}

// also: called for every sample besides the CSV (may be empty).
inline amb_selfsensing4_scenario::Result run4(Gains g, double h, double t_end, amb_selfsensing4_scenario::Options options,
                                              const std::string& csv,
                                              const std::function<void(const amb_selfsensing4_scenario::Sample&)>& also = {}) {
    Csv out(csv, "t,x1,x2,x3,x4,u1,u2,fe,x3_measured,x4_measured,mode", h, t_end);
    if (!csv.empty() || also)
        options.record = [&out, &also](const amb_selfsensing4_scenario::Sample& s) {
            out.row(s.t, s.x[0], s.x[1], s.x[2], s.x[3], s.u1, s.u2, s.fe, s.measured[2], s.measured[3], s.alternative);
            if (also) also(s);
        };
    FlatLaw law{g};
    return amb_selfsensing4_scenario::run_with(law, h, t_end, options);
}

inline amb_selfsensing4_scenario::Result flat(Gains g, double h, double t_end, const std::string& csv = {}) {
    return run4(g, h, t_end, {}, csv);
}

inline double load_force(double t) { return t >= kLoadOn && t < kLoadOff ? kLoad : 0.0; }

struct LoadEffect {
    amb_selfsensing4_scenario::Result run;  // run.peak_position: the peak |x1| over the whole run
    double peak_while_on = 0;               // max |x1| while the load acts
    double x1_at_off = 0;                   // x1 when the load ends
    double peak_after = 0;                  // max |x1| after the load ends
};

inline LoadEffect load(Gains g, double h, double t_end, const std::string& csv = {}) {
    amb_selfsensing4_scenario::Options options;
    options.x0 = amb_selfsensing4_scenario::State{};  // at rest at the origin,
    options.x0[2] = options.x0[3] = 1e-6;             // the fluxes of Table 1 balance
    options.load = load_force;
    LoadEffect e;
    bool off_seen = false;
    e.run = run4(g, h, t_end, options, csv, [&](const amb_selfsensing4_scenario::Sample& s) {
        const double a = std::abs(s.x[0]);
        if (s.t < kLoadOff) {
            e.peak_while_on = std::max(e.peak_while_on, a);
        } else {
            if (!off_seen) e.x1_at_off = s.x[0];
            off_seen = true;
            e.peak_after = std::max(e.peak_after, a);
        }
    });
    return e;
}

// The current ripple added to both measured coil currents.
inline double ripple_current(double t) {
    return t <= kRippleEnd ? kRippleAmplitude * std::sin(2 * kPi * kRippleFrequency * t) : 0.0;
}

// The fluxes the law gets from measured currents: x3 = i1 Ag N mu0 / (2 (s0 - x1)),
// x4 = i2 Ag N mu0 / (2 (s0 + x1)), with i = y of the spec plus the ripple.
inline amb_selfsensing4_scenario::State measured_with_ripple(double t, const amb_selfsensing4_scenario::State& x) {
    const amb_selfsensing4::Params<double> p;
    const auto i = amb_selfsensing4::outputs(p, x);
    const double d = ripple_current(t), k = p.Ag * p.N * p.mu0 / 2;
    amb_selfsensing4_scenario::State m = x;
    m[2] = (i[0] + d) * k / (p.s0 - x[0]);
    m[3] = (i[1] + d) * k / (p.s0 + x[0]);
    return m;
}

// The ripple run and the undisturbed one, and how far apart their x1 get.
struct RippleEffect {
    amb_selfsensing4_scenario::Result disturbed, clean;
    double max_x1_difference = 0;  // max over t of |x1(t) - x1_clean(t)|
    double max_x1_difference_time = 0;
    double max_x1_difference_after = 0;  // the same for t > kRippleEnd + 0.1 s
};

inline RippleEffect ripple_effect(Gains g, double h, double t_end, const std::string& csv = {}) {
    RippleEffect e;
    std::vector<double> clean;
    clean.reserve(static_cast<std::size_t>(t_end / h + 2));
    amb_selfsensing4_scenario::Options options;
    options.record = [&clean](const amb_selfsensing4_scenario::Sample& s) { clean.push_back(s.x[0]); };
    FlatLaw clean_law{g};
    e.clean = amb_selfsensing4_scenario::run_with(clean_law, h, t_end, options);
    Csv out(csv, "t,x1,x2,x3,x4,u1,u2,fe,x3_measured,x4_measured,mode,x1_undisturbed", h, t_end);
    std::size_t k = 0;
    options.measure = measured_with_ripple;
    options.record = [&](const amb_selfsensing4_scenario::Sample& s) {
        const double x1_clean = k < clean.size() ? clean[k] : clean.back();
        ++k;
        const double d = std::abs(s.x[0] - x1_clean);
        if (d > e.max_x1_difference) {
            e.max_x1_difference = d;
            e.max_x1_difference_time = s.t;
        }
        if (s.t > kRippleEnd + 0.1) e.max_x1_difference_after = std::max(e.max_x1_difference_after, d);
        out.row(s.t, s.x[0], s.x[1], s.x[2], s.x[3], s.u1, s.u2, s.fe, s.measured[2], s.measured[3], s.alternative,
                x1_clean);
    };
    FlatLaw law{g};
    e.disturbed = amb_selfsensing4_scenario::run_with(law, h, t_end, options);
    return e;
}

// Horizons long enough to show (and, for the costs, finish) each transient.
inline double flux3_horizon(Gains g) { return g == Gains::table1 ? 400.0 : 2.0; }
inline double flat_horizon(Gains g) { return g == Gains::table1 ? 30.0 : 2.0; }
constexpr double kLoadHorizon = 3.0;
constexpr double kRippleHorizon = 0.5;
constexpr double kCostShortHorizon = 5.0;

}  // namespace section4
