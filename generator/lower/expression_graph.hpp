// Common-subexpression elimination and C++ printing over canonical terms.
// Every distinct subterm is one node (equal canonical keys, one node); nodes
// used more than once become `const Scalar tN = ...;` temporaries, emitted in
// a deterministic order (depth-first, operands in canonical order).
#pragma once

#include "symbolic/canonical.hpp"

#include "symbolic/calculus.hpp"

#include <ginac/ginac.h>

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace ctrlgen {

class CppBlock;

class ExpressionGraph {
public:
    // `access` maps symbol names to C++ (e.g. "x1" -> "x[0]", "m" -> "p.m").
    // `constants` are substituted before anything is added: the parameters
    // the spec folds into the code. `parameters` name the symbols that do not
    // change within a call (model parameters, gains): in a product, the
    // factors made of them alone are grouped into one factor, evaluated first,
    // so that a compiler folds it into one number when the parameters are
    // compile-time constants, and one temporary serves every use of it when
    // they are not.
    // The constant pi needs no entry: it prints as a literal.
    explicit ExpressionGraph(std::map<std::string, std::string> access, GiNaC::lst constants = {},
                             std::set<std::string> parameters = {});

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

    // The parameter-only subexpressions (and numbers) whose value at `values`
    // (the spec's parameters and gains, by name) a float cannot hold: beyond
    // its largest finite value, or nonzero below its smallest normal one.
    // Each as "canonical form = value".
    std::vector<std::string> outside_float_range(const std::map<std::string, double>& values) const;
    const std::string& access(const std::string& symbol) const;

private:
    int add(const Term& t);
    std::vector<int> product_factors(const Term& product);
    std::vector<int> sum_terms(const Term& sum);
    std::optional<Term> coefficient_into_sum(const Term& product) const;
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
    std::map<std::string, std::string> access_;
    GiNaC::lst constants_;
    std::set<std::string> parameters_;
};

// The parameter-only coefficients a law's functions read from a
// `Coefficients<Scalar> k` instead of computing them: every maximal node made
// of numbers and parameters alone that is not a bare number or parameter.
// Named k0, k1, ... in the order the printed bodies first use them (the
// order of printing, never of a hash); the same term in another graph (the
// controller's rates) is the same coefficient.
class CoefficientSet {
public:
    static bool is_coefficient(const ExpressionGraph::Node& n);
    // `k.kN` for node `id` of `graph`, a new N on the first use of its term.
    std::string use(const ExpressionGraph& graph, int id);
    // Prints the coefficients first used in `graph` (call it before the graph
    // goes): one block, so that they share their common factors as temporaries
    // as the plain calls do, and round as they do.
    void finish(const ExpressionGraph& graph);
    size_t size() const { return count_; }
    // `k.kN = ...;` for each coefficient (and the temporaries they share).
    const std::string& statements() const { return statements_; }

private:
    std::map<std::string, size_t> by_key_;
    std::vector<std::pair<int, size_t>> pending_;  // (node, N) of the graph not finished yet
    std::string statements_;
    int counter_ = 0;
    size_t count_ = 0;
};

// A scope of generated statements. Temporaries emitted in a parent scope are
// visible in its children (branches of a mode switch).
class CppBlock {
public:
    CppBlock(const ExpressionGraph& graph, std::string indent, const CppBlock* parent = nullptr, int* counter = nullptr);

    // Plans the expressions this block will print: nodes they share become temporaries.
    void plan(const std::vector<int>& roots);
    // Emits the temporaries `root` needs and returns its C++ text.
    std::string expression(int root);
    // The same, without making `root` itself a temporary.
    std::string unnamed_expression(int root);
    // Lines emitted so far (temporaries).
    std::string take_lines();
    int operations() const { return operations_; }
    // Print the law's parameter-only coefficients as `k.kN` (from `set`), not
    // as their arithmetic; blocks made with this one as parent do so too.
    void use_coefficients(CoefficientSet* set) { coefficients_ = set; }
    // Symbols that are C++ names only once their statement is printed (the
    // law's signals): a reciprocal of an expression in them pairs with
    // another (one division for both) only after they are printed.
    void print_later(std::set<std::string> symbols) { later_ = std::move(symbols); }
    void printed(const std::string& symbol) { later_.erase(symbol); }
    // Reciprocals pair only with partners among the nodes `roots` reach
    // (what is printed next), so that no pair pulls a later part forward.
    void pair_within(const std::vector<int>& roots);

private:
    std::string print(int id, bool top);
    std::string text_of(int id);
    void count(int id, std::map<int, int>& uses, std::set<int>& seen) const;
    bool defined(int id) const;  // a temporary, or read from k
    bool named(int id) const;    // a temporary
    bool shares_reciprocal(int base) const;
    std::string reciprocal(int base);
    bool printable(int id) const;
    std::string named_text(int id);
    std::string power_text(const std::string& base, long k);

    const ExpressionGraph& graph_;
    std::string indent_;
    const CppBlock* parent_;
    int own_counter_ = 0;
    int* counter_;
    std::set<int> hoist_;
    std::map<int, std::string> names_;
    // Bases with several negative powers (1/x, 1/x^2, 1/x^3): one division,
    // 1/x, named in reciprocal_names_ where first printed, and its powers.
    std::set<int> shared_reciprocal_;
    std::map<int, std::string> reciprocal_names_;
    std::set<std::string> later_;
    std::set<int> pairing_;  // bases whose pair reciprocal() is printing
    std::optional<std::set<int>> pair_scope_;
    std::string lines_;
    int operations_ = 0;
    CoefficientSet* coefficients_ = nullptr;
};

// Literal of the scalar type for a number: Scalar(2), Scalar(0.5).
std::string scalar_literal(const GiNaC::numeric& n);


}  // namespace ctrlgen
