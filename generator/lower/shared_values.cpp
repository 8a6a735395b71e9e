// What the mode selection computes and a mode's body reads again
// (lower/law_body.hpp, LawBody::shared_statements()). A switched law tests,
// inside a band, whether each alternative's band law heads into its singular
// set: a quadratic form of the state that the band law's input is made of,
// up to a parameter-only factor (flat_placed: u1 = N side(x3) Q, where the
// handover test reads Q side(x3)). Lowered apart, the selection and the body
// computed it twice on every band call. Here it is computed once into a
// local that both read; the body reads `factor * local` where the canonical
// terms prove the body's node to be that product (equal keys, exponents of
// equal bases, numbers: never GiNaC's term order). The local is computed
// where the relations that hold at each use hold: in that branch of the
// selection's tree (shared_site()), or, where the decision is not one tree,
// ahead of the selection under the disjunction of those conditions
// (shared_statements()); so no path reads it unset and no path outside the
// bands pays for it.
#include "lower/law_body.hpp"

#include "symbolic/canonical.hpp"

#include <algorithm>
#include <functional>

namespace ctrlgen::lower {

using namespace GiNaC;

namespace {

// A product of powers of the graph's nodes with a number: the factor one node is of another.
struct Monomial {
    numeric coefficient = 1;
    std::map<std::string, std::pair<int, numeric>> powers;  // base's key -> (base node, exponent), no exponent 0
    bool operator==(const Monomial& o) const {
        if (!coefficient.is_equal(o.coefficient) || powers.size() != o.powers.size()) return false;
        for (auto a = powers.begin(), b = o.powers.begin(); a != powers.end(); ++a, ++b)
            if (a->first != b->first || !a->second.second.is_equal(b->second.second)) return false;
        return true;
    }
};

void multiply(Monomial& m, const std::string& key, int base, const numeric& exponent) {
    auto [it, fresh] = m.powers.emplace(key, std::make_pair(base, exponent));
    if (!fresh) it->second.second += exponent;
    if (it->second.second.is_zero()) m.powers.erase(it);
}

// Node `id` to the power `exponent` as a monomial of the bases it multiplies (products and integer powers opened).
void collect(const ExpressionGraph& graph, int id, const numeric& exponent, Monomial& m) {
    const ExpressionGraph::Node& n = graph.node(id);
    if (n.op == Term::Op::number && exponent.is_integer() && !n.value.is_zero()) {
        m.coefficient *= pow(n.value, exponent);
    } else if (n.op == Term::Op::mul) {
        for (int a : n.args) collect(graph, a, exponent, m);
    } else if (n.op == Term::Op::power && n.value.is_integer()) {
        collect(graph, n.args[0], exponent * n.value, m);
    } else {
        multiply(m, n.key, id, exponent);
    }
}

std::vector<int> flat_terms(const ExpressionGraph& graph, int id) {
    std::vector<int> terms;
    for (int a : graph.node(id).args) {
        if (graph.node(a).op != Term::Op::add) terms.push_back(a);
        else
            for (int t : flat_terms(graph, a)) terms.push_back(t);
    }
    return terms;
}

std::optional<Monomial> ratio(const ExpressionGraph& graph, int b, int s);

// b / s for two sums: every term of b the same multiple of one term of s.
std::optional<Monomial> sum_ratio(const ExpressionGraph& graph, int b, int s) {
    const std::vector<int> bt = flat_terms(graph, b), st = flat_terms(graph, s);
    if (bt.size() != st.size() || bt.empty()) return std::nullopt;
    // The factor from a varying term of b where there is one (it has one partner); else try each.
    size_t lead = 0;
    while (lead < bt.size() && graph.node(bt[lead]).fixed) ++lead;
    if (lead == bt.size()) lead = 0;
    for (size_t first = 0; first < st.size(); ++first) {
        const auto c = ratio(graph, bt[lead], st[first]);
        if (!c) continue;
        std::vector<bool> taken(st.size(), false);
        taken[first] = true;
        bool all = true;
        for (size_t i = 0; i < bt.size() && all; ++i) {
            if (i == lead) continue;
            all = false;
            for (size_t j = 0; j < st.size() && !all; ++j)
                if (!taken[j])
                    if (const auto r = ratio(graph, bt[i], st[j]); r && *r == *c) taken[j] = all = true;
        }
        if (all) return c;
    }
    return std::nullopt;
}

// b / s as a monomial of parameters (symbols that do not change within a
// call), where the canonical terms show it to be one; else nothing.
std::optional<Monomial> ratio(const ExpressionGraph& graph, int b, int s) {
    const ExpressionGraph::Node &nb = graph.node(b), &ns = graph.node(s);
    if (nb.key == ns.key) return Monomial{};
    if (nb.op == Term::Op::add && ns.op == Term::Op::add) return sum_ratio(graph, b, s);
    Monomial mb, ms;
    collect(graph, b, 1, mb);
    collect(graph, s, -1, ms);
    Monomial c;
    c.coefficient = mb.coefficient * ms.coefficient;
    for (const auto& [key, power] : ms.powers) multiply(mb, key, power.first, power.second);
    // What is left: parameters, and at most one sum over another, to the first power.
    std::optional<int> above, below;
    for (const auto& [key, power] : mb.powers) {
        const ExpressionGraph::Node& base = graph.node(power.first);
        if (base.op == Term::Op::symbol && base.fixed && base.name != "__pi") {
            c.powers.emplace(key, power);
        } else if (base.op == Term::Op::add && power.second.is_equal(numeric(1)) && !above) {
            above = power.first;
        } else if (base.op == Term::Op::add && power.second.is_equal(numeric(-1)) && !below) {
            below = power.first;
        } else {
            return std::nullopt;
        }
    }
    if (above.has_value() != below.has_value()) return std::nullopt;
    if (above) {
        const auto inner = ratio(graph, *above, *below);
        if (!inner) return std::nullopt;
        c.coefficient *= inner->coefficient;
        for (const auto& [key, power] : inner->powers) multiply(c, key, power.first, power.second);
    }
    return c;
}

bool leaf(const ExpressionGraph::Node& n) { return n.op == Term::Op::number || n.op == Term::Op::symbol; }

// Whether `target` is `root` or below it.
bool reaches(const ExpressionGraph& graph, int root, const std::set<int>& targets) {
    std::set<int> seen;
    std::vector<int> open{root};
    while (!open.empty()) {
        const int id = open.back();
        open.pop_back();
        if (targets.count(id)) return true;
        if (!seen.insert(id).second) continue;
        for (int a : graph.node(id).args) open.push_back(a);
    }
    return false;
}

// The operations below `root` (itself included) that change within a call, counted once.
size_t size_of(const ExpressionGraph& graph, int root) {
    std::set<int> seen;
    std::vector<int> open{root};
    while (!open.empty()) {
        const int id = open.back();
        open.pop_back();
        if (leaf(graph.node(id)) || graph.node(id).fixed || !seen.insert(id).second) continue;
        for (int a : graph.node(id).args) open.push_back(a);
    }
    return seen.size();
}

std::vector<std::string> keys_of(const std::vector<ex>& relations) {
    std::vector<std::string> keys;
    for (const ex& r : relations) keys.push_back(to_term(r).key);
    return keys;
}

// A condition (a disjunction of conjunctions) by its relations' keys: equal for one condition.
std::vector<std::vector<std::string>> keys_of(const std::vector<std::vector<ex>>& when) {
    std::vector<std::vector<std::string>> keys;
    for (const std::vector<ex>& conjunction : when) keys.push_back(keys_of(conjunction));
    return keys;
}

}  // namespace

// A root the selection lowers, with the relations (law expressions) that hold wherever it is evaluated.
struct LawBody::Use {
    int root;
    std::vector<ex> holding;
};

const Decision* LawBody::tested_decision(const ex& relation) const {
    for (const Decision& d : law_.decisions)
        if (relation.is_equal(is_true(d))) return &d;
    return nullptr;
}

std::optional<size_t> LawBody::compared_mode(const ex& relation) const {
    if (!is_a<relational>(relation) || !law_.remembers_mode) return std::nullopt;
    const ex lhs = relation.op(0), rhs = relation.op(1);
    if (!lhs.is_equal(law_.previous_mode) || !rhs.info(info_flags::nonnegint) ||
        ex_to<numeric>(rhs).to_long() >= static_cast<long>(law_.modes.size()))
        return std::nullopt;
    return static_cast<size_t>(ex_to<numeric>(rhs).to_long());
}

bool LawBody::special_relation(const ex& relation) const {
    return is_a<relational>(relation) && (tested_decision(relation) || compared_mode(relation));
}

// The parameter-only factor as a node of the graph (-1 for 1), from the law's and the model's symbols.
int LawBody::factor_node(const std::map<std::string, std::pair<int, numeric>>& powers, const numeric& coefficient) {
    ex factor = coefficient;
    for (const auto& [key, power] : powers) factor *= pow(parameter_symbols_.at(key), power.second);
    if (factor.is_equal(ex(1))) return -1;
    return graph_.add(factor);
}

// Which nodes of the selection a mode's body reads again, each with the
// conditions it is computed under and the body's nodes that are multiples of it.
std::vector<LawBody::SharedValue> LawBody::plan_shared_values() {
    std::vector<Use> selection;
    std::vector<int> unguarded;
    for (const Decision& d : law_.decisions)
        for (const auto& clause : d.clauses) {
            std::vector<ex> before;  // what holds where a relation is evaluated (a decision's value is not known ahead)
            for (const ex& r : clause) {
                if (!special_relation(r)) selection.push_back({node(r), before});
                if (!tested_decision(r)) before.push_back(r);
            }
        }
    for (const Mode& m : law_.modes)
        for (const ex& g : m.guards)
            if (!special_relation(g)) unguarded.push_back(node(g));
    for (const Signal& sig : law_.signals)
        if (sig.in_output) unguarded.push_back(node(sig.expr));
    const std::vector<int> candidates = selection_candidates(selection);
    std::map<int, std::map<size_t, std::vector<std::pair<int, int>>>> found;  // shared node -> mode -> its multiples there
    std::vector<int> order;
    for (size_t mode = 0; mode < law_.modes.size(); ++mode)
        for (const ex& u : law_.modes[mode].outputs)
            for (const auto& [b, s, factor] : multiples(node(u), candidates)) {
                if (!found.count(s)) order.push_back(s);
                found[s][mode].emplace_back(b, factor);
            }
    std::vector<SharedValue> planned;
    std::set<int> taken;  // what the planned values are read at: none computed from another's (a body computes each again alone)
    for (int s : order) {
        SharedValue value{s, {}, {}, {}};
        if (!shared_when(selection, candidates, value)) continue;
        shared_modes(found.at(s), value);
        const std::set<int> reading = readers(value);
        if (!guarded(value, reading, taken, selection, unguarded)) continue;
        taken.insert(reading.begin(), reading.end());
        planned.push_back(std::move(value));
    }
    return with_numerators(std::move(planned), found, order, selection, candidates, unguarded, taken);
}

// The nodes that read a shared value: itself and its multiples in the bodies.
std::set<int> LawBody::readers(const SharedValue& value) const {
    std::set<int> reading{value.node};
    for (const auto& [b, factor] : value.scaled) reading.insert(b);
    return reading;
}

// Whether every place that reads `value` (`reading`) is one its condition
// covers, or a mode's body that computes it again: none reached from what is
// evaluated unguarded, from the other planned values (`taken`), from a use of
// the selection that does not read it, or from a mode that does not.
bool LawBody::guarded(const SharedValue& value, const std::set<int>& reading, const std::set<int>& taken,
                      const std::vector<Use>& selection, const std::vector<int>& unguarded) {
    bool guarded = !value.modes.empty();
    for (int r : reading) guarded = guarded && !reaches(graph_, r, taken);
    for (int t : taken) guarded = guarded && !reaches(graph_, t, reading);
    for (int root : unguarded) guarded = guarded && !reaches(graph_, root, reading);
    for (const Use& use : selection)
        guarded = guarded && (reaches(graph_, use.root, {value.node}) || !reaches(graph_, use.root, reading));
    for (size_t mode = 0; mode < law_.modes.size(); ++mode)
        if (std::find(value.modes.begin(), value.modes.end(), mode) == value.modes.end())
            for (const ex& u : law_.modes[mode].outputs) guarded = guarded && !reaches(graph_, node(u), reading);
    return guarded;
}

// A shared value's sum where other modes read that sum alone: the band law
// of a switched law divides the regular law's numerator by the band's edge
// (u = N side(x3)/epsilon in the band, N/x3 outside: flat_track's
// alternatives), so that after a handover inside a band the regular law
// would compute again the numerator the selection has. The sum is then a
// shared value of its own, under the same condition, computed first (the
// value it is inside reads its local, in the block ahead and in each body
// that computes them again), read by the value's modes and by the others
// whose bodies hold a multiple of it (each computes it again where the
// condition did not hold).
std::vector<LawBody::SharedValue> LawBody::with_numerators(
    std::vector<SharedValue> planned, const std::map<int, std::map<size_t, std::vector<std::pair<int, int>>>>& found,
    const std::vector<int>& order, const std::vector<Use>& selection, const std::vector<int>& candidates,
    const std::vector<int>& unguarded, std::set<int> taken) {
    std::vector<SharedValue> out;
    for (SharedValue& value : planned) {
        for (int inner : order) {
            if (inner == value.node || taken.count(inner) || !reaches(graph_, value.node, {inner})) continue;
            SharedValue sum{inner, {}, {}, value.modes};
            if (!shared_when(selection, candidates, sum) || keys_of(sum.when) != keys_of(value.when)) continue;
            for (const auto& [mode, multiples] : found.at(inner)) {
                if (std::find(value.modes.begin(), value.modes.end(), mode) != value.modes.end()) continue;
                sum.modes.push_back(mode);
                for (const auto& scaled : multiples)
                    if (scaled.first != inner) sum.scaled.push_back(scaled);
            }
            if (sum.modes.size() == value.modes.size()) continue;  // no other mode reads the sum
            std::sort(sum.modes.begin(), sum.modes.end());
            // Its readers: the other modes' multiples; the value itself reads it, and is read where it was.
            std::set<int> reading = readers(sum), others = taken;
            for (int r : readers(value)) others.erase(r);
            if (!guarded(sum, reading, others, selection, unguarded)) continue;
            taken.insert(reading.begin(), reading.end());
            out.push_back(std::move(sum));
            break;
        }
        out.push_back(std::move(value));
    }
    return out;
}

// Where the selection evaluates `value`: per use, what holds there (but the
// relations that compute a candidate themselves). False where a use has nothing that holds.
bool LawBody::shared_when(const std::vector<Use>& selection, const std::vector<int>& candidates, SharedValue& value) {
    const std::set<int> large(candidates.begin(), candidates.end());
    for (const Use& use : selection) {
        if (!reaches(graph_, use.root, {value.node})) continue;
        std::vector<ex> when;
        for (const ex& r : use.holding)
            if (special_relation(r) || !reaches(graph_, node(r), large)) when.push_back(r);
        if (when.empty()) return false;
        const std::vector<std::string> keys = keys_of(when);
        if (std::none_of(value.when.begin(), value.when.end(), [&](const std::vector<ex>& w) { return keys_of(w) == keys; }))
            value.when.push_back(when);
    }
    return !value.when.empty();
}

// The modes that read `value`: those with a guard among the relations the
// selection computes it under (a band the selection tests too); elsewhere it
// would be computed again on most calls.
void LawBody::shared_modes(const std::map<size_t, std::vector<std::pair<int, int>>>& multiples, SharedValue& value) {
    std::set<std::string> conditions;
    for (const std::vector<ex>& w : value.when)
        for (const std::string& key : keys_of(w)) conditions.insert(key);
    for (const auto& [mode, found] : multiples) {
        bool banded = false;
        for (const ex& g : law_.modes[mode].guards) banded = banded || (!special_relation(g) && conditions.count(to_term(g).key));
        if (!banded) continue;
        value.modes.push_back(mode);
        for (const auto& scaled : found)
            if (scaled.first != value.node && std::find(value.scaled.begin(), value.scaled.end(), scaled) == value.scaled.end())
                value.scaled.push_back(scaled);
    }
}

// What the selection computes (its relations' varying non-leaf nodes of 3
// or more operations), largest first, ties in the order the selection reaches them.
std::vector<int> LawBody::selection_candidates(const std::vector<Use>& selection) const {
    std::vector<int> candidates;
    std::set<int> seen;
    for (const Use& use : selection) {
        std::vector<int> open{use.root};
        while (!open.empty()) {
            const int id = open.back();
            open.pop_back();
            const ExpressionGraph::Node& n = graph_.node(id);
            if (leaf(n) || !seen.insert(id).second) continue;
            if (!n.fixed && n.op != Term::Op::relation && size_of(graph_, id) >= 3) candidates.push_back(id);
            for (auto a = n.args.rbegin(); a != n.args.rend(); ++a) open.push_back(*a);
        }
    }
    std::stable_sort(candidates.begin(), candidates.end(), [&](int a, int b) { return size_of(graph_, a) > size_of(graph_, b); });
    return candidates;
}

// The topmost nodes below `root` that are a candidate times a parameter-only
// factor: (node, candidate, factor node or -1).
std::vector<std::tuple<int, int, int>> LawBody::multiples(int root, const std::vector<int>& candidates) {
    std::vector<std::tuple<int, int, int>> out;
    std::vector<int> open{root};
    while (!open.empty()) {
        const int id = open.back();
        open.pop_back();
        const ExpressionGraph::Node& n = graph_.node(id);
        if (leaf(n) || n.fixed) continue;
        bool matched = false;
        for (int s : candidates)
            if (const auto c = ratio(graph_, id, s)) {
                out.emplace_back(id, s, factor_node(c->powers, c->coefficient));
                matched = true;
                break;
            }
        if (!matched)
            for (auto a = n.args.rbegin(); a != n.args.rend(); ++a) open.push_back(*a);
    }
    return out;
}

// The disjunction of the conditions (each a conjunction of relations).
ExprId LawBody::condition(const std::vector<std::vector<ex>>& when) {
    std::vector<ExprId> terms;
    for (const std::vector<ex>& conjunction : when) {
        std::vector<ExprId> relations;
        for (const ex& r : conjunction) {
            const auto relation = special(r);
            relations.push_back(relation ? *relation : top_->expression(node(r)));
        }
        terms.push_back(this->conjunction(relations));
    }
    if (terms.size() == 1) return terms[0];
    for (ExprId& t : terms) t = pool_.group(t);
    return pool_.logical("||", terms);
}

// `Scalar tN = 0; if (condition) { ...; tN = value; }` per group of shared
// values under the same condition, ahead of the selection; the selection and
// the bodies read tN. The condition is kept (`const bool`) where a body
// must compute the value again when it does not hold.
Block LawBody::shared_statements() {
    if (!shared_) shared_ = plan_shared_values();
    shared_conditions_.clear();
    Block out;
    std::vector<bool> done(shared_->size(), false);
    for (size_t i = 0; i < shared_->size(); ++i) {
        if (done[i]) continue;
        const std::vector<std::vector<ex>>& when = (*shared_)[i].when;
        const std::vector<std::vector<std::string>> keys = keys_of(when);
        std::vector<size_t> group;
        std::vector<int> roots;
        for (size_t j = i; j < shared_->size(); ++j)
            if (!done[j] && keys_of((*shared_)[j].when) == keys) group.push_back(j), roots.push_back((*shared_)[j].node), done[j] = true;
        ExprId test = condition(when);
        for (Statement& t : top_->take_statements()) out.push_back(std::move(t));
        const std::string held = "t" + std::to_string(counter_++);
        out.push_back(Statement::declare(Type::boolean(), held, test));
        test = pool_.root(held);
        LoweringBlock computed(graph_, pool_, top_.get(), &counter_);
        computed.plan(roots);
        Block then;
        for (size_t j : group) {
            const SharedValue& value = (*shared_)[j];
            const std::string name = "t" + std::to_string(counter_++);
            Statement declared = Statement::declare(Type::scalar(), name, pool_.number(0));
            declared.mutable_local = true;
            out.push_back(std::move(declared));
            const ExprId e = computed.expression(value.node);
            for (Statement& t : computed.take_statements()) then.push_back(std::move(t));
            then.push_back(Statement::assign(Place{name, {}, {}}, e));
            top_->name_node(value.node, name);
            for (const auto& [b, factor] : value.scaled) top_->scale_of(b, factor, value.node);
            shared_conditions_[value.node] = {name, held};
        }
        operations_ += computed.operations();
        out.push_back(Statement::if_then(test, std::move(then)));
    }
    return out;
}

// For the tree of the decision (tree_decision()): the locals of every shared
// value and of each condition, `Scalar tN = 0;` and `bool tM = false;`,
// ahead of the selection; the values are computed in the branches their
// conditions are (shared_site()).
Block LawBody::shared_declarations() {
    if (!shared_) shared_ = plan_shared_values();
    shared_conditions_.clear();
    Block out;
    std::map<std::vector<std::vector<std::string>>, std::string> held_of;  // a condition's keys -> its local
    for (const SharedValue& value : *shared_) {
        auto [it, fresh] = held_of.emplace(keys_of(value.when), "");
        if (fresh) {
            it->second = "t" + std::to_string(counter_++);
            Statement held = Statement::declare(Type::boolean(), it->second, pool_.truth(false));
            held.mutable_local = true;
            out.push_back(std::move(held));
        }
        const std::string name = "t" + std::to_string(counter_++);
        Statement declared = Statement::declare(Type::scalar(), name, pool_.number(0));
        declared.mutable_local = true;
        out.push_back(std::move(declared));
        top_->name_node(value.node, name);
        for (const auto& [b, factor] : value.scaled) top_->scale_of(b, factor, value.node);
        shared_conditions_[value.node] = {name, it->second};
    }
    return out;
}

// In the branch of the tree reached by `path` (its relations' keys): the
// values whose condition is that path, computed in the order planned (a sum
// before the value it is inside), and their condition's local set.
Block LawBody::shared_site(const std::vector<std::string>& path, const LoweringBlock& parent) {
    Block out;
    std::vector<const SharedValue*> here;
    std::vector<int> roots;
    for (const SharedValue& value : *shared_)
        for (const std::vector<ex>& w : value.when)
            if (keys_of(w) == path) {
                here.push_back(&value);
                for (int a : graph_.node(value.node).args) roots.push_back(a);  // the value itself is named
                break;
            }
    if (here.empty()) return out;
    LoweringBlock computed(graph_, pool_, &parent, &counter_);
    computed.plan(roots);
    std::set<std::string> raised;  // the conditions' locals set here
    for (const SharedValue* value : here) {
        const auto& [name, held] = shared_conditions_.at(value->node);
        if (raised.insert(held).second) out.push_back(Statement::assign(Place{held, {}, {}}, pool_.truth(true)));
        const ExprId e = computed.computed_expression(value->node);
        for (Statement& t : computed.take_statements()) out.push_back(std::move(t));
        out.push_back(Statement::assign(Place{name, {}, {}}, e));
    }
    operations_ += computed.operations();
    return out;
}

// At the start of mode `mode`'s branch: each shared value its inputs read,
// computed again where the selection's condition did not hold; the values of
// one condition in one block, in the order planned (a sum before the value
// it is inside).
Block LawBody::shared_fallback(size_t mode, const LoweringBlock& branch) {
    Block out;
    if (!shared_) return out;
    std::string open;  // the condition of the block being filled
    Block then;
    auto close = [&] {
        if (!open.empty()) out.push_back(Statement::if_then(pool_.negation(pool_.root(open)), std::move(then), "the selection did not compute it"));
        then.clear();
    };
    for (const SharedValue& value : *shared_) {
        if (std::find(value.modes.begin(), value.modes.end(), mode) == value.modes.end()) continue;
        const auto& [name, held] = shared_conditions_.at(value.node);
        if (held != open) close(), open = held;
        LoweringBlock again(graph_, pool_, &branch, &counter_);
        again.plan(graph_.node(value.node).args);
        const ExprId e = again.computed_expression(value.node);
        for (Statement& t : again.take_statements()) then.push_back(std::move(t));
        then.push_back(Statement::assign(Place{name, {}, {}}, e));
        operations_ += again.operations();
    }
    close();
    return out;
}

}  // namespace ctrlgen::lower
