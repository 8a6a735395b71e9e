// Where an expression or its reciprocal vanishes, as a set of factors that
// are simplified and proved: factored (over the rationals, with functions and
// definitions as atoms), reduced modulo sin^2 + cos^2 = 1, definitions
// expanded where that lets factors cancel, and a factor dropped only when
// symbolic/positivity.hpp proves it never vanishes at the spec's parameters.
// Every choice is made on canonical text (symbolic/canonical.hpp), never on
// GiNaC's term order, so the same expression gives the same set in every run.
#pragma once

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

// One piece of a singular set: `factor` = 0 (a factor of a determinant's
// numerator, or of a denominator, where the expression is not defined).
struct SingularFactor {
    GiNaC::ex factor;
    std::string description;   // "x3 = 0", "x1 = s0", ...
};

// A factor left out of the set, and why: it never vanishes (the proof), or it
// does not depend on the states and is not 0 at the spec's parameters.
struct DroppedFactor {
    GiNaC::ex factor;
    std::string reason;
};

struct FactorSet {
    std::vector<SingularFactor> factors;         // may vanish, in canonical order (by description)
    std::vector<DroppedFactor> dropped;          // in canonical order (by factor)
    // Factors without states that are 0 at the spec's parameters: the
    // expression vanishes (or is undefined) for every x.
    std::vector<GiNaC::ex> vanishing_constants;
};

// e = constant * prod factors[i].first ^ factors[i].second, each factor an
// irreducible polynomial (in the states, parameters and the atoms: function
// calls, roots, definitions) in its normal form (normal_factor), each once,
// in canonical order; negative exponents are the denominator's.
struct Factorization {
    GiNaC::numeric constant = 1;
    std::vector<std::pair<GiNaC::ex, int>> factors;
};
Factorization factorize(const GiNaC::ex& e);

// p = scale * factor, factor primitive (coprime integer coefficients) with
// the sign canonical text picks: one representative of p up to a constant.
struct NormalFactor {
    GiNaC::ex factor;
    GiNaC::numeric scale = 1;
};
NormalFactor normal_factor(const GiNaC::ex& p);

// The set where e or 1/e vanishes for x the states, the parameters at
// `parameter_values` (`p == value`; empty: no parameter is known, so only
// what holds for all of them is dropped).
FactorSet zero_set(const GiNaC::ex& e, const GiNaC::lst& x, const GiNaC::lst& parameter_values);

// "x1 = s0" for a factor linear in one state (solved for it), "F = 0" otherwise.
std::string describe(const GiNaC::ex& factor, const GiNaC::lst& x);

// The state a factor is linear in, with the factor's slope and the rest:
// factor = slope * state + rest, slope and rest free of every state. Nothing
// when no state enters that way.
struct LinearFactor {
    GiNaC::ex state, slope, rest;
};
std::optional<LinearFactor> linear_in_one_state(const GiNaC::ex& factor, const GiNaC::lst& x);

}  // namespace ctrlgen
