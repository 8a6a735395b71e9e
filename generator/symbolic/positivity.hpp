// Proofs that an expression never vanishes: interval arithmetic over the real
// line, with the ranges the functions have (sin and cos in [-1, 1], exp > 0,
// cosh >= 1, even powers and |.| >= 0) and the parameters at their values.
// What the singular sets drop (symbolic/factor_set.hpp): a factor leaves the
// set only when this bound excludes 0 for every value of the states, never
// because samples of it were non-zero.
#pragma once

#include <ginac/ginac.h>

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace ctrlgen {

// A real interval whose ends may be infinite or open (not attained). Finite
// ends are exact rationals; the ends of transcendental values are rounded
// outwards, so the interval always contains every value.
struct Interval {
    bool low_infinite = true, high_infinite = true;
    GiNaC::numeric low = 0, high = 0;
    bool low_open = true, high_open = true;

    static Interval point(const GiNaC::numeric& value);
    static Interval whole();
    bool excludes_zero() const;
    std::string text() const;  // "[0.5, 1]", "(0, inf)"
};

// The values of expressions over every real value of their symbols, the
// symbols of `values` (`p == value`, as Model::parameter_values() gives) at
// their value (read as the decimal the spec wrote: 0.1 is 1/10).
class IntervalBound {
public:
    explicit IntervalBound(const GiNaC::lst& values);
    Interval of(const GiNaC::ex& e);
    // The facts the bounds used, for a reason a user can check
    // ("sin and cos lie in [-1, 1]", "exp > 0", ...).
    const std::set<std::string>& facts() const { return facts_; }

private:
    Interval power(const GiNaC::ex& e);
    Interval function(const GiNaC::ex& e);
    GiNaC::exmap values_;
    std::set<std::string> facts_;
    std::map<const void*, Interval> definitions_;  // by identity
    std::vector<GiNaC::ex> kept_;                  // keeps those identities alive
};

// Why e is never zero on the real line at the parameters' values, or nothing
// when the bound cannot exclude 0 (e may vanish, or the bound is too weak).
std::optional<std::string> never_zero(const GiNaC::ex& e, const GiNaC::lst& values);

}  // namespace ctrlgen
