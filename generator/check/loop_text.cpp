// loop_lines(): the loop check as the lines analyze and derivation.md print.
// Every number in 4 or 6 digits from a value rounded to 8 first, so that the
// text does not follow the last bits of a difference or a solver.
#include "analysis/equilibrium.hpp"
#include "check/loop.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ctrlgen::check {

namespace {

std::string number(double v) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return fmt::format("{:.4g}", round_to_digits(v, 8));
}

std::string complex_of(std::complex<double> z, bool pair) {
    const std::string re = stable_text(round_to_digits(z.real(), 8));
    if (z.imag() == 0) return re;
    return re + (pair ? "±" : (z.imag() > 0 ? "+" : "-")) + stable_text(round_to_digits(std::abs(z.imag()), 8)) + "i";
}

std::string decibels(double gain) { return number(20 * std::log10(gain)) + " dB"; }

std::string hertz(double omega) { return number(omega / (2 * M_PI)) + " Hz"; }

// Eigenvalues, a conjugate pair once (a±bi).
std::string eigenvalues_text(const std::vector<std::complex<double>>& values, const std::function<std::string(std::complex<double>, bool)>& text) {
    std::string s;
    for (const std::complex<double>& z : values) {
        if (z.imag() < 0) continue;
        s += (s.empty() ? "" : ", ") + text(z, z.imag() > 0);
    }
    return s;
}

std::string margins_text(const InputMargins& m, double period) {
    std::string gain;
    if (m.upper_gain) gain = "+" + decibels(*m.upper_gain);
    if (m.lower_gain) gain += (gain.empty() ? "" : " / ") + decibels(*m.lower_gain);
    if (gain.empty()) gain = "none (L does not cross the negative real axis)";
    std::string phase = "none (|L| never crosses 1)", delay = "unbounded";
    if (m.phase_margin_deg) {
        phase = number(*m.phase_margin_deg) + " deg at " + hertz(m.crossover);
        delay = number(*m.delay_margin) + " s (" + number(*m.delay_margin / period) + " periods)";
    }
    return "loop broken at input " + m.input + " (the others closed): gain margin " + gain + ", phase margin " + phase +
           ", delay margin " + delay;
}

}  // namespace

std::string continuous_text(std::complex<double> z, double period) {
    if (std::abs(z) < 1e-300) return "-inf";
    if (std::abs(z - 1.0) <= 1e-12) return "0";
    std::complex<double> s = std::log(z) / period;
    if (std::abs(s.imag()) <= 1e-9 * std::max(1.0, std::abs(s))) s = {s.real(), 0};
    return complex_of({s.real(), std::abs(s.imag())}, z.imag() > 0) + (z.imag() == 0 && z.real() < 0 ? " (z < 0)" : "");
}

std::string zone_of(double peak) {
    if (peak < 3) return "A";
    if (peak < 4) return "B";
    if (peak < 5) return "C";
    return "D";
}

std::vector<std::string> loop_lines(const Model& model, const LoopCheck& c) {
    static_cast<void>(model);
    const std::string period = fmt::format("period {} s ({} Hz)", number(c.period), number(1 / c.period));
    if (!c.checked) return {"loop at the operating point (" + period + "): not checked: " + c.why_not};
    std::vector<std::string> lines;
    std::string with;
    for (const std::string& name : c.with) with += (with.empty() ? "" : ", ") + name;
    std::string held;
    for (const std::string& name : c.held) held += (held.empty() ? "" : ", ") + name;
    const std::string estimated = c.estimator.empty() ? "" : " on the estimate of observer `" + c.estimator + "` (its update() in the loop)";
    lines.push_back("loop at the operating point: plant (exact zero-order hold), law as its step() computes it" + estimated +
                    (with.empty() ? "" : " with " + with + " (the laws driving the other inputs)") +
                    (held.empty() ? "" : ", inputs " + held + " held (no law drives them)") + ", one sample of delay; " + period +
                    "; equilibrium " + c.at + "; mode `" + c.mode + "`");
    for (const std::string& note : c.notes) lines.push_back(note);
    const std::string at_one = c.at_one ? fmt::format(", {} within 1e-4 of z = 1, where A - I is singular: modes the linearised law "
                                                      "does not move, whose stability its linearisation does not decide", c.at_one) : "";
    double largest = 0;
    for (const std::complex<double>& z : c.eigenvalues) largest = std::max(largest, std::abs(z));
    lines.push_back("closed-loop eigenvalues z: " + eigenvalues_text(c.eigenvalues, complex_of) + " (" +
                    (c.stable ? "stable" : c.marginal ? "MARGINAL: modes on the unit circle" + at_one : "UNSTABLE" + at_one) + ", largest |z| = " + stable_text(round_to_digits(largest, 8)) + ")");
    lines.push_back("as s = ln(z)/T: " + eigenvalues_text(c.eigenvalues, [&](std::complex<double> z, bool) { return continuous_text(z, c.period); }));
    for (const InputMargins& m : c.margins)
        lines.push_back(margins_text(m, c.period) + (c.stable ? "" : " (of a loop that is not stable: no distance to instability)"));
    lines.push_back("sensitivity peak at the plant input max|S| = " + number(c.input_peak.value) + " (" + decibels(c.input_peak.value) +
                    ") at " + hertz(c.input_peak.omega) + ": ISO 14839-3 zone " + c.zone + " (A < 3, B < 4, C < 5); at the sensors " +
                    number(c.sensor_peak.value) + " (" + decibels(c.sensor_peak.value) + ") at " + hertz(c.sensor_peak.omega));
    return lines;
}

}  // namespace ctrlgen::check
