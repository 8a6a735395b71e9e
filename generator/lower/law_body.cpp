#include "lower/law_body.hpp"

#include "lower/support.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/connected_groups.hpp"

#include <fmt/format.h>

#include <deque>

namespace ctrlgen::lower {

using namespace GiNaC;

lst signal_expressions(const Law& law) {
    lst signals;
    for (const Signal& sig : law.signals) signals.append(sig.symbol == sig.expr.subs(signals));
    return signals;
}

lst step_signal_expressions(const Law& law) {
    lst signals;
    for (const Signal& sig : law.signals)
        if (!sig.held) signals.append(sig.symbol == sig.expr.subs(signals));
    return signals;
}

namespace {

// The arguments of sign(), side() and project() (which stops an infinite rate at a bound) in e.
std::vector<ex> masking_arguments(const ex& e) {
    std::vector<ex> masking;
    for (const_preorder_iterator it = e.preorder_begin(); it != e.preorder_end(); ++it) {
        if (!is_a<function>(*it)) continue;
        const std::string name = ex_to<function>(*it).get_name();
        if (name == "sign" || name == "side" || name == "project")
            for (size_t k = 0; k < it->nops(); ++k) masking.push_back(it->op(k));
    }
    return masking;
}

// Whether e carries a NaN or an infinite y into its value: y reached from the
// root through sums, products, positive powers and functions whose value at a
// NaN or infinite argument is not finite (a division by y, exp(-y), atan(y),
// sign(y) may give a finite number: not through those).
bool carries(const ex& e, const ex& y) {
    if (e.is_equal(y)) return true;
    if (is_a<add>(e) || is_a<mul>(e)) {
        for (size_t k = 0; k < e.nops(); ++k)
            if (carries(e.op(k), y)) return true;
        return false;
    }
    if (is_a<power>(e)) return e.op(1).info(info_flags::positive) && carries(e.op(0), y);
    if (!is_a<function>(e)) return false;
    static const std::set<std::string> unbounded = {"abs", "sqrt", "sin", "cos", "tan", "asin", "acos", "sinh", "cosh", "log"};
    return unbounded.count(ex_to<function>(e).get_name()) && e.nops() == 1 && carries(e.op(0), y);
}

// Per mode, the measurements a NaN could hide in: a finite u computed from a
// NaN measurement. Arithmetic carries a NaN into u, which the fault test sees;
// a comparison does not (it is false), nor do sign() and side() (0 and 1).
// So: a measurement the mode's choice reads (guards, decisions) that some
// mode's inputs do not use, and a measurement under a sign() or side(); of
// those, each mode tests the ones its own inputs do not carry (carries()):
// amb_flux3::fl_paper's regular mode computes u from |x3| x3, where a NaN or
// infinite x3 is a NaN or infinite u, and only its band, u = -k sign(x3),
// tests x3 itself.
// Only those are tested with u, so that a law without branches pays for u.
std::vector<std::vector<std::string>> maskable_measurements(const Law& law, const std::string& measured) {
    const lst signals = signal_expressions(law);
    auto expanded = [&](const ex& e) { return e.subs(signals); };
    std::vector<ex> choice, uses;
    for (const Decision& d : law.decisions)
        for (const auto& clause : d.clauses)
            for (const ex& r : clause) choice.push_back(expanded(r));
    for (const Mode& m : law.modes) {
        for (const ex& g : m.guards) choice.push_back(expanded(g));
        ex all = 0;
        for (const ex& u : m.outputs) all += expanded(u);
        uses.push_back(all);
    }
    std::vector<ex> masking;
    for (const ex& u : uses)
        for (const ex& a : masking_arguments(u)) masking.push_back(a);
    std::vector<std::vector<std::string>> out(law.modes.size());
    for (size_t i = 0; i < law.measurements.size(); ++i) {
        const ex& y = law.measurements[i].symbol;
        bool chosen_by = false, unused_somewhere = false, masked = false;
        for (const ex& c : choice) chosen_by = chosen_by || c.has(y);
        for (const ex& u : uses) unused_somewhere = unused_somewhere || !u.has(y);
        for (const ex& a : masking) masked = masked || a.has(y);
        if (!((chosen_by && unused_somewhere) || masked)) continue;
        for (size_t m = 0; m < law.modes.size(); ++m)
            if (!carries(uses[m], y)) out[m].push_back(fmt::format("{}[{}]", measured, i));
    }
    return out;
}

std::set<std::string> parameter_names(const Model& model, const Law& law) {
    std::set<std::string> names = model_parameters(model);
    for (const LawParameter& p : law.parameters) names.insert(p.name);
    return names;
}

Place out_field(const std::string& field) { return Place{"out", field, {}}; }
Place out_input(size_t j) { return Place{"out", "u", {static_cast<int>(j)}}; }

}  // namespace

LawBody::LawBody(const Model& model, const Law& law, std::map<std::string, std::string> access, ExprPool& pool,
                 const LoweringOptions& options)
    : law_(law), pool_(pool), graph_(std::move(access), folded_constants(model), parameter_names(model, law), options),
      maskable_(maskable_measurements(law, law.reads_outputs ? "y" : "x")) {
    for (const Parameter& p : model.parameters) parameter_symbols_.emplace(p.name, p.symbol);
    for (const LawParameter& p : law.parameters) parameter_symbols_.emplace(p.name, p.symbol);
    // Signals outside the Output are names for their expressions only.
    for (const Signal& sig : law.signals)
        if (!sig.in_output) inline_.append(sig.symbol == sig.expr.subs(inline_));
    std::vector<ex> all;
    for (const Signal& sig : law.signals)
        if (sig.in_output) all.push_back(substituted(sig.expr));
    for (const Mode& m : law.modes) {
        for (const ex& u : m.outputs) all.push_back(substituted(u));
        for (const ex& g : m.guards) all.push_back(substituted(g));
    }
    graph_.will_add(all);
}

// `const Scalar name = ...;` of a signal, stored in the result when evaluate() reports it or step() holds it.
void LawBody::signal(Block& body, const Signal& sig, int root) {
    const ExprId value = top_->expression(root);
    for (Statement& t : top_->take_statements()) body.push_back(std::move(t));
    body.push_back(Statement::declare(Type::scalar(), sig.name, value));
    top_->printed(sig.name);
    if (signals_ || sig.held) body.push_back(Statement::assign(out_field(sig.name), pool_.root(sig.name)));
}

Block LawBody::statements(bool signals, CoefficientSet* coefficients) {
    signals_ = signals;
    counter_ = 0;
    operations_ = 0;
    top_ = std::make_unique<LoweringBlock>(graph_, pool_, nullptr, &counter_);
    top_->use_coefficients(coefficients);
    std::vector<int> common;
    std::vector<const Signal*> reported;
    const std::set<std::string> needed = signals_needed();
    for (const Signal& sig : law_.signals)
        if (sig.in_output && (signals_ || needed.count(sig.name))) {
            reported.push_back(&sig);
            common.push_back(node(sig.expr));
        }
    for (size_t i = 0; i + 1 < law_.modes.size(); ++i)
        for (const ex& g : law_.modes[i].guards)
            if (!special(g)) common.push_back(node(g));
    const std::vector<std::vector<size_t>> groups = signals_ ? std::vector<std::vector<size_t>>{} : independent_inputs();
    std::vector<int> planned = common;
    if (groups.size() > 1)  // the inputs are lowered in this block, with the signals
        for (const ex& u : law_.modes.back().outputs) planned.push_back(node(u));
    top_->plan(planned);
    std::set<std::string> later;
    for (const Signal& sig : law_.signals) later.insert(sig.name);
    top_->print_later(later);
    if (groups.size() > 1) return grouped_inputs(groups, reported, common);
    Block body;
    for (size_t i = 0; i < reported.size(); ++i) signal(body, *reported[i], common[i]);
    const bool sharing = !law_.decisions.empty() && graph_.options().shared_selection;
    if (sharing && law_.decisions.size() == 1 && shared_in_tree(clause_tree(law_.decisions[0]))) {
        for (Statement& s : shared_declarations()) body.push_back(std::move(s));
        for (Statement& s : tree_decision(law_.decisions[0])) body.push_back(std::move(s));
    } else {
        if (sharing)
            for (Statement& s : shared_statements()) body.push_back(std::move(s));
        for (const Decision& d : law_.decisions)
            for (Statement& s : decision(d)) body.push_back(std::move(s));
    }
    if (bisects())
        for (Statement& s : bisected_modes()) body.push_back(std::move(s));
    else
        for (size_t i = 0; i < law_.modes.size(); ++i)
            for (Statement& s : mode(i)) body.push_back(std::move(s));
    operations_ += top_->operations();
    return body;
}

// Inputs that share no signal (the x and the y bearings' coils of
// amb_voltage4) computed one group after the other, each group's signals and
// then its inputs: what one group keeps for its inputs is not live while the
// other's is computed.
Block LawBody::grouped_inputs(const std::vector<std::vector<size_t>>& groups, const std::vector<const Signal*>& reported,
                              const std::vector<int>& common) {
    const Mode& mode = law_.modes.back();
    Block body;
    if (!mode.doc.empty()) body.push_back(Statement::comment(mode.name + ": " + mode.doc));
    body.push_back(Statement::assign(out_field("mode"), pool_.mode_value(mode.name)));
    std::vector<bool> printed(reported.size(), false);
    for (const std::vector<size_t>& inputs : groups) {
        const std::set<std::string> uses = signals_used_by(inputs);
        std::vector<size_t> signals;  // the group's, not lowered by a group before
        for (size_t i = 0; i < reported.size(); ++i)
            if (!printed[i] && uses.count(reported[i]->name)) signals.push_back(i), printed[i] = true;
        std::vector<int> roots;  // what this group lowers: its reciprocals pair among themselves
        for (size_t i : signals) roots.push_back(common[i]);
        for (size_t j : inputs) roots.push_back(node(mode.outputs[j]));
        top_->pair_within(roots);
        for (size_t i : signals) signal(body, *reported[i], common[i]);
        for (size_t j : inputs) {
            const ExprId value = top_->expression(node(mode.outputs[j]));
            for (Statement& t : top_->take_statements()) body.push_back(std::move(t));
            body.push_back(Statement::assign(out_input(j), value));
        }
    }
    for (size_t i = 0; i < reported.size(); ++i)  // held signals no input reads
        if (!printed[i]) signal(body, *reported[i], common[i]);
    operations_ += top_->operations();
    for (Statement& s : mode_end(law_.modes.size() - 1)) body.push_back(std::move(s));
    return body;
}

// The signals the inputs `inputs` of the only mode use, directly or through other signals.
std::set<std::string> LawBody::signals_used_by(const std::vector<size_t>& inputs) const {
    std::map<std::string, const Signal*> by_name;
    for (const Signal& sig : law_.signals) by_name[sig.name] = &sig;
    std::set<std::string> used;
    std::vector<ex> pending;
    for (size_t j : inputs) pending.push_back(law_.modes.back().outputs[j]);
    while (!pending.empty()) {
        const ex e = pending.back();
        pending.pop_back();
        for (const ex& x : symbols_of(e)) {
            const auto it = by_name.find(ex_to<symbol>(x).get_name());
            if (it != by_name.end() && used.insert(it->first).second) pending.push_back(it->second->expr);
        }
    }
    return used;
}

// The inputs of a law with one mode (no guards, no decisions) in groups
// that share no signal, each group in input order, the groups by their
// first input; one group where they all share.
std::vector<std::vector<size_t>> LawBody::independent_inputs() const {
    if (law_.modes.size() != 1 || !law_.decisions.empty() || law_.remembers_mode || !graph_.options().grouped_inputs) return {};
    const size_t n = law_.modes.back().outputs.size();
    std::vector<std::set<std::string>> uses(n);
    for (size_t j = 0; j < n; ++j) uses[j] = signals_used_by({j});
    return connected_groups(n, [&](size_t a, size_t b) {
        for (const std::string& name : uses[a])
            if (uses[b].count(name)) return true;
        return false;
    });
}

// The graph's node of a law expression (signals outside the Output replaced
// by their expressions), each expression added once for both bodies.
int LawBody::node(const ex& e) {
    const auto known = nodes_.find(&ex_to<basic>(e));
    if (known != nodes_.end()) return known->second;
    const int id = graph_.add(substituted(e));
    nodes_.emplace(&ex_to<basic>(e), id);
    return id;
}

const ex& LawBody::substituted(const ex& e) {
    const auto known = substituted_.find(&ex_to<basic>(e));
    if (known != substituted_.end()) return known->second;
    return substituted_.emplace(&ex_to<basic>(e), e.subs(inline_)).first->second;
}

// The signals the modes, their guards and the decisions use, directly or
// through other signals: what control() computes of them.
std::set<std::string> LawBody::signals_needed() const {
    std::vector<ex> uses;
    for (const Mode& m : law_.modes) {
        uses.insert(uses.end(), m.outputs.begin(), m.outputs.end());
        uses.insert(uses.end(), m.guards.begin(), m.guards.end());
    }
    for (const Decision& d : law_.decisions)
        for (const auto& clause : d.clauses) uses.insert(uses.end(), clause.begin(), clause.end());
    std::map<std::string, const Signal*> by_name;
    for (const Signal& sig : law_.signals) by_name[sig.name] = &sig;
    std::set<std::string> needed;
    for (const Signal& sig : law_.signals)
        if (sig.held && needed.insert(sig.name).second) uses.push_back(sig.expr);  // control() returns them
    std::vector<ex> pending = uses;
    while (!pending.empty()) {
        const ex e = pending.back();
        pending.pop_back();
        for (const ex& x : symbols_of(e)) {
            const auto it = by_name.find(ex_to<symbol>(x).get_name());
            if (it != by_name.end() && needed.insert(it->first).second) pending.push_back(it->second->expr);
        }
    }
    return needed;
}

// A relation the graph does not lower: a decision tested (`is_true`), or
// the previous mode compared with a mode's index.
std::optional<ExprId> LawBody::special(const ex& relation) {
    if (!is_a<relational>(relation)) return std::nullopt;
    if (const Decision* d = tested_decision(relation)) return pool_.root(d->name);
    if (const auto mode = compared_mode(relation))
        return pool_.relation(to_term(relation).name, pool_.read(Place{"memory", "mode", {}}), pool_.mode_value(law_.modes[*mode].name));
    return std::nullopt;
}

ExprId LawBody::conjunction(const std::vector<ExprId>& relations) {
    if (relations.size() == 1) return relations[0];
    std::vector<ExprId> grouped;
    for (ExprId r : relations) grouped.push_back(pool_.group(r));
    return pool_.logical("&&", grouped);
}

}  // namespace ctrlgen::lower
