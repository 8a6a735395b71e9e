// Which numbers the generated code can hold: every number a generated header
// computes with is a double literal (`Scalar(1e+300)`), so it must be 0 or a
// normal double. Beyond 1.8e308 it prints as `inf`, which does not compile;
// below 2.2e-308 it is a subnormal with fewer digits than the spec gave, or
// 0. One test serves the reader (a spec's literals), the pipeline (every
// expression of the model and the laws, as the emitter will print it) and the
// printer (a rewrite that would make such a number from good ones is not
// taken).
#pragma once

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

namespace ctrlgen {

// Empty when the generated code can hold `n` as a double literal; otherwise
// why not, as the end of a sentence about the number ("is beyond double's
// range (1.8e308)").
std::string outside_double(const GiNaC::numeric& n);

// `n` in a few digits, also where no double holds it: 1e+320, -2.5e-330.
std::string number_text(const GiNaC::numeric& n);

// The number of `e` (of its whole tree: exponents, a definition's expression)
// that outside_double() refuses, or nothing: the largest in magnitude beyond
// double's range, else the smallest below it (so that the message does not
// follow GiNaC's term order).
std::optional<GiNaC::numeric> number_outside_double(const GiNaC::ex& e);

// Expressions with the numbers the emitter prints for them: each folded
// parameter (`fold = true`) replaced by its value, and each definition by its
// expression (the emitter prints a definition's expression in place, where
// GiNaC multiplies its coefficient with the surrounding ones: 2 D with D =
// 1e308 x is printed as 2e308 x). Memoized by node, so that a chain of
// definitions each used twice costs its length, not 2^length.
//
// A folded value that becomes an exponent beyond kMaxPrintedExponent (10^m
// with m = 1e154) is not substituted: GiNaC would compute the power exactly
// and not end; outside() reports it instead.
inline constexpr long kMaxPrintedExponent = 1000;  // as the reader bounds the exponents a spec writes

struct OutsideDouble {
    GiNaC::numeric number;
    std::string why;  // as outside_double() says it, or why the exponent is refused
};

class PrintedNumbers {
public:
    explicit PrintedNumbers(GiNaC::exmap folded) : folded_(std::move(folded)) {}
    GiNaC::ex printed(const GiNaC::ex& e);
    // What of printed(e) the generated code cannot hold: an exponent too
    // large, else number_outside_double().
    std::optional<OutsideDouble> outside(const GiNaC::ex& e);

private:
    GiNaC::ex printed_power(const GiNaC::ex& e);
    // The powers printed_power() left with their exponent as written, by node, with the exponent folding gives.
    std::unordered_map<const GiNaC::basic*, GiNaC::numeric> exponent_too_large_;
    GiNaC::exmap folded_;
    std::unordered_map<const GiNaC::basic*, GiNaC::ex> memo_;
    std::vector<GiNaC::ex> alive_;  // keeps every memoized node's address from being reused
};

}  // namespace ctrlgen
