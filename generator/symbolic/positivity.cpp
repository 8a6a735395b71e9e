#include "symbolic/positivity.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"

#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <limits>
#include <vector>

namespace ctrlgen {

using namespace GiNaC;

namespace {

constexpr double kHalfPi = 1.57079632679489661923;

// One end of an interval: -inf, a rational, or +inf; open when not attained.
struct End {
    int infinite = 0;  // -1, 0, +1
    numeric value = 0;
    bool open = false;
};

bool less(const End& a, const End& b) {
    if (a.infinite != b.infinite) return a.infinite < b.infinite;
    return a.infinite == 0 && a.value < b.value;
}
bool same(const End& a, const End& b) { return !less(a, b) && !less(b, a); }

End low_end(const Interval& i) { return {i.low_infinite ? -1 : 0, i.low, i.low_infinite || i.low_open}; }
End high_end(const Interval& i) { return {i.high_infinite ? 1 : 0, i.high, i.high_infinite || i.high_open}; }

Interval from_ends(const End& low, const End& high) {
    Interval r;
    r.low_infinite = low.infinite != 0;
    r.high_infinite = high.infinite != 0;
    r.low = low.infinite ? numeric(0) : low.value;
    r.high = high.infinite ? numeric(0) : high.value;
    r.low_open = low.infinite != 0 || low.open;
    r.high_open = high.infinite != 0 || high.open;
    return r;
}

// A product of ends; a closed 0 stays a closed 0 whatever the other end is
// (0 is attained), an open 0 times anything is an open 0.
End times(const End& a, const End& b) {
    const bool a_zero = !a.infinite && a.value.is_zero(), b_zero = !b.infinite && b.value.is_zero();
    if (a_zero || b_zero) return {0, 0, (a_zero ? a.open : true) && (b_zero ? b.open : true)};
    const int sa = a.infinite ? a.infinite : (a.value > 0 ? 1 : -1);
    const int sb = b.infinite ? b.infinite : (b.value > 0 ? 1 : -1);
    if (a.infinite || b.infinite) return {sa * sb, 0, true};
    return {0, a.value * b.value, a.open || b.open};
}

Interval sum_of(const Interval& a, const Interval& b) {
    Interval r;
    r.low_infinite = a.low_infinite || b.low_infinite;
    r.high_infinite = a.high_infinite || b.high_infinite;
    r.low = r.low_infinite ? numeric(0) : a.low + b.low;
    r.high = r.high_infinite ? numeric(0) : a.high + b.high;
    r.low_open = r.low_infinite || a.low_open || b.low_open;
    r.high_open = r.high_infinite || a.high_open || b.high_open;
    return r;
}

// The extreme of the corner products: a bilinear function takes its bounds
// at the corners; the bound is open only if every corner reaching it is.
Interval multiply(const Interval& a, const Interval& b) {
    const std::vector<End> corners{times(low_end(a), low_end(b)), times(low_end(a), high_end(b)),
                                   times(high_end(a), low_end(b)), times(high_end(a), high_end(b))};
    End low = corners[0], high = corners[0];
    for (const End& c : corners) {
        if (less(c, low)) low = c;
        if (less(high, c)) high = c;
    }
    for (const End& c : corners) {
        if (same(c, low)) low.open = low.open && c.open;
        if (same(c, high)) high.open = high.open && c.open;
    }
    return from_ends(low, high);
}

Interval negate(const Interval& a) { return multiply(a, Interval::point(-1)); }

// 1/a for an interval that excludes 0 (whole otherwise).
Interval reciprocal(const Interval& a) {
    if (!a.excludes_zero()) return Interval::whole();
    auto inverse = [](const End& e, int side_of_zero) {
        if (e.infinite) return End{0, 0, true};
        if (e.value.is_zero()) return End{side_of_zero, 0, true};  // an open 0: 1/a unbounded
        return End{0, e.value.inverse(), e.open};
    };
    const bool positive = (!a.low_infinite && a.low >= 0);
    return positive ? from_ends(inverse(high_end(a), 1), inverse(low_end(a), 1))
                    : from_ends(inverse(high_end(a), -1), inverse(low_end(a), -1));
}

// The rational just below (direction -1) or above (+1) a double.
numeric outward(double value, int direction) {
    const double inf = std::numeric_limits<double>::infinity();
    double v = value;
    for (int k = 0; k < 4; ++k) v = std::nextafter(v, direction < 0 ? -inf : inf);
    return exact_rational(v);
}

// f(a) for an increasing f: the ends mapped, rounded outwards; at an
// infinite end f's limit (`at_low`, `at_high`, open). `positive`: f > 0,
// so a lower end that rounds to 0 or below is an open 0.
Interval increasing(const Interval& a, const std::function<double(double)>& f, const End& at_low, const End& at_high,
                    bool positive = false) {
    End low = at_low, high = at_high;
    if (!a.low_infinite) {
        const double x = a.low.to_double(), fx = f(std::nextafter(x, -std::numeric_limits<double>::infinity()));
        if (std::isfinite(fx)) low = {0, outward(fx, -1), a.low_open};
        if (positive && (low.infinite || low.value <= 0)) low = {0, 0, true};
    }
    if (!a.high_infinite) {
        const double x = a.high.to_double(), fx = f(std::nextafter(x, std::numeric_limits<double>::infinity()));
        if (std::isfinite(fx)) high = {0, outward(fx, 1), a.high_open};
    }
    return from_ends(low, high);
}

Interval closed(const numeric& low, const numeric& high) {
    Interval r;
    r.low_infinite = r.high_infinite = false;
    r.low = low;
    r.high = high;
    r.low_open = r.high_open = false;
    return r;
}

std::string number_text(const numeric& n) { return fmt::format("{:.6g}", n.to_double()); }

}  // namespace

Interval Interval::point(const numeric& value) { return closed(value, value); }
Interval Interval::whole() { return Interval{}; }

bool Interval::excludes_zero() const {
    if (!low_infinite && (low > 0 || (low.is_zero() && low_open))) return true;
    if (!high_infinite && (high < 0 || (high.is_zero() && high_open))) return true;
    return false;
}

std::string Interval::text() const {
    return std::string(low_open ? "(" : "[") + (low_infinite ? "-inf" : number_text(low)) + ", " +
           (high_infinite ? "inf" : number_text(high)) + (high_open ? ")" : "]");
}

IntervalBound::IntervalBound(const lst& values) {
    for (const ex& v : values) {
        if (!is_a<relational>(v) || !is_a<numeric>(v.rhs())) continue;
        const numeric n = ex_to<numeric>(v.rhs());
        // The decimal the spec wrote (0.1 is 1/10), as the emitted constants are.
        values_[v.lhs()] = n.is_rational() ? n : exact_decimal(n.to_double());
    }
}

Interval IntervalBound::of(const ex& e) {
    if (is_a<numeric>(e)) {
        const numeric n = ex_to<numeric>(e);
        if (!n.is_real()) return Interval::whole();
        if (n.is_rational()) return Interval::point(n);
        return closed(outward(n.to_double(), -1), outward(n.to_double(), 1));
    }
    if (is_a<symbol>(e)) {
        const auto found = values_.find(e);
        if (found == values_.end()) return Interval::whole();
        facts_.insert("the parameters at the spec's values");
        return Interval::point(ex_to<numeric>(found->second));
    }
    if (is_a<constant>(e)) {
        const double v = ex_to<numeric>(e.evalf()).to_double();
        return closed(outward(v, -1), outward(v, 1));
    }
    if (is_a<add>(e)) {
        Interval sum = Interval::point(0);
        for (size_t i = 0; i < e.nops(); ++i) sum = sum_of(sum, of(e.op(i)));
        return sum;
    }
    if (is_a<mul>(e)) {
        Interval product = Interval::point(1);
        for (size_t i = 0; i < e.nops(); ++i) product = multiply(product, of(e.op(i)));
        return product;
    }
    if (is_a<GiNaC::power>(e)) return power(e);
    if (is_exactly_a<definition>(e)) {  // once per definition: they share their definitions, a DAG
        const void* id = ex_to<definition>(e).identity();
        const auto found = definitions_.find(id);
        if (found != definitions_.end()) return found->second;
        const Interval bound = of(ex_to<definition>(e).expression());
        definitions_.emplace(id, bound);
        kept_.push_back(e);
        return bound;
    }
    if (is_a<GiNaC::function>(e)) return function(e);
    return Interval::whole();
}

Interval IntervalBound::power(const ex& e) {
    const Interval base = of(e.op(0));
    if (!is_a<numeric>(e.op(1)) || !ex_to<numeric>(e.op(1)).is_rational()) return Interval::whole();
    const numeric k = ex_to<numeric>(e.op(1));
    if (k.is_integer()) {
        if (k.is_zero()) return Interval::point(1);
        Interval p = base;
        const long n = std::labs(k.to_long());
        if (n > 64) return Interval::whole();
        if (n % 2 == 0) {
            // An even power: |base|^n, >= 0 however base's sign goes.
            facts_.insert("even powers are >= 0");
            const Interval b = negate(base);
            const bool nonnegative = !base.low_infinite && base.low >= 0;
            const bool nonpositive = !base.high_infinite && base.high <= 0;
            Interval magnitude = nonnegative ? base : nonpositive ? b : Interval{};
            if (!nonnegative && !nonpositive) {
                const End high = less(high_end(b), high_end(base)) ? high_end(base) : high_end(b);
                magnitude = from_ends({0, 0, false}, high);
            }
            p = magnitude;
            for (long i = 1; i < n; ++i) p = multiply(p, magnitude);
        } else {
            for (long i = 1; i < n; ++i) p = multiply(p, base);  // monotone: the corners are the ends
        }
        return k.is_positive() ? p : reciprocal(p);
    }
    // A root: defined where base >= 0 (the model's domain), increasing there.
    Interval domain = base;
    if (domain.low_infinite || domain.low < 0) {
        domain.low_infinite = false;
        domain.low = 0;
        domain.low_open = false;
    }
    if (!domain.high_infinite && domain.high < 0) return Interval::whole();
    const double r = std::fabs(k.to_double());
    Interval root = increasing(domain, [r](double x) { return std::pow(std::max(x, 0.0), r); }, {0, 0, false}, {1, 0, true});
    if (root.low <= 0) {  // rounded to 0 or below: 0, open when the base is positive (a positive base has a positive root)
        root.low = 0;
        root.low_open = domain.low > 0 || domain.low_open;
    }
    return k.is_positive() ? root : reciprocal(root);
}

Interval IntervalBound::function(const ex& e) {
    const ex arg = e.nops() > 0 ? e.op(0) : ex(0);
    if (is_ex_the_function(e, sin) || is_ex_the_function(e, cos)) {
        facts_.insert("sin and cos lie in [-1, 1]");
        return closed(-1, 1);
    }
    if (is_ex_the_function(e, exp)) {
        facts_.insert("exp > 0");
        return increasing(of(arg), [](double x) { return std::exp(x); }, {0, 0, true}, {1, 0, true}, true);
    }
    if (is_ex_the_function(e, cosh)) {
        facts_.insert("cosh >= 1");
        return from_ends({0, 1, false}, {1, 0, true});
    }
    if (is_ex_the_function(e, sinh))
        return increasing(of(arg), [](double x) { return std::sinh(x); }, {-1, 0, true}, {1, 0, true});
    if (is_ex_the_function(e, tanh)) return increasing(of(arg), [](double x) { return std::tanh(x); }, {0, -1, true}, {0, 1, true});
    if (is_ex_the_function(e, atan))
        return increasing(of(arg), [](double x) { return std::atan(x); }, {0, outward(-kHalfPi, -1), true},
                          {0, outward(kHalfPi, 1), true});
    if (is_ex_the_function(e, log)) {
        Interval a = of(arg);  // defined where arg > 0
        if (a.low_infinite || a.low <= 0) a = from_ends({0, 0, true}, high_end(a));
        return increasing(a, [](double x) { return std::log(x); }, {-1, 0, true}, {1, 0, true});
    }
    if (is_ex_the_function(e, abs)) {
        facts_.insert("|.| >= 0");
        const Interval a = of(arg), b = negate(a);
        if (!a.low_infinite && a.low >= 0) return a;
        if (!a.high_infinite && a.high <= 0) return b;
        return from_ends({0, 0, false}, less(high_end(b), high_end(a)) ? high_end(a) : high_end(b));
    }
    if (is_ex_the_function(e, sign) || is_ex_the_function(e, side)) {
        const Interval a = of(arg);
        if (a.excludes_zero() || (is_ex_the_function(e, side) && !a.low_infinite && a.low >= 0))
            return Interval::point(!a.low_infinite && a.low >= 0 ? 1 : -1);
        return closed(-1, 1);
    }
    return Interval::whole();
}

std::optional<std::string> never_zero(const ex& e, const lst& values) {
    IntervalBound bound(values);
    const Interval range = bound.of(e);
    if (!range.excludes_zero()) return std::nullopt;
    std::string facts;
    for (const std::string& f : bound.facts()) facts += (facts.empty() ? "" : ", ") + f;
    const bool positive = !range.low_infinite && range.low >= 0;
    return std::string(positive ? "positive" : "negative") + " for every state: its values lie in " + range.text() +
           (facts.empty() ? std::string() : " (" + facts + ")");
}

}  // namespace ctrlgen
