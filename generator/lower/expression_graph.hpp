// Common-subexpression elimination over canonical terms: every distinct
// subterm is one node (equal canonical keys, one node). A LoweringBlock
// (lower/block_lowering.hpp) turns the nodes a function needs into the
// lowered program's statements and expressions; nodes used more than once
// become temporaries, in a deterministic order (depth-first, operands in
// canonical order).
#pragma once

#include "lower/program.hpp"
#include "symbolic/canonical.hpp"

#include "symbolic/calculus.hpp"

#include <ginac/ginac.h>

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace ctrlgen {

class ExpressionGraph {
public:
    // `access` maps symbol names to where the code reads them (e.g. "x1" ->
    // x[0], "m" -> p.m; written as C++ would: see lower::place_of()).
    // `constants` are substituted before anything is added: the parameters
    // the spec folds into the code. `parameters` name the symbols that do not
    // change within a call (model parameters, gains): in a product, the
    // factors made of them alone are grouped into one factor, evaluated first,
    // so that a compiler folds it into one number when the parameters are
    // compile-time constants, and one temporary serves every use of it when
    // they are not.
    // The constant pi needs no entry: it prints as a literal.
    explicit ExpressionGraph(std::map<std::string, std::string> access, GiNaC::lst constants = {},
                             std::set<std::string> parameters = {}, lower::LoweringOptions options = {});
    const lower::LoweringOptions& options() const { return options_; }

    int add(const GiNaC::ex& e);
    // The expressions that will be added: a sum one of them uses as it is is
    // not scaled into a new one where another multiplies it by a number.
    void will_add(const std::vector<GiNaC::ex>& expressions);

    struct Node {
        Term::Op op;
        GiNaC::numeric value;
        std::string name;
        std::vector<int> args;
        bool fixed = false;  // made of numbers and parameters only: the same in every call
        std::string key;     // the canonical key: the same term has it in every graph
    };
    const Node& node(int id) const { return nodes_[static_cast<size_t>(id)]; }
    // Node `id` as a canonical term again (for its text in a comment).
    Term term(int id) const;

    // The parameter-only subexpressions (and numbers) whose value at `values`
    // (the spec's parameters and gains, by name) a float cannot hold: beyond
    // its largest finite value, or nonzero below its smallest normal one.
    // Each as "canonical form = value".
    std::vector<std::string> outside_float_range(const std::map<std::string, double>& values) const;
    // Where the code reads `symbol` (an argument's element or field, a local).
    const lower::Place& place(const std::string& symbol) const;
    // The symbols read as the remembered mode (a guard on the previous mode).
    bool reads_mode(const std::string& symbol) const { return mode_reads_.count(symbol) > 0; }

private:
    int add(const Term& t);
    std::vector<int> product_factors(const Term& product);
    std::vector<int> sum_terms(const Term& sum);
    std::optional<Term> coefficient_into_sum(const Term& product) const;
    bool absorbs(const Term& t, const GiNaC::numeric& by) const;
    bool divides_after(const Term& t, const GiNaC::numeric& by) const;
    std::optional<std::pair<Term, Term>> coefficient_of(const Term& t) const;
    std::vector<Term> common_coefficients(const std::vector<const Term*>& varying) const;
    bool fixed(const Term& t) const;
    std::vector<Node> nodes_;
    std::map<std::string, int> by_key_;
    // Expressions added before, by object (kept alive so that no address is
    // reused): the same expression again costs no printed form.
    std::map<const GiNaC::basic*, int> by_expression_;
    std::map<const GiNaC::basic*, Term> terms_;  // each expression's term, computed once
    std::set<std::string> unscaled_sums_;
    const Term& term_of(const GiNaC::ex& e);
    std::vector<GiNaC::ex> added_;
    std::map<std::string, lower::Place> access_;
    std::set<std::string> mode_reads_;
    GiNaC::lst constants_;
    std::set<std::string> parameters_;
    lower::LoweringOptions options_;
};

// A canonical key, "(* (^ k -2) m)", as a formula of the spec's names, "k^-2*m".
std::string key_formula(const std::string& key);

// The parameter-only coefficients a law's functions read from a
// `Coefficients<Scalar> k` instead of computing them: every maximal node made
// of numbers and parameters alone that is not a bare number or parameter.
// Named k0, k1, ... in the order the printed bodies first use them (the
// order of printing, never of a hash); the same term in another graph (the
// controller's rates) is the same coefficient.
class CoefficientSet {
public:
    // The coefficients' statements go into `pool` (the module's), or into one of their own.
    explicit CoefficientSet(lower::ExprPool* pool = nullptr) : target_(pool ? pool : &pool_) {}
    CoefficientSet(const CoefficientSet&) = delete;
    CoefficientSet& operator=(const CoefficientSet&) = delete;
    static bool is_coefficient(const ExpressionGraph::Node& n);
    // k.kN for node `id` of `graph`, a new N on the first use of its term.
    lower::Place use(const ExpressionGraph& graph, int id);
    // Prints the coefficients first used in `graph` (call it before the graph
    // goes): one block, so that they share their common factors as temporaries
    // as the plain calls do, and round as they do.
    void finish(const ExpressionGraph& graph);
    size_t size() const { return count_; }
    // k.kN = ... for each coefficient (and the temporaries they share), over pool().
    const lower::Block& statements() const { return statements_; }
    const lower::ExprPool& pool() const { return *target_; }
    // Per coefficient, what it is: its formula in the spec's names (for the field's comment).
    const std::vector<std::string>& forms() const { return forms_; }

private:
    std::map<std::string, size_t> by_key_;
    std::vector<std::pair<int, size_t>> pending_;  // (node, N) of the graph not finished yet
    lower::Block statements_;
    lower::ExprPool pool_;
    lower::ExprPool* target_;
    std::vector<std::string> forms_;
    int counter_ = 0;
    size_t count_ = 0;
};

}  // namespace ctrlgen
