// The body of a law's evaluate() and control(): its signals, its decisions,
// then each mode in its own branch (a mode's divisions are evaluated only
// where its guard allows them), each branch ending in the fault test, the
// clamping of the inputs to their ranges and the return.
#pragma once

#include "lower/block_lowering.hpp"
#include "lower/program.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace ctrlgen::lower {

// Every signal as its expression in the law's inputs (signals use earlier
// ones): the controller's rates, their linearity and the fault test are read
// through them.
GiNaC::lst signal_expressions(const Law& law);
// The same for a control period's step: a held signal stays itself (its
// value at the start of the period, out.<name>), as the applied inputs do.
GiNaC::lst step_signal_expressions(const Law& law);

class LawBody {
public:
    LawBody(const Model& model, const Law& law, std::map<std::string, std::string> access, ExprPool& pool,
            const LoweringOptions& options = {});

    // The body of evaluate() (signals stored) or of control() (`signals`
    // false: computed where the modes need them, not stored); both from the
    // one graph. With `coefficients`, the parameter-only coefficients are
    // read from k (the overloads that take a Coefficients).
    Block statements(bool signals, CoefficientSet* coefficients = nullptr);
    // Arithmetic operations and calls of the last statements(), every branch counted.
    int operations() const { return operations_; }
    // Lowers the coefficients the bodies with `coefficients` read (CoefficientSet::finish).
    void finish(CoefficientSet& coefficients) const { coefficients.finish(graph_); }
    std::vector<std::string> outside_float_range(const std::map<std::string, double>& values) const {
        return graph_.outside_float_range(values);
    }

private:
    Block grouped_inputs(const std::vector<std::vector<size_t>>& groups, const std::vector<const Signal*>& reported,
                         const std::vector<int>& common);
    void signal(Block& body, const Signal& sig, int root);
    std::set<std::string> signals_used_by(const std::vector<size_t>& inputs) const;
    std::vector<std::vector<size_t>> independent_inputs() const;
    int node(const GiNaC::ex& e);
    const GiNaC::ex& substituted(const GiNaC::ex& e);
    std::set<std::string> signals_needed() const;
    std::optional<ExprId> special(const GiNaC::ex& relation);
    Block decision(const Decision& d);
    // A decision's clauses as a tree of their leading relations (lower/law_modes.cpp): clauses
    // that begin alike test their common relations once, and a shared value is computed in the
    // branch whose relations are its condition.
    struct Branch {
        GiNaC::ex relation;
        std::string key;  // the relation's canonical key
        std::vector<Branch> below;
        bool ends = false;  // a clause ends here: the decision is yes
    };
    std::vector<Branch> clause_tree(const Decision& d) const;
    Block tree_decision(const Decision& d);
    void tree_level(const Decision& d, const std::vector<Branch>& level, const LoweringBlock* parent,
                    std::vector<std::string>& path, Block& out);
    Block tree_branch(const Decision& d, const Branch& b, const LoweringBlock& block, std::vector<std::string>& path);
    bool shared_in_tree(const std::vector<Branch>& tree);
    bool negation_of(const Branch& a, const Branch& b, bool& exact) const;
    Block mode(size_t i);
    Block bisected_modes();
    Block bisection(const std::vector<ExprId>& guards, std::vector<Block>& branches, size_t lo, size_t hi);
    bool bisects();
    Block mode_end(size_t i);
    std::optional<Statement> saturation(const Mode& mode);
    ExprId fault_test(size_t mode);
    ExprId conjunction(const std::vector<ExprId>& relations);

    // What the mode selection computes and a mode's body reads again (lower/shared_values.cpp).
    struct SharedValue {
        int node;                                  // computed once, in the selection or ahead of it
        std::vector<std::vector<GiNaC::ex>> when;  // where: any of these conjunctions of relations
        std::vector<std::pair<int, int>> scaled;   // body nodes that are (factor node or -1) times it
        std::vector<size_t> modes;                 // the modes whose inputs read it
    };
    struct Use;
    std::vector<SharedValue> plan_shared_values();
    bool shared_when(const std::vector<Use>& selection, const std::vector<int>& candidates, SharedValue& value);
    std::set<int> readers(const SharedValue& value) const;
    bool guarded(const SharedValue& value, const std::set<int>& reading, const std::set<int>& taken,
                 const std::vector<Use>& selection, const std::vector<int>& unguarded);
    std::vector<SharedValue> with_numerators(std::vector<SharedValue> planned,
                                             const std::map<int, std::map<size_t, std::vector<std::pair<int, int>>>>& found,
                                             const std::vector<int>& order, const std::vector<Use>& selection,
                                             const std::vector<int>& candidates, const std::vector<int>& unguarded,
                                             std::set<int> taken);
    void shared_modes(const std::map<size_t, std::vector<std::pair<int, int>>>& multiples, SharedValue& value);
    std::vector<int> selection_candidates(const std::vector<Use>& selection) const;
    std::vector<std::tuple<int, int, int>> multiples(int root, const std::vector<int>& candidates);
    ExprId condition(const std::vector<std::vector<GiNaC::ex>>& when);
    Block shared_statements();
    Block shared_declarations();
    Block shared_site(const std::vector<std::string>& path, const LoweringBlock& parent);
    Block shared_fallback(size_t mode, const LoweringBlock& branch);
    int factor_node(const std::map<std::string, std::pair<int, GiNaC::numeric>>& powers, const GiNaC::numeric& coefficient);
    const Decision* tested_decision(const GiNaC::ex& relation) const;
    std::optional<size_t> compared_mode(const GiNaC::ex& relation) const;
    bool special_relation(const GiNaC::ex& relation) const;
    std::optional<std::vector<SharedValue>> shared_;
    std::map<int, std::pair<std::string, std::string>> shared_conditions_;  // node -> (its local, its condition's)
    std::map<std::string, GiNaC::ex> parameter_symbols_;  // the model's and the law's, by name

    const Law& law_;
    ExprPool& pool_;
    bool signals_ = true;
    int operations_ = 0;
    int counter_ = 0;
    ExpressionGraph graph_;
    std::vector<std::vector<std::string>> maskable_;  // per mode: the measurements its fault test reads
    std::unique_ptr<LoweringBlock> top_;
    std::map<const GiNaC::basic*, int> nodes_;  // keys: the law's own expressions, which outlive this
    std::map<const GiNaC::basic*, GiNaC::ex> substituted_;
    GiNaC::lst inline_;
};

}  // namespace ctrlgen::lower
