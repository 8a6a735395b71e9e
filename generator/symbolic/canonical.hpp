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

// Plain text in GiNaC's input syntax (parseable back), deterministic.
std::string to_text(const GiNaC::ex& e);
std::string to_text(const Term& t);

// Deterministic strict order on expressions (by canonical key).
bool canonical_less(const GiNaC::ex& a, const GiNaC::ex& b);

}  // namespace ctrlgen
