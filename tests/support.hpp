// Shared by the tests: spec paths, random points of a model's operating
// region, and comparison helpers.
#pragma once

#include "pipeline.hpp"
#include "spec/model.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/zero_test.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

namespace ctrlgen::test {

inline std::string spec_path(const std::string& name) { return std::string(CTRLGEN_SOURCE_DIR) + "/specs/" + name; }

inline const Compiled& compiled(const std::string& spec) {
    static std::map<std::string, Compiled> cache;
    auto it = cache.find(spec);
    if (it == cache.end()) it = cache.emplace(spec, compile_spec(spec_path(spec))).first;
    return it->second;
}

// Symbolic equality: the difference simplifies to zero. On failure, prints both.
inline ::testing::AssertionResult same_expression(const GiNaC::ex& derived, const GiNaC::ex& expected) {
    if (vanishes(derived - expected)) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "derived:  " << to_text(derived) << "\nexpected: " << to_text(expected)
                                         << "\ndifference: " << to_text(simplify(derived - expected));
}

// |a - b| <= tolerance * max(|a|, |b|, floor).
inline ::testing::AssertionResult close(double a, double b, double tolerance, double floor = 0.0) {
    const double scale = std::max({std::abs(a), std::abs(b), floor});
    if (std::abs(a - b) <= tolerance * scale || (std::isnan(a) && std::isnan(b))) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << a << " vs " << b << " (relative error " << std::abs(a - b) / scale << ")";
}

}  // namespace ctrlgen::test
