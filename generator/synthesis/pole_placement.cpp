// Pole placement at an equilibrium: u = u* - K (x - x*) with the eigenvalues
// of the linearisation's closed loop A - B K at the given poles (sampled with
// `period`: those of Ad - Bd K at z = e^(p T)), by Ackermann's formula for
// one input and the robust assignment of Kautsky, Nichols and Van Dooren for
// several (synthesis/placement.hpp); the plant linearised at (x*, u*) as
// synthesis/linear_design.hpp does it.
#include "synthesis/linear_design.hpp"
#include "synthesis/methods.hpp"
#include "synthesis/placement.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

namespace {

// "-1+2i", "-1 - 2i", "3i", "-2": one pole; nothing where the text is not one.
std::optional<std::complex<double>> pole_of_text(std::string text) {
    text.erase(std::remove(text.begin(), text.end(), ' '), text.end());
    auto number = [](const std::string& s, double& out) {
        if (s.empty()) return false;
        size_t used = 0;
        try {
            out = std::stod(s, &used);
        } catch (const std::exception&) {
            return false;
        }
        return used == s.size() && std::isfinite(out);
    };
    double re = 0, im = 0;
    if (text.empty() || text.back() != 'i') return number(text, re) ? std::optional(std::complex<double>(re, 0)) : std::nullopt;
    text.pop_back();
    // The sign that starts the imaginary part: the last + or - not at the start and not an exponent's.
    size_t split = std::string::npos;
    for (size_t k = 1; k < text.size(); ++k)
        if ((text[k] == '+' || text[k] == '-') && text[k - 1] != 'e' && text[k - 1] != 'E') split = k;
    std::string imaginary = split == std::string::npos ? text : text.substr(split);
    if (imaginary == "+" || imaginary == "-" || imaginary.empty()) imaginary += "1";
    if (split != std::string::npos && !number(text.substr(0, split), re)) return std::nullopt;
    if (!number(imaginary, im)) return std::nullopt;
    return std::complex<double>(re, im);
}

// `poles`: n poles, each a number, a pair [re, im] standing for re +- i im,
// or a string "re+imi" for one complex pole (whose conjugate must be listed too).
std::vector<std::complex<double>> read_poles(const ControllerKeys& keys, size_t n) {
    const Value* v = keys.get("poles");
    const std::string shape = fmt::format("an array of the {} closed-loop poles (one per state): a pole is a number, a pair "
                                          "[re, im] standing for re +- i im, or a string \"re+imi\"", n);
    if (!v) keys.fail("missing key `poles`: " + shape);
    if (v->kind != Value::Kind::array) keys.fail(*v, "poles", "must be " + shape);
    std::vector<std::complex<double>> poles, single;
    for (const Value& p : v->items) {
        if (p.kind == Value::Kind::number) {
            poles.emplace_back(p.number, 0.0);
        } else if (p.kind == Value::Kind::array && p.items.size() == 2) {
            const double re = keys.number(p.items[0], "poles"), im = keys.number(p.items[1], "poles");
            poles.emplace_back(re, std::abs(im));
            poles.emplace_back(re, -std::abs(im));
        } else if (p.kind == Value::Kind::string) {
            const auto z = pole_of_text(p.string);
            if (!z) keys.fail(p, "poles", "\"" + p.string + "\" is not a pole: write \"-1+2i\", \"-1-2i\" or a number");
            poles.push_back(*z);
            if (z->imag() != 0) single.push_back(*z);
        } else {
            keys.fail(p, "poles", "must be " + shape);
        }
    }
    if (poles.size() != n) keys.fail(*v, "poles", fmt::format("gives {} poles; the plant has {} states: {} needed", poles.size(), n, n));
    // The complex poles written one by one: each with its conjugate, as often.
    for (const std::complex<double>& z : single) {
        const auto count = [&](std::complex<double> w) { return std::count(single.begin(), single.end(), w); };
        if (count(z) != count(std::conj(z)))
            keys.fail(*v, "poles", fmt::format("the complex pole {}{:+}i has no conjugate {}{:+}i beside it: a real gain places "
                                               "complex poles in conjugate pairs", z.real(), z.imag(), z.real(), -z.imag()));
    }
    for (const std::complex<double>& z : poles)
        if (!(z.real() < 0) || !std::isfinite(z.real()) || !std::isfinite(z.imag()))
            keys.fail(*v, "poles", fmt::format("the pole {}{:+}i is not in the open left half-plane", z.real(), z.imag()));
    return poles;
}

}  // namespace

Law pole_placement(const Model& model, const ControllerRequest& request, Analyses&) {
    std::vector<std::string> allowed = kLinearDesignKeys;
    allowed.push_back("poles");
    const ControllerKeys keys(model, request, allowed);
    const LinearPlant plant = linear_plant(keys);
    const std::vector<std::complex<double>> poles = read_poles(keys, static_cast<size_t>(plant.A.rows()));
    require_controllable(keys, plant, true, "pole_placement");
    std::vector<std::complex<double>> targets;
    for (const std::complex<double>& p : poles) targets.push_back(plant.discrete() ? std::exp(p * plant.period) : p);
    std::string failure;
    const auto placed = place_poles(plant.Ad, plant.Bd, targets, failure);
    if (!placed) keys.fail(*keys.get("poles"), "poles", "cannot be placed: " + failure);
    // The placement checked on the characteristic polynomial (well defined at repeated poles too).
    const std::vector<double> want = characteristic_coefficients(targets),
                              got = characteristic_coefficients(sorted_eigenvalues(plant.Ad - plant.Bd * placed->K));
    double scale = 1;
    for (const auto& z : targets) scale = std::max(scale, std::abs(z));
    for (size_t k = 0; k < want.size(); ++k)
        if (std::abs(want[k] - got[k]) > 1e-6 * std::pow(scale, static_cast<double>(want.size() - k)))
            keys.fail(*keys.get("poles"), "poles",
                      "cannot be placed reliably: the closed loop's characteristic polynomial misses the poles' (the pair is nearly "
                      "uncontrollable there); choose poles nearer the plant's or other inputs");
    std::string listed;
    for (const auto& p : poles) listed += (listed.empty() ? "" : ", ") + complex_text(p);
    const std::string summary =
        "Pole placement: the closed-loop poles " + listed +
        (plant.discrete() ? fmt::format(" (as z = e^(p T) for the period T = {})", plant.period) : std::string()) + ", by " +
        (plant.B.cols() == 1 ? std::string("Ackermann's formula K = e_n' C^-1 phi(A) (one input)")
                             : "the robust eigenstructure assignment of Kautsky, Nichols and Van Dooren (method 0)") +
        ".";
    return linear_law(keys, plant, placed->K,
                      std::string("pole placement at an equilibrium, u = u* - K (x - x*)") +
                          (plant.discrete() ? fmt::format(", sampled with period {}", plant.period) : ""),
                      summary);
}

}  // namespace ctrlgen
