// A named intermediate: a spec's definition (`M11 = "I1 + m2*l1^2 + ..."`)
// kept as one atom in every derived expression instead of being pasted into
// it. Its value is its expression: substitution, evaluation, has() and the
// chain rule see through it, so every analysis gives what it gave with the
// expression pasted in; expansion, normal() and the rewriting of printed
// forms do not, so a Lie derivative of a rate written with definitions stays
// a short expression in them, as a textbook writes it.
//
// What sees through (the definition's value counts): subs (a substitution
// that changes the expression inside gives that expression, substituted:
// the name would lie otherwise), evalf, has, derivative (d D/dx is the
// derivative of D's expression, memoized, itself in terms of the
// definitions D is written with), degree, coeff, is_polynomial, collect in a
// symbol D's expression contains. What treats it as an atom: expand, normal,
// map, eval. It prints as its name.
#pragma once

#include <ginac/ginac.h>

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>

namespace ctrlgen {

class definition : public GiNaC::basic {
    GINAC_DECLARE_REGISTERED_CLASS(definition, GiNaC::basic)
public:
    definition(const std::string& name, const GiNaC::ex& expression);

    const std::string& name() const { return shared_->name; }
    const GiNaC::ex& expression() const { return shared_->expression; }
    // The identity of the definition, shared by every copy GiNaC makes: a
    // key for caches (one value, one derivative per symbol).
    const void* identity() const { return shared_.get(); }

    size_t nops() const override { return 1; }
    GiNaC::ex op(size_t i) const override;
    GiNaC::ex& let_op(size_t i) override;
    GiNaC::ex subs(const GiNaC::exmap& m, unsigned options = 0) const override;
    GiNaC::ex map(GiNaC::map_function& f) const override;
    GiNaC::ex evalf() const override;
    GiNaC::ex expand(unsigned options = 0) const override;
    GiNaC::ex normal(GiNaC::exmap& repl, GiNaC::exmap& rev_lookup, GiNaC::lst& modifier) const override;
    GiNaC::ex to_rational(GiNaC::exmap& repl) const override;
    GiNaC::ex to_polynomial(GiNaC::exmap& repl) const override;
    bool is_polynomial(const GiNaC::ex& var) const override;
    int degree(const GiNaC::ex& s) const override;
    int ldegree(const GiNaC::ex& s) const override;
    GiNaC::ex coeff(const GiNaC::ex& s, int n = 1) const override;
    GiNaC::ex collect(const GiNaC::ex& s, bool distributed = false) const override;
    GiNaC::ex conjugate() const override { return *this; }
    GiNaC::ex real_part() const override { return *this; }
    GiNaC::ex imag_part() const override { return 0; }
    bool info(unsigned inf) const override;
    bool has(const GiNaC::ex& pattern, unsigned options = 0) const override;
    void print(const GiNaC::print_context& c, unsigned level = 0) const override;

protected:
    GiNaC::ex derivative(const GiNaC::symbol& s) const override;
    unsigned calchash() const override;
    bool is_equal_same_type(const GiNaC::basic& other) const override;

private:
    // What every copy shares, with the facts about the expression that are
    // worked out once: the expression never changes, and a definition
    // written with others twice (d2 = d1*(d1 + 1)) would otherwise be walked
    // once per path through them, twice as often per level.
    struct Shared {
        std::string name;
        GiNaC::ex expression;
        std::map<GiNaC::ex, GiNaC::ex, GiNaC::ex_is_less> derivatives;  // by symbol
        bool reach_known = false;
        std::set<GiNaC::ex, GiNaC::ex_is_less> symbols;  // in the expression, through its definitions
        std::set<const void*> inner;                     // the definitions it uses, directly or not
        std::map<unsigned, bool> info;                   // by info flag
        std::map<unsigned, std::map<GiNaC::ex, bool, GiNaC::ex_is_less>> has_pattern;  // by options, pattern
    };
    const Shared& reach() const;  // symbols and inner filled in
    bool may_change_under(const GiNaC::exmap& m) const;
    std::shared_ptr<Shared> shared_;
    friend GiNaC::ex derivative_of_definition(const definition& d, const GiNaC::symbol& x);
};

// d D/dx through D's expression (ctrlgen's derivative: abs and sign as
// first-class functions), memoized per definition and symbol.
GiNaC::ex derivative_of_definition(const definition& d, const GiNaC::symbol& x);

// The definition `name` of `expression`, or, for a number (also one with
// constants, 2*pi) or another name, that expression itself: what a name
// stands for in every expression that uses it.
GiNaC::ex named(const std::string& name, const GiNaC::ex& expression);

// e with every definition D in it replaced by of_expression(E'), E' being D's
// expression with its own definitions replaced the same way: each definition
// and each node transformed once, however often it occurs.
GiNaC::ex replace_definitions(const GiNaC::ex& e, const std::function<GiNaC::ex(const GiNaC::ex&)>& of_expression);

// e with every definition replaced by its expression, recursively: the value
// as a formula in the model's variables only.
GiNaC::ex without_definitions(const GiNaC::ex& e);

// The definitions e refers to, directly or through other definitions, each
// once, every one after those its expression uses.
std::vector<GiNaC::ex> definitions_in(const GiNaC::ex& e);
std::vector<GiNaC::ex> definitions_in(const std::vector<GiNaC::ex>& expressions);

}  // namespace ctrlgen
