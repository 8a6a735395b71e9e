// A scope of lowered statements over an ExpressionGraph: the decisions of
// how a function computes the graph's nodes it needs. Nodes used more than
// once become temporaries (`const tN = ...`), integer powers products (by
// repeated squaring beyond the fourth), reciprocals of one base shared and,
// in pairs, one division for two (1/a = b/(a b)); parameter-only
// coefficients are read from k where the function takes a Coefficients.
// Temporaries declared in a parent scope are visible in its children (the
// branches of a mode switch). The statements and expressions go into an
// ExprPool of the lowered program (lower/program.hpp); a printer spells them.
#pragma once

#include "lower/expression_graph.hpp"
#include "lower/program.hpp"

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace ctrlgen {

class LoweringBlock {
public:
    LoweringBlock(const ExpressionGraph& graph, lower::ExprPool& pool, const LoweringBlock* parent = nullptr,
                  int* counter = nullptr);

    // Plans the expressions this block will lower: nodes they share become temporaries.
    void plan(const std::vector<int>& roots);
    // Declares the temporaries `root` needs (take_statements()) and returns its expression.
    lower::ExprId expression(int root);
    // The same, without making `root` itself a temporary.
    lower::ExprId unnamed_expression(int root);
    // Node `root` computed from its operands even where it is named (the
    // value a named local holds, computed again where it was not set).
    lower::ExprId computed_expression(int root) { return node_expression(root); }
    // The statements (temporaries) declared so far, and none after.
    lower::Block take_statements();
    int operations() const { return operations_; }
    // Read the law's parameter-only coefficients as k.kN (from `set`), not
    // as their arithmetic; blocks made with this one as parent do so too.
    void use_coefficients(CoefficientSet* set) { coefficients_ = set; }
    // Symbols that are names only once their statement is lowered (the
    // law's signals): a reciprocal of an expression in them pairs with
    // another (one division for both) only after they are.
    void print_later(std::set<std::string> symbols) { later_ = std::move(symbols); }
    void printed(const std::string& symbol) { later_.erase(symbol); }
    // Reciprocals pair only with partners among the nodes `roots` reach
    // (what is lowered next), so that no pair pulls a later part forward.
    void pair_within(const std::vector<int>& roots);
    // A value computed ahead into the local `local` (lower/shared_values.cpp:
    // what the mode selection computes and a mode's body reads): node `id`
    // is read from it here and in the blocks made with this one as parent.
    void name_node(int id, const std::string& local) { names_[id] = local; }
    // Node `id` is `factor` times node `shared` (proved on their canonical
    // terms, lower/shared_values.cpp): lowered as that product, `factor`
    // parameter-only (-1: none), `shared` a named local.
    void scale_of(int id, int factor, int shared) { scaled_[id] = {factor, shared}; }

private:
    lower::ExprId lower(int id);
    lower::ExprId node_expression(int id);
    lower::ExprId factor(int child);
    lower::ExprId product_part(int child, bool& denominator, bool parameter_group = false);
    lower::ExprId product(const ExpressionGraph::Node& p, bool flip);
    lower::ExprId sum(const ExpressionGraph::Node& n);
    lower::ExprId power(const ExpressionGraph::Node& n);
    bool negative(int child) const;
    void count(int id, std::map<int, int>& uses, std::set<int>& seen) const;
    bool defined(int id) const;  // a temporary, or read from k
    bool named(int id) const;    // a temporary
    bool shares_reciprocal(int base) const;
    lower::ExprId reciprocal(int base);
    std::optional<lower::ExprId> paired_reciprocal(int base);
    bool printable(int id) const;
    lower::ExprId named_expression(int id);
    lower::ExprId repeated(lower::ExprId base, long k);
    lower::ExprId declare(lower::ExprId value, bool boolean = false);
    lower::ExprId read_local(const std::string& name);
    const std::pair<int, int>* scaled(int id) const;
    lower::ExprId scaled_expression(const std::pair<int, int>& scale);

    const ExpressionGraph& graph_;
    lower::ExprPool& pool_;
    const LoweringBlock* parent_;
    int own_counter_ = 0;
    int* counter_;
    std::set<int> hoist_;
    std::map<int, std::string> names_;
    std::map<int, std::pair<int, int>> scaled_;  // see scale_of()
    // Bases with several negative powers (1/x, 1/x^2, 1/x^3): one division,
    // 1/x, named in reciprocal_names_ where first lowered, and its powers.
    std::set<int> shared_reciprocal_;
    std::map<int, std::string> reciprocal_names_;
    std::set<std::string> later_;
    std::set<int> pairing_;  // bases whose pair reciprocal() is lowering
    std::optional<std::set<int>> pair_scope_;
    lower::Block statements_;
    int operations_ = 0;
    CoefficientSet* coefficients_ = nullptr;
};

}  // namespace ctrlgen
