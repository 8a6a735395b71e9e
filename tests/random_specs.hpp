// Random specs that generate: plants nobody tuned, with the structures whose
// derivations exercise every choice the emitter makes (definitions, rational
// and transcendental terms, a singular band around a factor of the law, a
// MIMO flat law next to an i/o law), for the property tests that run the
// real executable on them (tests/test_determinism.cpp).
#pragma once

#include <fmt/format.h>

#include <cstdlib>
#include <random>
#include <string>
#include <vector>

namespace ctrlgen::test {

// A decimal of hundredths, exactly as text: -153 -> "-1.53".
inline std::string hundredths(long k) {
    return fmt::format("{}{}.{:02d}", k < 0 ? "-" : "", std::labs(k) / 100, std::labs(k) % 100);
}

class RandomSpec {
public:
    explicit RandomSpec(unsigned seed) : random_(seed) {}

    // A SISO chain (2 to 4 states, relative degree n, L_g L_f^(n-1) h = c +
    // b x_k) with an `io_linearization` law and a band around c + b x_k; or a
    // 4-state, 2-input plant of two chains with coupled inputs (decoupling
    // matrix [[a + x_k, 0], [e x_m, b]]) with a `flat_linearization` law and an
    // `io_linearization` law, both with bands. The origin is off every
    // singular set (c, a, b are not 0).
    std::string make(int index) {
        const bool mimo = uniform(0, 1) == 1;
        parameters_ = uniform(1, 3);
        states_ = mimo ? 4 : uniform(2, 4);
        std::string s = fmt::format("name = \"random_{}\"\n\n[parameters]\n", index);
        for (int p = 0; p < parameters_; ++p) s += fmt::format("p{} = {}\n", p + 1, hundredths(uniform(20, 300)));
        const int definitions = uniform(1, 2);
        s += "\n[definitions]\n";
        for (int d = 0; d < definitions; ++d) s += fmt::format("d{} = \"{}\"\n", d + 1, term(1, states_));
        std::vector<std::string> rates;
        std::string controllers;
        if (!mimo) {
            for (int i = 1; i < states_; ++i) rates.push_back(fmt::format("x{} + {}", i + 1, term(1, i)));
            const std::string c = hundredths(uniform(50, 200) * (uniform(0, 1) ? 1 : -1)), b = hundredths(uniform(50, 200));
            std::string drift = term(1, states_);
            if (uniform(0, 1)) drift += " + " + term(1, states_);
            rates.push_back(fmt::format("{} + d{} + ({} + {}*x{})*u1", drift, uniform(1, definitions), c, b, uniform(1, states_)));
            std::string poles;
            for (int i = 0; i < states_; ++i) poles += fmt::format("{}{}", i ? ", " : "", -2 - i);
            controllers = law("io", "io_linearization", "", "[[" + poles + "]]");
        } else {
            const std::string a = hundredths(uniform(50, 200)), b = hundredths(uniform(50, 200) * (uniform(0, 1) ? 1 : -1));
            const std::string e = hundredths(uniform(10, 100));
            rates.push_back("x2 + " + term(1, 1));
            rates.push_back(fmt::format("{} + d1 + ({} + x{})*u1", term(1, 4), a, uniform(1, 4)));
            rates.push_back("x4 + " + term(3, 3));
            rates.push_back(fmt::format("{} + d{} + {}*x{}*u1 + {}*u2", term(1, 4), definitions, e, uniform(1, 4), b));
            const std::string poles = "[[-2, -3], [-4, -5]]";
            controllers = law("flat", "flat_linearization", "alternatives = [[\"x1\", \"x3\"]]\n", poles) +
                          law("io", "io_linearization", "", poles);
        }
        for (size_t i = 0; i < rates.size(); ++i) s += fmt::format("\n[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i + 1, rates[i]);
        for (int j = 0; j < (mimo ? 2 : 1); ++j) s += fmt::format("\n[[input]]\nname = \"u{}\"\n", j + 1);
        for (int j = 0; j < (mimo ? 2 : 1); ++j) s += fmt::format("\n[[output]]\nname = \"y{}\"\nexpr = \"x{}\"\n", j + 1, 2 * j + 1);
        return s + controllers;
    }

private:
    int uniform(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(random_); }
    // One term in the states x_first .. x_last and the parameters.
    std::string term(int first, int last) {
        const std::string x = fmt::format("x{}", uniform(first, last)), y = fmt::format("x{}", uniform(first, last));
        const std::string c = hundredths(uniform(10, 200)), p = fmt::format("p{}", uniform(1, parameters_));
        switch (uniform(0, 6)) {
        case 0: return fmt::format("{}*sin({})", c, x);
        case 1: return fmt::format("{}*{}*{}", c, x, y);
        case 2: return fmt::format("{}*exp(-{}^2)*{}", c, x, p);
        case 3: return fmt::format("{}*sqrt(1 + {}^2) - {}", c, x, c);
        case 4: return fmt::format("{}*{}*cos({})", c, x, y);
        case 5: return fmt::format("{}*{}^3", p, x);
        default: return fmt::format("{}*{}/(1 + {}^2)", c, x, y);
        }
    }
    static std::string law(const std::string& name, const std::string& method, const std::string& keys, const std::string& poles) {
        return fmt::format("\n[[controller]]\nname = \"{}\"\nmethod = \"{}\"\n{}poles = {}\n\n[controller.singular_band]\nepsilon = 0.05\n",
                           name, method, keys, poles);
    }

    std::mt19937 random_;
    int parameters_ = 1, states_ = 2;
};

}  // namespace ctrlgen::test
