// LawBody's decisions and modes (lower/law_body.hpp).
#include "lower/law_body.hpp"

#include <algorithm>
#include <deque>
#include <memory>

namespace ctrlgen::lower {

using namespace GiNaC;

namespace {

// The branch of `level` that tests the relation of canonical key `key`, or the end.
template <class Level>
auto branch_of(Level& level, const std::string& key) {
    return std::find_if(level.begin(), level.end(), [&](const auto& b) { return b.key == key; });
}

Statement mutable_bool(const std::string& name, ExprId value) {
    Statement s = Statement::declare(Type::boolean(), name, value);
    s.mutable_local = true;
    return s;
}

}  // namespace

// `bool name = false;`, then each clause: its relations in order, each
// evaluated only when those before it hold; the temporaries a relation
// needs are computed inside the branch where it is evaluated.
Block LawBody::decision(const Decision& d) {
    Block out;
    bool declared = false;  // by the first clause, when it needs no branch
    for (size_t c = 0; c < d.clauses.size(); ++c) {
        Block* current = &out;
        std::vector<ExprId> pending;
        if (c > 0) pending.push_back(pool_.negation(pool_.root(d.name)));
        std::deque<LoweringBlock> blocks;
        const LoweringBlock* parent = top_.get();
        for (const ex& r : d.clauses[c]) {
            if (const auto relation = special(r)) {
                pending.push_back(*relation);
                continue;
            }
            const int id = node(r);
            LoweringBlock& block = blocks.emplace_back(graph_, pool_, parent, &counter_);
            block.plan({id});
            const ExprId value = block.expression(id);
            Block lines = block.take_statements();
            if (!lines.empty() && !pending.empty()) {
                current->push_back(Statement::if_then(conjunction(pending), {}));
                current = &current->back().then_block;
                pending.clear();
            }
            for (Statement& s : lines) current->push_back(std::move(s));
            operations_ += block.operations();
            parent = &block;
            pending.push_back(value);
        }
        if (c == 0 && current == &out) {
            out.push_back(mutable_bool(d.name, conjunction(pending)));
            declared = true;
            continue;
        }
        current->push_back(Statement::if_then(conjunction(pending), {Statement::assign(Place{d.name, {}, {}}, pool_.truth(true))}));
    }
    Block head;
    head.push_back(Statement::comment(d.name + ": " + d.doc));
    if (!declared) head.push_back(mutable_bool(d.name, pool_.truth(false)));
    for (Statement& s : out) head.push_back(std::move(s));
    return head;
}

// The clauses as a tree: a clause's relations a path from a root, clauses
// that begin with the same relations (by canonical key) sharing their
// branches, in the order the clauses first reach them. A clause that ends
// where another goes on makes the branch an end (the decision is yes there,
// whatever follows).
std::vector<LawBody::Branch> LawBody::clause_tree(const Decision& d) const {
    std::vector<Branch> roots;
    for (const std::vector<ex>& clause : d.clauses) {
        std::vector<Branch>* level = &roots;
        Branch* at = nullptr;
        for (const ex& r : clause) {
            const std::string key = to_term(r).key;
            auto it = branch_of(*level, key);
            if (it == level->end()) it = level->insert(level->end(), Branch{r, key, {}, false});
            at = &*it;
            level = &at->below;
        }
        if (at) at->ends = true;
    }
    return roots;
}

// `bool name = false;` and the tree: each branch `if (relation) {...}`, a
// later one at a level `if (!name && relation)` (the clauses are tried in
// order, the first that holds decides), an end `name = true`. A branch whose
// path is a shared value's condition computes the value first
// (shared_site()). The same decision as decision(), relation for relation.
Block LawBody::tree_decision(const Decision& d) {
    Block out;
    out.push_back(Statement::comment(d.name + ": " + d.doc));
    out.push_back(mutable_bool(d.name, pool_.truth(false)));
    std::vector<std::string> path;
    tree_level(d, clause_tree(d), top_.get(), path, out);
    return out;
}

// Whether b is the negation of a (x > y and x <= y; mode < 3 and mode >= 3):
// then b is tested in a's `else`, where the decision is still no when a is
// the first of its level. Exactly (`exact`): for the remembered mode, an
// integer; a float relation keeps its test there, as a NaN makes both false.
bool LawBody::negation_of(const Branch& first, const Branch& b, bool& exact) const {
    const ex& a = first.relation;
    if (!is_a<relational>(a) || !is_a<relational>(b.relation)) return false;
    static const std::pair<unsigned, relational::operators> opposite[] = {
        {info_flags::relation_less, relational::greater_or_equal}, {info_flags::relation_greater_or_equal, relational::less},
        {info_flags::relation_greater, relational::less_or_equal}, {info_flags::relation_less_or_equal, relational::greater},
        {info_flags::relation_equal, relational::not_equal}, {info_flags::relation_not_equal, relational::equal}};
    ex negated;
    for (const auto& [flag, op] : opposite)
        if (a.info(flag)) negated = relational(a.lhs(), a.rhs(), op);
    if (to_term(negated).key != b.key) return false;
    exact = compared_mode(a).has_value() && compared_mode(b.relation).has_value();
    return true;
}

void LawBody::tree_level(const Decision& d, const std::vector<Branch>& level, const LoweringBlock* parent,
                         std::vector<std::string>& path, Block& out) {
    for (size_t i = 0; i < level.size(); ++i) {
        const Branch& b = level[i];
        Block* current = &out;
        bool exact = false;
        if (i == 1 && !out.empty() && out.back().kind == Statement::Kind::if_ && out.back().else_block.empty() &&
            negation_of(level[0], b, exact)) {
            current = &out.back().else_block;  // the first branch's else: the decision is still no
            if (exact) {  // no test: the else is the branch
                *current = tree_branch(d, b, *parent, path);
                continue;
            }
        } else if (i > 0) {  // an earlier branch of this level may have decided
            current->push_back(Statement::if_then(pool_.negation(pool_.root(d.name)), {}));
            current = &current->back().then_block;
        }
        auto block = std::make_unique<LoweringBlock>(graph_, pool_, parent, &counter_);  // what is read below it
        ExprId test;
        if (const auto relation = special(b.relation)) {
            test = *relation;
        } else {
            const int id = node(b.relation);
            block->plan({id});
            test = block->expression(id);
            for (Statement& s : block->take_statements()) current->push_back(std::move(s));
            operations_ += block->operations();
        }
        current->push_back(Statement::if_then(test, tree_branch(d, b, *block, path)));
    }
}

// What branch b does where its relation holds (`block` has lowered it): the
// shared values of its path, then `name = true` at an end, else its branches.
Block LawBody::tree_branch(const Decision& d, const Branch& b, const LoweringBlock& block, std::vector<std::string>& path) {
    Block then;
    path.push_back(b.key);
    for (Statement& s : shared_site(path, block)) then.push_back(std::move(s));
    if (b.ends) then.push_back(Statement::assign(Place{d.name, {}, {}}, pool_.truth(true)));
    else tree_level(d, b.below, &block, path, then);
    path.pop_back();
    return then;
}

// Whether every condition of every shared value is a path of the tree (its relations, in order).
bool LawBody::shared_in_tree(const std::vector<Branch>& tree) {
    if (!shared_) shared_ = plan_shared_values();
    for (const SharedValue& value : *shared_)
        for (const std::vector<ex>& conjunction : value.when) {
            const std::vector<Branch>* level = &tree;
            for (size_t k = 0; k < conjunction.size(); ++k) {
                const auto it = branch_of(*level, to_term(conjunction[k]).key);
                // Not there, or an end with more to test (what is below an end is not lowered).
                if (it == level->end() || (it->ends && k + 1 < conjunction.size())) return false;
                level = &it->below;
            }
        }
    return true;
}

Block LawBody::mode(size_t i) {
    const Mode& mode = law_.modes[i];
    const bool last = i + 1 == law_.modes.size();
    Block body;
    std::optional<ExprId> guard;
    if (!last) {
        std::vector<ExprId> relations;
        for (const ex& g : mode.guards) {
            const auto relation = special(g);
            relations.push_back(relation ? *relation : top_->expression(node(g)));
        }
        for (Statement& t : top_->take_statements()) body.push_back(std::move(t));
        guard = conjunction(relations);
    } else if (!mode.doc.empty()) {
        body.push_back(Statement::comment(mode.name + ": " + mode.doc));
    }
    Block branch_body;
    LoweringBlock branch(graph_, pool_, top_.get(), &counter_);
    std::vector<int> roots;
    for (const ex& e : mode.outputs) roots.push_back(node(e));
    branch.plan(roots);
    branch_body.push_back(Statement::assign(Place{"out", "mode", {}}, pool_.mode_value(mode.name)));
    for (Statement& s : shared_fallback(i, branch)) branch_body.push_back(std::move(s));
    for (size_t j = 0; j < roots.size(); ++j) {
        const ExprId value = branch.expression(roots[j]);
        for (Statement& t : branch.take_statements()) branch_body.push_back(std::move(t));
        branch_body.push_back(Statement::assign(Place{"out", "u", {static_cast<int>(j)}}, value));
    }
    operations_ += branch.operations();
    // A measurement that is not finite (a sensor fault) or an input that is
    // not (a division at a singular point, a NaN parameter) is a fault, and a
    // fault leaves the memory as it was: tested once, at the end, before the
    // mode is remembered (nothing before has an effect).
    for (Statement& s : mode_end(i)) branch_body.push_back(std::move(s));
    if (!guard) {
        for (Statement& s : branch_body) body.push_back(std::move(s));
        return body;
    }
    body.push_back(Statement::if_then(*guard, std::move(branch_body), mode.doc));
    return body;
}

// The modes of a law with nested guards (Law::nested_guards), the first whose
// guard holds found by bisection: the guards' temporaries first, then a test
// of the middle guard that halves the modes left, down to one mode. Each mode
// costs about log2(modes) tests, not up to all of them (amb_flywheel::pid_xl:
// second_only was its fourth test, now its third, first_limited its second).
// The modes' branches are mode()'s; a mode's comment opens its branch.
Block LawBody::bisected_modes() {
    Block head;
    std::vector<ExprId> guards;
    std::vector<Block> branches;
    for (size_t i = 0; i < law_.modes.size(); ++i) {
        Block lines = mode(i);
        if (i + 1 == law_.modes.size()) {
            branches.push_back(std::move(lines));
            break;
        }
        Statement test = std::move(lines.back());
        lines.pop_back();
        for (Statement& s : lines) head.push_back(std::move(s));
        guards.push_back(*test.value);
        Block branch;
        if (!test.text.empty()) branch.push_back(Statement::comment(law_.modes[i].name + ": " + test.text));
        for (Statement& s : test.then_block) branch.push_back(std::move(s));
        branches.push_back(std::move(branch));
    }
    for (Statement& s : bisection(guards, branches, 0, branches.size())) head.push_back(std::move(s));
    return head;
}

// Modes lo .. hi - 1, one of which is the call's (the guard of hi - 1 holds,
// or it is the last mode): the guard of the middle one splits them.
Block LawBody::bisection(const std::vector<ExprId>& guards, std::vector<Block>& branches, size_t lo, size_t hi) {
    if (hi - lo == 1) return std::move(branches[lo]);
    const size_t middle = (lo + hi - 2) / 2;
    // The test's comment names the modes it leads to, where the branch's own comment does not.
    const std::string& first = law_.modes[lo].name;
    const std::string& last = law_.modes[middle].name;
    const std::string text = middle == lo ? "" : first + (middle == lo + 1 ? " or " : " .. ") + last;
    Block body{Statement::if_then(guards[middle], bisection(guards, branches, lo, middle + 1), text)};
    for (Statement& s : bisection(guards, branches, middle + 1, hi)) body.push_back(std::move(s));
    return body;
}

// Whether the modes are found by bisection: nested guards, one per mode, none
// a decision or the remembered mode.
bool LawBody::bisects() {
    if (!law_.nested_guards || law_.modes.size() < 3) return false;
    for (size_t i = 0; i + 1 < law_.modes.size(); ++i)
        if (law_.modes[i].guards.size() != 1 || special(law_.modes[i].guards[0])) return false;
    return true;
}

// A mode's statements after its inputs: the fault test, the limits, the return.
Block LawBody::mode_end(size_t i) {
    const Mode& mode = law_.modes[i];
    Statement fault = Statement::call("fault", {pool_.root("out")});
    fault.own = true;
    Block body{Statement::if_then(pool_.negation(fault_test(i)), {fault, Statement::ret_named("out")})};
    if (auto limits = saturation(mode)) body.push_back(std::move(*limits));
    if (law_.remembers_mode) body.push_back(Statement::assign(Place{"memory", "mode", {}}, pool_.mode_value(mode.name)));
    body.push_back(Statement::ret_named("out"));
    return body;
}

// Each input with a range clamped to it (after the fault test: a NaN is a
// fault, not a saturation); the mode says when one was.
std::optional<Statement> LawBody::saturation(const Mode& mode) {
    std::vector<ExprId> limits;
    for (size_t j = 0; j < law_.input_ranges.size(); ++j)
        if (const auto& range = law_.input_ranges[j])
            limits.push_back(pool_.call("limit", {pool_.read(Place{"out", "u", {static_cast<int>(j)}}),
                                                  pool_.read(Place{"c", ex_to<symbol>(range->low).get_name(), {}}),
                                                  pool_.read(Place{"c", ex_to<symbol>(range->high).get_name(), {}})}));
    if (limits.empty()) return std::nullopt;
    operations_ += 2 * static_cast<int>(limits.size());
    const ExprId any = limits.size() == 1 ? limits[0] : pool_.logical("|", limits);
    return Statement::if_then(any, {Statement::assign(Place{"out", "mode", {}}, pool_.mode_value(mode.name + "_saturated"))});
}

// all_finite(out.u, the measurements a NaN could hide in from mode `mode`'s u, the held signals).
ExprId LawBody::fault_test(size_t mode) {
    std::vector<ExprId> args{pool_.read(Place{"out", "u", {}})};
    for (const std::string& y : maskable_[mode]) args.push_back(pool_.read(place_of(y)));
    // A held signal drives the states in step(): not finite, it is a fault, as an input is.
    for (const Signal& sig : law_.signals)
        if (sig.held) args.push_back(pool_.read(Place{"out", sig.name, {}}));
    return pool_.call("all_finite", args);
}

}  // namespace ctrlgen::lower
