// What the test compare_source.cpp writes needs: random arguments set alike
// in the C++ and the C value, and bitwise comparisons.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>

namespace {

constexpr int kTrials = 200;
// The sequence tests of a function that carries its state (an observer's update(), a loop's step()):
// runs, and calls per run.
constexpr int kSequences = 12;
constexpr int kSteps = 50;

// A measurement a sensor fault gives: a NaN at one call, an infinity at the next such call.
template <typename S>
S non_finite(int step) {
    return step % 14 == 6 ? std::numeric_limits<S>::quiet_NaN() : std::numeric_limits<S>::infinity();
}

// Random values: of several magnitudes (the trial picks one: 1e-4 for a
// bearing's gap, 1 for an angle, 30 for a wide range), or near a default.
class Random {
public:
    explicit Random(unsigned seed) : rng_(seed) {}
    void scale_for(int trial) { scale_ = trial % 3 == 0 ? 1e-4 : (trial % 3 == 1 ? 1.0 : 30.0); }
    template <typename S>
    void any(S& cpp, S& c) { cpp = c = static_cast<S>(scale_ * uniform()); }
    // The default (cpp's value) changed by up to 5 %, keeping its sign and magnitude.
    template <typename S>
    void near(S& cpp, S& c) { cpp = c = static_cast<S>(static_cast<double>(cpp) * (1.0 + 0.05 * uniform())); }
    bool flip() { return uniform() > 0; }
    int index(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }
    double step() { return 1e-4 * (1.5 + uniform()); }

private:
    double uniform() { return std::uniform_real_distribution<double>(-1.0, 1.0)(rng_); }
    std::mt19937 rng_;
    double scale_ = 1.0;
};

// How many scalars the current test compared, and how many of them were
// finite: a comparison of NaN with NaN shows little, so each test expects
// most of its values finite (compare_source.cpp prints the check).
struct Compared {
    int all = 0, finite = 0;
};
inline Compared compared;

// Bit for bit, or both NaN (a NaN's payload is the hardware's, not the program's).
template <typename S>
void expect_same(S cpp, S c, const char* what, int trial, int index = -1) {
    ++compared.all;
    compared.finite += std::isfinite(cpp) ? 1 : 0;
    const bool same = std::memcmp(&cpp, &c, sizeof(S)) == 0 || (std::isnan(cpp) && std::isnan(c));
    EXPECT_TRUE(same) << what << (index >= 0 ? "[" + std::to_string(index) + "]" : std::string()) << " trial " << trial
                      << ": C++ " << cpp << ", C " << c << " (" << std::hexfloat << cpp << " vs " << c << std::defaultfloat << ")";
}

// The values a test compared: printed, and at least 40 % of them finite
// (every test of specs/ has 49 % or more; the rest are NaN in both, at
// arguments outside a law's domain, which show only that both are NaN).
inline void report(const Compared& c) {
    std::printf("compared %d values, %d finite\n", c.all, c.finite);
    if (c.all > 0) EXPECT_GE(10 * c.finite, 4 * c.all) << "too few finite values compared: " << c.finite << " of " << c.all;
}

}  // namespace
