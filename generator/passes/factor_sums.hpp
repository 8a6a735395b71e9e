// A pass between synthesis and printing: sums that several of a law's
// expressions share, up to a constant factor, computed once. A method writes
// its law as its mathematics reads (f_e = sum over the coils of direction phi
// e, per force); where two terms enter several sums in the same proportion
// (the two coils of a pair, whose directions agree), this pass names their
// sum as a signal, so that each product is added once, not once per sum it
// enters. It applies to any law, and only where it removes multiplications.
#pragma once

#include "synthesis/law.hpp"

#include <ginac/ginac.h>

#include <set>
#include <string>

namespace ctrlgen {

// Multiplications to evaluate e, every use of a subexpression counted (as
// if the expression were printed as it stands), with subexpressions of
// numbers and the named parameters free (computed ahead or folded): a
// product of k factors that cost is k - 1 (a coefficient of parameters one
// factor, a number +-1 none), x^n for an integer n is |n| - 1 more.
int multiplications(const GiNaC::ex& e, const std::set<std::string>& parameters);

// The same over what a law computes: its signals and its modes' outputs.
int multiplications(const Law& law, const std::set<std::string>& parameters);

// The law with shared scaled sums named. Greedily, the best first: a pair of
// terms c_a t_a + c_b t_b (t not of parameters alone, c of parameters) that
// two or more sums among the signals and the modes' outputs hold with the
// same ratio r = c_b/c_a becomes a signal S = t_a + r t_b, and each of those
// sums reads c_a S, when that removes multiplications (every use counted, as
// `multiplications` counts); repeated, so that pairs of sums nest. Left
// out: terms that are a lone quantity (the printer regroups them with the
// terms it expands), signals not in the Output (printed inlined into their
// readers, where a named sum would not stay shared), sums of more than 48
// terms, and a ratio that is a number outside double's range. The new
// signal is placed before its first reader and named after it
// (`<reader>_sum<k>`), avoiding `reserved` and the law's own names; it is
// in the Output, documented as the pass's. Choices follow canonical texts
// and the law's order only, never GiNaC's term order. Every other part of
// the law is unchanged: the result is equal to the law at every point.
Law factor_sums(const Law& law, const std::set<std::string>& parameters, const std::set<std::string>& reserved = {});

}  // namespace ctrlgen
