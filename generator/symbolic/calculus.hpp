// Symbolic primitives every stage shares: the GiNaC functions the spec
// language adds (sign) and the methods make (side, project, project_step),
// whose entries in the function table (symbolic/functions.hpp) say how each
// is evaluated and spelled; differentiation that treats abs and sign as
// first-class non-smooth functions, and the simplifications that go with them.
#pragma once

#include <ginac/ginac.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace ctrlgen {

// sign(x): -1, 0 or 1. GiNaC has none (csgn is for complex numbers).
DECLARE_FUNCTION_1P(sign)
// side(x): 1 for x >= 0, -1 for x < 0; a sign that is never 0, for laws that
// must pick a side of a singular set even on it.
DECLARE_FUNCTION_1P(side)
// project(rate, estimate, low, high): rate, or 0 where the estimate is at or
// beyond a bound and the rate points further out (ctrlgen::project of the
// runtime): the projection of an adaptation law. d/d rate is 1 where it is
// not stopped, 0 where it is; d/d estimate, low, high are 0 almost everywhere.
DECLARE_FUNCTION_4P(project)
// project_step(estimate, increment, low, high): one step of a projected
// estimate (ctrlgen::project_step): estimate + project(increment, ...),
// stopped at a bound it crosses from inside. Written by the emitter into
// step(), never differentiated.
DECLARE_FUNCTION_4P(project_step)

// d e / d x, almost everywhere: d|u|/dx = sign(u) du/dx and d sign(u)/dx = 0.
// (GiNaC's own abs derivative is conj(u)/|u| style, which divides by |u|.)
GiNaC::ex derivative(const GiNaC::ex& e, const GiNaC::symbol& x);

// Rewrites products of u, |u| and sign(u) with the identities that hold for
// real u almost everywhere: |u| = u sign(u), sign(u)^2 = 1. The result has at
// most one of |u|^k or sign(u) per base u: x*sign(x) -> |x|, x*|x| stays,
// |x|^2 -> x^2, sign(x)/x -> 1/|x|.
GiNaC::ex simplify_nonsmooth(const GiNaC::ex& e);

// The simplification the analysis applies after every derivation step:
// expand, then the non-smooth identities. Keeps the result a sum of products
// (GiNaC's normal() picks signs of denominators by hash order, which would
// make the output change from run to run).
GiNaC::ex simplify(const GiNaC::ex& e);

// True when e depends on any of the symbols.
bool depends_on(const GiNaC::ex& e, const GiNaC::lst& symbols);

// The symbols of e in a fixed order: by name (symbols that share a name, such
// as a state z1 and the normal form's coordinate z1, by GiNaC's own order).
std::vector<GiNaC::ex> symbols_of(const GiNaC::ex& e);
std::vector<GiNaC::ex> symbols_of(const std::vector<GiNaC::ex>& expressions);

// A double as a GiNaC number: a CLN double-float for a normal double, the
// exact rational for a subnormal one (CLN's double-floats have none:
// numeric(1e-320) throws "floating point underflow").
GiNaC::numeric numeric_of(double value);
// A double as the exact rational it is (m 2^e with an integer m of 53 bits):
// arithmetic on it is exact, so its results do not depend on the order of
// the terms (which in GiNaC follows addresses).
GiNaC::numeric exact_rational(double value);
// A real GiNaC number as the nearest double, subnormals included (CLN's own
// conversion flushes a value below the smallest normal double to 0).
double double_of(const GiNaC::numeric& n);

// GiNaC's message without the function that threw it ("power::eval():
// division by zero" -> "division by zero"), for a user's error message.
std::string ginac_reason(const std::exception& error);

// Numeric value of e after substitution, or throws std::runtime_error when
// something symbolic remains or the value is not real.
double to_double(const GiNaC::ex& e, const GiNaC::lst& substitution);

// The rational a double's shortest decimal form denotes: 0.0014 -> 7/5000,
// so that folded constants combine exactly (and deterministically).
GiNaC::numeric exact_decimal(double value);
// The rational a decimal text denotes exactly ("-1.25e-3" -> -1/800; digits,
// one point, an exponent): what a value typed at the command line means.
// Throws std::runtime_error for any other text (hex floats, inf).
GiNaC::numeric exact_decimal(const std::string& text);

}  // namespace ctrlgen
