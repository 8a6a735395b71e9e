#include "symbolic/double_range.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <unordered_set>

namespace ctrlgen {

using namespace GiNaC;

std::string outside_double(const numeric& n) {
    if (!n.is_real()) return "is not a real number";
    if (n.is_zero()) return {};
    const double d = std::fabs(double_of(n));
    if (!std::isfinite(d)) return "is beyond double's range (1.8e308)";
    if (d < std::numeric_limits<double>::min())
        return d == 0 ? "is below double's range (4.9e-324): the generated code would hold 0"
                      : "is below double's normal range (2.2e-308): a subnormal double holds it with fewer digits";
    return {};
}

std::string number_text(const numeric& n) {
    if (!n.is_real()) {
        std::ostringstream s;
        s << n;
        return s.str();
    }
    if (n.is_zero() || outside_double(n).empty()) return fmt::format("{:.6g}", double_of(n));
    // Outside double's normal range (a subnormal double has too few digits
    // to show it): the decimal exponent from the logarithm.
    const numeric magnitude = abs(n);
    long exponent = static_cast<long>(std::floor(log(magnitude).to_double() / std::log(10.0)));
    double mantissa = (magnitude / numeric(10).power(exponent)).to_double();
    if (mantissa >= 10) mantissa /= 10, ++exponent;
    if (mantissa < 1) mantissa *= 10, --exponent;
    return fmt::format("{}{:.6g}e{:+03d}", n.is_negative() ? "-" : "", mantissa, exponent);
}

std::optional<numeric> number_outside_double(const ex& e) {
    std::optional<numeric> large, small, complex;
    std::unordered_set<const basic*> seen;
    std::vector<ex> open{e}, alive;  // alive: no address of a visited node is reused (add::op builds temporaries)
    while (!open.empty()) {
        const ex x = open.back();
        open.pop_back();
        if (!seen.insert(&ex_to<basic>(x)).second) continue;
        alive.push_back(x);
        if (is_a<numeric>(x)) {
            const numeric n = ex_to<numeric>(x);
            if (outside_double(n).empty()) continue;
            if (!n.is_real()) complex = n;
            else if (std::isfinite(double_of(n))) {
                if (!small || abs(n) < abs(*small)) small = n;
            } else if (!large || abs(n) > abs(*large)) {
                large = n;
            }
            continue;
        }
        for (size_t i = 0; i < x.nops(); ++i) open.push_back(x.op(i));
    }
    if (complex) return complex;
    return large ? large : small;
}

namespace {

struct Printed : map_function {
    PrintedNumbers& numbers;
    explicit Printed(PrintedNumbers& n) : numbers(n) {}
    ex operator()(const ex& e) override { return numbers.printed(e); }
};

}  // namespace

std::optional<OutsideDouble> PrintedNumbers::outside(const ex& e) {
    const ex as_printed = printed(e);
    std::optional<numeric> exponent;
    if (!exponent_too_large_.empty()) {
        std::unordered_set<const basic*> seen;
        std::vector<ex> open{as_printed};
        while (!open.empty() && !exponent) {
            const ex x = open.back();
            open.pop_back();
            if (!seen.insert(&ex_to<basic>(x)).second) continue;
            if (const auto it = exponent_too_large_.find(&ex_to<basic>(x)); it != exponent_too_large_.end()) exponent = it->second;
            for (size_t i = 0; i < x.nops(); ++i) open.push_back(x.op(i));
        }
    }
    if (exponent)
        return OutsideDouble{*exponent, fmt::format("is an exponent beyond {} in magnitude (integer powers are computed "
                                                               "exactly: this one would not end)",
                                                               kMaxPrintedExponent)};
    if (const auto n = number_outside_double(as_printed)) return OutsideDouble{*n, outside_double(*n)};
    return std::nullopt;
}

// A power whose exponent folding makes a number beyond kMaxPrintedExponent
// keeps its exponent as it is written (and is reported): GiNaC would
// compute 10^(10^154) exactly.
ex PrintedNumbers::printed_power(const ex& e) {
    const ex exponent = printed(e.op(1));
    if (is_a<numeric>(exponent) && !is_a<numeric>(e.op(1)) && abs(ex_to<numeric>(exponent)) > numeric(kMaxPrintedExponent)) {
        const ex kept = pow(printed(e.op(0)), e.op(1));
        alive_.push_back(kept);
        exponent_too_large_.emplace(&ex_to<basic>(kept), ex_to<numeric>(exponent));
        return kept;
    }
    return pow(printed(e.op(0)), exponent);
}

ex PrintedNumbers::printed(const ex& e) {
    if (is_a<numeric>(e)) return e;
    if (is_a<symbol>(e)) {
        const auto it = folded_.find(e);
        return it == folded_.end() ? e : it->second;
    }
    const basic* key = &ex_to<basic>(e);
    if (const auto it = memo_.find(key); it != memo_.end()) return it->second;
    Printed each(*this);
    const ex result = is_a<definition>(e) ? printed(ex_to<definition>(e).expression())
                      : is_a<power>(e)    ? printed_power(e)
                      : e.nops()          ? e.map(each)
                                          : e;
    alive_.push_back(e);
    memo_.emplace(key, result);
    return result;
}

}  // namespace ctrlgen
