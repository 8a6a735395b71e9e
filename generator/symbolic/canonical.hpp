// A canonical, hash-independent form of GiNaC expressions. GiNaC orders the
// operands of sums and products by hash values that change from run to run;
// everything ctrlgen prints goes through this tree, whose operands are sorted
// by a key that depends only on the expression itself.
#pragma once

#include <ginac/ginac.h>

#include <string>
#include <vector>

namespace ctrlgen {

struct Term {
    enum class Op { number, symbol, add, mul, power, call, relation };
    Op op = Op::number;
    GiNaC::numeric value;       // number; the exponent of a power
    std::string name;           // symbol name, function name, or relation operator
    std::vector<Term> args;     // operands, sorted for add and mul
    std::string key;            // unique text of this term; equal keys, equal terms
};

Term to_term(const GiNaC::ex& e);

// Canonical terms built from parts: a number, and the product of factors
// (none of them a product; their numbers multiply into one coefficient).
Term number_term(const GiNaC::numeric& n);
Term product_term(std::vector<Term> factors);
Term sum_term(std::vector<Term> terms);
Term scaled_term(const Term& t, const GiNaC::numeric& factor);  // factor * t
// A sum in the sign it has as a product's factor (its lead term's
// coefficient positive); `flipped` when that is the sum negated.
Term signed_sum(const Term& sum, bool& flipped);

// Plain text in GiNaC's input syntax (parseable back), deterministic.
std::string to_text(const GiNaC::ex& e);
std::string to_text(const Term& t);

// Deterministic strict order on expressions (by canonical key).
bool canonical_less(const GiNaC::ex& a, const GiNaC::ex& b);

// The key of e up to its sign where e is a sum or an integer power of one:
// the key of the sign a product's factor is printed with. GiNaC chooses the
// sign of a sum inside a product itself, by its term order (of a + b and -a -
// b, whichever leads with a positive coefficient in hash order, the product's
// coefficient taking the other sign), so a choice keyed on a sum factor's own
// key followed the run. Other expressions: their key.
std::string sign_free_key(const GiNaC::ex& e);

}  // namespace ctrlgen
